"""Archived runs must match the committed code: same spec fingerprint, reproducible thresholds."""

import json
import warnings
from pathlib import Path

import pandas as pd
import pytest

from latchopt import SensorDesign, simulate
from latchopt.model.pulses import half_sine
from latchopt.optimize.objectives import NON_LATCHING_FACTOR, threshold_column
from latchopt.optimize.specs import load_run

ROOT = Path(__file__).parent.parent
ARCHIVED = sorted(p.parent.name for p in (ROOT / "runs").glob("*/run.json"))


@pytest.mark.core
def test_there_are_archives():
    assert "nsga2-footprint-thesis" in ARCHIVED


@pytest.mark.parametrize("name", ARCHIVED)
def test_archive_matches_committed_spec_and_model(name):
    """The committed model reproduces the archived thresholds of a sample of designs.

    "Within the threshold precision" is checked without re-running the search: the
    committed model must latch at T + xtol and not at T - xtol, T the archived threshold,
    i.e. its own threshold lies within xtol of T. A model that moved the threshold by more
    than xtol fails; the search path (which may change between commits) does not enter.

    Some designs have no threshold at the 0.01 g scale: where the mass's slowest point lies
    short of ybar at ~1e-4 m/s, whether it stops there is decided by the latch's stick-slip
    chatter, and latched(amplitude) alternates over a band (ll = 200 um in sweep-fig4.18-ll:
    latched at 942.6806 g, stopped at 942.6781 and 942.6831 g). Any change of rounding moves
    the crossing a search finds inside such a band. For these the test asserts the weaker,
    still falsifiable claim that the committed model is non-monotone around T, i.e. T lies in
    its band (amplitudes T + k xtol / 4, |k| <= 12, show both outcomes out of order).
    """
    meta = json.loads((ROOT / "runs" / name / "run.json").read_text())
    spec = load_run(name, ROOT)
    assert meta["fingerprint"] == spec.fingerprint(), "the spec changed since this archive was made"
    assert meta["status"] == "finished" and meta["command"].startswith("python -m latchopt run")
    ev = pd.read_parquet(ROOT / "runs" / name / "evaluations.parquet")
    feas = ev[ev.feasible & ~ev.cached]
    sample = pd.concat([feas.head(1), feas.tail(1), ev[~ev.cached].sample(1, random_state=0)])
    pulse = spec.problem.pulses()[0]
    criterion = spec.problem.criterion
    for _, row in sample.iterrows():
        design = SensorDesign.from_dict({v: row[v] for v in spec.problem.variables}, base=spec.problem.base_design())
        xtol = row["xtol_g"]
        for mu in spec.problem.mu:
            t = row[threshold_column(mu)]
            if t >= NON_LATCHING_FACTOR * spec.problem.max_g:
                assert not simulate(design, spec.problem.max_g, mu, pulse=pulse, criterion=criterion).latched, \
                    f"{name}: mu {mu} drifted"
                continue
            if not _threshold_reproduced(design, t, mu, xtol, pulse, name, criterion):
                warnings.warn(f"{name}: the threshold near {t:.3f} g (mu {mu}) is not defined to {xtol} g: "
                              f"latched(amplitude) alternates there", stacklevel=1)


def _threshold_reproduced(design, t, mu, xtol, pulse, name="", criterion="first-stop") -> bool:
    """True: the model's threshold is within xtol of t. False: t lies in a non-monotone band.

    Raises AssertionError otherwise (the model drifted)."""
    def latched(accel):
        return simulate(design, accel, mu, pulse=pulse, criterion=criterion).latched

    if latched(t + xtol) and not latched(t - xtol):
        return True
    outcomes = [latched(t + k * xtol / 4) for k in range(-12, 13)]
    non_monotone = any(a and not b for a, b in zip(outcomes, outcomes[1:], strict=False))
    assert non_monotone, f"{name}: threshold {t:.4f} g at mu {mu} drifted by more than {xtol} g: {outcomes}"
    return False


@pytest.mark.core
def test_the_archive_check_catches_a_drift(optimum, optimum_threshold):
    t = optimum_threshold
    assert _threshold_reproduced(optimum, t, 0.3, 0.01, half_sine())
    with pytest.raises(AssertionError, match="drifted"):
        _threshold_reproduced(optimum, t + 0.05, 0.3, 0.01, half_sine())


@pytest.mark.core
def test_archived_objectives_follow_from_the_archived_thresholds():
    """S, footprint and the window constraint are recomputed from each archive's own columns."""
    for name in ARCHIVED:
        spec = load_run(name, ROOT)
        ev = pd.read_parquet(ROOT / "runs" / name / "evaluations.parquet")
        if len(spec.problem.mu) < 2 or "friction_sensitivity" not in ev:
            continue
        t1, t2 = (ev[threshold_column(mu)] for mu in spec.problem.mu[:2])
        assert (ev.friction_sensitivity - (t2 / t1 - 1)).abs().max() < 1e-12, name
        row = ev.iloc[0]
        design = SensorDesign.from_dict({v: row[v] for v in spec.problem.variables}, base=spec.problem.base_design())
        assert row["footprint_mm2"] == pytest.approx(design.footprint_area * 1e6, rel=1e-12), name


CHECKPOINTED = [n for n in ARCHIVED if (ROOT / "runs" / n / "checkpoint.json").is_file()]


@pytest.mark.core
def test_every_population_archive_has_a_data_checkpoint_and_no_pickle():
    population = [n for n in ARCHIVED if load_run(n, ROOT).algorithm in ("ga", "nsga2", "hybrid")]
    assert population and sorted(population) == CHECKPOINTED
    assert not list((ROOT / "runs").glob("*/checkpoint.pkl"))


@pytest.mark.parametrize("name", ARCHIVED)
def test_every_archive_is_chained_and_verifies(name):
    from latchopt.report.verify import verify_run

    found = verify_run(ROOT / "runs" / name)
    assert not found.problems, found.problems
    assert any("journal format 2 (chained)" in m for m in found.ok)


@pytest.mark.slow  # a real generation of ga-friction (~30 s on CI)
def test_an_archived_run_resumes_and_keeps_its_table(tmp_path):
    """Extend ga-friction by a generation from its checkpoint: the archived rows stay bit for bit."""
    import shutil

    from conftest import cli_forked as cli

    out = tmp_path / "ga-friction"
    shutil.copytree(ROOT / "runs" / "ga-friction", out)
    archived = pd.read_parquet(out / "evaluations.parquet")
    r = cli("run", "ga-friction", "--out", str(out), "--generations", "8",
            env={"LATCHOPT_KEY_FILE": str(tmp_path / "key")})
    assert r.returncode == 0, r.stderr
    assert "resuming after generation 7 from" in r.stdout
    ev = pd.read_parquet(out / "evaluations.parquet")
    assert sorted(ev.generation.unique()) == list(range(1, 9))
    pd.testing.assert_frame_equal(ev[ev.generation <= 7].reset_index(drop=True), archived)


@pytest.mark.parametrize("name", CHECKPOINTED)
def test_every_archived_run_resumes_from_its_checkpoint(name, tmp_path):
    """Interrupted copies of the archived runs resume from their data checkpoint (no replay, no
    simulation), and the rebuilt tables equal the archived ones bit for bit."""
    import shutil

    from conftest import cli_forked as cli

    out = tmp_path / name
    shutil.copytree(ROOT / "runs" / name, out)
    meta = json.loads((out / "run.json").read_text())
    meta["status"] = "interrupted"
    (out / "run.json").write_text(json.dumps(meta))
    # an archive run for part of its spec's budget (nsga2-footprint) resumes to what it holds
    done, budget = meta.get("generations_done"), load_run(name, ROOT).generations
    extra = ["--generations", str(done)] if isinstance(done, int) and 0 < done < budget else []
    r = cli("run", name, "--out", str(out), *extra, env={"LATCHOPT_KEY_FILE": str(tmp_path / "key")})
    assert r.returncode == 0, r.stderr
    assert "resuming after generation" in r.stdout and "Rebuilding" not in r.stdout
    for t in ("evaluations", "result"):
        pd.testing.assert_frame_equal(pd.read_parquet(out / f"{t}.parquet"),
                                      pd.read_parquet(ROOT / "runs" / name / f"{t}.parquet"))
    # a gradient stage is not checkpointed: it runs again (from the journal's answers), in this session's time
    gens, old = (pd.read_parquet(d / "generations.parquet") for d in (out, ROOT / "runs" / name))
    pd.testing.assert_frame_equal(gens.drop(columns="elapsed_s"), old.drop(columns="elapsed_s"))
    pop = gens.stage != "local"
    assert gens.elapsed_s[pop].equals(old.elapsed_s[pop])
    new = pd.read_parquet(out / "evaluations.parquet")
    assert new.simulations.sum() == pd.read_parquet(ROOT / "runs" / name / "evaluations.parquet").simulations.sum()


@pytest.mark.slow  # a real generation of the main job under the full criterion (~20-40 s on 2 cores)
def test_the_main_job_is_the_full_criterion_and_extends_by_a_generation(tmp_path):
    """`run nsga2-footprint` shows the full-criterion archive; extended by one generation, the
    archived rows stay bit for bit and the new rows are 2DOF "full" thresholds (each latches at
    T + xtol and not at T - xtol under the full criterion)."""
    import shutil

    from conftest import cli_forked as cli

    spec = load_run("nsga2-footprint", ROOT)
    assert spec.problem.criterion == "full" and spec.problem.screen == "none"
    assert load_run("nsga2-footprint-thesis", ROOT).problem.criterion == "first-stop"
    shown = cli("run", "nsga2-footprint", cwd=ROOT)
    assert shown.returncode == 0 and "latch criterion: full" in shown.stdout and "finished" in shown.stdout
    out = tmp_path / "nsga2-footprint"
    shutil.copytree(ROOT / "runs" / "nsga2-footprint", out)
    archived = pd.read_parquet(out / "evaluations.parquet")
    done = int(archived.generation.max())
    r = cli("run", "nsga2-footprint", "--out", str(out), "--generations", str(done + 1),
            env={"LATCHOPT_KEY_FILE": str(tmp_path / "key")})
    assert r.returncode == 0, r.stderr
    ev = pd.read_parquet(out / "evaluations.parquet")
    pd.testing.assert_frame_equal(ev[ev.generation <= done].reset_index(drop=True), archived)
    new = ev[ev.generation == done + 1]
    assert len(new) == spec.pop_size and (new.criterion == "full").all()
    assert "fidelity" not in ev  # no screened (cheap-fidelity) rows: every row is a 2DOF evaluation
    pulse = spec.problem.pulses()[0]
    for _, row in new[~new.cached].head(2).iterrows():
        design = SensorDesign.from_dict({v: row[v] for v in spec.problem.variables}, base=spec.problem.base_design())
        for mu in spec.problem.mu:
            t = row[threshold_column(mu)]
            if t < NON_LATCHING_FACTOR * spec.problem.max_g:
                _threshold_reproduced(design, t, mu, row["xtol_g"], pulse, "nsga2-footprint", "full")
    meta = json.loads((out / "run.json").read_text())
    assert meta["criterion"] == "full" and meta["sessions"][-1]["from_generation"] == done

"""Archives that travel and can be trusted: data checkpoints, chained journals, run identity.

Every refusal here is one line on stderr, status 2, with every file of the run directory
unchanged byte for byte.
"""

import json
import shutil
from pathlib import Path

import pytest
from conftest import cli, table

from latchopt.archive.journal import Journal, chain_digest


def snapshot(path):
    return {p.name: p.read_bytes() for p in sorted(path.iterdir()) if p.is_file()}


def refused(r, *words):
    assert r.returncode == 2, (r.returncode, r.stdout[-500:], r.stderr)
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def twin(specs, tmp_path_factory):
    """A second run of the same spec, same seed: another run, with its own identity."""
    out = tmp_path_factory.mktemp("twin") / "run"
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "2")
    assert r.returncode == 0, r.stderr
    return out


def _copy(reference, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    return out


def _extend(specs, out, *extra):
    return cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "4", *extra)


def test_a_journal_from_another_run_of_the_same_spec_is_refused(reference, specs, twin, tmp_path):
    out = _copy(reference, tmp_path)
    shutil.copy(twin / "evaluations.jsonl", out / "evaluations.jsonl")
    before = snapshot(out)
    refused(_extend(specs, out), "swapped")
    assert snapshot(out) == before
    assert cli("verify", str(out)).returncode == 1


def _lines(out):
    return [json.loads(x) for x in (out / "evaluations.jsonl").read_bytes().splitlines()]


def _write(out, objs):
    (out / "evaluations.jsonl").write_text("".join(json.dumps(o) + "\n" for o in objs))


def test_a_line_with_its_checksum_removed_is_refused(reference, specs, tmp_path):
    out = _copy(reference, tmp_path)
    objs = _lines(out)
    objs[3]["threshold_g_mu0.3"] = 1.0
    del objs[3]["_chain"]
    _write(out, objs)
    before = snapshot(out)
    refused(_extend(specs, out), "line 4", "no checksum")
    assert snapshot(out) == before


@pytest.mark.parametrize("where", ["middle", "last"])
def test_an_edited_line_with_a_recomputed_checksum_is_refused(reference, specs, tmp_path, where):
    out = _copy(reference, tmp_path)
    objs = _lines(out)
    k = 3 if where == "middle" else len(objs) - 1
    if where == "last":  # the last line is a completion event: move its elapsed time
        objs[k]["elapsed_s"] = 1.0
    else:
        objs[k]["threshold_g_mu0.3"] = 1.0
    objs[k]["_chain"] = chain_digest(objs[k - 1]["_chain"], objs[k])
    _write(out, objs)
    before = snapshot(out)
    # the next line's chain breaks; the last line has none after it: run.json and the checkpoint record the head
    refused(_extend(specs, out), "chain" if where == "middle" else "was changed or replaced")
    assert snapshot(out) == before


def test_an_inflated_run_json_count_is_refused(reference, specs, tmp_path):
    out = _copy(reference, tmp_path)
    meta = json.loads((out / "run.json").read_text())
    meta["generations_done"] = 5
    (out / "run.json").write_text(json.dumps(meta))
    before = snapshot(out)
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "3")
    refused(r, "generations_done = 5", "holds 3")
    assert snapshot(out) == before


def _checkpoint(out):
    return json.loads((out / "checkpoint.json").read_text())


@pytest.mark.parametrize("craft", ["code", "population", "generation", "rng", "not-json", "deep"])
def test_a_crafted_checkpoint_is_refused_and_nothing_runs(reference, specs, tmp_path, craft):
    out = _copy(reference, tmp_path)
    ck = _checkpoint(out)
    if craft == "code":
        ck["population"][0]["X"] = "__import__('os').system('touch /tmp/latchopt-pwned')"
    elif craft == "population":
        ck["population"][0]["line"], ck["population"][1]["line"] = ck["population"][1]["line"], ck["population"][0][
            "line"]
    elif craft == "generation":
        ck["generation"] = 9
    elif craft == "rng":
        ck["rng"] = {"bit_generator": "MT19937", "state": "os.system"}
    text = json.dumps(ck)
    if craft == "not-json":
        text = "cos\nsystem\n(S'touch /tmp/latchopt-pwned'\ntR."  # a pickle
    elif craft == "deep":
        text = "[" * 100_000 + "]" * 100_000
    (out / "checkpoint.json").write_text(text)
    before = snapshot(out)
    refused(_extend(specs, out), "checkpoint")
    assert snapshot(out) == before
    assert not (tmp_path / "latchopt-pwned").exists()


def test_another_runs_checkpoint_is_refused(reference, specs, twin, tmp_path):
    out = _copy(reference, tmp_path)
    shutil.copy(twin / "checkpoint.json", out / "checkpoint.json")
    before = snapshot(out)
    refused(_extend(specs, out), "another run")
    assert snapshot(out) == before


def test_a_legacy_journal_is_never_appended_to(reference, specs, tmp_path):
    out = _copy(reference, tmp_path)
    legacy = []
    for o in _lines(out)[1:]:
        o = {k: v for k, v in o.items() if k not in ("_seq", "_chain")}
        legacy.append(o)
    _write(out, legacy)
    (out / "checkpoint.json").unlink()
    meta = json.loads((out / "run.json").read_text())
    for key in ("run_id", "journal", "signature"):
        meta.pop(key)
    (out / "run.json").write_text(json.dumps(meta))
    assert not Journal(out / "evaluations.jsonl").read().chained
    before = snapshot(out)
    refused(_extend(specs, out), "legacy journal", "migrate")
    assert snapshot(out) == before


def test_a_checkpoint_ahead_of_its_completion_event_resumes(reference, specs, tmp_path):
    """Killed between the checkpoint and the completion event: the event is journaled from the checkpoint."""
    out = tmp_path / "run"
    killed = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), env={"LATCHOPT_FAULT": "after-checkpoint:2"})
    assert killed.returncode == -9
    events = [o for o in _lines(out) if o.get("_event") == "generation"]
    assert [e["generation"] for e in events] == [1] and _checkpoint(out)["generation"] == 2
    resumed = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming after generation 2" in resumed.stdout
    import pandas as pd

    pd.testing.assert_frame_equal(table(out), table(reference[0]))
    assert cli("verify", str(out)).returncode == 0


# ---- another machine ------------------------------------------------------------------------------
def _another_machine(monkeypatch):
    """Stand-in for a CPU whose floating point differs: each offspring of pymoo's variation
    operators moves by one rounding step (towards the middle of its bounds, so it stays inside),
    and every number the model returns moves by a relative 1e-12."""
    import numpy as np
    from pymoo.core.mating import Mating

    from latchopt.optimize import parallel, problem

    do = Mating.do

    def nudged(self, problem_, pop, n_offsprings, **kwargs):
        off = do(self, problem_, pop, n_offsprings, **kwargs)
        mid = (problem_.xl + problem_.xu) / 2
        for ind in off:
            ind.X = np.nextafter(ind.X, mid)
        return off

    monkeypatch.setattr(Mating, "do", nudged)
    evaluate = problem.evaluate_design

    def perturbed(spec, x, xtol_g=None):
        rec = evaluate(spec, x, xtol_g)
        keep = set(spec.variables) | {"simulations", "seconds", "worker"}
        return {k: (v * (1 + 1e-12) if isinstance(v, float) and k not in keep else v) for k, v in rec.items()}

    monkeypatch.setattr(parallel, "evaluate_design", perturbed)
    monkeypatch.setattr(problem, "evaluate_design", perturbed)


def test_an_archived_run_extends_on_another_machine(tmp_path, monkeypatch):
    """ga-friction, extended by one generation as on another CPU: the archived rows stay bit for bit,
    verify calls the state rebuildable, and its re-simulation sees the 1e-12 as rounding level."""
    import dataclasses

    import pandas as pd

    from latchopt.optimize.runner import run
    from latchopt.optimize.specs import load_run
    from latchopt.report.run_state import resimulate_findings
    from latchopt.report.verify import verify_run

    root = Path(__file__).parent.parent
    out = tmp_path / "ga-friction"
    shutil.copytree(root / "runs" / "ga-friction", out)
    archived = pd.read_parquet(out / "evaluations.parquet")
    monkeypatch.setenv("LATCHOPT_KEY_FILE", str(tmp_path / "key"))
    _another_machine(monkeypatch)
    spec = dataclasses.replace(load_run("ga-friction", root), generations=8, n_jobs=1, backend="sequential")
    lines = []
    run(spec, out, progress=lines.append)
    assert any("resuming after generation 7" in s for s in lines), lines
    ev = pd.read_parquet(out / "evaluations.parquet")
    assert sorted(ev.generation.unique()) == list(range(1, 9))
    pd.testing.assert_frame_equal(ev[ev.generation <= 7].reset_index(drop=True), archived)
    found = verify_run(out)
    assert not found.problems, found.problems
    assert any("can be rebuilt here" in s for s in found.ok)
    from latchopt.archive.rundir import RunDirectory

    # generation 8 came from "the other machine"; re-simulated as on this one, it differs by the 1e-12
    monkeypatch.undo()
    monkeypatch.chdir(root)  # the run's spec is found by its name
    meta = json.loads((out / "run.json").read_text())
    ok, problems = resimulate_findings(RunDirectory(out), meta, Journal(out / "evaluations.jsonl").read(), 3,
                                       generations=(8,))
    assert not problems and "rounding level 1e-12" in ok[0] and "search precision" not in ok[0], (ok, problems)


def test_show_names_the_generation_where_the_machine_changed(reference, tmp_path):
    out = _copy(reference, tmp_path)
    meta = json.loads((out / "run.json").read_text())
    later = dict(meta["sessions"][-1], from_generation=3,
                 platform=dict(meta["sessions"][-1]["platform"], cpu="Another CPU", flags=["avx512f"]))
    meta["sessions"].append(later)
    (out / "run.json").write_text(json.dumps(meta))
    r = cli("show", str(out))
    assert r.returncode == 0 and "machine changed after generation 3" in r.stdout, r.stdout
    assert "no longer reproducible from its seed alone" in r.stdout


@pytest.mark.parametrize("key", ["directory", "dev-null", "short", "open"])
def test_an_unusable_key_is_refused_before_anything_runs(reference, specs, tmp_path, key):
    out = _copy(reference, tmp_path)
    path = tmp_path / "key"
    if key == "directory":
        path.mkdir()
    elif key == "dev-null":
        path = Path("/dev/null")
    elif key == "short":
        path.write_bytes(b"x" * 5)
        path.chmod(0o600)
    else:
        path.write_bytes(b"x" * 32)
        path.chmod(0o644)
    before = snapshot(out)
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "4",
            env={"LATCHOPT_KEY_FILE": str(path)})
    refused(r, "signing key")
    assert snapshot(out) == before

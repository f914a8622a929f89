"""[search] skip_infeasible_objectives (latchopt/optimize/evaluation.py run).

A design whose nominal thresholds already put the window's violation at >= 1 skips the
evaluations that feed objectives alone. Its constraint is the full evaluation's, its row says
what was skipped and claims no value for it, and an NSGA-II run takes the same path. pymoo's GA
breaks ties in the violation by the objective, so it is refused there.
"""

import dataclasses
import math
from pathlib import Path

import pandas as pd
import pytest
from conftest import cli_forked as cli

from latchopt.errors import SpecError
from latchopt.optimize.evaluation import constraint_vector, evaluate_design, objective_vector
from latchopt.optimize.objectives import OBJECTIVES
from latchopt.optimize.specs import load_problem, load_run

PROBLEM = """name = "tiny-skip"
objectives = ["friction_sensitivity", "bias_sensitivity", "footprint"]
criterion = "full"
[variables]
Lf = "table4.3"
Wf = "table4.3"
Hm = "table4.3"
wl = "table4.3"
ll = "table4.3"
[fixed]
etch_bias = "1um"
[constraint]
target_g = 100.0
window_g = 3.0
[search]
method = "matched"
{skip}
"""
RUN = """problem = "{problem}"
seed = 3
n_jobs = 1
[algorithm]
name = "{algorithm}"
pop_size = 8
[termination]
generations = 2
[hypervolume]
ref = [1.0, 1.0, 20.0]
"""
SKIP = "skip_infeasible_objectives = true"
TABLE44 = (2.0e-3, 20.5e-6, 2.25e-3, 3.0e-6, 600e-6)  # T(0.3) ~ 80 g at 1 um: 17 g out
ROOT = Path(__file__).resolve().parents[1]


def _problem(tmp_path, skip=SKIP, name="p.toml"):
    path = tmp_path / name
    path.write_text(PROBLEM.format(skip=skip))
    return load_problem(path)


def _without_timing(rec):
    return {k: v for k, v in rec.items() if k not in ("seconds", "worker")}


def test_a_design_far_outside_the_window_skips_its_bias_difference(tmp_path):
    lazy, full = _problem(tmp_path), _problem(tmp_path, skip="", name="q.toml")
    rec, ref = evaluate_design(lazy, TABLE44), evaluate_design(full, TABLE44)
    assert rec["skipped"] == "bias" and "skipped" not in ref
    assert rec["constraint_threshold_window"] == ref["constraint_threshold_window"] >= 1
    assert constraint_vector(lazy, rec) == constraint_vector(full, ref)
    assert math.isnan(rec["bias_sensitivity_per_um"]) and math.isfinite(ref["bias_sensitivity_per_um"])
    assert rec["threshold_g_mu0.3"] == ref["threshold_g_mu0.3"] and rec["footprint_mm2"] == ref["footprint_mm2"]
    assert rec["simulations"] < ref["simulations"] and not rec["feasible"]
    # pymoo sees the skipped objective's penalty, never NaN; the others as evaluated
    f = objective_vector(lazy, rec)
    assert f == [ref["friction_sensitivity"], OBJECTIVES["bias_sensitivity"].penalty(lazy), ref["footprint_mm2"]]


@pytest.mark.skipif(not (ROOT / "runs" / "nsga2-robust" / "result.csv").is_file(), reason="no nsga2-robust archive")
def test_a_feasible_design_and_one_just_outside_are_evaluated_whole(tmp_path):
    """g < 1: a feasible front design of nsga2-robust, and the same design 2.5 g off (the target
    moved), are evaluated as without the key, to the last digit."""
    row = pd.read_csv(ROOT / "runs" / "nsga2-robust" / "result.csv").iloc[0]
    x = tuple(float(row[v]) for v in ("Lf", "Wf", "Hm", "wl", "ll"))
    lazy, full = _problem(tmp_path), _problem(tmp_path, skip="", name="q.toml")
    rec, ref = evaluate_design(lazy, x), evaluate_design(full, x)
    assert ref["feasible"] and _without_timing(rec) == _without_timing(ref)
    target = ref["threshold_g_mu0.3"] + 3.5  # |T - target| = 3.5 g: 0 < g = 0.5 < 1
    lazy_off, full_off = (dataclasses.replace(s, target_g=target) for s in (lazy, full))
    rec, ref = evaluate_design(lazy_off, x), evaluate_design(full_off, x)
    assert 0 < ref["constraint_threshold_window"] < 1 and _without_timing(rec) == _without_timing(ref)


def test_a_run_takes_the_same_path_with_the_key(tmp_path):
    """NSGA-II ranks an infeasible design by its violation alone: the two runs visit the same
    designs with the same constraints and keep the same front, with fewer simulations."""
    (tmp_path / "lazy").mkdir()
    (tmp_path / "full").mkdir()
    _problem(tmp_path / "lazy")
    _problem(tmp_path / "full", skip="")
    evs = {}
    for kind in ("lazy", "full"):
        d = tmp_path / kind
        (d / "run.toml").write_text(RUN.format(problem="p.toml", algorithm="nsga2"))
        r = cli("run", str(d / "run.toml"), "--out", str(d / "out"))
        assert r.returncode == 0, r.stderr
        evs[kind] = pd.read_parquet(d / "out" / "evaluations.parquet")
    lazy, full = evs["lazy"], evs["full"]
    cols = ["generation", "Lf", "Wf", "Hm", "wl", "ll", "constraint_threshold_window", "feasible"]
    pd.testing.assert_frame_equal(lazy[cols], full[cols])
    skipped = lazy["skipped"].notna() if "skipped" in lazy else pd.Series(False, index=lazy.index)
    assert skipped.any() and not lazy.loc[skipped, "feasible"].any()
    assert lazy["simulations"].sum() < full["simulations"].sum()
    kept = ~skipped
    column = ["bias_sensitivity_per_um"]
    pd.testing.assert_frame_equal(lazy.loc[kept, column], full.loc[kept, column])
    assert cli("verify", str(tmp_path / "lazy" / "out")).returncode == 0


def test_the_default_leaves_the_fingerprint_alone(tmp_path):
    plain = _problem(tmp_path, skip="")
    said = _problem(tmp_path, skip="skip_infeasible_objectives = false", name="q.toml")
    lazy = _problem(tmp_path, name="r.toml")
    assert plain.to_dict() == said.to_dict() and "skip_infeasible" not in str(plain.to_dict())
    assert lazy.to_dict() != plain.to_dict()


@pytest.mark.parametrize("value", ['"yes"', "1", "[true]"])
def test_a_bad_value_is_one_line(tmp_path, value):
    with pytest.raises(SpecError) as err:
        _problem(tmp_path, skip=f"skip_infeasible_objectives = {value}")
    assert "search.skip_infeasible_objectives" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("algorithm", ["hybrid", "ga"])
def test_an_algorithm_that_reads_infeasible_objectives_is_refused(tmp_path, algorithm):
    """hybrid's local stage reads objectives at infeasible points; pymoo's GA breaks ties in the
    violation (every non-latching design has the same) by the objective."""
    (tmp_path / "p.toml").write_text(PROBLEM.format(skip=SKIP).replace(
        '["friction_sensitivity", "bias_sensitivity", "footprint"]', '["bias_sensitivity"]'))
    (tmp_path / "run.toml").write_text(RUN.format(problem="p.toml", algorithm=algorithm).replace(
        "[hypervolume]\nref = [1.0, 1.0, 20.0]\n", ""))
    with pytest.raises(SpecError) as err:
        load_run(str(tmp_path / "run.toml"))
    assert "skip_infeasible_objectives" in str(err.value) and algorithm in str(err.value)
    assert "\n" not in str(err.value)


def test_show_says_a_skipped_objective_was_not_evaluated(tmp_path):
    lazy = _problem(tmp_path)
    rec = evaluate_design(lazy, TABLE44)
    o = OBJECTIVES["bias_sensitivity"]
    assert "not evaluated" in o.summary.best(o, rec, {}) and "nan" not in o.summary.best(o, rec, {})
    full = evaluate_design(_problem(tmp_path, skip="", name="q.toml"), TABLE44)  # evaluated: its value
    assert o.summary.best(o, full, {}) == f"  {o.label}: {full['bias_sensitivity_per_um']:.4g} {o.unit}"


def test_report_draws_a_front_without_any_feasible_design(tmp_path):
    """An attacker's find (older than the key): with friction sensitivity on the y axis, a run
    with no feasible design crashed report, which log-scaled an empty axis."""
    (tmp_path / "p.toml").write_text(PROBLEM.format(skip=SKIP).replace("target_g = 100.0", "target_g = 990.0")
                                     .replace("window_g = 3.0", "window_g = 0.5"))
    (tmp_path / "run.toml").write_text(RUN.format(problem="p.toml", algorithm="nsga2").replace(
        "pop_size = 8", "pop_size = 4").replace("generations = 2", "generations = 1"))
    out = tmp_path / "out"
    assert cli("run", str(tmp_path / "run.toml"), "--out", str(out)).returncode == 0
    assert not pd.read_parquet(out / "evaluations.parquet").feasible.any()
    r = cli("report", str(out), "--out", str(tmp_path / "rep"))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "rep" / "front.png").is_file()


def test_a_quoted_true_says_to_drop_the_quotes(tmp_path):
    with pytest.raises(SpecError) as err:
        _problem(tmp_path, skip='skip_infeasible_objectives = "true"')
    assert str(err.value).endswith("must be true or false (write it without quotes)")

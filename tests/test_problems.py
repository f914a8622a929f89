"""Problem classes against hand-computed values; evaluator memo; specs validation."""

import math
from pathlib import Path

import numpy as np
import pytest

from latchopt import SensorDesign, latch_threshold
from latchopt.optimize.evaluation import LatchProblem, evaluate_design
from latchopt.optimize.objectives import NON_LATCHING_FACTOR
from latchopt.optimize.parallel import Evaluator
from latchopt.optimize.specs import SpecError, load_problem, load_run

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).parent.parent


@pytest.fixture(scope="module")
def fs_spec():
    return load_problem(ROOT / "problems" / "footprint-friction.toml")


def _x(design, spec):
    return tuple(getattr(design, v) for v in spec.variables)


def test_evaluate_design_by_hand(fs_spec, optimum):
    rec = evaluate_design(fs_spec, _x(optimum, fs_spec))
    t3 = latch_threshold(optimum, 0.3, criterion=fs_spec.criterion).threshold_g
    t6 = latch_threshold(optimum, 0.6, criterion=fs_spec.criterion).threshold_g
    assert rec["threshold_g_mu0.3"] == t3 and rec["threshold_g_mu0.6"] == t6
    assert rec["friction_sensitivity"] == pytest.approx(t6 / t3 - 1)
    assert rec["footprint_mm2"] == pytest.approx(optimum.footprint_area * 1e6)
    assert rec["constraint_threshold_window"] == pytest.approx(abs(t3 - 100) - 3)
    assert rec["feasible"] == (abs(t3 - 100) <= 3)


def test_problem_maps_records_to_F_and_G(fs_spec, optimum, design2):
    ev = Evaluator(fs_spec, n_jobs=1)
    prob = LatchProblem(fs_spec, ev)
    X = np.array([_x(optimum, fs_spec), _x(design2, fs_spec)])
    with ev:
        out = prob.evaluate(X, return_as_dictionary=True)
    recs = [ev.memo[k] for k in ev.memo]
    assert out["F"].shape == (2, 2) and out["G"].shape == (2, 1)
    assert out["F"][0, 0] == pytest.approx(recs[0]["friction_sensitivity"])
    assert out["F"][1, 1] == pytest.approx(design2.footprint_area * 1e6)
    assert out["G"][1, 0] == pytest.approx(recs[1]["constraint_threshold_window"])
    assert out["G"][1, 0] > 0  # Design 2 latches at 106 g: outside 100 +/- 3


def test_non_latching_design_is_finite_and_infeasible(fs_spec):
    stiff = SensorDesign.named("design2").replace(wl=18e-6, ll=200e-6, Wf=20e-6, Lf=1e-3)
    rec = evaluate_design(fs_spec, _x(stiff, fs_spec))
    assert not rec["feasible"] and not rec["latches"]
    assert rec["threshold_g_mu0.3"] == NON_LATCHING_FACTOR * 1000
    assert all(math.isfinite(rec[k]) for k in ("friction_sensitivity", "constraint_threshold_window"))


def test_memo_never_simulates_a_design_twice(fs_spec, optimum):
    seen = []
    ev = Evaluator(fs_spec, n_jobs=1, on_record=lambda ctx, i, rec, cached: seen.append(cached))
    X = np.array([_x(optimum, fs_spec)] * 3)
    with ev:
        first = ev(X)
        second = ev(X[:1])
    assert seen == [False, True, True, True]
    assert first[0] is second[0]


def test_shipped_specs_load():
    for name in ("ga-friction", "nsga2-footprint-thesis", "hybrid-friction-thesis", "gradient-design2"):
        spec = load_run(name, ROOT)
        assert spec.problem.variables == ("Lf", "Wf", "Hm", "wl", "ll")
    assert load_problem(ROOT / "problems" / "threshold-target.toml").target_g == 250


def test_fingerprint_ignores_budget_but_not_seed():
    a = load_run("nsga2-footprint-thesis", ROOT)
    import dataclasses

    assert dataclasses.replace(a, generations=99, n_jobs=1).fingerprint() == a.fingerprint()
    assert dataclasses.replace(a, seed=2).fingerprint() != a.fingerprint()


@pytest.mark.parametrize(
    "text, fragment",
    [
        ('objectives=["friction_sensitivity"]\nbogus=1\n[variables]\nLf="table4.3"', "unknown key(s) bogus"),
        ('[variables]\nLf=["2mm","1mm"]', "variables.Lf bounds must satisfy"),
        ('[variables]\nzz=[1,2]', "variables.zz is not a design variable"),
        ('[variables]\nLf="table4.3"\n[friction]\nmu=[0.3]', "friction_sensitivity needs two"),
        ('objectives=["speed"]\n[variables]\nLf="table4.3"', "unknown objective 'speed'"),
        ('[variables]\nLf="table4.3"\n[fixed]\nwl="-3um"', "fixed"),
    ],
)
def test_bad_problem_specs_name_file_and_key(tmp_path, text, fragment):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(SpecError) as err:
        load_problem(p)
    assert str(p) in str(err.value) and fragment in str(err.value)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ('problem="tiny-problem.toml"\n[algorithm]\nname="simplex"', "unknown algorithm 'simplex'"),
        ('problem="nope"\n[algorithm]\nname="ga"', "problem: 'nope' not found"),
        ('[algorithm]\nname="ga"', "missing key 'problem'"),
        ('problem="tiny-problem.toml"\n[algorithm]\nname="ga"', "ga needs a single-objective problem"),
        ('problem="tiny-problem.toml"\n[algorithm]\nname="nsga2"\n[termination]\nmax_gen=3', "unknown key(s) max_gen"),
    ],
)
def test_bad_run_specs(tmp_path, text, fragment):
    for f in ("tiny-problem.toml",):
        (tmp_path / f).write_text((DATA / f).read_text())
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(SpecError) as err:
        load_run(str(p))
    assert fragment in str(err.value)

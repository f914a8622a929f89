"""Screening by the 1DOF "full" fidelity ([search] screen, latchopt/optimize/screening.py).

A screened design is one the cheap model proves (to its bound) to miss the window: its row says
so (fidelity, no 2DOF value), is never feasible, and never reaches a front or a result; every
other design is evaluated by the 2DOF model as without screening.
"""

import math

import pandas as pd
import pytest
from conftest import cli_forked as cli

from latchopt.errors import SpecError
from latchopt.optimize.evaluation import constraint_vector, evaluate_design, objective_vector
from latchopt.optimize.screening import SCREEN_BOUND
from latchopt.optimize.specs import load_problem

PROBLEM = """name = "tiny-cheap"
objectives = {objectives}
criterion = "{criterion}"
[variables]
Lf = "table4.3"
Wf = "table4.3"
Hm = "table4.3"
wl = "table4.3"
ll = "table4.3"
[constraint]
window_g = {window}
[search]
method = "matched"
{screen}
"""
RUN = """problem = "p.toml"
seed = 3
n_jobs = 1
[algorithm]
name = "nsga2"
pop_size = 8
[termination]
generations = 2
[hypervolume]
ref = [1.0, 20.0]
"""


def _problem(tmp_path, objectives='["friction_sensitivity", "footprint"]', criterion="full", window=3.0,
             screen='screen = "1dof-single"'):
    path = tmp_path / "p.toml"
    path.write_text(PROBLEM.format(objectives=objectives, criterion=criterion, window=window, screen=screen))
    return path


@pytest.mark.parametrize("change, fragment", [
    (dict(criterion="first-stop", screen='screen = "1dof-single"\nmethod = "margin"'),
     'screens criterion "full"'),
    (dict(objectives='["threshold_error", "footprint"]'), "cannot screen the objective threshold_error"),
    (dict(window=0.0), "needs a window"),
    (dict(objectives='["bias_sensitivity", "footprint"]'), "need the threshold table alone"),
    (dict(screen='screen = "2dof"'), "search.screen"),
    (dict(screen="screen = 1"), "search.screen"),
])
def test_a_screen_that_cannot_apply_is_one_line(tmp_path, change, fragment):
    if change.get("criterion") == "first-stop":  # method "matched" is refused first otherwise
        text = PROBLEM.format(objectives='["friction_sensitivity", "footprint"]', criterion="first-stop",
                              window=3.0, screen='screen = "1dof-single"').replace('method = "matched"\n', "")
        path = tmp_path / "p.toml"
        path.write_text(text)
    else:
        path = _problem(tmp_path, **change)
    with pytest.raises(SpecError) as err:
        load_problem(path)
    line = str(err.value)
    assert "\n" not in line and str(path) in line and fragment in line


def test_the_default_screen_leaves_the_fingerprint_alone(tmp_path):
    plain = load_problem(_problem(tmp_path, screen=""))
    said = load_problem(_problem(tmp_path, screen='screen = "none"'))
    screened = load_problem(_problem(tmp_path))
    assert plain.to_dict() == said.to_dict() and "screen" not in str(plain.to_dict())
    assert screened.to_dict() != plain.to_dict()


def test_a_screened_design_is_one_the_2dof_model_also_finds_infeasible(tmp_path):
    spec = load_problem(_problem(tmp_path))
    plain = load_problem(_problem(tmp_path, screen=""))
    # a heavy mass on soft springs: far below the 100 g window (T1 ~ 45 g)
    x = (2.0e-3, 6.0e-6, 3.0e-3, 3.0e-6, 600e-6)
    rec = evaluate_design(spec, x)
    assert rec["fidelity"] == "1dof-single" and rec["simulations"] == 0 and rec["screen_simulations"] > 0
    assert not rec["feasible"] and math.isnan(rec["threshold_g_mu0.3"]) and math.isnan(rec["friction_sensitivity"])
    full = evaluate_design(plain, x)
    assert "fidelity" not in full and not full["feasible"]
    t2, t1 = full["threshold_g_mu0.3"], rec["screen_threshold_g"]
    assert t1 * (1 + SCREEN_BOUND[0]) <= t2 <= t1 * (1 + SCREEN_BOUND[1])
    # the screened violation is the smallest the bound allows, so at most the 2DOF one
    assert 0 < rec["constraint_threshold_window"] <= full["constraint_threshold_window"]
    # pymoo sees the penalties and that violation, never NaN
    assert constraint_vector(spec, rec) == [rec["constraint_threshold_window"]]
    assert all(math.isfinite(f) for f in objective_vector(spec, rec))
    # a design near the window is left to the 2DOF model
    near = evaluate_design(spec, (2.0e-3, 20.5e-6, 2.25e-3, 3.0e-6, 600e-6))  # Table 4.4's optimum
    assert "fidelity" not in near and near["simulations"] > 0


def test_a_screened_run_keeps_cheap_rows_out_of_its_front_and_result(tmp_path):
    _problem(tmp_path)
    (tmp_path / "run.toml").write_text(RUN)
    out = tmp_path / "out"
    r = cli("run", str(tmp_path / "run.toml"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    ev = pd.read_parquet(out / "evaluations.parquet")
    screened = ev[ev["fidelity"] == "1dof-single"]
    assert len(screened) > 0 and not screened.feasible.any() and (screened.simulations == 0).all()
    assert screened["threshold_g_mu0.3"].isna().all()
    result = pd.read_parquet(out / "result.parquet")
    assert "fidelity" not in result or result["fidelity"].isna().all()
    assert cli("verify", str(out)).returncode == 0

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from latchopt import SensorDesign, latch_threshold, simulate
from latchopt.model.dynamics.simulate import DEFAULT_TOLERANCES
from latchopt.model.threshold import _one_dof_start
from latchopt.optimize.specs import load_problem


@pytest.mark.core
def test_thesis_search_agrees_with_margin_search(optimum):
    fast = latch_threshold(optimum, 0.3, criterion="first-stop")
    thesis = latch_threshold(optimum, 0.3, method="thesis", guess_g=100, criterion="first-stop")
    assert thesis.method == "thesis" and thesis.bracket[1] - thesis.bracket[0] < 0.1
    assert thesis.threshold_g == pytest.approx(fast.threshold_g, abs=0.1)
    assert fast.simulations < thesis.simulations


@pytest.mark.core
def test_result_fields(optimum):
    r = latch_threshold(optimum, 0.6, guess_g=99)
    lo, hi = r.bracket
    assert r.latches and hi == r.threshold_g and 0 < hi - lo <= 0.01
    assert r.simulations == len(r.history) and r.seconds > 0
    assert r.to_dict()["threshold_g"] == r.threshold_g


@pytest.mark.core
def test_design_that_does_not_latch_at_1000g_says_so():
    stiff = SensorDesign.named("design2").replace(wl=18e-6, ll=200e-6, Wf=20e-6, Lf=1e-3)
    r = latch_threshold(stiff, 0.6)
    assert not r.latches and math.isinf(r.threshold_g)
    assert r.simulations == 1
    assert r.to_dict()["threshold_g"] is None
    assert not simulate(stiff, 1000, 0.6).latched


@pytest.mark.core
def test_guess_far_off_still_brackets(optimum):
    a = latch_threshold(optimum, 0.3, guess_g=5)
    b = latch_threshold(optimum, 0.3, guess_g=900)
    assert a.threshold_g == pytest.approx(b.threshold_g, abs=0.01)


@pytest.mark.core
@pytest.mark.parametrize("kw", [{"method": "golden"}, {"xtol_g": 0}, {"max_g": math.nan}])
def test_bad_arguments(optimum, kw):
    with pytest.raises(ValueError):
        latch_threshold(optimum, 0.3, **kw)


@pytest.mark.core
def test_default_search_starts_from_the_1dof_threshold(design2):
    r = latch_threshold(design2, 0.3, criterion="first-stop")
    single = latch_threshold(design2, 0.3, model="1dof-single")
    assert r.guess_g == single.threshold_g < r.threshold_g < 1.004 * single.threshold_g
    assert r.simulations <= 3  # ~10 from a 100 g guess, 5 without the 1DOF slope
    assert all(a < 1000 for a, *_ in r.history)  # max_g is only simulated when nothing below latches


@pytest.mark.core
@pytest.mark.parametrize("name", ["design2", "table4.4"])
@pytest.mark.parametrize("mu", [0.3, 0.6])
def test_the_1dof_slope_predicts_the_2dof_margin(name, mu):
    """Below the threshold the remaining travel falls with amplitude at the 1DOF model's rate."""
    design = SensorDesign.named(name)
    t1, slope = _one_dof_start(design, mu, None, 0.01, 1000.0, DEFAULT_TOLERANCES, 0.0)
    r = latch_threshold(design, mu, criterion="first-stop")
    lo, hi = r.bracket
    assert r.simulations <= 3 and hi - lo <= 0.01
    fs = "first-stop"
    assert not simulate(design, lo, mu=mu, criterion=fs).latched and simulate(design, hi, mu=mu, criterion=fs).latched
    # the secant between the 1DOF threshold and the 2DOF bracket's low end (both stopped)
    m1 = simulate(design, t1, mu=mu, criterion=fs).latch_margin
    m_lo = simulate(design, lo, mu=mu, criterion=fs).latch_margin
    assert t1 < lo and m1 < m_lo < 0
    assert (m_lo - m1) / (lo - t1) == pytest.approx(slope, rel=0.01)


_SPEC = Path(__file__).resolve().parent.parent / "problems" / "friction-sensitivity.toml"


# not core: a dozen cold searches over all of Table 4.3, ~10-25 s
@settings(max_examples=12, deadline=None)
@given(u=st.lists(st.floats(0.0, 1.0), min_size=5, max_size=5), mu=st.sampled_from([0.3, 0.6]))
def test_the_default_search_brackets_the_threshold_anywhere_in_table_4_3(u, mu):
    """Whatever the slope hint says, the result is a true 0.01 g bracket (or an explicit no-latch)."""
    spec = load_problem(_SPEC)
    x = {name: lo + ui * (hi - lo) for name, lo, hi, ui in zip(spec.variables, spec.lower, spec.upper, u, strict=True)}
    design = SensorDesign.named("design2").replace(**x)
    r = latch_threshold(design, mu)
    if not r.latches:
        assert not simulate(design, 1000.0, mu=mu).latched
        return
    lo, hi = r.bracket
    assert 0 < hi - lo <= 0.01 and r.threshold_g == hi
    assert simulate(design, hi, mu=mu).latched and not simulate(design, lo, mu=mu).latched


@pytest.mark.core
def test_a_self_locking_friction_does_not_break_the_1dof_start():
    """Near mu ~ 1 the single-factor 1DOF force (divided by cos th - mu sin th) cannot be
    integrated; the search then starts at A.2.5's 100 g and says what simulate says at max_g."""
    from latchopt import SensorDesign, simulate

    d = SensorDesign.named("design2")
    for criterion in ("first-stop", "full"):
        r = latch_threshold(d, 0.99, criterion=criterion)
        assert r.latches == simulate(d, 1000.0, 0.99, criterion=criterion).latched
        assert r.guess_g == 100.0

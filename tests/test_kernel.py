"""Physics and numerics of the compiled kernel: Jacobian, closed forms, limits, convergence."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numba import njit
from scipy.optimize import brentq

from latchopt import SensorDesign, Tolerances, latch_threshold, sampled, simulate, step, triangle
from latchopt.model.compiled import unowned
from latchopt.model.dynamics import field as F
from latchopt.model.dynamics import kernel as K
from latchopt.model.dynamics.simulate import parameter_vector
from latchopt.model.pulses import PULSE_HALF_SINE, G, half_sine

pytestmark = pytest.mark.core


def _params(design, mu=0.3, accel_g=100.0):
    return parameter_vector(design.lumped(), accel_g * G, mu, half_sine(), "2dof", Tolerances(), 0.0, None,
                            "first-stop")


@settings(max_examples=60, deadline=None)
@given(
    dy=st.floats(-2e-6, 2e-6),
    dx=st.floats(-3e-6, 3e-6),
    theta_frac=st.floats(0.05, 0.95),
    sx=st.sampled_from([-1, 0, 1]),
    sy=st.sampled_from([-1, 0, 1]),
    mu=st.floats(0.0, 0.9),
)
def test_analytic_jacobian_matches_finite_differences(dy, dx, theta_frac, sx, sy, mu):
    """Every friction mode of latch (sx) and mass (sy: "full" slides back or sticks too)."""
    d = SensorDesign.named("design2")
    p = _params(d, mu)
    lp = d.lumped()
    # a contact configuration: point on the D = 2r circle, then perturbed
    p_ = theta_frac * (lp.ybar - lp.yc)
    q = math.sqrt((2 * lp.r) ** 2 - p_**2)
    s = np.array([lp.ybar - p_ + dy, 0.3, q - lp.r - lp.di + dx, 0.1])
    assume(abs(F.penetration(s[0], s[2], p)) > 1e-11)  # not straddling the delta = 0 kink
    args = ((PULSE_HALF_SINE, 5.9e-3, np.zeros(1), np.zeros(1)),)  # the pulse tuple
    jac = np.zeros((4, 4))
    ft = np.zeros(4)
    F.jacobian(1e-3, s, 1, 1, sx, sy, p, *args, jac, ft)
    f0 = np.zeros(4)
    fd = np.zeros((4, 4))
    for j in range(4):
        h = 1e-13 if j in (0, 2) else 1e-7
        sp, sm = s.copy(), s.copy()
        sp[j] += h
        sm[j] -= h
        fp, fm = np.zeros(4), np.zeros(4)
        F.rhs(1e-3, sp, 1, 1, sx, sy, p, *args, fp)
        F.rhs(1e-3, sm, 1, 1, sx, sy, p, *args, fm)
        fd[:, j] = (fp - fm) / (2 * h)
    F.rhs(1e-3, s, 1, 1, sx, sy, p, *args, f0)
    scale = np.abs(fd).max(axis=1, keepdims=True) + 1e-30
    assert np.allclose(jac / scale, fd / scale, atol=1e-5)
    # time derivative of the forcing
    fp, fm = np.zeros(4), np.zeros(4)
    F.rhs(1e-3 + 1e-8, s, 1, 1, sx, sy, p, *args, fp)
    F.rhs(1e-3 - 1e-8, s, 1, 1, sx, sy, p, *args, fm)
    assert ft[1] == pytest.approx((fp[1] - fm[1]) / 2e-8, rel=1e-5)


def _free_response(lp, amp, T):
    """Closed form of y'' + w^2 y = amp sin(pi t/T) (t <= T), free after; y(0) = y'(0) = 0."""
    w = math.sqrt(lp.k / lp.M)
    W = math.pi / T
    c = amp / (w * w - W * W)

    def y(t):
        if t <= T:
            return c * (math.sin(W * t) - W / w * math.sin(w * t))
        yT, vT = y(T), c * (W * math.cos(W * T) - W * math.cos(w * T))
        return yT * math.cos(w * (t - T)) + vT / w * math.sin(w * (t - T))

    return y


def test_pre_contact_phase_matches_closed_form(design2):
    lp = design2.lumped()
    r = simulate(design2, 120, 0.3)
    y = _free_response(lp, 120 * G, 5.9e-3)
    t_exact = brentq(lambda t: y(t) - lp.yc, 1e-4, 1.2e-3)
    assert r.contact_time == pytest.approx(t_exact, rel=1e-6)
    assert r.contact_time == pytest.approx(1.059e-3, abs=2e-6)  # thesis: 1.059 ms (Section 4.2)


def test_weak_latch_threshold_tends_to_the_bare_spring_mass_limit():
    # With a ~1000x softer latch the threshold is the amplitude at which the free
    # spring-mass response just reaches ybar (closed form, maximised over the window).
    d = SensorDesign.named("design2").replace(wl=0.8e-6)
    lp = d.lumped()
    T = 5.9e-3
    y = _free_response(lp, 1.0, T)
    ts = np.linspace(1e-5, T + 1 / lp.natural_frequency, 20001)
    peak = max(y(t) for t in ts)
    limit_g = lp.ybar / peak / G
    res = latch_threshold(d, 0.3, guess_g=limit_g)
    assert res.latches
    assert res.threshold_g == pytest.approx(limit_g, rel=3e-3)
    assert res.threshold_g >= limit_g - 0.01  # the latch can only resist


def test_no_pulse_no_motion(design2):
    r = simulate(design2, 0.0, 0.3, criterion="first-stop")
    assert r.outcome == "timed out" and r.end_travel == 0.0
    r = simulate(design2, 0.0, 0.3)
    assert r.outcome == "not latched" and r.end_travel == 0.0 and r.end_time == 5.9e-3


def test_outcome_flips_across_threshold_and_margin_sign(optimum):
    res = latch_threshold(optimum, 0.3)
    lo, hi = res.bracket
    below, above = simulate(optimum, lo, 0.3), simulate(optimum, hi, 0.3)
    assert not below.latched and above.latched
    assert below.latch_margin < 0 < above.latch_margin
    assert hi - lo <= 0.01


def test_threshold_rises_with_friction(design2):
    values = [latch_threshold(design2, mu).threshold_g for mu in (0.1, 0.3, 0.6)]
    assert values[0] < values[1] < values[2]


def test_viscous_damping_raises_threshold(optimum):
    base = latch_threshold(optimum, 0.3).threshold_g
    damped = latch_threshold(optimum, 0.3, damping=2e-5, guess_g=base).threshold_g
    assert damped > base + 0.5


def test_threshold_converged_in_tolerance(design2):
    """Tightening all tolerances 10x moves the Design 2 threshold by < 0.01 g."""
    # cold starts from a common guess, so the two searches probe different amplitudes
    ref = latch_threshold(design2, 0.3, guess_g=95.0)
    tight = latch_threshold(design2, 0.3, tolerances=Tolerances().scaled(0.1), guess_g=95.0)
    assert [a for a, *_ in ref.history] != [a for a, *_ in tight.history]
    assert abs(tight.threshold_g - ref.threshold_g) < 0.01


def test_one_dof_overpredicts_two_dof(design2):
    two = latch_threshold(design2, 0.3, criterion="first-stop").threshold_g
    one = latch_threshold(design2, 0.3, model="1dof", guess_g=two).threshold_g
    single = latch_threshold(design2, 0.3, model="1dof-single", guess_g=two).threshold_g
    assert one > 1.1 * two
    assert single == pytest.approx(two, rel=0.02)  # quasi-static limit of the 2DOF contact


def test_other_pulses(optimum):
    hs = latch_threshold(optimum, 0.3).threshold_g
    t = np.linspace(0, 5.9e-3, 2001)
    smp = latch_threshold(optimum, 0.3, pulse=sampled(t, 7 * np.sin(np.pi * t / 5.9e-3)), guess_g=hs).threshold_g
    assert smp == pytest.approx(hs, abs=0.05)
    stp = latch_threshold(optimum, 0.3, pulse=step(20e-3), guess_g=hs / 2).threshold_g
    tri = latch_threshold(optimum, 0.3, pulse=triangle(5.9e-3), guess_g=hs).threshold_g
    assert stp < hs < tri  # a step holds the peak longest, a triangle has the least impulse


def test_trajectory_covers_all_phases(design2):
    r = simulate(design2, 120, 0.1, trajectory=True)
    tr = r.trajectory
    assert list(tr.columns) == ["t", "y", "v", "x", "u", "F_N", "phase"]
    assert set(tr.phase) == {"pre-contact", "contact", "post-latch"}
    assert tr.t.is_monotonic_increasing
    assert (tr.F_N >= 0).all() and tr.F_N.max() == pytest.approx(r.peak_contact_force)
    assert tr[tr.phase == "post-latch"].y.min() > 140e-6


@pytest.mark.parametrize("bad", [{"accel_g": math.nan}, {"accel_g": -1}, {"mu": math.inf}, {"model": "3dof"}])
def test_simulate_rejects_bad_input(design2, bad):
    kw = {"accel_g": 100, "mu": 0.3} | bad
    with pytest.raises(ValueError):
        simulate(design2, **kw)


def test_stop_event_not_hidden_by_a_grazing_switch(design2):
    # Regression: a grazing contact switch at the start of the step in which v crosses 0
    # used to swallow the v = 0 event (found with a pulse 1 ulp longer than 5.9 ms).
    for duration in (5.9e-3, 5.9 * 1e-3):
        r = simulate(design2, 100.0, 0.3, pulse=half_sine(duration), criterion="first-stop")
        assert r.outcome == "stopped" and r.min_contact_velocity > -1e-3


def test_crossing_inside_the_stopping_step_latches():
    # Regression: the mass passed ybar by < 1 nm and turned back within one step, so both
    # step ends were below ybar; the stop was reported, with end travel beyond ybar.
    ga_best = SensorDesign.named("ga-best")
    r = simulate(ga_best, 100.39882531761127, 0.3, criterion="first-stop")
    assert r.latched and r.end_travel == pytest.approx(r.ybar, abs=1e-12)
    for a in np.linspace(100.380, 100.410, 7):
        r = simulate(ga_best, a, 0.3, criterion="first-stop")
        assert r.latched or r.end_travel < r.ybar  # a stopped mass never sits past ybar
        assert (r.latch_margin > 0) == r.latched


def test_the_kernel_refuses_strided_arrays():
    """It views its arrays by raw pointer (``compiled.unowned``), so a strided view must be an
    error, not garbage. Checked on a small compiled caller of ``unowned``, as the driver takes
    its inputs: called with a strided array, the driver itself would first compile a second
    copy of itself for that array layout (~15 s)."""

    @njit
    def second_of(a):
        return unowned(a, 0, a.shape[0])[1]

    p = _params(SensorDesign.named("design2"))
    strided = np.repeat(p, 2)[::2]
    assert np.array_equal(strided, p)
    assert second_of(p) == p[1]
    with pytest.raises(ValueError, match="C-contiguous"):
        second_of(strided)
    args = ((PULSE_HALF_SINE, 5.9e-3, np.zeros(1), np.zeros(1)), np.array([5.9e-3]), False)
    assert K.simulate_event(p, *args)[0][K.R_OUTCOME] in (K.OUT_LATCHED, K.OUT_STOPPED)


def test_step_size_underflow_is_a_reported_failure(design2):
    # A non-finite contact stiffness makes every trial step in contact fail, so the
    # controller shrinks the step until t + h == t: that must end the run with a reason,
    # not creep on with a substitute step until the step budget runs out.
    lp = dataclasses.replace(design2.lumped(), kaxial=math.nan)
    r = simulate(lp, 120, 0.3)
    assert r.outcome == "failed"
    assert r.failure.startswith("step size underflow at t = ")
    assert r.contact_time < r.end_time < r.contact_time + 1e-8  # right after contact starts
    assert r.end_travel == pytest.approx(lp.yc, rel=1e-6)  # end_* is the state it reached
    assert r.rejected_steps < 100
    # the kernel's own codes, with the field broken from the start (t = 0)
    p = _params(design2)
    p[F.P_AMP] = math.nan
    res, _ = K.simulate_event(p, (PULSE_HALF_SINE, 5.9e-3, np.zeros(1), np.zeros(1)), np.array([5.9e-3]), False)
    assert res[K.R_OUTCOME] == K.OUT_FAILED and res[K.R_FAILURE] == K.FAIL_STEP_UNDERFLOW
    assert res[K.R_T_END] == 0.0 and res[K.R_STEPS] == 0


def test_step_budget_failure_and_normal_runs_report_their_reason(design2):
    r = simulate(design2, 120, 0.3, tolerances=Tolerances(max_steps=100))
    assert r.outcome == "failed"
    assert r.failure.startswith("step budget exhausted after 101 steps")
    for accel_g in (0.0, 100.0, 120.0):  # timed out, stopped, latched
        r = simulate(design2, accel_g, 0.3)
        assert r.outcome != "failed" and r.failure == ""


def test_post_latch_phase_ending_before_the_latch_adds_no_step(design2):
    # The post-latch phase is already over when the mass latches: the trajectory ends at the
    # latch instead of taking a step past the requested end time.
    full = simulate(design2, 120, 0.3, trajectory=True)
    r = simulate(design2, 120, 0.3, trajectory=True, post_latch_time=1.2e-3)
    assert r.latched and r.end_time > 1.2e-3 and r.failure == ""
    assert r.trajectory.t.iloc[-1] == r.end_time
    assert r.steps == len(r.trajectory) - 1  # one row per accepted step after the start
    assert (r.trajectory.phase != "post-latch").all()
    assert r.end_time == full.end_time and r.steps < full.steps

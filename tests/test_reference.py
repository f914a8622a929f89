"""Compiled kernel vs the plain scipy solve_ivp transcriptions of the printed equations.

Two references (latchopt.model.dynamics.reference):
- "coulomb": scipy DOP853 with every contact and friction switch a located event and the
  Coulomb stick/slip decision at u = 0. 10-20 s per run on any Table 4.3 design, so all
  ten random designs are checked (CI runs a representative four, -m slow the rest).
- "sign": the MATLAB structure as printed, sign(u) and max(delta, 0) stepped across.
  Its stick phases are chatter; scipy needs ~10 s per run on the softest random latch,
  2 min on the next and from half an hour to well over an hour per run at kl ~ 5 N/m
  (random2), where rtol 1e-8 is not converged
  (test_printed_sign_reference_is_not_converged_on_a_stiff_latch). CI runs the softest
  random design and Table 4.4; -m slow adds the next.
"""

import numpy as np
import pytest

from latchopt import SensorDesign, latch_threshold, simulate
from latchopt.model.design import TABLE_4_3_BOUNDS
from latchopt.model.dynamics.reference import reference_simulate


def random_designs(n=10, seed=20101):
    rng = np.random.default_rng(seed)
    names = ["Lf", "Wf", "Hm", "wl", "ll"]
    out = []
    while len(out) < n:
        x = {k: rng.uniform(*TABLE_4_3_BOUNDS[k]) for k in names}
        d = SensorDesign(**x)
        r = latch_threshold(d, 0.3, max_g=400)
        if r.latches:  # designs beyond 400 g are valid but make the scipy runs needlessly long
            out.append((d, r.threshold_g))
    return sorted(out, key=lambda dt: dt[0].lumped().kl)  # softest latch first


DESIGNS = random_designs()


def _case(i):
    if i == "table4.4":
        d = SensorDesign.named("table4.4")
        return d, latch_threshold(d, 0.3).threshold_g
    return DESIGNS[i]


def _check_agreement(design, threshold, friction):
    below = reference_simulate(design, threshold - 0.05, 0.3, rtol=1e-8, friction=friction)
    above = reference_simulate(design, threshold + 0.05, 0.3, rtol=1e-8, friction=friction)
    assert not below.latched, "scipy latches 0.05 g below the kernel threshold"
    assert above.latched, "scipy does not latch 0.05 g above the kernel threshold"
    # event times where they are well conditioned: 0.05 g above threshold the mass crawls
    # through ybar and its latch time is ill-conditioned, so compare at 1.1 x threshold
    clear = reference_simulate(design, 1.1 * threshold, 0.3, rtol=1e-8, friction=friction)
    ours = simulate(design, 1.1 * threshold, 0.3)
    assert ours.contact_time == pytest.approx(clear.contact_time, rel=1e-6)
    assert ours.latch_time == pytest.approx(clear.end_time, rel=1e-3)


# CI: the softest and the stiffest random latch, random2 (where the printed reference is not
# converged at rtol 1e-8) and the Table 4.4 optimum; -m slow: the other seven.
IN_CI = {0, 2, 9}
COULOMB_CASES = [pytest.param(i, id=f"random{i}", marks=() if i in IN_CI else pytest.mark.slow)
                 for i in range(len(DESIGNS))] + ["table4.4"]


@pytest.mark.parametrize("i", COULOMB_CASES)
def test_kernel_agrees_with_coulomb_reference(i):
    _check_agreement(*_case(i), friction="coulomb")


@pytest.mark.parametrize("i", COULOMB_CASES)
def test_remaining_travel_agrees_with_coulomb_reference(i):
    # A continuous check of the whole contact phase: where the mass stops 1 g below the
    # threshold (1-8 um short of ybar). Measured with the kernel's default tolerances:
    # within 3e-6 on the soft latches, up to 1.1e-3 on the stiff ones (within 3e-4 with
    # the kernel's tolerances 100x tighter, so the difference is the kernel's own error).
    design, threshold = _case(i)
    ybar = design.lumped().ybar
    ref = reference_simulate(design, threshold - 1.0, 0.3, rtol=1e-8, friction="coulomb")
    ours = simulate(design, threshold - 1.0, 0.3)
    assert ref.outcome == ours.outcome == "stopped"
    assert ybar - ours.end_travel == pytest.approx(ybar - ref.end_travel, rel=3e-3)


@pytest.mark.parametrize("i", [pytest.param(0, id="random0"), pytest.param(1, id="random1", marks=pytest.mark.slow),
                               "table4.4"])
def test_kernel_agrees_with_printed_sign_reference(i):
    _check_agreement(*_case(i), friction="sign")


@pytest.mark.slow
def test_printed_sign_reference_is_not_converged_on_a_stiff_latch():
    """random2 (kl 4.8 N/m): the chattering sign(u) at rtol 1e-8 overshoots the Coulomb limit.

    Recorded so the reason random2 is not among the sign-reference cases stays checkable.
    """
    design, threshold = DESIGNS[2]
    sign = reference_simulate(design, threshold - 0.05, 0.3, rtol=1e-8, friction="sign")
    coulomb = reference_simulate(design, threshold - 0.05, 0.3, rtol=1e-8, friction="coulomb")
    assert sign.latched and not coulomb.latched


def test_coulomb_reference_rejects_unknown_friction_model():
    with pytest.raises(ValueError, match="friction must be"):
        reference_simulate(SensorDesign.named("design2"), 100, 0.3, friction="tanh")

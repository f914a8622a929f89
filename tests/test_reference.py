"""Compiled kernel vs the plain scipy solve_ivp transcriptions of the printed equations.

Every comparison here has cases in the ``slow`` tier (CI runs it after the default tier) and
the rest in ``hours`` (by hand; see _tiered): the scipy runs take 10 s to minutes each, where
the kernel takes milliseconds. The designs and
thresholds they share are session fixtures, drawn on first use, not at import.

Two references (latchopt.model.dynamics.reference):
- "coulomb": scipy DOP853 with every contact and friction switch a located event and the
  Coulomb stick/slip decision at u = 0. 10-20 s per run on any Table 4.3 design, so all
  ten random designs are checked.
- "sign": the MATLAB structure as printed, sign(u) and max(delta, 0) stepped across.
  Its stick phases are chatter; scipy needs ~10 s per run on the softest random latch,
  2 min on the next and from half an hour to well over an hour per run at kl ~ 5 N/m
  (random2), where rtol 1e-8 is not converged
  (test_printed_sign_reference_is_not_converged_on_a_stiff_latch, marked ``hours``: beyond
  CI's budget, run by hand with -m hours). The sign cases are the softest two random
  designs and Table 4.4.
Both follow A.2.5's first-stop rule, so the kernel is asked for criterion="first-stop" here.

The "full" criterion (the whole shock event: mass reversal and stick-slip, separation,
renewed contact, until latched or proven not to latch) is checked against the coulomb
reference with criterion="full", where the mass's switches are located events too:
Design 2 at 5.9 ms and at 20 ms (where the mass sticks on the latch and is pushed on
later), and three random designs.
"""

import numpy as np
import pytest

from latchopt import SensorDesign, latch_threshold, simulate
from latchopt.model.design import TABLE_4_3_BOUNDS
from latchopt.model.dynamics.reference import reference_simulate
from latchopt.model.pulses import half_sine


def random_designs(n=10, seed=20101):
    rng = np.random.default_rng(seed)
    names = ["Lf", "Wf", "Hm", "wl", "ll"]
    out = []
    while len(out) < n:
        x = {k: rng.uniform(*TABLE_4_3_BOUNDS[k]) for k in names}
        d = SensorDesign(**x)
        r = latch_threshold(d, 0.3, max_g=400, criterion="first-stop")
        if r.latches:  # designs beyond 400 g are valid but make the scipy runs needlessly long
            out.append((d, r.threshold_g))
    return sorted(out, key=lambda dt: dt[0].lumped().kl)  # softest latch first


#: how many random designs are drawn (the parametrisations below need it before the draw)
N_RANDOM = 10


@pytest.fixture(scope="session")
def drawn():
    """The ten random designs with their kernel thresholds, drawn once per session (not at
    import: the draw runs a threshold search per candidate)."""
    designs = random_designs(N_RANDOM)
    assert len(designs) == N_RANDOM
    return designs


def _case(request, i):
    """(design, kernel threshold) of a case: a random design or the Table 4.4 optimum."""
    if i == "table4.4":
        return SensorDesign.named("table4.4"), request.getfixturevalue("optimum_threshold")
    return request.getfixturevalue("drawn")[i]


def _check_agreement(design, threshold, friction):
    below = reference_simulate(design, threshold - 0.05, 0.3, rtol=1e-8, friction=friction)
    above = reference_simulate(design, threshold + 0.05, 0.3, rtol=1e-8, friction=friction)
    assert not below.latched, "scipy latches 0.05 g below the kernel threshold"
    assert above.latched, "scipy does not latch 0.05 g above the kernel threshold"
    # event times where they are well conditioned: 0.05 g above threshold the mass crawls
    # through ybar and its latch time is ill-conditioned, so compare at 1.1 x threshold
    clear = reference_simulate(design, 1.1 * threshold, 0.3, rtol=1e-8, friction=friction)
    ours = simulate(design, 1.1 * threshold, 0.3, criterion="first-stop")
    assert ours.contact_time == pytest.approx(clear.contact_time, rel=1e-6)
    assert ours.latch_time == pytest.approx(clear.end_time, rel=1e-3)


#: CI's slow tier holds the cases below, chosen so that each comparison keeps its hardest
#: representative within CI's budget: the Table 4.4 optimum in every comparison, the stiffest
#: latch (random2, kl 4.8 N/m) against the Coulomb reference, the softest (random0) in the
#: travel check, the full criterion's threshold at 5.9 ms and its two 20 ms outcomes (latched
#: where first-stop says stopped; not latched with the same proof). scipy at rtol 1e-8 takes
#: 0.5-4 min a case on a 2-core machine (measured, -m slow --durations=0: design2-20ms full
#: threshold 225 s, random0 full 116 s, random0 sign 107 s). The others are in the hours tier,
#: run by hand (pytest -m hours), all of them before a change of the kernel's physics lands.
def _tiered(cases, in_ci):
    return [pytest.param(c, id=c if isinstance(c, str) else f"random{c}",
                         marks=pytest.mark.slow if c in in_ci else pytest.mark.hours) for c in cases]


COULOMB_CASES = [*range(N_RANDOM), "table4.4"]


@pytest.mark.parametrize("i", _tiered(COULOMB_CASES, (2, "table4.4")))
def test_kernel_agrees_with_coulomb_reference(request, i):
    _check_agreement(*_case(request, i), friction="coulomb")


@pytest.mark.parametrize("i", _tiered(COULOMB_CASES, (0, 2, "table4.4")))
def test_remaining_travel_agrees_with_coulomb_reference(request, i):
    # A continuous check of the whole contact phase: where the mass stops 1 g below the
    # threshold (1-8 um short of ybar). Measured with the kernel's default tolerances:
    # within 3e-6 on the soft latches, up to 1.1e-3 on the stiff ones (within 3e-4 with
    # the kernel's tolerances 100x tighter, so the difference is the kernel's own error).
    design, threshold = _case(request, i)
    ybar = design.lumped().ybar
    ref = reference_simulate(design, threshold - 1.0, 0.3, rtol=1e-8, friction="coulomb")
    ours = simulate(design, threshold - 1.0, 0.3, criterion="first-stop")
    assert ref.outcome == ours.outcome == "stopped"
    assert ybar - ours.end_travel == pytest.approx(ybar - ref.end_travel, rel=3e-3)


@pytest.mark.parametrize("i", _tiered([0, 1, "table4.4"], ("table4.4",)))
def test_kernel_agrees_with_printed_sign_reference(request, i):
    _check_agreement(*_case(request, i), friction="sign")


@pytest.mark.hours  # the printed sign() on random2: from half an hour to well over an hour
def test_printed_sign_reference_is_not_converged_on_a_stiff_latch(drawn):
    """random2 (kl 4.8 N/m): the printed sign() at rtol 1e-8 latches below the Coulomb limit.

    (On the kl = 25 N/m design of docs/criterion.md the cause is the mass' sign(v) at the
    terminal stop; here it is not established which sign() is at fault.)

    Recorded so the reason random2 is not among the sign-reference cases stays checkable.
    """
    design, threshold = drawn[2]
    sign = reference_simulate(design, threshold - 0.05, 0.3, rtol=1e-8, friction="sign")
    coulomb = reference_simulate(design, threshold - 0.05, 0.3, rtol=1e-8, friction="coulomb")
    assert sign.latched and not coulomb.latched


@pytest.mark.core
def test_coulomb_reference_rejects_unknown_friction_model():
    with pytest.raises(ValueError, match="friction must be"):
        reference_simulate(SensorDesign.named("design2"), 100, 0.3, friction="tanh")


# ---- criterion "full": the whole shock event ------------------------------------------------
# The reference integrates the mass's reversal and stick-slip as located events too and ends
# a run only latched or on a proof that it cannot latch (reference.py, _full_event).
FULL = {"rtol": 1e-8, "friction": "coulomb", "criterion": "full"}
#: the reference's proofs, named as the kernel's reasons (simulate.SimulationResult.reason)
_SAME_PROOF = {"no further contact": "cannot reach the latch again", "energy below ybar": "energy is below",
               "jammed": "stuck in contact"}


@pytest.fixture(scope="session")
def drawn_three():
    """The first three designs of the fixed-seed draw (seed 20101, as ``drawn``), softest latch first."""
    return random_designs(3)


def _full_case(request, case):
    """(design, pulse duration) of a full-criterion case."""
    if case.startswith("design2"):
        return SensorDesign.named("design2"), {"design2-5.9ms": 5.9e-3, "design2-20ms": 20e-3}[case]
    return request.getfixturevalue("drawn_three")[int(case.removeprefix("random"))][0], 5.9e-3


FULL_CASES = ["design2-5.9ms", "design2-20ms", "random0", "random1", "random2"]


@pytest.mark.parametrize("case", _tiered(FULL_CASES, ("design2-5.9ms",)))
def test_full_threshold_agrees_with_reference(request, case):
    """The kernel's full-criterion threshold (mu 0.3) brackets the reference's within +-0.05 g.

    Measured: the reference's own threshold, bracketed to 0.003 g by bisection at rtol 1e-8
    (the bracket ends unchanged at rtol 1e-9 for design2-5.9ms and random2), against the
    kernel's found to 1e-4 g (xtol_g=1e-4, default tolerances):
    design2-5.9ms 104.2808-104.2839 g vs 104.2831; design2-20ms 111.2928-111.2959 vs
    111.2958; random0 18.7700-18.7731 vs 18.7719; random1 282.8596-282.8627 vs 282.8603;
    random2 309.6349-309.6380 vs 309.6388 (309.6378 with the kernel's tolerances 10x
    tighter). At 20 ms the mass sticks on the latch during the pulse and is pushed on later;
    on random1 and random2 the run just below the threshold ends with mass and latch jammed
    at the pulse end, so the release of the stuck mass near the pulse peak decides it.
    """
    design, duration = _full_case(request, case)
    pulse = half_sine(duration)
    threshold = latch_threshold(design, 0.3, pulse=pulse, criterion="full").threshold_g
    below = reference_simulate(design, threshold - 0.05, 0.3, pulse=pulse, **FULL)
    above = reference_simulate(design, threshold + 0.05, 0.3, pulse=pulse, **FULL)
    assert below.outcome == "not latched", f"scipy {below.outcome} 0.05 g below the kernel threshold {threshold} g"
    assert above.latched, f"scipy {above.outcome} ({above.reason}) 0.05 g above the kernel threshold {threshold} g"


@pytest.mark.slow
@pytest.mark.parametrize(("accel_g", "latched"), [(200, True), (100, False)])
def test_full_outcome_agrees_with_reference(accel_g, latched):
    """Design 2, 20 ms pulse: 200 g latches (the first-stop rule says stopped: the mass stops
    on the latch and the pulse pushes it on later), 100 g does not; event times and the
    proof of not latching agree."""
    design, pulse = SensorDesign.named("design2"), half_sine(20e-3)
    ref = reference_simulate(design, accel_g, 0.3, pulse=pulse, **FULL)
    ours = simulate(design, accel_g, 0.3, pulse=pulse, criterion="full")
    assert ref.latched == ours.latched == latched
    assert ours.contact_time == pytest.approx(ref.contact_time, rel=1e-8)
    if latched:
        assert ours.latch_time == pytest.approx(ref.end_time, rel=1e-3)
        assert simulate(design, accel_g, 0.3, pulse=pulse, criterion="first-stop").outcome == "stopped"
    else:
        assert ref.outcome == ours.outcome == "not latched"
        assert _SAME_PROOF[ref.reason] in ours.reason
        assert ours.end_time == ref.end_time == pulse.duration  # both prove it at the pulse end


@pytest.mark.core
def test_full_reference_needs_coulomb_friction():
    design = SensorDesign.named("design2")
    with pytest.raises(ValueError, match="needs friction='coulomb'"):
        reference_simulate(design, 100, 0.3, criterion="full")
    with pytest.raises(ValueError, match="criterion must be"):
        reference_simulate(design, 100, 0.3, friction="coulomb", criterion="last-stop")

"""Compiled kernel vs the plain scipy solve_ivp transcription of the printed equations."""

import numpy as np
import pytest

from latchopt import SensorDesign, latch_threshold, simulate
from latchopt.design import TABLE_4_3_BOUNDS
from latchopt.dynamics.reference import reference_simulate


def random_designs(n=10, seed=20101):
    rng = np.random.default_rng(seed)
    names = ["Lf", "Wf", "Hm", "wl", "ll"]
    out = []
    while len(out) < n:
        x = {k: rng.uniform(*TABLE_4_3_BOUNDS[k]) for k in names}
        d = SensorDesign(**x)
        r = latch_threshold(d, 0.3, max_g=400)
        if r.latches:  # designs beyond 400 g are valid but make the scipy run needlessly long
            out.append((d, r.threshold_g))
    # stiff latches make scipy take minutes per run: CI checks the two softest, -m slow all ten
    return sorted(out, key=lambda dt: dt[0].lumped().kl)


DESIGNS = random_designs()
# scipy needs ~10 s per run on the softest random latch, 2 min on the next, 12 min at kl ~ 5 N/m:
# CI runs the softest random design and the Table 4.4 optimum; -m slow runs all ten.
CASES = [pytest.param(i, id=f"random{i}", marks=() if i < 1 else pytest.mark.slow) for i in range(len(DESIGNS))]


def _case(i):
    if i == "table4.4":
        d = SensorDesign.named("table4.4")
        return d, latch_threshold(d, 0.3).threshold_g
    return DESIGNS[i]


@pytest.mark.parametrize("i", CASES + ["table4.4"])
def test_kernel_agrees_with_scipy_reference(i):
    design, threshold = _case(i)
    below = reference_simulate(design, threshold - 0.05, 0.3, rtol=1e-8)
    above = reference_simulate(design, threshold + 0.05, 0.3, rtol=1e-8)
    assert not below.latched, "scipy latches 0.05 g below the kernel threshold"
    assert above.latched, "scipy does not latch 0.05 g above the kernel threshold"
    # event times where they are well conditioned: 0.05 g above threshold the mass crawls
    # through ybar and its latch time is ill-conditioned, so compare at 1.1 x threshold
    clear = reference_simulate(design, 1.1 * threshold, 0.3, rtol=1e-8)
    ours = simulate(design, 1.1 * threshold, 0.3)
    assert ours.contact_time == pytest.approx(clear.contact_time, rel=1e-6)
    assert ours.latch_time == pytest.approx(clear.end_time, rel=1e-3)

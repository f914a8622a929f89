"""Fidelity report: the thesis numbers of MODEL.md, with the tolerances stated there.

Every value is computed by the committed model at default tolerances; docs/fidelity.md
tabulates the same rows (regenerate with ``python docs/make_fidelity.py``).
"""

import pytest

from latchopt import SensorDesign, friction_sensitivity, latch_threshold, simulate
from latchopt.model.design import LumpedParameters
from latchopt.model.pulses import half_sine

#: its module fixture (`design2_thresholds`, four threshold searches) is built once: all its tests on one xdist worker
pytestmark = pytest.mark.xdist_group("fidelity")


def fig46_case() -> LumpedParameters:
    """A.2.3 case of Fig 4.6: M = 2.65e-7, m = 5.64e-11, kl = 4.44 (E = 169 GPa), k = 1.324.

    The listing says k = 0.887, but the quoted 1.059 ms contact time needs k = 1.324.
    """
    base = SensorDesign.named("design2").lumped()
    return LumpedParameters(M=2.65e-7, k=1.324, m=5.64e-11, kl=4.44, kaxial=169e9 * 8e-6 * 20e-6 / 460e-6,
                            kc=base.kc, r=base.r, di=base.di, ybar=base.ybar, yc=base.yc)


@pytest.fixture(scope="module")
def design2_thresholds(design2):
    out = {}
    guess = 89.0
    for mu in (0.1, 0.3, 0.6, 0.8):
        out[mu] = latch_threshold(design2, mu, guess_g=guess, criterion="first-stop").threshold_g
        guess = out[mu]
    return out


def test_design2_thresholds_fig_4_19(design2_thresholds):
    assert design2_thresholds[0.1] == pytest.approx(89, abs=1.5)
    assert design2_thresholds[0.8] == pytest.approx(183, abs=1.5)
    # Section 4.6 quotes S ~ 0.3 for Design 2 (a round figure); we get 0.35, see docs/fidelity.md.
    assert design2_thresholds[0.1] < design2_thresholds[0.3] < design2_thresholds[0.6] < design2_thresholds[0.8]


def test_table_4_4_optimum(optimum):
    t3 = latch_threshold(optimum, 0.3, criterion="first-stop").threshold_g
    t6 = latch_threshold(optimum, 0.6, guess_g=t3, criterion="first-stop").threshold_g
    assert t3 == pytest.approx(98.0, abs=1.0)
    assert t6 == pytest.approx(98.6, abs=1.0)
    assert 0.004 <= friction_sensitivity(t3, t6) <= 0.008


def test_table_4_4_flat_over_friction_fig_4_26(optimum):
    lo = latch_threshold(optimum, 0.1, criterion="first-stop").threshold_g
    hi = latch_threshold(optimum, 0.8, guess_g=lo, criterion="first-stop").threshold_g
    assert lo == pytest.approx(98.2, abs=1.0)
    assert hi == pytest.approx(99.8, abs=1.0)
    assert hi / lo - 1 < 0.02  # "changes by less than 2 %"


def test_ga_best_sensitivity():
    d = SensorDesign.named("ga-best")
    t3 = latch_threshold(d, 0.3, criterion="first-stop").threshold_g
    t6 = latch_threshold(d, 0.6, guess_g=1.2 * t3, criterion="first-stop").threshold_g
    assert friction_sensitivity(t3, t6) == pytest.approx(0.19, abs=0.02)


def test_fig_4_6_event_timing_and_bounce():
    lp = fig46_case()
    r = simulate(lp, 120, 0.1, pulse=half_sine(5.9e-3), criterion="first-stop")
    assert r.latched
    assert 1.05e-3 <= r.contact_time <= 1.1e-3  # "initial contact at 1.059 ms"
    assert r.latch_time == pytest.approx(1.4e-3, abs=0.05e-3)  # "at 1.4 ms ... past the latch"
    assert 0.3e-6 <= r.max_bounce <= 0.6e-6  # "bounce of up to 0.4 um", converging to ~0.5 um
    assert r.peak_contact_force == pytest.approx(2.5e-3, rel=0.2)  # Fig 4.8: ~2.5 mN
    assert lp.latch_frequency == pytest.approx(44.7e3, rel=0.01)  # Table 4.1
    assert r.contact_losses > 100  # the latch rattles: hundreds of losses of contact


def test_one_dof_above_two_dof_fig_4_13(design2):
    """Direction of Fig 4.13 holds; the size does not (see docs/fidelity.md)."""
    for mu in (0.1, 0.3, 0.6):
        two = latch_threshold(design2, mu, criterion="first-stop").threshold_g
        one = latch_threshold(design2, mu, model="1dof", guess_g=1.3 * two, criterion="first-stop").threshold_g
        assert 1.1 < one / two < 2.0


def test_parametric_trends_fig_4_14_to_4_18(design2):
    """mu = 0.3: threshold falls with Hm, Lf, ll and rises with Wf, wl."""
    base = latch_threshold(design2, 0.3, criterion="first-stop").threshold_g

    def t(**kw):
        return latch_threshold(design2.replace(**kw), 0.3, guess_g=base, criterion="first-stop").threshold_g

    assert t(Hm=2.4e-3) < base
    assert t(Lf=1.7e-3) < base
    assert t(ll=540e-6) < base
    assert t(Wf=13e-6) > base
    assert t(wl=9e-6) > base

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


#: the Section 5.2 high-speed video cases (inputs recovered from 3.1.2, 5.2 and the A.2.5 comments
#: "27.5g for hs video", "7.52ms for hs video", "103.72 for hs video"): the fabricated design at
#: the 1 um narrowing of Section 5.1, mu 0.1 (the 5.2 fit), the mass damping ratio of Table 3.2.
#: ``thesis`` holds what the text reports (ms): D1 "contact is made after about 1.8 ms and the
#: device is latched after about 2.6 ms" (time zero matched to the model); D2 "first contact and
#: latching both occur sometime between 0.75 and 1 ms, and electrical closure ... around 1.3 ms
#: ... finally closes for good at 2.9 ms" (frame-synchronised)
VIDEO_CASES = {
    "Design 1": dict(design="design1", accel_g=27.5, duration=7.52e-3, zeta=0.102,
                     thesis={"contact": 1.8, "latch": 2.6}),
    "Design 2": dict(design="design2", accel_g=103.72, duration=2.2e-3, zeta=0.045,
                     thesis={"contact": (0.75, 1.0), "latch": (0.75, 1.0), "first_closure": 1.3, "closure": 2.9}),
}
VIDEO_BIAS = 1e-6
VIDEO_MU = 0.1
#: the frame interval of the 4261 frames/s videos (Section 3.1.2: "0.235 ms"; Fig 5.2's stamps)
VIDEO_FRAME = 1 / 4261


def video_case(name: str, damped: bool = True):
    """closure_timing of a Section 5.2 video case (with its Table 3.2 damping unless ``damped`` is False)."""
    from latchopt.model.closure import closure_timing, damping_from_ratio

    case = VIDEO_CASES[name]
    design = SensorDesign.named(case["design"]).replace(etch_bias=VIDEO_BIAS)
    c = damping_from_ratio(design, case["zeta"]) if damped else 0.0
    return closure_timing(design, case["accel_g"], VIDEO_MU, pulse=half_sine(case["duration"]), damping=c)


@pytest.mark.parametrize("name, pinned", [
    # model event times (ms) of the committed code: first contact, latch, first closure, closure (100 us)
    ("Design 1", (1.9366, 2.7400, 6.5673, 11.982)),
    ("Design 2", (0.7781, 0.9531, 1.1146, 4.6364)),
])
def test_section_5_2_video_event_times_are_pinned(name, pinned):
    """The Section 5.2 regression: the event times of both video cases (docs/fidelity.md)."""
    c = video_case(name)
    got = tuple(t * 1e3 for t in (c.first_contact_time, c.latch_time, c.first_closure_time, c.closure_time))
    assert got == pytest.approx(pinned, rel=2e-3)
    thesis = VIDEO_CASES[name]["thesis"]
    if name == "Design 2":  # frame-synchronised: both events inside the thesis' window
        lo, hi = thesis["contact"]
        assert lo < got[0] < got[1] < hi
        assert got[2] < thesis["first_closure"] < thesis["closure"] < got[3]  # see docs/fidelity.md
    else:  # time zero was matched to the thesis' model: within two frames of its "about" times
        assert abs(got[0] - thesis["contact"]) < 2 * VIDEO_FRAME * 1e3
        assert abs(got[1] - thesis["latch"]) < 2 * VIDEO_FRAME * 1e3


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

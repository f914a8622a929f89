"""The single-factor 1DOF model's "full" event (latchopt/model/dynamics/one_dof_full.py) and the
"matched" threshold search it guides (latchopt/model/threshold.py).

Checks: a closed form (step pulse without friction: the energy condition), the slow-pulse limit
(the quasi-static threshold), convergence in the tolerances, an independent scipy transcription
(reference.reference_one_dof_full), the gap to the 2DOF "full" threshold, and the matched
search's thresholds against the archived full-criterion front.
"""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import minimize_scalar

from latchopt import SensorDesign, latch_threshold, simulate
from latchopt.model.dynamics import one_dof_full as O
from latchopt.model.dynamics.reference import reference_one_dof_full
from latchopt.model.dynamics.simulate import DEFAULT_TOLERANCES, parameter_vector
from latchopt.model.pulses import G, half_sine, step
from latchopt.model.threshold import quasi_static_threshold

pytestmark = pytest.mark.core

ROOT = Path(__file__).resolve().parents[1]


def one_dof_threshold(design, mu, pulse=None, xtol_g=1e-5):
    return latch_threshold(design, mu, pulse=pulse, model="1dof-single", criterion="full", xtol_g=xtol_g)


def test_step_pulse_without_friction_latches_at_the_energy_condition(design2):
    """mu = 0, a long step: no friction, so the mass reaches ybar iff the work M A y beats the
    stored energy k y^2/2 + kl x(y)^2 (two latches) at every y on the way; else it turns back
    and oscillates under the constant force without ever getting further."""
    lp = design2.lumped()

    def stored(y):
        sn = (lp.ybar - y) / (2 * lp.r)
        x = 2 * lp.r * math.sqrt(1 - sn * sn) - lp.r - lp.di
        return 0.5 * lp.k * y * y + (lp.kl * x * x if y > lp.yc else 0.0)

    # the needed acceleration max_y stored(y) / (M y): a kink at yc, smooth beyond it
    res = minimize_scalar(lambda y: -stored(y) / (lp.M * y), bounds=(lp.yc, lp.ybar), method="bounded",
                          options={"xatol": 1e-16})
    closed = max(-res.fun, stored(lp.ybar) / (lp.M * lp.ybar)) / G
    t = one_dof_threshold(design2, 0.0, pulse=step(20e-3))
    assert t.threshold_g == pytest.approx(closed, rel=1e-5)


@pytest.mark.parametrize("mu", [0.3, 0.6])
def test_a_slow_pulse_latches_at_the_quasi_static_threshold(design2, mu):
    """A half-sine 400x the suspension period pushes the mass through the latch quasi-statically."""
    qs = quasi_static_threshold(design2, mu)
    t = one_dof_threshold(design2, mu, pulse=half_sine(0.4))
    assert t.threshold_g == pytest.approx(qs, rel=2e-3)


def test_ten_times_tighter_moves_the_threshold_by_less_than_1e_5(design2):
    lp = design2.lumped()
    pulse = half_sine()

    def latched(a, scale):
        p = parameter_vector(lp, a * G, 0.3, pulse, "1dof-single", DEFAULT_TOLERANCES, 0.0, None, "full")
        res = O.simulate_one_dof_full(p, (pulse.code, pulse.duration, pulse.times, pulse.shape),
                                      pulse.breakpoints(), O.RTOL * scale, O.ATOL_POSITION * scale,
                                      O.ATOL_VELOCITY * scale, O.MAX_STEP_FRACTION * pulse.duration,
                                      pulse.duration + O.END_PERIODS / lp.natural_frequency,
                                      DEFAULT_TOLERANCES.max_steps, O.MAX_STEP_PERIODS / lp.natural_frequency)
        return res[O.R1_OUTCOME] == O.OUT1_LATCHED

    def threshold(scale):
        lo, hi = 100.0, 110.0
        while hi - lo > 1e-6:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if latched(mid, scale) else (mid, hi)
        return hi

    assert threshold(0.1) == pytest.approx(threshold(1.0), rel=1e-5)


@pytest.mark.parametrize("name, mu, kind, duration", [
    ("design2", 0.3, "half-sine", 5.9e-3), ("design2", 0.6, "half-sine", 20e-3), ("table4.4", 0.3, "half-sine", 5.9e-3),
    ("table4.4", 0.6, "half-sine", 20e-3), ("design2", 0.6, "step", 5.9e-3), ("design1", 0.6, "step", 20e-3),
    ("design1", 0.5, "triangle", 5.9e-3)])
def test_the_compiled_event_agrees_with_the_scipy_transcription(name, mu, kind, duration):
    from latchopt.model.pulses import PULSE_SHAPES

    design = SensorDesign.named(name)
    pulse = PULSE_SHAPES[kind](duration)
    t = one_dof_threshold(design, mu, pulse=pulse)
    # the transcription decides both sides of the compiled threshold alike, 1e-4 of it away
    assert reference_one_dof_full(design, t.threshold_g * (1 + 1e-4), mu, pulse=pulse).latched
    assert not reference_one_dof_full(design, t.threshold_g * (1 - 1e-4), mu, pulse=pulse).latched
    a = 1.05 * t.threshold_g
    ref = reference_one_dof_full(design, a, mu, pulse=pulse)
    fast = simulate(design, a, mu, pulse=pulse, model="1dof-single", criterion="full")
    assert fast.latched and fast.end_time == pytest.approx(ref.end_time, rel=1e-5)
    quiet = simulate(design, 0.5 * t.threshold_g, mu, pulse=pulse, model="1dof-single", criterion="full")
    assert quiet.outcome == "not latched"
    assert quiet.reason == "after the pulse the energy is below the spring energy at ybar"


@pytest.mark.parametrize("name, mu", [("design2", 0.3), ("design2", 0.6), ("table4.4", 0.3)])
def test_the_1dof_full_threshold_lies_just_below_the_2dof_one(name, mu):
    """The documented bound (docs/criterion.md): 0-0.31 % below on the sampled box, here < 0.5 %."""
    design = SensorDesign.named(name)
    t1 = one_dof_threshold(design, mu).threshold_g
    t2 = latch_threshold(design, mu, criterion="full").threshold_g
    assert t2 * (1 - 5e-3) < t1 < t2 * (1 + 1e-4)


def test_bad_model_criterion_method_combinations_are_refused(design2):
    with pytest.raises(ValueError, match="needs the 2dof or the 1dof-single model"):
        simulate(design2, 100, 0.3, model="1dof", criterion="full")
    with pytest.raises(ValueError, match="records no trajectory"):
        simulate(design2, 100, 0.3, model="1dof-single", criterion="full", trajectory=True)
    with pytest.raises(ValueError, match="method 'matched' searches the 2dof criterion 'full'"):
        latch_threshold(design2, 0.3, criterion="first-stop", method="matched")
    with pytest.raises(ValueError, match="method 'matched' searches the 2dof criterion 'full'"):
        latch_threshold(design2, 0.3, model="1dof-single", criterion="full", method="matched")


def _valid(design, mu, pulse, r):
    """The bracket of r: latched at its top, not at its bottom, at most 0.01 g apart."""
    lo, hi = r.bracket
    assert hi - lo <= 0.01 + 1e-12
    return (simulate(design, hi, mu, pulse=pulse, criterion="full").latched
            and not simulate(design, lo, mu, pulse=pulse, criterion="full").latched)


@pytest.mark.parametrize("duration", [5.9e-3, 20e-3])
def test_matched_finds_a_valid_threshold_of_design2(design2, duration):
    pulse = half_sine(duration)
    m = latch_threshold(design2, 0.3, pulse=pulse, method="matched")
    ref = latch_threshold(design2, 0.3, pulse=pulse)
    assert m.method == "matched" and m.criterion == "full"
    assert _valid(design2, 0.3, pulse, m)
    assert abs(m.threshold_g - ref.threshold_g) <= 0.01


def test_the_archived_full_front_holds_under_both_searches():
    """Three designs of runs/nsga2-footprint (searched with "matched"), both mu: each
    archived T latches at T + 0.01 g and not at T - 0.01 g, and "margin" and "matched" find it
    again within 0.01 g."""
    table = pd.read_parquet(ROOT / "runs" / "nsga2-footprint" / "result.parquet")
    base = SensorDesign.named("design2")
    for _, row in table.iloc[[0, len(table) // 2, len(table) - 1]].iterrows():
        design = base.replace(**{k: float(row[k]) for k in ("Lf", "Wf", "Hm", "wl", "ll")})
        for mu in (0.3, 0.6):
            archived = float(row[f"threshold_g_mu{mu}"])
            assert simulate(design, archived + 0.01, mu, criterion="full").latched
            assert not simulate(design, archived - 0.01, mu, criterion="full").latched
            for method in ("margin", "matched"):
                r = latch_threshold(design, mu, method=method)
                assert abs(r.threshold_g - archived) <= 0.01
                assert _valid(design, mu, half_sine(), r)


def test_matched_hands_over_when_the_slaved_latch_self_locks(design2):
    """Past mu = cot th at first contact the 1DOF force has no finite value near contact: the search falls back to
    "full-secant" and still brackets a valid threshold (or none below max_g)."""
    lp = design2.lumped()
    sn = (lp.ybar - lp.yc) / (2 * lp.r)
    mu = 1.05 * math.sqrt(1 - sn * sn) / sn  # just past cos = mu sin at first contact
    cheap = simulate(design2, 200, mu, model="1dof-single", criterion="full")
    assert cheap.outcome == "failed" and "self-locks" in cheap.failure
    m = latch_threshold(design2, mu, method="matched", max_g=400.0)
    f = latch_threshold(design2, mu, method="full-secant", max_g=400.0)
    assert m.latches == f.latches
    if m.latches:
        assert _valid(design2, mu, half_sine(), m)
    assert np.isfinite(m.guess_g)


SPEC = """name = "tiny-matched"
criterion = "{criterion}"
objectives = ["footprint", "friction_sensitivity"]
[variables]
Wf = ["6um", "8um"]
[search]
{method}
"""


def _spec(tmp_path, criterion="full", method=""):
    path = tmp_path / "p.toml"
    path.write_text(SPEC.format(criterion=criterion, method=method))
    return path


def test_search_method_is_a_spec_key_that_keeps_old_fingerprints(tmp_path):
    from latchopt.errors import SpecError
    from latchopt.optimize.evaluation import evaluate_design
    from latchopt.optimize.specs import load_problem

    plain = load_problem(_spec(tmp_path))
    said = load_problem(_spec(tmp_path, method='method = "margin"'))
    matched = load_problem(_spec(tmp_path, method='method = "matched"'))
    assert plain.search_method == said.search_method == "margin" and matched.search_method == "matched"
    assert plain.to_dict() == said.to_dict() and "method" not in str(plain.to_dict())
    assert matched.to_dict() != plain.to_dict()  # an archive says which search made it
    a, b = evaluate_design(plain, (7e-6,)), evaluate_design(matched, (7e-6,))
    for mu in (0.3, 0.6):
        assert abs(a[f"threshold_g_mu{mu}"] - b[f"threshold_g_mu{mu}"]) <= 0.01
    assert b["simulations"] < a["simulations"]
    with pytest.raises(SpecError, match=r'p\.toml: search\.method = "matched" searches criterion "full"'):
        load_problem(_spec(tmp_path, criterion="first-stop", method='method = "matched"'))
    with pytest.raises(SpecError, match=r"search\.method"):
        load_problem(_spec(tmp_path, method='method = "secant"'))


def test_a_neighbouring_bias_starts_from_the_nominal_ratio():
    """like=: the search of the same design at another etch bias starts at its T1 x (T / T1) of
    the nominal search; the threshold is as valid and the same to the search's precision."""
    nominal_design = SensorDesign.named("table4.4").replace(etch_bias=1e-6)
    nominal = latch_threshold(nominal_design, 0.3, method="matched")
    assert nominal.cheap_ratio == nominal.threshold_g / nominal.cheap_g and 1.0 <= nominal.cheap_ratio < 1.005
    assert latch_threshold(nominal_design, 0.3).cheap_ratio is None  # "margin" has no 1DOF guide
    shifted = nominal_design.replace(etch_bias=0.9e-6)
    guided = latch_threshold(shifted, 0.3, method="matched", like=nominal)
    alone = latch_threshold(shifted, 0.3, method="matched")
    assert guided.guess_g == pytest.approx(nominal.cheap_ratio * guided.cheap_g - 0.0045, abs=1e-9)
    assert abs(guided.threshold_g - alone.threshold_g) <= 0.01
    assert _valid(shifted, 0.3, half_sine(), guided)


def test_a_step_that_passes_ybar_and_back_latches():
    """Design 1, 20 ms step, mu 0.6, 33.83 g: the mass crosses ybar and reverses inside one step
    of the integrator; the farthest point is the reversal, so the latch is found before it (the
    attacker's case, in both the compiled event and the transcription)."""
    d1 = SensorDesign.named("design1")
    fast = simulate(d1, 33.83, 0.6, pulse=step(20e-3), model="1dof-single", criterion="full")
    ref = reference_one_dof_full(d1, 33.83, 0.6, pulse=step(20e-3))
    assert fast.latched and ref.latched
    assert fast.end_time == pytest.approx(ref.end_time, rel=1e-4)
    assert fast.latch_margin > 0 and fast.max_travel <= d1.lumped().ybar


def test_first_contact_and_farthest_travel_are_reported_as_the_2dof_model_does(design2):
    never = simulate(design2, 10, 0.3, model="1dof-single", criterion="full")
    both = simulate(design2, 10, 0.3)
    assert never.outcome == "not latched" and math.isnan(never.contact_time)
    assert math.isfinite(never.max_travel) and never.max_travel == pytest.approx(both.max_travel, rel=1e-3)
    # a two-period pulse: first contact in the first period, not the last one
    t = np.linspace(0, 20e-3, 401)
    from latchopt.model.pulses import sampled

    two = sampled(t, np.sin(2 * np.pi * t / 10e-3).clip(0))
    r1 = simulate(design2, 150, 0.3, pulse=two, model="1dof-single", criterion="full")
    r2 = simulate(design2, 150, 0.3, pulse=two)
    assert r1.contact_time == pytest.approx(r2.contact_time, rel=1e-3)


def test_bad_search_settings_are_refused(design2):
    with pytest.raises(ValueError, match="below 1e-09 x max_g"):
        latch_threshold(design2, 0.3, method="matched", xtol_g=1e-12)
    with pytest.raises(ValueError, match="give no guess"):
        latch_threshold(design2, 0.3, method="matched", guess_g=50.0)
    with pytest.raises(ValueError, match="like must be a ThresholdResult"):
        latch_threshold(design2, 0.3, method="matched", like=104.3)
    r = latch_threshold(design2, 0.3, method="matched")
    assert r.cheap_simulations > 0 and r.simulations == len(r.history)

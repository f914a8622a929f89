"""A second shock on a latched sensor (latchopt.model.second_shock): limits, closed forms, scipy, CLI."""

import json
import math

import numpy as np
import pytest

from latchopt import SensorDesign, half_sine, step
from latchopt.model.pulses import G
from latchopt.model.second_shock import latched_rest, opens, peak_response, second_shock
from latchopt.model.survival import latch_survival

D1 = SensorDesign.named("design1")
D2 = SensorDesign.named("design2")


@pytest.mark.core
def test_a_slow_pulse_opens_the_contact_at_the_static_lift_off():
    lp = D1.lumped()
    s = second_shock(D1, pulse=half_sine(8.24e-3))
    assert s.static_liftoff_g == pytest.approx(lp.k * lp.ybar / (lp.M * G), rel=1e-12)
    assert s.static_liftoff_g == pytest.approx(26.86, abs=0.01)  # issue 25: "k ybar / M of Design 1 is 26.9 g"
    assert second_shock(D1.replace(etch_bias=1e-6), pulse=half_sine(8.24e-3)).static_liftoff_g == \
        pytest.approx(20.73, abs=0.01)  # "20.7 g at 1 um bias"
    assert s.opening_g == pytest.approx(s.static_liftoff_g, rel=1e-4)
    # the rest point: the suspension's pull k y_l balanced by both latches' 2 kaxial (ybar - y_l)
    y_l = latched_rest(D1)
    assert lp.k * y_l == pytest.approx(2 * lp.kaxial * (lp.ybar - y_l), rel=1e-12)
    assert s.preload == pytest.approx(lp.k * y_l / 2)


def _lsim_peak(design, pulse):
    """scipy.signal.lsim of the closed contact's oscillator, independently of peak_response."""
    from scipy import signal

    from latchopt.model.dynamics.simulate import POST_LATCH_ZM

    lp = design.lumped()
    w = math.sqrt((lp.k + 2 * lp.kaxial) / lp.M)
    c = 2 * POST_LATCH_ZM * math.sqrt(lp.k / lp.M)
    period = 2 * math.pi / w
    t = np.linspace(0.0, pulse.duration + 2 * period, 20001)
    _, u, _ = signal.lsim(signal.lti([w**2], [1.0, c / lp.M, w**2]), pulse(t), t)
    return float(u.max())


@pytest.mark.parametrize("pulse", [half_sine(0.5e-3), half_sine(20e-6), half_sine(8e-6), half_sine(3e-6)],
                         ids=["0.5ms", "20us", "8us", "3us"])
def test_the_dynamic_amplification_agrees_with_scipy_lsim(pulse):
    assert peak_response(D1, pulse) == pytest.approx(_lsim_peak(D1, pulse), rel=2e-4)


@pytest.mark.core
def test_a_step_doubles_the_load_less_its_damping():
    lp = D1.lumped()
    from latchopt.model.dynamics.simulate import POST_LATCH_ZM

    w = math.sqrt((lp.k + 2 * lp.kaxial) / lp.M)
    zeta = 2 * POST_LATCH_ZM * math.sqrt(lp.k / lp.M) / (2 * lp.M * w)
    overshoot = 1 + math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))  # the closed form of a step
    assert peak_response(D1, step(1e-3)) == pytest.approx(overshoot, rel=1e-4)


def test_the_opening_level_is_where_a_direct_integration_first_opens():
    for pulse in (half_sine(0.5e-3), half_sine(11e-6), step(0.2e-3)):
        s = second_shock(D1, pulse=pulse)
        assert opens(D1, 1.002 * s.opening_g, pulse) and not opens(D1, 0.998 * s.opening_g, pulse)


@pytest.mark.core
def test_adhesion_raises_the_lift_off_by_twice_its_force():
    lp = D1.lumped()
    base, held = (second_shock(D1, pulse=half_sine(2e-3), adhesion=f) for f in (0.0, 45e-6))
    extra = (2 * 45e-6 + lp.k * 45e-6 / lp.kaxial) / (lp.M * G)  # both latches, and the spring's last nm
    assert held.static_liftoff_g - base.static_liftoff_g == pytest.approx(extra, rel=1e-9)
    assert held.opening_g > base.opening_g


@pytest.mark.core
def test_the_reverse_shock_that_frees_the_mass_is_where_the_latch_gives_way():
    s = second_shock(D2, safety_factor=1.5)
    at = latch_survival(D2, reverse_shock_g=s.unlatch_reverse_g, safety_factor=1.5)
    assert at.shortfall == pytest.approx(0.0, abs=1e-5)  # buckling or fracture, whichever first
    assert at.buckling_margin > 0  # here the eccentric column breaks first
    weak = second_shock(SensorDesign.named("table4.4"))  # its latch buckles at rest as a free column
    assert weak.unlatch_reverse_g == -math.inf


def test_a_pulse_toward_the_latches_is_not_a_forward_second_shock(tmp_path):
    from latchopt.model.pulses import sampled

    reverse = sampled([0.0, 1e-3, 2e-3], [0.0, -1.0, 0.0])
    with pytest.raises(ValueError, match="latching direction"):
        second_shock(D1, pulse=reverse)


@pytest.mark.core
@pytest.mark.parametrize("bad", [dict(adhesion=-1e-6), dict(adhesion="5um"), dict(damping=math.nan),
                                 dict(pulse="half-sine"), dict(effective_length_factor=0)])
def test_bad_second_shock_arguments_are_refused(bad):
    with pytest.raises(ValueError):
        second_shock(D2, **bad)


def test_the_second_shock_command():
    from conftest import cli

    r = cli("second-shock", "--design", "design1", "--pulse", "half-sine:8.24ms")
    assert r.returncode == 0 and "opens from 26.86 g" in r.stdout and "stays latched" in r.stdout, r.stdout
    j = cli("second-shock", "--design", "table4.4", "--json")
    out = json.loads(j.stdout, parse_constant=lambda c: pytest.fail(f"non-strict JSON token {c}"))
    assert out["buckles_at_rest"] is True and out["unlatch_reverse_g"] is None


@pytest.mark.parametrize("args, name", [(["--adhesion", "-1"], "--adhesion"), (["--adhesion", "3mm"], "--adhesion"),
                                        (["--safety-factor", "0"], "--safety-factor"),
                                        (["--pulse", "nope"], "--pulse"), (["--design", "nope"], "--design")])
def test_bad_second_shock_options_are_one_line(args, name):
    from conftest import cli

    r = cli("second-shock", *args)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and name in r.stderr, r.stderr


def test_the_contact_opening_objective(tmp_path):
    from latchopt.optimize.evaluation import evaluate_design, objective_vector
    from latchopt.optimize.specs import load_problem

    text = ('name = "toy"\nobjectives = ["contact_opening"]\n[variables]\nLf = ["1.4mm", "2mm"]\n'
            '[fixed]\nbase = "design2"\n[friction]\nmu = [0.3, 0.6]\n[constraint]\ntarget_g = 100\nwindow_g = 30\n'
            '[second_shock]\nadhesion = "10uN"\n')
    (tmp_path / "toy.toml").write_text(text)
    spec = load_problem(tmp_path / "toy.toml")
    assert spec.second_shock == {"adhesion": pytest.approx(10e-6), "rated_g": 0.0, "required": False}
    rec = evaluate_design(spec, (1.945e-3,))  # Design 1's spring length
    s = second_shock(D1, pulse=half_sine(5.9e-3), adhesion=10e-6)
    assert rec["opening_g"] == pytest.approx(s.opening_g, rel=1e-9)
    assert objective_vector(spec, rec) == [pytest.approx(1 - s.opening_g / 100)]


def _device_spec(tmp_path, second: str):
    from latchopt.optimize.specs import load_problem

    p = tmp_path / "p.toml"
    p.write_text('objectives = ["friction_sensitivity"]\ncriterion = "first-stop"\n[variables]\nwl = ["3um", "8um"]\n'
                 '[constraint]\ntarget_g = 100.0\nwindow_g = 10.0\n' + second)
    return load_problem(p)


def test_a_rated_second_shock_is_a_constraint_in_units_of_the_window(tmp_path):
    """[second_shock] required = true: g >= (1 - opening / rated) x window, so a contact the rated
    shock opens is infeasible, one it leaves closed is not, and g is continuous across the limit."""
    from latchopt.optimize.evaluation import constraint_vector, evaluate_design

    plain = _device_spec(tmp_path, "")
    rec = evaluate_design(plain, (8e-6,))  # Design 2: inside 100 +- 10 g, feasible
    assert rec["feasible"]
    opening = second_shock(SensorDesign.named("design2")).opening_g  # 76.4 g
    for rated, binds in ((0.5 * opening, False), (2.0 * opening, True)):
        spec = _device_spec(tmp_path, f"[second_shock]\nrated_g = {rated!r}\nrequired = true\n")
        r = evaluate_design(spec, (8e-6,))
        assert r["opening_g"] == pytest.approx(opening, rel=1e-12)
        expected = max(rec["constraint_threshold_window"], (1 - opening / rated) * 10.0)
        assert r["constraint_threshold_window"] == pytest.approx(expected, rel=1e-12)
        assert constraint_vector(spec, r) == pytest.approx([expected], rel=1e-12)
        assert (r["constraint_threshold_window"] > rec["constraint_threshold_window"]) == binds == (not r["feasible"])
    # without required the rating is recorded, not enforced
    loose = _device_spec(tmp_path, f"[second_shock]\nrated_g = {2 * opening!r}\n")
    assert evaluate_design(loose, (8e-6,))["constraint_threshold_window"] == rec["constraint_threshold_window"]


def test_a_required_second_shock_needs_its_rating(tmp_path):
    from latchopt.errors import SpecError

    with pytest.raises(SpecError, match=r"required = true needs a rated shock above 0 \(rated_g = 0\)"):
        _device_spec(tmp_path, "[second_shock]\nrequired = true\n")
    with pytest.raises(SpecError, match="second_shock.rated_g"):
        _device_spec(tmp_path, "[second_shock]\nrated_g = -1.0\n")

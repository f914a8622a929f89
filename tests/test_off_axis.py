"""Shocks off the axis (issue 23): the axial call at 0, evenness, the T(0)/cos limit, the second
order of the departure, and an independent quasi-static transcription of the per-latch offsets."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from latchopt.model.design import SensorDesign
from latchopt.model.dynamics.simulate import simulate
from latchopt.model.off_axis import angle_curve, out_of_plane_travel_per_g, threshold_at_angle
from latchopt.model.pulses import G, half_sine
from latchopt.model.suspension import suspension_stiffness
from latchopt.model.threshold import latch_threshold

FULL_1DOF = dict(model="1dof-single", criterion="full")


@pytest.fixture(scope="module")
def design2():
    return SensorDesign.named("design2")


def test_an_angle_of_zero_is_the_axial_call_bit_for_bit(design2):
    for accel in (90.0, 104.3, 130.0):
        assert simulate(design2, accel, 0.3, angle=0.0, **FULL_1DOF) == simulate(design2, accel, 0.3, **FULL_1DOF)
    t0 = latch_threshold(design2, 0.3, **FULL_1DOF)
    assert threshold_at_angle(design2, 0.0, 0.3).threshold_g == t0.threshold_g
    assert latch_threshold(design2, 0.3, angle=0.0, **FULL_1DOF).history == t0.history


@pytest.mark.parametrize("degrees", [3.0, 17.0, 40.0])
def test_the_threshold_is_even_in_the_angle(design2, degrees):
    a = math.radians(degrees)
    assert threshold_at_angle(design2, a, 0.3).threshold_g == threshold_at_angle(design2, -a, 0.3).threshold_g


def test_small_angles_approach_t0_over_cos_and_the_departure_is_second_order(design2):
    curve = angle_curve(design2, [math.radians(x) for x in (0, 2, 20, 40)], 0.3)
    t0 = curve.axial_g
    small = curve.points[1]
    assert small.threshold_g == pytest.approx(t0 / math.cos(small.angle), abs=0.02)  # within the search's xtol
    # departure ~ c u^2: the ratio at 40 and 20 degrees follows the square of the travel
    p20, p40 = curve.points[2], curve.points[3]
    assert p20.departure > 0 and p40.departure > p20.departure
    ratio = (p40.departure / p20.departure) / (p40.transverse_travel / p20.transverse_travel) ** 2
    assert 0.8 < ratio < 1.25, ratio


def _quasi_static_off_axis(design, mu, angle):
    """Independent: the magnitude A at which M A g cos(angle) equals max over y of k y + the two
    latches' static resistance at offsets di -+ u, u = M A g sin(angle) / k_across."""
    lp = design.lumped()
    kt = suspension_stiffness(design).transverse

    def resist(A):
        u = lp.M * A * G * math.sin(angle) / kt
        y = np.linspace(lp.ybar - 2 * lp.r, lp.ybar, 200001)
        sn = (lp.ybar - y) / (2 * lp.r)
        cs = np.sqrt(1 - sn**2)
        total = lp.k * y
        for d in (lp.di - u, lp.di + u):
            x = np.maximum(2 * lp.r * cs - lp.r - d, 0.0)
            total = total + lp.kl * x * (sn + mu * cs) / (cs - mu * sn)
        return total.max()

    hi = 2 * resist(0.0) / (lp.M * G * math.cos(angle))  # twice the axial limit: u stays well inside r + di
    return brentq(lambda A: lp.M * A * G * math.cos(angle) - resist(A), 1.0, hi, xtol=1e-6)


@pytest.mark.parametrize("degrees", [0.0, 30.0, 55.0])
def test_a_slow_pulse_meets_the_quasi_static_transcription(design2, degrees):
    a = math.radians(degrees)
    slow = latch_threshold(design2, 0.3, pulse=half_sine(0.4), angle=a, **FULL_1DOF).threshold_g
    assert slow == pytest.approx(_quasi_static_off_axis(design2, 0.3, a), rel=2e-4)  # 1e-5 here


def test_bad_angles_are_refused(design2):
    for bad in (math.pi / 2, -2.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="angle"):
            simulate(design2, 100.0, 0.3, angle=bad, **FULL_1DOF)
    with pytest.raises(ValueError, match="1dof-single"):
        simulate(design2, 100.0, 0.3, angle=0.1)  # the 2dof kernel has no per-latch offsets yet
    with pytest.raises(ValueError, match="SensorDesign"):
        simulate(design2.lumped(), 100.0, 0.3, angle=0.1, **FULL_1DOF)


def test_out_of_plane_travel_is_the_z_stiffness_closed_form(design2):
    s = suspension_stiffness(design2)
    assert s.out_of_plane == pytest.approx(design2.lumped().k * (design2.t / design2.Wf) ** 2, rel=1e-12)
    assert 0 < out_of_plane_travel_per_g(design2) < design2.lumped().M * G / s.out_of_plane


@pytest.mark.parametrize("args, fragment", [
    (["--angle", "95deg"], "--angle = '95deg' is outside -89.9deg <= angle <= 89.9deg"),
    (["--angle", "-90"], "is outside -89.9deg <= angle <= 89.9deg"),
    (["--angle", "89.95deg"], "is outside"),  # accepted once, then refused by the model with a traceback
    (["--angle-curve", "89.95deg", "--angle-step", "89.95deg"], "is outside"),
    (["--angle", "15deg", "--plot", "p.png"], "one --angle has no curve to draw"),
    (["--angle", "15deg", "--angle-step", "5um"], "--angle-step is the step of --angle-curve"),
    (["--angle", "2rad"], "is outside"),
    (["--angle", "nan"], "is outside"),
    (["--angle", "fifteen"], "is not an angle"),
    (["--angle", "15deg", "--criterion", "first-stop"], "--criterion first-stop does not apply"),
    (["--angle", "15deg", "--mu", "0.3", "0.6"], "several --mu does not apply"),
    (["--angle", "15deg", "--angle-curve", "45deg"], "not both"),
    (["--angle-curve", "0deg"], "must be positive"),
    (["--angle-curve", "45deg", "--angle-step", "0.1deg"], "at most 200"),
    (["--plot", "x.png"], "--plot draws the --angle-curve"),
])
def test_bad_off_axis_options_are_one_line_and_write_nothing(tmp_path, args, fragment):
    from conftest import cli_forked

    r = cli_forked("threshold", *args, cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and fragment in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_angle_curve_command_reports_the_first_departure_and_plots(tmp_path):
    import json

    from conftest import cli_forked

    r = cli_forked("threshold", "--angle-curve", "60deg", "--angle-step", "20deg", "--plot", str(tmp_path / "a.png"),
                   "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert [p["angle_deg"] for p in doc["points"]] == pytest.approx([0, 20, 40, 60])
    assert 40 < doc["first_departure_deg"] < 60 and (tmp_path / "a.png").stat().st_size > 10_000
    r = cli_forked("threshold", "--angle", "15deg", "--json")
    one = json.loads(r.stdout)
    assert one["threshold_g"] == pytest.approx(one["axial_limit_g"], rel=2e-3) and one["in_range"]


def test_the_cross_axis_objective_is_the_rise_over_five_degrees(tmp_path, design2):
    """A problem spec may minimise it: the record holds T(5 deg)/T(0) - 1 of the design."""
    from latchopt.model.off_axis import cross_axis_sensitivity
    from latchopt.optimize.evaluation import evaluate_design
    from latchopt.optimize.specs import load_problem

    p = tmp_path / "p.toml"
    p.write_text('name = "x"\nobjectives = ["cross_axis", "footprint"]\ncriterion = "full"\n[variables]\n'
                 'wl = ["7um", "9um"]\n[fixed]\nbase = "design2"\n[constraint]\ntarget_g = 100\nwindow_g = 0\n')
    rec = evaluate_design(load_problem(p), (8e-6,))
    expect = cross_axis_sensitivity(design2, 0.3)
    assert rec["cross_axis_spread"] == pytest.approx(expect, abs=1e-12)
    assert 1 / math.cos(math.radians(5)) - 1 - 2e-4 < expect < 1 / math.cos(math.radians(5)) - 1 + 1e-3  # xtol: 1e-4

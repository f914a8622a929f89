"""Electrical closure after latching (latchopt.model.closure): intervals, physics, CLI."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from latchopt import SensorDesign, half_sine
from latchopt.model.closure import DEFAULT_DWELL, closed_intervals, closure_timing, damping_from_ratio

D2 = SensorDesign.named("design2")
VIDEO_D2 = dict(design=D2.replace(etch_bias=1e-6), accel_g=103.72, pulse=half_sine(2.2e-3))  # Section 5.2


@pytest.mark.core
def test_closed_intervals_of_a_sine_are_its_negative_half_periods():
    t = np.linspace(0.0, 3.0, 30001)
    y = np.sin(2 * np.pi * t)  # closed (y < 0) on (0.5, 1), (1.5, 2), (2.5, 3)
    got = closed_intervals(t, y, 0.0)
    assert len(got) == 3
    for (a, b), (ea, eb) in zip(got, [(0.5, 1.0), (1.5, 2.0), (2.5, 3.0)], strict=True):
        assert a == pytest.approx(ea, abs=1e-7) and b == pytest.approx(eb, abs=1e-7)
    assert closed_intervals(t, y + 2.0, 0.0) == []  # never closed
    assert closed_intervals(t, y - 2.0, 0.0) == [(0.0, 3.0)]  # always closed


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=2, max_size=60))
def test_closed_intervals_are_ordered_disjoint_and_cover_the_closed_samples(values):
    y = np.array(values)
    t = np.arange(len(y), dtype=float)
    got = closed_intervals(t, y, 0.0)
    flat = [x for ab in got for x in ab]
    assert flat == sorted(flat) and all(a <= b for a, b in got)
    for ti, yi in zip(t, y, strict=True):  # every closed sample lies in an interval, no open one inside
        inside = any(a <= ti <= b for a, b in got)
        if yi < 0:
            assert inside
        elif yi > 0:
            assert not any(a < ti < b for a, b in got)


def test_closure_events_come_in_order_and_bounces_last_half_a_contact_period():
    c = closure_timing(**VIDEO_D2, mu=0.1, damping=damping_from_ratio(VIDEO_D2["design"], 0.045))
    assert c.latched and c.closes
    assert c.first_contact_time < c.latch_time < c.first_closure_time <= c.closure_time < c.window_end
    assert c.reopenings == sum(1 for a, b in c.closed_intervals if b <= c.closure_time)
    assert c.closed_intervals[0][0] == c.first_closure_time
    assert c.closed_intervals[c.reopenings][1] - c.closure_time >= DEFAULT_DWELL
    # each bounce on the latch backs, closed form: the mass on the axial stiffness of both latches
    # (omega^2 = (k + 2 kaxial) / M) oscillates about a rest point k ybar / (k + 2 kaxial) below
    # ybar, delta, with amplitude A = sqrt(delta^2 + (v / omega)^2), v = g T_f / 2 the landing speed
    # after a flight T_f under the spring's pull g = k ybar / M; it stays below ybar for
    # (pi + 2 asin(delta / A)) / omega. Checked on the geometric contact (min_gap 0)
    lp = VIDEO_D2["design"].lumped()
    omega = math.sqrt((lp.k + 2 * lp.kaxial) / lp.M)
    delta, g = lp.k * lp.ybar / (lp.k + 2 * lp.kaxial), lp.k * lp.ybar / lp.M
    c = closure_timing(**VIDEO_D2, mu=0.1, damping=damping_from_ratio(VIDEO_D2["design"], 0.045), min_gap=0.0)
    iv = c.closed_intervals
    checked = 0
    for (_, prev_end), (start, end) in zip(iv[1:c.reopenings], iv[2:c.reopenings + 1], strict=True):
        flight = start - prev_end
        if start < VIDEO_D2["pulse"].duration or flight < 5e-6:  # after the pulse, flights resolved by the steps
            continue
        amp = math.hypot(delta, g * flight / 2 / omega)
        assert end - start == pytest.approx((math.pi + 2 * math.asin(delta / amp)) / omega, rel=0.03)
        checked += 1
    assert checked > 20


def test_a_longer_dwell_never_closes_earlier_and_damping_settles_sooner():
    args = dict(VIDEO_D2, mu=0.1)
    times = [closure_timing(**args, dwell=d).closure_time for d in (5e-6, 20e-6, 100e-6, 1e-3)]
    assert times == sorted(times)
    light, heavy = (closure_timing(**args, damping=damping_from_ratio(VIDEO_D2["design"], z)) for z in (0.0, 0.3))
    assert heavy.closure_time < light.closure_time and heavy.reopenings < light.reopenings


def test_sub_nanometre_excursions_are_not_openings():
    args = dict(VIDEO_D2, mu=0.1)
    strict, default = closure_timing(**args, min_gap=0.0), closure_timing(**args)
    assert strict.reopenings > default.reopenings and strict.closure_time >= default.closure_time
    coarse = closure_timing(**args, min_gap=10e-9)
    assert coarse.reopenings < default.reopenings and coarse.closure_time <= default.closure_time


def test_no_latch_no_closure():
    c = closure_timing(D2, 60.0, 0.3)
    assert not c.latched and not c.closes
    assert math.isnan(c.latch_time) and math.isnan(c.first_closure_time) and c.reopenings == 0


@pytest.mark.core
@pytest.mark.parametrize("bad", [dict(dwell=0.0), dict(dwell=-1e-6), dict(dwell=math.nan), dict(dwell=2.0),
                                 dict(dwell=0.5), dict(dwell=True), dict(window=0.0), dict(window=math.inf),
                                 dict(min_gap=-1e-9), dict(min_gap=1e-3)])
def test_bad_closure_arguments_are_refused(bad):
    with pytest.raises(ValueError, match="dwell|window|min_gap"):
        closure_timing(D2, 120.0, 0.3, **bad)


@pytest.mark.core
@pytest.mark.parametrize("zeta", [-0.1, math.nan, 11.0, "0.1", True])
def test_bad_damping_ratios_are_refused(zeta):
    with pytest.raises(ValueError, match="zeta"):
        damping_from_ratio(D2, zeta)


def test_simulate_closure_cli(tmp_path):
    from conftest import cli

    png = tmp_path / "closure.png"
    r = cli("simulate", "--design", "design2", "--set", "etch_bias=1um", "--accel", "103.72", "--pulse",
            "half-sine:2.2ms", "--mu", "0.1", "--damping-ratio", "0.045", "--closure", "--dwell", "50us",
            "--plot", str(png), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    c = out["closure"]
    assert c["dwell_s"] == pytest.approx(50e-6) and c["latched"] and c["reopenings"] > 0
    assert out["damping_N_s_m"] == pytest.approx(damping_from_ratio(VIDEO_D2["design"], 0.045))
    assert png.stat().st_size > 10_000
    text = cli("simulate", "--design", "design2", "--accel", "120", "--closure")
    assert text.returncode == 0 and "circuit: first closes at" in text.stdout and "re-openings" in text.stdout


@pytest.mark.parametrize("args, names", [
    (["--dwell", "0"], "--dwell"), (["--dwell", "2s"], "--dwell"), (["--dwell", "abc"], "--dwell"),
    (["--damping-ratio", "-1"], "--damping-ratio"), (["--damping-ratio", "nan"], "--damping-ratio"),
    (["--damping", "1e-5", "--damping-ratio", "0.1"], "--damping-ratio"),
    (["--model", "1dof-single"], "--closure"), (["--criterion", "first-stop"], "--closure"),
])
def test_bad_closure_options_are_one_line(args, names, tmp_path):
    from conftest import cli

    r = cli("simulate", "--design", "design2", "--accel", "120", "--closure", *args, "--plot", str(tmp_path / "p.png"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and names in r.stderr, r.stderr
    assert not (tmp_path / "p.png").exists()


def test_dwell_needs_closure():
    from conftest import cli

    r = cli("simulate", "--design", "design2", "--accel", "120", "--dwell", "1ms")
    assert r.returncode == 2 and "--dwell" in r.stderr and "--closure" in r.stderr


# ---- the closure_time objective --------------------------------------------------------------
def _problem(tmp_path, extra: str, criterion: str = "full"):
    from latchopt.optimize.specs import load_problem

    text = (f'name = "toy"\nobjectives = ["friction_sensitivity", "closure_time"]\ncriterion = "{criterion}"\n'
            '[variables]\nwl = ["3um", "8um"]\n[fixed]\nbase = "design2"\n[friction]\nmu = [0.3, 0.6]\n'
            '[constraint]\ntarget_g = 100\nwindow_g = 30\n')
    path = tmp_path / "toy.toml"
    path.write_text(text + extra)
    return load_problem(path)


def test_the_closure_time_objective_is_the_closure_of_its_shock(tmp_path):
    from latchopt.optimize.evaluation import evaluate_design, objective_vector

    spec = _problem(tmp_path, '[closure]\nshock_factor = 1.5\ndwell = "50us"\n')
    assert spec.closure == {"shock_factor": 1.5, "dwell": 50e-6}
    rec = evaluate_design(spec, (8e-6,))
    c = closure_timing(D2, 1.5 * rec["threshold_g_mu0.3"], 0.3, dwell=50e-6)
    assert rec["closure_time_ms"] == pytest.approx(c.closure_time * 1e3, rel=1e-9)
    assert rec["closure_reopenings"] == c.reopenings and rec["first_closure_ms"] < rec["closure_time_ms"]
    assert objective_vector(spec, rec)[1] == rec["closure_time_ms"]


@pytest.mark.core
@pytest.mark.parametrize("extra, words", [
    ('[closure]\nshock_factor = 0.5\n', "closure.shock_factor"), ('[closure]\ndwell = "2s"\n', "closure.dwell"),
    ('[closure]\ndwell = "5um"\n', "closure.dwell"), ('[closure]\nspeed = 1\n', "speed"),
])
def test_bad_closure_keys_are_one_line(tmp_path, extra, words):
    from latchopt.optimize.specs import SpecError

    with pytest.raises(SpecError, match=words) as exc:
        _problem(tmp_path, extra)
    assert "\n" not in str(exc.value)


@pytest.mark.core
def test_closure_needs_the_full_criterion(tmp_path):
    from latchopt.optimize.specs import SpecError

    with pytest.raises(SpecError, match="criterion"):
        _problem(tmp_path, "", criterion="first-stop")

"""Fabricated sensors: the etch bias of a design, and widths identified from resonances (Tables 3.2, 3.3)."""

import json
import math

import pytest
from conftest import cli_forked as cli
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from latchopt import SensorDesign, latch_threshold
from latchopt.cli import main
from latchopt.errors import DesignError, InputError
from latchopt.fab import identify, identify_latch, identify_sensor
from latchopt.model.design import TABLE_4_3_BOUNDS

FEW = settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


def one_line(text: str, *must: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in lines[0], text
    for m in must:
        assert m in lines[0], (m, lines[0])
    return lines[0]


def rounds_to(value: float, printed: str) -> bool:
    """``value`` within half a unit of the last digit of ``printed`` (it rounds to it)."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return abs(value - float(printed)) <= 0.5 * 10.0**-decimals * (1 + 1e-9)


# ---- the process model ----------------------------------------------------------------------
def test_a_1um_bias_is_design2_drawn_11_and_7um(design2):
    biased = design2.replace(etch_bias=1e-6)
    drawn = design2.replace(Wf=11e-6, wl=7e-6)
    assert biased.Wf == 12e-6 and biased.wl == 8e-6  # the drawing stays the design
    assert biased.fabricated() == drawn
    assert biased.lumped() == drawn.lumped()  # to the bit
    assert biased.lumped() != design2.lumped()
    t_biased = latch_threshold(biased, 0.3, criterion="first-stop")
    t_drawn = latch_threshold(drawn, 0.3, criterion="first-stop")
    assert t_biased.threshold_g == t_drawn.threshold_g
    drawn_t = latch_threshold(design2, 0.3, criterion="first-stop").threshold_g
    assert t_biased.threshold_g < drawn_t - 30  # 106 g -> 70 g


def test_zero_bias_leaves_designs_and_their_dicts_as_they_were(design2):
    assert design2.etch_bias == 0.0 and design2.fabricated() is design2
    assert "etch_bias" not in design2.to_dict()  # specs and run fingerprints hash to_dict()
    biased = design2.replace(etch_bias="0.5um")
    assert biased.to_dict()["etch_bias"] == 0.5e-6
    assert SensorDesign.from_dict(biased.to_dict()) == biased
    assert SensorDesign.from_dict(design2.to_dict()) == design2


def test_a_biased_design_file_round_trips(tmp_path, design2):
    p = tmp_path / "d.toml"
    biased = design2.replace(etch_bias=1.5e-6)
    p.write_text(biased.to_toml())
    assert SensorDesign.from_toml(p) == biased
    p.write_text('[design]\nbase = "design2"\netch_bias = "1um"\n')
    assert SensorDesign.from_toml(p).lumped() == design2.replace(Wf=11e-6, wl=7e-6).lumped()


@pytest.mark.parametrize("changes, fragments", [
    ({"etch_bias": 8e-6}, ["etch_bias = 8e-06", "wl = 8e-06"]),
    ({"etch_bias": 9e-6}, ["etch_bias = 9e-06", "wl"]),
    ({"etch_bias": 7.9999999e-6}, ["etch_bias = 7.9999999e-06", "wl"]),  # leaves less than 1 nm
    ({"Wf": 5e-6, "wl": 10e-6, "etch_bias": 6e-6}, ["etch_bias = 6e-06", "Wf = 5e-06"]),
    ({"etch_bias": -1e-6}, ["etch_bias = -1e-06", "outside"]),
    ({"etch_bias": "1s"}, ["etch_bias = '1s' is a time"]),
    ({"etch_bias": math.nan}, ["etch_bias must be finite"]),
    ({"etch_bias": True}, ["etch_bias must be a number"]),
])
def test_bad_biases_are_one_line_design_errors(design2, changes, fragments):
    with pytest.raises(DesignError) as err:
        design2.replace(**changes)
    one_line(str(err.value), *fragments)


def test_the_set_option_takes_a_bias():
    r = cli("threshold", "--design", "design2", "--set", "etch_bias=12um", "--mu", "0.3")
    assert r.returncode == 2
    one_line(r.stderr, "etch_bias = 1.2e-05", "wl = 8e-06")


# ---- identification -------------------------------------------------------------------------
box = {k: st.floats(*TABLE_4_3_BOUNDS[k]) for k in ("Lf", "Wf", "Hm", "wl", "ll")}


@FEW
@given(**box)
def test_identify_returns_the_widths_of_a_design_from_its_lumped_frequencies(Lf, Wf, Hm, wl, ll):
    design = SensorDesign.named("design2").replace(Lf=Lf, Wf=Wf, Hm=Hm, wl=wl, ll=ll)
    lp = design.lumped()
    got = identify(design, sensor_frequency=lp.natural_frequency, latch_frequency=lp.latch_frequency)
    assert abs(got.sensor.effective_width - Wf) < 1e-9 and abs(got.sensor.etch_bias) < 1e-9
    assert abs(got.latch.effective_width - wl) < 1e-9 and abs(got.latch.etch_bias) < 1e-9
    assert got.sensor.stiffness == pytest.approx(lp.k, rel=1e-9)
    assert got.latch.stiffness == pytest.approx(lp.kl, rel=1e-9)


@pytest.mark.parametrize("name", ["design1", "design2", "table4.4", "ga-best"])
@pytest.mark.parametrize("bias", [0.4e-6, 1e-6, 2.5e-6])
def test_identify_finds_the_bias_of_a_biased_build(name, bias):
    drawn = SensorDesign.named(name)
    built = drawn.replace(etch_bias=bias).lumped()
    got = identify(drawn, sensor_frequency=built.natural_frequency, q=20, latch_frequency=built.latch_frequency)
    assert abs(got.sensor.etch_bias - bias) < 1e-9
    assert abs(got.latch.etch_bias - bias) < 1e-9
    assert got.as_built.lumped().natural_frequency == pytest.approx(built.natural_frequency, rel=1e-12)
    assert got.as_built.lumped().latch_frequency == pytest.approx(built.latch_frequency, rel=1e-12)
    assert got.sensor.damping_ratio == 1 / 40
    assert got.sensor.damping == pytest.approx(2 / 40 * math.sqrt(got.sensor.stiffness * got.sensor.mass))


@pytest.mark.parametrize("name, f, q, k, zeta", [
    ("design1", 174.8, 4.9, "0.412", "0.102"),
    ("design2", 294.8, 11.2, "0.907", "0.045"),
])
def test_table_3_2(name, f, q, k, zeta):
    s = identify_sensor(SensorDesign.named(name), f"{f}Hz", q=q)
    design_f, mass, k0 = {"design1": ("211", "342", "0.601"), "design2": ("356", "265", "1.324")}[name]
    assert rounds_to(s.design_frequency, design_f)
    assert rounds_to(s.design_mass * 1e9, mass)
    assert rounds_to(s.design_stiffness, k0)
    assert rounds_to(s.stiffness, k)
    assert rounds_to(s.effective_width * 1e6, "10.6")
    assert rounds_to(s.damping_ratio, zeta)
    assert (s.youngs_modulus, s.density) == (160e9, 2330.0)


def test_table_3_3_with_the_calibrated_latch(design2):
    lt = identify_latch(design2, "18.79kHz", q=332, youngs_modulus="169GPa", reference_frequency="30.97kHz")
    assert rounds_to(lt.design_frequency / 1e3, "30.97")
    assert rounds_to(lt.design_mass * 1e9, "0.117")
    assert rounds_to(lt.mass * 1e9, "0.104")
    assert rounds_to(lt.design_stiffness, "4.44")
    assert rounds_to(lt.stiffness, "1.44")
    assert rounds_to(lt.effective_width * 1e6, "5.5")
    assert rounds_to(lt.damping_ratio, "0.0015")
    assert lt.added_mass == pytest.approx(14.9e-12, abs=0.1e-12)


def test_table_3_3_with_the_a25_latch_is_narrower(design2):
    """The default (A.2.5's latch, what the 2DOF model simulates) differs from the thesis' 5.5 um."""
    lt = identify_latch(design2, 18.79e3)
    assert lt.added_mass == 0.0 and lt.reference_frequency is None
    assert lt.design_frequency == design2.lumped().latch_frequency
    assert 5.29e-6 < lt.effective_width < 5.30e-6
    assert 5.18e-6 < identify_latch(design2, 18.79e3, youngs_modulus=169e9).effective_width < 5.20e-6


@pytest.mark.parametrize("call, fragments", [
    (lambda d: identify_sensor(d, 0), ["sensor frequency = 0", "outside"]),
    (lambda d: identify_sensor(d, -294.8), ["sensor frequency = -294.8"]),
    (lambda d: identify_sensor(d, "3mm"), ["is a length"]),
    (lambda d: identify_sensor(d, 1e8), ["sensor frequency = 1e+08 Hz is above", "Lf = 0.001495"]),
    (lambda d: identify_latch(d, 1e8), ["latch frequency = 1e+08 Hz is above", "ll = 0.00046"]),
    (lambda d: identify_sensor(d, 300, q=0.2), ["sensor Q = 0.2"]),
    (lambda d: identify_latch(d, 2e4, reference_frequency=8e4), ["reference frequency = 80000 Hz", "negative"]),
    (lambda d: identify_sensor(d, 300, youngs_modulus="1mm"), ["youngs_modulus"]),
    (lambda d: identify(d), ["give a sensor frequency"]),
    (lambda d: identify(d, q=3, latch_frequency=2e4), ["sensor Q needs"]),
])
def test_bad_measurements_are_one_line_input_errors(design2, call, fragments):
    with pytest.raises(InputError) as err:
        call(design2)
    one_line(str(err.value), *fragments)


# ---- command line ---------------------------------------------------------------------------
def test_cli_identify_json(capsys):
    assert main(["identify", "--design", "design2", "--sensor-frequency", "294.8Hz", "--q", "11.2",
                 "--latch-frequency", "18.79kHz", "--latch-youngs-modulus", "169GPa",
                 "--latch-reference-frequency", "30.97kHz", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["design"] == "design2"
    assert rounds_to(out["sensor"]["effective_width"] * 1e6, "10.6")
    assert out["sensor"]["youngs_modulus"] == 160e9 and out["sensor"]["density"] == 2330.0
    assert rounds_to(out["latch"]["effective_width"] * 1e6, "5.5") and out["latch"]["youngs_modulus"] == 169e9
    assert out["as_built"]["Wf"] == out["sensor"]["effective_width"] and "etch_bias" not in out["as_built"]
    assert main(["identify", "--sensor-frequency", "294.8"]) == 0
    text = capsys.readouterr().out
    assert "Wf 10.580 um effective of 12 um drawn: etch bias 1.420 um" in text


@pytest.mark.parametrize("args, fragments", [
    (["--sensor-frequency", "0"], ["--sensor-frequency = '0'"]),
    (["--sensor-frequency=-3Hz"], ["--sensor-frequency = '-3Hz'"]),
    (["--design", "design9", "--sensor-frequency", "300"], ["unknown design 'design9'"]),
    (["--sensor-frequency", "1e8Hz"], ["is above any sensor frequency"]),
    (["--latch-frequency", "5MHz"], ["unknown unit 'MHz'"]),
    (["--sensor-frequency", "3mm"], ["is a length"]),
    ([], ["give --sensor-frequency"]),
    (["--latch-frequency", "18kHz", "--q", "3"], ["--q", "needs --sensor-frequency"]),
    (["--sensor-frequency", "300", "--q", "0.1"], ["--q = '0.1'"]),
])
def test_cli_identify_bad_input_is_one_line_status_2(capsys, args, fragments):
    assert main(["identify", *args]) == 2
    err = capsys.readouterr().err
    one_line(err, "error: ", *fragments)


def test_cli_identify_exit_status():
    r = cli("identify", "--sensor-frequency", "-1")  # argparse reads -1 as an option: still one line
    assert r.returncode == 2 and r.stdout == ""
    one_line(r.stderr, "--sensor-frequency")


def test_the_etch_mass_variant_etches_only_the_proof_mass(design2):
    """etch_mass: outline (Hm - b) x (Wm - b), cut-out (120 um + b)^2, holes (20 um + b)^2; only M moves."""
    b = 1e-6
    lines, both = design2.replace(etch_bias=b), design2.replace(etch_bias=b, etch_mass=True)
    lp, lq = lines.lumped(), both.lumped()
    wm = 2 * design2.Lf + 110e-6
    area = (design2.Hm - b) * (wm - b) - (120e-6 + b) ** 2 - design2.etch_holes * (20e-6 + b) ** 2
    drawn_area = design2.Hm * wm - 120e-6**2 - design2.etch_holes * 20e-6**2
    rho_t = design2.density * design2.t
    assert lq.M - lp.M == pytest.approx(rho_t * (area - drawn_area), rel=1e-9)
    assert (lq.k, lq.kl, lq.m, lq.kc) == (lp.k, lp.kl, lp.m, lp.kc)
    assert -0.02 < lq.M / lp.M - 1 < -0.01  # ~1.3 % per um, mostly the holes
    assert both.footprint_area == design2.footprint_area
    assert design2.replace(etch_mass=True).lumped() == design2.lumped()  # no bias, nothing etched
    assert both.to_dict()["etch_mass"] is True and "etch_mass" not in lines.to_dict()
    assert SensorDesign.from_dict(both.to_dict()) == both

"""The V-beam reset against the thesis' demonstration (Section 2.4; docs/reset-demonstration.md)."""

import math

import pytest
from scipy.optimize import brentq

from latchopt import SensorDesign
from latchopt.actuators.materials import ATMOSPHERE, gas_conduction_factor, mean_free_path
from latchopt.actuators.reset import reset_check
from latchopt.actuators.vbeam import VBeamActuator
from latchopt.errors import DesignError, InputError

LOW_PRESSURE = 0.140 * 133.322  # 140 mTorr (Pa)


@pytest.mark.core
def test_the_gas_factor_is_one_at_the_atmosphere_and_proportional_to_pressure_in_the_free_molecular_limit():
    assert mean_free_path(298.0, ATMOSPHERE) == pytest.approx(68e-9, rel=0.03)  # air, hard spheres
    assert gas_conduction_factor(600.0, ATMOSPHERE, 2e-6) == 1.0
    low = [gas_conduction_factor(600.0, p, 2e-6) for p in (1.0, 0.1, 0.01)]
    assert low[0] / low[1] == pytest.approx(10.0, rel=1e-3) and low[1] / low[2] == pytest.approx(10.0, rel=1e-4)
    assert 0 < gas_conduction_factor(600.0, LOW_PRESSURE, 2e-6) < 1e-2


@pytest.mark.core
def test_the_default_pressure_changes_nothing():
    a, b = VBeamActuator(), VBeamActuator(pressure=ATMOSPHERE)
    assert a.operate(0.05).voltage == b.operate(0.05).voltage
    assert VBeamActuator(pressure=1000.0).operate(0.02).max_temperature > a.operate(0.02).max_temperature


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, "1 m"])
def test_a_bad_pressure_is_refused(bad):
    with pytest.raises((DesignError, InputError)):
        VBeamActuator(pressure=bad)


@pytest.fixture(scope="module")
def fitted():
    """rho0 fitted at the air point, 15 V at 108 mA (Section 2.4)."""
    base = VBeamActuator()
    rho = brentq(lambda r: base.replace(resistivity=r).operate(0.108).voltage - 15.0, 1e-5, 6e-5, xtol=1e-12)
    return base.replace(resistivity=rho)


def test_the_air_point_fits_and_the_reset_current_is_within_15_percent_of_108_ma(fitted):
    assert fitted.resistivity == pytest.approx(3.344e-5, rel=1e-3)
    c = reset_check(SensorDesign.named("design2"), fitted, mu=0.3)
    # the figures reached: resettable in air at 114.2 mA, +5.7 % off the demonstrated 108 mA, under
    # the default limits (melting and buckling, Sections 3.3 and 4.8.1), with a 1021 K steady peak
    assert c.resettable and c.limited_by == ""
    assert abs(c.min_current / 0.108 - 1) < 0.15 and c.min_current == pytest.approx(0.1142, rel=2e-3)
    assert c.min_peak_temperature == pytest.approx(1021, abs=5) and c.above_plastic_onset
    # under the 823 K plastic onset the demonstrated device could not be reset at all: no drive
    # delivers the stroke below the uniform-beam bound, ~897 K
    onset = reset_check(SensorDesign.named("design2"), fitted, mu=0.3, peak_temperature_limit="plastic-onset")
    assert not onset.resettable and onset.limited_by == "peak_temperature_limit"
    assert onset.min_peak_any_drive == pytest.approx(897, abs=2) and onset.min_peak_any_drive > 823.15


def test_the_140_mtorr_prediction_misses_the_measured_50_ma(fitted):
    air = fitted.operate(0.108)
    low = fitted.replace(pressure=LOW_PRESSURE)

    def gap(i):
        try:
            return low.operate(i).expansion - air.expansion
        except InputError:
            return 1.0

    predicted = brentq(gap, 1e-3, 0.108, xtol=1e-7)
    # the figure reached: 25.4 mA for the air point's stroke against the measured 50 mA: the model's
    # low-pressure heat balance lacks a path (docs/reset-demonstration.md); pinned so a model
    # change that moves it is seen
    assert predicted == pytest.approx(25.4e-3, rel=0.01)
    assert predicted < 0.5 * 0.050 * 1.1
    c = reset_check(SensorDesign.named("design2"), low, mu=0.3)
    assert not c.resettable and c.limited_by == "model"


def test_the_reset_command_takes_the_pressure_and_resistivity():
    from conftest import cli

    r = cli("reset", "--design", "design2", "--actuator", "vbeam-thesis", "--vbeam-resistivity", "3.344e-5")
    assert r.returncode == 0 and "114." in r.stdout, r.stdout
    for args, name in ((["--pressure", "0"], "--pressure"), (["--pressure", "-5Pa"], "--pressure"),
                       (["--pressure", "1um"], "--pressure"), (["--vbeam-resistivity", "nan"], "--vbeam-resistivity"),
                       (["--actuator", "rotational-thesis", "--pressure", "10Pa"], "--pressure")):
        bad = cli("reset", *args)
        assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and name in bad.stderr, bad.stderr


def test_the_reset_json_is_strict_and_an_actuator_is_named_once():
    import json

    from conftest import cli

    r = cli("reset", "--design", "design2", "--actuator", "vbeam-thesis", "--vbeam-resistivity", "3.344e-5",
            "--pressure", "18.67Pa", "--json")
    rows = json.loads(r.stdout, parse_constant=lambda c: pytest.fail(f"non-strict JSON token {c}"))
    assert rows[0]["min_current_A"] is None and rows[0]["limited_by"] == "model"
    twice = cli("reset", "--actuator", "vbeam-thesis", "--actuator", "vbeam-thesis")
    assert twice.returncode == 2 and "twice" in twice.stderr
    m = cli("reset", "--design", "design2", "--material", "silicon-110", "--actuator", "rotational-thesis")
    assert m.returncode == 0, m.stderr

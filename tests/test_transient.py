"""The V-beam under a current pulse (latchopt.actuators.transient): limits, closed forms, an
independent scipy transcription, and the pulsed reset against the floor of any drive."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from latchopt import SensorDesign
from latchopt.actuators.materials import air_conductivity, shape_factor, silicon_conductivity
from latchopt.actuators.reset import reset_check
from latchopt.actuators.transient import (
    SILICON_DENSITY,
    current_for_pulse,
    first_mode_rate,
    pulse_width_for,
    pulsed_reset,
    silicon_specific_heat,
    transient,
)
from latchopt.actuators.vbeam import VBeamActuator
from latchopt.errors import InputError

FITTED = VBeamActuator(resistivity=3.344e-5)  # docs/reset-demonstration.md: 15 V at 108 mA in air


def test_the_specific_heat_is_incropera_s_table():
    assert silicon_specific_heat(300.0) == 712.0 and silicon_specific_heat(1000.0) == 946.0
    assert silicon_specific_heat(700.0) == pytest.approx(0.5 * (867 + 913))
    assert np.all(np.diff(silicon_specific_heat(np.linspace(200, 1600, 50))) >= 0)


def test_a_long_pulse_ends_at_the_steady_solution():
    sol = transient(FITTED, 0.108 / 5, 0.05, steps=500)
    steady = FITTED.thermal(0.108 / 5)
    assert sol.temperatures == pytest.approx(steady.temperatures, abs=2e-3)
    assert sol.expansion[-1] == pytest.approx(steady.expansion, rel=1e-6)
    assert np.all(np.diff(sol.max_temperature) >= -1e-9)  # a constant current only heats


def test_the_first_instants_are_adiabatic():
    """Before heat reaches the anchor or the gap, the apex heats at J^2 rho0 / (rho_m c)."""
    act = VBeamActuator(resistivity_tc=0.0)
    i_beam, t = 0.02, 2e-7
    sol = transient(act, i_beam, t, steps=200)
    rate = (i_beam / act.area) ** 2 * act.resistivity / (SILICON_DENSITY * silicon_specific_heat(298.0))
    assert sol.temperatures[-1] - 298.0 == pytest.approx(rate * t, rel=5e-3)


def test_a_small_rise_decays_at_the_first_mode_s_rate():
    """A small current: the approach to steady state goes as exp(-lambda_1 t), lambda_1 the
    closed form of the half-beam's first mode plus the gap's loss."""
    act = VBeamActuator(resistivity_tc=0.0)
    rate = first_mode_rate(act)
    sol = transient(act, 1e-4, 12 / rate, steps=4000)
    gap = act.thermal(1e-4).max_temperature - sol.max_temperature
    t = sol.times
    window = (t > 3 / rate) & (t < 6 / rate)
    slope = -np.polyfit(t[window], np.log(gap[window]), 1)[0]
    assert slope == pytest.approx(rate, rel=0.01)
    assert 0.2e-3 < 1 / rate < 2e-3  # ~0.6 ms: Section 3.2.2's actuators cut off at 270-350 Hz


def test_the_time_stepping_meets_an_independent_scipy_integration():
    """The same heat equation, written out as an ODE system and integrated by solve_ivp (BDF)."""
    act, n, i_beam, t_end = FITTED, 50, 0.13 / 5, 4e-4
    half = act.segment_length
    dx = half / n
    J2 = (i_beam / act.area) ** 2

    def rhs(_t, rise):
        T = 298.0 + rise
        ks = silicon_conductivity(T)
        q = shape_factor(act.width, act.height, act.gap) * air_conductivity(T) / (act.gap * act.height)
        full = np.concatenate(([0.0], rise, [rise[-2]]))  # anchor, nodes, mirror node at the apex
        k_full = np.concatenate(([ks[0]], ks, [ks[-2]]))
        # the grid's conduction term as Eq 4.61 writes it: k_i (T_{i-1} - 2 T_i + T_{i+1}) / dx^2
        lap = k_full[1:-1] * (full[:-2] - 2 * full[1:-1] + full[2:]) / dx**2
        source = J2 * (act.resistivity + act.resistivity_tc * rise)
        return (lap - q * rise + source) / (SILICON_DENSITY * silicon_specific_heat(T))

    ref = solve_ivp(rhs, (0.0, t_end), np.zeros(n), method="BDF", rtol=1e-8, atol=1e-6)
    ours = transient(act, i_beam, t_end, steps=4000, elements=n)
    # backward Euler is first order: 4000 steps leave ~1e-4 of the rise
    assert ours.temperatures[1:] == pytest.approx(298.0 + ref.y[:, -1], rel=2e-4)


@pytest.fixture(scope="module")
def need():
    c = reset_check(SensorDesign.named("design2"), FITTED, mu=0.3)
    return c, FITTED.expansion_for(c.requirement.force, c.requirement.travel)


def test_a_shorter_stronger_pulse_resets_at_a_lower_peak_down_to_the_floor(need):
    check, expansion = need
    widths, peaks = [], []
    for current in (0.12, 0.15, 0.3, 1.0):
        w, p = pulse_width_for(FITTED, current, expansion)
        widths.append(w)
        peaks.append(p)
    assert np.all(np.diff(widths) < 0) and np.all(np.diff(peaks) < 0)
    assert peaks[0] < check.min_peak_temperature + 1  # a long pulse: the steady reset's peak
    assert check.min_peak_any_drive < peaks[-1] < check.min_peak_any_drive + 15  # 908 K against 897 K
    # below the steady reset's current no pulse of any width resets
    assert pulse_width_for(FITTED, 0.99 * check.min_current, expansion)[0] == math.inf


def test_the_current_for_a_pulse_is_the_inverse_of_its_width(need):
    check, expansion = need
    current, peak = current_for_pulse(FITTED, 1e-3, expansion)
    width, again = pulse_width_for(FITTED, current, expansion, steps=1600)
    assert width == pytest.approx(1e-3, rel=2e-3) and again == pytest.approx(peak, abs=0.1)
    r = pulsed_reset(check, 1e-3)
    assert r.current == pytest.approx(current) and r.steady_current == check.min_current < r.current
    assert r.floor < r.peak_temperature < r.steady_peak_temperature
    assert r.resettable  # the default limit, melting; under the 823 K plastic onset it is not
    onset = reset_check(SensorDesign.named("design2"), FITTED, mu=0.3, peak_temperature_limit="plastic-onset")
    assert pulsed_reset(onset, 1e-3).limited_by == "peak_temperature_limit"


@pytest.mark.parametrize("call, name", [
    (lambda: transient(FITTED, -1.0, 1e-3), "current_per_beam"),
    (lambda: transient(FITTED, 0.02, 0.0), "duration"),
    (lambda: transient(FITTED, 0.02, "1um"), "duration"),
    (lambda: transient(FITTED, 0.02, 1e-3, steps=0), "steps"),
    (lambda: current_for_pulse(FITTED, "1mA", 1e-6), "width"),
    (lambda: pulse_width_for(FITTED, 0.1, -1e-6), "expansion"),
    (lambda: transient("vbeam", 0.02, 1e-3), "VBeamActuator"),
])
def test_bad_transient_input_is_one_line(call, name):
    with pytest.raises(InputError) as info:
        call()
    assert name in str(info.value) and "\n" not in str(info.value)


def test_a_current_that_melts_the_beam_says_so():
    with pytest.raises(InputError, match="past the melting point"):
        transient(FITTED, 0.2, 1e-2, steps=100)

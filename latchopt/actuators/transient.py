"""The V-beam under a current pulse: the transient heat equation and the pulsed reset (issue 25).

Section 2.1.1: overheating of the reset actuators "can be avoided by using a reset signal with a
defined pulsewidth". The steady model of :mod:`.vbeam` (Eq 4.55-4.62) answers what a held current
does; a pulse needs time. Each beam's temperature T(x, t) obeys the heat equation whose steady
form is Eq 4.55,

    rho_m c(T) dT/dt = d/dx (k_s(T) dT/dx) - q(T) (T - T_inf) + J^2 rho_e(T),

on the same finite-difference grid of the half-beam (anchor at T_inf, the apex adiabatic), the
same properties (Eq 4.59-4.60, rho_e = rho0 + 4.7e-8 (T - T_inf), the air-gap loss q of the
shape factor, Eq 4.58, and the gas pressure of :mod:`.materials`), with

* rho_m = 2330 kg/m^3, the density of A.2.2/A.2.5 (``dens=2330``);
* c(T), the specific heat of silicon, from Incropera and DeWitt's Table A.1 (the thesis' ref
  [63], which it cites for the air conductivity of Eq 4.60): 712 J/kg K at 300 K to 992 at
  1500 K, interpolated linearly.

Time stepping is backward Euler (L-stable: the grid's fastest modes, ~ns, are damped, not
resolved), the properties and the Joule source taken at the previous iterate and iterated at
each step until no node moves by 1e-3 K, as Eq 4.61 is at steady state. A long pulse ends at
the steady solution of :meth:`VBeamActuator.thermal` (tested). The mechanics are quasi-static:
the V-beam's own resonance (~100 kHz for the thesis' beams) is far above the thermal rates
(~100 Hz-1 kHz), so the stroke at time t is that of the expansion Eq 4.62 at t.

**The pulsed reset.** A pulse of current I resets the latch once the expansion reaches the one
the reset needs (:meth:`VBeamActuator.expansion_for`, the load line at the end of the stroke);
:func:`pulse_width_for` is that time, :func:`current_for_pulse` the current whose pulse of a given
width just reaches it. The peak temperature at that moment falls with a shorter, stronger pulse
toward the floor of :meth:`VBeamActuator.uniform_temperature_for` (the uniform beam), which no
drive passes below.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import solve_banded
from scipy.optimize import brentq

from ..errors import InputError
from ..units import check_number, show
from .vbeam import SILICON_MELTING_POINT, VBeamActuator, conduction_bands

__all__ = ["SILICON_DENSITY", "silicon_specific_heat", "TransientSolution", "transient", "pulse_width_for",
           "current_for_pulse", "first_mode_rate", "PulsedReset", "pulsed_reset"]

#: kg/m^3, A.2.2 / A.2.5 ``dens=2330``
SILICON_DENSITY = 2330.0
#: Incropera and DeWitt (ref [63]), Table A.1, silicon: T (K) and c_p (J/kg K)
_CP_T = np.array([200.0, 300.0, 400.0, 600.0, 800.0, 1000.0, 1200.0, 1500.0])
_CP = np.array([556.0, 712.0, 790.0, 867.0, 913.0, 946.0, 967.0, 992.0])
_TOLERANCE_K = 1e-3  # per step, as the steady iteration of Eq 4.61
_MAX_ITERATIONS = 200
_MAX_STEPS = 200_000
_REFINEMENTS = 8


def silicon_specific_heat(T: Any) -> Any:
    """c_p (J/kg K) of silicon, Incropera and DeWitt Table A.1, linear between its rows (and held
    beyond them: 992 above 1500 K)."""
    return np.interp(T, _CP_T, _CP)


@dataclass(frozen=True, eq=False)
class TransientSolution:
    """One beam under a constant current from a cold start (SI): at each time, the hottest and
    mean temperatures and the half-beam's expansion (Eq 4.62); the last profile."""

    current: float  # A, through this beam
    times: np.ndarray  # s, 0 first
    max_temperature: np.ndarray  # K
    mean_temperature: np.ndarray  # K
    expansion: np.ndarray  # m
    positions: np.ndarray  # m, the half-beam's nodes
    temperatures: np.ndarray  # K at the last time


def _expansion(act: VBeamActuator, x: np.ndarray, rises: np.ndarray) -> float:
    """Eq 4.62, as :meth:`VBeamActuator.thermal` takes it."""
    return float(np.trapezoid(act.expansion_coefficient_at(act.ambient_temperature + rises) * rises, x))


def transient(act: VBeamActuator, current_per_beam: Any, duration: Any, *, steps: int = 400, elements: int = 200,
              until_expansion: float | None = None) -> TransientSolution:
    """Backward-Euler steps of the module's heat equation for one beam at ``current_per_beam``
    (A) from T_inf, ``steps`` equal steps over ``duration`` (s); stops after the step at which the
    expansion first reaches ``until_expansion`` (m), if given. Raises InputError past the
    melting point (the model has no state there)."""
    if not isinstance(act, VBeamActuator):
        raise InputError(f"actuator must be a VBeamActuator (got {show(act)})")
    i_beam = check_number("current_per_beam", current_per_beam, lo=0.0, hi=10.0, dimension="current")
    t_end = check_number("duration", duration, lo=0.0, lo_open=True, hi=10.0, dimension="time")
    steps = check_number("steps", steps, lo=1, hi=_MAX_STEPS, integer=True)
    n = check_number("elements", elements, lo=2, hi=100_000, integer=True)
    T_inf, half = act.ambient_temperature, act.segment_length
    dx, dt = half / n, t_end / steps
    x = np.linspace(0.0, half, n + 1)
    J2 = (i_beam / act.area) ** 2
    rise = np.zeros(n)  # T - T_inf at x[1:]; the anchor node is held at T_inf
    times, peaks, means, expansions = [0.0], [T_inf], [T_inf], [0.0]
    for k in range(1, steps + 1):
        old, guess = rise, rise
        for _ in range(_MAX_ITERATIONS):
            T = T_inf + guess
            ks, q = act.heat_paths(T)
            capacity = SILICON_DENSITY * silicon_specific_heat(T) / dt
            bands = conduction_bands(ks, q, dx)
            bands[1] += capacity  # backward Euler: rho_m c / dt on the diagonal
            source = J2 * (act.resistivity + act.resistivity_tc * guess) + capacity * old
            new = solve_banded((1, 1), bands, source)
            if not np.all(np.isfinite(new)) or T_inf + float(np.max(new)) >= SILICON_MELTING_POINT:
                raise InputError(f"current_per_beam = {show(i_beam)} A heats the beam past the melting point of "
                                 f"silicon (1687 K) within {k * dt:.3g} s")
            change = float(np.max(np.abs(new - guess)))
            guess = new
            if change < _TOLERANCE_K:
                break
        rise = guess
        rises = np.concatenate(([0.0], rise))
        times.append(k * dt)
        peaks.append(T_inf + float(np.max(rises)))
        means.append(T_inf + float(np.trapezoid(rises, x)) / half)
        expansions.append(_expansion(act, x, rises))
        if until_expansion is not None and expansions[-1] >= until_expansion:
            break
    return TransientSolution(i_beam, np.array(times), np.array(peaks), np.array(means), np.array(expansions), x,
                             T_inf + np.concatenate(([0.0], rise)))


def first_mode_rate(act: VBeamActuator) -> float:
    """The slowest decay rate (1/s) of a small temperature rise, properties at T_inf: conduction
    to the anchor in the half-beam's first mode, sin(pi x / L) (a fixed anchor and an adiabatic
    apex), plus the air gap's loss, (k_s (pi / L)^2 + q) / (rho_m c)."""
    T = np.array([act.ambient_temperature])
    ks, q = act.heat_paths(T)
    c = SILICON_DENSITY * float(silicon_specific_heat(T)[0])
    return float((ks[0] * (math.pi / act.length) ** 2 + q[0]) / c)


def pulse_width_for(act: VBeamActuator, current: Any, expansion: Any, *, max_duration: float = 0.2,
                    steps: int = 400) -> tuple[float, float]:
    """(width, peak): how long a pulse of total ``current`` (A, shared by the beams) must last for
    the half-beam expansion ``expansion`` (m), and the hottest node then (K), linear between the
    steps; (inf, steady peak) if it never gets there within ``max_duration`` (s). The steps are
    refined until the width spans at least ``steps`` / 2 of them."""
    need = check_number("expansion", expansion, lo=0.0, lo_open=True, hi=1e-3, dimension="length")
    i_beam = check_number("current", current, lo=0.0, lo_open=True, hi=10.0, dimension="current") / act.n_beams
    duration = check_number("max_duration", max_duration, lo=1e-7, hi=10.0, dimension="time")
    melted = None
    for _ in range(_REFINEMENTS):
        try:
            sol = transient(act, i_beam, duration, steps=steps, until_expansion=need)
        except InputError as exc:  # a step too long for this current overshoots: shorter steps
            melted, duration = exc, duration / 8
            continue
        melted = None
        e = sol.expansion
        if e[-1] < need:
            return math.inf, float(sol.max_temperature[-1])
        k = int(np.argmax(e >= need))
        if k >= steps // 2:
            break
        duration = float(sol.times[k]) * 1.5  # the width lies inside: resolve it with every step
    if melted is not None:
        raise melted
    k = int(np.argmax(e >= need))
    f = (need - e[k - 1]) / (e[k] - e[k - 1])
    width = float(sol.times[k - 1] + f * (sol.times[k] - sol.times[k - 1]))
    peak = float(sol.max_temperature[k - 1] + f * (sol.max_temperature[k] - sol.max_temperature[k - 1]))
    return width, peak


def current_for_pulse(act: VBeamActuator, width: Any, expansion: Any, *, steps: int = 400) -> tuple[float, float]:
    """(current, peak): the smallest total current (A) whose pulse of ``width`` (s) reaches the
    half-beam ``expansion`` (m) at its end, and the hottest node then (K); brentq on the current
    (the expansion at a given time rises with it). Raises InputError when even the current that
    nearly melts the beam in that time falls short."""
    width = check_number("width", width, lo=1e-7, hi=1.0, dimension="time")
    need = check_number("expansion", expansion, lo=0.0, lo_open=True, hi=1e-3, dimension="length")

    def short(current: float) -> float:
        try:
            return need - float(transient(act, current / act.n_beams, width, steps=steps).expansion[-1])
        except InputError:  # melted before the end: it overshoots
            return -need

    lo, hi = 0.0, 1e-3
    while short(hi) > 0:
        lo, hi = hi, 2 * hi
        if hi > 10.0:
            raise InputError(f"no current below 10 A reaches the expansion {need:.3g} m in {width:g} s")
    current = float(brentq(short, lo, hi, rtol=1e-9, xtol=1e-9))
    try:
        sol = transient(act, current / act.n_beams, width, steps=steps)
    except InputError:
        raise InputError(f"a pulse of {width:g} s reaches the expansion {need:.3g} m only past the melting point "
                         "of silicon") from None
    return current, float(sol.max_temperature[-1])


@dataclass(frozen=True)
class PulsedReset:
    """A reset by a current pulse of ``width`` (s): the current (A) and the hottest node at the end
    of the pulse (K), beside the steady reset's current and peak and the floor of any drive (K);
    the verdict under the check's limits: the peak at the pulse's end against its peak limit,
    then (with its buckling check) the Euler load, which is the held reset's (the same expansion
    at the end of the stroke, so the same forces)."""

    width: float
    current: float
    peak_temperature: float
    steady_current: float
    steady_peak_temperature: float
    floor: float
    limited_by: str = ""

    @property
    def resettable(self) -> bool:
        return self.limited_by == ""


def pulsed_reset(check, width: Any, *, steps: int = 400) -> PulsedReset:
    """The reset of a :class:`~latchopt.actuators.reset.ResetCheck` of a V-beam by a pulse of
    ``width`` (s): the same stroke and force, reached at the end of the pulse."""
    act = check.actuator
    if not isinstance(act, VBeamActuator):
        raise InputError("a pulsed reset is modelled for the V-beam actuator only")
    req = check.requirement
    need = act.expansion_for(req.force, req.travel)
    current, peak = current_for_pulse(act, width, need, steps=steps)
    limited = ("peak_temperature_limit" if peak > check.peak_temperature_limit
               else "buckling" if check.check_buckling and check.buckling_ratio > 1 else "")
    return PulsedReset(float(width), current, peak, check.min_current, check.min_peak_temperature,
                       check.min_peak_any_drive, limited)

"""Plain scipy ``solve_ivp`` implementation of the printed A.2.5 equations (reference only).

This is the MATLAB structure translated directly: one right-hand side per phase with
sign() and max(delta, 0) inside, ode45-style terminal events (y = yc / y = ybar rising,
v = 0 falling) and the same end time. It shares nothing with the compiled kernel but the
lumped parameters, so agreement between the two is a real check. It is slow: the contact
mode is 12-16 MHz and the switches are stepped across, so an explicit method must take
nanosecond steps. Used by the tests (marked slow where it takes minutes) and benchmarks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ..design import LumpedParameters, SensorDesign
from ..pulses import G, Pulse, half_sine

__all__ = ["reference_simulate", "ReferenceResult"]


@dataclass(frozen=True)
class ReferenceResult:
    outcome: str
    contact_time: float
    end_time: float
    end_travel: float
    end_velocity: float
    nfev: int

    @property
    def latched(self) -> bool:
        return self.outcome == "latched"


def reference_simulate(design: SensorDesign | LumpedParameters, accel_g: float, mu: float, *,
                       pulse: Pulse | None = None, rtol: float = 1e-10, atol_position: float = 1e-14,
                       atol_velocity: float = 1e-9, method: str = "DOP853") -> ReferenceResult:
    lp = design if isinstance(design, LumpedParameters) else design.lumped()
    pulse = pulse if pulse is not None else half_sine()
    amp = accel_g * G
    T = pulse.duration
    t_end = T + 1.0 / lp.natural_frequency
    M, k, m, kl, kax, kc = lp.M, lp.k, lp.m, lp.kl, lp.kaxial, lp.kc
    r, di, ybar = lp.r, lp.di, lp.ybar

    def accel(t):
        return amp * float(pulse(t)) if pulse.kind != "half-sine" else (amp * math.sin(math.pi * t / T) if t <= T else 0.0)

    def shock_init(t, s):  # A.2.5 shock_init
        return [s[1], accel(t) - k * s[0] / M, 0.0, 0.0]

    def latchfr(t, s):  # A.2.5 latchfr
        y, v, x, u = s
        yl = ybar - y
        d = math.sqrt(yl * yl + (r + di + x) ** 2)
        int2 = 2 * r - d
        theta = math.asin(yl / (2 * r - int2))  # before clamping, as printed
        if int2 < 0:
            int2 = 0.0
        kl_eff = 1.0 / (math.cos(theta) ** 2 / kl + math.sin(theta) ** 2 / kax)
        fn = (kl_eff + kc) * int2
        ydd = (accel(t) - k * y / M - 2 * fn * yl / d / M
               - np.sign(v) * 2 * mu * fn * (r + di + x) / (2 * r - int2) / M)
        xdd = (-kl * x + kc * int2 * (r + di + x) / d - np.sign(u) * mu * fn * math.sin(theta)) / m
        return [v, ydd, u, xdd]

    def reach(level):
        def ev(t, s):
            return s[0] - level
        ev.terminal = True
        ev.direction = 1
        return ev

    def stop(t, s):
        return s[1]
    stop.terminal = True
    stop.direction = -1

    atol = [atol_position, atol_velocity, atol_position, atol_velocity]
    # pre-contact: the pulse end is a kink, so integrate the two pieces separately
    s0 = np.zeros(4)
    nfev = 0
    t0 = 0.0
    contact_time = math.nan
    for seg_end in (min(T, t_end), t_end):
        if seg_end <= t0:
            continue
        sol = solve_ivp(shock_init, (t0, seg_end), s0, method=method, rtol=rtol, atol=atol,
                        events=[reach(lp.yc), stop], max_step=T / 50, t_eval=[seg_end])
        nfev += sol.nfev
        if sol.status == 1:
            if len(sol.t_events[1]):
                return ReferenceResult("stopped", math.nan, sol.t_events[1][0], sol.y_events[1][0][0], 0.0, nfev)
            contact_time = sol.t_events[0][0]
            s0 = sol.y_events[0][0]
            t0 = contact_time
            break
        s0, t0 = sol.y[:, -1], seg_end
    else:
        return ReferenceResult("timed out", math.nan, t_end, s0[0], s0[1], nfev)
    for seg_end in ((T, t_end) if t0 < T else (t_end,)):
        # t_eval at the end only: millions of nanosecond steps are not kept in memory
        sol = solve_ivp(latchfr, (t0, seg_end), s0, method=method, rtol=rtol, atol=atol,
                        events=[reach(ybar), stop], first_step=1e-12, max_step=1e-7, t_eval=[seg_end])
        nfev += sol.nfev
        if sol.status == 1:
            if len(sol.t_events[0]):
                return ReferenceResult("latched", contact_time, sol.t_events[0][0], ybar, sol.y_events[0][0][1], nfev)
            return ReferenceResult("stopped", contact_time, sol.t_events[1][0], sol.y_events[1][0][0], 0.0, nfev)
        s0, t0 = sol.y[:, -1], seg_end
    return ReferenceResult("timed out", contact_time, t_end, s0[0], s0[1], nfev)

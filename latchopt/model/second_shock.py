"""Does it stay latched? A second shock on a latched sensor (thesis Section 3.1.4).

The latched state is A.2.5 ``shock_final``: the mass at rest on the flat backs of both latches
(y_l = 2 kaxial ybar / (k + 2 kaxial), just short of ybar), the contact a spring kaxial per
latch, the printed mass damping zm (as the kernel's post-latch phase). A second shock:

* **in the latching direction** (+y, away from the latch backs) lifts the mass off them, and
  the circuit opens (Section 3.1.4: "the electrical contact between the mass and latch can be
  momentarily lost due to a subsequent acceleration in the latching direction"). Nothing
  unlatches the mass: it moves on toward the frame stop and comes back onto the latches.
  Statically it lifts off when M a exceeds the suspension's pull k ybar (plus any adhesion of
  the contact, 2 F_ad): ``static_liftoff_g``. ``opening_g`` is the smallest amplitude of the
  given pulse that opens the contact, from the latched state's equation of motion,

      M y'' = M a(t) - k y - c y' - 2 kaxial (y - ybar)   while closed (y < ybar + F_ad / kaxial),

  (linear while closed, so one scipy.signal.lsim response gives it; :func:`opens` integrates it
  directly with DOP853 as a check): for a pulse much longer than the contact's period
  (2 pi / sqrt((k + 2 kaxial) / M), ~10 us) it tends to the static lift-off;
* **against the latches** (-y) presses the mass harder onto them: the contact cannot open,
  and the mass is freed only if a latch gives way. ``unlatch_reverse_g`` is the quasi-static
  reverse shock at which a latch buckles or breaks, the survival shortfall at zero
  (:mod:`latchopt.model.survival`, the same K and factor; fracture of the eccentric column
  usually comes a few per cent before its Euler load).

Adhesion. Section 3.1.4 measured loss of contact of a latched Design 1 first at 53.7 g (the
lowest level observed: an upper bound on the opening level) and, with larger pulses, "at a
similar acceleration level": the contact opens near a fixed level, about twice the static
lift-off of the design values (26.9 g). The metallised contacts (Au on Au, Section 2.3) may
adhere; ``adhesion`` (N per latch, default 0: no source gives a value) holds the contact
closed until the pull on it exceeds F_ad. docs/fidelity.md gives the adhesion that would
account for the 53.7 g, as a diagnostic, not a default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..units import check_number
from .design import SensorDesign
from .dynamics.simulate import POST_LATCH_ZM
from .pulses import G, Pulse, half_sine, pulse_shape

__all__ = ["SecondShock", "second_shock", "opens", "latched_rest", "peak_response"]



@dataclass(frozen=True)
class SecondShock:
    """A latched sensor under a second shock (g, N, s).

    Attributes
    ----------
    static_liftoff_g : (k ybar + 2 F_ad) / (M g), the forward level that lifts the mass off
    opening_g : smallest amplitude of ``pulse`` in the latching direction that opens the contact
    unlatch_reverse_g : reverse shock at which a latch gives way, buckling or breaking, at the
        safety factor (the survival shortfall reaches 0; -inf: it gives way at rest)
    preload : the latched contact force on one latch at rest (N)
    adhesion : F_ad per latch (N)
    peak_response : the pulse's dynamic amplification of the closed contact (:func:`peak_response`)
    """

    static_liftoff_g: float
    opening_g: float
    unlatch_reverse_g: float
    preload: float
    adhesion: float
    pulse_kind: str
    pulse_duration: float
    peak_response: float

    def to_dict(self) -> dict:
        return {"static_liftoff_g": self.static_liftoff_g, "opening_g": self.opening_g,
                "unlatch_reverse_g": self.unlatch_reverse_g, "preload_N": self.preload, "adhesion_N": self.adhesion,
                "pulse": {"kind": self.pulse_kind, "duration_s": self.pulse_duration},
                "peak_response": self.peak_response}


def latched_rest(design: SensorDesign) -> float:
    """y_l (m): where the latched mass rests on both latches (A.2.5 shock_final at a = 0)."""
    lp = design.lumped()
    return lp.latched_travel


def opens(design: SensorDesign, accel_g: float, pulse: Pulse, *, adhesion: float = 0.0,
          damping: float = 0.0) -> bool:
    """True when a forward pulse of ``accel_g`` lifts the latched mass off the latch backs."""
    from scipy.integrate import solve_ivp

    lp = design.lumped()
    c = damping + 2 * POST_LATCH_ZM * math.sqrt(lp.k / lp.M)  # the kernel's post-latch damping
    omega = math.sqrt((lp.k + 2 * lp.kaxial) / lp.M)
    zeta = c / (2 * lp.M * omega)
    # while closed the latched mass is a linear oscillator about its rest point y_l:
    # u'' + 2 zeta omega u' + omega^2 u = a(t), u = y - y_l. Scaled by the static lift-off
    # u_s = ybar - y_l = k ybar / (k + 2 kaxial) (nm) and time by 1/omega, so the tolerances
    # act on the nm compression, not on the 150 um travel
    u_s = lp.ybar - latched_rest(design)
    drive = accel_g * G / (omega**2 * u_s)  # the pulse's static deflection, in units of u_s
    u_open = 1.0 + adhesion / (lp.kaxial * u_s)
    code, dur, times, shape = pulse.code, pulse.duration, pulse.times, pulse.shape
    if drive * 1.0 < u_open / 2.5:  # no pulse amplifies a static load more than twice: cannot open
        return False

    def rhs(tau, s):
        u, w = s
        return [w, drive * pulse_shape(tau / omega, code, dur, times, shape)[0] - 2 * zeta * w - u]

    def lift(tau, s):
        return s[0] - u_open

    lift.terminal = True  # type: ignore[attr-defined]
    lift.direction = 1  # type: ignore[attr-defined]
    # to the pulse's end and one free period after it (the overshoot of a short pulse comes after)
    sol = solve_ivp(rhs, (0.0, dur * omega + 2 * math.pi), [0.0, 0.0], method="DOP853", events=lift, rtol=1e-10,
                    atol=1e-12, max_step=0.05)  # an excursion past u_open lasts ~sqrt(2 eps) rad
    return bool(sol.t_events[0].size)


def peak_response(design: SensorDesign, pulse: Pulse, *, damping: float = 0.0) -> float:
    """The largest closed-contact deflection u / u_static of the latched mass under ``pulse``
    (1 for a slow pulse; up to ~1.8 for one near the contact's period: the shock response
    spectrum of the linear oscillator the closed contact is). The exact discrete propagation
    of the oscillator (the matrix exponential of its first-order-hold augmentation, as
    scipy.signal.lsim does, which the tests compare), to the pulse's end and two periods after it;
    512 samples per contact period, or for a pulse longer than 60 periods (whose response is
    quasi-static: its residual ringing is ~T / duration) 64 per period or 4000 per pulse, at
    most T / 8 apart."""
    from scipy.linalg import expm

    lp = design.lumped()
    c = damping + 2 * POST_LATCH_ZM * math.sqrt(lp.k / lp.M)  # the kernel's post-latch damping
    omega = math.sqrt((lp.k + 2 * lp.kaxial) / lp.M)
    zeta = c / (2 * lp.M * omega)
    period = 2 * math.pi / omega
    # a short pulse's peak is a narrow crest of the ringing: 512 samples per period put a sample
    # within (pi / 512)^2 / 2 = 2e-5 of it; a long pulse's is broad and quasi-static
    dt = period / 512 if pulse.duration < 60 * period else min(max(period / 64, pulse.duration / 4000), period / 8)
    end = pulse.duration + 2 * period
    t = np.linspace(0.0, end, int(end / dt) + 2)
    f = pulse(t)
    h = t[1] - t[0]
    # x' = A x + b f(t), f linear between samples: expm of [[A h, b h, 0], [0, 0, 1], [0, 0, 0]]
    aug = np.zeros((4, 4))
    aug[0, 1] = h
    aug[1, 0], aug[1, 1], aug[1, 2] = -(omega**2) * h, -2 * zeta * omega * h, omega**2 * h
    aug[2, 3] = 1.0
    e = expm(aug)
    phi, g1, g2 = e[:2, :2], e[:2, 2], e[:2, 3]
    x = np.zeros(2)
    peak = 0.0
    for k in range(len(t) - 1):
        x = phi @ x + g1 * f[k] + g2 * (f[k + 1] - f[k])
        peak = max(peak, x[0])
    return float(peak)


def _unlatch_reverse_g(design: SensorDesign, k: float, sf: float) -> float:
    """The reverse shock (g) at which a latch gives way, buckling or breaking (the survival
    shortfall reaches 0, :mod:`latchopt.model.survival`); -inf when it gives way at rest."""
    from scipy.optimize import brentq

    from .survival import MAX_SHOCK_G, latch_survival

    def shortfall(g: float) -> float:
        return latch_survival(design, reverse_shock_g=g, effective_length_factor=k, safety_factor=sf).shortfall

    if shortfall(0.0) >= 0:
        return -math.inf
    if shortfall(MAX_SHOCK_G) < 0:
        return math.inf
    return float(brentq(shortfall, 0.0, MAX_SHOCK_G, xtol=1e-3))


def second_shock(design: SensorDesign, *, pulse: Pulse | None = None, adhesion: float = 0.0, damping: float = 0.0,
                 effective_length_factor: float = 2.0, safety_factor: float = 1.0) -> SecondShock:
    """The opening level of a forward second shock and the reverse shock that frees the mass.

    While the contact is closed the latched mass is linear, so the opening amplitude is the
    static one divided by the peak response (:func:`peak_response`): one integration, exact to
    the sampling; :func:`opens` checks it by a direct, nonlinear-ready integration.
    """

    if not isinstance(design, SensorDesign):
        raise ValueError(f"design must be a SensorDesign (got {design!r})")
    pulse = pulse if pulse is not None else half_sine()
    if not isinstance(pulse, Pulse):
        raise ValueError(f"pulse must be a Pulse (got {pulse!r})")
    if pulse.kind == "sampled" and float(np.min(pulse.shape)) < 0:
        raise ValueError("pulse: a second shock in the latching direction has a shape >= 0 (this one goes "
                         "negative); a shock toward the latches only presses the contact (unlatch_reverse_g)")
    adhesion = check_number("adhesion", adhesion, lo=0.0, hi=1.0, dimension="force")
    damping = check_number("damping", damping, lo=0.0, hi=1e3)
    lp = design.lumped()
    # quasi-static opening: M a = k y + 2 kaxial (y - ybar) at y = ybar + F_ad / kaxial
    static = (lp.k * (lp.ybar + adhesion / lp.kaxial) + 2 * adhesion) / (lp.M * G)
    peak = peak_response(design, pulse, damping=damping)
    unlatch = _unlatch_reverse_g(design, effective_length_factor, safety_factor)
    y_l = latched_rest(design)
    return SecondShock(static_liftoff_g=static, opening_g=static / peak if peak > 0 else math.inf,
                       unlatch_reverse_g=unlatch, preload=lp.k * y_l / 2,
                       adhesion=adhesion, pulse_kind=pulse.kind, pulse_duration=pulse.duration, peak_response=peak)

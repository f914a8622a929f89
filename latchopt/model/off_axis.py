"""Shocks off the sensor's axis: the threshold against the angle in the plane (issue 23; Section 6.3).

"How the sensor responds to both cross-axis shocks and slight variations in the angle of the
applied shock from the sensor axis" is left open by the thesis (Section 6.3). A shock of
magnitude A at an angle theta in the plane of the wafer is split:

* its axial part A cos(theta) drives the mass along the motion, as any shock does;
* its transverse part A sin(theta) moves the mass across the motion by
  u(t) = M A sin(theta) a(t) / k_across, k_across the suspension's transverse stiffness from
  its meander (:mod:`latchopt.model.suspension`, 44 N/m for Design 2 against 1.3 N/m along);
* the latch the mass moves towards then overlaps it by u more, the other by u less (per-latch
  offsets di -+ u), each pushing on the mass with its own force (:mod:`.dynamics.one_dof_full`).

The threshold is the smallest magnitude A that latches. Were the offsets to stay equal, it
would be T(0) / cos(theta) exactly (the axial part alone decides); the two offsets' effects
cancel to first order in u, so the departure from T(0) / cos(theta) is second order and
positive (the latch force is convex in the overlap).

**Assumptions** (what is kept and what is neglected, and why):

* the latches are slaved to the mass (the single-factor 1DOF model under "full", a cheap
  fidelity: 0.002-0.31 % below the 2DOF threshold on the Table 4.3 box at mu 0.3-0.6,
  docs/criterion.md). The 2DOF kernel moves both latches in unison (A.2.5's factor 2); per-latch
  offsets there are to come, so off-axis thresholds are of the 1DOF model and an angle of 0 is
  that model's axial threshold bit for bit;
* u is quasi-static, in phase with the drive: the transverse mode (sqrt(k_across / M) / 2 pi,
  2 kHz for Design 2) is well above a ms pulse's content, so its dynamic overshoot is of order
  (f_pulse / f_across)^2, under 1 % for the thesis' 5.9 ms;
* the latches' own push across the motion (their contact forces' x components, ~2 kl while in
  contact against k_across) and friction across the motion are neglected: they would reduce u by
  ~10-20 % for Design 2, which moves the (second-order) departure by ~20-40 %;
* the mass does not rotate (the four flexures are mirror images, :mod:`.suspension`).

**Out of the plane** (z shocks): the model has no z motion and cannot say how a sensor
latches under one. It can say how far a z shock moves the mass out of the plane
(:attr:`~latchopt.model.suspension.SuspensionStiffness.out_of_plane`): the latch and the mass
share the device layer of thickness t, so an out-of-plane offset near t is one at which they
may miss each other (:func:`out_of_plane_travel_per_g`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..errors import IntegrationError
from .design import SensorDesign
from .pulses import G, Pulse
from .suspension import suspension_stiffness
from .threshold import latch_threshold

__all__ = ["OffAxisThreshold", "AngleCurve", "threshold_at_angle", "angle_curve", "cross_axis_sensitivity",
           "out_of_plane_travel_per_g", "DEPARTURE", "CROSS_AXIS_SPAN"]

#: the departure from T(0)/cos(theta) reported as "the first angle" (1 %, issue 23)
DEPARTURE = 0.01
#: the cross-axis sensitivity's angle span (rad): +-5 degrees
CROSS_AXIS_SPAN = math.radians(5.0)
_MODEL: dict[str, Any] = dict(model="1dof-single", criterion="full")


@dataclass(frozen=True)
class OffAxisThreshold:
    """The threshold (g, the shock's magnitude) at ``angle`` (rad), beside the axial limit."""

    angle: float  # rad
    threshold_g: float  # inf when it does not latch below max_g
    axial_g: float  # T(0), the same model's axial threshold
    transverse_travel: float  # m: the largest u at the threshold, M T g sin(angle) / k_across
    offset: float  # m: the latches' offset di
    failure: str = ""  # why the search failed (angle_curve only; the threshold is then nan)

    @property
    def axial_limit_g(self) -> float:
        """T(0) / cos(angle): the threshold were the latches' offsets to stay equal."""
        return self.axial_g / math.cos(self.angle)

    @property
    def departure(self) -> float:
        """T(angle) cos(angle) / T(0) - 1: what the transverse travel adds."""
        return self.threshold_g / self.axial_limit_g - 1.0

    @property
    def in_range(self) -> bool:
        """|u| < di: the near latch's tip has not passed the mass corner's centre line (beyond,
        the contact geometry of Eq 4.13 no longer describes the engagement)."""
        return abs(self.transverse_travel) < self.offset


def _travel(design: SensorDesign, accel_g: float, angle: float) -> float:
    """The largest transverse travel (m) of a shock of ``accel_g`` at ``angle``: its peak."""
    return design.lumped().M * accel_g * G * math.sin(angle) / suspension_stiffness(design).transverse


def threshold_at_angle(design: SensorDesign, angle: float, mu: float = 0.3, *, pulse: Pulse | None = None,
                       xtol_g: float = 0.01, max_g: float = 1000.0, axial_g: float | None = None) -> OffAxisThreshold:
    """The latching threshold of a shock at ``angle`` (rad, |angle| < pi/2) in the plane; see the
    module docstring. ``axial_g`` reuses an already found T(0) of the same model."""
    if axial_g is None:
        axial_g = latch_threshold(design, mu, pulse=pulse, xtol_g=xtol_g, max_g=max_g, **_MODEL).threshold_g
    r = latch_threshold(design, mu, pulse=pulse, xtol_g=xtol_g, max_g=max_g, angle=angle, **_MODEL)
    t = r.threshold_g if r.latches else math.inf
    u = _travel(design, t, angle) if math.isfinite(t) else math.inf
    return OffAxisThreshold(angle, t, axial_g, u, design.lumped().di)


@dataclass(frozen=True)
class AngleCurve:
    """Thresholds against the angle (rad), and the first angle where they depart from
    T(0)/cos(theta) by more than DEPARTURE (None when no angle of the range does)."""

    points: tuple[OffAxisThreshold, ...]
    first_departure: float | None  # rad, to within 0.1 degree

    @property
    def axial_g(self) -> float:
        return self.points[0].axial_g


def angle_curve(design: SensorDesign, angles, mu: float = 0.3, *, pulse: Pulse | None = None,
                xtol_g: float = 0.01, max_g: float = 1000.0, progress=None) -> AngleCurve:
    """:func:`threshold_at_angle` at each of ``angles`` (rad, increasing, from 0), and the first
    angle where the departure exceeds DEPARTURE, bisected to 0.1 degree between the grid's points."""
    angles = [float(a) for a in angles]
    axial = latch_threshold(design, mu, pulse=pulse, xtol_g=xtol_g, max_g=max_g, **_MODEL).threshold_g
    points = []
    for k, a in enumerate(angles):
        if progress is not None:
            progress(f"angle {math.degrees(a):g} deg ({k + 1}/{len(angles)})")
        try:
            points.append(threshold_at_angle(design, a, mu, pulse=pulse, xtol_g=xtol_g, max_g=max_g, axial_g=axial))
        except IntegrationError as exc:  # far off the axis the near latch self-locks: the curve ends there
            points.append(OffAxisThreshold(a, math.nan, axial, math.nan, design.lumped().di, str(exc)))
    first = None
    for lo, hi in zip(points, points[1:], strict=False):
        if hi.failure or lo.failure:
            break
        if hi.departure > DEPARTURE >= lo.departure:
            a, b = lo.angle, hi.angle
            while b - a > math.radians(0.1):
                c = 0.5 * (a + b)
                mid = threshold_at_angle(design, c, mu, pulse=pulse, xtol_g=xtol_g, max_g=max_g, axial_g=axial)
                a, b = (c, b) if mid.departure <= DEPARTURE else (a, c)
            first = b
            break
    return AngleCurve(tuple(points), first)


def cross_axis_sensitivity(design: SensorDesign, mu: float = 0.3, *, pulse: Pulse | None = None,
                           span: float = CROSS_AXIS_SPAN, xtol_g: float = 0.01, max_g: float = 1000.0) -> float:
    """(T(span) - T(0)) / T(0): the threshold's spread over +-span (T is even in the angle and
    smallest on the axis)."""
    r = threshold_at_angle(design, span, mu, pulse=pulse, xtol_g=xtol_g, max_g=max_g)
    return r.threshold_g / r.axial_g - 1.0


def out_of_plane_travel_per_g(design: SensorDesign) -> float:
    """The mass's quasi-static travel out of the plane (m) per g of a z shock, relative to its
    latches (each moves too, by m g / kl_z): M g / k_z - m g / kl_z, kl_z = kl (t / wl)^2."""
    lp = design.lumped()
    s = suspension_stiffness(design)
    wl = design.wl - design.etch_bias
    kl_z = lp.kl * (design.t / wl) ** 2
    return lp.M * G / s.out_of_plane - lp.m * G / kl_z

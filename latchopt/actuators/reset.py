"""The reset check: can this sensor be reset by this actuator? (thesis Sections 2.1-2.2, issue 15).

The sensor is reset by thermal actuators that "push against the latches to disengage them from
the mass"; they are "not connected to the latches; there is a gap of 3 um in between them"
(Section 2.1); "during reset, the actuators push the latches out of the path of the mass"
(Section 3.1.3), and "the latch slides out of the way of the mass during the reset operation"
(Section 2.1.1: a Class 4, sliding-contact device). What a reset needs follows from the latch
contact geometry of the 1DOF/2DOF models (Eq 4.1-4.26, A.2.2/A.2.5) and the latched state of
A.2.5 ``shock_final``:

* **Deflection.** The latch tip and the mass' catch are cylinders of radius r whose centres are
  r + di + x apart across the sensing axis (x the latch deflection; A.2.5 ``D``). At the latched
  position (theta = 0) the 1DOF kinematics give the latch deflection 2r cos(theta) - r - di =
  r - di (A.2.2 ``latchfr``): that is the lateral overlap of the catch on the latch's flat back.
  The latch tip must be pushed out by ``deflection = r - di`` to clear it, after the actuator
  has closed the 3 um gap: ``travel = gap + deflection``.
* **Force.** The latch bends as a cantilever of tip stiffness kl (Eq 4.30, one latch), so the
  elastic part is ``kl deflection``. In the latched state the suspension holds the mass against
  the flat backs of both latches (Section 2.1, "the mass comes to rest against the flat back
  surface of the latches"); the static equilibrium of A.2.5 ``shock_final`` (k y + 2 kaxial
  (y - ybar) = 0) puts the mass at y_l = 2 kaxial ybar / (k + 2 kaxial), and each latch carries
  the normal force ``preload = k y_l / 2`` (the factor 2: two latches, as in Eq 4.16-4.26).
  Sliding the latch tip across the catch (Section 2.1.1) costs ``friction_force = mu preload``:
  A.2.5 ``shock_final`` has exactly this term, commented out, in the latch equation,
  ``xdd=-kl*y(3)/m-sign(y(4))*mu*F/m`` with F = kaxial (y - ybar) the latched normal force.
  ``force = kl deflection + mu preload`` at full deflection, where the elastic part is largest.
* **Push point.** The actuator pushes the latch at ``push_point`` a from its anchor (default the
  tip, a = ll). The catch, and with it the friction mu N, stays at the tip. A cantilever of
  length ll with a point load P at a and the friction F at the tip moves its tip by
  P a^2 (3 ll - a) / (6 EI) - F ll^3 / (3 EI) (the standard cantilever formulas, superposed);
  the tip must move by the deflection d, so P = (kl d + F) 2 ll^3 / (a^2 (3 ll - a)), kl = 3 EI /
  ll^3, and the push point moves by P a^3 / (3 EI) - F a^2 (3 ll - a) / (6 EI). Nearer the anchor
  the push needs more force; its stroke is shorter where the latch's own stiffness dominates the
  need (Design 2: 17 um at 300 um against 25 um at the tip), longer where the friction does (the
  Table 4.4 latch, kl 0.1 N/m: 64 um there), since the catch's friction then bends the latch
  back against the push. At the tip both reduce to kl d + F and d.
* **Actuator.** Both thesis actuators are linear springs loaded by a thermal force: at travel s
  the available force is ``blocked - k_act s`` (the load line of Eq 3.4; Section 3.2.1). The
  rotational actuator (Section 2.2, 4.8) gives blocked = torque / r2 and k_act = k_theta / r2^2
  (Eq 4.68-4.69), the V-beam (Section 4.7) its blocked force and n times Eq 4.53. The latch is
  released at a current I when ``blocked(I) - k_act travel >= force``: the actuator's force
  falls and the latch's need rises along the stroke, so the end of the stroke decides.
* **Limits.** Buckling: Section 2.1.1 asks that "the output force generated is sufficient to
  reset the latch and the axial load on each beam does not exceed the Euler buckling load".
  The peak temperature, by name (:data:`TEMPERATURE_LIMITS`) or in K: by default ``"melting"``,
  the edge of the electro-thermal model, as the thesis limits its thermal actuators: "the two
  constraints on the high end ... are overheating that can melt the actuator and buckling"
  (Section 3.3, of the V-beams), and "plastic deformation is not considered because there is no
  reliable relationship between yield stress and temperature available" (Section 4.8.1).
  ``"plastic-onset"`` (823.15 K, "plastic deformation at temperatures above about 550 C",
  Section 4.8, refs 65-66) is the earlier default, kept by name: it contradicts the thesis'
  own V-beam resets (Section 2.4, 93 cycles), whose measured resistance puts the beams' mean
  above 890 K for Section 2.3's resistivity, and which no drive of this V-beam can deliver
  below ~897 K (:attr:`ResetCheck.min_peak_any_drive`; docs/reset-demonstration.md). Every
  check reports whether its peak passes 823 K (``above_plastic_onset``). Current and power caps.

Everything is per latch and per actuator: one actuator on each side pushes the one engaged latch
there, both driven alike (Fig 2.1: "the reset actuators are at the far left and far right"); the
power of the device is twice the power reported. SI units throughout: m, N, N/m, A, V, W, K.
docs/actuators-reset.md explains the assumptions and the table of the thesis designs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from scipy.optimize import brentq

from ..errors import InputError, IntegrationError
from ..model.design import SensorDesign
from ..units import check_number, show
from .rotational import RotationalActuator, solve
from .vbeam import SILICON_MELTING_POINT, VBeamActuator

__all__ = [
    "ACTUATORS",
    "ResetRequirement",
    "ActuatorOutput",
    "ResetCheck",
    "Actuator",
    "actuator_named",
    "reset_requirement",
    "actuator_output",
    "reset_check",
    "RESET_GAP",
    "PLASTIC_LIMIT",
    "MELTING_LIMIT",
    "TEMPERATURE_LIMITS",
    "DEFAULT_TEMPERATURE_LIMIT",
    "temperature_limit",
]

Actuator = RotationalActuator | VBeamActuator

#: The thesis' reset actuators: A.2.1's rotational actuator (Section 2.2, 4.8) and the five-beam
#: 3 deg V-beam of Sections 2.1 / 3.3 (the defaults of :class:`VBeamActuator`).
ACTUATORS: dict[str, Actuator] = {
    "rotational-thesis": RotationalActuator(),
    "vbeam-thesis": VBeamActuator(),
}

#: m, the gap between reset actuator and latch (Section 2.1: "a gap of 3 um in between them").
RESET_GAP = 3e-6
#: K, about 550 C: "plastic deformation at temperatures above about 550 C" (Section 4.8).
PLASTIC_LIMIT = 823.15
#: K, silicon's melting point, the electro-thermal model's edge: "overheating that can melt the
#: actuator" (Section 3.3)
MELTING_LIMIT = SILICON_MELTING_POINT
#: the named peak-temperature limits of a reset check (K)
TEMPERATURE_LIMITS: dict[str, float] = {"melting": MELTING_LIMIT, "plastic-onset": PLASTIC_LIMIT}
#: the reset check's default: the thesis' own limits of its thermal actuators (module docstring)
DEFAULT_TEMPERATURE_LIMIT = "melting"

_FIRST_CURRENT = 1e-3  # A, the first step of the bracket search
_MAX_DOUBLINGS = 40
_BOUNDARY_STEPS = 60  # bisections of the edge of the electro-thermal model


# ---- the requirement ------------------------------------------------------------------------
@dataclass(frozen=True)
class ResetRequirement:
    """What one latch needs to let the mass go (SI). See the module docstring for the sources.

    Attributes
    ----------
    deflection : latch tip deflection that clears the catch, r - di (m) (A.2.2: 2r cos 0 - r - di)
    gap : actuator-latch gap closed before the latch moves (m), 3 um (Section 2.1)
    travel : actuator stroke at release, gap + deflection (m)
    latch_force : kl deflection (N), Eq 4.30 stiffness of one latch
    preload : normal force of the latched mass on one latch, k y_l / 2 (N) (A.2.5 shock_final)
    friction_force : mu preload (N)
    force : latch_force + friction_force (N): the push at the end of the stroke (both scaled by the
        lever 2 ll^3 / (a^2 (3 ll - a)) of a push point a short of the tip)
    mu : friction coefficient of the catch on the latch's flat back (-)
    latched_travel : y_l = 2 kaxial ybar / (k + 2 kaxial), the mass at rest on the latches (m)
    kl : latch tip stiffness (N/m), of the as-built design (etch_bias respected)
    push_point : where the actuator pushes, from the latch's anchor (m); ll: the tip
    push_deflection : the push point's own deflection when the tip has moved by ``deflection``
        (m); ``travel`` = gap + push_deflection
    latch_buckling_ratio : preload over the Euler load of the latch as a fixed-free column,
        pi^2 E I / (4 ll^2) = pi^2 kl ll / 12 (-). Not in the thesis and not part of any verdict:
        A.2.5 ``shock_final`` loads the latch axially (kaxial) in the latched state; if that load
        is compressive, a ratio above 1 says the latch cannot hold the mass as modelled
    """

    deflection: float
    gap: float
    travel: float
    latch_force: float
    preload: float
    friction_force: float
    force: float
    mu: float
    latched_travel: float
    kl: float
    latch_buckling_ratio: float
    push_point: float = math.nan
    push_deflection: float = math.nan


def temperature_limit(value: Any, *, name: str = "peak_temperature_limit", ambient: float = 298.0,
                      error: type[InputError] = InputError) -> float:
    """A peak-temperature limit (K) from a name of :data:`TEMPERATURE_LIMITS` or a temperature
    above ``ambient`` up to silicon's melting point (a bare number is K)."""
    if isinstance(value, str) and value.strip().lower() in TEMPERATURE_LIMITS:
        limit = TEMPERATURE_LIMITS[value.strip().lower()]
        if not limit > ambient:
            raise error(f"{name} = {show(value)} ({limit:g} K) is not above the ambient {ambient:g} K")
        return limit
    if isinstance(value, str) and not any(c.isdigit() for c in value):
        raise error(f"{name} = {show(value)}: give a temperature in K or one of {', '.join(TEMPERATURE_LIMITS)}")
    if isinstance(value, str) and value.strip().endswith("K"):
        raise error(f"{name} = {show(value)}: give the temperature as a bare number of kelvin "
                    f"({value.strip()[:-1].strip()}) or one of {', '.join(TEMPERATURE_LIMITS)}")
    return check_number(name, value, lo=ambient, lo_open=True, hi=MELTING_LIMIT, error=error)


def _check_mu(mu: Any) -> float:
    return check_number("mu", mu, lo=0.0, hi=10.0)


def reset_requirement(design: SensorDesign, mu: Any = 0.3, *, gap: Any = RESET_GAP,
                      push_point: Any = None) -> ResetRequirement:
    """The deflection and force one latch of ``design`` needs to release the mass (SI).

    ``mu`` (-) is the friction coefficient at the catch (0.3: the thesis' nominal value, Sections
    4.5-4.6), ``gap`` (m) the actuator-latch gap (3 um, Section 2.1), ``push_point`` (m) where
    the actuator pushes, from the latch's anchor, wl <= a <= ll (None: the tip; module
    docstring). The lumped parameters are the as-built ones (:meth:`SensorDesign.lumped`, so
    ``etch_bias`` thins the latch).
    """
    if not isinstance(design, SensorDesign):
        raise InputError(f"design must be a SensorDesign (got {show(design)})")
    mu = _check_mu(mu)
    gap = check_number("gap", gap, lo=0.0, hi=1e-3, dimension="length")
    ll = design.ll
    # nearer the anchor than a latch width the push is no point load on a slender beam
    a = ll if push_point is None else check_number("push_point", push_point, lo=design.wl, hi=ll,
                                                   dimension="length")
    lp = design.lumped()
    deflection = lp.r - lp.di  # A.2.2 latchfr: 2 r cos(theta) - r - di at theta = 0 (y = ybar)
    latched = lp.latched_travel  # A.2.5 shock_final at rest, a = 0
    preload = lp.k * latched / 2  # = kaxial (ybar - y_l): one of two latches (Eq 4.16-4.26)
    friction = mu * preload  # A.2.5 shock_final: xdd = -kl*y(3)/m - sign(y(4))*mu*F/m
    if a == ll:  # at the tip: the push is kl d + F over the stroke d (Eq 4.30), as printed
        latch_force, moved, lever = lp.kl * deflection, deflection, 1.0
    else:  # a point load P at a against the friction F at the tip, the tip moved by d
        lever = 2 * ll**3 / (a**2 * (3 * ll - a))
        latch_force = lp.kl * deflection * lever  # kl = 3 EI / ll^3
        flexural = 3.0 / (lp.kl * ll**3)  # 1 / EI
        moved = (lever * (lp.kl * deflection + friction) * a**3 * flexural / 3
                 - friction * a**2 * (3 * ll - a) * flexural / 6)
    return ResetRequirement(
        deflection=deflection, gap=gap, travel=gap + moved, latch_force=latch_force, preload=preload,
        friction_force=friction * lever, force=latch_force + friction * lever, mu=mu, latched_travel=latched,
        kl=lp.kl,
        latch_buckling_ratio=preload / (math.pi**2 * lp.kl * ll / 12),  # kl = 3 E I / ll^3
        push_point=a, push_deflection=moved,
    )


# ---- the actuators --------------------------------------------------------------------------
@dataclass(frozen=True)
class ActuatorOutput:
    """One actuator at one drive current, evaluated at a stroke ``travel`` (SI).

    Attributes
    ----------
    current : drive current (A); a V-beam's total over its beams
    voltage : (V)
    power : I^2 R of one actuator (W)
    peak_temperature : hottest node of a beam (K)
    blocked_force : force at zero travel (N): rotational torque / r2, V-beam n 2 F sin(theta)
    stiffness : actuator stiffness at the push point (N/m): k_theta / r2^2 (Eq 4.68-4.69) or
        n times Eq 4.53
    free_travel : blocked_force / stiffness (m): rotational r2 theta, V-beam free displacement
    travel : the stroke at which ``force`` is taken (m)
    force : blocked_force - stiffness travel (N), the load line (Eq 3.4); negative: the
        actuator cannot reach ``travel`` even unloaded
    axial_force : compression of one actuator beam at ``travel`` (N). Rotational: E A (delta -
        r1 theta) / L with theta = travel / r2 (Eq 4.64 with the beam end moved by r1 theta);
        V-beam: Eq 4.47 with the load of one V, force / n
    buckling_load : Euler load of one beam (N). Rotational "as if both beams are in line"
        (Section 4.8): the span 2L clamped at both anchors, pi^2 E I / L^2; V-beam 4 pi^2 E I / L^2
    """

    current: float
    voltage: float
    power: float
    peak_temperature: float
    blocked_force: float
    stiffness: float
    free_travel: float
    travel: float
    force: float
    axial_force: float
    buckling_load: float

    @property
    def buckling_ratio(self) -> float:
        """axial_force / buckling_load (-): above 1 the Euler criterion of Section 2.1.1 fails."""
        return self.axial_force / self.buckling_load


def actuator_named(name: Any) -> Actuator:
    """One of :data:`ACTUATORS` by name; an unknown name is a one-line InputError listing them."""
    if isinstance(name, str) and name.strip().lower() in ACTUATORS:
        return ACTUATORS[name.strip().lower()]
    raise InputError(f"unknown actuator {show(name)}; known actuators: {', '.join(ACTUATORS)}")


def _actuator(actuator: Any) -> tuple[Actuator, str | None]:
    if isinstance(actuator, str):
        return actuator_named(actuator), actuator.strip().lower()
    if isinstance(actuator, (RotationalActuator, VBeamActuator)):
        return actuator, None
    raise InputError(f"actuator must be a RotationalActuator, a VBeamActuator or one of "
                     f"{', '.join(ACTUATORS)} (got {show(actuator)})")


def _output(act: Actuator, current: float, travel: float) -> ActuatorOutput:
    """The unchecked evaluation (the model's own errors pass through)."""
    if isinstance(act, RotationalActuator):
        op = solve(act, current)  # A.2.1 as printed (variant "a2.1", air, 1e-3 K)
        k_act = act.translational_stiffness  # Eq 4.68-4.69
        theta = travel / act.yoke_length  # small rotations, Section 3.2.2
        axial = act.youngs_modulus * act.area * (op.expansion - act.offset * theta) / act.length
        euler = math.pi**2 * act.youngs_modulus * act.inertia / act.length**2  # 4 pi^2 EI / (2L)^2
        force = op.blocked_force - k_act * travel
        return ActuatorOutput(
            current=current, voltage=op.voltage, power=op.power, peak_temperature=op.peak_temperature,
            blocked_force=op.blocked_force, stiffness=k_act, free_travel=op.blocked_force / k_act, travel=travel,
            force=force, axial_force=axial, buckling_load=euler,
        )
    vp = act.operate(current)
    force = vp.blocked_force - vp.stiffness * travel  # Eq 3.4 load line
    axial = act.stiffness().axial_reaction * force / act.n_beams  # Eq 4.47, one V's share
    return ActuatorOutput(
        current=current, voltage=vp.voltage, power=vp.power, peak_temperature=vp.max_temperature,
        blocked_force=vp.blocked_force, stiffness=vp.stiffness, free_travel=vp.free_displacement, travel=travel,
        force=force, axial_force=axial, buckling_load=vp.buckling_load,
    )


def actuator_output(actuator: Any, current: Any, travel: Any) -> ActuatorOutput:
    """``actuator`` (an instance or a name of :data:`ACTUATORS`) at ``current`` (A), at ``travel`` (m)."""
    act, _ = _actuator(actuator)
    current = check_number("current", current, lo=0.0, hi=10.0)
    travel = check_number("travel", travel, lo=0.0, hi=1e-3, dimension="length")
    return _output(act, current, travel)


# ---- the check ------------------------------------------------------------------------------
@dataclass(frozen=True)
class ResetCheck:
    """Whether ``actuator`` resets the sensor, at what drive, and with what margin (SI).

    Attributes
    ----------
    requirement : the :class:`ResetRequirement` of the design
    actuator : the actuator checked; ``actuator_name`` its :data:`ACTUATORS` name (None: custom)
    kind : ``"rotational"`` or ``"vbeam"``
    resettable : the force and the deflection are delivered within every limit (and, with
        ``check_buckling``, without an actuator beam above its Euler load at ``min_current``)
    limited_by : "" when resettable, else the first obstacle: ``"model"`` (no current inside the
        electro-thermal model delivers the reset), ``"current_limit"``, ``"peak_temperature_limit"``,
        ``"power_limit"`` or ``"buckling"``
    min_current : smallest current delivering ``requirement.force`` at ``requirement.travel`` (A),
        the brentq root of the load line; found past the limits too; NaN if the model has none
    at_minimum : the actuator at ``min_current`` (None when there is none): its power, voltage,
        peak_temperature, axial_force
    allowed_current : the largest current inside current_limit, peak_temperature_limit and
        power_limit (A)
    at_allowed : the actuator at ``allowed_current``
    reset_margin : at_allowed.force / requirement.force - 1 (-): the force left at the end of the
        stroke at the largest allowed drive, over the need. 0 exactly at ``min_current`` when that
        is the allowed current; >= 0 if and only if min_current <= allowed_current
    peak_temperature_limit (K), current_limit (A or None), power_limit (W or None), check_buckling
    min_peak_any_drive : V-beam: the lowest peak temperature (K) at which any drive (any heat
        path, any pulse) can deliver the reset, the uniform beam of
        :meth:`VBeamActuator.uniform_temperature_for` at the expansion the reset needs (inf: not
        below the melting point); NaN for the rotational actuator
    """

    requirement: ResetRequirement
    actuator: Actuator
    actuator_name: str | None
    kind: str
    resettable: bool
    limited_by: str
    min_current: float
    at_minimum: ActuatorOutput | None
    allowed_current: float
    at_allowed: ActuatorOutput
    reset_margin: float
    peak_temperature_limit: float
    current_limit: float | None
    power_limit: float | None
    check_buckling: bool
    min_peak_any_drive: float = math.nan

    @property
    def above_plastic_onset(self) -> bool | None:
        """The peak at ``min_current`` passes 823.15 K, the ~550 C onset of plastic deformation
        (Section 4.8): a warning, the verdict's limit only with ``peak_temperature_limit``
        ``"plastic-onset"``. None when no current delivers the reset."""
        peak = self.min_peak_temperature
        return None if math.isnan(peak) else peak > PLASTIC_LIMIT

    @property
    def min_power(self) -> float:
        """Power of one actuator at ``min_current`` (W); NaN if there is none."""
        return self.at_minimum.power if self.at_minimum else math.nan

    @property
    def min_voltage(self) -> float:
        return self.at_minimum.voltage if self.at_minimum else math.nan

    @property
    def min_peak_temperature(self) -> float:
        return self.at_minimum.peak_temperature if self.at_minimum else math.nan

    @property
    def buckling_ratio(self) -> float:
        """Axial load over Euler load of one actuator beam at ``min_current`` (-); NaN if none."""
        return self.at_minimum.buckling_ratio if self.at_minimum else math.nan

    @property
    def current_margin(self) -> float:
        """allowed_current / min_current - 1 (-): the drive headroom; >= 0 iff the force is delivered
        within the limits. NaN when there is no minimum current."""
        return self.allowed_current / self.min_current - 1.0 if self.min_current > 0 else math.nan

    def margin_at(self, current: Any) -> float:
        """force available at the end of the stroke at ``current`` (A) / requirement.force - 1."""
        out = actuator_output(self.actuator, current, self.requirement.travel)
        return out.force / self.requirement.force - 1.0

    def summary(self) -> str:
        """One line: verdict, drive at the minimum, margin."""
        name = self.actuator_name or self.kind
        if self.at_minimum is None:
            drive = "no current in the electro-thermal model delivers it"
        else:
            a = self.at_minimum
            drive = (f"needs {a.current * 1e3:.2f} mA, {a.voltage:.2f} V, {a.power * 1e3:.1f} mW, "
                     f"{a.peak_temperature:.0f} K, buckling ratio {a.buckling_ratio:.2f}")
        verdict = "resettable" if self.resettable else f"not resettable ({self.limited_by})"
        notes = []
        if self.above_plastic_onset:
            notes.append(f"peak above the ~550 C onset of plastic deformation ({PLASTIC_LIMIT:g} K, Section 4.8)")
        if math.isfinite(self.min_peak_any_drive):
            notes.append(f"no drive resets it below {self.min_peak_any_drive:.0f} K peak")
        elif self.min_peak_any_drive == math.inf:
            notes.append("no drive reaches its stroke below the melting point")
        tail = f" [{'; '.join(notes)}]" if notes else ""
        return f"{name}: {verdict}; {drive}; reset_margin {self.reset_margin:+.3f}{tail}"


def _safe(act: Actuator, travel: float) -> Callable[[float], ActuatorOutput | None]:
    """The evaluation with the model's failures (melting, thermal runaway) as None."""

    def evaluate(current: float) -> ActuatorOutput | None:
        try:
            return _output(act, current, travel)
        except (InputError, IntegrationError):
            return None

    return evaluate


def _first_current(evaluate: Callable[[float], ActuatorOutput | None], excess: Callable[[ActuatorOutput], float],
                   lo: float, cap: float | None, rtol: float, *, edge_passes: bool) -> float | None:
    """The smallest current >= lo with ``excess >= 0`` (continuous, rising with the current), to ``rtol``.

    Brackets by doubling from ``max(lo, 1 mA)``, stopping at ``cap`` or where the model fails
    (melting, runaway), then brentq on ``excess`` (a failed point counts as passing: it lies
    above the current sought). If the model fails before anything passes, its edge is bisected:
    with ``edge_passes`` the largest current the model solves is returned (a temperature limit
    the model cannot reach is its own edge), otherwise None. None too if nothing passes below ``cap``.
    """

    def signed(current: float) -> float:
        o = evaluate(current)
        return 1.0 if o is None else excess(o)

    first = evaluate(lo)
    if first is not None and excess(first) >= 0:
        return lo
    hi = max(lo, _FIRST_CURRENT)
    for _ in range(_MAX_DOUBLINGS):
        if cap is not None and hi >= cap:
            hi = cap
        out = evaluate(hi)
        if out is None or excess(out) >= 0:
            break
        if cap is not None and hi >= cap:
            return None
        lo, hi = hi, 2 * hi
    else:
        return None
    if out is None:  # the model fails at hi: bisect its edge for a passing point inside it
        good, bad = lo, hi
        for _ in range(_BOUNDARY_STEPS):
            mid = 0.5 * (good + bad)
            o = evaluate(mid)
            if o is not None and excess(o) >= 0:
                hi = mid
                break
            good, bad = (good, mid) if o is None else (mid, bad)
        else:
            return good if edge_passes and good > 0 else None
    if lo == hi:
        return hi
    return float(brentq(signed, lo, hi, rtol=rtol, xtol=1e-15))


def reset_check(design: SensorDesign, actuator: Any, *, mu: Any, gap: Any = RESET_GAP, push_point: Any = None,
                peak_temperature_limit: Any = DEFAULT_TEMPERATURE_LIMIT, current_limit: Any = None,
                power_limit: Any = None,
                check_buckling: bool = True, rtol: float = 1e-12) -> ResetCheck:
    """Can ``actuator`` reset ``design``? The minimum current, its power and temperature, the margin.

    ``actuator``: a :class:`RotationalActuator`, a :class:`VBeamActuator` or a name of
    :data:`ACTUATORS`. ``mu`` (-) the friction coefficient at the catch; ``gap`` (m) the
    actuator-latch gap (3 um, Section 2.1); ``push_point`` (m from the latch's anchor; None: the
    tip) where the actuator pushes. Limits: ``peak_temperature_limit`` (K or a name of
    :data:`TEMPERATURE_LIMITS`; default "melting", the model's edge, see the module docstring;
    "plastic-onset" is 823.15 K), ``current_limit`` (A) and ``power_limit`` (W) of one
    actuator (None: none), each positive; ``check_buckling`` makes the Euler criterion of
    Section 2.1.1 part of the verdict. The minimum current is the brentq root (``rtol``) of
    available force - required force at the end of the stroke, which rises with the current.
    """
    req = reset_requirement(design, mu, gap=gap, push_point=push_point)
    act, name = _actuator(actuator)
    kind = "rotational" if isinstance(act, RotationalActuator) else "vbeam"
    t_lim = temperature_limit(peak_temperature_limit, ambient=act.ambient_temperature)
    i_lim = None if current_limit is None else check_number("current_limit", current_limit, lo=0.0, lo_open=True,
                                                            hi=10.0)
    p_lim = None if power_limit is None else check_number("power_limit", power_limit, lo=0.0, lo_open=True,
                                                          hi=1e3)
    if not isinstance(check_buckling, bool):
        raise InputError(f"check_buckling must be true or false (got {show(check_buckling)})")
    rtol = check_number("rtol", rtol, lo=1e-15, hi=1e-2)
    evaluate = _safe(act, req.travel)

    # the largest allowed current: where the temperature or the power limit is met, or the cap
    def heat(o: ActuatorOutput) -> float:
        over = (o.peak_temperature - t_lim) / t_lim
        return over if p_lim is None else max(over, (o.power - p_lim) / p_lim)

    edge = _first_current(evaluate, heat, 0.0, i_lim, rtol, edge_passes=True)
    if edge is not None:
        allowed = edge
    elif i_lim is not None:
        allowed, binding = i_lim, "current_limit"
    else:
        raise IntegrationError("no current reaches the temperature limit: give a current_limit")
    at_allowed = evaluate(allowed)
    if at_allowed is None:  # the edge is the model's failure boundary: step just inside
        allowed *= 1 - 1e-9
        at_allowed = evaluate(allowed)
    if at_allowed is None:
        raise IntegrationError(f"the actuator model fails at the allowed current {allowed:g} A")
    if edge is not None:  # which of the two heat limits is met there
        hot = (at_allowed.peak_temperature - t_lim) / t_lim
        binding = "power_limit" if p_lim is not None and (at_allowed.power - p_lim) / p_lim > hot \
            else "peak_temperature_limit"

    def force_excess(o: ActuatorOutput) -> float:
        return (o.force - req.force) / req.force

    found = _first_current(evaluate, force_excess, 0.0, None, rtol, edge_passes=False)
    at_min = evaluate(found) if found is not None else None
    i_min = math.nan if found is None or at_min is None else found
    if at_min is None:
        limited = "model"
    elif i_min > allowed:  # the limit that sets the allowed current
        limited = binding
    elif check_buckling and at_min.buckling_ratio > 1:
        limited = "buckling"
    else:
        limited = ""
    return ResetCheck(
        requirement=req, actuator=act, actuator_name=name, kind=kind, resettable=limited == "",
        limited_by=limited, min_current=float(i_min), at_minimum=at_min, allowed_current=allowed,
        at_allowed=at_allowed, reset_margin=force_excess(at_allowed), peak_temperature_limit=t_lim,
        current_limit=i_lim, power_limit=p_lim, check_buckling=check_buckling,
        min_peak_any_drive=(act.uniform_temperature_for(act.expansion_for(req.force, req.travel))
                            if isinstance(act, VBeamActuator) else math.nan),
    )

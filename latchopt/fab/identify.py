"""Effective widths from harmonic measurements (thesis Section 3.1.5, Tables 3.2 and 3.3).

The thesis measured the first resonance of the sensor (latches broken off) and of a latch
with a laser Doppler vibrometer, took Q from the half-power bandwidth (Eq 3.1,
Q = F_R / (F_Hi - F_Lo)) and the damping ratio from it (Eq 3.2, zeta = 1 / (2Q)), and then
"varied the width of the spring until the calculated first natural frequency matched the
measured" one. Eq 3.1-3.3 are the Q, zeta and FRF formulas; the frequency model itself is not
printed. Here it is:

* **Sensor** (Table 3.2): the A.2.5 lumped model of :meth:`SensorDesign.lumped`,
  f = sqrt(k / M) / 2 pi with k = Np E t Wf^3 / (Ns Lf^3) (Eq 4.29) and M = the drawn proof
  mass + Lf Wf t rho Ns Np / 3 (the flexures, at the width being solved for). With the
  defaults (E = 160 GPa, 2330 kg/m3) it gives Table 3.2's design column (211 / 356 Hz,
  342 / 265 ug, 0.601 / 1.324 N/m) and its measured column (0.412 / 0.907 N/m, 10.6 um), so
  this is the thesis' own calculation.
* **Latch** (Table 3.3): by default the A.2.5 lumped latch, f = sqrt(kl / m) / 2 pi with
  kl = 3 E (t wl^3 / 12) / ll^3 (Eq 4.30) and m = 33/140 (ll + 40 um) wl t rho + pi r^2 / 4 t rho,
  the latch the 2DOF model simulates. Table 3.3's design column (30.97 kHz, 0.117 ug at
  kl = 4.44 N/m, i.e. E = 169 GPa) is not this m (0.1025 ug, 33.1 kHz): its two columns differ
  by exactly A.2.5's wl term, so the thesis' latch carries ~15 ng more tip mass than A.2.5's
  quarter disc. ``reference_frequency=`` reproduces that: a constant mass is added to
  A.2.5's m so that the drawn latch resonates at the reference (30.97 kHz), then the width is
  solved with it. docs/fidelity.md compares both.

Frequencies are taken as undamped natural frequencies, as the thesis does (the velocity
resonance of a base-driven oscillator differs by O(zeta^2): < 1 % at Design 1's Q = 4.9).
Every width is solved with scipy's brentq to machine precision on the lumped model itself, so
identifying the lumped frequencies of a design returns its widths.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Any

from scipy.optimize import brentq

from ..errors import InputError
from ..model.design import SensorDesign, check_field
from ..model.pulses import G
from ..units import check_number, show

__all__ = [
    "IdentificationError",
    "IdentificationWarning",
    "PLAUSIBLE",
    "SensorIdentification",
    "LatchIdentification",
    "Identification",
    "identify_sensor",
    "identify_latch",
    "identify",
]

#: narrowest width tried (m): the design model's floor for a length
_MIN_WIDTH = 1e-9
#: largest frequency and quality factor taken (Hz, -): far above any MEMS resonance
_MAX_FREQUENCY = 1e9
_MAX_Q = 1e9


class IdentificationError(InputError):
    """A measurement that cannot be identified: bad value, or no positive width gives it."""


class IdentificationWarning(UserWarning):
    """A measurement that can be identified but is implausible for a sensor of this kind (one line)."""


#: Plausible measurements: (lowest, highest, unit, why). Outside, :func:`identify_sensor` and
#: :func:`identify_latch` still answer but warn (IdentificationWarning), since a typo (1Hz for
#: 1kHz) or the wrong mode is likelier than such a device.
#: * sensor frequency: the Table 4.3 box resonates at 20.7 Hz - 2.36 kHz and the thesis' designs
#:   at 211-427 Hz (Table 3.2 measured 174.8 and 294.8 Hz). At 10 Hz a 150 um travel latches
#:   quasi-statically at (2 pi f)^2 ybar / g = 0.06 g (it would latch when handled); at 10 kHz at
#:   60 000 g. * latch frequency: the box's latches resonate at 5.6-373 kHz (Table 3.3 measured
#:   18.79 kHz), its narrowest (3 um) at 0.43 kHz after a 2.5 um bias: 100 Hz and 1 MHz lie beyond.
#: * etch bias (implied, um): the thesis measured 1.4 um (springs) and 2.5-2.8 um (latches);
#:   more than 3 um narrower, or more than 1 um wider, than drawn is a wrong design or mode.
#: * E and density: of silicon, 130-188 GPa by crystal direction and 2329 kg/m3.
#: * Q: Eq 3.1's half-power Q of such a sensor in air is ~5-300 (Tables 3.2-3.3); even in
#:   vacuum a silicon resonator stays below ~1e6.
PLAUSIBLE: dict[str, tuple[float, float, str, str]] = {
    "sensor frequency": (10.0, 10e3, "Hz", "the Table 4.3 box's sensors resonate at 20.7 Hz-2.36 kHz, the thesis' "
                                           "at 175-427 Hz"),
    "latch frequency": (100.0, 1e6, "Hz", "the Table 4.3 box's latches resonate at 5.6-373 kHz as drawn (its "
                                          "narrowest, 3 um, at 0.43 kHz after a 2.5 um bias), the thesis' measured "
                                          "one at 18.79 kHz"),
    "etch bias": (-1.0, 3.0, "um", "the thesis measured 1.4 um on springs and 2.5-2.8 um on latches (Tables "
                                   "3.2-3.3), Section 5.1 fits ~1 um; DRIE does not widen lines by more than ~1 um"),
    "youngs_modulus": (100e9, 250e9, "Pa", "silicon's is 130-188 GPa by crystal direction"),
    "density": (2000.0, 3000.0, "kg/m3", "silicon's is 2329 kg/m3"),
    "Q": (0.5, 1e6, "", "even a vacuum-packaged silicon resonator stays below ~1e6"),
}


def _implausible(name: str, value: float | None, kind: str | None = None) -> str | None:
    """'name = value is below lo (why)' when ``value`` is outside PLAUSIBLE[kind or name], else None."""
    if value is None:
        return None
    lo, hi, unit, why = PLAUSIBLE[kind or name]
    if lo <= value <= hi:
        return None
    u = f" {unit}" if unit else ""
    return f"{name} = {value:.4g}{u} is {f'below {lo:g}{u}' if value < lo else f'above {hi:g}{u}'} ({why})"


def _warn(reasons: list[str | None], consequence: str = "") -> None:
    found = [r for r in reasons if r]
    if found:
        warnings.warn(f"implausible for a sensor of this kind: {'; '.join(found)}{consequence}; check the value and "
                      "its unit", IdentificationWarning, stacklevel=4)


@dataclass(frozen=True)
class SensorIdentification:
    """The suspension as the measured sensor resonance says it was built (SI units).

    Attributes
    ----------
    measured_frequency : measured first resonance (Hz), taken as sqrt(k/M)/2pi
    design_frequency : sqrt(k/M)/2pi of the drawn design with these E and density (Hz)
    drawn_width, effective_width : flexure width Wf drawn, and giving the measured frequency (m)
    etch_bias : drawn_width - effective_width (m); positive: narrower than drawn
    design_stiffness, stiffness : suspension stiffness k (Eq 4.29) drawn and effective (N/m)
    design_mass, mass : sensor mass M (proof mass + 1/3 of the flexures, A.2.5) drawn and
        effective (kg); only the flexure part changes with the width
    quality_factor : measured Q (Eq 3.1), or None
    damping_ratio : zeta = 1/(2Q) (Eq 3.2), or None
    damping : the viscous damping on the mass that gives this zeta, c = 2 zeta sqrt(k M)
        (N s/m), as ``simulate(damping=...)`` takes it (Eq 4.32), or None
    youngs_modulus, density : the E (Pa) and density (kg/m^3) assumed
    model : the frequency model, in words
    """

    measured_frequency: float
    design_frequency: float
    drawn_width: float
    effective_width: float
    etch_bias: float
    design_stiffness: float
    stiffness: float
    design_mass: float
    mass: float
    quality_factor: float | None
    damping_ratio: float | None
    damping: float | None
    youngs_modulus: float
    density: float
    model: str

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class LatchIdentification:
    """One latch as its measured resonance says it was built (SI units).

    Attributes
    ----------
    measured_frequency : measured latch resonance (Hz), taken as sqrt(kl/m)/2pi
    design_frequency : sqrt(kl/m)/2pi of the drawn latch in the same model (Hz)
    drawn_width, effective_width : latch width wl drawn, and giving the measured frequency (m)
    etch_bias : drawn_width - effective_width (m); positive: narrower than drawn
    design_stiffness, stiffness : bending stiffness kl of one latch (Eq 4.30), drawn and
        effective (N/m)
    design_mass, mass : latch effective mass m, drawn and effective (kg)
    added_mass : constant mass added to A.2.5's m (kg): 0, or the one that makes the drawn
        latch resonate at ``reference_frequency``
    reference_frequency : the drawn latch's frequency the model was calibrated to (Hz), or None
    quality_factor, damping_ratio : measured Q (Eq 3.1) and zeta = 1/(2Q) (Eq 3.2), or None
    youngs_modulus, density : the E (Pa) and density (kg/m^3) assumed
    model : the frequency model, in words
    """

    measured_frequency: float
    design_frequency: float
    drawn_width: float
    effective_width: float
    etch_bias: float
    design_stiffness: float
    stiffness: float
    design_mass: float
    mass: float
    added_mass: float
    reference_frequency: float | None
    quality_factor: float | None
    damping_ratio: float | None
    youngs_modulus: float
    density: float
    model: str

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Identification:
    """What the measurements of one drawn design say: the sensor's and/or the latch's part.

    ``as_built`` is the drawn design with the identified widths (and no ``etch_bias``): the
    one to simulate. The two widths are identified independently; Table 3.2/3.3's measurements
    imply different biases for the spring (1.4 um) and the latch (2.5-2.8 um).
    """

    design: SensorDesign
    sensor: SensorIdentification | None
    latch: LatchIdentification | None

    @property
    def as_built(self) -> SensorDesign:
        changes: dict[str, float] = {"etch_bias": 0.0}
        if self.sensor is not None:
            changes["Wf"] = self.sensor.effective_width
        if self.latch is not None:
            changes["wl"] = self.latch.effective_width
        return self.design.replace(**changes)

    def to_dict(self) -> dict[str, Any]:
        return {"sensor": None if self.sensor is None else self.sensor.to_dict(),
                "latch": None if self.latch is None else self.latch.to_dict(),
                "as_built": self.as_built.to_dict()}


# ---- checks ---------------------------------------------------------------------------------
def _frequency(name: str, value: Any) -> float:
    return check_number(name, value, lo=0.0, lo_open=True, hi=_MAX_FREQUENCY, dimension="frequency",
                        error=IdentificationError)


def _quality(name: str, value: Any) -> float | None:
    if value is None:
        return None
    # Eq 3.2 is the small-damping estimate; below Q = 1/2 there is no resonance peak to measure
    return check_number(name, value, lo=0.5, hi=_MAX_Q, error=IdentificationError)


def _drawn(design: SensorDesign, youngs_modulus: Any, density: Any) -> SensorDesign:
    if not isinstance(design, SensorDesign):
        raise IdentificationError(f"design must be a SensorDesign (got {show(design)})")
    changes: dict[str, Any] = {"etch_bias": 0.0}
    if youngs_modulus is not None:
        changes["youngs_modulus"] = check_field("youngs_modulus", youngs_modulus, error=IdentificationError)
    if density is not None:
        changes["density"] = check_field("density", density, error=IdentificationError)
    return design.replace(**changes)


def _plausible_inputs(part: str, measured: float, quality: float | None, youngs_modulus: Any, density: Any,
                      drawn: SensorDesign, bias: float) -> None:
    """The warnings of one identification, after it is solved (so a refusal comes alone): one line
    for the measurement (its frequency, the etch bias it implies, its Q), one each for an E or a
    density far from silicon's."""
    width = "Wf" if part == "sensor" else "wl"
    drawn_width = getattr(drawn, width)
    consequence = f" ({width} {(drawn_width - bias) * 1e6:.3g} um as built of {drawn_width * 1e6:g} um drawn"
    if part == "sensor":  # what the frequency means, in the thesis' terms: k = (2 pi f)^2 M, the static threshold
        omega2 = (2 * math.pi * measured) ** 2
        consequence += (f", k ~ {omega2 * drawn.lumped().M:.2g} N/m, a quasi-static threshold (2 pi f)^2 ybar / g "
                        f"~ {omega2 * drawn.ybar / G:.2g} g")
    _warn([_implausible(f"{part} frequency", measured), _implausible(f"{part} etch bias", bias * 1e6, "etch bias"),
           _implausible(f"{part} Q", quality, "Q")], consequence + ")")
    if youngs_modulus is not None:
        _warn([_implausible("youngs_modulus", drawn.youngs_modulus)])
    if density is not None:
        _warn([_implausible("density", drawn.density)])


def _solve(what: str, name: str, measured: float, frequency, lo: float, hi: float, limit: str) -> float:
    """The width in [lo, hi] at which the increasing ``frequency(width)`` is ``measured``."""
    f_lo, f_hi = frequency(lo), frequency(hi)
    if not f_lo < measured < f_hi:
        side = "below" if measured <= f_lo else "above"
        bound = f_lo if measured <= f_lo else f_hi
        raise IdentificationError(
            f"{name} = {show(measured)} Hz is {side} any {what} frequency a width between 1 nm and {limit} gives "
            f"({bound:.6g} Hz)"
        )
    return brentq(lambda w: frequency(w) - measured, lo, hi, xtol=1e-18, rtol=4 * 2.0**-52, maxiter=500)


# ---- identification -------------------------------------------------------------------------
_SENSOR_MODEL = ("A.2.5 lumped: f = sqrt(k/M)/2pi, k = Np E t Wf^3/(Ns Lf^3) (Eq 4.29), M = drawn proof mass "
                 "+ Lf Wf t rho Ns Np/3 (flexures at the effective width)")
_LATCH_MODEL = ("A.2.5 lumped: f = sqrt(kl/m)/2pi, kl = 3E (t wl^3/12)/ll^3 (Eq 4.30), "
                "m = 33/140 (ll + 40 um) wl t rho + pi r^2/4 t rho")


def identify_sensor(design: SensorDesign, frequency: Any, *, q: Any = None, youngs_modulus: Any = None,
                    density: Any = None) -> SensorIdentification:
    """The flexure width Wf (and k, M, zeta) that give the measured sensor resonance (Table 3.2).

    ``design`` is the drawn design (its ``etch_bias`` is ignored: the identified bias replaces
    it); ``frequency`` in Hz (or text with a unit, "294.8Hz"); ``q`` the measured quality factor
    (Eq 3.1); ``youngs_modulus`` and ``density`` override the design's (160 GPa, 2330 kg/m3).
    Raises :class:`IdentificationError` (one line) for a bad value or a frequency no flexure
    narrower than Lf gives.
    """
    measured = _frequency("sensor frequency", frequency)
    quality = _quality("sensor Q", q)
    drawn = _drawn(design, youngs_modulus, density)

    def f(width: float) -> float:
        return drawn.replace(Wf=width).lumped().natural_frequency

    hi = drawn.Lf * (1 - 1e-9)  # a flexure is narrower than it is long
    width = _solve("sensor", "sensor frequency", measured, f, _MIN_WIDTH, hi, f"Lf = {show(drawn.Lf)} m")
    _plausible_inputs("sensor", measured, quality, youngs_modulus, density, drawn, drawn.Wf - width)
    lp0, lp = drawn.lumped(), drawn.replace(Wf=width).lumped()
    zeta = None if quality is None else 1 / (2 * quality)
    return SensorIdentification(
        measured_frequency=measured, design_frequency=lp0.natural_frequency, drawn_width=drawn.Wf,
        effective_width=width, etch_bias=drawn.Wf - width, design_stiffness=lp0.k, stiffness=lp.k,
        design_mass=lp0.M, mass=lp.M, quality_factor=quality, damping_ratio=zeta,
        damping=None if zeta is None else 2 * zeta * math.sqrt(lp.k * lp.M),
        youngs_modulus=drawn.youngs_modulus, density=drawn.density, model=_SENSOR_MODEL,
    )


def identify_latch(design: SensorDesign, frequency: Any, *, q: Any = None, youngs_modulus: Any = None,
                   density: Any = None, reference_frequency: Any = None) -> LatchIdentification:
    """The latch width wl (and kl, m, zeta) that give the measured latch resonance (Table 3.3).

    The model is A.2.5's lumped latch (module docstring). With ``reference_frequency`` (Hz),
    a constant mass is added to its m so that the drawn latch resonates there (Table 3.3's
    30.97 kHz, with ``youngs_modulus=169e9``); that reproduces the thesis' 5.5 um. Raises
    :class:`IdentificationError` for a bad value, a reference that would need a negative tip
    mass, or a frequency no latch narrower than ll gives.
    """
    measured = _frequency("latch frequency", frequency)
    quality = _quality("latch Q", q)
    drawn = _drawn(design, youngs_modulus, density)
    lp0 = drawn.lumped()
    added = 0.0
    reference = None
    model = _LATCH_MODEL
    if reference_frequency is not None:
        reference = _frequency("latch reference frequency", reference_frequency)
        added = lp0.kl / (2 * math.pi * reference) ** 2 - lp0.m
        tip = math.pi * drawn.r**2 / 4 * drawn.t * drawn.density  # A.2.5's width-independent term
        if not tip + added > 0:
            raise IdentificationError(
                f"latch reference frequency = {show(reference)} Hz is above what the drawn latch's beam alone "
                f"gives ({math.sqrt(lp0.kl / (lp0.m - tip)) / (2 * math.pi):.6g} Hz): it would need a negative tip mass"
            )
        model += f" + {added:.6g} kg (drawn latch at {reference:g} Hz)"

    def f(width: float) -> float:
        lp = drawn.replace(wl=width).lumped()
        return math.sqrt(lp.kl / (lp.m + added)) / (2 * math.pi)

    hi = drawn.ll * (1 - 1e-9)  # a latch is narrower than it is long
    width = _solve("latch", "latch frequency", measured, f, _MIN_WIDTH, hi, f"ll = {show(drawn.ll)} m")
    _plausible_inputs("latch", measured, quality, youngs_modulus, density, drawn, drawn.wl - width)
    lp = drawn.replace(wl=width).lumped()
    return LatchIdentification(
        measured_frequency=measured, design_frequency=math.sqrt(lp0.kl / (lp0.m + added)) / (2 * math.pi),
        drawn_width=drawn.wl, effective_width=width, etch_bias=drawn.wl - width, design_stiffness=lp0.kl,
        stiffness=lp.kl, design_mass=lp0.m + added, mass=lp.m + added, added_mass=added,
        reference_frequency=reference, quality_factor=quality,
        damping_ratio=None if quality is None else 1 / (2 * quality),
        youngs_modulus=drawn.youngs_modulus, density=drawn.density, model=model,
    )


def identify(design: SensorDesign, *, sensor_frequency: Any = None, q: Any = None, latch_frequency: Any = None,
             latch_q: Any = None, youngs_modulus: Any = None, latch_youngs_modulus: Any = None, density: Any = None,
             latch_reference_frequency: Any = None) -> Identification:
    """Both identifications of one drawn design; at least one frequency must be given.

    ``latch_youngs_modulus`` defaults to ``youngs_modulus`` (the thesis used 160 GPa for the
    suspension, Table 3.2, and 169 GPa for the latch, Table 3.3).
    """
    if sensor_frequency is None and latch_frequency is None:
        raise IdentificationError("give a sensor frequency, a latch frequency or both")
    if sensor_frequency is None and q is not None:
        raise IdentificationError("sensor Q needs a sensor frequency")
    if latch_frequency is None and (latch_q is not None or latch_reference_frequency is not None):
        raise IdentificationError("latch Q and latch reference frequency need a latch frequency")
    sensor = None if sensor_frequency is None else identify_sensor(
        design, sensor_frequency, q=q, youngs_modulus=youngs_modulus, density=density)
    latch_e = youngs_modulus if latch_youngs_modulus is None else latch_youngs_modulus
    latch = None if latch_frequency is None else identify_latch(
        design, latch_frequency, q=latch_q, youngs_modulus=latch_e, density=density,
        reference_frequency=latch_reference_frequency)
    return Identification(design=design.replace(etch_bias=0.0), sensor=sensor, latch=latch)

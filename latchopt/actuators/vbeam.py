"""The V-beam (bent-beam) electro-thermal reset actuator (thesis Section 4.7, Eq 4.35-4.54).

Geometry (Fig 4.27): one V is a beam of width ``w`` (in plane) and height ``h`` (the device
layer) clamped at two anchors a span ``L`` apart, bent at mid-span so that each half rises at
the angle ``theta`` towards the apex (the yoke). ``L`` is the anchor-to-anchor span: the
stiffness integral of Eq 4.41/4.50 runs over 0 <= x <= L/2 for one half and the apex is at
x = L/2 (Eq 4.49), and the theta -> 0 limit is the clamped-clamped beam of span L, 192 E I / L^3
(Eq 4.54). Table 4.5's L = 1200 um is that span: two 600 um segments (Sections 2.1, 3.3).
``n_beams`` V-beams share the two anchors and the yoke: mechanically and electrically in
parallel.

Stiffness (Castigliano, Eq 4.35-4.53). With the thesis' internal forces (Eq 4.39: N = F_AX,
V = P/2, M = M_A - P x/2 + F_AX x tan(theta) on 0 <= x <= L/2, x along the chord) and the
strain energy of Eq 4.37 (bending, axial and shear with the 6/5 form factor),
dU/dF_AX = 0 (Eq 4.42) and dU/dM_A = 0 (Eq 4.46) give the reactions

    F_AX = P tan(theta) / (2 tan^2(theta) + c),   c = 96 I / (A L^2)          (Eq 4.47)
    M_A  = P L / 8 - F_AX L tan(theta) / 4                                   (Eq 4.46, 4.48)

and w(L/2) = dU/dP (Eq 4.50-4.52), so the stiffness k = P / w(L/2) (Eq 4.49) is

    1/k = L^3/(48 E I) (1/2 - s)^2 + L/(A E) (F_AX/P)^2 + 6 L/(20 G A),
    s = tan^2(theta) / (2 tan^2(theta) + c)                                 (Eq 4.53)

(the PDF text of Eq 4.53 is garbled; docs/actuators-vbeam.md re-derives it). Without the
shear term it reduces exactly to k = 192 E I / L^3 + 4 E A tan^2(theta) / L: the
clamped-clamped beam (Eq 4.54) in parallel with the two half-beams as axial bars. The shear
term is in series with both.

Electro-thermal drive. Section 4.7 says the V-beam is modelled "by using the same basic
procedure as that used for the offset beam actuator" (Section 4.8, Appendix A.2.1): the
steady 1-D heat equation of each beam with Joule heating and conduction through the air gap
to the substrate (Eq 4.55), the shape factor of Eq 4.58, temperature-dependent k_s (Eq 4.59),
k_a (Eq 4.60), resistivity rho0 + 4.7e-8 (T - T_inf) and alpha (Eq 4.63), solved by finite
differences and fixed-point iteration until no node changes by 1e-3 K (Eq 4.61), anchors at
T_inf. The thermal expansion of a half-beam is Eq 4.62, the force that would produce it
F = E A delta / (L/2) (Eq 4.64); the apex gets its transverse component from both halves,
2 F sin(theta) (the blocked force of one V), and the displacement is that force over the
actuator stiffness, against a load spring k_load on the linear load line of Eq 3.4.

All quantities are SI: m, Pa, rad, A, V, W, K, N, N/m, ohm m.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from scipy.linalg import solve_banded
from scipy.optimize import brentq

from ..errors import DesignError, InputError
from ..units import check_number, replace_fields, show
from .materials import (
    ATMOSPHERE,
    air_conductivity,
    gas_conduction_factor,
    shape_factor,
    silicon_conductivity,
    silicon_expansion,
)

__all__ = [
    "VBeamActuator",
    "VBeamStiffness",
    "ThermalSolution",
    "VBeamOperatingPoint",
    "transverse_stiffness",
    "frame_stiffness",
    "euler_buckling_load",
    "silicon_conductivity",
    "air_conductivity",
    "silicon_expansion",
    "shape_factor",
    "TABLE_4_5",
    "SILICON_MELTING_POINT",
    "conduction_bands",
]

#: Table 4.5, the parameters of the Fig 4.28 FEA and calculations (SI): load P, span L,
#: Young's modulus E, height b (device layer), width t (in plane). No angle: Fig 4.28 sweeps 0-4 deg.
TABLE_4_5: dict[str, float] = {"P": 100e-6, "L": 1200e-6, "E": 169e9, "b": 20e-6, "t": 5e-6}

#: K; no steady state of the electro-thermal model is taken above it
SILICON_MELTING_POINT = 1687.0
_TOLERANCE_K = 1e-3  # Section 4.8: max node change between iterations
_MAX_ITERATIONS = 500
_MAX_COUNT = 1000


# (material laws: .materials)


# ---- mechanics --------------------------------------------------------------------------------
@dataclass(frozen=True)
class VBeamStiffness:
    """Transverse stiffness of one V-beam (Eq 4.47-4.53) and its parts. SI.

    Attributes
    ----------
    stiffness : k = P / w(L/2) of one V (N/m), Eq 4.53
    bending_compliance, axial_compliance, shear_compliance : the three terms of Eq 4.52 over P
        (m/N); 1/k is their sum (shear 0 when it is left out)
    axial_reaction : F_AX / P (-), Eq 4.47: the axial force in each half-beam per unit apex load
    moment_reaction : M_A / P (m), Eq 4.48: the moment at each anchor per unit apex load
    straight_beam_stiffness : 192 E I / L^3 (N/m), Eq 4.54, the theta -> 0 limit without shear
    """

    stiffness: float
    bending_compliance: float
    axial_compliance: float
    shear_compliance: float
    axial_reaction: float
    moment_reaction: float
    straight_beam_stiffness: float

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


def transverse_stiffness(length: float, width: float, height: float, angle: float, youngs_modulus: float,
                         shear_modulus: float, *, include_shear: bool = True) -> VBeamStiffness:
    """The Castigliano stiffness of one V-beam, Eq 4.47-4.53 (inputs SI, unchecked; angle in rad).

    ``length`` is the anchor-to-anchor span L, ``width`` the in-plane width (Table 4.5's t),
    ``height`` the device layer (Table 4.5's b). ``include_shear=False`` drops the 6 L/(20 G A)
    term, as Eq 4.54 does.
    """
    L, E, G = length, youngs_modulus, shear_modulus
    A = width * height
    I = height * width**3 / 12  # in-plane bending  # noqa: E741
    t = math.tan(angle)
    c = 96 * I / (A * L**2)  # Eq 4.47 denominator term
    axial_reaction = t / (2 * t**2 + c)  # Eq 4.47
    moment_reaction = L / 8 - axial_reaction * L * t / 4  # Eq 4.46 / 4.48
    s = t * axial_reaction  # tan^2 / (2 tan^2 + c), Eq 4.51
    bending = L**3 / (48 * E * I) * (0.5 - s) ** 2  # Eq 4.52, first term
    axial = L / (A * E) * axial_reaction**2  # Eq 4.52, second term
    shear = 6 * L / (20 * G * A) if include_shear else 0.0  # Eq 4.52, third term
    return VBeamStiffness(
        stiffness=1 / (bending + axial + shear),  # Eq 4.49, 4.53
        bending_compliance=bending,
        axial_compliance=axial,
        shear_compliance=shear,
        axial_reaction=axial_reaction,
        moment_reaction=moment_reaction,
        straight_beam_stiffness=192 * E * I / L**3,  # Eq 4.54
    )


def frame_stiffness(length: float, width: float, height: float, angle: float, youngs_modulus: float,
                    shear_modulus: float, *, include_shear: bool = True) -> float:
    """Stiffness of the same V as an exact linear frame: the numerical check of Fig 4.28 (N/m).

    Not in the thesis: the thesis compared Eq 4.53 with a finite-element model that is not
    printed. This is the stand-in. Each half is a straight Timoshenko beam of its true length
    l = L / (2 cos theta) along its own axis (shear coefficient 5/6, as the 6/5 of Eq 4.37),
    clamped at the anchor; by symmetry the apex neither rotates nor moves sideways, so the
    apex stiffness is the sum over both halves of the axial and the transverse end stiffness
    projected on the actuation direction (which two-node Timoshenko elements give exactly):

        k = 2 [E A sin^2(theta) / l + 12 E I cos^2(theta) / ((1 + Phi) l^3)],
        Phi = 12 E I / (5/6 G A l^2)   (0 without shear).

    Eq 4.53 differs from it by integrating along the chord with N and V taken as the x and y
    components (Eq 4.39): 0.0 % at 0 deg, -0.77 % at 4 deg for Table 4.5.
    """
    L, E, G = length, youngs_modulus, shear_modulus
    A = width * height
    I = height * width**3 / 12  # noqa: E741
    seg = L / (2 * math.cos(angle))
    phi = 12 * E * I / (5 / 6 * G * A * seg**2) if include_shear else 0.0
    return 2 * (E * A * math.sin(angle) ** 2 / seg + 12 * E * I * math.cos(angle) ** 2 / ((1 + phi) * seg**3))


def euler_buckling_load(length: float, width: float, height: float, youngs_modulus: float) -> float:
    """In-plane Euler load (N) of one V's beam taken straight, clamped at both anchors: 4 pi^2 E I / L^2.

    The criterion the thesis names for its thermal actuators, "buckling (as if both beams are in
    line)" (Section 4.8), with I = h w^3 / 12 and L the span; equivalently each half-beam
    (L/2) clamped at the anchor and guided at the yoke. The thesis prints no V-beam buckling
    formula; docs/actuators-vbeam.md explains why this is a conservative bound.
    """
    inertia = height * width**3 / 12
    return 4 * math.pi**2 * youngs_modulus * inertia / length**2


# ---- electro-thermal model ------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ThermalSolution:
    """Steady temperature of one beam (Eq 4.55-4.62), from an anchor (x = 0) to the apex (x = L/2).

    Attributes
    ----------
    current : current through this beam (A)
    positions : node positions along the half-beam (m), 0 .. L/2
    temperatures : node temperatures (K); the anchor node is at the ambient temperature
    expansion : thermal expansion of the half-beam, Eq 4.62 (m)
    resistance : electrical resistance of the whole beam, both halves (ohm)
    max_temperature, mean_temperature : over the beam (K)
    iterations : fixed-point iterations of Eq 4.61 to converge to 1e-3 K
    """

    current: float
    positions: np.ndarray
    temperatures: np.ndarray
    expansion: float
    resistance: float
    max_temperature: float
    mean_temperature: float
    iterations: int


@dataclass(frozen=True)
class VBeamOperatingPoint:
    """The actuator at one drive current against a load spring (SI).

    Attributes
    ----------
    current : total drive current (A); each beam carries current / n_beams
    current_per_beam : (A)
    voltage : drive voltage (V), the beams in parallel
    power : electrical power (W)
    resistance : actuator resistance (ohm), n_beams beams in parallel
    max_temperature, mean_temperature : of a beam (K)
    expansion : thermal expansion of each half-beam, Eq 4.62 (m)
    developed_force : E A expansion / (L/2) in each half-beam, Eq 4.64 (N)
    blocked_force : transverse force of the actuator at zero displacement,
        n_beams 2 developed_force sin(theta) (N)
    stiffness : actuator stiffness, n_beams times Eq 4.53 (N/m)
    free_displacement : blocked_force / stiffness (m)
    load_stiffness : the resisting spring (N/m; 0: free)
    displacement : blocked_force / (stiffness + load_stiffness), the load line of Eq 3.4 (m)
    output_force : load_stiffness displacement = stiffness (free_displacement - displacement) (N)
    axial_force : compression of each half-beam at this point: Eq 4.47 with P the output force
        of one V (N); 0 when free, largest when blocked
    blocked_axial_force : the same at zero displacement (N)
    buckling_load : Euler load of one beam, 4 pi^2 E I / L^2 (N)
    iterations : fixed-point iterations of the thermal solution
    """

    current: float
    current_per_beam: float
    voltage: float
    power: float
    resistance: float
    max_temperature: float
    mean_temperature: float
    expansion: float
    developed_force: float
    blocked_force: float
    stiffness: float
    free_displacement: float
    load_stiffness: float
    displacement: float
    output_force: float
    axial_force: float
    blocked_axial_force: float
    buckling_load: float
    iterations: int

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


def conduction_bands(ks: np.ndarray, q: np.ndarray, dx: float) -> np.ndarray:
    """The banded matrix (scipy.linalg.solve_banded's (1, 1) layout) of Eq 4.61 on the half-beam's
    nodes 1..n: conduction k_i (T_{i-1} - 2 T_i + T_{i+1}) / dx^2 with the anchor node held and a
    mirror node at the adiabatic apex, plus the air gap's loss q on the diagonal (1/m^2 W/m K)."""
    n = ks.shape[0]
    bands = np.zeros((3, n))
    bands[1] = 2 * ks / dx**2 + q
    bands[0, 1:] = -ks[:-1] / dx**2  # upper: row j, column j + 1
    bands[2, :-1] = -ks[1:] / dx**2  # lower: row j + 1, column j
    bands[2, -2] = -2 * ks[-1] / dx**2  # apex: mirror node, dT/dx = 0
    return bands


# ---- the actuator ---------------------------------------------------------------------------------
_LENGTH_HI = 1.0  # m
_FLOOR = 1e-9  # m, as latchopt.model.design

# name -> check_number keywords. Lengths in (1 nm, 1 m]; angle open (0, pi/2).
_FIELD_CHECKS: dict[str, dict[str, Any]] = {
    "length": dict(lo=_FLOOR, hi=_LENGTH_HI, dimension="length"),
    "width": dict(lo=_FLOOR, hi=_LENGTH_HI, dimension="length"),
    "height": dict(lo=_FLOOR, hi=_LENGTH_HI, dimension="length"),
    "angle": dict(lo=0.0, hi=math.pi / 2, lo_open=True, hi_open=True, dimension="angle"),
    "n_beams": dict(lo=1, hi=_MAX_COUNT, integer=True),
    "youngs_modulus": dict(lo=1.0, hi=1e13, dimension="pressure"),
    "poisson": dict(lo=0.0, hi=0.5, hi_open=True),
    "gap": dict(lo=_FLOOR, hi=_LENGTH_HI, dimension="length"),
    "resistivity": dict(lo=0.0, hi=1e3, lo_open=True),
    "resistivity_tc": dict(lo=0.0, hi=1.0),
    "ambient_temperature": dict(lo=1.0, hi=SILICON_MELTING_POINT, hi_open=True),
    "expansion_coefficient": dict(lo=0.0, hi=1e-3, lo_open=True),
    "pressure": dict(lo=1e-6, hi=1e7, dimension="pressure"),  # model.air.MIN_PRESSURE
}


@dataclass(frozen=True)
class VBeamActuator:
    """A V-beam electro-thermal actuator: ``n_beams`` V-beams in parallel (SI, angle in rad).

    The defaults are the thesis' reset and friction-test actuator: five beams (Section 2.1) of
    two 600 um segments at 3 deg (Section 3.3), 5 um wide in the 20 um device layer over the
    2 um buried oxide (Section 2.3), E = 169 GPa (Table 4.5), and the A.2.1 electro-thermal
    constants. Give an angle in degrees with :meth:`from_degrees`; :meth:`table_4_5` is the
    single beam of Table 4.5 / Fig 4.28.

    Attributes
    ----------
    length : anchor-to-anchor span L (m), Table 4.5's L = 1200 um (two L/2 segments)
    width : in-plane beam width w (m), Table 4.5's t = 5 um
    height : beam height h, the device layer (m), Table 4.5's b = 20 um
    angle : theta (rad), 0 < theta < pi/2, each half's rise towards the apex (Fig 4.27)
    n_beams : V-beams in parallel sharing the anchors and the yoke
    youngs_modulus : E (Pa), 169 GPa (Table 4.5)
    poisson : for the shear modulus G = E / (2 (1 + nu)) of Eq 4.37's shear term (not given
        in Section 4.7; 0.28, the latchopt/A.2.5 value that goes with E = 169 GPa)
    gap : air gap g between beam and substrate (m), 2 um buried oxide (Section 2.3, A.2.1)
    resistivity : electrical resistivity at the ambient temperature (ohm m), A.2.1's
        5.00e-3/100 (Section 2.3 quotes 1-3 mohm cm for the wafer)
    resistivity_tc : d rho / d T (ohm m / K), 4.7e-8 (Section 4.8)
    ambient_temperature : substrate, anchor and air temperature T_inf (K), 298 (A.2.1)
    expansion_coefficient : alpha (1/K); None (default) takes alpha(T) of Eq 4.63
    pressure : gas pressure around the beam (Pa), 1 atm (the thesis' air); lower pressures scale
        the air-gap loss by :func:`~.materials.gas_conduction_factor` (Section 2.4's vacuum
        packaging: "the dominant loss mechanism is heat transfer through the air")
    """

    length: float = 1200e-6
    width: float = 5e-6
    height: float = 20e-6
    angle: float = math.radians(3.0)
    n_beams: int = 5
    youngs_modulus: float = 169e9
    poisson: float = 0.28
    gap: float = 2e-6
    resistivity: float = 5e-5
    resistivity_tc: float = 4.7e-8
    ambient_temperature: float = 298.0
    expansion_coefficient: float | None = None
    pressure: float = ATMOSPHERE

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "expansion_coefficient" and value is None:
                continue
            object.__setattr__(self, f.name, check_number(f.name, value, error=DesignError, **_FIELD_CHECKS[f.name]))
        if not self.width < self.length / 2:
            raise DesignError(f"width = {show(self.width)} m must be smaller than half the span, "
                              f"length / 2 = {show(self.length / 2)} m: each half is a beam, longer than it is wide")

    # ---- construction ---------------------------------------------------------------------
    @classmethod
    def from_degrees(cls, angle_degrees: Any, **fields_: Any) -> "VBeamActuator":
        """The actuator with its angle given in degrees, 0 < angle_degrees < 90 (other fields SI)."""
        if "angle" in fields_:
            raise DesignError("give the angle once: angle_degrees (deg) or angle (rad), not both")
        if isinstance(angle_degrees, str) and any(c.isalpha() for c in angle_degrees):
            raise DesignError(f"angle_degrees = {show(angle_degrees)}: angle_degrees is a plain number of degrees (3); "
                              "an angle with its unit goes in angle (angle = 3deg)")
        deg = check_number("angle_degrees", angle_degrees, lo=0.0, hi=90.0, lo_open=True, hi_open=True,
                           error=DesignError)
        return cls(angle=math.radians(deg), **fields_)

    @classmethod
    def table_4_5(cls, angle_degrees: Any = 3.0) -> "VBeamActuator":
        """The single V-beam of Table 4.5 (L 1200 um, b 20 um, t 5 um, E 169 GPa) at an angle of Fig 4.28."""
        return cls.from_degrees(angle_degrees, length=TABLE_4_5["L"], width=TABLE_4_5["t"],
                                height=TABLE_4_5["b"], youngs_modulus=TABLE_4_5["E"], n_beams=1)

    def replace(self, **changes: Any) -> "VBeamActuator":
        """A copy with some fields changed (validated like the constructor)."""
        return replace_fields(self, changes, what="V-beam", error=DesignError)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    # ---- geometry and mechanics -------------------------------------------------------------
    @property
    def angle_degrees(self) -> float:
        return math.degrees(self.angle)

    @property
    def segment_length(self) -> float:
        """L/2 (m): the thesis' segment ("two 600 um long segments", Section 3.3), along the chord."""
        return self.length / 2

    @property
    def area(self) -> float:
        """A = w h (m^2)."""
        return self.width * self.height

    @property
    def inertia(self) -> float:
        """In-plane second moment I = h w^3 / 12 (m^4)."""
        return self.height * self.width**3 / 12

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) (Pa)."""
        return self.youngs_modulus / (2 * (1 + self.poisson))

    def stiffness(self, *, include_shear: bool = True) -> VBeamStiffness:
        """Eq 4.47-4.53 for one V-beam (multiply by ``n_beams`` for the actuator)."""
        return transverse_stiffness(self.length, self.width, self.height, self.angle, self.youngs_modulus,
                                    self.shear_modulus, include_shear=include_shear)

    @property
    def total_stiffness(self) -> float:
        """Actuator stiffness (N/m): ``n_beams`` times Eq 4.53 (with shear)."""
        return self.n_beams * self.stiffness().stiffness

    def frame_stiffness(self, *, include_shear: bool = True) -> float:
        """The exact-frame stiffness of one V (:func:`frame_stiffness`), the Fig 4.28 check (N/m)."""
        return frame_stiffness(self.length, self.width, self.height, self.angle, self.youngs_modulus,
                               self.shear_modulus, include_shear=include_shear)

    @property
    def buckling_load(self) -> float:
        """In-plane Euler load of one beam, 4 pi^2 E I / L^2 (N); see :func:`euler_buckling_load`."""
        return euler_buckling_load(self.length, self.width, self.height, self.youngs_modulus)

    # ---- electro-thermal ---------------------------------------------------------------------
    def expansion_coefficient_at(self, T: np.ndarray) -> np.ndarray:
        """alpha (1/K) at the node temperatures ``T``: Eq 4.63, or the fixed
        ``expansion_coefficient``."""
        if self.expansion_coefficient is None:
            return silicon_expansion(T)
        return np.full_like(T, self.expansion_coefficient)

    def heat_paths(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """At the node temperatures ``T`` (K): the silicon's conductivity k_s (W/m K, Eq 4.59) and
        the air gap's loss per kelvin and unit volume q = S k_a / (g h) (W/m^3 K, Eq 4.55, 4.58,
        4.60), scaled for a rarefied gas (:func:`~.materials.gas_conduction_factor`)."""
        ks = silicon_conductivity(T)
        q = shape_factor(self.width, self.height, self.gap) * air_conductivity(T) / (self.gap * self.height)
        if self.pressure != ATMOSPHERE:  # rarefied gas in the gap (materials.gas_conduction_factor)
            q = q * gas_conduction_factor(T, self.pressure, self.gap)
        return ks, q

    def thermal(self, current_per_beam: Any, *, elements: int = 200) -> ThermalSolution:
        """Steady temperature of one beam carrying ``current_per_beam`` (A), Eq 4.55-4.62.

        Finite differences on ``elements`` equal elements of the half-beam (anchor at T_inf,
        zero heat flux at the apex by symmetry; the yoke is not modelled), properties at each
        node from the previous iterate (Eq 4.61), from a uniform T_inf until no node moves by
        1e-3 K. Raises InputError if the beam would pass the melting point of silicon or the
        iteration does not settle (thermal runaway): the model has no steady state there.
        """
        i_beam = check_number("current_per_beam", current_per_beam, lo=0.0)
        n = check_number("elements", elements, lo=2, hi=100_000, integer=True)
        T_inf = self.ambient_temperature
        half = self.segment_length
        dx = half / n
        x = np.linspace(0.0, half, n + 1)
        J = i_beam / self.area
        rise = np.zeros(n)  # unknowns T - T_inf at x[1:]; the anchor node is held at T_inf
        iterations = 0
        while True:
            iterations += 1
            T = T_inf + rise
            ks, q = self.heat_paths(T)
            rho = self.resistivity + self.resistivity_tc * rise
            bands = conduction_bands(ks, q, dx)
            new_rise = solve_banded((1, 1), bands, J**2 * rho)  # Eq 4.61 in T - T_inf
            hot = not np.all(np.isfinite(new_rise)) or T_inf + float(np.max(new_rise)) >= SILICON_MELTING_POINT
            change = float(np.max(np.abs(new_rise - rise))) if not hot else math.inf
            rise = new_rise
            if hot or iterations >= _MAX_ITERATIONS:
                what = ("heats the beam past the melting point of silicon (1687 K)" if hot
                        else f"finds no steady temperature in {_MAX_ITERATIONS} iterations (thermal runaway)")
                raise InputError(f"current_per_beam = {show(i_beam)} A {what}: outside the electro-thermal "
                                 f"model of Eq 4.55-4.61 for this beam")
            if change < _TOLERANCE_K:
                break
        rises = np.concatenate(([0.0], rise))
        temps = T_inf + rises
        expansion = float(np.trapezoid(self.expansion_coefficient_at(temps) * rises, x))  # Eq 4.62
        rho_t = self.resistivity + self.resistivity_tc * rises
        resistance = 2 * float(np.trapezoid(rho_t, x)) / self.area  # both halves
        return ThermalSolution(
            current=i_beam, positions=x, temperatures=temps, expansion=expansion, resistance=resistance,
            max_temperature=float(np.max(temps)), mean_temperature=T_inf + float(np.trapezoid(rises, x)) / half,
            iterations=iterations,
        )

    def operate(self, current: Any, *, load_stiffness: Any = 0.0, elements: int = 200) -> VBeamOperatingPoint:
        """The actuator driven by a total ``current`` (A) against a spring ``load_stiffness`` (N/m)."""
        current = check_number("current", current, lo=0.0)
        k_load = check_number("load_stiffness", load_stiffness, lo=0.0)
        sol = self.thermal(current / self.n_beams, elements=elements)
        return self._operating_point(current, k_load, sol)

    def at_voltage(self, voltage: Any, *, load_stiffness: Any = 0.0, elements: int = 200) -> VBeamOperatingPoint:
        """The actuator driven by a ``voltage`` (V) across its anchors, against ``load_stiffness`` (N/m).

        The current is the root of V(I) = voltage (V rises with I: the resistance only grows
        with temperature), found with brentq to 1e-12 A.
        """
        volts = check_number("voltage", voltage, lo=0.0)
        k_load = check_number("load_stiffness", load_stiffness, lo=0.0)
        if volts == 0.0:
            return self.operate(0.0, load_stiffness=k_load, elements=elements)

        def excess(i_total: float) -> float:
            return self.operate(i_total, elements=elements).voltage - volts

        hi = volts / (self.operate(0.0, elements=elements).resistance * 2)  # half the cold current
        while True:
            try:
                if excess(hi) >= 0:
                    break
            except InputError:
                raise InputError(f"voltage = {show(volts)} V drives the beams out of the electro-thermal model "
                                 f"(past the melting point of silicon or into thermal runaway)") from None
            hi *= 1.5
        lo = hi / 1.5 if excess(hi / 1.5) < 0 else 0.0
        current = brentq(excess, lo, hi, xtol=1e-12, rtol=1e-12)
        return self.operate(current, load_stiffness=k_load, elements=elements)

    def expansion_for(self, force: Any, travel: Any) -> float:
        """The half-beam expansion (m, Eq 4.62) at which the actuator pushes ``force`` (N) at the
        stroke ``travel`` (m): the load line (Eq 3.4) blocked = force + n k travel, and the
        blocked force n 2 E A delta / (L/2) sin(theta) (Eq 4.64) solved for delta."""
        force = check_number("force", force, lo=0.0, dimension="force")
        travel = check_number("travel", travel, lo=0.0, hi=self.length, dimension="length")
        blocked = force + self.total_stiffness * travel
        return blocked * self.segment_length / (2 * self.n_beams * self.youngs_modulus * self.area
                                                * math.sin(self.angle))

    def uniform_temperature_for(self, expansion: Any) -> float:
        """The uniform beam temperature (K) whose Eq 4.62 expansion is ``expansion`` (m):
        alpha(T) (T - T_inf) L/2 = expansion; inf if even the melting point is short of it.

        It bounds the peak temperature of *any* drive from below, whatever the heat path and
        the pulse: Eq 4.62 is the integral of f(T) = alpha(T) (T - T_inf) over the half-beam,
        f rises with T, so the largest f of a temperature field is at least its mean,
        expansion / (L/2), and the hottest node at least the uniform T with that f. The anchors
        are held at T_inf, so no field reaches the bound: it is strict.
        """
        delta = check_number("expansion", expansion, lo=0.0, dimension="length")
        T_inf, half = self.ambient_temperature, self.segment_length

        def f(T: float) -> float:
            return float(self.expansion_coefficient_at(np.array([T]))[0]) * (T - T_inf) * half - delta

        if delta == 0.0:
            return T_inf
        if f(SILICON_MELTING_POINT) < 0:  # no beam below melting expands so far
            return math.inf
        return float(brentq(f, T_inf, SILICON_MELTING_POINT, xtol=1e-9))

    def _operating_point(self, current: float, k_load: float, sol: ThermalSolution) -> VBeamOperatingPoint:
        n = self.n_beams
        k1 = self.stiffness()
        developed = self.youngs_modulus * self.area * sol.expansion / self.segment_length  # Eq 4.64
        blocked_one = 2 * developed * math.sin(self.angle)  # transverse components of both halves
        k_total = n * k1.stiffness
        blocked = n * blocked_one
        displacement = blocked / (k_total + k_load)  # Eq 3.4: F = k_act (d_free - x) = k_load x
        output = k_load * displacement
        resistance = sol.resistance / n
        voltage = sol.current * sol.resistance
        return VBeamOperatingPoint(
            current=current, current_per_beam=sol.current, voltage=voltage, power=voltage * current,
            resistance=resistance, max_temperature=sol.max_temperature, mean_temperature=sol.mean_temperature,
            expansion=sol.expansion, developed_force=developed, blocked_force=blocked, stiffness=k_total,
            free_displacement=blocked / k_total, load_stiffness=k_load, displacement=displacement,
            output_force=output, axial_force=k1.axial_reaction * output / n,  # Eq 4.47, per half-beam
            blocked_axial_force=k1.axial_reaction * blocked_one, buckling_load=self.buckling_load,
            iterations=sol.iterations,
        )

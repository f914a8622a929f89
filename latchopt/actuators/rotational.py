"""The offset-beam rotational thermal actuator (thesis Sections 2.2, 3.2.2, 4.8, 5.4; Appendix A.2.1).

Two beams of length L, anchored at their outer ends, meet a central yoke whose axis is offset by
r1 (``offset``) from theirs (Figure 2.4, Figure 4.29). Current through the beams heats them;
their expansion, acting on the offset, is a torque about the pivot P that rotates the yoke.

The model is the thesis' electro-thermal finite difference (Section 4.8):

* the steady 1-D heat equation of a beam over the substrate, Eq 4.55,
  ``k_s T'' + J^2 rho - S k_a (T - T_inf) / (g h) = 0``, with the shape factor S of Eq 4.58
  (Currano) or Eq 4.57 (Maloney), discretised as Eq 4.61;
* temperature-dependent k_s (Eq 4.59), k_a (Eq 4.60), rho (Section 4.8: 4.7e-8 Ohm m/K) and
  alpha (Eq 4.63), updated from the previous iterate until the largest temperature change is
  below ``tol`` (1e-3 K in Section 4.8 and A.2.1);
* the free expansion by the trapezoid rule (Eq 4.62), the equivalent force F = E A delta / L
  (Eq 4.64), the torque M = 2 F r1 (A.2.1), the torsion stiffness of Eq 4.65-4.67 and the free
  rotation theta = M / k_theta (A.2.1);
* in vacuum the air term is dropped (Eq 4.70); the closed form of Eq 4.71-4.73 with constant
  properties is :func:`vacuum_closed_form`.

Variants (``variant=``), documented in docs/actuators-rotational.md:

* ``"a2.1"`` (default): A.2.1 ``therm_rot_iter2.m`` as printed. Its grid is ``linspace(0, 2L)``
  (100 nodes, dx = 2L/99) cut in half, so the symmetry node sits at 50 dx = 1.0101 L from the
  anchor; the expansion and resistance sums run over elements 2..N only (0.9899 L, the element
  next to the anchor left out); the stop test is ``abs(max(T - Told)) > tol``.
* ``"text"``: Section 4.8 as written: the beam is exactly [0, L], the trapezoid of Eq 4.62 covers
  all of it, the stop test is the largest change of any element.
* ``"conservative"``: as ``"text"`` with the heat equation in flux form d/dx(k_s dT/dx) (face
  conductivities, arithmetic means). Not in the thesis: the printed k_s T'' drops the
  k_s'(T) T'^2 term, so its heat flows do not balance the Joule power exactly; this form does,
  to the iteration tolerance (:attr:`OperatingPoint.energy_imbalance`).

SI units throughout: m, A, K, W, Ohm, N, N m, rad (``*_deg`` properties give degrees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Iterable, Literal

import numpy as np
from scipy.linalg import solve_banded
from scipy.optimize import brentq

from ..errors import InputError, IntegrationError
from ..units import check_number, replace_fields, show
from .materials import air_conductivity, shape_factor, silicon_conductivity, silicon_expansion, silicon_resistivity

__all__ = [
    "RotationalActuator",
    "OperatingPoint",
    "RotationCurve",
    "VacuumClosedForm",
    "VARIANTS",
    "AMBIENTS",
    "A21_CURRENTS",
    "solve",
    "rotation_curve",
    "vacuum_closed_form",
    "current_for_power",
    "thermal_cutoff",
    "silicon_conductivity",
    "air_conductivity",
    "silicon_resistivity",
    "silicon_expansion",
]

Variant = Literal["a2.1", "text", "conservative"]
Ambient = Literal["air", "vacuum"]
VARIANTS: tuple[str, ...] = ("a2.1", "text", "conservative")
AMBIENTS: tuple[str, ...] = ("air", "vacuum")

#: A.2.1 ``curr = linspace(0, 12e-3, 13)``: the currents of the printed run (A).
A21_CURRENTS = np.linspace(0.0, 12e-3, 13)

#: A.2.1 ``x = linspace(0, 2*L)``: MATLAB's default 100 points, of which N = 50 are unknowns.
_A21_NODES = 50
_DEFAULT_TOL = 1e-3  # K, Section 4.8 and A.2.1
_DEFAULT_MAX_ITER = 200
_SHAPE_FACTORS = ("currano", "maloney")

# Upper bounds of the fields (far outside any MEMS device) and the air fit's range (Eq 4.60).
_MAX_LENGTH = 1.0
_T_RANGE = (100.0, 950.0)  # K: "within 1 % over the range of 100 K to 950 K" (Eq 4.60)
_RUNAWAY = (50.0, 1e4)  # K: an iterate outside this is diverging (silicon melts at 1687 K)


# (material laws: .materials)


# ---- the design -------------------------------------------------------------------------------
def _check_positive_length(name: str, value: Any) -> float:
    return check_number(name, value, lo=0.0, lo_open=True, hi=_MAX_LENGTH, dimension="length")


@dataclass(frozen=True)
class RotationalActuator:
    """One offset-beam rotational thermal actuator (SI units). Defaults: A.2.1's inputs.

    Attributes
    ----------
    length : L, one beam from its anchor to the pivot (m); the span is 2L. A.2.1: 600 um.
    width : w, beam width in the plane (m), 7 um.
    height : h, beam height = SOI device layer (m), 20 um.
    gap : g, air gap beam-substrate = buried oxide (m), 2 um.
    offset : r1, offset between each beam's axis and the pivot (m), 5 um.
    yoke_length : r2, the moment arm at which a translation is taken (m); 485 um (Section 3.2.2).
        Only :attr:`OperatingPoint.blocked_force`, free translation and Eq 4.69 use it.
    youngs_modulus : E (Pa), 169 GPa (A.2.1).
    resistivity : rho at ``ambient_temperature`` (Ohm m), A.2.1 ``p = 5e-3/100``.
    resistivity_slope : d rho / dT (Ohm m / K), 4.7e-8 (Section 4.8, measured, Fig 4.31).
    ambient_temperature : T_inf, anchors and substrate (K), 298 (A.2.1); 100-950 K (Eq 4.60).
    shape_factor_model : ``"currano"`` S = 4/w (g + h/50) + 1 (Eq 4.58, A.2.1) or ``"maloney"``
        S = 4/w (g + 1 um) + 1 (Eq 4.57, commented out in A.2.1).
    """

    length: float = 600e-6
    width: float = 7e-6
    height: float = 20e-6
    gap: float = 2e-6
    offset: float = 5e-6
    yoke_length: float = 485e-6
    youngs_modulus: float = 169e9
    resistivity: float = 5.0e-5
    resistivity_slope: float = 4.7e-8
    ambient_temperature: float = 298.0
    shape_factor_model: str = "currano"

    def __post_init__(self) -> None:
        for f in fields(self):
            name, value = f.name, getattr(self, f.name)
            if name == "shape_factor_model":
                if not isinstance(value, str) or value not in _SHAPE_FACTORS:
                    raise InputError(f"shape_factor_model must be one of {', '.join(_SHAPE_FACTORS)} "
                                     f"(got {show(value)})")
                continue
            if name in ("length", "width", "height", "gap", "offset", "yoke_length"):
                x = _check_positive_length(name, value)
            elif name == "youngs_modulus":
                x = check_number(name, value, lo=0.0, lo_open=True, hi=1e13, dimension="pressure")
            elif name == "resistivity":
                x = check_number(name, value, lo=0.0, lo_open=True, hi=1e3)
            elif name == "resistivity_slope":
                x = check_number(name, value, lo=0.0, hi=1.0)
            else:  # ambient_temperature
                x = check_number(name, value, lo=_T_RANGE[0], hi=_T_RANGE[1])
            object.__setattr__(self, name, x)
        if not self.width < self.length:
            raise InputError(f"width = {show(self.width)} m must be smaller than length = {show(self.length)} m: "
                             "the actuator beams are beams, longer than they are wide")
        if not self.offset < self.length:
            raise InputError(f"offset = {show(self.offset)} m must be smaller than length = {show(self.length)} m: "
                             "r1 is a small offset of the beams' axis from the pivot (Fig 4.29)")

    def replace(self, **changes: Any) -> "RotationalActuator":
        """A copy with some fields changed (validated like the constructor)."""
        return replace_fields(self, changes, what="actuator")

    # ---- geometry and stiffness ---------------------------------------------------------------
    @property
    def area(self) -> float:
        """A = w h (m^2), A.2.1."""
        return self.width * self.height

    @property
    def inertia(self) -> float:
        """I = h w^3 / 12 (m^4), in-plane bending, A.2.1."""
        return self.height * self.width**3 / 12.0

    @property
    def shape_factor(self) -> float:
        """S: Eq 4.58 (A.2.1) ``4/w*(g+h/50)+1``, or Eq 4.57 ``4/w*(1e-6+g)+1`` (Maloney)."""
        if self.shape_factor_model == "maloney":
            return 4.0 / self.width * (1e-6 + self.gap) + 1.0
        return shape_factor(self.width, self.height, self.gap)

    @property
    def clamped_pinned_stiffness(self) -> float:
        """k_cp = 4 E I / L (N m/rad), Eq 4.65."""
        return 4.0 * self.youngs_modulus * self.inertia / self.length

    @property
    def extension_stiffness(self) -> float:
        """k_ext = E A r1^2 / L (N m/rad), Eq 4.66."""
        return self.youngs_modulus * self.area * self.offset**2 / self.length

    @property
    def rotational_stiffness(self) -> float:
        """k_theta = 2 (k_cp + k_ext) = 2E/L (4I + A r1^2) (N m/rad), Eq 4.67 = A.2.1 ``k``."""
        return 2.0 * self.youngs_modulus / self.length * (4.0 * self.inertia + self.area * self.offset**2)

    @property
    def translational_stiffness(self) -> float:
        """k = k_theta / r2^2 (N/m) at the yoke, Eq 4.68-4.69."""
        return self.rotational_stiffness / self.yoke_length**2

    @property
    def optimum_offset(self) -> float:
        """r1 maximising the free rotation at any current, w / sqrt(3) (m).

        The heat problem does not involve r1, and theta = A r1 delta / (4I + A r1^2) is largest
        at A r1^2 = 4I, i.e. r1 = w/sqrt(3) = 0.577 w: the slope of Eq 4.74 (Fig 4.35).
        """
        return self.width / math.sqrt(3.0)

    @property
    def cold_resistance(self) -> float:
        """Resistance of both beams at T_inf, rho 2L / A (Ohm)."""
        return self.resistivity * 2.0 * self.length / self.area


# ---- results ----------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class OperatingPoint:
    """The steady state at one current. Device quantities count both beams.

    Attributes
    ----------
    current : I (A).
    rotation : free rotation theta = M / k_theta (rad), A.2.1 ``theta`` (there in degrees).
    expansion : free thermal expansion delta of one beam (m), Eq 4.62.
    force : equivalent axial force of one beam F = E A delta / L (N), Eq 4.64: its blocked force.
    torque : blocked moment M = 2 F r1 about P (N m), A.2.1 ``M``.
    blocked_force : M / r2 (N), the blocked force at the yoke (Fig 3.37's intercepts).
    peak_temperature : largest node temperature (K), A.2.1 ``max_temp``.
    resistance : both beams (Ohm). A.2.1's ``total_resistance`` is one beam (half of this).
    power : I^2 R (W).
    heat_to_substrate : conducted through the air gap (W), the S k_a term of Eq 4.55.
    heat_to_anchors : conducted into both anchors (W), with the Joule heat of the half element
        next to each anchor (the grid's node 0 is held at T_inf).
    iterations : property updates to convergence (A.2.1 ``iter``).
    position, temperature : the nodes from the anchor (x = 0, at T_inf) to the symmetry plane (m, K).
    variant, ambient, tol : how it was computed.
    """

    current: float
    rotation: float
    expansion: float
    force: float
    torque: float
    blocked_force: float
    peak_temperature: float
    resistance: float
    power: float
    heat_to_substrate: float
    heat_to_anchors: float
    iterations: int
    position: np.ndarray
    temperature: np.ndarray
    variant: str
    ambient: str
    tol: float

    @property
    def rotation_deg(self) -> float:
        return math.degrees(self.rotation)

    @property
    def energy_imbalance(self) -> float:
        """(P - heat out) / P; 0 for zero current. ~1e-6 for ``"conservative"``, not 0 for the others."""
        if self.power == 0.0:
            return 0.0
        return (self.power - self.heat_to_substrate - self.heat_to_anchors) / self.power

    @property
    def voltage(self) -> float:
        return self.current * self.resistance


@dataclass(frozen=True, eq=False)
class RotationCurve:
    """Free rotation and the other outputs against current (arrays, one entry per current)."""

    actuator: RotationalActuator
    points: tuple[OperatingPoint, ...]

    def _get(self, name: str) -> np.ndarray:
        return np.array([getattr(p, name) for p in self.points], dtype=float)

    @property
    def current(self) -> np.ndarray:
        return self._get("current")

    @property
    def rotation(self) -> np.ndarray:
        return self._get("rotation")

    @property
    def rotation_deg(self) -> np.ndarray:
        return np.degrees(self.rotation)

    @property
    def free_translation(self) -> np.ndarray:
        """r2 theta (m): the free deflection at the yoke (small angles, Section 3.2.2)."""
        return self.actuator.yoke_length * self.rotation

    @property
    def torque(self) -> np.ndarray:
        return self._get("torque")

    @property
    def blocked_force(self) -> np.ndarray:
        return self._get("blocked_force")

    @property
    def peak_temperature(self) -> np.ndarray:
        return self._get("peak_temperature")

    @property
    def resistance(self) -> np.ndarray:
        return self._get("resistance")

    @property
    def power(self) -> np.ndarray:
        return self._get("power")

    @property
    def iterations(self) -> np.ndarray:
        return np.array([p.iterations for p in self.points], dtype=int)


@dataclass(frozen=True)
class VacuumClosedForm:
    """Eq 4.71-4.73: the vacuum solution with k_s, rho and alpha constant at T_inf.

    temperature(s) = T_inf + rho J^2 s (2L - s) / (2 k_s)  (T_inf at the anchor, dT/ds = 0 at
    the pivot s = L, as A.2.1's mirror node), expansion = alpha rho J^2 L^3 / (3 k_s),
    rotation = A r1 delta / (4I + A r1^2). See docs/actuators-rotational.md for the printed
    Eq 4.72 coefficient, which cannot be read from the text.
    """

    current: float
    peak_temperature: float
    expansion: float
    force: float
    torque: float
    rotation: float

    @property
    def rotation_deg(self) -> float:
        return math.degrees(self.rotation)


# ---- checks -----------------------------------------------------------------------------------
def _check_current(value: Any, name: str = "current") -> float:
    return check_number(name, value, lo=0.0, hi=10.0)


def _check_options(variant: Any, ambient: Any, tol: Any, max_iter: Any, n_nodes: Any) -> tuple[float, int, int]:
    if not isinstance(variant, str) or variant not in VARIANTS:
        raise InputError(f"variant must be one of {', '.join(VARIANTS)} (got {show(variant)})")
    if not isinstance(ambient, str) or ambient not in AMBIENTS:
        raise InputError(f"ambient must be one of {', '.join(AMBIENTS)} (got {show(ambient)})")
    tol = check_number("tol", tol, lo=0.0, lo_open=True, hi=100.0)
    max_iter = check_number("max_iter", max_iter, lo=1, hi=100_000, integer=True)
    if n_nodes is None:
        n_nodes = _A21_NODES
    n_nodes = check_number("n_nodes", n_nodes, lo=2, hi=1_000_000, integer=True)
    return tol, max_iter, n_nodes


# ---- the finite-difference model --------------------------------------------------------------
def _grid(act: RotationalActuator, variant: str, n: int) -> tuple[float, np.ndarray]:
    """Node spacing and positions of the n unknown nodes (node 0, the anchor, is at x = 0).

    A.2.1: ``x = linspace(0, 2L, 2N)``, ``dx = max(x)/(length(x)-1)`` = 2L/(2N-1); the unknowns
    sit at dx, 2dx, ..., N dx (the anchor is the ghost value ``T_inf*ks(1)/dx^2`` in ``D(1)``).
    Section 4.8: N equal elements over [0, L].
    """
    dx = 2.0 * act.length / (2 * n - 1) if variant == "a2.1" else act.length / n
    return dx, dx * np.arange(1, n + 1)


def _bands(ks: np.ndarray, ks_anchor: float, air: np.ndarray, dx2: float, conservative: bool) -> np.ndarray:
    """The tridiagonal matrix of Eq 4.61 in solve_banded's (1, 1) layout.

    Printed form (A.2.1 ``C = B.*repmat(ks,1,N)/dx^2 + S*diag(ka)/g/h``): row i is
    ks_i (2 T_i - T_{i-1} - T_{i+1}) / dx^2 + S ka_i T_i / (g h); the last row mirrors the
    symmetry plane (``B(N,N-1) = -2``). Flux form: ks_i -> face means (k_{i-1/2}, k_{i+1/2}).
    """
    n = ks.size
    ab = np.zeros((3, n))
    if conservative:
        k_nodes = np.concatenate(([ks_anchor], ks))
        kf = 0.5 * (k_nodes[:-1] + k_nodes[1:])  # kf[j]: face between node j and j+1 (node 0 = anchor)
        left, right = kf, np.append(kf[1:], kf[-1])  # mirror face at the symmetry plane
        ab[1] = (left + right) / dx2 + air
        ab[0, 1:] = -kf[1:] / dx2
        ab[2, :-1] = -kf[1:] / dx2
        ab[2, n - 2] *= 2.0
    else:
        ab[1] = 2.0 * ks / dx2 + air
        ab[0, 1:] = -ks[:-1] / dx2
        ab[2, :-1] = -ks[1:] / dx2
        ab[2, n - 2] *= 2.0  # B(N,N-1) = -2
    return ab


def _steady(act: RotationalActuator, current: float, variant: str, ambient: str, tol: float, max_iter: int,
            n: int) -> tuple[np.ndarray, np.ndarray, int, float, np.ndarray, np.ndarray]:
    """Picard iteration of Eq 4.61 with properties from the previous iterate (Section 4.8, A.2.1)."""
    T_inf = act.ambient_temperature
    dx, x = _grid(act, variant, n)
    dx2 = dx * dx
    J2 = (current / act.area) ** 2  # A.2.1 J = curr/A
    air_coef = act.shape_factor / (act.gap * act.height) if ambient == "air" else 0.0  # S/g/h
    conservative = variant == "conservative"
    ks_anchor = float(silicon_conductivity(T_inf))
    T = np.full(n, T_inf)  # "A uniform temperature of 298 K can be assumed for the first iteration"
    if current == 0.0:  # the first solve returns T_inf (to round-off): A.2.1 stops after one iteration
        return x, T, 1, dx, silicon_conductivity(T), air_coef * air_conductivity(T)
    for it in range(1, max_iter + 1):
        ks = silicon_conductivity(T)  # Eq 4.59
        ka = air_conductivity(T)  # Eq 4.60
        rho = silicon_resistivity(T, act.resistivity, act.resistivity_slope, T_inf)
        air = air_coef * ka
        rhs = air * T_inf + J2 * rho  # A.2.1 D = S*ka*T_inf/g/h + J^2 rho
        if conservative:
            rhs[0] += T_inf * 0.5 * (ks_anchor + ks[0]) / dx2
        else:
            rhs[0] += T_inf * ks[0] / dx2  # D(1) = D(1) + T_inf*ks(1)/dx^2
        T_new = solve_banded((1, 1), _bands(ks, ks_anchor, air, dx2, conservative), rhs,
                             overwrite_ab=True, overwrite_b=True, check_finite=False)
        diff = T_new - T
        change = abs(diff.max()) if variant == "a2.1" else np.abs(diff).max()  # A.2.1: abs(max(T-Told))
        T = T_new
        if not (np.all(np.isfinite(T)) and _RUNAWAY[0] < T.min() and T.max() < _RUNAWAY[1]):
            break  # diverging: no steady state
        if change <= tol:  # A.2.1: while abs(max(T-Told)) > 1e-3
            return x, T, it, dx, ks, air
    raise IntegrationError(
        f"the temperature did not converge at current = {current:g} A within {max_iter} iterations "
        f"(variant {variant}, {ambient}, tol {tol:g} K): no steady state (thermal runaway) or too few iterations"
    )


def solve(actuator: RotationalActuator, current: Any, *, variant: Variant = "a2.1", ambient: Ambient = "air",
          tol: float = _DEFAULT_TOL, max_iter: int = _DEFAULT_MAX_ITER, n_nodes: int | None = None) -> OperatingPoint:
    """The steady state at one ``current`` (A): Eq 4.55-4.67, A.2.1.

    ``tol`` (K) is the stop test on the temperature change between iterations (A.2.1: 1e-3);
    ``n_nodes`` the unknowns per beam (A.2.1: 50). ``ambient="vacuum"`` drops the air term (Eq 4.70).
    Raises :class:`~latchopt.errors.IntegrationError` if the iteration does not converge.
    """
    if not isinstance(actuator, RotationalActuator):
        raise InputError(f"actuator must be a RotationalActuator (got {show(actuator)})")
    current = _check_current(current)
    tol, max_iter, n = _check_options(variant, ambient, tol, max_iter, n_nodes)
    return _operating_point(actuator, current, variant, ambient, tol, max_iter, n)


def _operating_point(act: RotationalActuator, current: float, variant: str, ambient: str, tol: float, max_iter: int,
                     n: int) -> OperatingPoint:
    T_inf = act.ambient_temperature
    x, T, iterations, dx, ks_last, air_last = _steady(act, current, variant, ambient, tol, max_iter, n)
    A, E = act.area, act.youngs_modulus
    if variant == "a2.1":
        nodes_T = T  # elements s = 2..N of A.2.1: between unknown nodes only
        ks_edge = ks_last[0]
        anchor_half = 0.0
    else:
        nodes_T = np.concatenate(([T_inf], T))  # Eq 4.62 over [0, L]: node 0 is the anchor
        ks_edge = 0.5 * (float(silicon_conductivity(T_inf)) + ks_last[0]) if variant == "conservative" else ks_last[0]
        anchor_half = (current / A) ** 2 * act.resistivity * A * dx / 2.0
    avg_T = 0.5 * (nodes_T[1:] + nodes_T[:-1])  # A.2.1 avg_T = (T(s)+T(s-1))/2
    rise = nodes_T - T_inf
    # Eq 4.62-4.63 by the trapezoid rule with an element-wise alpha (A.2.1 loop over s)
    expansion = float(np.sum(silicon_expansion(avg_T) * dx / 2.0 * (rise[1:] + rise[:-1])))
    beam_resistance = float(np.sum(silicon_resistivity(avg_T, act.resistivity, act.resistivity_slope, T_inf))
                            * dx / A)  # A.2.1 total_resistance (one beam)
    resistance = 2.0 * beam_resistance
    force = expansion * E * A / act.length  # Eq 4.64, A.2.1 F = delta*E*w*h/L
    torque = 2.0 * force * act.offset  # A.2.1 M = 2*F*offset
    rotation = torque / act.rotational_stiffness  # A.2.1 theta = M/k (here in rad)
    # heat flows of one beam, with the conductances of the last solve (trapezoid weights: half cell at the mirror)
    weights = np.ones_like(T)
    weights[-1] = 0.5
    substrate = float(np.sum(weights * air_last * (T - T_inf))) * A * dx
    anchors = ks_edge * A * (T[0] - T_inf) / dx + anchor_half
    return OperatingPoint(
        current=current, rotation=rotation, expansion=expansion, force=force, torque=torque,
        blocked_force=torque / act.yoke_length, peak_temperature=float(T.max()), resistance=resistance,
        power=current**2 * resistance, heat_to_substrate=2.0 * substrate, heat_to_anchors=2.0 * anchors,
        iterations=iterations, position=np.concatenate(([0.0], x)), temperature=np.concatenate(([T_inf], T)),
        variant=variant, ambient=ambient, tol=tol,
    )


def rotation_curve(actuator: RotationalActuator, currents: Iterable[Any] | None = None, *,
                   variant: Variant = "a2.1", ambient: Ambient = "air", tol: float = _DEFAULT_TOL,
                   max_iter: int = _DEFAULT_MAX_ITER, n_nodes: int | None = None) -> RotationCurve:
    """Free rotation (and the rest) against current: A.2.1's loop over ``curr``.

    ``currents`` (A) default to A.2.1's 0-12 mA in 13 steps. Options as :func:`solve`.
    """
    if not isinstance(actuator, RotationalActuator):
        raise InputError(f"actuator must be a RotationalActuator (got {show(actuator)})")
    raw = A21_CURRENTS if currents is None else currents
    if isinstance(raw, (str, bytes)) or not hasattr(raw, "__iter__"):
        raise InputError(f"currents must be a sequence of currents in A (got {show(raw)})")
    values = [_check_current(c, f"currents[{i}]") for i, c in enumerate(raw)]
    if not values:
        raise InputError("currents is empty: give at least one current (A)")
    tol, max_iter, n = _check_options(variant, ambient, tol, max_iter, n_nodes)
    points = tuple(_operating_point(actuator, c, variant, ambient, tol, max_iter, n) for c in values)
    return RotationCurve(actuator=actuator, points=points)


def vacuum_closed_form(actuator: RotationalActuator, current: Any) -> VacuumClosedForm:
    """Eq 4.71-4.73 at ``current`` (A), with k_s, rho, alpha taken at T_inf (constant properties)."""
    if not isinstance(actuator, RotationalActuator):
        raise InputError(f"actuator must be a RotationalActuator (got {show(actuator)})")
    current = _check_current(current)
    act = actuator
    T_inf = act.ambient_temperature
    ks = float(silicon_conductivity(T_inf))
    alpha = float(silicon_expansion(T_inf))
    q = act.resistivity * (current / act.area) ** 2  # rho J^2
    L = act.length
    expansion = alpha * q * L**3 / (3.0 * ks)  # integral of Eq 4.71 over [0, L]
    force = act.youngs_modulus * act.area * expansion / L  # Eq 4.64
    torque = 2.0 * force * act.offset
    return VacuumClosedForm(current=current, peak_temperature=T_inf + q * L**2 / (2.0 * ks), expansion=expansion,
                            force=force, torque=torque, rotation=torque / act.rotational_stiffness)


def current_for_power(actuator: RotationalActuator, power: Any, *, variant: Variant = "a2.1",
                      ambient: Ambient = "air", tol: float = _DEFAULT_TOL, rtol: float = 1e-6) -> OperatingPoint:
    """The operating point consuming ``power`` (W), as the constant-power studies of Section 4.8.1 (50 mW)."""
    if not isinstance(actuator, RotationalActuator):
        raise InputError(f"actuator must be a RotationalActuator (got {show(actuator)})")
    power = check_number("power", power, lo=0.0, hi=1e3)
    tol, max_iter, n = _check_options(variant, ambient, tol, _DEFAULT_MAX_ITER, None)
    if power == 0.0:
        return _operating_point(actuator, 0.0, variant, ambient, tol, max_iter, n)

    def excess(i: float) -> float:
        return _operating_point(actuator, i, variant, ambient, tol, max_iter, n).power - power

    hi = math.sqrt(power / actuator.cold_resistance)  # the resistance only rises with temperature
    while excess(hi) < 0:
        hi *= 1.5
    current = brentq(excess, 0.0, hi, rtol=rtol)
    return _operating_point(actuator, current, variant, ambient, tol, max_iter, n)


def thermal_cutoff(actuator: RotationalActuator, current: Any = 0.0, *, density: float = 2330.0,
                   specific_heat: float = 712.0, variant: Variant = "a2.1", ambient: Ambient = "air",
                   n_nodes: int | None = None) -> float:
    """-3 dB frequency (Hz) of the expansion's small-signal response to a modulated Joule heat.

    Not in the thesis model, which is steady: the transient of Eq 4.55, rho_m c dT/dt =
    (Eq 4.55 left side), linearised about the steady state at ``current`` (conductances frozen,
    the Joule feedback J^2 d rho/dT kept), driven by a heat source proportional to rho(T) and
    read through the expansion weights of Eq 4.62. ``density`` is A.2.5's silicon; the
    ``specific_heat`` (J/kg K) is a handbook value for silicon at 300 K, not from the thesis.
    Compare with the measured cutoffs of Section 3.2.2 (about 350, 285, 270 Hz for L = 400 um,
    w = 5, 7, 10 um in air).
    """
    if not isinstance(actuator, RotationalActuator):
        raise InputError(f"actuator must be a RotationalActuator (got {show(actuator)})")
    current = _check_current(current)
    density = check_number("density", density, lo=0.0, lo_open=True, hi=1e5, dimension="density")
    specific_heat = check_number("specific_heat", specific_heat, lo=0.0, lo_open=True, hi=1e6)
    _, max_iter, n = _check_options(variant, ambient, _DEFAULT_TOL, _DEFAULT_MAX_ITER, n_nodes)
    act = actuator
    T_inf = act.ambient_temperature
    x, T, _, dx, ks, air = _steady(act, current, variant, ambient, 1e-9, max_iter, n)
    ab = _bands(ks, float(silicon_conductivity(T_inf)), air, dx * dx, variant == "conservative")
    K = np.diag(ab[1]) + np.diag(ab[0, 1:], 1) + np.diag(ab[2, :-1], -1)
    K -= np.diag(np.full(n, (current / act.area) ** 2 * act.resistivity_slope))
    source = silicon_resistivity(T, act.resistivity, act.resistivity_slope, T_inf)
    weights = np.full(n, dx)  # d(expansion)/dT_i of Eq 4.62 (alpha frozen)
    if variant == "a2.1":
        weights[0] = weights[-1] = dx / 2.0
    else:
        weights[-1] = dx / 2.0
    nodes_T = T if variant == "a2.1" else np.concatenate(([T_inf], T))
    alpha = silicon_expansion(0.5 * (nodes_T[1:] + nodes_T[:-1]))
    a_node = np.empty(n)
    if variant == "a2.1":
        a_node[0], a_node[-1] = alpha[0], alpha[-1]
        a_node[1:-1] = 0.5 * (alpha[1:] + alpha[:-1])
    else:
        a_node[:-1] = 0.5 * (alpha[1:] + alpha[:-1])
        a_node[-1] = alpha[-1]
    weights = weights * a_node
    capacity = density * specific_heat

    def gain(f: float) -> float:
        response = np.linalg.solve(K + 2j * np.pi * f * capacity * np.eye(n), source)
        return float(abs(weights @ response))

    g0 = gain(0.0)
    if not g0 > 0:
        raise IntegrationError("the linearised thermal system has no static gain: no cutoff frequency")
    lo, hi = 1e-3, 1.0
    while gain(hi) > g0 / math.sqrt(2.0):
        lo, hi = hi, hi * 10.0
        if hi > 1e12:
            raise IntegrationError("no -3 dB frequency below 1 THz")
    return float(brentq(lambda f: gain(f) - g0 / math.sqrt(2.0), lo, hi, rtol=1e-8))

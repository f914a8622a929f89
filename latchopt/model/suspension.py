"""The folded suspension's in-plane stiffness, along the motion and across it, from its geometry.

The thesis lumps the suspension into one spring along the motion, k = p E t w^3 / (n L^3)
(Eq 4.29: p = 4 folded flexures in parallel, each of n = 5 clamped-guided beams of 12 EI / L^3
in series). An off-axis shock also pushes the mass *across* the motion (x, along the beams),
and that stiffness decides how far it moves sideways, and so how much the two latches' overlaps
differ (issue 23).

**The geometry** is the one the mask draws (:mod:`latchopt.mask.geometry`, Fig 2.1): each flexure
is a meander of n beams of length Lf and width Wf along x, at a pitch h = Wf + 40.5 um along
the motion y, joined at alternate ends by folds of width 20 um and length h; a link of the same
section joins beam 0 to the mass, and the last beam's outer end is anchored. The four flexures
are mirror images in x and in y, so the mass moves without rotating and the x-y couplings of
the four cancel: the suspension's stiffness in x (or y) is p times one flexure's with the mass
end guided (no rotation, no motion in the other direction).

**The closed form** (:func:`flexure_compliance`) is the unit-load method (Castigliano's second
theorem; Lobontiu and Garcia, *Mechanics of Microelectromechanical Systems*, Springer 2005,
Sections 3.4-3.5, where the folded and serpentine springs are solved so): the 3 x 3
compliance of the free mass end, C_ij = sum over segments of the integral of m_i m_j / EI +
n_i n_j / EA, with m_i, n_i the bending moment and axial force of a unit load i (Fx, Fy, Mz) at
the mass end. The integrands are quadratic along each straight segment, so the integrals are
exact (three-point Gauss-Legendre). The guided-end stiffness of one flexure in x is
(C^-1)_xx; in y (C^-1)_yy. Euler-Bernoulli members: shear and the finite size of the joints are
neglected (the folds are 20 um x ~52 um: a few % in the transverse figure, which is
dominated by bending of the long beams).

**Why the transverse stiffness is not E t w / L.** A force along the beams is carried axially
only if the meander's folds keep the beams from rotating. They do not: the force acts at the
mass, (n - 1) h ~ 0.2 mm across the meander from the anchor, so the beams carry its moment, and
bending of the long beams under that moment dominates. For Design 2 the transverse stiffness is
tens of N/m, ~30 x the axial 1.3 N/m, not the ~2e4 N/m of the beams in tension; see
docs/off-axis.md. The independent check is a finite-element frame of the same meander
(:func:`frame_stiffness`: the direct-stiffness method with Euler-Bernoulli frame elements),
which the tests compare with the closed form, with Eq 4.29 (rigid folds) and with the axial limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .design import SensorDesign

__all__ = ["FOLD_GAP", "FOLD_WIDTH", "SuspensionStiffness", "flexure_segments", "flexure_compliance",
           "suspension_stiffness", "frame_stiffness"]

#: gap between neighbouring beams of a meander (m): the Fig 2.1 band pitch is Wf + this
#: (SensorDesign's footprint and latchopt.mask.geometry.LayoutParameters.spring_gap)
FOLD_GAP = 40.5e-6
#: width of the folds joining the beams and of the link to the mass (m), as drawn
#: (latchopt.mask.geometry.LayoutParameters.truss)
FOLD_WIDTH = 20e-6
_GAUSS = (np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)]), np.array([5 / 9, 8 / 9, 5 / 9]))


@dataclass(frozen=True)
class SuspensionStiffness:
    """The suspension's stiffness (N/m) along the motion (axial, y) and across it (transverse,
    x), from the meander geometry, beside Eq 4.29's axial k."""

    axial: float  # N/m, p (C^-1)_yy
    transverse: float  # N/m, p (C^-1)_xx
    eq_4_29: float  # N/m: p E t w^3 / (n L^3), the model's k (design.lumped().k, without its material)
    beams_in_tension: float  # N/m: p E t w / (n L), the transverse limit of rigid folds and no moment
    out_of_plane: float  # N/m: p E w t^3 / (n L^3), Eq 4.29 with t and w exchanged (the folds' torsion neglected)

    @property
    def ratio(self) -> float:
        """transverse / axial: how much stiffer the suspension is across the motion."""
        return self.transverse / self.axial


def flexure_segments(design: SensorDesign, *, fold_width: float = FOLD_WIDTH,
                     fold_gap: float = FOLD_GAP) -> list[tuple[tuple[float, float], tuple[float, float], float]]:
    """One flexure's centre lines as (start (x, y), end (x, y), width) in m, from the mass end
    (0, 0) to the anchor, of the as-built design (widths less its etch bias). The mass end is the
    foot of the link; beam j lies at y = (j + 1) h, h = Wf + fold_gap (drawn pitch)."""
    b = design.etch_bias
    wf, wt = design.Wf - b, max(fold_width - b, 1e-9)
    h = design.Wf + fold_gap  # the drawn pitch: a bias thins lines, it does not move them
    L = design.Lf
    segments = [((0.0, 0.0), (0.0, h), wt)]  # the link from the mass to beam 0's inner end
    for j in range(design.n_series):
        y = (j + 1) * h
        start, end = (0.0, L) if j % 2 == 0 else (L, 0.0)
        segments.append(((start, y), (end, y), wf))
        if j < design.n_series - 1:  # the fold to the next beam, at this beam's far end
            segments.append(((end, y), (end, y + h), wt))
    return segments


def flexure_compliance(design: SensorDesign, **geometry) -> np.ndarray:
    """The 3 x 3 compliance (m/N, 1/N, 1/(N m)) of one flexure's mass end, in (x, y, rotation)
    under (Fx, Fy, Mz), by the unit-load method (module docstring). E is the design's."""
    E, t = design.youngs_modulus, design.t
    nodes, weights = _GAUSS
    c = np.zeros((3, 3))
    for (x0, y0), (x1, y1), w in flexure_segments(design, **geometry):
        length = math.hypot(x1 - x0, y1 - y0)
        ei, ea = E * t * w**3 / 12.0, E * t * w
        s = 0.5 * (nodes + 1.0)
        x, y = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
        # the moment at (x, y) of a unit Fx, Fy, Mz at the mass end (0, 0): (P - Q) x F
        m = np.stack([y, -x, np.ones_like(x)])
        horizontal = abs(y1 - y0) < abs(x1 - x0)
        n = np.array([1.0 if horizontal else 0.0, 0.0 if horizontal else 1.0, 0.0])
        c += 0.5 * length * (m * weights) @ m.T / ei + length * np.outer(n, n) / ea
    return c


def suspension_stiffness(design: SensorDesign, **geometry) -> SuspensionStiffness:
    """The as-built suspension's axial and transverse stiffness (N/m); see the module docstring."""
    k = np.linalg.inv(flexure_compliance(design, **geometry))
    p, n = design.n_parallel, design.n_series
    E, t, w, L = design.youngs_modulus, design.t, design.Wf - design.etch_bias, design.Lf
    return SuspensionStiffness(axial=float(p * k[1, 1]), transverse=float(p * k[0, 0]),
                               eq_4_29=p * E * t * w**3 / (n * L**3), beams_in_tension=p * E * t * w / (n * L),
                               out_of_plane=p * E * w * t**3 / (n * L**3))


def frame_stiffness(design: SensorDesign, *, elements_per_segment: int = 4, **geometry) -> np.ndarray:
    """The 2 x 2 guided-end stiffness (N/m) in (x, y) of one flexure by a finite-element frame
    (direct stiffness method, Euler-Bernoulli frame elements with axial stiffness), the
    independent check of :func:`flexure_compliance`: the mass end is moved by a unit x or y with
    its rotation held, the anchor clamped."""
    E, t = design.youngs_modulus, design.t
    points: list[tuple[float, float]] = []
    elements: list[tuple[int, int, float]] = []
    for (x0, y0), (x1, y1), w in flexure_segments(design, **geometry):
        if not points:
            points.append((x0, y0))
        first = len(points) - 1
        for i in range(1, elements_per_segment + 1):
            f = i / elements_per_segment
            points.append((x0 + f * (x1 - x0), y0 + f * (y1 - y0)))
            elements.append((first + i - 1, first + i, w))
    n_dof = 3 * len(points)
    K = np.zeros((n_dof, n_dof), dtype=np.longdouble)  # assembled wide: see the solve below
    for a, b, w in elements:
        (xa, ya), (xb, yb) = points[a], points[b]
        L = math.hypot(xb - xa, yb - ya)
        c, s = (xb - xa) / L, (yb - ya) / L
        ea, ei = E * t * w / L, E * t * w**3 / 12.0
        k = np.array([[ea, 0, 0, -ea, 0, 0],
                      [0, 12 * ei / L**3, 6 * ei / L**2, 0, -12 * ei / L**3, 6 * ei / L**2],
                      [0, 6 * ei / L**2, 4 * ei / L, 0, -6 * ei / L**2, 2 * ei / L],
                      [-ea, 0, 0, ea, 0, 0],
                      [0, -12 * ei / L**3, -6 * ei / L**2, 0, 12 * ei / L**3, -6 * ei / L**2],
                      [0, 6 * ei / L**2, 2 * ei / L, 0, -6 * ei / L**2, 4 * ei / L]])
        rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        r = np.zeros((6, 6))
        r[0:3, 0:3] = r[3:6, 3:6] = rot
        dofs = [3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2]
        K[np.ix_(dofs, dofs)] += r.T @ k @ r
    fixed = [0, 1, 2, n_dof - 3, n_dof - 2, n_dof - 1]  # the mass end (moved) and the anchor (clamped)
    free = [i for i in range(n_dof) if i not in fixed]
    # the beams' bending is ~1e-9 of the folds' axial stiffness: scaled to a unit diagonal and
    # refined once against an extended-precision residual, the solve keeps ~1e-9 of its digits
    wide = K
    kff = wide[np.ix_(free, free)]
    scale = (1.0 / np.sqrt(np.diag(kff))).astype(float)
    scaled = (kff * scale[:, None] * scale[None, :]).astype(float)
    out = np.zeros((2, 2))
    for j in range(2):  # a unit x, then a unit y, of the mass end, its rotation held
        imposed = np.zeros(n_dof, dtype=np.longdouble)
        imposed[j] = 1.0
        rhs = -(wide[np.ix_(free, fixed)] @ imposed[fixed])
        v = np.zeros(len(free), dtype=np.longdouble)
        for _ in range(3):  # iterative refinement: each residual in extended precision
            residual = rhs - kff @ v
            v = v + np.linalg.solve(scaled, (residual * scale).astype(float)) * scale
        u = imposed.copy()
        u[free] = v
        out[:, j] = (wide @ u)[:2].astype(float)
    return out

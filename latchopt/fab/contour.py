"""The yield of a window from its two contours in the etch bias (``fab.yield.estimator = "contour"``).

The wafer of :class:`~latchopt.fab.robust.WaferScatter` draws the etch bias b ~ N(b_mean,
b_sigma) truncated at 0 and, independently, the friction mu ~ U(mu_low, mu_high). The latching
threshold T falls with the bias (thinner suspension and latch beams, Eqs 4.29 and 4.19: both
stiffnesses grow as the cube of the width), so at one mu the sensors whose threshold lies in
[lo, hi] are those with b between two contours, c_hi(mu) <= b <= c_lo(mu), where T(c_A) = A:

    Y = E_mu[ F(min(c_lo, b_built)) - F(min(c_hi, b_built)) ]

with F the bias distribution's CDF and b_built the largest bias that leaves a line. So the
yield needs no wafer samples, only the contours at a few mu:

* **mu**: each contour c_A(mu) is found at CONTOUR_MU_NODES friction values, the ends and the
  middle of [mu_low, mu_high], and interpolated between them by the quadratic through the three
  (T, and so c_A, is smooth in mu); F(c_A(mu)) is then averaged over MU_POINTS midpoints. The
  contours are interpolated, not the integrand: with a narrow bias distribution F(c_A(mu)) is a
  step in mu that no rule on a few nodes integrates, while c_A(mu) stays smooth. Where the
  interpolation's stated error exceeds REFINE_ABOVE (a contour that bends, or is clipped at
  b = 0 where the window lies below every threshold), every interval is halved, up to
  MAX_MU_NODES nodes, and the contours are interpolated by a monotone cubic (PCHIP).
* **The guide**: the single-factor 1DOF model under "full" (``model="1dof-single"``, 0.2 ms a
  run) gives its own contour by Brent's method on its latch margin, in the bias, at the
  amplitude A / r, where r = T2 / T1 is the 2DOF-to-1DOF threshold ratio of one "matched"
  2DOF threshold at that mu (within 0.002-0.31 % of 1, and nearly constant over the bias:
  docs/criterion.md).
* **The certificate**: two 2DOF simulations at amplitude A, at the predicted contour -+
  CONTOUR_HALF_WIDTH, one that does not latch and one that does, bracket the 2DOF contour (T is
  monotone in b). When the guide is off, the bracket marches out, doubling, and is bisected
  down to 2 x CONTOUR_HALF_WIDTH.
* **The stated error** (``YieldResult.stderr``, not binomial): half the wafer mass between the
  yields of the brackets' outer and inner ends (certain, given the monotone T), plus the
  interpolation's: on the 1DOF guide (at the mean ratio r), the largest distance e_A between its
  contour and the interpolant through its own nodes at the quarter points of each interval,
  turned into the mean over mu of the wafer mass within that interval's e_A of c_A(mu).

A node whose 1DOF guide fails (a self-locking latch near mu ~ 1), whose matched threshold does
not latch, or whose 2DOF runs say T is not monotone in the bias hands the whole estimate over to
the sample count of :func:`~latchopt.fab.robust.latch_yield`; ``YieldResult.estimator`` then
says "count".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import IntegrationError
from ..model.design import DesignError, SensorDesign
from ..model.dynamics.simulate import simulate
from ..model.pulses import Pulse
from ..model.threshold import latch_threshold
from ..units import check_number
from .robust import WaferScatter, YieldResult, latch_yield

__all__ = ["latch_yield_contour", "largest_built_bias", "Contour", "CONTOUR_MU_NODES", "REFINE_ABOVE",
           "MAX_MU_NODES", "MU_POINTS", "CONTOUR_HALF_WIDTH"]

#: friction nodes: the ends and the middle of the range
CONTOUR_MU_NODES = 3
#: the interpolation's yield error above which every friction interval is halved, up to
#: MAX_MU_NODES nodes (a contour that bends in mu, or is clipped at b = 0 or the last built bias)
REFINE_ABOVE = 0.005
MAX_MU_NODES = 9
#: midpoints of the mean over mu of F(c(mu)) (CDF evaluations only)
MU_POINTS = 4096
#: m: half the width of a contour's certified bracket (1 nm of etch bias)
CONTOUR_HALF_WIDTH = 1e-9
#: m: the guide's contour is found to this bias
GUIDE_XTOL = 1e-13
#: m: the largest bias leaves a line at least this wide (SensorDesign's rule)
_MIN_LINE = 1e-9


@dataclass(frozen=True)
class Contour:
    """Where T(b) = ``amplitude_g`` at friction ``mu``: the 2DOF contour lies in (``below``,
    ``above``] (m): the design does not latch at the amplitude with bias ``below`` and does with
    ``above``. ``below`` = 0 when even b = 0 latches; ``above`` = b_built when no bias that
    leaves a line latches (the contour is beyond it). ``guide`` is the 1DOF prediction (m)."""

    amplitude_g: float
    mu: float
    below: float
    above: float
    guide: float
    simulations: int

    @property
    def bias(self) -> float:
        """The contour's estimate (m): the middle of its bracket."""
        return 0.5 * (self.below + self.above)


def largest_built_bias(design: SensorDesign) -> float:
    """The largest etch bias (m) that leaves ``design`` a line: the narrowest drawn width less the
    model's smallest length, stepped down (by 1e-3 of it) past the rounding that would leave less
    (SensorDesign refuses a bias whose as-built line is short of it)."""
    b = min(design.Wf, design.wl) - _MIN_LINE
    for _ in range(8):
        try:
            design.replace(etch_bias=b)
            return b
        except DesignError:
            b = max(b - 1e-3 * _MIN_LINE, 0.0)
    raise DesignError(f"no etch bias leaves a line of {design.to_dict()}")


def _latch_margin(design: SensorDesign, bias: float, amplitude: float, mu: float, model: str, pulse, criterion,
                  damping: float) -> float:
    r = simulate(design.replace(etch_bias=bias), amplitude, mu=mu, pulse=pulse, model=model, criterion=criterion,
                 damping=damping)
    if r.outcome == "failed":
        raise IntegrationError(f"integration failed at {amplitude!r} g, bias {bias!r} m, mu {mu!r} ({r.failure})")
    return r.latch_margin if not r.latched else max(r.latch_margin, 1e-30)


def _guide(design, amplitude, mu, b_built, pulse, damping) -> float:
    """The 1DOF "full" contour (m) at ``amplitude``, clipped to [0, b_built]."""
    from scipy.optimize import brentq

    def m(b: float) -> float:
        return _latch_margin(design, b, amplitude, mu, "1dof-single", pulse, "full", damping)

    m0 = m(0.0)
    if m0 > 0:
        return 0.0
    m1 = m(b_built)
    if m1 <= 0:
        return b_built
    return float(brentq(m, 0.0, b_built, xtol=GUIDE_XTOL))


def _certify(design, amplitude, mu, guide, b_built, pulse, criterion, damping) -> Contour:
    """The 2DOF contour's bracket around ``guide`` (see the module docstring)."""
    h = CONTOUR_HALF_WIDTH
    seen: dict[float, bool] = {}

    def latches(b: float) -> bool:
        if b not in seen:
            seen[b] = _latch_margin(design, b, amplitude, mu, "2dof", pulse, criterion, damping) > 0
        return seen[b]

    def bracket() -> tuple[float | None, float | None]:
        no = [b for b, v in seen.items() if not v]
        yes = [b for b, v in seen.items() if v]
        return (max(no) if no else None), (min(yes) if yes else None)

    below_b, above_b = min(max(guide - h, 0.0), b_built), min(max(guide + h, 0.0), b_built)
    latches(below_b)
    latches(above_b)
    step = 2 * h
    while True:
        lo, hi = bracket()
        if hi is None:  # nothing latches yet: go up, doubling, up to the last built bias
            if lo is not None and lo >= b_built:
                return Contour(amplitude, mu, b_built, b_built, guide, len(seen))
            step *= 2
            latches(min(lo + step, b_built))  # type: ignore[operator]
            continue
        if lo is None:  # everything latches: go down, doubling, to b = 0
            if hi <= 0.0:
                return Contour(amplitude, mu, 0.0, 0.0, guide, len(seen))
            step *= 2
            latches(max(hi - step, 0.0))
            continue
        if hi < lo:
            raise IntegrationError(f"T is not monotone in the etch bias at {amplitude!r} g, mu {mu!r}: "
                                   f"latches at {hi!r} m but not at {lo!r} m")
        if hi - lo <= 2 * h * (1 + 1e-9):
            return Contour(amplitude, mu, lo, hi, guide, len(seen))
        latches(0.5 * (lo + hi))


def _mu_nodes(scatter: WaferScatter) -> np.ndarray:
    """The friction nodes: the ends and the middle of [mu_low, mu_high] (one when they are equal)."""
    if scatter.mu_high == scatter.mu_low:
        return np.array([scatter.mu_low])
    return np.linspace(scatter.mu_low, scatter.mu_high, CONTOUR_MU_NODES)


def _through(nodes: np.ndarray, values, at: np.ndarray) -> np.ndarray:
    """The contour through (nodes, values), at ``at``: the quadratic through three nodes (a
    constant through one); through more (a refined range, where a contour bends or is clipped at
    a bias end) the monotone cubic of scipy's PchipInterpolator, which does not overshoot."""
    values = np.asarray(values, dtype=float)
    if nodes.size == 1:
        return np.full(at.shape, values[0])
    if nodes.size <= CONTOUR_MU_NODES:
        return np.polynomial.polynomial.polyval(at, np.polynomial.polynomial.polyfit(nodes, values, nodes.size - 1))
    from scipy.interpolate import PchipInterpolator

    return PchipInterpolator(nodes, values)(at)


def _midpoints(scatter: WaferScatter) -> np.ndarray:
    if scatter.mu_high == scatter.mu_low:
        return np.array([scatter.mu_low])
    return scatter.mu_low + (np.arange(MU_POINTS) + 0.5) / MU_POINTS * (scatter.mu_high - scatter.mu_low)


def _window_mass(cdf, c_hi, c_lo, b_built: float) -> np.ndarray:
    """P(c_hi <= b <= min(c_lo, b_built)) at each pair of contours (m): the mass of the biases
    whose T is in the window (0 where the contours cross)."""
    c_hi, top = np.asarray(c_hi, dtype=float), np.minimum(np.asarray(c_lo, dtype=float), b_built)
    return np.where(top > c_hi, np.clip(cdf(top) - cdf(c_hi), 0.0, None), 0.0)


def latch_yield_contour(design: SensorDesign, scatter: WaferScatter, target_g: float, window_g: float, *,
                        pulse: Pulse | None = None, criterion: str | None = None, max_g: float = 1000.0,
                        damping: float = 0.0) -> YieldResult:
    """The yield of :func:`~latchopt.fab.robust.latch_yield` from the window's contours in the
    etch bias (module docstring); ``max_g`` bounds the matched threshold's search. ``samples``
    is the number of friction nodes; ``low``, ``high`` and ``unbuilt`` are 0 (no wafer samples
    are drawn); ``stderr`` is the stated error."""
    target = check_number("target_g", target_g, lo=0.0, lo_open=True, hi=1e6)
    window = check_number("window_g", window_g, lo=0.0, lo_open=True, hi=target, hi_open=True)
    if (criterion or "full") != "full":
        raise ValueError(f"the contour yield is guided by the 1DOF 'full' model: criterion 'full' only "
                         f"(got {criterion!r})")
    lo, hi = target - window, target + window
    b_built = largest_built_bias(design)
    cdf = scatter.bias_distribution().cdf
    mus = _mu_nodes(scatter)
    found: dict[float, _Node] = {}
    at = _midpoints(scatter)

    def curve(nodes: list[_Node], edge: int, end: str) -> np.ndarray:  # a contour over mu, clipped
        return np.clip(_through(mus, [getattr(n.contours[edge], end) for n in nodes], at), 0.0, b_built)

    def mean_mass(c_hi: np.ndarray, c_lo: np.ndarray) -> float:
        return float(np.mean(_window_mass(cdf, c_hi, c_lo, b_built)))

    try:
        while True:
            for mu in mus:
                if float(mu) not in found:
                    found[float(mu)] = _node(design, float(mu), lo, hi, b_built, pulse, max_g, damping)
            nodes = [found[float(mu)] for mu in mus]
            ratios = [n.ratio for n in nodes if n.ratio is not None]
            spans = _interpolation_error(design, scatter, mus, (lo, hi), float(np.mean(ratios)) if ratios else 1.0,
                                         b_built, pulse, damping)
            where = np.clip(np.searchsorted(mus, at) - 1, 0, max(mus.size - 2, 0))  # each midpoint's interval
            interpolation_error = sum(
                float(np.mean(cdf(np.minimum(c + e[where], b_built)) - cdf(np.maximum(c - e[where], 0.0))))
                for c, e in zip((curve(nodes, 0, "bias"), curve(nodes, 1, "bias")), spans, strict=True))
            if interpolation_error <= REFINE_ABOVE or mus.size >= MAX_MU_NODES:
                break
            mus = np.sort(np.concatenate([mus, 0.5 * (mus[1:] + mus[:-1])]))  # halve every interval
    except (IntegrationError, DesignError):
        return latch_yield(design, scatter, target, window, pulse=pulse, criterion="full", damping=damping)
    value = mean_mass(curve(nodes, 1, "bias"), curve(nodes, 0, "bias"))
    bracket_error = 0.5 * (mean_mass(curve(nodes, 1, "below"), curve(nodes, 0, "above"))
                           - mean_mass(curve(nodes, 1, "above"), curve(nodes, 0, "below")))
    return YieldResult(min(max(value, 0.0), 1.0), bracket_error + interpolation_error, len(mus), 0, 0, 0,
                       sum(n.simulations for n in found.values()), (), "contour")


@dataclass(frozen=True)
class _Node:
    """One friction node: the contours of the window's low and high edges (in that order), the
    2DOF simulations, and the matched ratio T2 / T1 (None where none was needed)."""

    contours: tuple[Contour, Contour]
    simulations: int
    ratio: float | None


def _node(design, mu, lo, hi, b_built, pulse, max_g, damping) -> _Node:
    g_lo, g_hi = (_guide(design, a, mu, b_built, pulse, damping) for a in (lo, hi))
    # the window lies beyond the built biases on one side: one 2DOF run shows it (the 2DOF
    # threshold is the higher, so it confirms the 1DOF one as a rule), and both contours sit
    # at that end
    if g_hi >= b_built and _latch_margin(design, b_built, hi, mu, "2dof", pulse, "full", damping) <= 0:
        at = tuple(Contour(a, mu, b_built, b_built, b_built, 0) for a in (lo, hi))  # T > hi at every built bias
        return _Node(at, 1, None)  # type: ignore[arg-type]
    if g_lo <= 0.0 and _latch_margin(design, 0.0, lo, mu, "2dof", pulse, "full", damping) > 0:
        at = tuple(Contour(a, mu, 0.0, 0.0, 0.0, 0) for a in (lo, hi))  # T <= lo at every bias
        return _Node(at, 1, None)  # type: ignore[arg-type]
    sims = int(g_hi >= b_built) + int(g_lo <= 0.0)
    mid = min(max(0.5 * (g_lo + g_hi), 0.0), b_built)
    t = latch_threshold(design.replace(etch_bias=mid), mu, pulse=pulse, criterion="full", method="matched",
                        max_g=max_g, damping=damping)
    r = t.cheap_ratio
    if not t.latches or r is None or not math.isfinite(r):
        raise IntegrationError("the matched threshold at the window's middle bias gave no ratio")
    c_lo, c_hi = (_certify(design, a, mu, _guide(design, a / r, mu, b_built, pulse, damping), b_built, pulse,
                           "full", damping) for a in (lo, hi))
    return _Node((c_lo, c_hi), sims + t.simulations + c_lo.simulations + c_hi.simulations, r)


def _interpolation_error(design, scatter, mus, edges, ratio, b_built, pulse, damping) -> tuple[np.ndarray, ...]:
    """Per window edge, per interval between the nodes ``mus``, the largest distance (m) between
    the 1DOF guide's contour (at amplitude edge / ``ratio``) and the interpolant
    (:func:`_through`) through its values at the nodes, at the interval's quarter points (one
    zero when there is one node)."""
    if mus.size == 1:
        return tuple(np.zeros(1) for _ in edges)
    h = np.diff(mus)
    quarters = np.stack([mus[:-1] + h / 4, mus[:-1] + 3 * h / 4], axis=1)  # (interval, 2)
    out = []
    for a in edges:
        at_nodes = [_guide(design, a / ratio, float(mu), b_built, pulse, damping) for mu in mus]
        at_checks = np.array([[_guide(design, a / ratio, float(mu), b_built, pulse, damping) for mu in pair]
                              for pair in quarters])
        interpolated = np.clip(_through(mus, at_nodes, quarters.ravel()), 0.0, b_built).reshape(quarters.shape)
        out.append(np.max(np.abs(at_checks - interpolated), axis=1))
    return tuple(out)

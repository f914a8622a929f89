"""The yield of a window from its two contours in the etch bias (``fab.yield.estimator = "contour"``).

The wafer of :class:`~latchopt.fab.robust.WaferScatter` draws the etch bias b ~ N(b_mean,
b_sigma) truncated at 0 and, independently, the friction mu ~ U(mu_low, mu_high). The latching
threshold T falls with the bias (thinner suspension and latch beams, Eqs 4.29 and 4.19: both
stiffnesses grow as the cube of the width), so at one mu the sensors whose threshold lies in
[lo, hi] are those with b between two contours, c_hi(mu) <= b <= c_lo(mu), where T(c_A) = A:

    Y = E_mu[ F(min(c_lo, b_built)) - F(min(c_hi, b_built)) ]

with F the bias distribution's CDF and b_built the largest bias that leaves a line. So the
yield needs no wafer samples, only the contours at a few mu:

* **mu**: Gauss-Legendre nodes over [mu_low, mu_high] (CONTOUR_MU_NODES).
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
  bracket ends of every contour, weighted as the quadrature weighs them (certain, given the
  monotone T), plus the quadrature's error in mu, estimated on the 1DOF guide: the difference
  between the CONTOUR_MU_NODES rule and a CHECK_MU_NODES rule applied to the 1DOF contours.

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

__all__ = ["latch_yield_contour", "largest_built_bias", "Contour", "CONTOUR_MU_NODES", "CHECK_MU_NODES",
           "CONTOUR_HALF_WIDTH"]

#: Gauss-Legendre nodes of the yield's integral over the friction range
CONTOUR_MU_NODES = 3
#: the rule the quadrature error is estimated against, on the 1DOF guide
CHECK_MU_NODES = 6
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
    model's smallest length, stepped down (by 1e-3 of it) past the rounding that would leave less."""
    b = min(design.Wf, design.wl) - _MIN_LINE
    for _ in range(8):
        try:
            design.replace(etch_bias=b).fabricated()  # the widths it simulates, not just the bias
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


def _bias_cdf(scatter: WaferScatter):
    from scipy.stats import truncnorm

    a = (0.0 - scatter.bias_mean) / scatter.bias_sigma
    return lambda b: truncnorm.cdf(b, a, np.inf, loc=scatter.bias_mean, scale=scatter.bias_sigma)


def _nodes(scatter: WaferScatter, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes in mu and their weights, summing to 1 (the mean over U(mu_low, mu_high))."""
    if scatter.mu_high == scatter.mu_low:
        return np.array([scatter.mu_low]), np.array([1.0])
    x, w = np.polynomial.legendre.leggauss(n)
    return scatter.mu_low + 0.5 * (x + 1.0) * (scatter.mu_high - scatter.mu_low), 0.5 * w


def _window_mass(cdf, c_hi: float, c_lo: float, b_built: float) -> float:
    """P(c_hi <= b <= min(c_lo, b_built)): the mass of the biases whose T is in the window."""
    top = min(c_lo, b_built)
    return float(max(cdf(top) - cdf(c_hi), 0.0)) if top > c_hi else 0.0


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
    cdf = _bias_cdf(scatter)
    mus, weights = _nodes(scatter, CONTOUR_MU_NODES)
    value = bracket_error = 0.0
    sims = 0
    ratios = []
    try:
        for mu, w in zip(mus, weights, strict=True):
            node = _node(design, float(mu), lo, hi, b_built, cdf, pulse, max_g, damping)
            value += w * node.mass
            bracket_error += w * node.error
            sims += node.simulations
            if node.ratio is not None:
                ratios.append(node.ratio)
        quadrature_error = _quadrature_error(design, scatter, lo, hi, float(np.mean(ratios)) if ratios else 1.0,
                                             b_built, cdf, pulse, damping)
    except (IntegrationError, DesignError):
        return latch_yield(design, scatter, target, window, pulse=pulse, criterion="full", damping=damping)
    return YieldResult(value, bracket_error + quadrature_error, len(mus), 0, 0, 0, sims, (), "contour")


@dataclass(frozen=True)
class _Node:
    """One friction node: the window's wafer mass in the bias, half its bracket's uncertainty,
    the 2DOF simulations, and the matched ratio T2 / T1 (None where none was needed)."""

    mass: float
    error: float
    simulations: int
    ratio: float | None


def _node(design, mu, lo, hi, b_built, cdf, pulse, max_g, damping) -> _Node:
    g_lo, g_hi = (_guide(design, a, mu, b_built, pulse, damping) for a in (lo, hi))
    # the window lies beyond the built biases on one side: one 2DOF run shows it (the 2DOF
    # threshold is the higher, so it confirms the 1DOF one as a rule)
    if g_hi >= b_built and _latch_margin(design, b_built, hi, mu, "2dof", pulse, "full", damping) <= 0:
        return _Node(0.0, 0.0, 1, None)  # T > hi at every built bias
    if g_lo <= 0.0 and _latch_margin(design, 0.0, lo, mu, "2dof", pulse, "full", damping) > 0:
        return _Node(0.0, 0.0, 1, None)  # T <= lo at every bias
    sims = int(g_hi >= b_built) + int(g_lo <= 0.0)
    mid = min(max(0.5 * (g_lo + g_hi), 0.0), b_built)
    t = latch_threshold(design.replace(etch_bias=mid), mu, pulse=pulse, criterion="full", method="matched",
                        max_g=max_g, damping=damping)
    r = t.cheap_ratio
    if not t.latches or r is None or not math.isfinite(r):
        raise IntegrationError("the matched threshold at the window's middle bias gave no ratio")
    c_lo, c_hi = (_certify(design, a, mu, _guide(design, a / r, mu, b_built, pulse, damping), b_built, pulse,
                           "full", damping) for a in (lo, hi))
    outer = _window_mass(cdf, c_hi.below, c_lo.above, b_built)
    inner = _window_mass(cdf, c_hi.above, c_lo.below, b_built)
    return _Node(_window_mass(cdf, c_hi.bias, c_lo.bias, b_built), 0.5 * (outer - inner),
                 sims + t.simulations + c_lo.simulations + c_hi.simulations, r)


def _quadrature_error(design, scatter, lo, hi, ratio, b_built, cdf, pulse, damping) -> float:
    """|CONTOUR_MU_NODES rule - CHECK_MU_NODES rule| of the yield on the 1DOF guide's contours
    (the 2DOF thresholds scaled by ``ratio``): the estimate of the quadrature's error in mu."""
    if scatter.mu_high == scatter.mu_low:
        return 0.0
    rules = []
    for n in (CONTOUR_MU_NODES, CHECK_MU_NODES):
        mus, weights = _nodes(scatter, n)
        rules.append(sum(w * _window_mass(cdf, _guide(design, hi / ratio, float(mu), b_built, pulse, damping),
                                          _guide(design, lo / ratio, float(mu), b_built, pulse, damping), b_built)
                         for mu, w in zip(mus, weights, strict=True)))
    return abs(rules[0] - rules[1])

"""Designs that survive the fab: threshold sensitivity to the etch bias, spread and yield.

Section 4.6 of the thesis makes the threshold robust to friction and notes that the same can
be done for the widths of springs and latches; Section 5.1 and Tables 3.2-3.3 measured lines
1-2.5 um narrower than drawn. Three measures of how a design's threshold T (g) responds to the
process, each computed from latching thresholds of the as-built design
(:meth:`~latchopt.model.design.SensorDesign.fabricated`):

* :func:`bias_sensitivity`: |dT/db| / T at the expected bias b0 (per um), by a central
  difference of step h (forward when b0 < h).
* :func:`threshold_spread`: max - min of T over a grid of biases x friction coefficients
  (x pulses).
* :func:`latch_yield`: the fraction Y of wafer samples (b, mu), b ~ N(b0, sigma_b) truncated
  at b >= 0 (a negative bias would widen lines; the thesis never saw one) and
  mu ~ U(mu_lo, mu_hi), whose threshold lies in target +- window. The samples are a scrambled
  Sobol sequence (scipy.stats.qmc) mapped through the inverse CDFs, fixed by ``seed``, so that
  every design sees the same wafers (common random numbers) and a yield is reproducible to the
  last digit. A sample is classified, not searched: T lies in [lo, hi] exactly when the
  sensor does not latch at lo and latches at hi (the threshold search assumes the same
  monotonicity in amplitude), so a sample costs one simulation (T > hi) or two. A sample
  whose bias leaves no line (b >= the narrowest drawn width) is a device that was not built,
  outside the window. The reported Monte-Carlo error is the binomial sqrt(Y (1 - Y) / n),
  which a scrambled Sobol sample does not exceed for smooth indicator boundaries (it is the
  conservative i.i.d. figure).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import DesignError, InputError, IntegrationError
from ..model.design import SensorDesign
from ..model.dynamics.simulate import MAX_FRICTION, simulate
from ..model.pulses import Pulse
from ..model.threshold import ThresholdResult, latch_threshold
from ..units import check_number, show

__all__ = ["WaferScatter", "YieldResult", "BiasSensitivity", "bias_sensitivity", "threshold_spread",
           "latch_yield", "latch_yield_surface", "threshold_grid", "threshold_surface", "YIELD_ESTIMATORS",
           "DEFAULT_BIAS_STEP", "MAX_YIELD_SAMPLES"]

#: half-step of the bias difference (m): ~2 g on a 100 g sensor, 200x the 0.01 g search noise
DEFAULT_BIAS_STEP = 0.1e-6
#: most wafer samples a yield may ask for (each costs up to two simulations)
MAX_YIELD_SAMPLES = 4096
_MAX_BIAS = 1e-3  # m: far beyond any line width the model takes


@dataclass(frozen=True)
class WaferScatter:
    """The process and friction scatter of a wafer: b ~ N(bias_mean, bias_sigma) truncated at
    0 (m), mu ~ U(mu_low, mu_high); ``samples`` Sobol points (a power of two) from ``seed``."""

    bias_mean: float  # m
    bias_sigma: float  # m, > 0
    mu_low: float
    mu_high: float
    samples: int = 64
    seed: int = 1

    def __post_init__(self) -> None:
        check_number("bias_mean", self.bias_mean, lo=0.0, hi=_MAX_BIAS, dimension="length")
        check_number("bias_sigma", self.bias_sigma, lo=0.0, lo_open=True, hi=_MAX_BIAS, dimension="length")
        check_number("mu_low", self.mu_low, lo=0.0, hi=MAX_FRICTION)
        check_number("mu_high", self.mu_high, lo=0.0, hi=MAX_FRICTION)
        if not self.mu_low <= self.mu_high:
            raise InputError(f"mu = [{show(self.mu_low)}, {show(self.mu_high)}] must be [low, high] with low <= high")
        n = check_number("samples", self.samples, lo=2, hi=MAX_YIELD_SAMPLES, integer=True)
        if n & (n - 1):
            raise InputError(f"samples = {show(self.samples)} must be a power of two (a balanced Sobol sample)")
        check_number("seed", self.seed, lo=0, hi=2**32 - 1, integer=True)

    def bias_distribution(self):
        """The etch bias's distribution: scipy's frozen N(bias_mean, bias_sigma) truncated at b = 0 (m)."""
        from scipy.stats import truncnorm

        a = (0.0 - self.bias_mean) / self.bias_sigma  # truncation at b = 0, in standard units
        return truncnorm(a, np.inf, loc=self.bias_mean, scale=self.bias_sigma)

    def points(self) -> np.ndarray:
        """The wafer samples, an (n, 2) array of (bias m, mu); the same for every call."""
        from scipy.stats import qmc

        u = qmc.Sobol(d=2, scramble=True, seed=self.seed).random_base2(int(self.samples).bit_length() - 1)
        bias = self.bias_distribution().ppf(u[:, 0])
        mu = self.mu_low + u[:, 1] * (self.mu_high - self.mu_low)
        return np.column_stack([bias, mu])


@dataclass(frozen=True)
class YieldResult:
    """Fraction of wafer samples inside target +- window, with its Monte-Carlo error."""

    value: float  # Y in [0, 1]
    stderr: float  # sqrt(Y (1 - Y) / n)
    samples: int
    low: int  # samples with T < target - window
    high: int  # samples with T > target + window (or not latching there)
    unbuilt: int  # samples whose bias leaves no line
    simulations: int
    inside: tuple[bool, ...]  # per sample, in the order of WaferScatter.points()
    estimator: str = "count"  # the estimator that found it (YIELD_ESTIMATORS; a fallback says "count")


@dataclass(frozen=True)
class BiasSensitivity:
    """|dT/db| / T at the design's bias (1/um), and the thresholds it came from (g)."""

    value: float  # 1/um; inf when a threshold does not latch
    threshold_g: float  # T at the design's bias
    biases: tuple[float, ...]  # m: the difference's points
    thresholds_g: tuple[float, ...]  # T at those biases
    simulations: int


def bias_sensitivity(design: SensorDesign, mu: float, *, step: float = DEFAULT_BIAS_STEP, pulse: Pulse | None = None,
                     criterion: str | None = None, xtol_g: float = 0.01, max_g: float = 1000.0,
                     nominal: ThresholdResult | None = None, method: str = "margin",
                     damping: float = 0.0) -> BiasSensitivity:
    """|dT/db| / T (per um) of ``design`` at its own ``etch_bias`` b0 and friction ``mu``.

    Central difference (T(b0 + h) - T(b0 - h)) / 2h, forward (T(b0 + h) - T(b0)) / h when
    b0 < h. ``nominal`` reuses an already found T(b0); ``method`` is latch_threshold's. A bias
    past the narrowest line or a design that does not latch gives ``inf``.
    """
    h = check_number("bias_step", step, lo=0.0, lo_open=True, hi=_MAX_BIAS, dimension="length")
    kw: dict[str, Any] = dict(pulse=pulse, criterion=criterion, xtol_g=xtol_g, max_g=max_g, method=method,
                              damping=damping)
    b0 = design.etch_bias
    t0 = nominal if nominal is not None else latch_threshold(design, mu, **kw)
    sims = 0 if nominal is not None else t0.simulations
    biases = (b0 - h, b0 + h) if b0 >= h else (b0, b0 + h)
    values = []
    for b in biases:
        if b == b0:
            values.append(t0.threshold_g)
            continue
        try:
            shifted = design.replace(etch_bias=b)
        except DesignError:
            values.append(math.inf)  # the line is gone: no sensor to differentiate
            continue
        r = latch_threshold(shifted, mu, like=t0 if method == "matched" else None, **kw)
        sims += r.simulations
        values.append(r.threshold_g)
    if not (t0.latches and all(math.isfinite(v) for v in values)):
        return BiasSensitivity(math.inf, t0.threshold_g, biases, tuple(values), sims)
    slope = (values[1] - values[0]) / (biases[1] - biases[0])  # g per m
    return BiasSensitivity(abs(slope) * 1e-6 / t0.threshold_g, t0.threshold_g, biases, tuple(values), sims)


def threshold_spread(thresholds_g) -> float:
    """max - min (g) of a grid of thresholds; ``inf`` when any does not latch."""
    values = [float(v) for v in np.ravel(thresholds_g)]
    if not values:
        raise InputError("threshold_spread needs at least one threshold")
    if not all(math.isfinite(v) for v in values):
        return math.inf
    return max(values) - min(values)


def _latches(device: SensorDesign, amplitude: float, mu: float, pulse: Pulse | None, criterion: str | None,
             damping: float = 0.0) -> bool:
    r = simulate(device, amplitude, mu=mu, pulse=pulse, criterion=criterion, damping=damping)
    if r.outcome == "failed":
        raise IntegrationError(f"integration failed at {amplitude!r} g, mu = {mu!r} for {device.to_dict()} "
                               f"({r.failure})")
    return r.latched


def latch_yield(design: SensorDesign, scatter: WaferScatter, target_g: float, window_g: float, *,
                pulse: Pulse | None = None, criterion: str | None = None, damping: float = 0.0) -> YieldResult:
    """Fraction of ``scatter``'s wafer samples whose threshold lies in target_g +- window_g.

    The drawn ``design`` is kept; each sample replaces its ``etch_bias``. See the module
    docstring for the classification by two simulations and the error estimate.
    """
    target = check_number("target_g", target_g, lo=0.0, lo_open=True, hi=1e6)
    window = check_number("window_g", window_g, lo=0.0, lo_open=True, hi=target, hi_open=True)
    lo, hi = target - window, target + window
    inside: list[bool] = []
    low = high = unbuilt = sims = 0
    for bias, mu in scatter.points():
        try:
            device = design.replace(etch_bias=float(bias))
        except DesignError:
            unbuilt += 1
            inside.append(False)
            continue
        sims += 1
        if not _latches(device, hi, float(mu), pulse, criterion, damping):
            high += 1
            inside.append(False)
            continue
        sims += 1
        if _latches(device, lo, float(mu), pulse, criterion, damping):
            low += 1
            inside.append(False)
            continue
        inside.append(True)
    n = len(inside)
    y = sum(inside) / n
    return YieldResult(y, math.sqrt(y * (1.0 - y) / n), n, low, high, unbuilt, sims, tuple(inside))


#: estimator="surface": wafer quantiles of the bias nodes and the friction nodes (fractions of the
#: range), and the Sobol samples the surrogate is integrated over
SURFACE_BIAS_QUANTILES = (0.002, 0.03, 0.2, 0.5, 0.8, 0.97, 0.998)
SURFACE_MU_FRACTIONS = (0.0, 0.5, 1.0)
SURFACE_SAMPLES = 2**14
#: the yield estimators: "count" classifies each wafer sample by simulation; "surface" integrates
#: a response surface of T over (bias, mu) from exact thresholds at a grid; "contour" integrates
#: the window's two contours in the bias over mu (:mod:`latchopt.fab.contour`)
YIELD_ESTIMATORS = ("count", "surface", "contour")


def threshold_grid(design: SensorDesign, biases, mus, *, pulse: Pulse | None = None, criterion: str | None = None,
                   xtol_g: float = 0.01, damping: float = 0.0) -> tuple[np.ndarray, int] | None:
    """Thresholds T (g) of ``design`` at every (etch bias (m), mu) of ``biases`` x ``mus``, and
    the simulations they took; None when a bias leaves no line or a node does not latch.

    Each mu's biases are searched from the middle out, each started from its neighbour's
    threshold ("matched" under "full", else "margin"), so the grid costs little more than its
    middle column. The nodes of :func:`latch_yield_surface` and of a die's check
    (:mod:`latchopt.die.check`).
    """
    b_nodes, mu_nodes = np.asarray(biases, dtype=float), np.asarray(mus, dtype=float)
    method = "matched" if (criterion or "full") == "full" else "margin"
    grid = np.empty((b_nodes.size, mu_nodes.size))
    sims = 0
    for j, mu in enumerate(mu_nodes):
        previous: dict[int, ThresholdResult] = {}
        mid = b_nodes.size // 2
        for i in [*range(mid, -1, -1), *range(mid + 1, b_nodes.size)]:  # from the middle out, each from its neighbour
            try:
                device = design.replace(etch_bias=float(b_nodes[i]))
            except DesignError:
                return None
            like = previous.get(i + 1 if i < mid else i - 1)
            r = latch_threshold(device, float(mu), pulse=pulse, criterion=criterion, xtol_g=xtol_g, method=method,
                                like=like if method == "matched" else None, damping=damping)
            sims += r.simulations
            if not r.latches:
                return None
            grid[i, j] = r.threshold_g
            previous[i] = r
    return grid, sims


def threshold_surface(design: SensorDesign, biases, mus, *, pulse: Pulse | None = None, criterion: str | None = None,
                      xtol_g: float = 0.01, damping: float = 0.0):
    """(fine, coarse, grid, simulations): T(b, mu) interpolated bicubic in b and quadratic in mu
    (scipy RectBivariateSpline) through :func:`threshold_grid`'s nodes, and a coarser spline
    through every other bias node, whose difference from the first is the stated interpolation
    error; None when a node is not built or does not latch."""
    from scipy.interpolate import RectBivariateSpline

    b_nodes, mu_nodes = np.asarray(biases, dtype=float), np.asarray(mus, dtype=float)
    found = threshold_grid(design, b_nodes, mu_nodes, pulse=pulse, criterion=criterion, xtol_g=xtol_g,
                           damping=damping)
    if found is None:
        return None
    grid, sims = found
    return (RectBivariateSpline(b_nodes, mu_nodes, grid, kx=3, ky=2),
            RectBivariateSpline(b_nodes[::2], mu_nodes, grid[::2], kx=3, ky=2), grid, sims)


def latch_yield_surface(design: SensorDesign, scatter: WaferScatter, target_g: float, window_g: float, *,
                        pulse: Pulse | None = None, criterion: str | None = None,
                        xtol_g: float = 0.01, damping: float = 0.0) -> YieldResult:
    """The yield of :func:`latch_yield` from a response surface of T over (bias, mu).

    Thresholds T(b, mu) are searched exactly (:func:`threshold_grid`) at 7
    biases (the wafer distribution's SURFACE_BIAS_QUANTILES, 0.2 / 3 / 20 / 50 / 80 / 97 / 99.8 %)
    x 3 friction coefficients (the ends and the middle of U(mu_low, mu_high)): 21 thresholds.
    T is interpolated by a bicubic-in-b, quadratic-in-mu spline (scipy RectBivariateSpline) and
    the yield integrated over SURFACE_SAMPLES scrambled-Sobol wafer samples (the same points
    for every design: ``seed``).

    The stated error (``stderr``) is not binomial: it is the wafer probability of the samples
    whose classification the surrogate cannot vouch for, those within d(b, mu) + xtol of a
    window edge, d being the difference between this spline and a coarser one (3 biases,
    linear in mu) through a subset of the nodes (a conservative measure of the interpolation
    error), plus the mass beyond the outer bias nodes unless T there is outside the window on
    that side already (T falls with the bias), plus the QMC error of the integral, 1/sqrt(n).
    Falls back to :func:`latch_yield` when a node does not latch or its bias leaves no line.
    """
    from scipy.stats import qmc

    target = check_number("target_g", target_g, lo=0.0, lo_open=True, hi=1e6)
    window = check_number("window_g", window_g, lo=0.0, lo_open=True, hi=target, hi_open=True)
    lo, hi = target - window, target + window
    wafer_bias = scatter.bias_distribution()
    b_nodes = wafer_bias.ppf(SURFACE_BIAS_QUANTILES)
    mu_nodes = np.array([scatter.mu_low + f * (scatter.mu_high - scatter.mu_low) for f in SURFACE_MU_FRACTIONS])
    if scatter.mu_high == scatter.mu_low:
        mu_nodes = np.array([scatter.mu_low - 1e-3, scatter.mu_low, scatter.mu_low + 1e-3])
    found = threshold_surface(design, b_nodes, mu_nodes, pulse=pulse, criterion=criterion, xtol_g=xtol_g,
                              damping=damping)
    if found is None:
        return latch_yield(design, scatter, target, window, pulse=pulse, criterion=criterion, damping=damping)
    fine, coarse, grid, sims = found
    u = qmc.Sobol(d=2, scramble=True, seed=scatter.seed).random_base2(int(SURFACE_SAMPLES).bit_length() - 1)
    bias = wafer_bias.ppf(u[:, 0])
    mu = scatter.mu_low + u[:, 1] * (scatter.mu_high - scatter.mu_low)
    t = fine(bias, mu, grid=False)
    d = np.abs(t - coarse(bias, mu, grid=False)) + xtol_g
    # a bias leaves a line when it is at most the narrowest drawn width less 1 nm (SensorDesign's rule)
    built = bias <= min(design.Wf, design.wl) - 1e-9
    inside = built & (t >= lo) & (t <= hi)
    doubtful = built & ((np.abs(t - lo) <= d) | (np.abs(t - hi) <= d))
    # beyond the outer nodes the spline extrapolates: doubtful unless T is already out on that side
    below, above = bias < b_nodes[0], bias > b_nodes[-1]
    if not (grid[0].min() > hi):  # at the smallest bias T is highest
        doubtful |= built & below
    if not (grid[-1].max() < lo):  # at the largest bias T is lowest
        doubtful |= built & above
    n = bias.size
    y = float(inside.mean())
    error = float(doubtful.mean()) + 1.0 / math.sqrt(n)
    low = int((built & (t < lo)).sum())
    high = int((built & (t > hi)).sum())
    return YieldResult(y, error, n, low, high, int((~built).sum()), sims, (), "surface")

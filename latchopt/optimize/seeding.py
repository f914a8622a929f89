"""Generation 1 where the answer is: designs whose cheap threshold estimate meets the target.

A run spec with ``[algorithm] initial = "window"`` starts its population stage from
:class:`WindowSampling` instead of uniform random points. Each seed is a point of a scrambled
Sobol sequence over the problem's box (scipy.stats.qmc, the run's seed) in which one
*steering* variable is solved for, by bisection in its bounds, so that the cheap threshold
estimate equals ``constraint.target_g``:

* the estimate is the single-factor 1DOF threshold (A.2.2 with the one factor of Eq 4.13, the
  latch slaved to the mass; ``model="1dof-single"``, first-stop rule) at ``friction.mu[0]``
  under the problem's nominal pulse and fixed design (so at a fixed etch bias, of the
  as-built design). It costs ~1 ms against ~0.1-1 s for a 2DOF threshold, and is the start
  of every 2DOF search already (:func:`latchopt.model.threshold.latch_threshold`): within
  0.01-0.4 % of the 2DOF first-stop threshold. Under the "full" criterion it is an upper
  bound (the full threshold is 0-17 % lower on long pulses, equal on short ones);
* the steering variable is the first of :data:`STEERING` that the problem searches and for
  which the target lies between the estimates at its two bounds (the threshold rises with
  the spring and latch widths and falls with the lengths and the mass height, Fig 4.14-4.18,
  so it is monotone in each);
* a point for which no steering variable brackets the target (the whole line latches above
  or below it, or the latch self-locks) is kept as the Sobol point: the population still
  covers the box.

The solved value is rounded to :data:`SEED_GRID` so that a run resumed on another machine
(where the estimate may differ in the last bits) replays the same generation 1.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from pymoo.core.sampling import Sampling

from ..errors import DesignError, IntegrationError
from ..model.design import SensorDesign
from ..model.threshold import latch_threshold

if TYPE_CHECKING:
    from .specs import ProblemSpec

__all__ = ["STEERING", "SEED_GRID", "cheap_threshold", "aimed_designs", "WindowSampling", "initial_sampling"]

#: the variables a seed may be solved for, in order of preference: Wf sets the suspension
#: stiffness (k ~ Wf^3, Eq 4.29), the strongest and smoothest lever on the threshold
STEERING = ("Wf", "wl", "Hm", "Lf", "ll", "t")
#: the grid (m) a solved variable is rounded to: far below fabrication (the mask grid is
#: 1 nm), far above the machine-to-machine differences of the estimate
SEED_GRID = 1e-10
#: bisection steps: the widest Table 4.3 range, 2 mm, to 2 mm / 2^32 < SEED_GRID
_BISECTIONS = 32
#: Sobol points tried per seed wanted before the rest are taken unsolved
_TRIES_PER_SEED = 3


def cheap_threshold(design: SensorDesign, problem: ProblemSpec) -> float:
    """The single-factor 1DOF first-stop threshold (g) of ``design`` under the problem's
    nominal pulse at ``friction.mu[0]``; inf when it does not latch below ``search.max_g``
    or the latch self-locks."""
    try:
        r = latch_threshold(design, problem.mu[0], pulse=problem.pulses()[0], model="1dof-single",
                            criterion="first-stop", xtol_g=problem.xtol_g, guess_g=problem.target_g,
                            max_g=problem.max_g)
    except IntegrationError:  # cos th <= mu sin th: the latch self-locks
        return math.inf
    return r.threshold_g if r.latches else math.inf


def _design(problem: ProblemSpec, x: np.ndarray) -> SensorDesign | None:
    try:
        return SensorDesign.from_dict(dict(zip(problem.variables, map(float, x), strict=True)),
                                      base=problem.base_design())
    except (DesignError, ValueError):
        return None


def _solve(problem: ProblemSpec, x: np.ndarray, i: int) -> np.ndarray | None:
    """``x`` with variable ``i`` bisected until the estimate meets the target, or None when
    the target is not between the estimates at the variable's bounds."""

    def above(v: float) -> bool | None:  # estimate at or above the target (None: no design there)
        xx = x.copy()
        xx[i] = v
        d = _design(problem, xx)
        return None if d is None else cheap_threshold(d, problem) >= problem.target_g

    lo, hi = problem.lower[i], problem.upper[i]
    at_lo, at_hi = above(lo), above(hi)
    if at_lo is None or at_hi is None or at_lo == at_hi:
        return None
    for _ in range(_BISECTIONS):  # sign only: the estimate is inf beyond self-locking
        mid = 0.5 * (lo + hi)
        if above(mid) == at_lo:
            lo = mid
        else:
            hi = mid
        if hi - lo < SEED_GRID:
            break
    out = x.copy()
    out[i] = min(max(round(0.5 * (lo + hi) / SEED_GRID) * SEED_GRID, problem.lower[i]), problem.upper[i])
    return out


def aimed_designs(problem: ProblemSpec, n: int, seed: int, progress=None) -> tuple[np.ndarray, int]:
    """(X, aimed): ``n`` points of the problem's box (rows in ``problem.variables`` order, SI),
    the first ``aimed`` of them solved so their cheap estimate meets ``constraint.target_g``."""
    from scipy.stats import qmc

    steer = [problem.variables.index(v) for v in STEERING if v in problem.variables]
    dim = len(problem.variables)
    tries = _TRIES_PER_SEED * n
    unit = qmc.Sobol(dim, scramble=True, seed=seed).random_base2(max(1, math.ceil(math.log2(tries))))[:tries]
    points = qmc.scale(unit, problem.lower, problem.upper)
    aimed: list[np.ndarray] = []
    missed: list[np.ndarray] = []
    for k, x in enumerate(points):
        if len(aimed) == n:
            break
        for i in steer:
            solved = _solve(problem, x, i)
            if solved is not None:
                aimed.append(solved)
                break
        else:
            missed.append(x)
        if progress is not None:
            progress(k + 1, len(aimed))
    rows = aimed + missed[:n - len(aimed)]
    return np.array(rows, dtype=float).reshape(len(rows), dim), len(aimed)


class WindowSampling(Sampling):
    """pymoo sampling of generation 1: :func:`aimed_designs` of the problem (its
    ``LatchProblem.spec``), the run's seed. ``report(aimed, n)`` is told how many were aimed."""

    def __init__(self, seed: int, report=None) -> None:
        super().__init__()
        self.seed = seed
        self.report = report

    def _do(self, problem, n_samples, **kwargs):
        X, aimed = aimed_designs(problem.spec, n_samples, self.seed)
        if self.report is not None:
            self.report(aimed, n_samples)
        return X


def initial_sampling(run, progress=None) -> WindowSampling | None:
    """The sampling of a run spec's generation 1: None (pymoo's uniform random) unless
    ``[algorithm] initial = "window"``; ``progress(line)`` is told what the seeds are."""
    if run.options.get("algorithm.initial", "uniform") != "window":
        return None
    problem = run.problem

    def report(aimed: int, n: int) -> None:
        if progress is not None:
            progress(f"[{run.name}] generation 1: {aimed} of {n} designs aimed at {problem.target_g:g} g "
                     f"(1DOF estimate at mu {problem.mu[0]:g}), {n - aimed} uniform")

    return WindowSampling(run.seed, report)

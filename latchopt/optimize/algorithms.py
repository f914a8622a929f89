"""*How* the search goes: pymoo GA / NSGA-II, and the gradient stage of the GA -> gradient hybrid.

The thesis (Section 4.6, A.2.5-A.2.6) ran MATLAB's ga (population 100, elite 2, uniform
creation, stochastic-uniform selection) and then fmincon from the GA's best point. Here:

* GA: pymoo ``GA`` with uniform random initial sampling; its (mu + lambda) survival keeps
  the best designs (elitism) and duplicates are eliminated. pymoo's default binary
  tournament replaces MATLAB's stochastic-uniform selection.
* NSGA-II: pymoo ``NSGA2`` with the same sampling.
* Gradient stage: scipy SLSQP on bound-normalised variables z in [0, 1], with bounds and
  the threshold-window constraint, gradients by forward differences evaluated as one
  parallel batch. Step choice: thresholds come from a bracketing search whose answer
  moves in steps of its precision (a noise floor of xtol), so the local stage runs the
  search at ``local_xtol_g`` = 0.002 g and differentiates with dz = 1e-3 (0.1 % of each
  range): for the Table 4.4 neighbourhood that moves thresholds by ~0.05-0.5 g, 25-250x
  the noise floor, while staying small against the curvature seen in the GA archive.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

__all__ = ["Algorithm", "ALGORITHMS", "STAGES", "POPULATION_STAGES", "population_algorithm", "local_search",
           "pattern_search", "LOCAL_METHODS", "PATTERN_MIN_STEP", "INITIAL_SAMPLINGS"]

#: the local stage's searches (``[local] method``)
LOCAL_METHODS = ("slsqp", "pattern")
#: generation 1 (``[algorithm] initial``): uniform random, or aimed at the target window by the
#: cheap 1DOF estimate (:mod:`.seeding`)
INITIAL_SAMPLINGS = ("uniform", "window")
#: the pattern search stops when its step (bound-normalised) falls below this: 0.1 % of a range
PATTERN_MIN_STEP = 1e-3


@dataclass(frozen=True)
class Algorithm:
    """A run's search: the stages it runs in order and the problems it accepts."""

    name: str
    stages: tuple[str, ...]
    objectives: str  # "single", "multi" or "any": how many objectives the problem may have
    description: str

    def accepts(self, n_obj: int) -> bool:
        return {"single": n_obj == 1, "multi": n_obj >= 2}.get(self.objectives, True)


#: Algorithm name (``algorithm.name`` in a run spec) -> its stages.
ALGORITHMS: Mapping[str, Algorithm] = {
    a.name: a
    for a in (
        Algorithm("ga", ("ga",), "single", "pymoo GA (Section 4.6)"),
        Algorithm("nsga2", ("nsga2",), "multi", "pymoo NSGA-II (Section 6.3)"),
        Algorithm("hybrid", ("ga", "local"), "single", "GA, then SLSQP from its best design (A.2.5-A.2.6)"),
        Algorithm("gradient", ("local",), "single", "SLSQP from a named design (Fig 4.23)"),
        Algorithm("sweep", ("sweep",), "any", "thresholds on a grid of one or two variables (Section 4.5)"),
    )
}

#: Stage -> its position in the evaluations table (population or sweep rows before local ones).
STAGES: Mapping[str, int] = {"ga": 0, "nsga2": 0, "sweep": 0, "local": 1}
POPULATION_STAGES = ("ga", "nsga2")


def population_algorithm(stage: str, pop_size: int, sampling=None):
    """The pymoo algorithm of a population stage; ``sampling`` makes generation 1 (default
    uniform random, pymoo's ``FloatRandomSampling``; :class:`.seeding.WindowSampling` aims it)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.operators.sampling.rnd import FloatRandomSampling

    sampling = FloatRandomSampling() if sampling is None else sampling
    if stage == "ga":
        return GA(pop_size=pop_size, sampling=sampling, eliminate_duplicates=True)
    if stage == "nsga2":
        return NSGA2(pop_size=pop_size, sampling=sampling, eliminate_duplicates=True)
    raise ValueError(f"{stage!r} is not a population stage; choose from {', '.join(POPULATION_STAGES)}")


def local_search(evaluate_batch, objective, constraint, x0, lower, upper, fd_step, maxiter, on_iteration=None):
    """SLSQP from ``x0`` (SI) with forward-difference gradients from parallel batches.

    ``evaluate_batch(X) -> list[record]``; ``objective(rec)``/``constraint(rec)`` map a record
    to f and g (g <= 0 feasible). Returns (x_best, scipy result).
    """
    from scipy.optimize import minimize

    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    span = upper - lower
    n = len(lower)

    def to_x(z):
        return lower + np.clip(z, 0.0, 1.0) * span

    cache: dict[tuple, tuple[float, float, np.ndarray, np.ndarray]] = {}

    def stencil(z):
        key = tuple(np.round(z, 14))
        if key not in cache:
            zs = [np.array(z, float)]
            steps = []
            for i in range(n):
                h = fd_step if z[i] + fd_step <= 1.0 else -fd_step  # stay inside the bounds
                zi = np.array(z, float)
                zi[i] += h
                zs.append(zi)
                steps.append(h)
            recs = evaluate_batch(np.array([to_x(v) for v in zs]))
            f = np.array([objective(r) for r in recs])
            g = np.array([constraint(r) for r in recs])
            dz = np.array(steps)
            cache[key] = (f[0], g[0], (f[1:] - f[0]) / dz, (g[1:] - g[0]) / dz)
            if on_iteration is not None:
                on_iteration()
        return cache[key]

    z0 = np.clip((np.asarray(x0, float) - lower) / span, 0.0, 1.0)
    res = minimize(
        lambda z: stencil(z)[0],
        z0,
        jac=lambda z: stencil(z)[2],
        method="SLSQP",
        bounds=[(0.0, 1.0)] * n,
        constraints=[{"type": "ineq", "fun": lambda z: -stencil(z)[1], "jac": lambda z: -stencil(z)[3]}],
        options={"maxiter": maxiter, "ftol": 1e-6},
    )
    return to_x(res.x), res


def pattern_search(evaluate_batch, objective, constraint, x0, lower, upper, step, maxiter, on_iteration=None):
    """Compass search from ``x0`` (SI) with parallel polls; see the module docstring.

    ``evaluate_batch(X) -> list[record]``; ``objective(rec)``/``constraint(rec)`` map a record
    to f and g (g <= 0 feasible); ``step`` is the first poll step in bound-normalised units.
    Returns (x_best, (f, g) of x_best, polls made).
    """
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    span = upper - lower
    n = len(lower)

    def to_x(z):
        return lower + z * span

    def rank(rec):  # feasibility first, then the objective
        g = constraint(rec)
        return (max(g, 0.0), objective(rec))

    z = np.clip((np.asarray(x0, float) - lower) / span, 0.0, 1.0)
    best = rank(evaluate_batch(np.array([to_x(z)]))[0])  # the GA's best: a memo hit
    if on_iteration is not None:
        on_iteration()
    polls = 0
    while step >= PATTERN_MIN_STEP and polls < maxiter:
        trial: list[np.ndarray] = []
        for i in range(n):
            for sign in (1.0, -1.0):
                zi = z.copy()
                zi[i] = min(max(zi[i] + sign * step, 0.0), 1.0)
                if zi[i] != z[i] and not any(np.array_equal(zi, t) for t in trial):
                    trial.append(zi)
        polls += 1
        ranks = [rank(r) for r in evaluate_batch(np.array([to_x(t) for t in trial]))] if trial else []
        if on_iteration is not None:
            on_iteration()
        better = [k for k, r in enumerate(ranks) if r < best]
        if better:
            k = min(better, key=lambda j: ranks[j])
            z, best = trial[k], ranks[k]
        else:
            step /= 2
    return to_x(z), best, polls

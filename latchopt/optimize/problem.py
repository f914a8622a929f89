"""pymoo Problems built from problem specs: *what* is evaluated, nothing about how.

One design evaluation = latching thresholds at each friction coefficient, then the
objectives and one constraint (pymoo's g <= 0 feasible): the threshold window
g = |T(mu1) - target| - window (Eq 4.33), or, without a window, g = -1. A design that does not
latch at every friction coefficient is infeasible whatever the window: its g is at least 1.
Without a window, its objectives are also the registry's penalties (worse than any latching
design in each objective); with one, they keep A.2.5's 10 000 g values, as the thesis
scored them. The vocabulary (columns, penalties) is in :mod:`latchopt.optimize.objectives`.
"""

from __future__ import annotations

import os
import time

import numpy as np
from pymoo.core.problem import Problem

from ..model.design import SensorDesign
from ..model.threshold import friction_sensitivity, latch_threshold
from .objectives import (
    OBJECTIVES,
    WINDOW_CONSTRAINT_COLUMN,
    duration_threshold_column,
    non_latching_threshold,
    threshold_column,
)
from .specs import ProblemSpec

__all__ = ["evaluate_design", "LatchProblem", "objective_vector", "constraint_vector"]


def evaluate_design(spec: ProblemSpec, x: tuple[float, ...], xtol_g: float | None = None) -> dict:
    """Evaluate one design vector (SI, in ``spec.variables`` order). Plain function: joblib/Dask task.

    Returns a flat record: the variables, threshold per mu (g; NON_LATCHING for none),
    objectives, constraint value, feasibility, simulations, seconds, worker pid.
    """
    start = time.perf_counter()
    design = SensorDesign.from_dict(dict(zip(spec.variables, x, strict=True)), base=spec.base_design())
    xtol = xtol_g if xtol_g is not None else spec.xtol_g
    rec: dict = {k: float(v) for k, v in zip(spec.variables, x, strict=True)}
    sims = 0
    latches_all = True
    pulses = spec.pulses()
    table = []  # thresholds[duration][mu] (g)
    for pulse in pulses:
        row = []
        for mu in spec.mu:
            # no guess: the search starts from the (cheap) single-factor 1DOF threshold
            r = latch_threshold(design, mu, pulse=pulse, xtol_g=xtol, max_g=spec.max_g, criterion=spec.criterion)
            sims += r.simulations
            if r.latches:
                t = r.threshold_g
            else:
                t = non_latching_threshold(spec.max_g)
                latches_all = False
            row.append(t)
            if len(pulses) > 1:
                rec[duration_threshold_column(pulse.duration, mu)] = t
        table.append(row)
    for mu, t in zip(spec.mu, table[0], strict=True):
        rec[threshold_column(mu)] = t  # the nominal (first) duration
    # several durations: the worst case of each objective over them
    err = max(abs(row[0] - spec.target_g) for row in table)
    rec["threshold_error_g"] = err
    rec["friction_sensitivity"] = (max(friction_sensitivity(row[0], row[1]) for row in table)
                                   if len(spec.mu) > 1 else float("nan"))
    if len(pulses) > 1:
        first = [row[0] for row in table]
        rec["duration_spread_g"] = max(first) - min(first)
    if spec.criterion != "first-stop":  # archives predating the criterion ran first-stop
        rec["criterion"] = spec.criterion
    rec["footprint_mm2"] = design.footprint_area * 1e6
    rec[WINDOW_CONSTRAINT_COLUMN] = _constraint(spec, err, latches_all)
    rec["latches"] = latches_all
    rec["feasible"] = bool(latches_all and rec[WINDOW_CONSTRAINT_COLUMN] <= 0)
    rec["simulations"] = sims
    rec["seconds"] = time.perf_counter() - start
    rec["worker"] = os.getpid()
    return rec


#: g of a design that does not latch: infeasible, whatever the window
NON_LATCHING_VIOLATION = 1.0


def _constraint(spec: ProblemSpec, threshold_error_g: float, latches: bool) -> float:
    g = threshold_error_g - spec.window_g if spec.window_g > 0 else -1.0
    return g if latches else max(g, NON_LATCHING_VIOLATION)


def objective_vector(spec: ProblemSpec, rec: dict) -> list[float]:
    """pymoo's F row of one record: the spec's objectives, in order (penalties: module docstring)."""
    if spec.window_g == 0 and not rec["latches"]:
        return [OBJECTIVES[o].penalty(spec) for o in spec.objectives]
    return [rec[OBJECTIVES[o].column] for o in spec.objectives]


def constraint_vector(spec: ProblemSpec, rec: dict) -> list[float]:
    """pymoo's G row of one record."""
    return [_constraint(spec, rec["threshold_error_g"], rec["latches"])]


class LatchProblem(Problem):
    """pymoo Problem over ``spec.variables``; the evaluation strategy is injected.

    ``evaluator(X) -> list[record]`` does the work (memoised, parallel, archived: see
    :mod:`latchopt.optimize.parallel`); this class only maps records to F and G.
    """

    def __init__(self, spec: ProblemSpec, evaluator):
        self.spec = spec
        self.evaluator = evaluator
        super().__init__(n_var=len(spec.variables), n_obj=len(spec.objectives), n_ieq_constr=1,
                         xl=np.array(spec.lower), xu=np.array(spec.upper))

    def _evaluate(self, X, out, *args, **kwargs):
        records = self.evaluator(np.atleast_2d(X))
        out["F"] = np.array([objective_vector(self.spec, r) for r in records], dtype=float)
        out["G"] = np.array([constraint_vector(self.spec, r) for r in records], dtype=float)

    def __getstate__(self):
        # the evaluator holds pools and files: never pickle it into a checkpoint
        state = self.__dict__.copy()
        state["evaluator"] = None
        return state

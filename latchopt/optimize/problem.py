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

import math
import os
import time
from typing import Any

import numpy as np
from pymoo.core.problem import Problem

from ..fab.robust import bias_sensitivity, latch_yield, threshold_spread
from ..model.design import SensorDesign
from ..model.threshold import friction_sensitivity, latch_threshold
from .objectives import (
    OBJECTIVES,
    WINDOW_CONSTRAINT_COLUMN,
    bias_threshold_column,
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
    nominal = None  # the search at the nominal pulse and mu1
    for pulse in pulses:
        row = []
        for mu in spec.mu:
            # no guess: the search starts from the (cheap) single-factor 1DOF threshold
            # (a neighbouring threshold as the start took as many or more simulations)
            r = latch_threshold(design, mu, pulse=pulse, xtol_g=xtol, max_g=spec.max_g, criterion=spec.criterion)
            nominal = nominal or r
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
    robust_sims, robust_latch = _fab_objectives(spec, design, pulses, table, nominal, xtol, rec)
    sims += robust_sims
    latches_all = latches_all and robust_latch
    if spec.reset:
        _reset_objective(spec, design, rec)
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
    rec[WINDOW_CONSTRAINT_COLUMN] = _constraint(spec, err, latches_all, rec.get("resettable", True))
    rec["latches"] = latches_all
    rec["feasible"] = bool(latches_all and rec[WINDOW_CONSTRAINT_COLUMN] <= 0)
    rec["simulations"] = sims
    rec["seconds"] = time.perf_counter() - start
    rec["worker"] = os.getpid()
    return rec


def _fab_objectives(spec: ProblemSpec, design: SensorDesign, pulses, table, nominal, xtol: float,
                    rec: dict) -> tuple[int, bool]:
    """The fab objectives the spec asks for, into ``rec``: (simulations, latches at every bias)."""
    sims, latches = 0, True
    kw: dict[str, Any] = dict(criterion=spec.criterion, xtol_g=xtol, max_g=spec.max_g)
    # a searched bias: name the columns by the offset from the design's own bias
    relative = design.etch_bias if "etch_bias" in spec.variables else None
    penalty_t = non_latching_threshold(spec.max_g)
    if "bias_sensitivity" in spec.objectives:
        bs = bias_sensitivity(design, spec.mu[0], step=spec.bias_step, pulse=pulses[0], nominal=nominal, **kw)
        sims += bs.simulations
        for b, t in zip(bs.biases, bs.thresholds_g, strict=True):
            rec[bias_threshold_column(b, spec.mu[0], relative_to=relative)] = t if math.isfinite(t) else penalty_t
        latches = latches and math.isfinite(bs.value)
        rec["bias_sensitivity_per_um"] = (bs.value if math.isfinite(bs.value)
                                          else OBJECTIVES["bias_sensitivity"].penalty(spec))
    if "threshold_spread" in spec.objectives:
        grid = []
        for b in spec.spread_grid(design):
            at = design.replace(etch_bias=b) if b != design.etch_bias else None
            for i, pulse in enumerate(pulses):
                for j, mu in enumerate(spec.mu):
                    if at is None:
                        t = table[i][j]
                    else:
                        r = latch_threshold(at, mu, pulse=pulse, **kw)
                        sims += r.simulations
                        t = r.threshold_g if r.latches else penalty_t
                        duration = pulse.duration if len(pulses) > 1 else None
                        rec[bias_threshold_column(b, mu, duration,
                                                  relative_to=None if spec.spread_biases else relative)] = t
                    grid.append(t)
        latches = latches and all(t < penalty_t for t in grid)
        rec["threshold_spread_g"] = threshold_spread(grid) if latches else OBJECTIVES["threshold_spread"].penalty(spec)
    if "yield" in spec.objectives and spec.scatter is not None:  # load_problem demands [fab.yield]
        y = latch_yield(design, spec.scatter, spec.target_g, spec.yield_window_g, pulse=pulses[0],
                        criterion=spec.criterion)
        sims += y.simulations
        rec.update({"yield": y.value, "yield_loss": 1.0 - y.value, "yield_stderr": y.stderr})
    return sims, latches


def _reset_objective(spec: ProblemSpec, design: SensorDesign, rec: dict) -> None:
    """The [reset] check of the as-built design against the named thesis actuator, into ``rec``."""
    from ..actuators.reset import actuator_named, reset_check

    r = spec.reset
    check = reset_check(design, actuator_named(r["actuator"]), mu=r["mu"],
                        peak_temperature_limit=r["peak_temperature_limit"], check_buckling=r["check_buckling"])
    margin = check.current_margin
    rec.update({
        "resettable": bool(check.resettable),
        "reset_limited_by": check.limited_by,
        "reset_shortfall": -margin if math.isfinite(margin) else OBJECTIVES["reset_margin"].penalty(spec),
        "reset_current_mA": check.min_current * 1e3,
        "reset_power_mW": check.min_power * 1e3,
    })


#: g of a design that does not latch: infeasible, whatever the window
NON_LATCHING_VIOLATION = 1.0


def _constraint(spec: ProblemSpec, threshold_error_g: float, latches: bool, resettable: bool = True) -> float:
    g = threshold_error_g - spec.window_g if spec.window_g > 0 else -1.0
    if spec.reset.get("required") and not resettable:  # [reset] required = true: as bad as not latching
        g = max(g, NON_LATCHING_VIOLATION)
    return g if latches else max(g, NON_LATCHING_VIOLATION)


def objective_vector(spec: ProblemSpec, rec: dict) -> list[float]:
    """pymoo's F row of one record: the spec's objectives, in order (penalties: module docstring)."""
    if spec.window_g == 0 and not rec["latches"]:
        return [OBJECTIVES[o].penalty(spec) for o in spec.objectives]
    return [rec[OBJECTIVES[o].column] for o in spec.objectives]


def constraint_vector(spec: ProblemSpec, rec: dict) -> list[float]:
    """pymoo's G row of one record."""
    return [_constraint(spec, rec["threshold_error_g"], rec["latches"], rec.get("resettable", True))]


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

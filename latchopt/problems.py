"""pymoo Problems built from problem specs: *what* is evaluated, nothing about how.

One design evaluation = latching thresholds at each friction coefficient, then the
objectives (friction sensitivity S = T(mu2)/T(mu1) - 1, Eq 4.34; footprint in mm^2;
threshold error |T(mu1) - target|) and the constraint g = |T(mu1) - target| - window
(Eq 4.33, pymoo's g <= 0 feasible).

Designs that do not latch at ``max_g`` are scored as A.2.5 does: their threshold counts as
NON_LATCHING_G = 10 x max_g (10000 g), which keeps F and G finite (never NaN) and far
worse than any latching design.
"""

from __future__ import annotations

import time

import numpy as np
from pymoo.core.problem import Problem

from .design import SensorDesign
from .pulses import half_sine
from .specs import ProblemSpec
from .threshold import latch_threshold

__all__ = ["evaluate_design", "LatchProblem", "threshold_column", "NON_LATCHING_FACTOR"]

NON_LATCHING_FACTOR = 10.0


def threshold_column(mu: float) -> str:
    return f"threshold_g_mu{mu:g}"


def evaluate_design(spec: ProblemSpec, x: tuple[float, ...], xtol_g: float | None = None) -> dict:
    """Evaluate one design vector (SI, in ``spec.variables`` order). Plain function: joblib/Dask task.

    Returns a flat record: the variables, threshold per mu (g; NON_LATCHING for none),
    objectives, constraint value, feasibility, simulations, seconds, worker pid.
    """
    import os

    start = time.perf_counter()
    design = SensorDesign.from_dict(dict(zip(spec.variables, x)), base=spec.base_design())
    pulse = half_sine(spec.pulse_duration)
    xtol = xtol_g if xtol_g is not None else spec.xtol_g
    rec: dict = {k: float(v) for k, v in zip(spec.variables, x)}
    sims = 0
    thresholds = []
    latches_all = True
    for mu in spec.mu:
        # no guess: the search starts from the (cheap, 0.4 %-close) single-factor 1DOF threshold
        r = latch_threshold(design, mu, pulse=pulse, xtol_g=xtol, max_g=spec.max_g)
        sims += r.simulations
        if r.latches:
            t = r.threshold_g
        else:
            t = NON_LATCHING_FACTOR * spec.max_g
            latches_all = False
        thresholds.append(t)
        rec[threshold_column(mu)] = t
    t1 = thresholds[0]
    err = abs(t1 - spec.target_g)
    rec["threshold_error_g"] = err
    rec["friction_sensitivity"] = (thresholds[1] / t1 - 1.0) if len(thresholds) > 1 else float("nan")
    rec["footprint_mm2"] = design.footprint_area * 1e6
    rec["constraint_threshold_window"] = err - spec.window_g if spec.window_g > 0 else -1.0
    rec["latches"] = latches_all
    rec["feasible"] = bool(latches_all and rec["constraint_threshold_window"] <= 0)
    rec["simulations"] = sims
    rec["seconds"] = time.perf_counter() - start
    rec["worker"] = os.getpid()
    return rec


def objective_vector(spec: ProblemSpec, rec: dict) -> list[float]:
    out = []
    for o in spec.objectives:
        if o == "friction_sensitivity":
            out.append(rec["friction_sensitivity"])
        elif o == "footprint":
            out.append(rec["footprint_mm2"])
        else:
            out.append(rec["threshold_error_g"])
    return out


def constraint_vector(spec: ProblemSpec, rec: dict) -> list[float]:
    return [rec["constraint_threshold_window"]] if spec.window_g > 0 else []


class LatchProblem(Problem):
    """pymoo Problem over ``spec.variables``; the evaluation strategy is injected.

    ``evaluator(X) -> list[record]`` does the work (memoised, parallel, archived: see
    :mod:`latchopt.evaluation`); this class only maps records to F and G.
    """

    def __init__(self, spec: ProblemSpec, evaluator):
        self.spec = spec
        self.evaluator = evaluator
        n_constr = 1 if spec.window_g > 0 else 0
        super().__init__(n_var=len(spec.variables), n_obj=len(spec.objectives), n_ieq_constr=n_constr,
                         xl=np.array(spec.lower), xu=np.array(spec.upper))

    def _evaluate(self, X, out, *args, **kwargs):
        records = self.evaluator(np.atleast_2d(X))
        out["F"] = np.array([objective_vector(self.spec, r) for r in records], dtype=float)
        if self.n_ieq_constr:
            out["G"] = np.array([constraint_vector(self.spec, r) for r in records], dtype=float)

    def __getstate__(self):
        # the evaluator holds pools and files: never pickle it into a checkpoint
        state = self.__dict__.copy()
        state["evaluator"] = None
        return state

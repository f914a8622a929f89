"""pymoo Problems built from problem specs: *what* is evaluated, nothing about how.

One design evaluation = latching thresholds at each friction coefficient, then the
objectives and one constraint (pymoo's g <= 0 feasible): the threshold window
g = |T(mu1) - target| - window (Eq 4.33), or, without a window, g = -1. A design that does not
latch at every friction coefficient is infeasible whatever the window: its g is at least 1.
Without a window, its objectives are also the registry's penalties (worse than any latching
design in each objective); with one, they keep A.2.5's 10 000 g values, as the thesis
scored them. The objectives, what they need and compute, the plan and the record's layout
are declared in :mod:`latchopt.optimize.objectives`; here the spec is resolved into a plan
(:func:`plan`), the plan's evaluations run (:func:`run`) and the record is laid out.
"""

from __future__ import annotations

import dataclasses
import os
import time
from typing import TYPE_CHECKING, Any, Callable

import numpy as np
from pymoo.core.problem import Problem

from ..fab.robust import BiasSensitivity, YieldResult, bias_sensitivity, latch_yield, latch_yield_surface
from ..model.design import SensorDesign
from ..model.threshold import ThresholdResult, latch_threshold
from .objectives import (
    NEEDS,
    NON_LATCHING_VIOLATION,
    OBJECTIVES,
    WINDOW,
    BandGrid,
    BiasPlan,
    ClosurePlan,
    Plan,
    ResetPlan,
    Results,
    SpreadGrid,
    SpreadPlan,
    SurvivalPlan,
    Thresholds,
    WaferPlan,
    duration_threshold_column,
    is_latching_threshold,
    threshold_column,
)
from .screening import screened_record
from .specs import SPREAD_HALF_RANGE, ProblemSpec

if TYPE_CHECKING:
    from ..actuators.reset import ResetCheck
    from ..model.closure import ClosureTiming
    from ..model.second_shock import SecondShock
    from ..model.survival import LatchSurvival

__all__ = ["evaluate_design", "plan", "run", "record", "LatchProblem", "objective_vector", "constraint_vector"]


def evaluate_design(spec: ProblemSpec, x: tuple[float, ...], xtol_g: float | None = None) -> dict:
    """Evaluate one design vector (SI, in ``spec.variables`` order). Plain function: joblib/Dask task.

    Returns a flat record: the variables, threshold per mu (g; NON_LATCHING for none),
    objectives, constraint value, feasibility, simulations, seconds, worker pid.
    """
    start = time.perf_counter()
    p = plan(spec, x, xtol_g)  # the only reading of the spec
    screened = screened_record(p) if p.screen != "none" else None
    rec = screened if screened is not None else record(p, run(p))
    rec["seconds"] = time.perf_counter() - start
    rec["worker"] = os.getpid()
    return rec


def plan(spec: ProblemSpec, x: tuple[float, ...], xtol_g: float | None = None) -> Plan:
    """The frozen plan of one evaluation: the spec's settings at design vector ``x`` (``xtol_g``
    overrides the spec's search precision), the objectives it records and the union of their
    needs, with the settings of each needed evaluation."""
    design = SensorDesign.from_dict(dict(zip(spec.variables, x, strict=True)), base=spec.base_design())
    base = Plan(point=tuple((v, float(xv)) for v, xv in zip(spec.variables, x, strict=True)), design=design,
                objectives=tuple(spec.objectives), mu=tuple(spec.mu), pulses=tuple(spec.pulses()),
                criterion=spec.criterion, xtol_g=xtol_g if xtol_g is not None else spec.xtol_g, max_g=spec.max_g,
                target_g=spec.target_g, window_g=spec.window_g, method=spec.search_method, screen=spec.screen,
                skip_infeasible=spec.skip_infeasible_objectives,
                reset=ResetPlan(**spec.reset) if spec.reset else None,  # load_problem fills [reset] in
                survival=SurvivalPlan(**spec.survival) if spec.survival else None,
                closure=ClosurePlan(**spec.closure) if spec.closure else None,
                second_shock=spec.second_shock["adhesion"] if spec.second_shock else None,
                second_shock_rated_g=(spec.second_shock["rated_g"]
                                      if spec.second_shock and spec.second_shock["required"] else None),
                damping=_damping(spec, design))
    recorded = tuple(o.name for o in OBJECTIVES.values() if o.recorded(base))
    needs = frozenset(WINDOW.needs).union(*(OBJECTIVES[n].needs for n in recorded))
    if spec.bias_band:  # the window holds at the band's biases too
        needs |= {"band"}
    if "wafer" in needs and spec.scatter is None:  # load_problem demands [fab.yield]
        raise ValueError(f"{spec.name}: the yield objective needs a [fab.yield] wafer")
    # a searched bias: name the columns by the offset from the design's own bias
    relative = design.etch_bias if "etch_bias" in spec.variables else None
    return dataclasses.replace(
        base, recorded=recorded, needs=needs,
        bias=BiasPlan(spec.bias_step, relative) if "bias" in needs else None,
        spread=(SpreadPlan(_spread_biases(spec, design), None if spec.spread_biases else relative)
                if "spread" in needs else None),
        wafer=(WaferPlan(spec.scatter, spec.yield_window_g, spec.yield_estimator)
               if spec.scatter is not None and "wafer" in needs else None),
        penalties=tuple((n, OBJECTIVES[n].penalty(spec)) for n in recorded), band=spec.bias_band)


def _damping(spec: ProblemSpec, design: SensorDesign) -> float:
    """The [gas_damping] film's coefficient (N s/m) of ``design``, 0 without the table. The film
    is the drawn proof mass's (an etch bias changes it only with etch_mass), so the designs
    at other biases of this evaluation take the same coefficient."""
    if not spec.gas_damping:
        return 0.0
    from ..model.gas_damping import gas_damping

    return gas_damping(design, pressure=spec.gas_damping["pressure"], gap=spec.gas_damping["substrate_gap"])


def _spread_biases(spec: ProblemSpec, design: SensorDesign) -> tuple[float, ...]:
    """The biases (m) ``threshold_spread`` takes T at: [fab] spread_bias, else the design's
    bias b0 and b0 +- 0.5 um (the lower one only when it is >= 0)."""
    if spec.spread_biases:
        return spec.spread_biases
    b0 = design.etch_bias
    return tuple(b for b in (b0 - SPREAD_HALF_RANGE, b0, b0 + SPREAD_HALF_RANGE) if b >= 0)


# ---- the evaluations a plan may need (objectives.NEEDS), each run once ---------------------------
def _thresholds(p: Plan, done: dict[str, Any]) -> Thresholds:
    grid: list[tuple[float, ...]] = []
    searches: list[tuple[ThresholdResult, ...]] = []
    nominal = None  # the search at the nominal pulse and mu1
    latches, sims = True, 0
    for pulse in p.pulses:
        row = []
        found = []
        for mu in p.mu:
            # no guess: the search starts from the (cheap) single-factor 1DOF threshold
            # (a neighbouring threshold as the start took as many or more simulations)
            r = latch_threshold(p.design, mu, pulse=pulse, xtol_g=p.xtol_g, max_g=p.max_g, criterion=p.criterion,
                                method=p.method, damping=p.damping)
            nominal = nominal or r
            sims += r.simulations
            latches = latches and r.latches
            row.append(r.threshold_g if r.latches else p.non_latching_g)
            found.append(r)
        grid.append(tuple(row))
        searches.append(tuple(found))
    return Thresholds(tuple(grid), nominal, latches, sims, tuple(searches))


def _like(p: Plan, table: Thresholds, pulse: int, mu: int) -> ThresholdResult | None:
    """The shared table's search at (pulse, mu), which a "matched" search of the same design at
    another etch bias starts from (``latch_threshold(like=...)``); None for other searches."""
    return table.searches[pulse][mu] if p.method == "matched" and table.searches else None


def _band(p: Plan, done: dict[str, Any]) -> BandGrid:
    """T(mu1) at each band bias and pulse (the shared table's value at the design's own bias)."""
    table: Thresholds = done["thresholds"]
    found: list[tuple[float, int, float]] = []
    sims = 0
    for b in p.band:
        at = p.design.replace(etch_bias=b) if b != p.design.etch_bias else None
        for i, pulse in enumerate(p.pulses):
            if at is None:
                t = table.grid[i][0]
            else:
                r = latch_threshold(at, p.mu[0], pulse=pulse, criterion=p.criterion, xtol_g=p.xtol_g, max_g=p.max_g,
                                    method=p.method, like=_like(p, table, i, 0), damping=p.damping)
                sims += r.simulations
                t = r.threshold_g if r.latches else p.non_latching_g
            found.append((b, i, t))
    return BandGrid(tuple(found), all(t < p.non_latching_g for _, _, t in found), sims)


def _bias(p: Plan, done: dict[str, Any]) -> BiasSensitivity:
    assert p.bias is not None
    return bias_sensitivity(p.design, p.mu[0], step=p.bias.step, pulse=p.pulses[0], nominal=done["thresholds"].nominal,
                            criterion=p.criterion, xtol_g=p.xtol_g, max_g=p.max_g, method=p.method, damping=p.damping)


def _spread(p: Plan, done: dict[str, Any]) -> SpreadGrid:
    assert p.spread is not None
    table: Thresholds = done["thresholds"]
    grid: list[float] = []
    found: list[tuple[float, int, float, float]] = []
    band = {(b, i): t for b, i, t in done["band"].found} if "band" in done else {}
    sims = 0
    for b in p.spread.biases:
        at = p.design.replace(etch_bias=b) if b != p.design.etch_bias else None
        for i, pulse in enumerate(p.pulses):
            for j, mu in enumerate(p.mu):
                if at is None:  # the design's own bias: the shared table
                    t = table.grid[i][j]
                elif j == 0 and (b, i) in band:  # searched for the window's band already
                    t = band[(b, i)]
                    found.append((b, i, mu, t))
                else:
                    r = latch_threshold(at, mu, pulse=pulse, criterion=p.criterion, xtol_g=p.xtol_g, max_g=p.max_g,
                                        method=p.method, like=_like(p, table, i, j), damping=p.damping)
                    sims += r.simulations
                    t = r.threshold_g if r.latches else p.non_latching_g
                    found.append((b, i, mu, t))
                grid.append(t)
    return SpreadGrid(tuple(grid), tuple(found), all(t < p.non_latching_g for t in grid), sims)


def _wafer(p: Plan, done: dict[str, Any]) -> YieldResult:
    assert p.wafer is not None
    from ..fab.contour import latch_yield_contour

    if p.wafer.estimator == "contour":
        return latch_yield_contour(p.design, p.wafer.scatter, p.target_g, p.wafer.window_g, pulse=p.pulses[0],
                                   criterion=p.criterion, max_g=p.max_g, damping=p.damping)
    estimate = latch_yield_surface if p.wafer.estimator == "surface" else latch_yield
    return estimate(p.design, p.wafer.scatter, p.target_g, p.wafer.window_g, pulse=p.pulses[0], criterion=p.criterion,
                    damping=p.damping)


def _reset(p: Plan, done: dict[str, Any]) -> ResetCheck:
    """The [reset] check of the as-built design against the named thesis actuator."""
    from ..actuators.reset import actuator_named, reset_check

    r = p.reset
    assert r is not None
    return reset_check(p.design, actuator_named(r.actuator), mu=r.mu, peak_temperature_limit=r.peak_temperature_limit,
                       check_buckling=r.check_buckling)


def _survival(p: Plan, done: dict[str, Any]) -> LatchSurvival:
    """The [survival] latch checks of the as-built design: static loads, and the landing and
    sliding bend of a forward shock of shock_factor x T(mu1) at the nominal pulse (none when the
    design does not latch at max_g)."""
    from ..model.survival import latch_survival

    s = p.survival
    assert s is not None
    t1 = done["thresholds"].grid[0][0]
    shock = s.shock_factor * t1 if is_latching_threshold(t1, p.max_g) else None
    return latch_survival(p.design, mu=p.mu[0], shock_g=shock, pulse=p.pulses[0], damping=p.damping,
                          reverse_shock_g=s.reverse_shock_g, effective_length_factor=s.effective_length_factor,
                          safety_factor=s.safety_factor, fracture_stress=s.fracture_stress)


def _closure(p: Plan, done: dict[str, Any]) -> ClosureTiming | None:
    """The [closure] timing of a shock of shock_factor x T(mu1) at the nominal pulse (None when
    the design does not latch at max_g)."""
    from ..model.closure import closure_timing

    c = p.closure
    assert c is not None
    t1 = done["thresholds"].grid[0][0]
    if not is_latching_threshold(t1, p.max_g):
        return None
    return closure_timing(p.design, c.shock_factor * t1, p.mu[0], pulse=p.pulses[0], dwell=c.dwell, damping=p.damping)


def _second_shock(p: Plan, done: dict[str, Any]) -> SecondShock:
    """The second shock on the latched design at the nominal pulse (model.second_shock)."""
    from ..model.second_shock import second_shock

    assert p.second_shock is not None
    return second_shock(p.design, pulse=p.pulses[0], adhesion=p.second_shock, damping=p.damping)


_EVALUATIONS: dict[str, Callable[[Plan, dict[str, Any]], Any]] = {
    "thresholds": _thresholds, "band": _band, "bias": _bias, "spread": _spread, "wafer": _wafer, "reset": _reset,
    "survival": _survival, "closure": _closure, "second_shock": _second_shock}
assert tuple(_EVALUATIONS) == NEEDS


def run(p: Plan) -> Results:
    """Every evaluation ``p`` needs, once each, in the order of :data:`~.objectives.NEEDS`.

    With ``p.skip_infeasible`` ([search] skip_infeasible_objectives), an evaluation the
    constraint cannot depend on (:func:`constraint_needs`) is skipped once the nominal thresholds
    (and the bias band) put the window's violation at NON_LATCHING_VIOLATION or more: the
    skipped ones could only raise g to that value (a difference that does not latch), so g is
    what the full evaluation would give, and pymoo's NSGA-II ranks an infeasible design by g alone
    (feasibility-first survival, random tie-breaks in its tournaments; its GA breaks ties by the
    objective, so the key is NSGA-II's). ``Results.skipped`` names them; such a row's
    ``latches`` is that of what was evaluated.
    """
    done: dict[str, Any] = {}
    skipped: list[str] = []
    keep = constraint_needs(p)
    hopeless: bool | None = None
    for name, evaluation in _EVALUATIONS.items():
        if name not in p.needs:
            continue
        if p.skip_infeasible and name not in keep:
            hopeless = _hopeless(p, done) if hopeless is None else hopeless
            if hopeless:
                skipped.append(name)
                continue
        done[name] = evaluation(p, done)
    return Results(**done, skipped=tuple(skipped))


def constraint_needs(p: Plan) -> frozenset[str]:
    """The evaluations the window's g can depend on beyond NON_LATCHING_VIOLATION: the threshold
    table, the bias band, and the survival and second-shock checks when they are required (their
    shortfalls raise g past 1). The reset verdict only raises g to 1."""
    keep = {"thresholds", "band"}
    if p.survival is not None and p.survival.required:
        keep.add("survival")
    if p.second_shock_rated_g is not None:
        keep.add("second_shock")
    return frozenset(keep)


def _hopeless(p: Plan, done: dict[str, Any]) -> bool:
    """Whether the thresholds found so far put the window's g at NON_LATCHING_VIOLATION or more."""
    partial = Results(thresholds=done["thresholds"], band=done.get("band"))
    quantity = OBJECTIVES[WINDOW.quantity]
    g = WINDOW.value(quantity.compute(p, partial)[quantity.column], partial.latches, window_g=p.window_g)
    return g >= NON_LATCHING_VIOLATION


def record(p: Plan, results: Results) -> dict:
    """The evaluation record of ``p``: every recorded objective's columns from ``results``, laid
    out as the archives are (see :mod:`~.objectives`), then the constraint and the verdict."""
    values = {}
    skipped = set(results.skipped)
    for name in p.recorded:
        o = OBJECTIVES[name]
        if skipped & set(o.needs):  # not evaluated: no value is claimed
            values[name] = dict.fromkeys(o.columns, float("nan"))
            continue
        values[name] = dict(o.compute(p, results))
        missing = [c for c in o.columns if c not in values[name]]
        if missing:
            raise TypeError(f"objective {name!r} computed no {', '.join(missing)}")
    # objectives with evaluations of their own, of the thresholds alone (the window's quantity
    # first), of the design alone
    own = [n for n in p.recorded if set(OBJECTIVES[n].needs) - {"thresholds"}]
    of_thresholds = sorted((n for n in p.recorded if OBJECTIVES[n].needs and n not in own),
                           key=lambda n: n != WINDOW.quantity)
    of_design = [n for n in p.recorded if not OBJECTIVES[n].needs]
    table = results.thresholds.grid
    rec: dict = dict(p.point)
    if len(p.pulses) > 1:
        rec.update({duration_threshold_column(pulse.duration, mu): t for pulse, row in zip(p.pulses, table, strict=True)
                    for mu, t in zip(p.mu, row, strict=True)})
    for name in own:
        rec.update(values[name])
    rec.update({threshold_column(mu): t for mu, t in zip(p.mu, table[0], strict=True)})  # the nominal pulse
    for name in of_thresholds:
        rec.update(values[name])
    if p.criterion != "first-stop":  # archives predating the criterion ran first-stop
        rec["criterion"] = p.criterion
    for name in of_design:
        rec.update(values[name])
    latches = results.latches
    rec[WINDOW.column] = WINDOW.value(values[WINDOW.quantity][OBJECTIVES[WINDOW.quantity].column], latches,
                                      rec.get("resettable", True), window_g=p.window_g,
                                      reset_required=p.reset is not None and p.reset.required,
                                      survival_shortfall=(rec.get("latch_survival_shortfall")
                                                          if p.survival is not None and p.survival.required else None),
                                      second_shock_shortfall=_second_shock_shortfall(rec, p.second_shock_rated_g))
    rec["latches"] = latches
    rec["feasible"] = bool(latches and rec[WINDOW.column] <= 0)
    rec["simulations"] = results.simulations
    if results.skipped:
        assert not rec["feasible"]  # only a design already infeasible skips anything
        rec["skipped"] = ",".join(results.skipped)
    return rec


def objective_vector(spec: ProblemSpec, rec: dict) -> list[float]:
    """pymoo's F row of one record: the spec's objectives, in order (penalties: module docstring;
    a screened record, which has no 2DOF values, takes the penalties too)."""
    if (spec.window_g == 0 and not rec["latches"]) or _is_screened(rec):
        return [OBJECTIVES[o].penalty(spec) for o in spec.objectives]
    skipped = set(rec["skipped"].split(",")) if isinstance(rec.get("skipped"), str) else set()
    return [OBJECTIVES[o].penalty(spec) if skipped & set(OBJECTIVES[o].needs) else rec[OBJECTIVES[o].column]
            for o in spec.objectives]


def _is_screened(rec: dict) -> bool:
    """A record of the screening fidelity (:mod:`.screening`), not of the 2DOF model."""
    return isinstance(rec.get("fidelity"), str)


def constraint_vector(spec: ProblemSpec, rec: dict) -> list[float]:
    """pymoo's G row of one record (a screened one carries the smallest violation its bound allows)."""
    if _is_screened(rec):
        return [rec[WINDOW.column]]
    quantity = rec[OBJECTIVES[WINDOW.quantity].column]
    return [WINDOW.value(quantity, rec["latches"], rec.get("resettable", True), window_g=spec.window_g,
                         reset_required=bool(spec.reset.get("required")),
                         survival_shortfall=(rec.get("latch_survival_shortfall")
                                             if spec.survival.get("required") else None),
                         second_shock_shortfall=_second_shock_shortfall(
                             rec, spec.second_shock["rated_g"] if spec.second_shock.get("required") else None))]


def _second_shock_shortfall(rec: dict, rated_g: float | None) -> float | None:
    """1 - opening level / rated second shock ([second_shock] required = true), or None."""
    if rated_g is None or "opening_g" not in rec:
        return None
    return 1.0 - float(rec["opening_g"]) / rated_g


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

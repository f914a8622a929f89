"""The objectives, declared once: what each needs, computes, records and shows; the plan.

Every table column, plot label, pymoo objective and ``show`` line that names an objective or
a threshold comes from here, so the problem (F and G), the runner (progress, best values), the
report (plots) and the CLI (``show``) cannot drift apart.

* Objectives (all minimised, as pymoo does): friction sensitivity S = T(mu2)/T(mu1) - 1
  (Eq 4.34), the sensor footprint in mm^2 (Section 6.3), the threshold error
  |T(mu1) - target| in g (the quantity of the window constraint, Eq 4.33).
  With several pulse durations, the friction sensitivity and the threshold error are the
  worst case over the durations, and ``duration_spread`` is max - min of T(mu1) over them.
* Objectives of the fab (:mod:`latchopt.fab.robust`): ``bias_sensitivity`` |dT/db|/T at
  the expected bias (per um, at mu1 and the nominal pulse), ``threshold_spread`` max - min of
  T over the [fab] biases x friction coefficients x pulse durations, and ``yield``, minimised
  as the yield loss 1 - Y (the table also keeps ``yield`` and its ``yield_stderr``).
* The reset objective (:mod:`latchopt.actuators.reset`): ``reset_margin``, minimised as the
  shortfall 1 - I_allowed / I_min of the [reset] actuator's drive (< 0: headroom), with the
  columns ``resettable``, ``reset_current_mA``, ``reset_power_mW`` and ``reset_limited_by``.
* Threshold columns: ``threshold_g_mu<mu>``, one per friction coefficient, at the nominal
  (first) pulse duration and the design's own bias; with several durations also
  ``threshold_g_T<ms>ms_mu<mu>``; at other biases ``threshold_g_b<um>um_mu<mu>`` (and
  ``threshold_g_T<ms>ms_b<um>um_mu<mu>``).
* The non-latching penalty: a design that does not latch at ``max_g`` is scored as A.2.5 does,
  with its threshold counted as NON_LATCHING_FACTOR x max_g (10 000 g), which keeps F and G
  finite and far worse than any latching design.

The registry
------------
An :class:`Objective` declares its spec name, its column (and the other fixed columns it
records), label, unit and penalty; the evaluations it ``needs`` (:data:`NEEDS`); its
``compute(plan, results)``, which returns its record columns; when it is recorded although the
spec does not choose it; and its :class:`Summary` for ``show``. The window constraint is a
:class:`Constraint` (:data:`WINDOW`), whose quantity is the threshold error.

An evaluation (:func:`latchopt.optimize.evaluation.evaluate_design`) reads the spec once: it
resolves the union of the needs of the objectives it records into a frozen :class:`Plan`,
runs each needed evaluation once (:class:`Results`; the nominal table T(mu) at the design's
own bias is shared by friction_sensitivity, threshold_error, duration_spread, the grid of
threshold_spread and the central point of bias_sensitivity), and hands every objective the
plan and the results, never the spec.

Adding an objective is one declaration and its function::

    from latchopt.optimize.objectives import Objective, non_latching_threshold, register

    def mean_threshold(plan, results):  # plan: Plan, results: Results
        row = results.thresholds.grid[0]  # T (g) at each plan.mu, nominal pulse
        return {"mean_threshold_g": sum(row) / len(row)}

    register(Objective("mean_threshold", "mean_threshold_g", "mean threshold over µ", "g",
                       lambda problem: non_latching_threshold(problem.max_g),
                       compute=mean_threshold, needs=("thresholds",)))

after which ``objectives = ["mean_threshold", ...]`` is a valid problem spec (``unregister``
takes it out again). The registry is per process: a run on loky or dask workers needs the
registration in a module its workers import, as this one is. ``penalty`` bounds the objective
over the problem (it is given the spec: it is what pymoo's F row of a non-latching design
holds, :func:`~latchopt.optimize.evaluation.objective_vector`); the plan carries the penalties of
the objectives it records.

The record lists the variables, the per-duration thresholds, the columns of the objectives
with evaluations of their own (registry order), the nominal thresholds, the window's quantity
and the other objectives of the thresholds alone, ``criterion`` (when not first-stop), the
objectives of the design alone, then the constraint, ``latches``, ``feasible`` and
``simulations``: the column order of every archive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping

if TYPE_CHECKING:
    from ..actuators.reset import ResetCheck
    from ..fab.robust import BiasSensitivity, WaferScatter, YieldResult
    from ..model.closure import ClosureTiming
    from ..model.design import SensorDesign
    from ..model.pulses import Pulse
    from ..model.second_shock import SecondShock
    from ..model.survival import LatchSurvival
    from ..model.threshold import ThresholdResult

__all__ = [
    "Objective",
    "Constraint",
    "Summary",
    "Plan",
    "BiasPlan",
    "SpreadPlan",
    "WaferPlan",
    "ResetPlan",
    "SurvivalPlan",
    "ClosurePlan",
    "Results",
    "Thresholds",
    "SpreadGrid",
    "BandGrid",
    "NEEDS",
    "OBJECTIVES",
    "WINDOW",
    "register",
    "unregister",
    "objective",
    "objective_columns",
    "THRESHOLD_PREFIX",
    "threshold_column",
    "threshold_columns",
    "duration_threshold_column",
    "bias_threshold_column",
    "NON_LATCHING_FACTOR",
    "non_latching_threshold",
    "is_latching_threshold",
    "WINDOW_CONSTRAINT_COLUMN",
]

#: the evaluations an objective may need, in the order an evaluation runs them (each may reuse
#: the ones before): the table T(mu) over the plan's pulses at the design's own bias, T(mu1) at
#: the biases of the window's band ([constraint] bias_band; needed by the window itself), the
#: bias difference of bias_sensitivity, the bias grid of threshold_spread, the wafer samples of
#: the yield and the [reset] check. A plan holds the settings of each (Plan.bias, .spread,
#: .wafer, .reset), and Results the outcome of each under the same name.
NEEDS = ("thresholds", "band", "bias", "spread", "wafer", "reset", "survival", "closure", "second_shock")


# ---- the plan: what one evaluation computes, resolved from the spec once ---------------------
@dataclass(frozen=True)
class BiasPlan:
    """bias_sensitivity's difference: half-step ``step`` (m) around the design's bias, at mu1
    and the nominal pulse; columns named by the offset from ``relative_to`` when it is set."""

    step: float
    relative_to: float | None = None


@dataclass(frozen=True)
class SpreadPlan:
    """threshold_spread's grid: ``biases`` (m) x the plan's pulses x its mu; columns named by the
    offset from ``relative_to`` when it is set (a searched bias without [fab] spread_bias)."""

    biases: tuple[float, ...]
    relative_to: float | None = None


@dataclass(frozen=True)
class WaferPlan:
    """The yield's wafer and its window (g) around the plan's target."""

    scatter: WaferScatter
    window_g: float
    estimator: str = "count"  # fab.yield.estimator: "count", "surface" or "contour"


@dataclass(frozen=True)
class ResetPlan:
    """The [reset] check: the named thesis actuator at friction ``mu`` under its limits."""

    actuator: str
    mu: float
    peak_temperature_limit: float
    check_buckling: bool = True
    required: bool = False


@dataclass(frozen=True)
class SurvivalPlan:
    """The [survival] latch checks (:func:`latchopt.model.survival.latch_survival`): the rated
    reverse shock (g), the forward shock as a multiple of T(mu1), K, the safety factor, the
    fracture strength (Pa), and whether a failing latch makes the design infeasible."""

    reverse_shock_g: float = 0.0
    shock_factor: float = 1.2
    effective_length_factor: float = 2.0
    safety_factor: float = 1.5
    fracture_stress: float = 7e9
    required: bool = False


@dataclass(frozen=True)
class ClosurePlan:
    """The [closure] timing (:func:`latchopt.model.closure.closure_timing`): the shock as a
    multiple of T(mu1), and the dwell (s) a closed contact must last."""

    shock_factor: float = 1.2
    dwell: float = 100e-6


@dataclass(frozen=True)
class Plan:
    """Everything one evaluation computes, resolved once from the spec and the design vector.

    ``recorded`` are the objectives computed into the record (the spec's and those recorded
    anyway, registry order), ``needs`` the union of their needs and the window's; the settings
    of an evaluation that is not needed are None. ``penalties`` are the recorded objectives'
    penalties under the spec (``Objective.penalty``), for values that cannot be computed.
    """

    point: tuple[tuple[str, float], ...]  # (variable, SI value) of the design vector
    design: SensorDesign
    objectives: tuple[str, ...]  # the spec's, in its order (pymoo's F)
    mu: tuple[float, ...]
    pulses: tuple[Pulse, ...]  # the first is the nominal one
    criterion: str
    xtol_g: float
    max_g: float
    target_g: float
    window_g: float
    recorded: tuple[str, ...] = ()
    needs: frozenset[str] = frozenset()
    bias: BiasPlan | None = None
    spread: SpreadPlan | None = None
    wafer: WaferPlan | None = None
    reset: ResetPlan | None = None
    survival: SurvivalPlan | None = None
    closure: ClosurePlan | None = None
    second_shock: float | None = None  # [second_shock] adhesion (N): the contact_opening evaluation
    second_shock_rated_g: float | None = None  # [second_shock] required: the rated shock the contact holds
    penalties: tuple[tuple[str, float], ...] = ()
    band: tuple[float, ...] = ()  # m: etch biases the window holds at too ([constraint] bias_band)
    method: str = "margin"  # latch_threshold's search ([search] method)
    screen: str = "none"  # the screening fidelity ([search] screen; see optimize.screening)
    skip_infeasible: bool = False  # [search] skip_infeasible_objectives (evaluation.run)
    damping: float = 0.0  # N s/m on the mass in every shock: the [gas_damping] film (model.gas_damping)

    def penalty(self, name: str) -> float:
        """The penalty of the recorded objective ``name``."""
        return dict(self.penalties)[name]

    @property
    def non_latching_g(self) -> float:
        """The threshold recorded where a design does not latch at max_g."""
        return non_latching_threshold(self.max_g)


# ---- the results of the plan's evaluations -------------------------------------------------
@dataclass(frozen=True)
class Thresholds:
    """The shared table: T (g) per pulse per mu at the design's own bias, the non-latching value
    where a search finds none; ``nominal`` is the search at the nominal pulse and mu1."""

    grid: tuple[tuple[float, ...], ...]
    nominal: ThresholdResult | None
    latches: bool
    simulations: int
    searches: tuple[tuple[ThresholdResult, ...], ...] = ()  # the searches of the grid, pulse x mu


@dataclass(frozen=True)
class SpreadGrid:
    """threshold_spread's grid: T (g) over bias x pulse x mu, in that order (the table's values
    at the design's own bias), and the ones searched anew as (bias, pulse index, mu, T)."""

    thresholds: tuple[float, ...]
    found: tuple[tuple[float, int, float, float], ...]
    latches: bool
    simulations: int


@dataclass(frozen=True)
class BandGrid:
    """The window's band: T(mu1) (g) at each band bias and pulse, as (bias, pulse index, T)."""

    found: tuple[tuple[float, int, float], ...]
    latches: bool
    simulations: int


@dataclass(frozen=True)
class Results:
    """The outcome of each evaluation of a plan (None where the plan does not need it)."""

    thresholds: Thresholds
    band: BandGrid | None = None
    bias: BiasSensitivity | None = None
    spread: SpreadGrid | None = None
    wafer: YieldResult | None = None
    reset: ResetCheck | None = None
    survival: LatchSurvival | None = None
    closure: ClosureTiming | None = None
    second_shock: SecondShock | None = None
    skipped: tuple[str, ...] = ()  # needs not evaluated: [search] skip_infeasible_objectives

    @property
    def latches(self) -> bool:
        """Whether every threshold the plan asked for latches (a bias difference included)."""
        return (self.thresholds.latches and (self.bias is None or math.isfinite(self.bias.value))
                and (self.spread is None or self.spread.latches) and (self.band is None or self.band.latches))

    @property
    def simulations(self) -> int:
        return (sum(r.simulations for r in (self.thresholds, self.band, self.bias, self.spread, self.wafer)
                    if r is not None)
                + (self.survival is not None and math.isfinite(self.survival.shock_g))  # its one simulation
                + (self.closure is not None and self.closure.result is not None))


# ---- declarations ------------------------------------------------------------------------------
def _not_evaluated(o: Objective, row: Any) -> str | None:
    """The line of an objective a [search] skip_infeasible_objectives row did not evaluate."""
    skipped = row.get("skipped") if hasattr(row, "get") else None
    if isinstance(skipped, str) and set(skipped.split(",")) & set(o.needs):
        return f"  {o.label}: not evaluated (skipped: the design misses the window by 1 g or more)"
    return None


def _best_line(o: Objective, row: Any, problem: Mapping) -> str | None:
    if o.column not in row:
        return None
    return _not_evaluated(o, row) or f"  {o.label}: {row[o.column]:.4g} {o.unit}".rstrip()


def _front_range(o: Objective, lo: float, hi: float) -> str:
    return f"{o.name.replace('_', ' ')} {lo:.4g}-{hi:.4g} {o.unit}".rstrip()


@dataclass(frozen=True)
class Summary:
    """How ``show`` summarises an objective: ``best(objective, row, problem)`` is its line under a
    single best design (None: none, or in the design's headline), ``front(objective, lo, hi)``
    its range over a front, and ``note(problem)`` a line after the criterion when the spec has
    it. ``problem`` is the spec's problem as run.json records it."""

    best: Callable[[Objective, Any, Mapping], str | None] = _best_line
    front: Callable[[Objective, float, float], str] = _front_range
    note: Callable[[Mapping], str] | None = None


@dataclass(frozen=True)
class Objective:
    """One objective: its spec name, its table column, a plot label and unit; always minimised.

    ``penalty(problem)`` is the value given to a design that does not latch when the problem
    has no window: larger than the objective of any latching design within its bounds.
    ``compute(plan, results)`` returns its record columns ``column`` and ``extra`` (and any
    threshold columns it reports) from the evaluations it ``needs`` (:data:`NEEDS`).
    ``also_when(plan)``: it is recorded even when the spec does not choose it.
    """

    name: str
    column: str
    label: str
    unit: str  # "" for dimensionless
    penalty: Callable[[Any], float]
    compute: Callable[[Plan, Results], Mapping[str, Any]] = field(kw_only=True)
    needs: tuple[str, ...] = field(default=(), kw_only=True)
    extra: tuple[str, ...] = field(default=(), kw_only=True)  # other fixed columns it records
    also_when: Callable[[Plan], bool] | None = field(default=None, kw_only=True)
    summary: Summary = field(default=Summary(), kw_only=True)

    @property
    def axis_label(self) -> str:
        return f"{self.label} ({self.unit})" if self.unit else self.label

    @property
    def columns(self) -> tuple[str, ...]:
        return (self.column, *self.extra)

    def recorded(self, plan: Plan) -> bool:
        """Whether an evaluation of ``plan`` computes this objective into its record."""
        return self.name in plan.objectives or (self.also_when is not None and self.also_when(plan))


#: pymoo's g <= 0 column of the threshold window (Eq 4.33).
WINDOW_CONSTRAINT_COLUMN = "constraint_threshold_window"
#: g of a design that does not latch: infeasible, whatever the window
NON_LATCHING_VIOLATION = 1.0


@dataclass(frozen=True)
class Constraint:
    """pymoo's g <= 0 constraint: its column, the objective whose value it bounds (recorded
    always), what it needs, and ``value(quantity, latches, resettable, window_g=...,
    reset_required=...)``."""

    name: str
    column: str
    quantity: str
    needs: tuple[str, ...]
    value: Callable[..., float]


def _window(threshold_error_g: float, latches: bool, resettable: bool = True, *, window_g: float,
            reset_required: bool = False, survival_shortfall: float | None = None,
            second_shock_shortfall: float | None = None) -> float:
    """g = |T(mu1) - target| - window (Eq 4.33), or -1 without a window; at least 1 for a design
    that does not latch, or that [reset] required = true finds unresettable. With [survival]
    required = true (``survival_shortfall`` given: -min of the latch margins), also at least
    that shortfall in units of the window, so g stays continuous across the latch's limit and a
    gradient stage can follow it back; with [second_shock] required = true likewise
    ``second_shock_shortfall`` = 1 - opening level / rated shock."""
    g = threshold_error_g - window_g if window_g > 0 else -1.0
    if reset_required and not resettable:  # [reset] required = true: as bad as not latching
        g = max(g, NON_LATCHING_VIOLATION)
    for shortfall in (survival_shortfall, second_shock_shortfall):
        if shortfall is not None and math.isfinite(shortfall):
            g = max(g, shortfall * max(window_g, 1.0))
    return g if latches else max(g, NON_LATCHING_VIOLATION)


WINDOW = Constraint("window", WINDOW_CONSTRAINT_COLUMN, "threshold_error", ("thresholds",), _window)


# ---- penalties ----------------------------------------------------------------------------------
def _sensitivity_penalty(problem) -> float:
    # latching thresholds lie in [xtol_g, max_g], so S = T2/T1 - 1 < max_g / xtol_g
    return problem.max_g / problem.xtol_g


def _footprint_penalty(problem) -> float:
    # the footprint grows with Lf, Wf and Hm: twice the upper corner of the bounds exceeds any design
    from ..model.design import SensorDesign

    corner = dict(zip(problem.variables, problem.upper, strict=True))
    try:
        area = SensorDesign.from_dict(corner, base=problem.base_design()).footprint_area * 1e6
    except ValueError:  # the corner itself is not a valid design
        area = 0.0
    return max(2.0 * area, 1e6)  # and at least a square metre


def _spread_penalty(problem) -> float:
    # latching thresholds lie in [xtol_g, max_g]: their spread is below max_g
    return non_latching_threshold(problem.max_g)


def _bias_sensitivity_penalty(problem) -> float:
    # |T(b+h) - T(b-h)| / 2h / T < max_g / (2 h xtol_g) per metre for latching thresholds in [xtol_g, max_g]
    return problem.max_g / (2 * problem.bias_step * problem.xtol_g) * 1e-6


def _yield_penalty(problem) -> float:
    # the yield loss of a latching design is at most 1, and so is a reset shortfall 1 - I_allowed / I_min
    return 2.0


def _threshold_error_penalty(problem) -> float:
    # a latching design's error is below max(max_g - target, target) < 10 max_g - target
    return non_latching_threshold(problem.max_g) - problem.target_g


# ---- what each objective computes from the plan and its results -------------------------------
def _friction_sensitivity(plan: Plan, results: Results) -> dict[str, float]:
    """S = T(mu2)/T(mu1) - 1 (Eq 4.34), the worst case over the pulses; NaN with one mu."""
    from ..model.threshold import friction_sensitivity

    grid = results.thresholds.grid
    return {"friction_sensitivity": (max(friction_sensitivity(row[0], row[1]) for row in grid)
                                     if len(plan.mu) > 1 else float("nan"))}


def _footprint(plan: Plan, results: Results) -> dict[str, float]:
    """The sensor footprint (mm^2, Section 6.3)."""
    return {"footprint_mm2": plan.design.footprint_area * 1e6}


def _threshold_error(plan: Plan, results: Results) -> dict[str, float]:
    """|T(mu1) - target| (g), the quantity of the window (Eq 4.33); the worst case over the pulses
    and, with a [constraint] bias_band, over its biases too (their thresholds are recorded)."""
    out: dict[str, float] = {}
    errors = [abs(row[0] - plan.target_g) for row in results.thresholds.grid]
    if results.band is not None:
        several = len(plan.pulses) > 1
        for b, i, t in results.band.found:
            out[bias_threshold_column(b, plan.mu[0], plan.pulses[i].duration if several else None)] = t
            errors.append(abs(t - plan.target_g))
    out["threshold_error_g"] = max(errors)
    return out


def _duration_spread(plan: Plan, results: Results) -> dict[str, float]:
    """max - min of T(mu1) over the pulse durations (g)."""
    first = [row[0] for row in results.thresholds.grid]
    return {"duration_spread_g": max(first) - min(first)}


def _bias_sensitivity(plan: Plan, results: Results) -> dict[str, float]:
    """|dT/db|/T (1/um) at the design's bias, and the thresholds of its difference."""
    bs, settings = results.bias, plan.bias
    assert bs is not None and settings is not None  # needs = ("bias", ...)
    out = {bias_threshold_column(b, plan.mu[0], relative_to=settings.relative_to):
           t if math.isfinite(t) else plan.non_latching_g for b, t in zip(bs.biases, bs.thresholds_g, strict=True)}
    out["bias_sensitivity_per_um"] = bs.value if math.isfinite(bs.value) else plan.penalty("bias_sensitivity")
    return out


def _threshold_spread(plan: Plan, results: Results) -> dict[str, float]:
    """max - min of T over bias x pulse x mu (g), and the thresholds found at other biases."""
    from ..fab.robust import threshold_spread

    grid, settings = results.spread, plan.spread
    assert grid is not None and settings is not None  # needs = ("spread", ...)
    several = len(plan.pulses) > 1
    out = {bias_threshold_column(b, mu, plan.pulses[i].duration if several else None,
                                 relative_to=settings.relative_to): t for b, i, mu, t in grid.found}
    out["threshold_spread_g"] = (threshold_spread(grid.thresholds) if grid.latches
                                 else plan.penalty("threshold_spread"))
    return out


def _yield(plan: Plan, results: Results) -> dict[str, Any]:
    """The yield Y of the wafer (:func:`latchopt.fab.robust.latch_yield`), minimised as 1 - Y."""
    y = results.wafer
    assert y is not None  # needs = ("wafer",)
    out: dict[str, Any] = {"yield": y.value, "yield_loss": 1.0 - y.value, "yield_stderr": y.stderr}
    if plan.wafer is not None and plan.wafer.estimator == "contour":  # which one found it: a fallback counts
        out["yield_estimator"] = y.estimator
    return out


def _reset_margin(plan: Plan, results: Results) -> dict[str, Any]:
    """The [reset] check of the as-built design: the shortfall 1 - I_allowed / I_min and its drive."""
    check = results.reset
    assert check is not None  # needs = ("reset",)
    margin = check.current_margin
    return {
        "resettable": bool(check.resettable),
        "reset_limited_by": check.limited_by,
        "reset_shortfall": -margin if math.isfinite(margin) else plan.penalty("reset_margin"),
        "reset_current_mA": check.min_current * 1e3,
        "reset_power_mW": check.min_power * 1e3,
    }


def _latch_survival(plan: Plan, results: Results) -> dict[str, Any]:
    """The [survival] checks: the shortfall -min(buckling margin, stress margin), minimised
    (:attr:`latchopt.model.survival.LatchSurvival.shortfall`)."""
    s = results.survival
    assert s is not None  # needs = ("survival",)
    return {"latch_survives": bool(s.survives), "latch_limited_by": s.limited_by,
            "latch_survival_shortfall": s.shortfall if math.isfinite(s.shortfall) else -1e6,  # < 1: margins > -1
            "latch_buckling_margin": s.buckling_margin, "latch_stress_margin": s.stress_margin}


def _closure_penalty(problem) -> float:
    # no closure within the longest window searched (1 s): worse than any closure found
    return 2000.0


def _closure_time(plan: Plan, results: Results) -> dict[str, Any]:
    """The [closure] timing: the time (ms) the contact closes for the dwell, minimised."""
    c = results.closure
    if c is None or not c.closes:
        return {"closure_time_ms": plan.penalty("closure_time"), "first_closure_ms": math.nan,
                "closure_reopenings": -1}
    return {"closure_time_ms": c.closure_time * 1e3, "first_closure_ms": c.first_closure_time * 1e3,
            "closure_reopenings": c.reopenings}


def _contact_opening(plan: Plan, results: Results) -> dict[str, Any]:
    """The second shock: 1 - opening level / target (< 0: a second shock as large as the target
    leaves the contact closed), minimised."""
    s = results.second_shock
    assert s is not None  # needs = ("second_shock",)
    return {"contact_opening_shortfall": 1.0 - s.opening_g / plan.target_g, "opening_g": s.opening_g,
            "unlatch_reverse_g": s.unlatch_reverse_g}


def _cross_axis(plan: Plan, results: Results) -> dict[str, Any]:
    """T(5 deg) / T(0) - 1 off the axis (latchopt.model.off_axis, the 1dof-single "full" model at
    mu1 and the nominal pulse), minimised: at least 1/cos(5 deg) - 1 = 0.38 %, what the
    transverse travel adds beyond it is the design's."""
    from ..errors import IntegrationError
    from ..model.off_axis import cross_axis_sensitivity

    try:
        s = cross_axis_sensitivity(plan.design, plan.mu[0], pulse=plan.pulses[0], xtol_g=plan.xtol_g,
                                   max_g=plan.max_g)
    except IntegrationError:  # the slaved latch self-locks: no off-axis figure
        s = math.inf
    return {"cross_axis_spread": s if math.isfinite(s) else plan.penalty("cross_axis")}


def _survival_line(o: Objective, row: Any, problem: Mapping) -> str | None:
    if "latch_buckling_margin" not in row:
        return None
    verdict = "survives" if row["latch_survives"] else f"fails ({row['latch_limited_by']})"
    return (f"  latch {verdict}: buckling margin {row['latch_buckling_margin']:+.3g}, stress margin "
            f"{row['latch_stress_margin']:+.3g} (allowed / needed - 1 at the [survival] safety factor)")


# ---- how show summarises them ---------------------------------------------------------------
def _in_headline(o: Objective, row: Any, problem: Mapping) -> None:
    return None  # the best design's line of thresholds already shows it


def _yield_line(o: Objective, row: Any, problem: Mapping) -> str | None:
    if "yield" not in row:
        return None
    if _not_evaluated(o, row):
        return _not_evaluated(o, row)
    estimator = row.get("yield_estimator", problem.get("yield_estimator", "count"))
    if estimator == "contour":
        return (f"  yield {row['yield']:.4g} +- {row['yield_stderr']:.2g} (the contour estimate's stated error: "
                "latchopt/fab/contour.py)")
    if estimator == "surface":
        return (f"  yield {row['yield']:.4g} +- {row['yield_stderr']:.2g} (the response surface's stated error: "
                "latchopt/fab/robust.py)")
    return (f"  yield {row['yield']:.4g} +- {row['yield_stderr']:.2g} (Monte-Carlo standard error) of "
            f"{problem.get('scatter', {}).get('samples', '?')} wafer samples")


def _sensitivity_note(problem: Mapping) -> str:
    mus = problem.get("mu", [0.3, 0.6])
    return (f"  (S = T({mus[-1]:g})/T({mus[0]:g}) - 1, the friction sensitivity of Eq 4.34: how much the "
            "threshold moves between the two friction coefficients; 0 is insensitive)")


def _always(plan: Plan) -> bool:
    return True


_REGISTRY: dict[str, Objective] = {}
#: every registered objective by spec name, in registration order (a live view of the registry)
OBJECTIVES: Mapping[str, Objective] = _REGISTRY


def register(o: Objective, *, replace: bool = False) -> Objective:
    """Add ``o`` to the registry: problem specs may then choose it, and every evaluation that
    records it computes it. Its name and columns must be new (unless ``replace``), and its needs
    among :data:`NEEDS`."""
    unknown = [n for n in o.needs if n not in NEEDS]
    if unknown:
        raise ValueError(f"objective {o.name!r} needs {unknown}: choose from {', '.join(NEEDS)}")
    if not replace and o.name in _REGISTRY:
        raise ValueError(f"objective {o.name!r} is registered already")
    taken = {c: other.name for other in _REGISTRY.values() if other.name != o.name for c in other.columns}
    clash = [c for c in o.columns if c in taken]
    if clash:
        raise ValueError(f"objective {o.name!r}: column(s) {clash} belong to {taken[clash[0]]!r}")
    _REGISTRY[o.name] = o
    return o


def unregister(name: str) -> Objective:
    """Take the objective ``name`` out of the registry (and return it)."""
    return _REGISTRY.pop(name)


for _o in (
    Objective("friction_sensitivity", "friction_sensitivity", "friction sensitivity S = T(µ2)/T(µ1) − 1", "",
              _sensitivity_penalty, compute=_friction_sensitivity, needs=("thresholds",), also_when=_always,
              summary=Summary(best=_in_headline, front=lambda o, lo, hi: f"S {lo:.4g}-{hi:.4g}",
                              note=_sensitivity_note)),
    Objective("footprint", "footprint_mm2", "sensor footprint", "mm²", _footprint_penalty, compute=_footprint,
              also_when=_always,
              summary=Summary(best=_in_headline, front=lambda o, lo, hi: f"footprint {lo:.3f}-{hi:.3f} mm^2")),
    Objective("threshold_error", "threshold_error_g", "threshold error |T(µ1) − target|", "g",
              _threshold_error_penalty, compute=_threshold_error, needs=("thresholds",),
              also_when=_always),  # the quantity of the window constraint
    Objective("duration_spread", "duration_spread_g", "threshold spread over pulse durations at µ1", "g",
              _spread_penalty, compute=_duration_spread, needs=("thresholds",),
              also_when=lambda plan: len(plan.pulses) > 1),
    Objective("bias_sensitivity", "bias_sensitivity_per_um", "etch-bias sensitivity |dT/db| / T", "1/µm",
              _bias_sensitivity_penalty, compute=_bias_sensitivity, needs=("thresholds", "bias")),
    Objective("threshold_spread", "threshold_spread_g", "threshold spread over etch bias × µ", "g",
              _spread_penalty, compute=_threshold_spread, needs=("thresholds", "spread")),
    Objective("yield", "yield_loss", "yield loss 1 − Y", "", _yield_penalty, compute=_yield, needs=("wafer",),
              extra=("yield", "yield_stderr"),
              summary=Summary(best=_yield_line, front=lambda o, lo, hi: f"yield loss 1 - Y {lo:.4g}-{hi:.4g}")),
    Objective("reset_margin", "reset_shortfall", "reset shortfall 1 − I_allowed / I_min", "", _yield_penalty,
              compute=_reset_margin, needs=("reset",),
              extra=("resettable", "reset_limited_by", "reset_current_mA", "reset_power_mW"),
              also_when=lambda plan: plan.reset is not None),  # whenever the spec has a [reset] table
    Objective("latch_survival", "latch_survival_shortfall", "latch survival shortfall −min(buckling, stress margin)",
              "", _yield_penalty, compute=_latch_survival, needs=("thresholds", "survival"),
              extra=("latch_survives", "latch_limited_by", "latch_buckling_margin", "latch_stress_margin"),
              also_when=lambda plan: plan.survival is not None, summary=Summary(best=_survival_line)),
    Objective("closure_time", "closure_time_ms", "electrical closure time (contact closed for the dwell)", "ms",
              _closure_penalty, compute=_closure_time, needs=("thresholds", "closure"),
              extra=("first_closure_ms", "closure_reopenings"), also_when=lambda plan: plan.closure is not None),
    Objective("cross_axis", "cross_axis_spread", "threshold rise over ±5° off the axis (1dof-single)", "",
              _yield_penalty, compute=_cross_axis),
    Objective("contact_opening", "contact_opening_shortfall", "second-shock shortfall 1 − opening level / target",
              "", _yield_penalty, compute=_contact_opening, needs=("second_shock",),
              extra=("opening_g", "unlatch_reverse_g"), also_when=lambda plan: plan.second_shock is not None),
):
    register(_o)


def objective(name: str) -> Objective:
    try:
        return OBJECTIVES[name]
    except KeyError:
        raise KeyError(f"unknown objective {name!r}; choose from {', '.join(OBJECTIVES)}") from None


def objective_columns(names: Iterable[str]) -> list[str]:
    """Table columns of the named objectives, in order."""
    return [objective(n).column for n in names]


THRESHOLD_PREFIX = "threshold_g_mu"


def threshold_column(mu: float) -> str:
    """Column holding the threshold (g) at friction coefficient ``mu``."""
    return f"{THRESHOLD_PREFIX}{mu:g}"


def duration_threshold_column(duration: float, mu: float) -> str:
    """Column holding the threshold (g) at pulse ``duration`` (s) and friction ``mu``."""
    return f"threshold_g_T{duration * 1e3:.6g}ms_mu{mu:g}"


def bias_threshold_column(bias: float, mu: float, duration: float | None = None, *,
                          relative_to: float | None = None) -> str:
    """Column holding the threshold (g) at etch ``bias`` (m), ``mu`` and (when a problem has
    several) pulse ``duration`` (s). With ``relative_to`` (the design's own bias, when the bias
    is a search variable) the column names the offset, ``threshold_g_db+0.1um_mu0.3``, so that
    the columns are the same for every design."""
    at = f"T{duration * 1e3:.6g}ms_" if duration is not None else ""
    if relative_to is not None:
        return f"threshold_g_{at}db{(bias - relative_to) * 1e6:+.6g}um_mu{mu:g}"
    return f"threshold_g_{at}b{bias * 1e6:.6g}um_mu{mu:g}"


def threshold_columns(columns: Iterable[str]) -> dict[str, float]:
    """{column: mu} for every threshold column among ``columns``, in their order."""
    return {c: float(c[len(THRESHOLD_PREFIX):]) for c in columns if c.startswith(THRESHOLD_PREFIX)}


NON_LATCHING_FACTOR = 10.0


def non_latching_threshold(max_g: float) -> float:
    """The threshold (g) recorded for a design that does not latch at ``max_g``."""
    return NON_LATCHING_FACTOR * max_g


def is_latching_threshold(threshold_g: float, max_g: float) -> bool:
    """False for the non-latching penalty value (and anything not finite)."""
    return math.isfinite(threshold_g) and threshold_g < non_latching_threshold(max_g)

"""The vocabulary of an evaluation record, defined once: objectives, threshold columns, penalty.

Every table column, plot label and pymoo objective that names an objective or a threshold
comes from here, so the problem (F and G), the runner (progress, best values), the report
(plots) and the CLI (``show``) cannot drift apart.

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping

__all__ = [
    "Objective",
    "OBJECTIVES",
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


@dataclass(frozen=True)
class Objective:
    """One objective: its spec name, its table column, a plot label and unit; always minimised.

    ``penalty(problem)`` is the value given to a design that does not latch when the problem
    has no window: larger than the objective of any latching design within its bounds.
    """

    name: str
    column: str
    label: str
    unit: str  # "" for dimensionless
    penalty: Callable[[Any], float]

    @property
    def axis_label(self) -> str:
        return f"{self.label} ({self.unit})" if self.unit else self.label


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


OBJECTIVES: Mapping[str, Objective] = {
    o.name: o
    for o in (
        Objective("friction_sensitivity", "friction_sensitivity", "friction sensitivity S = T(µ2)/T(µ1) − 1", "",
                  _sensitivity_penalty),
        Objective("footprint", "footprint_mm2", "sensor footprint", "mm²", _footprint_penalty),
        Objective("threshold_error", "threshold_error_g", "threshold error |T(µ1) − target|", "g",
                  _threshold_error_penalty),
        Objective("duration_spread", "duration_spread_g", "threshold spread over pulse durations at µ1", "g",
                  _spread_penalty),
        Objective("bias_sensitivity", "bias_sensitivity_per_um", "etch-bias sensitivity |dT/db| / T", "1/µm",
                  _bias_sensitivity_penalty),
        Objective("threshold_spread", "threshold_spread_g", "threshold spread over etch bias × µ", "g",
                  _spread_penalty),
        Objective("yield", "yield_loss", "yield loss 1 − Y", "", _yield_penalty),
        Objective("reset_margin", "reset_shortfall", "reset shortfall 1 − I_allowed / I_min", "",
                  _yield_penalty),
    )
}

#: pymoo's g <= 0 column of the threshold window (Eq 4.33).
WINDOW_CONSTRAINT_COLUMN = "constraint_threshold_window"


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

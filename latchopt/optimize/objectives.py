"""The vocabulary of an evaluation record, defined once: objectives, threshold columns, penalty.

Every table column, plot label and pymoo objective that names an objective or a threshold
comes from here, so the problem (F and G), the runner (progress, best values), the report
(plots) and the CLI (``show``) cannot drift apart.

* Objectives (all minimised, as pymoo does): friction sensitivity S = T(mu2)/T(mu1) - 1
  (Eq 4.34), the sensor footprint in mm^2 (Section 6.3), the threshold error
  |T(mu1) - target| in g (the quantity of the window constraint, Eq 4.33).
* Threshold columns: ``threshold_g_mu<mu>``, one per friction coefficient.
* The non-latching penalty: a design that does not latch at ``max_g`` is scored as A.2.5 does,
  with its threshold counted as NON_LATCHING_FACTOR x max_g (10 000 g), which keeps F and G
  finite and far worse than any latching design.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping

__all__ = [
    "Objective",
    "OBJECTIVES",
    "objective",
    "objective_columns",
    "THRESHOLD_PREFIX",
    "threshold_column",
    "threshold_columns",
    "NON_LATCHING_FACTOR",
    "non_latching_threshold",
    "is_latching_threshold",
    "WINDOW_CONSTRAINT_COLUMN",
]


@dataclass(frozen=True)
class Objective:
    """One objective: its spec name, its table column, a plot label and unit; always minimised."""

    name: str
    column: str
    label: str
    unit: str  # "" for dimensionless

    @property
    def axis_label(self) -> str:
        return f"{self.label} ({self.unit})" if self.unit else self.label


OBJECTIVES: Mapping[str, Objective] = {
    o.name: o
    for o in (
        Objective("friction_sensitivity", "friction_sensitivity", "friction sensitivity S = T(µ2)/T(µ1) − 1", ""),
        Objective("footprint", "footprint_mm2", "sensor footprint", "mm²"),
        Objective("threshold_error", "threshold_error_g", "threshold error |T(µ1) − target|", "g"),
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

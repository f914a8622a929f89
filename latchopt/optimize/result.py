"""The result table of a run (``result.parquet``/``.csv``), a pure function of its evaluations.

The runner writes it when a run finishes and ``verify`` rebuilds it from the journal to check
the files, so both take it from here: a sweep's result is its whole grid, a search with several
objectives its non-dominated feasible front, and one with a single objective its best feasible
design (or, when nothing is feasible, the design nearest to the threshold window).
"""

from __future__ import annotations

from typing import Sequence

import pandas as pd

from .front import pareto_front
from .objectives import WINDOW_CONSTRAINT_COLUMN

__all__ = ["result_table"]


def result_table(df: pd.DataFrame, algorithm: str, objective_columns: Sequence[str]) -> pd.DataFrame:
    """The result of the evaluations table ``df`` (``evaluations_frame`` of the journal) of a run
    with ``algorithm`` on the objectives stored in ``objective_columns``."""
    if df.empty or algorithm == "sweep":
        return df
    columns = list(objective_columns)
    if len(columns) > 1:
        return pareto_front(df, columns)
    feas = df[df["feasible"]]
    col = columns[0]
    pool = feas if len(feas) else df.sort_values(WINDOW_CONSTRAINT_COLUMN).head(1)
    return pool.sort_values(col).head(1).reset_index(drop=True)

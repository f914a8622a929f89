"""The Parquet tables of a run directory, and the evaluations table rebuilt from the journal.

``evaluations``, ``generations`` and ``result`` (the latter also as CSV). Tables are derived:
each is rewritten atomically from the journal and the runner's state, never read back as truth.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

import pandas as pd

from .atomic import atomic_write_parquet
from .journal import row_key

__all__ = ["Tables", "TABLE_NAMES", "evaluations_table"]

TABLE_NAMES = ("evaluations", "generations", "result")


def evaluations_table(rows: list[dict], stage_order: Mapping[str, int]) -> pd.DataFrame:
    """Journal rows -> one row per (stage, generation, index), last write wins.

    Sorted by stage (``stage_order``; unknown stages last), generation, index.
    """
    if not rows:
        return pd.DataFrame()
    latest = {}
    for r in rows:
        latest[row_key(r)] = r
    df = pd.DataFrame(list(latest.values()))
    df["_o"] = df["stage"].map(dict(stage_order)).fillna(len(stage_order))
    df = df.sort_values(["_o", "generation", "index"]).drop(columns="_o").reset_index(drop=True)
    return df


class Tables:
    """Read and write the named Parquet tables of one run directory."""

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)

    def path(self, name: str) -> Path:
        return self.directory / f"{name}.parquet"

    def write(self, name: str, df: pd.DataFrame, csv: bool = False) -> None:
        atomic_write_parquet(df, self.path(name))
        if csv:
            tmp = self.directory / f".{name}.csv.tmp"
            df.to_csv(tmp, index=False)
            os.replace(tmp, self.directory / f"{name}.csv")

    def read(self, name: str) -> pd.DataFrame | None:
        p = self.path(name)
        return pd.read_parquet(p) if p.is_file() else None

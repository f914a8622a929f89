"""The Parquet tables of a run directory, and the evaluations table rebuilt from the journal.

``evaluations``, ``generations`` and ``result`` (the latter also as CSV). Tables are derived:
each is rebuilt from the journal and written atomically, with page checksums that are
verified on every read. A table that fails the check is reported as damaged, never trusted.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

import pandas as pd

from ..errors import RunError
from .atomic import atomic_write_parquet, dated_name
from .journal import row_key

__all__ = ["Tables", "TableError", "TABLE_NAMES", "evaluations_table"]

TABLE_NAMES = ("evaluations", "generations", "result")

#: columns every non-empty table has (latchopt reads them)
_KEY_COLUMNS = {"evaluations": ("stage", "generation", "index"), "generations": ("stage", "generation"),
                "result": ("stage", "generation", "index")}


class TableError(RunError):
    """A table file exists but cannot be read or fails its checksums."""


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
        """The table, or None if it does not exist; TableError if it is damaged."""
        p = self.path(name)
        if not p.is_file():
            return None
        try:
            df = pd.read_parquet(p, page_checksum_verification=True)
        except Exception as exc:  # noqa: BLE001 - a damaged file makes pyarrow raise almost anything
            first = str(exc).splitlines()[0][:200] if str(exc) else ""
            raise TableError(f"{p} is damaged ({type(exc).__name__}: {first})") from None
        missing = [c for c in _KEY_COLUMNS.get(name, ()) if c not in df.columns] if len(df) else []
        if missing:
            raise TableError(f"{p} is damaged (it has no {missing[0]!r} column)")
        return df

    def read_or_none(self, name: str) -> pd.DataFrame | None:
        """The table, or None if it is missing or damaged (for display only)."""
        try:
            return self.read(name)
        except TableError:
            return None

    def set_aside(self, name: str) -> Path:
        """Move a (damaged) table to a dated name beside it; returns the new path."""
        target = dated_name(self.path(name), "damaged")
        os.replace(self.path(name), target)
        return target

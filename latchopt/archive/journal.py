"""The evaluation journal ``evaluations.jsonl``: one JSON line per evaluated population member.

It is appended to (and fsync'd) as each evaluation completes, before anything else is written,
so it is the record every table and the resume memo are rebuilt from.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from .atomic import atomic_write_bytes

__all__ = ["Journal", "row_key"]


def row_key(row: dict) -> tuple:
    """A journal row's place: (stage, generation, index in the population)."""
    return row["stage"], row["generation"], row["index"]


class Journal:
    """Append-only JSON-lines file of evaluation records."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def is_file(self) -> bool:
        return self.path.is_file()

    def append(self, row: dict) -> None:
        line = json.dumps(row, default=float) + "\n"
        with open(self.path, "a") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())

    def read(self) -> list[dict]:
        """The rows up to the first line that does not parse (a line cut by a kill)."""
        if not self.path.is_file():
            return []
        rows = []
        with open(self.path) as fh:
            for line in fh:
                try:
                    rows.append(json.loads(line))
                except json.JSONDecodeError:
                    break
        return rows

    def line_count(self) -> int:
        if not self.path.is_file():
            return 0
        with open(self.path) as fh:
            return sum(1 for _ in fh)

    def repair(self, rows: list[dict]) -> None:
        """Rewrite the journal with only intact lines (after a kill mid-line)."""
        data = "".join(json.dumps(r, default=float) + "\n" for r in rows).encode()
        atomic_write_bytes(self.path, data)

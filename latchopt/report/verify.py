"""``python -m latchopt verify DIR``: check a run directory end to end without changing it.

The journal is replayed (checksums, line order, a torn tail), every table is read with its
page checksums and compared with what the journal rebuilds, the checkpoint is checked
against its digest (never unpickled unless this installation signed it) and against the
journal, and run.json's counts against the tables.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..archive.journal import row_key
from ..archive.rundir import RunDirectory
from ..archive.tables import TableError, evaluations_table
from ..errors import RunError
from ..optimize.algorithms import POPULATION_STAGES, STAGES
from ..optimize.history import rebuild_generations
from ..optimize.objectives import objective_columns

__all__ = ["Finding", "verify_run"]


@dataclass
class Finding:
    """What ``verify`` found: lines that are fine, and problems."""

    ok: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        return [f"ok       {m}" for m in self.ok] + [f"PROBLEM  {m}" for m in self.problems]


def _same(a: pd.DataFrame, b: pd.DataFrame, ignore: tuple[str, ...] = ()) -> str | None:
    a = a.drop(columns=[c for c in ignore if c in a], errors="ignore").reset_index(drop=True)
    b = b.drop(columns=[c for c in ignore if c in b], errors="ignore").reset_index(drop=True)
    if len(a) != len(b):
        return f"it has {len(a)} rows, the journal's has {len(b)}"
    try:
        pd.testing.assert_frame_equal(a, b, check_exact=True, check_dtype=False)
    except AssertionError as exc:
        return " ".join(str(exc).split())[:200]
    return None


def verify_run(path: str | Path) -> Finding:
    """Check the run directory ``path``; raises RunError only when it is not a run directory."""
    rd = RunDirectory(path)
    if not rd.path.is_dir():
        raise RunError(f"{rd.path} is not a directory")
    if not rd.exists():
        raise RunError(f"{rd.path} holds no run (no run.json, evaluations.jsonl or checkpoint.pkl)")
    f = Finding()
    try:
        meta = rd.read_meta()
    except RunError as exc:
        f.problems.append(str(exc))
        meta = {}
    spec = meta.get("spec", {})
    problem = spec.get("problem", {})
    if meta:
        f.ok.append(f"run.json: run {meta.get('name')!r}, status {meta.get('status')}, "
                    f"fingerprint {meta.get('fingerprint')}")
    else:
        f.problems.append(f"{rd.run_json} is missing: objectives and fingerprint unknown, tables not compared")
    try:
        contents = rd.journal.read(warn=False)
    except RunError as exc:
        f.problems.append(str(exc))
        return f
    events = [e for e in contents.events if e.get("_event") == "generation"]
    legacy = (f"; the first {contents.legacy_rows} records are in the older format, without line numbers or "
              "checksums" if contents.legacy_rows else "")
    f.ok.append(f"journal: {contents.lines} lines, {len(contents.rows)} evaluation records, "
                f"{len(events)} generation events{legacy}")
    # the tables are written when a generation completes: rows after the last completion are in flight
    settled = events[-1]["_rows"] if events else len(contents.rows)
    if settled < len(contents.rows):
        f.ok.append(f"journal: {len(contents.rows) - settled} records after the last completed generation "
                    "(a generation in flight: the next run finishes it)")
    if contents.torn_line is not None:
        f.problems.append(f"{rd.journal.path}: line {contents.torn_line} was cut short by a crash (it holds no "
                          "record); the next run skips it")
    table = evaluations_table(contents.rows[:settled], STAGES)
    finished = meta.get("status") == "finished"
    tables: dict[str, pd.DataFrame | None] = {}
    for name in ("evaluations", "generations", "result"):
        try:
            tables[name] = rd.tables.read(name)
        except TableError as exc:
            f.problems.append(f"{exc}; the next run rebuilds it from the journal")
            tables[name] = None
            continue
        if tables[name] is None:
            if name == "result" and not finished:
                f.ok.append("result.parquet: not written yet (the run has not finished)")
            else:
                f.problems.append(f"{rd.tables.path(name)} is missing; the next run rebuilds it from the journal")
    rebuilt = {"evaluations": table}
    if problem:
        try:
            rebuilt["generations"] = pd.DataFrame(rebuild_generations(
                contents, objective_columns(problem.get("objectives", [])), spec.get("hv_ref", ()),
                tables["generations"]))
        except (KeyError, TypeError, ValueError) as exc:  # a record without the fields a table needs
            f.problems.append(f"{rd.journal.path}: its records cannot make the generations table "
                              f"({type(exc).__name__}: {exc}); a run refuses them")
    for name, expected in rebuilt.items():
        have = tables[name]
        if have is None:
            continue
        diff = _same(have, expected)
        if diff is None:
            f.ok.append(f"{name}.parquet: {len(have)} rows, identical to the journal's")
        else:
            f.problems.append(f"{name}.parquet differs from the table the journal rebuilds: {diff}")
    res = tables["result"]
    if res is not None and len(res) and "stage" in res:
        have = {row_key(r) for r in contents.rows}
        stray = [k for k in zip(res["stage"], res["generation"], res["index"], strict=True) if k not in have]
        if stray:
            f.problems.append(f"result.parquet holds {len(stray)} designs the journal does not")
        else:
            f.ok.append(f"result.parquet: {len(res)} designs, all in the journal")
    from .run_state import state_findings  # the run's identity, checkpoint, signature and extendability

    state_ok, state_problems = state_findings(rd, meta, contents)
    f.ok += state_ok
    f.problems += state_problems
    if finished:
        for key, have_n in (("evaluations", len(table)), ("generations_done", _generations_done(contents))):
            if meta.get(key) is not None and meta.get(key) != have_n:
                f.problems.append(f"run.json says {key} = {meta.get(key)}, the journal holds {have_n}")
    return f


def _generations_done(contents) -> int:
    return int(max((r["generation"] for r in contents.rows if r["stage"] in POPULATION_STAGES + ("sweep",)),
                   default=0))

"""``python -m latchopt verify DIR``: check a run directory end to end without changing it.

The journal is replayed (checksums, line order, a torn tail) and every table users read is
compared, value for value, with what the journal rebuilds: ``evaluations.parquet``,
``generations.parquet``, ``result.parquet`` (the result the runner makes of the evaluations,
:func:`latchopt.optimize.result.result_table`) and ``result.csv`` (as ``to_csv`` writes that
result: floats exactly as they round-trip). Parquet tables are read with their page
checksums. The run's identity, checkpoint and signature are checked by
:mod:`latchopt.report.run_state`, and run.json's counts against the journal.

Rebuilding the generations table replays every generation's front; :func:`journal_generations`
does it from one frame of the journal, so that ``show`` and ``report`` can afford to verify.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from ..archive.journal import JournalContents
from ..archive.rundir import RunDirectory
from ..archive.tables import TableError, evaluations_table
from ..errors import RunError
from ..optimize.algorithms import POPULATION_STAGES, STAGES
from ..optimize.history import GENERATION_EVENT, apply_generation, generation_row, rebuild_generations, rows_upto
from ..optimize.objectives import objective_columns
from ..optimize.result import result_table

__all__ = ["Finding", "verify_run", "journal_generations"]


@dataclass
class Finding:
    """What ``verify`` found: lines that are fine, and problems."""

    ok: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        return [f"ok       {m}" for m in self.ok] + [f"PROBLEM  {m}" for m in self.problems]


def _same(a: pd.DataFrame, b: pd.DataFrame, ignore: tuple[str, ...] = ()) -> str | None:
    """None when ``a`` (a table on disk) holds exactly the values of ``b`` (what the journal
    rebuilds), else where they first differ."""
    a = a.drop(columns=[c for c in ignore if c in a], errors="ignore").reset_index(drop=True)
    b = b.drop(columns=[c for c in ignore if c in b], errors="ignore").reset_index(drop=True)
    if len(a) != len(b):
        return f"it has {len(a)} rows, the journal's has {len(b)}"
    if list(a.columns) != list(b.columns):
        extra = [str(c) for c in a.columns if c not in b.columns]
        lacks = [str(c) for c in b.columns if c not in a.columns]
        if extra:
            return f"it has a column {extra[0]!r} the journal's lacks"
        if lacks:
            return f"it lacks the column {lacks[0]!r}"
        return "its columns are in another order"
    kinds = [(c, _kind(a[c]), _kind(b[c])) for c in a.columns]
    retyped = [(c, x, y) for c, x, y in kinds if x != y]
    if retyped:  # the same numbers in another type (an int column as floats, booleans as 0/1) is damage too
        c, x, y = retyped[0]
        return f"its column {str(c)!r} holds {x} values, the journal's {y}"
    try:
        pd.testing.assert_frame_equal(a, b, check_exact=True, check_dtype=False)
    except AssertionError as exc:
        return _difference(a, b) or " ".join(str(exc).split())[:200]
    return None


def _kind(column: pd.Series) -> str:
    """What a column holds, as far as readers care: integers, floats, booleans or other values."""
    k = column.dtype.kind
    return {"i": "integer", "u": "integer", "f": "float", "b": "boolean"}.get(k, "other")


def _difference(a: pd.DataFrame, b: pd.DataFrame) -> str:
    """Where two tables of the same shape and columns first differ ("" when no cell does)."""
    for col in a.columns:
        for i, (x, y) in enumerate(zip(a[col].tolist(), b[col].tolist(), strict=True)):
            if not _equal(x, y):
                return f"row {i}, column {col!r}: {repr(x)[:40]}, the journal's {repr(y)[:40]}"
    return ""


def _equal(x, y) -> bool:
    try:
        return bool(x == y) or _missing(x) and _missing(y)
    except (TypeError, ValueError):  # cells that do not compare to one truth value
        return False


def _missing(v) -> bool:
    return v is None or v is pd.NA or isinstance(v, float) and v != v  # NaN: the one float unequal to itself


# ---- the generations table, fast -----------------------------------------------------------------
class _Prefixes:
    """``evaluations_table(rows_upto(rows[:n], stage, generation), STAGES)`` for many ``n``, cut
    from one frame of all the rows instead of a frame built per generation.

    The same rows in the same order with the same values: a row's latest record within the
    prefix wins, and the rows are sorted by stage, generation and index, which are unique once
    each key is kept once. The frame is used only where it cannot differ from a frame of the
    prefix alone: every row holds the columns read from it, ``feasible`` is a bool, every stage
    is known and (``columns`` given) those columns hold numbers. Otherwise (``frame`` None) each
    prefix is built as the runner builds it.
    """

    def __init__(self, rows: list[dict], columns: Sequence[str] | None = None):
        """``columns``: the columns the tables are read for, as arrays (None: all, as frames)."""
        self.rows = rows
        self.frame: pd.DataFrame | None = None
        self.arrays: dict[str, np.ndarray] = {}
        self.stages: dict[str, int] = {}
        keys = ["stage", "generation", "index"]
        needed = list(dict.fromkeys([*keys, "feasible", *(columns or ())]))
        if not rows or not all(c in r for r in rows for c in needed):
            return
        if not all(r["stage"] in STAGES and type(r["feasible"]) is bool for r in rows):
            return
        numbers = [c for c in needed if c not in keys + ["feasible"]]
        if columns is not None and not all(type(r[c]) in (int, float) for r in rows for c in numbers):
            return  # the generations table sums and compares numbers: anything else is read as the runner does
        n = len(rows)
        self.order = np.array([STAGES[r["stage"]] for r in rows])
        self.generation = np.array([r["generation"] for r in rows])
        self.position = np.arange(n)
        # where each row's (stage, generation, index) is journaled next (n: never again): a row is
        # the latest record of its key in the first m rows when that comes at m or later
        self.next = np.full(n, n)
        seen: dict[tuple, int] = {}
        for i in range(n - 1, -1, -1):
            k = (rows[i]["stage"], rows[i]["generation"], rows[i]["index"])
            self.next[i] = seen.get(k, n)
            seen[k] = i
        self.first = np.empty(n, dtype=np.int64)  # where each row's key first appears
        firsts: dict[tuple, int] = {}
        for i, r in enumerate(rows):
            self.first[i] = firsts.setdefault((r["stage"], r["generation"], r["index"]), i)
        # all rows in the table's order: stage, generation, index (and journal position)
        self.sorted = np.lexsort((self.position, np.array([r["index"] for r in rows]), self.generation, self.order))
        self.narrow = columns is not None
        if self.narrow:  # int64 or float64, as pandas makes the columns of such numbers
            self.arrays = {c: np.array([r[c] for r in rows]) for c in needed if c != "stage"}
            self.stages = {name: i for i, name in enumerate(dict.fromkeys(r["stage"] for r in rows))}
            self.arrays["stage"] = np.array([self.stages[r["stage"]] for r in rows])  # compared as numbers
        self.frame = pd.DataFrame(rows) if not self.narrow else pd.DataFrame()

    def select(self, n: int, stage: str | None = None, generation: int = 0) -> np.ndarray:
        """The positions of the rows of that table, in its order."""
        keep = (self.position < n) & (self.next >= n)
        if stage is not None:
            o = STAGES.get(stage, len(STAGES))
            keep &= (self.order < o) | ((self.order == o) & (self.generation <= generation))
        return self.sorted[keep[self.sorted]]

    def table(self, n: int, stage: str | None = None, generation: int = 0) -> pd.DataFrame:
        """The evaluations table of the first ``n`` rows (of those up to (stage, generation));
        of the columns asked for, else exactly the columns that table has, in its order."""
        if self.frame is None or self.narrow:
            prefix = self.rows[:n] if stage is None else rows_upto(self.rows[:n], stage, generation)
            return evaluations_table(prefix, STAGES)
        rows = self.select(n, stage, generation)
        if not len(rows):
            return pd.DataFrame()
        out = self.frame.iloc[rows].reset_index(drop=True)
        # the columns of the latest records, taken in the order their keys first appear
        names: dict[str, None] = {}
        for i in rows[np.argsort(self.first[rows], kind="stable")]:
            names.update(dict.fromkeys(self.rows[i]))
        return out[list(names)]


def journal_generations(contents: JournalContents, obj_cols: Sequence[str], hv_ref: Sequence[float],
                        legacy: pd.DataFrame | None = None) -> list[dict]:
    """What :func:`latchopt.optimize.history.rebuild_generations` returns, from the arrays of one
    frame of the journal: the same generations, in the same order, with the same values."""
    needed = ["simulations", "feasible", *obj_cols] + (["friction_sensitivity"] if len(obj_cols) > 1 else [])
    prefixes = _Prefixes(contents.rows, needed)
    if not prefixes.arrays:
        return rebuild_generations(contents, obj_cols, hv_ref, legacy)
    events = [e for e in contents.events if e.get("_event") == GENERATION_EVENT]
    before = contents.rows[: contents.legacy_rows]
    with_events = {(e["stage"], e["generation"]) for e in events}
    elapsed: dict[tuple, float] = {}
    if legacy is not None and len(legacy):
        records = legacy.to_dict("records")
        elapsed = {(g["stage"], g["generation"]): g.get("elapsed_s", np.nan) for g in records}
        done = [(g["stage"], g["generation"]) for g in records]
    else:
        done = sorted({(r["stage"], r["generation"]) for r in before},
                      key=lambda k: (STAGES.get(k[0], len(STAGES)), k[1]))

    def row(stage: str, generation: int, rows: np.ndarray, elapsed_s: float) -> dict:
        if not len(rows):  # as the runner's table of no rows has it (it has no columns)
            return generation_row(stage, generation, pd.DataFrame(), obj_cols, hv_ref, elapsed_s)
        return _generation_row(stage, generation, prefixes.stages.get(stage, -1),
                               {c: a[rows] for c, a in prefixes.arrays.items()}, obj_cols, hv_ref, elapsed_s)

    gens: list[dict] = []
    for stage, generation in done:
        rows = prefixes.select(len(before), stage, generation)
        if (stage, generation) in with_events or not len(rows):
            continue
        apply_generation(gens, row(stage, generation, rows, float(elapsed.get((stage, generation), np.nan))))
    for e in events:
        rows = prefixes.select(e["_rows"], e["stage"], e["generation"])
        apply_generation(gens, row(e["stage"], e["generation"], rows, float(e.get("elapsed_s", np.nan))))
    return gens


def _generation_row(stage: str, generation: int, code: int, columns: dict[str, np.ndarray], obj_cols: Sequence[str],
                    hv_ref: Sequence[float], elapsed_s: float) -> dict:
    """:func:`latchopt.optimize.history.generation_row` on the columns of the table (the stages
    numbered, ``code`` this one's): the same counts and minima, and the front pymoo's sorting
    finds in the same rows, in the same order (so the same hypervolume, to the bit)."""
    feasible = columns["feasible"].astype(bool)
    cur = (columns["stage"] == code) & (columns["generation"] == generation)
    row = {"stage": stage, "generation": generation, "evaluations": int(cur.sum()),
           "new_simulations": int(np.nansum(columns["simulations"][cur])), "feasible": int(feasible[cur].sum()),
           "feasible_total": int(feasible.sum()), "elapsed_s": elapsed_s}
    if len(obj_cols) > 1:
        F = _front({c: a[feasible] for c, a in columns.items()}, list(obj_cols))
        row["front_size"] = len(F)
        ref = np.array(tuple(hv_ref))
        if len(F) and len(ref):
            from pymoo.indicators.hv import HV

            F = F[np.all(F < ref, axis=1)]
            row["hypervolume"] = float(HV(ref_point=ref)(F)) if len(F) else 0.0
        else:
            row["hypervolume"] = 0.0
    for c in obj_cols:
        values = columns[c][feasible]
        values = values[~np.isnan(values)]  # pandas' min skips NaN
        row[f"best_{c}"] = float(values.min()) if len(values) else np.nan
    return row


def _front(feas: dict[str, np.ndarray], columns: list[str]) -> np.ndarray:
    """The objectives of ``pareto_front`` of the feasible rows ``feas``, row for row."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    if not len(feas["feasible"]):
        return np.empty((0, len(columns)))
    # drop_duplicates: the first of rows equal in these columns, as pandas' hashing has it
    # (0.0 equals -0.0, NaN equals NaN), found on their bytes once those are made one value
    key = np.column_stack([feas[c].astype(float) for c in dict.fromkeys(columns + ["friction_sensitivity"])]) + 0.0
    key[np.isnan(key)] = np.nan
    first = np.unique(np.ascontiguousarray(key).view(np.dtype((np.void, key.itemsize * key.shape[1]))).ravel(),
                      return_index=True)[1]
    unique = np.zeros(len(key), dtype=bool)
    unique[first] = True
    F = np.column_stack([feas[c][unique].astype(float) for c in columns])
    chosen = np.sort(NonDominatedSorting().do(F, only_non_dominated_front=True))
    # sorted by the last objective as pareto_front sorts it: the column's own values, pandas' sort
    order = pd.DataFrame({"v": feas[columns[-1]][unique][chosen]}).sort_values("v").index.to_numpy()
    return F[chosen][order]


# ---- the result ----------------------------------------------------------------------------------
def _result_source(have: pd.DataFrame, table: pd.DataFrame, contents: JournalContents, settled: int, finished: bool,
                   algorithm: str, obj_cols: Sequence[str]) -> tuple[pd.DataFrame, str]:
    """The result the journal rebuilds for ``have`` (result.parquet), and which records it is of.

    A finished run's result is that of its settled records (``table``). A run extended or
    resumed after it finished still holds the result of the session that finished it: that of
    the records up to a generation's completion, tried from the latest back.
    """
    expected = result_table(table, algorithm, obj_cols)
    if finished or _same(have, expected) is None:
        return expected, f"{settled} records"
    ends = sorted({e["_rows"] for e in contents.events if e.get("_event") == GENERATION_EVENT and e["_rows"] < settled}
                  | ({contents.legacy_rows} if 0 < contents.legacy_rows < settled else set()), reverse=True)
    prefixes = _Prefixes(contents.rows) if ends else None
    for n in ends:
        assert prefixes is not None
        earlier = result_table(prefixes.table(n), algorithm, obj_cols)
        if _same(have, earlier) is None:
            return earlier, f"first {n} records (what the session that last finished the run left)"
    return expected, f"{settled} records"


#: read_csv options that read back every float to_csv wrote exactly (pandas 3 always does)
_EXACT_FLOATS: dict = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}


def _csv_difference(path: Path, expected: pd.DataFrame) -> str | None:
    """None when the CSV at ``path`` holds ``expected`` as ``Tables.write`` writes it (the same
    text, or the same values once both are read back with exact floats), else what differs."""
    text = expected.to_csv(index=False)
    try:
        have = path.read_text()
    except UnicodeDecodeError:
        return "it is not text"
    if have == text:
        return None
    try:
        want = pd.read_csv(io.StringIO(text), **_EXACT_FLOATS)
    except ValueError:  # an empty result: only its text can be compared
        return "it is not the journal's (empty) result"
    try:
        got = pd.read_csv(io.StringIO(have), **_EXACT_FLOATS)
    except ValueError as exc:  # pandas' EmptyDataError and ParserError are ValueErrors
        return f"it does not parse ({' '.join(str(exc).split())[:120]})"
    return _same(got, want)


def verify_run(path: str | Path) -> Finding:
    """Check the run directory ``path``; raises RunError only when it is not a run directory."""
    rd = RunDirectory(path)
    if not rd.path.is_dir():
        raise RunError(f"{rd.path} is not a directory")
    if not rd.exists():
        raise RunError(f"{rd.path} holds no run (no run.json, evaluations.jsonl or checkpoint)")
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
    try:
        obj_cols = objective_columns(problem.get("objectives", []))
    except (KeyError, TypeError) as exc:
        f.problems.append(f"{rd.run_json}: its spec names an objective this latchopt does not know ({exc})")
        problem, obj_cols = {}, []
    if problem:
        try:
            rebuilt["generations"] = pd.DataFrame(journal_generations(contents, obj_cols, spec.get("hv_ref", ()),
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
    _check_result(f, rd, tables["result"], table, contents, settled, finished, spec.get("algorithm"), obj_cols,
                  bool(problem))
    from .run_state import state_findings  # the run's identity, checkpoint, signature and extendability

    state_ok, state_problems = state_findings(rd, meta, contents)
    f.ok += state_ok
    f.problems += state_problems
    if finished:
        for key, have_n in (("evaluations", len(table)), ("generations_done", _generations_done(contents))):
            if meta.get(key) is not None and meta.get(key) != have_n:
                f.problems.append(f"run.json says {key} = {meta.get(key)}, the journal holds {have_n}")
    return f


def _check_result(f: Finding, rd: RunDirectory, res: pd.DataFrame | None, table: pd.DataFrame,
                  contents: JournalContents, settled: int, finished: bool, algorithm: str | None,
                  obj_cols: Sequence[str], known: bool) -> None:
    """result.parquet and result.csv against the result the journal rebuilds (``known``: run.json
    says the algorithm and objectives; without them the CSV is compared with result.parquet)."""
    csv = rd.path / "result.csv"
    if res is None:
        if csv.is_file():
            f.problems.append(f"{csv} cannot be checked: result.parquet, which is written with it, is "
                              f"{'unreadable' if rd.tables.path('result').is_file() else 'missing'}")
        return
    expected, source = res, ""
    if known and algorithm:
        try:
            expected, source = _result_source(res, table, contents, settled, finished, algorithm, obj_cols)
        except (KeyError, TypeError, ValueError) as exc:  # records without the columns a result reads
            f.problems.append(f"{rd.journal.path}: its records cannot make the result table "
                              f"({type(exc).__name__}: {exc})")
            return
        diff = _same(res, expected)
        if diff is None:
            f.ok.append(f"result.parquet: {_count(len(res), 'design')}, identical to the result of the journal's "
                        f"{source}")
        else:
            f.problems.append(f"result.parquet differs from the result the journal rebuilds: {diff}")
    if not csv.is_file():
        f.problems.append(f"{csv} is missing (it is written with result.parquet when the run finishes)")
        return
    diff = _csv_difference(csv, expected)
    against = "the journal's result" if source else "result.parquet"
    if diff is None:
        f.ok.append(f"result.csv: {_count(len(expected), 'row')}, identical to {against}")
    else:
        f.problems.append(f"result.csv differs from {against}: {diff}")


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


def _generations_done(contents) -> int:
    return int(max((r["generation"] for r in contents.rows if r["stage"] in POPULATION_STAGES + ("sweep",)),
                   default=0))

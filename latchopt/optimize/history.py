"""The generations table, rebuilt from the journal.

One row per completed generation (or gradient step, or sweep): evaluations, new simulations,
feasible designs, the best value of each objective so far and, for several objectives, the
front size and hypervolume. Each row is computed from the evaluation rows journaled before
that generation's completion event, of that generation and the ones before it, so the table
follows from the journal alone.

Journals written before completion events were recorded hold only evaluation rows (in
unnumbered lines). For those generations the rows up to (stage, generation) are used, and the
elapsed time, which only the old table recorded, is taken from it when it is readable. Rows
of numbered lines without a completion event after them are a generation in flight.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import pandas as pd

from ..archive.journal import JournalContents
from ..archive.tables import evaluations_table
from .algorithms import STAGES
from .front import hypervolume, pareto_front

__all__ = ["generation_row", "apply_generation", "rebuild_generations", "rows_upto", "GENERATION_EVENT"]

GENERATION_EVENT = "generation"


def generation_row(stage: str, generation: int, df: pd.DataFrame, obj_cols: Sequence[str],
                   hv_ref: Sequence[float], elapsed_s: float) -> dict:
    """The generations-table row of (stage, generation), from the evaluations table ``df`` so far."""
    cur = df[(df["stage"] == stage) & (df["generation"] == generation)]
    upto = df[df["feasible"]]
    row = {"stage": stage, "generation": generation, "evaluations": len(cur),
           "new_simulations": int(cur["simulations"].sum()), "feasible": int(cur["feasible"].sum()),
           "feasible_total": int(len(upto)), "elapsed_s": elapsed_s}
    if len(obj_cols) == 1:
        col = obj_cols[0]
        row[f"best_{col}"] = float(upto[col].min()) if len(upto) else math.nan
    else:
        front = pareto_front(df, list(obj_cols))
        row["front_size"] = len(front)
        row["hypervolume"] = hypervolume(front, list(obj_cols), tuple(hv_ref))
        for c in obj_cols:
            row[f"best_{c}"] = float(upto[c].min()) if len(upto) else math.nan
    return row


def apply_generation(gens: list[dict], row: dict) -> None:
    """Add ``row`` to ``gens`` in place, dropping what it supersedes.

    A sweep replaces everything; a generation replaces the same stage's rows from its own
    generation on (a re-run after an interruption, or a gradient stage run again).
    """
    if row["stage"] == "sweep":
        gens[:] = [row]
        return
    gens[:] = [g for g in gens if not (g["stage"] == row["stage"] and g["generation"] >= row["generation"])]
    gens.append(row)


def rows_upto(rows: list[dict], stage: str, generation: int) -> list[dict]:
    """The rows of (stage, generation) and of every generation before it (stages in STAGES order).

    A resumed gradient stage runs again over rows the journal already holds from its later
    steps: those are not part of an earlier step's row.
    """
    order = STAGES.get(stage, len(STAGES))
    return [r for r in rows if (STAGES.get(r["stage"], len(STAGES)), r["generation"]) <= (order, generation)]


def rebuild_generations(contents: JournalContents, obj_cols: Sequence[str], hv_ref: Sequence[float],
                        legacy: pd.DataFrame | None = None) -> list[dict]:
    """The generations table of a journal (see the module docstring); ``legacy`` is the old
    table, used only for generations that have no completion event."""
    events = [e for e in contents.events if e.get("_event") == GENERATION_EVENT]
    # rows of numbered lines belong to a generation only once its completion event is written
    before = contents.rows[: contents.legacy_rows]
    with_events = {(e["stage"], e["generation"]) for e in events}
    elapsed: Mapping[tuple, float] = {}
    if legacy is not None and len(legacy):
        elapsed = {(g["stage"], g["generation"]): g.get("elapsed_s", math.nan) for g in legacy.to_dict("records")}
        done = [(g["stage"], g["generation"]) for g in legacy.to_dict("records")]
    else:
        done = sorted({(r["stage"], r["generation"]) for r in before},
                      key=lambda k: (STAGES.get(k[0], len(STAGES)), k[1]))
    gens: list[dict] = []
    for stage, generation in done:
        if (stage, generation) in with_events:
            continue
        df = evaluations_table(rows_upto(before, stage, generation), STAGES)
        if df.empty:
            continue
        apply_generation(gens, generation_row(stage, generation, df, obj_cols, hv_ref,
                                              float(elapsed.get((stage, generation), math.nan))))
    for e in events:
        df = evaluations_table(rows_upto(contents.rows[: e["_rows"]], e["stage"], e["generation"]), STAGES)
        apply_generation(gens, generation_row(e["stage"], e["generation"], df, obj_cols, hv_ref,
                                              float(e.get("elapsed_s", math.nan))))
    return gens

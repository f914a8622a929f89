"""The text summary of a run directory that ``show`` and ``run`` print."""

from __future__ import annotations

import math

from ..archive.rundir import RunDirectory
from ..optimize.algorithms import POPULATION_STAGES
from ..optimize.objectives import OBJECTIVES, threshold_column, threshold_columns

__all__ = ["run_summary"]


def run_summary(rd: RunDirectory, meta: dict) -> list[str]:
    """Status, progress, best design or front, and the tables of the run in ``rd``."""
    lines = [f"run directory: {rd.path}",
             f"status: {meta.get('status', 'not started')}"
             + (f", started {meta.get('started')}" if meta.get("started") else "")
             + (f", finished {meta.get('finished')}" if meta.get("finished") else "")]
    old_names = [s["renamed_from"] for s in meta.get("sessions") or [] if isinstance(s.get("renamed_from"), str)]
    old_names += [r["from"] for r in meta.get("renames") or []
                  if isinstance(r, dict) and isinstance(r.get("from"), str)]
    old_names = [n for i, n in enumerate(old_names) if n != meta.get("name") and n not in old_names[:i]]
    if old_names:
        lines.append(f"this run was named before: {', '.join(old_names)} (the same archive, moved; run.json "
                     "records when)")
    gens = rd.tables.read_or_none("generations")
    ev = rd.tables.read_or_none("evaluations")
    if gens is not None and len(gens):
        pop = gens[gens["stage"] != "local"]
        loc = gens[gens["stage"] == "local"]
        pattern = meta.get("spec", {}).get("local_method") == "pattern"
        steps = int(loc["generation"].max()) if len(loc) else 0
        what = (f"pattern polls: {steps - 1} after the start (a compass poll of every variable each)" if pattern
                else f"gradient batches: {steps} (an SLSQP point and its finite differences each)")
        lines.append(f"generations done: {int(pop['generation'].max()) if len(pop) else 0}"
                     + (", " + what if len(loc) else "")
                     + (f", evaluations: {len(ev)}" if ev is not None else ""))
        last = gens.iloc[-1]
        if "hypervolume" in gens:
            ref = meta.get("spec", {}).get("hv_ref", [])
            if ref:
                lines.append(f"hypervolume: {last['hypervolume']:.5g}, front size {int(last['front_size'])} (the "
                             f"area of objective space the front dominates up to the reference point {list(ref)};"
                             " it only grows as the front improves)")
            else:
                lines.append(f"hypervolume: not computed (the run spec has no [hypervolume] ref), front size "
                             f"{int(last['front_size'])}")
    res = rd.tables.read_or_none("result")
    if res is not None and len(res):
        spec = meta.get("spec", {})
        problem = spec.get("problem", {})
        variables = problem.get("variables", ["Lf", "Wf", "Hm", "wl", "ll"])
        mus = problem.get("mu", [0.3, 0.6])
        s_col, area_col = OBJECTIVES["friction_sensitivity"].column, OBJECTIVES["footprint"].column
        if spec.get("algorithm") == "sweep":
            cols = list(threshold_columns(res.columns))
            lines.append(f"sweep: {len(res)} designs, thresholds {res[cols].min().min():.2f}-"
                         f"{res[cols].max().max():.2f} g")
        elif len(res) == 1:
            r = res.iloc[0]
            geo = ", ".join(f"{v} {r[v] * 1e6:.4g} um" for v in variables)
            th = ", ".join(f"T({m:g}) {r[threshold_column(m)]:.3f} g" for m in mus)
            s = r.get(s_col, math.nan)
            lines.append(f"best design: {geo}")
            sens = f", S {s:.4g}" if math.isfinite(s) else ""  # one friction coefficient: no S
            lines.append(f"  {th}{sens}, footprint {r[area_col]:.3f} mm^2, feasible {bool(r['feasible'])}")
            for name in problem.get("objectives", []):  # each objective as it declares (objectives.Summary)
                o = OBJECTIVES.get(name)
                line = o.summary.best(o, r, problem) if o is not None else None
                if line is not None:
                    lines.append(line)
        else:
            ranges = []
            for name in problem.get("objectives", ["friction_sensitivity", "footprint"]):
                o = OBJECTIVES.get(name)
                if o is None or o.column not in res:
                    continue
                ranges.append(o.summary.front(o, res[o.column].min(), res[o.column].max()))
            lines.append(f"front: {len(res)} non-dominated feasible designs, " + ", ".join(ranges))
        # archives made before the criterion existed ran the first-stop rule
        lines.append(f"latch criterion: {problem.get('criterion', 'first-stop')}")
        for name in problem.get("objectives", []):
            o = OBJECTIVES.get(name)
            if o is not None and o.summary.note is not None:
                lines.append(o.summary.note(problem))
    from .run_state import machine_changes

    lines += machine_changes(meta)
    parquet = [p.name for p in sorted(rd.path.glob("*.parquet"))]
    csv = [p.name for p in sorted(rd.path.glob("*.csv"))]
    if parquet or csv:
        lines.append("tables: " + ", ".join(parquet + csv) + (" (Parquet: pandas.read_parquet)" if parquet else ""))
    return lines


def generations_done(rd: RunDirectory) -> int:
    """The last completed population generation recorded in the generations table (0 if none)."""
    gens = rd.tables.read_or_none("generations")
    if gens is None or not len(gens):
        return 0
    pop = gens[gens["stage"].isin(POPULATION_STAGES + ("sweep",))]
    return int(pop["generation"].max()) if len(pop) else 0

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
    gens = rd.tables.read("generations")
    ev = rd.tables.read("evaluations")
    if gens is not None and len(gens):
        pop = gens[gens["stage"] != "local"]
        loc = gens[gens["stage"] == "local"]
        lines.append(f"generations done: {int(pop['generation'].max()) if len(pop) else 0}"
                     + (f", gradient steps: {int(loc['generation'].max())}" if len(loc) else "")
                     + (f", evaluations: {len(ev)}" if ev is not None else ""))
        last = gens.iloc[-1]
        if "hypervolume" in gens:
            lines.append(f"hypervolume: {last['hypervolume']:.5g}, front size {int(last['front_size'])}")
    res = rd.tables.read("result")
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
            lines.append(f"  {th}, S {s:.4g}, footprint {r[area_col]:.3f} mm^2, feasible {bool(r['feasible'])}")
        else:
            lines.append(f"front: {len(res)} non-dominated feasible designs, S {res[s_col].min():.4g}"
                         f"-{res[s_col].max():.4g}, footprint {res[area_col].min():.3f}"
                         f"-{res[area_col].max():.3f} mm^2")
    tables = [p.name for p in sorted(rd.path.glob("*.parquet"))] + [p.name for p in sorted(rd.path.glob("*.csv"))]
    if tables:
        lines.append(f"tables: {', '.join(tables)} (pandas.read_parquet)")
    return lines


def generations_done(rd: RunDirectory) -> int:
    """The last completed population generation recorded in the generations table (0 if none)."""
    gens = rd.tables.read("generations")
    if gens is None or not len(gens):
        return 0
    pop = gens[gens["stage"].isin(POPULATION_STAGES + ("sweep",))]
    return int(pop["generation"].max()) if len(pop) else 0

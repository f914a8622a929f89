"""Run a spec to completion in a run directory, resumably.

Order of work per generation: ``algorithm.next()`` (evaluations journaled as they
complete) -> tables rewritten -> checkpoint written atomically. The checkpoint is taken
only after ``next()`` returns (pymoo >= 0.6.2 keeps its Generator on the algorithm, so a
dill of it resumes the identical sequence); a kill at any point loses at most the
generation in flight, and the journal's memo makes its re-run free of new simulations.
"""

from __future__ import annotations

import itertools
import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from .. import __version__
from ..archive.checkpoint import load_checkpoint, save_checkpoint
from ..archive.rundir import RunDirectory, RunError
from ..archive.tables import evaluations_table
from ..model.design import SensorDesign
from .algorithms import ALGORITHMS, POPULATION_STAGES, STAGES, local_search, population_algorithm
from .front import hypervolume, pareto_front
from .objectives import WINDOW_CONSTRAINT_COLUMN, objective_columns
from .parallel import Evaluator, design_key
from .problem import LatchProblem, constraint_vector, objective_vector
from .specs import RunSpec, project_root

__all__ = ["run", "RunSummary", "evaluations_frame"]


@dataclass
class RunSummary:
    status: str
    path: Path
    generations: int
    evaluations: int
    result: pd.DataFrame | None


def _fault_hook() -> Callable[..., None]:
    """Test hook: LATCHOPT_FAULT="point:generation" SIGKILLs this process at that point."""
    spec = os.environ.get("LATCHOPT_FAULT")
    if not spec:
        def noop(point: str, gen: int | None = None) -> None:
            return None

        return noop
    point, _, gen_s = spec.partition(":")
    target = int(gen_s) if gen_s else None
    state = {"gen": None}

    def hook(name, gen=None):
        if gen is not None:
            state["gen"] = gen
        if name == point and (target is None or state["gen"] == target):
            os.kill(os.getpid(), signal.SIGKILL)

    return hook


def _fmt_time(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


def evaluations_frame(rows: list[dict]) -> pd.DataFrame:
    """Journal rows -> the evaluations table (one row per stage, generation, index)."""
    return evaluations_table(rows, STAGES)


class _Run:
    def __init__(self, spec: RunSpec, rd: RunDirectory, progress: Callable[[str], None]):
        self.spec = spec
        self.rd = rd
        self.progress = progress
        self.fault = _fault_hook()
        self.rows = rd.journal.read()
        self.written = {(r["stage"], r["generation"], r["index"]): r for r in self.rows}
        self.obj_cols = objective_columns(spec.problem.objectives)
        self.t_start = time.time()

    # ---- journal ------------------------------------------------------------------------
    def memo(self) -> dict:
        memo = {}
        p = self.spec.problem
        for r in self.rows:
            rec = {k: v for k, v in r.items() if k not in ("stage", "generation", "index", "cached", "xtol_g")}
            memo[design_key([r[v] for v in p.variables], r["xtol_g"])] = rec
        return memo

    def on_record(self, context, index, rec, cached):
        where = (context.get("stage"), context.get("generation"), index)
        old = self.written.get(where)
        p = self.spec.problem
        if cached and old is not None and all(old[v] == rec[v] for v in p.variables):
            return  # replay of a generation interrupted after this row was journaled
        row = {"stage": where[0], "generation": where[1], "index": index,
               "xtol_g": context.get("xtol_g", p.xtol_g), "cached": bool(cached)} | rec
        if cached:
            row = row | {"simulations": 0}
        self.rows.append(row)
        self.written[where] = row
        self.rd.journal.append(row)
        self.fault("after-evaluation")

    def frame(self) -> pd.DataFrame:
        return evaluations_frame(self.rows)

    # ---- checkpoint ---------------------------------------------------------------------
    def load_checkpoint(self):
        loaded = load_checkpoint(self.rd.checkpoint, fingerprint=self.spec.fingerprint(), version=__version__)
        return loaded if loaded is not None else (None, 0)

    def save_checkpoint(self, algorithm, generation):
        save_checkpoint(self.rd.checkpoint, fingerprint=self.spec.fingerprint(), generation=generation,
                        algorithm=algorithm, version=__version__, fault=lambda p: self.fault(p))

    # ---- tables -------------------------------------------------------------------------
    def generation_row(self, stage, generation, df) -> dict:
        cur = df[(df["stage"] == stage) & (df["generation"] == generation)]
        upto = df[df["feasible"]]
        row = {"stage": stage, "generation": generation, "evaluations": len(cur),
               "new_simulations": int(cur["simulations"].sum()), "feasible": int(cur["feasible"].sum()),
               "feasible_total": int(len(upto)), "elapsed_s": time.time() - self.t_start}
        if len(self.obj_cols) == 1:
            col = self.obj_cols[0]
            row[f"best_{col}"] = float(upto[col].min()) if len(upto) else math.nan
        else:
            front = pareto_front(df, self.obj_cols)
            row["front_size"] = len(front)
            row["hypervolume"] = hypervolume(front, self.obj_cols, self.spec.hv_ref)
            for c in self.obj_cols:
                row[f"best_{c}"] = float(upto[c].min()) if len(upto) else math.nan
        return row

    def write_tables(self, gens: list[dict]) -> pd.DataFrame:
        df = self.frame()
        self.rd.tables.write("evaluations", df)
        self.rd.tables.write("generations", pd.DataFrame(gens))
        return df

    def progress_line(self, row: dict, total: int | None) -> str:
        el = time.time() - self.t_start
        done = row["generation"]
        parts = [f"[{self.spec.name}] {row['stage']} {done}" + (f"/{total}" if total else ""),
                 f"evals {row['evaluations']}", f"feasible {row['feasible']} ({row['feasible_total']} total)"]
        for c in self.obj_cols:
            v = row.get(f"best_{c}", math.nan)
            parts.append(f"best {c} {v:.4g}")
        if "hypervolume" in row:
            parts.append(f"HV {row['hypervolume']:.4g} (front {row['front_size']})")
        parts.append(f"elapsed {_fmt_time(el)}")
        if total:
            rate = el / max(done - self.first_gen + 1, 1)
            parts.append(f"ETA {_fmt_time(rate * max(total - done, 0))}")
        return " | ".join(parts)

    # ---- stages -------------------------------------------------------------------------
    def population_stage(self, stage, evaluator, gens):
        from pymoo.termination.max_gen import MaximumGenerationTermination

        spec = self.spec
        problem = LatchProblem(spec.problem, evaluator)
        algorithm, completed = self.load_checkpoint()
        if algorithm is None:
            algorithm = population_algorithm(stage, spec.pop_size)
            # pymoo's n_gen runs one ahead of completed generations: its own termination
            # is set one further and our loop counts generations (== algorithm.next() calls)
            algorithm.setup(problem, termination=MaximumGenerationTermination(spec.generations + 1), seed=spec.seed,
                            verbose=False)
        else:
            algorithm.problem = problem  # the evaluator (pool, journal) is never pickled
            # absolute, not "N more" (minimize() would ignore it on a loaded algorithm)
            algorithm.termination = MaximumGenerationTermination(spec.generations + 1)
            self.progress(f"[{spec.name}] resuming after generation {completed} from {self.rd.checkpoint}")
        self.first_gen = completed + 1
        while completed < spec.generations:
            gen = completed + 1
            evaluator.context = {"stage": stage, "generation": gen, "xtol_g": spec.problem.xtol_g}
            self.fault("generation-start", gen)
            algorithm.next()
            self.fault("after-generation", gen)
            df = self.frame()
            gens[:] = [g for g in gens if not (g["stage"] == stage and g["generation"] >= gen)]
            gens.append(self.generation_row(stage, gen, df))
            self.write_tables(gens)
            self.save_checkpoint(algorithm, gen)
            completed = gen
            self.fault("after-checkpoint", gen)
            self.progress(self.progress_line(gens[-1], spec.generations))
        return algorithm

    def local_stage(self, stage, evaluator, gens):
        spec = self.spec
        p = spec.problem
        col = self.obj_cols[0]
        if spec.local_start:
            start = SensorDesign.named(spec.local_start)
            x0 = [getattr(start, v) for v in p.variables]
            origin = spec.local_start
        else:
            df = self.frame()
            pop = df[df["stage"] == "ga"]
            feas = pop[pop["feasible"]]
            best = feas.loc[feas[col].idxmin()] if len(feas) else pop.loc[pop[WINDOW_CONSTRAINT_COLUMN].idxmin()]
            x0 = [float(best[v]) for v in p.variables]
            origin = f"best {'feasible ' if len(feas) else ''}GA design ({col} {best[col]:.4g})"
        self.progress(f"[{spec.name}] gradient stage (SLSQP, fd step {spec.fd_step:g}, xtol {spec.local_xtol_g:g} g) "
                      f"from {origin}")
        step = {"n": 0}
        self.first_gen = 1

        def batch(X):
            step["n"] += 1
            evaluator.context = {"stage": "local", "generation": step["n"], "xtol_g": spec.local_xtol_g}
            return evaluator(X, xtol_g=spec.local_xtol_g)

        def done_iteration():
            df = self.frame()
            gens[:] = [g for g in gens if not (g["stage"] == "local" and g["generation"] >= step["n"])]
            gens.append(self.generation_row("local", step["n"], df))
            self.write_tables(gens)
            self.progress(self.progress_line(gens[-1], None))

        local_search(batch, lambda r: objective_vector(p, r)[0],
                     lambda r: (constraint_vector(p, r) or [-1.0])[0], x0, p.lower, p.upper, spec.fd_step,
                     spec.local_maxiter, on_iteration=done_iteration)

    def sweep_stage(self, stage, evaluator, gens):
        """Thresholds on a grid of one or two variables, the others at the base design (Section 4.5)."""
        spec = self.spec
        p = spec.problem
        base = p.base_design()
        names = [k for k, _ in spec.sweep]
        grid = list(itertools.product(*[vals for _, vals in spec.sweep]))
        X = np.array([[dict(zip(names, pt, strict=True)).get(v, getattr(base, v)) for v in p.variables] for pt in grid])
        self.first_gen = 1
        evaluator.context = {"stage": "sweep", "generation": 1, "xtol_g": p.xtol_g}
        self.progress(f"[{spec.name}] sweep of {' x '.join(names)}: {len(grid)} designs x {len(p.mu)} friction values")
        evaluator(X)
        gens[:] = [self.generation_row("sweep", 1, self.frame())]
        self.progress(self.progress_line(gens[-1], 1))

    def result(self) -> pd.DataFrame:
        df = self.frame()
        if df.empty:
            return df
        if self.spec.algorithm == "sweep":
            return df
        if len(self.obj_cols) > 1:
            return pareto_front(df, self.obj_cols)
        feas = df[df["feasible"]]
        col = self.obj_cols[0]
        pool = feas if len(feas) else df.sort_values(WINDOW_CONSTRAINT_COLUMN).head(1)
        return pool.sort_values(col).head(1).reset_index(drop=True)


def _generations_done(gens: list[dict]) -> int:
    return int(max((g["generation"] for g in gens if g["stage"] in POPULATION_STAGES + ("sweep",)), default=0))


def run(spec: RunSpec, out: str | Path | None = None, *, fresh: bool = False, progress=print,
        command: str | None = None) -> RunSummary:
    """Run (or resume, or extend) ``spec`` in ``out`` (default ``runs/<name>/``)."""
    out = Path(out) if out is not None else project_root() / "runs" / spec.name
    rd = RunDirectory(out)
    if fresh and rd.path.exists() and any(rd.path.iterdir()):
        rd.acquire()  # refuse to move a directory another process is using
        rd.release()
        moved = rd.move_aside()
        progress(f"[{spec.name}] --fresh: previous results moved to {moved}")
    rd.acquire()
    try:
        meta = rd.read_meta()
        if meta and meta.get("fingerprint") != spec.fingerprint():
            raise RunError(f"{rd.path} holds a run of a different spec (fingerprint {meta.get('fingerprint')} != "
                           f"{spec.fingerprint()}); nothing was changed. Use --fresh to start over (old results are "
                           "moved aside) or --out DIR")
        for stale in rd.path.glob("*.tmp"):  # half-written temp files of a killed process
            stale.unlink()
        r = _Run(spec, rd, progress)
        if rd.journal.is_file() and len(r.rows) != rd.journal.line_count():
            rd.journal.repair(r.rows)
        old = rd.tables.read("generations")
        gens = old.to_dict("records") if old is not None else []
        meta = rd.begin_session(meta, command=command or " ".join(["python -m latchopt"] + sys.argv[1:]),
                                from_generation=_generations_done(gens), name=spec.name,
                                fingerprint=spec.fingerprint(), spec=spec.to_dict(), seed=spec.seed)
        rd.write_meta(meta)
        stages = {"ga": r.population_stage, "nsga2": r.population_stage, "local": r.local_stage,
                  "sweep": r.sweep_stage}
        with Evaluator(spec.problem, spec.n_jobs, spec.backend, spec.scheduler, on_record=r.on_record,
                       memo=r.memo()) as evaluator:
            for stage in ALGORITHMS[spec.algorithm].stages:
                stages[stage](stage, evaluator, gens)
        res = r.result()
        r.write_tables(gens)
        rd.tables.write("result", res, csv=True)
        done, evaluations = _generations_done(gens), len(r.frame())
        rd.end_session("finished", generations_done=done, evaluations=evaluations)
        return RunSummary("finished", rd.path, done, evaluations, res)
    except KeyboardInterrupt:
        rd.end_session("interrupted")
        raise
    except BaseException:
        rd.end_session("failed")
        raise
    finally:
        rd.release()

"""Run a spec to completion in a run directory, resumably.

Order of work per generation: ``algorithm.next()`` (evaluations journaled as they complete)
-> a completion event journaled -> tables rebuilt from the journal -> checkpoint written
atomically and signed. The checkpoint is taken only after ``next()`` returns (pymoo >= 0.6.2
keeps its Generator on the algorithm, so a dill of it resumes the identical sequence); a kill
at any point loses at most the generation in flight, and the journal's memo makes its re-run
free of new simulations.

The checkpoint is only a cache. Without a trusted one (see :mod:`latchopt.archive.checkpoint`)
the search state is rebuilt by replaying the journal: the seeded algorithm is set up afresh
and each completed generation is run again with every design answered from the journal, so
no simulation runs; each replayed design must be the journal's, else the run stops.
"""

from __future__ import annotations

import contextlib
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
from ..archive.checkpoint import checkpoint_trust, load_checkpoint, save_checkpoint
from ..archive.journal import row_key
from ..archive.rundir import RunDirectory, RunError
from ..archive.tables import TableError, evaluations_table
from ..model.design import SensorDesign
from .algorithms import ALGORITHMS, POPULATION_STAGES, STAGES, local_search, pattern_search, population_algorithm
from .front import pareto_front
from .history import GENERATION_EVENT, apply_generation, generation_row, rebuild_generations, rows_upto
from .objectives import WINDOW_CONSTRAINT_COLUMN, objective_columns, threshold_column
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
        self.contents = rd.journal.read(warn=False)  # a torn tail is reported by run()
        self.rows = self.contents.rows
        self.written = {row_key(r): r for r in self.rows}
        self.obj_cols = objective_columns(spec.problem.objectives)
        self.t_start = time.time()
        self.first_gen = 1
        self.checkpoint_state: tuple = (None, 0)  # (algorithm, generation) of a trusted checkpoint

    # ---- journal ------------------------------------------------------------------------
    def check_records(self) -> None:
        """Every journal record holds what this run's tables and memo read (RunError otherwise)."""
        p = self.spec.problem
        numbers = [*p.variables, "xtol_g", "simulations", WINDOW_CONSTRAINT_COLUMN, *self.obj_cols,
                   *(threshold_column(mu) for mu in p.mu)]
        for r in self.rows:
            bad = [k for k in numbers if isinstance(r.get(k), bool) or not isinstance(r.get(k), (int, float))]
            bad += [k for k in ("feasible", "latches") if not isinstance(r.get(k), bool)]
            if bad:
                raise RunError(f"{self.rd.journal.path}: the record of stage {r['stage']}, generation "
                               f"{r['generation']}, index {r['index']} lacks a valid {bad[0]!r}: it is not a record "
                               "of this run. Nothing was changed; restore the journal from a copy")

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
    def load_checkpoint(self, completed: int):
        """(algorithm, generation) of a trusted checkpoint that agrees with the journal, or (None, 0)."""
        loaded = load_checkpoint(self.rd.checkpoint, fingerprint=self.spec.fingerprint(), version=__version__,
                                 journal_generation=completed)
        return loaded if loaded is not None else (None, 0)

    def save_checkpoint(self, algorithm, generation):
        save_checkpoint(self.rd.checkpoint, fingerprint=self.spec.fingerprint(), generation=generation,
                        algorithm=algorithm, version=__version__, fault=lambda p: self.fault(p))

    # ---- tables -------------------------------------------------------------------------
    def finish_generation(self, gens: list[dict], stage: str, generation: int) -> dict:
        """Journal the completion of (stage, generation), then rebuild the tables from the journal."""
        elapsed = time.time() - self.t_start
        self.rd.journal.append_event(GENERATION_EVENT, stage=stage, generation=generation, elapsed_s=elapsed)
        df = evaluations_frame(rows_upto(self.rows, stage, generation))
        row = generation_row(stage, generation, df, self.obj_cols, self.spec.hv_ref, elapsed)
        apply_generation(gens, row)
        self.write_tables(gens)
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
            hv = f"HV {row['hypervolume']:.4g}" if self.spec.hv_ref else "HV n/a (no [hypervolume] ref)"
            parts.append(f"{hv} (front {row['front_size']})")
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
        done = max((g["generation"] for g in gens if g["stage"] == stage), default=0)
        algorithm, completed = self.checkpoint_state
        if algorithm is None:
            algorithm = population_algorithm(stage, spec.pop_size)
            # pymoo's n_gen runs one ahead of completed generations: its own termination
            # is set one further and our loop counts generations (== algorithm.next() calls)
            algorithm.setup(problem, termination=MaximumGenerationTermination(max(spec.generations, done) + 1),
                            seed=spec.seed, verbose=False)
            if done:
                self.replay(algorithm, problem, stage, 0, done)
                completed = done
        else:
            algorithm.problem = problem  # the evaluator (pool, journal) is never pickled
            self.progress(f"[{spec.name}] resuming after generation {completed} from {self.rd.checkpoint}")
            if completed < done:  # killed while writing the checkpoint of a journaled generation
                algorithm.termination = MaximumGenerationTermination(max(spec.generations, done) + 1)
                self.replay(algorithm, problem, stage, completed, done)
                completed = done
        # absolute, not "N more" (minimize() would ignore it on a loaded algorithm)
        algorithm.termination = MaximumGenerationTermination(spec.generations + 1)
        self.first_gen = completed + 1
        while completed < spec.generations:
            gen = completed + 1
            evaluator.context = {"stage": stage, "generation": gen, "xtol_g": spec.problem.xtol_g}
            self.fault("generation-start", gen)
            algorithm.next()
            self.fault("after-generation", gen)
            row = self.finish_generation(gens, stage, gen)
            self.save_checkpoint(algorithm, gen)
            completed = gen
            self.fault("after-checkpoint", gen)
            self.progress(self.progress_line(row, spec.generations))
        return algorithm

    def replay(self, algorithm, problem, stage: str, start: int, generations: int) -> None:
        """Bring the search state from after ``start`` to after ``generations`` by running those
        generations again on the journal's answers."""
        trust = checkpoint_trust(self.rd.checkpoint) if self.rd.checkpoint.is_file() else None
        if start:
            why = f"the checkpoint is of generation {start}"
        else:
            why = f"{trust.reason}; it was not loaded" if trust is not None else "there is no checkpoint"
        self.progress(f"[{self.spec.name}] {why}. Rebuilding the search state from the journal "
                      f"(generations {start + 1}-{generations}, no new simulations)")
        memo = self.memo()
        p = self.spec.problem
        context = {"generation": 0, "offset": 0}

        def answer(X):
            recs = []
            for i, row in enumerate(np.atleast_2d(X)):
                x = [float(v) for v in row]
                where = (stage, context["generation"], context["offset"] + i)
                journaled = self.written.get(where)
                rec = memo.get(design_key(x, p.xtol_g))
                if rec is None or journaled is None or any(journaled[v] != xv for v, xv in zip(p.variables, x,
                                                                                               strict=True)):
                    raise RunError(
                        f"{self.rd.journal.path}: replaying generation {where[1]} with seed {self.spec.seed} does not "
                        f"give the journal's design {where[2]}, so the search state cannot be rebuilt without a "
                        "trusted checkpoint. Nothing was changed. The evaluations are intact: start a new search "
                        "with --out DIR (or --fresh; the old directory is moved aside)")
                recs.append(rec)
            context["offset"] += len(recs)
            return recs

        real = problem.evaluator
        problem.evaluator = answer
        try:
            for gen in range(start + 1, generations + 1):
                context.update(generation=gen, offset=0)
                algorithm.next()
        finally:
            problem.evaluator = real
        if self.rd.checkpoint.is_file() and not start:
            aside = self.rd.set_aside(self.rd.checkpoint, "untrusted")
            self.progress(f"[{self.spec.name}] the untrusted checkpoint was moved to {aside}")
        self.save_checkpoint(algorithm, generations)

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
        if spec.local_method == "pattern":
            self.progress(f"[{spec.name}] pattern stage (compass search, first step {spec.local_step:g}, "
                          f"xtol {spec.local_xtol_g:g} g) from {origin}")
        else:
            self.progress(f"[{spec.name}] gradient stage (SLSQP, fd step {spec.fd_step:g}, "
                          f"xtol {spec.local_xtol_g:g} g) from {origin}")
        step = {"n": 0}
        self.first_gen = 1

        def batch(X):
            step["n"] += 1
            evaluator.context = {"stage": stage, "generation": step["n"], "xtol_g": spec.local_xtol_g}
            return evaluator(X, xtol_g=spec.local_xtol_g)

        def done_iteration():
            self.progress(self.progress_line(self.finish_generation(gens, stage, step["n"]), None))

        def f(r):
            return objective_vector(p, r)[0]

        def g(r):
            return (constraint_vector(p, r) or [-1.0])[0]

        if spec.local_method == "pattern":
            pattern_search(batch, f, g, x0, p.lower, p.upper, spec.local_step, spec.local_maxiter,
                           on_iteration=done_iteration)
        else:
            local_search(batch, f, g, x0, p.lower, p.upper, spec.fd_step, spec.local_maxiter,
                         on_iteration=done_iteration)

    def sweep_stage(self, stage, evaluator, gens):
        """Thresholds on a grid of one or two variables, the others at the base design (Section 4.5)."""
        spec = self.spec
        p = spec.problem
        base = p.base_design()
        names = [k for k, _ in spec.sweep]
        grid = list(itertools.product(*[vals for _, vals in spec.sweep]))
        X = np.array([[dict(zip(names, pt, strict=True)).get(v, getattr(base, v)) for v in p.variables] for pt in grid])
        self.first_gen = 1
        evaluator.context = {"stage": stage, "generation": 1, "xtol_g": p.xtol_g}
        self.progress(f"[{spec.name}] sweep of {' x '.join(names)}: {len(grid)} designs x {len(p.mu)} friction values")
        evaluator(X)
        self.progress(self.progress_line(self.finish_generation(gens, stage, 1), 1))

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


def _check_tables_against_journal(r: "_Run") -> tuple[list[str], pd.DataFrame | None]:
    """Refuse to go on when a table holds evaluations the journal lacks. Changes nothing.

    Returns the names of damaged tables (to be set aside) and the old generations table (for
    the elapsed times of journals without completion events), or None.
    """
    rd = r.rd
    tables: dict[str, pd.DataFrame | None] = {}
    damaged = []
    for name in ("evaluations", "generations", "result"):
        try:
            tables[name] = rd.tables.read(name)
        except TableError:
            damaged.append(name)
            tables[name] = None
    old = tables["evaluations"]
    if old is not None and len(old):
        have = {row_key(x) for x in r.rows}
        missing = [k for k in zip(old["stage"], old["generation"], old["index"], strict=True) if k not in have]
        if missing:
            raise RunError(
                f"{rd.tables.path('evaluations')} holds {len(missing)} evaluations that the journal "
                f"{rd.journal.path} does not (first: stage {missing[0][0]}, generation {missing[0][1]}, index "
                f"{missing[0][2]}): the journal lost lines. Nothing was changed; restore the journal from a copy")
    return damaged, tables["generations"]


@contextlib.contextmanager
def _start(evaluator: Evaluator):
    """Enter ``evaluator``, turning a scheduler that cannot be reached into one RunError line."""
    try:
        entered = evaluator.__enter__()
    except (OSError, TimeoutError) as exc:
        raise RunError(f"--scheduler {evaluator.scheduler}: cannot reach the Dask scheduler ({type(exc).__name__}: "
                       f"{str(exc).splitlines()[0] if str(exc) else 'no answer'}); start it or check the address"
                       ) from None
    try:
        yield entered
    except BaseException:
        if not evaluator.__exit__(*sys.exc_info()):
            raise
    else:
        evaluator.__exit__(None, None, None)


def run(spec: RunSpec, out: str | Path | None = None, *, fresh: bool = False, progress=print,
        command: str | None = None) -> RunSummary:
    """Run (or resume, or extend) ``spec`` in ``out`` (default ``runs/<name>/``)."""
    out = Path(out) if out is not None else project_root() / "runs" / spec.name
    rd = RunDirectory(out)
    rd.check_no_links()
    if out.exists() and not out.is_dir():
        raise RunError(f"{out} is a file, not a run directory; choose another --out")
    if not rd.is_empty() and not rd.exists():
        raise RunError(f"{out} is not empty and holds no run (no run.json, journal or checkpoint); nothing was "
                       "changed. Choose a new or empty directory with --out")
    if fresh and not rd.is_empty():
        if not rd.holds_run(spec.name):
            raise RunError(f"--fresh: {out} does not hold a run named {spec.name!r} (its run.json says otherwise, "
                           "or is missing), so it is not moved; nothing was changed. Use --out DIR")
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
        # every refusal comes before anything on disk changes
        r = _Run(spec, rd, progress)
        r.check_records()
        damaged, legacy = _check_tables_against_journal(r)
        gens = rebuild_generations(r.contents, r.obj_cols, spec.hv_ref, legacy)
        r.checkpoint_state = r.load_checkpoint(_generations_done(gens))
        for name in damaged:
            aside = rd.set_aside(rd.tables.path(name), "damaged")
            progress(f"[{spec.name}] {rd.tables.path(name)} is damaged (unreadable or failing its checksums); "
                     f"moved to {aside}, rebuilding it from the journal")
        for stale in rd.stale_temp_files():  # half-written temp copies of derived files
            stale.unlink()
        torn_copy = rd.journal.prepare_append(r.contents)
        if torn_copy is not None:
            progress(f"[{spec.name}] {rd.journal.path} line {r.contents.torn_line} was cut short by a crash and "
                     f"holds no record; the journal was copied to {torn_copy} and the line is skipped")
        stages = {"ga": r.population_stage, "nsga2": r.population_stage, "local": r.local_stage,
                  "sweep": r.sweep_stage}
        # the workers (or the cluster) first: an unreachable scheduler is refused before run.json changes
        with _start(Evaluator(spec.problem, spec.n_jobs, spec.backend, spec.scheduler, on_record=r.on_record,
                              memo=r.memo())) as evaluator:
            meta = rd.begin_session(meta, command=command or " ".join(["python -m latchopt"] + sys.argv[1:]),
                                    from_generation=_generations_done(gens), name=spec.name,
                                    fingerprint=spec.fingerprint(), spec=spec.to_dict(), seed=spec.seed,
                                    criterion=spec.problem.criterion)
            rd.write_meta(meta)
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
    except BaseException as exc:
        if _interrupted(exc):
            # Ctrl-C or SIGTERM while compiled code ran in this process (n_jobs 1): numba reports
            # the KeyboardInterrupt raised by the signal handler as a SystemError around it
            rd.end_session("interrupted")
            raise KeyboardInterrupt from None
        rd.end_session("failed")
        raise
    finally:
        rd.release()


def _interrupted(exc: BaseException) -> bool:
    """True when ``exc`` is, or was raised while handling, a KeyboardInterrupt."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__  # type: ignore[assignment]
    return False

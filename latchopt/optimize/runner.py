"""Run a spec to completion in a run directory, resumably.

Order of work per generation: ``algorithm.next()`` (evaluations journaled as they complete)
-> the checkpoint written atomically (:mod:`latchopt.archive.checkpoint`, data, never code)
-> the generation's completion event journaled -> tables rebuilt from the journal. A kill at
any point loses at most the generation in flight, and the journal's memo makes its re-run
free of new simulations. A checkpoint written just before a kill whose completion event is
missing is the state after that generation: the event is journaled from it on resume.

Resume is the normal path: a fresh algorithm is set up with the run's seed, and the
checkpoint's population, counters and random state are put in place after checking them
against the journal (:mod:`latchopt.optimize.state`). It works on any machine; on another
CPU the new generations are that machine's (run.json records each session's platform).

Without a checkpoint (runs of older versions) the search state is rebuilt by replaying the
journal: the seeded algorithm runs each completed generation again with every design
answered from the journal, and each replayed design must be the journal's bit for bit. That
holds only on a machine whose floating point reproduces the run's, so replay is a check
(``verify``) and the one-time migration of older archives (``migrate``), not a requirement.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import secrets
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from .. import __version__
from ..archive.checkpoint import (
    CHECKPOINT_NAME,
    Checkpoint,
    CheckpointError,
    check_against_journal,
    read_checkpoint,
    save_checkpoint,
)
from ..archive.journal import CHECKPOINT_EVENT, JournalContents, row_key
from ..archive.rundir import RunDirectory, RunError
from ..archive.signature import check_key, sign
from ..archive.tables import TableError, evaluations_table
from ..model.design import SensorDesign
from .algorithms import ALGORITHMS, POPULATION_STAGES, STAGES, local_search, pattern_search, population_algorithm
from .evaluation import LatchProblem, constraint_vector, objective_vector
from .history import GENERATION_EVENT, apply_generation, generation_row, rebuild_generations, rows_upto
from .objectives import WINDOW_CONSTRAINT_COLUMN, objective_columns, threshold_column
from .parallel import Evaluator, design_key
from .result import result_table
from .seeding import initial_sampling
from .specs import RunSpec, project_root
from .state import capture, restore

__all__ = ["run", "RunSummary", "evaluations_frame", "journal_state", "journal_progress", "check_meta"]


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
        self.run_id = self.contents.run_id or secrets.token_hex(8)
        # (generation born, X) -> journal line of its record: how a checkpoint names its population
        self.lines_of = {(r["generation"], tuple(r.get(v) for v in spec.problem.variables)): line
                         for r, line in zip(self.rows, self.contents.row_lines, strict=True)
                         if r["stage"] in POPULATION_STAGES}
        self.checkpoint: Checkpoint | None = None  # checked against the journal (load_checkpoint)
        self.checkpoint_rows: tuple[list, list] = ([], [])  # its members' F and G, from the journal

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
        line = self.rd.journal.append(row)
        if where[0] in POPULATION_STAGES:
            self.lines_of[(where[1], tuple(row.get(v) for v in p.variables))] = line
        self.fault("after-evaluation")

    def frame(self) -> pd.DataFrame:
        return evaluations_frame(self.rows)

    # ---- checkpoint ---------------------------------------------------------------------
    def load_checkpoint(self, gens: list[dict]) -> None:
        """Read checkpoint.json and check it against the journal (CheckpointError, nothing changed).

        Its members' F and G are the journal's records mapped as the problem maps them; the
        checkpoint's own copies must equal them.
        """
        path = self.rd.checkpoint
        if not (path.exists() or path.is_symlink()):
            return
        ck = read_checkpoint(path)
        p = self.spec.problem
        completed = max((g["generation"] for g in gens if g["stage"] == ck.stage), default=0)
        indices = check_against_journal(ck, self.contents, fingerprint=self.spec.fingerprint(), seed=self.spec.seed,
                                        variables=p.variables, completed=completed)
        F = [objective_vector(p, self.rows[i]) for i in indices]
        G = [constraint_vector(p, self.rows[i]) for i in indices]
        for k, (m, f, g) in enumerate(zip(ck.population, F, G, strict=True)):
            if [float(v) for v in f] != m["F"] or [float(v) for v in g] != m["G"]:
                raise CheckpointError(
                    f"{path}: population member {k} has objectives or constraints that its journal record "
                    f"(line {m['line']}) does not give. Nothing was changed; move the checkpoint aside to resume "
                    "from the journal")
        self.checkpoint, self.checkpoint_rows = ck, (F, G)

    def save_checkpoint(self, algorithm, stage: str, generation: int, elapsed: float) -> str:
        lines, head = self.rd.journal.position()
        ck = capture(algorithm, run_id=self.run_id, fingerprint=self.spec.fingerprint(), seed=self.spec.seed,
                     stage=stage, generation=generation, elapsed_s=elapsed, journal_lines=lines,
                     journal_head=head, lines_of=self.lines_of, version=__version__)
        return save_checkpoint(self.rd.checkpoint, ck, fault=lambda p: self.fault(p))

    # ---- tables -------------------------------------------------------------------------
    def finish_generation(self, gens: list[dict], stage: str, generation: int, elapsed: float | None = None,
                          checkpoint: str | None = None) -> dict:
        """Journal the completion of (stage, generation), with the digest of its ``checkpoint``
        where there is one, then rebuild the tables from the journal."""
        elapsed = time.time() - self.t_start if elapsed is None else elapsed
        extra = {"checkpoint": checkpoint} if checkpoint else {}
        self.rd.journal.append_event(GENERATION_EVENT, stage=stage, generation=generation, elapsed_s=elapsed, **extra)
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
        algorithm = population_algorithm(stage, spec.pop_size, initial_sampling(spec, self.progress))
        # pymoo's n_gen runs one ahead of completed generations: its own termination is set
        # one further and our loop counts generations (== algorithm.next() calls)
        algorithm.setup(problem, termination=MaximumGenerationTermination(max(spec.generations, done) + 1),
                        seed=spec.seed, verbose=False)
        ck = self.checkpoint if self.checkpoint is not None and self.checkpoint.stage == stage else None
        if ck is not None:
            restore(algorithm, ck, *self.checkpoint_rows)
            completed = ck.generation
            self.progress(f"[{spec.name}] resuming after generation {completed} from {self.rd.checkpoint}")
            if completed > done:  # killed after the checkpoint, before the completion event
                self.finish_generation(gens, stage, completed, elapsed=ck.elapsed_s, checkpoint=ck.digest)
        elif done:
            self.replay(algorithm, problem, stage, done)
            completed = done
        else:
            completed = 0
        # absolute, not "N more" (minimize() would ignore it on a loaded algorithm)
        algorithm.termination = MaximumGenerationTermination(spec.generations + 1)
        self.first_gen = completed + 1
        while completed < spec.generations:
            gen = completed + 1
            evaluator.context = {"stage": stage, "generation": gen, "xtol_g": spec.problem.xtol_g}
            self.fault("generation-start", gen)
            algorithm.next()
            self.fault("after-generation", gen)
            elapsed = time.time() - self.t_start
            digest = self.save_checkpoint(algorithm, stage, gen, elapsed)
            self.fault("after-checkpoint", gen)
            row = self.finish_generation(gens, stage, gen, elapsed, checkpoint=digest)
            completed = gen
            self.progress(self.progress_line(row, spec.generations))
        return algorithm

    def replay(self, algorithm, problem, stage: str, generations: int, adopt_ulps: int = 0, save: bool = True) -> dict:
        """Bring the search state to after ``generations`` by running them again on the journal's
        answers (no checkpoint: a run of an older version); RunError if this machine's search
        does not reproduce the journal's designs.

        ``adopt_ulps`` > 0 (``migrate`` only): an offspring of the variation operators that
        differs from the journal's design of the same place by at most that many rounding
        steps in every variable (steps at the scale of the variable's upper bound, where the
        operators compute) is given the journal's bits, so that the population, and with
        it every later generation, is the journal's. Anything further apart (a flipped
        tournament, a different design) still stops the replay. ``save`` False (``verify``):
        nothing is written. Returns what was adopted:
        ``{"designs": n, "max_ulps": u, "generations": [...]}``.
        """
        why = (f"{self.rd.legacy_checkpoint.name} (format 1, a pickle) is never loaded"
               if self.rd.legacy_checkpoint.is_file() else "there is no checkpoint")
        self.progress(f"[{self.spec.name}] {why}. Rebuilding the search state from the journal "
                      f"(generations 1-{generations}, no new simulations)")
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
                        f"give the journal's design {where[2]} on this machine, and there is no {CHECKPOINT_NAME} "
                        "to resume from. Nothing was changed. Migrate the run where it was made (python -m latchopt "
                        "migrate DIR), or start a new search with --out DIR")
                recs.append(rec)
            context["offset"] += len(recs)
            return recs

        adopted: dict = {"designs": 0, "max_ulps": 0, "generations": []}
        if adopt_ulps:
            mate = algorithm.mating.do

            def adopt(*args, **kwargs):
                off = mate(*args, **kwargs)
                for i, ind in enumerate(off):
                    journaled = self.written.get((stage, context["generation"], i))
                    if journaled is None:
                        continue
                    j = np.array([journaled[v] for v in p.variables], dtype=float)
                    if np.array_equal(ind.X, j):
                        continue
                    # rounding steps at the scale of the variable's range, where the operators work
                    ulps = np.abs(ind.X - j) / np.spacing(np.maximum(np.abs(j), np.abs(problem.xu)))
                    if np.all(ulps <= adopt_ulps):
                        ind.X = j
                        adopted["designs"] += 1
                        adopted["max_ulps"] = max(adopted["max_ulps"], float(ulps.max()))
                        if context["generation"] not in adopted["generations"]:
                            adopted["generations"].append(context["generation"])
                return off

            algorithm.mating.do = adopt
        real = problem.evaluator
        problem.evaluator = answer
        try:
            for gen in range(1, generations + 1):
                context.update(generation=gen, offset=0)
                algorithm.next()
        finally:
            problem.evaluator = real
            if adopt_ulps:
                del algorithm.mating.do  # the instance attribute: pymoo's method again
        if save and self.contents.chained:  # a legacy journal is only replayed to check or migrate it
            digest = self.save_checkpoint(algorithm, stage, generations, time.time() - self.t_start)
            self.rd.journal.append_event(CHECKPOINT_EVENT, stage=stage, generation=generations, sha256=digest)
        return adopted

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
        return result_table(self.frame(), self.spec.algorithm, self.obj_cols)


def _provenance(r: "_Run | None") -> dict:
    """run.json's record of the journal's chain head, and its signature (where a key can be used)."""
    if r is None or not r.rd.journal.is_file():
        return {}
    lines, head = r.rd.journal.position()
    if not lines:
        return {}
    out: dict = {"journal": {"lines": lines, "head": head}}
    try:
        out["signature"] = sign(r.run_id, lines, head)
    except RunError:
        pass  # unsigned: the key was checked at the start, so only a key made unusable since
    return out


def journal_progress(contents: JournalContents) -> tuple[int, int]:
    """(generations done, evaluations) as the journal holds them: what run.json may claim.

    A chained journal counts what its completion events settle (rows after the last one are a
    generation in flight); a legacy journal, which has no events for its older part, counts
    its rows.
    """
    counted = POPULATION_STAGES + ("sweep",)
    events = [e for e in contents.events if e.get("_event") == GENERATION_EVENT]
    if contents.chained:
        done = max((e["generation"] for e in events if e["stage"] in counted), default=0)
        rows = contents.rows[: events[-1]["_rows"]] if events else []
    else:
        done = max((r["generation"] for r in contents.rows if r["stage"] in counted), default=0)
        done = max([done] + [e["generation"] for e in events if e["stage"] in counted])
        rows = contents.rows
    return int(done), len({row_key(x) for x in rows})


def journal_state(rd: RunDirectory, meta: dict) -> tuple[int, int]:
    """(generations done, evaluations) of the run in ``rd``, from its journal, after checking
    run.json against it (RunError: the journal is damaged or run.json disagrees)."""
    rd.check_no_links()
    contents = rd.journal.read(warn=False)
    check_meta(rd, meta, contents)
    return journal_progress(contents)


def check_meta(rd: RunDirectory, meta: dict, contents: JournalContents) -> None:
    """run.json against the journal: its run identity and counts are never trusted over it (RunError)."""
    if not meta:
        return
    if meta.get("run_id") and contents.run_id and meta["run_id"] != contents.run_id:
        raise RunError(f"{rd.journal.path} is the journal of run {contents.run_id}, but {rd.run_json} is of run "
                       f"{meta['run_id']}: the journal was swapped for another run's. Nothing was changed; restore "
                       "this run's journal from a copy")
    if meta.get("run_id") and contents.lines and not contents.run_id:
        raise RunError(f"{rd.journal.path} is a legacy journal, but {rd.run_json} names the chained run "
                       f"{meta['run_id']}: the journal was swapped. Nothing was changed; restore it from a copy")
    done, evaluations = journal_progress(contents)
    for key, have in (("generations_done", done), ("evaluations", evaluations)):
        claimed = meta.get(key)
        if isinstance(claimed, int) and claimed > 0 and not contents.lines:
            raise RunError(f"{rd.journal.path} is missing or empty, but {rd.run_json} says {key} = {claimed}: the "
                           "journal lost lines. Nothing was changed; restore the journal from a copy (the tables are "
                           "rebuilt from it, never the reverse)")
        if isinstance(claimed, int) and claimed > have:
            raise RunError(f"{rd.run_json} says {key} = {claimed}, but the journal holds {have}: the journal lost "
                           "lines, or run.json was edited or copied from another run. Nothing was changed; restore "
                           "the one that is wrong from a copy (the journal is the record)")
    recorded = meta.get("journal")
    if recorded is not None and not (isinstance(recorded, dict) and isinstance(recorded.get("lines"), int)
                                     and not isinstance(recorded.get("lines"), bool)
                                     and isinstance(recorded.get("head"), str)):
        raise RunError(f"{rd.run_json}: its journal record {str(recorded)[:60]} is not {{lines, head}}: run.json was "
                       "edited. Nothing was changed; restore it from a copy")
    if isinstance(recorded, dict) and contents.chained:
        if contents.chain.get(recorded["lines"]) != recorded.get("head"):
            raise RunError(f"{rd.run_json} records journal line {recorded['lines']} with chain value "
                           f"{str(recorded.get('head'))[:32]}, which {rd.journal.path} does not have: the journal "
                           "was changed or replaced since. Nothing was changed; restore it from a copy")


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


def _tables_that_disagree(r: "_Run", gens: list[dict], damaged: list[str]) -> list[str]:
    """The evaluations and generations tables on disk that hold other values than the journal
    rebuilds (they are rewritten from it, so they are kept aside first)."""
    events = [e for e in r.contents.events if e.get("_event") == GENERATION_EVENT]
    settled = r.rows[: events[-1]["_rows"]] if events and r.contents.chained else r.rows
    out = []
    for name, expected in (("evaluations", evaluations_frame(settled)), ("generations", pd.DataFrame(gens))):
        have = None if name in damaged else r.rd.tables.read_or_none(name)
        if have is None or (have.empty and expected.empty):
            continue
        try:
            pd.testing.assert_frame_equal(have.reset_index(drop=True), expected.reset_index(drop=True),
                                          check_exact=True, check_dtype=False)
        except AssertionError:
            out.append(name)
    return out


@contextlib.contextmanager
def _start(evaluator: Evaluator):
    """Enter ``evaluator``, turning a scheduler that cannot be reached into one RunError line."""
    try:
        entered = evaluator.__enter__()
    except (OSError, TimeoutError) as exc:
        raise RunError(f"scheduler = {evaluator.scheduler} (the run spec's, or --scheduler): cannot reach the Dask "
                       f"scheduler ({type(exc).__name__}: "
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
                           "or is missing), so it is not moved; nothing was changed. Use --out DIR (or, for an "
                           f"archive moved here from another name, run {spec.name!r} once without --fresh: it "
                           "takes the new name)")
        rd.acquire()  # refuse to move a directory another process is using
        rd.release()
        moved = rd.move_aside()
        progress(f"[{spec.name}] --fresh: previous results moved to {moved}")
    rd.acquire()
    r: _Run | None = None
    try:
        meta = rd.read_meta()
        if meta and meta.get("fingerprint") != spec.fingerprint():
            raise RunError(f"{rd.path} holds a run of a different spec (fingerprint {meta.get('fingerprint')} != "
                           f"{spec.fingerprint()}); nothing was changed. Use --fresh to start over (old results are "
                           "moved aside) or --out DIR")
        # every refusal comes before anything on disk changes
        check_key(create=False)  # a key that exists but is unusable (made on first signature otherwise)
        r = _Run(spec, rd, progress)
        r.check_records()
        if r.contents.run is not None and (r.contents.run.get("fingerprint") != spec.fingerprint()
                                           or r.contents.run.get("seed") != spec.seed):
            raise RunError(f"{rd.journal.path} is the journal of a run of another spec or seed (fingerprint "
                           f"{r.contents.run.get('fingerprint')}, seed {r.contents.run.get('seed')}; this spec: "
                           f"{spec.fingerprint()}, seed {spec.seed}); nothing was changed. Use --out DIR")
        if r.contents.lines:
            if not r.contents.chained:
                raise RunError(f"{rd.journal.path} is a legacy journal (format 1, lines not chained), which is never "
                               "appended to. Nothing was changed. Chain it once, after a full verification, with: "
                               f"python -m latchopt migrate {rd.path}")
        damaged, legacy = _check_tables_against_journal(r)
        gens = rebuild_generations(r.contents, r.obj_cols, spec.hv_ref, legacy)
        check_meta(rd, meta, r.contents)
        r.load_checkpoint(gens)
        for name in damaged:
            aside = rd.set_aside(rd.tables.path(name), "damaged")
            progress(f"[{spec.name}] {rd.tables.path(name)} is damaged (unreadable or failing its checksums); "
                     f"moved to {aside}, rebuilding it from the journal")
        for name in _tables_that_disagree(r, gens, damaged):  # readable, but not what the journal says
            aside = rd.set_aside(rd.tables.path(name), "damaged")
            progress(f"[{spec.name}] {rd.tables.path(name)} differs from the table the journal rebuilds; moved to "
                     f"{aside}, rebuilding it from the journal")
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
            renamed = _renamed_from(meta, spec.name)
            if renamed:
                progress(f"[{spec.name}] {rd.path} held this run under the name {renamed!r} (same spec fingerprint "
                         f"{spec.fingerprint()}); run.json now names it {spec.name!r} and records the rename")
            meta = rd.begin_session(meta, command=command or " ".join(["python -m latchopt"] + sys.argv[1:]),
                                    renamed_from=renamed,
                                    from_generation=_generations_done(gens), name=spec.name,
                                    fingerprint=spec.fingerprint(), spec=spec.to_dict(), seed=spec.seed,
                                    criterion=spec.problem.criterion, run_id=r.run_id)
            rd.write_meta(meta)
            if not r.contents.lines:
                rd.journal.start(run_id=r.run_id, fingerprint=spec.fingerprint(), seed=spec.seed)
            for stage in ALGORITHMS[spec.algorithm].stages:
                stages[stage](stage, evaluator, gens)
        res = r.result()
        r.write_tables(gens)
        rd.tables.write("result", res, csv=True)
        done, evaluations = _generations_done(gens), len(r.frame())
        rd.end_session("finished", generations_done=done, evaluations=evaluations, **_provenance(r))
        return RunSummary("finished", rd.path, done, evaluations, res)
    except KeyboardInterrupt:
        rd.end_session("interrupted", **_provenance(r))
        raise
    except BaseException as exc:
        if _interrupted(exc):
            # Ctrl-C or SIGTERM while compiled code ran in this process (n_jobs 1): numba reports
            # the KeyboardInterrupt raised by the signal handler as a SystemError around it
            rd.end_session("interrupted", **_provenance(r))
            raise KeyboardInterrupt from None
        rd.end_session("failed")
        raise
    finally:
        rd.release()


def _renamed_from(meta: dict, name: str) -> str | None:
    """The name run.json gave this run when it differs from ``name``, else None.

    A run's name is not part of its fingerprint (``RunSpec.name`` is unhashed), so an archive
    moved to a new name (``git mv runs/OLD runs/NEW`` with its spec) resumes as itself; the
    session that first runs it under the new name records the old one.
    """
    old = meta.get("name") if meta else None
    return old if isinstance(old, str) and old != name else None


def _interrupted(exc: BaseException) -> bool:
    """True when ``exc`` is, or was raised while handling, a KeyboardInterrupt."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__  # type: ignore[assignment]
    return False

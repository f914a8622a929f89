"""Run a spec to completion in a run directory, resumably.

Order of work per generation: ``algorithm.next()`` (evaluations journaled as they
complete) -> tables rewritten -> checkpoint written atomically. The checkpoint is taken
only after ``next()`` returns (pymoo >= 0.6.2 keeps its Generator on the algorithm, so a
dill of it resumes the identical sequence); a kill at any point loses at most the
generation in flight, and the journal's memo makes its re-run free of new simulations.
"""

from __future__ import annotations

import datetime as _dt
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

from . import __version__
from .algorithms import local_search, make_algorithm
from .archive import CHECKPOINT_FORMAT, RunDirectory, RunError, atomic_write_bytes, git_commit, package_versions
from .design import SensorDesign
from .evaluation import Evaluator, design_key
from .problems import LatchProblem, constraint_vector, objective_vector
from .specs import RunSpec, project_root

__all__ = ["run", "RunSummary", "evaluations_frame", "pareto_front"]


@dataclass
class RunSummary:
    status: str
    path: Path
    generations: int
    evaluations: int
    result: pd.DataFrame | None


def _fault_hook() -> Callable[[str, int | None], None]:
    """Test hook: LATCHOPT_FAULT="point:generation" SIGKILLs this process at that point."""
    spec = os.environ.get("LATCHOPT_FAULT")
    if not spec:
        return lambda point, gen=None: None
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
    """Journal rows -> one row per (stage, generation, index), last write wins."""
    if not rows:
        return pd.DataFrame()
    latest = {}
    for r in rows:
        latest[(r["stage"], r["generation"], r["index"])] = r
    df = pd.DataFrame(list(latest.values()))
    order = {"ga": 0, "nsga2": 0, "sweep": 0, "local": 1}
    df["_o"] = df["stage"].map(order).fillna(2)
    df = df.sort_values(["_o", "generation", "index"]).drop(columns="_o").reset_index(drop=True)
    return df


def pareto_front(df: pd.DataFrame, columns: list[str]) -> pd.DataFrame:
    """Non-dominated feasible designs (minimisation), one row per distinct design."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    feas = df[df["feasible"]].copy()
    if feas.empty:
        return feas
    feas = feas.drop_duplicates(subset=columns + ["friction_sensitivity"])
    F = feas[columns].to_numpy(float)
    idx = NonDominatedSorting().do(F, only_non_dominated_front=True)
    return feas.iloc[np.sort(idx)].sort_values(columns[-1]).reset_index(drop=True)


def hypervolume(front: pd.DataFrame, columns: list[str], ref: tuple[float, ...]) -> float:
    if front.empty or not ref:
        return 0.0
    from pymoo.indicators.hv import HV

    F = front[columns].to_numpy(float)
    F = F[np.all(F < np.array(ref), axis=1)]
    return float(HV(ref_point=np.array(ref))(F)) if len(F) else 0.0


class _Run:
    def __init__(self, spec: RunSpec, rd: RunDirectory, progress: Callable[[str], None]):
        self.spec = spec
        self.rd = rd
        self.progress = progress
        self.fault = _fault_hook()
        self.rows = rd.read_journal()
        self.written = {(r["stage"], r["generation"], r["index"]): r for r in self.rows}
        self.obj_cols = [{"friction_sensitivity": "friction_sensitivity", "footprint": "footprint_mm2",
                          "threshold_error": "threshold_error_g"}[o] for o in spec.problem.objectives]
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
        self.rd.append(row)
        self.fault("after-evaluation")

    def frame(self) -> pd.DataFrame:
        return evaluations_frame(self.rows)

    # ---- checkpoint ---------------------------------------------------------------------
    def load_checkpoint(self):
        import dill

        if not self.rd.checkpoint.is_file():
            return None, 0
        try:
            payload = dill.loads(self.rd.checkpoint.read_bytes())
            if not isinstance(payload, dict) or "algorithm" not in payload:
                raise ValueError("not a latchopt checkpoint")
        except Exception as exc:  # noqa: BLE001 - any unpickling failure means unusable
            raise RunError(
                f"{self.rd.checkpoint} is corrupt or was written by an incompatible version ({type(exc).__name__}: "
                f"{exc}). Nothing was changed. Run with --fresh to start over (the old directory is moved aside, "
                "not deleted), or --out DIR to run elsewhere.") from None
        if payload.get("format") != CHECKPOINT_FORMAT:
            raise RunError(f"{self.rd.checkpoint} has checkpoint format {payload.get('format')!r}, this latchopt "
                           f"({__version__}) reads format {CHECKPOINT_FORMAT}: use --fresh or --out DIR")
        if payload.get("fingerprint") != self.spec.fingerprint():
            raise RunError(f"{self.rd.checkpoint} belongs to a different spec (fingerprint {payload.get('fingerprint')}"
                           f" != {self.spec.fingerprint()}): use --fresh to start over or --out DIR")
        return payload["algorithm"], int(payload["generation"])

    def save_checkpoint(self, algorithm, generation):
        import dill

        payload = {"format": CHECKPOINT_FORMAT, "latchopt": __version__, "fingerprint": self.spec.fingerprint(),
                   "generation": generation, "algorithm": algorithm}
        atomic_write_bytes(self.rd.checkpoint, dill.dumps(payload), fault=lambda p: self.fault(p))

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
        self.rd.write_table("evaluations", df)
        self.rd.write_table("generations", pd.DataFrame(gens))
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
    def population_stage(self, evaluator, gens):
        from pymoo.termination.max_gen import MaximumGenerationTermination

        spec = self.spec
        stage = "ga" if spec.algorithm in ("ga", "hybrid") else "nsga2"
        problem = LatchProblem(spec.problem, evaluator)
        algorithm, completed = self.load_checkpoint()
        if algorithm is None:
            algorithm = make_algorithm(spec)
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

    def local_stage(self, evaluator, gens):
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
            best = feas.loc[feas[col].idxmin()] if len(feas) else pop.loc[pop["constraint_threshold_window"].idxmin()]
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

    def sweep_stage(self, evaluator, gens):
        """Thresholds on a grid of one or two variables, the others at the base design (Section 4.5)."""
        import itertools

        spec = self.spec
        p = spec.problem
        base = p.base_design()
        names = [k for k, _ in spec.sweep]
        grid = list(itertools.product(*[vals for _, vals in spec.sweep]))
        X = np.array([[dict(zip(names, pt)).get(v, getattr(base, v)) for v in p.variables] for pt in grid])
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
        pool = feas if len(feas) else df.sort_values("constraint_threshold_window").head(1)
        return pool.sort_values(col).head(1).reset_index(drop=True)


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
    r = None
    try:
        meta = rd.read_meta()
        if meta and meta.get("fingerprint") != spec.fingerprint():
            raise RunError(f"{rd.path} holds a run of a different spec (fingerprint {meta.get('fingerprint')} != "
                           f"{spec.fingerprint()}); nothing was changed. Use --fresh to start over (old results are "
                           "moved aside) or --out DIR")
        for stale in rd.path.glob("*.tmp"):  # half-written temp files of a killed process
            stale.unlink()
        r = _Run(spec, rd, progress)
        intact = r.rows
        if rd.journal.is_file() and len(intact) != sum(1 for _ in open(rd.journal)):
            rd.repair_journal(intact)
        now = _dt.datetime.now(_dt.timezone.utc).isoformat()
        meta = meta or {"started": now, "resumed": []}
        if meta.get("status") in ("running", "interrupted", "finished"):
            meta.setdefault("resumed", []).append(now)
        if "sessions" not in meta and meta.get("git_commit"):
            # archives written before sessions were recorded: keep what run.json said last
            meta["sessions"] = [{"started": meta.get("started"), "command": meta.get("command"),
                                 "git_commit": meta.get("git_commit"), "from_generation": None,
                                 "note": "last session before per-session records"}]
        command = command or " ".join(["python -m latchopt"] + sys.argv[1:])
        commit = git_commit(project_root())
        # a run extended or resumed by newer code says which generations which commit made
        meta.setdefault("sessions", []).append({"started": now, "command": command, "git_commit": commit})
        meta.update(name=spec.name, fingerprint=spec.fingerprint(), spec=spec.to_dict(), seed=spec.seed,
                    versions=package_versions(), git_commit=commit, status="running",
                    command=command, pid=os.getpid())
        gens = []
        old = rd.read_table("generations")
        if old is not None:
            gens = old.to_dict("records")
        meta["sessions"][-1]["from_generation"] = int(max((g["generation"] for g in gens if g["stage"] != "local"),
                                                          default=0))
        rd.write_meta(meta)
        with Evaluator(spec.problem, spec.n_jobs, spec.backend, spec.scheduler, on_record=r.on_record,
                       memo=r.memo()) as evaluator:
            if spec.algorithm in ("ga", "nsga2", "hybrid"):
                r.population_stage(evaluator, gens)
            if spec.algorithm in ("hybrid", "gradient"):
                r.local_stage(evaluator, gens)
            if spec.algorithm == "sweep":
                r.sweep_stage(evaluator, gens)
        res = r.result()
        r.write_tables(gens)
        rd.write_table("result", res, csv=True)
        meta.update(status="finished", finished=_dt.datetime.now(_dt.timezone.utc).isoformat(),
                    generations_done=int(max((g["generation"] for g in gens if g["stage"] != "local"), default=0)),
                    evaluations=len(r.frame()))
        rd.write_meta(meta)
        return RunSummary("finished", rd.path, meta["generations_done"], meta["evaluations"], res)
    except KeyboardInterrupt:
        meta = rd.read_meta()
        if meta:
            meta.update(status="interrupted", interrupted=_dt.datetime.now(_dt.timezone.utc).isoformat())
            rd.write_meta(meta)
        raise
    except BaseException:
        meta = rd.read_meta() if rd.run_json.is_file() else {}
        if meta and meta.get("status") == "running" and meta.get("pid") == os.getpid():
            meta.update(status="failed")
            rd.write_meta(meta)
        raise
    finally:
        rd.release()

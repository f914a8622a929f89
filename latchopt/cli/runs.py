"""``run``, ``report``, ``list`` and ``show``: optimisation runs and their archives."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from ..archive.rundir import RunDirectory
from ..errors import LatchoptError
from ..optimize.specs import load_problem, load_run, project_root
from ..report.summary import generations_done, run_summary
from .common import UserError

__all__ = ["add_commands"]


def add_commands(sub) -> None:
    p = sub.add_parser("run", help="run, resume or extend an optimisation (runs/NAME.toml or a spec path)")
    p.add_argument("name", help="run name (runs/NAME.toml) or path to a run spec")
    p.add_argument("--generations", type=int, help="total generations (extends a finished run)")
    p.add_argument("--pop-size", type=int)
    p.add_argument("--seed", type=int)
    p.add_argument("--n-jobs", type=int)
    p.add_argument("--backend", choices=["loky", "dask", "sequential"])
    p.add_argument("--scheduler", help="dask scheduler address, tcp://HOST:PORT (with --backend dask)")
    p.add_argument("--out", help="run directory [runs/NAME/]")
    p.add_argument("--fresh", action="store_true", help="start over; the old directory is moved aside, never deleted")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("report", help="figures and comparison tables of a finished run (PNG/CSV in its directory)")
    p.add_argument("name", help="run name (runs/NAME.toml) or path to a run spec")
    p.add_argument("--out", help="run directory [runs/NAME/]")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("list", help="problems and runs with their status")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("show", help="status, progress, best design or front of a run")
    p.add_argument("name", help="run name or run directory")
    p.set_defaults(func=cmd_show)


def _spec_with_overrides(args):
    spec = load_run(args.name)
    changes = {}
    for field, value in (("generations", args.generations), ("pop_size", args.pop_size), ("seed", args.seed),
                         ("n_jobs", args.n_jobs), ("backend", args.backend), ("scheduler", args.scheduler)):
        if value is not None:
            changes[field] = value
    if args.scheduler and not args.backend:
        changes["backend"] = "dask"
    if changes.get("generations", 1) < 0 or changes.get("pop_size", 2) < 2 or changes.get("n_jobs", 1) < 1:
        raise UserError("need --generations >= 0, --pop-size >= 2 and --n-jobs >= 1")
    return dataclasses.replace(spec, **changes)


def _run_dir(spec, out) -> Path:
    return Path(out) if out else project_root() / "runs" / spec.name


def _print_summary(rd: RunDirectory, meta: dict) -> None:
    print("\n".join(run_summary(rd, meta)))


def cmd_run(args) -> int:
    from ..optimize.runner import run

    spec = _spec_with_overrides(args)
    path = _run_dir(spec, args.out)
    rd = RunDirectory(path)
    meta = rd.read_meta()
    if (not args.fresh and meta.get("status") == "finished" and meta.get("fingerprint") == spec.fingerprint()
            and (spec.algorithm == "gradient" or spec.generations <= meta.get("generations_done", 0))):
        _print_summary(rd, meta)
        print(f"\nThis run is finished. To extend it: python -m latchopt run {args.name} --generations "
              f"{meta.get('generations_done', 0) + 10}\nTo redo it from scratch (old results moved aside): "
              f"python -m latchopt run {args.name} --fresh   or into another directory: --out DIR")
        return 0
    budget = {"sweep": f"{math.prod(len(v) for _, v in spec.sweep)} designs",
              "gradient": f"SLSQP from {spec.local_start}, <= {spec.local_maxiter} iterations"}.get(
        spec.algorithm, f"pop {spec.pop_size}, {spec.generations} generations, seed {spec.seed}")
    print(f"[{spec.name}] {spec.algorithm} on {spec.problem.name}: {budget}, {spec.n_jobs} jobs ({spec.backend})"
          f" -> {path}")
    print(f"[{spec.name}] Ctrl-C stops after saving what is done; run the same command again to resume.")
    try:
        summary = run(spec, path, fresh=args.fresh, progress=lambda s: print(s, flush=True))
    except KeyboardInterrupt:
        print(f"\n[{spec.name}] interrupted: completed generations are saved in {path}; "
              f"run the same command to resume.")
        return 130
    print(f"[{spec.name}] finished: {summary.evaluations} evaluations in {path}")
    _print_summary(rd, rd.read_meta())
    return 0


def cmd_report(args) -> int:
    from ..report.run_report import write_report

    spec = load_run(args.name)
    rd = RunDirectory(_run_dir(spec, args.out))
    meta = rd.read_meta()
    if meta.get("status") != "finished":
        raise UserError(f"{rd.path}: the run is not finished (status {meta.get('status', 'not started')!r}); "
                          f"run python -m latchopt run {args.name} first")
    for p in write_report(spec, rd.path):
        print(f"wrote {p}")
    return 0


def cmd_list(args) -> int:
    root = project_root()
    print("problems:")
    for p in sorted((root / "problems").glob("*.toml")):
        try:
            spec = load_problem(p)
            print(f"  {p.stem:24s} {', '.join(spec.objectives):40s} {spec.description}")
        except LatchoptError as exc:
            print(f"  {p.stem:24s} INVALID: {exc}")
    print("runs:")
    for p in sorted((root / "runs").glob("*.toml")):
        rd = RunDirectory(root / "runs" / p.stem)
        try:
            meta = rd.read_meta()
            status = meta.get("status", "not started")
            if status == "running" and not rd.lock_path.exists():
                status = "interrupted"
            done = meta.get("generations_done")
            run_spec = load_run(str(p))
            print(f"  {p.stem:24s} {run_spec.algorithm:9s} {status:12s} "
                  f"{done if done is not None else generations_done(rd)} generations  ({run_spec.problem.name})")
        except LatchoptError as exc:
            print(f"  {p.stem:24s} INVALID: {exc}")
    return 0


def cmd_show(args) -> int:
    p = Path(args.name)
    if not p.is_dir():
        p = project_root() / "runs" / load_run(args.name).name
    rd = RunDirectory(p)
    meta = rd.read_meta()
    if not meta and not rd.exists():
        print(f"{args.name}: not started ({p} has no results); start it with python -m latchopt run {args.name}")
        return 0
    _print_summary(rd, meta)
    return 0

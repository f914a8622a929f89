"""``run``, ``report``, ``list`` and ``show``: optimisation runs and their archives."""

from __future__ import annotations

import dataclasses
import errno
import math
import os
import signal
import sys
from pathlib import Path

from ..archive.rundir import RunDirectory
from ..errors import LatchoptError
from ..optimize.specs import (
    BACKENDS,
    RunSpec,
    check_run_setting,
    load_problem,
    load_run,
    machine_jobs,
)
from ..paths import shipped_root, spec_roots
from ..report.summary import generations_done, run_summary
from ..units import one_line, show, show_path
from .common import UserError, check_run_dir, run_directory

__all__ = ["add_commands"]


def add_commands(sub) -> None:
    p = sub.add_parser("run", help="run, resume or extend an optimisation (runs/NAME.toml or a spec path)")
    p.add_argument("name", help="run name (runs/NAME.toml) or path to a run spec")
    # numbers are read as text and checked by _spec_with_overrides (one line per bad value)
    p.add_argument("--generations", metavar="N", help="total generations (extends a finished run)")
    p.add_argument("--pop-size", metavar="N")
    p.add_argument("--seed", metavar="N")
    p.add_argument("--n-jobs", metavar="N")
    p.add_argument("--backend", choices=list(BACKENDS))
    p.add_argument("--scheduler", help="dask scheduler address, tcp://HOST:PORT (with --backend dask)")
    p.add_argument("--out", metavar="DIR", help="run directory [runs/NAME/]")
    p.add_argument("--fresh", action="store_true", help="start over; the old directory is moved aside, never deleted")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("report", help="figures and comparison tables of a finished run (PNG/CSV); never overwrites")
    p.add_argument("name", help="run name (runs/NAME.toml), path to a run spec, or run directory")
    p.add_argument("--out", metavar="DIR", help="report directory [the run directory]; a file there with other "
                                                "content is kept and the new one written beside it, dated")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("list", help="problems and runs with their status")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("show", help="status, progress, best design or front of a run")
    p.add_argument("name", help="run name or run directory")
    p.set_defaults(func=cmd_show)


def _spec_with_overrides(args):
    """The run spec with the command line's overrides, every value checked before anything runs."""
    spec = load_run(args.name)
    if args.out is not None:
        check_run_dir("--out", args.out)
    changes = {}
    for field, option in (("generations", "--generations"), ("pop_size", "--pop-size"), ("seed", "--seed"),
                          ("n_jobs", "--n-jobs"), ("backend", "--backend"), ("scheduler", "--scheduler")):
        value = getattr(args, field)
        if value is not None:
            changes[field] = check_run_setting(field, value, name=option, error=UserError)
    if args.scheduler is not None:
        if args.backend not in (None, "dask"):
            raise UserError(f"--scheduler = {show(args.scheduler)} needs --backend dask (got --backend {args.backend})")
        changes["backend"] = "dask"
    return dataclasses.replace(spec, **changes)


def _run_dir(spec, out, name: str, *, write: bool = True) -> Path:
    """``--out``, or the run's directory: see :func:`.common.run_directory`."""
    return Path(out) if out else run_directory(name, spec, write=write)


def _command_line(args, **changes) -> str:
    """The ``run`` command the user gave (with ``changes``), for hints that can be pasted."""
    parts = ["python -m latchopt run", args.name]
    for flag, attr in (("--generations", "generations"), ("--pop-size", "pop_size"), ("--seed", "seed"),
                       ("--n-jobs", "n_jobs"), ("--backend", "backend"), ("--scheduler", "scheduler"),
                       ("--out", "out")):
        value = changes.get(attr, getattr(args, attr, None))
        if value is not None:
            parts += [flag, str(value)]
    return " ".join(parts + (["--fresh"] if changes.get("fresh") else []))


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


def _print_summary(rd: RunDirectory, meta: dict) -> None:
    print("\n".join(run_summary(rd, meta)))


def cmd_run(args) -> int:
    from ..optimize.runner import journal_state, run

    spec = _spec_with_overrides(args)
    path = _run_dir(spec, args.out, args.name)
    rd = RunDirectory(path)
    meta = rd.read_meta()
    # the journal, not run.json, says how far the run is (run.json is checked against it)
    done = journal_state(rd, meta)[0] if meta and meta.get("fingerprint") == spec.fingerprint() else 0
    if (not args.fresh and meta.get("status") == "finished" and meta.get("fingerprint") == spec.fingerprint()
            and (spec.algorithm == "gradient" or spec.generations <= done)):
        if meta.get("name") != spec.name:  # moved to a new name: run.json takes it (no table changes)
            old = meta.get("name")
            rd.acquire()
            try:
                meta = rd.record_rename(name=spec.name, spec=spec.to_dict(), command=_command_line(args))
            finally:
                rd.release()
            print(f"[{spec.name}] {path} held this run under the name {old!r} (same spec fingerprint "
                  f"{spec.fingerprint()}); run.json now names it {spec.name!r} and records the rename")
        _print_summary(rd, meta)
        extend = ("" if spec.algorithm in ("gradient", "sweep") else
                  f"To extend it to {done + 10} generations: {_command_line(args, generations=done + 10)}\n")
        print(f"\nThis run is finished ({done} generations; --generations N only adds generations beyond {done})."
              f"\n{extend}To redo it from scratch (old results moved aside): {_command_line(args, fresh=True)}"
              "   or into another directory: --out DIR")
        return 0
    budget = {"sweep": f"{math.prod(len(v) for _, v in spec.sweep)} designs",
              "gradient": f"SLSQP from {spec.local_start}, <= {spec.local_maxiter} iterations"}.get(
        spec.algorithm, f"pop {spec.pop_size}, {spec.generations} generations, seed {spec.seed}")
    # the workers this machine will run (a spec written for a bigger one is capped when the run starts)
    jobs = spec.n_jobs if spec.backend != "loky" else min(spec.n_jobs, machine_jobs()[0])
    print(f"[{spec.name}] {spec.algorithm} on {spec.problem.name}: {budget}, {_count(jobs, 'job')} "
          f"({spec.backend}) -> {path}")
    print(f"[{spec.name}] Ctrl-C stops after saving what is done; run the same command again to resume.")
    got: dict[str, int] = {}
    restore = _stop_on_sigterm(got)
    try:
        summary = run(spec, path, fresh=args.fresh, progress=lambda s: print(s, flush=True))
    except KeyboardInterrupt:
        print(f"\n[{spec.name}] interrupted{' by SIGTERM' if got else ''}: completed generations are saved in "
              f"{path}; run the same command to resume.", flush=True)
        return 128 + got.get("signal", signal.SIGINT)
    except OSError as exc:  # a full disk, a read-only or vanished directory, ...
        print(f"error: {_io_error(exc, path)}", file=sys.stderr)
        return 2
    finally:
        restore()
    print(f"[{spec.name}] finished: {summary.evaluations} evaluations in {path}")
    _print_summary(rd, rd.read_meta())
    return 0


def _stop_on_sigterm(got: dict):
    """Make SIGTERM stop the run as Ctrl-C does (status "interrupted", workers ended); a second
    SIGTERM ends the process at once. Returns the function that puts the old handler back."""

    def handler(signum, frame):
        got["signal"] = signum
        signal.signal(signum, signal.SIG_DFL)
        raise KeyboardInterrupt

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        return lambda: None
    return lambda: signal.signal(signal.SIGTERM, old)


def _io_error(exc: OSError, path: Path) -> str:
    """One line for an OSError that stopped a run in ``path``."""
    where = exc.filename or path
    if exc.errno in (errno.ENOSPC, errno.EDQUOT) or "no space left on device" in str(exc).lower():
        what, fix = "no space left on device", "free space"
    else:
        what = (exc.strerror or str(exc) or type(exc).__name__).rstrip(".")
        what, fix = what[:1].lower() + what[1:], "fix that"
    return (f"{where}: {what}; the run stopped and nothing already journaled is lost; {fix} and run the same "
            "command to resume")


def _status(rd: RunDirectory, meta: dict) -> str:
    """run.json's status, except that a "running" run whose process is gone is "interrupted"."""
    status = meta.get("status", "not started")
    if status != "running":
        return status
    owner = rd.owner()
    if rd.is_live():
        pid = owner.get("pid") if owner else None
        return f"running (process {pid})" if pid else status
    pid = meta.get("pid") or (owner or {}).get("pid")
    return f"interrupted (the process {pid} is gone)" if pid else "interrupted (its process is gone)"


def cmd_report(args) -> int:
    from ..report.run_report import recorded_spec, write_report

    out = check_run_dir("--out", args.out) if args.out is not None else None
    given: RunSpec | None
    if args.name and not Path(args.name).is_dir() and out is not None and RunDirectory(out).exists():
        # report SPEC --out DIR names the run as run SPEC --out DIR made it; the report goes into it
        path, given, out = out, load_run(args.name), None
    else:
        path, given = archived_run(args.name)
    rd = RunDirectory(path)
    meta = rd.read_meta()
    if meta.get("status") != "finished":
        how = (f"run python -m latchopt run {args.name} first" if given is not None else
               f"finish it first ({meta['command']})" if meta.get("command") else "finish it first")
        raise UserError(f"{rd.path}: the run is not finished (status {meta.get('status', 'not started')!r}); {how}")
    if out is not None and RunDirectory(out).exists() and out.resolve() != rd.path.resolve():
        raise UserError(f"--out {one_line(str(out))} holds another run; a report is not written into another run's "
                        "directory: choose a new or empty directory")
    if given is not None and given.fingerprint() != meta.get("fingerprint"):
        raise UserError(f"{args.name} is not the spec {rd.path} ran (fingerprint {given.fingerprint()}, run.json "
                        f"{meta.get('fingerprint')}): report the directory itself, python -m latchopt report "
                        f"{rd.path}, with the spec it recorded")
    spec = recorded_spec(meta, rd.run_json, given)
    _warn_unless_verified(rd)
    command = " ".join(["python -m latchopt report", args.name] + (["--out", args.out] if args.out else []))
    write_report(spec, rd.path, out, say=print, command=command)
    return 0


def cmd_list(args) -> int:
    """The problems and runs a bare name finds, by folder along the spec search path (the
    user's folder first, then the shipped specs); a name an earlier folder has is shadowed."""
    roots = spec_roots()
    for kind, folder in (("problems", "problems"), ("runs", "runs")):
        seen: set[str] = set()
        listed: set[Path] = set()
        for root in roots:
            where = root / folder
            origin = "shipped" if root.resolve() == shipped_root().resolve() else "here"
            if where.resolve() in listed:  # a link to a folder already listed (e.g. to the shipped runs)
                print(f"{kind} ({origin}, {one_line(str(where))}): the folder listed above")
                continue
            listed.add(where.resolve())
            if os.path.lexists(where) and not where.is_dir():
                print(f"{kind} ({origin}, {one_line(str(where))}): not a folder")
                continue
            files = sorted(where.glob("*.toml")) if where.is_dir() else []
            print(f"{kind} ({origin}, {one_line(str(where))}):" + ("" if files else " none"))
            for p in files:
                shadowed = "  [shadowed by the one above]" if p.stem in seen else ""
                seen.add(p.stem)
                print(_list_line(kind, p) + shadowed)
    return 0


def _list_line(kind: str, p: Path) -> str:
    try:
        if kind == "problems":
            spec = load_problem(p)
            return f"  {p.stem:24s} {', '.join(spec.objectives):40s} {spec.description}"
        rd = RunDirectory(p.parent / p.stem)
        meta = rd.read_meta()
        status = _status(rd, meta)
        done = meta.get("generations_done")
        run_spec = load_run(str(p))
        return (f"  {p.stem:24s} {run_spec.algorithm:9s} {status:12s} "
                f"{_count(done if done is not None else generations_done(rd), 'generation')}  "
                f"({run_spec.problem.name})")
    except LatchoptError as exc:
        return f"  {p.stem:24s} INVALID: {exc}"


def archived_run(name: str) -> tuple[Path, RunSpec | None]:
    """The run directory ``show`` and ``report`` read, and the run spec ``name`` names (None
    when it names the directory).

    A directory is taken as it is, and must hold a run (run.json, a journal or a checkpoint;
    a lock: a run that is starting). Otherwise ``name`` is a run name or spec, whose directory
    is the one ``run`` uses, ``runs/NAME/`` beside the spec; it may not exist yet.
    """
    if not name or "\x00" in name:
        raise UserError(f"{show_path(name)} is neither a run name nor a run directory")
    path = Path(name)
    if path.is_dir():
        rd = RunDirectory(path)
        if not (rd.exists() or rd.lock_path.is_file()):
            raise UserError(f"{one_line(str(path))} is not a run directory (it holds no run.json, evaluations.jsonl "
                            "or checkpoint); give a run name or the directory a run wrote")
        return path, None
    spec = load_run(name)
    return _run_dir(spec, None, name, write=False), spec


def _warn_unless_verified(rd: RunDirectory) -> None:
    """One line on stderr when ``verify`` would find a problem in ``rd`` (not while a process runs
    the directory: its tables and journal are being written)."""
    from ..report.verify import verify_run

    if rd.is_live():
        return
    try:
        problems = verify_run(rd.path).problems
    except (LatchoptError, OSError) as exc:  # a file verify cannot read: show has shown what it could
        problems = [str(exc)]
    if problems:
        print(f"warning: {rd.path} does not verify: {one_line(problems[0])}; run python -m latchopt verify "
              f"{rd.path}", file=sys.stderr)


def cmd_show(args) -> int:
    p, _ = archived_run(args.name)
    rd = RunDirectory(p)
    meta = rd.read_meta()
    if not meta and not rd.exists():
        print(f"{args.name}: not started ({p} has no results); start it with python -m latchopt run {args.name}")
        return 0
    _print_summary(rd, {**meta, "status": _status(rd, meta)} if meta else meta)
    sys.stdout.flush()
    _warn_unless_verified(rd)
    return 0

"""CLI commands of the optimisation layer: ``run``, ``list``, ``show``."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from .archive import RunDirectory, RunError
from .specs import SpecError, load_problem, load_run, project_root


def _user_error(exc):
    from .cli import UserError

    return UserError(str(exc))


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
    try:
        spec = load_run(args.name)
    except SpecError as exc:
        raise _user_error(exc) from None
    changes = {}
    for field, value in (("generations", args.generations), ("pop_size", args.pop_size), ("seed", args.seed),
                         ("n_jobs", args.n_jobs), ("backend", args.backend), ("scheduler", args.scheduler)):
        if value is not None:
            changes[field] = value
    if args.scheduler and not args.backend:
        changes["backend"] = "dask"
    if changes.get("generations", 1) < 0 or changes.get("pop_size", 2) < 2 or changes.get("n_jobs", 1) < 1:
        raise _user_error("need --generations >= 0, --pop-size >= 2 and --n-jobs >= 1")
    return dataclasses.replace(spec, **changes)


def _run_dir(spec, out) -> Path:
    return Path(out) if out else project_root() / "runs" / spec.name


def cmd_run(args) -> int:
    from .runner import run

    spec = _spec_with_overrides(args)
    path = _run_dir(spec, args.out)
    rd = RunDirectory(path)
    try:
        meta = rd.read_meta()
    except RunError as exc:
        raise _user_error(exc) from None
    if (not args.fresh and meta.get("status") == "finished" and meta.get("fingerprint") == spec.fingerprint()
            and (spec.algorithm == "gradient" or spec.generations <= meta.get("generations_done", 0))):
        _show(rd, meta)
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
    except (RunError, SpecError) as exc:
        raise _user_error(exc) from None
    except KeyboardInterrupt:
        print(f"\n[{spec.name}] interrupted: completed generations are saved in {path}; "
              f"run the same command to resume.")
        return 130
    print(f"[{spec.name}] finished: {summary.evaluations} evaluations in {path}")
    _show(rd, rd.read_meta())
    return 0


def cmd_report(args) -> int:
    from .report import write_report

    try:
        spec = load_run(args.name)
    except SpecError as exc:
        raise _user_error(exc) from None
    rd = RunDirectory(_run_dir(spec, args.out))
    meta = rd.read_meta()
    if meta.get("status") != "finished":
        raise _user_error(f"{rd.path}: the run is not finished (status {meta.get('status', 'not started')!r}); "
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
        except SpecError as exc:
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
            gens = rd.read_table("generations")
            ngen = int(gens["generation"].max()) if gens is not None and len(gens) else 0
            spec = load_run(str(p))
            print(f"  {p.stem:24s} {spec.algorithm:9s} {status:12s} {done if done is not None else ngen} generations"
                  f"  ({spec.problem.name})")
        except (SpecError, RunError) as exc:
            print(f"  {p.stem:24s} INVALID: {exc}")
    return 0


def _show(rd: RunDirectory, meta: dict) -> None:
    print(f"run directory: {rd.path}")
    print(f"status: {meta.get('status', 'not started')}"
          + (f", started {meta.get('started')}" if meta.get("started") else "")
          + (f", finished {meta.get('finished')}" if meta.get("finished") else ""))
    gens = rd.read_table("generations")
    ev = rd.read_table("evaluations")
    if gens is not None and len(gens):
        pop = gens[gens["stage"] != "local"]
        loc = gens[gens["stage"] == "local"]
        print(f"generations done: {int(pop['generation'].max()) if len(pop) else 0}"
              + (f", gradient steps: {int(loc['generation'].max())}" if len(loc) else "")
              + (f", evaluations: {len(ev)}" if ev is not None else ""))
        last = gens.iloc[-1]
        if "hypervolume" in gens:
            print(f"hypervolume: {last['hypervolume']:.5g}, front size {int(last['front_size'])}")
    res = rd.read_table("result")
    if res is not None and len(res):
        spec = meta.get("spec", {}).get("problem", {})
        variables = spec.get("variables", ["Lf", "Wf", "Hm", "wl", "ll"])
        mus = spec.get("mu", [0.3, 0.6])
        if meta.get("spec", {}).get("algorithm") == "sweep":
            cols = [c for c in res.columns if c.startswith("threshold_g_mu")]
            print(f"sweep: {len(res)} designs, thresholds {res[cols].min().min():.2f}-{res[cols].max().max():.2f} g")
        elif len(res) == 1:
            r = res.iloc[0]
            geo = ", ".join(f"{v} {r[v] * 1e6:.4g} um" for v in variables)
            th = ", ".join(f"T({m:g}) {r[f'threshold_g_mu{m:g}']:.3f} g" for m in mus)
            s = r.get("friction_sensitivity", math.nan)
            print(f"best design: {geo}\n  {th}, S {s:.4g}, footprint {r['footprint_mm2']:.3f} mm^2, "
                  f"feasible {bool(r['feasible'])}")
        else:
            print(f"front: {len(res)} non-dominated feasible designs, S {res['friction_sensitivity'].min():.4g}"
                  f"-{res['friction_sensitivity'].max():.4g}, footprint {res['footprint_mm2'].min():.3f}"
                  f"-{res['footprint_mm2'].max():.3f} mm^2")
    tables = [p.name for p in sorted(rd.path.glob("*.parquet"))] + [p.name for p in sorted(rd.path.glob("*.csv"))]
    if tables:
        print(f"tables: {', '.join(tables)} (pandas.read_parquet)")


def cmd_show(args) -> int:
    p = Path(args.name)
    if not p.is_dir():
        try:
            spec = load_run(args.name)
        except SpecError as exc:
            raise _user_error(exc) from None
        p = project_root() / "runs" / spec.name
    rd = RunDirectory(p)
    try:
        meta = rd.read_meta()
    except RunError as exc:
        raise _user_error(exc) from None
    if not meta and not rd.exists():
        print(f"{args.name}: not started ({p} has no results); start it with python -m latchopt run {args.name}")
        return 0
    _show(rd, meta)
    return 0

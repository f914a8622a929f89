"""One generation of the bias-robust problem against its plain full-criterion twin (issue 21, item 3).

    python benchmarks/bench_robust_generation.py [--designs 60] [--rounds 2] [--method margin|matched]
        [--generation 1] [--skip]

The designs are an archived generation of runs/nsga2-robust (``--generation``, 1 by default; its
problem: S, |dT/db|/T and footprint at a 1 um etch bias, criterion full). Each is evaluated, in
this process on one core, by

* robust: ``evaluate_design`` of problems/robust-bias-friction-footprint.toml: T(0.3), T(0.6)
  and the two thresholds of the bias difference (4 thresholds);
* plain: the same spec with the objectives friction_sensitivity and footprint only (T(0.3),
  T(0.6)): the twin the issue compares a generation with.

Both use the same threshold search (``--method``); ``--skip`` sets [search]
skip_infeasible_objectives = true in both (the plain twin has nothing to skip), so a design
already >= 1 outside the window does not search its bias difference. Prints the best and median over
``--rounds`` of the summed evaluation time of the generation, and the ratio; the issue's
target is a robust generation at <= 1.5 x the plain one. One core, numba compiled.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import pandas as pd  # noqa: E402

from latchopt.optimize.evaluation import evaluate_design  # noqa: E402
from latchopt.optimize.specs import load_problem  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TARGET = 1.5


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=60)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--method", choices=("margin", "matched"), default="matched")
    ap.add_argument("--generation", type=int, default=1, help="the archived generation whose designs are timed")
    ap.add_argument("--skip", action="store_true", help="[search] skip_infeasible_objectives = true")
    args = ap.parse_args(argv)
    robust = load_problem(ROOT / "problems" / "robust-bias-friction-footprint.toml")
    robust = dataclasses.replace(robust, search_method=args.method, skip_infeasible_objectives=args.skip)
    plain = dataclasses.replace(robust, objectives=("friction_sensitivity", "footprint"))
    ev = pd.read_parquet(ROOT / "runs" / "nsga2-robust" / "evaluations.parquet")
    chosen = ev[ev.generation == args.generation].head(args.designs)
    if chosen.empty:
        ap.error(f"runs/nsga2-robust has no generation {args.generation}")
    xs = [tuple(float(row[v]) for v in robust.variables) for _, row in chosen.iterrows()]
    evaluate_design(plain, xs[0])  # compile outside the clock
    times: dict[str, list[float]] = {"plain": [], "robust": []}
    sims: dict[str, int] = {}
    for _ in range(args.rounds):
        for name, spec in (("plain", plain), ("robust", robust)):
            t0 = time.perf_counter()
            recs = [evaluate_design(spec, x) for x in xs]
            times[name].append(time.perf_counter() - t0)
            sims[name] = sum(r["simulations"] for r in recs)
            feasible = sum(r["feasible"] for r in recs)
            skipped = sum("skipped" in r for r in recs)
    print(f"{len(xs)} designs of runs/nsga2-robust generation {args.generation} ({feasible} feasible), search "
          f"{args.method}, skip_infeasible_objectives {str(args.skip).lower()} ({skipped} skipped), one core")
    for name in ("plain", "robust"):
        t = times[name]
        print(f"  {name:6s}: best {min(t):7.2f} s, median {statistics.median(t):7.2f} s, {sims[name]} simulations")
    best = min(times["robust"]) / min(times["plain"])
    median = statistics.median(times["robust"]) / statistics.median(times["plain"])
    print(f"  ratio robust / plain: best {best:.2f}, median {median:.2f} (target <= {TARGET:g}); simulations "
          f"{sims['robust'] / sims['plain']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

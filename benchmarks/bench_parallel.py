"""One generation of 100 designs: 1 vs 2 loky workers, and loky vs a Dask LocalCluster.

    python benchmarks/bench_parallel.py [--designs 100]

Designs are a uniform sample of the Table 4.3 box (the first GA/NSGA-II generation, the
most expensive one: random designs include stiff latches that rattle for a long time).
Each configuration starts a fresh pool and evaluates the same designs (no memo sharing).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from latchopt.optimize.parallel import Evaluator
from latchopt.optimize.specs import load_problem

ROOT = Path(__file__).resolve().parent.parent


def timed(spec, X, **kw):
    with Evaluator(spec, **kw) as ev:
        ev(X[:2])  # start the workers and load the compiled kernel
        ev.memo.clear()
        t0 = time.perf_counter()
        ev(X)
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--designs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    spec = load_problem(ROOT / "problems" / "footprint-friction.toml")
    lo, hi = np.array(spec.lower), np.array(spec.upper)
    X = lo + np.random.default_rng(args.seed).random((args.designs, len(lo))) * (hi - lo)
    t1 = timed(spec, X, n_jobs=1, backend="sequential")
    t2 = timed(spec, X, n_jobs=2, backend="loky")
    td = timed(spec, X, n_jobs=2, backend="dask")
    print(f"{args.designs} designs (2 thresholds each), {os.cpu_count()} cores")
    print(f"  1 worker:            {t1:7.1f} s")
    print(f"  2 loky workers:      {t2:7.1f} s   speedup {t1 / t2:.2f}x")
    print(f"  Dask LocalCluster 2: {td:7.1f} s   loky/dask throughput ratio {td / t2:.2f}")
    print(f"  time per generation of {args.designs} (2 loky workers): {t2:.1f} s (thesis: 12 h on 8 cores)")


if __name__ == "__main__":
    main()

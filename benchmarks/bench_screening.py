"""How far the cheap 1DOF "full" fidelity is from the 2DOF thresholds an optimisation visits,
and what a screening by it would discard (issue 21, item 2).

    python benchmarks/bench_screening.py [--run nsga2-footprint] [--sample 400] [--seed 1] [--dir DIR]

Reads the run's journal table (evaluations.parquet: every 2DOF "full" evaluation NSGA-II made)
and its final front (result.parquet). For a random sample of the evaluations that latch below
search.max_g, and for every front design, computes the 1DOF "full" thresholds T1 at both mu
(``latch_threshold(model="1dof-single", criterion="full")``, 0.001 g) and prints the
distribution of T1 / T2 - 1. Then the screening: a design is discarded when even the most
favourable T2 the bound allows, T1 x [1 + lo, 1 + hi] (the box's bound, BOUND below), misses the
window |T(mu1) - target| <= window. It prints the share of sampled evaluations it would discard
(the 2DOF evaluations saved), how many of those were feasible in 2DOF (screening errors), and
the share of front designs it would have discarded. Nothing is written.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from latchopt import latch_threshold
from latchopt.optimize.specs import load_run

ROOT = Path(__file__).resolve().parents[1]
#: T2 / T1 - 1 over the 40-design box sample at mu 0.3 and 0.6 (docs/criterion.md): -4e-5 to 3.1e-3,
#: widened by half
BOUND = (-1e-4, 4.7e-3)


def cheap(design, mu, max_g):
    r = latch_threshold(design, mu, model="1dof-single", criterion="full", xtol_g=1e-3, max_g=max_g)
    return r.threshold_g


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default="nsga2-footprint")
    ap.add_argument("--sample", type=int, default=400)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--dir", help="the run directory under runs/ [the run's name]")
    args = ap.parse_args()
    spec = load_run(args.run)
    prob = spec.problem
    base = prob.base_design()
    variables = list(prob.variables)
    mu1, mu2 = prob.mu[0], prob.mu[1]
    col1, col2 = f"threshold_g_mu{mu1:g}", f"threshold_g_mu{mu2:g}"
    runs = ROOT / "runs" / (args.dir or args.run)
    ev = pd.read_parquet(runs / "evaluations.parquet")
    front = pd.read_parquet(runs / "result.parquet")
    ev = ev[ev.latches & (ev[col1] < prob.max_g) & (ev[col2] < prob.max_g)].drop_duplicates(variables)
    sample = ev.sample(min(args.sample, len(ev)), random_state=args.seed)
    t0 = time.perf_counter()
    rel, discarded, wrong = [], 0, 0
    for _, row in sample.iterrows():
        d = base.replace(**{v: float(row[v]) for v in variables})
        t1 = [cheap(d, mu, prob.max_g) for mu in (mu1, mu2)]
        rel += [t2 / t - 1 for t, t2 in zip(t1, (row[col1], row[col2]), strict=True) if math.isfinite(t)]
        lo, hi = t1[0] * (1 + BOUND[0]), t1[0] * (1 + BOUND[1])
        if hi < prob.target_g - prob.window_g or lo > prob.target_g + prob.window_g:
            discarded += 1
            wrong += bool(row.feasible)
    seconds = time.perf_counter() - t0
    r = np.array(rel)
    print(f"{args.run}: {len(sample)} of {len(ev)} distinct latching evaluations, {seconds:.1f} s of 1DOF searches "
          f"({seconds / len(sample) * 1e3:.1f} ms a design, both mu)")
    print(f"  T2 / T1 - 1: min {r.min():+.2e}, 5 % {np.percentile(r, 5):+.2e}, median {np.median(r):+.2e}, "
          f"95 % {np.percentile(r, 95):+.2e}, max {r.max():+.2e}; outside the bound {BOUND}: "
          f"{int(((r < BOUND[0]) | (r > BOUND[1])).sum())} of {r.size}")
    print(f"  screening at the bound: would discard {discarded} of {len(sample)} ({discarded / len(sample):.0%}); "
          f"of those feasible in 2DOF: {wrong}")
    lost = 0
    for _, row in front.iterrows():
        d = base.replace(**{v: float(row[v]) for v in variables})
        t = cheap(d, mu1, prob.max_g)
        lo, hi = t * (1 + BOUND[0]), t * (1 + BOUND[1])
        lost += hi < prob.target_g - prob.window_g or lo > prob.target_g + prob.window_g
    print(f"  front designs the screening would have discarded: {lost} of {len(front)}")


if __name__ == "__main__":
    main()

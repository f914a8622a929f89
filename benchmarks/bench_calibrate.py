"""Cost of a calibration (Section 5.1 fit) against a baseline commit, on the same rows, in one run.

    python benchmarks/bench_calibrate.py --baseline GITREF [--rounds 2] [--criterion full]

The case (issue 22): 4 measured thresholds, 2 designs x 2 conditions (Design 1 and Design 2
under a 5.9 ms half-sine; the model's full-criterion thresholds at 0.9 um bias and mu 0.35 /
0.6, offset by -3 to +2 g as measurements scatter). ``calibrate`` runs on that CSV in fresh
interpreters that alternate between this tree and the commit's ``latchopt/`` (extracted with
``git archive``; PYTHONPATH), so both see the same machine drift; each loads (or compiles)
its kernel with one threshold before the timed fit. Prints the wall time of each fit (best and
median of the rounds), the ratio, and both estimates with their 95 % intervals. One core.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: the rows (thresholds in g; see the module docstring for how they were made)
ROWS = """design,condition,threshold_g,pulse
design1,cycle1,30.18,half-sine:5.9ms
design1,cycle10,36.10,half-sine:5.9ms
design2,cycle1,75.16,half-sine:5.9ms
design2,cycle10,96.95,half-sine:5.9ms
"""

_WORKER = """
import json, sys, time
from latchopt import SensorDesign, latch_threshold
from latchopt.fab.calibrate import calibrate, read_measurements
latch_threshold(SensorDesign.named("design2"), 0.3)  # load or compile the kernel: not timed
rows = read_measurements(sys.argv[1])
t0 = time.perf_counter()
cal = calibrate(rows, criterion=sys.argv[2])
seconds = time.perf_counter() - t0
print(json.dumps({"seconds": seconds, "bias": cal.etch_bias, "bias_ci": list(cal.etch_bias_ci), "mu": cal.mu,
                  "mu_ci": cal.mu_ci, "chi2": cal.chi2, "thresholds": cal.thresholds_computed}))
"""


def _run(tree: Path, data: Path, criterion: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", _WORKER, str(data), criterion], env=env, cwd=tree, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", metavar="GITREF", required=True, help="the commit to compare with")
    ap.add_argument("--rounds", type=int, default=2, help="alternating rounds [2]")
    ap.add_argument("--criterion", default="full", choices=("full", "first-stop"))
    args = ap.parse_args()
    sha = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", args.baseline], check=True,
                         capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="bench-calibrate-") as tmp:
        archive = subprocess.run(["git", "-C", str(REPO), "archive", args.baseline, "latchopt"], check=True,
                                 capture_output=True).stdout
        base = Path(tmp) / "baseline"
        base.mkdir()
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
        data = Path(tmp) / "rows.csv"
        data.write_text(ROWS)
        trees = {"current": REPO, "baseline": base}
        runs: dict[str, list[dict]] = {name: [] for name in trees}
        for i in range(args.rounds):
            for name in (["current", "baseline"] if i % 2 == 0 else ["baseline", "current"]):
                runs[name].append(_run(trees[name], data, args.criterion))
                print(f"  round {i + 1} {name}: {runs[name][-1]['seconds']:.1f} s", flush=True)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"calibrate, 4 rows (2 designs x 2 conditions), criterion {args.criterion}: current tree vs {args.baseline} "
          f"({sha}), {args.rounds} alternating rounds")
    best = {}
    for name in trees:
        times = sorted(r["seconds"] for r in runs[name])
        best[name] = times[0]
        r = runs[name][-1]
        mus = ", ".join(f"{c} {v:.4f} [{r['mu_ci'][c][0]:.4f}, {r['mu_ci'][c][1]:.4f}]" for c, v in r["mu"].items())
        print(f"  {name:8s}: best {times[0]:6.1f} s, median {statistics.median(times):6.1f} s; {r['thresholds']} "
              f"2DOF thresholds; bias {r['bias'] * 1e6:.4f} um [{r['bias_ci'][0] * 1e6:.3f}, "
              f"{r['bias_ci'][1] * 1e6:.3f}], mu {mus}, chi2 {r['chi2']:.3f}")
    print(f"  ratio current/baseline (best): {best['current'] / best['baseline']:.3f}")
    cur, old = runs["current"][-1], runs["baseline"][-1]
    inside = (old["bias_ci"][0] <= cur["bias"] <= old["bias_ci"][1]
              and all(old["mu_ci"][c][0] <= v <= old["mu_ci"][c][1] for c, v in cur["mu"].items()))
    print(f"  current estimates inside the baseline's 95 % intervals: {'yes' if inside else 'NO'}")


if __name__ == "__main__":
    main()

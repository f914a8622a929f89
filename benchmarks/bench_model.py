"""Speed of the compiled model against the scipy solve_ivp reference, in one run.

    python benchmarks/bench_model.py [--rtol 1e-5] [--switched-rtol 1e-6]   # Design 2, 120 g, mu = 0.3
    python benchmarks/bench_model.py --baseline GITREF [--rounds 8]        # this tree against GITREF

Prints the time per 2DOF simulation and per threshold (0.01 g; best and median of 11, as
the machine's timings drift), and each as a ratio against scipy, with the latch-time error
of both (measured against the kernel at 1000x tighter tolerances; kernel and scipy agree to
1e-3 relative at rtol 1e-8, see tests/test_reference.py).
scipy DOP853 runs the printed equations at --rtol (default 1e-5, already minutes per Design 2
simulation), and the same equations with every contact/friction switch a located event
(``friction="coulomb"``, seconds per simulation) at --switched-rtol; compare the printed
errors to judge "equal accuracy". A scipy threshold is estimated as (scipy time
per simulation at 120 g) x (the number of simulations our search needed): a lower bound,
since near-threshold runs are longer.

``--baseline GITREF`` instead compares this working tree with commit GITREF (no scipy): the
commit's ``latchopt/`` package is extracted with ``git archive`` into a temporary directory,
and the same cases (one 2DOF simulation of Design 2 at 120 g, mu 0.3; one Design 2
threshold at mu 0.3) are timed in subprocesses that alternate between the two trees
(PYTHONPATH), so that both see the same machine drift. Each subprocess loads (or compiles)
its kernel before timing. Prints best and median of each and the ratio current/baseline.
The timed code uses only the public API, so that it runs on both trees.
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
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from latchopt import SensorDesign, Tolerances, latch_threshold, simulate  # noqa: E402
from latchopt.model.dynamics.reference import reference_simulate  # noqa: E402

REPO = Path(__file__).resolve().parents[1]

# Run in a fresh interpreter against whichever latchopt PYTHONPATH points at: public API only.
_AB_WORKER = """
import inspect, json, sys, time
from latchopt import SensorDesign, latch_threshold, simulate
n_sim, n_thr = int(sys.argv[1]), int(sys.argv[2])
# the thesis rule on both trees: trees before the criterion know only that one
kw = {"criterion": "first-stop"} if "criterion" in inspect.signature(simulate).parameters else {}
d = SensorDesign.named("design2")
r = simulate(d, 120, 0.3, **kw)  # load or compile the kernel: not timed
thr = latch_threshold(d, 0.3, **kw)
sim_times, thr_times = [], []
for _ in range(n_sim):
    t0 = time.perf_counter()
    simulate(d, 120, 0.3, **kw)
    sim_times.append(time.perf_counter() - t0)
for _ in range(n_thr):
    t0 = time.perf_counter()
    latch_threshold(d, 0.3, **kw)
    thr_times.append(time.perf_counter() - t0)
# the 1DOF "full" event (the matched search's guide, the off-axis model), on trees that have it
one_times, one = [], None
try:
    one = latch_threshold(d, 0.3, model="1dof-single", criterion="full")
    for _ in range(n_thr * 10):
        t0 = time.perf_counter()
        latch_threshold(d, 0.3, model="1dof-single", criterion="full")
        one_times.append(time.perf_counter() - t0)
except (TypeError, ValueError):
    pass
print(json.dumps({"sim": sim_times, "thr": thr_times, "one": one_times, "steps": r.steps, "end_time": r.end_time,
                  "threshold_g": thr.threshold_g, "simulations": thr.simulations,
                  "one_dof_g": one.threshold_g if one is not None else None}))
"""


def timings(fn, repeat):
    """(sorted wall times s, last result) of ``repeat`` calls."""
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return sorted(times), out


def best_of(fn, repeat):
    times, out = timings(fn, repeat)
    return times[0], out


def _ab_run(pythonpath: Path, n_sim: int, n_thr: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(pythonpath), NUMBA_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", _AB_WORKER, str(n_sim), str(n_thr)], env=env, cwd=pythonpath,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def compare_with(ref: str, rounds: int, n_sim: int, n_thr: int) -> None:
    """Time this tree against commit ``ref`` in alternating subprocesses (see the module docstring)."""
    sha = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", ref], check=True, capture_output=True,
                         text=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="bench-baseline-") as tmp:
        archive = subprocess.run(["git", "-C", str(REPO), "archive", ref, "latchopt"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        trees = {"current": REPO, "baseline": Path(tmp)}
        runs = {name: [] for name in trees}
        for i in range(rounds):
            order = ["current", "baseline"] if i % 2 == 0 else ["baseline", "current"]
            for name in order:
                runs[name].append(_ab_run(trees[name], n_sim, n_thr))
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"current tree vs baseline {ref} ({sha}): {rounds} alternating subprocess rounds, each {n_sim} "
          f"simulations + {n_thr} thresholds per tree (kernel loaded before timing)")
    stats = {}
    for case, label, unit, scale in (("sim", "2DOF simulation, Design 2, 120 g, mu 0.3", "ms", 1e3),
                                     ("thr", "threshold, Design 2, mu 0.3, 0.01 g", "ms", 1e3),
                                     ("one", "1dof-single 'full' threshold, Design 2, mu 0.3, 0.01 g", "ms", 1e3)):
        if not all(r.get(case) for name in trees for r in runs[name]):
            continue  # a tree without the case
        print(label)
        for name in trees:
            times = sorted(t for r in runs[name] for t in r[case])
            stats[name, case] = (times[0], statistics.median(times))
            print(f"  {name:8s}: best {times[0] * scale:8.1f} {unit}, median {statistics.median(times) * scale:8.1f} "
                  f"{unit}  ({len(times)} runs)")
        (b_cur, m_cur), (b_base, m_base) = stats["current", case], stats["baseline", case]
        print(f"  ratio current/baseline: best {b_cur / b_base:.3f}, median {m_cur / m_base:.3f}")
    keys = ("steps", "end_time", "threshold_g", "simulations", "one_dof_g")
    results = {name: {tuple(r[k] for k in keys) for r in runs[name]} for name in trees}
    same = results["current"] == results["baseline"] and len(results["current"]) == 1
    print(f"results (steps, latch time, threshold, simulations, 1DOF threshold): current {sorted(results['current'])}; "
          f"baseline {sorted(results['baseline'])} -> {'identical' if same else 'DIFFERENT'}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rtol", type=float, default=1e-5, help="scipy DOP853 rtol, printed sign(u) [1e-5]")
    ap.add_argument("--switched-rtol", type=float, default=1e-6,
                    help="scipy DOP853 rtol, switches as events [1e-6]")
    ap.add_argument("--baseline", metavar="GITREF", default=None,
                    help="instead of scipy, time this tree against commit GITREF (e.g. 76d6311)")
    ap.add_argument("--rounds", type=int, default=8, help="alternating subprocess rounds with --baseline [8]")
    ap.add_argument("--sims", type=int, default=5, help="timed simulations per subprocess with --baseline [5]")
    ap.add_argument("--thresholds", type=int, default=3, help="timed thresholds per subprocess with --baseline [3]")
    args = ap.parse_args()
    if args.baseline is not None:
        compare_with(args.baseline, args.rounds, args.sims, args.thresholds)
        return
    d = SensorDesign.named("design2")
    simulate(d, 120, 0.3, criterion="first-stop")  # load the compiled kernel
    t_sim, ours = best_of(lambda: simulate(d, 120, 0.3, criterion="first-stop"), 5)
    # default start: the 1DOF threshold
    thr_times, thr = timings(lambda: latch_threshold(d, 0.3, criterion="first-stop"), 11)
    t_thr, t_thr_median = thr_times[0], thr_times[len(thr_times) // 2]
    t_cold, cold = best_of(lambda: latch_threshold(d, 0.3, guess_g=100, criterion="first-stop"), 3)
    truth = simulate(d, 120, 0.3, tolerances=Tolerances().scaled(1e-3), criterion="first-stop").latch_time
    t_ref, ref = best_of(lambda: reference_simulate(d, 120, 0.3, rtol=args.rtol), 1)
    t_ref_thr = t_ref * thr.simulations
    # the faster scipy: the same equations with every switch a located event (no chatter)
    t_sw, sw = best_of(lambda: reference_simulate(d, 120, 0.3, rtol=args.switched_rtol, friction="coulomb"), 1)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"2DOF simulation, Design 2, 120 g, mu 0.3: latchopt {t_sim * 1e3:.1f} ms "
          f"(latch-time error {abs(ours.latch_time - truth):.1e} s; {ours.steps} steps, "
          f"{ours.contact_losses} losses of contact)")
    print(f"  scipy DOP853 rtol {args.rtol:.0e}: {t_ref:.1f} s (latch-time error {abs(ref.end_time - truth):.1e} s)"
          f"  ->  ratio {t_ref / t_sim:.0f}x")
    print(f"  scipy DOP853 rtol {args.switched_rtol:.0e}, switches as events (friction='coulomb'): {t_sw:.1f} s "
          f"(latch-time error {abs(sw.end_time - truth):.1e} s)  ->  ratio {t_sw / t_sim:.0f}x")
    print(f"threshold, Design 2, mu 0.3, 0.01 g: latchopt {t_thr * 1e3:.0f} ms (median of 11: "
          f"{t_thr_median * 1e3:.0f} ms), {thr.simulations} simulations, "
          f"{thr.threshold_g:.3f} g (search started at the 1DOF threshold {thr.guess_g:.2f} g; from a 100 g "
          f"guess: {t_cold * 1e3:.0f} ms, {cold.simulations} simulations)")
    print(f"  scipy (estimated, >= {thr.simulations} x {t_ref:.0f} s): >= {t_ref_thr / 60:.0f} min  ->  ratio "
          f">= {t_ref_thr / t_thr:.0f}x; switched scipy (>= {thr.simulations} x {t_sw:.1f} s): ratio "
          f">= {t_sw * thr.simulations / t_thr:.0f}x")


if __name__ == "__main__":
    main()

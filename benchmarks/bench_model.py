"""Speed of the compiled model against the scipy solve_ivp reference, in one run.

    python benchmarks/bench_model.py [--rtol 1e-5] [--switched-rtol 1e-6]   # Design 2, 120 g, mu = 0.3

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
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from latchopt import SensorDesign, Tolerances, latch_threshold, simulate  # noqa: E402
from latchopt.dynamics.reference import reference_simulate  # noqa: E402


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


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rtol", type=float, default=1e-5, help="scipy DOP853 rtol, printed sign(u) [1e-5]")
    ap.add_argument("--switched-rtol", type=float, default=1e-6,
                    help="scipy DOP853 rtol, switches as events [1e-6]")
    args = ap.parse_args()
    d = SensorDesign.named("design2")
    simulate(d, 120, 0.3)  # load the compiled kernel
    t_sim, ours = best_of(lambda: simulate(d, 120, 0.3), 5)
    thr_times, thr = timings(lambda: latch_threshold(d, 0.3), 11)  # default start: the 1DOF threshold
    t_thr, t_thr_median = thr_times[0], thr_times[len(thr_times) // 2]
    t_cold, cold = best_of(lambda: latch_threshold(d, 0.3, guess_g=100), 3)
    truth = simulate(d, 120, 0.3, tolerances=Tolerances().scaled(1e-3)).latch_time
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

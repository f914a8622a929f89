"""Speed of the compiled model against the scipy solve_ivp reference, in one run.

    python benchmarks/bench_model.py            # Design 2, 120 g, mu = 0.3

Prints the time per 2DOF simulation and per threshold (0.01 g), and each as a ratio
against scipy. "Equal accuracy": scipy runs at the loosest tolerance whose latch-time error
is no larger than the kernel's at its defaults, both measured against the kernel at 1000x
tighter tolerances (a scipy run that tight takes tens of minutes on Design 2; the two
agree to 1e-4 relative at rtol 1e-8, see tests/test_reference.py). A scipy
threshold is estimated as (scipy time per simulation near threshold) x (the number of
simulations our search needed): running it would take minutes.
"""

from __future__ import annotations

import os
import platform
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from latchopt import SensorDesign, Tolerances, latch_threshold, simulate  # noqa: E402
from latchopt.dynamics.reference import reference_simulate  # noqa: E402


def best_of(fn, repeat):
    best = float("inf")
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    d = SensorDesign.named("design2")
    simulate(d, 120, 0.3)  # load the compiled kernel
    t_sim, ours = best_of(lambda: simulate(d, 120, 0.3), 5)
    t_thr, thr = best_of(lambda: latch_threshold(d, 0.3, guess_g=100), 3)
    truth_time = simulate(d, 120, 0.3, tolerances=Tolerances().scaled(1e-3)).latch_time
    err_ours = abs(ours.latch_time - truth_time)
    chosen = None
    for rtol in (1e-5, 1e-6, 1e-7, 1e-8):
        t_ref, ref = best_of(lambda: reference_simulate(d, 120, 0.3, rtol=rtol), 1)
        err = abs(ref.end_time - truth_time)
        print(f"  scipy DOP853 rtol {rtol:.0e}: {t_ref * 1e3:9.1f} ms, latch-time error {err:.2e} s")
        chosen = (rtol, t_ref, err)
        if err <= err_ours:
            break
    rtol, t_ref, err = chosen
    t_ref_thr_sim, _ = best_of(lambda: reference_simulate(d, thr.threshold_g + 0.05, 0.3, rtol=rtol), 1)
    t_ref_thr = t_ref_thr_sim * thr.simulations
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"2DOF simulation, Design 2, 120 g, mu 0.3: latchopt {t_sim * 1e3:.1f} ms "
          f"(latch-time error {err_ours:.2e} s, {ours.steps} steps, {ours.contact_losses} losses of contact)")
    print(f"  scipy at equal accuracy (rtol {rtol:.0e}): {t_ref * 1e3:.0f} ms  ->  ratio {t_ref / t_sim:.0f}x")
    print(f"threshold, Design 2, mu 0.3, 0.01 g: latchopt {t_thr * 1e3:.0f} ms, {thr.simulations} simulations, "
          f"{thr.threshold_g:.3f} g")
    print(f"  scipy (estimated, {thr.simulations} x {t_ref_thr_sim:.1f} s): {t_ref_thr:.0f} s  ->  ratio "
          f"{t_ref_thr / t_thr:.0f}x")


if __name__ == "__main__":
    main()

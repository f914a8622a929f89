"""Cost of the full latch criterion against the first-stop rule (A.2.5), in one run.

    python benchmarks/bench_criterion.py [--rounds 7]

Design 2 thresholds at mu = 0.3 (0.01 g) with a 5.9 ms and a 20 ms half-sine, each under
both criteria, timed alternately so both see the same machine drift. Prints best and median
of ``--rounds`` (timings here drift by ~25 %), the simulations each search needs, the ratio
full / first-stop, and the issue's targets (full: <= 150 ms at 5.9 ms, <= 400 ms at 20 ms).
One core: numba compiled, no threads.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from latchopt import SensorDesign, latch_threshold  # noqa: E402
from latchopt.model.pulses import half_sine  # noqa: E402

TARGETS_S = {5.9e-3: 0.150, 20e-3: 0.400}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    d = SensorDesign.named("design2")
    latch_threshold(d, 0.3)  # load the compiled kernel
    print(f"Design 2, mu = 0.3, thresholds to 0.01 g; best / median of {args.rounds} rounds (s)")
    for duration, target in TARGETS_S.items():
        pulse = half_sine(duration)
        times: dict[str, list[float]] = {"first-stop": [], "full": []}
        result = {}
        for _ in range(args.rounds):
            for criterion in times:
                t0 = time.perf_counter()
                result[criterion] = latch_threshold(d, 0.3, pulse=pulse, criterion=criterion)
                times[criterion].append(time.perf_counter() - t0)
        best = {c: min(v) for c, v in times.items()}
        med = {c: statistics.median(v) for c, v in times.items()}
        for c in times:
            r = result[c]
            print(f"  {duration * 1e3:4.1f} ms {c:10s}: {r.threshold_g:9.3f} g, {r.simulations:2d} simulations, "
                  f"best {best[c]:.3f}  median {med[c]:.3f}")
        print(f"  {duration * 1e3:4.1f} ms full / first-stop: best {best['full'] / best['first-stop']:.2f}, "
              f"median {med['full'] / med['first-stop']:.2f}; full target <= {target:.3f} s: "
              f"{'met' if best['full'] <= target else 'NOT met'} (best {best['full']:.3f} s)")


if __name__ == "__main__":
    main()

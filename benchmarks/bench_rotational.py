"""Speed of one rotation-vs-current curve of the rotational actuator (A.2.1's 13 currents, 0-12 mA).

    python benchmarks/bench_rotational.py [--rounds 21] [--variant a2.1|text|conservative] [--ambient air]

Prints the best and median wall time of ``rotation_curve`` over ``--rounds`` rounds (the machine's
timings drift, so the best is the figure to quote), the iterations per current, and, for scale, the
time of the plain line-by-line A.2.1 transcription of tests/test_rotational.py (dense solve, loops).
The target of the task is <= 50 ms per 13-point curve.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

from latchopt.actuators.rotational import A21_CURRENTS, VARIANTS, RotationalActuator, rotation_curve


def timed(fn, rounds: int) -> list[float]:
    out = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=21)
    parser.add_argument("--variant", choices=VARIANTS, default="a2.1")
    parser.add_argument("--ambient", choices=("air", "vacuum"), default="air")
    args = parser.parse_args(argv)
    act = RotationalActuator()
    currents = A21_CURRENTS if args.ambient == "air" else A21_CURRENTS[A21_CURRENTS <= 6e-3]  # vacuum runs away

    def run():
        return rotation_curve(act, currents, variant=args.variant, ambient=args.ambient)

    curve = run()  # warm-up (imports, caches)
    times = timed(run, args.rounds)
    print(f"# {platform.machine()}, Python {platform.python_version()}; variant {args.variant}, {args.ambient}, "
          f"{len(currents)} currents, {args.rounds} rounds")
    print(f"rotation_curve: best {min(times) * 1e3:.2f} ms, median {statistics.median(times) * 1e3:.2f} ms "
          f"(target <= 50 ms)")
    print(f"iterations per current: {curve.iterations.tolist()}; theta(12 mA) = {curve.rotation_deg[-1]:.4f} deg")
    tests = Path(__file__).resolve().parents[1] / "tests"
    if args.variant == "a2.1" and args.ambient == "air" and (tests / "test_rotational.py").exists():
        sys.path.insert(0, str(tests))
        from test_rotational import a21_transcription

        ref = timed(a21_transcription, 3)
        print(f"A.2.1 transcription (loops, dense solve): best {min(ref) * 1e3:.1f} ms, "
              f"median {statistics.median(ref) * 1e3:.1f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

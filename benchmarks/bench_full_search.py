"""Cost of a "full"-criterion threshold against a first-stop one, for both full searches.

    python benchmarks/bench_full_search.py [--designs 40] [--rounds 5] [--box-rounds 1]

Cases: Design 2 at mu = 0.3 with a 5.9 ms and a 20 ms half-sine, and ``--designs`` designs
drawn from the Table 4.3 box (scipy Sobol, seed 20261221, the first points of the sequence)
at mu = 0.3 and 0.6, 5.9 ms. Each case is searched to 0.01 g under first-stop
(``method="margin"``), and under full with the default search (``method="margin"``), with
``method="full-secant"`` and with ``method="matched"`` (guided by the 1DOF "full" event), timed
alternately so all four see the same machine drift. Prints
simulations, seconds (best and median of the rounds) and the ratios full / first-stop, then
the median over the box: over all designs and over those that latch below 1000 g under both
criteria (a design that latches under neither costs one simulation at 1000 g, a full one
~5x a first-stop one, which says nothing about the searches). Each full threshold T is
checked: latched at T + 0.01 g and not at T - 0.01 g; disagreements of the other full
searches with ``margin`` beyond 0.01 g are counted (a non-monotone latched(amplitude) can give a different,
equally valid crossing).
One core: numba compiled, no threads.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from typing import Any

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from scipy.stats import qmc  # noqa: E402

from latchopt import SensorDesign, latch_threshold, simulate  # noqa: E402
from latchopt.model.design import DESIGN_VARIABLES, TABLE_4_3_BOUNDS  # noqa: E402
from latchopt.model.pulses import half_sine  # noqa: E402

SEED = 20261221
SEARCHES: dict[str, dict[str, Any]] = {"first-stop": dict(criterion="first-stop"), "full": dict(criterion="full"),
            "full-secant": dict(criterion="full", method="full-secant"),
            "matched": dict(criterion="full", method="matched")}
FULL = [s for s in SEARCHES if s != "first-stop"]


def box_designs(n: int) -> list[SensorDesign]:
    lo = [TABLE_4_3_BOUNDS[k][0] for k in DESIGN_VARIABLES]
    hi = [TABLE_4_3_BOUNDS[k][1] for k in DESIGN_VARIABLES]
    m = max(1, math.ceil(math.log2(max(n, 1))))
    points = qmc.scale(qmc.Sobol(len(DESIGN_VARIABLES), seed=SEED).random_base2(m)[:n], lo, hi)
    base = SensorDesign.named("design2")
    return [base.replace(**dict(zip(DESIGN_VARIABLES, map(float, x), strict=True))) for x in points]


def run_case(design, mu, pulse, rounds):
    """{search: (result, [seconds...])}, the searches timed alternately."""
    times: dict[str, list[float]] = {s: [] for s in SEARCHES}
    result = {}
    for _ in range(rounds):
        for name, kw in SEARCHES.items():
            t0 = time.perf_counter()
            result[name] = latch_threshold(design, mu, pulse=pulse, **kw)
            times[name].append(time.perf_counter() - t0)
    return {s: (result[s], times[s]) for s in SEARCHES}


def valid(design, mu, pulse, r) -> bool:
    """latched at T + 0.01 g and not at T - 0.01 g under "full" (True for a non-latching design)."""
    if not r.latches:
        return True
    up = simulate(design, r.threshold_g + 0.01, mu, pulse=pulse, criterion="full").latched
    down = simulate(design, r.threshold_g - 0.01, mu, pulse=pulse, criterion="full").latched
    return up and not down


def line(label, res) -> str:
    parts = [f"{label:16s}"]
    for s, (r, t) in res.items():
        thr = f"{r.threshold_g:9.3f}" if r.latches else "      inf"
        parts.append(f"{s} {thr} g {r.simulations:2d} sims {min(t):.3f}/{statistics.median(t):.3f} s")
    return " | ".join(parts)


def ratios(res) -> dict[str, tuple[float, float]]:
    """{full search: (best, median) seconds / first-stop's}."""
    fs = res["first-stop"][1]
    return {s: (min(res[s][1]) / min(fs), statistics.median(res[s][1]) / statistics.median(fs)) for s in FULL}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=5, help="repetitions of the Design 2 cases")
    ap.add_argument("--box-rounds", type=int, default=1, help="repetitions of each box case")
    args = ap.parse_args()
    d2 = SensorDesign.named("design2")
    for kw in SEARCHES.values():
        latch_threshold(d2, 0.3, **kw)  # load the compiled kernels
    print(f"load average {os.getloadavg()[0]:.2f}; seconds as best/median; ratios vs first-stop (best/median)")
    for duration in (5.9e-3, 20e-3):
        pulse = half_sine(duration)
        res = run_case(d2, 0.3, pulse, args.rounds)
        r = ratios(res)
        print(line(f"Design 2 {duration * 1e3:4.1f} ms", res))
        print(f"{'':16s} " + ", ".join(
            f"{s}/first-stop {r[s][0]:.2f}/{r[s][1]:.2f} (simulations "
            f"{res[s][0].simulations / res['first-stop'][0].simulations:.2f}, valid {valid(d2, 0.3, pulse, res[s][0])})"
            for s in FULL))
    pulse = half_sine()
    box: dict[float, list] = {0.3: [], 0.6: []}
    invalid = dict.fromkeys(FULL, 0)
    differ: dict[str, list[float]] = {s: [] for s in FULL if s != "full"}
    for i, design in enumerate(box_designs(args.designs)):
        for mu in box:
            res = run_case(design, mu, pulse, args.box_rounds)
            box[mu].append(res)
            print(line(f"box {i:2d} mu {mu}", res))
            for s in invalid:
                if not valid(design, mu, pulse, res[s][0]):
                    invalid[s] += 1
                    print(f"   {s}: threshold {res[s][0].threshold_g!r} g NOT valid")
            a = res["full"][0].threshold_g
            for s in differ:
                b = res[s][0].threshold_g
                if a != b and not abs(a - b) <= 0.01:
                    differ[s].append(b - a)
    print(f"box of {args.designs} designs, 5.9 ms, 0.01 g:")
    for mu, cases in box.items():
        both = [c for c in cases if c["first-stop"][0].latches and c["full"][0].latches]
        for label, sub in (("all", cases), ("both latch", both)):
            if not sub:
                continue
            sims = {s: statistics.median(c[s][0].simulations for c in sub) for s in SEARCHES}
            secs = {s: sum(statistics.median(c[s][1]) for c in sub) for s in SEARCHES}
            rs = [ratios(c) for c in sub]
            print(f"  mu {mu} {label:10s} ({len(sub):2d}): median simulations "
                  + ", ".join(f"{s} {sims[s]:.1f}" for s in SEARCHES) + "; total s "
                  + " / ".join(f"{secs[s]:.2f}" for s in SEARCHES) + "; median ratio of seconds "
                  + ", ".join(f"{s} {statistics.median(r[s][1] for r in rs):.2f}" for s in FULL))
    print("  thresholds failing latched(T + 0.01) and not latched(T - 0.01): "
          + ", ".join(f"{s} {n}" for s, n in invalid.items()))
    for s, d in differ.items():
        if d:
            print(f"  {s} differs from full by > 0.01 g in {len(d)} of {2 * args.designs}: "
                  f"largest {max(d, key=abs):+.4f} g")
        else:
            print(f"  {s} agrees with full within 0.01 g everywhere")


if __name__ == "__main__":
    main()

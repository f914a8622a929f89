"""Cost of one robust evaluation (issue 14) against a plain one, in one run.

    python benchmarks/bench_robust.py [--rounds 5] [--criterion full|first-stop] [--method margin|matched]

For each design (Design 2, the Table 4.4 optimum, latchopt's friction optimum), at the
expected etch bias of 1 um:

* plain: ``evaluate_design`` of a friction-sensitivity problem, T(0.3) and T(0.6): the
  baseline;
* robust: ``threshold_spread`` over 3 biases (0.5 / 1.0 / 1.5 um) x mu 0.3 / 0.6 plus
  ``bias_sensitivity`` (+-0.1 um): 8 thresholds, the two nominal ones reused;
* yield: ``yield`` over the 32 wafer samples of problems/yield-100g.toml.

Prints best and median of ``--rounds`` (timings here drift by ~25 %), the simulations, the
ratio to the plain evaluation, and the issue's targets: a robust evaluation (>= 6
thresholds) <= 0.5 s on one core; a yield-100g generation of 100 <= 60 s on 2 cores, i.e.
<= 1.2 s per evaluation. One core: numba compiled, no threads.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from latchopt import SensorDesign  # noqa: E402
from latchopt.optimize.evaluation import evaluate_design  # noqa: E402
from latchopt.optimize.specs import load_problem  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DESIGNS = ("design2", "table4.4", "hybrid-friction-thesis")
ROBUST_TARGET_S = 0.5
YIELD_TARGET_S = 1.2  # 60 s for 100 evaluations on 2 cores


def _spec(tmp: Path, name: str, objectives: list[str], criterion: str, extra: str = "", method: str = "margin"):
    p = tmp / f"{name}.toml"
    p.write_text(f'objectives = {objectives!r}\ncriterion = "{criterion}"\n'.replace("'", '"')
                 + f'[search]\nmethod = "{method}"\n'
                 + '[variables]\nLf = "table4.3"\nWf = "table4.3"\nHm = "table4.3"\nwl = "table4.3"\nll = "table4.3"\n'
                 + '[fixed]\netch_bias = "1um"\n[constraint]\nwindow_g = 3.0\n' + extra)
    return load_problem(p)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--criterion", default="full", choices=("full", "first-stop"))
    ap.add_argument("--method", default="margin", choices=("margin", "matched"), help="search.method of the specs")
    args = ap.parse_args()
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        specs = {
            "plain": _spec(Path(tmp), "plain", ["friction_sensitivity"], args.criterion, method=args.method),
            "robust": _spec(Path(tmp), "robust", ["friction_sensitivity", "bias_sensitivity", "threshold_spread"],
                            args.criterion, '[fab]\nspread_bias = ["0.5um", "1um", "1.5um"]\n', method=args.method),
        }
    y = load_problem(ROOT / "problems" / "yield-100g.toml")
    from dataclasses import replace

    specs["yield"] = replace(y, criterion=args.criterion)
    print(f"criterion {args.criterion}, search {args.method}; best / median of {args.rounds} rounds (s), one core")
    evaluate_design(specs["plain"], tuple(getattr(SensorDesign.named("design2"), v) for v in specs["plain"].variables))
    for name in DESIGNS:
        d = SensorDesign.named(name)
        times: dict[str, list[float]] = {k: [] for k in specs}
        sims = {}
        for _ in range(args.rounds):
            for kind, spec in specs.items():
                x = tuple(getattr(d, v) for v in spec.variables)
                t0 = time.perf_counter()
                rec = evaluate_design(spec, x)
                times[kind].append(time.perf_counter() - t0)
                sims[kind] = rec["simulations"]
        best = {k: min(v) for k, v in times.items()}
        med = {k: statistics.median(v) for k, v in times.items()}
        print(f"{name}:")
        for kind in specs:
            target = {"robust": ROBUST_TARGET_S, "yield": YIELD_TARGET_S}.get(kind)
            met = "met" if target is not None and best[kind] <= target else "NOT met"
            verdict = "" if target is None else f"; target <= {target:.2f} s: {met}"
            print(f"  {kind:6s}: {sims[kind]:3d} simulations, best {best[kind]:.3f}  median {med[kind]:.3f}, "
                  f"ratio to plain best {best[kind] / best['plain']:.2f} median {med[kind] / med['plain']:.2f}"
                  + verdict)
    sys.stdout.flush()


if __name__ == "__main__":
    main()

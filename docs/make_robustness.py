"""The robustness table of docs/results.md (issue 14): python docs/make_robustness.py

For each design: its latching threshold T (g) under the full latch criterion at etch bias
0 / 0.5 / 1.0 / 1.5 um x mu 0.3 / 0.6 (5.9 ms half-sine), and its yield of 100 +/- 5 g on the
wafer of problems/yield-100g.toml (b ~ N(1 um, 0.3 um), mu ~ U(0.55, 0.8)): on the 32
samples the optimiser saw, and on 256 fresh samples (seed 2), which a design tuned to the 32
cannot have been fitted to. Writes docs/robustness.md and prints it.

The designs: Design 2 and the Table 4.4 optimum (the thesis), latchopt's friction optimum
(named "hybrid-friction-thesis", first-stop rule) and its full-criterion twin
(runs/hybrid-friction), the nsga2-robust front design with the smallest bias
sensitivity among those with S <= 0.05, and the yield-100g optimum.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import pandas as pd  # noqa: E402

from latchopt import SensorDesign, latch_threshold  # noqa: E402
from latchopt.fab.contour import latch_yield_contour  # noqa: E402
from latchopt.fab.robust import latch_yield, latch_yield_surface  # noqa: E402
from latchopt.optimize.specs import load_problem  # noqa: E402

BIASES_UM = (0.0, 0.5, 1.0, 1.5)
MUS = (0.3, 0.6)
VARIABLES = ("Lf", "Wf", "Hm", "wl", "ll")
FRESH_SAMPLES, FRESH_SEED = 256, 2
ROBUST_MAX_S = 0.05
#: the dense reference: exact thresholds at this many biases (evenly from 0 to the 99.95 % quantile)
#: x friction values (evenly over the wafer's range), a bicubic spline, 2**20 Sobol points
DENSE_BIASES, DENSE_MUS, DENSE_POINTS = 17, 5, 2**20


def _dense_yield(design: SensorDesign, scatter, target: float, window: float) -> tuple[float, int]:
    """The yield through a dense grid of exact thresholds (an independent check of the
    estimators, not one of them): (Y, simulations); the mass above the grid's last bias (0.05 %)
    counts as out of the window."""
    import numpy as np
    from scipy.interpolate import RectBivariateSpline
    from scipy.stats import qmc

    wafer_bias = scatter.bias_distribution()
    top = float(wafer_bias.ppf(0.9995))
    bs = np.linspace(0.0, top, DENSE_BIASES)
    mus = np.linspace(scatter.mu_low, scatter.mu_high, DENSE_MUS)
    grid = np.empty((bs.size, mus.size))
    sims = 0
    for j, m in enumerate(mus):
        for i, b in enumerate(bs):
            r = latch_threshold(design.replace(etch_bias=float(b)), float(m), method="matched")
            grid[i, j], sims = r.threshold_g, sims + r.simulations
    u = qmc.Sobol(d=2, scramble=True, seed=7).random_base2(DENSE_POINTS.bit_length() - 1)
    b = wafer_bias.ppf(u[:, 0])
    t = RectBivariateSpline(bs, mus, grid, kx=3, ky=3)(b, scatter.mu_low + u[:, 1] * (scatter.mu_high - scatter.mu_low),
                                                        grid=False)
    inside = (b <= top) & (t >= target - window) & (t <= target + window)
    return float(inside.mean()), sims


def _from_result(run: str, pick=None) -> tuple[SensorDesign, str]:
    res = pd.read_csv(ROOT / "runs" / run / "result.csv")
    row = res.iloc[0] if pick is None else pick(res)
    base = SensorDesign.named("design2")
    return base.replace(**{v: float(row[v]) for v in VARIABLES}), f"runs/{run}/result.csv"


def _robust_pick(res: pd.DataFrame) -> pd.Series:
    pool = res[res["friction_sensitivity"] <= ROBUST_MAX_S]
    pool = pool if len(pool) else res
    return pool.loc[pool["bias_sensitivity_per_um"].idxmin()]


def main() -> None:
    start = time.perf_counter()
    designs = {
        "Design 2": (SensorDesign.named("design2"), "named design2"),
        "Table 4.4 optimum": (SensorDesign.named("table4.4"), "named table4.4"),
        "latchopt friction optimum (first-stop)": (SensorDesign.named("hybrid-friction-thesis"),
                                                   "named hybrid-friction-thesis"),
        "latchopt friction optimum (full)": _from_result("hybrid-friction"),
        "nsga2-robust pick": _from_result("nsga2-robust", _robust_pick),
        "yield-100g optimum": _from_result("yield-100g"),
    }
    wafer = load_problem(ROOT / "problems" / "yield-100g.toml")
    scatter = wafer.scatter
    assert scatter is not None
    fresh = replace(scatter, samples=FRESH_SAMPLES, seed=FRESH_SEED)
    head = ["design"] + [f"T b={b:g} µm µ={m:g}" for b in BIASES_UM for m in MUS] + [
        f"yield ({scatter.samples} samples)", f"yield ({FRESH_SAMPLES} fresh)", "yield (surface)",
        "yield (contour)", "yield (dense grid)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    sources = []
    for label, (design, source) in designs.items():
        cells = [label]
        for b in BIASES_UM:
            for m in MUS:
                try:
                    r = latch_threshold(design.replace(etch_bias=b * 1e-6), m)
                    cells.append(f"{r.threshold_g:.1f}" if r.latches else "no latch")
                except ValueError:  # the bias leaves no line
                    cells.append("not built")
        for sc in (scatter, fresh):
            y = latch_yield(design, sc, wafer.target_g, wafer.yield_window_g)
            fresh_y = y
            cells.append(f"{y.value:.3f} ± {y.stderr:.3f} ({y.simulations} sims)")
        y = latch_yield_surface(design, scatter, wafer.target_g, wafer.yield_window_g)
        agree = "" if abs(y.value - fresh_y.value) <= y.stderr + 2 * fresh_y.stderr else " **disagrees**"
        cells.append(f"{y.value:.3f} ± {y.stderr:.3f} ({y.simulations} sims){agree}")
        y = latch_yield_contour(design, scatter, wafer.target_g, wafer.yield_window_g)
        dense, dense_sims = _dense_yield(design, scatter, wafer.target_g, wafer.yield_window_g)
        agree = "" if abs(y.value - fresh_y.value) <= y.stderr + 2 * fresh_y.stderr else " **disagrees**"
        cells.append(f"{y.value:.4f} ± {y.stderr:.4f} ({y.simulations} sims){agree}")
        cells.append(f"{dense:.4f} ({dense_sims} sims)")
        lines.append("| " + " | ".join(cells) + " |")
        geo = ", ".join(f"{v} {getattr(design, v) * 1e6:.4g} µm" for v in VARIABLES)
        sources.append(f"- {label}: {geo} ({source})")
    text = "\n".join([
        "# Robustness to the fab (issue 14)",
        "",
        "Generated by `python docs/make_robustness.py` from the committed code and archives "
        f"({time.perf_counter() - start:.0f} s). Thresholds in g under the full latch criterion, 5.9 ms half-sine, "
        "as-built widths Wf - b and wl - b. Yield: the fraction of wafer samples b ~ N(1 µm, 0.3 µm) (truncated "
        "at 0), µ ~ U(0.55, 0.8) whose threshold lies in 100 ± 5 g, ± its binomial Monte-Carlo standard error; "
        f"the {scatter.samples} samples of problems/yield-100g.toml and {FRESH_SAMPLES} fresh ones (seed "
        f"{FRESH_SEED}). Yield (surface): `fab.yield.estimator = \"surface\"` (latchopt/fab/robust.py "
        "latch_yield_surface): 21 exact thresholds at 7 bias quantiles x 3 friction values, a spline over (b, µ) "
        "integrated over 16384 wafer points; its ± is a stated error, the wafer probability of the points the "
        "spline cannot classify for sure (within the difference to a coarser spline of a window edge) plus the "
        "QMC error. Yield (contour): `fab.yield.estimator = \"contour\"` (latchopt/fab/contour.py, the "
        "estimator of the yield-100g archive): the window's two contours T(b) = 95 g and 105 g in the etch bias, "
        "each bracketed to 2 nm by a 2DOF run that does not latch and one that does, guided by the 1DOF model, at µ "
        "0.55 / 0.675 / 0.8 (more where a contour bends) and interpolated in µ; its ± is a stated error, half the "
        "wafer mass between the brackets' ends plus the interpolation's error measured on the 1DOF guide. "
        "'**disagrees**' marks a surface or contour yield "
        "farther from the 256-sample count than its error plus twice the count's. Yield (dense grid): an independent "
        f"check, not an estimator: exact thresholds at {DENSE_BIASES} biases (0 to the 99.95 % quantile) x {DENSE_MUS} "
        f"friction values, a bicubic spline over them, {DENSE_POINTS} Sobol points.",
        "",
        *lines,
        "",
        "Designs:",
        *sources,
        f"- the nsga2-robust pick is the front design with the smallest bias sensitivity among those with "
        f"S <= {ROBUST_MAX_S:g}",
        "",
    ])
    (ROOT / "docs" / "robustness.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()

"""Draw docs/fronts-full-vs-first-stop.png: the friction-footprint front under the full
criterion (runs/nsga2-footprint) over its first-stop twin (runs/nsga2-footprint-thesis).

    python docs/make_front_overlay.py

Both are the archives' result tables (the final fronts), read as they are: nothing is
re-evaluated. Prints the generations each archive holds and the ends of each front.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from latchopt.report.plots import plot_front_overlay

ROOT = Path(__file__).resolve().parents[1]
RUNS = {"full criterion (nsga2-footprint)": "nsga2-footprint",
        "first-stop, the thesis' rule (nsga2-footprint-thesis)": "nsga2-footprint-thesis"}
OUT = ROOT / "docs" / "fronts-full-vs-first-stop.png"


def main() -> None:
    fronts = {}
    for label, run in RUNS.items():
        table = pd.read_parquet(ROOT / "runs" / run / "result.parquet")
        meta = json.loads((ROOT / "runs" / run / "run.json").read_text())
        fronts[label] = table
        small = table.loc[table.footprint_mm2.idxmin()]
        best = table.loc[table.friction_sensitivity.idxmin()]
        print(f"{run}: generation {meta['generations_done']}, {len(table)} designs; smallest "
              f"{small.footprint_mm2:.3f} mm^2 (S {small.friction_sensitivity:.4f}); "
              f"lowest S {best.friction_sensitivity:.4f} ({best.footprint_mm2:.2f} mm^2)")
    plot_front_overlay(fronts, OUT, title="Friction sensitivity against footprint, |T(0.3) - 100 g| <= 3 g",
                       note="NSGA-II, population 100, seed 1, 5.9 ms half-sine; each archive's final front")
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()

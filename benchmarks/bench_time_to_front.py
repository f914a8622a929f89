"""Time to the front: plain NSGA-II against NSGA-II screened by the 1DOF "full" fidelity (issue 21, item 2).

    python benchmarks/bench_time_to_front.py [--run nsga2-footprint] [--generations 140]
                                             [--plain-dir DIR] [--out DIR]

The plain curve is the archived run's own (``runs/RUN/generations.parquet``: hypervolume and
elapsed wall time per generation; ``evaluations.parquet``: the 2DOF evaluations, cached ones
left out), run with ``search.method = "matched"`` and the same seed. The screened run is the
same run spec with ``[search] screen = "1dof-single"`` added to its problem, run here into
``--out`` (a temporary directory by default) with the same seed and workers, for
``--generations``. The reference hypervolume is that of the plain archive's last generation
(its generation is printed). Prints, per 10 generations and at the first generation reaching
90 / 95 / 99 / 100 % of the reference: hypervolume, wall time and cumulative 2DOF evaluations,
for both. Each screened front design is a 2DOF row (checked, and said).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path

import pandas as pd

from latchopt.optimize.runner import run
from latchopt.optimize.specs import load_run

ROOT = Path(__file__).resolve().parents[1]
LEVELS = (0.90, 0.95, 0.99, 1.0)


def curve(directory: Path) -> pd.DataFrame:
    """generation, hypervolume, elapsed_s and cumulative 2DOF evaluations of a run directory."""
    gens = pd.read_parquet(directory / "generations.parquet")
    ev = pd.read_parquet(directory / "evaluations.parquet")
    fresh = ev[~ev.cached.astype(bool)]
    if "fidelity" in fresh:
        fresh = fresh[fresh["fidelity"].isna()]
    per_gen = fresh.groupby("generation").size()
    gens = gens[["generation", "hypervolume", "elapsed_s"]].copy()
    gens["evaluations_2dof"] = gens.generation.map(per_gen).fillna(0).cumsum().astype(int)
    return gens.reset_index(drop=True)


def first_reaching(c: pd.DataFrame, level: float, ref: float):
    hit = c[c.hypervolume >= level * ref - 1e-12]
    return None if hit.empty else hit.iloc[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default="nsga2-footprint")
    ap.add_argument("--generations", type=int, default=140)
    ap.add_argument("--plain-dir", help="the plain run's directory [runs/RUN]")
    ap.add_argument("--out", help="where the screened run goes [a temporary directory]")
    args = ap.parse_args()
    spec = load_run(args.run)
    plain_dir = Path(args.plain_dir) if args.plain_dir else ROOT / "runs" / args.run
    plain = curve(plain_dir)
    meta = json.loads((plain_dir / "run.json").read_text())
    ref = float(plain.hypervolume.iloc[-1])
    print(f"plain: {plain_dir} (search.method {spec.problem.search_method}), generation "
          f"{int(plain.generation.iloc[-1])} of {meta['generations_done']}: reference hypervolume {ref:.4f}")
    screened_spec = dataclasses.replace(spec, problem=dataclasses.replace(spec.problem, screen="1dof-single"),
                                        generations=args.generations)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out) if args.out else Path(tmp) / "screened"
        t0 = time.perf_counter()
        run(screened_spec, out, progress=lambda s: None)
        wall = time.perf_counter() - t0
        screened = curve(out)
        ev = pd.read_parquet(out / "evaluations.parquet")
        result = pd.read_parquet(out / "result.parquet")
    cheap_rows = int(ev["fidelity"].notna().sum()) if "fidelity" in ev else 0
    front_cheap = int(result["fidelity"].notna().sum()) if "fidelity" in result else 0
    print(f"screened: {args.generations} generations in {wall:.0f} s; {cheap_rows} of {len(ev)} evaluations "
          f"screened by the 1DOF model; front {len(result)} designs, of them from the cheap model: {front_cheap}")
    print(f"{'generation':>10} | {'plain HV':>9} {'wall s':>7} {'2DOF evals':>10} | {'screened HV':>11} {'wall s':>7} "
          f"{'2DOF evals':>10}")
    both = plain.merge(screened, on="generation", suffixes=("_plain", "_screened"))
    for _, row in both.iterrows():
        g = int(row.generation)
        if g % 10 == 0 or g == 1:
            print(f"{g:10d} | {row.hypervolume_plain:9.4f} {row.elapsed_s_plain:7.0f} "
                  f"{int(row.evaluations_2dof_plain):10d} | {row.hypervolume_screened:11.4f} "
                  f"{row.elapsed_s_screened:7.0f} {int(row.evaluations_2dof_screened):10d}")
    for level in LEVELS:
        parts = []
        for label, c in (("plain", plain), ("screened", screened)):
            hit = first_reaching(c, level, ref)
            parts.append(f"{label}: not reached" if hit is None else
                         f"{label}: generation {int(hit.generation)}, {hit.elapsed_s:.0f} s, "
                         f"{int(hit.evaluations_2dof)} 2DOF evaluations")
        print(f"{level:.0%} of the reference: " + "; ".join(parts))


if __name__ == "__main__":
    main()

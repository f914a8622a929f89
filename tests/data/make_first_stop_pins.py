"""Pins of the first-stop rule from the code before the latch criterion existed (b1f32ee).

Run from a checkout of that commit, with this repository's runs/ at hand:

    git worktree add /tmp/wt b1f32ee
    PYTHONPATH=/tmp/wt python tests/data/make_first_stop_pins.py > tests/data/first_stop_pins.json

tests/test_criterion.py recomputes every entry with criterion="first-stop" and asks for the
same bits: the criterion must leave the thesis rule exactly as it was.
"""

import json
import sys
from pathlib import Path

import pandas as pd

from latchopt import SensorDesign, latch_threshold, simulate

runs = Path(__file__).resolve().parents[2] / "runs"
table = pd.read_parquet(runs / "nsga2-footprint-thesis" / "evaluations.parquet")
rows = table[table["latches"]].drop_duplicates(subset=["Lf", "Wf", "Hm", "wl", "ll"]).iloc[::700][:16]
pins = []
for _, row in rows.iterrows():
    fields = {k: float(row[k]) for k in ("Lf", "Wf", "Hm", "wl", "ll")}
    design = SensorDesign.named("design2").replace(**fields)
    for mu in (0.3, 0.6):
        r = latch_threshold(design, mu)
        sims = []
        for accel in (r.threshold_g - 0.05, r.threshold_g):
            s = simulate(design, accel, mu)
            sims.append({"accel_g": accel, "outcome": s.outcome, "end_time": s.end_time, "end_travel": s.end_travel,
                         "steps": s.steps, "contact_losses": s.contact_losses})
        pins.append({"design": fields, "mu": mu, "threshold_g": r.threshold_g, "simulations": r.simulations,
                     "runs": sims})
json.dump({"commit": "b1f32ee", "pins": pins}, sys.stdout, indent=1)

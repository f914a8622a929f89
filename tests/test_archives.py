"""Archived runs must match the committed code: same spec fingerprint, reproducible thresholds."""

import json
from pathlib import Path

import pandas as pd
import pytest

from latchopt.problems import evaluate_design, threshold_column
from latchopt.specs import load_run

ROOT = Path(__file__).parent.parent
ARCHIVED = sorted(p.parent.name for p in (ROOT / "runs").glob("*/run.json"))


def test_there_are_archives():
    assert "nsga2-footprint" in ARCHIVED


@pytest.mark.parametrize("name", ARCHIVED)
def test_archive_matches_committed_spec_and_model(name):
    meta = json.loads((ROOT / "runs" / name / "run.json").read_text())
    spec = load_run(name, ROOT)
    assert meta["fingerprint"] == spec.fingerprint(), "the spec changed since this archive was made"
    assert meta["status"] == "finished" and meta["command"].startswith("python -m latchopt run")
    ev = pd.read_parquet(ROOT / "runs" / name / "evaluations.parquet")
    feas = ev[ev.feasible & ~ev.cached]
    sample = pd.concat([feas.head(1), feas.tail(1), ev[~ev.cached].sample(1, random_state=0)])
    for _, row in sample.iterrows():
        x = tuple(row[v] for v in spec.problem.variables)
        rec = evaluate_design(spec.problem, x, row["xtol_g"])
        for mu in spec.problem.mu:
            col = threshold_column(mu)
            assert rec[col] == pytest.approx(row[col], abs=row["xtol_g"]), f"{name}: {col} drifted"

"""End-to-end: the sweep and gradient algorithms, and the report of finished runs."""

import json
import shutil

import pandas as pd
import pytest
from conftest import cli_forked as cli

from latchopt import SensorDesign, latch_threshold
from latchopt.optimize.objectives import threshold_column
from latchopt.optimize.specs import load_run
from latchopt.report.run_report import write_report

#: its module fixture (the `sweep_run` run) is built once: all its tests on one xdist worker
pytestmark = pytest.mark.xdist_group("algorithms")


@pytest.fixture(scope="module")
def sweep_run(specs, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "run"
    r = cli("run", str(specs / "tiny-sweep.toml"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def test_sweep_evaluates_the_grid_at_the_base_design(specs, sweep_run):
    spec = load_run(str(specs / "tiny-sweep.toml"))
    ev = pd.read_parquet(sweep_run / "evaluations.parquet")
    assert sorted(ev.wl) == [3e-6, 3.5e-6, 4e-6] and set(ev.stage) == {"sweep"}
    base = spec.problem.base_design()
    for name in ("Lf", "Wf", "Hm", "ll"):  # the variables not swept stay at the base design
        assert (ev[name] == getattr(base, name)).all()
    row = ev[ev.wl == 3.5e-6].iloc[0]
    t = latch_threshold(base.replace(wl=3.5e-6), 0.3, criterion=spec.problem.criterion).threshold_g
    assert row[threshold_column(0.3)] == t
    res = pd.read_parquet(sweep_run / "result.parquet")
    assert len(res) == 3  # a sweep's result is the whole grid


def test_gradient_stage_starts_at_the_named_design(specs, tmp_path):
    out = tmp_path / "run"
    r = cli("run", str(specs / "tiny-gradient.toml"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    ev = pd.read_parquet(out / "evaluations.parquet")
    assert set(ev.stage) == {"local"} and (ev.xtol_g == 0.002).all()
    start = SensorDesign.named("table4.4")
    first = ev[(ev.generation == 1) & (ev["index"] == 0)].iloc[0]
    assert [first[v] for v in ("Lf", "Wf", "Hm", "wl", "ll")] == pytest.approx(
        [start.Lf, start.Wf, start.Hm, start.wl, start.ll])
    # each SLSQP point comes with one forward-difference neighbour per variable
    assert ev.groupby("generation").size().eq(6).all()
    res = pd.read_parquet(out / "result.parquet")
    assert len(res) == 1 and res.friction_sensitivity.iloc[0] <= first.friction_sensitivity


def test_report_of_a_front(specs, reference, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    before = json.loads((out / "run.json").read_text())
    written = write_report(load_run(str(specs / "tiny-nsga2.toml")), out)
    assert sorted(p.name for p in written) == ["front.png", "hypervolume.png"]
    assert all(p.stat().st_size > 5_000 for p in written)
    after = json.loads((out / "run.json").read_text())
    assert after["report"]["files"] == ["front.png", "hypervolume.png"]
    assert {k: v for k, v in after.items() if k != "report"} == before  # nothing else in run.json changed


def test_report_of_a_sweep_and_through_the_cli(specs, sweep_run):
    r = cli("report", str(specs / "tiny-sweep.toml"), "--out", str(sweep_run))
    assert r.returncode == 0, r.stderr
    assert "sweep.png" in r.stdout and (sweep_run / "sweep.png").stat().st_size > 5_000


def test_report_refuses_an_unfinished_run(specs, tmp_path):
    r = cli("report", str(specs / "tiny-sweep.toml"), "--out", str(tmp_path / "nothing"))
    assert r.returncode == 2 and "not finished" in r.stderr and len(r.stderr.strip().splitlines()) == 1

"""`design`: a datasheet target to specs, an aimed search and a datasheet (issue 22).

The tiny runs are pop 6, one generation, at the issue's 250 g, 2 ms half-sine target. The seeds
of generation 1 are aimed by the 1DOF estimate (latchopt.optimize.seeding); the datasheet's
numbers are checked against `threshold` run on the chosen design.
"""

import json
import math

import numpy as np
import pandas as pd
import pytest
from conftest import cli_forked as cli

from latchopt import SensorDesign
from latchopt.optimize.seeding import SEED_GRID, aimed_designs, cheap_threshold
from latchopt.optimize.specs import load_problem, load_run

TINY = ("--threshold", "250g", "--pulse", "half-sine:2ms", "--pop-size", "6", "--generations", "1", "--polls", "1")


def _problem(tmp_path, body=""):
    p = tmp_path / "p.toml"
    p.write_text('objectives = ["footprint"]\n[variables]\nLf = "table4.3"\nWf = "table4.3"\nHm = "table4.3"\n'
                 'wl = "table4.3"\nll = "table4.3"\n[pulse]\nduration = "2ms"\n[constraint]\ntarget_g = 250\n'
                 'window_g = 5\n' + body)
    return load_problem(p)


@pytest.mark.core
def test_seeds_meet_the_target_by_their_estimate_and_repeat(tmp_path):
    spec = _problem(tmp_path)
    X, aimed = aimed_designs(spec, 8, seed=3)
    assert X.shape == (8, 5) and aimed >= 6  # most Sobol points can be steered by Wf or wl
    assert np.all(X >= np.array(spec.lower)) and np.all(X <= np.array(spec.upper))
    for x in X[:aimed]:
        d = SensorDesign.from_dict(dict(zip(spec.variables, x, strict=True)), base=spec.base_design())
        t = cheap_threshold(d, spec)
        # the bisection ends within the seed grid (0.1 nm): a threshold within a fraction of a g
        assert abs(t - 250.0) < 1.0, (x, t)
    again, n = aimed_designs(spec, 8, seed=3)
    assert n == aimed and np.array_equal(again, X)
    other, _ = aimed_designs(spec, 8, seed=4)
    assert not np.array_equal(other, X)
    # solved values lie on the seed grid: a resumed run elsewhere replays the same generation 1
    steered = X[:aimed] / SEED_GRID
    assert np.any(np.abs(steered - np.round(steered)) < 1e-6, axis=1).all()


def test_design_ends_with_a_feasible_design_and_its_datasheet(tmp_path):
    out = tmp_path / "d"
    r = cli("design", *TINY, "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    assert "generation 1: 6 of 6 designs aimed at 250 g" in r.stderr  # --json: the run's lines on stderr
    assert json.loads(r.stdout) == json.loads((out / "datasheet.json").read_text())  # and stdout is the JSON
    assert oct((out / "datasheet.json").stat().st_mode & 0o777) == "0o644"
    gens = pd.read_parquet(out / "run" / "evaluations.parquet")
    assert gens[gens.generation == 1].feasible.any()  # generation 1 already holds feasible designs
    spec = load_run(str(out / "run.toml"))  # the specs it wrote load as any other
    assert spec.problem.criterion == "full" and spec.options["algorithm.initial"] == "window"
    assert spec.algorithm == "hybrid" and spec.local_method == "pattern" and spec.local_maxiter == 1
    sheet = json.loads((out / "datasheet.json").read_text())
    assert (out / "datasheet.png").stat().st_size > 10_000
    d = sheet["designs"][0]
    assert d["chosen_as"] == "best" and d["within_window"]
    best = pd.read_parquet(out / "run" / "result.parquet").iloc[0]
    assert d["threshold_g"]["0.3"] == best["threshold_g_mu0.3"]  # the same search as the archive's
    assert abs(d["threshold_g"]["0.3"] - 250) <= 5
    assert [round(t * 1e3, 3) for t in d["duration_curve"]["duration_s"]] == [0.5, 0.7, 1, 1.5, 2, 3, 5, 7, 10, 15, 20]
    # 2 ms, the target pulse: the curve's search (0.01 g) brackets the same threshold as the archive's
    assert abs(d["duration_curve"]["threshold_g"][4] - d["threshold_g"]["0.3"]) <= 0.01
    assert d["bias_band"]["etch_bias_m"] == [0.5e-6, 1e-6, 1.5e-6]
    assert set(d["reset"]) == {"rotational-thesis", "vbeam-thesis"} and "buckling_ratio" in d["latch"]
    x = d["cross_axis"]  # off the axis: T(5 deg) is T(0)/cos(5 deg) and a little more (docs/ladder.md)
    assert 1 / math.cos(math.radians(5)) - 1 - 2e-4 < x["spread_5deg"] < 1 / math.cos(math.radians(5)) - 1 + 2e-3
    # the same command again (as text): the finished run is shown, the specs are not rewritten
    before = {p.name: p.stat().st_mtime_ns for p in out.glob("*.toml")}
    again = cli("design", *TINY, "--out", str(out))
    assert again.returncode == 0 and "This run is finished" in again.stdout
    assert "datasheet" in again.stdout and "footprint: " in again.stdout
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*.toml")} == before
    # another target into the same folder is refused, and nothing changes
    other = cli("design", "--threshold", "200g", "--pulse", "half-sine:2ms", "--out", str(out))
    assert other.returncode == 2 and len(other.stderr.strip().splitlines()) == 1
    assert "another design" in other.stderr
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*.toml")} == before


def test_with_a_bias_the_band_is_the_window_and_threshold_agrees(tmp_path):
    """At 1 um the window must hold at 0.5 and 1.5 um too. In the Table 4.3 box no design
    does (T falls ~11 %/um even at the widest beams, so +-27 g over the band at 250 g):
    the command says so and gives the closest design's datasheet, whose band `threshold`
    reproduces on the as-built design."""
    out = tmp_path / "b"
    r = cli("design", *TINY[:4], "--pop-size", "4", "--generations", "1", "--polls", "1", "--bias", "1um",
            "--out", str(out))
    assert r.returncode == 0, r.stderr
    spec = load_run(str(out / "run.toml")).problem
    assert spec.bias_band == (0.5e-6, 1.5e-6) and spec.base["etch_bias"] == 1e-6
    ev = pd.read_parquet(out / "run" / "evaluations.parquet")
    assert {"threshold_g_b0.5um_mu0.3", "threshold_g_b1.5um_mu0.3"} <= set(ev.columns)
    worst = ev[["threshold_g_mu0.3", "threshold_g_b0.5um_mu0.3", "threshold_g_b1.5um_mu0.3"]].sub(250).abs().max(axis=1)
    assert np.allclose(ev.threshold_error_g, worst)
    sheet = json.loads((out / "datasheet.json").read_text())["designs"][0]
    band = sheet["bias_band"]
    assert band["etch_bias_m"] == [0.5e-6, 1e-6, 1.5e-6]
    if not ev.feasible.any():
        assert sheet["chosen_as"] == "closest (infeasible)" and "No design found holds 250 +- 5 g" in r.stdout
    d = sheet["design"]
    sets = [f"--set={k}={d[k]!r}" for k in ("Lf", "Wf", "Hm", "wl", "ll", "youngs_modulus", "density",
                                              "contact_modulus", "contact_poisson")]  # its material too
    for b, t in zip(band["etch_bias_m"], band["threshold_g"]["0.3"], strict=True):
        th = cli("threshold", *sets, f"--set=etch_bias={b!r}", "--pulse", "half-sine:2ms", "--mu", "0.3", "--json",
                 "--xtol", repr(sheet["xtol_g"]))
        assert th.returncode == 0, th.stderr
        assert json.loads(th.stdout)["thresholds"]["0.3"]["threshold_g"] == t, b  # the same search


@pytest.mark.parametrize("argv, field", [
    (("--threshold", "0g"), "--threshold"),
    (("--threshold", "-5"), "--threshold"),
    (("--threshold", "abc"), "--threshold"),
    (("--threshold", "nan"), "--threshold"),
    (("--threshold", "250g", "--tolerance", "300g"), "--tolerance"),
    (("--threshold", "250g", "--minimise", "footprint,speed"), "--minimise"),
    (("--threshold", "250g", "--pulse", "half-sine:2parsecs"), "--pulse"),
    (("--threshold", "250g", "--pulse", "wobble:2ms"), "--pulse"),
    (("--threshold", "250g", "--bias", "2um"), "--bias"),
    (("--threshold", "250g", "--bias", "1s"), "--bias"),
    (("--threshold", "250g", "--band", "0.5um"), "--band"),
    (("--threshold", "250g", "--mu", "0.3,x"), "--mu"),
    (("--threshold", "250g", "--pop-size", "1"), "--pop-size"),
    (("--threshold", "250g", "--generations", "0"), "--generations"),
    (("--threshold", "3e5g"), "--threshold"),
    (("--threshold", "250g", "--mu", "0.3,0.3000001"), "--mu"),
    (("--threshold", "250g", "--minimise", "yield"), "--minimise"),
    (("--threshold", "250g", "--minimise", "duration_spread"), "--minimise"),
    (("--threshold", "250g", "--mu", "0.3", "--minimise", "friction_sensitivity"), "--minimise"),
    (("--threshold", "250g", "--bias", "1um", "--band", "1um"), "--band"),
    (("--threshold", "250g", "--name", ""), "--name"),
    (("--threshold", "250g", "--name", "a/b"), "--name"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, argv, field):
    out = tmp_path / "d"
    r = cli("design", *argv, "--out", str(out))
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()


@pytest.mark.parametrize("make", ["file", "link", "other files"])
def test_a_run_folder_that_cannot_take_the_run_is_refused_before_any_spec_is_written(tmp_path, make):
    out = tmp_path / "d"
    out.mkdir()
    if make == "file":
        (out / "run").write_text("x")
    elif make == "link":
        (out / "run").symlink_to(tmp_path / "nowhere")
    else:
        (out / "run").mkdir()
        (out / "run" / "notes.txt").write_text("mine")
    r = cli("design", *TINY, "--out", str(out))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--out" in r.stderr, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["run"]  # no spec written


def test_help():
    r = cli("design", "--help")
    assert r.returncode == 0 and "--threshold" in r.stdout and "2 % of the threshold" in r.stdout


def test_the_default_tolerance_is_two_percent(tmp_path):
    from argparse import Namespace

    from latchopt.cli.design import _specs

    args = Namespace(threshold="250", tolerance=None, pulse="step:3ms", bias=None, band=None, mu="0.3",
                     minimise="footprint", criterion="first-stop", pop_size=None, generations=None, seed=None,
                     n_jobs=None, name=None, local_maxiter=None)
    name, problem, run, target = _specs(args)
    assert target["tolerance_g"] == 5.0 and name == "design-250g-step-3ms"
    assert 'kind = "step"' in problem and "window_g = 5.0" in problem and "bias_band" not in problem
    assert math.isclose(target["pulse"].duration, 3e-3)
    assert "[survival]" in problem and "reverse_shock_g = 250.0" in problem and "required = true" in problem
    assert 'material = "silicon-110"' in problem  # new design problems name the physical preset
    args.no_survival = True
    assert "[survival]" not in _specs(args)[1]
    args.threshold = "1e5"
    assert _specs(args)[0] == "design-100000g-step-3ms"


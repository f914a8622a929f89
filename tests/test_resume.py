"""End-to-end runs on tiny specs: archive tables, resume after kills, refusals, lock."""

import json
import shutil
import subprocess
import sys

import pandas as pd
import pytest
from conftest import TIMING, table  # noqa: E402
from conftest import cli_forked as cli


def test_archive_tables_and_columns(reference):
    out, r = reference
    ev = pd.read_parquet(out / "evaluations.parquet")
    for col in ["stage", "generation", "index", "Lf", "Wf", "Hm", "wl", "ll", "threshold_g_mu0.3",
                "threshold_g_mu0.6", "friction_sensitivity", "footprint_mm2", "constraint_threshold_window",
                "feasible", "simulations", "seconds", "worker"]:
        assert col in ev.columns
    assert len(ev) == 18 and sorted(ev.generation.unique()) == [1, 2, 3]
    gens = pd.read_parquet(out / "generations.parquet")
    assert list(gens.generation) == [1, 2, 3] and "hypervolume" in gens and gens.hypervolume.is_monotonic_increasing
    res = pd.read_parquet(out / "result.parquet")
    assert len(res) >= 1 and res.feasible.all()
    assert (out / "result.csv").is_file()
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "finished" and meta["seed"] == 3 and "pymoo" in meta["versions"]
    # one progress line per generation
    assert sum("nsga2 " in line and "/3 |" in line for line in r.stdout.splitlines()) == 3


#: two kill points in the default tier (mid-generation, a torn checkpoint write); the other three
#: (~25 s each: a whole tiny run) in the slow tier, which CI runs too
@pytest.mark.parametrize("fault", ["after-evaluation:1", pytest.param("after-evaluation:2", marks=pytest.mark.slow),
                                   "checkpoint-write:2", pytest.param("after-checkpoint:1", marks=pytest.mark.slow),
                                   pytest.param("generation-start:3", marks=pytest.mark.slow)])
def test_resume_after_kill_equals_uninterrupted(reference, specs, tmp_path, fault):
    out = tmp_path / "run"
    pool = ("--n-jobs", "2") if fault == "after-evaluation:1" else ()  # the reference ran on one process
    killed = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), *pool, env={"LATCHOPT_FAULT": fault})
    assert killed.returncode == -9  # SIGKILL, no chance to clean up
    resumed = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    pd.testing.assert_frame_equal(table(out), table(reference[0]))
    pd.testing.assert_frame_equal(pd.read_parquet(out / "result.parquet").drop(columns=TIMING),
                                  pd.read_parquet(reference[0] / "result.parquet").drop(columns=TIMING))
    assert not list(out.glob("*.tmp"))


def test_finished_run_is_shown_and_can_be_extended(reference, specs, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    again = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
    assert again.returncode == 0 and "This run is finished" in again.stdout and "--generations" in again.stdout
    ext = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "4")
    assert ext.returncode == 0, ext.stderr
    ev = pd.read_parquet(out / "evaluations.parquet")
    assert sorted(ev.generation.unique()) == [1, 2, 3, 4]
    pd.testing.assert_frame_equal(ev[ev.generation <= 3].drop(columns=TIMING), table(reference[0]))
    sessions = json.loads((out / "run.json").read_text())["sessions"]
    assert [s["from_generation"] for s in sessions] == [0, 3]  # showing the finished run added none
    assert all("git_commit" in s and "--generations" in sessions[1]["command"] for s in sessions)


def test_foreign_spec_is_refused_and_a_bad_checkpoint_stops_with_one_line(reference, specs, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    other = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--seed", "4")
    assert other.returncode == 2 and "different spec" in other.stderr and "--fresh" in other.stderr
    assert "Traceback" not in other.stderr
    (out / "run.json").unlink()  # only the journal and the checkpoint are left to tell
    ck = out / "checkpoint.json"
    ck.write_bytes(b"garbage")
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "4")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "checkpoint.json" in r.stderr, r.stderr
    assert ck.read_bytes() == b"garbage"  # nothing changed
    # moved aside, the run replays its journal (it was made on this machine) and goes on
    ck.rename(out / "garbage.json")
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "4")
    assert r.returncode == 0, r.stderr
    assert "Rebuilding the search state from the journal" in r.stdout
    ev = pd.read_parquet(out / "evaluations.parquet")
    assert sorted(ev.generation.unique()) == [1, 2, 3, 4]
    pd.testing.assert_frame_equal(ev[ev.generation <= 3].drop(columns=TIMING), table(reference[0]))
    assert json.loads(ck.read_text())["generation"] == 4


def test_fresh_moves_old_results_aside(reference, specs, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--fresh", "--generations", "1")
    assert r.returncode == 0, r.stderr
    aside = [p for p in tmp_path.iterdir() if p.name.startswith("run.old-")]
    assert len(aside) == 1 and (aside[0] / "evaluations.parquet").is_file()
    assert len(pd.read_parquet(out / "evaluations.parquet")) == 6


def test_second_process_is_refused_by_the_lock(specs, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".lock").write_text(str(sleeper.pid))
        r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
        assert r.returncode == 2 and "in use by process" in r.stderr
    finally:
        sleeper.kill()
        sleeper.wait()
    # a stale lock of a dead process is taken over
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "1")
    assert r.returncode == 0, r.stderr


def test_hybrid_runs_ga_then_gradient(specs, tmp_path):
    out = tmp_path / "run"
    r = cli("run", str(specs / "tiny-hybrid.toml"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    ev = pd.read_parquet(out / "evaluations.parquet")
    assert set(ev.stage) == {"ga", "local"}
    local = ev[ev.stage == "local"]
    assert (local.xtol_g == 0.002).all() and len(local) % 6 == 0  # point + 5 finite-difference neighbours
    res = pd.read_parquet(out / "result.parquet")
    assert len(res) == 1
    best_ga = ev[(ev.stage == "ga") & ev.feasible].friction_sensitivity.min()
    assert res.friction_sensitivity.iloc[0] <= best_ga


def test_bad_spec_fails_before_any_simulation(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('problem = "friction-sensitivity"\n[algorithm]\nname = "simplex"\n')
    r = cli("run", str(p))
    assert r.returncode == 2 and "unknown algorithm 'simplex'" in r.stderr and str(p) in r.stderr
    r = cli("run", "no-such-run")
    assert r.returncode == 2 and "known runs" in r.stderr


def test_list_and_show(reference):
    r = cli("list")
    assert r.returncode == 0 and "nsga2-footprint-thesis" in r.stdout and "friction-sensitivity" in r.stdout
    r = cli("show", str(reference[0]))
    assert r.returncode == 0 and "front:" in r.stdout and "generations done: 3" in r.stdout


def test_a_run_moved_to_a_new_name_is_renamed_in_run_json_only(reference, specs, tmp_path):
    """The name is outside the fingerprint: a finished archive moved under a new spec name is the
    same run; run.json takes the new name and records the old one; journal and tables untouched."""
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    shutil.copy(specs / "tiny-nsga2.toml", specs / "renamed-run.toml")
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.name != "run.json"}
    r = cli("run", str(specs / "renamed-run.toml"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "under the name 'tiny-nsga2'" in r.stdout and "This run is finished" in r.stdout
    assert "this run was named before: tiny-nsga2" in r.stdout
    meta = json.loads((out / "run.json").read_text())
    assert meta["name"] == meta["spec"]["name"] == "renamed-run"
    assert [(x["from"], x["to"]) for x in meta["renames"]] == [("tiny-nsga2", "renamed-run")]
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name != "run.json"} == before
    again = cli("run", str(specs / "renamed-run.toml"), "--out", str(out))  # renamed once only
    assert again.returncode == 0 and "under the name" not in again.stdout
    assert len(json.loads((out / "run.json").read_text())["renames"]) == 1
    assert cli("verify", str(out)).returncode == 0


def test_an_unfinished_run_renamed_records_the_old_name_in_its_session(reference, specs, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    shutil.copy(specs / "tiny-nsga2.toml", specs / "renamed-run.toml")
    r = cli("run", str(specs / "renamed-run.toml"), "--out", str(out), "--generations", "4")
    assert r.returncode == 0, r.stderr
    meta = json.loads((out / "run.json").read_text())
    assert meta["name"] == "renamed-run" and "renames" not in meta
    assert meta["sessions"][-1]["renamed_from"] == "tiny-nsga2"
    assert "renamed_from" not in meta["sessions"][0]


@pytest.mark.parametrize("renames", [None, 1, "x", [1], [{"from": 5, "to": "b", "at": "t"}], [{"from": "a"}]])
def test_a_damaged_renames_record_is_refused_in_one_line(reference, specs, tmp_path, renames):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    meta = json.loads((out / "run.json").read_text())
    meta["renames"] = renames
    (out / "run.json").write_text(json.dumps(meta))
    before = (out / "run.json").read_bytes()
    shutil.copy(specs / "tiny-nsga2.toml", specs / "renamed-run.toml")
    r = cli("run", str(specs / "renamed-run.toml"), "--out", str(out))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "renames" in r.stderr, r.stderr
    assert (out / "run.json").read_bytes() == before


def test_a_nameless_run_json_is_not_renamed(reference, specs, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    meta = json.loads((out / "run.json").read_text())
    meta.pop("name")
    (out / "run.json").write_text(json.dumps(meta))
    before = (out / "run.json").read_bytes()
    shutil.copy(specs / "tiny-nsga2.toml", specs / "renamed-run.toml")
    r = cli("run", str(specs / "renamed-run.toml"), "--out", str(out))
    assert r.returncode == 2 and "names no run" in r.stderr and (out / "run.json").read_bytes() == before


def test_an_old_shipped_run_name_says_the_new_one():
    r = cli("show", "nsga2-footprint-full")
    assert r.returncode == 2 and "renamed 'nsga2-footprint'" in r.stderr

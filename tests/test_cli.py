import json
import shutil
from pathlib import Path

import pytest

from latchopt import SensorDesign, simulate


def cli(*args):
    from conftest import cli_forked

    return cli_forked(*args)


def test_simulate_json_and_plot(tmp_path):
    png = tmp_path / "t.png"
    r = cli("simulate", "--design", "design2", "--accel", "120", "--mu", "0.1", "--json", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["latched"] and out["outcome"] == "latched"
    assert out["contact_time_s"] == pytest.approx(1.059e-3, abs=2e-6)
    assert png.stat().st_size > 10_000


def test_set_with_units_simulates_the_changed_design():
    """--set Lf=1.6mm --set wl=7.5um is the API's design2.replace(Lf=1.6e-3, wl=7.5e-6), to the bit."""
    out = json.loads(cli("simulate", "--accel", "120", "--set", "Lf=1.6mm", "--set", "wl=7.5um", "--json").stdout)
    r = simulate(SensorDesign.named("design2").replace(Lf=1.6e-3, wl=7.5e-6), 120, 0.3)
    assert (out["contact_time_s"], out["end_time_s"], out["outcome"]) == (r.contact_time, r.end_time, r.outcome)
    assert out["contact_time_s"] != simulate(SensorDesign.named("design2"), 120, 0.3).contact_time


def test_threshold_json_with_friction_sensitivity():
    r = cli("threshold", "--design", "table4.4", "--mu", "0.3", "0.6", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    t3, t6 = out["thresholds"]["0.3"], out["thresholds"]["0.6"]
    assert {"threshold_g", "simulations", "seconds"} <= set(t3)
    assert out["friction_sensitivity"] == pytest.approx(t6["threshold_g"] / t3["threshold_g"] - 1)


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["simulate", "--accel", "100", "--set", "Lf=-2mm"], "Lf"),
        (["simulate", "--accel", "100", "--set", "Lf=2parsecs"], "unknown unit"),
        (["simulate", "--accel", "100", "--set", "bogus=1"], "unknown design field"),
        (["simulate", "--accel", "100", "--design", "design9"], "unknown design"),
        (["threshold", "--mu", "nan"], "mu"),
    ],
)
def test_errors_are_one_line(args, fragment):
    r = cli(*args)
    assert r.returncode == 2
    assert fragment in r.stderr and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["/etc", "", "empty directory"])
def test_show_refuses_what_is_not_a_run_directory(tmp_path, name):
    if name == "empty directory":
        name = str(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    r = cli("show", name)
    assert r.returncode == 2, r.stdout
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "not started" not in r.stdout and ("not a run directory" in r.stderr or "neither" in r.stderr)
    assert sorted(tmp_path.rglob("*")) == before


def test_show_of_a_run_that_has_not_started(tmp_path):
    """A run named by its spec, whose directory does not exist yet, is "not started"."""
    data = Path(__file__).parent / "data"
    for name in ("tiny-nsga2.toml", "tiny-problem.toml"):
        shutil.copy(data / name, tmp_path / name)
    r = cli("show", str(tmp_path / "tiny-nsga2.toml"))
    assert r.returncode == 0 and "not started" in r.stdout and r.stderr == "", r.stderr
    assert not (tmp_path / "tiny-nsga2").exists()


@pytest.mark.parametrize("arg, message", [
    ("runs/ga-friction", "'runs/ga-friction': is a run directory, not a run spec (its spec is runs/ga-friction.toml, "
                         "or name it 'ga-friction')"),
    ("./README.md", "'./README.md': is not a run spec: its name must end in .toml"),
    ("problems/", "'problems/': is a directory, not a run spec"),
])
def test_run_names_a_spec_not_a_directory_or_another_file(arg, message):
    """A run directory, a folder or a file that is not a .toml spec is named as what it is, in one line."""
    from conftest import cli_forked

    r = cli_forked("run", arg, "--out", "/nonexistent/never-made", cwd=Path(__file__).resolve().parents[1])
    assert r.returncode == 2 and r.stderr == f"error: {message}\n", r.stderr

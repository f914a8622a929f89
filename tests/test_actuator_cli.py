"""``python -m latchopt actuator``: the actuator curves on the command line (issue 15)."""

import json

import pytest
from conftest import cli_forked as cli

from latchopt.actuators.rotational import RotationalActuator, rotation_curve
from latchopt.actuators.vbeam import VBeamActuator
from latchopt.cli import main
from latchopt.cli.actuators import parse_currents
from latchopt.cli.common import UserError


def test_rotational_json_is_the_a21_curve():
    r = cli("actuator", "rotational", "--json")
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    curve = rotation_curve(RotationalActuator())
    assert [p["current_A"] for p in rows] == pytest.approx(list(curve.current), abs=1e-15)
    assert [p["rotation_deg"] for p in rows] == list(curve.rotation_deg)
    for key in ("current_A", "rotation_deg", "peak_temperature_K", "power_W"):
        assert all(key in p for p in rows)
    assert rows[0]["rotation_deg"] == 0 and rows[-1]["rotation_deg"] > 1  # 1.77 deg at 12 mA (A.2.1)


def test_vbeam_with_set_and_plot(tmp_path):
    plot = tmp_path / "v.png"
    r = cli("actuator", "vbeam", "--set", "angle_degrees=2", "--set", "width=4um", "--current", "0:8:3", "--json",
            "--plot", str(plot))
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    a = VBeamActuator.from_degrees(2.0, width=4e-6)
    assert [p["current_A"] for p in rows] == pytest.approx([0.0, 4e-3, 8e-3])
    assert rows[-1]["displacement_m"] == a.operate(8e-3).displacement
    assert plot.stat().st_size > 1000


@pytest.mark.parametrize("text, expected", [
    ("5", [5e-3]), ("5mA", [5e-3]), ("0.002A", [2e-3]), ("0:12mA:13", [i * 1e-3 for i in range(13)]),
    ("1:3:3", [1e-3, 2e-3, 3e-3]), ("0:0.01A:3", [0.0, 5e-3, 1e-2]),
])
def test_current_sweeps(text, expected):
    assert parse_currents("--current", text) == pytest.approx(expected)


@pytest.mark.parametrize("argv, fragment", [
    (["rotational", "--current=-1mA"], "--current"),
    (["rotational", "--current", "0:12mA:0"], "NUM"),
    (["rotational", "--current", "5V"], "'5V'"),
    (["rotational", "--current", "12:1:3"], "START must be below STOP"),
    (["rotational", "--current", "1:2"], "START:STOP:NUM"),
    (["rotational", "--set", "width=0"], "width"),
    (["rotational", "--set", "gap=-2um"], "gap"),
    (["rotational", "--set", "length=2ms"], "length"),
    (["rotational", "--set", "bogus=1"], "bogus"),
    (["vbeam", "--set", "angle_degrees=95"], "angle_degrees"),
    (["vbeam", "--set", "angle_degrees=0"], "angle_degrees"),
    (["vbeam", "--set", "angle_degrees=3deg"], "an angle with its unit goes in angle (angle = 3deg)"),
    (["vbeam", "--set", "angle=3um"], "angle = '3um' is a length, angle needs an angle"),
    (["vbeam", "--variant", "text"], "rotational"),
    (["linear"], "'linear'"),
    (["rotational", "--plot", "x.unknown"], "--plot"),
])
def test_bad_actuator_input_is_one_line(argv, fragment, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(["actuator", *argv])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_parse_currents_refuses_text():
    with pytest.raises(UserError):
        parse_currents("--current", "")


def test_reset_json_is_the_reset_check():
    from latchopt import SensorDesign
    from latchopt.actuators.reset import actuator_named, reset_check

    r = cli("reset", "--design", "table4.4", "--actuator", "rotational-thesis", "--mu", "0.5", "--json")
    assert r.returncode == 0, r.stderr
    (row,) = json.loads(r.stdout)
    c = reset_check(SensorDesign.named("table4.4"), actuator_named("rotational-thesis"), mu=0.5)
    assert row["resettable"] == c.resettable and row["limited_by"] == c.limited_by
    assert row["min_current_A"] == c.min_current and row["requirement"]["force"] == c.requirement.force


@pytest.mark.parametrize("argv, fragment", [
    (["--actuator", "frob"], "'frob'"),
    (["--mu=-1"], "--mu"),
    (["--peak-temperature-limit", "5000"], "--peak-temperature-limit"),
    (["--peak-temperature-limit", "1687.5"], "--peak-temperature-limit"),
    (["--peak-temperature-limit", "boiling"], "--peak-temperature-limit"),
    (["--push-point", "1e-200"], "--push-point = '1e-200' is outside the allowed range"),
    (["--push-point", "3ms"], "--push-point = '3ms' is a time"),
    (["--push-point", "1mm"], "--push-point = '1mm' is outside the allowed range"),
    (["--peak-temperature-limit", "nan"], "--peak-temperature-limit"),
    (["--peak-temperature-limit", "298"], "--peak-temperature-limit"),
    (["--design", "nosuch"], "nosuch"),
    (["--set", "wl=0"], "wl"),
])
def test_bad_reset_input_is_one_line(argv, fragment, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(["reset", *argv])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and fragment in err


def test_a_reset_objective_in_a_problem(tmp_path):
    from latchopt import SensorDesign
    from latchopt.actuators.reset import actuator_named, reset_check
    from latchopt.optimize.evaluation import constraint_vector, evaluate_design
    from latchopt.optimize.specs import load_problem

    p = tmp_path / "p.toml"
    p.write_text('objectives = ["friction_sensitivity", "reset_margin"]\ncriterion = "first-stop"\n'
                 '[variables]\nwl = ["3um", "8um"]\n[reset]\nactuator = "rotational-thesis"\nrequired = true\n'
                 'check_buckling = false\n[constraint]\nwindow_g = 0\n')
    spec = load_problem(p)
    assert spec.reset["mu"] == 0.6  # the larger friction coefficient: friction adds to the reset force
    rec = evaluate_design(spec, (8e-6,))
    # a spec without peak_temperature_limit keeps its earlier meaning, the 823.15 K plastic onset
    assert spec.reset["peak_temperature_limit"] == 823.15
    c = reset_check(SensorDesign.named("design2"), actuator_named("rotational-thesis"), mu=0.6, check_buckling=False,
                    peak_temperature_limit="plastic-onset")
    assert rec["resettable"] == c.resettable and rec["reset_shortfall"] == -c.current_margin
    assert constraint_vector(spec, rec)[0] == (-1.0 if c.resettable else 1.0)
    p.write_text(p.read_text().replace('actuator = "rotational-thesis"', 'actuator = "piezo"'))
    with pytest.raises(Exception, match="reset.actuator"):
        load_problem(p)


def test_a_sweep_study_writes_its_table_and_plot(tmp_path, capsys):
    import pandas as pd

    from latchopt.actuators.rotational import current_for_power

    out = tmp_path / "study"
    assert main(["actuator", "rotational", "--sweep", "offset=2um:6um:3", "--power", "50mW", "--out", str(out)]) == 0
    df = pd.read_csv(out / "study.csv")
    assert list(df.offset_m) == pytest.approx([2e-6, 4e-6, 6e-6])
    p = current_for_power(RotationalActuator(offset=4e-6), 0.05)
    assert df.rotation_deg[1] == pytest.approx(p.rotation_deg, rel=1e-12) and df.power_W[1] == pytest.approx(0.05)
    assert (out / "study.png").stat().st_size > 1000
    capsys.readouterr()
    # nothing is overwritten
    assert main(["actuator", "rotational", "--sweep", "offset=2um:6um:3", "--power", "50mW", "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err


@pytest.mark.parametrize("argv, fragment", [
    (["--sweep", "bogus=1:2:3"], "bogus"),
    (["--sweep", "length=1um:2um"], "START:STOP:NUM"),
    (["--sweep", "length=3ms:4ms:2", "--power", "1mW"], "time"),
    (["--sweep", "length=400um:100um:3", "--power", "1mW"], "START must be below STOP"),
    (["--sweep", "length=100um:400um:3", "--power", "5mA"], "--power"),
    (["--power", "50mW"], "--sweep"),
    (["--sweep", "length=100um:400um:3"], "--current"),
])
def test_bad_sweeps_are_one_line(argv, fragment, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(["actuator", "rotational", *argv])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and fragment in err, err
    assert list(tmp_path.iterdir()) == []


def test_the_free_rotation_balances_the_beams_end_moments():
    """At the free rotation, the axial forces' moment 2 F_b r1 equals the beams' bending moments
    2 x 4 E I theta / L (Eq 4.65-4.67): the axial force of score_rotational is the model's own."""
    from latchopt.optimize.actuator import score_rotational

    a = RotationalActuator(length=400e-6, width=5e-6, offset=3e-6)
    s = score_rotational(a, 0.05)
    from latchopt.actuators.rotational import current_for_power

    theta = current_for_power(a, 0.05).rotation
    assert 2 * s.axial_force * a.offset == pytest.approx(2 * 4 * a.youngs_modulus * a.inertia * theta / a.length,
                                                         rel=1e-9)
    assert s.stress == pytest.approx(s.axial_force / a.area + 2 * a.youngs_modulus * a.width * theta / a.length)
    assert s.buckling_ratio > 1  # Section 4.8.1: free deflection "generally limited by buckling"


def test_optimize_writes_its_archive_and_refuses_to_overwrite(tmp_path, capsys):
    import pandas as pd

    out = tmp_path / "opt"
    argv = ["actuator", "rotational", "--optimize", "--power", "50mW", "--generations", "2", "--pop-size", "6",
            "--out", str(out)]
    assert main(argv) == 0
    ev, best = pd.read_csv(out / "evaluations.csv"), pd.read_csv(out / "result.csv").iloc[0]
    assert len(ev) == 12 and best.feasible and best.buckling_ratio <= 1 and best.peak_temperature_K <= 823.15
    assert best.rotation_per_mW == pytest.approx(best.rotation_deg / 50)
    assert json.loads((out / "optimisation.json").read_text())["seed"] == 1
    capsys.readouterr()
    assert main(argv) == 2 and "exists" in capsys.readouterr().err


@pytest.mark.parametrize("argv, fragment", [
    (["rotational", "--optimize", "--out", "x"], "--power"),
    (["rotational", "--optimize", "--power", "50mW"], "--out"),
    (["vbeam", "--optimize", "--power", "50mW", "--out", "x"], "rotational"),
    (["rotational", "--optimize", "--power", "50mW", "--out", "x", "--generations", "0"], "--generations"),
    (["rotational", "--optimize", "--power", "5mA", "--out", "x"], "--power"),
    (["rotational", "--optimize", "--power", "50mW", "--out", "x", "--current", "5mA"], "--current"),
    (["rotational", "--optimize", "--power", "50mW", "--out", "x", "--ambient", "vacuum"], "--ambient"),
    (["rotational", "--seed", "3"], "--seed"),
    (["rotational", "--sweep", "offset=1um:2um:2", "--power", "50mW", "--current", "5mA"], "--current"),
    (["rotational", "--sweep", "offset=1um:2um:2", "--power", "50mW", "--plot", "a.png"], "--plot"),
])
def test_bad_optimize_input_is_one_line(argv, fragment, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(["actuator", *argv])
    out, err = capsys.readouterr()
    assert code == 2 and len(err.strip().splitlines()) == 1 and fragment in err, err
    assert list(tmp_path.iterdir()) == []


def test_the_archived_actuator_optimum_is_reproduced():
    """runs/actuator-studies/rotational-opt-50mW: the committed model gives its best design the archived score."""
    from pathlib import Path

    import pandas as pd

    from latchopt.optimize.actuator import score_rotational

    path = Path(__file__).resolve().parents[1] / "runs" / "actuator-studies" / "rotational-opt-50mW"
    best = pd.read_csv(path / "result.csv").iloc[0]
    meta = json.loads((path / "optimisation.json").read_text())
    a = RotationalActuator(length=best.length_m, width=best.width_m, offset=best.offset_m)
    s = score_rotational(a, meta["power_W"])
    assert s.rotation_deg == pytest.approx(best.rotation_deg, rel=1e-9)
    assert s.buckling_ratio == pytest.approx(best.buckling_ratio, rel=1e-9) and best.feasible
    assert meta["command"].startswith("python -m latchopt actuator rotational --optimize")


def test_a_runaway_point_is_recorded_not_fatal(capsys):
    """150 mW has no steady state at L = 100 um: the study marks that point and goes on."""
    assert main(["actuator", "rotational", "--sweep", "length=100um:800um:3", "--power", "150mW", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["runaway"] for r in rows] == [True, False, False] and rows[2]["rotation_deg"] > 0


def test_the_v_beam_angle_takes_an_angle_unit():
    import math

    assert VBeamActuator(angle="2deg").angle == pytest.approx(VBeamActuator.from_degrees(2.0).angle, rel=1e-15)
    assert VBeamActuator(angle="0.05rad").angle == 0.05 and VBeamActuator(angle=0.05).angle == 0.05
    assert VBeamActuator().replace(angle="3deg").angle == pytest.approx(math.radians(3.0), rel=1e-15)


@pytest.mark.parametrize("value, expected", [('"melting"', 1687.0), ('" Plastic-Onset "', 823.15), ("900.0", 900.0),
                                             ("900", 900.0)])
def test_a_spec_names_its_reset_temperature_limit(tmp_path, value, expected):
    from latchopt.optimize.specs import load_problem

    p = tmp_path / "p.toml"
    p.write_text('objectives = ["friction_sensitivity", "reset_margin"]\n[variables]\nwl = ["3um", "8um"]\n'
                 f'[reset]\nactuator = "vbeam-thesis"\npeak_temperature_limit = {value}\n')
    assert load_problem(p).reset["peak_temperature_limit"] == expected


@pytest.mark.parametrize("value, fragment", [('"melt"', "give a temperature in K (a bare number) or one of melting"),
                                             ('"900K"', "give a temperature in K (a bare number)"),
                                             ("2000.0", "is outside the allowed range"), ("true", "must be a number")])
def test_a_bad_reset_temperature_limit_in_a_spec_is_one_line(tmp_path, value, fragment):
    from latchopt.errors import SpecError
    from latchopt.optimize.specs import load_problem

    p = tmp_path / "p.toml"
    p.write_text('objectives = ["friction_sensitivity", "reset_margin"]\n[variables]\nwl = ["3um", "8um"]\n'
                 f'[reset]\nactuator = "vbeam-thesis"\npeak_temperature_limit = {value}\n')
    with pytest.raises(SpecError) as info:
        load_problem(p)
    assert "\n" not in str(info.value) and fragment in str(info.value) and "p.toml" in str(info.value), str(info.value)


def test_the_reset_command_gives_a_pulsed_reset():
    from conftest import cli_forked

    r = cli_forked("reset", "--actuator", "vbeam-thesis", "--pulse-width", "1ms", "--json")
    assert r.returncode == 0, r.stderr
    pulse = json.loads(r.stdout)[0]["pulse"]
    assert pulse["quasi_static"] and pulse["resettable"] and pulse["width_s"] == 1e-3
    assert pulse["floor_K"] < pulse["peak_temperature_K"] < pulse["steady_peak_temperature_K"]
    assert pulse["current_A"] > pulse["steady_current_A"]
    r = cli_forked("reset", "--actuator", "vbeam-thesis", "--pulse-width", "20us")
    assert r.returncode == 0 and "shorter than 10 periods of the latch" in r.stdout, r.stdout
    for bad, fragment in ((["--pulse-width", "1um"], "is a length"), (["--pulse-width", "0"], "outside"),
                          (["--actuator", "rotational-thesis", "--pulse-width", "1ms"], "modelled for the V-beam")):
        r = cli_forked("reset", *bad)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and fragment in r.stderr, r.stderr

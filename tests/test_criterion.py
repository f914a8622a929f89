"""The latch criterion: "full" (the whole shock event) against "first-stop" (A.2.5).

Limits and closed forms of the full criterion, computed here independently of the library:
the quasi-static threshold of a slow half-sine, the energy bound of a step, the agreement
with the first-stop rule where the mass stops after the pulse, and energy that only falls
once the pulse is over.
"""

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import cli_forked as cli
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

from latchopt import SensorDesign, Tolerances, latch_threshold, simulate
from latchopt.model.design import TABLE_4_3_BOUNDS
from latchopt.model.pulses import G, half_sine, step
from latchopt.model.threshold import quasi_static_threshold
from latchopt.optimize.evaluation import evaluate_design
from latchopt.optimize.specs import load_run

REPO = Path(__file__).parent.parent


def _latch_resistance(lp, mu):
    """k y + 2 F(y) (N): the latch slaved to the mass by the contact geometry, in static
    equilibrium with friction (Eq 4.13, one factor per latch), written out here again."""
    def force(y):
        s = (lp.ybar - y) / (2 * lp.r)
        c = math.sqrt(1 - s * s)
        return 2 * lp.kl * (2 * lp.r * c - lp.r - lp.di) * (s + mu * c) / (c - mu * s)
    return force


def _quasi_static_g(lp, mu):
    force = _latch_resistance(lp, mu)
    best = minimize_scalar(lambda y: -(lp.k * y + force(y)), bounds=(lp.yc, lp.ybar), method="bounded",
                           options={"xatol": 1e-12})
    return -best.fun / (lp.M * G)


def test_full_is_the_default_and_first_stop_stays_available(design2):
    full = latch_threshold(design2, 0.3)
    assert full.criterion == "full"
    assert full.threshold_g == latch_threshold(design2, 0.3, criterion="full").threshold_g
    thesis = latch_threshold(design2, 0.3, criterion="first-stop")
    assert thesis.criterion == "first-stop"
    # the mass stops at 1.80 ms with the drive still rising to its 2.95 ms peak: under the
    # whole event it is pushed on, so the physical threshold is lower
    assert full.threshold_g < thesis.threshold_g - 1.0
    assert simulate(design2, thesis.threshold_g - 0.05, 0.3, criterion="first-stop").outcome == "stopped"
    assert simulate(design2, thesis.threshold_g - 0.05, 0.3).latched


def test_first_stop_is_the_pre_criterion_code_bit_for_bit():
    """Thresholds and simulations that the code before the criterion (b1f32ee) computed on 16
    NSGA-II designs (tests/data/make_first_stop_pins.py) come out to the last bit."""
    pins = json.loads((REPO / "tests" / "data" / "first_stop_pins.json").read_text())
    for pin in pins["pins"]:
        design = SensorDesign.named("design2").replace(**pin["design"])
        r = latch_threshold(design, pin["mu"], criterion="first-stop")
        assert (r.threshold_g, r.simulations) == (pin["threshold_g"], pin["simulations"])
        for run in pin["runs"]:
            s = simulate(design, run["accel_g"], pin["mu"], criterion="first-stop")
            assert {k: getattr(s, k) for k in ("outcome", "end_time", "end_travel", "steps", "contact_losses")} \
                == {k: run[k] for k in ("outcome", "end_time", "end_travel", "steps", "contact_losses")}


def test_first_stop_records_keep_the_archived_columns():
    spec = load_run(str(REPO / "runs" / "hybrid-friction-thesis.toml"))
    assert spec.problem.criterion == "first-stop"
    table = pd.read_parquet(REPO / "runs" / "hybrid-friction-thesis" / "evaluations.parquet")
    row = table[table["latches"]].iloc[0]
    rec = evaluate_design(spec.problem, tuple(float(row[v]) for v in spec.problem.variables))
    assert "criterion" not in rec and set(rec) <= set(table.columns) | {"worker"}


def test_a_slow_half_sine_latches_at_the_quasi_static_threshold(design2):
    lp = design2.lumped()
    period = 1 / lp.natural_frequency
    duration = 21 * period  # >= 20 sensor periods
    qs = _quasi_static_g(lp, 0.3)
    assert quasi_static_threshold(design2, 0.3) == pytest.approx(qs, rel=1e-9)
    full = latch_threshold(design2, 0.3, pulse=half_sine(duration))
    assert full.threshold_g == pytest.approx(qs, rel=0.01)
    # and the first-stop rule, which ends the run where the mass first stops, is far off
    thesis = latch_threshold(design2, 0.3, pulse=half_sine(20e-3), criterion="first-stop")
    assert thesis.threshold_g > 2 * qs


def test_a_step_latches_at_its_energy_bound(design2):
    """A step drive does work M a y; latching needs k ybar^2/2 plus the latch's resistance
    integrated over the contact travel. The full threshold sits on that bound (bounces and
    latch friction cost a little more) and below the quasi-static one."""
    lp = design2.lumped()
    force = _latch_resistance(lp, 0.3)
    work = 0.5 * lp.k * lp.ybar**2 + quad(force, lp.yc, lp.ybar)[0]
    bound = work / (lp.M * G * lp.ybar)
    full = latch_threshold(design2, 0.3, pulse=step(50e-3)).threshold_g
    assert bound <= full <= bound * 1.005
    assert full < _quasi_static_g(lp, 0.3)


def test_first_stop_and_full_agree_when_the_mass_stops_after_the_pulse(design2):
    pulse = half_sine(1e-3)
    thesis = latch_threshold(design2, 0.3, pulse=pulse, criterion="first-stop")
    stop = simulate(design2, thesis.bracket[0], 0.3, pulse=pulse, criterion="first-stop")
    assert stop.outcome == "stopped" and stop.end_time > pulse.duration  # the premise
    full = latch_threshold(design2, 0.3, pulse=pulse)
    assert abs(full.threshold_g - thesis.threshold_g) <= 0.01


@pytest.mark.parametrize("duration", [2e-3, 5.9e-3, 20e-3])
def test_full_never_exceeds_first_stop(optimum, duration):
    pulse = half_sine(duration)
    full = latch_threshold(optimum, 0.3, pulse=pulse).threshold_g
    thesis = latch_threshold(optimum, 0.3, pulse=pulse, criterion="first-stop").threshold_g
    assert full <= thesis + 0.01


def _energy(lp, tr):
    """Total mechanical energy (J): mass, spring, two latches, two contact springs."""
    delta = np.maximum(2 * lp.r - np.hypot(lp.ybar - tr.y, lp.r + lp.di + tr.x), 0.0)
    return (0.5 * lp.M * tr.v**2 + 0.5 * lp.k * tr.y**2 + lp.kl * tr.x**2 + lp.m * tr.u**2
            + lp.kc * delta**2)


def test_energy_only_falls_after_the_pulse_and_the_proof_holds(design2):
    lp = design2.lumped()
    pulse = half_sine(1e-3)  # the mass reaches the latch as the pulse ends, then is pushed back
    r = simulate(design2, 72.9, 0.3, pulse=pulse, trajectory=True)
    assert r.outcome == "not latched" and r.reason and r.end_time > 1.4e-3
    tr = r.trajectory[r.trajectory.t > pulse.duration]
    e = _energy(lp, tr).to_numpy()
    # non-increasing to the integrator's accuracy (the contact potential is resolved to
    # ~1e-6 of the total at rtol 1e-4)
    rise = np.max(e - np.minimum.accumulate(e))
    assert rise < 1e-5 * e[0]
    assert e[-1] < 0.5 * lp.k * lp.ybar**2  # the proof it stopped on
    assert r.max_travel < lp.ybar


def test_outcomes_of_the_issue_examples(design2):
    long = half_sine(20e-3)
    assert simulate(design2, 200, 0.3, pulse=long).latched
    assert simulate(design2, 200, 0.3, pulse=long, criterion="first-stop").outcome == "stopped"
    quiet = simulate(design2, 0.0, 0.3)
    assert quiet.outcome == "not latched" and quiet.end_travel == 0.0
    assert quiet.reason == "after the pulse the free mass cannot reach the latch again"


def test_bad_criterion_is_refused(design2):
    with pytest.raises(ValueError, match="unknown criterion 'last-stop'"):
        simulate(design2, 100, 0.3, criterion="last-stop")
    with pytest.raises(ValueError, match="needs the 2dof or the 1dof-single model"):
        latch_threshold(design2, 0.3, model="1dof", criterion="full")
    # the 1DOF models carry the first-stop rule only, and take it by default
    assert latch_threshold(design2, 0.3, model="1dof-single").criterion == "first-stop"


def _random_designs(n, seed):
    rng = np.random.default_rng(seed)
    base = SensorDesign.named("design2")
    out = []
    while len(out) < n:
        try:
            out.append(base.replace(**{k: rng.uniform(*TABLE_4_3_BOUNDS[k]) for k in ("Lf", "Wf", "Hm", "wl", "ll")}))
        except ValueError:
            continue
    return out


def _tightening_moves(design, mu=0.3):
    a = latch_threshold(design, mu)
    if not a.latches:
        return 0.0
    b = latch_threshold(design, mu, tolerances=Tolerances().scaled(0.1), guess_g=a.threshold_g)
    return abs(a.threshold_g - b.threshold_g)


def test_full_thresholds_converge_design2(design2):
    assert _tightening_moves(design2) < 0.01


@pytest.mark.slow
def test_full_thresholds_converge_table44_and_random_designs(optimum):
    # ten random designs that latch below 1000 g (a design that does not has no threshold to move)
    latching = [d for d in _random_designs(14, seed=13) if latch_threshold(d, 0.3).latches][:10]
    assert len(latching) == 10
    moves = [_tightening_moves(d) for d in [optimum, *latching]]
    assert max(moves) < 0.01, json.dumps(moves)


# ---- command line: --criterion, --pulse, curve ------------------------------------------------
def test_cli_criterion_and_pulse_forms(tmp_path):
    r = cli("simulate", "--accel", "200", "--pulse", "half-sine:20ms", "--json")
    assert r.returncode == 0, r.stderr
    full = json.loads(r.stdout)
    assert full["criterion"] == "full" and full["latched"] and full["pulse"] == {"kind": "half-sine",
                                                                                   "duration_s": 20e-3}
    r = cli("simulate", "--accel", "200", "--pulse", "half-sine", "--duration", "20", "--criterion", "first-stop",
            "--json")
    thesis = json.loads(r.stdout)
    assert thesis["outcome"] == "stopped" and thesis["reason"].startswith("the mass stopped")
    trace = tmp_path / "trace.csv"
    t = np.linspace(0, 5.9e-3, 60)
    a = np.sin(np.pi * t / 5.9e-3)
    trace.write_text("t,a\n" + "".join(f"{ti!r},{ai!r}\n" for ti, ai in zip(t.tolist(), a.tolist(), strict=True)))
    r = cli("threshold", "--mu", "0.3", "--pulse", str(trace), "--json")
    assert r.returncode == 0, r.stderr
    sampled_t = json.loads(r.stdout)["thresholds"]["0.3"]["threshold_g"]
    half = latch_threshold(SensorDesign.named("design2"), 0.3).threshold_g
    assert sampled_t == pytest.approx(half, abs=1.0)  # 60 samples of the same half-sine


@pytest.mark.parametrize("args, words", [
    (["--pulse", "square"], ["--pulse", "'square'", "is not a pulse"]),
    (["--pulse", "half-sine:0ms"], ["--pulse duration", "'0ms'"]),
    (["--pulse", "half-sine:-2ms"], ["--pulse duration", "'-2ms'"]),
    (["--pulse", "half-sine:2um"], ["--pulse duration", "length"]),
    (["--pulse", "half-sine:2ms", "--duration", "3"], ["gives a duration"]),
    (["--criterion", "last-stop"], ["--criterion", "'last-stop'"]),
    (["--model", "1dof", "--criterion", "full"], ["--criterion", "2dof"]),
])
def test_cli_bad_pulse_or_criterion_is_one_line(args, words):
    r = cli("threshold", *args)
    assert r.returncode == 2 and r.stdout == ""
    line = r.stderr.strip()
    assert "\n" not in line and all(w in line for w in words), line


@pytest.mark.parametrize("content, words", [
    ("", ["at least two samples"]),
    ("t,a\n0,0\n0.001,abc\n", ["line 3", "a = 'abc'"]),
    ("0,0\n0.002,1\n0.001,0\n", ["line 3", "does not increase"]),
    ("0,0\n0.001,nan\n", ["line 2", "not a finite number"]),
    ("0,0,1\n0.001,1,2\n", ["line 1", "two columns"]),
    ("0,0\n0.001,0\n", ["zero everywhere"]),
    ("0.001,1\n0.002,1\n", ["line", "starts at t = 0"]),
    ("0,1\n1000,1\n", ["lasts 1000 s", "at most 10 s"]),
    ("t_ms,a\n0,0\n1,1\n", ["line 1", "'t_ms'", "seconds"]),
])
def test_cli_bad_pulse_file_is_one_line(tmp_path, content, words):


    trace = tmp_path / "trace.csv"
    trace.write_text(content)
    r = cli("simulate", "--accel", "100", "--pulse", str(trace))
    assert r.returncode == 2
    line = r.stderr.strip()
    assert "\n" not in line and str(trace) in line and all(w in line for w in words), line


def test_curve_command_writes_table_plot_and_json(tmp_path):


    out = tmp_path / "curve"
    r = cli("curve", "--design", "design2", "--mu", "0.3", "--shortest", "1", "--longest", "30ms",
            "--points", "2", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    rows = {(row["duration_s"], row["criterion"]): row["threshold_g"] for row in obj["rows"]}
    assert set(rows) == {(d, c) for d in (1e-3, 30e-3) for c in ("full", "first-stop")}
    assert rows[(1e-3, "full")] == pytest.approx(rows[(1e-3, "first-stop")], abs=0.01)
    assert rows[(30e-3, "full")] == pytest.approx(obj["quasi_static_g"], rel=0.01)
    assert rows[(30e-3, "full")] < rows[(30e-3, "first-stop")]
    assert obj["period_s"] == pytest.approx(1 / SensorDesign.named("design2").lumped().natural_frequency)
    table = pd.read_csv(out / "curve.csv")
    assert len(table) == 4 and (out / "curve.png").stat().st_size > 10_000
    assert "[curve]" in r.stderr  # progress, one line per threshold


def test_curve_refuses_bad_grids_before_any_simulation(tmp_path):


    (tmp_path / "y").mkdir()
    (tmp_path / "y" / "curve.png").mkdir()  # an output file that cannot be written
    for args, word in ((["--shortest", "5ms", "--longest", "1ms"], "--shortest"), (["--points", "1"], "--points"),
                       (["--pulse", "trace.csv"], "--pulse"), (["--longest", "3kg"], "--longest"),
                       (["--out", str(tmp_path / "y")], "curve.png")):
        r = cli("curve", "--out", str(tmp_path / "x"), *args)
        assert r.returncode == 2 and word in r.stderr and "\n" not in r.stderr.strip(), r.stderr
        assert not (tmp_path / "x").exists() and not (tmp_path / "y" / "curve.csv").exists()


# ---- problem specs: criterion, pulse kinds and several durations ------------------------------
def _spec(tmp_path, extra):
    from latchopt.optimize.specs import load_problem

    p = tmp_path / "p.toml"
    p.write_text('name = "p"\nobjectives = ["friction_sensitivity", "duration_spread"]\n' + extra +
                 '[variables]\nwl = ["3um", "4um"]\n[fixed]\nbase = "table4.4"\n[friction]\nmu = [0.3, 0.6]\n')
    return load_problem(p)


def test_several_durations_give_worst_case_objectives_and_the_spread(tmp_path, optimum):
    spec = _spec(tmp_path, '[pulse]\nduration = ["5.9ms", "2ms"]\n')
    assert spec.criterion == "full" and spec.durations == (5.9e-3, 2e-3)
    assert spec.to_dict()["pulse_durations"] == (5.9e-3, 2e-3) and spec.to_dict()["criterion"] == "full"
    rec = evaluate_design(spec, (3e-6,))
    t = {(d, mu): latch_threshold(optimum, mu, pulse=half_sine(d)).threshold_g for d in (5.9e-3, 2e-3)
         for mu in (0.3, 0.6)}
    assert rec["threshold_g_T5.9ms_mu0.3"] == t[(5.9e-3, 0.3)] and rec["threshold_g_T2ms_mu0.6"] == t[(2e-3, 0.6)]
    assert rec["threshold_g_mu0.3"] == t[(5.9e-3, 0.3)]  # the nominal (first) duration
    assert rec["friction_sensitivity"] == max(t[(d, 0.6)] / t[(d, 0.3)] - 1 for d in (5.9e-3, 2e-3))
    assert rec["threshold_error_g"] == max(abs(t[(d, 0.3)] - 100) for d in (5.9e-3, 2e-3))
    assert rec["duration_spread_g"] == abs(t[(5.9e-3, 0.3)] - t[(2e-3, 0.3)])
    assert rec["criterion"] == "full"


def test_spec_pulse_kinds_and_a_sampled_file(tmp_path):
    spec = _spec(tmp_path, 'criterion = "first-stop"\n[pulse]\nkind = "step"\nduration = ["10ms", "20ms"]\n')
    assert [p.kind for p in spec.pulses()] == ["step", "step"] and spec.criterion == "first-stop"
    (tmp_path / "trace.csv").write_text("t,a\n0,0\n0.001,1\n0.002,0\n")
    from latchopt.optimize.specs import load_problem

    p = tmp_path / "q.toml"
    p.write_text('[variables]\nwl = ["3um", "4um"]\n[fixed]\nbase = "table4.4"\n[pulse]\nkind = "sampled"\n'
                 'file = "trace.csv"\n')
    spec = load_problem(p)
    (pulse,) = spec.pulses()
    assert pulse.kind == "sampled" and pulse.duration == 0.002 and spec.pulse_samples[1] == (0.0, 1.0, 0.0)


def test_run_json_records_the_criterion(specs, tmp_path):
    # the tiny specs run the thesis rule to be cheap; this run takes the default, "full"
    for name in ("tiny-problem.toml", "tiny-nsga2.toml"):
        text = (specs / name).read_text()
        (tmp_path / name).write_text(text.replace('criterion = "first-stop"\n', ""))
    assert 'criterion = "first-stop"' not in (tmp_path / "tiny-problem.toml").read_text()
    out = tmp_path / "run"
    r = cli("run", str(tmp_path / "tiny-nsga2.toml"), "--out", str(out), "--generations", "1", "--pop-size", "2")
    assert r.returncode == 0, r.stderr
    meta = json.loads((out / "run.json").read_text())
    assert meta["criterion"] == "full" and meta["spec"]["problem"]["criterion"] == "full"
    assert (pd.read_parquet(out / "evaluations.parquet")["criterion"] == "full").all()

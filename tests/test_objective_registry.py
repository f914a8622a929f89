"""The objective registry: declarations that own their behaviour, and the plan they are handed.

An evaluation reads the spec once, into a frozen Plan; every objective computes from the plan
and the Results of its evaluations, never from the spec. A new objective is one declaration
and its function (registered here, in the test alone), and shared thresholds are found once.
"""

import dataclasses
import math

import pytest

from latchopt.fab import robust
from latchopt.model.design import SensorDesign
from latchopt.model.pulses import half_sine
from latchopt.model.threshold import ThresholdResult
from latchopt.optimize import evaluation as evaluation_module
from latchopt.optimize.evaluation import LatchProblem, constraint_vector, evaluate_design, objective_vector
from latchopt.optimize.objectives import (
    NEEDS,
    OBJECTIVES,
    WINDOW_CONSTRAINT_COLUMN,
    BiasPlan,
    Objective,
    Plan,
    Results,
    Thresholds,
    non_latching_threshold,
    register,
    unregister,
)
from latchopt.optimize.specs import ProblemSpec, SpecError, load_problem

DESIGN2 = SensorDesign.named("design2")


def _spec(tmp_path, body: str, name: str = "p.toml") -> ProblemSpec:
    p = tmp_path / name
    p.write_text(body)
    return load_problem(p)


# ---- a toy objective through the registry alone ------------------------------------------------
def mean_threshold(plan, results):
    """The mean of T over the plan's friction coefficients at the nominal pulse (g)."""
    row = results.thresholds.grid[0]
    return {"mean_threshold_g": sum(row) / len(row)}


MEAN_THRESHOLD = Objective("mean_threshold", "mean_threshold_g", "mean threshold over µ", "g",
                           lambda problem: non_latching_threshold(problem.max_g), compute=mean_threshold,
                           needs=("thresholds",))


@pytest.fixture
def toy():
    register(MEAN_THRESHOLD)
    yield MEAN_THRESHOLD
    unregister(MEAN_THRESHOLD.name)


def test_a_new_objective_is_one_declaration_and_its_function(tmp_path, toy):
    spec = _spec(tmp_path, 'objectives = ["mean_threshold", "footprint"]\ncriterion = "first-stop"\n'
                           '[variables]\nwl = ["3um", "4um"]\n[fixed]\nbase = "table4.4"\n[friction]\n'
                           'mu = [0.3, 0.45, 0.6]\n[constraint]\nwindow_g = 10\n')
    rec = evaluate_design(spec, (3e-6,))
    t = [rec[f"threshold_g_mu{m:g}"] for m in (0.3, 0.45, 0.6)]
    assert rec["mean_threshold_g"] == sum(t) / 3 and 90 < rec["mean_threshold_g"] < 110
    assert objective_vector(spec, rec) == [rec["mean_threshold_g"], rec["footprint_mm2"]]
    # an objective of the thresholds alone: after the thesis' ones, before the design's
    keys = list(rec)
    assert keys.index("friction_sensitivity") < keys.index("mean_threshold_g") < keys.index("footprint_mm2")
    # and pymoo sees it as any other
    out: dict = {}
    LatchProblem(spec, lambda X: [rec for _ in X])._evaluate([[3e-6]], out)
    assert out["F"].tolist() == [[rec["mean_threshold_g"], rec["footprint_mm2"]]]
    assert out["G"].tolist() == [constraint_vector(spec, rec)]
    # its penalty stands in for a design that does not latch in a problem without a window
    assert objective_vector(dataclasses.replace(spec, window_g=0.0), {**rec, "latches": False})[0] == 10_000


def test_an_unregistered_objective_is_unknown_to_specs(tmp_path):
    assert "mean_threshold" not in OBJECTIVES
    with pytest.raises(SpecError, match="unknown objective 'mean_threshold'"):
        _spec(tmp_path, 'objectives = ["mean_threshold"]\n[variables]\nwl = ["3um", "4um"]\n')


def test_register_refuses_what_it_cannot_run(toy):
    with pytest.raises(ValueError, match="registered already"):
        register(MEAN_THRESHOLD)
    with pytest.raises(ValueError, match="needs"):
        register(dataclasses.replace(MEAN_THRESHOLD, name="other", column="other_g", needs=("telepathy",)))
    with pytest.raises(ValueError, match="footprint_mm2"):
        register(dataclasses.replace(MEAN_THRESHOLD, name="other", column="footprint_mm2"))
    assert register(MEAN_THRESHOLD, replace=True) is MEAN_THRESHOLD


def test_every_objective_declares_its_needs_and_columns():
    assert list(OBJECTIVES)[:8] == ["friction_sensitivity", "footprint", "threshold_error", "duration_spread",
                                    "bias_sensitivity", "threshold_spread", "yield", "reset_margin"]
    for o in OBJECTIVES.values():
        assert set(o.needs) <= set(NEEDS) and o.column in o.columns and callable(o.compute), o.name
    assert OBJECTIVES["footprint"].needs == ()  # the design alone
    assert OBJECTIVES["threshold_spread"].needs == ("thresholds", "spread")  # the shared table, and its grid


# ---- a fake physics: thresholds that count their searches --------------------------------------
def _t(design, mu, pulse) -> float:
    """T falls with the bias and rises with mu and the pulse's length."""
    return 100.0 - 10e6 * design.etch_bias + 20.0 * mu + 1e3 * pulse.duration


def _fake_threshold(design, mu, *, pulse, xtol_g=0.01, max_g=1000.0, criterion=None, **_):
    """A threshold search of the fake physics, counted as (bias nm, mu, duration)."""
    t = _t(design, mu, pulse)
    _fake_threshold.calls.append((round(design.etch_bias * 1e9), mu, pulse.duration))
    latches = t < max_g
    return ThresholdResult(t if latches else math.inf, (t - xtol_g, t), 1, 0.0, latches, mu, "fake")


_fake_threshold.calls = []


@pytest.fixture
def fake_physics(monkeypatch):
    _fake_threshold.calls = []
    monkeypatch.setattr(evaluation_module, "latch_threshold", _fake_threshold)
    monkeypatch.setattr(robust, "latch_threshold", _fake_threshold)
    monkeypatch.setattr(robust, "_latches", lambda device, amplitude, mu, pulse, criterion, damping=0.0:
                        _t(device, mu, pulse) <= amplitude)
    return _fake_threshold.calls


EVERY_OBJECTIVE = (
    'objectives = ["friction_sensitivity", "footprint", "threshold_error", "duration_spread", "bias_sensitivity",'
    ' "threshold_spread", "yield", "reset_margin", "latch_survival", "closure_time", "contact_opening", "cross_axis"]\n'
    'criterion = "full"\n'
    '[variables]\nwl = ["3um", "8um"]\n[fixed]\netch_bias = "1um"\n[pulse]\nduration = ["5.9ms", "2ms"]\n'
    '[fab]\nspread_bias = ["0.5um", "1um"]\n[fab.yield]\nbias_sigma = "0.3um"\nmu = [0.55, 0.8]\nsamples = 4\n'
    'window_g = 5\n[reset]\ncheck_buckling = false\n[survival]\nreverse_shock_g = 50\n')


def test_objectives_receive_the_plan_and_its_results_never_the_spec(tmp_path, monkeypatch, fake_physics):
    spec = _spec(tmp_path, EVERY_OBJECTIVE)
    seen = {}

    def spy(o):
        def compute(*args, **kwargs):
            seen[o.name] = (args, kwargs)
            return o.compute(*args, **kwargs)
        return dataclasses.replace(o, compute=compute)

    for name, o in list(OBJECTIVES.items()):
        monkeypatch.setitem(OBJECTIVES, name, spy(o))

    # the spec answers only while the plan is resolved, and that happens once
    class Guard:
        resolving = 0

        def __getattr__(self, key):
            assert Guard.resolving, f"spec.{key} read outside the plan's resolution"
            return getattr(spec, key)

    resolve = evaluation_module.plan
    calls = []

    def counted(s, x, xtol_g=None):
        calls.append(x)
        Guard.resolving += 1
        try:
            return resolve(s, x, xtol_g)
        finally:
            Guard.resolving -= 1

    monkeypatch.setattr(evaluation_module, "plan", counted)
    rec = evaluate_design(Guard(), (8e-6,))
    assert calls == [(8e-6,)]
    assert set(seen) == set(OBJECTIVES)  # all twelve are recorded
    for name, (args, kwargs) in seen.items():
        assert not kwargs and len(args) == 2, name
        plan, results = args
        assert type(plan) is Plan and type(results) is Results, name
        assert not any(isinstance(v, (ProblemSpec, Guard)) for v in _values(plan)), name
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.mu = (0.1,)
    # every evaluation but the window's band, which only [constraint] bias_band asks for
    assert plan.needs == set(NEEDS) - {"band"} and plan.recorded == tuple(OBJECTIVES)
    direct = evaluate_design(spec, (8e-6,))
    assert [(k, v) for k, v in rec.items() if k not in ("seconds", "worker")] == [
        (k, v) for k, v in direct.items() if k not in ("seconds", "worker")]


def _values(obj):
    """Every value inside a (nested) dataclass or tuple."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            yield from _values(getattr(obj, f.name))
    elif isinstance(obj, (tuple, list, frozenset)):
        for v in obj:
            yield from _values(v)
    yield obj


def test_shared_thresholds_are_found_once(tmp_path, fake_physics):
    spec = _spec(tmp_path, EVERY_OBJECTIVE)
    rec = evaluate_design(spec, (8e-6,))
    table = {(1000, mu, d) for mu in (0.3, 0.6) for d in (5.9e-3, 2e-3)}
    difference = {(900, 0.3, 5.9e-3), (1100, 0.3, 5.9e-3)}  # b0 +- 0.1 um; T(b0) is the table's
    spread = {(500, mu, d) for mu in (0.3, 0.6) for d in (5.9e-3, 2e-3)}  # 1 um is the table's
    assert sorted(fake_physics) == sorted(table | difference | spread)  # each once
    assert 4 <= rec["simulations"] - len(fake_physics) <= 8  # and 1 or 2 per wafer sample
    # the table serves S, the error, the duration spread and the spread grid
    t = {(mu, d): _t(DESIGN2.replace(etch_bias=1e-6), mu, half_sine(d)) for mu in (0.3, 0.6) for d in (5.9e-3, 2e-3)}
    assert rec["friction_sensitivity"] == max(t[(0.6, d)] / t[(0.3, d)] - 1 for d in (5.9e-3, 2e-3))
    assert rec["threshold_error_g"] == max(abs(t[(0.3, d)] - 100) for d in (5.9e-3, 2e-3))
    assert rec["duration_spread_g"] == abs(t[(0.3, 5.9e-3)] - t[(0.3, 2e-3)])
    assert rec["threshold_spread_g"] == pytest.approx(5.0 + 20 * 0.3 + 1e3 * 3.9e-3)  # b, mu and T apart
    assert rec["yield"] in (0.0, 0.25, 0.5, 0.75, 1.0) and "resettable" in rec


def test_objectives_compute_from_a_hand_built_plan_and_results():
    """No spec at all: a plan and results written by hand are all an objective needs."""
    pulses = (half_sine(5.9e-3), half_sine(2e-3))
    plan = Plan(point=(("wl", 3e-6),), design=DESIGN2, objectives=("friction_sensitivity", "bias_sensitivity"),
                mu=(0.3, 0.6), pulses=pulses, criterion="full", xtol_g=0.01, max_g=1000.0, target_g=100.0,
                window_g=3.0, recorded=("friction_sensitivity", "footprint", "threshold_error", "duration_spread",
                                        "bias_sensitivity"),
                needs=frozenset({"thresholds", "bias"}), bias=BiasPlan(0.1e-6),
                penalties=(("bias_sensitivity", 123.0),))
    grid = ((100.0, 101.0), (60.0, 63.0))
    results = Results(Thresholds(grid, None, True, 4),
                      bias=robust.BiasSensitivity(math.inf, 100.0, (0.0, 0.1e-6), (100.0, math.inf), 2))
    assert OBJECTIVES["friction_sensitivity"].compute(plan, results) == {"friction_sensitivity": 63 / 60 - 1}
    assert OBJECTIVES["threshold_error"].compute(plan, results) == {"threshold_error_g": 40.0}
    assert OBJECTIVES["duration_spread"].compute(plan, results) == {"duration_spread_g": 40.0}
    assert OBJECTIVES["footprint"].compute(plan, results) == {"footprint_mm2": DESIGN2.footprint_area * 1e6}
    # a difference that does not latch records the penalty the plan resolved, and its T as 10 max_g
    assert OBJECTIVES["bias_sensitivity"].compute(plan, results) == {
        "threshold_g_b0um_mu0.3": 100.0, "threshold_g_b0.1um_mu0.3": 10_000.0, "bias_sensitivity_per_um": 123.0}
    rec = evaluation_module.record(plan, results)
    assert list(rec)[:5] == ["wl", "threshold_g_T5.9ms_mu0.3", "threshold_g_T5.9ms_mu0.6", "threshold_g_T2ms_mu0.3",
                             "threshold_g_T2ms_mu0.6"]
    assert rec["threshold_g_mu0.6"] == 101.0 and rec["criterion"] == "full"
    assert rec[WINDOW_CONSTRAINT_COLUMN] == 37.0 and not rec["latches"]  # 40 g off a 3 g window; no difference
    assert rec["simulations"] == 6 and not rec["feasible"]


def test_show_lines_come_from_the_declarations(toy):
    problem = {"objectives": ["threshold_error", "mean_threshold"], "mu": [0.3, 0.6]}
    row = {"threshold_error_g": 1.25, "mean_threshold_g": 99.5}
    assert [OBJECTIVES[n].summary.best(OBJECTIVES[n], row, problem) for n in problem["objectives"]] == [
        "  threshold error |T(µ1) − target|: 1.25 g", "  mean threshold over µ: 99.5 g"]
    assert toy.summary.front(toy, 98.0, 101.5) == "mean threshold 98-101.5 g"
    fs = OBJECTIVES["friction_sensitivity"]
    assert fs.summary.best(fs, {"friction_sensitivity": 0.1}, problem) is None  # in the design's headline
    assert fs.summary.front(fs, 0.01, 0.2) == "S 0.01-0.2" and "Eq 4.34" in fs.summary.note(problem)


# ---- the window over an etch-bias band ([constraint] bias_band) ---------------------------------
BAND = ('objectives = ["footprint", "threshold_spread"]\ncriterion = "first-stop"\n'
        '[variables]\nwl = ["3um", "8um"]\n[fixed]\netch_bias = "1um"\n[pulse]\nduration = "5.9ms"\n'
        '[fab]\nspread_bias = ["0.5um", "1um", "1.5um"]\n[friction]\nmu = [0.3, 0.6]\n'
        '[constraint]\ntarget_g = 101\nwindow_g = WINDOW\nbias_band = ["0.5um", "1.5um"]\n')


@pytest.mark.core
@pytest.mark.parametrize("window, feasible", [(5.0, False), (6.0, True)])
def test_the_window_holds_over_the_bias_band(tmp_path, fake_physics, window, feasible):
    """Fake physics: T = 100 - 10 g/um x bias + 20 mu + 1e3 x duration, so at mu 0.3 and 5.9 ms
    T(0.5/1/1.5 um) = 106.9 / 101.9 / 96.9 g: |T - 101| is 5.9 g at worst, 0.9 g at the
    nominal bias. The band's worst case is the window's quantity, and the spread grid reuses
    the band's thresholds at mu1 (each bias and mu searched once)."""
    spec = _spec(tmp_path, BAND.replace("WINDOW", str(window)))
    rec = evaluate_design(spec, (3e-6,))
    t = {b: 100 - 10 * b + 6 + 5.9 for b in (0.5, 1.0, 1.5)}
    assert rec["threshold_g_b0.5um_mu0.3"] == pytest.approx(t[0.5]) and rec["threshold_g_b1.5um_mu0.3"] == \
        pytest.approx(t[1.5])
    assert rec["threshold_error_g"] == pytest.approx(max(abs(v - 101) for v in t.values()))  # 5.9 g at 0.5 um
    assert rec["feasible"] is feasible
    assert sorted(fake_physics) == sorted({(b, mu, 5.9e-3) for b in (500, 1000, 1500) for mu in (0.3, 0.6)})
    # without the band the same design is feasible at the nominal bias (0.9 g off)
    plain = _spec(tmp_path, BAND.replace("WINDOW", str(window)).replace('bias_band = ["0.5um", "1.5um"]\n', ""),
                  name="plain.toml")
    assert evaluate_design(plain, (3e-6,))["feasible"]


def test_a_band_left_out_leaves_the_fingerprint_as_it_was(tmp_path):
    body = BAND.replace("WINDOW", "5")
    without = _spec(tmp_path, body.replace('bias_band = ["0.5um", "1.5um"]\n', ""), name="a.toml")
    assert "bias_band" not in without.to_dict() and without.bias_band == ()
    with_band = _spec(tmp_path, body, name="b.toml")
    assert tuple(with_band.to_dict()["bias_band"]) == (0.5e-6, 1.5e-6)
    rest = {k: v for k, v in with_band.to_dict().items() if k not in ("bias_band", "name")}
    assert rest == {k: v for k, v in without.to_dict().items() if k != "name"}


@pytest.mark.parametrize("band, message", [
    ('["0.5um", "0.5um"]', "lists a bias twice"), ("[]", "non-empty list"), ('["1s"]', "length"),
    ('["-1um"]', "bias_band"), ('["3um"]', "bias_band"), ('["0.5um", "0.5000001um"]', "look alike")])
def test_a_bad_band_is_one_line(tmp_path, band, message):
    with pytest.raises(SpecError, match=message) as exc:
        _spec(tmp_path, BAND.replace("WINDOW", "5").replace('["0.5um", "1.5um"]', band))
    assert "\n" not in str(exc.value) and "p.toml" in str(exc.value)


def test_friction_coefficients_that_print_alike_are_refused(tmp_path):
    """The tables name a column per mu by its %g: 0.6 and 0.6000004 would share one."""
    with pytest.raises(SpecError, match=r"look alike in 6 digits \(0\.6\)"):
        _spec(tmp_path, BAND.replace("WINDOW", "5").replace("mu = [0.3, 0.6]", "mu = [0.3, 0.6, 0.6000004]"))

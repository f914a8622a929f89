"""Designs that survive the fab: bias sensitivity, threshold spread, yield (issue 14).

Each quantity is checked against the thresholds it stands for, found independently here by
``latch_threshold``; the yield's classification of a sample by two simulations against the
sample's threshold; the wafer samples against their distributions' closed-form moments.
The first-stop criterion keeps the searches to milliseconds where the criterion does not
matter to what is tested.
"""

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import truncnorm

from latchopt import SensorDesign, latch_threshold
from latchopt.errors import InputError, SpecError
from latchopt.fab.robust import WaferScatter, bias_sensitivity, latch_yield, threshold_spread
from latchopt.optimize.algorithms import PATTERN_MIN_STEP, pattern_search
from latchopt.optimize.evaluation import evaluate_design
from latchopt.optimize.objectives import OBJECTIVES, bias_threshold_column
from latchopt.optimize.specs import load_problem, load_run

#: its module fixture (`design2_yield`, a yield of 16 samples) is built once: all its tests on one xdist worker
pytestmark = pytest.mark.xdist_group("robust")

FS = "first-stop"
DESIGN2 = SensorDesign.named("design2")


# ---- bias sensitivity ---------------------------------------------------------------------
def test_bias_sensitivity_is_the_central_difference_of_thresholds():
    d = DESIGN2.replace(etch_bias=1e-6)
    bs = bias_sensitivity(d, 0.3, step=0.1e-6, criterion=FS)
    t = {b: latch_threshold(DESIGN2.replace(etch_bias=b), 0.3, criterion=FS).threshold_g
         for b in (0.9e-6, 1e-6, 1.1e-6)}
    expected = abs(t[1.1e-6] - t[0.9e-6]) / 0.2 / t[1e-6]  # per um
    assert bs.value == pytest.approx(expected, rel=1e-12)
    assert bs.biases == pytest.approx((0.9e-6, 1.1e-6))
    # a thinner line is softer: the threshold falls with the bias (Design 2: ~30 g/um)
    assert t[0.9e-6] > t[1e-6] > t[1.1e-6]
    assert 0.3 < bs.value < 0.6


def test_bias_sensitivity_is_forward_at_zero_bias_and_reuses_the_nominal_search():
    nominal = latch_threshold(DESIGN2, 0.3, criterion=FS)
    bs = bias_sensitivity(DESIGN2, 0.3, step=0.1e-6, criterion=FS, nominal=nominal)
    t1 = latch_threshold(DESIGN2.replace(etch_bias=0.1e-6), 0.3, criterion=FS).threshold_g
    assert bs.biases == (0.0, 0.1e-6)
    assert bs.value == pytest.approx(abs(t1 - nominal.threshold_g) / 0.1 / nominal.threshold_g, rel=1e-12)
    assert bs.simulations < nominal.simulations + 10  # only the shifted search was paid for


def test_bias_sensitivity_of_a_line_etched_away_is_infinite():
    thin = SensorDesign.named("table4.4").replace(etch_bias=2.95e-6)  # wl = 3 um: 0.05 um left
    assert bias_sensitivity(thin, 0.3, step=0.1e-6, criterion=FS).value == math.inf


def test_threshold_spread():
    assert threshold_spread([[100.0, 103.5], [98.25, 101.0]]) == pytest.approx(5.25)
    assert threshold_spread([100.0, math.inf]) == math.inf
    with pytest.raises(InputError):
        threshold_spread([])


# ---- wafer samples ------------------------------------------------------------------------
def test_wafer_samples_are_fixed_and_follow_their_distributions():
    w = WaferScatter(1e-6, 0.3e-6, 0.55, 0.8, samples=1024, seed=3)
    p = w.points()
    assert np.array_equal(p, w.points())  # common random numbers: the same wafer every call
    assert not np.array_equal(p, WaferScatter(1e-6, 0.3e-6, 0.55, 0.8, samples=1024, seed=4).points())
    bias, mu = p[:, 0], p[:, 1]
    assert bias.min() >= 0 and 0.55 <= mu.min() and mu.max() <= 0.8
    a = -1e-6 / 0.3e-6
    assert bias.mean() == pytest.approx(truncnorm.mean(a, np.inf, loc=1e-6, scale=0.3e-6), rel=2e-3)
    assert bias.std() == pytest.approx(truncnorm.std(a, np.inf, loc=1e-6, scale=0.3e-6), rel=2e-2)
    assert mu.mean() == pytest.approx(0.675, abs=1e-3)
    # truncation: a wide scatter around a small bias never gives a negative one
    assert WaferScatter(0.1e-6, 1e-6, 0.3, 0.3, samples=256).points()[:, 0].min() >= 0


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(bias_sigma=0.0), "bias_sigma"),
    (dict(bias_sigma=-1e-7), "bias_sigma"),
    (dict(bias_mean=math.nan), "bias_mean"),
    (dict(mu_low=0.9), "low <= high"),
    (dict(samples=48), "power of two"),
    (dict(samples=True), "samples"),
    (dict(seed=-1), "seed"),
])
def test_bad_wafer_scatter_is_one_line(kwargs, fragment):
    args = dict(bias_mean=1e-6, bias_sigma=0.3e-6, mu_low=0.55, mu_high=0.8, samples=8, seed=1) | kwargs
    with pytest.raises(InputError) as err:
        WaferScatter(**args)
    assert fragment in str(err.value) and "\n" not in str(err.value)


# ---- yield ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def design2_yield():
    w = WaferScatter(1e-6, 0.3e-6, 0.55, 0.8, samples=16, seed=1)
    return w, latch_yield(DESIGN2, w, 100.0, 5.0, criterion=FS)


def test_yield_classifies_each_sample_as_its_threshold_does(design2_yield):
    w, y = design2_yield
    for (b, mu), inside in zip(w.points(), y.inside, strict=True):
        t = latch_threshold(DESIGN2.replace(etch_bias=float(b)), float(mu), criterion=FS, xtol_g=1e-3).threshold_g
        if min(abs(t - 95.0), abs(t - 105.0)) > 2e-3:  # the search's precision decides on the edges
            assert inside == (95.0 < t <= 105.0), (b, mu, t)
    n = y.samples
    assert n == 16 and sum(y.inside) + y.low + y.high + y.unbuilt == n
    assert y.value == sum(y.inside) / n and y.stderr == pytest.approx(math.sqrt(y.value * (1 - y.value) / n))
    assert 0 < y.value < 1  # Design 2 straddles the window on this wafer: the test can fail both ways


def test_yield_is_reproducible_to_the_last_digit(design2_yield):
    w, y = design2_yield
    again = latch_yield(DESIGN2, WaferScatter(1e-6, 0.3e-6, 0.55, 0.8, samples=16, seed=1), 100.0, 5.0, criterion=FS)
    assert again == y


def test_a_bias_that_etches_a_line_away_is_a_device_not_built():
    w = WaferScatter(2.9e-6, 0.3e-6, 0.3, 0.3, samples=8)
    y = latch_yield(SensorDesign.named("table4.4"), w, 100.0, 5.0, criterion=FS)  # wl = 3 um
    built = sum(b < 3e-6 - 1e-9 for b in w.points()[:, 0])
    assert y.unbuilt == 8 - built and y.unbuilt > 0


def test_yield_window_is_checked():
    w = WaferScatter(1e-6, 0.3e-6, 0.55, 0.8, samples=2)
    for target, window in ((100.0, 0.0), (100.0, 100.0), (-1.0, 5.0), (100.0, math.nan)):
        with pytest.raises(InputError):
            latch_yield(DESIGN2, w, target, window)


# ---- pattern search -------------------------------------------------------------------------
def _quadratic_batch(centre, calls):
    def batch(X):
        calls.append(len(X))
        return [{"f": float(np.sum((x - centre) ** 2)), "g": float(x[0] - 0.8)} for x in X]
    return batch


def test_pattern_search_finds_a_bound_constrained_minimum():
    calls: list[int] = []
    centre = np.array([0.3, 0.7, 0.5])
    x, (violation, f), polls = pattern_search(_quadratic_batch(centre, calls), lambda r: r["f"], lambda r: r["g"],
                                              [0.9, 0.1, 0.5], [0, 0, 0], [1, 1, 1], 0.1, 200)
    assert violation == 0 and np.allclose(x, centre, atol=2 * PATTERN_MIN_STEP)
    assert calls[0] == 1 and max(calls[1:]) <= 6  # the start, then polls of 2n points as one batch


def test_pattern_search_respects_the_constraint_and_the_bounds():
    calls: list[int] = []
    centre = np.array([1.5, 0.5])  # outside the box and beyond g: x0 <= 0.8
    x, (violation, _), _ = pattern_search(_quadratic_batch(centre, calls), lambda r: r["f"], lambda r: r["g"],
                                          [0.2, 0.2], [0, 0], [1, 1], 0.25, 200)
    assert violation == 0 and x[0] == pytest.approx(0.8, abs=2 * PATTERN_MIN_STEP) and 0 <= x.min() <= x.max() <= 1


# ---- problems -------------------------------------------------------------------------------
def _problem(tmp_path, body: str):
    """A problem over (wl, Lf) with ``body``'s top-level keys and tables."""
    first = re.search(r"^\[", body, re.M)
    i = first.start() if first else len(body)
    top, tables = body[:i], body[i:]
    p = tmp_path / "p.toml"
    p.write_text(top + '[variables]\nwl = ["3um", "8um"]\nLf = "table4.3"\n' + tables)
    return load_problem(p)


def test_evaluation_of_fab_objectives_matches_its_thresholds(tmp_path):
    spec = _problem(tmp_path, 'objectives = ["bias_sensitivity", "threshold_spread"]\ncriterion = "first-stop"\n'
                              '[fixed]\netch_bias = "1um"\n[fab]\nspread_bias = ["0.5um", "1um", "1.5um"]\n')
    x = (DESIGN2.wl, DESIGN2.Lf)
    rec = evaluate_design(spec, x)
    t = {(b, mu): latch_threshold(DESIGN2.replace(etch_bias=b), mu, criterion=FS).threshold_g
         for b in (0.5e-6, 0.9e-6, 1e-6, 1.1e-6, 1.5e-6) for mu in (0.3, 0.6)}
    assert rec["threshold_g_mu0.3"] == t[(1e-6, 0.3)]
    for b in (0.5e-6, 1.5e-6):
        for mu in (0.3, 0.6):
            assert rec[bias_threshold_column(b, mu)] == t[(b, mu)]
    grid = [t[(b, mu)] for b in (0.5e-6, 1e-6, 1.5e-6) for mu in (0.3, 0.6)]
    assert rec["threshold_spread_g"] == pytest.approx(max(grid) - min(grid), abs=1e-12)
    assert rec["bias_sensitivity_per_um"] == pytest.approx(abs(t[(1.1e-6, 0.3)] - t[(0.9e-6, 0.3)]) / 0.2
                                                           / t[(1e-6, 0.3)], rel=1e-12)
    assert rec["latches"]


def test_the_etch_bias_can_be_a_search_variable(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text('criterion = "first-stop"\n[variables]\nwl = ["3um", "8um"]\netch_bias = ["0um", "1.5um"]\n')
    spec = load_problem(p)
    assert spec.variables == ("wl", "etch_bias") and spec.lower == (3e-6, 0.0)
    rec = evaluate_design(spec, (8e-6, 1e-6))
    assert rec["threshold_g_mu0.3"] == latch_threshold(DESIGN2.replace(etch_bias=1e-6), 0.3,
                                                       criterion=FS).threshold_g


def test_the_yield_objective_is_minimised_as_a_loss(tmp_path):
    spec = _problem(tmp_path, 'objectives = ["yield"]\ncriterion = "first-stop"\n[fixed]\netch_bias = "1um"\n'
                              '[fab.yield]\nbias_sigma = "0.3um"\nmu = [0.55, 0.8]\nsamples = 4\nwindow_g = 5\n'
                              '[constraint]\nwindow_g = 0\n')
    assert spec.scatter == WaferScatter(1e-6, 0.3e-6, 0.55, 0.8, 4, 1)  # the mean defaults to the fixed bias
    rec = evaluate_design(spec, (DESIGN2.wl, DESIGN2.Lf))
    direct = latch_yield(DESIGN2, spec.scatter, 100.0, 5.0, criterion=FS)
    assert rec["yield"] == direct.value and rec["yield_loss"] == 1 - direct.value
    assert OBJECTIVES["yield"].penalty(spec) > 1  # worse than any yield loss


@pytest.mark.parametrize("body, fragments", [
    ('objectives = ["yield"]\n', ["[fab.yield]"]),
    ('objectives = ["yield"]\n[fab.yield]\nbias_sigma = "0.3um"\nmu = [0.5, 0.6]\n[constraint]\nwindow_g = 0\n',
     ["window"]),
    ('[fab.yield]\nmu = [0.5, 0.6]\n', ["bias_sigma"]),
    ('[fab.yield]\nbias_sigma = "0.3um"\nmu = [0.7, 0.6]\n', ["fab.yield.mu", "low <= high"]),
    ('[fab.yield]\nbias_sigma = "0.3um"\nmu = [0.5]\n', ["fab.yield.mu", "[low, high]"]),
    ('[fab.yield]\nbias_sigma = "0.3ms"\nmu = [0.5, 0.6]\n', ["fab.yield.bias_sigma", "0.3ms"]),
    ('[fab]\nspread_bias = ["1um", "1um"]\n', ["fab.spread_bias", "twice"]),
    ('[fab]\nspread_bias = ["9um"]\n', ["fab.spread_bias", "etch_bias = 9e-06"]),
    ('[fab]\nbogus = 1\n', ["[fab]", "bogus"]),
    # the search box holds wl = 3 um: a bias of 5 um, or b0 + bias_step past it, etches it away
    ('objectives = ["threshold_spread"]\n[fab]\nspread_bias = ["1um", "5um"]\n', ["fab.spread_bias", "wl = 3e-06"]),
    ('objectives = ["bias_sensitivity"]\n[fixed]\netch_bias = "1um"\n[fab]\nbias_step = "2.5um"\n',
     ["fab.bias_step", "wl = 3e-06"]),
    ('objectives = ["threshold_spread"]\n[fixed]\netch_bias = "2.8um"\n', ["threshold_spread", "wl = 3e-06"]),
    ('[fab]\nbias_step = "1nm"\n', ["fab.bias_step"]),
    ('objectives = ["yield"]\n[fab.yield]\nbias_mean = "20um"\nbias_sigma = "0.3um"\nmu = [0.5, 0.6]\n'
     'window_g = 5\n', ["fab.yield.bias_mean"]),
    ('[fixed]\nwl = "5um"\n', ["wl", "both fixed", "variable"]),
    ('[fab]\nyield = 3\n', ["fab.yield", "3"]),
])
def test_bad_fab_tables_are_one_line(tmp_path, body, fragments):
    with pytest.raises(SpecError) as err:
        _problem(tmp_path, body)
    line = str(err.value)
    assert "\n" not in line and str(tmp_path / "p.toml") in line
    for f in fragments:
        assert f in line, (f, line)


def test_a_negative_bias_variable_is_refused(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text('[variables]\netch_bias = ["-1um", "1um"]\n')
    with pytest.raises(SpecError, match="variables.etch_bias"):
        load_problem(p)


@pytest.mark.parametrize("algorithm, local, fragment", [
    ("hybrid", "step = 0.1", "local.step"),
    ("hybrid", 'method = "pattern"\nstep = 1e-9', "local.step"),
    ("hybrid", 'method = "pattern"\nfd_step = 1e-3', "local.fd_step"),
    ("ga", 'method = "pattern"', "[local]"),
])
def test_local_settings_are_checked(tmp_path, algorithm, local, fragment):
    (tmp_path / "p.toml").write_text('[variables]\nwl = ["3um", "8um"]\n')
    (tmp_path / "r.toml").write_text(f'problem = "p.toml"\n[algorithm]\nname = "{algorithm}"\n[local]\n{local}\n')
    with pytest.raises(SpecError) as err:
        load_run(str(tmp_path / "r.toml"))
    assert fragment in str(err.value) and "\n" not in str(err.value)


def test_a_searched_bias_names_its_columns_by_the_offset(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text('objectives = ["bias_sensitivity"]\ncriterion = "first-stop"\n'
                 '[variables]\netch_bias = ["0.5um", "1.5um"]\n')
    spec = load_problem(p)
    a, b = (evaluate_design(spec, (x,)) for x in (0.7e-6, 1.2e-6))
    extra = {k for k in a if k.startswith("threshold_g_d")}
    assert extra == {"threshold_g_db-0.1um_mu0.3", "threshold_g_db+0.1um_mu0.3"} and extra <= set(b)


@settings(deadline=None, max_examples=25)
@given(st.floats(0.0, 2.5e-6), st.floats(0.05e-6, 0.5e-6))
def test_shifted_bias_changes_only_the_thinned_widths(bias, step):
    """Property: the biased design is the drawn one with Wf, wl thinner by the bias (the
    difference stencil of bias_sensitivity moves nothing else)."""
    d = DESIGN2.replace(etch_bias=bias)
    built = d.fabricated()
    assert built.Wf == pytest.approx(DESIGN2.Wf - bias, abs=1e-15) and built.wl == pytest.approx(DESIGN2.wl - bias,
                                                                                              abs=1e-15)
    assert (built.Lf, built.Hm, built.ll, built.t) == (DESIGN2.Lf, DESIGN2.Hm, DESIGN2.ll, DESIGN2.t)
    lp, lp2 = d.lumped(), d.replace(etch_bias=bias + step).lumped()
    assert lp2.k < lp.k and lp2.kl < lp.kl and lp2.M < lp.M  # thinner flexures: softer and lighter


# ---- the archived robust runs ----------------------------------------------------------------
ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


@pytest.mark.skipif(not (ROOT / "runs" / "yield-100g" / "result.csv").is_file(), reason="no yield-100g archive")
def test_the_archived_yield_is_reproduced_within_its_stated_error():
    """The archive's estimator ("contour") again on its optimum. Each estimate lies within its
    stated error of the true yield, so two differ by at most the sum (on the machine that wrote
    the archive they are the same to the last digit; another CPU may move a guide's last bits)."""
    import pandas as pd

    from latchopt.fab.contour import latch_yield_contour

    spec = load_run("yield-100g", ROOT).problem
    assert spec.yield_estimator == "contour"
    row = pd.read_csv(ROOT / "runs" / "yield-100g" / "result.csv").iloc[0]
    design = SensorDesign.from_dict({v: float(row[v]) for v in spec.variables}, base=spec.base_design())
    y = latch_yield_contour(design, spec.scatter, spec.target_g, spec.yield_window_g, pulse=spec.pulses()[0],
                            criterion=spec.criterion, max_g=spec.max_g)
    assert abs(y.value - row["yield"]) <= y.stderr + row["yield_stderr"]
    assert 0 < row["yield_stderr"] <= 0.02


@pytest.mark.skipif(not (ROOT / "runs" / "nsga2-robust" / "result.csv").is_file(), reason="no nsga2-robust archive")
def test_the_archived_bias_sensitivity_follows_from_its_thresholds():
    import pandas as pd

    spec = load_run("nsga2-robust", ROOT).problem
    front = pd.read_csv(ROOT / "runs" / "nsga2-robust" / "result.csv")
    b0, h, mu = spec.base_design().etch_bias, spec.bias_step, spec.mu[0]
    lo, hi = (bias_threshold_column(b, mu) for b in (b0 - h, b0 + h))
    again = (front[lo] - front[hi]).abs() / (2 * h * 1e6) / front["threshold_g_mu0.3"]
    assert (again - front["bias_sensitivity_per_um"]).abs().max() < 1e-12
    assert (front["bias_sensitivity_per_um"] > 0).all() and front.feasible.all()


def test_the_surface_yield_agrees_with_fresh_samples_within_its_stated_error():
    """estimator "surface" (21 exact thresholds, a spline over (bias, mu), 16384 wafer points)
    against 64 fresh samples classified by simulation (another Sobol seed): the two agree within
    the surface's stated error plus twice the count's binomial error."""
    from latchopt.fab.robust import SURFACE_SAMPLES, latch_yield_surface

    design = SensorDesign.named("table4.4")
    wafer = WaferScatter(1e-6, 0.3e-6, 0.55, 0.8, samples=64, seed=11)
    surface = latch_yield_surface(design, wafer, 80.0, 5.0, criterion="full")
    count = latch_yield(design, wafer, 80.0, 5.0, criterion="full")
    assert surface.samples == SURFACE_SAMPLES and 0 < surface.value < 1 and 0 < surface.stderr < 0.1
    assert abs(surface.value - count.value) <= surface.stderr + 2 * count.stderr
    assert surface.simulations < count.simulations

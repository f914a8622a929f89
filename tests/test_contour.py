"""The contour yield (latchopt/fab/contour.py): its bracket, its quadrature, its agreement with a
sample count, and its refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.stats import norm, truncnorm

from latchopt import SensorDesign, simulate
from latchopt.errors import IntegrationError, SpecError
from latchopt.fab import contour as C
from latchopt.fab.robust import WaferScatter, latch_yield
from latchopt.optimize.specs import load_problem

ROOT = Path(__file__).resolve().parents[1]


def test_the_contours_are_interpolated_in_mu_through_the_ends_and_the_middle():
    """The quadratic through three nodes is exact on a quadratic contour, and one node (a single
    mu) is a constant; the mean over mu is a midpoint rule over the whole range."""
    wafer = WaferScatter(1e-6, 0.3e-6, 0.55, 0.8)
    mus = C._mu_nodes(wafer)
    assert list(mus) == [0.55, 0.675, 0.8]
    quad = np.polynomial.Polynomial([1e-6, -2e-6, 3e-6])
    at = C._midpoints(wafer)
    assert at.size == C.MU_POINTS and at.min() > 0.55 and at.max() < 0.8
    assert np.allclose(C._through(mus, quad(mus), at), quad(at), rtol=1e-12, atol=0)
    one = WaferScatter(1e-6, 0.3e-6, 0.6, 0.6)
    assert list(C._mu_nodes(one)) == [0.6] and list(C._through(C._mu_nodes(one), [2e-6], C._midpoints(one))) == [2e-6]


def test_the_window_mass_is_the_truncated_normal_between_the_contours():
    wafer = WaferScatter(1e-6, 0.3e-6, 0.55, 0.8)
    cdf = wafer.bias_distribution().cdf
    # far from the truncation at 0 (3.3 sigma) the truncated normal is nearly the normal
    assert float(C._window_mass(cdf, 0.8e-6, 1.2e-6, 5e-6)) == pytest.approx(
        (norm.cdf(0.2 / 0.3) - norm.cdf(-0.2 / 0.3)) / norm.sf(-1 / 0.3), rel=1e-12)
    # the line is gone above b_built: that mass is not yield
    assert float(C._window_mass(cdf, 0.8e-6, 1.2e-6, 1.0e-6)) == pytest.approx(float(cdf(1.0e-6) - cdf(0.8e-6)))
    assert float(C._window_mass(cdf, 1.2e-6, 0.8e-6, 5e-6)) == 0.0  # contours crossed: an empty window
    a = -1 / 0.3
    assert float(cdf(0.7e-6)) == pytest.approx(truncnorm.cdf(0.7e-6, a, np.inf, loc=1e-6, scale=0.3e-6))


def test_a_certified_contour_brackets_the_switch_in_the_bias():
    """The bracket's ends are what the contour claims: the design does not latch at the amplitude
    with bias ``below`` and does with ``above``, 2 nm apart, from a guide off by 4 nm."""
    d = SensorDesign.named("design2")
    b_built = min(d.Wf, d.wl) - 1e-9
    guide = C._guide(d, 80.0, 0.6, b_built, None, 0.0)
    c = C._certify(d, 80.0, 0.6, guide + 4e-9, b_built, None, "full", 0.0)
    assert 0 < c.above - c.below <= 2 * C.CONTOUR_HALF_WIDTH * (1 + 1e-9)
    assert not simulate(d.replace(etch_bias=c.below), 80.0, mu=0.6).latched
    assert simulate(d.replace(etch_bias=c.above), 80.0, mu=0.6).latched
    assert c.simulations > 2  # it had to march: the guide was off


def test_the_contour_yield_agrees_with_fresh_samples_within_its_stated_error():
    """Against 64 fresh samples classified by simulation (another Sobol seed): within the
    contour's stated error plus twice the count's binomial error, with fewer simulations."""
    design = SensorDesign.named("design2")
    wafer = WaferScatter(1e-6, 0.3e-6, 0.55, 0.8, samples=64, seed=11)
    y = C.latch_yield_contour(design, wafer, 80.0, 5.0, criterion="full")
    count = latch_yield(design, wafer, 80.0, 5.0, criterion="full")
    assert y.samples == C.CONTOUR_MU_NODES and 0.1 < y.value < 0.9 and 0 < y.stderr < 0.01
    assert abs(y.value - count.value) <= y.stderr + 2 * count.stderr
    assert y.simulations < count.simulations


@pytest.mark.skipif(not (ROOT / "runs" / "yield-100g" / "result.csv").is_file(), reason="no yield-100g archive")
def test_on_the_archived_yield_optimum_the_stated_error_is_within_the_issues_aim():
    """Issue 21, item 3: an error <= 0.02 at no more simulations than the 32-sample count."""
    import pandas as pd

    spec = load_problem(ROOT / "problems" / "yield-100g.toml")
    row = pd.read_csv(ROOT / "runs" / "yield-100g" / "result.csv").iloc[0]
    design = SensorDesign.from_dict({v: float(row[v]) for v in spec.variables}, base=spec.base_design())
    count = spec.scatter and latch_yield(design, spec.scatter, spec.target_g, spec.yield_window_g,
                                         pulse=spec.pulses()[0], criterion="full")
    y = C.latch_yield_contour(design, spec.scatter, spec.target_g, spec.yield_window_g, pulse=spec.pulses()[0],
                              criterion="full")
    assert y.stderr <= 0.02 and y.simulations <= count.simulations
    assert abs(y.value - count.value) <= y.stderr + 2 * count.stderr


def test_a_window_beyond_every_built_bias_costs_one_run_per_friction_node():
    d = SensorDesign.named("design2")
    wafer = WaferScatter(1e-6, 0.3e-6, 0.55, 0.8)
    y = C.latch_yield_contour(d, wafer, 900.0, 5.0, criterion="full")
    assert y.value == 0.0 and y.stderr == 0.0 and y.simulations == C.CONTOUR_MU_NODES


def test_a_threshold_that_is_not_monotone_in_the_bias_hands_over_to_the_count(monkeypatch):
    """The bracket stands on T falling with the bias; where a run says otherwise the estimate
    is the sample count's."""
    d = SensorDesign.named("design2")
    wafer = WaferScatter(1e-6, 0.3e-6, 0.55, 0.8, samples=4)
    real = C._latch_margin
    b_built = min(d.Wf, d.wl) - 1e-9
    # the true 2DOF contour, so that the flipped runs straddle it
    guide = C._certify(d, 80.0, 0.6, C._guide(d, 80.0, 0.6, b_built, None, 0.0), b_built, None, "full", 0.0).bias

    def flipped(design, bias, amplitude, mu, model, *rest):
        m = real(design, bias, amplitude, mu, model, *rest)
        return -m if model == "2dof" else m  # the 2DOF runs say T rises with the bias

    monkeypatch.setattr(C, "_latch_margin", flipped)
    with pytest.raises(IntegrationError, match="not monotone"):
        C._certify(d, 80.0, 0.6, guide, b_built, None, "full", 0.0)
    y = C.latch_yield_contour(d, wafer, 80.0, 5.0, criterion="full")
    monkeypatch.undo()
    assert y.samples == 4 and y == latch_yield(d, wafer, 80.0, 5.0, criterion="full")


def test_the_contour_estimator_refuses_the_first_stop_rule(tmp_path):
    with pytest.raises(ValueError, match="criterion 'full' only"):
        C.latch_yield_contour(SensorDesign.named("design2"), WaferScatter(1e-6, 0.3e-6, 0.55, 0.8), 80.0, 5.0,
                              criterion="first-stop")
    text = (ROOT / "problems" / "yield-100g.toml").read_text()
    spec = tmp_path / "p.toml"
    assert 'estimator = "contour"' in text  # the shipped yield problem runs the contour yield
    spec.write_text(text.replace('criterion = "full"', 'criterion = "first-stop"'))
    with pytest.raises(SpecError) as err:
        load_problem(spec)
    assert "fab.yield.estimator" in str(err.value) and "\n" not in str(err.value)


def test_the_largest_built_bias_leaves_a_line_the_model_simulates():
    """A bias of exactly W - 1 nm passes SensorDesign.replace but, rounded, leaves the fabricated
    line 5e-22 m short of 1 nm on this width (a design the yield-100g GA visited): the contour
    steps below it."""
    d = SensorDesign.named("design2").replace(wl=4.7055985716429195e-06)
    b = C.largest_built_bias(d)
    assert d.wl - 1.01e-9 < b < d.wl - 1e-9
    assert d.replace(etch_bias=b).fabricated().wl >= 1e-9


def test_a_contour_row_says_which_estimator_found_its_yield():
    from latchopt.optimize.evaluation import evaluate_design
    from latchopt.optimize.objectives import OBJECTIVES

    spec = load_problem(ROOT / "problems" / "yield-100g.toml")
    d = SensorDesign.named("design2")
    rec = evaluate_design(spec, tuple(getattr(d, v) for v in spec.variables))
    assert rec["yield_estimator"] == "contour" and 0 < rec["yield"] < 1 and rec["yield_stderr"] <= 0.02
    line = OBJECTIVES["yield"].summary.best(OBJECTIVES["yield"], rec, {"yield_estimator": "contour"})
    assert "contour" in line and "Monte-Carlo" not in line


def test_a_narrow_wafer_is_the_share_of_the_friction_range_inside_the_window():
    """With the bias held to 5 nm, Y is the share of U(0.55, 0.8) whose threshold at the mean bias
    lies in the window, a step in mu that a rule on a few friction nodes misses (an attacker's
    case: 0.278 +- 0.004 against 0.350 before the contours were interpolated in mu). The edge is
    found here by bisecting mu on exact thresholds, independently of the contours."""
    from scipy.optimize import brentq

    from latchopt import latch_threshold

    d = SensorDesign.named("design2")
    y = C.latch_yield_contour(d, WaferScatter(1e-6, 5e-9, 0.55, 0.8), 87.0, 7.5, criterion="full")
    at = d.replace(etch_bias=1e-6)
    assert latch_threshold(at, 0.55, method="matched").threshold_g < 94.5 < latch_threshold(at, 0.8).threshold_g
    edge = brentq(lambda mu: latch_threshold(at, mu, method="matched").threshold_g - 94.5, 0.55, 0.8, xtol=1e-4)
    share = (edge - 0.55) / 0.25  # T(0.55) > 79.5 g: the low edge is not reached
    assert latch_threshold(at, 0.55, method="matched").threshold_g > 79.5
    assert abs(y.value - share) <= y.stderr + 1e-4 / 0.25


def test_a_contour_clipped_at_zero_bias_over_part_of_the_range_refines_the_friction_nodes():
    """A design the yield-100g GA visited: at mu 0.55 every bias latches below 95 g, so the
    low edge's contour sits at b = 0 there and bends away; the quadratic through three nodes
    stated 0.19, so the intervals are halved (5 nodes) and the stated error falls below 0.02,
    agreeing with 128 fresh samples."""
    d = SensorDesign.named("design2").replace(Lf=0.0015817476956083683, Wf=5.11219286254973e-06,
                                              Hm=0.0027346410112843982, wl=1.2425316569210521e-05,
                                              ll=0.0005298242293752956, etch_bias=1e-6)
    wafer = WaferScatter(1e-6, 0.3e-6, 0.55, 0.8, samples=128, seed=5)
    y = C.latch_yield_contour(d, wafer, 100.0, 5.0, criterion="full")
    assert C.CONTOUR_MU_NODES < y.samples <= C.MAX_MU_NODES and y.stderr <= 0.02
    count = latch_yield(d, wafer, 100.0, 5.0, criterion="full")
    assert abs(y.value - count.value) <= y.stderr + 2 * count.stderr


def test_a_bias_whose_decimal_line_is_short_of_1_nm_is_refused_where_it_is_given():
    """The deeper fix of the same find: SensorDesign refuses the bias itself, so fabricated()
    never meets a design it cannot build (the count estimator then counts such a sample as not
    built instead of failing)."""
    from latchopt.errors import DesignError

    d = SensorDesign.named("design2").replace(wl=4.7055985716429195e-06)
    with pytest.raises(DesignError, match="etch_bias"):
        d.replace(etch_bias=d.wl - 1e-9)

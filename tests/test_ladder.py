"""Threshold ladders (issue 23): the spec, the per-level specs, the die-level assembly and the
die's scatter, and the archived 5-level ladder re-evaluated."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import cli_forked
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import norm

from latchopt.die.check import die_front, die_probabilities, sensor_band
from latchopt.die.spec import LADDER_VARIABLES, DieScatter, LadderSpec, Level, level_specs, load_ladder
from latchopt.errors import SpecError
from latchopt.model.design import SensorDesign
from latchopt.optimize.specs import load_run

ROOT = Path(__file__).resolve().parents[1]
ARCHIVE = ROOT / "runs" / "ladder-25-400"
SCATTER = """
[scatter]
bias_mean = "1um"
die_sigma = "0.3um"
within_die_sigma = "0.05um"
mu = [0.55, 0.8]
"""


def _spec(tmp_path: Path, head: str, scatter: str = SCATTER) -> Path:
    p = tmp_path / "ladder.toml"
    p.write_text('name = "t"\n' + head + "\n" + scatter)
    return p


def test_bins_are_geometric_between_levels_and_the_guard_opens_a_gap(tmp_path):
    spec = load_ladder(_spec(tmp_path, "levels_g = [25, 50, 100, 200, 400]\nguard = 0.1"))
    assert spec.edges_g == pytest.approx([25 / 2**0.5, 25 * 2**0.5, 50 * 2**0.5, 100 * 2**0.5, 200 * 2**0.5,
                                          400 * 2**0.5])
    for a, b, edge in zip(spec.levels[:-1], spec.levels[1:], spec.edges_g[1:-1], strict=True):
        assert a.low_g < a.level_g < a.high_g < edge < b.low_g
        assert (b.low_g - a.high_g) / edge == pytest.approx(0.1, rel=0.03)  # ~guard x the edge
    assert spec.scatter.sensor_sigma == pytest.approx(math.hypot(0.3e-6, 0.05e-6))
    # bins given: the levels are their geometric middles unless named
    spec = load_ladder(_spec(tmp_path, "bins_g = [20, 40, 80]"))
    assert [lv.level_g for lv in spec.levels] == pytest.approx([800**0.5, 3200**0.5])


@pytest.mark.parametrize("head, fragment", [
    ("levels_g = []", "levels_g = [] is an empty ladder"),
    ("", "an empty ladder"),
    ("levels_g = [50, 50]", "must increase (levels_g[1] = 50 is not above 50)"),
    ("levels_g = [100, 50]", "must increase"),
    ("levels_g = [50, 100]\nbins_g = [30, 40, 150]", "the bin [30, 40] g of bins_g holds no level"),
    ("levels_g = [50, 60]\nbins_g = [30, 70, 150]", "holds 2 levels"),
    ("levels_g = [50]", "has one level: give its bin as bins_g"),
    ("levels_g = [50, 100]\nguard = 0.95", "leaves the level"),
    ("levels_g = [50, -1]", "levels_g[1] = -1 is outside the allowed range"),
    ("levels_g = [50, nan]", "levels_g[1] must be finite"),
    ("levels_g = [50, \"100\"]", "is text, not a number"),
    ("levels_g = [50, 100]\nsize = 3", "unknown key(s) size"),
    ("levels_g = [50, 100]\n[levels.75]\nWf = [\"3um\", \"9um\"]", "names level(s) 75 g that the ladder does not"),
    ("levels_g = [50, 100]\n[levels.50]\nWf = [\"9um\", \"3um\"]", "must be [low, high] with low < high"),
    ("levels_g = [50, 100]\n[levels.50]\nWf = [\"3ms\", \"9um\"]", "is a time, levels.50.Wf[0] needs a length"),
    ("levels_g = [50, 100]\n[search]\npop_size = 1", "search.pop_size = 1 is outside the allowed range"),
    ("levels_g = [1e-300, 1]", "levels_g[0] = 1e-300 is outside the allowed range"),
    ("levels_g = [100.00001, 100.00002]", "both name the folder level-100g"),
    ("levels_g = [50, 100]\ncriterion = [\"full\"]", "criterion = ['full']: choose one of"),
    ("levels_g = [50, 100]\nmaterial = {a = 1}", "material = {'a': 1}: choose one of"),
    ("levels_g = [50, 100]\n[pulse]\nkind = [\"half-sine\"]", "pulse.kind = ['half-sine']: choose one of"),
])
def test_a_bad_ladder_spec_is_one_line(tmp_path, head, fragment):
    with pytest.raises(SpecError) as info:
        load_ladder(_spec(tmp_path, head))
    message = str(info.value)
    assert "\n" not in message and "ladder.toml" in message and fragment in message, message


@pytest.mark.parametrize("scatter, fragment", [
    ("", "needs a [scatter] table"),
    ("[scatter]\nbias_mean = \"1um\"\ndie_sigma = \"0.3um\"\nmu = [0.5, 0.8]", "needs within_die_sigma"),
    (SCATTER.replace('"0.3um"', '"0.3s"'), "scatter.die_sigma = '0.3s' is a time"),
    (SCATTER.replace('"0.3um"', '"0um"'), "scatter.die_sigma = '0um' is outside"),
    (SCATTER.replace("[0.55, 0.8]", "[0.8, 0.55]"), "low < high"),
    (SCATTER.replace('bias_mean = "1um"', 'bias_mean = "5um"'), "leaves no line"),
])
def test_a_bad_scatter_is_one_line(tmp_path, scatter, fragment):
    with pytest.raises(SpecError) as info:
        load_ladder(_spec(tmp_path, "levels_g = [50, 100]", scatter))
    assert "\n" not in str(info.value) and fragment in str(info.value), str(info.value)


def test_the_cli_refuses_a_bad_ladder_with_status_2_and_writes_nothing(tmp_path):
    p = _spec(tmp_path, "levels_g = [100, 50]")
    r = cli_forked("ladder", str(p))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "must increase" in r.stderr, r.stderr
    assert sorted(q.name for q in tmp_path.iterdir()) == ["ladder.toml"]
    r = cli_forked("ladder", str(tmp_path / "missing.toml"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr


def test_assemble_only_before_any_search_and_a_file_in_a_level_s_place_change_nothing(tmp_path):
    p = _spec(tmp_path, "levels_g = [50, 100]")
    r = cli_forked("ladder", str(p), "--assemble-only")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "has no search of level-50g" in r.stderr, r.stderr
    assert sorted(q.name for q in tmp_path.iterdir()) == ["ladder.toml"]
    (tmp_path / "level-100g").write_text("not a folder")
    r = cli_forked("ladder", str(p))
    assert r.returncode == 2 and "is a file or a link, not the folder of the 100 g level" in r.stderr, r.stderr
    assert sorted(q.name for q in tmp_path.iterdir()) == ["ladder.toml", "level-100g"]


def test_each_level_is_a_problem_the_runner_loads(tmp_path):
    spec = load_ladder(_spec(tmp_path, "levels_g = [25, 400]\n[levels.400]\nWf = [\"8um\", \"20um\"]"))
    for level in spec.levels:
        problem, run = level_specs(spec, level)
        d = tmp_path / level.label
        d.mkdir()
        (d / "problem.toml").write_text(problem)
        (d / "run.toml").write_text(run)
        r = load_run(str(d / "run.toml"))
        p = r.problem
        assert p.objectives == ("yield", "footprint") and p.criterion == "full"
        assert p.scatter.bias_sigma == pytest.approx(spec.scatter.sensor_sigma)
        assert p.target_g - p.yield_window_g == pytest.approx(level.low_g)
        assert p.target_g + p.yield_window_g == pytest.approx(level.high_g)
        box = dict((v, (lo, hi)) for v, lo, hi in level.box)
        assert box["Wf"] == ((8e-6, 20e-6) if level.level_g == 400 else (3e-6, 20e-6))
        assert load_run(str(d / "run.toml")).fingerprint() == r.fingerprint()  # the same text, the same search


def _brute_force(cands):
    import itertools

    best = {}
    for pick in itertools.product(*[range(len(c)) for c in cands]):
        worst = max(c.loc[i, "yield_loss"] for c, i in zip(cands, pick, strict=True))
        total = sum(c.loc[i, "footprint_mm2"] for c, i in zip(cands, pick, strict=True))
        best.setdefault(worst, total)
        best[worst] = min(best[worst], total)
    # the non-dominated (worst, total) pairs
    pairs = sorted(best.items())
    out, low = [], math.inf
    for w, t in pairs:
        if t < low - 1e-12:
            out.append((w, t))
            low = t
    return out


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.tuples(st.integers(0, 20), st.integers(1, 30)), min_size=1, max_size=5),
                min_size=1, max_size=3))
def test_the_die_front_is_every_non_dominated_die(levels):
    cands = [pd.DataFrame({"yield_loss": [a / 100 for a, _ in lv], "footprint_mm2": [float(b) for _, b in lv]})
             for lv in levels]
    front = die_front(cands)
    got = sorted((round(w, 9), round(t, 9)) for w, t in zip(front["worst_loss"], front["footprint_mm2"], strict=True))
    assert got == [(round(w, 9), round(t, 9)) for w, t in _brute_force(cands)]
    for r in front.itertuples():  # each die is what it says
        parts = [c.loc[i, "footprint_mm2"] for c, i in zip(cands, r.pick, strict=True)]
        assert r.footprint_mm2 == pytest.approx(sum(parts))


class _Linear:
    """T(b, mu) = t0 - slope (b - b0): a spline's call signature."""

    def __init__(self, t0, slope, b0):
        self.t0, self.slope, self.b0 = t0, slope, b0

    def __call__(self, b, mu, grid=False):
        return self.t0 - self.slope * (np.asarray(b) - self.b0) + 0.0 * np.asarray(mu)


def _toy_spec(within: float, *, die: float = 0.3e-6, angle: float = 0.0, axes=("x",), high_50: float = 60.0
              ) -> LadderSpec:
    box = tuple((v, *b) for v, b in zip(LADDER_VARIABLES, [(1e-3, 2e-3), (3e-6, 2e-5), (1e-3, 3e-3),
                                                             (3e-6, 1.8e-5), (2e-4, 6e-4)], strict=True))
    levels = (Level(50.0, 40.0, high_50, box), Level(100.0, 80.0, 120.0, box))
    return LadderSpec("toy", "", Path("toy.toml"), levels, (35.0, 70.0, 140.0), 0.0, 0.01, "full", "silicon-110",
                      "half-sine", 5.9e-3, DieScatter(1e-6, die, within, 0.55, 0.8, angle), 4, 1, 1, 1, axes=axes)


def test_die_probabilities_match_the_closed_form_of_a_linear_threshold():
    """T linear in the bias, flat in mu: P(out) is two normal tails, and with no within-die
    scatter the two sensors of a die move together, so P(all in) is one interval's mass."""
    spec = _toy_spec(within=0.0)
    d = SensorDesign.named("design2").replace(Wf=20e-6, wl=18e-6)
    slopes = (25e6, 50e6)  # g per m: 0.3 um moves the 50 g sensor by 7.5 g, the 100 g by 15 g
    surfaces = [_Linear(50.0, slopes[0], 1e-6), _Linear(100.0, slopes[1], 1e-6)]
    p_out, err, all_in, parts = die_probabilities(spec, [d, d], surfaces)
    assert err == pytest.approx([2**-7, 2**-7])  # no coarse surface: the QMC term alone
    for (lv, s), p in zip(zip(spec.levels, slopes, strict=True), p_out, strict=True):
        sd = s * 0.3e-6
        exact = norm.cdf((lv.low_g - lv.level_g) / sd) + norm.sf((lv.high_g - lv.level_g) / sd)
        assert p == pytest.approx(exact, abs=4 / 2**14 + 0.02 * exact)
    # both sensors move with the one die bias: in together iff |b - b0| < 20 / max slope
    z = 20.0 / (max(slopes) * 0.3e-6)
    assert all_in == pytest.approx(norm.cdf(z) - norm.cdf(-z), abs=4 / 2**14)
    assert parts["within_die_bias"]["worst_bin_probability"] == 0.0 and parts["friction"]["threshold_sigma_pct"] == 0
    assert parts["die_bias"]["worst_bin_probability"] == pytest.approx(max(p_out), abs=1e-12)
    # independent within-die scatter only lowers P(all in)
    p2, _, all_in2, _ = die_probabilities(_toy_spec(within=0.2e-6), [d, d], surfaces)
    assert all(b >= a - 1e-3 for a, b in zip(p_out, p2, strict=True)) and all_in2 < all_in


def test_a_misaligned_die_shifts_every_threshold_by_one_cosine():
    """No bias scatter, q = 1: T = level / cos(theta), theta ~ N(0, 10 deg) shared by the die,
    so a sensor is out when |theta| > arccos(level / high), and the die is all in when the
    narrower margin holds."""
    sigma = math.radians(10.0)
    spec = _toy_spec(0.0, die=0.0, angle=sigma, high_50=52.0)
    d = SensorDesign.named("design2").replace(Wf=20e-6, wl=18e-6)
    surfaces = [_Linear(50.0, 0.0, 1e-6), _Linear(100.0, 0.0, 1e-6)]
    p_out, _, all_in, parts = die_probabilities(spec, [d, d], surfaces)
    exact = [2 * norm.sf(math.acos(lv.level_g / lv.high_g) / sigma) for lv in spec.levels]
    assert p_out == pytest.approx(exact, abs=4 / 2**14)
    assert exact[0] > 0.1 and all_in == pytest.approx(1 - max(exact), abs=4 / 2**14)
    assert parts["angle"]["worst_bin_probability"] == pytest.approx(max(p_out), abs=1e-12)
    assert parts["die_bias"]["worst_bin_probability"] == 0.0
    # a departure q > 1 only raises the thresholds: the 50 g sensor leaves its bin more often
    p_q, _, _, _ = die_probabilities(spec, [d, d], surfaces, departures=[lambda t: 1.0 + 0.0 * t,
                                                                         lambda t: 1.0 + 0.0 * t])
    assert p_q == pytest.approx(p_out, abs=1e-12)
    p_q, _, _, _ = die_probabilities(spec, [d, d], surfaces, departures=[lambda t: 1.0 + 0.02 + 0.0 * t, None])
    assert p_q[0] > p_out[0] and p_q[1] == pytest.approx(p_out[1], abs=1e-12)


def test_a_die_on_two_axes_carries_every_level_twice():
    """Within-die scatter alone (independent sensors): each copy is out with the same
    probability, so a level's probability stays and P(all in) is squared."""
    d = SensorDesign.named("design2").replace(Wf=20e-6, wl=18e-6)
    surfaces = [_Linear(50.0, 25e6, 1e-6), _Linear(100.0, 50e6, 1e-6)]
    one = die_probabilities(_toy_spec(0.3e-6, die=0.0), [d, d], surfaces)
    two = die_probabilities(_toy_spec(0.3e-6, die=0.0, axes=("x", "y")), [d, d], surfaces)
    assert two[0] == pytest.approx(one[0], abs=0.01)
    exact = np.prod([1 - 2 * norm.sf(m / (s * 0.3e-6)) for m, s in ((10.0, 25e6), (20.0, 50e6))])
    assert one[2] == pytest.approx(exact, abs=0.01) and two[2] == pytest.approx(exact**2, abs=0.01)


@pytest.mark.parametrize("extra, fragment", [
    ('axes = ["y"]', "axes = ['y']: give"),
    ('axes = "xy"', "axes = 'xy': give"),
    ('axes = ["x", "x"]', "give"),
])
def test_a_bad_axes_key_is_one_line(tmp_path, extra, fragment):
    with pytest.raises(SpecError) as info:
        load_ladder(_spec(tmp_path, "levels_g = [50, 100]\n" + extra))
    assert "\n" not in str(info.value) and fragment in str(info.value), str(info.value)


@pytest.mark.parametrize("value, fragment", [
    ('"2um"', "scatter.angle_sigma = '2um' is a length, scatter.angle_sigma needs an angle"),
    ('"11deg"', "scatter.angle_sigma = '11deg' is outside the allowed range"),
    ('"-1deg"', "is outside the allowed range"),
    ('"2"', "is text, not a number"),
    ("0.05", "scatter.angle_sigma = 0.05 needs its unit"),  # a bare number would be radians
    ('"nan deg"', "must be a number"),
])
def test_a_bad_misalignment_is_one_line(tmp_path, value, fragment):
    with pytest.raises(SpecError) as info:
        load_ladder(_spec(tmp_path, "levels_g = [50, 100]", SCATTER + f"angle_sigma = {value}\n"))
    assert "\n" not in str(info.value) and fragment in str(info.value), str(info.value)


def test_the_misalignment_and_axes_load_in_si():
    spec = load_ladder(ROOT / "runs" / "ladder-50-100" / "ladder.toml")
    assert spec.scatter.angle_sigma == 0.0 and spec.axes == ("x",) and spec.sensors == 2


def test_the_angle_departure_of_design_2_is_one_on_the_axis_and_second_order_off_it():
    """q(theta) = T(theta) cos(theta) / T(0): 1 at 0, >= 1 - xtol off it, and within 1 % up to 20
    degrees (Design 2's first 1 % departure is at ~59 degrees, docs/ladder.md)."""
    from latchopt.die.check import ANGLE_NODES, angle_departure

    spec = _toy_spec(0.05e-6, angle=math.radians(5.0))
    d = SensorDesign.named("design2").replace(etch_bias=1e-6)
    q = angle_departure(spec, d)
    grid = np.linspace(0.0, math.radians(20.0), ANGLE_NODES)
    values = q(grid)
    assert values[0] == 1.0 and np.isfinite(values).all()
    assert (values >= 1 - 0.02 / 20).all() and (values <= 1.01).all(), values
    assert q(np.array([math.radians(40.0)])) == pytest.approx(values[-1])  # held beyond the grid
    assert angle_departure(_toy_spec(0.05e-6), d) is None


@pytest.mark.skipif(not (ARCHIVE / "ladder.csv").is_file(), reason="the archived ladder is not built")
def test_the_archived_ladder_re_evaluates_and_its_bands_do_not_overlap():
    """Two levels of the archived table re-evaluated: nominal band at b0 as recorded (the same
    thresholds, within the search tolerance), inside the bins, and apart."""
    spec = load_ladder(ARCHIVE / "ladder.toml")
    table = pd.read_csv(ARCHIVE / "ladder.csv")
    assert list(table["level_g"]) == [25, 50, 100, 200, 400]
    bands = {}
    for level_g in (50, 100):
        row = table[table["level_g"] == level_g].iloc[0]
        d = SensorDesign.named("design2").with_material(spec.material).replace(
            **{v: float(row[v]) for v in LADDER_VARIABLES}, etch_bias=spec.scatter.bias_mean)
        lo, hi = sensor_band(spec, d)
        assert lo == pytest.approx(row["band_low_g"], abs=0.05) and hi == pytest.approx(row["band_high_g"], abs=0.05)
        assert row["bin_low_g"] < lo < hi < row["bin_high_g"]
        bands[level_g] = (lo, hi)
    assert bands[50][1] < bands[100][0]
    # every band of the table lies apart from the next one
    assert (table["band_high_g"].to_numpy()[:-1] < table["band_low_g"].to_numpy()[1:]).all()


@pytest.mark.slow  # two tiny searches, twice (~3 min)
def test_a_tiny_ladder_runs_reassembles_from_the_journal_and_extends_with_its_spec(tmp_path):
    head = "levels_g = [50, 100]\nguard = 0.1\n"
    search = "\n[search]\npop_size = 4\ngenerations = 1\nn_jobs = 1\n"
    p = tmp_path / "ladder.toml"
    p.write_text('name = "tiny"\n' + head + SCATTER + search)
    r = cli_forked("ladder", str(p), "--json")
    assert r.returncode == 0, r.stderr
    import json

    doc = json.loads(r.stdout)
    assert [c["level_g"] for c in doc["levels"]] == [50, 100] and 0 <= doc["all_in_bins"] <= 1
    first = (tmp_path / "ladder.csv").read_bytes()
    table = pd.read_csv(tmp_path / "ladder.csv")
    assert (table["band_low_g"] <= table["nominal_g"]).all() and (table["nominal_g"] <= table["band_high_g"]).all()
    # the table of a level is the journal's: without its parquet the die is the same
    (tmp_path / "level-50g" / "run" / "evaluations.parquet").unlink()
    r = cli_forked("ladder", str(p), "--assemble-only")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "ladder.csv").read_bytes() == first and not list(tmp_path.glob("*.old-*"))
    # the spec's generations extend the levels; the previous outputs are kept, not overwritten
    p.write_text(p.read_text().replace("generations = 1", "generations = 2"))
    r = cli_forked("ladder", str(p))
    assert r.returncode == 0, r.stderr
    for level in ("level-50g", "level-100g"):
        gens = pd.read_parquet(tmp_path / level / "run" / "evaluations.parquet")["generation"]
        assert gens.max() == 2
    kept = sorted(q.name for q in tmp_path.glob("ladder.old-*.csv"))
    if (tmp_path / "ladder.csv").read_bytes() != first:
        assert len(kept) == 1 and (tmp_path / kept[0]).read_bytes() == first


LEVEL_ARCHIVES = sorted(str(p.parent.relative_to(ROOT)) for p in (ROOT / "runs").glob("ladder-*/level-*/run/run.json"))


@pytest.mark.parametrize("run_dir", LEVEL_ARCHIVES)
def test_every_archived_level_is_chained_and_verifies(run_dir):
    """Each level of an archived ladder is an archive like any other: `verify` passes."""
    from latchopt.report.verify import verify_run

    found = verify_run(ROOT / run_dir)
    assert not found.problems, found.problems
    assert any("journal format 2 (chained)" in m for m in found.ok)


def _toy_check(path: Path, all_in: float, p_out: tuple[float, float] = (0.01, 0.01), worst: float = 0.01):
    from latchopt.die.check import DieCheck, LevelCheck

    spec = dataclasses.replace(_toy_spec(within=0.0), path=path / "toy.toml")
    row = dict(Lf=1.5e-3, Wf=12e-6, Hm=2e-3, wl=8e-6, ll=460e-6, footprint_mm2=8.0, nominal_g=50.0, band_low_g=48.0,
               band_high_g=52.0, wafer_band_low_g=45.0, wafer_band_high_g=55.0, bin_probability_error=0.008,
               search_bin_loss=0.02, search_bin_loss_error=0.01)
    levels = (LevelCheck(50.0, 40.0, 60.0, bin_probability=p_out[0], **row),
              LevelCheck(100.0, 80.0, 120.0, bin_probability=p_out[1], **row))
    front = pd.DataFrame({"worst_loss": [0.02], "footprint_mm2": [16.0], "pick": [(0, 0)]})
    return DieCheck(spec, levels, front, 0, all_in, {"die_bias": {"worst_bin_probability": worst,
                                                                  "threshold_sigma_pct": 5.0}}, 64)


def test_the_summary_says_when_the_chosen_die_misses_the_limit(tmp_path):
    text = "\n".join(_toy_check(tmp_path, 0.4, (0.03, 0.6), 0.6).summary_lines())
    assert "no die of the front has a worst search loss <= max_bin_probability = 0.01" in text
    assert "puts 50 g (0.03 +- 0.008), 100 g (0.6 +- 0.008) above max_bin_probability" in text
    assert "WARNING: 100 g: most sensors fall outside the bin" in text


def test_outputs_written_twice_in_one_second_keep_every_earlier_version(tmp_path):
    """Each changed output is set aside under a name not yet taken (never replacing one), so
    three writes within one second leave the first two versions beside the third."""
    from latchopt.die.check import OUTPUTS, _write

    firsts = []
    for all_in in (0.5, 0.6, 0.7):
        _write(_toy_check(tmp_path, all_in))
        firsts.append((tmp_path / "ladder.json").read_bytes())
    kept = sorted(tmp_path.glob("ladder.old-*.json"))
    assert len(kept) == 2 and {p.read_bytes() for p in kept} == set(firsts[:2])
    assert (tmp_path / "ladder.json").read_bytes() == firsts[2]
    assert len(list(tmp_path.iterdir())) == len(OUTPUTS) + 2  # only the JSON holds P(all in)
    assert not (tmp_path / ".lock").exists()


@pytest.mark.slow  # two die checks of the archived 2-level ladder (~1 min)
def test_the_archived_die_reassembles_byte_for_byte_and_checks_on_two_axes_misaligned(tmp_path):
    """Re-assembling the archived 50/100 g die changes none of its outputs (the new keys are
    off by default); the same die on two axes, misaligned by 5 deg, carries four sensors, twice
    the footprint, and is all in its bins no more often."""
    import json
    import shutil

    archive = ROOT / "runs" / "ladder-50-100"
    copy = tmp_path / "die"
    shutil.copytree(archive, copy)
    r = cli_forked("ladder", str(copy / "ladder.toml"), "--assemble-only")
    assert r.returncode == 0, r.stderr
    for name in ("ladder.csv", "ladder.json", "bands.png", "front.png"):
        assert (copy / name).read_bytes() == (archive / name).read_bytes(), name
    spec = (copy / "ladder.toml").read_text()
    spec = spec.replace('criterion = "full"', 'criterion = "full"\naxes = ["x", "y"]')
    spec = spec.replace("mu = [0.55, 0.8]", 'mu = [0.55, 0.8]\nangle_sigma = "5deg"')
    (copy / "ladder.toml").write_text(spec)
    r = cli_forked("ladder", str(copy / "ladder.toml"), "--assemble-only", "--json")
    assert r.returncode == 0, r.stderr
    doc, before = json.loads(r.stdout), json.loads((archive / "ladder.json").read_text())
    assert doc["axes"] == ["x", "y"] and doc["scatter"]["angle_sigma"] == pytest.approx(math.radians(5))
    assert doc["footprint_mm2"] == pytest.approx(2 * before["footprint_mm2"])
    assert doc["all_in_bins"] <= before["all_in_bins"] and "angle" in doc["parts"]
    assert 0 < doc["parts"]["angle"]["threshold_sigma_pct"] < 2.0  # ~ sigma^2 / sqrt 2 = 0.54 % of 1 / cos
    assert len(list(copy.glob("ladder.old-*.csv"))) == 1  # the first outputs are kept, not overwritten


def test_the_die_mask_draws_every_level_and_turns_the_second_axis(tmp_path):
    """write_mask: one cell per level pre-compensated by b0 / 2 per edge, which the mask's own
    model check measures back as the as-built design; the y copies are the same cells turned."""
    import gdstk

    from latchopt.die.check import write_mask
    from latchopt.mask.check import compare, measure
    from latchopt.mask.geometry import draw_sensor

    check = _toy_check(tmp_path, 0.5)
    two = dataclasses.replace(check, spec=dataclasses.replace(check.spec, axes=("x", "y")))
    path, old, cells = write_mask(two, tmp_path / "die.gds")
    assert old is None and cells == ["L50g", "L100g", "L50g_Y", "L100g_Y"]
    lib = gdstk.read_gds(str(path))
    top = next(c for c in lib.top_level())
    refs = {r.cell.name: r for r in top.references}
    assert sorted(r.cell.name for r in top.references) == ["L100g", "L100g", "L50g", "L50g"]
    assert sorted(round(r.rotation, 9) for r in top.references) == [0, 0, round(math.pi / 2, 9), round(math.pi / 2, 9)]
    cell = next(c for c in lib.cells if c.name == "L50g")
    c = two.levels[0]
    design = SensorDesign.named("design2").with_material(two.spec.material).replace(
        **{v: getattr(c, v) for v in LADDER_VARIABLES}, etch_bias=two.spec.scatter.bias_mean)
    drawing = draw_sensor(design, design.etch_bias / 2)
    rows = compare(measure(cell, design, drawing.bias), design, drawing.grid_sites,
                   drawing.grid_sites - len(drawing.holes))
    assert rows and all(r.ok for r in rows), [r for r in rows if not r.ok]
    assert refs  # the references carry their cells
    # a second mask sets the first aside, nothing is lost
    first = path.read_bytes()
    _, old, _ = write_mask(check, tmp_path / "die.gds")
    assert old is not None and old.read_bytes() == first and old.name.startswith("die.old-")


def test_a_bad_mask_path_is_refused_before_anything_runs(tmp_path):
    p = _spec(tmp_path, "levels_g = [50, 100]")
    r = cli_forked("ladder", str(p), "--mask", str(tmp_path / "die.png"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--mask" in r.stderr, r.stderr
    assert sorted(q.name for q in tmp_path.iterdir()) == ["ladder.toml"]

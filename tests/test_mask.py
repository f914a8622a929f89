"""The mask layout (issue 24): the drawing against the model, bias pre-compensation, the DRC and
its refusal, the GDSII file read back by gdstk and KLayout, and the ``layout`` command."""

from __future__ import annotations

import math
from pathlib import Path

import gdstk
import pandas as pd
import pytest
from conftest import cli_forked as cli

from latchopt.mask.check import compare, measure
from latchopt.mask.export import DRCError, export
from latchopt.mask.geometry import LAYERS, LayoutParameters, draw_sensor
from latchopt.mask.rules import DesignRules, drc
from latchopt.model.design import DESIGN_VARIABLES, SensorDesign

ROOT = Path(__file__).parent.parent
FRONT = ROOT / "runs" / "nsga2-footprint-thesis" / "result.csv"
UM = 1e-6


def _front_design(index: int = 0) -> SensorDesign:
    row = pd.read_csv(FRONT).iloc[index]
    return SensorDesign.named("design2").replace(**{k: float(row[k]) for k in DESIGN_VARIABLES if k in row})


DESIGNS = {
    "design2": lambda: SensorDesign.named("design2"),
    "table4.4": lambda: SensorDesign.named("table4.4"),
    "front[0]": _front_design,
}


@pytest.mark.parametrize("bias", [0.0, 1e-6])
@pytest.mark.parametrize("name", list(DESIGNS))
def test_drawing_matches_the_model(name, bias, tmp_path):
    """Mass, holes, footprint, widths and lengths measured back from the written file agree with
    the lumped model within the stated tolerances, with and without pre-compensation."""
    design = DESIGNS[name]()
    drawing = draw_sensor(design, bias)
    path = tmp_path / "s.gds"
    export({"S": drawing}, path)
    cell = next(c for c in gdstk.read_gds(str(path)).cells if c.name == "S")
    rows = compare(measure(cell, design, bias), design, drawing.grid_sites, drawing.grid_sites - len(drawing.holes))
    bad = [(r.name, r.drawn, r.model, r.relative) for r in rows if not r.ok]
    assert not bad, bad
    # the check can fail: the same measurement of a drawing of another design is outside
    other = draw_sensor(design.replace(Wf=design.Wf * 1.1, Hm=design.Hm + 100e-6), bias)
    rows = compare(measure(other.cell("T"), design, bias), design, other.grid_sites, 0)
    assert {r.name for r in rows if not r.ok} >= {"proof mass Mm", "footprint", "flexure width Wf"}


@pytest.mark.core  # < 1 s
def test_hole_count_is_the_model_grid():
    """Eq 4.30's grid: the holes drawn plus those under the cut-out are design.etch_holes (Design 2:
    51 x 34 = 1734), and every drawn hole is 20 um less the bias on each side."""
    d = SensorDesign.named("design2")
    s = draw_sensor(d, 0.5e-6)
    assert s.grid_sites == d.etch_holes == 1734
    m = measure(s.cell("S"), d, 0.5e-6)
    assert m.holes == len(s.holes) and 0 < d.etch_holes - m.holes <= 6
    assert m.hole_side == pytest.approx(20e-6, abs=2e-9)
    for h in s.holes:
        (x0, y0), (x1, y1) = h.bounding_box()
        assert (x1 - x0, y1 - y0) == (pytest.approx(19.0, abs=1e-3), pytest.approx(19.0, abs=1e-3))


@pytest.mark.core  # < 1 s each
@pytest.mark.parametrize("bias_um", [0.5, 1.0, 1.4])
def test_bias_moves_every_edge(bias_um):
    """Every device polygon grows by its perimeter x bias (+ one b^2 per convex corner less one per
    concave one, at most a vertex count of b^2), holes shrink by 4 x 20 um x b - 4 b^2 each."""
    d = SensorDesign.named("table4.4")  # wl = 3 um: the bias may reach 1.5 um
    plain, biased = draw_sensor(d, 0.0), draw_sensor(d, bias_um * UM)
    for part in ("spring", "latch", "anchor"):
        a0 = sorted(plain.parts[part], key=lambda p: tuple(p.bounding_box()[0]))
        a1 = sorted(biased.parts[part], key=lambda p: tuple(p.bounding_box()[0]))
        assert len(a0) == len(a1)
        for p, q in zip(a0, a1, strict=True):
            perimeter = sum(math.dist(u, v) for u, v in zip(p.points, [*p.points[1:], p.points[0]], strict=True))
            grown = q.area() - p.area()
            assert abs(grown - perimeter * bias_um) <= len(p.points) * bias_um**2 + 1e-3, (part, grown, perimeter)
    mass0 = sum(p.area() for p in plain.parts["mass"])
    mass1 = sum(p.area() for p in biased.parts["mass"])
    outline = 2 * (d.Hm + d.mass_width) / UM  # the contacts' arcs add ~100 um of edge
    holes = len(plain.holes) * (4 * 20.0 * bias_um - 4 * bias_um**2) + 4 * 120.0 * bias_um - 4 * bias_um**2
    assert mass1 - mass0 == pytest.approx(outline * bias_um + holes, rel=2e-3)


@pytest.mark.core  # < 1 s
def test_bias_beyond_half_a_line_is_refused():
    d = SensorDesign.named("table4.4")  # wl = 3 um
    with pytest.raises(Exception, match="half the narrowest line, wl = 3 um"):
        draw_sensor(d, 1.5e-6)


def test_drc_clean_for_the_thesis_designs():
    for make in DESIGNS.values():
        assert drc(draw_sensor(make(), 1e-6)) == []


def test_gap_below_the_rule_is_flagged_and_refused(tmp_path):
    """Springs drawn 2 um apart, below the 3 um DRIE gap: the DRC says where, export writes nothing."""
    d = SensorDesign.named("design2")
    drawing = draw_sensor(d, 0.0, LayoutParameters(spring_gap=2e-6))
    v = drc(drawing)
    gaps = [x for x in v if x.rule == "min_gap"]
    assert gaps and all(x.value == pytest.approx(2e-6, abs=1e-9) for x in gaps), gaps[:3]
    assert all(abs(x.y) >= d.Hm / 2 / UM - 1e-3 for x in gaps)  # in the suspension bands, not elsewhere
    path = tmp_path / "bad.gds"
    with pytest.raises(DRCError, match=r"min_gap: 2 um against 3 um at \("):
        export({"S": drawing}, path)
    assert list(tmp_path.iterdir()) == []
    assert export({"S": drawing}, path, force=True).violations
    assert path.is_file()
    # the rule is a parameter: the same drawing passes a 1.5 um rule
    assert not [x for x in drc(drawing, DesignRules(min_gap=1.5e-6)) if x.rule == "min_gap"]


@pytest.mark.core  # < 1 s
def test_narrow_line_flagged():
    d = SensorDesign.named("table4.4")  # wl = 3 um drawn as is: a 4 um rule flags the latches only
    v = drc(draw_sensor(d, 0.0), DesignRules(min_line=4e-6))
    lines = [x for x in v if x.rule == "min_line"]
    assert lines and all(x.value == pytest.approx(3e-6, abs=1e-9) and abs(x.x) > d.mass_width / 2 / UM
                         for x in lines)


@pytest.mark.core  # < 1 s
def test_file_reads_back_in_gdstk_and_klayout(tmp_path):
    import klayout.db as kdb

    d = SensorDesign.named("design2")
    drawing = draw_sensor(d, 1e-6)
    path = tmp_path / "s.gds"
    export({"SENSOR": drawing}, path)
    lib = gdstk.read_gds(str(path))
    assert lib.unit == pytest.approx(1e-6) and lib.precision == pytest.approx(1e-9)
    assert {c.name for c in lib.top_level()} == {"DIE"}
    layout = kdb.Layout()
    layout.read(str(path))
    assert layout.dbu == pytest.approx(1e-3)  # um per database unit: the 1 nm grid
    assert layout.top_cell().name == "DIE"
    sensor = layout.cell("SENSOR")
    area = {}
    for name, lay in LAYERS.items():
        li = layout.find_layer(lay.layer, lay.datatype)
        if li is not None:
            area[name] = kdb.Region(sensor.begin_shapes_rec(li)).merged().area() * 1e-6  # um^2
    written = gdstk.boolean(drawing.device(), [], "or")
    assert area["device"] == pytest.approx(sum(p.area() for p in written), rel=1e-6)
    assert area["pad"] == pytest.approx(sum(p.area() for p in drawing.parts["pad"]), rel=1e-9)
    texts = [s.text.string for s in layout.top_cell().shapes(layout.find_layer(63, 0)).each() if s.is_text()]
    assert any(t.startswith("device=3/0: A.1.1 Photo 3") for t in texts)


def test_layout_command(tmp_path):
    out, png = tmp_path / "sensor.gds", tmp_path / "sensor.png"
    r = cli("layout", "--design", "table4.4", "--bias", "1um", "--out", str(out), "--png", str(png))
    assert r.returncode == 0, r.stderr
    assert out.is_file() and png.stat().st_size > 1000
    assert "OUTSIDE" not in r.stdout and "footprint: drawn 1.17546e-05" in r.stdout
    r = cli("layout", "--run", str(ROOT / "runs" / "nsga2-footprint-thesis"), "--index", "3", "--bias", "1um",
            "--out", str(tmp_path / "front.gds"))
    assert r.returncode == 0, r.stderr
    assert "OUTSIDE" not in r.stdout


@pytest.mark.parametrize("args, words", [
    (["--design", "nosuch"], ["--design", "nosuch"]),
    (["--run", "nosuchrun", "--index", "0"], ["--run", "nosuchrun"]),
    (["--run", "nsga2-footprint-thesis", "--index", "100000"], ["--index", "100000"]),
    (["--run", "nsga2-footprint-thesis", "--index", "-1"], ["--index", "-1"]),
    (["--design", "table4.4", "--bias", "1.5um"], ["--bias", "1.5um", "3 um"]),
    (["--bias", "nan"], ["--bias", "nan"]),
    (["--bias=-1um"], ["--bias", "-1um"]),
    (["--bias", "2s"], ["--bias", "2s"]),
    (["--set", "Wf=-3um"], ["--set", "Wf"]),
    (["--layer", "metal=4/0"], ["--layer", "metal", "unknown layer"]),
    (["--layer", "device=300/0"], ["--layer device", "300"]),
    (["--layer", "device=1/0"], ["--layer", "two layers on one number"]),
])
def test_bad_input_one_line(args, words, tmp_path):
    out = tmp_path / "s.gds"
    r = cli("layout", *args, "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert all(w in lines[0] for w in words), lines[0]
    assert list(tmp_path.iterdir()) == []


def test_layer_option_moves_a_layer(tmp_path):
    import klayout.db as kdb

    out = tmp_path / "s.gds"
    r = cli("layout", "--layer", "device=10/2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    layout = kdb.Layout()
    layout.read(str(out))
    assert layout.find_layer(3, 0) is None
    moved = kdb.Region(layout.top_cell().begin_shapes_rec(layout.find_layer(10, 2)))
    assert moved.area() > 0
    texts = [s.text.string for s in layout.top_cell().shapes(layout.find_layer(63, 0)).each() if s.is_text()]
    assert any(t.startswith("device=10/2: A.1.1 Photo 3") for t in texts)


def test_unwritable_output_one_line(tmp_path):
    r = cli("layout", "--out", str(tmp_path / "missing" / "s.gds"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--out" in r.stderr and "does not exist" in r.stderr
    r = cli("layout", "--out", str(tmp_path / "s.txt"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and ".gds" in r.stderr
    assert list(tmp_path.iterdir()) == []


# ---- from the attack on the command (fresh-eyes review) --------------------------------------
def _one_line_error(r, *words):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: "), (r.returncode, r.stderr)
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_a_drawing_that_is_not_the_model_is_refused_unless_forced(tmp_path):
    # ll longer than the mass is high: the latches run into the spring anchors, and the drawn
    # latch length is not the model's
    out = tmp_path / "collide.gds"
    r = cli("layout", "--set", "Hm=1mm", "--set", "ll=1.3mm", "--out", str(out))
    _one_line_error(r, "model check", "outside tolerance", "--force")
    assert list(tmp_path.iterdir()) == []
    r = cli("layout", "--set", "Hm=1mm", "--set", "ll=1.3mm", "--out", str(out), "--force")
    assert r.returncode == 0 and out.is_file() and "OUTSIDE TOLERANCE" in r.stdout, r.stderr


def test_a_mass_without_a_hole_site_is_one_line(tmp_path):
    r = cli("layout", "--set", "Hm=40um", "--out", str(tmp_path / "x.gds"))
    _one_line_error(r, "no release hole fits")
    assert list(tmp_path.iterdir()) == []


def test_a_picture_that_cannot_be_written_leaves_the_mask_as_it_was(tmp_path, monkeypatch, capsys):
    import latchopt.mask.render
    from latchopt.cli import main

    out = tmp_path / "d.gds"
    out.write_bytes(b"an earlier mask")

    def broken(drawing, path, title="", dpi=110):
        Path(path).write_bytes(b"half a picture")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(latchopt.mask.render, "render", broken)
    assert main(["layout", "--out", str(out), "--png", str(tmp_path / "d.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--png" in err[0] and "No space left" in err[0], err
    assert out.read_bytes() == b"an earlier mask"
    assert [p.name for p in tmp_path.iterdir()] == ["d.gds"]  # no picture, no temporary file


def test_a_picture_through_a_dangling_link_replaces_the_link(tmp_path):
    out = tmp_path / "d.gds"
    (tmp_path / "d.png").symlink_to(tmp_path / "no" / "such" / "dir.png")
    r = cli("layout", "--out", str(out), "--png", str(tmp_path / "d.png"))
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "d.png").is_symlink() and (tmp_path / "d.png").read_bytes()[:4] == b"\x89PNG"
    assert gdstk.read_gds(str(out)).top_level()[0].name == "DIE"


def test_damaged_or_incomplete_result_rows_are_one_line(tmp_path):
    import shutil

    root = Path(__file__).parent.parent / "runs" / "nsga2-footprint-thesis"
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(root / "run.json", run)
    (run / "result.parquet").write_bytes((root / "result.parquet").read_bytes()[:500])
    _one_line_error(cli("layout", "--run", str(run), "--index", "0", "--out", str(tmp_path / "a.gds")),
                    "result.parquet cannot be read")
    rows = pd.read_parquet(root / "result.parquet")
    rows.loc[0, "Wf"] = math.nan
    rows.to_parquet(run / "result.parquet")
    _one_line_error(cli("layout", "--run", str(run), "--index", "0", "--out", str(tmp_path / "a.gds")),
                    "Wf is missing")
    assert not (tmp_path / "a.gds").exists()


@pytest.mark.parametrize("bias", ["1.2346um", "1.0006um", "0.0005um"])
def test_a_bias_off_the_grid_is_drawn_on_it(tmp_path, bias):
    r = cli("layout", "--bias", bias, "--out", str(tmp_path / "b.gds"))
    assert r.returncode == 0, r.stderr

"""``layout``: a design (named, a TOML file, or row K of an archived run's result) as a GDSII mask.

Every value is checked before anything is drawn or written: a bad one is one line
``error: ...`` and exit status 2, and no file is left behind. The design-rule check then runs
on the drawing; a violation refuses the export (exit status 2) unless ``--force``.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

from ..errors import DesignError, LatchoptError
from ..model.design import DESIGN_VARIABLES, SensorDesign
from ..units import one_line, show, show_path
from .common import PLOT_FORMATS, UserError, check_plot_path, emit, number, read_design

__all__ = ["add_commands"]

#: the largest --bias the command takes before the half-line check (m): far above any etch
MAX_BIAS = 1e-4


def _run_design(name: str, index_text: str) -> tuple[SensorDesign, str]:
    """Row ``index`` (0-based) of the result table of the run ``name``, on its problem's base design."""
    import pandas as pd

    from .runs import archived_run

    try:
        path, spec = archived_run(name)
    except LatchoptError as exc:
        raise UserError(f"--run: {exc}") from None
    table = next((path / f for f in ("result.parquet", "result.csv") if (path / f).is_file()), None)
    if table is None:
        raise UserError(f"--run = {show(name)}: {one_line(str(path))} has no result.parquet or result.csv "
                        f"(run it first: python -m latchopt run {name})")
    import pyarrow

    try:
        rows = pd.read_parquet(table) if table.suffix == ".parquet" else pd.read_csv(table)
    except (OSError, ValueError, TypeError, KeyError, pyarrow.ArrowException) as exc:  # a damaged file
        raise UserError(f"--run = {show(name)}: {one_line(str(table))} cannot be read "
                        f"({one_line(type(exc).__name__ + ': ' + str(exc))[:200]})") from None
    index = number("--index", index_text, lo=0, hi=max(len(rows) - 1, 0), integer=True)
    if len(rows) == 0:
        raise UserError(f"--index = {show(index_text)}: {one_line(str(table))} has no rows")
    base = _run_base(path, spec, name)
    row = rows.iloc[index]
    values = {}
    for k in DESIGN_VARIABLES:
        if k not in rows.columns:
            continue
        try:
            values[k] = float(row[k])
        except (TypeError, ValueError):
            raise UserError(f"--index = {index}: row {index} of {one_line(str(table))}: {k} = {show(row[k])} is not "
                            "a number") from None
        if not math.isfinite(values[k]):
            raise UserError(f"--index = {index}: row {index} of {one_line(str(table))}: {k} is missing "
                            f"({values[k]!r}); a drawing needs every design variable of the row")
    try:
        return base.replace(**values), f"{path.name or name}[{index}]"
    except DesignError as exc:
        raise UserError(f"--index = {index}: row {index} of {one_line(str(table))}: {exc}") from None


def _layers(texts: list[str] | None):
    """The layer map with the ``--layer NAME=LAYER/DATATYPE`` changes (LAYER alone: datatype 0)."""
    from ..mask.geometry import LAYERS, layer_map

    changes: dict[str, tuple[int, int]] = {}
    for text in texts or []:
        name, sep, value = text.partition("=")
        name = name.strip()
        if not sep:
            raise UserError(f"--layer = {show(text)} must be NAME=LAYER/DATATYPE (device=3/0)")
        if name not in LAYERS:
            raise UserError(f"--layer = {show(text)}: unknown layer {show(name)}; known layers: {', '.join(LAYERS)}")
        layer, _, datatype = value.partition("/")
        changes[name] = (_int(f"--layer {name}", layer), _int(f"--layer {name} datatype", datatype or "0"))
    try:
        return layer_map(changes)
    except DesignError as exc:
        raise UserError(f"--layer: {exc}") from None


def _int(option: str, text: str) -> int:
    return int(number(option, text.strip(), lo=0, hi=255, integer=True))


def _run_base(path, spec, name: str) -> SensorDesign:
    """The base design the run evaluated on: that of the spec it recorded (report's
    :func:`~latchopt.report.run_report.recorded_spec`, as ``report`` rebuilds it)."""
    from ..archive.rundir import RunDirectory
    from ..report.run_report import recorded_spec

    meta = RunDirectory(path).read_meta() or {}
    try:
        return recorded_spec(meta, path / "run.json", spec).problem.base_design()
    except LatchoptError as exc:
        raise UserError(f"--run = {show(name)}: {one_line(str(exc))}") from None


def _cell_name(label: str) -> str:
    """A GDSII cell name from a design label: letters, digits, _ . - only (at most 32 characters)."""
    clean = "".join(c if c.isalnum() or c in "_.-" else "_" for c in label)
    return ("SENSOR_" + clean)[:32]


def cmd_layout(args) -> int:
    from ..mask.check import compare, measure
    from ..mask.export import DRCError, export
    from ..mask.geometry import draw_sensor
    from ..mask.render import render

    # every option checked before anything is drawn: a bad one is one line, nothing written
    bias = number("--bias", args.bias, lo=0.0, hi=MAX_BIAS, dimension="length")
    layers = _layers(args.layer)
    out = check_plot_path("--out", args.out, ("gds",))
    png = check_plot_path("--png", args.png, PLOT_FORMATS) if args.png is not None else None
    if png is not None and (png.absolute() == out.absolute() or png.resolve() == out.resolve()):
        raise UserError(f"--png = {show_path(args.png)} is the --out file")
    if args.run is not None:
        if args.design_given:
            raise UserError(f"--design = {show(args.design)} and --run = {show(args.run)}: give one of them")
        if args.index is None:
            raise UserError(f"--run = {show(args.run)} needs --index K, the row of its result table (0-based)")
        design, label = _run_design(args.run, args.index)
    else:
        if args.index is not None:
            raise UserError(f"--index = {show(args.index)} needs --run NAME")
        design, label = read_design(args), args.design
    narrowest = min(design.fabricated().Wf, design.fabricated().wl)
    if not bias < narrowest / 2:
        raise UserError(f"--bias = {show(args.bias)} must be below half the narrowest line of {label}, "
                        f"{narrowest * 1e6:.6g} um (Wf, wl as built): the etch it compensates would cut it through")
    try:
        drawing = draw_sensor(design, bias)
    except DesignError as exc:
        raise UserError(f"{label}: {exc}") from None
    import gdstk

    from ..mask.export import build_library

    # the model check first, on the drawing in memory: a drawing that is not the model's design
    # (parts drawn into each other, a latch past its anchor) is refused like a DRC violation
    cell_name = _cell_name(label)
    memory = next(c for c in build_library({cell_name: drawing}, layers=layers).cells
                  if isinstance(c, gdstk.Cell) and c.name == cell_name)
    bad = [r for r in compare(measure(memory, design, drawing.bias), design, drawing.grid_sites,
                              drawing.grid_sites - len(drawing.holes)) if not r.ok]
    if bad and not args.force:
        first = bad[0]
        raise UserError(f"model check: {len(bad)} quantit{'y' if len(bad) == 1 else 'ies'} of the drawing outside "
                        f"tolerance, the first {first.name}: drawn {first.drawn:.6g}, model {first.model:.6g} "
                        f"{first.unit}; nothing written to {show_path(args.out)} (--force writes it anyway)")
    # the picture is drawn to a temporary file beside it first, so a picture that cannot be
    # written leaves neither it nor the mask (nor replaces an existing mask)
    png_tmp = None
    if png is not None:
        fd, name = tempfile.mkstemp(prefix=f".{png.name}.", suffix=png.suffix, dir=png.absolute().parent)
        os.close(fd)
        png_tmp = Path(name)
        try:
            render(drawing, png_tmp, title=f"{label}, bias {bias * 1e6:g} um")
        except BaseException as exc:
            png_tmp.unlink(missing_ok=True)
            if isinstance(exc, OSError):
                raise UserError(f"--png = {show_path(args.png)}: cannot write it ({exc.strerror or exc})") from None
            raise
    try:
        result = export({cell_name: drawing}, out, force=args.force, layers=layers)
        if png_tmp is not None and png is not None:
            os.replace(png_tmp, png)
    except DRCError as exc:
        raise UserError(str(exc)) from None
    except OSError as exc:
        raise UserError(f"--out = {show_path(args.out)}: cannot write it ({exc.strerror or exc})") from None
    finally:
        if png_tmp is not None:
            png_tmp.unlink(missing_ok=True)
    lines = [f"wrote {out} (cell {cell_name}, top cell DIE; um, 1 nm grid; bias {bias * 1e6:g} um per edge)"]
    lines += [f"DRC (forced): {v}" for v in result.violations]
    # the check reads the file back: what it measures is what was written
    cell = next(c for c in gdstk.read_gds(str(out)).cells if isinstance(c, gdstk.Cell) and c.name == _cell_name(label))
    cutout = drawing.grid_sites - len(drawing.holes)
    for row in compare(measure(cell, design, drawing.bias), design, drawing.grid_sites, cutout):
        flag = "ok" if row.ok else "OUTSIDE TOLERANCE"
        lines.append(f"  {row.name}: drawn {row.drawn:.6g}, model {row.model:.6g} {row.unit} "
                     f"(rel. {row.relative:.2e} <= {row.tolerance:g}: {flag})")
    if png is not None:
        lines.append(f"wrote {png}")
    emit(*lines)
    return 0


def add_commands(sub) -> None:
    import argparse

    class Given(argparse.Action):  # marks --design as given: with --run it is refused
        def __call__(self, parser, namespace, values, option_string=None):
            setattr(namespace, self.dest, values)
            namespace.design_given = True

    p = sub.add_parser("layout", help="a design as a GDSII mask: bias pre-compensation, DRC, model check",
                       description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("--design", default="design2", action=Given,
                   help="named design (design1, design2, table4.4, ga-best) or a TOML file [design2]")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a design field, SI or with units: Lf=2mm, wl=3um (repeatable)")
    p.add_argument("--run", default=None, metavar="NAME", help="an archived run (name or directory)")
    p.add_argument("--index", default=None, metavar="K", help="with --run: row K (0-based) of its result table")
    p.add_argument("--bias", default="0", help="etch bias per edge, drawn outward (1um) [0]")
    p.add_argument("--out", required=True, metavar="FILE.gds", help="the GDSII file to write")
    p.add_argument("--png", default=None, metavar="FILE.png", help="also a picture (png, svg, pdf, ...)")
    p.add_argument("--layer", action="append", metavar="NAME=LAYER[/DATATYPE]",
                   help="put a layer on other GDSII numbers: device=10/0 (repeatable; names: pad, bondring, "
                        "device, contact, streets, notes)")
    p.add_argument("--force", action="store_true", help="write the file despite design-rule violations")
    p.set_defaults(func=cmd_layout, design_given=False)


"""The GDSII file: one cell per sensor, a top cell for the die, the layer map in the file.

Units: user unit 1 um, database unit 1 nm (``gdstk.Library(unit=1e-6, precision=1e-9)``), so
every coordinate is an integer number of nanometres. GDSII has no cell or library properties
and allows 128 bytes of properties per element, so the file says what it holds in text
elements on the ``notes`` layer (63/0, not a mask): the layer map in the die cell
(``name=layer/datatype: step, description``), the bias and the design fields (SI) in each
sensor cell. Every polygon of a sensor cell carries its part as property 1 (``mass``, ...).

:func:`export` runs the design-rule check first and writes nothing when it finds a violation
(unless ``force``); the file is written to a temporary name beside the target and renamed, so
a failed write leaves no partial file either.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import gdstk

from ..errors import InputError
from .geometry import GRID, LAYERS, UM, Layer, SensorDrawing
from .rules import DesignRules, Violation, drc

__all__ = ["DRCError", "build_library", "export", "ExportResult"]


class DRCError(InputError):
    """The drawing breaks a design rule: nothing was written."""

    def __init__(self, message: str, violations: list[Violation]):
        super().__init__(message)
        self.violations = violations


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export` wrote: the path and the violations it was forced past (if any)."""

    path: Path
    violations: list[Violation]


def _layer_map(layers: dict[str, Layer]) -> list[str]:
    return [f"{k}={v.layer}/{v.datatype}: {v.step}, {v.description}" for k, v in layers.items()]


def build_library(drawings: dict[str, SensorDrawing], top: str = "DIE",
                  layers: dict[str, Layer] | None = None, rotated: dict[str, str] | None = None) -> gdstk.Library:
    """A library of one cell per drawing (named by its key) and a die cell ``top`` placing them
    side by side, ringed by the bond ring (layer ``bondring``) and outlined by the cleave
    streets (layer ``streets``); ``layers`` is the layer map (default :data:`LAYERS`).
    ``rotated`` maps a name to a drawing's key: that cell placed again, turned by 90 degrees
    (a sensor of the second axis, Section 2.1.1)."""
    layers = layers if layers is not None else LAYERS
    lib = gdstk.Library(name="latchopt", unit=UM, precision=GRID)
    die = gdstk.Cell(top)
    x = 0.0
    boxes = []
    margin = ring = 0.0
    cells = {}
    for name, drawing in drawings.items():
        cell = drawing.cell(name, layers)
        lib.add(cell)
        box = cell.bounding_box()
        assert box is not None, f"cell {name} is empty"
        (x0, y0), (x1, y1) = box
        notes = layers["notes"]
        for i, text in enumerate(drawing.describe()):  # the design, as text in the sensor's cell
            cell.add(gdstk.Label(text, (x0, y0 - 40.0 * (i + 1)), layer=notes.layer, texttype=notes.datatype))
        cells[name] = cell
    placements = [(name, cells[name], 0.0) for name in drawings]
    placements += [(name, cells[of], math.pi / 2) for name, of in (rotated or {}).items()]
    for name, cell, angle in placements:
        ref = gdstk.Reference(cell, (0.0, 0.0), rotation=angle)
        (x0, y0), (x1, y1) = ref.bounding_box()
        ref.origin = (x - x0, 0.0)
        die.add(ref)
        boxes.append((x, y0, x + x1 - x0, y1))
        params = drawings[name if name in drawings else (rotated or {})[name]].params
        x += x1 - x0 + params.die_margin / UM
        margin, ring = params.die_margin / UM, params.ring_width / UM
    if boxes:
        bx0, by0 = min(b[0] for b in boxes) - margin, min(b[1] for b in boxes) - margin
        bx1, by1 = max(b[2] for b in boxes) + margin, max(b[3] for b in boxes) + margin
        outer = gdstk.rectangle((bx0 - ring, by0 - ring), (bx1 + ring, by1 + ring))
        br = layers["bondring"]
        die.add(*gdstk.boolean(outer, gdstk.rectangle((bx0, by0), (bx1, by1)), "not",
                               layer=br.layer, datatype=br.datatype))
        st = layers["streets"]
        die.add(gdstk.rectangle((bx0 - ring - margin, by0 - ring - margin), (bx1 + ring + margin, by1 + ring + margin),
                                layer=st.layer, datatype=st.datatype))
    notes = layers["notes"]
    for i, text in enumerate(_layer_map(layers)):  # the layer map, as text in the die cell
        die.add(gdstk.Label(text, (0.0, -400.0 - 40.0 * i), layer=notes.layer, texttype=notes.datatype))
    lib.add(die)
    return lib


def export(drawings: dict[str, SensorDrawing], path: str | Path, *, rules: DesignRules | None = None,
           force: bool = False, layers: dict[str, Layer] | None = None,
           rotated: dict[str, str] | None = None) -> ExportResult:
    """Check every drawing against ``rules``, then write the GDSII file ``path``.

    A violation raises :class:`DRCError` (one line: the count, the first one with its
    coordinates) and writes nothing, unless ``force``: then the file is written and the
    violations are returned.
    """
    violations = [v for d in drawings.values() for v in drc(d, rules)]
    if violations and not force:
        first = violations[0]
        raise DRCError(f"design-rule check: {len(violations)} violation(s), the first {first}; "
                       f"nothing written to {path} (--force writes it anyway)", violations)
    lib = build_library(drawings, layers=layers, rotated=rotated)
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.absolute().parent)
    os.close(fd)
    try:
        lib.write_gds(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; the file is an ordinary output
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return ExportResult(target, violations)

"""Design rules of the A.1 process and the design-rule check (DRC) of a drawn sensor.

The rules are checked on the mask as drawn (after the bias pre-compensation), through
KLayout's region checks (``klayout.db``), which return each violation as a pair of edges; a
violation is reported with the coordinates (um) of its first edge's midpoint.

Sources of the default values (:class:`DesignRules`):

- ``min_line`` = 3 um: the narrowest line the thesis designs, the lower bound of wl in
  Table 4.3 (A.1 states no rule; the 20 um DRIE of A.1.1 step 14 through AZ 5214, ~2 um of
  resist (A.1.2), gives lines of a few um, and Section 5.1 finds them ~1 um narrower).
- ``min_gap`` = 3 um: the gap between the reset actuators and the latches, "a gap of 3 um"
  (Section 2.1, Fig 2.2), the narrowest DRIE trench the thesis made (aspect ratio ~7 in 20 um).
- ``min_hole`` = 10 um: a release hole must open through the DRIE like a trench of the same
  aspect ratio as the 20 um holes of A.2.5 at the end of the etch; half of it leaves room for
  a bias of up to 5 um per edge.
- ``max_web`` = 40 um: released silicon (mass between holes, flexures, latches) must be
  undercut from both sides by the vapour-HF release of A.1.1 step 26; A.2.5's grid (60 um
  pitch, 20 um holes, 40 um edge margin) leaves 40 um webs, the widest the thesis released.
- ``min_anchor`` = 100 um: an anchor must keep oxide under it after the same undercut
  (20 um from each side), with room for a wire-bond pad (the 150 um anchors carry 120 um pads).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import gdstk

from ..errors import DesignError
from .geometry import SensorDrawing

__all__ = ["DesignRules", "Violation", "drc"]

_DBU = 1e-3  # um: the 1 nm grid of the file


@dataclass(frozen=True)
class DesignRules:
    """Rule values (m); see the module docstring for the source of each default."""

    min_line: float = 3e-6
    min_gap: float = 3e-6
    min_hole: float = 10e-6
    max_web: float = 40e-6
    min_anchor: float = 100e-6

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 < value < 1e-2):
                raise DesignError(f"design rule {f.name} = {value!r} m must be a length in (0, 1 cm)")


@dataclass(frozen=True)
class Violation:
    """One rule broken: which, the measured value and where (um, the file's coordinates)."""

    rule: str
    value: float  # m
    limit: float  # m
    x: float  # um
    y: float  # um

    def __str__(self) -> str:
        return (f"{self.rule}: {self.value * 1e6:.4g} um against {self.limit * 1e6:.4g} um "
                f"at ({self.x:.3f}, {self.y:.3f}) um")


def _region(polys: list[gdstk.Polygon]):
    import klayout.db as kdb

    region = kdb.Region()
    for p in polys:
        region.insert(kdb.Polygon([kdb.Point(round(x / _DBU), round(y / _DBU)) for x, y in p.points]))
    region.merge()
    return region


def _pairs(rule: str, pairs, limit: float) -> list[Violation]:
    """KLayout edge pairs as violations: the pair's distance, at its first edge's midpoint."""
    out = []
    for ep in pairs.each():
        c = ep.first.bbox().center()
        out.append(Violation(rule, ep.distance() * _DBU * 1e-6, limit, c.x * _DBU, c.y * _DBU))
    return out


def drc(drawing: SensorDrawing, rules: DesignRules | None = None, limit: int = 50) -> list[Violation]:
    """The violations of ``rules`` in ``drawing`` (at most ``limit`` per rule), empty when clean."""
    import klayout.db as kdb

    rules = rules if rules is not None else DesignRules()
    device = _region(drawing.device())
    d = lambda length: round(length / 1e-6 / _DBU)  # noqa: E731  m -> dbu
    out: list[Violation] = []
    # projection metrics: edges that face each other, as a line or a gap is measured (the
    # Euclidian metric would flag the polygonal arc of a rounded tip where it meets a flat)
    proj = kdb.Metrics.Projection
    # (and edge pairs at an angle of 89 degrees or more are corners, not lines: a rounded tip's
    # polygonal arc meets its flat at 90 degrees less half an arc step)
    kw = dict(metrics=proj, ignore_angle=89)
    out += _pairs("min_line", device.width_check(d(rules.min_line), **kw), rules.min_line)[:limit]
    out += _pairs("min_gap", device.space_check(d(rules.min_gap), **kw), rules.min_gap)[:limit]
    holes = _region(drawing.holes)
    out += _pairs("min_hole", holes.width_check(d(rules.min_hole), **kw), rules.min_hole)[:limit]
    # release (on the as-built lines, the drawing less the bias: the HF sees the etched silicon).
    # Flexures and latches: nothing wider than max_web survives an erosion by max_web / 2.
    bias = round(drawing.bias / 1e-6 / _DBU)
    for part in ("spring", "latch"):
        built = _region(drawing.parts.get(part, [])).sized(-bias)
        for poly in list(built.sized(-d(rules.max_web) // 2 - 1).each())[:limit]:
            c = poly.bbox().center()
            out.append(Violation(f"max_web ({part})", rules.max_web + 2 * _DBU * 1e-6, rules.max_web,
                                 c.x * _DBU, c.y * _DBU))
    # the mass: the webs of its hole grid, between holes and from the outermost holes to the edge
    # (the quarter-disc contacts on the edge are not counted: see docs/mask.md)
    if drawing.holes:
        boxes = [h.bounding_box() for h in drawing.holes]
        b_um = drawing.bias / 1e-6
        xs = sorted({round((bb[0][0] + bb[1][0]) / 2, 3) for bb in boxes})
        ys = sorted({round((bb[0][1] + bb[1][1]) / 2, 3) for bb in boxes})
        side = min(bb[1][0] - bb[0][0] for bb in boxes) + 2 * b_um
        pitch = max([q - p for p, q in zip(xs[:-1], xs[1:], strict=True)]
                    + [q - p for p, q in zip(ys[:-1], ys[1:], strict=True)] + [0.0])
        hx, hy = drawing.design.mass_width / 2e-6, drawing.design.Hm / 2e-6
        # where: the web between the first two holes of the first row (the grid is uniform)
        wx = (xs[0] + xs[1]) / 2 if len(xs) > 1 else xs[0]
        webs = [("between holes", pitch - side, wx, ys[0]),
                ("mass edge (x)", hx - (xs[-1] + side / 2), hx, 0.0),
                ("mass edge (y)", hy - (ys[-1] + side / 2), 0.0, hy)]
        for what, web, x, y in webs:
            if web * 1e-6 > rules.max_web + 1e-9:  # one 1 nm grid step: the holes are snapped to it
                out.append(Violation(f"max_web (mass, {what})", web * 1e-6, rules.max_web, x, y))
    for an in drawing.parts.get("anchor", []):
        (x0, y0), (x1, y1) = an.bounding_box()
        side = min(x1 - x0, y1 - y0) * 1e-6
        if side < rules.min_anchor:
            out.append(Violation("min_anchor", side, rules.min_anchor, (x0 + x1) / 2, (y0 + y1) / 2))
    return out

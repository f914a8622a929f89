"""The drawing checked against the lumped model: what the polygons say, measured back.

:func:`measure` reads a sensor cell (as written, or read back from the GDSII file), takes the
pre-compensation off (every device polygon offset inward by the bias stored in the cell) and
recomputes, from the polygons alone:

- the proof mass, area x t x rho with the holes and cut-out as drawn (the A.2.5 Mm of
  ``lumped().M``, which adds the flexures' Mf = Lf Wf t rho Ns Np / 3 on top);
- the release holes: how many, and their side;
- the footprint: the mass width times the height over both suspension bands (Section 6.3);
- the suspension beams (count per band, width, free length between the folds) and the latch
  (width, free length from the anchor to the tip's flat), from cross-sections of the polygons.

:func:`compare` sets them beside the model's numbers with the tolerances of :data:`TOLERANCES`.
The stiffness k recomputed from the measured Wf and Lf goes through the same closed form as the
model (Eq 4.29), so it checks the drawing, not the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gdstk

from ..model.design import MASS_CUTOUT, SensorDesign
from .geometry import UM

__all__ = ["Measured", "measure", "compare", "TOLERANCES", "Row"]

#: Relative tolerances of the comparison, and why they are not zero.
TOLERANCES: dict[str, tuple[float, str]] = {
    "proof_mass": (5e-3, "the drawing adds the two quarter-disc mass contacts (2 pi r^2/4) and leaves out "
                         "the four holes under the cut-out, ~4100 um^2 together, 0.06-0.2 % of the masses "
                         "of Table 4.3's box; A.2.5's Mm has neither"),
    "hole_sites": (0.0, "the hole grid is the model's count"),
    "footprint": (1e-5, "1 nm grid: a front design's Lf and Wf are rounded to it"),
    "widths": (1e-3, "1 nm grid on a >= 3 um line"),
    "lengths": (5e-5, "1 nm grid at each end, and the probe beside the latch beam meets the tip's arc "
                      "0.25 um off its lowest point (~1 nm)"),
}

_THIN = 1e-3  # um: width of the probe rectangle of a cross-section


def _parts(cell: gdstk.Cell) -> dict[str, list[gdstk.Polygon]]:
    out: dict[str, list[gdstk.Polygon]] = {}
    for p in cell.polygons:
        name = p.get_gds_property(1)
        if isinstance(name, bytes):  # as read back from a file, NUL-padded to an even length
            name = name.decode()
        if isinstance(name, str):
            name = name.rstrip("\x00")
        if name is not None:
            out.setdefault(name, []).append(p)
    return out


def _intervals(polys: list[gdstk.Polygon], *, x: float | None = None,
               y: float | None = None) -> list[tuple[float, float]]:
    """The extents of ``polys`` along a line x = const (intervals in y) or y = const (in x), sorted."""
    big = 1e6
    if x is not None:
        probe = gdstk.rectangle((x - _THIN / 2, -big), (x + _THIN / 2, big))
    else:
        assert y is not None
        probe = gdstk.rectangle((-big, y - _THIN / 2), (big, y + _THIN / 2))
    cut = gdstk.boolean(polys, probe, "and", precision=1e-4)
    axis = 1 if x is not None else 0
    spans = sorted((bb[0][axis], bb[1][axis]) for bb in (c.bounding_box() for c in cut))
    merged: list[list[float]] = []
    for lo, hi in spans:
        if merged and lo <= merged[-1][1] + 1e-4:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    return [(lo, hi) for lo, hi in merged]


_DBU = 1e-3  # um: the file's 1 nm grid


def _region(polys: list[gdstk.Polygon]):
    """The merged KLayout region of ``polys`` (a plain offset of gdstk's keyhole polygons, holes
    joined to the outline by zero-width cuts, would tear them open along the cuts)."""
    import klayout.db as kdb

    region = kdb.Region()
    for p in polys:
        region.insert(kdb.Polygon([kdb.Point(round(x / _DBU), round(y / _DBU)) for x, y in p.points]))
    region.merge()
    return region


def _hole_area(poly, i: int) -> float:
    import klayout.db as kdb

    return kdb.SimplePolygon(list(poly.each_point_hole(i))).area()


def _region_intervals(region, *, y: float) -> list[tuple[float, float]]:
    """The x extents (um) of ``region`` along the line y = const, sorted."""
    import klayout.db as kdb

    big = 10**9
    yy = round(y / _DBU)
    cut = region & kdb.Region(kdb.Box(-big, yy, big, yy + 1))
    return sorted((p.bbox().left * _DBU, p.bbox().right * _DBU) for p in cut.each())


def _bbox(polys: list[gdstk.Polygon]) -> tuple[float, float, float, float]:
    boxes = [p.bounding_box() for p in polys]
    return (min(b[0][0] for b in boxes), min(b[0][1] for b in boxes),
            max(b[1][0] for b in boxes), max(b[1][1] for b in boxes))


@dataclass(frozen=True)
class Measured:
    """What the drawing measures (SI: m, m^2, kg), the bias taken off."""

    bias: float
    cutout_area: float
    proof_mass_area: float
    proof_mass: float
    holes: int
    hole_side: float
    mass_width: float
    mass_height: float
    footprint: float
    beams_per_flexure: int
    Wf: float
    Lf: float
    wl: float
    ll: float
    k_drawn: float


def measure(cell: gdstk.Cell, design: SensorDesign, bias: float) -> Measured:
    """Measure the sensor in ``cell`` drawn with per-edge ``bias`` (m); ``design`` gives only the
    material (t, rho, E) to turn areas into masses and widths into k."""
    b = bias / UM
    parts = _parts(cell)
    undo = (lambda ps: gdstk.offset(ps, -b, join="miter", precision=1e-4)) if b else (lambda ps: ps)
    # the mass through KLayout's regions: they merge the file's pieces (a long polygon is split
    # into pieces of < 200 points when written) into polygons with true holes, fast
    drawn = _region(parts["mass"])
    built = drawn.sized(-round(b / _DBU)) if b else drawn
    area_um2 = built.area() * _DBU**2
    box = built.bbox()
    y0, y1 = box.bottom * _DBU, box.top * _DBU
    # holes: the holes of the merged drawn mass, the cut-out the one larger than the rest; sides
    # with the bias added back
    areas = sorted(_hole_area(poly, i) * _DBU**2 for poly in drawn.each() for i in range(poly.holes()))
    typical = areas[len(areas) // 2] if areas else 0.0
    sides = [math.sqrt(a) for a in areas if a < 2 * typical]  # release holes; the larger: cut-outs
    cutouts = [(math.sqrt(a) + 2 * b) ** 2 for a in areas if a >= 2 * typical]
    side = (sum(sides) / len(sides) + 2 * b) if sides else math.nan
    # the mass width on a line just above its lower edge (below the contacts, beside no cut-out)
    row = _region_intervals(built, y=y0 + 1.0)
    width = row[-1][1] - row[0][0]
    springs = undo(gdstk.boolean(parts["spring"], [], "or", precision=1e-4))
    sx0, sy0, sx1, sy1 = _bbox(springs)
    footprint_h = sy1 - sy0
    # beams of the upper right flexure: a vertical line through its middle
    right = [p for p in springs if p.bounding_box()[0][0] > 0 and p.bounding_box()[0][1] > 0]
    rx0, ry0, rx1, ry1 = _bbox(right)
    beams = _intervals(right, x=(rx0 + rx1) / 2)
    wf = sum(hi - lo for lo, hi in beams) / len(beams)
    lf = math.nan
    if len(beams) >= 3:  # the folds: the gap above beam 0 meets the outer fold, above beam 1 the inner one
        outer = _intervals(right, y=(beams[0][1] + beams[1][0]) / 2)
        inner = _intervals(right, y=(beams[1][1] + beams[2][0]) / 2)
        lf = outer[-1][0] - inner[0][1]
    latch = undo([p for p in parts["latch"] if p.bounding_box()[0][0] > 0])
    lx0, ly0, lx1, ly1 = _bbox(latch)
    cross = _intervals(latch, y=(ly0 + ly1) / 2 - 1.0)
    wl = cross[0][1] - cross[0][0]
    beam_left = cross[0][0]
    tip = _intervals(latch, x=beam_left - 0.25)  # beside the beam only the tip's arc
    anchors = undo([p for p in parts["anchor"] if p.bounding_box()[0][0] > 0])
    below = [iv for iv in _intervals(anchors, x=cross[0][1] + 1.0) if iv[1] <= ly0 + 1e-3]
    ll = tip[0][0] - max(iv[1] for iv in below) if below and tip else math.nan
    t, rho, E = design.t, design.density, design.youngs_modulus
    Wf, Lf = wf * UM, lf * UM
    k = design.n_parallel * E * t * Wf**3 / (len(beams) * Lf**3)  # Eq 4.29 on the drawn widths
    return Measured(
        bias=bias, cutout_area=sum(cutouts) * UM**2, proof_mass_area=area_um2 * UM**2,
        proof_mass=area_um2 * UM**2 * t * rho,
        holes=len(sides), hole_side=side * UM, mass_width=width * UM, mass_height=(y1 - y0) * UM,
        footprint=width * footprint_h * UM**2, beams_per_flexure=len(beams), Wf=Wf, Lf=Lf, wl=wl * UM,
        ll=ll * UM, k_drawn=k,
    )


@dataclass(frozen=True)
class Row:
    """One quantity: drawn against the model, relative difference and the tolerance."""

    name: str
    unit: str
    drawn: float
    model: float
    tolerance: float

    @property
    def relative(self) -> float:
        return abs(self.drawn - self.model) / abs(self.model) if self.model else abs(self.drawn)

    @property
    def ok(self) -> bool:
        return self.relative <= self.tolerance + 1e-12


def compare(m: Measured, design: SensorDesign, grid_sites: int, cutout_holes: int) -> list[Row]:
    """The measured drawing beside the model (``design.fabricated()``, the geometry drawn).

    ``grid_sites`` is the hole grid the drawing laid out, ``cutout_holes`` the sites it left
    out under the cut-out; drawn holes + cut-out holes must be the model's count exactly.
    """
    d = design.fabricated()
    lp = d.lumped()
    tol = {k: v[0] for k, v in TOLERANCES.items()}
    rho_t = d.density * d.t
    return [
        Row("proof mass Mm", "kg", m.proof_mass, rho_t * d.proof_mass_area, tol["proof_mass"]),
        Row("release holes (drawn + under cut-out)", "", m.holes + cutout_holes, d.etch_holes, tol["hole_sites"]),
        Row("hole grid sites", "", grid_sites, d.etch_holes, tol["hole_sites"]),
        Row("cut-out area", "m^2", m.cutout_area, MASS_CUTOUT**2, tol["footprint"]),
        Row("footprint", "m^2", m.footprint, d.footprint_area, tol["footprint"]),
        Row("beams in series Ns", "", m.beams_per_flexure, d.n_series, 0.0),
        Row("flexure width Wf", "m", m.Wf, d.Wf, tol["widths"]),
        Row("flexure length Lf", "m", m.Lf, d.Lf, tol["lengths"]),
        Row("latch width wl", "m", m.wl, d.wl, tol["widths"]),
        Row("latch length ll", "m", m.ll, d.ll, tol["lengths"]),
        Row("k from drawn Wf, Lf (same Eq 4.29: checks the drawing only)", "N/m", m.k_drawn, lp.k, 3 * tol["widths"]),
    ]

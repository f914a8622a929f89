"""The sensor drawn from a :class:`SensorDesign`: the polygons the lumped model assumes.

Every dimension comes from the design (SI) or from :class:`LayoutParameters`; the polygons are
built in micrometres, the unit of the GDSII file (this module is the SI/um boundary). The
parts, each a function returning polygons, follow the geometry of A.2.5 ``ssc3_optim`` that
:mod:`latchopt.model.design` turns into lumped parameters:

- proof mass: Hm x Wm with Wm = 2 Lf + 110 um, less one (120 um)^2 cut-out (a window near
  the centre, in place of the four grid sites it covers), pierced by the
  20 um release holes on a 60 um grid of ceil((Hm - 40 um)/60 um) x ceil((Wm - 40 um)/60 um)
  sites (the hole grid of the M formula, A.2.5 / Eq 4.30's mass);
- suspension (Eq 4.29): Np = 4 folded flexures, two in each band above and below the mass,
  each of Ns beams of length Lf and width Wf in series; beam pitch Wf + 40.5 um, so a band is
  h_s = Ns (Wf + 40.5 um) high and the footprint Wm x (Hm + 2 h_s) (Fig 2.1, Section 6.3);
- latches (Eq 4.30, Fig 2.2): two cantilevers ll x wl beside the mass, each ending in a
  quarter-disc tip of radius r (the pi r^2/4 of the latch mass m); the mass carries a
  quarter-disc contact of radius r on each side. The tip centre is r + di from the contact
  centre across the motion and ybar above it along it, so first contact is at
  yc = ybar - sqrt((2r)^2 - (r + di)^2), the model's contact onset;
- anchors at the fixed end of every flexure and latch, with a bond pad (layer ``pad``) on each,
  and the sidewall contact metal (layer ``contact``) over the latch tip and the mass contact.

The mass moves along +y. Bias pre-compensation (``bias``, per edge) grows every device-layer
solid outward by ``bias`` and shrinks every hole by it, so that an etch that moves each
sidewall inward by ``bias`` leaves the designed geometry. (``SensorDesign.etch_bias`` is the
total width a line loses, both sidewalls: a per-edge ``bias`` b is ``etch_bias = 2 b``.)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields

import gdstk

from ..errors import DesignError
from ..model.design import SensorDesign

__all__ = ["LAYERS", "Layer", "LayoutParameters", "SensorDrawing", "draw_sensor", "layer_map", "UM", "GRID"]

UM = 1e-6  # metres per micrometre: the file's user unit
GRID = 1e-9  # the file's database unit, 1 nm (m)


@dataclass(frozen=True)
class Layer:
    """One mask layer: GDSII (layer, datatype), its A.1.1 photo step and what it is."""

    name: str
    layer: int
    datatype: int
    step: str
    description: str


#: The layer map: the device-wafer masks of the A.1.1 process flow, numbered as its photo steps
#: (Photo 1 .. Photo 5); the cap wafer's Photos 6-8 are another wafer and are not drawn here.
LAYERS: dict[str, Layer] = {layer.name: layer for layer in (
    Layer("pad", 1, 0, "A.1.1 Photo 1", "bond-pad metal Cr/Pt/Au, lift-off"),
    Layer("bondring", 2, 0, "A.1.1 Photo 2", "wafer-bond ring Cr/Au, lift-off"),
    Layer("device", 3, 0, "A.1.1 Photo 3", "device DRIE through the SOI layer; drawn: silicon kept"),
    Layer("contact", 4, 0, "A.1.1 Photo 4", "latch sidewall contact metal Cr/Au, sputtered"),
    Layer("streets", 5, 0, "A.1.1 Photo 5", "backside cleave-assist streets (DRIE), die outline"),
    Layer("notes", 63, 0, "none", "text only, not a mask: layer map, design, bias"),
)}


def layer_map(changes: dict[str, tuple[int, int]] | None = None) -> dict[str, Layer]:
    """:data:`LAYERS` with some layers moved to other GDSII (layer, datatype) numbers (a foundry's
    own map); an unknown name, a number outside 0-255 or two layers on one number is an error."""
    out = dict(LAYERS)
    for name, (number, datatype) in (changes or {}).items():
        if name not in LAYERS:
            raise DesignError(f"unknown layer {name!r}; known layers: {', '.join(LAYERS)}")
        if not all(isinstance(v, int) and 0 <= v <= 255 for v in (number, datatype)):
            raise DesignError(f"layer {name} = {number}/{datatype}: GDSII layer and datatype are 0-255")
        out[name] = dataclasses.replace(LAYERS[name], layer=number, datatype=datatype)
    pairs = [(v.layer, v.datatype) for v in out.values()]
    if len(set(pairs)) != len(pairs):
        shown = ", ".join(f"{k}={v.layer}/{v.datatype}" for k, v in out.items())
        raise DesignError(f"two layers on one number: {shown}")
    return out


@dataclass(frozen=True)
class LayoutParameters:
    """The drawing's own constants (m): what the lumped model does not fix.

    Defaults are the A.2.5 layout constants where the model has them (hole grid, band pitch,
    cut-out); the rest are named choices that leave the model's geometry unchanged.

    Attributes
    ----------
    spring_gap : gap between adjacent flexure beams and between the mass and the first beam
        (m); 40.5 um: h_s = Ns (Wf + 40.5 um) in the footprint of A.2.5.
    truss : width of the folds joining beams in series and of the link to the mass (m); 20 um,
        stiff against the beams (>= 1.7 x Wf at the Table 4.3 upper bound) and still released
        (below the 40 um release web).
    anchor : side of the square anchors (m); 150 um, wide enough not to release under the
        40 um web undercut and to carry a pad.
    pad_inset : pad metal inset inside its anchor (m); 15 um.
    contact_overlap : contact metal drawn beyond the tip outline, for the sidewall coverage
        of A.1.1 step 20 (m); 5 um.
    die_margin : clearance from the sensor to the bond ring (m); 200 um.
    ring_width : bond-ring width (m); 100 um.
    hole_pitch, hole_size, hole_edge, cutout : the A.2.5 hole grid (60, 20, 40 um) and the
        (120 um)^2 cut-out.
    """

    spring_gap: float = 40.5e-6
    truss: float = 20e-6
    anchor: float = 150e-6
    pad_inset: float = 15e-6
    contact_overlap: float = 5e-6
    die_margin: float = 200e-6
    ring_width: float = 100e-6
    hole_pitch: float = 60e-6
    hole_size: float = 20e-6
    hole_edge: float = 40e-6
    cutout: float = 120e-6

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 < value < 1e-2):
                raise DesignError(f"layout parameter {f.name} = {value!r} m must be a length in (0, 1 cm)")
        if self.hole_size >= self.hole_pitch:
            raise DesignError(f"hole_size = {self.hole_size:g} m must be smaller than hole_pitch = "
                              f"{self.hole_pitch:g} m")
        if 2 * self.pad_inset >= self.anchor:
            raise DesignError(f"pad_inset = {self.pad_inset:g} m leaves no pad on a {self.anchor:g} m anchor")


@dataclass
class SensorDrawing:
    """One sensor drawn: polygons (um) per part and layer, and what they were drawn from.

    ``parts`` maps a part name (``mass``, ``spring``, ``latch``, ``anchor``, ``contact``,
    ``pad``) to its polygons; the device-layer parts are ``mass``, ``spring``, ``latch``,
    ``anchor``. ``holes`` are the release holes as drawn (after the bias), ``grid_sites`` the
    number of sites of the A.2.5 hole grid (holes under the cut-out are not drawn).
    """

    design: SensorDesign
    bias: float
    params: LayoutParameters
    parts: dict[str, list[gdstk.Polygon]] = field(default_factory=dict)
    holes: list[gdstk.Polygon] = field(default_factory=list)
    grid_sites: int = 0

    def device(self) -> list[gdstk.Polygon]:
        """Every polygon of the device (DRIE) layer."""
        return [p for name in ("mass", "spring", "latch", "anchor") for p in self.parts.get(name, [])]

    def cell(self, name: str, layers: dict[str, Layer] | None = None) -> gdstk.Cell:
        """A gdstk cell holding the drawing, each polygon on its layer, tagged with its part
        (GDSII property 1) so that the check can find the parts in the file it reads back."""
        cell = gdstk.Cell(name)
        layer_of = {"mass": "device", "spring": "device", "latch": "device", "anchor": "device",
                    "contact": "contact", "pad": "pad"}
        for part, polys in self.parts.items():
            lay = (layers or LAYERS)[layer_of[part]]
            for p in polys:
                q = gdstk.Polygon(p.points, layer=lay.layer, datatype=lay.datatype)
                q.set_gds_property(1, part)
                cell.add(q)
        return cell

    def describe(self) -> list[str]:
        """The bias and the design fields (SI) as short ``key=value`` texts, for the file."""
        return [f"bias_um={self.bias / UM:.6g}", *(f"{k}={v!r}" for k, v in self.design.to_dict().items())]


def _rect(x0: float, y0: float, x1: float, y1: float) -> gdstk.Polygon:
    return gdstk.rectangle((min(x0, x1), min(y0, y1)), (max(x0, x1), max(y0, y1)))


def _quarter(cx: float, cy: float, radius: float, start: float) -> gdstk.Polygon:
    """A quarter disc of ``radius`` centred at (cx, cy), from angle ``start`` (rad) a quarter turn;
    arcs to 1 nm (the grid), so its area is pi r^2/4 to < 1e-5."""
    return gdstk.ellipse((cx, cy), radius, initial_angle=start, final_angle=start + math.pi / 2, tolerance=1e-3)


def _grow(polys: list[gdstk.Polygon], amount: float) -> list[gdstk.Polygon]:
    """Every edge moved outward by ``amount`` (um; inward when negative), square corners kept."""
    if amount == 0:
        return [gdstk.Polygon(p.points) for p in polys]
    return gdstk.offset(polys, amount, join="miter", precision=1e-3)


#: the most release holes drawn for one sensor: far above any Table 4.3 design, far below a
#: size that would take minutes and gigabytes to draw and check
MAX_HOLES = 200_000


def _mass(d: SensorDesign, lp: LayoutParameters,
          bias_um: float) -> tuple[list[gdstk.Polygon], list[gdstk.Polygon], int]:
    """Proof mass (A.2.5): outline, cut-out and release-hole grid; returns (mass, holes, grid sites)."""
    hm, wm = d.Hm / UM, d.mass_width / UM
    pitch, size, edge, cut = lp.hole_pitch / UM, lp.hole_size / UM, lp.hole_edge / UM, lp.cutout / UM

    def count(extent: float) -> int:  # the model's count (design.etch_holes), same tolerance
        n = (extent - edge) / pitch
        return max(0, math.ceil(n - 1e-9 * max(1.0, abs(n))))

    ny, nx = count(hm), count(wm)
    if nx * ny == 0:
        raise DesignError(f"no release hole fits the mass ({d.Hm / UM:g} x {d.mass_width / UM:g} um, hole pitch "
                          f"{pitch:g} um, edge {edge:g} um): it cannot be drawn or released")
    if nx * ny > MAX_HOLES:
        raise DesignError(f"the mass ({d.Hm / UM:g} x {d.mass_width / UM:g} um) holds {nx * ny} release holes, "
                          f"more than the {MAX_HOLES} a drawing takes (Table 4.3's largest mass holds ~5,000)")
    site_x = [(i - (nx - 1) / 2) * pitch for i in range(nx)]  # the grid centred on the mass
    site_y = [(j - (ny - 1) / 2) * pitch for j in range(ny)]
    # the cut-out: A.2.5 subtracts (120 um)^2 without placing it. Drawn as a window centred between
    # four sites next to the centre: at the default 120 um = 2 pitches its edges fall in the middle
    # of the webs, so the silicon around it is a 20 um web like the rest (a notch at an edge would
    # leave a ~50 um web where holes were dropped, beyond the release rule)
    cx = (site_x[max(nx // 2 - 1, 0)] + site_x[min(nx // 2, nx - 1)]) / 2
    cy = (site_y[max(ny // 2 - 1, 0)] + site_y[min(ny // 2, ny - 1)]) / 2
    window = _rect(cx - cut / 2, cy - cut / 2, cx + cut / 2, cy + cut / 2)
    holes = []
    for x in site_x:
        for y in site_y:
            if abs(x - cx) < (cut + size) / 2 and abs(y - cy) < (cut + size) / 2:
                continue  # inside (or touching) the cut-out: not drawn
            holes.append(_rect(x - size / 2, y - size / 2, x + size / 2, y + size / 2))
    drawn_holes = _grow(holes, -bias_um)  # a hole is a gap: it shrinks by the bias on each side
    voids = drawn_holes + _grow([window], -bias_um)
    mass = gdstk.boolean(_grow([_rect(-wm / 2, -hm / 2, wm / 2, hm / 2)], bias_um), voids, "not", precision=1e-3)
    return mass, drawn_holes, nx * ny


def _springs(d: SensorDesign, lp: LayoutParameters) -> tuple[list[gdstk.Polygon], list[gdstk.Polygon]]:
    """Np = 4 folded flexures of Ns beams (Eq 4.29), unbiased; returns (springs, anchors).

    Right flexure of the upper band: beam i (0 = next to the mass) spans x in
    [55 um, 55 um + Lf] (the free length Lf between the folds) at y = Hm/2 + gap + i (Wf + gap).
    The mass link and the folds alternate ends: the link joins the mass to beam 0 at the
    inner end, beam i to beam i+1 at the outer end for even i and the inner end for odd i; the
    last beam's free end is anchored. The other three flexures are mirror images.
    """
    if d.n_parallel != 4:
        raise DesignError(f"n_parallel = {d.n_parallel}: the layout draws Np = 4 folded flexures "
                          "(two in each band, Fig 2.1)")
    if d.n_series % 2 == 0:
        raise DesignError(f"n_series = {d.n_series}: the layout anchors the last beam at its outer end, "
                          "which needs an odd number of beams in series")
    hm, lf, wf = d.Hm / UM, d.Lf / UM, d.Wf / UM
    gap, wt, a = lp.spring_gap / UM, lp.truss / UM, lp.anchor / UM
    x_in, x_out = 55.0, 55.0 + lf  # Wm = 2 Lf + 110 um: 55 um each side of the centre line
    ns = d.n_series
    ys = [hm / 2 + gap + i * (wf + gap) for i in range(ns)]
    shapes = [_rect(x_in, y, x_out, y + wf) for y in ys]
    shapes.append(_rect(x_in - wt, hm / 2, x_in, ys[0] + wf))  # link to the mass
    for i in range(ns - 1):
        if i % 2 == 0:
            shapes.append(_rect(x_out, ys[i], x_out + wt, ys[i + 1] + wf))
        else:
            shapes.append(_rect(x_in - wt, ys[i], x_in, ys[i + 1] + wf))
    anchor = _rect(x_out, ys[-1], x_out + a, ys[-1] + a)  # at the last beam's outer end
    spring = gdstk.boolean(shapes, [], "or", precision=1e-3)
    springs, anchors = [], []
    for sx, sy in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
        springs += [p.copy().scale(sx, sy) for p in spring]
        anchors.append(anchor.copy().scale(sx, sy))
    return springs, anchors


def _latches(d: SensorDesign, lp: LayoutParameters) -> dict[str, list[gdstk.Polygon]]:
    """The two latches (Eq 4.30) and the mass contacts they catch, unbiased.

    Right side: the mass contact is a quarter disc of radius r on the mass edge, centre
    C_m = (Wm/2, Hm/2 - r - ybar), bulging to +x and +y; the latch tip a quarter disc of the
    same r, centre C_l = C_m + (r + di, ybar), bulging to -x and -y, on the top of a beam
    x in [C_l.x, C_l.x + wl], whose free length ll runs from the anchor to the tip's flat
    (the (ll + 40 um) of m is ll plus the tip, r = 40 um). Left side mirrored.
    """
    hm, wm = d.Hm / UM, d.mass_width / UM
    r, di, ybar, wl, ll, a = d.r / UM, d.di / UM, d.ybar / UM, d.wl / UM, d.ll / UM, lp.anchor / UM
    cmx, cmy = wm / 2, hm / 2 - r - ybar
    clx, cly = cmx + r + di, cmy + ybar
    bump = _quarter(cmx, cmy, r, 0.0)
    tip = _quarter(clx, cly, r, math.pi)
    beam = _rect(clx, cly - r - ll, clx + wl, cly)
    latch = gdstk.boolean([tip, beam], [], "or", precision=1e-3)
    anchor = _rect(clx, cly - r - ll - a, clx + a, cly - r - ll)
    ov = lp.contact_overlap / UM
    contact = [_quarter(clx, cly, r + ov, math.pi), _quarter(cmx, cmy, r + ov, 0.0)]
    out: dict[str, list[gdstk.Polygon]] = {"latch": [], "bump": [], "anchor": [], "contact": []}
    for sx in (1, -1):
        out["latch"] += [p.copy().scale(sx, 1) for p in latch]
        out["bump"].append(bump.copy().scale(sx, 1))
        out["anchor"].append(anchor.copy().scale(sx, 1))
        out["contact"] += [c.copy().scale(sx, 1) for c in contact]
    return out


def draw_sensor(design: SensorDesign, bias: float = 0.0, params: LayoutParameters | None = None) -> SensorDrawing:
    """The sensor of ``design`` drawn with a per-edge pre-compensation ``bias`` (m, >= 0).

    The geometry drawn is the as-built one the model simulates, ``design.fabricated()`` (a
    design that already carries an ``etch_bias`` is drawn at its as-built widths), grown by
    ``bias``. The bias must be below half the narrowest line (Wf, wl): beyond it the etch that
    the pre-compensation assumes would have cut the uncompensated line through.
    """
    lp = params if params is not None else LayoutParameters()
    if not (isinstance(bias, (int, float)) and math.isfinite(bias) and bias >= 0):
        raise DesignError(f"bias = {bias!r} m must be a finite length >= 0")
    d = design.fabricated()
    name, width = min((("Wf", d.Wf), ("wl", d.wl)), key=lambda nw: nw[1])
    if not bias < width / 2:
        raise DesignError(f"bias = {bias / UM:g} um must be below half the narrowest line, {name} = "
                          f"{width / UM:g} um (the etch it compensates would cut that line through)")
    # on the 1 nm grid the file is written on, so what is checked (webs, areas) is what is drawn
    bias = round(bias / GRID) * GRID
    b = bias / UM
    mass, holes, sites = _mass(d, lp, b)
    springs, spring_anchors = _springs(d, lp)
    lat = _latches(d, lp)
    mass = gdstk.boolean(mass, _grow(lat["bump"], b), "or", precision=1e-3)
    anchors = spring_anchors + lat["anchor"]
    inset = lp.pad_inset / UM
    pads = []
    for an in anchors:  # pads inside the drawn (designed) anchor, not grown: metal is lift-off
        (x0, y0), (x1, y1) = an.bounding_box()
        pads.append(_rect(x0 + inset, y0 + inset, x1 - inset, y1 - inset))
    parts = {
        "mass": mass,
        "spring": _grow(springs, b),
        "latch": _grow(lat["latch"], b),
        "anchor": _grow(anchors, b),
        "contact": lat["contact"],
        "pad": pads,
    }
    return SensorDrawing(design=d, bias=bias, params=lp, parts=parts, holes=holes, grid_sites=sites)

"""Sensor geometry, validation and the lumped parameters of the reduced-order model.

All quantities are SI (metres, kilograms, newtons, pascals). The formulas follow the
optimisation code of the thesis, Appendix A.2.5 (``ssc3_optim``), which is also what
Eq. 4.29 (suspension stiffness) and Eq. 4.30 (latch stiffness) describe.

A design is what is drawn. ``etch_bias`` says how much narrower the etched lines come out
(Section 5.1 fits the shock tests with springs and latches ~1 um narrower than drawn);
:meth:`SensorDesign.fabricated` is the as-built design, and :meth:`SensorDesign.lumped`
of a biased design is that of the as-built one.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from decimal import Decimal
from pathlib import Path
from typing import Any, Mapping

from ..errors import DesignError, InputError
from ..units import check_number, one_line, read_toml, show, show_key

__all__ = [
    "SensorDesign",
    "LumpedParameters",
    "DesignError",
    "NAMED_DESIGNS",
    "DESIGN_VARIABLES",
    "FIELD_DIMENSIONS",
    "check_field",
    "TABLE_4_3_BOUNDS",
    "contact_stiffness",
    "MASS_CUTOUT",
]

#: The six optimisation variables of Table 4.3, in the thesis' order x = [t Lf Wf Hm wl ll].
DESIGN_VARIABLES = ("t", "Lf", "Wf", "Hm", "wl", "ll")

#: Table 4.3 bounds (SI). ``t`` has no effect on the threshold (Section 4.6).
TABLE_4_3_BOUNDS = {
    "t": (1e-6, 50e-6),
    "Lf": (1e-3, 2e-3),
    "Wf": (3e-6, 20e-6),
    "Hm": (1e-3, 3e-3),
    "wl": (3e-6, 18e-6),
    "ll": (200e-6, 600e-6),
}

# Layout constants of the A.2.5 mass/suspension geometry (m).
_MASS_FRAME = 110e-6  # Wm = 2 Lf + 110 um
_HOLE_PITCH = 60e-6  # etch-hole pitch
_HOLE_EDGE = 40e-6  # margin subtracted before counting holes
_HOLE_SIZE = 20e-6  # square etch hole side
MASS_CUTOUT = 120e-6  # (120 um)^2 removed from the mass (public: latchopt.mask draws it)
_SUSPENSION_BAND_EXTRA = 40.5e-6  # per series beam, added to Wf (Fig 2.1 footprint)
_HOLE_COUNT_TOL = 1e-9  # relative tolerance before ceil(): Design 2 is exactly 51 holes wide



#: The dimension of every design field: a design file or ``--set`` may give it with a unit of
#: that dimension ("2mm", "160GPa"); a unit of another dimension is refused.
FIELD_DIMENSIONS: dict[str, str] = {
    "t": "length", "Lf": "length", "Wf": "length", "Hm": "length", "wl": "length", "ll": "length",
    "r": "length", "di": "length", "ybar": "length", "n_parallel": "dimensionless", "n_series": "dimensionless",
    "youngs_modulus": "pressure", "density": "density", "contact_modulus": "pressure",
    "contact_poisson": "dimensionless", "contact_length": "length", "contact_load": "force",
    "etch_bias": "length", "etch_mass": "flag",
}
_INTEGER_FIELDS = ("n_parallel", "n_series")

# Allowed ranges: (0, upper] for every real field, and a floor below which the model is not
# meant to go (and float arithmetic would underflow). Far outside any MEMS device on both sides.
_UPPER = {"length": 1.0, "pressure": 1e13, "density": 1e5, "force": 1e3}
_UPPER_FIELD = {"contact_poisson": 0.5}
_FLOOR = {"length": (1e-9, "1 nm"), "pressure": (1.0, "1 Pa"), "density": (1e-3, "1e-3 kg/m3"),
          "force": (1e-12, "1e-12 N")}
_MAX_COUNT = 1000  # flexures in parallel / beams in series
#: Fields with a narrower physical range than their dimension's: (lo, hi, the range and its reason).
#: t is the device layer of an SOI wafer that DRIE etches through: below 1 um (the Table 4.3
#: box's own lower bound; the thesis' devices are 20 um) no through-etched, released structure
#: of this kind is made, and 1 mm is a whole wafer's thickness.
_FIELD_RANGE: dict[str, tuple[float, float, str]] = {
    "t": (1e-6, 1e-3, "1 um <= t <= 1 mm: the thickness of an SOI device layer etched through by DRIE "
                      "(thinner is no released structure; 1 mm is a whole wafer)"),
}


def check_field(name: str, value: Any, *, label: str | None = None, where: str | None = None,
                error: type[InputError] = DesignError, text: bool = True) -> Any:
    """One design field checked and converted to SI: a number or a unit string of its dimension.

    ``label`` is how the message names it (``"variables.Lf[0]"``; default ``name``), ``where``
    the file. The allowed range is the field's (e.g. 0 < Lf <= 1 m, at least 1 nm; the
    thickness t 1 um to 1 mm); relations between fields (wl < ll, ...) are checked when a
    design is built. ``text=False`` (a value from a TOML file) refuses a quoted number such as
    ``"5"``: a string there must carry a unit.
    """
    label = label or name
    dim = FIELD_DIMENSIONS[name]
    if dim == "flag":  # a switch: true/false (also "true"/"false" from --set)
        if text and isinstance(value, str) and value.strip().lower() in ("true", "false"):
            return value.strip().lower() == "true"
        if not isinstance(value, bool):
            message = f"{label} = {show(value)} must be true or false" + ("" if text else " (unquoted)")
            raise error(f"{where}: {message}" if where else message)
        return value
    if name == "etch_bias":  # zero (as drawn) allowed; its bound by the widths is a relation
        return check_number(label, value, lo=0.0, hi=_UPPER[dim], dimension=dim, where=where, error=error,
                            text=text)
    if name in _INTEGER_FIELDS:
        return check_number(label, value, lo=1, hi=_MAX_COUNT, integer=True, where=where, error=error, text=text)
    hi = _UPPER_FIELD.get(name, _UPPER.get(dim))
    x = check_number(label, value, lo=0.0, lo_open=True, hi=hi, dimension=dim, where=where, error=error, text=text)
    if dim in _FLOOR and x < _FLOOR[dim][0]:
        message = f"{label} = {show(value)} is below the smallest {dim} the model takes ({_FLOOR[dim][1]})"
        raise error(f"{where}: {message}" if where else message)
    if name in _FIELD_RANGE:
        lo, hi, reason = _FIELD_RANGE[name]
        if not lo <= x <= hi:
            message = f"{label} = {show(value)} is outside {reason}"
            raise error(f"{where}: {message}" if where else message)
    return x


def _thinned(width: float, bias: float) -> float:
    """An etched line's as-built width (m): the difference taken in decimal on the shortest
    reprs, so Design 2 with a 1 um bias is exactly the design drawn with Wf = 11 um."""
    return float(Decimal(repr(width)) - Decimal(repr(bias)))


@dataclass(frozen=True)
class SensorDesign:
    """One latching shock-sensor design (SI units throughout).

    The first six fields are the Table 4.3 optimisation variables; the rest are the fixed
    parameters of A.2.5 ``ssc3_optim`` and Eq. 4.28, overridable for studies.

    Attributes
    ----------
    t : device thickness (m)
    Lf : suspension flexure length (m)
    Wf : suspension flexure width (m)
    Hm : proof-mass height (m)
    wl : latch cantilever width (m)
    ll : latch cantilever length (m)
    r : latch tip / mass corner contact radius (m)
    di : initial horizontal offset latch-mass (m)
    ybar : mass travel to the latched position, y0 in Table 4.1 (m)
    n_parallel : folded flexures in parallel, p in Eq 4.29
    n_series : beams in series per flexure, n in Eq 4.29
    youngs_modulus : E for suspension and latch (Pa), 160 GPa in A.2.5
    density : silicon density (kg/m^3), 2330 in A.2.5
    contact_modulus, contact_poisson, contact_length, contact_load : Hertz line-contact
        constants of Eq 4.28 (Pa, -, m, N): 169 GPa, 0.28, 20 um, 5 mN in A.2.5
    etch_bias : total width lost by an etched line, both sidewalls together (m; 0 = as drawn).
        It thins the suspension flexures and the latches: as built Wf - etch_bias and
        wl - etch_bias (each sidewall recedes etch_bias / 2), as Section 5.1 does. The proof
        mass outline, its etch holes and the latch tip are left as drawn (a bias would change
        M by ~1.3 %/um, mostly through the 20 um holes; see docs/fidelity.md). Must satisfy
        0 <= etch_bias <= min(Wf, wl) - 1 nm. A problem spec may search it as a variable.
    etch_mass : opt-in variant (default False): the bias also etches the proof mass. Every
        sidewall of the mass recedes etch_bias / 2, so its outline shrinks to
        (Hm - b) x (Wm - b), the 120 um cut-out grows to (120 um + b)^2 and each 20 um etch
        hole to (20 um + b)^2. Only M changes: k and kl follow Wf and wl (as without it), the
        latch mass m follows wl (as without it), and the footprint stays the drawn one.
        The as-built M is in :meth:`lumped`; :meth:`fabricated` holds only the thinned lines
        (hole size and cut-out are layout constants, not fields).
    """

    t: float = 20e-6
    Lf: float = 1.495e-3
    Wf: float = 12e-6
    Hm: float = 2.025e-3
    wl: float = 8e-6
    ll: float = 460e-6
    r: float = 40e-6
    di: float = 15e-6
    ybar: float = 150e-6
    n_parallel: int = 4
    n_series: int = 5
    youngs_modulus: float = 160e9
    density: float = 2330.0
    contact_modulus: float = 169e9
    contact_poisson: float = 0.28
    contact_length: float = 20e-6
    contact_load: float = 5e-3
    etch_bias: float = 0.0
    etch_mass: bool = False

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, check_field(f.name, getattr(self, f.name)))
        if not self.di < self.r:
            raise DesignError(
                f"di = {self.di:g} m must be smaller than r = {self.r:g} m: the latch would miss the mass"
            )
        if self.proof_mass_area <= 0:
            raise DesignError(
                f"geometry gives a non-positive proof mass (Hm = {self.Hm:g} m, Lf = {self.Lf:g} m): "
                "the mass must be larger than its 120 um cut-out and etch holes"
            )
        offset = math.sqrt((2 * self.r) ** 2 - (self.r + self.di) ** 2)
        if not self.ybar > offset:
            raise DesignError(
                f"ybar = {self.ybar:g} m must exceed the contact-onset offset sqrt((2r)^2 - (r+di)^2) = {offset:g} m"
                f" (r = {self.r:g} m, di = {self.di:g} m): first contact would be at negative travel"
            )
        if not self.wl < self.ll:
            raise DesignError(f"wl = {self.wl:g} m must be smaller than ll = {self.ll:g} m: "
                              "the latch is a cantilever, longer than it is wide")
        if not self.Wf < self.Lf:
            raise DesignError(f"Wf = {self.Wf:g} m must be smaller than Lf = {self.Lf:g} m: "
                              "the flexures are beams, longer than they are wide")
        try:
            kc = contact_stiffness(self.contact_modulus, self.contact_poisson, self.contact_length, self.r,
                                   self.contact_load)
        except ArithmeticError:
            kc = math.nan
        if not (math.isfinite(kc) and kc > 0):
            raise DesignError(
                f"contact_modulus = {self.contact_modulus:g} Pa, contact_poisson = {self.contact_poisson:g}, "
                f"contact_length = {self.contact_length:g} m, contact_load = {self.contact_load:g} N and "
                f"r = {self.r:g} m give no positive Hertz contact stiffness (Eq 4.28: kc = {kc:g} N/m)"
            )
        if self.etch_bias:
            name, width = min((("Wf", self.Wf), ("wl", self.wl)), key=lambda nw: nw[1])
            # the as-built width as fabricated() takes it, too: the float test alone can pass a
            # bias whose decimal difference leaves 5e-22 m short of 1 nm
            if not (self.etch_bias <= width - _FLOOR["length"][0]
                    and _thinned(width, self.etch_bias) >= _FLOOR["length"][0]):
                raise DesignError(
                    f"etch_bias = {show(self.etch_bias)} m must be smaller than the narrowest line it thins, "
                    f"{name} = {show(width)} m (as built Wf - etch_bias and wl - etch_bias, at least 1 nm)"
                )

    # ---- construction -------------------------------------------------------------------
    @classmethod
    def named(cls, name: str) -> "SensorDesign":
        """A named design (:data:`NAMED_DESIGNS`): the thesis' ``design1``, ``design2``, ``table4.4``,
        ``ga-best``, and latchopt's first-stop optimum ``hybrid-friction-thesis``."""
        if isinstance(name, str) and name.lower() in RENAMED_DESIGNS:
            raise DesignError(f"design {show(name)} is now named {RENAMED_DESIGNS[name.lower()]!r} (latchopt's "
                              "first-stop friction optimum; the run hybrid-friction is now the full-criterion one)")
        try:
            values = NAMED_DESIGNS[name.lower()]
        except (KeyError, AttributeError):
            raise DesignError(
                f"unknown design {show(name)}; known designs: {', '.join(NAMED_DESIGNS)}"
            ) from None
        return cls(**values)

    def with_material(self, name: str) -> "SensorDesign":
        """This design with the fields of the material preset ``name`` (:data:`MATERIALS`)."""
        if not isinstance(name, str) or name not in MATERIALS:
            raise DesignError(f"unknown material {show(name)}; known materials: {', '.join(MATERIALS)}")
        return self.replace(**MATERIALS[name])

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base: "SensorDesign | None" = None) -> "SensorDesign":
        """Build from a mapping of SI values; unknown keys are an error. ``base`` gives defaults."""
        if not isinstance(data, Mapping):
            raise DesignError(f"a design is a table of fields (got {show(data)})")
        known = {f.name for f in fields(cls)}
        unknown = sorted(show_key(k) for k in set(data) - known)
        if unknown:
            raise DesignError(
                f"unknown design field(s) {', '.join(unknown)}; known fields: {', '.join(sorted(known))}"
            )
        base = base if base is not None else cls()
        return dataclasses.replace(base, **dict(data))

    @classmethod
    def from_toml(cls, path: str | Path) -> "SensorDesign":
        """Load a design from a TOML file: a flat table or a ``[design]`` table of fields.

        Values are SI numbers or unit strings of the field's dimension (``Lf = "2mm"``; a
        quoted number such as ``"5"`` is refused); ``base = "design2"`` takes the other fields
        from a named design; ``material = "silicon-110"`` (:data:`MATERIALS`) sets E, the density
        and the contact constants, before any field the file gives (a field beats the preset).
        An empty file is refused (it is not Design 2 by default). Any problem is a
        :class:`DesignError` naming the file.
        """
        where = one_line(str(path))
        data = read_toml(path, what="design file", error=DesignError)
        if "design" in data:
            if not isinstance(data["design"], dict):
                raise DesignError(f"{where}: design must be a table ([design]) of design fields "
                                  f"(got {show(data['design'])})")
            if len(data) > 1:
                others = ", ".join(sorted(show_key(k) for k in data if k != "design"))
                raise DesignError(f"{where}: unknown key(s) {others} beside the [design] table")
            data = data["design"]
        if not data:  # an empty file (or [design] table) would silently be Design 2
            raise DesignError(f"{where}: no design fields: give base = \"design2\" (or another named design) "
                              f"and/or fields such as Lf = \"2mm\"")
        data = dict(data)
        named = data.pop("base", None)
        material = data.pop("material", None)
        try:
            if named is not None and not isinstance(named, str):
                raise DesignError(f"base must be the name of a design (got {show(named)}); "
                                  f"known designs: {', '.join(NAMED_DESIGNS)}")
            base = cls.named(named) if named else None
            if material is not None:
                base = (base if base is not None else cls()).with_material(material)
            for key, value in data.items():  # TOML has numbers: a quoted one ("5") is a mistake
                if key in FIELD_DIMENSIONS:
                    check_field(key, value, text=False)
            return cls.from_dict(data, base=base)
        except DesignError as exc:
            raise DesignError(f"{where}: {exc}") from None

    def to_dict(self) -> dict[str, float]:
        """The fields as a dict of SI values; ``etch_bias`` only when it is not zero.

        Problem specs store a design's ``to_dict()`` and run fingerprints hash it: leaving out
        the zero bias keeps every design, spec and fingerprint from before the field existed
        as it was, and ``from_dict`` restores the default 0.
        """
        d = dataclasses.asdict(self)
        if not self.etch_bias:
            del d["etch_bias"]
        if not self.etch_mass:
            del d["etch_mass"]
        return d

    def to_toml(self) -> str:
        lines = ["[design]"]
        for key, value in self.to_dict().items():
            lines.append(f"{key} = {str(value).lower() if isinstance(value, bool) else repr(value)}")
        return "\n".join(lines) + "\n"

    def replace(self, **changes: Any) -> "SensorDesign":
        """A copy with some fields changed (validated like the constructor)."""
        return self.from_dict(changes, base=self)

    def fabricated(self) -> "SensorDesign":
        """The as-built design: Wf and wl less ``etch_bias``, which is then 0.

        The differences are taken in decimal on the shortest reprs, so Design 2 with a 1 um
        bias is exactly the design drawn with Wf = 11 um and wl = 7 um. Without a bias, ``self``.
        """
        if not self.etch_bias:
            return self
        return dataclasses.replace(self, Wf=_thinned(self.Wf, self.etch_bias), wl=_thinned(self.wl, self.etch_bias),
                                   etch_bias=0.0, etch_mass=False)

    # ---- geometry -----------------------------------------------------------------------
    @property
    def contact_onset_travel(self) -> float:
        """yc (m): travel at first mass-latch contact, ybar - sqrt((2r)^2 - (r+di)^2).

        A.2.5 hard-codes 91.9 um; the exact value for the default geometry is 91.905 um.
        Starting the contact phase 5 nm early changes nothing: the penetration is clamped
        at zero until the cylinders touch.
        """
        return self.ybar - math.sqrt((2 * self.r) ** 2 - (self.r + self.di) ** 2)

    @property
    def mass_width(self) -> float:
        """Wm (m) = 2 Lf + 110 um (A.2.5)."""
        return 2 * self.Lf + _MASS_FRAME

    @property
    def etch_holes(self) -> int:
        """Number of 20 um etch holes. For Design 2 (Wm - 40 um)/60 um is exactly 51, which a plain
        ceil() of its float can make 52: the count allows a relative 1e-9 before rounding up."""

        def count(extent: float) -> int:
            n = (extent - _HOLE_EDGE) / _HOLE_PITCH
            return max(0, math.ceil(n - _HOLE_COUNT_TOL * max(1.0, abs(n))))

        return count(self.Hm) * count(self.mass_width)

    @property
    def proof_mass_area(self) -> float:
        return self.Hm * self.mass_width - MASS_CUTOUT**2 - self.etch_holes * _HOLE_SIZE**2

    @property
    def etched_proof_mass_area(self) -> float:
        """Proof-mass area (m^2) of the etch_mass variant: outline less etch_bias, cut-out and
        holes more (see the class docstring); the drawn area when etch_mass is off."""
        if not self.etch_mass:
            return self.proof_mass_area
        b = self.etch_bias
        return ((self.Hm - b) * (self.mass_width - b) - (MASS_CUTOUT + b) ** 2
                - self.etch_holes * (_HOLE_SIZE + b) ** 2)

    @property
    def suspension_band_height(self) -> float:
        """h_s (m) = Ns (Wf + 40.5 um): height of the folded-flexure band on each side."""
        return self.n_series * (self.Wf + _SUSPENSION_BAND_EXTRA)

    @property
    def footprint_area(self) -> float:
        """Bounding-box sensor area (m^2): Wm x (Hm + 2 h_s). Design 2: 3.1 mm x 2.55 mm."""
        return self.mass_width * (self.Hm + 2 * self.suspension_band_height)

    def lumped(self) -> "LumpedParameters":
        """The lumped parameters of the 2DOF model (A.2.5, Eq 4.28-4.30), of the as-built device.

        With an ``etch_bias`` they are those of :meth:`fabricated`, so thresholds and
        simulations see the as-built widths.
        """
        if self.etch_bias:
            lp = self.fabricated().lumped()
            if self.etch_mass:  # the mass' sidewalls recede too (the etch_mass variant)
                flexures = lp.M - self.density * self.t * self.fabricated().proof_mass_area
                lp = dataclasses.replace(lp, M=self.density * self.t * self.etched_proof_mass_area + flexures)
            return lp
        E, rho, t = self.youngs_modulus, self.density, self.t
        k = self.n_parallel * E * t * self.Wf**3 / (self.n_series * self.Lf**3)  # Eq 4.29
        mass_proof = rho * t * self.proof_mass_area
        mass_flexures = self.Lf * self.Wf * t * rho * self.n_series * self.n_parallel / 3
        kl = 3 * E * (t * self.wl**3 / 12) / self.ll**3  # Eq 4.30, one latch
        kaxial = E * self.wl * t / self.ll
        m = (33 / 140) * (self.ll + 40e-6) * self.wl * t * rho + math.pi * self.r**2 / 4 * t * rho
        return LumpedParameters(
            M=mass_proof + mass_flexures,
            k=k,
            m=m,
            kl=kl,
            kaxial=kaxial,
            kc=contact_stiffness(
                self.contact_modulus, self.contact_poisson, self.contact_length, self.r, self.contact_load
            ),
            r=self.r,
            di=self.di,
            ybar=self.ybar,
            yc=self.contact_onset_travel,
        )


def contact_stiffness(modulus: float, poisson: float, length: float, radius: float, load: float) -> float:
    """Secant stiffness kc (N/m) of a Hertz line contact of two equal cylinders (Eq 4.28).

    Puttock & Thwaite deflection d = 2 P' V (1 + ln(4 a^2 / (V P' 2 r))) with P' = P/L,
    V = (1 - nu^2)/(pi E), a = L/2, evaluated at the load P (A.2.5 evaluates it at 5 mN
    inside the right-hand side; it is a constant, ~5.57e5 N/m).
    """
    v4 = (1 - poisson**2) / (math.pi * modulus)
    p4 = load / length
    a = length / 2
    d = 2 * p4 * v4 * (1 + math.log(4 * a**2 / (v4 * p4 * 2 * radius)))
    return load / d


@dataclass(frozen=True)
class LumpedParameters:
    """Lumped 2DOF parameters (SI): masses kg, stiffnesses N/m, lengths m."""

    M: float  # proof mass + 1/3 of flexure mass
    k: float  # suspension stiffness
    m: float  # latch effective mass (one latch)
    kl: float  # latch bending stiffness (one latch)
    kaxial: float  # latch axial stiffness
    kc: float  # contact stiffness
    r: float
    di: float
    ybar: float
    yc: float

    @property
    def latched_travel(self) -> float:
        """y_l (m): the latched mass at rest on both latch backs, 2 kaxial ybar / (k + 2 kaxial)
        (A.2.5 shock_final at a = 0: the suspension's pull k y_l against 2 kaxial (ybar - y_l))."""
        return 2 * self.kaxial * self.ybar / (self.k + 2 * self.kaxial)

    @property
    def natural_frequency(self) -> float:
        """Uncoupled suspension frequency f_n = sqrt(k/M)/2pi (Hz)."""
        return math.sqrt(self.k / self.M) / (2 * math.pi)

    @property
    def latch_frequency(self) -> float:
        """Uncoupled latch frequency sqrt(kl/m)/2pi (Hz)."""
        return math.sqrt(self.kl / self.m) / (2 * math.pi)

    @property
    def contact_frequency(self) -> float:
        """Latch-on-contact frequency sqrt(kc/m)/2pi (Hz): the stiff mode (~12-16 MHz)."""
        return math.sqrt(self.kc / self.m) / (2 * math.pi)

    def to_dict(self) -> dict[str, float]:
        d = dataclasses.asdict(self)
        d.update(
            natural_frequency=self.natural_frequency,
            latch_frequency=self.latch_frequency,
            contact_frequency=self.contact_frequency,
        )
        return d


#: Thesis designs. Design 2 / Table 4.3 baseline (A.2.4); Design 1 differs in Lf only
#: (Wm = 4.0 mm in the thesis); Table 4.4 optimum; ``ga-best`` is the fmincon start x0 of A.2.6.
#: Table 4.4 prints ll = 500 um for Design 2, but every listing (A.2.3, A.2.4) uses 460 um.
NAMED_DESIGNS: dict[str, dict[str, Any]] = {
    "design2": dict(t=20e-6, Lf=1.495e-3, Wf=12e-6, Hm=2.025e-3, wl=8e-6, ll=460e-6),
    "design1": dict(t=20e-6, Lf=1.945e-3, Wf=12e-6, Hm=2.025e-3, wl=8e-6, ll=460e-6),
    "table4.4": dict(t=20e-6, Lf=2e-3, Wf=20.5e-6, Hm=2.25e-3, wl=3e-6, ll=600e-6),
    "ga-best": dict(t=20e-6, Lf=1869e-6, Wf=18.4e-6, Hm=2.607e-3, wl=6.36e-6, ll=379e-6),
    # latchopt's friction optimum under the thesis' first-stop rule: runs/hybrid-friction-thesis/
    # result.csv (python -m latchopt run hybrid-friction-thesis), S = 0.0051 against Table 4.4's 0.006
    "hybrid-friction-thesis": dict(t=20e-6, Lf=0.0017868397959318837, Wf=1.9587488917265737e-05,
                                   Hm=0.002999999999999999, wl=3.0000000000000005e-06, ll=0.0006),
}

#: material presets: the fields of SensorDesign they set. "thesis-optimisation" is the set of the
#: optimisation and its thesis numbers (A.2.4/A.2.5: E = 160 GPa in the beams, 169 GPa in the
#: Hertz contact of latchfr and A.3.2, rho 2330 kg/m^3): the defaults, so a design or spec that
#: names no material means what it always did. "silicon-110" is single-crystal silicon with the
#: beams along <110> of a (100) wafer: E = 169 GPa (Hopcroft, Nix and Kenny, "What is the
#: Young's modulus of silicon?", J. Microelectromech. Syst. 19(2), 2010, Table III; the value the
#: thesis itself uses in A.2.3, A.3.2 and Table 5.1), the same in the contact, rho 2329 kg/m^3;
#: the contact's Poisson ratio stays A.3.2's 0.28 (silicon's in-plane value along <110> depends on
#: the direction pair, 0.06-0.36, Hopcroft Table III)
MATERIALS: dict[str, dict[str, float]] = {
    "thesis-optimisation": dict(youngs_modulus=160e9, density=2330.0, contact_modulus=169e9, contact_poisson=0.28),
    "silicon-110": dict(youngs_modulus=169e9, density=2329.0, contact_modulus=169e9, contact_poisson=0.28),
}
#: the preset new design problems name (the design command)
PHYSICAL_MATERIAL = "silicon-110"

#: names that were renamed: refused with the new name (runs/curves/hybrid-friction-thesis/curve.csv
#: still says the name it was made under)
RENAMED_DESIGNS = {"hybrid-friction": "hybrid-friction-thesis"}

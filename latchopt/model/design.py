"""Sensor geometry, validation and the lumped parameters of the reduced-order model.

All quantities are SI (metres, kilograms, newtons, pascals). The formulas follow the
optimisation code of the thesis, Appendix A.2.5 (``ssc3_optim``), which is also what
Eq. 4.29 (suspension stiffness) and Eq. 4.30 (latch stiffness) describe.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

from ..errors import DesignError

__all__ = [
    "SensorDesign",
    "LumpedParameters",
    "DesignError",
    "NAMED_DESIGNS",
    "DESIGN_VARIABLES",
    "contact_stiffness",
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
_CUTOUT = 120e-6  # (120 um)^2 removed from the mass
_SUSPENSION_BAND_EXTRA = 40.5e-6  # per series beam, added to Wf (Fig 2.1 footprint)
_HOLE_COUNT_TOL = 1e-9  # relative tolerance before ceil(): Design 2 is exactly 51 holes wide


def _positive(name: str, value: Any, upper: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise DesignError(f"{name} must be a number (got {value!r})") from None
    value = float(value)
    rng = f"0 < {name}" + (f" <= {upper:g}" if upper is not None else "")
    if not math.isfinite(value):
        raise DesignError(f"{name} must be finite (got {value!r}); allowed range {rng}")
    if value <= 0 or (upper is not None and value > upper):
        raise DesignError(f"{name} = {value:g} is outside the allowed range {rng}")
    return value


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

    def __post_init__(self) -> None:
        upper = {"contact_poisson": 0.5}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("n_parallel", "n_series"):
                if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value) or value < 1:
                    raise DesignError(f"{f.name} must be a whole number >= 1 (got {value!r})")
                object.__setattr__(self, f.name, int(value))
            else:
                object.__setattr__(self, f.name, _positive(f.name, value, upper.get(f.name)))
        if not self.di < self.r:
            raise DesignError(
                f"di = {self.di:g} m must be smaller than r = {self.r:g} m: the latch would miss the mass"
            )
        if self.proof_mass_area <= 0:
            raise DesignError(
                f"geometry gives a non-positive proof mass (Hm = {self.Hm:g} m, Lf = {self.Lf:g} m): "
                "the mass must be larger than its 120 um cut-out and etch holes"
            )

    # ---- construction -------------------------------------------------------------------
    @classmethod
    def named(cls, name: str) -> "SensorDesign":
        """A design from the thesis: ``design1``, ``design2``, ``table4.4`` or ``ga-best``."""
        try:
            values = NAMED_DESIGNS[name.lower()]
        except KeyError:
            raise DesignError(
                f"unknown design {name!r}; known designs: {', '.join(NAMED_DESIGNS)}"
            ) from None
        return cls(**values)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base: "SensorDesign | None" = None) -> "SensorDesign":
        """Build from a mapping of SI values; unknown keys are an error. ``base`` gives defaults."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise DesignError(
                f"unknown design field(s) {', '.join(unknown)}; known fields: {', '.join(sorted(known))}"
            )
        base = base if base is not None else cls()
        return dataclasses.replace(base, **dict(data))

    @classmethod
    def from_toml(cls, path: str | Path) -> "SensorDesign":
        """Load a design from a TOML file (flat table of SI values, or a ``[design]`` table)."""
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
        data = data.get("design", data)
        named = data.pop("base", None)
        base = cls.named(named) if named else None
        return cls.from_dict(data, base=base)

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)

    def to_toml(self) -> str:
        lines = ["[design]"]
        for key, value in self.to_dict().items():
            lines.append(f"{key} = {value!r}")
        return "\n".join(lines) + "\n"

    def replace(self, **changes: Any) -> "SensorDesign":
        """A copy with some fields changed (validated like the constructor)."""
        return self.from_dict(changes, base=self)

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
        """Number of 20 um etch holes, counted robustly (see MODEL.md on Design 2's 51)."""

        def count(extent: float) -> int:
            n = (extent - _HOLE_EDGE) / _HOLE_PITCH
            return max(0, math.ceil(n - _HOLE_COUNT_TOL * max(1.0, abs(n))))

        return count(self.Hm) * count(self.mass_width)

    @property
    def proof_mass_area(self) -> float:
        return self.Hm * self.mass_width - _CUTOUT**2 - self.etch_holes * _HOLE_SIZE**2

    @property
    def suspension_band_height(self) -> float:
        """h_s (m) = Ns (Wf + 40.5 um): height of the folded-flexure band on each side."""
        return self.n_series * (self.Wf + _SUSPENSION_BAND_EXTRA)

    @property
    def footprint_area(self) -> float:
        """Bounding-box sensor area (m^2): Wm x (Hm + 2 h_s). Design 2: 3.1 mm x 2.55 mm."""
        return self.mass_width * (self.Hm + 2 * self.suspension_band_height)

    def lumped(self) -> "LumpedParameters":
        """The lumped parameters of the 2DOF model (A.2.5, Eq 4.28-4.30)."""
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
#: (MODEL.md; Wm = 4.0 mm); Table 4.4 optimum; ``ga-best`` is the fmincon start x0 of A.2.6.
#: Table 4.4 prints ll = 500 um for Design 2, but every listing (A.2.3, A.2.4) uses 460 um.
NAMED_DESIGNS: dict[str, dict[str, Any]] = {
    "design2": dict(t=20e-6, Lf=1.495e-3, Wf=12e-6, Hm=2.025e-3, wl=8e-6, ll=460e-6),
    "design1": dict(t=20e-6, Lf=1.945e-3, Wf=12e-6, Hm=2.025e-3, wl=8e-6, ll=460e-6),
    "table4.4": dict(t=20e-6, Lf=2e-3, Wf=20.5e-6, Hm=2.25e-3, wl=3e-6, ll=600e-6),
    "ga-best": dict(t=20e-6, Lf=1869e-6, Wf=18.4e-6, Hm=2.607e-3, wl=6.36e-6, ll=379e-6),
}

"""Gas damping of the proof mass: the slide film under it (thesis Section 6.3 leaves package gas
and damping open; the thesis' threshold runs have none).

The mass moves in plane over the substrate across a gap g (Section 2.1.1: "small (2-4 um) gap
between the mass and the substrate"; the 2 um buried oxide of Section 2.3 and A.2.1). A plate
sliding parallel to a wall shears the gas film between them: the drag is Couette's,
F = mu_eff A v / g, so the damping coefficient is

    c = mu_eff A / g,   mu_eff = mu / (1 + 2 Kn),   Kn = lambda / g

with the first-order slip correction for full accommodation (the slide-film model of Veijola,
Kuisma and Lahdenpera, Sensors and Actuators A 66, 1998) and lambda the air's mean free path
(:func:`latchopt.model.air.mean_free_path`). A is the proof mass's area, its etch holes
and cut-out excluded (the springs' area is a few per cent and left out). The top face drags far
less: in open air its shear layer at the sensor's ~300 Hz is sqrt(2 nu / omega) ~ 0.1 mm thick,
fifty gaps, so it is neglected; a lid closer than that would add its own film (``top_gap``).

Check: the damping ratio zeta = c / (2 sqrt(k M)) against the harmonic tests' Q (Table 3.2,
zeta = 0.102 for Design 1 and 0.045 for Design 2, Eq 3.2), with the measured k (0.412, 0.907 N/m).
"""

from __future__ import annotations

import math

from ..units import check_number
from .air import AIR_VISCOSITY, ATMOSPHERE, MIN_PRESSURE, mean_free_path
from .design import SensorDesign

__all__ = ["AIR_VISCOSITY", "gas_damping", "gas_damping_ratio", "SUBSTRATE_GAP"]

#: the gap under the mass (m): the 2 um buried oxide (Section 2.3, A.2.1)
SUBSTRATE_GAP = 2e-6


def gas_damping(design: SensorDesign, *, pressure: float = ATMOSPHERE, gap: float = SUBSTRATE_GAP,
                top_gap: float | None = None, temperature: float = 298.0) -> float:
    """The slide-film damping coefficient c (N s/m) of the proof mass (module docstring)."""
    if not isinstance(design, SensorDesign):
        raise ValueError(f"design must be a SensorDesign (got {design!r})")
    pressure = check_number("pressure", pressure, lo=MIN_PRESSURE, hi=1e7, dimension="pressure")
    gap = check_number("gap", gap, lo=1e-8, hi=1e-3, dimension="length")
    temperature = check_number("temperature", temperature, lo=1.0, hi=2000.0)
    built = design.fabricated() if design.etch_bias else design
    area = built.etched_proof_mass_area if design.etch_mass else design.proof_mass_area

    def film(g: float) -> float:
        kn = float(mean_free_path(temperature, pressure)) / g
        return AIR_VISCOSITY / (1.0 + 2.0 * kn) * area / g

    c = film(gap)
    if top_gap is not None:
        c += film(check_number("top_gap", top_gap, lo=1e-8, hi=1e-3, dimension="length"))
    return c


def gas_damping_ratio(design: SensorDesign, **kw) -> float:
    """zeta = c / (2 sqrt(k M)) of :func:`gas_damping` with the design's own (as-built) k and M."""
    lp = design.lumped()
    return gas_damping(design, **kw) / (2.0 * math.sqrt(lp.k * lp.M))

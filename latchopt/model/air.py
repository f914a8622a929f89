"""Air: the gas around the sensor and its actuators (SI). Shared by the gas damping of the mass
(:mod:`.gas_damping`) and the rarefied air gap of the V-beam (:mod:`latchopt.actuators.materials`)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["ATMOSPHERE", "AIR_DIAMETER", "BOLTZMANN", "AIR_VISCOSITY", "MIN_PRESSURE", "mean_free_path"]

#: atmospheric pressure (Pa): where the thesis' air properties (Eq 4.60) hold as it used them
ATMOSPHERE = 101325.0
#: kinetic diameter of an air molecule (m): the hard-sphere mean free path of air
AIR_DIAMETER = 3.66e-10
#: Boltzmann's constant (J/K)
BOLTZMANN = 1.380649e-23
#: the lowest pressure (Pa) the models take: far below any package (1e-6 Pa is ultra-high vacuum)
MIN_PRESSURE = 1e-6
#: dynamic viscosity of air at 298 K (Pa s); independent of pressure until the gap is rarefied
AIR_VISCOSITY = 1.85e-5


def mean_free_path(T: Any, pressure: float) -> Any:
    """lambda (m) = k_B T / (sqrt(2) pi d^2 p) of air (hard spheres): 68 nm at 298 K and 1 atm."""
    return BOLTZMANN * T / (np.sqrt(2.0) * np.pi * AIR_DIAMETER**2 * pressure)

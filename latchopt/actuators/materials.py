"""Silicon and air properties of the electro-thermal actuator models (Section 4.8, A.2.1).

Shared by the V-beam (:mod:`.vbeam`, which Section 4.7 models "by the same basic procedure")
and the offset-beam rotational actuator (:mod:`.rotational`). T in K, SI results.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model.air import ATMOSPHERE, mean_free_path

__all__ = ["silicon_conductivity", "air_conductivity", "silicon_resistivity", "silicon_expansion", "shape_factor",
           "gas_conduction_factor", "ATMOSPHERE", "mean_free_path"]

#: the temperature-jump coefficient of the air-filled gap: (2 - a)/a 2 gamma / ((gamma + 1) Pr)
#: with full accommodation a = 1, gamma = 1.4, Pr = 0.71
TEMPERATURE_JUMP = 2 * 1.4 / (2.4 * 0.71)


def silicon_conductivity(T: Any) -> Any:
    """k_s (W/m K) = exp(-1.28 ln T + 12.28), Eq 4.59 (A.2.1 ``ks``; 147 W/m K at 298 K)."""
    return np.exp(-1.28 * np.log(T) + 12.28)


def air_conductivity(T: Any) -> Any:
    """k_a (W/m K) = -3.06e-8 T^2 + 9.62e-5 T + 1.05e-4, Eq 4.60 (A.2.1 ``ka``); fit for 100-950 K."""
    return -3.06e-8 * T**2 + 9.62e-5 * T + 1.05e-4


def silicon_resistivity(T: Any, rho0: float = 5.0e-5, slope: float = 4.7e-8, T0: float = 298.0) -> Any:
    """rho (Ohm m) = rho0 + slope (T - T0): A.2.1 ``rho = p + 4.7e-8*(T - T_inf)``, Section 4.8."""
    return rho0 + slope * (T - T0)


def silicon_expansion(T: Any) -> Any:
    """alpha (1/K) = (3.725 (1 - exp(-5.88e-3 (T - 124))) + 5.548e-4 T) 1e-6, Eq 4.63 (A.2.1)."""
    return (3.725 * (1.0 - np.exp(-5.88e-3 * (T - 124.0))) + 5.548e-4 * T) * 1e-6


def gas_conduction_factor(T: Any, pressure: float, gap: float) -> Any:
    """The air gap's conduction at ``pressure`` relative to the atmosphere's (-).

    Across a gap g comparable to the mean free path the gas conducts k / (1 + 2 beta Kn),
    Kn = lambda / g (the temperature-jump form, continuum to transition regime; free-molecular
    as Kn grows, where it falls as 1/Kn, i.e. with the pressure). Eq 4.60 is the thesis'
    atmospheric conductivity, so the factor is normalised to 1 at :data:`ATMOSPHERE`: the
    thesis' air results are unchanged, and the factor only says how much less a lower pressure
    conducts (at 140 mTorr across the 2 um gap: 1/547 at 298 K, 1/1278 at 818 K). The whole shape factor S of
    Eq 4.58 is scaled alike, though its fringe paths (the h/50 and +1 terms) are longer than g
    and rarefy later: the factor is a lower bound on the gas loss at low pressure.
    """
    kn = mean_free_path(T, pressure) / gap
    kn_atm = mean_free_path(T, ATMOSPHERE) / gap
    return (1.0 + 2.0 * TEMPERATURE_JUMP * kn_atm) / (1.0 + 2.0 * TEMPERATURE_JUMP * kn)


def shape_factor(width: float, height: float, gap: float) -> float:
    """S of Eq 4.58: 4/w (g + h/50) + 1, the thesis' fit (within 5 % for h/g = 7-40; A.2.1)."""
    return 4 / width * (gap + height / 50) + 1

"""Does the latch survive? The latch as a column and a beam: buckling and fracture checks.

Geometry (Section 2.1, Fig 2.2 as the mask draws it, :mod:`latchopt.mask.geometry`): each
latch is a cantilever ll x wl x t along the sensing axis y, fixed at its anchor on the side the
mass comes from, its quarter-disc tip (radius r) toward the mass's latched position. The mass passes the tip's
rounded face, travelling +y, and then rests on the tip's flat back (Section 2.1: "the mass
comes to rest against the flat back surface of the latches"), pushing it back toward the
anchor: A.2.5 ``shock_final`` loads the latch along its axis (``kaxial (y - ybar)`` for
y < ybar). With the anchor on the side the mass comes from, that load **compresses** the
latch; while the mass slides past, the contact pulls it (tension) and bends it.

The catch (the mass's quarter-disc bump) overlaps the tip's flat back by r - di, so its
load acts at the middle of that overlap, e = (r + di) / 2 + wl / 2 off the latch's axis: an
eccentric column (the secant formula).

End conditions. Fixed at the anchor. At the tip, the only lateral hold is the catch's
static friction (at most mu N, N the column load itself) and the flat contact's resistance
to tilting; both vanish when the catch slides (a shock, a reset). A stuck catch gives
fixed-pinned (K = 0.699), a free tip fixed-free (K = 2). The default is K = 2: the bound
that holds whatever the catch does. ``effective_length_factor`` takes either.

Loads, per latch (the two engaged latches share the mass equally, as A.2.5's factor 2):

* ``preload``: the mass at rest on the latches, k y_l / 2 (A.2.5 ``shock_final`` at rest;
  :func:`latchopt.actuators.reset.reset_requirement` computes the same y_l);
* ``reverse``: a rated reverse shock a (toward the latches) on the latched mass, quasi-static
  because the mass on 2 kaxial rings at ~100 kHz, far above a ms pulse: (k y_l + M a) / 2;
* ``landing``: the peak of kaxial (ybar - y) when the mass lands on the latch backs after a
  forward shock, from the simulated trajectory (the transient contact force).

Buckling is checked against the static loads (preload, reverse shock), about the weaker axis
(in plane, wl, or out of plane, t). The landing is an impact: it lasts half a period of the
mass on 2 kaxial (pi / sqrt((k + 2 kaxial) / M), ~5 us for Design 2), a sixth of the latch's
own lateral period (2 pi sqrt(m / kl): 31 us as designed, 53 us measured, Table 3.3), too
short for a column loaded a few times past its Euler load to bow out, so the static Euler load
does not bound it. The thesis' evidence agrees: Design 1 and 2 sensors latched over 50 times
each (Fig 3.7-3.8; 93 reset cycles, Fig 3.16) although their simulated landing loads exceed
their fixed-free Euler loads several times over. The landing enters the stress check,
unamplified. That is not conservative far beyond the Euler load: a one-mode estimate for
Design 1 at 300 g (landing 22 x Euler) bows the latch to ~3.6 x its static deflection.

Stresses (each x ``safety_factor`` on the load): the eccentric column at the largest static
load, sigma = P / A + (P e c / I) sec((pi / 2) sqrt(P / P_cr)) (infinite at and beyond
P_cr), compared as a load (the load P_f at which it reaches the strength, so the margin stays
continuous through P_cr); the landing, P / A + P e c / I; and the latch bent while the mass
slides past,
sigma = 3 E c x_max / ll^2 (the cantilever's root stress at the largest tip deflection
x_max of the simulation, the static shape of Eq 4.30's kl = 3 E I / ll^3).
Against the fracture strength of 7 GPa that Section 4.8 takes for silicon (ref 67); DRIE
sidewalls are often weaker, so ``fracture_stress`` is a parameter.

The thesis checks neither (it considers buckling and fracture only for the actuators,
Sections 2.1.1 and 4.8); nothing here changes a threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..units import check_number
from .design import SensorDesign
from .pulses import G, Pulse, half_sine

__all__ = ["LatchSurvival", "latch_survival", "FRACTURE_STRESS", "FIXED_FREE", "FIXED_PINNED",
           "DEFAULT_SAFETY_FACTOR"]

#: fracture strength of silicon (Pa), Section 4.8 ("taken to be 7 GPa [67]")
FRACTURE_STRESS = 7e9
#: effective-length factors: a free tip (the default) and a tip held by a stuck catch
FIXED_FREE = 2.0
FIXED_PINNED = 0.699
#: loads and stresses are multiplied by this before they are compared with the limits
DEFAULT_SAFETY_FACTOR = 1.5
#: the largest shock (g) the checks take: the specs' largest amplitude
MAX_SHOCK_G = 1e6


@dataclass(frozen=True)
class LatchSurvival:
    """The latch checks of one design (SI units; margins are allowed / needed - 1, > 0 survives).

    Attributes
    ----------
    preload, reverse_load, landing_load : compressive load on one latch (N): at rest, under the
        rated reverse shock, at the landing after the forward shock (NaN: not simulated)
    tension_load : the largest axial pull while the mass slides past (N, NaN: not simulated)
    max_deflection : largest latch tip deflection while sliding (m, NaN: not simulated)
    euler_load : pi^2 E I / (K ll)^2 (N)
    eccentricity : the catch's offset from the latch axis (m)
    column_stress : eccentric-column stress at the largest static load (Pa; inf: buckled)
    landing_stress : stress of the landing impact, unamplified (Pa; NaN: not simulated)
    bending_stress : root stress of the latch bent to max_deflection (Pa; NaN: not simulated)
    buckling_margin : euler_load / (safety_factor x largest static load) - 1 (the weaker axis)
    stress_margin : the smallest of the column's load margin P_f / (safety_factor x static load)
        - 1, P_f the load whose secant stress is the fracture strength, and of the landing's and
        the bend's fracture_stress / (their stress at safety_factor x the load) - 1
    limited_by : "buckling", "stress" or "" (both margins > 0)
    shortfall : -min(buckling margin, stress margin) (< 0 survives); a column past its Euler
        load has an infinite stress (stress margin -1 whatever the load), so there the
        shortfall takes the other stresses' margin: it keeps growing with the load, and an
        optimiser's gradient can follow it back
    effective_length_factor, safety_factor, fracture_stress, reverse_shock_g, shock_g : the inputs
    """

    preload: float
    reverse_load: float
    landing_load: float
    tension_load: float
    max_deflection: float
    euler_load: float
    eccentricity: float
    column_stress: float
    landing_stress: float
    bending_stress: float
    buckling_margin: float
    stress_margin: float
    limited_by: str
    shortfall: float  # -min(margins), the buckled column's stress left to the buckling margin
    effective_length_factor: float
    safety_factor: float
    fracture_stress: float
    reverse_shock_g: float
    shock_g: float

    @property
    def survives(self) -> bool:
        return self.buckling_margin > 0 and self.stress_margin > 0

    @property
    def static_load(self) -> float:
        """The largest static compressive load (N): the buckling check's."""
        return max(self.preload, self.reverse_load)

    def to_dict(self) -> dict:
        """JSON-ready (SI; inf and NaN as they are, for the caller to map)."""
        return {"survives": self.survives, "limited_by": self.limited_by, "shortfall": self.shortfall,
                "buckling_margin": self.buckling_margin, "stress_margin": self.stress_margin,
                "preload_N": self.preload, "reverse_load_N": self.reverse_load, "landing_load_N": self.landing_load,
                "tension_load_N": self.tension_load, "max_deflection_m": self.max_deflection,
                "euler_load_N": self.euler_load, "eccentricity_m": self.eccentricity,
                "column_stress_Pa": self.column_stress, "landing_stress_Pa": self.landing_stress,
                "bending_stress_Pa": self.bending_stress,
                "effective_length_factor": self.effective_length_factor, "safety_factor": self.safety_factor,
                "fracture_stress_Pa": self.fracture_stress, "reverse_shock_g": self.reverse_shock_g,
                "shock_g": self.shock_g}


def _fracture_load(p_cr: float, area: float, ecc: float, c: float, inertia: float, sigma_f: float) -> float:
    """The load (N) at which the eccentric column's secant stress reaches ``sigma_f`` (< P_cr)."""
    from scipy.optimize import brentq

    if _column_stress(p_cr * (1 - 1e-12), p_cr, area, ecc, c, inertia) <= sigma_f:
        return p_cr
    return float(brentq(lambda p: _column_stress(p, p_cr, area, ecc, c, inertia) - sigma_f, 0.0, p_cr * (1 - 1e-12),
                        xtol=1e-15, rtol=1e-12))


def _column_stress(p: float, p_cr: float, area: float, ecc: float, c: float, inertia: float) -> float:
    """Secant formula of an eccentric column (Pa): P/A + (P e c / I) sec((pi/2) sqrt(P/P_cr))."""
    if p <= 0:
        return 0.0
    if p >= p_cr:
        return math.inf
    return p / area + p * ecc * c / inertia / math.cos(0.5 * math.pi * math.sqrt(p / p_cr))


def latch_survival(design: SensorDesign, *, mu: float = 0.3, shock_g: float | None = None,
                   pulse: Pulse | None = None, reverse_shock_g: float = 0.0, damping: float = 0.0,
                   effective_length_factor: float = FIXED_FREE, safety_factor: float = DEFAULT_SAFETY_FACTOR,
                   fracture_stress: float = FRACTURE_STRESS) -> LatchSurvival:
    """The buckling and fracture checks of ``design``'s latch (module docstring).

    ``shock_g`` (g): the forward shock simulated (2DOF, criterion full, friction ``mu``,
    ``pulse``, mass ``damping`` N s/m) for the sliding deflection, the pull and the landing
    load; None leaves those out (the static cases only). ``reverse_shock_g`` (g, >= 0): the
    rated shock toward the latches on the latched mass.
    """
    if not isinstance(design, SensorDesign):
        raise ValueError(f"design must be a SensorDesign (got {design!r})")
    mu = check_number("mu", mu, lo=0.0, hi=10.0)
    reverse_shock_g = check_number("reverse_shock_g", reverse_shock_g, lo=0.0, hi=MAX_SHOCK_G)
    k_eff = check_number("effective_length_factor", effective_length_factor, lo=0.1, hi=10.0)
    sf = check_number("safety_factor", safety_factor, lo=1.0, hi=100.0)
    sigma_f = check_number("fracture_stress", fracture_stress, lo=1e6, hi=1e12, lo_open=True)
    if shock_g is not None:
        shock_g = check_number("shock_g", shock_g, lo=0.0, hi=MAX_SHOCK_G, lo_open=True)
    lp = design.lumped()
    built = design.fabricated() if design.etch_bias else design  # the as-built latch section
    E, t, wl, ll = design.youngs_modulus, built.t, built.wl, built.ll
    inertia = t * wl**3 / 12  # in plane, Eq 4.30's section: kl = 3 E I / ll^3
    area, c = wl * t, wl / 2
    # the column buckles about its weaker axis: in plane (wl) or out of it (t) for a thin layer
    p_cr = math.pi**2 * E * min(inertia, wl * t**3 / 12) / (k_eff * ll) ** 2
    ecc = (lp.r + lp.di) / 2 + wl / 2
    y_l = lp.latched_travel  # A.2.5 shock_final at rest
    preload = lp.k * y_l / 2
    reverse = (lp.k * y_l + lp.M * reverse_shock_g * G) / 2
    landing = tension = deflection = bending = math.nan
    if shock_g is not None:
        from .dynamics.simulate import simulate

        pulse = pulse if pulse is not None else half_sine()
        r = simulate(design, shock_g, mu, pulse=pulse, damping=damping, trajectory=True, criterion="full")
        tr = r.trajectory
        assert tr is not None
        sliding = tr[tr["phase"] == "contact"]
        post = tr[tr["phase"] == "post-latch"]
        if len(sliding):
            deflection = float(sliding["x"].abs().max())
            bending = 3 * E * c * deflection / ll**2
            # the axial share of the contact force on the tip: F_N sin(theta), theta the
            # contact angle (A.2.5 latchfr: Fy = F_N sin(theta) per latch, kl_eff's sin^2/kaxial)
            pp = lp.ybar - sliding["y"].to_numpy()
            q = lp.r + lp.di + sliding["x"].to_numpy()
            sin = pp / (pp**2 + q**2) ** 0.5
            tension = float((sliding["F_N"].to_numpy() * sin).max())
        if len(post) and r.latched:  # no landing when the shock does not latch
            landing = float(max(0.0, (lp.kaxial * (lp.ybar - post["y"])).max()))
    p_static = max(preload, reverse)
    buckling_margin = p_cr / (sf * p_static) - 1 if p_static > 0 else math.inf
    # the eccentric column as a load margin: the load P_f whose secant stress reaches the
    # fracture strength (P_f < P_cr), against the factored static load. In load terms it stays
    # finite and continuous through the Euler load, where the stress itself diverges
    p_f = _fracture_load(p_cr, area, ecc, c, inertia, sigma_f)
    column_margin = p_f / (sf * p_static) - 1 if p_static > 0 else math.inf
    impact = sf * (landing / area + landing * ecc * c / inertia) if landing == landing else 0.0
    other = max(impact, sf * bending if bending == bending else 0.0)
    other_margin = sigma_f / other - 1 if other > 0 else math.inf
    stress_margin = min(column_margin, other_margin)
    limited = "buckling" if buckling_margin <= 0 else ("stress" if stress_margin <= 0 else "")
    return LatchSurvival(
        preload=preload, reverse_load=reverse, landing_load=landing, tension_load=tension,
        max_deflection=deflection, euler_load=p_cr, eccentricity=ecc,
        column_stress=_column_stress(p_static, p_cr, area, ecc, c, inertia),
        landing_stress=impact / sf if landing == landing else math.nan, bending_stress=bending,
        buckling_margin=buckling_margin, stress_margin=stress_margin, limited_by=limited,
        shortfall=-min(buckling_margin, stress_margin),
        effective_length_factor=k_eff, safety_factor=sf, fracture_stress=sigma_f,
        reverse_shock_g=reverse_shock_g, shock_g=math.nan if shock_g is None else shock_g)

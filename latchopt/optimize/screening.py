"""Screening by the cheap fidelity: skip the 2DOF evaluation of a design that surely misses the window.

``[search] screen = "1dof-single"`` (criterion "full"): before a design's 2DOF thresholds are
searched, the single-factor 1DOF model's own "full" threshold T1 at friction.mu[0] and the
nominal pulse is found (:mod:`latchopt.model.dynamics.one_dof_full`, a few ms). The 2DOF
threshold lies in T1 x [1 + SCREEN_BOUND[0], 1 + SCREEN_BOUND[1]]; when no value in that
interval meets the window |T - target| <= window_g, the design is infeasible for certain (to
the bound's evidence) and its record is a *screened* one:

* ``fidelity`` = "1dof-single" and ``screen_threshold_g`` = T1 (the only threshold it has);
* the threshold and objective columns are NaN: no 2DOF value is claimed;
* the window column holds the smallest violation the bound allows (> 0), which NSGA-II's
  constraint domination ranks it by (an infeasible design's objectives play no part there),
  and ``feasible`` is False, so it never enters a front, a feasible set, ``result`` or the
  report;
* ``simulations`` = 0 (2DOF), ``screen_simulations`` the 1DOF ones.

Every other design is evaluated as without screening, by the 2DOF model. The bound: T2 / T1 - 1
spans -4e-5 .. 3.1e-3 on the 40-design Table 4.3 box at mu 0.3 and 0.6 (docs/criterion.md) and
-7.1e-5 .. 2.5e-3 on 400 thresholds of the designs NSGA-II visited in the first 40 ("margin")
generations of the full-criterion footprint archive (``benchmarks/bench_screening.py``);
SCREEN_BOUND widened that by half on each side. On the finished archive (runs/nsga2-footprint,
800 thresholds) the range is -1.5e-4 .. 4.4e-3: 4 of 800 lie below the bound's -1e-4, by at
most 0.005 % of T (docs/performance.md), and no front design would have been screened.
"""

from __future__ import annotations

import math

from ..model.threshold import latch_threshold
from .objectives import OBJECTIVES, WINDOW, Plan, threshold_column

__all__ = ["SCREENS", "SCREEN_BOUND", "SCREEN_MAX_MU", "SCREEN_XTOL_G", "screened_record", "screenable"]

#: the screens a problem spec may name ([search] screen)
SCREENS = ("none", "1dof-single")
#: T2 / T1 - 1, the 2DOF "full" threshold against the 1DOF one: the measured range, widened
SCREEN_BOUND = (-1e-4, 4.7e-3)
#: precision of the 1DOF search (g): far inside the bound's width at any threshold above 1 g
SCREEN_XTOL_G = 1e-3


#: the largest friction coefficient the bound was measured at (at mu 0.9-0.95 the gap is 2-10 %,
#: and above ~0.947 the slaved latch self-locks where the 2DOF one latches)
SCREEN_MAX_MU = 0.6


def screenable(objectives: tuple[str, ...], needs: frozenset[str], window_g: float, mu: float = 0.3) -> str:
    """Why a plan cannot be screened ("" when it can): a window at mu <= SCREEN_MAX_MU, and
    nothing but the shared threshold table, none of it an objective (threshold_error would need
    the 2DOF value)."""
    if not mu <= SCREEN_MAX_MU:
        return f"was measured up to friction.mu[0] = {SCREEN_MAX_MU:g} (got {mu:g}); screen none here"
    if window_g <= 0:
        return "needs a window (constraint.window_g > 0)"
    extra = sorted(needs - {"thresholds"})
    if extra:
        return f"only screens problems whose objectives need the threshold table alone (these need {extra})"
    if "threshold_error" in objectives:
        return "cannot screen the objective threshold_error (its value is the 2DOF threshold)"
    return ""


def screened_record(p: Plan) -> dict | None:
    """The screened record of ``p`` (module docstring), or None when the 2DOF model must decide."""
    if screenable(p.objectives, p.needs, p.window_g, p.mu[0]):
        return None
    pulse = p.pulses[0]
    cheap = latch_threshold(p.design, p.mu[0], pulse=pulse, model="1dof-single", criterion="full",
                            xtol_g=SCREEN_XTOL_G, max_g=p.max_g)
    if not cheap.latches:
        return None  # the 2DOF search says so in one simulation at max_g, with its own value
    t1 = cheap.threshold_g
    lo, hi = t1 * (1 + SCREEN_BOUND[0]), t1 * (1 + SCREEN_BOUND[1])
    # the smallest |T - target| over T in [lo, hi]
    nearest = 0.0 if lo <= p.target_g <= hi else min(abs(lo - p.target_g), abs(hi - p.target_g))
    violation = WINDOW.value(nearest, True, window_g=p.window_g)
    if not violation > 0:
        return None
    rec: dict = dict(p.point)
    for mu in p.mu:
        rec[threshold_column(mu)] = math.nan
    for name in p.recorded:
        rec[OBJECTIVES[name].column] = math.nan
    rec["criterion"] = p.criterion
    rec[WINDOW.column] = violation
    rec["latches"] = True
    rec["feasible"] = False
    rec["simulations"] = 0
    rec["fidelity"] = "1dof-single"
    rec["screen_threshold_g"] = t1
    rec["screen_simulations"] = cheap.simulations
    return rec

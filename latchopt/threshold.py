"""Latching threshold: the smallest pulse amplitude that latches (thesis Fig 4.22).

Two searches:

* ``method="margin"`` (default): root of the continuous latch margin (remaining travel when
  the mass stops, < 0; v^2/2g when it passes ybar, > 0) by a safeguarded Illinois
  (regula falsi) iteration on a bracket, warm-started from a guess. Returns the smallest
  amplitude seen to latch once the bracket is narrower than ``xtol_g`` (0.01 g default).
* ``method="thesis"``: the guess-and-test search of A.2.5 ``find_thresh`` (start at the
  guess, 2 g steps halved on overshoot, stop when hi - lo < 0.1 g, threshold = hi).

Both first test ``max_g`` (1000 g): a design that does not latch there is reported as such
(``latches=False``, ``threshold_g = inf``), never as a silent 1000.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from .design import LumpedParameters, SensorDesign
from .dynamics.simulate import DEFAULT_TOLERANCES, SimulationResult, Tolerances, simulate
from .pulses import Pulse

__all__ = ["ThresholdResult", "latch_threshold", "friction_sensitivity"]


@dataclass(frozen=True)
class ThresholdResult:
    """Result of a threshold search. Amplitudes in g."""

    threshold_g: float  # smallest amplitude seen to latch (inf if none up to max_g)
    bracket: tuple[float, float]  # (highest amplitude seen not to latch, threshold_g)
    simulations: int
    seconds: float
    latches: bool  # False: does not latch at max_g
    mu: float
    method: str
    history: tuple = field(default=(), repr=False)  # ((accel_g, margin_m, outcome), ...)

    def to_dict(self) -> dict:
        return {
            "threshold_g": self.threshold_g if self.latches else None,
            "latches": self.latches,
            "bracket": list(self.bracket),
            "simulations": self.simulations,
            "seconds": self.seconds,
            "mu": self.mu,
            "method": self.method,
        }


def friction_sensitivity(t_low: float, t_high: float) -> float:
    """S = T(mu_high)/T(mu_low) - 1 (Eq 4.34)."""
    return t_high / t_low - 1.0


class _Oracle:
    """Memoised margin evaluations for one (design, mu, pulse, model)."""

    def __init__(self, design, mu, pulse, model, tolerances, damping):
        self.kw = dict(mu=mu, pulse=pulse, model=model, tolerances=tolerances, damping=damping)
        self.design = design
        self.history: list[tuple[float, float, str]] = []
        self._cache: dict[float, SimulationResult] = {}

    def __call__(self, accel_g: float) -> SimulationResult:
        if accel_g not in self._cache:
            r = simulate(self.design, accel_g, **self.kw)
            if r.outcome == "failed":
                raise RuntimeError(
                    f"integration failed at {accel_g:g} g (step budget exhausted); loosen the tolerances "
                    "or raise Tolerances.max_steps"
                )
            self._cache[accel_g] = r
            self.history.append((accel_g, r.latch_margin, r.outcome))
        return self._cache[accel_g]


def latch_threshold(design: SensorDesign | LumpedParameters, mu: float = 0.3, *, pulse: Pulse | None = None, model: str = "2dof",
                    method: str = "margin", xtol_g: float | None = None, guess_g: float = 100.0,
                    max_g: float = 1000.0, tolerances: Tolerances = DEFAULT_TOLERANCES,
                    damping: float = 0.0) -> ThresholdResult:
    """Smallest latching amplitude (g) of ``design`` at friction ``mu``.

    ``xtol_g`` is the final bracket width: 0.01 g for ``margin``, 0.1 g for ``thesis``.
    ``guess_g`` warm-starts the search (e.g. the threshold at another mu).
    """
    if method not in ("margin", "thesis"):
        raise ValueError(f"unknown threshold method {method!r}; choose 'margin' or 'thesis'")
    if xtol_g is None:
        xtol_g = 0.01 if method == "margin" else 0.1
    if not (math.isfinite(xtol_g) and xtol_g > 0):
        raise ValueError(f"xtol_g must be a positive number of g (got {xtol_g!r})")
    if not (math.isfinite(max_g) and max_g > 0):
        raise ValueError(f"max_g must be a positive number of g (got {max_g!r})")
    guess_g = float(min(max(guess_g, xtol_g), max_g)) if math.isfinite(guess_g) else 100.0
    start = time.perf_counter()
    oracle = _Oracle(design, mu, pulse, model, tolerances, damping)
    if not oracle(max_g).latched:
        return ThresholdResult(math.inf, (max_g, math.inf), len(oracle.history), time.perf_counter() - start,
                               False, mu, method, tuple(oracle.history))
    search = _search_margin if method == "margin" else _search_thesis
    lo, hi = search(oracle, guess_g, max_g, xtol_g)
    return ThresholdResult(hi, (lo, hi), len(oracle.history), time.perf_counter() - start, True, mu, method,
                           tuple(oracle.history))


def _search_thesis(oracle, guess, max_g, xtol):
    """A.2.5 ``find_thresh``: bounds [0, 1000] g, 2 g increments halved on overshoot."""
    lo, hi = 0.0, max_g
    incr = 2.0
    while hi - lo >= xtol:
        if not oracle(guess).latched:
            lo = guess
            if abs(guess + incr) >= hi:
                incr /= 2
            guess = guess + incr
        else:
            hi = guess
            if abs(guess - incr) <= lo:
                incr /= 2
            guess = guess - incr
    return lo, hi


def _search_margin(oracle, guess, max_g, xtol):
    """Bracket the root of the latch margin from ``guess``, then close the bracket to ``xtol``.

    The margin is smooth on each side of the threshold but kinked at it (remaining travel
    on one side, v^2/2g on the other, with different slopes), so a plain regula falsi
    crawls. Instead the root is extrapolated from the two points nearest to it on the
    same side (preferring the not-latched side, whose travel margin is nearly linear),
    and probes are placed just beyond the estimate so that two probes close the bracket.
    """
    pad = 0.45 * xtol
    pts: dict[float, float] = {max_g: oracle(max_g).latch_margin}

    def bracket():
        below = [a for a, m in pts.items() if m <= 0]
        above = [a for a, m in pts.items() if m > 0]
        return (max(below) if below else 0.0), min(above)

    def estimate(lo, hi):
        below = sorted(a for a, m in pts.items() if m <= 0 and a <= lo)[-2:]
        above = sorted(a for a, m in pts.items() if m > 0 and a >= hi)[:2]
        for pair in (below, above):
            if len(pair) == 2 and pts[pair[1]] != pts[pair[0]]:
                a0, a1 = pair
                est = a1 - pts[a1] * (a1 - a0) / (pts[a1] - pts[a0])
                if lo < est < hi:
                    return est
        if below and above:  # regula falsi across the kink, pulled toward the stopped side
            w = 0.5 ** flips[0]
            return lo - pts[lo] * (hi - lo) / (w * pts[hi] - pts[lo])
        return None

    x = guess
    step = max(0.02 * guess, 4 * xtol)
    flips = [0]  # consecutive probes that landed on the latched side (Illinois weight)
    widths: list[float] = []
    while True:
        pts[x] = oracle(x).latch_margin
        flips[0] = flips[0] + 1 if pts[x] > 0 else 0
        lo, hi = bracket()
        if hi - lo <= xtol:
            return lo, hi
        widths.append(hi - lo)
        est = estimate(lo, hi)
        if hi < max_g and len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]:
            # interpolation is not paying (a kinked or jumping margin): bisect, so the
            # search is never slower than bisection
            x = 0.5 * (lo + hi)
            widths.clear()
        elif est is None:  # only one side seen near the guess: march outward
            x = x - step if pts[x] > 0 else x + step
            step *= 2
        else:
            # land just past the estimate, on the side whose end is farther away
            x = est + pad if (hi - est) > (est - lo) else est - pad
        if not (lo < x < hi):
            x = 0.5 * (lo + hi)
        # never re-evaluate or probe closer than pad/2 to a known point
        if min(abs(x - a) for a in pts) < 0.25 * xtol:
            x = 0.5 * (lo + hi)

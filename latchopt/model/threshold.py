"""Latching threshold: the smallest pulse amplitude that latches (thesis Fig 4.22).

Two searches:

* ``method="margin"`` (default): root of the continuous latch margin (remaining travel when
  the mass stops, < 0; v^2/2g when it passes ybar, > 0) by a safeguarded secant / regula
  falsi iteration on a bracket. It starts from the threshold of the single-factor 1DOF model
  (Eq 4.13; about a millisecond), which lies 0.01-0.4 % below the 2DOF one on the designs
  of the archived runs, and uses that model's margin slope to place the next probes on
  either side of the 2DOF threshold: a Design 2 threshold takes 3 simulations (10 from a
  100 g guess).
  Returns the smallest amplitude seen to latch once the bracket is narrower than ``xtol_g``
  (0.01 g default).
* ``method="thesis"``: the guess-and-test search of A.2.5 ``find_thresh`` (start at the
  guess, 2 g steps halved on overshoot, stop when hi - lo < 0.1 g, threshold = hi); it
  first tests ``max_g`` as A.2.5 does.

A design that does not latch at ``max_g`` (1000 g) is reported as such (``latches=False``,
``threshold_g = inf``), never as a silent 1000. The margin search only simulates ``max_g``
when nothing below it latched.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from ..errors import IntegrationError
from .design import LumpedParameters, SensorDesign
from .dynamics.simulate import DEFAULT_TOLERANCES, SimulationResult, Tolerances, resolve_criterion, simulate
from .pulses import G, Pulse

__all__ = ["ThresholdResult", "latch_threshold", "friction_sensitivity", "quasi_static_threshold"]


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
    guess_g: float = math.nan  # where the search started (g)
    criterion: str = "full"  # latch criterion the thresholds were found under

    def to_dict(self) -> dict:
        return {
            "threshold_g": self.threshold_g if self.latches else None,
            "latches": self.latches,
            "bracket": [b if math.isfinite(b) else None for b in self.bracket],  # JSON has no inf
            "simulations": self.simulations,
            "seconds": self.seconds,
            "mu": self.mu,
            "method": self.method,
            "guess_g": self.guess_g,
            "criterion": self.criterion,
        }


def quasi_static_threshold(design: SensorDesign | LumpedParameters, mu: float = 0.3) -> float:
    """Acceleration (g) that pushes the mass slowly through the latch: max over the travel
    yc <= y <= ybar of (k y + 2 F1(y)) / (M g).

    F1 is the latch's static resistance with friction, the single-factor 1DOF force of
    Eq 4.13 (A.2.2 with one factor 2): the latch in equilibrium, slaved to the mass by the
    contact geometry. This is the 2DOF model's quasi-static limit (its contact stiffness kc
    is ~1e5 kl, so the penetration it needs changes the force by ~1e-5). A pulse applied
    slowly enough latches above it; ``inf`` when the latch self-locks (cos th <= mu sin th).
    """
    import numpy as np

    if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not 0 <= mu <= 5:
        raise ValueError(f"mu = {mu!r} must be a number in [0, 5]")
    lp = design if isinstance(design, LumpedParameters) else design.lumped()
    # dense grid, then a golden-section polish of the best cell: F1 is smooth on (yc, ybar)
    y = np.linspace(lp.yc, lp.ybar, 2001)

    def resistance(yy):
        sn = np.clip((lp.ybar - yy) / (2 * lp.r), -1.0, 1.0)
        cs = np.sqrt(1.0 - sn * sn)
        den = cs - mu * sn
        f1 = np.where(den > 0, lp.kl * (2 * lp.r * cs - lp.r - lp.di) * (sn + mu * cs) / np.where(den > 0, den, 1.0),
                      np.inf)
        return lp.k * yy + 2.0 * f1

    values = resistance(y)
    if not np.all(np.isfinite(values)):
        return math.inf
    i = int(np.argmax(values))
    a, b = y[max(i - 1, 0)], y[min(i + 1, y.size - 1)]
    ratio = (math.sqrt(5) - 1) / 2
    for _ in range(60):
        c, d = b - ratio * (b - a), a + ratio * (b - a)
        if resistance(c) > resistance(d):
            b = d
        else:
            a = c
    best = max(float(resistance(0.5 * (a + b))), float(values[i]))
    return best / (lp.M * G)


def friction_sensitivity(t_low: float, t_high: float) -> float:
    """S = T(mu_high)/T(mu_low) - 1 (Eq 4.34)."""
    return t_high / t_low - 1.0


class _Oracle:
    """Memoised margin evaluations for one (design, mu, pulse, model, criterion)."""

    def __init__(self, design, mu, pulse, model, tolerances, damping, criterion):
        self.kw = dict(mu=mu, pulse=pulse, model=model, tolerances=tolerances, damping=damping, criterion=criterion)
        self.design = design
        self.history: list[tuple[float, float, str]] = []
        self._cache: dict[float, SimulationResult] = {}

    def __call__(self, accel_g: float) -> SimulationResult:
        if accel_g not in self._cache:
            r = simulate(self.design, accel_g, **self.kw)
            if r.outcome == "failed":
                where = ""
                if isinstance(self.design, SensorDesign):
                    where = " for " + ", ".join(f"{k} = {v!r}" for k, v in self.design.to_dict().items()
                                                if k in ("Lf", "Wf", "Hm", "wl", "ll", "t", "etch_bias"))
                raise IntegrationError(
                    f"integration failed at {accel_g!r} g, mu = {self.kw['mu']:g}, criterion "
                    f"{self.kw['criterion']}{where} ({r.failure}); loosen the tolerances or raise Tolerances.max_steps"
                )
            self._cache[accel_g] = r
            self.history.append((accel_g, r.latch_margin, r.outcome))
        return self._cache[accel_g]


def latch_threshold(design: SensorDesign | LumpedParameters, mu: float = 0.3, *, pulse: Pulse | None = None,
                    model: str = "2dof",
                    method: str = "margin", xtol_g: float | None = None, guess_g: float | None = None,
                    max_g: float = 1000.0, tolerances: Tolerances = DEFAULT_TOLERANCES,
                    damping: float = 0.0, criterion: str | None = None) -> ThresholdResult:
    """Smallest latching amplitude (g) of ``design`` at friction ``mu``.

    ``criterion``: "full" (default for the 2DOF model) or "first-stop" (A.2.5, the thesis
    numbers); see :data:`latchopt.model.dynamics.simulate.CRITERIA`.
    ``xtol_g`` is the final bracket width: 0.01 g for ``margin``, 0.1 g for ``thesis``.
    ``guess_g`` warm-starts the search. Default: for the 2DOF model, the single-factor 1DOF
    threshold (see the module docstring; its cost is included in ``seconds``), under "full"
    capped at the quasi-static threshold; otherwise 100 g, as A.2.5 starts.
    """
    criterion = resolve_criterion(criterion, model)
    if method not in ("margin", "thesis"):
        raise ValueError(f"unknown threshold method {method!r}; choose 'margin' or 'thesis'")
    if xtol_g is None:
        xtol_g = 0.01 if method == "margin" else 0.1
    if not (math.isfinite(xtol_g) and xtol_g > 0):
        raise ValueError(f"xtol_g must be a positive number of g (got {xtol_g!r})")
    if not (math.isfinite(max_g) and max_g > 0):
        raise ValueError(f"max_g must be a positive number of g (got {max_g!r})")
    start = time.perf_counter()
    first_step = 0.02  # relative first step from the guess
    slope = None
    if guess_g is None:
        guess_g = 100.0
        if model == "2dof" and method == "margin":
            first_step = 0.002  # the 1DOF threshold is 0.01-0.4 % low
            try:
                guess_g, slope = _one_dof_start(design, mu, pulse, xtol_g, max_g, tolerances, damping)
            except IntegrationError:
                # the single-factor 1DOF force divides by cos th - mu sin th, which vanishes
                # near mu ~ 1 (a self-locking latch): start where A.2.5 does instead
                guess_g, slope, first_step = 100.0, None, 0.02
            if criterion == "full":
                # "full" is at most the first-stop threshold, and near the quasi-static one
                # for long pulses; the 1DOF slope belongs to the first-stop margin
                guess_g = min(guess_g, quasi_static_threshold(design, mu))
                first_step, slope = 0.02, None
    guess_g = float(min(max(guess_g, xtol_g), max_g)) if math.isfinite(guess_g) else max_g
    oracle = _Oracle(design, mu, pulse, model, tolerances, damping, criterion)
    if method == "thesis":
        if not oracle(max_g).latched:
            bracket = None
        else:
            bracket = _search_thesis(oracle, guess_g, max_g, xtol_g)
    else:
        # a "full" margin jumps where the event changes (the mass sticks short of the
        # latch's resistance peak below the quasi-static limit), so interpolation that is
        # not paying gives way to bisection sooner
        patience = 0.5 if criterion == "first-stop" else 0.25
        bracket = _search_margin(oracle, guess_g, max_g, xtol_g, first_step, slope, patience)
    seconds = time.perf_counter() - start
    if bracket is None:
        return ThresholdResult(math.inf, (max_g, math.inf), len(oracle.history), seconds, False, mu, method,
                               tuple(oracle.history), guess_g, criterion)
    lo, hi = bracket
    return ThresholdResult(hi, (lo, hi), len(oracle.history), seconds, True, mu, method, tuple(oracle.history),
                           guess_g, criterion)


def _one_dof_start(design, mu, pulse, xtol, max_g, tolerances, damping):
    """(threshold g, stopped-side margin slope m/g) of the single-factor 1DOF model.

    The 2DOF margin search starts from this threshold. The slope of the remaining travel
    with amplitude below the threshold is set by the mass and its suspension, so the 1DOF
    slope predicts the 2DOF one between the two thresholds (within 0.5 % on Design 2, Table
    4.4, ga-best and 12 archived NSGA-II designs at mu = 0.3 and 0.6; the 2DOF margin is
    rougher on shorter baselines): one 2DOF simulation at the start then places the next
    two probes on either side of the 2DOF threshold. None when it cannot be measured.
    """
    one = latch_threshold(design, mu, pulse=pulse, model="1dof-single", xtol_g=xtol, guess_g=100.0, max_g=max_g,
                          tolerances=tolerances, damping=damping)
    if not one.latches:
        return one.threshold_g, None
    lo = one.bracket[0]
    below = [(a, m) for a, m, _ in one.history if a == lo and m < 0]
    if not below:
        return one.threshold_g, None
    a1 = lo * (1 - 1e-3)  # a 0.1 % baseline: the 1DOF margin is smooth, no chatter
    m1 = simulate(design, a1, mu=mu, pulse=pulse, model="1dof-single", tolerances=tolerances,
                  damping=damping).latch_margin
    slope = (below[0][1] - m1) / (lo - a1)
    return one.threshold_g, (slope if m1 < 0 and slope > 0 else None)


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


def _search_margin(oracle, guess, max_g, xtol, first_step=0.02, slope=None, patience=0.5):
    """Bracket the root of the latch margin from ``guess``, then close the bracket to ``xtol``.

    Returns (lo, hi), or None when ``max_g`` does not latch. ``first_step`` is the first
    move from the guess, relative to it. ``slope`` (m/g, optional) is a predicted slope of
    the not-latched margin: with a single not-latched point it stands in for the secant,
    so that a stopped first probe is followed by two probes straddling the predicted root.

    Bracketing marches away from the guess in doubling steps, jumping ahead by the secant
    through the two nearest same-side points when that is shorter. The margin is smooth on
    each side of the threshold but kinked at it (remaining travel on one side, v^2/2g on
    the other, with different slopes), so a plain regula falsi crawls. Instead the root is
    extrapolated from the two points nearest to it on the same side (preferring the
    not-latched side, whose travel margin is nearly linear), and probes are placed just
    beyond the estimate so that two probes close the bracket; a bisection safeguard keeps
    the search never slower than bisection: it bisects once three probes have not shrunk
    the bracket below ``patience`` times its width.
    """
    pad = 0.45 * xtol
    pts: dict[float, float] = {}

    def secant(pair, stopped=False):
        if len(pair) == 2 and pts[pair[1]] != pts[pair[0]]:
            a0, a1 = pair
            return a1 - pts[a1] * (a1 - a0) / (pts[a1] - pts[a0])
        if len(pair) == 1 and stopped and slope is not None:
            return pair[0] - pts[pair[0]] / slope
        return None

    def estimate(lo, hi):
        below = sorted(a for a, m in pts.items() if m <= 0 and a <= lo)[-2:]
        above = sorted(a for a, m in pts.items() if m > 0 and a >= hi)[:2]
        for pair, stopped in ((below, True), (above, False)):
            est = secant(pair, stopped)
            if est is not None and lo < est < hi:
                return est
        if below and above:  # regula falsi across the kink, pulled toward the stopped side
            w = 0.5 ** flips
            return lo - pts[lo] * (hi - lo) / (w * pts[hi] - pts[lo])
        return None

    x = guess
    step = max(first_step * guess, 4 * xtol)
    flips = 0  # consecutive probes that landed on the latched side (Illinois weight)
    lows = 0  # ... on the not-latched side
    widths: list[float] = []
    while True:
        pts[x] = oracle(x).latch_margin
        flips = flips + 1 if pts[x] > 0 else 0
        lows = lows + 1 if pts[x] <= 0 else 0
        below = [a for a, m in pts.items() if m <= 0]
        above = [a for a, m in pts.items() if m > 0]
        if not above:  # march up towards max_g
            if x >= max_g:
                return None
            est = secant(sorted(below)[-2:], True)
            x_next = x + step
            # probe just past the estimate when it lands nearer than the march step, or (the
            # predicted slope, trusted once) up to 5 % beyond it
            reach = 1.05 * x if slope is not None and len(below) == 1 else x_next - pad
            if est is not None and x < est < max(reach, x_next - pad):
                x_next = est + pad
            x = min(x_next, max_g)
            step *= 2
            continue
        if not below:  # march down towards 0 g (which never latches)
            est = secant(sorted(above)[:2])
            x_next = max(x - step, 0.5 * x)
            if est is not None and x_next + pad < est < x:
                x_next = est - pad
            step *= 2
            if x <= xtol:
                return 0.0, x
            x = x_next
            continue
        lo, hi = max(below), min(above)
        if hi - lo <= xtol:
            return lo, hi
        widths.append(hi - lo)
        est = estimate(lo, hi)
        stuck = patience < 0.5 and lows >= 2  # a jumping margin pins the estimate to lo
        if stuck or (len(widths) >= 3 and widths[-1] > patience * widths[-3]):
            # interpolation is not paying (a kinked or jumping margin): bisect, so the
            # search is never slower than bisection
            x = 0.5 * (lo + hi)
            widths.clear()
        elif est is None:
            x = 0.5 * (lo + hi)
        else:
            # land just past the estimate, on the side whose end is farther away
            x = est + pad if (hi - est) > (est - lo) else est - pad
        if not (lo < x < hi):
            x = 0.5 * (lo + hi)
        # never re-evaluate or probe closer than pad/2 to a known point
        if min(abs(x - a) for a in pts) < 0.25 * xtol:
            x = 0.5 * (lo + hi)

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
* ``method="full-secant"`` (opt-in, criterion "full" only): a search for the whole-event
  threshold that trusts only the not-latched side of the margin; see :func:`_search_full`.
  Same start as ``margin`` under "full"; it returns a bracket of the same width, usually in
  fewer simulations. Not the default: the archived full-criterion runs were made with
  ``margin`` and a non-monotone latched(amplitude) can give a different (equally valid) crossing.
* ``method="matched"`` (opt-in, criterion "full" only): a "full" search guided by the
  single-factor 1DOF model's own "full" event (:mod:`.dynamics.one_dof_full`, ~0.1 ms a run;
  its threshold is 0-0.31 % below the 2DOF one on the sampled Table 4.3 box). The 2DOF
  not-latched margin at an amplitude a, matched to the amplitude a' where the 1DOF margin
  is the same, predicts the 2DOF threshold as a T1 / a' (T1 the 1DOF threshold): the two
  margins agree in shape, jumps included, to within a few percent of the remaining travel.
  See :func:`_search_matched`. Median 3-4 simulations on the box, against 10-16 for
  ``margin``; same bracket width, so an equally valid threshold, which may differ from
  ``margin``'s by up to ``xtol``.
* ``method="thesis"``: the guess-and-test search of A.2.5 ``find_thresh`` (start at the
  guess, 2 g steps halved on overshoot, stop when hi - lo < 0.1 g, threshold = hi); it
  first tests ``max_g`` as A.2.5 does.

A design that does not latch at ``max_g`` (1000 g) is reported as such (``latches=False``,
``threshold_g = inf``), never as a silent 1000. The margin search only simulates ``max_g``
when nothing below it latched.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

from ..errors import IntegrationError
from .design import LumpedParameters, SensorDesign
from .dynamics.simulate import DEFAULT_TOLERANCES, SimulationResult, Tolerances, resolve_criterion, simulate
from .pulses import G, Pulse

__all__ = ["METHODS", "SEARCH_METHODS", "ThresholdResult", "check_method", "latch_threshold", "friction_sensitivity",
           "quasi_static_threshold"]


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
    cheap_g: float = math.nan  # method "matched": the 1DOF "full" threshold that guided it (g)
    cheap_simulations: int = 0  # method "matched": its 1DOF runs (``simulations`` counts the model's own)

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
            **({"cheap_g": self.cheap_g} if math.isfinite(self.cheap_g) else {}),
        }

    @property
    def cheap_ratio(self) -> float | None:
        """T / T1 of a "matched" search (T1 its 1DOF "full" threshold), None otherwise: what a
        search of a neighbouring design (another etch bias, same mu and pulse) may start from."""
        if self.latches and math.isfinite(self.cheap_g) and self.cheap_g > 0:
            return self.threshold_g / self.cheap_g
        return None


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

    def __init__(self, design, mu, pulse, model, tolerances, damping, criterion, angle=0.0):
        self.kw = dict(mu=mu, pulse=pulse, model=model, tolerances=tolerances, damping=damping, criterion=criterion)
        if angle != 0.0:  # the axial call stays the axial call
            self.kw["angle"] = angle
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


#: the threshold searches (see the module docstring); "margin" is the default
METHODS = ("margin", "thesis", "full-secant", "matched")
#: the searches a problem spec may name (search.method): the archives' and the guided one
SEARCH_METHODS = ("margin", "matched")
#: the narrowest bracket a search is asked for, relative to max_g: below ~1e-9 the bracket's ends
#: are a few ulps apart and a midpoint can be an end
MIN_RELATIVE_XTOL = 1e-9


def check_method(method: str, criterion: str, model: str) -> None:
    """ValueError unless ``method`` is one of :data:`METHODS` and applies to ``criterion``
    (resolved) and ``model``: "full-secant" searches only the 2DOF criterion "full"."""
    if method not in METHODS:
        raise ValueError(f"unknown threshold method {method!r}; choose " + ", ".join(repr(m) for m in METHODS))
    if method in ("full-secant", "matched") and (criterion != "full" or model != "2dof"):
        raise ValueError(f"method {method!r} searches the 2dof criterion 'full' (got model {model!r}, "
                         f"criterion {criterion!r}); use method 'margin'")


def latch_threshold(design: SensorDesign | LumpedParameters, mu: float = 0.3, *, pulse: Pulse | None = None,
                    model: str = "2dof",
                    method: str = "margin", xtol_g: float | None = None, guess_g: float | None = None,
                    max_g: float = 1000.0, tolerances: Tolerances = DEFAULT_TOLERANCES,
                    damping: float = 0.0, criterion: str | None = None,
                    like: ThresholdResult | None = None, angle: float = 0.0) -> ThresholdResult:
    """Smallest latching amplitude (g) of ``design`` at friction ``mu``.

    ``criterion``: "full" (default for the 2DOF model) or "first-stop" (A.2.5, the thesis
    numbers); see :data:`latchopt.model.dynamics.simulate.CRITERIA`.
    ``xtol_g`` is the final bracket width: 0.01 g for ``margin``, 0.1 g for ``thesis``.
    ``guess_g`` warm-starts the search. Default: for the 2DOF model, the single-factor 1DOF
    threshold (see the module docstring; its cost is included in ``seconds``), under "full"
    capped at the quasi-static threshold; otherwise 100 g, as A.2.5 starts.
    ``like`` (method "matched" only): a "matched" result of a neighbouring design at the same
    mu and pulse (another etch bias); its ratio to its 1DOF threshold places the first probes.
    ``angle`` (rad): a shock at this angle to the axis, the threshold its magnitude
    (:mod:`latchopt.model.off_axis`; model "1dof-single" under "full", method "margin").
    """
    criterion = resolve_criterion(criterion, model)
    check_method(method, criterion, model)
    if angle != 0.0 and (model != "1dof-single" or criterion != "full" or method != "margin"):
        raise ValueError(f"angle = {angle!r}: an off-axis threshold is searched on model '1dof-single' under "
                         f"criterion 'full' by method 'margin' (got {model!r}, {criterion!r}, {method!r})")
    if xtol_g is None:
        xtol_g = 0.1 if method == "thesis" else 0.01
    if not (math.isfinite(xtol_g) and xtol_g > 0):
        raise ValueError(f"xtol_g must be a positive number of g (got {xtol_g!r})")
    if not (math.isfinite(max_g) and max_g > 0):
        raise ValueError(f"max_g must be a positive number of g (got {max_g!r})")
    if xtol_g < MIN_RELATIVE_XTOL * max_g:
        raise ValueError(f"xtol_g = {xtol_g!r} g is below {MIN_RELATIVE_XTOL:g} x max_g = "
                         f"{MIN_RELATIVE_XTOL * max_g:g} g: a bracket that narrow is a few rounding steps wide")
    if like is not None and not isinstance(like, ThresholdResult):
        raise ValueError(f"like must be a ThresholdResult of a matched search (got {like!r})")
    if method == "matched" and guess_g is not None:
        raise ValueError("guess_g: the matched search starts from the 1DOF 'full' threshold (or like=); "
                         "give no guess")
    start = time.perf_counter()
    first_step = 0.02  # relative first step from the guess
    slope = None
    start_slope = None  # full-secant: the 1DOF slope, trusted only at the 1DOF start
    if method == "matched":
        cheap = _Oracle(design, mu, pulse, "1dof-single", tolerances, damping, "full")
        oracle = _Oracle(design, mu, pulse, model, tolerances, damping, criterion)
        ratio = like.cheap_ratio if like is not None else None
        bracket, guess_g, t1 = _search_matched(oracle, cheap, max_g, xtol_g, ratio)
        return dataclasses.replace(
            _result(bracket, oracle, time.perf_counter() - start, max_g, mu, method, guess_g, criterion, t1),
            cheap_simulations=len(cheap.history))
    if guess_g is None:
        guess_g = 100.0
        if model == "2dof" and method in ("margin", "full-secant"):
            first_step = 0.002  # the 1DOF threshold is 0.01-0.4 % low
            try:
                guess_g, slope = _one_dof_start(design, mu, pulse, xtol_g, max_g, tolerances, damping)
            except IntegrationError:
                # the single-factor 1DOF force divides by cos th - mu sin th, which vanishes
                # near mu ~ 1 (a self-locking latch): start where A.2.5 does instead
                guess_g, slope, first_step = 100.0, None, 0.02
            if method == "full-secant" and slope is not None and guess_g <= quasi_static_threshold(design, mu):
                start_slope = slope
            if criterion == "full":
                # "full" is at most the first-stop threshold, and near the quasi-static one
                # for long pulses; the 1DOF slope belongs to the first-stop margin
                guess_g = min(guess_g, quasi_static_threshold(design, mu))
                first_step, slope = 0.02, None
    guess_g = float(min(max(guess_g, xtol_g), max_g)) if math.isfinite(guess_g) else max_g
    oracle = _Oracle(design, mu, pulse, model, tolerances, damping, criterion, angle)
    if method == "thesis":
        if not oracle(max_g).latched:
            bracket = None
        else:
            bracket = _search_thesis(oracle, guess_g, max_g, xtol_g)
    elif method == "full-secant":
        bracket = _search_full(oracle, guess_g, max_g, xtol_g, start_slope)
    else:
        # a "full" margin jumps where the event changes (the mass sticks short of the
        # latch's resistance peak below the quasi-static limit), so interpolation that is
        # not paying gives way to bisection sooner
        patience = 0.5 if criterion == "first-stop" else 0.25
        bracket = _search_margin(oracle, guess_g, max_g, xtol_g, first_step, slope, patience)
    return _result(bracket, oracle, time.perf_counter() - start, max_g, mu, method, guess_g, criterion)


def _result(bracket, oracle, seconds, max_g, mu, method, guess_g, criterion, cheap_g=math.nan) -> ThresholdResult:
    if bracket is None:
        return ThresholdResult(math.inf, (max_g, math.inf), len(oracle.history), seconds, False, mu, method,
                               tuple(oracle.history), guess_g, criterion, cheap_g)
    lo, hi = bracket
    return ThresholdResult(hi, (lo, hi), len(oracle.history), seconds, True, mu, method, tuple(oracle.history),
                           guess_g, criterion, cheap_g)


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


#: full-secant: a not-latched point this close to ybar (m) is near the threshold, where the
#: margin is locally linear; further down it is a poor guide to the local slope
LOCAL_MARGIN = 1e-6


def _search_full(oracle, guess, max_g, xtol, slope=None):
    """``method="full-secant"``: bracket and close the "full"-criterion threshold to ``xtol``.

    Returns (lo, hi), or None when ``max_g`` does not latch. Why it probes where it does:

    * Only not-latched points are interpolated. Below the threshold the margin is the travel
      short of ybar at the farthest point reached; near the threshold it is nearly linear
      (Design 2 at 5.9 ms: 1.86e-5 m/g over the last 0.05 g), but steeper there than further
      down (the mass is pushed on after its first stop), and on long pulses it does not
      vanish at the threshold (the mass sticks short of the latch's resistance peak, so the
      margin jumps). Above it the margin (speed to spare) is erratic and not monotone, so
      secants through latched points, which the ``margin`` search also uses, waste probes.
    * Secants use the two highest not-latched points only, or the inverse quadratic through
      the three highest when it lies between the highest and the secant: the margin steepens
      towards the threshold (the secant overshoots it). An estimate still tends to be high,
      so the probe after a latched one goes just below it, the probe after a not-latched one
      just above it: when the estimate is good two probes close the bracket to 0.9 ``xtol``.
    * With one not-latched point, within ``LOCAL_MARGIN`` (1 um) of ybar, and a latched one,
      the next probe is 2 ``xtol`` above the not-latched one (when that is below the
      bracket's middle): the secant over that short baseline is the local slope, which the
      far points and the 1DOF model do not give (the 1DOF slope is 8x too small there on
      Design 2 at 5.9 ms).
    * A secant estimate more than 4 ``xtol`` above the highest not-latched point is only a
      guess: it is probed itself (landing not latched, it gives a closer secant), and once it
      is found to latch the search bisects rather than probing just below it again.
    * ``slope`` (the single-factor 1DOF margin slope) is trusted once, when the search
      starts at the 1DOF first-stop threshold and that does not latch: the farthest point
      is then the first stop and "full" is the first-stop search (3 simulations).
    * Bracketing from a latched start marches down in doubling steps (2 %, 4 %, ...): the
      full threshold lies 0-17 % below the start on the sampled Table 4.3 box. From a
      not-latched start it marches up from 0.5 %.
    * The latched margin is used once in a while: when it is smaller than the remaining
      travel at the highest not-latched point, the regula falsi point across the kink lies
      in the bracket's upper half and is probed (just below): the threshold is then just
      under a latched point, as when the 1DOF start is a hair above it.
    * A bisection safeguard: when three probes have not halved the bracket, or there is no
      estimate inside it, bisect; so the search is never much slower than bisection.
    """
    pad = 0.45 * xtol
    pts: dict[float, float] = {}

    def probe(x):
        pts[x] = oracle(x).latch_margin
        return pts[x]

    def secant():
        below = sorted(a for a, m in pts.items() if m <= 0)[-3:]
        est = None
        if len(below) >= 2 and pts[below[-1]] > pts[below[-2]]:
            a0, a1 = below[-2:]
            est = a1 - pts[a1] * (a1 - a0) / (pts[a1] - pts[a0])
        if len(below) == 3 and pts[below[2]] > pts[below[1]] > pts[below[0]]:
            # inverse quadratic through the three: the margin steepens towards the threshold
            (a0, a1, a2), (m0, m1, m2) = below, (pts[b] for b in below)
            iqi = (a0 * m1 * m2 / ((m0 - m1) * (m0 - m2)) + a1 * m0 * m2 / ((m1 - m0) * (m1 - m2))
                   + a2 * m0 * m1 / ((m2 - m0) * (m2 - m1)))
            if math.isfinite(iqi) and a2 < iqi and (est is None or iqi < est):
                est = iqi
        return est

    x = guess
    m = probe(x)
    if m > 0:  # march down towards 0 g (which never latches)
        step = max(0.02 * x, 4 * xtol)
        while m > 0:
            if x <= xtol:
                return 0.0, x
            x = max(x - step, 0.5 * x)
            step *= 2
            m = probe(x)
    else:  # march up towards max_g
        # a not-latched quasi-static start is a hair below the threshold (0.04-0.2 % on the
        # sampled box and Design 2 at 20 ms): a long pulse latches just above it
        step = max(0.005 * x, 4 * xtol)
        first = slope
        while m <= 0:
            if x >= max_g:
                return None
            est = x - m / first if first is not None else secant()
            x_next = x + step
            if est is not None and x < est < (1.05 * x if first is not None else x_next):
                x_next = est + pad
            first = None
            step *= 2
            x = min(x_next, max_g)
            m = probe(x)
    last_latched = m > 0
    widths: list[float] = []
    local_done = False
    while True:
        lo = max(a for a, v in pts.items() if v <= 0)
        hi = min(a for a, v in pts.items() if v > 0)
        if hi - lo <= xtol:
            return lo, hi
        widths.append(hi - lo)
        n_below = sum(1 for v in pts.values() if v <= 0)
        est = secant()
        if n_below == 1 and not local_done and -pts[lo] < LOCAL_MARGIN and lo + 2 * xtol < 0.5 * (lo + hi):
            x = lo + 2 * xtol
            local_done = True
        elif len(widths) >= 4 and widths[-1] > 0.5 * widths[-4]:
            x = 0.5 * (lo + hi)
            widths.clear()
        elif est is None or not (lo < est < hi):
            # regula falsi across the kink only when it points into the upper half: a latched
            # margin far smaller than the remaining travel at lo says the threshold is just
            # below hi (a start just above it); otherwise the latched margin says nothing
            rf = lo - pts[lo] * (hi - lo) / (pts[hi] - pts[lo])
            x = rf - pad if pts[hi] < -pts[lo] and lo + 0.5 * (hi - lo) < rf - pad else 0.5 * (lo + hi)
        elif est - lo > 4 * xtol:
            # far from the last not-latched point: a secant is only a guess (it overshoots a
            # steepening margin); probe at it, or bisect if it was just found to latch
            x = 0.5 * (lo + hi) if last_latched and hi <= est + pad else est
        else:
            x = est - pad if last_latched else est + pad
            if not (lo < x < hi):
                x = est + pad if last_latched else est - pad
        if not (lo < x < hi) or min(abs(x - a) for a in pts) < 0.25 * xtol:
            x = 0.5 * (lo + hi)
        last_latched = probe(x) > 0


#: matched: the 1DOF "full" threshold is found to this fraction of the 2DOF search's xtol (its
#: runs are ~0.1 ms), and the matched amplitude to MATCH_RTOL of it
MATCH_XTOL = 0.01
MATCH_RTOL = 1e-7
#: matched: the 2DOF threshold lies above the 1DOF one, by 0.002-0.31 % on the sampled Table
#: 4.3 box (one design 0.004 % below); when the first probe, at the 1DOF threshold, latches,
#: the next goes this fraction below it
MATCH_BELOW = 2e-4
#: matched: a 2DOF margin is matched to the 1DOF margin on [1 - MATCH_SPAN, 1) x T1
MATCH_SPAN = 0.05


def _search_matched(oracle, cheap, max_g, xtol, ratio=None):
    """``method="matched"``: ((lo, hi) or None, start g, T1 g), the "full" threshold guided by 1DOF "full".

    * The 1DOF "full" threshold T1 is found first (``cheap``, by :func:`_search_full` to
      MATCH_XTOL x ``xtol``). The first 2DOF
      probe is at T1, which lies just below the 2DOF threshold (see MATCH_BELOW).
    * From the highest not-latched 2DOF point (a, m), the amplitude a' < T1 where the 1DOF
      margin equals m is found (Brent's method on the cheap margin); a T1 / a' is the
      estimate. Below the threshold the two margins (travel short of ybar at the farthest
      point) agree to a few percent, also where they jump at the threshold (the mass sticks
      short of the latch's resistance peak), because the travel is set by the mass and its
      suspension, which the two models share; what differs is the latch's inertia.
    * The probe after a latched one goes just below the estimate, after a not-latched one just
      above it (0.45 ``xtol``), so a good estimate closes the bracket in two probes.
    * ``ratio`` (T / T1 of a neighbouring design's search, see ``ThresholdResult.cheap_ratio``)
      places the first probe at ratio x T1 - 0.45 ``xtol``, and, when that latches, the next
      0.9 ``xtol`` below it, then T1: T / T1 changes by ~3e-5 over 0.1 um of etch bias on Design 2,
      Table 4.4 and the hybrid optimum, so two probes usually close the bracket.
    * A bisection safeguard: when three probes have not halved the bracket, or no estimate
      lies inside it, bisect. A 1DOF model that fails (a self-locking latch) or does not
      latch below ``max_g`` hands over to :func:`_search_full` from its usual start.
    """
    from scipy.optimize import brentq

    def handover():
        guess = quasi_static_threshold(oracle.design, oracle.kw["mu"])
        guess = float(min(guess, max_g)) if math.isfinite(guess) else max_g
        return _search_full(oracle, guess, max_g, xtol), guess, math.nan

    start = quasi_static_threshold(cheap.design, cheap.kw["mu"])
    try:
        cheap_bracket = _search_full(cheap, float(min(start, max_g)) if math.isfinite(start) else max_g, max_g,
                                     MATCH_XTOL * xtol)
    except IntegrationError:
        return handover()
    if cheap_bracket is None:
        return handover()
    top, T1 = cheap_bracket  # the highest 1DOF amplitude that does not latch, and T1

    def m1(a):
        return cheap(a).latch_margin

    pad = 0.45 * xtol
    pts: dict[float, float] = {}

    def probe(x):
        pts[x] = oracle(x).latch_margin
        return pts[x]

    def estimate():
        below = [a for a, m in pts.items() if m <= 0]
        if not below:
            return None
        a = max(below)
        m = pts[a]
        if m1(top) <= m:  # the 2DOF mass came closer than the 1DOF one ever does below T1
            return a
        low = (1.0 - MATCH_SPAN) * T1
        if m1(low) > m:
            return None
        a_matched = brentq(lambda x: m1(x) - m, low, top, xtol=MATCH_RTOL * T1)
        return a * T1 / a_matched

    def guided():
        try:
            return estimate()
        except IntegrationError:  # a 1DOF run failed below T1: go on without the guide
            return None

    x0 = x = T1 if ratio is None else min(max(ratio * T1 - pad, xtol), max_g)
    last_latched = probe(x) > 0
    widths: list[float] = []
    while True:
        below = [a for a, v in pts.items() if v <= 0]
        above = [a for a, v in pts.items() if v > 0]
        lo = max(below) if below else None
        hi = min(above) if above else None
        if lo is not None and hi is not None and hi - lo <= xtol:
            return (lo, hi), x0, T1
        est = guided()
        if hi is None:  # nothing latched yet: go just above the estimate, or march up, doubling
            assert lo is not None  # one probe at least
            step = max(4 * xtol, 1e-3 * lo) * 2 ** (len(below) - 1)
            x = est + pad if est is not None and lo + pad < est < lo + 64 * step else lo + step
            if x >= max_g:
                if max_g in pts:
                    return None, x0, T1
                x = max_g
        elif lo is None:  # nothing below: step down, doubling
            x = max(hi * (1.0 - MATCH_BELOW * 2 ** len(above)), 0.5 * hi)
            if ratio is not None and len(above) == 1:
                x = hi - 2 * pad
            elif ratio is not None and len(above) == 2 and T1 < hi:
                x = T1  # the prior was high: start over from the 1DOF threshold, below as a rule
            if hi <= xtol:
                return (0.0, hi), x0, T1
        else:
            widths.append(hi - lo)
            if est is None or not (lo < est < hi) or (len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]):
                x = 0.5 * (lo + hi)
                widths.clear()
            else:
                x = est - pad if last_latched else est + pad
                if not (lo < x < hi):
                    x = est + pad if last_latched else est - pad
                if not (lo < x < hi):
                    x = 0.5 * (lo + hi)
        if x in pts:
            x = 0.5 * (lo + hi) if lo is not None and hi is not None else x * (1 + 1e-3)
        if x in pts and lo is not None and hi is not None:  # no representable point between: done
            return (lo, hi), x0, T1
        last_latched = probe(x) > 0

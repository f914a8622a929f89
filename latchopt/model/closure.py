"""Electrical closure after latching: when the circuit closes, and how often it re-opens.

The circuit (thesis Section 2.1, 3.1.3) closes only while the mass rests on the metallised
flat backs of both latches: the rounded faces it slides over are bare (> 20 MOhm, Section
3.1.3), so the sliding phase never closes it. In the model the flat-back contact is the
post-latch phase of A.2.5 ``shock_final``: the mass below ``ybar`` compresses the latches
axially (force ``kaxial (y - ybar)`` on each), is free between ``ybar`` and the frame stop
at 170 um, and the two latches act alike (the model is symmetric), so "closed" is
``y < ybar`` after the latch event.

Definitions (all times from the onset of the pulse, s):

* ``first_contact_time``: first touch of the rounded faces (the sliding phase starts; no
  circuit);
* ``latch_time``: the mass passes ``ybar``;
* ``first_closure_time``: the mass first comes back onto the flat backs (the circuit closes
  for the first time: Section 3.1.3's "electrical closure");
* ``closure_time``: the start of the first closed interval that lasts at least ``dwell``
  (a contact that stays closed as long as the electronics' debounce asks; Section 3.1.2's
  "finally closes for good" for a long dwell);
* ``reopenings``: openings between ``first_closure_time`` and ``closure_time`` (the
  chatter a reader of the switch sees);
* ``sliding_losses`` and ``last_sliding_loss_time``: losses of contact while the mass slides
  past the latch (the latch "bounce" of Section 4.2.2 / Fig 4.9, before any closure).

The times come from the recorded trajectory (one row per accepted step): a crossing is placed
by linear interpolation between the two rows around it. The steps are short while the mass
rings on the latch backs (the bounces' closed form holds to 3 %, tests/test_closure.py) and up
to ``max_step`` (20 us) in free flight. A separation counts as an opening only beyond
``min_gap`` (1 nm by default): the model's mass settles with sub-nm excursions that no real
contact registers (with min_gap 0, Design 2's video case gains ~14 openings below 1 nm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .design import LumpedParameters, SensorDesign
from .dynamics.simulate import DEFAULT_TOLERANCES, SimulationResult, Tolerances, simulate
from .pulses import Pulse, half_sine

__all__ = ["ClosureTiming", "closure_timing", "closed_intervals", "DEFAULT_DWELL", "DEFAULT_MIN_GAP", "MAX_DWELL",
           "damping_from_ratio"]

#: default dwell (s): a contact closed this long counts as closed. 100 us is ~10x the
#: latched contact's half period (5 us for Design 2, kaxial against M) and ~3 % of the
#: sensor period, so a single bounce on the latch never counts, a settled contact does
DEFAULT_DWELL = 100e-6
#: the longest post-latch window (s) searched for a closure before giving up
MAX_WINDOW = 1.0
#: the longest dwell (s): a tenth of the window, so a closure that starts late can still last it
MAX_DWELL = 0.1
#: default separation (m) that opens the contact: 1 nm, the roughness scale of sputtered metal
#: films; the model's mass rings on the latch backs with sub-nm excursions that no real contact
#: would register as an opening
DEFAULT_MIN_GAP = 1e-9


@dataclass(frozen=True)
class ClosureTiming:
    """When the circuit of a latched sensor closes (SI: s). NaN where an event did not happen.

    Attributes
    ----------
    latched : the event latched (else only ``first_contact_time`` can be set)
    first_contact_time, latch_time, first_closure_time, closure_time : s (module docstring)
    reopenings : openings between the first closure and the closure that lasts ``dwell``
    last_opening_time : s, the last opening seen before ``window_end`` (NaN: none)
    sliding_losses : losses of contact while sliding past the latch (kernel count)
    last_sliding_loss_time : s, the last of those losses (NaN: none)
    dwell : s, the closed time that counts as closure
    window_end : s, how far the post-latch phase was simulated
    closed_intervals : (start, end) of every closed interval in the window, s
    """

    latched: bool
    first_contact_time: float
    latch_time: float
    first_closure_time: float
    closure_time: float
    reopenings: int
    last_opening_time: float
    sliding_losses: int
    last_sliding_loss_time: float
    dwell: float
    window_end: float
    closed_intervals: tuple[tuple[float, float], ...] = ()
    result: SimulationResult | None = field(default=None, repr=False, compare=False)  # with its trajectory

    @property
    def closes(self) -> bool:
        """True when a closed interval of at least ``dwell`` was found in the window."""
        return math.isfinite(self.closure_time)

    def to_dict(self) -> dict:
        """JSON-ready (times in s; the intervals left out)."""
        return {"latched": self.latched, "first_contact_time_s": self.first_contact_time,
                "latch_time_s": self.latch_time, "first_closure_time_s": self.first_closure_time,
                "closure_time_s": self.closure_time, "reopenings": self.reopenings,
                "last_opening_time_s": self.last_opening_time, "sliding_losses": self.sliding_losses,
                "last_sliding_loss_time_s": self.last_sliding_loss_time, "dwell_s": self.dwell,
                "window_end_s": self.window_end, "closed_intervals": len(self.closed_intervals)}


def closed_intervals(t: np.ndarray, y: np.ndarray, ybar: float) -> list[tuple[float, float]]:
    """The intervals where ``y < ybar`` on the samples (t, y), crossings interpolated linearly.

    An interval still closed at the last sample ends at ``t[-1]``; one closed at the first
    sample starts at ``t[0]``.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(t) == 0:
        return []
    closed = y < ybar
    change = np.flatnonzero(closed[1:] != closed[:-1])  # between sample i and i + 1
    # linear interpolation of the crossing y = ybar inside (t_i, t_i+1)
    y0, y1, t0, t1 = y[change], y[change + 1], t[change], t[change + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(y1 != y0, (ybar - y0) / (y1 - y0), 0.5)
    cross = t0 + np.clip(frac, 0.0, 1.0) * (t1 - t0)
    starts: list[float] = [float(t[0])] if closed[0] else []
    ends: list[float] = []
    for c, i in zip(cross, change, strict=True):
        (starts if closed[i + 1] else ends).append(float(c))
    if closed[-1]:
        ends.append(float(t[-1]))
    return list(zip(starts, ends, strict=True))


def damping_from_ratio(design: SensorDesign | LumpedParameters, zeta: float) -> float:
    """The viscous damping coefficient c = 2 zeta sqrt(k M) (N s/m) of a damping ratio ``zeta``.

    Eq 3.2 gives zeta = 1 / (2 Q) from the harmonic tests: 0.102 for Design 1 and 0.045 for
    Design 2 (Table 3.2), the values Section 5.2 uses. ``k`` and ``M`` are the as-built ones.
    """
    if isinstance(zeta, bool) or not isinstance(zeta, (int, float, np.floating)) or not math.isfinite(zeta) \
            or not 0.0 <= zeta <= 10.0:
        raise ValueError(f"zeta = {zeta!r} must be a number in [0, 10] (a damping ratio)")
    lp = design if isinstance(design, LumpedParameters) else design.lumped()
    return 2.0 * float(zeta) * math.sqrt(lp.k * lp.M)


def _sliding_losses(r: SimulationResult) -> float:
    """The time of the last loss of contact in the sliding phase (NaN: none), from the rows."""
    tr = r.trajectory
    assert tr is not None
    sliding = tr[tr["phase"] == "contact"]
    lost = sliding["F_N"].to_numpy() <= 0.0
    if not lost.any():
        return math.nan
    # a loss starts where F_N drops to zero after a row in contact
    starts = np.flatnonzero(lost[1:] & ~lost[:-1]) + 1
    return float(sliding["t"].to_numpy()[starts[-1]]) if len(starts) else math.nan


def closure_timing(design: SensorDesign | LumpedParameters, accel_g: float, mu: float = 0.3, *,
                   pulse: Pulse | None = None, dwell: float = DEFAULT_DWELL, damping: float = 0.0,
                   window: float | None = None, min_gap: float = DEFAULT_MIN_GAP,
                   tolerances: Tolerances = DEFAULT_TOLERANCES) -> ClosureTiming:
    """Simulate one shock (2DOF, full criterion) and time the electrical closure after it.

    ``dwell`` (s, > 0) is how long a contact must stay closed to count; ``min_gap`` (m, >= 0)
    the separation that opens it (the contact is closed while y < ybar + min_gap). ``window`` (s) is the
    post-latch time simulated after the pulse; by default the pulse end + 10 sensor periods,
    extended fourfold (up to :data:`MAX_WINDOW`) until a closure of ``dwell`` is found. The
    other arguments are those of :func:`~latchopt.model.dynamics.simulate.simulate`.
    """
    if isinstance(dwell, bool) or not isinstance(dwell, (int, float, np.floating)) or not math.isfinite(dwell) \
            or not 0.0 < dwell <= MAX_DWELL:
        raise ValueError(f"dwell = {dwell!r} must be a time in s, > 0 and <= {MAX_DWELL:g}")
    if isinstance(min_gap, bool) or not isinstance(min_gap, (int, float, np.floating)) \
            or not math.isfinite(min_gap) or not 0.0 <= min_gap <= 1e-6:
        raise ValueError(f"min_gap = {min_gap!r} must be a length in m, >= 0 and <= 1e-6")
    pulse = pulse if pulse is not None else half_sine()
    lp = design if isinstance(design, LumpedParameters) else design.lumped()
    period = 1.0 / lp.natural_frequency
    if window is not None and (isinstance(window, bool) or not isinstance(window, (int, float, np.floating))
                               or not math.isfinite(window) or not 0.0 < window <= MAX_WINDOW):
        raise ValueError(f"window = {window!r} must be a time in s, > 0 and <= {MAX_WINDOW:g}")
    span = float(window) if window is not None else 10.0 * period
    while True:
        end = pulse.duration + span
        r = simulate(lp, accel_g, mu, pulse=pulse, damping=damping, tolerances=tolerances, trajectory=True,
                     post_latch_time=end, criterion="full")
        if not r.latched:
            return ClosureTiming(False, r.contact_time, math.nan, math.nan, math.nan, 0, math.nan,
                                 r.contact_losses, _sliding_losses(r) if r.trajectory is not None else math.nan,
                                 float(dwell), end, result=r)
        tr = r.trajectory
        assert tr is not None
        post = tr[tr["phase"] == "post-latch"]
        intervals = closed_intervals(post["t"].to_numpy(), post["y"].to_numpy(), r.ybar + min_gap)
        lasting = [i for i, (a, b) in enumerate(intervals) if b - a >= dwell]
        if lasting or window is not None or end >= MAX_WINDOW:
            break
        span = min(4.0 * span, MAX_WINDOW - pulse.duration)
    k = lasting[0] if lasting else None
    first_closure = intervals[0][0] if intervals else math.nan
    closure = intervals[k][0] if k is not None else math.nan
    # an opening is the end of a closed interval that is not the window's end
    openings = [b for a, b in intervals if b < end]
    before = [b for b in openings if b < closure] if k is not None else openings
    return ClosureTiming(
        latched=True, first_contact_time=r.contact_time, latch_time=r.latch_time,
        first_closure_time=first_closure, closure_time=closure, reopenings=len(before),
        last_opening_time=openings[-1] if openings else math.nan, sliding_losses=r.contact_losses,
        last_sliding_loss_time=_sliding_losses(r), dwell=float(dwell), window_end=end,
        closed_intervals=tuple(intervals), result=r)

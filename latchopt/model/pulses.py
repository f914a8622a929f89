"""Chip acceleration pulses a(t) = amplitude x shape(t), shape peaking at 1.

The thesis drives the 2DOF model with a half-sine (A.2.3/A.2.5: a = A sin(pi t/T) for
t <= T, zero after); step, triangular and sampled pulses are the Section 6.3 extensions.
Amplitudes are chosen by the caller (in g at the API boundary); a pulse only knows its shape.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .compiled import compiled

__all__ = ["Pulse", "half_sine", "step", "triangle", "sampled", "G", "pulse_shape", "PULSE_SHAPES", "read_pulse_csv",
           "pulse_from_text", "duration_from_text", "MAX_PULSE_DURATION", "MIN_PULSE_DURATION"]

#: Standard gravity used by the thesis MATLAB (m/s^2 per g).
G = 9.81

#: longest pulse (s) any input may ask for: a simulation runs at least to the pulse end
MAX_PULSE_DURATION = 10.0
#: shortest pulse (s) the text forms and specs take: 1 us is ~20 periods of the contact mode
MIN_PULSE_DURATION = 1e-6

# pulse kind codes, as the compiled kernel sees them
PULSE_HALF_SINE = 0
PULSE_STEP = 1
PULSE_TRIANGLE = 2
PULSE_SAMPLED = 3

# ---- pulse --------------------------------------------------------------------------------
@compiled
def pulse_shape(t, kind, duration, ts, shape):
    """Normalised chip acceleration a(t)/A and its slope (1/s). Zero after the pulse."""
    if t < 0.0 or t > duration:
        return 0.0, 0.0
    if kind == PULSE_HALF_SINE:
        w = math.pi / duration
        return math.sin(w * t), w * math.cos(w * t)
    if kind == PULSE_STEP:
        return 1.0, 0.0
    if kind == PULSE_TRIANGLE:
        half = 0.5 * duration
        if t <= half:
            return t / half, 1.0 / half
        return (duration - t) / half, -1.0 / half
    # sampled: linear interpolation between the samples
    n = ts.shape[0]
    if t <= ts[0]:
        return shape[0], 0.0
    if t >= ts[n - 1]:
        return shape[n - 1], 0.0
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ts[mid] <= t:
            lo = mid
        else:
            hi = mid
    slope = (shape[hi] - shape[lo]) / (ts[hi] - ts[lo])
    return shape[lo] + slope * (t - ts[lo]), slope


_KINDS = {
    "half-sine": PULSE_HALF_SINE,
    "step": PULSE_STEP,
    "triangle": PULSE_TRIANGLE,
    "sampled": PULSE_SAMPLED,
}


@dataclass(frozen=True, eq=False)
class Pulse:
    """Pulse shape. ``duration`` (s) is the pulse width; a(t) = 0 for t > duration."""

    kind: str = "half-sine"
    duration: float = 5.9e-3
    times: np.ndarray = field(default_factory=lambda: np.zeros(1))
    shape: np.ndarray = field(default_factory=lambda: np.zeros(1))

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ValueError(f"unknown pulse kind {self.kind!r}; choose one of {', '.join(_KINDS)}")
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"pulse duration must be a positive number of seconds (got {self.duration!r})")
        object.__setattr__(self, "duration", float(self.duration))
        object.__setattr__(self, "times", np.ascontiguousarray(self.times, dtype=float))
        object.__setattr__(self, "shape", np.ascontiguousarray(self.shape, dtype=float))

    @property
    def code(self) -> int:
        return _KINDS[self.kind]

    def breakpoints(self) -> np.ndarray:
        """Times where the forcing is not smooth: the integrator never steps across them."""
        if self.kind == "triangle":
            return np.array([0.5 * self.duration, self.duration])
        if self.kind == "sampled":
            return np.unique(np.append(self.times, self.duration))
        return np.array([self.duration])

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        """shape(t) (dimensionless), vectorised."""
        t = np.asarray(t, dtype=float)
        out = np.array([pulse_shape(float(ti), self.code, self.duration, self.times, self.shape)[0]
                        for ti in t.ravel()])
        return out.reshape(t.shape)

    def to_dict(self) -> dict:
        d = {"kind": self.kind, "duration": self.duration}
        if self.kind == "sampled":
            d.update(times=self.times.tolist(), shape=self.shape.tolist())
        return d

    def key(self) -> tuple:
        return (self.kind, self.duration, tuple(self.times.tolist()), tuple(self.shape.tolist()))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Pulse) and self.key() == other.key()

    def __hash__(self) -> int:
        return hash(self.key())


def half_sine(duration: float = 5.9e-3) -> Pulse:
    """A.2.5 pulse: sin(pi t / T) for 0 <= t <= T."""
    return Pulse("half-sine", duration)


def step(duration: float = 50e-3) -> Pulse:
    """Constant acceleration for ``duration`` (A.2.2 drives the 1DOF model with a step)."""
    return Pulse("step", duration)


def triangle(duration: float = 5.9e-3) -> Pulse:
    """Symmetric triangle peaking at T/2."""
    return Pulse("triangle", duration)


def sampled(times, accel) -> Pulse:
    """A measured pulse: samples (t_i in s, a_i in any unit), linearly interpolated.

    The shape is normalised to a peak of 1, so the amplitude passed to ``simulate`` is the
    peak acceleration. The pulse ends at the last sample.
    """
    times = np.asarray(times, dtype=float)
    accel = np.asarray(accel, dtype=float)
    if times.ndim != 1 or times.shape != accel.shape or times.size < 2:
        raise ValueError("sampled pulse needs two 1-D arrays of equal length >= 2 (times, accel)")
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(accel))):
        raise ValueError("sampled pulse contains NaN or infinite values")
    if np.any(np.diff(times) <= 0) or times[0] != 0:
        # before its first sample a trace has no value: it must say a(0) itself
        raise ValueError("sampled pulse times must start at t = 0 and increase strictly")
    if times[-1] > MAX_PULSE_DURATION:
        raise ValueError(f"sampled pulse lasts {times[-1]:g} s; at most {MAX_PULSE_DURATION:g} s")
    peak = np.max(np.abs(accel))
    if peak == 0:
        raise ValueError("sampled pulse is zero everywhere")
    return Pulse("sampled", float(times[-1]), times, accel / peak)


#: pulse kinds a duration alone defines (the sampled kind comes from a file)
PULSE_SHAPES = {"half-sine": half_sine, "step": step, "triangle": triangle}

#: most samples a pulse file may hold (a typo must not load gigabytes)
MAX_PULSE_SAMPLES = 1_000_000


def read_pulse_csv(path) -> Pulse:
    """A measured pulse from a CSV file of ``t, a`` rows (t in s, a in any unit; see ``sampled``).

    A first line without numbers is a header. Raises InputError naming the file, the line and
    the value for anything that is not two finite numbers per line, times that do not start at
    >= 0 and increase, fewer than two samples, or an acceleration that is zero everywhere.
    """
    import re

    from ..errors import InputError
    from ..units import one_line, read_csv_lines, show

    where = one_line(str(path))
    rows = read_csv_lines(path, what="pulse file")

    def number(text: str) -> float | None:
        try:
            return float(text)
        except ValueError:
            return None

    if rows and all(number(c) is None for c in rows[0][1]):
        head = rows[0][1][0].strip().lower() if rows[0][1] else ""
        if re.search(r"(ms|us|µs|ns|min|\bh\b)", head.replace("t", "", 1)):
            raise InputError(f"{where}: line {rows[0][0]}: the time column {show(rows[0][1][0])} names a unit; "
                             "t must be in seconds (scale the column)")
        rows = rows[1:]  # a header line
    if len(rows) > MAX_PULSE_SAMPLES:
        raise InputError(f"{where}: {len(rows)} samples; at most {MAX_PULSE_SAMPLES}")
    times: list[float] = []
    accel: list[float] = []
    for line, row in rows:
        cells = [c.strip() for c in row]
        if len(cells) != 2:
            raise InputError(f"{where}: line {line}: expected two columns t, a (got {len(cells)})")
        values: list[float] = []
        for name, text in zip(("t", "a"), cells, strict=True):
            v = number(text)
            if v is None or not math.isfinite(v):
                raise InputError(f"{where}: line {line}: {name} = {show(text)} is not a finite number")
            values.append(v)
        if times and not values[0] > times[-1]:
            raise InputError(f"{where}: line {line}: t = {show(cells[0])} does not increase "
                             f"(the line before has t = {times[-1]:g} s)")
        times.append(values[0])
        accel.append(values[1])
    if len(times) < 2:
        raise InputError(f"{where}: a pulse file needs at least two samples (t, a); found {len(times)}")
    if times[0] != 0:
        raise InputError(f"{where}: t = {times[0]:g} s on the first line: a trace starts at t = 0 "
                         "(shift it; before its first sample it has no value)")
    if times[-1] > MAX_PULSE_DURATION:
        raise InputError(f"{where}: the trace lasts {times[-1]:g} s (t in seconds); at most {MAX_PULSE_DURATION:g} s")
    if not any(accel):
        raise InputError(f"{where}: the acceleration is zero everywhere")
    return sampled(times, accel)


def duration_from_text(name: str, text: str, error=None) -> float:
    """A pulse duration (s) from text: ms when it has no unit ("5.9"), else its unit ("0.1s");
    between MIN_PULSE_DURATION and MAX_PULSE_DURATION. Raises ``error`` (InputError) naming ``name``."""
    from ..errors import InputError
    from ..units import check_number, read_quantity

    try:
        bare = read_quantity(text).dimension is None
    except InputError:
        bare = False  # check_number says what is wrong with it
    # scaled in decimal, so 5.9 ms is the API's 5.9e-3 s to the bit (5.9 * 1e-3 is one ulp off)
    return check_number(name, f"{text.strip()}ms" if bare else text, lo=MIN_PULSE_DURATION,
                        hi=MAX_PULSE_DURATION, dimension="time", error=error or InputError)


def pulse_from_text(text: str, *, name: str = "pulse", default_duration: float = 5.9e-3, base=None) -> Pulse:
    """A pulse from its text form: ``KIND[:DURATION]`` (half-sine:2.2ms, step, triangle:8; a
    bare number is in ms) or a CSV file of ``t, a`` samples (relative to ``base``).

    Raises InputError naming ``name`` and the value.
    """
    from pathlib import Path

    from ..errors import InputError
    from ..units import show

    if not isinstance(text, str):
        raise InputError(f"{name} = {show(text)} is not a pulse")
    text = text.strip()
    kind, sep, own = text.partition(":")
    if kind in PULSE_SHAPES:
        if not sep:
            return PULSE_SHAPES[kind](default_duration)
        return PULSE_SHAPES[kind](duration_from_text(f"{name} duration", own))
    path = Path(text) if base is None or Path(text).is_absolute() else Path(base) / text
    if text.lower().endswith(".csv") or path.is_file():
        return read_pulse_csv(path)
    raise InputError(f"{name} = {show(text)} is not a pulse: give {', '.join(PULSE_SHAPES)} "
                     "(optionally :DURATION, e.g. half-sine:2.2ms) or a CSV file of t, a samples")

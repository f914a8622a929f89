"""The sensor's datasheet curve: latching threshold against pulse duration.

A shock sensor is specified by the acceleration it latches at for each pulse length. Short
pulses (well under the sensor period 1/f_n) only deliver an impulse, so the threshold
climbs; long ones are felt quasi-statically, so the "full" threshold settles on the
quasi-static one (``quasi_static_threshold``). The first-stop rule (A.2.5) follows the full
one only while the mass' first stop comes after the drive has fallen.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .design import LumpedParameters, SensorDesign
from .dynamics.simulate import CRITERIA
from .pulses import PULSE_SHAPES
from .threshold import latch_threshold, quasi_static_threshold

__all__ = ["CurvePoint", "ThresholdCurve", "threshold_curve", "duration_grid", "DEFAULT_DURATIONS"]


def duration_grid(shortest: float = 0.1e-3, longest: float = 50e-3, points: int = 25) -> np.ndarray:
    """Log-spaced pulse durations (s), ``points`` of them from ``shortest`` to ``longest``."""
    if not (0 < shortest < longest and points >= 2):
        raise ValueError(f"a duration grid needs 0 < shortest < longest and >= 2 points "
                         f"(got {shortest!r}, {longest!r}, {points!r})")
    return np.geomspace(shortest, longest, points)


#: 0.1 ms to 50 ms, 25 points: from far below to ~20 periods above a 2-3 ms sensor period
DEFAULT_DURATIONS = tuple(duration_grid())


@dataclass(frozen=True)
class CurvePoint:
    """One threshold of the curve (SI, thresholds in g)."""

    duration_s: float
    criterion: str
    threshold_g: float  # inf when it does not latch up to max_g
    latches: bool
    simulations: int
    seconds: float


@dataclass(frozen=True)
class ThresholdCurve:
    """Threshold against duration, per criterion, with the two scales that explain it."""

    mu: float
    pulse_kind: str
    points: tuple[CurvePoint, ...]
    quasi_static_g: float  # slow-pulse limit (g)
    period_s: float  # sensor period 1/f_n (s)

    def frame(self):
        """The points as a DataFrame (one row per duration and criterion)."""
        import pandas as pd

        return pd.DataFrame([p.__dict__ for p in self.points])


def threshold_curve(design: SensorDesign | LumpedParameters, mu: float = 0.3, *,
                    durations=DEFAULT_DURATIONS, criteria=("full", "first-stop"), kind: str = "half-sine",
                    max_g: float = 1000.0, progress: Callable[[CurvePoint], None] | None = None) -> ThresholdCurve:
    """Thresholds at each pulse duration (s) under each criterion.

    Every search starts where ``latch_threshold`` starts by default (the single-factor 1DOF
    threshold, capped at the quasi-static one under "full"): on a 25-point grid the curve
    moves by up to 40 % between neighbours, too far for the previous threshold to be the
    better start. ``progress`` is called with every point as it is found.
    """
    if isinstance(criteria, str):
        criteria = (criteria,)
    durations = sorted({float(d) for d in durations})
    if not durations or not criteria:
        raise ValueError("a threshold curve needs at least one duration and one criterion")
    if kind not in PULSE_SHAPES:
        raise ValueError(f"unknown pulse kind {kind!r}; choose one of {', '.join(PULSE_SHAPES)}")
    for c in criteria:
        if c not in CRITERIA:
            raise ValueError(f"unknown criterion {c!r}; choose one of {', '.join(CRITERIA)}")
    lp = design if isinstance(design, LumpedParameters) else design.lumped()
    points = []
    for criterion in criteria:
        for duration in durations:
            start = time.perf_counter()
            r = latch_threshold(design, mu, pulse=PULSE_SHAPES[kind](duration), criterion=criterion, max_g=max_g)
            point = CurvePoint(duration, criterion, r.threshold_g, r.latches, r.simulations,
                               time.perf_counter() - start)
            points.append(point)
            if progress is not None:
                progress(point)
    qs = quasi_static_threshold(lp, mu)
    return ThresholdCurve(mu, kind, tuple(points), qs if math.isfinite(qs) else math.inf, 1.0 / lp.natural_frequency)

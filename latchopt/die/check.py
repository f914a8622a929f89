"""The die from its levels: the die-level front, the chosen die, and its check on a die's scatter.

Each level of a ladder is searched alone (:func:`latchopt.die.spec.level_specs`: NSGA-II on
the bin loss 1 - Y and the footprint, over one sensor's scatter). The die is assembled from
their archives without a second optimiser:

* **The die-level front** of (worst bin loss, total footprint) is exact over the designs the
  searches evaluated: for a bound p on the worst loss, the smallest die takes in each level
  the smallest design whose loss is <= p, so sweeping p over every loss found gives every
  non-dominated die (:func:`die_front`).
* **The chosen die** is the smallest with a worst loss <= ``max_bin_probability``, or, when
  none is, the die of least worst loss.
* **Its check** (:func:`check_level`, :func:`die_probabilities`) recomputes each level:

  - the nominal threshold T(b0, mu_mid), exact;
  - the *band at the expected bias*: min and max of T over the sensor-to-sensor scatter of
    a die at b0, i.e. b0 +- 2 within_die_sigma x mu in {mu_low, mu_high}: four exact
    thresholds (T is monotone in b and mu, so the corners bound it);
  - the wafer band: the same over b0 +- 2 sensor_sigma, from the response surface;
  - the bin probability over the die's scatter, the die bias shared by all the sensors:
    Sobol samples of (b_die, b_within per sensor, mu per sensor) through a response surface
    per level (T at 7 bias quantiles x 3 mu, :func:`latchopt.fab.robust.threshold_grid`,
    bicubic in b and quadratic in mu as in ``latch_yield_surface``). It gives each level's
    probability, the probability that every sensor of a die lands in its bin, and the same
    with one part of the scatter alone (die bias, within-die bias, friction, and the die's
    misalignment when it has one): the part that drives the bin error.

* **The die's misalignment** (``scatter.angle_sigma``): a die at theta to the shock's axis
  has each threshold T(b, mu) / cos(theta) x q(theta), q the off-axis departure of
  :mod:`latchopt.model.off_axis` (the transverse travel's second-order effect; 1 on the axis).
  The cosine is exact; q is found at b0 and mu_mid on the 1dof-single model under "full" at
  ANGLE_NODES angles from 0 to ANGLE_SIGMAS x angle_sigma (a monotone PCHIP between them, its
  last value beyond) and applied at every (b, mu): its dependence on them, and the 1DOF model
  behind it, are neglected: q - 1 is itself small (6e-4 at 8 degrees and 5e-3 at 20 degrees
  for the worst level of the archived ladders, docs/ladder.md), and its variation over the
  bias and mu smaller still.
* **Two axes** (``axes = ["x", "y"]``): each level's sensor twice, the copy rotated by 90 deg;
  every copy has its own within-die bias and friction and sees the die's theta to its axis.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from ..errors import RunError
from ..model.design import SensorDesign
from ..model.pulses import Pulse
from ..model.threshold import latch_threshold
from .spec import LADDER_VARIABLES, LadderSpec, Level

__all__ = ["LevelCheck", "DieCheck", "level_candidates", "die_front", "sensor_band", "check_level",
           "die_probabilities", "angle_departure", "assemble", "DIE_SAMPLES", "SCATTER_PARTS", "BAND_SIGMAS",
           "ANGLE_SIGMAS", "ANGLE_NODES"]

#: Sobol samples of the die-level Monte Carlo (a power of two; each costs one spline evaluation per level)
DIE_SAMPLES = 2**14
#: the bands are +- this many standard deviations of the bias (~95 %)
BAND_SIGMAS = 2.0
#: the parts of the scatter, each alone with the others at their nominal values
SCATTER_PARTS = ("die_bias", "within_die_bias", "friction", "angle")
#: the misalignment grid reaches this many sigma (P(|theta| beyond) = 6e-5) ...
ANGLE_SIGMAS = 4.0
#: ... in this many angles from 0
ANGLE_NODES = 9
_LOSS, _FOOTPRINT = "yield_loss", "footprint_mm2"


def _pulse(spec: LadderSpec) -> Pulse:
    return Pulse(spec.pulse_kind, spec.pulse_duration)


def _design(spec: LadderSpec, row) -> SensorDesign:
    base = SensorDesign.named("design2").with_material(spec.material)
    return base.replace(**{v: float(row[v]) for v in LADDER_VARIABLES}, etch_bias=spec.scatter.bias_mean)


def level_candidates(run_dir: str | Path) -> pd.DataFrame:
    """The level's non-dominated designs in (bin loss, footprint), from its evaluations table:
    every latching design its search evaluated, the last evaluation of a repeated one kept."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    from ..archive.rundir import RunDirectory
    from ..optimize.runner import evaluations_frame

    rd = RunDirectory(Path(run_dir))
    # the journal is the truth: the table is rebuilt from it, whatever the parquet holds
    rows = rd.journal.read().rows if rd.journal.is_file() else []
    if not rows:
        raise RunError(f"{run_dir} holds no evaluations (no journal rows): run the level's search first")
    ev = evaluations_frame(rows)
    missing = [c for c in ("latches", "feasible", _LOSS, _FOOTPRINT, *LADDER_VARIABLES) if c not in ev.columns]
    if missing:
        raise RunError(f"{run_dir}: its evaluations have no {', '.join(missing)}: not a level of a ladder "
                       "(objectives yield and footprint over Lf, Wf, Hm, wl, ll)")
    finite = np.isfinite(ev[_LOSS].astype(float)) & np.isfinite(ev[_FOOTPRINT].astype(float))
    ok = ev[ev["latches"].astype(bool) & ev["feasible"].astype(bool) & finite].drop_duplicates(
        list(LADDER_VARIABLES), keep="last")
    if ok.empty:
        raise RunError(f"{run_dir}: no design of this level latches with a finite bin loss and footprint yet; "
                       "extend its search with --generations N")
    f = ok[[_LOSS, _FOOTPRINT]].to_numpy(dtype=float)
    front = NonDominatedSorting().do(f, only_non_dominated_front=True)
    return ok.iloc[np.sort(front)].sort_values(_LOSS).reset_index(drop=True)


def die_front(candidates: list[pd.DataFrame]) -> pd.DataFrame:
    """Every non-dominated die in (worst bin loss, total footprint): columns ``worst_loss``,
    ``footprint_mm2`` and ``pick`` (a tuple, the row of each level's candidates)."""
    rows = []
    for p in sorted({float(x) for c in candidates for x in c[_LOSS]}):
        pick = []
        for c in candidates:
            allowed = c[c[_LOSS] <= p]
            if allowed.empty:
                break
            # the smallest, and of equally small ones the least loss (else a dominated die)
            pick.append(int(allowed.sort_values([_FOOTPRINT, _LOSS], kind="stable").index[0]))
        else:
            worst = max(float(c.loc[i, _LOSS]) for c, i in zip(candidates, pick, strict=True))
            total = sum(float(c.loc[i, _FOOTPRINT]) for c, i in zip(candidates, pick, strict=True))
            rows.append((worst, total, tuple(pick)))
    front = pd.DataFrame(rows, columns=["worst_loss", "footprint_mm2", "pick"])
    w, a = front["worst_loss"].to_numpy(), front["footprint_mm2"].to_numpy()
    keep = [i for i in range(len(front))  # a larger bound that buys no footprint is dominated
            if not ((w <= w[i]) & (a <= a[i]) & ((w < w[i]) | (a < a[i]))).any()]
    return front.loc[keep].drop_duplicates("pick").reset_index(drop=True)


def sensor_band(spec: LadderSpec, design: SensorDesign, *, xtol_g: float = 0.01) -> tuple[float, float]:
    """(min, max) threshold (g) of ``design`` over a die at the expected bias b0: b0 +- 2
    within_die_sigma x mu in {mu_low, mu_high}; four exact thresholds ("matched" under "full")."""
    s = spec.scatter
    method = "matched" if spec.criterion == "full" else "margin"
    ts = []
    for b in (s.bias_mean - BAND_SIGMAS * s.within_sigma, s.bias_mean + BAND_SIGMAS * s.within_sigma):
        device = design.replace(etch_bias=max(b, 0.0))
        for mu in (s.mu_low, s.mu_high):
            r = latch_threshold(device, mu, pulse=_pulse(spec), criterion=spec.criterion, xtol_g=xtol_g,
                                method=method)
            ts.append(r.threshold_g if r.latches else math.inf)
    return min(ts), max(ts)


@dataclass(frozen=True)
class LevelCheck:
    """One sensor of the checked die (g, m, mm^2; probabilities in [0, 1])."""

    level_g: float
    bin_low_g: float
    bin_high_g: float
    Lf: float
    Wf: float
    Hm: float
    wl: float
    ll: float
    footprint_mm2: float
    nominal_g: float  # T(b0, mu_mid)
    band_low_g: float  # over a die at b0 (within-die bias and friction)
    band_high_g: float
    wafer_band_low_g: float  # over b0 +- 2 sensor_sigma and the friction range (response surface)
    wafer_band_high_g: float
    bin_probability: float  # P(T outside the bin) over the die's scatter
    bin_probability_error: float  # its stated error (die_probabilities)
    search_bin_loss: float  # the level search's estimate (one sensor's scatter, its own surface)
    search_bin_loss_error: float


@dataclass(frozen=True)
class DieCheck:
    """The chosen die, checked; the die-level front it was chosen from."""

    spec: LadderSpec
    levels: tuple[LevelCheck, ...]
    front: pd.DataFrame
    chosen: int  # the row of ``front``
    all_in_bins: float  # P(every sensor of a die in its bin)
    parts: dict[str, dict[str, float]]  # part -> {"worst_bin_probability", "threshold_sigma_pct"}
    samples: int
    moved: tuple[str, ...] = ()  # previous outputs that differed, kept under these names

    @property
    def footprint_mm2(self) -> float:
        """Every sensor's footprint: each level once per axis."""
        return len(self.spec.axes) * sum(c.footprint_mm2 for c in self.levels)

    @property
    def driver(self) -> str:
        """The part of the scatter that alone gives the largest worst bin probability (ties: the
        largest threshold spread)."""
        return max(self.parts, key=lambda k: (self.parts[k]["worst_bin_probability"],
                                              self.parts[k]["threshold_sigma_pct"]))

    def table(self) -> pd.DataFrame:
        return pd.DataFrame([asdict(c) for c in self.levels])

    def to_dict(self) -> dict:
        s = self.spec
        return {"name": s.name, "levels_g": [c.level_g for c in self.levels], "guard": s.guard,
                "max_bin_probability": s.max_bin_probability, "criterion": s.criterion, "material": s.material,
                **({"axes": list(s.axes)} if s.axes != ("x",) else {}),
                "pulse": {"kind": s.pulse_kind, "duration_s": s.pulse_duration}, "scatter": _scatter_dict(s),
                "levels": [asdict(c) for c in self.levels], "footprint_mm2": self.footprint_mm2,
                "all_in_bins": self.all_in_bins, "worst_bin_probability": max(c.bin_probability for c in self.levels),
                "parts": self.parts, "driver": self.driver, "samples": self.samples,
                "front": [{"worst_loss": r.worst_loss, "footprint_mm2": r.footprint_mm2, "pick": list(r.pick)}
                          for r in self.front.itertuples()], "chosen": self.chosen}

    def summary_lines(self) -> list[str]:
        s = self.spec.scatter
        axes = f" on {len(self.spec.axes)} axes (each level also rotated by 90 deg)" if len(self.spec.axes) > 1 else ""
        tilt = (f"; the die misaligned to the shock by sigma {math.degrees(s.angle_sigma):g} deg" if s.angle_sigma
                else "")
        out = [f"\n[{self.spec.name}] {self.spec.sensors} sensors{axes}, {self.footprint_mm2:.3f} mm^2 together "
               f"(die {self.chosen + 1} of a {len(self.front)}-die front); bias {s.bias_mean * 1e6:g} um "
               f"+- {s.die_sigma * 1e6:g} um die to die, +- {s.within_sigma * 1e6:g} um within a die; "
               f"mu {s.mu_low:g}-{s.mu_high:g}{tilt}",
               "  level    bin (g)          nominal  band at b0 (g)    wafer band (g)     P(out)              mm^2"]
        for c in self.levels:
            out.append(f"  {c.level_g:5g} g  [{c.bin_low_g:6.4g}, {c.bin_high_g:6.4g}]  {c.nominal_g:7.2f}  "
                       f"[{c.band_low_g:6.2f}, {c.band_high_g:6.2f}]  [{c.wafer_band_low_g:6.2f}, "
                       f"{c.wafer_band_high_g:6.2f}]  {c.bin_probability:8.2e} +- {c.bin_probability_error:.1e}  "
                       f"{c.footprint_mm2:6.3f}")
        out.append(f"  every sensor in its bin: {self.all_in_bins:.4f} of dies ({self.samples} Sobol dies)")
        limit = self.spec.max_bin_probability
        chosen_loss = float(self.front.loc[self.chosen, "worst_loss"])
        if chosen_loss > limit:
            out.append(f"  WARNING: no die of the front has a worst search loss <= max_bin_probability = {limit:g}: "
                       f"this is the die of least worst loss ({chosen_loss:.3g}); extend the searches")
        over = [f"{c.level_g:g} g ({c.bin_probability:.3g} +- {c.bin_probability_error:.1g})" for c in self.levels
                if c.bin_probability > limit]
        if over:
            out.append(f"  note: the die was chosen on the searches' 1 - Y; its check on the die's scatter puts "
                       f"{', '.join(over)} above max_bin_probability = {limit:g}")
        unreached = [f"{c.level_g:g} g" for c in self.levels if c.bin_probability >= 0.5]
        if unreached:
            out.append(f"  WARNING: {', '.join(unreached)}: most sensors fall outside the bin; the level's box may "
                       "not reach it (give it a box of its own, [levels.<L>]) or its search needs more generations")
        out.append("  each part alone: " + "; ".join(
            f"{k.replace('_', ' ')} worst P(out) {v['worst_bin_probability']:.2e}, "
            f"sigma_T {v['threshold_sigma_pct']:.2f} %" for k, v in self.parts.items())
            + f"  -> the {self.driver.replace('_', ' ')} drives the bin error")
        folder = self.spec.path.parent
        out.append(f"  written: {', '.join(str(folder / n) for n in OUTPUTS)}")
        if self.moved:
            out.append(f"  the previous outputs differed and are kept as {', '.join(self.moved)}")
        return out


def _scatter_dict(spec: LadderSpec) -> dict:
    """The scatter as written; no misalignment key for a die without one (the outputs of a
    ladder made before it existed stay byte for byte)."""
    out = asdict(spec.scatter)
    if not out["angle_sigma"]:
        del out["angle_sigma"]
    return out


def angle_departure(spec: LadderSpec, design: SensorDesign, *, xtol_g: float = 0.01):
    """q(|theta|) = T(theta) cos(theta) / T(0) of ``design`` at b0 and mu_mid (a scipy
    PchipInterpolator over ANGLE_NODES angles from 0 to ANGLE_SIGMAS x angle_sigma, held at its
    last value beyond), or None for a die without a misalignment. An angle at which the sensor
    does not latch, or its near latch self-locks, makes q infinite from there on."""
    from scipy.interpolate import PchipInterpolator

    from ..errors import IntegrationError
    from ..model.off_axis import threshold_at_angle

    sigma = spec.scatter.angle_sigma
    if not sigma:
        return None
    angles = np.linspace(0.0, ANGLE_SIGMAS * sigma, ANGLE_NODES)
    q = np.ones(ANGLE_NODES)
    axial = None
    for k, a in enumerate(angles[1:], start=1):
        try:
            r = threshold_at_angle(design, float(a), spec.scatter.mu_mid, pulse=_pulse(spec), xtol_g=xtol_g,
                                   max_g=max(1000.0, 4.0 * spec.levels[-1].high_g), axial_g=axial)
        except IntegrationError:
            q[k:] = math.inf
            break
        axial = r.axial_g
        if not (math.isfinite(r.threshold_g) and math.isfinite(axial)):
            q[k:] = math.inf
            break
        q[k] = r.threshold_g * math.cos(a) / axial
    finite = int(np.isfinite(q).sum())
    if finite < 2:
        return lambda theta: np.where(np.abs(theta) > 0, math.inf, 1.0)
    spline = PchipInterpolator(angles[:finite], q[:finite], extrapolate=False)
    end, last = angles[finite - 1], q[finite - 1] if finite == ANGLE_NODES else math.inf

    def departure(theta):
        t = np.abs(np.asarray(theta, dtype=float))
        return np.where(t <= end, spline(np.minimum(t, end)), last)

    return departure


def _surface(spec: LadderSpec, design: SensorDesign, xtol_g: float):
    """The response surface T(b, mu) (a scipy RectBivariateSpline) of ``design`` over one
    sensor's bias distribution and the friction range, and a coarser one through every other
    bias node (its difference from the first is the stated interpolation error, as in
    ``latch_yield_surface``); (None, None) when a node is not built or does not latch."""
    from scipy.stats import norm

    from ..fab.robust import SURFACE_BIAS_QUANTILES, SURFACE_MU_FRACTIONS, threshold_surface

    s = spec.scatter
    biases = np.maximum(s.bias_mean + s.sensor_sigma * norm.ppf(SURFACE_BIAS_QUANTILES), 0.0)
    mus = np.array([s.mu_low + f * (s.mu_high - s.mu_low) for f in SURFACE_MU_FRACTIONS])
    found = threshold_surface(design, biases, mus, pulse=_pulse(spec), criterion=spec.criterion, xtol_g=xtol_g)
    return (None, None) if found is None else found[:2]


def die_probabilities(spec: LadderSpec, designs: list[SensorDesign], surfaces: list, coarse: list | None = None, *,
                      departures: list | None = None, samples: int = DIE_SAMPLES, seed: int | None = None,
                      xtol_g: float = 0.01) -> tuple[np.ndarray, np.ndarray, float, dict]:
    """Per level P(T outside its bin) and its stated error, P(every sensor of a die in its bin),
    and per part of the scatter alone its worst P(out) and the largest relative threshold
    sigma (%).

    The error of a level is that of ``latch_yield_surface``: the probability of the dies
    whose classification the surface cannot vouch for (T within |fine - coarse| + xtol_g of a
    bin edge; zero without ``coarse``), plus the QMC error 1/sqrt(samples).

    Each Sobol point is a die: one bias offset shared by its sensors, one within-die offset and
    one mu per sensor (every level once per axis of ``spec.axes``), and with
    ``scatter.angle_sigma`` one misalignment theta shared by them all, each threshold then
    T(b, mu) q(theta) / cos(theta) (``departures[i]`` is q of level i, :func:`angle_departure`;
    None: q = 1). A bias that leaves no line (b >= the narrowest drawn width less 1 nm) is a
    sensor out of its bin. ``surfaces[i]`` is T_i(b, mu) (a spline) or None (the level's design
    does not latch over its scatter: always out). A level's probability and stated error are
    the mean over its copies.
    """
    from scipy.stats import norm, qmc

    s = spec.scatter
    n_levels, n_axes = len(designs), len(spec.axes)
    n = n_levels * n_axes  # sensor a * n_levels + i is level i on axis a
    tilted = s.angle_sigma > 0
    u = qmc.Sobol(d=1 + 2 * n + tilted, scramble=True, seed=spec.seed if seed is None else seed).random_base2(
        int(samples).bit_length() - 1)
    die = s.die_sigma * norm.ppf(u[:, 0])
    within = s.within_sigma * norm.ppf(u[:, 1:1 + n])
    mu = s.mu_low + u[:, 1 + n:1 + 2 * n] * (s.mu_high - s.mu_low)
    theta = s.angle_sigma * norm.ppf(u[:, -1]) if tilted else np.zeros(u.shape[0])
    if departures is None:
        departures = [None] * n_levels

    doubt = np.zeros(n)

    def outside(die_b, within_b, mus, tilt, record=False):
        out = np.empty((u.shape[0], n), dtype=bool)
        sig = np.zeros(n)
        tilt_factor = [1.0 / np.cos(tilt) * (1.0 if q is None else q(tilt)) for q in departures] if tilted else None
        for j in range(n):
            i = j % n_levels
            lv, d, f = spec.levels[i], designs[i], surfaces[i]
            b = s.bias_mean + die_b + within_b[:, j]
            built = (b >= 0) & (b <= min(d.Wf, d.wl) - 1e-9)
            if f is None:
                out[:, j] = True
                sig[j] = math.inf
                continue
            t = f(np.clip(b, 0.0, None), mus[:, j], grid=False)
            if tilt_factor is not None:
                t = t * tilt_factor[i]
            out[:, j] = ~built | (t < lv.low_g) | (t > lv.high_g)
            if record and coarse is not None and coarse[i] is not None:
                t_c = coarse[i](np.clip(b, 0.0, None), mus[:, j], grid=False)
                d_t = np.abs(t - (t_c if tilt_factor is None else t_c * tilt_factor[i])) + xtol_g
                near = (np.abs(t - lv.low_g) <= d_t) | (np.abs(t - lv.high_g) <= d_t)
                doubt[j] = float((built & near).mean())
            kept = t[built]
            sig[j] = 100.0 * float(np.std(kept)) / lv.level_g if kept.size and np.isfinite(kept).all() else math.inf
        return out, sig

    def per_level(x: np.ndarray) -> np.ndarray:
        return x.reshape(n_axes, n_levels).mean(axis=0)

    full, _ = outside(die, within, mu, theta, record=True)
    zero_b, zero_w, mid, level = np.zeros(u.shape[0]), np.zeros_like(within), np.full_like(mu, s.mu_mid), np.zeros(
        u.shape[0])
    parts = {}
    runs = [("die_bias", (die, zero_w, mid, level)), ("within_die_bias", (zero_b, within, mid, level)),
            ("friction", (zero_b, zero_w, mu, level))]
    if tilted:
        runs.append(("angle", (zero_b, zero_w, mid, theta)))
    for part, args in runs:
        o, sig = outside(*args)
        parts[part] = {"worst_bin_probability": float(o.mean(axis=0).max()), "threshold_sigma_pct": float(sig.max())}
    return (per_level(full.mean(axis=0)), per_level(doubt) + 1.0 / math.sqrt(u.shape[0]),
            float((~full).all(axis=1).mean()), parts)


def check_level(spec: LadderSpec, level: Level, row, *, xtol_g: float = 0.01):
    """The exact nominal threshold and band, the response surface and the wafer band of one
    level's chosen design (a row of its candidates)."""
    d = _design(spec, row)
    s = spec.scatter
    method = "matched" if spec.criterion == "full" else "margin"
    nominal = latch_threshold(d, s.mu_mid, pulse=_pulse(spec), criterion=spec.criterion, xtol_g=xtol_g,
                              method=method)
    band = sensor_band(spec, d, xtol_g=xtol_g)
    surface, coarse = _surface(spec, d, xtol_g)
    if surface is None:
        wafer = (math.nan, math.nan)
    else:
        b = np.array([s.bias_mean - BAND_SIGMAS * s.sensor_sigma, s.bias_mean + BAND_SIGMAS * s.sensor_sigma])
        corners = [float(surface(max(x, 0.0), m)[0, 0]) for x in b for m in (s.mu_low, s.mu_high)]
        wafer = (min(corners), max(corners))
    return d, nominal.threshold_g if nominal.latches else math.inf, band, wafer, (surface, coarse)


def assemble(spec: LadderSpec, run_dirs: list[Path], *, progress: Callable[[str], None] = lambda s: None,
             write: bool = True) -> DieCheck:
    """The die-level front from the levels' archives, the chosen die checked, and (``write``)
    ``ladder.csv``, ``ladder.json``, ``bands.png`` and ``front.png`` beside the spec."""
    candidates = [level_candidates(d) for d in run_dirs]
    front = die_front(candidates)
    if front.empty:
        raise RunError(f"{spec.name}: no die has a latching design at every level yet; extend the searches")
    front["footprint_mm2"] *= len(spec.axes)  # a die on two axes carries every level twice
    within = front[front["worst_loss"] <= spec.max_bin_probability]
    chosen = int(within["footprint_mm2"].idxmin()) if not within.empty else int(front["worst_loss"].idxmin())
    pick = front.loc[chosen, "pick"]
    designs, surfaces, coarse, rows, departures = [], [], [], [], []
    for k, (level, c, i) in enumerate(zip(spec.levels, candidates, pick, strict=True)):
        progress(f"checking level {k + 1}/{len(spec.levels)} ({level.level_g:g} g): thresholds of its design")
        row = c.loc[i]
        xtol = float(row.get("xtol_g", 0.01))
        d, nominal, band, wafer, (fine, rough) = check_level(spec, level, row, xtol_g=xtol)
        designs.append(d)
        surfaces.append(fine)
        coarse.append(rough)
        rows.append((level, row, nominal, band, wafer))
        if spec.scatter.angle_sigma:
            progress(f"checking level {k + 1}/{len(spec.levels)} ({level.level_g:g} g): {ANGLE_NODES - 1} "
                     "thresholds off the axis")
            departures.append(angle_departure(spec, d, xtol_g=xtol))
    progress(f"the die's scatter: {DIE_SAMPLES} Sobol dies")
    p_out, p_err, all_in, parts = die_probabilities(spec, designs, surfaces, coarse,
                                                    departures=departures or None)
    checks = tuple(
        LevelCheck(level_g=level.level_g, bin_low_g=level.low_g, bin_high_g=level.high_g,
                   **{v: float(row[v]) for v in LADDER_VARIABLES}, footprint_mm2=float(row[_FOOTPRINT]),
                   nominal_g=nominal, band_low_g=band[0], band_high_g=band[1], wafer_band_low_g=wafer[0],
                   wafer_band_high_g=wafer[1], bin_probability=float(p), bin_probability_error=float(e),
                   search_bin_loss=float(row[_LOSS]), search_bin_loss_error=float(row.get("yield_stderr", math.nan)))
        for (level, row, nominal, band, wafer), p, e in zip(rows, p_out, p_err, strict=True))
    result = DieCheck(spec, checks, front, chosen, all_in, parts, DIE_SAMPLES)
    if write:
        result = dataclasses.replace(result, moved=tuple(p.name for p in _write(result)))
    return result


#: the die's outputs beside its spec
OUTPUTS = ("ladder.csv", "ladder.json", "bands.png", "front.png")


def write_mask(result: DieCheck, path: Path) -> tuple[Path, Path | None, list[str]]:
    """The checked die as a GDSII mask (:mod:`latchopt.mask`): each level's sensor drawn with the
    per-edge pre-compensation b0 / 2 (so its lines are drawn at the widths the searches varied,
    and etch to the as-built ones the model simulated), placed side by side, the second axis'
    copies turned by 90 degrees. The design-rule check must pass (a :class:`~latchopt.mask.export.
    DRCError` otherwise, nothing written). An existing file at ``path`` is first set aside.
    Returns the path, where the old file went (or None) and the cell names."""
    from ..archive.atomic import set_aside_file
    from ..mask.export import export
    from ..mask.geometry import draw_sensor

    spec = result.spec
    drawings = {f"L{c.level_g:g}g".replace(".", "p"):
                draw_sensor(_design(spec, {v: getattr(c, v) for v in LADDER_VARIABLES}), spec.scatter.bias_mean / 2)
                for c in result.levels}
    rotated = {f"{name}_Y": name for name in drawings} if "y" in spec.axes else {}
    stamp = pd.Timestamp.now(tz="UTC").strftime("%Y%m%d-%H%M%S")
    tmp = path.with_name(f".{path.name}.new")
    export(drawings, tmp, rotated=rotated)  # DRC first: a violation writes nothing
    old = set_aside_file(path, stamp) if path.exists() else None
    tmp.replace(path)
    return path, old, [*drawings, *rotated]
_LOCK_TRIES, _LOCK_WAIT = 300, 0.2  # s: how long a write waits for another process's


def _write(result: DieCheck) -> list[Path]:
    """Write the outputs; an output that would change is first moved aside (``<name>.old-<UTC
    time><ext>``), never overwritten. Returns what was moved aside."""
    import io
    import json

    from ..archive.atomic import atomic_write_bytes, set_aside_file
    from ..units import json_ready
    from .plots import plot_bands, plot_die_front

    folder = result.spec.path.parent
    doc = json.dumps(json_ready(result.to_dict()), indent=2, default=float, allow_nan=False)
    data = {"ladder.csv": result.table().to_csv(index=False, float_format="%.10g").encode(),
            "ladder.json": (doc + "\n").encode()}
    for name, plot in (("bands.png", plot_bands), ("front.png", plot_die_front)):
        png = io.BytesIO()
        plot(result, png)
        data[name] = png.getvalue()
    from ..archive.rundir import RunDirectory

    moved: list[Path] = []
    stamp = pd.Timestamp.now(tz="UTC").strftime("%Y%m%d-%H%M%S")
    folder_lock = RunDirectory(folder)  # two assembles of one folder take turns: neither loses the other's outputs
    for attempt in range(_LOCK_TRIES):
        try:
            folder_lock.acquire()
            break
        except RunError as exc:  # another process writes its outputs here (a second or so): wait for it
            if attempt == _LOCK_TRIES - 1:
                raise RunError(f"{result.spec.name}: another process has been writing the outputs in {folder} for "
                               f"{_LOCK_TRIES * _LOCK_WAIT:g} s ({exc})") from None
            time.sleep(_LOCK_WAIT)
    try:
        for name in OUTPUTS:
            path = folder / name
            if path.is_file() and path.read_bytes() != data[name]:
                moved.append(set_aside_file(path, stamp))
            if not path.exists():
                atomic_write_bytes(path, data[name])
    finally:
        folder_lock.release()
    return moved

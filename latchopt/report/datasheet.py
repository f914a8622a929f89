"""A sensor's datasheet: what a designer checks before a design goes to the fab.

For one design (the as-built design when an etch bias is fixed), under the target's pulse and
latch criterion:

* the threshold T at each friction coefficient (the window is checked at the first);
* the band of T over the etch bias: the given bias +- :data:`BAND_HALF_WIDTH` (0.5 um), or
  :data:`DEFAULT_BAND` (0.5-1.5 um, around the ~1 um that the Section 5.1 shock tests fit)
  when no bias is given; at each friction coefficient;
* T against the pulse duration, :data:`DURATIONS` (0.5-20 ms) with the target's pulse shape
  (:func:`latchopt.model.curve.threshold_curve`), with the quasi-static limit it tends to;
* the footprint (Section 6.3);
* the latch column check (the latched preload over the Euler load of the latch as a fixed-free
  column, :func:`latchopt.actuators.reset.reset_requirement`) and the reset check of each
  thesis actuator (:func:`latchopt.actuators.reset.reset_check`), at the largest mu.

Every threshold is a :func:`latchopt.model.threshold.latch_threshold` search, so a datasheet
value is what ``python -m latchopt threshold`` prints for the same design, pulse and mu.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Callable

from ..errors import IntegrationError
from ..model.curve import threshold_curve
from ..model.design import SensorDesign
from ..model.pulses import PULSE_SHAPES, Pulse
from ..model.threshold import latch_threshold
from ..optimize.specs import SPREAD_HALF_RANGE

__all__ = ["Target", "DURATIONS", "DEFAULT_BAND", "BAND_HALF_WIDTH", "band_biases", "datasheet", "plot_datasheet"]

#: pulse durations (s) of the T(duration) curve: the range of shock specifications a datasheet
#: quotes (drop tests ~0.5 ms, transport shocks tens of ms), a 1-1.5-2-3-5-7 series (the curve
#: dips below the quasi-static limit near the sensor's half period and rises to it beyond)
DURATIONS = (0.5e-3, 0.7e-3, 1e-3, 1.5e-3, 2e-3, 3e-3, 5e-3, 7e-3, 10e-3, 15e-3, 20e-3)
#: the etch biases (m) of the band without a given bias: Section 5.1 fits ~1 um
DEFAULT_BAND = (0.5e-6, 1.0e-6, 1.5e-6)
#: half-width (m) of the band around a given bias: threshold_spread's default band
BAND_HALF_WIDTH = SPREAD_HALF_RANGE


@dataclass(frozen=True)
class Target:
    """What the sensor must do: latch at ``threshold_g`` +- ``tolerance_g`` (g) under ``pulse``
    at ``mu[0]``; ``bias`` (m) the expected etch bias (None: as drawn)."""

    threshold_g: float
    tolerance_g: float
    pulse: Pulse
    mu: tuple[float, ...]
    criterion: str
    bias: float | None = None
    xtol_g: float = 0.01
    max_g: float = 1000.0
    band: float = BAND_HALF_WIDTH  # m: half-width of the band around ``bias``


def band_biases(bias: float | None, half: float = BAND_HALF_WIDTH) -> tuple[float, ...]:
    """The etch biases (m) of the band: ``bias`` +- ``half`` (not below 0), or 0.5/1.0/1.5 um."""
    if bias is None:
        return DEFAULT_BAND
    return tuple(sorted({max(bias - half, 0.0), bias, bias + half}))


#: the forward shock of the datasheet's latch checks, as a multiple of the threshold (the
#: [survival] shock_factor default)
SURVIVAL_SHOCK_FACTOR = 1.2


def datasheet(design: SensorDesign, target: Target, progress: Callable[[str], None] | None = None) -> dict:
    """The datasheet of ``design`` against ``target`` as a JSON-ready dict (SI, g, mm^2)."""
    from ..actuators.reset import ACTUATORS, reset_check, reset_requirement

    jobs: list[tuple[str, SensorDesign, float, Pulse]] = []
    for mu in target.mu:
        jobs.append(("nominal", design, mu, target.pulse))
    biases = band_biases(target.bias, target.band)
    for b in biases:
        for mu in target.mu:
            jobs.append(("band", design.replace(etch_bias=b), mu, target.pulse))
    kind = target.pulse.kind
    found: dict[tuple, float] = {}

    def threshold(d: SensorDesign, mu: float, pulse: Pulse) -> float:
        key = (d.etch_bias, mu, pulse.kind, pulse.duration)
        if key not in found:
            r = latch_threshold(d, mu, pulse=pulse, criterion=target.criterion, xtol_g=target.xtol_g,
                                max_g=target.max_g)
            found[key] = r.threshold_g if r.latches else math.inf
        return found[key]

    total = len(jobs) + (len(DURATIONS) if kind in PULSE_SHAPES else 0)
    for i, (what, sensor, mu, pulse) in enumerate(jobs):
        if progress is not None:
            progress(f"datasheet: threshold {i + 1}/{total} ({what}, mu {mu:g})")
        threshold(sensor, mu, pulse)
    lo, hi = target.threshold_g - target.tolerance_g, target.threshold_g + target.tolerance_g
    nominal = {f"{mu:g}": threshold(design, mu, target.pulse) for mu in target.mu}
    band = {f"{mu:g}": [threshold(design.replace(etch_bias=b), mu, target.pulse) for b in biases]
            for mu in target.mu}
    mu0 = f"{target.mu[0]:g}"
    sheet: dict = {
        "design": {k: v for k, v in design.to_dict().items()},
        "criterion": target.criterion,
        "xtol_g": target.xtol_g,
        "pulse": {"kind": target.pulse.kind, "duration_s": target.pulse.duration},
        "etch_bias_m": design.etch_bias,
        "threshold_g": nominal,
        "within_window": lo <= nominal[mu0] <= hi,
        "bias_band": {"etch_bias_m": list(biases), "threshold_g": band,
                      "min_g": min(band[mu0]), "max_g": max(band[mu0]),
                      "within_window": all(lo <= t <= hi for t in band[mu0])},
        "footprint_mm2": design.footprint_area * 1e6,
    }
    if kind in PULSE_SHAPES:
        done = [len(jobs)]

        def step(point) -> None:
            done[0] += 1
            if progress is not None:
                progress(f"datasheet: threshold {done[0]}/{total} ({point.duration_s * 1e3:g} ms pulse)")

        curve = threshold_curve(design, target.mu[0], durations=DURATIONS, criteria=(target.criterion,), kind=kind,
                                max_g=target.max_g, progress=step)
        sheet["duration_curve"] = {"duration_s": [p.duration_s for p in curve.points],
                                   "threshold_g": [p.threshold_g if p.latches else math.inf for p in curve.points],
                                   "mu": target.mu[0], "quasi_static_g": curve.quasi_static_g,
                                   "period_s": curve.period_s}
    sheet["cross_axis"] = _cross_axis(design, target)
    mu_max = max(target.mu)
    req = reset_requirement(design, mu_max)
    from ..model.survival import latch_survival

    t1 = nominal[mu0]
    checks = latch_survival(design, mu=target.mu[0], pulse=target.pulse, reverse_shock_g=target.threshold_g,
                            shock_g=SURVIVAL_SHOCK_FACTOR * t1 if math.isfinite(t1) else None)
    sheet["latch"] = {"preload_N": req.preload, "buckling_ratio": req.latch_buckling_ratio,
                      "buckles": req.latch_buckling_ratio >= 1.0, "mu": mu_max,
                      "survival": {k: (v if not isinstance(v, float) or math.isfinite(v) else None)
                                   for k, v in checks.to_dict().items()}}
    resets = {}
    for name in ACTUATORS:
        c = reset_check(design, name, mu=mu_max)
        resets[name] = {"resettable": c.resettable, "limited_by": c.limited_by, "min_current_A": c.min_current,
                        "min_peak_temperature_K": c.min_peak_temperature,
                        "peak_temperature_limit_K": c.peak_temperature_limit,
                        "above_plastic_onset": c.above_plastic_onset}
    sheet["reset"] = resets
    return sheet


def _cross_axis(design: SensorDesign, target: Target) -> dict:
    """The threshold off the axis (latchopt.model.off_axis, the 1dof-single "full" model at the
    first mu): the spread over +-5 degrees and T at 15 degrees, each against the same model's T(0)."""
    from ..model.off_axis import CROSS_AXIS_SPAN, threshold_at_angle

    mu = target.mu[0]
    try:
        five = threshold_at_angle(design, CROSS_AXIS_SPAN, mu, pulse=target.pulse, max_g=target.max_g)
        fifteen = threshold_at_angle(design, math.radians(15.0), mu, pulse=target.pulse, max_g=target.max_g,
                                     axial_g=five.axial_g)
    except IntegrationError as exc:  # a self-locking slaved latch: no cheap off-axis figure
        return {"failure": str(exc)}
    return {"model": "1dof-single", "mu": mu, "axial_g": five.axial_g,
            "spread_5deg": five.threshold_g / five.axial_g - 1.0, "threshold_15deg_g": fifteen.threshold_g,
            "departure_15deg": fifteen.departure, "transverse_travel_15deg_m": fifteen.transverse_travel}


def summary_lines(sheet: dict, target: Target) -> list[str]:
    """The datasheet as text, one fact per line (g, um, ms, mm^2)."""
    mu0 = f"{target.mu[0]:g}"
    lo, hi = target.threshold_g - target.tolerance_g, target.threshold_g + target.tolerance_g
    d = sheet["design"]
    vars_ = ", ".join(f"{k} {d[k] * 1e6:.4g} um" for k in ("Lf", "Wf", "Hm", "wl", "ll"))
    ok = "yes" if sheet["within_window"] else "NO"
    lines = [f"design: {vars_}" + (f", as built at {sheet['etch_bias_m'] * 1e6:g} um etch bias"
                                   if sheet["etch_bias_m"] else ", as drawn"),
             "threshold: " + ", ".join(f"T({mu}) {t:.2f} g" for mu, t in sheet["threshold_g"].items())
             + f"; window {lo:g}-{hi:g} g at mu {mu0}: {ok}"]
    band = sheet["bias_band"]
    biases = "/".join(f"{b * 1e6:g}" for b in band["etch_bias_m"])
    lines.append(f"etch bias {biases} um: T({mu0}) " + " / ".join(f"{t:.1f}" for t in band["threshold_g"][mu0])
                 + f" g; within the window over the band: {'yes' if band['within_window'] else 'NO'}")
    if "duration_curve" in sheet:
        c = sheet["duration_curve"]
        lines.append(f"pulse duration (ms) -> T({mu0}) (g): " + ", ".join(
            f"{t * 1e3:g} -> {v:.1f}" for t, v in zip(c["duration_s"], c["threshold_g"], strict=True)))
    lines.append(f"footprint: {sheet['footprint_mm2']:.3f} mm^2")
    x = sheet.get("cross_axis")
    if x and "failure" not in x:
        lines.append(f"cross-axis (1dof-single, mu {x['mu']:g}): T rises {100 * x['spread_5deg']:.2f} % over +-5 deg; "
                     f"T(15 deg) {x['threshold_15deg_g']:.1f} g, {100 * x['departure_15deg']:+.3f} % beyond "
                     f"T(0)/cos (the mass moves {x['transverse_travel_15deg_m'] * 1e6:.2f} um across)")
    elif x:
        lines.append(f"cross-axis: not computed ({x['failure']})")
    latch = sheet["latch"]
    lines.append(f"latch column: preload {latch['preload_N'] * 1e6:.1f} uN = {latch['buckling_ratio']:.3g} x its "
                 f"Euler load (fixed-free){' BUCKLES' if latch['buckles'] else ''}")
    s = latch.get("survival")
    if s:
        def margin(v):
            return "inf" if v is None else f"{v:+.3g}"

        lines.append(f"latch checks (reverse shock {s['reverse_shock_g']:g} g, forward {SURVIVAL_SHOCK_FACTOR:g} x T, "
                     f"K {s['effective_length_factor']:g}, safety factor {s['safety_factor']:g}): "
                     + ("survives" if s["survives"] else f"FAILS ({s['limited_by']})")
                     + f"; buckling margin {margin(s['buckling_margin'])}, stress margin {margin(s['stress_margin'])}")
    for name, r in sheet["reset"].items():
        verdict = "resettable" if r["resettable"] else f"not resettable ({r['limited_by']})"
        cur = r["min_current_A"]
        peak = r.get("min_peak_temperature_K", math.nan)
        lines.append(f"reset by {name}: {verdict}" + (f", {cur * 1e3:.1f} mA, {peak:.0f} K peak" if math.isfinite(cur)
                                                       else "")
                     + f" (limits: peak {r.get('peak_temperature_limit_K', math.nan):g} K, buckling"
                     + ("; above the ~550 C onset of plastic deformation" if r.get("above_plastic_onset") else "")
                     + ")")
    return lines


def plot_datasheet(sheet: dict, target: Target, path: Path | BinaryIO, title: str = "") -> None:
    """T against pulse duration and against etch bias, with the target window (PNG/SVG/PDF)."""
    from .plots import plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    lo, hi = target.threshold_g - target.tolerance_g, target.threshold_g + target.tolerance_g
    for a in ax:
        a.axhspan(lo, hi, color="C2", alpha=0.2, label=f"window {lo:g}-{hi:g} g")
        a.grid(alpha=0.3)
    if "duration_curve" in sheet:
        c = sheet["duration_curve"]
        ax[0].semilogx([t * 1e3 for t in c["duration_s"]], c["threshold_g"], "o-", label=f"T(µ {c['mu']:g})")
        ax[0].axvline(target.pulse.duration * 1e3, color="k", ls=":", lw=0.8, label="target pulse")
        if math.isfinite(c["quasi_static_g"]):
            ax[0].axhline(c["quasi_static_g"], color="C3", ls="--", lw=0.8, label="quasi-static limit")
    ax[0].set_xlabel(f"{target.pulse.kind} duration (ms)")
    ax[0].set_ylabel("threshold (g)")
    ax[0].legend(fontsize=8)
    band = sheet["bias_band"]
    for k, (mu, ts) in enumerate(band["threshold_g"].items()):
        ax[1].plot([b * 1e6 for b in band["etch_bias_m"]], ts, "o-", color=f"C{k}", label=f"T(µ {mu})")
        ax[1].plot([sheet["etch_bias_m"] * 1e6], [sheet["threshold_g"][mu]], "*", ms=12, color=f"C{k}")
    ax[1].plot([], [], "k*", ms=10, ls="none", label="the design " + ("as built" if target.bias is not None
                                                                      else "as drawn"))
    ax[1].set_xlabel("etch bias (µm, total width lost)")
    ax[1].set_ylabel("threshold (g)")
    ax[1].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)

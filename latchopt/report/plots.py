"""Matplotlib figures (Agg backend; files only)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_trajectory(result, path, title: str = ""):
    """Fig 4.6/4.8 style: mass travel, latch deflection and contact force against time."""
    tr = result.trajectory
    if tr is None:
        raise ValueError("simulate(..., trajectory=True) is needed for a trajectory plot")
    fig, ax = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    t = tr["t"] * 1e3
    ax[0].plot(t, tr["y"] * 1e6, lw=0.8)
    ax[0].axhline(result.ybar * 1e6, color="k", ls=":", lw=0.8, label="latched position")
    ax[0].set_ylabel("mass travel y (µm)")
    ax[0].legend(loc="lower right")
    ax[1].plot(t, tr["x"] * 1e6, lw=0.8, color="C1")
    ax[1].set_ylabel("latch deflection x (µm)")
    ax[2].plot(t, tr["F_N"] * 1e3, lw=0.6, color="C2")
    ax[2].set_ylabel("contact force (mN)")
    ax[2].set_xlabel("time (ms)")
    return _finish(fig, ax, title or f"{result.outcome}", path)


def plot_threshold_curve(curve, path, title: str = ""):
    """Threshold against pulse duration (log), one line per criterion, with the quasi-static
    limit and the sensor period marked."""
    df = curve.frame()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    styles = {"full": ("C0", "o", "-"), "first-stop": ("C3", "s", "--")}
    for criterion, rows in df.groupby("criterion", sort=False):
        rows = rows[rows["latches"]]
        colour, marker, line = styles.get(str(criterion), ("C2", "^", ":"))
        ax.plot(rows["duration_s"] * 1e3, rows["threshold_g"], color=colour, marker=marker, ls=line, ms=4, lw=1.2,
                label=f"criterion {criterion}")
    if curve.quasi_static_g < float("inf"):
        ax.axhline(curve.quasi_static_g, color="k", ls=":", lw=1,
                   label=f"quasi-static limit {curve.quasi_static_g:.1f} g")
    ax.axvline(curve.period_s * 1e3, color="0.4", ls="-.", lw=1, label=f"sensor period {curve.period_s * 1e3:.2f} ms")
    ax.set_xscale("log")
    ax.set_xlabel(f"{curve.pulse_kind} pulse duration (ms)")
    ax.set_ylabel(f"latching threshold at µ = {curve.mu:g} (g)")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title(title)
    return _save(fig, path)


def plot_calibration(cal, path, title: str = ""):
    """Measured against fitted thresholds (one colour per condition), and the fitted friction
    coefficient per condition with its 95 % interval."""
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.2))
    conditions = list(cal.mu)
    colours = {c: f"C{i % 10}" for i, c in enumerate(conditions)}
    lo = min(min(cal.measured_g), min(cal.fitted_g))
    hi = max(max(cal.measured_g), max(cal.fitted_g))
    ax[0].plot([lo, hi], [lo, hi], color="k", lw=0.8, ls=":", label="fitted = measured")
    for c in conditions:
        pts = [(m, f) for m, f, cc in zip(cal.measured_g, cal.fitted_g, cal.conditions, strict=True) if cc == c]
        ax[0].plot([m for m, _ in pts], [f for _, f in pts], "o", color=colours[c], label=c)
    ax[0].set_xlabel("measured threshold (g)")
    ax[0].set_ylabel(f"fitted threshold (g), criterion {cal.criterion}")
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3)
    x = range(len(conditions))
    mu = [cal.mu[c] for c in conditions]
    err = [[cal.mu[c] - cal.mu_ci[c][0] for c in conditions], [cal.mu_ci[c][1] - cal.mu[c] for c in conditions]]
    ax[1].errorbar(x, mu, yerr=err, fmt="o", capsize=4, color="C0")
    ax[1].set_xticks(list(x), conditions, rotation=20)
    ax[1].set_ylabel("model-effective friction µ (95 % interval)")
    bias = f"etch bias {cal.etch_bias * 1e6:.3f} µm" + (" (fixed)" if cal.bias_fixed else
                                                         f" [{cal.etch_bias_ci[0] * 1e6:.3f}, "
                                                         f"{cal.etch_bias_ci[1] * 1e6:.3f}]")
    ax[1].set_title(bias, fontsize=10)
    ax[1].grid(alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)


def plot_actuator_curve(kind: str, rows: list[dict], path, title: str = "", fmt: str = "png"):
    """An actuator against current: its free motion (rotation in degrees or displacement in
    µm), and the peak temperature and power, as ``actuator --json`` lists them."""
    current = [r["current_A"] * 1e3 for r in rows]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    if kind == "rotational":
        ax[0].plot(current, [r["rotation_deg"] for r in rows], "o-")
        ax[0].set_ylabel("free rotation (deg)")
    else:
        ax[0].plot(current, [r["displacement_m"] * 1e6 for r in rows], "o-")
        ax[0].set_ylabel("free displacement (µm)")
    ax[1].plot(current, [r["peak_temperature_K"] for r in rows], "o-", color="C3", label="peak temperature")
    ax[1].set_ylabel("peak temperature (K)")
    twin = ax[1].twinx()
    twin.plot(current, [r["power_W"] * 1e3 for r in rows], "s--", color="C2", label="power")
    twin.set_ylabel("power (mW)")
    for a in ax:
        a.set_xlabel("current (mA)")
        a.grid(alpha=0.3)
    fig.legend(loc="upper center", ncol=2, bbox_to_anchor=(0.75, 0.98), fontsize=8)
    fig.suptitle(title or f"{kind} actuator")
    return _save(fig, path, fmt)


def plot_actuator_study(rows: list[dict], fields: list[str], path, title: str = ""):
    """A Section 4.8.1 study: free rotation and blocked moment against the first swept field,
    one line per value of the second."""
    import pandas as pd

    df = pd.DataFrame(rows)
    df = df[~df.runaway] if "runaway" in df else df  # thermal runaway: no point to draw
    x = f"{fields[0]}_m"
    groups = df.groupby(f"{fields[1]}_m") if len(fields) > 1 else [(None, df)]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for value, g in groups:
        label = f"{fields[1]} {value * 1e6:.4g} µm" if value is not None else None
        ax[0].plot(g[x] * 1e6, g["rotation_deg"], "o-", ms=3, label=label)
        ax[1].plot(g[x] * 1e6, g["torque_Nm"], "o-", ms=3, label=label)
    ax[0].set_ylabel("free rotation (deg)")
    ax[1].set_ylabel("blocked moment (N m)")
    for a in ax:
        a.set_xlabel(f"{fields[0]} (µm)")
        a.grid(alpha=0.3)
        if len(fields) > 1:
            a.legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def plot_actuator_optimisation(ev, path, title: str = ""):
    """The rotational actuator's GA: rotation per mW of every evaluation (feasible or not) and the
    best feasible so far, against generation."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    feas = ev[ev.feasible]
    ev = ev[~ev.runaway] if "runaway" in ev else ev  # no steady state: no rotation to plot
    ax.scatter(ev.generation, ev.rotation_per_mW, s=5, c="0.8", label="infeasible (buckling, T or stress)")
    ax.scatter(feas.generation, feas.rotation_per_mW, s=8, c="C0", label="feasible")
    if len(feas):
        best = feas.groupby("generation").rotation_per_mW.max().cummax()
        ax.plot(best.index, best.values, "k-", label="best feasible")
    ax.set_xlabel("generation")
    ax.set_ylabel("free rotation per mW (deg/mW)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def plot_front_overlay(fronts, path, x: str = "footprint_mm2", y: str = "friction_sensitivity",
                       title: str = "", note: str = ""):
    """Pareto fronts of one problem under different rules, overlaid: ``fronts`` maps a label
    to its result table (the final front's rows); footprint (mm²) against S, log S."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for (label, table), (colour, marker) in zip(fronts.items(), (("C0", "o"), ("C3", "s"), ("C2", "^")),
                                                 strict=False):
        rows = table.sort_values(x)
        ax.plot(rows[x], rows[y], marker=marker, ms=4, lw=0.8, color=colour, label=f"{label} ({len(rows)} designs)")
    ax.set_yscale("log")
    ax.set_xlabel("sensor footprint (mm²)")
    ax.set_ylabel("friction sensitivity S = T(0.6)/T(0.3) - 1")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right")
    if note:
        ax.text(0.01, 0.01, note, transform=ax.transAxes, fontsize=7, va="bottom")
    ax.set_title(title)
    return _save(fig, path)


def plot_closure(timing, path, title: str = ""):
    """Electrical closure after latching: the travel with its events, and the flat-back contact
    (y - ybar, nm) with the closed intervals shaded (latchopt.model.closure)."""
    r = timing.result
    if r is None or r.trajectory is None:
        raise ValueError("closure_timing(...) keeps the trajectory a closure plot needs")
    tr = r.trajectory
    fig, ax = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    t = tr["t"] * 1e3
    ax[0].plot(t, tr["y"] * 1e6, lw=0.8)
    ax[0].axhline(r.ybar * 1e6, color="k", ls=":", lw=0.8, label="latched position ybar")
    marks = [("first contact", timing.first_contact_time, "C1"), ("latched", timing.latch_time, "C3"),
             ("first closure", timing.first_closure_time, "C2"),
             (f"closed for {timing.dwell * 1e6:g} µs", timing.closure_time, "C4")]
    for label, when, colour in marks:
        if when == when:  # not NaN
            for a in ax:
                a.axvline(when * 1e3, color=colour, lw=0.9, ls="--", label=label if a is ax[0] else None)
    ax[0].set_ylabel("mass travel y (µm)")
    ax[0].legend(loc="lower right", fontsize=8)
    post = tr[tr["phase"] == "post-latch"]
    ax[1].plot(post["t"] * 1e3, (post["y"] - r.ybar) * 1e9, lw=0.5, color="C0")
    for start, end in timing.closed_intervals:
        ax[1].axvspan(start * 1e3, end * 1e3, color="C2", alpha=0.25, lw=0)
    ax[1].axhline(0.0, color="k", lw=0.6)
    ax[1].set_yscale("symlog", linthresh=1.0)  # nm compressions and um flights on one axis
    ax[1].set_ylabel("y - ybar (nm, symlog); shaded: closed")
    settled = timing.closure_time if timing.closes else timing.window_end
    ax[1].set_xlim(0.0, min(timing.window_end, settled + max(0.3 * settled, 1e-3)) * 1e3)
    ax[1].set_xlabel("time (ms)")
    return _finish(fig, ax, title or f"closure {timing.closure_time * 1e3:.3f} ms, {timing.reopenings} re-openings",
                   path)


def _finish(fig, axes, title: str, path):
    """Grid every panel, title the figure, write it to ``path`` (120 dpi) and close it."""
    for a in axes:
        a.grid(alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)


def plot_angle_curve(curve, path, title: str = "", fmt: str | None = None):
    """Threshold against the shock's angle to the axis (latchopt.model.off_axis.AngleCurve), with
    T(0)/cos(angle), and the departure between them (right axis); the first angle past 1 % marked."""
    import math

    pts = [p for p in curve.points if not p.failure]
    deg = [math.degrees(p.angle) for p in pts]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(deg, [p.threshold_g for p in pts], "o-", color="C0", ms=4, label="threshold T(angle)")
    ax.plot(deg, [p.axial_limit_g for p in pts], "--", color="k", lw=1, label="T(0) / cos(angle)")
    ax.set_xlabel("shock angle to the sensor's axis (degrees)")
    ax.set_ylabel("latching threshold, shock magnitude (g)")
    right = ax.twinx()
    right.plot(deg, [100 * p.departure for p in pts], ":", color="C3", label="departure (right)")
    right.set_ylabel("T cos(angle) / T(0) - 1 (%)", color="C3")
    if curve.first_departure is not None:
        ax.axvline(math.degrees(curve.first_departure), color="C3", lw=0.8,
                   label=f"1 % departure at {math.degrees(curve.first_departure):.1f} deg")
    ax.grid(alpha=0.3)
    lines = ax.get_legend_handles_labels()
    extra = right.get_legend_handles_labels()
    ax.legend(lines[0] + extra[0], lines[1] + extra[1], loc="upper left", fontsize=8)
    ax.set_title(title)
    return _save(fig, path, fmt)


def _save(fig, path, fmt: str | None = None):
    """Lay ``fig`` out, write it to ``path`` (120 dpi; ``fmt`` or the path's extension) and close it."""
    fig.tight_layout()
    fig.savefig(path, dpi=120, format=fmt)
    plt.close(fig)
    return path

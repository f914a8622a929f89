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
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(title or f"{result.outcome}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_threshold_curve(curve, path, title: str = ""):
    """Threshold against pulse duration (log), one line per criterion, with the quasi-static
    limit and the sensor period marked."""
    df = curve.frame()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    styles = {"full": dict(color="C0", marker="o"), "first-stop": dict(color="C3", marker="s", ls="--")}
    for criterion, rows in df.groupby("criterion", sort=False):
        rows = rows[rows["latches"]]
        ax.plot(rows["duration_s"] * 1e3, rows["threshold_g"], ms=4, lw=1.2,
                label=f"criterion {criterion}", **styles.get(criterion, {}))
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
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path

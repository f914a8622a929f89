"""Pictures of a checked die: the threshold bands against the bins, and the die-level front."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .check import DieCheck

__all__ = ["plot_bands", "plot_die_front"]


def plot_bands(result: "DieCheck", out) -> None:
    """Each level's bin (grey), its wafer band (thin bar: b0 +- 2 sigma of one sensor's bias x
    the friction range), its band at the expected bias (thick bar) and nominal threshold (dot),
    on a log g axis; the guard bands are the white gaps between the bins."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for k, c in enumerate(result.levels):
        ax.axhspan(c.bin_low_g, c.bin_high_g, color="0.88", zorder=0)
        ax.text(len(result.levels) - 0.45, (c.bin_low_g * c.bin_high_g) ** 0.5, f"bin {c.level_g:g} g",
                va="center", ha="right", fontsize=8, color="0.35")
        ax.plot([k, k], [c.wafer_band_low_g, c.wafer_band_high_g], color="tab:blue", lw=1.5,
                label="wafer band (b0 ± 2σ, µ range)" if k == 0 else None)
        ax.plot([k, k], [c.band_low_g, c.band_high_g], color="tab:red", lw=7, solid_capstyle="butt",
                label="band on a die at b0 (within-die ± 2σ, µ range)" if k == 0 else None)
        ax.plot(k, c.nominal_g, "o", color="k", ms=4, label="nominal T(b0, µ mid)" if k == 0 else None)
        ax.annotate(f"P(out) {c.bin_probability:.1e}\n{c.footprint_mm2:.2f} mm²", (k, c.wafer_band_high_g),
                    textcoords="offset points", xytext=(6, 2), fontsize=7)
    s = result.spec.scatter
    extra = "".join([f"; die ± {math.degrees(s.angle_sigma):g}° to the shock" if s.angle_sigma else "",
                     f"; on {len(result.spec.axes)} axes" if len(result.spec.axes) > 1 else ""])
    ax.set_yscale("log")
    ax.set_xticks(range(len(result.levels)), [f"{c.level_g:g} g" for c in result.levels])
    ax.set_xlim(-0.5, len(result.levels) - 0.4)
    ax.set_ylabel("latching threshold (g)")
    ax.set_title(f"{result.spec.name}: bands against bins (bias {s.bias_mean * 1e6:g} µm, ± {s.die_sigma * 1e6:g} "
                 f"die, ± {s.within_sigma * 1e6:g} within; µ {s.mu_low:g}–{s.mu_high:g}{extra})", fontsize=9)
    ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    fig.savefig(out, format="png", dpi=130)
    plt.close(fig)


def plot_die_front(result: "DieCheck", out) -> None:
    """The die-level front: total footprint against the worst bin loss of the level searches,
    the chosen die marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = result.front
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.step(f["worst_loss"].clip(lower=1e-6), f["footprint_mm2"], where="post", color="tab:blue")
    ax.plot(f["worst_loss"].clip(lower=1e-6), f["footprint_mm2"], "o", ms=3, color="tab:blue")
    c = f.loc[result.chosen]
    ax.plot(max(c.worst_loss, 1e-6), c.footprint_mm2, "*", ms=12, color="tab:red", label="chosen die")
    ax.axvline(result.spec.max_bin_probability, color="0.5", ls="--", lw=1, label="max_bin_probability")
    ax.set_xscale("log")
    ax.set_xlabel("worst bin loss of the level searches (1 − Y)")
    ax.set_ylabel("total footprint (mm²)")
    ax.set_title(f"{result.spec.name}: die-level front ({len(f)} dies)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, format="png", dpi=130)
    plt.close(fig)

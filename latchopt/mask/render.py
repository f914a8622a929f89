"""A picture of a drawn sensor (PNG, SVG or any matplotlib format): the layers in colour, in um."""

from __future__ import annotations

from pathlib import Path

from .geometry import SensorDrawing

__all__ = ["render"]

#: face colours of the parts (device silicon grey, metals gold)
_COLOURS = {"mass": "#8c8c8c", "spring": "#5a7fa8", "latch": "#b0574b", "anchor": "#3d3d3d",
            "contact": "#d4a017", "pad": "#e6c35c"}


def render(drawing: SensorDrawing, path: str | Path, title: str = "", dpi: int = 110) -> Path:
    """Draw ``drawing`` to ``path`` (format from the extension); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as Patch

    fig, ax = plt.subplots(figsize=(7, 6))
    for part in ("anchor", "mass", "spring", "latch", "contact", "pad"):
        for p in drawing.parts.get(part, []):
            ax.add_patch(Patch(p.points, closed=True, facecolor=_COLOURS[part], edgecolor="none",
                               alpha=0.6 if part == "contact" else 1.0, label=part))
    handles, labels = ax.get_legend_handles_labels()
    seen = dict(zip(labels, handles, strict=True))
    ax.legend(seen.values(), seen.keys(), loc="upper right", fontsize=8)
    ax.autoscale()
    ax.set_aspect("equal")
    ax.set_xlabel("x (um)")
    ax.set_ylabel("y (um), the sensing axis")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out

"""A picture of a drawn sensor (PNG, SVG or any matplotlib format): the layers in colour, in um."""

from __future__ import annotations

from pathlib import Path
from typing import Any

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
    return _save(fig, ax, path, title, dpi, "y (um), the sensing axis")


def _save(fig, ax, path: str | Path, title: str, dpi: int, ylabel: str) -> Path:
    """Equal axes in um, the title, and the figure written to ``path`` (its format from the extension)."""
    import matplotlib.pyplot as plt

    ax.set_aspect("equal")
    ax.set_xlabel("x (um)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def render_die(gds: str | Path, path: str | Path, title: str = "", dpi: int = 110) -> Path:
    """Draw the top cell of the GDSII file ``gds`` (a die of :func:`~.export.build_library`) to
    ``path``: the device layer filled, the metal in gold, the bond ring and the streets outlined."""
    import gdstk
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as Patch

    from .geometry import LAYERS

    top = next(c for c in gdstk.read_gds(str(gds)).top_level() if isinstance(c, gdstk.Cell))
    style: dict[int, dict[str, Any]] = {
        LAYERS["device"].layer: dict(facecolor="0.35", edgecolor="none"),
        LAYERS["pad"].layer: dict(facecolor="goldenrod", edgecolor="none"),
        LAYERS["contact"].layer: dict(facecolor="goldenrod", edgecolor="none", alpha=0.6),
        LAYERS["bondring"].layer: dict(facecolor="none", edgecolor="tab:orange", lw=0.6),
        LAYERS["streets"].layer: dict(facecolor="none", edgecolor="tab:blue", lw=0.6)}
    box = top.bounding_box()
    if box is None:
        raise ValueError(f"{gds}: its top cell {top.name} is empty")
    (x0, y0), (x1, y1) = box
    fig, ax = plt.subplots(figsize=(min(14.0, 3.0 + 9.0 * (x1 - x0) / max(y1 - y0, 1.0) / 3.0), 4.2))
    for p in top.get_polygons():
        if p.layer in style:
            ax.add_patch(Patch(p.points, closed=True, **style[p.layer]))
    for ref in top.references:
        (a, b), (c, d) = ref.bounding_box()
        turned = " (turned 90°)" if abs(ref.rotation) > 1e-9 else ""
        ax.text(0.5 * (a + c), d + 60, f"{ref.cell.name}{turned}", ha="center", va="bottom", fontsize=7)
    pad = 0.02 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad + 300)
    return _save(fig, ax, path, title, dpi, "y (um)")

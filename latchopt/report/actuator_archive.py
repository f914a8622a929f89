"""The archive of a rotational-actuator optimisation: its evaluations, best design, plot and record.

``python -m latchopt actuator rotational --optimize --power P --out DIR`` writes, through
:func:`write_actuator_optimisation`, four files that are never overwritten:

- ``evaluations.csv``: every evaluated design (SI units);
- ``result.csv``: the best one;
- ``convergence.png``: rotation per mW against evaluation;
- ``optimisation.json``: the command, the code's commit, the settings and the times.
"""
from __future__ import annotations

import datetime as dt
import io
import json
from pathlib import Path

from ..archive.atomic import atomic_write_bytes
from ..archive.rundir import git_commit
from ..errors import RunError
from ..paths import CHECKOUT
from ..units import one_line

__all__ = ["ACTUATOR_ARCHIVE_FILES", "check_actuator_out", "write_actuator_optimisation"]

#: the files an optimisation writes in its directory, in the order it writes them
ACTUATOR_ARCHIVE_FILES = ("evaluations.csv", "result.csv", "convergence.png", "optimisation.json")


def check_actuator_out(out: Path) -> None:
    """Refuse a directory that already holds one of the archive's files: nothing is overwritten."""
    for name in ACTUATOR_ARCHIVE_FILES:
        if (out / name).exists():
            raise RunError(f"--out {one_line(str(out))}: {name} exists; choose another directory "
                           "(nothing is overwritten)")


def write_actuator_optimisation(out: Path, rows: list[dict], best: dict, *, power: float, generations: int,
                                pop_size: int, seed: int, command: str, started: str) -> None:
    """Write the archive of one optimisation at drive ``power`` (W) into ``out`` (made if missing)."""
    import pandas as pd

    from .plots import plot_actuator_optimisation

    check_actuator_out(out)
    out.mkdir(parents=True, exist_ok=True)
    ev = pd.DataFrame(rows)
    atomic_write_bytes(out / "evaluations.csv", ev.to_csv(index=False).encode())
    atomic_write_bytes(out / "result.csv", pd.DataFrame([best]).to_csv(index=False).encode())
    png = io.BytesIO()
    plot_actuator_optimisation(ev, png, title=f"rotational actuator, {power * 1e3:g} mW, seed {seed}")
    atomic_write_bytes(out / "convergence.png", png.getvalue())
    meta = {"command": command, "git_commit": git_commit(CHECKOUT), "started": started,
            "finished": dt.datetime.now(dt.timezone.utc).isoformat(), "power_W": power, "generations": generations,
            "pop_size": pop_size, "seed": seed, "evaluations": len(rows)}
    atomic_write_bytes(out / "optimisation.json", (json.dumps(meta, indent=1) + "\n").encode())

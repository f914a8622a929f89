"""Where things are: the checkout this package runs from, and the project directory.

One place for both, so the archive (which records the checkout's commit) and the specs (which
find ``problems/`` and ``runs/``) agree on them.
"""
from __future__ import annotations

from pathlib import Path

__all__ = ["CHECKOUT", "project_root"]

#: the checkout holding this package: ``problems/``, ``runs/`` and ``.git`` live beside ``latchopt/``
CHECKOUT = Path(__file__).resolve().parents[1]


def project_root() -> Path:
    """Directory holding ``problems/`` and ``runs/``: the current one if it has them, else the checkout."""
    here = Path.cwd()
    if (here / "problems").is_dir() and (here / "runs").is_dir():
        return here
    return CHECKOUT

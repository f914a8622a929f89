"""Where things are: the checkout this package runs from, and the project directory.

One place for both, so the archive (which records the checkout's commit) and the specs (which
find ``problems/`` and ``runs/``) agree on them. A spec named without a path is looked up like
a command on a search path: the user's folder first, then the specs shipped in the checkout.
"""
from __future__ import annotations

from pathlib import Path

__all__ = ["CHECKOUT", "SHIPPED", "shipped_root", "installed", "project_root", "spec_roots"]

#: the checkout holding this package: ``problems/``, ``runs/`` and ``.git`` live beside ``latchopt/``
CHECKOUT = Path(__file__).resolve().parents[1]
#: the shipped specs of an installed wheel: its package data ``latchopt/shipped/problems/*.toml``
#: and ``runs/*.toml`` (in the checkout, links to the top-level folders; the archives stay there)
SHIPPED = Path(__file__).resolve().parent / "shipped"


def shipped_root() -> Path:
    """Where the shipped ``problems/`` and ``runs/`` are: the checkout (a source tree or an
    editable install), else the wheel's package data."""
    return CHECKOUT if (CHECKOUT / "problems").is_dir() else SHIPPED


def installed() -> bool:
    """Whether the shipped specs are a wheel's package data (no checkout to write archives into)."""
    return shipped_root() != CHECKOUT


def project_root() -> Path:
    """Directory holding ``problems/`` and ``runs/``: the current one if it has them, else the checkout."""
    here = Path.cwd()
    if (here / "problems").is_dir() and (here / "runs").is_dir():
        return here
    return shipped_root()


def spec_roots() -> tuple[Path, ...]:
    """Where a spec named without a path is looked up, in order: the current directory when it
    has a ``problems/`` or ``runs/`` folder of its own, then the checkout (the shipped specs).
    A name in the user's folder shadows a shipped one of the same name."""
    here = Path.cwd()
    shipped = shipped_root()
    roots = [here] if (here / "problems").is_dir() or (here / "runs").is_dir() else []
    if not any(r.resolve() == shipped.resolve() for r in roots):
        roots.append(shipped)
    return tuple(roots)

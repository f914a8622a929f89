"""Optimisation: specs (what and how), the objective registry, the pymoo problem, the
algorithms, parallel evaluation (loky / Dask) and the resumable runner.

Follows pymoo's split: a problem knows *what* is evaluated (``evaluation``), an algorithm *how*
it searches (``algorithms``), the run spec's termination *when* to stop (``runner``).

``latchopt.optimize.problem(name_or_path)`` (:mod:`.factory`) is the ready pymoo Problem of a
problem spec. It is imported on first use, so that importing this package stays light.
"""

from __future__ import annotations

from typing import Any

__all__ = ["problem"]


def __getattr__(name: str) -> Any:
    if name == "problem":  # pymoo and the model load only when the factory is asked for
        from .factory import problem

        return problem
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

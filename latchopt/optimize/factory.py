"""One call for pymoo users: the ready pymoo Problem of a problem spec.

``problem("friction-sensitivity")`` (the name of a ``problems/NAME.toml``) or
``problem("path/to/mine.toml")`` returns a :class:`~latchopt.optimize.evaluation.LatchProblem`
that evaluates each design in this process with
:func:`~latchopt.optimize.evaluation.evaluate_design`, once per distinct design vector. Hand
it to ``pymoo.optimize.minimize`` with any algorithm. Archived, resumable, parallel runs are
``python -m latchopt run`` (:mod:`latchopt.optimize.runner`); this is the plain pymoo way in.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..units import one_line, show_path
from .evaluation import LatchProblem, evaluate_design
from .specs import ProblemSpec, SpecError, load_problem, project_root

__all__ = ["problem", "find_problem_spec", "SerialEvaluator"]


class SerialEvaluator:
    """``evaluator(X) -> list[record]`` for :class:`LatchProblem`: :func:`evaluate_design` on each
    row, in this process, each distinct design vector (and threshold precision) evaluated once."""

    def __init__(self, spec: ProblemSpec):
        self.spec = spec
        self.memo: dict[tuple, dict] = {}

    def __call__(self, X: np.ndarray, xtol_g: float | None = None) -> list[dict]:
        out = []
        for row in np.atleast_2d(X):
            x = tuple(float(v) for v in row)
            key = (*x, xtol_g)
            if key not in self.memo:
                self.memo[key] = evaluate_design(self.spec, x, xtol_g)
            out.append(self.memo[key])
        return out


def _a_file(path: Path) -> bool:
    try:
        return os.path.exists(path) and not os.path.isdir(path)
    except (OSError, ValueError):  # a name the system cannot look up (too long, a NUL in it)
        return False


def find_problem_spec(name_or_path: str | os.PathLike, root: Path | None = None) -> Path:
    """The file of a problem: a ``problems/NAME.toml`` name (under :func:`project_root`) or a
    ``.toml`` path. Anything else is one :class:`SpecError` line, as ``find_run_spec`` words it."""
    if isinstance(name_or_path, os.PathLike):
        name_or_path = os.fspath(name_or_path)
    if not isinstance(name_or_path, str) or not name_or_path:
        raise SpecError(f"a problem is named by a problems/NAME.toml name or a spec path (got "
                        f"{show_path(name_or_path)})")
    p = Path(name_or_path)
    if p.suffix == ".toml":
        if not _a_file(p):  # anything else, even a device or a FIFO, is refused by read_toml
            what = "is a directory, not a problem spec" if os.path.isdir(p) else "problem spec not found"
            raise SpecError(f"{one_line(str(p))}: {what}")
        return p
    root = root or project_root()
    candidate = root / "problems" / f"{name_or_path}.toml"
    if not _a_file(candidate):
        known = sorted(q.stem for q in (root / "problems").glob("*.toml"))
        raise SpecError(f"no problem named {show_path(name_or_path)} ({one_line(str(candidate))} not found); "
                        f"known problems: {', '.join(known)}")
    return candidate


def problem(name_or_path: str | os.PathLike, root: Path | None = None) -> LatchProblem:
    """The pymoo Problem of a problem spec, evaluated in this process (see the module docstring).

    ``F`` holds the spec's objectives in order, ``G`` its one constraint (g <= 0 feasible); the
    problem's ``spec`` is the loaded :class:`ProblemSpec` and its ``evaluator.memo`` the records.
    An unknown name or a bad file raises one :class:`SpecError` line, as the command line prints it.
    """
    spec = load_problem(find_problem_spec(name_or_path, root))
    return LatchProblem(spec, SerialEvaluator(spec))

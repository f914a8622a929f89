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

from .evaluation import LatchProblem
from .parallel import Evaluator
from .specs import find_spec, load_problem

__all__ = ["problem", "find_problem_spec"]


def find_problem_spec(name_or_path: str | os.PathLike, root: Path | None = None) -> Path:
    """The file of a problem: a ``problems/NAME.toml`` name or a path (:func:`~.specs.find_spec`)."""
    return find_spec(name_or_path, "problem", root)


def problem(name_or_path: str | os.PathLike, root: Path | None = None) -> LatchProblem:
    """The pymoo Problem of a problem spec, evaluated in this process (see the module docstring).

    ``F`` holds the spec's objectives in order, ``G`` its one constraint (g <= 0 feasible); the
    problem's ``spec`` is the loaded :class:`ProblemSpec` and its ``evaluator.memo`` the records.
    An unknown name or a bad file raises one :class:`SpecError` line, as the command line prints it.
    """
    spec = load_problem(find_problem_spec(name_or_path, root))
    # the runner's evaluator, in this process: its memo answers a design seen before
    return LatchProblem(spec, Evaluator(spec, n_jobs=1, backend="sequential"))

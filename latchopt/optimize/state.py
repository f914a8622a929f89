"""A pymoo population search, to and from a data checkpoint (:mod:`latchopt.archive.checkpoint`).

What GA and NSGA-II carry from one generation to the next, and so what is saved:

* the surviving population: each individual's X, F, G, H, CV, which values were evaluated,
  and its data (``n_gen``/``n_iter`` it was born in, and the ``rank``/``crowding`` that
  survival assigned, which the next tournament reads);
* the counters: generations (``n_iter`` runs one ahead of completed generations) and
  evaluations;
* the NumPy Generator's bit-generator state, which all of pymoo's operators draw from.

The optimum (``opt``) is recomputed from the population, as pymoo's ``_post_advance`` does.
Restoring sets up a fresh algorithm with the run's seed and then puts this state in place,
so the next ``next()`` runs exactly the code an uninterrupted run would: on one machine the
continuation is bit for bit the uninterrupted one (tests/test_resume.py).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..archive.checkpoint import Checkpoint
from ..archive.rundir import machine

__all__ = ["capture", "restore", "machine", "same_machine"]


def _plain(v: Any) -> int | float:
    v = v.item() if isinstance(v, np.generic) else v
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, int):
        return v
    return float(v)


def _vec(a) -> list[float]:
    return [float(x) for x in np.asarray(a if a is not None else [], dtype=float).ravel()]


def capture(algorithm, *, run_id: str, fingerprint: str, seed: int, stage: str, generation: int, elapsed_s: float,
            journal_lines: int, journal_head: str, lines_of: dict, version: str) -> Checkpoint:
    """The checkpoint of ``algorithm`` after ``generation``.

    ``lines_of[(generation born, tuple(X))]`` is the journal line of each population member's
    record.
    """
    members = []
    for ind in algorithm.pop:
        x = tuple(float(v) for v in ind.X)
        data = {k: _plain(v) for k, v in ind.data.items() if isinstance(v, (int, float, np.number, bool))}
        members.append({"line": lines_of[(int(data["n_gen"]), x)], "X": list(x), "F": _vec(ind.F), "G": _vec(ind.G),
                        "H": _vec(ind.H), "CV": _vec(ind.CV), "evaluated": sorted(ind.evaluated), "data": data})
    rng = algorithm.random_state.bit_generator.state
    return Checkpoint(run_id=run_id, fingerprint=fingerprint, seed=seed, stage=stage, generation=generation,
                      n_eval=int(algorithm.evaluator.n_eval), elapsed_s=float(elapsed_s), journal_lines=journal_lines,
                      journal_head=journal_head, rng=rng, population=tuple(members), latchopt=version,
                      platform=machine())


def restore(algorithm, checkpoint: Checkpoint, F: list[list[float]], G: list[list[float]]) -> None:
    """Put ``checkpoint`` into ``algorithm``, already set up with the run's problem and seed.

    ``F``, ``G``: each member's objective and constraint rows as the journal's records give
    them (the journal is the truth; the checkpoint's own copies are compared by the caller).
    """
    from pymoo.core.individual import Individual
    from pymoo.core.population import Population

    inds = []
    for m, f, g in zip(checkpoint.population, F, G, strict=True):
        ind = Individual(X=np.array(m["X"], dtype=float), F=np.array(f, dtype=float), G=np.array(g, dtype=float),
                         H=np.array(m["H"], dtype=float))
        ind.evaluated = set(m["evaluated"])
        ind.data = dict(m["data"])
        inds.append(ind)
    algorithm.pop = Population.create(*inds)
    algorithm.off = None
    algorithm.is_initialized = True
    algorithm.n_iter = checkpoint.generation + 1  # pymoo's counter after _post_advance
    algorithm.evaluator.n_eval = checkpoint.n_eval
    algorithm.start_time = time.time()
    algorithm._set_optimum()
    algorithm.random_state.bit_generator.state = checkpoint.rng


def same_machine(a: dict | None, b: dict | None) -> bool:
    """Whether two :func:`machine` records describe the same kind of machine (None: unknown, taken as same)."""
    if not isinstance(a, dict) or not isinstance(b, dict) or not a or not b:
        return True
    return all(a.get(k) == b.get(k) for k in ("machine", "cpu", "flags"))

"""How designs get evaluated: memoised, in parallel (joblib/loky or Dask), journaled as they finish.

The Problem (what) stays ignorant of this; the runner injects an :class:`Evaluator`.

Dask: latchopt does not schedule anything itself. Populations go to dask.distributed through
joblib's dask backend, so memoisation, the journal and checkpoints work as with loky. A
worker that dies mid-generation has its tasks rescheduled on the others by the Dask
scheduler (``distributed.scheduler.allowed-failures``, 3 by default); if the whole cluster
goes, the run stops with an error and resumes from its last checkpoint.
"""

from __future__ import annotations

import contextlib
import os
from typing import Callable, Iterable, Iterator

import numpy as np

from .problem import evaluate_design
from .specs import ProblemSpec

__all__ = ["Evaluator", "design_key", "dask_client"]


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, n_workers: int | None = None) -> Iterator:
    """A dask.distributed client: of an existing scheduler, or of a LocalCluster sized to the machine."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover
        raise RuntimeError("the dask backend needs dask.distributed: pip install 'latchopt[dask]'") from None
    if scheduler:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    n = n_workers or os.cpu_count() or 1
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        yield client


def design_key(x: Iterable[float], xtol_g: float) -> tuple:
    """Memo key: the design vector to 12 significant digits, plus the threshold precision."""
    return tuple(float(f"{v:.12g}") for v in x) + (float(xtol_g),)


def _evaluate_task(spec: ProblemSpec, x: tuple, xtol_g: float) -> dict:
    # a plain module-level function: workers import it (and the cached numba kernel) once
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    return evaluate_design(spec, x, xtol_g)


class Evaluator:
    """Evaluate a batch of design vectors; each distinct design is simulated once per run.

    ``on_record(context, index, record, cached)`` is called in completion order for each
    population member (the runner appends it to the journal). ``context`` is whatever the
    runner set in :attr:`context` (stage, generation) before the batch.
    """

    def __init__(self, spec: ProblemSpec, n_jobs: int = 2, backend: str = "loky", scheduler: str | None = None,
                 on_record: Callable | None = None, memo: dict | None = None):
        self.spec = spec
        self.n_jobs = n_jobs
        self.backend = backend
        self.scheduler = scheduler
        self.on_record = on_record
        self.memo: dict = memo if memo is not None else {}
        self.context: dict = {}
        self._parallel = None
        self._stack = contextlib.ExitStack()
        self._client = None

    # ---- lifecycle: one worker pool for the whole run ---------------------------------------
    def __enter__(self):
        from joblib import Parallel, parallel_config

        if self.backend == "dask":
            self._client = self._stack.enter_context(dask_client(self.scheduler, self.n_jobs))
            self._stack.enter_context(parallel_config(backend="dask"))
            self._parallel = self._stack.enter_context(Parallel(n_jobs=-1, return_as="generator_unordered"))
        elif self.backend == "sequential" or self.n_jobs == 1:
            self._parallel = None
        else:
            self._parallel = self._stack.enter_context(
                Parallel(n_jobs=self.n_jobs, backend="loky", return_as="generator_unordered", batch_size=1))
        return self

    def __exit__(self, *exc):
        self._stack.close()
        self._parallel = None
        return False

    # ---- evaluation -------------------------------------------------------------------------
    def __call__(self, X: np.ndarray, xtol_g: float | None = None) -> list[dict]:
        xtol = self.spec.xtol_g if xtol_g is None else xtol_g
        xs = [tuple(float(v) for v in row) for row in np.atleast_2d(X)]
        keys = [design_key(x, xtol) for x in xs]
        offset = self.context.get("offset", 0)  # pymoo may evaluate a generation in several batches
        self.context["offset"] = offset + len(xs)
        todo: dict[tuple, list[int]] = {}
        for i, k in enumerate(keys):
            if k in self.memo:
                self._emit(offset + i, self.memo[k], cached=True)
            else:
                todo.setdefault(k, []).append(i)
        for idx, rec in self._run([(xs[ids[0]], ids) for ids in todo.values()], xtol):
            self.memo[keys[idx[0]]] = rec
            for n, i in enumerate(idx):
                self._emit(offset + i, rec, cached=n > 0)
        return [self.memo[k] for k in keys]

    def _run(self, jobs, xtol):
        if not jobs:
            return
        if self._parallel is None:
            for x, ids in jobs:
                yield ids, _evaluate_task(self.spec, x, xtol)
            return
        from joblib import delayed

        yield from self._parallel(delayed(_tagged_task)(self.spec, x, xtol, ids) for x, ids in jobs)

    def _emit(self, index, rec, cached):
        if self.on_record is not None:
            ctx = {k: v for k, v in self.context.items() if k != "offset"}
            self.on_record(ctx, index, rec, cached)


def _tagged_task(spec, x, xtol, ids):
    return ids, _evaluate_task(spec, x, xtol)

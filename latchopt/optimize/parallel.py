"""How designs get evaluated: memoised, in parallel (joblib/loky or Dask), journaled as they finish.

The Problem (what) stays ignorant of this; the runner injects an :class:`Evaluator`.

Dask: latchopt does not schedule anything itself. Populations go to dask.distributed through
joblib's dask backend, so memoisation, the journal and checkpoints work as with loky. A
worker that dies mid-generation has its tasks rescheduled on the others by the Dask
scheduler (``distributed.scheduler.allowed-failures``, 3 by default); if the whole cluster
goes, the run stops with an error and resumes from its last checkpoint.

loky: a worker that dies (SIGKILL, out of memory, a crash in compiled code) breaks the whole
pool, and joblib raises ``TerminatedWorkerError`` for every design in flight. The Evaluator
then does what Dask does: joblib has already replaced the pool, so the designs not yet
returned are submitted again (designs that returned were memoised and journaled as they
came, and every design's record depends only on the design, so the results are those of an
undisturbed run). After :attr:`Evaluator.max_restarts` broken pools in one batch the run stops
with one line (:class:`WorkersLostError`); the same command resumes it.

Workers: never more than ``n_jobs``, than this machine runs at once (its cores and memory,
:func:`~latchopt.optimize.specs.machine_jobs`; a spec written for a bigger machine is capped,
with one line on stderr) and, for loky, than the designs of the largest batch so far (but
two at least): the pool is started at the first batch and grown if a later batch is larger (a
population of 2 starts 2 workers, whatever n_jobs says).

loky workers outlive a main process that is killed (they wait for work that never comes, and
keep loky's resource trackers alive). Each worker therefore watches its parent and exits
within a second of its death; a main process that ends normally or by an exception
(Ctrl-C, SIGTERM) shuts its pool down on leaving the Evaluator.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import signal
import threading
import time
import warnings
from typing import Callable, Iterable, Iterator

import numpy as np

from ..errors import RunError
from .evaluation import evaluate_design
from .specs import ProblemSpec, machine_jobs

__all__ = ["Evaluator", "WorkersLostError", "design_key", "dask_client"]

_log = logging.getLogger("latchopt")


class WorkersLostError(RunError):
    """Worker processes kept dying in one batch; what returned before is journaled."""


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
    _worker_fault()
    return evaluate_design(spec, x, xtol_g)


# ---- loky workers: exit with the parent -----------------------------------------------------
def _worker_init(parent: int) -> None:
    """loky initializer: start a thread that ends this worker when ``parent`` is gone."""
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    threading.Thread(target=_exit_with_parent, args=(parent,), name="latchopt-parent-watch", daemon=True).start()


def _exit_with_parent(parent: int, interval: float = 0.5) -> None:
    if os.getppid() != parent:
        # not a child of the Evaluator's process (a foreign start method): only act if it is gone
        try:
            os.kill(parent, 0)
            return
        except ProcessLookupError:
            os._exit(1)
        except OSError:
            return
    while True:
        time.sleep(interval)
        if os.getppid() != parent:  # re-parented: the main process died without shutting the pool down
            os._exit(1)


def _worker_fault() -> None:
    """Test hook: LATCHOPT_WORKER_FAULT="FIRST[:COUNT]@PATH" SIGKILLs the process that starts task
    number FIRST (0-based, counted over the run and its resubmissions with marker files PATH.N)
    and the COUNT - 1 tasks after it (COUNT 1 by default)."""
    hook = os.environ.get("LATCHOPT_WORKER_FAULT")
    if not hook:
        return
    which, _, path = hook.partition("@")
    first_s, _, count_s = which.partition(":")
    first, count = int(first_s), int(count_s or 1)
    n = 0
    while True:  # take the next ticket
        try:
            os.close(os.open(f"{path}.{n}", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            break
        except FileExistsError:
            n += 1
    if first <= n < first + count:
        os.kill(os.getpid(), signal.SIGKILL)


def _lost_worker_errors() -> tuple[type[BaseException], ...]:
    """What a dead loky worker raises in the main process (its pool is then broken)."""
    try:
        from joblib.externals.loky.process_executor import BrokenProcessPool
    except ImportError:  # pragma: no cover
        from concurrent.futures.process import BrokenProcessPool
    return (BrokenProcessPool,)


def _exit_codes(exc: BaseException) -> str:
    m = re.search(r"exit codes of the workers are (\{[^}]*\})", str(exc))
    return m.group(1) if m else type(exc).__name__


class Evaluator:
    """Evaluate a batch of design vectors; each distinct design is simulated once per run.

    ``on_record(context, index, record, cached)`` is called in completion order for each
    population member (the runner appends it to the journal). ``context`` is whatever the
    runner set in :attr:`context` (stage, generation) before the batch.

    With loky, a dead worker's designs are submitted again on a new pool, at most
    :attr:`max_restarts` times per batch, then :class:`WorkersLostError` is raised.
    """

    #: broken loky pools tolerated per batch before the run stops
    max_restarts = 3

    def __init__(self, spec: ProblemSpec, n_jobs: int = 2, backend: str = "loky", scheduler: str | None = None,
                 on_record: Callable | None = None, memo: dict | None = None):
        self.spec = spec
        self.n_jobs = n_jobs
        #: the most workers started: n_jobs, capped to the machine (a remote Dask cluster is its own)
        self.workers = (n_jobs if backend == "sequential" or backend == "dask" and scheduler
                        else self._machine_cap(n_jobs))
        self._pool_size = 0  # workers of the loky pool in use (0: none started yet)
        self.backend = backend
        self.scheduler = scheduler
        self.on_record = on_record
        self.memo: dict = memo if memo is not None else {}
        self.context: dict = {}
        self._parallel = None
        self._stack = contextlib.ExitStack()
        self._client = None
        self._failed = False

    # ---- lifecycle: one worker pool for the whole run ---------------------------------------
    def __enter__(self):
        from joblib import Parallel, parallel_config

        if self.backend == "dask":
            self._client = self._stack.enter_context(dask_client(self.scheduler, self.workers))
            self._stack.enter_context(parallel_config(backend="dask"))
            self._parallel = self._stack.enter_context(Parallel(n_jobs=-1, return_as="generator_unordered"))
        else:
            self._parallel = None  # loky: the pool starts with the first batch, sized to it
            if self._uses_loky:
                self._stack.callback(self._close_loky)
        return self

    @property
    def _uses_loky(self) -> bool:
        return self.backend == "loky" and self.n_jobs > 1

    @staticmethod
    def _machine_cap(n_jobs: int) -> int:
        most, why = machine_jobs()
        if n_jobs <= most:
            return n_jobs
        _log.warning("latchopt: n_jobs = %d is more workers than this machine runs at once (%s): using %d",
                     n_jobs, why, most)
        return most

    def _size_pool(self, designs: int) -> None:
        """A loky pool of min(workers, the largest batch so far) workers, started or grown. At
        least two (a population has two or more designs): joblib runs a pool of one in this
        process, and a batch of one design must not run there when workers were asked for."""
        size = max(min(2, self.workers), min(self.workers, designs))
        if self._parallel is not None and size <= self._pool_size:
            return
        if self._parallel is not None:
            self._close_loky(shutdown=False)  # joblib resizes its reusable pool for the new one
        self._pool_size = max(size, self._pool_size)
        self._parallel = self._open_loky()

    def __exit__(self, exc_type, exc, tb):
        self._failed = exc_type is not None
        self._stack.close()
        self._parallel = None
        return False

    def _open_loky(self):
        from joblib import Parallel

        parallel = Parallel(n_jobs=self._pool_size, backend="loky", return_as="generator_unordered", batch_size=1,
                            initializer=_worker_init, initargs=(os.getpid(),))
        parallel.__enter__()
        return parallel

    def _close_loky(self, shutdown: bool = True) -> None:
        parallel, self._parallel = self._parallel, None
        if parallel is None:
            return
        pool = getattr(getattr(parallel, "_backend", None), "_workers", None)
        parallel.__exit__(None, None, None)
        if shutdown and pool is not None:
            # joblib keeps loky's pool alive for reuse after the Parallel context; end it here
            # (killed after an exception such as Ctrl-C or SIGTERM, else once its workers finish)
            with contextlib.suppress(Exception):
                pool.shutdown(wait=True, kill_workers=self._failed)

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
        results = self._run([(xs[ids[0]], ids) for ids in todo.values()], xtol)
        try:
            for idx, rec in results:
                self.memo[keys[idx[0]]] = rec
                for n, i in enumerate(idx):
                    self._emit(offset + i, rec, cached=n > 0)
        finally:
            results.close()  # on an error in on_record (a full disk): stop the pool's work now
        return [self.memo[k] for k in keys]

    def _run(self, jobs, xtol):
        if not jobs:
            return
        if self._uses_loky:
            self._size_pool(len(jobs))
        if self._parallel is None:
            for x, ids in jobs:
                yield ids, _evaluate_task(self.spec, x, xtol)
            return
        from joblib import delayed

        pending = dict(enumerate(jobs))  # job number -> (x, ids), until its result is back
        restarts = 0
        while True:
            out = self._parallel([delayed(_tagged_task)(self.spec, x, xtol, n) for n, (x, _) in pending.items()])
            lost: BaseException | None = None
            try:
                for n, rec in out:
                    job = pending.pop(n, None)
                    if job is not None:  # (never twice, whatever the pool hands back)
                        yield job[1], rec
            except _lost_worker_errors() as exc:
                lost = exc
            finally:
                with warnings.catch_warnings():  # joblib warns about the tasks a closed generator cancels
                    warnings.simplefilter("ignore")
                    out.close()
            if not pending:
                return
            # a worker died and broke the pool: joblib has replaced it (what returned is memoised);
            # the rest goes to a new Parallel on it, so that nothing of the broken call leaks in
            restarts += 1
            ctx = self.context
            where = f" in {ctx['stage']} generation {ctx['generation']}" if "stage" in ctx else ""
            codes = _exit_codes(lost) if lost is not None else "unknown"
            if restarts > self.max_restarts:
                raise WorkersLostError(
                    f"worker processes died {restarts} times{where} (exit codes {codes}), so the run stopped; every "
                    "design that finished is journaled: run the same command to resume")
            _log.warning("latchopt: a worker process died%s (exit codes %s); submitting the %d designs not yet "
                         "returned again, on a new pool (%d/%d)", where, codes, len(pending), restarts,
                         self.max_restarts)
            if self.backend == "loky":
                self._close_loky(shutdown=False)
                self._parallel = self._open_loky()

    def _emit(self, index, rec, cached):
        if self.on_record is not None:
            ctx = {k: v for k, v in self.context.items() if k != "offset"}
            self.on_record(ctx, index, rec, cached)


def _tagged_task(spec, x, xtol, tag):
    return tag, _evaluate_task(spec, x, xtol)

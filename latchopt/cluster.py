"""Dask clusters for big studies: an existing scheduler, or a LocalCluster sized to the machine.

latchopt does not schedule anything itself: populations go to dask.distributed through
joblib's dask backend, so memoisation, the journal and checkpoints work as with loky.
A worker that dies mid-generation has its tasks rescheduled on the others by the Dask
scheduler (``distributed.scheduler.allowed-failures``, 3 by default); if the whole cluster
goes, the run stops with an error and resumes from its last checkpoint.
"""

from __future__ import annotations

import contextlib
import os

__all__ = ["dask_client"]


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, n_workers: int | None = None):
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

"""Dask backend: a real LocalCluster (2 workers, loopback), same results as loky, survives a dead worker.

Both start a cluster and run on it: long runs, in the ``slow`` tier (CI runs it)."""

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("distributed")

from conftest import cli, table  # noqa: E402

from latchopt.optimize.parallel import Evaluator  # noqa: E402
from latchopt.optimize.specs import load_problem  # noqa: E402

DATA = Path(__file__).parent / "data"


@pytest.mark.slow  # a dask LocalCluster of 2 workers and a run on it: a long run (~1 min loaded)
def test_dask_run_equals_loky_run(reference, specs, tmp_path):
    out = tmp_path / "dask"
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--backend", "dask")
    assert r.returncode == 0, r.stderr
    pd.testing.assert_frame_equal(table(out), table(reference[0]))


@pytest.mark.slow  # a dask LocalCluster of 2 workers and a run on it: a long run (~1 min loaded)
def test_worker_killed_mid_generation_loses_nothing():
    spec = load_problem(DATA / "tiny-problem.toml")
    rng = np.random.default_rng(7)
    lo, hi = np.array(spec.lower), np.array(spec.upper)
    X = lo + rng.random((6, len(lo))) * (hi - lo)
    with Evaluator(spec, n_jobs=1) as ev:
        expected = [r["threshold_g_mu0.3"] for r in ev(X)]
    with Evaluator(spec, n_jobs=2, backend="dask") as ev:
        victim = sorted(ev._client.scheduler_info()["workers"])[0]
        pid = ev._client.run(os.getpid, workers=[victim])[victim]

        def kill():
            # mid-generation: as soon as the victim is working on a design (not after a fixed
            # delay, which a faster model outruns)
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not ev._client.processing(workers=[victim]).get(victim):
                time.sleep(0.01)
            time.sleep(0.05)
            os.kill(pid, signal.SIGKILL)

        threading.Thread(target=kill, daemon=True).start()
        got = [r["threshold_g_mu0.3"] for r in ev(X)]
        survivors = set(ev._client.scheduler_info()["workers"])
    assert victim not in survivors, "the worker was not killed: the test proved nothing"
    assert got == expected

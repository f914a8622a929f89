import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd
import pytest

from latchopt import SensorDesign


@pytest.fixture(scope="session")
def design2():
    return SensorDesign.named("design2")


@pytest.fixture(scope="session")
def optimum():
    return SensorDesign.named("table4.4")


DATA = Path(__file__).parent / "data"
TIMING = ["seconds", "worker"]


def cli(*args, env=None, cwd=None):
    """Run the CLI; output goes through files, not pipes: worker processes orphaned by a
    SIGKILL would hold pipes open and block the read."""
    e = dict(os.environ)
    e.pop("LATCHOPT_FAULT", None)
    e.pop("LATCHOPT_WORKER_FAULT", None)
    e.update(env or {})
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        p = subprocess.run([sys.executable, "-m", "latchopt", *args], stdout=out, stderr=err, env=e, cwd=cwd,
                           timeout=600)
        out.seek(0)
        err.seek(0)
        return subprocess.CompletedProcess(p.args, p.returncode, out.read(), err.read())


@pytest.fixture(scope="module")
def specs(tmp_path_factory):
    d = tmp_path_factory.mktemp("specs")
    for f in DATA.glob("*.toml"):
        shutil.copy(f, d / f.name)
    return d


@pytest.fixture(scope="module")
def reference(specs, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run"
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out, r


def table(path):
    return pd.read_parquet(path / "evaluations.parquet").drop(columns=TIMING)



"""Shared fixtures, and the test tiers (markers declared in pyproject.toml):

- default (``python -m pytest``): all not marked ``slow`` or ``hours``, on 2 xdist workers (``-n 2``
  in addopts; ``-n 0`` runs in this process, e.g. for ``--pdb``);
- ``-m core``: the model and archive unit tests, no CLI subprocess, no optimisation run;
- ``-m slow``: the 1000-example fuzzers, the hardest case of each scipy transcription of the
  printed equations (tests/test_reference.py, ``_tiered``) and the long runs (fault injection,
  calibration fits, Dask, three of the five kill points, real generations of an archived run).
  CI runs the default tier, then this;
- ``-m hours``: beyond CI's budget, run by hand: the other scipy cases (1-2 min each on a 2-core
  machine, the printed sign() on random2 half an hour or more).

Fixtures that cost a run or a threshold search are session-scoped where nothing mutates what
they return (each xdist worker builds its own), and nothing heavy runs when a module is imported.
"""

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd
import pytest

from latchopt import SensorDesign, latch_threshold


@pytest.fixture(scope="session")
def design2():
    return SensorDesign.named("design2")


@pytest.fixture(scope="session")
def optimum():
    return SensorDesign.named("table4.4")


@pytest.fixture(scope="session")
def optimum_threshold(optimum):
    """The Table 4.4 optimum's first-stop threshold at mu = 0.3 (g), searched once per session."""
    return latch_threshold(optimum, 0.3, criterion="first-stop").threshold_g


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


#: a server of forked CLI runs, one per test process: it imports the CLI once; each request is
#: a child forked from it (pristine: the server runs nothing itself) running `python -m latchopt`
_SERVER = r"""
import json, os, runpy, sys, traceback
import latchopt.cli  # what `python -m latchopt` imports before it runs main()
requests, replies = sys.stdin, os.fdopen(os.dup(1), "w")
for line in requests:
    argv, env, cwd, out, err = json.loads(line)
    sys.stdout.flush(); sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            os.environ.clear()
            os.environ.update(env)
            if cwd:
                os.chdir(cwd)
            null = os.open(os.devnull, os.O_RDONLY)
            os.dup2(null, 0)
            os.close(null)
            for fd, path in ((1, out), (2, err)):
                f = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
                os.dup2(f, fd)
                os.close(f)
            sys.argv = ["-m", *argv]
            try:
                runpy.run_module("latchopt", run_name="__main__", alter_sys=True)
                code = 0
            except SystemExit as exc:
                if exc.code is None or isinstance(exc.code, int):
                    code = exc.code or 0
                else:
                    print(exc.code, file=sys.stderr)
            except BaseException:
                traceback.print_exc()
        finally:
            try:
                sys.stdout.flush(); sys.stderr.flush()
            finally:
                os._exit(code)
    replies.write(json.dumps(os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])) + "\n")
    replies.flush()
"""
_server: dict = {}


def cli_forked(*args, env=None, cwd=None):
    """`cli` without the interpreter start and imports (~2 s a call): the command runs in a child
    forked from a server that imported the CLI once. For the tests of what a command does with its
    files and arguments; `cli` (a fresh interpreter) stays for those of process isolation, the
    numba cache, or processes left behind."""
    import select
    import threading

    e = dict(os.environ)
    e.pop("LATCHOPT_FAULT", None)
    e.pop("LATCHOPT_WORKER_FAULT", None)
    e.update(env or {})
    lock = _server.setdefault("lock", threading.Lock())
    with lock, tempfile.TemporaryDirectory() as d:
        p = _server.get("process")
        if p is None or p.poll() is not None:
            log = _server.setdefault("log", tempfile.TemporaryFile("w+"))
            p = _server["process"] = subprocess.Popen([sys.executable, "-c", _SERVER], stdin=subprocess.PIPE,
                                                      stdout=subprocess.PIPE, stderr=log, text=True)
        out, err = Path(d) / "out", Path(d) / "err"
        argv = [str(a) for a in args]
        p.stdin.write(json.dumps([argv, e, str(cwd) if cwd else None, str(out), str(err)]) + "\n")
        p.stdin.flush()
        ready, _, _ = select.select([p.stdout], [], [], 600)
        line = p.stdout.readline() if ready else ""
        if not line:
            p.kill()
            log = _server["log"]
            log.seek(0)
            raise AssertionError(f"the CLI server gave no answer: {log.read()[-2000:]}")
        return subprocess.CompletedProcess([sys.executable, "-m", "latchopt", *argv], json.loads(line),
                                           out.read_text(), err.read_text())


def cli_many(argvs, env=None, cwd=None):
    """`cli_forked` for many command lines: for the refusals of bad input, where what is tested is
    each command's exit status and its stderr, not a fresh interpreter per command."""
    return [cli_forked(*argv, env=env, cwd=cwd) for argv in argvs]


def pytest_unconfigure(config):
    p = _server.pop("process", None)
    if p is not None:
        p.stdin.close()
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()


@pytest.fixture(scope="module")
def specs(tmp_path_factory):
    d = tmp_path_factory.mktemp("specs")
    for f in DATA.glob("*.toml"):
        shutil.copy(f, d / f.name)
    return d


def _shared(tmp_path_factory, name, build):
    """A directory built once per session, shared by the xdist workers: the first to need it
    builds it (``build(d)`` returns a CLI result), under a lock, in the session's common
    temporary folder; the others wait for it. Returns (directory, CLI result)."""
    import fcntl

    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # shared by the workers of this session
    d = base / name
    with open(base / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = base / f"{name}.json"
        if not done.is_file():
            shutil.rmtree(d, ignore_errors=True)
            d.mkdir()
            r = build(d)
            assert r.returncode == 0, r.stderr
            done.write_text(json.dumps([r.args, r.returncode, r.stdout, r.stderr]))
        args, code, stdout, stderr = json.loads(done.read_text())
    return d, subprocess.CompletedProcess(args, code, stdout, stderr)


@pytest.fixture(scope="session")
def reference(tmp_path_factory):
    """The tiny NSGA-II run, once per session (shared by the xdist workers): (run directory, CLI result).

    Tests read it or copy it (``shutil.copytree``) before changing anything; its spec is a copy
    of its own, so a module that edits its ``specs`` cannot touch it."""
    def build(d):
        for f in DATA.glob("*.toml"):
            shutil.copy(f, d / f.name)
        return cli_forked("run", str(d / "tiny-nsga2.toml"), "--out", str(d / "run"))

    d, r = _shared(tmp_path_factory, "reference", build)
    return d / "run", r


@pytest.fixture(scope="session")
def extended(reference, tmp_path_factory):
    """The reference run extended by a generation (to 4), once per session: (run directory, CLI
    result). Read it or copy it, as `reference`."""
    def build(d):
        shutil.copytree(reference[0].parent, d, dirs_exist_ok=True)
        return cli_forked("run", str(d / "tiny-nsga2.toml"), "--out", str(d / "run"), "--generations", "4")

    d, r = _shared(tmp_path_factory, "extended", build)
    return d / "run", r


def table(path):
    return pd.read_parquet(path / "evaluations.parquet").drop(columns=TIMING)


@pytest.hookimpl(trylast=True)  # after the terminal reporter is configured
def pytest_configure(config):
    """Before any xdist worker starts (in the controller, once per session):

    - create this user's signing key: two CLI runs that both find it missing at the same moment
      could otherwise read it half written (without this the first run of the session creates
      it, in the same place);
    - load the kernel's machine code, compiling it if the numba cache is cold (a fresh clone,
      or an edit of a source it depends on: ~1 min of one core). Else every worker, and every
      CLI run and loky worker they start meanwhile, compiles it at the same time.
    """
    if hasattr(config, "workerinput"):  # an xdist worker: the controller did it
        return
    from latchopt.archive.signature import check_key
    from latchopt.errors import RunError

    try:
        check_key()
    except RunError:  # an unusable key: the runs of the session report it, one line each
        pass
    if getattr(config.option, "numprocesses", None) and not config.option.collectonly:
        import time

        from latchopt import simulate

        t0 = time.perf_counter()
        simulate(SensorDesign.named("design2"), 100.0, 0.3)
        simulate(SensorDesign.named("design2"), 100.0, 0.3, model="1dof-single", criterion="full")
        seconds = time.perf_counter() - t0
        reporter = config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None and seconds > 5:
            reporter.write_line(f"compiled the kernel into the numba cache in {seconds:.0f} s, before the workers")

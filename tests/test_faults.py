"""Faults: a dying loky worker, SIGTERM, a killed main process, stale and reused locks, a full disk.

Each run is the tiny NSGA-II spec (pop 6, 3 generations) on 2 loky workers (``--n-jobs 2``: the
spec itself runs on one, the other tests need no pool) and must end with the
evaluations table of the undisturbed ``reference`` run (timing columns dropped). The processes
of a run are found by an environment tag that its loky workers and resource trackers inherit.
The fault runs are long and in the ``slow`` tier (CI runs it); the lock tests are not.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import DATA, cli, table

from latchopt.archive.rundir import RunDirectory, RunError
from latchopt.optimize.parallel import Evaluator
from latchopt.optimize.specs import load_problem

pytestmark = pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="finds processes through /proc (Linux)")

#: long enough for any process to notice and end; only reached when something is wrong
DEADLINE = 60


def _until(predicate, what):
    end = time.monotonic() + DEADLINE
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.02)
    pytest.fail(f"gave up waiting for {what}")


def _state(pid):
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat[stat.rindex(")") + 2]


def _start_ticks(pid):
    stat = Path(f"/proc/{pid}/stat").read_text()
    return int(stat[stat.rindex(")") + 2:].split()[19])


def _tagged(tag):
    """Live processes (not zombies) whose environment holds ``tag``: a run's main process and its
    loky workers and resource trackers, wherever they were re-parented."""
    needle = f"LATCHOPT_TEST_TAG={tag}".encode()
    found = {}
    for d in os.listdir("/proc"):
        if not d.isdigit() or int(d) == os.getpid():
            continue
        try:
            env = Path(f"/proc/{d}/environ").read_bytes()
            cmd = Path(f"/proc/{d}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if needle in env.split(b"\0") and _state(d) not in (None, "Z"):
            found[int(d)] = cmd
    return found


def _workers(procs):
    return [p for p, cmd in procs.items() if "popen_loky" in cmd]


class Running:
    """The CLI in a subprocess, output through files (see conftest.cli), tagged."""

    def __init__(self, *args, env=None):
        self.tag = uuid.uuid4().hex
        e = dict(os.environ)
        e.pop("LATCHOPT_FAULT", None)
        e.update(env or {}, LATCHOPT_TEST_TAG=self.tag)
        self._out, self._err = tempfile.TemporaryFile("w+"), tempfile.TemporaryFile("w+")
        self.proc = subprocess.Popen([sys.executable, "-m", "latchopt", *args], stdout=self._out,
                                     stderr=self._err, env=e)

    def wait(self):
        rc = self.proc.wait(timeout=600)
        self._out.seek(0)
        self._err.seek(0)
        self.stdout, self.stderr = self._out.read(), self._err.read()
        self._out.close()
        self._err.close()
        return rc


def _generation_rows(out, generation):
    p = out / "evaluations.jsonl"
    lines = p.read_text().splitlines() if p.is_file() else []
    return sum(f'"generation": {generation},' in line and "_event" not in line for line in lines)


def _busy_run(specs, out):
    """A tiny run caught in generation 2 (after its first checkpoint), both workers up."""
    r = Running("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--n-jobs", "2")

    def busy():
        procs = _tagged(r.tag)
        return procs if len(_workers(procs)) == 2 and _generation_rows(out, 2) >= 1 else None

    procs = _until(busy, "two workers and a journaled design of generation 2")
    assert r.proc.poll() is None, "the run ended before it could be disturbed: the test proved nothing"
    return r, procs


def _no_leftovers(tag):
    _until(lambda: not _tagged(tag), "the run's worker processes to end")


def _meta(out):
    return json.loads((out / "run.json").read_text())


def _one_error_line(stderr):
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert "Traceback" not in stderr and len(lines) == 1 and lines[0].startswith("error: "), stderr
    return lines[0]


# ---- a dying loky worker --------------------------------------------------------------------
@pytest.mark.slow  # a tiny run killed or starved on purpose, then resumed: a long run (~15 s idle, ~1 min loaded)
def test_worker_killed_mid_design_is_resubmitted():
    spec = load_problem(DATA / "tiny-problem.toml")
    rng = np.random.default_rng(7)
    lo, hi = np.array(spec.lower), np.array(spec.upper)
    X = lo + rng.random((8, len(lo))) * (hi - lo)
    with Evaluator(spec, n_jobs=1) as ev:
        expected = ev(X)
    seen = []
    with Evaluator(spec, n_jobs=2, on_record=lambda ctx, i, rec, cached: seen.append(i)) as ev:
        ev(X[:2])  # start both workers
        ev.memo.clear()
        ev.context = {}
        seen.clear()
        victim = _workers(_children())[0]

        def kill():
            # mid-design: as soon as the victim is computing (not after a fixed delay)
            end = time.monotonic() + DEADLINE
            while time.monotonic() < end and _state(victim) != "R":
                time.sleep(0.002)
            os.kill(victim, signal.SIGKILL)

        threading.Thread(target=kill, daemon=True).start()
        got = ev(X)
        survivors = _children()
    assert victim not in survivors and _state(victim) in (None, "Z"), "the worker was not killed"
    assert [r["threshold_g_mu0.3"] for r in got] == [r["threshold_g_mu0.3"] for r in expected]
    assert [{k: v for k, v in r.items() if k not in ("seconds", "worker")} for r in got] == \
        [{k: v for k, v in r.items() if k not in ("seconds", "worker")} for r in expected]
    assert sorted(seen) == list(range(8))  # each design reported once, even those run twice


def _children():
    """Live child processes of this one: {pid: command line}."""
    out = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
                cmd = Path(f"/proc/{d}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2:].split()
            if int(fields[1]) == os.getpid() and fields[0] != "Z":
                out[int(d)] = cmd
    return out


@pytest.mark.slow  # a tiny run killed or starved on purpose, then resumed: a long run (~15 s idle, ~1 min loaded)
def test_cli_run_survives_a_dead_worker(reference, specs, tmp_path):
    out = tmp_path / "run"
    tag = uuid.uuid4().hex
    # the worker that starts the 9th design (generation 2) is SIGKILLed
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--n-jobs", "2",
            env={"LATCHOPT_WORKER_FAULT": f"8@{tmp_path / 'ticket'}", "LATCHOPT_TEST_TAG": tag})
    assert r.returncode == 0, r.stderr
    _no_leftovers(tag)  # neither the first pool nor its replacement outlives the run
    assert (tmp_path / "ticket.8").exists(), "no worker was killed: the test proved nothing"
    assert "a worker process died in nsga2 generation 2" in r.stderr and "Traceback" not in r.stderr
    assert "TerminatedWorkerError" not in r.stderr
    pd.testing.assert_frame_equal(table(out), table(reference[0]))
    assert _meta(out)["status"] == "finished"


@pytest.mark.slow  # a tiny run killed or starved on purpose, then resumed: a long run (~15 s idle, ~1 min loaded)
def test_workers_that_keep_dying_stop_the_run_with_one_line_and_it_resumes(reference, specs, tmp_path):
    out = tmp_path / "run"
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--n-jobs", "2",
            env={"LATCHOPT_WORKER_FAULT": f"7:1000@{tmp_path / 'ticket'}"})
    assert r.returncode == 2
    errors = [line for line in r.stderr.splitlines() if line.startswith("error: ")]
    assert "Traceback" not in r.stderr and len(errors) == 1, r.stderr
    assert "worker processes died 4 times in nsga2 generation 2" in errors[0] and "resume" in errors[0]
    assert _meta(out)["status"] == "failed" and not RunDirectory(out).is_live()
    done = pd.read_parquet(out / "evaluations.parquet")
    assert set(done.generation) == {1}
    resumed = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    pd.testing.assert_frame_equal(table(out), table(reference[0]))


# ---- signals to the main process ------------------------------------------------------------
@pytest.mark.slow  # a tiny run killed or starved on purpose, then resumed: a long run (~15 s idle, ~1 min loaded)
def test_sigterm_stops_like_ctrl_c_and_ends_the_workers(reference, specs, tmp_path):
    out = tmp_path / "run"
    r, procs = _busy_run(specs, out)
    os.kill(r.proc.pid, signal.SIGTERM)
    assert r.wait() == 128 + signal.SIGTERM
    assert "interrupted by SIGTERM" in r.stdout and "Traceback" not in r.stderr, r.stderr
    assert _meta(out)["status"] == "interrupted"
    assert not (out / ".lock").exists()
    _no_leftovers(r.tag)
    resumed = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    pd.testing.assert_frame_equal(table(out), table(reference[0]))


@pytest.mark.slow  # a tiny run killed or starved on purpose, then resumed: a long run (~15 s idle, ~1 min loaded)
def test_killed_main_process_leaves_no_workers_and_shows_as_interrupted(reference, specs, tmp_path):
    out = tmp_path / "run"
    r, procs = _busy_run(specs, out)
    assert len(procs) >= 3  # main, two workers (and the resource trackers)
    os.kill(r.proc.pid, signal.SIGKILL)
    assert r.wait() == -signal.SIGKILL
    _no_leftovers(r.tag)  # the workers noticed their parent died
    assert _meta(out)["status"] == "running" and (out / ".lock").exists()  # no chance to say otherwise
    shown = cli("show", str(out))
    assert shown.returncode == 0 and f"status: interrupted (the process {r.proc.pid} is gone)" in shown.stdout
    resumed = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    pd.testing.assert_frame_equal(table(out), table(reference[0]))


# ---- the lock -------------------------------------------------------------------------------
@pytest.fixture
def sleeper():
    p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    yield p
    p.kill()
    p.wait()


@pytest.mark.core
def test_lock_holds_pid_and_start_time(tmp_path):
    rd = RunDirectory(tmp_path / "run")
    rd.acquire()
    lock = json.loads(rd.lock_path.read_text())
    assert lock["pid"] == os.getpid() and lock["start"] == _start_ticks(os.getpid())
    assert rd.owner()["state"] == "live" and rd.is_live()
    rd.release()
    assert rd.owner() is None and not rd.is_live()


def test_live_lock_is_refused_saying_what_to_do(specs, tmp_path, sleeper):
    out = tmp_path / "run"
    out.mkdir()
    lock = out / ".lock"
    lock.write_text(json.dumps({"pid": sleeper.pid, "start": _start_ticks(sleeper.pid), "clock": "proc-stat"}))
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
    assert r.returncode == 2
    line = _one_error_line(r.stderr)
    assert f"in use by process {sleeper.pid}" in line and "wait" in line and f"remove {lock}" in line
    assert json.loads(lock.read_text())["pid"] == sleeper.pid  # untouched
    lock.write_text(str(sleeper.pid))  # the bare pid of older versions
    with pytest.raises(RunError, match=f"in use by process {sleeper.pid}"):
        RunDirectory(out).acquire()


def test_lock_of_a_reused_pid_is_stale_and_taken_over(tmp_path, sleeper):
    rd = RunDirectory(tmp_path / "run")
    rd.path.mkdir()
    # the sleeper runs under the pid of the lock, but it is not the process that wrote it
    rd.lock_path.write_text(json.dumps({"pid": sleeper.pid, "start": _start_ticks(sleeper.pid) - 1,
                                        "clock": "proc-stat"}))
    rd.write_meta({"status": "running", "pid": sleeper.pid})
    assert rd.owner()["state"] == "reused" and not rd.is_live()
    shown = cli("show", str(rd.path))
    assert f"status: interrupted (the process {sleeper.pid} is gone)" in shown.stdout, shown.stdout
    rd.acquire()
    assert json.loads(rd.lock_path.read_text())["pid"] == os.getpid()
    assert "status: running (process" in cli("show", str(rd.path)).stdout  # run.json's pid differs: still live
    rd.release()


@pytest.mark.core
def test_lock_of_a_dead_or_zombie_process_is_stale(tmp_path):
    rd = RunDirectory(tmp_path / "run")
    rd.path.mkdir()
    zombie = subprocess.Popen([sys.executable, "-c", "pass"])
    try:
        _until(lambda: _state(zombie.pid) == "Z", "the child to exit")  # exited, not yet reaped
        for content in (str(zombie.pid), json.dumps({"pid": zombie.pid, "start": _start_ticks(zombie.pid)}), ""):
            rd.lock_path.write_text(content)
            assert not rd.is_live(), content
    finally:
        zombie.wait()
    rd.lock_path.write_text(str(zombie.pid))  # reaped: gone
    assert rd.owner() == {"pid": zombie.pid, "state": "gone"}
    rd.acquire()
    assert rd.owner()["pid"] == os.getpid()
    rd.release()


# ---- a full disk ----------------------------------------------------------------------------
#: runs the CLI with a disk that "fills up" at the FULL_AT-th journal append: that append and
#: every later one fail with ENOSPC, as do writes of run.json if FULL_META is set
_FULL_DISK = """
import errno, os, sys
from latchopt.archive.journal import Journal
from latchopt.archive.rundir import RunDirectory
at, meta = int(os.environ["FULL_AT"]), bool(os.environ.get("FULL_META"))
state = {"n": 0, "full": False}

def full(*a, **k):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))  # as os.write raises it: no file name

def guard(real, counts):
    def method(self, *a, **k):
        if counts:
            state["n"] += 1
            state["full"] = state["full"] or state["n"] >= at
        if state["full"]:
            full()
        return real(self, *a, **k)
    return method

Journal.append = guard(Journal.append, True)
if hasattr(Journal, "append_event"):
    Journal.append_event = guard(Journal.append_event, False)
if meta:
    RunDirectory.write_meta = guard(RunDirectory.write_meta, False)
from latchopt.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _cli_full_disk(*args, env):
    e = dict(os.environ)
    e.pop("LATCHOPT_FAULT", None)
    e.update(env)
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        p = subprocess.run([sys.executable, "-c", _FULL_DISK, *args], stdout=out, stderr=err, env=e, timeout=600)
        out.seek(0)
        err.seek(0)
        return subprocess.CompletedProcess(p.args, p.returncode, out.read(), err.read())


def _check_disk_full_error(r, out):
    assert r.returncode == 2
    line = _one_error_line(r.stderr)
    assert line.startswith(f"error: {out}") and "no space left on device" in line
    assert "nothing already journaled is lost" in line and line.endswith("free space and run the same command to "
                                                                         "resume")


@pytest.mark.slow  # a tiny run killed or starved on purpose, then resumed: a long run (~15 s idle, ~1 min loaded)
@pytest.mark.parametrize("meta_too", [False, True], ids=["journal-full", "run.json-too"])
def test_full_disk_stops_with_one_line_and_resumes(reference, specs, tmp_path, meta_too):
    out = tmp_path / "run"
    env = {"FULL_AT": "9"} | ({"FULL_META": "1"} if meta_too else {})
    r = _cli_full_disk("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), env=env)
    _check_disk_full_error(r, out)
    rows = RunDirectory(out).journal.read()
    assert len(getattr(rows, "rows", rows)) == 8  # every design that completed before the disk filled
    meta = _meta(out)
    if meta_too:  # "failed" could not be recorded: the lock says the process is gone
        assert meta["status"] == "running"
        shown = cli("show", str(out))
        assert f"status: interrupted (the process {meta['pid']} is gone)" in shown.stdout, shown.stdout
    else:
        assert meta["status"] == "failed"
    assert not RunDirectory(out).is_live()
    resumed = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    pd.testing.assert_frame_equal(table(out), table(reference[0]))


def _mount_tmpfs(path, size):
    if shutil.which("mount") is None or os.geteuid() != 0:
        pytest.skip("needs root to mount a small tmpfs")
    path.mkdir()
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True)
    if p.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {p.stderr.decode().strip()}")


@pytest.mark.slow  # a tiny run killed or starved on purpose, then resumed: a long run (~15 s idle, ~1 min loaded)
def test_really_full_disk(reference, specs, tmp_path):
    disk = tmp_path / "disk"
    _mount_tmpfs(disk, "48k")  # holds a generation or so of this run, not three
    try:
        out = disk / "run"
        r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
        _check_disk_full_error(r, out)
        assert not RunDirectory(out).is_live()
        assert "running (process" not in cli("show", str(out)).stdout
        subprocess.run(["mount", "-o", "remount,size=10m", str(disk)], check=True)
        resumed = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
        assert resumed.returncode == 0, resumed.stderr
        pd.testing.assert_frame_equal(table(out), table(reference[0]))
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)

"""A run directory: its paths, its lock, ``run.json`` and its sessions, atomic writes.

Layout of ``runs/<name>/``::

    evaluations.jsonl    append-only journal, one line per population member as it completes
                         (:mod:`latchopt.archive.journal`)
    evaluations.parquet  the journal as a table, rebuilt from it after each generation
    generations.parquet  one row per generation
    result.parquet/.csv  optimum (one objective) or non-dominated feasible front
                         (:mod:`latchopt.archive.tables`)
    run.json             resolved spec, seed, versions, git commit, times, status, command,
                         and one record per session
    checkpoint.pkl       the pymoo algorithm after the last completed generation
                         (:mod:`latchopt.archive.checkpoint`)
    .lock                pid of the process running this directory

The journal is the source of truth: it alone rebuilds the memo on resume.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import subprocess
import sys
from pathlib import Path

from ..errors import RunError
from .atomic import atomic_write_bytes
from .journal import Journal
from .tables import Tables

__all__ = ["RunDirectory", "RunError", "git_commit", "package_versions"]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


#: the checkout this latchopt runs from: sessions record its commit, wherever the run directory is
_CHECKOUT = Path(__file__).resolve().parents[2]


def git_commit(root: Path) -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def package_versions() -> dict:
    import importlib.metadata as md

    out = {"python": sys.version.split()[0]}
    for name in ("latchopt", "numpy", "scipy", "numba", "pymoo", "pandas", "joblib", "dill"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    return out


class RunDirectory:
    """One run's directory. ``journal`` and ``tables`` are its evaluation journal and tables."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.journal = Journal(self.path / "evaluations.jsonl")
        self.tables = Tables(self.path)

    # ---- paths --------------------------------------------------------------------------
    @property
    def checkpoint(self) -> Path:
        return self.path / "checkpoint.pkl"

    @property
    def run_json(self) -> Path:
        return self.path / "run.json"

    @property
    def lock_path(self) -> Path:
        return self.path / ".lock"

    def exists(self) -> bool:
        return self.run_json.is_file() or self.journal.path.is_file() or self.checkpoint.is_file()

    # ---- lock ---------------------------------------------------------------------------
    def acquire(self) -> None:
        self.path.mkdir(parents=True, exist_ok=True)
        for _ in range(2):
            try:
                fd = os.open(self.lock_path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    pid = int(self.lock_path.read_text().strip() or 0)
                except (OSError, ValueError):
                    pid = 0
                if pid and _pid_alive(pid) and pid != os.getpid():
                    raise RunError(f"{self.path} is in use by process {pid} (lock file {self.lock_path}); "
                                   "wait for it to finish or stop it, or use --out for another directory") from None
                self.lock_path.unlink(missing_ok=True)  # stale lock of a dead process
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(str(os.getpid()))
            return
        raise RunError(f"could not take the lock {self.lock_path}")  # pragma: no cover

    def release(self) -> None:
        try:
            if self.lock_path.read_text().strip() == str(os.getpid()):
                self.lock_path.unlink()
        except OSError:
            pass

    # ---- run.json -----------------------------------------------------------------------
    def read_meta(self) -> dict:
        if not self.run_json.is_file():
            return {}
        try:
            return json.loads(self.run_json.read_text())
        except json.JSONDecodeError as exc:
            raise RunError(f"{self.run_json} is corrupt ({exc}); move the directory aside or use --fresh") from None

    def write_meta(self, meta: dict) -> None:
        atomic_write_bytes(self.run_json, (json.dumps(meta, indent=2, default=str) + "\n").encode())

    def begin_session(self, meta: dict, *, command: str, from_generation: int, **identity) -> dict:
        """``meta`` updated for a new session of this run (not written).

        Appends a session record (start time, command, git commit, first generation) so an
        extended or resumed run says which code made which generations, and sets status
        "running" with this pid. ``identity`` (name, fingerprint, spec, seed) is stored as is.
        """
        now = _dt.datetime.now(_dt.timezone.utc).isoformat()
        meta = dict(meta) if meta else {"started": now, "resumed": []}
        if meta.get("status") in ("running", "interrupted", "finished"):
            meta.setdefault("resumed", []).append(now)
        if "sessions" not in meta and meta.get("git_commit"):
            # archives written before sessions were recorded: keep what run.json said last
            meta["sessions"] = [{"started": meta.get("started"), "command": meta.get("command"),
                                 "git_commit": meta.get("git_commit"), "from_generation": None,
                                 "note": "last session before per-session records"}]
        commit = git_commit(_CHECKOUT)
        meta.setdefault("sessions", []).append({"started": now, "command": command, "git_commit": commit,
                                                "from_generation": from_generation})
        meta.update(identity, versions=package_versions(), git_commit=commit, status="running", command=command,
                    pid=os.getpid())
        return meta

    def end_session(self, status: str, **fields) -> None:
        """Record how this session ended ("finished", "interrupted", "failed") in run.json.

        "failed" is only recorded over this process's own "running" status.
        """
        meta = self.read_meta() if self.run_json.is_file() else {}
        if not meta:
            return
        if status == "failed" and not (meta.get("status") == "running" and meta.get("pid") == os.getpid()):
            return
        meta.update(fields, status=status)
        if status != "failed":
            meta[status] = _dt.datetime.now(_dt.timezone.utc).isoformat()  # "finished": <time>
        self.write_meta(meta)

    # ---- moving aside -------------------------------------------------------------------
    def move_aside(self) -> Path:
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        target = self.path.with_name(f"{self.path.name}.old-{stamp}")
        n = 1
        while target.exists():
            target = self.path.with_name(f"{self.path.name}.old-{stamp}-{n}")
            n += 1
        self.path.rename(target)
        return target

"""Run directories: journal, Parquet tables, run.json, atomic checkpoints, lock.

Layout of ``runs/<name>/``::

    evaluations.jsonl    append-only journal, one line per population member as it completes
    evaluations.parquet  the journal as a table (rewritten atomically after each generation)
    generations.parquet  one row per generation
    result.parquet/.csv  optimum (one objective) or non-dominated feasible front
    run.json             resolved spec, seed, versions, git commit, times, status, command
    checkpoint.pkl       dill of the pymoo algorithm after the last completed generation
    .lock                pid of the process running this directory

The journal is the source of truth: it alone rebuilds the memo on resume.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd

__all__ = ["RunDirectory", "RunError", "atomic_write_bytes", "CHECKPOINT_FORMAT"]

CHECKPOINT_FORMAT = 1


class RunError(RuntimeError):
    """A run directory cannot be used as asked; the message says what to do."""


def atomic_write_bytes(path: Path, data: bytes, fault=None) -> None:
    """Write via a temp file in the same directory, fsync, rename (atomic on POSIX)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            half = len(data) // 2
            fh.write(data[:half])
            if fault is not None:
                fault("checkpoint-write")  # test hook: die with half a temp file on disk
            fh.write(data[half:])
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; results are meant to be shared
        os.replace(tmp, path)
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _atomic_parquet(df: pd.DataFrame, path: Path) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    os.close(fd)
    try:
        df.to_parquet(tmp, index=False)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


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
    def __init__(self, path: str | Path):
        self.path = Path(path)

    # ---- paths --------------------------------------------------------------------------
    @property
    def journal(self) -> Path:
        return self.path / "evaluations.jsonl"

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
        return self.run_json.is_file() or self.journal.is_file() or self.checkpoint.is_file()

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

    # ---- journal ------------------------------------------------------------------------
    def append(self, row: dict) -> None:
        line = json.dumps(row, default=float) + "\n"
        with open(self.journal, "a") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())

    def read_journal(self) -> list[dict]:
        if not self.journal.is_file():
            return []
        rows = []
        with open(self.journal) as fh:
            for line in fh:
                try:
                    rows.append(json.loads(line))
                except json.JSONDecodeError:
                    break  # a line cut by a kill: everything before it is intact
        return rows

    def repair_journal(self, rows: list[dict]) -> None:
        """Rewrite the journal with only intact lines (after a kill mid-line)."""
        data = "".join(json.dumps(r, default=float) + "\n" for r in rows).encode()
        atomic_write_bytes(self.journal, data)

    # ---- tables -------------------------------------------------------------------------
    def write_table(self, name: str, df: pd.DataFrame, csv: bool = False) -> None:
        _atomic_parquet(df, self.path / f"{name}.parquet")
        if csv:
            tmp = self.path / f".{name}.csv.tmp"
            df.to_csv(tmp, index=False)
            os.replace(tmp, self.path / f"{name}.csv")

    def read_table(self, name: str) -> pd.DataFrame | None:
        p = self.path / f"{name}.parquet"
        return pd.read_parquet(p) if p.is_file() else None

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

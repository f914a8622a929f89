"""Atomic file replacement: write a temp file in the same directory, fsync, rename.

A reader (or a process killed half-way) sees the old file or the new one, never a mix.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import tempfile
from pathlib import Path
from typing import Callable

import pandas as pd

__all__ = ["atomic_write_bytes", "atomic_write_parquet", "dated_name", "set_aside_file"]


def dated_name(path: Path, why: str) -> Path:
    """``path`` with ``.<why>-<YYYYmmdd-HHMMSS>[-n]`` appended, not yet taken: where a file or
    directory is set aside (nothing in a run directory is deleted)."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    target = path.with_name(f"{path.name}.{why}-{stamp}")
    n = 1
    while target.exists():
        target = path.with_name(f"{path.name}.{why}-{stamp}-{n}")
        n += 1
    return target


def set_aside_file(path: Path, stamp: str, why: str = "old") -> Path:
    """Move the file ``path`` to ``<stem>.<why>-<stamp>[-n]<suffix>`` (the suffix kept, so it
    still opens as what it is), a name not yet taken: hard-linked first, which never replaces a
    file (two processes setting aside at once keep both), then unlinked. Returns the new path."""
    n = 0
    while True:
        aside = path.with_name(f"{path.stem}.{why}-{stamp}{f'-{n}' if n else ''}{path.suffix}")
        try:
            os.link(path, aside)
        except FileExistsError:
            n += 1
            continue
        except OSError:  # no hard links on this file system: a rename, the name checked just before
            if aside.exists():
                n += 1
                continue
            os.rename(path, aside)
            return aside
        path.unlink()
        return aside


def atomic_write_bytes(path: Path, data: bytes, fault: Callable[[str], None] | None = None) -> None:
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


def atomic_write_parquet(df: pd.DataFrame, path: Path) -> None:
    """``df.to_parquet`` (no index), replacing ``path`` atomically."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    os.close(fd)
    try:
        # page checksums: a flipped byte is found on read (``Tables.read`` verifies them)
        df.to_parquet(tmp, index=False, write_page_checksum=True)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise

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
    checkpoint.json      the search state after the last completed generation, as data
                         (:mod:`latchopt.archive.checkpoint`); older runs may hold a
                         checkpoint.pkl, which is never loaded
    .lock                who runs this directory: JSON {"pid", "start", "clock", "host", "since"}
                         (:meth:`RunDirectory.owner`); older versions wrote a bare pid

The journal is the source of truth: it alone rebuilds the memo on resume.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import re
import socket
import subprocess
import sys
from pathlib import Path

from ..errors import RunError
from ..paths import CHECKOUT
from .atomic import atomic_write_bytes, dated_name
from .checkpoint import CHECKPOINT_NAME, LEGACY_CHECKPOINT_NAME
from .journal import Journal
from .tables import Tables

__all__ = ["RunDirectory", "RunError", "git_commit", "package_versions", "machine"]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _probe(pid: int) -> tuple[bool, dict]:
    """Whether process ``pid`` exists (a zombie counts as gone) and, where it can be read, when it
    started: ``{"start": ..., "clock": ...}``, which differs for a later process given the same pid.

    Linux: field 22 of /proc/<pid>/stat (clock ticks since boot); elsewhere psutil's create_time
    if psutil is installed; else only whether the pid exists.
    """
    if os.path.isdir("/proc/self"):
        try:
            with open(f"/proc/{pid}/stat", "rb") as fh:
                data = fh.read()
            fields = data[data.rindex(b")") + 2:].split()  # after "(comm)", which may hold spaces
            if fields[0] == b"Z":
                return False, {}
            return True, {"start": int(fields[19]), "clock": "proc-stat"}
        except FileNotFoundError:
            return False, {}
        except (OSError, ValueError, IndexError):
            pass
    try:
        import psutil
    except ImportError:
        return _pid_alive(pid), {}
    try:
        proc = psutil.Process(pid)
        if proc.status() == psutil.STATUS_ZOMBIE:
            return False, {}
        return True, {"start": round(proc.create_time(), 3), "clock": "psutil"}
    except psutil.NoSuchProcess:
        return False, {}
    except psutil.Error:
        return _pid_alive(pid), {}


#: run.json keys latchopt reads, and the types they must have
_META_TYPES: dict[str, type | tuple[type, ...]] = {
    "name": str, "fingerprint": str, "status": str, "command": str, "spec": dict, "sessions": list,
    "resumed": list, "generations_done": int, "evaluations": int, "pid": int, "seed": int, "criterion": str,
    "run_id": str, "journal": dict, "signature": dict, "renames": list,
}


def _meta_problem(meta) -> str:
    if not isinstance(meta, dict):
        return f"it holds a JSON {type(meta).__name__}, not an object"
    for key, kind in _META_TYPES.items():
        v = meta.get(key)
        if v is not None and (not isinstance(v, kind) or (kind is int and isinstance(v, bool))):
            return f"{key} = {str(v)[:40]!r} has the wrong type ({getattr(kind, '__name__', kind)} expected)"
    for key in ("spec", "sessions", "renames"):
        if key in meta and not isinstance(meta[key], _META_TYPES[key]):  # None included
            return f"{key} = {str(meta[key])[:40]!r} has the wrong type"
    sessions = meta.get("sessions") or []
    if not all(isinstance(x, dict) and isinstance(x.get("platform", {}), dict) for x in sessions):
        return "sessions holds something other than session records"
    if not all(isinstance(x.get("renamed_from", ""), str) and x.get("renamed_from", "x") for x in sessions):
        return "a session's renamed_from is not a name"
    renames = meta.get("renames") or []
    if not all(isinstance(x, dict) and all(isinstance(x.get(k), str) and x.get(k) for k in ("from", "to", "at"))
               for x in renames):
        return "renames holds something other than rename records (from, to, at)"
    spec = meta.get("spec") or {}
    problem = spec.get("problem", {})
    if not isinstance(problem, dict):
        return "spec.problem is not an object"
    for key in ("objectives", "mu", "variables"):
        v = problem.get(key)
        if v is not None and not (isinstance(v, list) and all(isinstance(x, (str, int, float)) and
                                                               not isinstance(x, bool) for x in v)):
            return f"spec.problem.{key} is not a list of names or numbers"
    if not all(isinstance(o, str) for o in problem.get("objectives", [])):
        return "spec.problem.objectives holds something other than names"
    if not all(isinstance(m, (int, float)) for m in problem.get("mu", [])):
        return "spec.problem.mu holds something other than numbers"
    return ""


def _parse_lock(text: str) -> dict:
    """A lock file's content: the JSON of this version, or the bare pid of older ones ({} if neither)."""
    text = text.strip()
    try:
        data = json.loads(text) if text.startswith("{") else {"pid": int(text)}
    except (ValueError, RecursionError):
        return {}
    return data if isinstance(data, dict) and isinstance(data.get("pid"), int) and data["pid"] > 0 else {}


def _lock_state(lock: dict) -> str:
    """"live", "gone", "reused" (the pid now belongs to a later process) or "elsewhere" (another host)."""
    if not lock:
        return "gone"  # empty or unreadable: a process that died while writing it (it is written whole)
    if lock.get("host") not in (None, socket.gethostname()):
        return "elsewhere"
    alive, start = _probe(lock["pid"])
    if not alive:
        return "gone"
    if "start" in lock and start and lock.get("clock") == start["clock"] and lock["start"] != start["start"]:
        return "reused"
    return "live"




def git_commit(root: Path) -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def package_versions() -> dict:
    import importlib.metadata as md

    out = {"python": sys.version.split()[0]}
    for name in ("latchopt", "numpy", "scipy", "numba", "pymoo", "pandas", "pyarrow", "joblib"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    return out


def machine() -> dict:
    """Where this process runs: CPU model, the vector flags that change floating point, OS."""
    cpu, flags = "", list[str]()
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and not cpu:
                    cpu = value.strip()
                elif key.strip() in ("flags", "Features") and not flags:
                    flags = sorted(set(value.split()) & _FP_FLAGS)
    except OSError:
        pass
    return {"machine": platform.machine(), "cpu": cpu or platform.processor(), "flags": flags,
            "system": platform.system(), "python": platform.python_version()}


#: CPU features that change which floating-point code paths numpy and numba take
_FP_FLAGS = frozenset({"sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "asimd", "sve"})


class RunDirectory:
    """One run's directory. ``journal`` and ``tables`` are its evaluation journal and tables."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.journal = Journal(self.path / "evaluations.jsonl")
        self.tables = Tables(self.path)

    # ---- paths --------------------------------------------------------------------------
    @property
    def checkpoint(self) -> Path:
        return self.path / CHECKPOINT_NAME

    @property
    def legacy_checkpoint(self) -> Path:
        """A format-1 (pickle) checkpoint of an older run: never loaded."""
        return self.path / LEGACY_CHECKPOINT_NAME

    @property
    def run_json(self) -> Path:
        return self.path / "run.json"

    @property
    def lock_path(self) -> Path:
        return self.path / ".lock"

    def exists(self) -> bool:
        return (self.run_json.is_file() or self.journal.path.is_file() or self.checkpoint.is_file()
                or self.legacy_checkpoint.is_file())

    # ---- lock ---------------------------------------------------------------------------
    def owner(self) -> dict | None:
        """Who holds the lock, or None without a lock file.

        ``{"pid", "state", ...}`` with what the lock file says (start time, host) and ``state``:
        "live" (that process still runs, with the same start time where it was recorded),
        "gone" (no such process), "reused" (the pid is now another, later process) or
        "elsewhere" (another host: cannot be checked, so counted as live).
        """
        try:
            lock = _parse_lock(self.lock_path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError):
            lock = {}
        return {"pid": None, **lock, "state": _lock_state(lock)}

    def is_live(self) -> bool:
        """True while a process (this one or another) runs this directory."""
        owner = self.owner()
        return owner is not None and owner["state"] in ("live", "elsewhere")

    def acquire(self) -> None:
        """Take the lock, or raise RunError saying who holds it and what to do.

        A lock of a process that is gone, or whose pid now belongs to another process, is
        taken over. The lock file appears whole (linked from a complete temp file), so a
        reader never sees it half-written.
        """
        self.path.mkdir(parents=True, exist_ok=True)
        _, start = _probe(os.getpid())
        since = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        mine = json.dumps({"pid": os.getpid(), **start, "host": socket.gethostname(), "since": since}) + "\n"
        for _ in range(5):
            if self._link_lock(mine):
                return
            try:
                seen = self.lock_path.read_bytes()
            except FileNotFoundError:
                continue
            lock = _parse_lock(seen.decode(errors="replace"))
            state = _lock_state(lock)
            if lock.get("pid") == os.getpid() and state == "live":
                state = "mine"  # taken again by this process (--fresh releases and re-takes it)
            if state in ("live", "elsewhere"):
                host = f" on {lock['host']}" if state == "elsewhere" else ""
                since_s = f", running since {lock['since']}" if lock.get("since") else ""
                raise RunError(
                    f"{self.path} is in use by process {lock['pid']}{host}{since_s} (lock file {self.lock_path}): "
                    "wait for it to finish or stop it (it saves what is done), or use --out DIR for another "
                    f"directory. If you are sure that process is gone, remove {self.lock_path} and run again")
            self._take_over(seen)
        raise RunError(f"could not take the lock {self.lock_path}: other processes keep taking it")  # pragma: no cover

    def _link_lock(self, content: str) -> bool:
        """Create the lock file with ``content`` unless it exists (False then)."""
        tmp = self.path / f".lock.{os.getpid()}.tmp"
        try:
            if os.path.lexists(tmp):  # a leftover of a killed process, or a planted link: never written through
                os.unlink(tmp)
            fd = os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY | os.O_NOFOLLOW, 0o644)
            with os.fdopen(fd, "w") as fh:
                fh.write(content)
            try:
                os.link(tmp, self.lock_path)
            except FileExistsError:
                return False
            except OSError:  # no hard links on this file system: exclusive create instead
                try:
                    fd = os.open(self.lock_path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
                except FileExistsError:
                    return False
                with os.fdopen(fd, "w") as fh:
                    fh.write(content)
            return True
        finally:
            tmp.unlink(missing_ok=True)

    def _take_over(self, stale: bytes) -> None:
        """Remove the lock file if it still holds ``stale`` (not a lock another process just made)."""
        grave = self.path / f".lock.stale-{os.getpid()}"
        try:
            os.rename(self.lock_path, grave)
        except FileNotFoundError:
            return
        if grave.read_bytes() != stale:  # another process took it over first: give it back
            try:
                os.link(grave, self.lock_path)
            except OSError:
                pass
        grave.unlink(missing_ok=True)

    def release(self) -> None:
        """Remove the lock if this process holds it."""
        try:
            if _parse_lock(self.lock_path.read_text()).get("pid") == os.getpid():
                self.lock_path.unlink()
        except OSError:
            pass

    # ---- run.json -----------------------------------------------------------------------
    def read_meta(self) -> dict:
        """run.json, checked for the types latchopt reads from it ({} when there is none)."""
        if not self.run_json.is_file():
            return {}
        try:
            meta = json.loads(self.run_json.read_bytes())
        except (ValueError, RecursionError) as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
            raise RunError(f"{self.run_json} is corrupt ({type(exc).__name__}: {str(exc)[:120]}); "
                           "move the directory aside or use --fresh") from None
        problem = _meta_problem(meta)
        if problem:
            raise RunError(f"{self.run_json} is corrupt ({problem}); move the directory aside or use --fresh")
        return meta

    def write_meta(self, meta: dict) -> None:
        atomic_write_bytes(self.run_json, (json.dumps(meta, indent=2, default=str) + "\n").encode())

    def begin_session(self, meta: dict, *, command: str, from_generation: int, renamed_from: str | None = None,
                      **identity) -> dict:
        """``meta`` updated for a new session of this run (not written).

        Appends a session record (start time, command, git commit, first generation) so an
        extended or resumed run says which code made which generations, and sets status
        "running" with this pid. ``identity`` (name, fingerprint, spec, seed) is stored as is.
        ``renamed_from``: the name run.json held before this session, when the run was renamed.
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
        commit = git_commit(CHECKOUT)  # the code that ran, wherever the run directory is
        versions = package_versions()
        session = {"started": now, "command": command, "git_commit": commit, "from_generation": from_generation,
                   "platform": machine(), "versions": versions}
        if renamed_from is not None:
            session["renamed_from"] = renamed_from
        meta.setdefault("sessions", []).append(session)
        meta.update(identity, versions=versions, git_commit=commit, status="running", command=command,
                    pid=os.getpid())
        return meta

    def record_rename(self, *, name: str, spec: dict, command: str) -> dict:
        """Give a finished run a new name in run.json, recording the old one; the new meta.

        A run's name is outside its fingerprint, so ``git mv runs/OLD runs/NEW`` (with its spec
        file) moves an archive; only run.json's ``name`` and ``spec`` say the old name. They
        change here, with a ``renames`` record (from, to, time, command); the journal, the
        checkpoint and the tables are not touched. Hold the lock.
        """
        meta = self.read_meta()
        if not (isinstance(meta.get("name"), str) and meta["name"]):
            raise RunError(f"{self.run_json} is corrupt (it names no run: name = {str(meta.get('name'))[:40]!r}); "
                           "nothing was changed. Restore it from a copy")
        now = _dt.datetime.now(_dt.timezone.utc).isoformat()
        meta.setdefault("renames", []).append({"from": meta.get("name"), "to": name, "at": now, "command": command,
                                               "git_commit": git_commit(CHECKOUT)})
        meta.update(name=name, spec=spec)
        self.write_meta(meta)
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
        """Rename the whole directory to ``<name>.old-<time>`` (``--fresh``); returns the new path."""
        target = dated_name(self.path, "old")
        self.path.rename(target)
        return target

    def set_aside(self, path: Path, why: str) -> Path:
        """Rename one file of the directory to ``<file>.<why>-<time>``; returns the new path."""
        target = dated_name(Path(path), why)
        os.replace(path, target)
        return target

    def check_no_links(self) -> None:
        """Refuse a run directory holding symbolic links: latchopt would write through them."""
        if not self.path.is_dir():
            return
        links = sorted(p.name for p in self.path.iterdir() if p.is_symlink())
        if links:
            raise RunError(f"{self.path} holds symbolic links ({', '.join(links[:3])}"
                           f"{', ...' if len(links) > 3 else ''}), which writes would follow out of the run "
                           "directory; nothing was changed. Replace them with the files themselves")

    def is_empty(self) -> bool:
        """Nothing in the directory but (perhaps) a lock: a run that is just starting."""
        return not self.path.exists() or all(p == self.lock_path for p in self.path.iterdir())

    def holds_run(self, name: str) -> bool:
        """True when run.json says this directory holds the run ``name``."""
        try:
            meta = self.read_meta()
        except RunError:
            return False
        return bool(meta) and meta.get("name") == name

    def stale_temp_files(self) -> list[Path]:
        """Half-written temp files of the atomic writes of a killed process (and only those)."""
        return [p for p in self.path.glob("*.tmp") if _TEMP.fullmatch(p.name)]


#: temp names of atomic_write_* (``<file>.<random>.tmp``) and Tables.write's CSV (``.<table>.csv.tmp``)
_TEMP = re.compile(r"^((run\.json|checkpoint\.json|checkpoint\.pkl(\.hmac)?|(evaluations|generations|result)\.parquet)"
                   r"\.[a-z0-9_]{8}|\.(evaluations|generations|result)\.csv)\.tmp$")  # mkstemp: 8 of [a-z0-9_]



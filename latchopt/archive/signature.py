"""An optional signature of a run: provenance, never a gate.

The journal's chain (:mod:`latchopt.archive.journal`) catches accidents and partial edits
without any secret. A consistent forgery of a whole run, every chain value recomputed, can
only be told apart by a secret: each session that ends signs the run's identity and its
journal's chain head with a per-user key, and ``verify`` reports the run as "signed here"
(this user's key, and it matches), "signed elsewhere" (another key: another user or
machine), "unsigned", or a problem (this user's key, and it does not match). Nothing is
refused for being unsigned or signed elsewhere: runs travel.

The key: 32 random bytes in ``$LATCHOPT_KEY_FILE``, else ``$XDG_CONFIG_HOME/latchopt/
checkpoint.key``, else ``~/.config/latchopt/checkpoint.key``; created 0600 on first use. It
is checked (a regular file, exactly 32 bytes, readable by its owner only) before any run
starts (:func:`check_key`), so a bad key costs no computation.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import stat
from pathlib import Path

from ..errors import RunError

__all__ = ["key_path", "check_key", "sign", "signature_status", "KEY_BYTES"]

KEY_BYTES = 32


def key_path() -> Path:
    """Where this user's signing key lives (see the module docstring)."""
    explicit = os.environ.get("LATCHOPT_KEY_FILE")
    if explicit:
        return Path(explicit)
    config = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return Path(config) / "latchopt" / "checkpoint.key"


def _bad(path: Path, why: str) -> RunError:
    return RunError(f"the signing key {path} {why}; fix it, or point LATCHOPT_KEY_FILE at another file "
                    "(a missing file is created)")


def check_key(create: bool = True) -> bytes | None:
    """This user's key, checked (RunError, one line, when it is unusable); None if it does not
    exist and ``create`` is False."""
    path = key_path()
    try:
        st = os.stat(path)
    except FileNotFoundError:
        if not create:
            return None
        try:
            path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:  # another process made it first
            return check_key(create=False)
        except OSError as exc:
            raise _bad(path, f"cannot be created ({exc.strerror or exc})") from None
        with os.fdopen(fd, "wb") as fh:
            fh.write(secrets.token_bytes(KEY_BYTES))
        return check_key(create=False)
    except OSError as exc:
        raise _bad(path, f"cannot be read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise _bad(path, "is not a regular file")
    if st.st_size != KEY_BYTES:
        raise _bad(path, f"holds {st.st_size} bytes, not {KEY_BYTES}")
    if st.st_mode & 0o077:
        raise _bad(path, f"can be read by others (mode {stat.S_IMODE(st.st_mode):04o}); chmod 600 it")
    try:
        return path.read_bytes()
    except OSError as exc:
        raise _bad(path, f"cannot be read ({exc.strerror or exc})") from None


def _key_id(key: bytes) -> str:
    return hashlib.sha256(b"latchopt-key-id\n" + key).hexdigest()[:16]


def _mac(key: bytes, run_id: str, lines: int, head: str) -> str:
    return hmac.new(key, f"{run_id}\n{lines}\n{head}".encode(), hashlib.sha256).hexdigest()


def sign(run_id: str, lines: int, head: str) -> dict:
    """The signature record of a run's journal prefix, for run.json."""
    key = check_key(create=True)
    assert key is not None
    return {"key_id": _key_id(key), "lines": lines, "head": head, "hmac": _mac(key, run_id, lines, head)}


def signature_status(record, run_id: str | None, chain: dict[int, str]) -> tuple[str, bool]:
    """(what ``verify`` says of a run.json signature record, whether that is a problem)."""
    if not record:
        return "unsigned", False
    if not (isinstance(record, dict) and isinstance(record.get("key_id"), str) and isinstance(record.get("hmac"), str)
            and isinstance(record.get("lines"), int) and isinstance(record.get("head"), str)):
        return "run.json's signature record is malformed", True
    try:
        key = check_key(create=False)
    except RunError as exc:
        return f"the signature cannot be checked: {exc}", False
    if key is None or record["key_id"] != _key_id(key):
        return f"signed elsewhere (key {record['key_id']}), not checkable here", False
    if chain.get(record["lines"]) != record["head"]:
        return f"signed here, but the journal's line {record['lines']} is not the one that was signed", True
    if not hmac.compare_digest(record["hmac"], _mac(key, str(run_id), record["lines"], record["head"])):
        return "signed here, but the signature does not match: run.json or the journal was forged", True
    return f"signed here (journal lines 1-{record['lines']})", False

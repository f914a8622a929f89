"""``checkpoint.pkl``: the pymoo algorithm after the last completed generation, and its trust.

A checkpoint is a cache of the search state, written atomically after each generation: a dill
pickle of ``{"format", "latchopt", "fingerprint", "generation", "algorithm"}``. Unpickling
runs code, so a checkpoint is only ever unpickled when this installation wrote it:

* Trust model. Beside ``checkpoint.pkl`` lies ``checkpoint.pkl.hmac``, the HMAC-SHA256 of the
  checkpoint's bytes under a key that never leaves this user's account (32 random bytes in
  ``$LATCHOPT_KEY_FILE``, else ``$XDG_CONFIG_HOME/latchopt/checkpoint.key``, else
  ``~/.config/latchopt/checkpoint.key``; created 0600 on first use). A checkpoint whose digest
  is missing or wrong (written elsewhere, copied from someone else's run, or tampered with)
  is never unpickled: the runner rebuilds the search state by replaying the journal through
  the seeded algorithm instead (:mod:`latchopt.optimize.runner`).
* A trusted checkpoint must also agree with the journal: same spec fingerprint, and a
  generation the journal has completed (one behind when the process died while writing it;
  the runner replays the rest). A checkpoint ahead of the journal is refused.

Checkpoints written before they were signed (the archives in ``runs/``, which also name
classes by the module paths of before the package was regrouped) are never unpickled: their
runs resume by replaying the journal, which reproduces the archived state exactly.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from ..errors import RunError
from .atomic import atomic_write_bytes

__all__ = ["CHECKPOINT_FORMAT", "save_checkpoint", "load_checkpoint", "checkpoint_trust", "key_path", "Trust"]

CHECKPOINT_FORMAT = 1

_KEY_BYTES = 32


def key_path() -> Path:
    """Where this user's checkpoint key lives (see the module docstring)."""
    explicit = os.environ.get("LATCHOPT_KEY_FILE")
    if explicit:
        return Path(explicit)
    config = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return Path(config) / "latchopt" / "checkpoint.key"


def _key(create: bool) -> bytes | None:
    path = key_path()
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        if not create:
            return None
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:  # another process made it first
            return path.read_bytes()
        with os.fdopen(fd, "wb") as fh:
            fh.write(secrets.token_bytes(_KEY_BYTES))
        data = path.read_bytes()
    if len(data) < _KEY_BYTES:
        raise RunError(f"the checkpoint key {path} is shorter than {_KEY_BYTES} bytes; move it away to make a new one")
    return data


def _digest(key: bytes, data: bytes) -> str:
    return hmac.new(key, data, hashlib.sha256).hexdigest()


def _digest_path(path: Path) -> Path:
    return path.with_name(path.name + ".hmac")


@dataclass(frozen=True)
class Trust:
    """Whether a checkpoint may be unpickled, and why not."""

    trusted: bool
    reason: str  # "" when trusted


def checkpoint_trust(path: Path) -> Trust:
    """Check ``path`` against its digest without unpickling anything."""
    path = Path(path)
    sig = _digest_path(path)
    if not sig.is_file():
        return Trust(False, f"{path} has no digest ({sig.name}): not written by this installation")
    key = _key(create=False)
    if key is None:
        return Trust(False, f"there is no checkpoint key ({key_path()}): {path} was not written by this installation")
    expected = sig.read_bytes().strip()[:256]  # whatever it holds: compared as bytes, never decoded
    if not hmac.compare_digest(expected, _digest(key, path.read_bytes()).encode()):
        return Trust(False, f"{path} does not match its digest: written elsewhere or changed since")
    return Trust(True, "")


def save_checkpoint(path: Path, *, fingerprint: str, generation: int, algorithm: Any, version: str,
                    fault: Callable[[str], None] | None = None) -> None:
    """Write the checkpoint of ``algorithm`` after ``generation`` and its digest, each atomically.

    A crash between the two leaves a checkpoint that fails its digest: it is then ignored,
    never trusted.
    """
    import dill

    payload = {"format": CHECKPOINT_FORMAT, "latchopt": version, "fingerprint": fingerprint,
               "generation": generation, "algorithm": algorithm}
    data = dill.dumps(payload)
    key = _key(create=True)
    assert key is not None
    atomic_write_bytes(path, data, fault=fault)
    atomic_write_bytes(_digest_path(path), (_digest(key, data) + "\n").encode())


def load_checkpoint(path: Path, *, fingerprint: str, version: str,
                    journal_generation: int | None = None) -> tuple[Any, int] | None:
    """(algorithm, completed generation) from a trusted checkpoint, or None.

    None: there is no checkpoint, or it is not trusted (never unpickled; see
    :func:`checkpoint_trust`). Raises RunError (nothing changed on disk) when a trusted
    checkpoint is unreadable, of another format or spec, or ahead of the journal's last
    completed generation (``journal_generation``).
    """
    path = Path(path)
    if not path.is_file() or not checkpoint_trust(path).trusted:
        return None
    try:
        import dill

        payload = dill.loads(path.read_bytes())  # trusted: this installation signed these bytes
        if not isinstance(payload, dict) or "algorithm" not in payload:
            raise ValueError("not a latchopt checkpoint")
    except Exception as exc:  # noqa: BLE001 - whatever unpickling raises, the file is unusable
        raise RunError(
            f"{path} is corrupt or was written by an incompatible version ({type(exc).__name__}: "
            f"{exc}). Nothing was changed. Run with --fresh to start over (the old directory is moved aside, "
            "not deleted), or --out DIR to run elsewhere.") from None
    if payload.get("format") != CHECKPOINT_FORMAT:
        raise RunError(f"{path} has checkpoint format {payload.get('format')!r}, this latchopt "
                       f"({version}) reads format {CHECKPOINT_FORMAT}: use --fresh or --out DIR")
    if payload.get("fingerprint") != fingerprint:
        raise RunError(f"{path} belongs to a different spec (fingerprint {payload.get('fingerprint')}"
                       f" != {fingerprint}): use --fresh to start over or --out DIR")
    generation = int(payload["generation"])
    if journal_generation is not None and generation > journal_generation:
        raise RunError(f"{path} is the state after generation {generation}, but the journal's last completed "
                       f"generation is {journal_generation}: the checkpoint is not this run's. Nothing was changed; "
                       f"move {path.name} aside to resume from the journal")
    return payload["algorithm"], generation

"""``checkpoint.pkl``: the pymoo algorithm after the last completed generation, and its format.

A checkpoint is a cache of the search state, written atomically after each generation. It is
a dill pickle of ``{"format", "latchopt", "fingerprint", "generation", "algorithm"}``; the
fingerprint is the run spec's (:meth:`latchopt.optimize.specs.RunSpec.fingerprint`), so a
checkpoint of another spec is refused.

Pickles name classes by module path. Checkpoints written before the package was regrouped
name ``latchopt.problems.LatchProblem`` and ``latchopt.specs.ProblemSpec``; the loader maps
those paths to today's (``MOVED_MODULES``), so archived runs resume without a migration step.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, Callable

from ..errors import RunError
from .atomic import atomic_write_bytes

__all__ = ["CHECKPOINT_FORMAT", "MOVED_MODULES", "save_checkpoint", "load_checkpoint"]

CHECKPOINT_FORMAT = 1

#: module path in an older checkpoint -> where that module's classes live now
MOVED_MODULES = {
    "latchopt.problems": "latchopt.optimize.problem",
    "latchopt.specs": "latchopt.optimize.specs",
    "latchopt.design": "latchopt.model.design",
    "latchopt.pulses": "latchopt.model.pulses",
    "latchopt.evaluation": "latchopt.optimize.parallel",
}


def _unpickler_class():
    import dill

    class _Unpickler(dill.Unpickler):
        def find_class(self, module: str, name: str) -> Any:
            return super().find_class(MOVED_MODULES.get(module, module), name)

    return _Unpickler


def _loads(data: bytes) -> Any:
    return _unpickler_class()(io.BytesIO(data)).load()


def save_checkpoint(path: Path, *, fingerprint: str, generation: int, algorithm: Any, version: str,
                    fault: Callable[[str], None] | None = None) -> None:
    """Write the checkpoint of ``algorithm`` after ``generation`` atomically."""
    import dill

    payload = {"format": CHECKPOINT_FORMAT, "latchopt": version, "fingerprint": fingerprint,
               "generation": generation, "algorithm": algorithm}
    atomic_write_bytes(path, dill.dumps(payload), fault=fault)


def load_checkpoint(path: Path, *, fingerprint: str, version: str) -> tuple[Any, int] | None:
    """(algorithm, completed generation) from ``path``, or None when there is no checkpoint.

    Raises RunError (nothing changed on disk) when the file is unreadable, of another format
    or of another spec.
    """
    path = Path(path)
    if not path.is_file():
        return None
    try:
        payload = _loads(path.read_bytes())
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
    return payload["algorithm"], int(payload["generation"])

"""``checkpoint.json``: the search state after a completed generation, as data.

A checkpoint is a cache of what a population search needs to continue. It is plain JSON
(format :data:`CHECKPOINT_FORMAT`), never code, so loading it needs no trust: it is
validated against the journal, which stays the truth, and then used.

Format 2, one object::

    {"kind": "latchopt-checkpoint", "format": 2, "latchopt": "<version>",
     "run_id": "...", "fingerprint": "...", "seed": 7,
     "stage": "ga" | "nsga2", "generation": 7, "n_eval": 700, "elapsed_s": 123.4,
     "journal": {"lines": 707, "head": "<_chain of line 707>"},
     "rng": {"bit_generator": "PCG64", "state": {"state": int, "inc": int},
             "has_uint32": int, "uinteger": int},
     "population": [{"line": 695, "X": [...], "F": [...], "G": [...], "H": [],
                     "CV": [...], "evaluated": ["F", "G", "H"],
                     "data": {"n_gen": 7, "n_iter": 7, "rank": 0, "crowding": 1.5}}, ...],
     "platform": {...}}

Floats are JSON numbers as Python writes them (the shortest repr, which reads back bit for
bit; ``Infinity``/``NaN`` for IEEE specials, as Python's json module writes and reads them).
``rng`` is numpy's ``bit_generator.state``: plain integers.

What is checked before a checkpoint is used (:func:`check_against_journal`):

* its kind, format, field types and sizes;
* the run identity: same ``run_id`` as the journal's identity line, same spec fingerprint
  and seed;
* the journal prefix it was written after: journal line ``journal.lines`` exists and has
  chain value ``journal.head``;
* every population member is a journal row of that stage: the line it names holds an
  evaluation record of the generation the member says it was born in, with exactly the
  member's X (F and G are then taken from that record by the caller, and compared);
* its generation's evaluations lie before the journal position it names, and no later
  generation's completion does;
* its digest (SHA-256 of the file) is the one the journal recorded after it: the completion
  event of its generation carries ``"checkpoint": <digest>`` (or a ``checkpoint`` event
  does, for a checkpoint written by replay or ``migrate``). So the chain covers the whole
  checkpoint, its random state and per-individual data included. Only a checkpoint whose
  generation's completion is not yet journaled (the process died in between) has no digest
  to match; the completion then journals it.

Format 1 was a dill pickle (``checkpoint.pkl``) trusted through a per-user HMAC. It is
never unpickled: ``python -m latchopt migrate DIR`` writes the format-2 checkpoint of such a
run by replaying its journal, where replay still reproduces it.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from ..errors import RunError
from .atomic import atomic_write_bytes
from .journal import CHECKPOINT_EVENT, JournalContents

__all__ = ["CHECKPOINT_FORMAT", "CHECKPOINT_NAME", "LEGACY_CHECKPOINT_NAME", "MAX_CHECKPOINT_BYTES", "Checkpoint",
           "CheckpointError", "save_checkpoint", "read_checkpoint", "check_against_journal", "checkpoint_digest"]

CHECKPOINT_FORMAT = 2
CHECKPOINT_NAME = "checkpoint.json"
#: format 1 (a pickle): never loaded
LEGACY_CHECKPOINT_NAME = "checkpoint.pkl"
#: a checkpoint is a population of a few hundred designs: anything much larger is not one
MAX_CHECKPOINT_BYTES = 64 * 1024**2
_KIND = "latchopt-checkpoint"
_MAX_POPULATION = 100_000
_MAX_VECTOR = 1_000


class CheckpointError(RunError):
    """A checkpoint that cannot be used: the message says why, in one line; nothing was changed."""


@dataclass(frozen=True)
class Checkpoint:
    """The state of a population search after ``generation`` (see the module docstring)."""

    run_id: str
    fingerprint: str
    seed: int
    stage: str
    generation: int
    n_eval: int
    elapsed_s: float
    journal_lines: int
    journal_head: str
    rng: dict
    population: tuple[dict, ...]
    latchopt: str = ""
    platform: dict | None = None
    digest: str = ""  # of the file's bytes, when read (:func:`checkpoint_digest`)

    def to_json(self) -> bytes:
        payload = {"kind": _KIND, "format": CHECKPOINT_FORMAT, "latchopt": self.latchopt, "run_id": self.run_id,
                   "fingerprint": self.fingerprint, "seed": self.seed, "stage": self.stage,
                   "generation": self.generation, "n_eval": self.n_eval, "elapsed_s": self.elapsed_s,
                   "journal": {"lines": self.journal_lines, "head": self.journal_head}, "rng": self.rng,
                   "population": list(self.population), "platform": self.platform or {}}
        return (json.dumps(payload, indent=None, separators=(",", ":")) + "\n").encode()


def checkpoint_digest(data: bytes) -> str:
    """The digest the journal records of a checkpoint's bytes (128 bits of SHA-256, hex)."""
    return hashlib.sha256(data).hexdigest()[:32]


def save_checkpoint(path: Path, checkpoint: Checkpoint, fault: Callable[[str], None] | None = None) -> str:
    """Write ``checkpoint`` to ``path`` atomically (a crash leaves the previous one whole); returns
    its digest, which the journal then records (the completion event carries it)."""
    data = checkpoint.to_json()
    atomic_write_bytes(Path(path), data, fault=fault)
    return checkpoint_digest(data)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool))


def _vector(v: Any, what: str, *, finite: bool = False) -> list[float]:
    if not isinstance(v, list) or len(v) > _MAX_VECTOR or not all(_is_num(x) for x in v):
        raise ValueError(f"{what} is not a list of numbers")
    if finite and not all(math.isfinite(x) for x in v):
        raise ValueError(f"{what} holds a value that is not finite")
    return [float(x) for x in v]


def _member(m: Any, i: int) -> dict:
    if not isinstance(m, dict):
        raise ValueError(f"population member {i} is not an object")
    if not (_is_int(m.get("line")) and m["line"] > 0):
        raise ValueError(f"population member {i} has no journal line")
    out = {"line": m["line"], "X": _vector(m.get("X"), f"member {i} X", finite=True)}
    for key in ("F", "G", "H", "CV"):
        out[key] = _vector(m.get(key, []), f"member {i} {key}")
    evaluated = m.get("evaluated", [])
    if not (isinstance(evaluated, list) and all(isinstance(e, str) and len(e) < 8 for e in evaluated)):
        raise ValueError(f"member {i} evaluated is not a list of short names")
    data = m.get("data", {})
    if not (isinstance(data, dict) and len(data) < 32 and all(isinstance(k, str) and len(k) < 32 and _is_num(v)
                                                              for k, v in data.items())):
        raise ValueError(f"member {i} data is not a small object of numbers")
    if not (_is_int(data.get("n_gen")) and data["n_gen"] > 0):
        raise ValueError(f"member {i} data has no generation (n_gen) it was born in")
    out["evaluated"] = list(evaluated)
    out["data"] = dict(data)
    return out


def _rng(v: Any) -> dict:
    state = v.get("state") if isinstance(v, dict) else None
    if not (isinstance(v, dict) and v.get("bit_generator") == "PCG64" and isinstance(state, dict)
            and _is_int(state.get("state")) and _is_int(state.get("inc"))
            and v.get("has_uint32") in (0, 1) and _is_int(v.get("uinteger"))
            and 0 <= state["state"] < 2**128 and 0 <= state["inc"] < 2**128 and 0 <= v["uinteger"] < 2**32):
        raise ValueError("rng is not a PCG64 state of plain integers")
    return {"bit_generator": "PCG64", "state": {"state": state["state"], "inc": state["inc"]},
            "has_uint32": v["has_uint32"], "uinteger": v["uinteger"]}


def read_checkpoint(path: Path) -> Checkpoint:
    """Parse and type-check ``path`` (CheckpointError, one line, when it is not a checkpoint)."""
    path = Path(path)
    try:
        if path.is_symlink() or not path.is_file():
            raise ValueError("it is not a regular file")
        size = path.stat().st_size
        if size > MAX_CHECKPOINT_BYTES:
            raise ValueError(f"it is {size} bytes, more than a checkpoint's {MAX_CHECKPOINT_BYTES}")
        data = path.read_bytes()
        payload = json.loads(data)
        if not isinstance(payload, dict) or payload.get("kind") != _KIND:
            raise ValueError("it is not a latchopt checkpoint")
        if payload.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"it has checkpoint format {str(payload.get('format'))[:20]}, this latchopt reads "
                             f"format {CHECKPOINT_FORMAT}")
        for key, ok in (("run_id", lambda v: isinstance(v, str) and 0 < len(v) <= 64),
                        ("fingerprint", lambda v: isinstance(v, str) and len(v) <= 128),
                        ("seed", _is_int), ("stage", lambda v: isinstance(v, str) and len(v) <= 32),
                        ("generation", lambda v: _is_int(v) and v > 0), ("n_eval", lambda v: _is_int(v) and v >= 0),
                        ("elapsed_s", lambda v: _is_num(v) and math.isfinite(v) and v >= 0)):
            if not ok(payload.get(key)):
                raise ValueError(f"its {key} = {str(payload.get(key))[:40]!r} is not valid")
        journal = payload.get("journal")
        if not (isinstance(journal, dict) and _is_int(journal.get("lines")) and journal["lines"] > 0
                and isinstance(journal.get("head"), str) and len(journal["head"]) == 32):
            raise ValueError("its journal position (lines, head) is not valid")
        population = payload.get("population")
        if not isinstance(population, list) or not 0 < len(population) <= _MAX_POPULATION:
            raise ValueError("its population is not a non-empty list")
        members = tuple(_member(m, i) for i, m in enumerate(population))
        platform = payload.get("platform")
        return Checkpoint(run_id=payload["run_id"], fingerprint=payload["fingerprint"], seed=payload["seed"],
                          stage=payload["stage"], generation=payload["generation"], n_eval=payload["n_eval"],
                          elapsed_s=float(payload["elapsed_s"]), journal_lines=journal["lines"],
                          journal_head=journal["head"], rng=_rng(payload.get("rng")), population=members,
                          latchopt=str(payload.get("latchopt", ""))[:40],
                          platform=platform if isinstance(platform, dict) else None, digest=checkpoint_digest(data))
    except (ValueError, RecursionError, UnicodeDecodeError, OSError) as exc:
        raise CheckpointError(f"{path} cannot be used: {str(exc)[:200]}. Nothing was changed; move it aside "
                              "and the run resumes from the journal where it can be replayed") from None


def check_against_journal(checkpoint: Checkpoint, contents: JournalContents, *, fingerprint: str, seed: int,
                          variables: tuple[str, ...] | list[str], completed: int) -> list[int]:
    """The journal row indices of the checkpoint's population, once the checkpoint agrees with the
    journal (module docstring); CheckpointError otherwise.

    ``completed`` is the journal's last completed generation of the checkpoint's stage: the
    checkpoint may be of that generation, or of the next one when the process died between
    writing the checkpoint and journaling the generation's completion.
    """
    def refuse(why: str) -> CheckpointError:
        return CheckpointError(f"the checkpoint {why}. Nothing was changed; move {CHECKPOINT_NAME} aside to "
                               "resume from the journal (where it can be replayed)")

    if not contents.chained or contents.run is None:
        raise refuse("belongs to a chained journal, but this journal is a legacy one")
    if checkpoint.run_id != contents.run_id:
        raise refuse(f"is of run {checkpoint.run_id}, the journal of run {contents.run_id}: it is another run's")
    if checkpoint.fingerprint != fingerprint or checkpoint.seed != seed:
        raise refuse(f"is of another spec or seed (fingerprint {checkpoint.fingerprint[:16]}, seed {checkpoint.seed}; "
                     f"this run: {fingerprint[:16]}, seed {seed})")
    if contents.chain.get(checkpoint.journal_lines) != checkpoint.journal_head:
        raise refuse(f"was written after journal line {checkpoint.journal_lines}, whose chain value this journal "
                     "does not have: the journal was changed or replaced since")
    if checkpoint.generation not in (completed, completed + 1):
        raise refuse(f"is of generation {checkpoint.generation} of stage {checkpoint.stage}, but the journal has "
                     f"completed {completed} generations of that stage")
    g = checkpoint.generation
    born = [line for r, line in zip(contents.rows, contents.row_lines, strict=True)
            if r.get("stage") == checkpoint.stage and r.get("generation") == g]
    if not born or max(born) > checkpoint.journal_lines:
        raise refuse(f"is of generation {g}, but the journal holds no evaluations of that generation before line "
                     f"{checkpoint.journal_lines}, where the checkpoint says it was written")
    later = [e["_line"] for e in contents.events if e.get("_event") == "generation" and e.get("stage") ==
             checkpoint.stage and e.get("generation", 0) > g and e["_line"] <= checkpoint.journal_lines]
    if later:
        raise refuse(f"is of generation {g}, but it was written after journal line {later[0]}, which completes a "
                     "later generation")
    # the chain covers the checkpoint: the journal records its digest once it is written
    recorded = [(e["_line"], e.get("checkpoint") if e.get("_event") == "generation" else e.get("sha256"))
                for e in contents.events if e.get("stage") == checkpoint.stage and e.get("generation") == g
                and (e.get("_event") == CHECKPOINT_EVENT or (e.get("_event") == "generation" and "checkpoint" in e))
                and e["_line"] > checkpoint.journal_lines]
    completes = any(e.get("_event") == "generation" and e.get("stage") == checkpoint.stage and e.get("generation") == g
                    for e in contents.events)
    if recorded and recorded[-1][1] != checkpoint.digest:
        raise refuse(f"is not the checkpoint whose digest journal line {recorded[-1][0]} records: it was changed "
                     "since it was written")
    if not recorded and completes:
        raise refuse(f"is of generation {g}, which the journal completed without recording this checkpoint's digest")
    by_line = {line: i for i, line in enumerate(contents.row_lines)}
    indices = []
    for k, m in enumerate(checkpoint.population):
        i = by_line.get(m["line"], -1)
        row = contents.rows[i] if i >= 0 else None
        if (row is None or row.get("stage") != checkpoint.stage or row.get("generation") != m["data"]["n_gen"]
                or m["line"] > checkpoint.journal_lines
                or [row.get(v) for v in variables] != m["X"]):
            raise refuse(f"names, as population member {k}, journal line {m['line']}, which does not hold that "
                         "design: the population is not this journal's")
        indices.append(i)
    if len(set(indices)) != len(indices):
        raise refuse("names one journal row twice in its population")
    return indices

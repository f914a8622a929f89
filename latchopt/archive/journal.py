"""The evaluation journal ``evaluations.jsonl``: the one record every table is rebuilt from.

One JSON line per evaluated population member, appended and fsync'd as each evaluation
completes, plus one line per completed generation (``{"_event": "generation", ...}``).

Format 2 (chained), written by this version:

* line 1 is the run's identity, ``{"_event": "run", "run_id", "fingerprint", "seed",
  "format": 2}``; the checkpoint and ``run.json`` carry the same ``run_id``;
* every line carries its line number ``_seq`` and ``_chain``, the first 128 bits (hex) of
  SHA-256 over the previous line's ``_chain`` and this line's canonical JSON (sorted keys,
  without ``_chain``). Line 1 chains from :data:`CHAIN_SEED`.

Threat model. Without a secret, the chain catches accidents and careless edits: a changed
value (its own ``_chain`` no longer matches), a line whose checksum was removed, a
deleted, duplicated or reordered line (the next line's chain breaks), a line whose own
``_chain`` was recomputed (the next line's breaks; for the last line, the chain head the
checkpoint and ``run.json`` record), and a journal swapped in from another run of the same
spec (its ``run_id`` differs from the checkpoint's and ``run.json``'s). A deliberate,
consistent forgery of a whole run, every chain value recomputed, is caught only by the
optional per-user signature of the chain head (:mod:`latchopt.archive.signature`).

Format 1 (legacy, written before chaining): lines with ``_seq`` and a CRC-32 ``_crc32`` of
their own content, or neither (the oldest). A legacy journal is read as a whole file declared
legacy (``JournalContents.chained`` False): never mixed with chained lines, and never
appended to. ``python -m latchopt migrate DIR`` chains it once, after a full verification
(:mod:`latchopt.archive.migrate`).

Replay rules (as Optuna's journal storage does):

* a last line cut short by a crash (no final newline, not valid JSON) is skipped, with one
  warning, and is never counted as archived;
* any other line that does not parse, fails its checksum or sits at the wrong position is
  damage: :class:`JournalError` names the file and the line, and nothing is changed;
* the journal is never rewritten or truncated. Before appending after a torn line, the
  journal is copied whole to a dated name beside it and a ``{"_event": "torn", "line": n}``
  line records that line ``n`` holds no record.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import warnings
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import RunError
from .atomic import dated_name

__all__ = ["Journal", "JournalError", "JournalContents", "row_key", "META_KEYS", "JOURNAL_FORMAT", "CHAIN_SEED",
           "RUN_EVENT", "CHECKPOINT_EVENT", "chain_digest", "MAX_JOURNAL_BYTES"]

#: bookkeeping keys of a journal line; never part of an evaluation record
META_KEYS = ("_seq", "_crc32", "_chain", "_event")
#: the journal format this version writes (1: legacy CRC-32 lines, read only)
JOURNAL_FORMAT = 2
#: what line 1's chain value is computed from
CHAIN_SEED = "latchopt-journal-2"
#: the identity line that opens a chained journal
RUN_EVENT = "run"
#: a line recording the digest of the checkpoint written for (stage, generation), so that the chain
#: covers the checkpoint too (generation events carry it as their "checkpoint" field)
CHECKPOINT_EVENT = "checkpoint"
#: a journal larger than this is refused before it is read (about 50x the largest archive)
MAX_JOURNAL_BYTES = 2 * 1024**3


class JournalError(RunError):
    """The journal is damaged: the message names the file and the line; nothing was changed."""


def row_key(row: dict) -> tuple:
    """A journal row's place: (stage, generation, index in the population)."""
    return row["stage"], row["generation"], row["index"]


def _canonical(obj: dict, drop: str) -> bytes:
    body = {k: v for k, v in obj.items() if k != drop}
    return json.dumps(body, sort_keys=True, default=float).encode()


def _crc(obj: dict) -> str:
    return f"{zlib.crc32(_canonical(obj, '_crc32')):08x}"


def chain_digest(previous: str, obj: dict) -> str:
    """The ``_chain`` value of line ``obj`` after a line whose ``_chain`` is ``previous``."""
    h = hashlib.sha256(previous.encode() + b"\n" + _canonical(obj, "_chain"))
    return h.hexdigest()[:32]


@dataclass
class JournalContents:
    """What a journal holds: evaluation rows and event lines, in order, and any torn tail."""

    rows: list[dict] = field(default_factory=list)  # evaluation records, without bookkeeping keys
    events: list[dict] = field(default_factory=list)  # "_event" lines (generation completions, ...)
    lines: int = 0  # complete lines in the file
    torn_line: int | None = None  # 1-based number of a torn, unterminated last line
    legacy_rows: int = 0  # leading rows from lines without numbers (written before lines were numbered)
    ends_with_newline: bool = True
    chained: bool = True  # format 2; False: a legacy journal (read only, see the module docstring)
    run: dict | None = None  # the identity line of a chained journal (run_id, fingerprint, seed, format)
    row_lines: list[int] = field(default_factory=list)  # the line number of each of ``rows``
    chain: dict[int, str] = field(default_factory=dict)  # line number -> its _chain (chained journals)

    @property
    def head(self) -> str:
        """The chain value of the last complete line ("" for a legacy or empty journal)."""
        return self.chain.get(max(self.chain), "") if self.chain else ""

    @property
    def run_id(self) -> str | None:
        return None if self.run is None else self.run.get("run_id")

    @property
    def format(self) -> int:
        return JOURNAL_FORMAT if self.chained else 1


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _malformed(obj: dict) -> str:
    """Why a parsed line is not a journal record or event ("" when it is one). A checksum proves
    a line unchanged, not well-formed: anyone can compute one."""
    event = obj.get("_event")
    if event is None:
        if not (isinstance(obj.get("stage"), str) and _is_int(obj.get("generation")) and _is_int(obj.get("index"))):
            return "is not an evaluation record (it needs a stage, a generation and an index)"
        return ""
    if event == "generation":
        if not (isinstance(obj.get("stage"), str) and _is_int(obj.get("generation"))):
            return "is a generation event without a stage and a generation"
        return ""
    if event == "torn":
        return "" if _is_int(obj.get("line")) else "is a torn-line event without a line number"
    if event == CHECKPOINT_EVENT:
        if not (isinstance(obj.get("stage"), str) and _is_int(obj.get("generation"))
                and isinstance(obj.get("sha256"), str) and len(obj["sha256"]) == 32):
            return "is a checkpoint event without a stage, a generation and a digest"
        return ""
    if event == RUN_EVENT:
        if not (isinstance(obj.get("run_id"), str) and isinstance(obj.get("fingerprint"), str)
                and _is_int(obj.get("seed")) and obj.get("format") == JOURNAL_FORMAT):
            return "is a run identity without a run_id, fingerprint, seed and format 2"
        return ""
    return f"is an event of unknown kind {str(event)[:40]!r}"


def _unique_keys(pairs: list[tuple[str, object]]) -> dict:
    """json object hook: a key given twice is damage (one reader would see the first, another the last)."""
    out = dict(pairs)
    if len(out) != len(pairs):
        raise ValueError("a key appears twice")
    return out


def _closes_torn_line(raw: bytes, line: int) -> bool:
    try:
        obj = json.loads(raw)
    except (ValueError, RecursionError):
        return False
    return isinstance(obj, dict) and obj.get("_event") == "torn" and obj.get("line") == line


class Journal:
    """Append-only JSON-lines file of evaluation records and generation events."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._next_seq: int | None = None
        self._head: str | None = None  # _chain of the last line; None: not read yet
        self._chained = True

    def is_file(self) -> bool:
        return self.path.is_file()

    # ---- reading ----------------------------------------------------------------------------
    def read(self, *, warn: bool = True) -> JournalContents:
        """Replay the journal; raises JournalError on damage (see the module docstring)."""
        out = JournalContents()
        if not self.path.is_file():
            self._next_seq, self._head, self._chained = 1, CHAIN_SEED, True
            return out
        size = self.path.stat().st_size
        if size > MAX_JOURNAL_BYTES:
            raise JournalError(f"{self.path} is {size / 1024**3:.1f} GiB, more than the {MAX_JOURNAL_BYTES // 1024**3} "
                               "GiB a journal may hold: it is not a latchopt journal. Nothing was changed")
        data = self.path.read_bytes()
        out.ends_with_newline = data.endswith(b"\n") or not data
        lines = data.split(b"\n")
        if lines and lines[-1] == b"":
            lines.pop()
        mode: str | None = None  # "chained" or "legacy", from the first complete line
        numbered = False  # a numbered line was seen (legacy)
        checksummed = False  # a line with a CRC was seen (legacy)
        previous = CHAIN_SEED
        for n, raw in enumerate(lines, start=1):
            last = n == len(lines)
            try:
                obj = json.loads(raw, object_pairs_hook=_unique_keys)
                if not isinstance(obj, dict):
                    raise ValueError("not a JSON object")
            except (ValueError, UnicodeDecodeError, RecursionError) as exc:
                if last and not out.ends_with_newline:
                    out.torn_line = n
                    if warn:
                        warnings.warn(f"{self.path}: line {n} was cut short by a crash (no final newline) and is "
                                      "skipped; it held no complete record", stacklevel=2)
                    break
                if not last and _closes_torn_line(lines[n], n):
                    continue  # a torn line closed by the "torn" event that follows it
                raise self._damage(n, f"does not parse ({str(exc)[:80]})") from None
            if mode is None:
                mode = "chained" if "_chain" in obj else "legacy"
            if mode == "chained":
                if "_chain" not in obj:
                    raise self._damage(n, "has no checksum (_chain) although the journal is chained: it was "
                                          "edited, or lines of another journal were mixed in")
                if "_crc32" in obj:
                    raise self._damage(n, "mixes a legacy checksum (_crc32) into a chained journal")
                if obj.get("_seq") != n:
                    raise self._damage(n, f"is numbered {str(obj.get('_seq'))[:20]}: a line before it was removed, "
                                          "duplicated or reordered")
                if obj["_chain"] != chain_digest(previous, obj):
                    raise self._damage(n, "breaks the checksum chain: it, or a line before it, was changed, "
                                          "removed or reordered, or it comes from another journal")
                previous = obj["_chain"]
                out.chain[n] = previous
                if (n == 1) != (obj.get("_event") == RUN_EVENT):
                    raise self._damage(n, "is a run identity out of place" if n > 1 else
                                       "is not the run identity a chained journal starts with")
            else:
                if "_chain" in obj:
                    raise self._damage(n, "is a chained line in a legacy journal: journals are never mixed")
                if "_crc32" in obj and obj["_crc32"] != _crc(obj):
                    raise self._damage(n, "fails its checksum (its content was changed)")
                if "_seq" in obj and "_crc32" not in obj:
                    raise self._damage(n, "has a line number but no checksum (its _crc32 was removed)")
                if checksummed and "_crc32" not in obj:
                    raise self._damage(n, "has no checksum although lines before it have one")
                if "_seq" not in obj and numbered:
                    # unnumbered lines are only ever the leading, older part of a journal
                    raise self._damage(n, "has no line number although lines before it are numbered")
                if obj.get("_event") == RUN_EVENT:
                    raise self._damage(n, "is a run identity in a legacy journal")
                numbered = numbered or "_seq" in obj
                checksummed = checksummed or "_crc32" in obj
                if "_seq" in obj and obj["_seq"] != n:
                    raise self._damage(n, f"is numbered {obj['_seq']}: a line before it was removed or duplicated")
            problem = _malformed(obj)
            if problem:
                raise self._damage(n, problem)
            out.lines = n
            event = obj.get("_event")
            if event == RUN_EVENT:
                out.run = {k: v for k, v in obj.items() if k not in META_KEYS}
            elif event is not None:
                # "_rows": how many evaluation rows precede the event (its place in the journal)
                out.events.append({k: v for k, v in obj.items() if k not in ("_seq", "_crc32", "_chain")}
                                  | {"_rows": len(out.rows), "_line": n})
            else:
                out.rows.append({k: v for k, v in obj.items() if k not in META_KEYS})
                out.row_lines.append(n)
                if "_seq" not in obj and len(out.rows) == out.legacy_rows + 1:
                    out.legacy_rows += 1
        out.chained = mode != "legacy"
        self._next_seq = len(lines) + 1
        self._head = previous
        self._chained = out.chained
        return out

    def _damage(self, line: int, what: str) -> JournalError:
        return JournalError(
            f"{self.path}: line {line} {what}. The journal is the record of this run and nothing was changed: "
            "restore the file from a copy, or start over with --fresh (the directory is moved aside, not deleted)")

    # ---- appending --------------------------------------------------------------------------
    def start(self, *, run_id: str, fingerprint: str, seed: int) -> None:
        """Open a new, empty journal with the run's identity line."""
        if self.path.is_file() and self.path.stat().st_size:
            raise RunError(f"{self.path} already holds lines: a journal is started once")
        self._next_seq, self._head, self._chained = 1, CHAIN_SEED, True
        self._append_obj({"_event": RUN_EVENT, "run_id": run_id, "fingerprint": fingerprint, "seed": int(seed),
                          "format": JOURNAL_FORMAT})

    def prepare_append(self, contents: JournalContents) -> Path | None:
        """Make the journal ready for appending after ``contents`` was read.

        A legacy journal is refused (it is chained once by ``migrate``). A torn last line is
        kept: the journal is first copied whole to a dated name (returned), then a newline
        and a "torn" event close that line, so later replays skip it. A complete last line
        without a newline gets its newline.
        """
        self._refuse_legacy(contents)
        aside = None
        if contents.torn_line is not None and not contents.lines:
            # a crash tore the very first line (the identity): the file holds no line at all
            aside = dated_name(self.path, "torn")
            os.replace(self.path, aside)
            self._next_seq, self._head, self._chained = 1, CHAIN_SEED, True
        elif contents.torn_line is not None:
            aside = dated_name(self.path, "torn")
            shutil.copy2(self.path, aside)
            self._write(b"\n")
            self._next_seq = contents.torn_line + 1
            self._append_obj({"_event": "torn", "line": contents.torn_line})
        elif not contents.ends_with_newline:
            self._write(b"\n")
        return aside

    def _refuse_legacy(self, contents: JournalContents) -> None:
        if not contents.chained and contents.lines:
            raise RunError(f"{self.path} is a legacy journal (format 1, lines not chained), which is never appended "
                           "to. Nothing was changed. Chain it once, after a full verification, with: python -m "
                           f"latchopt migrate {self.path.parent}")

    def append(self, row: dict) -> int:
        """Append one evaluation record (fsync'd before returning); returns its line number."""
        return self._append_obj(dict(row))

    def append_event(self, event: str, **fields) -> int:
        """Append an event line, e.g. ``append_event("generation", stage=..., generation=...)``."""
        return self._append_obj({"_event": event, **fields})

    def position(self) -> tuple[int, str]:
        """(lines written, the last line's chain value) of this journal as this object last saw it."""
        if self._next_seq is None or self._head is None:
            self.read(warn=False)
        return (self._next_seq or 1) - 1, self._head or CHAIN_SEED

    def _append_obj(self, obj: dict) -> int:
        if self._next_seq is None or self._head is None:
            self._refuse_legacy(self.read(warn=False))
        if not self._chained:
            raise RunError(f"{self.path} is a legacy journal: it is never appended to (python -m latchopt migrate)")
        obj["_seq"] = self._next_seq
        obj["_chain"] = chain_digest(self._head or CHAIN_SEED, obj)
        self._write((json.dumps(obj, default=float) + "\n").encode())
        self._next_seq = (self._next_seq or 0) + 1
        self._head = obj["_chain"]
        return obj["_seq"]

    def write_lines(self, objs: list[dict]) -> bytes:
        """The bytes of a new chained journal holding ``objs`` (line 1 must be the run identity).

        Used by ``migrate``, which writes them to a new file; never to this journal in place.
        """
        previous, out = CHAIN_SEED, []
        for n, obj in enumerate(objs, start=1):
            obj = {k: v for k, v in obj.items() if k not in ("_seq", "_crc32", "_chain")} | {"_seq": n}
            obj["_chain"] = previous = chain_digest(previous, obj)
            out.append(json.dumps(obj, default=float) + "\n")
        return "".join(out).encode()

    def _write(self, data: bytes) -> None:
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)

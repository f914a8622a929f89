"""The evaluation journal ``evaluations.jsonl``: the one record every table is rebuilt from.

One JSON line per evaluated population member, appended and fsync'd as each evaluation
completes, plus one line per completed generation (``{"_event": "generation", ...}``). Each
line written by this version carries its line number (``_seq``) and a CRC-32 of its content
(``_crc32``), so a changed, deleted or duplicated line is found on replay. Lines of older
journals have neither and are read as they are.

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

import json
import os
import shutil
import warnings
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import RunError
from .atomic import dated_name

__all__ = ["Journal", "JournalError", "JournalContents", "row_key", "META_KEYS"]

#: bookkeeping keys of a journal line; never part of an evaluation record
META_KEYS = ("_seq", "_crc32", "_event")


class JournalError(RunError):
    """The journal is damaged: the message names the file and the line; nothing was changed."""


def row_key(row: dict) -> tuple:
    """A journal row's place: (stage, generation, index in the population)."""
    return row["stage"], row["generation"], row["index"]


def _crc(obj: dict) -> str:
    body = {k: v for k, v in obj.items() if k != "_crc32"}
    return f"{zlib.crc32(json.dumps(body, sort_keys=True, default=float).encode()):08x}"


@dataclass
class JournalContents:
    """What a journal holds: evaluation rows and event lines, in order, and any torn tail."""

    rows: list[dict] = field(default_factory=list)  # evaluation records, without bookkeeping keys
    events: list[dict] = field(default_factory=list)  # "_event" lines (generation completions, ...)
    lines: int = 0  # complete lines in the file
    torn_line: int | None = None  # 1-based number of a torn, unterminated last line
    legacy_rows: int = 0  # leading rows from lines without numbers (written before lines were numbered)
    ends_with_newline: bool = True


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _malformed(obj: dict) -> str:
    """Why a parsed line is not a journal record or event ("" when it is one). A CRC proves a
    line unchanged, not well-formed: anyone can compute one."""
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
    return f"is an event of unknown kind {str(event)[:40]!r}"


def _closes_torn_line(raw: bytes, line: int) -> bool:
    try:
        obj = json.loads(raw)
    except ValueError:
        return False
    return isinstance(obj, dict) and obj.get("_event") == "torn" and obj.get("line") == line


class Journal:
    """Append-only JSON-lines file of evaluation records and generation events."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._next_seq: int | None = None

    def is_file(self) -> bool:
        return self.path.is_file()

    # ---- reading ----------------------------------------------------------------------------
    def read(self, *, warn: bool = True) -> JournalContents:
        """Replay the journal; raises JournalError on damage (see the module docstring)."""
        out = JournalContents()
        if not self.path.is_file():
            self._next_seq = 1
            return out
        data = self.path.read_bytes()
        out.ends_with_newline = data.endswith(b"\n") or not data
        lines = data.split(b"\n")
        if lines and lines[-1] == b"":
            lines.pop()
        numbered = False  # a numbered line was seen
        for n, raw in enumerate(lines, start=1):
            last = n == len(lines)
            try:
                obj = json.loads(raw)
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
                raise self._damage(n, f"does not parse ({exc})") from None
            if "_crc32" in obj and obj["_crc32"] != _crc(obj):
                raise self._damage(n, "fails its checksum (its content was changed)")
            if "_seq" not in obj and numbered:
                # unnumbered lines are only ever the leading, older part of a journal
                raise self._damage(n, "has no line number although lines before it are numbered")
            numbered = numbered or "_seq" in obj
            if "_seq" in obj and obj["_seq"] != n:
                raise self._damage(n, f"is numbered {obj['_seq']}: a line before it was removed or duplicated")
            problem = _malformed(obj)
            if problem:
                raise self._damage(n, problem)
            out.lines = n
            event = obj.get("_event")
            if event is not None:
                # "_rows": how many evaluation rows precede the event (its place in the journal)
                out.events.append({k: v for k, v in obj.items() if k not in ("_seq", "_crc32")}
                                  | {"_rows": len(out.rows)})
            else:
                out.rows.append({k: v for k, v in obj.items() if k not in META_KEYS})
                if "_seq" not in obj and len(out.rows) == out.legacy_rows + 1:
                    out.legacy_rows += 1
        self._next_seq = len(lines) + 1
        return out

    def _damage(self, line: int, what: str) -> JournalError:
        return JournalError(
            f"{self.path}: line {line} {what}. The journal is the record of this run and nothing was changed: "
            "restore the file from a copy, or start over with --fresh (the directory is moved aside, not deleted)")

    # ---- appending --------------------------------------------------------------------------
    def prepare_append(self, contents: JournalContents) -> Path | None:
        """Make the journal ready for appending after ``contents`` was read.

        A torn last line is kept: the journal is first copied whole to a dated name (returned),
        then a newline and a "torn" event close that line, so later replays skip it. A complete
        last line without a newline gets its newline.
        """
        aside = None
        if contents.torn_line is not None:
            aside = dated_name(self.path, "torn")
            shutil.copy2(self.path, aside)
            self._write(b"\n")
            self._next_seq = contents.torn_line + 1
            self._append_obj({"_event": "torn", "line": contents.torn_line})
        elif not contents.ends_with_newline:
            self._write(b"\n")
        return aside

    def append(self, row: dict) -> None:
        """Append one evaluation record (fsync'd before returning)."""
        self._append_obj(dict(row))

    def append_event(self, event: str, **fields) -> None:
        """Append an event line, e.g. ``append_event("generation", stage=..., generation=...)``."""
        self._append_obj({"_event": event, **fields})

    def _append_obj(self, obj: dict) -> None:
        if self._next_seq is None:
            self.read(warn=False)
        obj["_seq"] = self._next_seq
        obj["_crc32"] = _crc(obj)
        self._write((json.dumps(obj, default=float) + "\n").encode())
        self._next_seq = (self._next_seq or 0) + 1

    def _write(self, data: bytes) -> None:
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)

"""Input values at the boundary: quantities with units and dimensions, and the checks they pass.

Everything a user types or writes goes through here: ``--set`` and the other command-line
values, design TOML files, and the problem and run specs.

* :func:`parse_quantity` reads ``"2mm"`` as 0.002: a number with an optional unit, scaled to
  SI in decimal (so ``"5.9ms"`` is the float nearest 5.9e-3, to the bit). Each unit carries a
  dimension (:data:`UNITS`); asked for a ``dimension``, a quantity of another one is refused
  (``'1.6ms'`` is a time, not a length). A bare number is SI in whatever dimension is asked.
  Unit names are case-sensitive, as SI prefixes are (``m`` milli, ``M`` mega): ``"2MM"`` is
  refused (with a hint, ``'mm'?``), not read as 2 mm; ``µ`` and ``μ`` both spell micro, and
  ``u`` stands in for them.
* :func:`check_number` checks one field: a number (never a bool) or a unit string of the
  field's dimension, finite, integral when asked, inside ``[lo, hi]``.
* :func:`check_address` checks a Dask scheduler address, :func:`read_toml` reads a TOML file.

Every refusal is an :class:`~latchopt.errors.InputError` (or the subclass passed as
``error``) whose message is one line naming the field, the value and, given ``where``, the
file: the command line prints it as ``error: ...`` and exits with status 2.
"""

from __future__ import annotations

import decimal
import json
import math
import numbers
import re
import stat
import tomllib
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from .errors import InputError

__all__ = [
    "read_csv_lines",
    "UNITS",
    "DIMENSIONS",
    "Quantity",
    "read_quantity",
    "parse_quantity",
    "parse_assignment",
    "split_assignment",
    "check_number",
    "check_address",
    "read_toml",
    "show",
    "show_key",
    "one_line",
    "replace_fields",
    "toml_value",
    "json_ready",
]

#: dimension -> (SI unit, the units it takes, as shown in messages)
DIMENSIONS: dict[str, tuple[str, tuple[str, ...]]] = {
    "length": ("m", ("m", "mm", "um", "µm", "nm")),
    "time": ("s", ("s", "ms", "us")),
    "pressure": ("Pa", ("Pa", "kPa", "MPa", "GPa")),
    "density": ("kg/m3", ("kg/m3", "g/cm3")),
    "force": ("N", ("N", "mN", "uN")),
    "frequency": ("Hz", ("Hz", "kHz")),
    "current": ("A", ("A", "mA", "uA")),
    "power": ("W", ("W", "mW", "uW")),
    "angle": ("rad", ("rad", "deg")),
    "dimensionless": ("", ()),
}

#: unit, spelt exactly (case matters: m is milli, M mega) -> (dimension, decimal exponent of its SI scale)
UNITS: dict[str, tuple[str, int]] = {
    "m": ("length", 0), "mm": ("length", -3), "um": ("length", -6), "µm": ("length", -6), "μm": ("length", -6),
    "nm": ("length", -9),
    "s": ("time", 0), "ms": ("time", -3), "us": ("time", -6), "µs": ("time", -6), "μs": ("time", -6),
    "Pa": ("pressure", 0), "kPa": ("pressure", 3), "MPa": ("pressure", 6), "GPa": ("pressure", 9),
    "kg/m3": ("density", 0), "g/cm3": ("density", 3),
    "N": ("force", 0), "mN": ("force", -3), "uN": ("force", -6), "µN": ("force", -6), "μN": ("force", -6),
    "Hz": ("frequency", 0), "kHz": ("frequency", 3),
    "A": ("current", 0), "mA": ("current", -3), "uA": ("current", -6), "µA": ("current", -6), "μA": ("current", -6),
    "W": ("power", 0), "mW": ("power", -3), "uW": ("power", -6), "µW": ("power", -6), "μW": ("power", -6),
    "rad": ("angle", 0), "deg": ("angle", 0),
}
#: units whose SI scale is not a power of ten: the factor applied after the decimal scaling
_FACTORS = {"deg": math.pi / 180.0}

# a number and an optional unit, matched against the stripped text: every part is unambiguous
# (a unit starts with a letter), so a long string that does not match fails in linear time
_RE = re.compile(r"([-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-zA-Zµμ][a-zA-Zµμ/0-9]*)?")
_INT_RE = re.compile(r"[-+]?\d{1,30}")
_ALL_UNITS = ("m, mm, um (or µm), nm, s, ms, us, Pa, kPa, MPa, GPa, kg/m3, g/cm3, N, mN, uN, Hz, kHz, A, mA, uA, "
              "W, mW, uW, rad or deg; case matters")
_MAX_SHOWN = 60  # characters of a value quoted in a message
#: longest text read as a quantity: any real one is a few dozen characters
MAX_QUANTITY_CHARS = 100


def _match(text: str) -> re.Match | None:
    """The number and unit of ``text`` (surrounding blanks ignored), or None."""
    text = text.strip()
    return _RE.fullmatch(text) if len(text) <= MAX_QUANTITY_CHARS else None


# ---- showing values in one-line messages -------------------------------------------------
def one_line(text: str) -> str:
    """``text`` with line breaks and other control characters escaped: a message stays one line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def show(value: Any) -> str:
    """A value as a message quotes it: strings repr'd, floats short but exact, long values cut."""
    if isinstance(value, bool) or value is None:
        text = repr(value)
    elif isinstance(value, float):
        short = f"{value:g}"
        text = short if not math.isfinite(value) or float(short) == value else repr(value)
    elif isinstance(value, int):
        text = str(value) if abs(value) < 10**30 else f"an integer of {len(str(abs(value)))} digits"
    else:
        text = repr(value)
    text = one_line(text)
    return text if len(text) <= _MAX_SHOWN else text[: _MAX_SHOWN - 3] + "..."


def show_path(value: Any) -> str:
    """A file or directory name as a message quotes it: repr'd and never cut, since a cut path
    cannot be found or fixed."""
    return one_line(repr(str(value)))


_BARE_KEY = re.compile(r"^[A-Za-z0-9_.-]{1,60}$")


def show_key(key: Any) -> str:
    """A key of a file as a message names it: bare if it is a plain name, else quoted."""
    return key if isinstance(key, str) and _BARE_KEY.fullmatch(key) else show(key)


def _named(where: str | None, message: str) -> str:
    return one_line(f"{where}: {message}" if where else message)


# ---- quantities --------------------------------------------------------------------------
@dataclass(frozen=True)
class Quantity:
    """An SI value read from text, with the dimension its unit gave (None: a bare number)."""

    value: float
    dimension: str | None
    text: str


def _scale(number: str, exponent: int) -> float:
    try:
        return float(Decimal(number).scaleb(exponent)) if exponent else float(number)
    except (decimal.Overflow, decimal.InvalidOperation):  # exponents beyond any float
        return math.copysign(math.inf, -1.0 if number.lstrip().startswith("-") else 1.0)


def read_quantity(text: str) -> Quantity:
    """'2mm' -> Quantity(0.002, 'length', '2mm'); '7' -> Quantity(7.0, None, '7'). Raises InputError."""
    if not isinstance(text, str):
        raise InputError(f"expected text, got {show(text)}")
    m = _match(text)
    if not m:
        raise InputError(f"cannot read {show(text)} as a number with an optional unit ({_ALL_UNITS})")
    number, unit = m.group(1), m.group(2) or ""
    if unit and unit not in UNITS:
        raise InputError(f"unknown unit {show(unit)} in {show(text)}{_case_hint(unit)}; use {_ALL_UNITS}")
    dimension, exponent = UNITS[unit] if unit else (None, 0)
    value = _scale(number, exponent) * _FACTORS.get(unit, 1.0)
    if not math.isfinite(value):
        raise InputError(f"{show(text)} is not finite")
    return Quantity(value, dimension, text)


def _case_hint(unit: str) -> str:
    """' (unit names are case-sensitive: 'mm'?)' for a unit known in another case, else ''."""
    near = [u for u in UNITS if u.lower() == unit.lower()]
    return f" (unit names are case-sensitive: {' or '.join(map(repr, near))}?)" if near else ""


def _article(dimension: str) -> str:
    if dimension == "dimensionless":
        return "a plain number"
    return f"an {dimension}" if dimension[0] in "aeiou" else f"a {dimension}"


def parse_quantity(text: str, dimension: str | None = None) -> float:
    """'2mm' -> 0.002, '20.5um' -> 2.05e-05, '1.5e-3' -> 0.0015 (SI when no unit).

    With ``dimension`` ('length', 'time', 'pressure', 'density', 'force', 'frequency',
    'current', 'power', 'angle' or 'dimensionless'),
    a unit of another dimension is refused: ``parse_quantity('1.6ms', 'length')`` raises.
    """
    if dimension is not None and dimension not in DIMENSIONS:
        raise ValueError(f"unknown dimension {dimension!r}; one of {', '.join(DIMENSIONS)}")
    q = read_quantity(text)
    if dimension is not None and q.dimension is not None and q.dimension != dimension:
        raise InputError(f"{show(text)} is {_article(q.dimension)}, not {_article(dimension)}")
    return q.value


def split_assignment(text: str, option: str = "--set") -> tuple[str, str]:
    """'Lf=2mm' -> ('Lf', '2mm'): the name and the value text, unparsed."""
    if "=" not in text:
        raise InputError(f"{option} expects NAME=VALUE (e.g. Lf=2mm), got {show(text)}")
    name, value = text.split("=", 1)
    name = name.strip()
    if not name:
        raise InputError(f"{option} expects NAME=VALUE (e.g. Lf=2mm), got {show(text)}")
    return name, value


def parse_assignment(text: str) -> tuple[str, float]:
    """'Lf=2mm' -> ('Lf', 0.002)."""
    name, value = split_assignment(text)
    return name, parse_quantity(value)


# ---- checks ------------------------------------------------------------------------------
def _bound(x: float | int) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _range(name: str, lo, hi, lo_open: bool, hi_open: bool, unit: str) -> str:
    parts = []
    if lo is not None:
        parts.append(f"{_bound(lo)} {'<' if lo_open else '<='} ")
    parts.append(name)
    if hi is not None:
        parts.append(f" {'<' if hi_open else '<='} {_bound(hi)}" + (f" {unit}" if unit else ""))
    return "".join(parts)


def _as_real(value: Any) -> float | int | None:
    """A plain int/float for a real number (numpy scalars included; bools are not numbers)."""
    if type(value) is float or type(value) is int:  # the common case, fast
        return value
    if isinstance(value, (bool, np.bool_)):
        return None
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, (numbers.Real, Decimal)):
        try:
            return float(value)
        except (ValueError, OverflowError):  # a signalling NaN, an int beyond any float
            return math.nan
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        return value.item()
    return None


def check_number(name: str, value: Any, *, lo: float | None = None, hi: float | None = None,
                 lo_open: bool = False, hi_open: bool = False, integer: bool = False,
                 dimension: str = "dimensionless", where: str | None = None,
                 error: type[InputError] = InputError, text: bool = True) -> Any:
    """``value`` of the field ``name`` checked and converted: a float (an int with ``integer``).

    Accepts numbers (not bools) and text: ``"2mm"`` for a length, ``"7"`` anywhere. Refuses
    other types, a unit of another ``dimension``, NaN and infinities, non-integral values of
    ``integer`` fields, and values outside ``lo``/``hi`` (open with ``lo_open``/``hi_open``).
    With ``text=False`` (a value read from a TOML file, which has real numbers) a string must
    carry a unit: ``"2mm"`` is taken, ``"3"`` is refused as a quoted number.
    The message names ``where`` (a file or an option), the field and the value.
    """
    si, units = DIMENSIONS[dimension]
    kind = "a whole number" if integer else "a number"
    x: float | int | None

    def allowed() -> str:
        if lo is None and hi is None:
            return ""
        return f"; allowed range {_range(name, lo, hi, lo_open, hi_open, si)}"

    if isinstance(value, str):
        m = _match(value)
        if not m and value.strip().lower().lstrip("+-") in ("nan", "inf", "infinity"):
            raise error(_named(where, f"{name} must be finite (got {show(value)}){allowed()}"))
        if not m:
            hint = f"; {_article(dimension)} may carry a unit: {', '.join(units)}" if units else ""
            raise error(_named(where, f"{name} must be {kind} (got {show(value)}){hint}"))
        unit = m.group(2) or ""
        if not text and not unit:
            raise error(_named(where, f"{name} = {show(value)} is text, not {kind}: write it without quotes "
                                      f"({name} = {m.group(1)}){allowed()}"))
        if unit and unit not in UNITS:
            hint = f"{_article(dimension)} takes {', '.join(units)}" if units else f"{name} is a plain number"
            raise error(_named(where, f"{name} = {show(value)} has an unknown unit {show(unit)}{_case_hint(unit)}; "
                                      f"{hint}"))
        if unit and UNITS[unit][0] != dimension:
            raise error(_named(where, f"{name} = {show(value)} is {_article(UNITS[unit][0])}, "
                                      f"{name} needs {_article(dimension)}"))
        if integer and not unit and _INT_RE.fullmatch(value.strip()):
            x = int(value)
        else:
            x = _scale(m.group(1), UNITS[unit][1] if unit else 0) * _FACTORS.get(unit, 1.0)
    else:
        x = _as_real(value)
        if x is None:
            raise error(_named(where, f"{name} must be {kind} (got {show(value)})"))
    if isinstance(x, float) and not math.isfinite(x):
        raise error(_named(where, f"{name} must be finite (got {show(value)}){allowed()}"))
    if integer and isinstance(x, float):
        if x != math.floor(x):
            raise error(_named(where, f"{name} must be a whole number (got {show(value)}){allowed()}"))
        x = int(x)
    if ((lo is not None and (x < lo or (lo_open and x == lo)))
            or (hi is not None and (x > hi or (hi_open and x == hi)))):
        rng = _range(name, lo, hi, lo_open, hi_open, si)
        raise error(_named(where, f"{name} = {show(value)} is outside the allowed range {rng}"))
    if not integer:
        try:
            x = float(x)
        except OverflowError:  # an int beyond any float, and no upper bound asked
            raise error(_named(where, f"{name} must be finite (got {show(value)}){allowed()}")) from None
    return x


_HOST_RE = re.compile(r"^[A-Za-z0-9_](?:[A-Za-z0-9_-]{0,61}[A-Za-z0-9_])?(?:\.[A-Za-z0-9_](?:[A-Za-z0-9_-]{0,61}"
                      r"[A-Za-z0-9_])?)*\.?$")  # a host name or an IPv4 address


def check_address(name: str, value: Any, *, where: str | None = None, error: type[InputError] = InputError) -> str:
    """A Dask scheduler address ``tcp://HOST:PORT`` (``tls://`` too; ``HOST:PORT`` means tcp).

    Only the form is checked: whether a scheduler answers there is known when the run starts.
    """
    form = "tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)"
    if not isinstance(value, str):
        raise error(_named(where, f"{name} must be a scheduler address {form} (got {show(value)})"))
    text = value.strip()
    url = text if "://" in text else f"tcp://{text}"
    try:
        parts = urlsplit(url)
        port = parts.port
        host = parts.hostname
    except ValueError:
        port, host, parts = None, None, None
    ok = (parts is not None and parts.scheme in ("tcp", "tls") and host and port is not None and 0 < port
          and not (parts.path or parts.query or parts.fragment or parts.username or parts.password)
          and (_HOST_RE.fullmatch(host) or ":" in host))  # ":" : a bracketed IPv6 address
    if not ok:
        raise error(_named(where, f"{name} = {show(value)} is not a scheduler address {form}"))
    return text


# ---- files -------------------------------------------------------------------------------
#: largest TOML file read (a design, problem or run spec is a few kB)
MAX_TOML_BYTES = 1_000_000
#: deepest nesting of tables and arrays in a TOML file: a spec's deepest is 4 ([fab.yield] mu)
MAX_TOML_DEPTH = 16
#: largest CSV file read (a pulse trace or a measurement file): MAX_PULSE_SAMPLES (1e6) rows of
#: two full-precision numbers ("0.0012345678901234567,-123.45678901234567" is 41 bytes) with room
MAX_CSV_BYTES = 50_000_000


def _regular_file(path: Path, what: str, limit: int, error: type[InputError]) -> None:
    """Refuse, before reading, a missing path, a directory, anything but a regular file (a
    device such as /dev/zero, a FIFO: they never end) and a file larger than ``limit`` bytes."""
    where = one_line(str(path))
    try:
        st = path.stat()
    except (OSError, ValueError) as exc:
        reason = "not found" if isinstance(exc, FileNotFoundError) else f"cannot be read ({_reason(exc)})"
        raise error(f"{where}: {what} {reason}") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{where}: is a directory, not a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{where}: is not a regular file (a {what} is a text file)")
    if st.st_size > limit:
        raise error(f"{where}: {st.st_size} bytes is too large for a {what} (at most {limit} bytes)")


def _read_bounded(path: Path, what: str, limit: int, error: type[InputError]) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (checked again while reading: it may grow)."""
    _regular_file(path, what, limit, error)
    where = one_line(str(path))
    try:
        with open(path, "rb") as fh:
            raw = fh.read(limit + 1)
    except OSError as exc:
        raise error(f"{where}: {what} cannot be read ({_reason(exc)})") from None
    if len(raw) > limit:
        raise error(f"{where}: more than {limit} bytes is too large for a {what}")
    return raw


def read_csv_lines(path: str | Path, *, what: str = "CSV file") -> list[tuple[int, list[str]]]:
    """(line number, cells) of every non-blank line of a CSV file (UTF-8, a byte-order mark
    ignored). Raises InputError naming the file for a directory, a missing or unreadable file,
    a device or FIFO, and a file of more than MAX_CSV_BYTES."""
    import csv
    import io

    path = Path(path)
    where = one_line(str(path))
    raw = _read_bounded(path, what, MAX_CSV_BYTES, InputError)
    try:
        # a spreadsheet's byte-order mark is no data
        lines = list(csv.reader(io.StringIO(raw.decode("utf-8-sig"), newline="")))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{where}: {what} cannot be read ({one_line(str(exc))})") from None
    return [(i + 1, r) for i, r in enumerate(lines) if any(c.strip() for c in r)]


def _too_deep(data: Any, limit: int) -> bool:
    """Whether tables and arrays nest deeper than ``limit`` (walked without recursion)."""
    stack = [(data, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > limit:
            return True
        children = node.values() if isinstance(node, dict) else node
        stack.extend((c, depth + 1) for c in children if isinstance(c, (dict, list)))
    return False


def read_toml(path: str | Path, *, what: str = "TOML file", error: type[InputError] = InputError) -> dict:
    """The table of a TOML file; any problem (missing, a directory, a device, too large, binary,
    bad TOML, nested deeper than MAX_TOML_DEPTH) is one line."""
    path = Path(path)
    where = one_line(str(path))
    raw = _read_bounded(path, what, MAX_TOML_BYTES, error)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{where}: not a text file (byte 0x{raw[exc.start]:02x} at offset {exc.start} is not UTF-8); "
                    f"a {what} is TOML text") from None
    too_deep = f"{where}: tables and arrays nested more than {MAX_TOML_DEPTH} deep; a {what} needs a few levels"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{where}: not valid TOML ({one_line(str(exc))})") from None
    except RecursionError:  # the parser recurses into nested arrays and inline tables
        raise error(too_deep) from None
    if _too_deep(data, MAX_TOML_DEPTH):
        raise error(too_deep)
    return data


def json_ready(obj):
    """``obj`` with every non-finite float as None (JSON has no NaN or inf: a threshold not found,
    an interval not defined)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    return obj


def toml_value(value: Any) -> str:
    """A value as a written spec holds it: strings and numbers as JSON writes them (a subset
    TOML reads alike), floats exact (repr), lists of those."""
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return json.dumps(value)


def _reason(exc: BaseException) -> str:
    return one_line(exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc))


def replace_fields(obj: Any, changes: dict, *, what: str, error: type[InputError] = InputError) -> Any:
    """A copy of the frozen dataclass ``obj`` with ``changes``, validated by its constructor; an
    unknown field is one line naming it and the known ones ("unknown <what> field(s) ...")."""
    import dataclasses

    known = {f.name for f in dataclasses.fields(obj)}
    unknown = sorted(set(changes) - known)
    if unknown:
        raise error(f"unknown {what} field(s) {', '.join(unknown)}; known fields: {', '.join(sorted(known))}")
    return dataclasses.replace(obj, **changes)

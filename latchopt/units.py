"""Input values at the boundary: quantities with units and dimensions, and the checks they pass.

Everything a user types or writes goes through here: ``--set`` and the other command-line
values, design TOML files, and the problem and run specs.

* :func:`parse_quantity` reads ``"2mm"`` as 0.002: a number with an optional unit, scaled to
  SI in decimal (so ``"5.9ms"`` is the float nearest 5.9e-3, to the bit). Each unit carries a
  dimension (:data:`UNITS`); asked for a ``dimension``, a quantity of another one is refused
  (``'1.6ms'`` is a time, not a length). A bare number is SI in whatever dimension is asked.
  Unit names match case-insensitively (``"2MM"`` is 2 mm; no two units differ by case only).
* :func:`check_number` checks one field: a number (never a bool) or a unit string of the
  field's dimension, finite, integral when asked, inside ``[lo, hi]``.
* :func:`check_address` checks a Dask scheduler address, :func:`read_toml` reads a TOML file.

Every refusal is an :class:`~latchopt.errors.InputError` (or the subclass passed as
``error``) whose message is one line naming the field, the value and, given ``where``, the
file: the command line prints it as ``error: ...`` and exits with status 2.
"""

from __future__ import annotations

import decimal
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
    "dimensionless": ("", ()),
}

#: unit (lower case) -> (dimension, decimal exponent of its SI scale)
UNITS: dict[str, tuple[str, int]] = {
    "m": ("length", 0), "mm": ("length", -3), "um": ("length", -6), "µm": ("length", -6), "μm": ("length", -6),
    "nm": ("length", -9),
    "s": ("time", 0), "ms": ("time", -3), "us": ("time", -6), "µs": ("time", -6), "μs": ("time", -6),
    "pa": ("pressure", 0), "kpa": ("pressure", 3), "mpa": ("pressure", 6), "gpa": ("pressure", 9),
    "kg/m3": ("density", 0), "g/cm3": ("density", 3),
    "n": ("force", 0), "mn": ("force", -3), "un": ("force", -6), "µn": ("force", -6), "μn": ("force", -6),
    "hz": ("frequency", 0), "khz": ("frequency", 3),  # no MHz: unit case is ignored, and mHz is not MHz
    "a": ("current", 0), "ma": ("current", -3), "ua": ("current", -6), "µa": ("current", -6), "μa": ("current", -6),
    "w": ("power", 0), "mw": ("power", -3), "uw": ("power", -6), "µw": ("power", -6), "μw": ("power", -6),
}

_RE = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-zA-Zµμ/0-9]*)\s*$")
_INT_RE = re.compile(r"^\s*[-+]?\d{1,30}\s*$")
_ALL_UNITS = ("m, mm, um (or µm), nm, s, ms, us, Pa, kPa, MPa, GPa, kg/m3, g/cm3, N, mN, uN, Hz, kHz, A, mA, uA, "
              "W, mW or uW")
_MAX_SHOWN = 60  # characters of a value quoted in a message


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


_BARE_KEY = re.compile(r"^[A-Za-z0-9_.-]{1,60}$")


def show_key(key: Any) -> str:
    """A key of a file as a message names it: bare if it is a plain name, else quoted."""
    return key if isinstance(key, str) and _BARE_KEY.match(key) else show(key)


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
    m = _RE.match(text)
    if not m:
        raise InputError(f"cannot read {show(text)} as a number with an optional unit ({_ALL_UNITS})")
    number, unit = m.group(1), m.group(2)
    if unit and unit.lower() not in UNITS:
        raise InputError(f"unknown unit {show(unit)} in {show(text)}; use {_ALL_UNITS}")
    dimension, exponent = UNITS[unit.lower()] if unit else (None, 0)
    value = _scale(number, exponent)
    if not math.isfinite(value):
        raise InputError(f"{show(text)} is not finite")
    return Quantity(value, dimension, text)


def _article(dimension: str) -> str:
    return "a plain number" if dimension == "dimensionless" else f"a {dimension}"


def parse_quantity(text: str, dimension: str | None = None) -> float:
    """'2mm' -> 0.002, '20.5um' -> 2.05e-05, '1.5e-3' -> 0.0015 (SI when no unit).

    With ``dimension`` ('length', 'time', 'pressure', 'density', 'force', 'frequency' or
    'dimensionless'),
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
                 error: type[InputError] = InputError) -> Any:
    """``value`` of the field ``name`` checked and converted: a float (an int with ``integer``).

    Accepts numbers (not bools) and text: ``"2mm"`` for a length, ``"7"`` anywhere. Refuses
    other types, a unit of another ``dimension``, NaN and infinities, non-integral values of
    ``integer`` fields, and values outside ``lo``/``hi`` (open with ``lo_open``/``hi_open``).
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
        m = _RE.match(value)
        if not m and value.strip().lower().lstrip("+-") in ("nan", "inf", "infinity"):
            raise error(_named(where, f"{name} must be finite (got {show(value)}){allowed()}"))
        if not m:
            hint = f"; {_article(dimension)} may carry a unit: {', '.join(units)}" if units else ""
            raise error(_named(where, f"{name} must be {kind} (got {show(value)}){hint}"))
        unit = m.group(2)
        if unit and unit.lower() not in UNITS:
            hint = f"{_article(dimension)} takes {', '.join(units)}" if units else f"{name} is a plain number"
            raise error(_named(where, f"{name} = {show(value)} has an unknown unit {show(unit)}; {hint}"))
        if unit and UNITS[unit.lower()][0] != dimension:
            raise error(_named(where, f"{name} = {show(value)} is {_article(UNITS[unit.lower()][0])}, "
                                      f"{name} needs {_article(dimension)}"))
        if integer and not unit and _INT_RE.match(value):
            x = int(value)
        else:
            x = _scale(m.group(1), UNITS[unit.lower()][1] if unit else 0)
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
          and (_HOST_RE.match(host) or ":" in host))  # ":" : a bracketed IPv6 address
    if not ok:
        raise error(_named(where, f"{name} = {show(value)} is not a scheduler address {form}"))
    return text


# ---- files -------------------------------------------------------------------------------
MAX_TOML_BYTES = 1_000_000


def read_csv_lines(path: str | Path, *, what: str = "CSV file") -> list[tuple[int, list[str]]]:
    """(line number, cells) of every non-blank line of a CSV file (UTF-8, a byte-order mark
    ignored). Raises InputError naming the file for a directory, a missing or unreadable file."""
    import csv

    path = Path(path)
    where = one_line(str(path))
    if path.is_dir():
        raise InputError(f"{where}: is a directory, not a {what}")
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:  # a spreadsheet's byte-order mark is no data
            lines = list(csv.reader(fh))
    except FileNotFoundError:
        raise InputError(f"{where}: {what} not found") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{where}: {what} cannot be read ({one_line(str(exc))})") from None
    return [(i + 1, r) for i, r in enumerate(lines) if any(c.strip() for c in r)]


def read_toml(path: str | Path, *, what: str = "TOML file", error: type[InputError] = InputError) -> dict:
    """The table of a TOML file; any problem (missing, a directory, binary, bad TOML) is one line."""
    path = Path(path)
    where = one_line(str(path))
    try:
        st = path.stat()
    except (OSError, ValueError) as exc:
        reason = "not found" if isinstance(exc, FileNotFoundError) else f"cannot be read ({_reason(exc)})"
        raise error(f"{where}: {what} {reason}") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{where}: is a directory, not a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{where}: is not a regular file (a {what} is a TOML text file)")
    if st.st_size > MAX_TOML_BYTES:
        raise error(f"{where}: {st.st_size} bytes is too large for a {what} (at most {MAX_TOML_BYTES} bytes)")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error(f"{where}: {what} cannot be read ({_reason(exc)})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{where}: not a text file (byte 0x{raw[exc.start]:02x} at offset {exc.start} is not UTF-8); "
                    f"a {what} is TOML text") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{where}: not valid TOML ({one_line(str(exc))})") from None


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

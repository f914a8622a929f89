"""Parsing of ``name=value`` overrides with optional length units (CLI boundary only)."""

from __future__ import annotations

import math
import re
from decimal import Decimal

__all__ = ["parse_quantity", "parse_assignment"]

# decimal exponent of each unit: scaling in Decimal keeps "5.9ms" == 5.9e-3 exactly
_EXPONENTS = {"m": 0, "mm": -3, "um": -6, "µm": -6, "μm": -6, "nm": -9, "s": 0, "ms": -3, "us": -6,
              "pa": 0, "gpa": 9}
_RE = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-zA-Zµμ/0-9]*)\s*$")


def parse_quantity(text: str) -> float:
    """'2mm' -> 0.002, '20.5um' -> 2.05e-05, '1.5e-3' -> 0.0015 (SI when no unit)."""
    m = _RE.match(text)
    if not m:
        raise ValueError(f"cannot read {text!r} as a number with an optional unit (m, mm, um, nm, GPa)")
    number, unit = m.group(1), m.group(2).lower()
    if unit not in _EXPONENTS and unit:
        raise ValueError(f"unknown unit {m.group(2)!r} in {text!r}; use m, mm, um (or µm), nm, GPa, s, ms or us")
    out = float(Decimal(number).scaleb(_EXPONENTS[unit])) if unit else float(number)
    if not math.isfinite(out):
        raise ValueError(f"{text!r} is not finite")
    return out


def parse_assignment(text: str) -> tuple[str, float]:
    """'Lf=2mm' -> ('Lf', 0.002)."""
    if "=" not in text:
        raise ValueError(f"--set expects NAME=VALUE (e.g. Lf=2mm), got {text!r}")
    name, value = text.split("=", 1)
    name = name.strip()
    if not name:
        raise ValueError(f"--set expects NAME=VALUE, got {text!r}")
    return name, parse_quantity(value)

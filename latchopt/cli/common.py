"""What every command shares: reading a design, a pulse and the common design options."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..errors import InputError
from ..model.design import SensorDesign
from ..model.dynamics.simulate import MODELS
from ..model.pulses import Pulse, half_sine, step, triangle
from ..units import parse_assignment, parse_quantity

__all__ = ["UserError", "read_design", "read_pulse", "add_design_args"]


class UserError(InputError):
    """Bad command-line input: reported as one line, exit status 2."""


def read_design(args) -> SensorDesign:
    name = args.design
    try:
        if name.endswith(".toml") or Path(name).is_file():
            design = SensorDesign.from_toml(name)
        else:
            design = SensorDesign.named(name)
        changes = dict(parse_assignment(s) for s in (args.set or []))
        return design.replace(**changes) if changes else design
    except (ValueError, OSError) as exc:
        raise UserError(str(exc)) from None


def read_pulse(args) -> Pulse:
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise UserError(f"--duration = {args.duration!r} ms: the pulse duration must be a positive, finite number")
    try:
        # scaled in decimal, so 5.9 ms is the API's 5.9e-3 s to the bit (5.9 * 1e-3 is one ulp off)
        duration = parse_quantity(f"{args.duration!r}ms")
        return {"half-sine": half_sine, "step": step, "triangle": triangle}[args.pulse](duration)
    except ValueError as exc:
        raise UserError(f"--duration: {exc}") from None


def add_design_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", default="design2",
                   help="named design (design1, design2, table4.4, ga-best) or a TOML file [design2]")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a design field, SI or with units: Lf=2mm, wl=3um (repeatable)")
    p.add_argument("--pulse", choices=["half-sine", "step", "triangle"], default="half-sine")
    p.add_argument("--duration", type=float, default=5.9, help="pulse duration in ms [5.9]")
    p.add_argument("--model", choices=list(MODELS), default="2dof")
    p.add_argument("--json", action="store_true", help="print one JSON object")



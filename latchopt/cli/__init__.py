"""Command line: ``python -m latchopt COMMAND``: simulate, threshold, curve, identify, calibrate, run, ...

One module per command group: ``model`` (simulate, threshold, curve), ``design`` (a target to a
checked design), ``fab`` (identify, calibrate),
``actuators`` (actuator, reset), ``mask`` (layout), ``runs``
(run, report, list, show), ``verify`` and ``migrate``; ``common`` holds what they share. Errors in user
input exit with status 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..errors import LatchoptError
from ..units import one_line
from . import actuators, design, die, fab, mask, migrate, model, runs, verify
from .common import OneLineArgumentParser

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineArgumentParser(prog="python -m latchopt", description=__doc__.splitlines()[0].replace("``", ""))
    sub = parser.add_subparsers(dest="command", required=True)
    model.add_commands(sub)
    runs.add_commands(sub)
    design.add_commands(sub)
    verify.add_commands(sub)
    migrate.add_commands(sub)
    fab.add_commands(sub)
    actuators.add_commands(sub)
    mask.add_commands(sub)
    die.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except LatchoptError as exc:
        print(f"error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # ``... | head`` closed stdout: stop quietly, as cat does (before
        # OSError, which it is one of)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:  # a file the command was pointed at cannot be read or written
        print(f"error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130

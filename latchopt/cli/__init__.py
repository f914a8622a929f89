"""Command line: ``python -m latchopt {simulate,threshold,run,report,list,show}``.

One module per command group: ``model`` (simulate, threshold) and ``runs`` (run, report, list,
show); ``common`` holds what they share. Errors in user input exit with status 2 and one line
on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import LatchoptError
from . import model, runs

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m latchopt", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    model.add_commands(sub)
    runs.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except LatchoptError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130

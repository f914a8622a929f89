"""``migrate``: chain a run written by an older latchopt (format 1) once, so it resumes anywhere."""

from __future__ import annotations

from pathlib import Path

from ..optimize.specs import load_run
from .common import UserError, run_directory

__all__ = ["add_commands"]


def add_commands(sub) -> None:
    p = sub.add_parser("migrate", help="chain a legacy run directory (journal format 1) after a full verification, "
                                       "and write its checkpoint as data")
    p.add_argument("name", help="run directory, or a run name (runs/NAME/)")
    p.add_argument("--spec", help="the run spec, when run.json's name does not find it")
    p.set_defaults(func=cmd_migrate)


def cmd_migrate(args) -> int:
    from ..optimize.migrate import migrate

    path = Path(args.name)
    if not path.is_dir():
        if "/" in args.name or not args.name:
            raise UserError(f"{args.name!r} is not a directory")
        path = run_directory(args.name, load_run(args.name), write=True)
    spec = load_run(args.spec) if args.spec else None
    migrate(path, spec, progress=lambda s: print(s, flush=True))
    return 0

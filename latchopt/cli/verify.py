"""``verify``: check a run directory end to end (journal, tables, checkpoint, run.json)."""

from __future__ import annotations

from pathlib import Path

from ..optimize.specs import load_run, project_root
from ..report.verify import verify_run

__all__ = ["add_commands"]


def add_commands(sub) -> None:
    p = sub.add_parser("verify", help="check a run directory: journal, tables, checkpoint and run.json agree")
    p.add_argument("name", help="run directory, or a run name (runs/NAME/)")
    p.set_defaults(func=cmd_verify)


def cmd_verify(args) -> int:
    path = Path(args.name)
    if not path.is_dir():
        path = project_root() / "runs" / load_run(args.name).name
    found = verify_run(path)
    print(f"{path}:")
    print("\n".join(found.lines()))
    print(f"{len(found.problems)} problem(s)" if found.problems else "everything agrees")
    return 1 if found.problems else 0

"""``verify``: check a run directory end to end (journal, tables, checkpoint, run.json)."""

from __future__ import annotations

from pathlib import Path

from ..optimize.specs import check_run_setting, load_run
from ..report.verify import verify_run
from .common import UserError, run_directory

__all__ = ["add_commands"]


def add_commands(sub) -> None:
    p = sub.add_parser("verify", help="check a run directory: journal, tables, checkpoint and run.json agree")
    p.add_argument("name", help="run directory, or a run name (runs/NAME/)")
    p.add_argument("--replay", action="store_true",
                   help="also replay the journal through the seeded search: is the run reproducible from its seed "
                        "here? (informational: runs are extended from their checkpoint)")
    p.add_argument("--resimulate", metavar="N",
                   help="also re-simulate N sampled designs per generation with this model and machine, and report "
                        "the largest difference from the journal (rounding level, search precision, or a problem)")
    p.set_defaults(func=cmd_verify)


def cmd_verify(args) -> int:
    if not args.name.strip():
        raise UserError(f"verify: {args.name!r} is not a run directory or run name")
    path = Path(args.name)
    if not path.is_dir():
        path = run_directory(args.name, load_run(args.name), write=False)
    per_generation = 0
    if args.resimulate is not None:
        per_generation = int(check_run_setting("generations", args.resimulate, name="--resimulate", error=UserError))
    found = verify_run(path)
    if args.replay or per_generation:
        from ..archive.rundir import RunDirectory
        from ..report.run_state import replay_findings, resimulate_findings

        rd = RunDirectory(path)
        meta, contents = rd.read_meta(), rd.journal.read(warn=False)
        if args.replay:
            ok, problems = replay_findings(rd, meta, contents)
            found.ok += ok
            found.problems += problems
        if per_generation:
            ok, problems = resimulate_findings(rd, meta, contents, per_generation)
            found.ok += ok
            found.problems += problems
    print(f"{path}:")
    print("\n".join(found.lines()))
    print(f"{len(found.problems)} problem(s)" if found.problems else "everything agrees")
    return 1 if found.problems else 0

"""``ladder``: a die of sensors at a ladder of thresholds, from its spec to a checked die.

    python -m latchopt ladder runs/ladder-25-400/ladder.toml [--generations N] [--n-jobs N]
        [--fresh] [--json] [--mask DIE.gds]

For each level it writes ``DIR/level-<L>g/problem.toml`` and ``run.toml`` (DIR is the ladder
spec's folder) and runs that level's robust search into ``DIR/level-<L>g/run/``, an archive
like any other (resumed by the same command; Ctrl-C keeps what is done). Then it assembles
the die-level front from the levels' archives and checks the chosen die with the bias
shared by its sensors (:mod:`latchopt.die.check`), writing ``ladder.csv``, ``ladder.json``,
``bands.png`` and ``front.png`` into DIR. The spec is checked before anything is written.
"""

from __future__ import annotations

import json
import sys
import time
from argparse import Namespace
from pathlib import Path

from ..errors import LatchoptError
from ..units import show_path
from .common import ProgressLine, UserError, check_plot_path, emit, json_ready

__all__ = ["add_commands"]


def add_commands(sub) -> None:
    p = sub.add_parser("ladder", help="a die of sensors at a ladder of thresholds: per-level searches, the die "
                                      "assembled and checked")
    p.add_argument("spec", help="the ladder spec (a TOML file, e.g. runs/ladder-25-400/ladder.toml)")
    p.add_argument("--generations", type=int, default=None, help="generations of each level's search [the spec's]")
    p.add_argument("--n-jobs", type=int, default=None, help="parallel workers [the spec's, capped to the machine]")
    p.add_argument("--fresh", action="store_true", help="start every level's search over (old results moved aside)")
    p.add_argument("--assemble-only", action="store_true",
                   help="do not search: assemble and check the die from the levels' archives as they are")
    p.add_argument("--json", action="store_true", help="print the die's table as JSON")
    p.add_argument("--mask", default=None, metavar="FILE.gds",
                   help="also the checked die as a GDSII mask: every level's sensor side by side, the second "
                        "axis turned by 90 deg, pre-compensated for the expected bias (an existing file is set "
                        "aside)")
    p.set_defaults(func=cmd_ladder)


def _write_specs(spec, folder: Path) -> list[tuple[Path, Path]]:
    """Each level's problem and run specs, written when absent; refused when a level's folder
    holds the specs of another search (the ladder spec was edited)."""
    import tempfile

    from ..archive.atomic import atomic_write_bytes
    from ..die.spec import level_specs
    from ..optimize.specs import load_run

    planned: list[tuple[Path, str | None, str | None]] = []
    with tempfile.TemporaryDirectory() as tmp:  # every level's specs load before any is written
        for level in spec.levels:
            problem, run = level_specs(spec, level)
            scratch = Path(tmp) / level.label
            scratch.mkdir()
            (scratch / "problem.toml").write_text(problem)
            (scratch / "run.toml").write_text(run)
            try:
                new = load_run(str(scratch / "run.toml"))
            except LatchoptError as exc:
                raise UserError(f"{show_path(str(spec.path))}: level {level.level_g:g} g makes a spec that is "
                                f"refused: {str(exc).replace(str(scratch) + '/', '')}") from None
            target = folder / level.label
            if target.is_symlink() or (target.exists() and not target.is_dir()):
                raise UserError(f"{show_path(str(target))} is a file or a link, not the folder of the "
                                f"{level.level_g:g} g level; move it aside")
            if (target / "run.toml").exists() or (target / "problem.toml").exists():
                try:
                    old = load_run(str(target / "run.toml"))
                except LatchoptError as exc:
                    raise UserError(f"{show_path(str(target))} holds specs that do not load ({exc}); move it "
                                    "aside") from None
                if old.fingerprint() != new.fingerprint():  # generations may grow: not in it
                    raise UserError(f"{show_path(str(target))} holds the search of another ladder spec (the spec "
                                    f"was edited); move {show_path(str(target))} aside, or put the edited spec "
                                    "in a folder of its own")
                planned.append((target, None, None))
            else:
                planned.append((target, problem, run))
    out = []
    for target, problem_text, run_text in planned:
        if problem_text is not None and run_text is not None:
            target.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(target / "problem.toml", problem_text.encode())
            atomic_write_bytes(target / "run.toml", run_text.encode())
        out.append((target / "run.toml", target / "run"))
    return out


def cmd_ladder(args) -> int:
    from ..die.spec import load_ladder
    from .runs import cmd_run

    spec = load_ladder(args.spec)
    mask = check_plot_path("--mask", args.mask, ("gds",)) if args.mask is not None else None
    for option in ("generations", "n_jobs"):
        value = getattr(args, option)
        if value is not None and not (isinstance(value, int) and 1 <= value <= 10_000):
            raise UserError(f"--{option.replace('_', '-')} = {value} must be a whole number in [1, 10000]")
    folder = spec.path.parent
    if args.assemble_only:  # nothing is written before the archives are known to be there
        paths = [(folder / lv.label / "run.toml", folder / lv.label / "run") for lv in spec.levels]
        absent = [lv.label for lv, (toml, _) in zip(spec.levels, paths, strict=True) if not toml.is_file()]
        if absent:
            raise UserError(f"--assemble-only: {show_path(str(folder))} has no search of {', '.join(absent)} yet; "
                            f"run python -m latchopt ladder {show_path(str(spec.path))} first")
        _write_specs(spec, folder)  # every level's specs exist: this only checks they are this ladder's
    else:
        paths = _write_specs(spec, folder)
    out = sys.stderr if args.json else sys.stdout
    start = time.perf_counter()
    if not args.assemble_only:
        for k, ((run_toml, run_dir), level) in enumerate(zip(paths, spec.levels, strict=True)):
            print(f"[{spec.name}] level {k + 1}/{len(spec.levels)}: {level.level_g:g} g in "
                  f"[{level.low_g:.4g}, {level.high_g:.4g}] g -> {show_path(str(run_dir))}", file=out, flush=True)
            code = _run_level(cmd_run, run_toml, run_dir, args, out, spec.generations)
            if code != 0:
                return code
    from ..die.check import assemble

    line = ProgressLine(out)
    result = assemble(spec, [d for _, d in paths], progress=lambda s: line(f"[{spec.name}] {s}"))
    line.done(f"[{spec.name}] die assembled and checked in {time.perf_counter() - start:.0f} s")
    mask_line = None
    if mask is not None:
        from ..die.check import write_mask
        from ..mask.export import DRCError

        try:
            written, old, cells = write_mask(result, Path(mask))
        except DRCError as exc:
            raise UserError(f"--mask: {exc}") from None
        turned = [c for c in cells if c.endswith("_Y")]
        mask_line = (f"  mask: {show_path(str(written))}, design-rule check passed: cells "
                     f"{', '.join(c for c in cells if c not in turned)} in the top cell DIE"
                     + (f", each placed again turned by 90 deg ({', '.join(turned)})" if turned else "")
                     + (f"; the previous file kept as {old.name}" if old is not None else ""))
    if args.json:
        emit(json.dumps(json_ready(result.to_dict()), indent=2, default=float, allow_nan=False))
        return 0
    emit(*result.summary_lines(), *([mask_line] if mask_line else []))
    return 0


def _run_level(cmd_run, run_toml: Path, run_dir: Path, args, out, spec_generations: int) -> int:
    import contextlib

    with contextlib.redirect_stdout(out) if out is not sys.stdout else contextlib.nullcontext():
        # the ladder spec's generations unless --generations: an edited spec extends its levels
        generations = args.generations if args.generations is not None else spec_generations
        return cmd_run(Namespace(name=str(run_toml), out=str(run_dir), generations=generations, pop_size=None,
                                 seed=None, n_jobs=args.n_jobs, backend=None, scheduler=None, fresh=args.fresh))

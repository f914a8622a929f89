"""``python -m latchopt migrate DIR``: chain a legacy run once, after a full verification.

A run written before format 2 has a legacy journal (lines with CRC-32s, or none) and, for a
population search, a pickled checkpoint that is never loaded. Such a run can be read but not
extended: its state could only be rebuilt by replaying the journal through the seeded
search, which reproduces it only where the floating point matches. ``migrate`` does that
replay once, here, and writes what any machine can resume from:

1. verification: the legacy journal reads without damage, its evaluations and generations
   tables rebuilt from it equal the stored ones value for value, and replaying every
   population generation here gives the journal's designs. Replay reruns pymoo's operators,
   whose rounding differs between CPUs: an offspring up to :data:`ADOPT_ULPS` rounding steps
   from the journal's design in every variable is given the journal's bits (the journal is
   the record of what was evaluated), so the parents of every later generation are the
   journal's; any larger difference (a flipped tournament gives a different design, not a
   nearby one) stops the migration. The count and size of such adoptions are reported and
   kept in run.json. This is the one place designs are matched within a tolerance, and only
   to rebuild a state that every later generation then confirms: a resume never does it;
2. a new chained journal (:mod:`latchopt.archive.journal`): the run's identity line, then
   the same records and completion events, value for value. Generations of the oldest
   journals have no completion event; one is written for each, with the elapsed time of the
   stored generations table, at the place that makes the rebuilt table the stored one (this
   is checked before anything is written);
3. ``checkpoint.json`` (:mod:`latchopt.archive.checkpoint`) of the replayed state.

Nothing is deleted: the legacy journal is kept as ``evaluations.jsonl.legacy-<time>`` and a
pickled checkpoint is set aside as ``checkpoint.pkl.legacy-<time>``. The tables are not
rewritten (they were checked equal). ``run.json`` records the migration, with its command.
"""

from __future__ import annotations

import datetime as _dt
import secrets
import shutil
import sys
import tempfile
from pathlib import Path

import pandas as pd

from .. import __version__
from ..archive.atomic import atomic_write_bytes, dated_name
from ..archive.checkpoint import save_checkpoint
from ..archive.journal import CHECKPOINT_EVENT, RUN_EVENT, Journal, JournalContents
from ..archive.rundir import RunDirectory, machine
from ..archive.signature import sign
from ..errors import RunError
from .algorithms import ALGORITHMS, POPULATION_STAGES, STAGES, population_algorithm
from .history import GENERATION_EVENT, rebuild_generations
from .objectives import objective_columns
from .seeding import initial_sampling
from .specs import RunSpec, load_run

__all__ = ["migrate", "chained_lines", "ADOPT_ULPS"]

#: how far (rounding steps per variable, at the scale of its upper bound) a replayed offspring may
#: be from the journal's design for the journal's to be kept. Another CPU's np.power in pymoo's SBX
#: moves offspring by 1-2 steps (issue 20: 1.2e-16 to 2.9e-16 relative; migrating the archives
#: here: at most 1.5 steps, in 899 of 14,000 nsga2-footprint-thesis designs); a flipped tournament or a
#: different mutation gives a different design, millions of steps away
ADOPT_ULPS = 4


def chained_lines(contents: JournalContents, legacy_generations: pd.DataFrame | None, *, run_id: str,
                  fingerprint: str, seed: int) -> list[dict]:
    """The lines of the chained journal of a legacy one (without ``_seq``/``_chain``)."""
    rows = contents.rows
    placed: dict[int, list[dict]] = {}  # position (rows before it) -> events there
    for e in contents.events:
        if e.get("_event") == "torn":
            continue  # bookkeeping of the old line numbers: the torn line is not carried over
        placed.setdefault(e["_rows"], []).append({k: v for k, v in e.items() if k not in ("_rows", "_line")})
    with_events = {(e["stage"], e["generation"]) for e in contents.events if e.get("_event") == GENERATION_EVENT}
    before = rows[: contents.legacy_rows]

    def order(stage: str, generation: int) -> tuple[int, int]:
        return STAGES.get(stage, len(STAGES)), generation

    if legacy_generations is not None and len(legacy_generations):
        for g in legacy_generations.to_dict("records"):
            key = (g["stage"], int(g["generation"]))
            if key in with_events:
                continue
            at = max((i + 1 for i, r in enumerate(before) if order(r["stage"], r["generation"]) <= order(*key)),
                     default=0)
            if at == 0:
                continue
            placed.setdefault(at, []).append({"_event": GENERATION_EVENT, "stage": key[0], "generation": key[1],
                                              "elapsed_s": float(g.get("elapsed_s", float("nan")))})
    out: list[dict] = [{"_event": RUN_EVENT, "run_id": run_id, "fingerprint": fingerprint, "seed": int(seed),
                        "format": 2}]
    for i in range(len(rows) + 1):
        out += placed.get(i, [])
        if i < len(rows):
            out.append(dict(rows[i]))
    return out


def _same(a: pd.DataFrame | None, b: pd.DataFrame, what: str) -> None:
    if a is None:
        raise RunError(f"migrate: {what} is missing, so the journal cannot be checked against it; run the legacy "
                       "version's command to rebuild it first. Nothing was changed")
    try:
        pd.testing.assert_frame_equal(a.reset_index(drop=True), b.reset_index(drop=True), check_exact=True,
                                      check_dtype=False)
    except AssertionError as exc:
        diff = " ".join(str(exc).split())[:160]
        raise RunError(f"migrate: {what} differs from the table the journal rebuilds ({diff})"
                       "; nothing was changed") from None


def _check_legacy_generations(contents: JournalContents, table: pd.DataFrame | None, rd: RunDirectory) -> None:
    """The stored generations table must name every generation of the legacy rows (it decides where
    their completion events go), with elapsed times that are times."""
    have = set()
    if table is not None and len(table):
        for g in table.to_dict("records"):
            elapsed = g.get("elapsed_s", float("nan"))
            if not (isinstance(elapsed, (int, float)) and (elapsed != elapsed or 0 <= elapsed < 1e9)):
                raise RunError(f"migrate: {rd.tables.path('generations')} gives generation {g.get('generation')} the "
                               f"elapsed time {elapsed!r}, which is not a time; nothing was changed")
            have.add((g.get("stage"), g.get("generation")))
    have |= {(e["stage"], e["generation"]) for e in contents.events if e.get("_event") == GENERATION_EVENT}
    missing = sorted({(r["stage"], r["generation"]) for r in contents.rows[: contents.legacy_rows]} - have,
                     key=lambda k: (str(k[0]), k[1]))
    if missing:
        raise RunError(f"migrate: the journal holds generation {missing[0][1]} of stage {missing[0][0]}, which "
                       f"{rd.tables.path('generations')} does not list: the table was damaged, and the journal alone "
                       "cannot say when that generation completed. Nothing was changed")


def _finish(rd: RunDirectory, meta: dict, contents: JournalContents, pending: dict, progress, name: str = "") -> dict:
    """Set the pickle aside and record the migration in run.json (the journal is already chained)."""
    moved = rd.set_aside(rd.legacy_checkpoint, "legacy") if rd.legacy_checkpoint.is_file() else None
    record = {"time": _dt.datetime.now(_dt.timezone.utc).isoformat(), "latchopt": __version__,
              "command": " ".join(["python -m latchopt"] + sys.argv[1:]) if sys.argv[1:2] == ["migrate"]
              else f"python -m latchopt migrate {rd.path}",
              "from_format": 1, "to_format": 2, "legacy_journal": pending.get("legacy_journal"),
              "legacy_checkpoint": moved.name if moved else None, "checkpoint": pending.get("checkpoint"),
              "replay_adopted": pending.get("adopted"), "platform": machine()}
    meta = {k: v for k, v in meta.items() if k != "migrating"}
    meta.setdefault("migrations", []).append(record)
    meta["run_id"] = contents.run_id
    meta["journal"] = {"lines": contents.lines, "head": contents.head}
    try:
        meta["signature"] = sign(str(contents.run_id), contents.lines, contents.head)
    except RunError:
        pass
    rd.write_meta(meta)
    progress(f"[{name or meta.get('name')}] migrated: run {contents.run_id}, {contents.lines} chained lines; the "
             f"legacy journal is kept as {pending.get('legacy_journal')}"
             + (f", the pickle as {moved.name}" if moved else ""))
    return record


def migrate(path: str | Path, spec: RunSpec | None = None, *, progress=print) -> dict:
    """Migrate the legacy run in ``path`` (module docstring); returns the migration record."""
    from .evaluation import LatchProblem
    from .runner import _Run  # the runner's replay, answered from the journal

    rd = RunDirectory(path)
    rd.check_no_links()
    if not rd.journal.is_file():
        raise RunError(f"{rd.path} holds no journal (evaluations.jsonl): it is not a run directory")
    rd.acquire()
    try:
        meta = rd.read_meta()
        contents = rd.journal.read(warn=False)
        pending = meta.get("migrating") if isinstance(meta.get("migrating"), dict) else None
        if contents.chained and pending and contents.run_id == pending.get("run_id") and contents.lines:
            return _finish(rd, meta, contents, pending, progress)  # killed after the journal was replaced
        if contents.chained:
            raise RunError(f"{rd.journal.path} is already chained (format 2): there is nothing to migrate")
        if meta.get("run_id") or meta.get("journal"):
            raise RunError(f"{rd.run_json} names the chained run {meta.get('run_id')}, but its journal is a legacy "
                           "one: the journal was swapped or stripped, and is not migrated. Nothing was changed; "
                           "restore the run's own journal")
        if contents.torn_line is not None:
            raise RunError(f"{rd.journal.path} ends in a torn line: resume it with the version that wrote it, or "
                           "copy the journal without that line, then migrate")
        if spec is None:
            if not meta.get("name"):
                raise RunError(f"{rd.run_json} names no run: give the spec with --spec NAME")
            spec = load_run(meta["name"])
        if meta.get("fingerprint") != spec.fingerprint():
            raise RunError(f"{rd.path} holds a run of fingerprint {meta.get('fingerprint')}, the spec {spec.name} "
                           f"has {spec.fingerprint()}: give the run's own spec with --spec. Nothing was changed")
        obj_cols = objective_columns(spec.problem.objectives)
        old_gens = rd.tables.read("generations")
        old_ev = rd.tables.read("evaluations")
        _check_legacy_generations(contents, old_gens, rd)
        run_id = secrets.token_hex(8)
        lines = chained_lines(contents, old_gens, run_id=run_id, fingerprint=spec.fingerprint(), seed=spec.seed)
        data = rd.journal.write_lines(lines)
        with tempfile.TemporaryDirectory(dir=rd.path, prefix=".migrate-") as tmp:
            new = Journal(Path(tmp) / "evaluations.jsonl")
            new.path.write_bytes(data)
            chained = new.read(warn=False)
        from .runner import evaluations_frame

        _same(old_ev, evaluations_frame(chained.rows), "evaluations.parquet")
        gens = rebuild_generations(chained, obj_cols, spec.hv_ref)
        _same(old_gens, pd.DataFrame(gens), "generations.parquet")
        old_res = rd.tables.read("result")
        if old_res is not None:
            from .result import result_table

            _same(old_res, result_table(evaluations_frame(chained.rows), spec.algorithm, obj_cols), "result.parquet")
        progress(f"[{spec.name}] the chained journal rebuilds both tables value for value")
        checkpoint = None
        adopted: dict = {"designs": 0, "max_ulps": 0, "generations": []}
        stages = [s for s in ALGORITHMS[spec.algorithm].stages if s in POPULATION_STAGES]
        if stages:
            from pymoo.termination.max_gen import MaximumGenerationTermination

            stage = stages[0]
            done = max((g["generation"] for g in gens if g["stage"] == stage), default=0)
            r = _Run(spec, rd, progress)
            algorithm = population_algorithm(stage, spec.pop_size, initial_sampling(spec))
            problem = LatchProblem(spec.problem, None)
            algorithm.setup(problem, termination=MaximumGenerationTermination(done + 1), seed=spec.seed,
                            verbose=False)
            # RunError if this machine does not reproduce it to within ADOPT_ULPS rounding steps
            adopted = r.replay(algorithm, problem, stage, done, adopt_ulps=ADOPT_ULPS)
            r.run_id = run_id
            r.lines_of = {(row["generation"], tuple(row.get(v) for v in spec.problem.variables)): line
                          for row, line in zip(chained.rows, chained.row_lines, strict=True)
                          if row["stage"] in POPULATION_STAGES}
            from .state import capture

            last = [e for e in chained.events if e.get("_event") == GENERATION_EVENT and e["stage"] == stage][-1]
            checkpoint = capture(algorithm, run_id=run_id, fingerprint=spec.fingerprint(), seed=spec.seed,
                                 stage=stage, generation=done, elapsed_s=float(last.get("elapsed_s", 0.0)),
                                 journal_lines=chained.lines, journal_head=chained.head, lines_of=r.lines_of,
                                 version=__version__)
            if adopted["designs"]:
                where = ", ".join(map(str, adopted["generations"]))
                progress(f"[{spec.name}] replayed generations 1-{done} here: {adopted['designs']} offspring "
                         f"(generations {where}) came out up to {adopted['max_ulps']:.3g} rounding steps from the "
                         "journal's and were given the journal's bits; all others are the journal's")
            else:
                progress(f"[{spec.name}] replayed generations 1-{done} here: every design is the journal's bit for bit")
        # everything checked: write (nothing deleted; the legacy files are kept beside). run.json
        # first says a migration to run_id is under way, so that one killed after the journal was
        # replaced is finished by running migrate again
        copy = dated_name(rd.journal.path, "legacy")
        pending = {"run_id": run_id, "legacy_journal": copy.name, "adopted": adopted,
                   "checkpoint": checkpoint is not None}
        rd.write_meta(dict(meta, migrating=pending))
        shutil.copy2(rd.journal.path, copy)
        if checkpoint is not None:
            digest = save_checkpoint(rd.checkpoint, checkpoint)
            lines.append({"_event": CHECKPOINT_EVENT, "stage": checkpoint.stage, "generation": checkpoint.generation,
                          "sha256": digest})
            data = rd.journal.write_lines(lines)
        atomic_write_bytes(rd.journal.path, data)
        return _finish(rd, rd.read_meta(), rd.journal.read(warn=False), pending, progress, spec.name)
    finally:
        rd.release()

"""What ``verify`` says of a run's identity, checkpoint, signature and whether it can be extended here.

Kept apart from the table checks of :mod:`latchopt.report.verify`: these read the run's
state (the checkpoint, the chain head, the signature), not its tables.
"""

from __future__ import annotations

from ..archive.checkpoint import CheckpointError, check_against_journal, read_checkpoint
from ..archive.journal import JournalContents
from ..archive.rundir import RunDirectory
from ..archive.signature import signature_status
from ..errors import RunError

__all__ = ["state_findings"]


def state_findings(rd: RunDirectory, meta: dict, contents: JournalContents) -> tuple[list[str], list[str]]:
    """(lines that are fine, problems) about the run's identity, checkpoint and signature."""
    from ..optimize.runner import check_meta, journal_progress

    ok: list[str] = []
    problems: list[str] = []
    if contents.chained and contents.run is not None:
        ok.append(f"identity: run {contents.run_id}, journal format 2 (chained), chain head line {contents.lines}")
    elif contents.lines:
        problems.append(f"{rd.journal.path} is a legacy journal (format 1): it can be read but not extended; chain "
                        f"it once with python -m latchopt migrate {rd.path}")
    try:
        check_meta(rd, meta, contents)
    except RunError as exc:
        problems.append(str(exc))
    if rd.legacy_checkpoint.is_file():
        ok.append(f"{rd.legacy_checkpoint.name}: a format-1 (pickle) checkpoint, never loaded")
    done, _ = journal_progress(contents)
    population = meta.get("spec", {}).get("algorithm") in ("ga", "nsga2", "hybrid")
    if rd.checkpoint.is_file():
        try:
            ck = read_checkpoint(rd.checkpoint)
            completed = max((e["generation"] for e in contents.events
                             if e.get("_event") == "generation" and e.get("stage") == ck.stage), default=0)
            variables = meta.get("spec", {}).get("problem", {}).get("variables", [])
            check_against_journal(ck, contents, fingerprint=str(meta.get("fingerprint", "")),
                                  seed=meta.get("seed", -1), variables=variables, completed=completed)
            ok.append(f"checkpoint: generation {ck.generation} of stage {ck.stage}, every population member a "
                      "journal row: the search state can be rebuilt here and the run extended")
        except CheckpointError as exc:
            problems.append(str(exc))
    elif population and done and contents.chained:
        problems.append(f"{rd.checkpoint} is missing: the run can be extended only where replaying its journal "
                        "reproduces it")
    if contents.chained:
        status, bad = signature_status(meta.get("signature"), contents.run_id, contents.chain)
        (problems if bad else ok).append(f"signature: {status}")
    return ok, problems


#: relative differences up to this are one or a few rounding steps of the arithmetic
ROUNDING_LEVEL = 1e-9


def _spec_of(meta: dict):
    """The committed run spec named in run.json, if it is the run's (same fingerprint), else None."""
    from ..errors import LatchoptError
    from ..optimize.specs import load_run

    try:
        spec = load_run(str(meta.get("name", "")))
    except LatchoptError:
        return None
    return spec if spec.fingerprint() == meta.get("fingerprint") else None


def replay_findings(rd: RunDirectory, meta: dict, contents: JournalContents) -> tuple[list[str], list[str]]:
    """Whether replaying the journal through the seeded search reproduces it here (informational:
    a run is extended from its checkpoint, not by replay)."""
    from pymoo.termination.max_gen import MaximumGenerationTermination

    from ..optimize.algorithms import ALGORITHMS, POPULATION_STAGES, population_algorithm
    from ..optimize.problem import LatchProblem
    from ..optimize.runner import _Run

    spec = _spec_of(meta)
    if spec is None:
        return [], [f"replay: the spec {meta.get('name')!r} of this run is not found with fingerprint "
                    f"{meta.get('fingerprint')}, so the search cannot be replayed"]
    stages = [s for s in ALGORITHMS[spec.algorithm].stages if s in POPULATION_STAGES]
    if not stages:
        return [f"replay: {spec.algorithm} has no population search to replay"], []
    done = max((e["generation"] for e in contents.events if e.get("_event") == "generation"
                and e.get("stage") == stages[0]), default=0)
    if not contents.chained:
        done = max((r["generation"] for r in contents.rows if r["stage"] == stages[0]), default=0)
    r = _Run(spec, rd, lambda s: None)
    algorithm = population_algorithm(stages[0], spec.pop_size)
    problem = LatchProblem(spec.problem, None)
    algorithm.setup(problem, termination=MaximumGenerationTermination(done + 1), seed=spec.seed, verbose=False)
    r.save_checkpoint = lambda *a, **k: None  # type: ignore[method-assign]  # a check changes nothing
    try:
        r.replay(algorithm, problem, stages[0], done)
    except RunError as exc:
        where = str(exc).split(": ", 1)[-1].split(" on this machine")[0]
        return [f"replay: {where} on this machine: the run is reproducible from its seed only where it was made; "
                "it is extended from its checkpoint"], []
    return [f"replay: generations 1-{done} replayed from the seed reproduce the journal's designs bit for bit here"], []


def resimulate_findings(rd: RunDirectory, meta: dict, contents: JournalContents, per_generation: int,
                        ) -> tuple[list[str], list[str]]:
    """Re-simulate ``per_generation`` sampled designs of each generation with the committed model
    and report the largest difference from the journal's numbers.

    Rounding level (relative difference <= :data:`ROUNDING_LEVEL`) is fine; so is a threshold
    within its search precision (the record's ``xtol_g``: a bracketing search's answer moves in
    steps of it); anything larger is a problem (the model or the machine differs materially).
    """
    import numpy as np

    from ..optimize.objectives import objective_columns, threshold_columns
    from ..optimize.problem import evaluate_design

    spec = _spec_of(meta)
    if spec is None:
        return [], [f"re-simulation: the spec {meta.get('name')!r} is not found with this run's fingerprint"]
    p = spec.problem
    rng = np.random.default_rng(0)  # the same sample every time
    by_gen: dict[tuple, list[dict]] = {}
    for row in contents.rows:
        by_gen.setdefault((row["stage"], row["generation"]), []).append(row)
    worst_rel, worst_where, beyond = 0.0, "", []
    n = 0
    for (stage, gen), rows in sorted(by_gen.items(), key=lambda kv: (str(kv[0][0]), kv[0][1])):
        pick = rng.choice(len(rows), size=min(per_generation, len(rows)), replace=False)
        for i in sorted(pick):
            row = rows[i]
            new = evaluate_design(p, tuple(row[v] for v in p.variables), row.get("xtol_g", p.xtol_g))
            n += 1
            cols = [c for c in (*threshold_columns(row), *objective_columns(p.objectives)) if c in new and c in row]
            for c in cols:
                a, b = float(row[c]), float(new[c])
                if a == b:
                    continue
                rel = abs(a - b) / max(abs(a), abs(b), 1e-300)
                if rel > worst_rel:
                    worst_rel, worst_where = rel, f"{c} of {stage} generation {gen} index {row['index']}"
                threshold = c in threshold_columns(row)
                if rel > ROUNDING_LEVEL and not (threshold and abs(a - b) <= float(row.get("xtol_g", p.xtol_g))):
                    beyond.append(f"{c} of {stage} {gen}/{row['index']}: {a:.10g} here {b:.10g}")
    level = ("identical" if worst_rel == 0 else
             "rounding level" if worst_rel <= ROUNDING_LEVEL else "within the threshold search precision")
    if beyond:
        return [], [f"re-simulation of {n} designs: {len(beyond)} values differ beyond rounding and the search "
                    f"precision (first: {beyond[0]})"]
    return [f"re-simulation of {n} designs ({per_generation} per generation): largest relative difference "
            f"{worst_rel:.3g} ({level}{', ' + worst_where if worst_where else ''})"], []

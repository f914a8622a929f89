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
    try:
        rd.check_no_links()
    except RunError as exc:
        problems.append(str(exc))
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
    from ..optimize.evaluation import LatchProblem
    from ..optimize.runner import _Run
    from ..optimize.seeding import initial_sampling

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
    algorithm = population_algorithm(stages[0], spec.pop_size, initial_sampling(spec))
    problem = LatchProblem(spec.problem, None)
    algorithm.setup(problem, termination=MaximumGenerationTermination(done + 1), seed=spec.seed, verbose=False)
    try:
        r.replay(algorithm, problem, stages[0], done, save=False)  # a check changes nothing
    except (KeyError, TypeError, ValueError) as exc:  # a legacy record without the fields a replay reads
        return [], [f"replay: the journal's records cannot be replayed ({type(exc).__name__}: {exc})"]
    except RunError as exc:
        where = str(exc).split(": ", 1)[-1].split(" on this machine")[0]
        return [f"replay: {where} on this machine: the run is reproducible from its seed only where it was made; "
                "it is extended from its checkpoint"], []
    return [f"replay: generations 1-{done} replayed from the seed reproduce the journal's designs bit for bit here"], []


def resimulate_findings(rd: RunDirectory, meta: dict, contents: JournalContents, per_generation: int,
                        generations: tuple[int, ...] | None = None) -> tuple[list[str], list[str]]:
    """Re-simulate ``per_generation`` sampled designs of each generation (or of ``generations``)
    with the committed model and report the largest difference from the journal's numbers.

    Per design: thresholds that differ by at most :data:`ROUNDING_LEVEL` relative are rounding
    level; a threshold further off but within its search precision (the record's ``xtol_g``: a
    bracketing search's answer moves in steps of it, so one rounding step can move it a step) is
    "search precision", and then the objectives computed from the thresholds may move as much.
    Otherwise the objectives must agree to rounding level. Anything else is a problem: the model
    or the machine differs materially.
    """
    import numpy as np

    from ..optimize.evaluation import evaluate_design
    from ..optimize.objectives import objective_columns, threshold_columns

    spec = _spec_of(meta)
    if spec is None:
        return [], [f"re-simulation: the spec {meta.get('name')!r} is not found with this run's fingerprint"]
    p = spec.problem
    rng = np.random.default_rng(0)  # the same sample every time
    by_gen: dict[tuple, list[dict]] = {}
    for row in contents.rows:
        if generations is None or row["generation"] in generations:
            by_gen.setdefault((row["stage"], row["generation"]), []).append(row)

    def rel(a: float, b: float) -> float:
        return 0.0 if a == b else abs(a - b) / max(abs(a), abs(b), 1e-300)

    worst = {"rounding": (0.0, ""), "search": (0.0, "")}
    beyond: list[str] = []
    n = 0
    for (stage, gen), rows in sorted(by_gen.items(), key=lambda kv: (str(kv[0][0]), kv[0][1])):
        pick = rng.choice(len(rows), size=min(per_generation, len(rows)), replace=False)
        for i in sorted(pick):
            row = rows[i]
            xtol = float(row.get("xtol_g", p.xtol_g))
            new = evaluate_design(p, tuple(row[v] for v in p.variables), xtol)
            n += 1
            where = f"{stage} generation {gen} index {row['index']}"
            t_cols = [c for c in threshold_columns(row) if c in new]
            o_cols = [c for c in objective_columns(p.objectives) if c in new and c in row and c not in t_cols]
            t_rel = {c: rel(float(row[c]), float(new[c])) for c in t_cols}
            far = [c for c in t_cols if t_rel[c] > ROUNDING_LEVEL and abs(float(row[c]) - float(new[c])) > xtol]
            level = "search" if any(v > ROUNDING_LEVEL for v in t_rel.values()) else "rounding"
            for c in far:
                beyond.append(f"{c} of {where}: {row[c]:.10g} here {new[c]:.10g} (search precision {xtol:g} g)")
            for c in t_cols + o_cols:
                r = rel(float(row[c]), float(new[c]))
                if c in o_cols and level == "rounding" and r > ROUNDING_LEVEL:
                    beyond.append(f"{c} of {where}: {row[c]:.10g} here {new[c]:.10g} with its thresholds identical")
                if r > worst[level][0]:
                    worst[level] = (r, f"{c} of {where}")
    if beyond:
        return [], [f"re-simulation of {n} designs: {len(beyond)} values differ beyond rounding and the search "
                    f"precision (first: {beyond[0]})"]
    parts = [f"rounding level {worst['rounding'][0]:.3g}" + (f" ({worst['rounding'][1]})" if worst["rounding"][1]
                                                              else "")]
    if worst["search"][1]:
        parts.append(f"within the threshold search precision {worst['search'][0]:.3g} ({worst['search'][1]})")
    return [f"re-simulation of {n} designs ({per_generation} per generation): largest relative differences: "
            + "; ".join(parts)], []


def machine_changes(meta: dict) -> list[str]:
    """One line per session that ran on another kind of machine than the session before it."""
    from ..optimize.state import same_machine

    out = []
    sessions = [s for s in meta.get("sessions", []) if isinstance(s, dict)]
    for before, after in zip(sessions, sessions[1:], strict=False):
        a, b = before.get("platform"), after.get("platform")
        if a and b and not same_machine(a, b):
            gen = after.get("from_generation")
            out.append(f"machine changed after generation {gen}: {a.get('cpu')} {'/'.join(a.get('flags', []))} -> "
                       f"{b.get('cpu')} {'/'.join(b.get('flags', []))}; from there on the run is this machine's "
                       "and no longer reproducible from its seed alone")
    return out

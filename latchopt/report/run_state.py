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

"""Archives that travel and can be trusted: data checkpoints, chained journals, run identity.

Every refusal here is one line on stderr, status 2, with every file of the run directory
unchanged byte for byte.
"""

import json
import shutil
from pathlib import Path

import pytest
from conftest import cli_forked as cli
from conftest import table

from latchopt.archive.journal import Journal, chain_digest

#: its module fixture (the `twin` run) is built once: all its tests on one xdist worker
pytestmark = pytest.mark.xdist_group("travel")


def snapshot(path):
    return {p.name: p.read_bytes() for p in sorted(path.iterdir()) if p.is_file()}


def refused(r, *words):
    assert r.returncode == 2, (r.returncode, r.stdout[-500:], r.stderr)
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def twin(specs, tmp_path_factory):
    """A second run of the same spec, same seed: another run, with its own identity."""
    out = tmp_path_factory.mktemp("twin") / "run"
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "2")
    assert r.returncode == 0, r.stderr
    return out


def _copy(reference, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    return out


def _extend(specs, out, *extra):
    return cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "4", *extra)


def test_a_journal_from_another_run_of_the_same_spec_is_refused(reference, specs, twin, tmp_path):
    out = _copy(reference, tmp_path)
    shutil.copy(twin / "evaluations.jsonl", out / "evaluations.jsonl")
    before = snapshot(out)
    refused(_extend(specs, out), "swapped")
    assert snapshot(out) == before
    assert cli("verify", str(out)).returncode == 1


def _lines(out):
    return [json.loads(x) for x in (out / "evaluations.jsonl").read_bytes().splitlines()]


def _write(out, objs):
    (out / "evaluations.jsonl").write_text("".join(json.dumps(o) + "\n" for o in objs))


def test_a_line_with_its_checksum_removed_is_refused(reference, specs, tmp_path):
    out = _copy(reference, tmp_path)
    objs = _lines(out)
    objs[3]["threshold_g_mu0.3"] = 1.0
    del objs[3]["_chain"]
    _write(out, objs)
    before = snapshot(out)
    refused(_extend(specs, out), "line 4", "no checksum")
    assert snapshot(out) == before


@pytest.mark.parametrize("where", ["middle", "last"])
def test_an_edited_line_with_a_recomputed_checksum_is_refused(reference, specs, tmp_path, where):
    out = _copy(reference, tmp_path)
    objs = _lines(out)
    k = 3 if where == "middle" else len(objs) - 1
    if where == "last":  # the last line is a completion event: move its elapsed time
        objs[k]["elapsed_s"] = 1.0
    else:
        objs[k]["threshold_g_mu0.3"] = 1.0
    objs[k]["_chain"] = chain_digest(objs[k - 1]["_chain"], objs[k])
    _write(out, objs)
    before = snapshot(out)
    # the next line's chain breaks; the last line has none after it: run.json and the checkpoint record the head
    refused(_extend(specs, out), "chain" if where == "middle" else "was changed or replaced")
    assert snapshot(out) == before


def test_an_inflated_run_json_count_is_refused(reference, specs, tmp_path):
    out = _copy(reference, tmp_path)
    meta = json.loads((out / "run.json").read_text())
    meta["generations_done"] = 5
    (out / "run.json").write_text(json.dumps(meta))
    before = snapshot(out)
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "3")
    refused(r, "generations_done = 5", "holds 3")
    assert snapshot(out) == before


def _checkpoint(out):
    return json.loads((out / "checkpoint.json").read_text())


@pytest.mark.parametrize("craft", ["code", "population", "generation", "rng", "not-json", "deep"])
def test_a_crafted_checkpoint_is_refused_and_nothing_runs(reference, specs, tmp_path, craft):
    out = _copy(reference, tmp_path)
    ck = _checkpoint(out)
    if craft == "code":
        ck["population"][0]["X"] = "__import__('os').system('touch /tmp/latchopt-pwned')"
    elif craft == "population":
        ck["population"][0]["line"], ck["population"][1]["line"] = ck["population"][1]["line"], ck["population"][0][
            "line"]
    elif craft == "generation":
        ck["generation"] = 9
    elif craft == "rng":
        ck["rng"] = {"bit_generator": "MT19937", "state": "os.system"}
    text = json.dumps(ck)
    if craft == "not-json":
        text = "cos\nsystem\n(S'touch /tmp/latchopt-pwned'\ntR."  # a pickle
    elif craft == "deep":
        text = "[" * 100_000 + "]" * 100_000
    (out / "checkpoint.json").write_text(text)
    before = snapshot(out)
    refused(_extend(specs, out), "checkpoint")
    assert snapshot(out) == before
    assert not (tmp_path / "latchopt-pwned").exists()


def test_another_runs_checkpoint_is_refused(reference, specs, twin, tmp_path):
    out = _copy(reference, tmp_path)
    shutil.copy(twin / "checkpoint.json", out / "checkpoint.json")
    before = snapshot(out)
    refused(_extend(specs, out), "another run")
    assert snapshot(out) == before


def test_a_legacy_journal_is_never_appended_to(reference, specs, tmp_path):
    out = _copy(reference, tmp_path)
    legacy = []
    for o in _lines(out)[1:]:
        o = {k: v for k, v in o.items() if k not in ("_seq", "_chain")}
        legacy.append(o)
    _write(out, legacy)
    (out / "checkpoint.json").unlink()
    meta = json.loads((out / "run.json").read_text())
    for key in ("run_id", "journal", "signature"):
        meta.pop(key)
    (out / "run.json").write_text(json.dumps(meta))
    assert not Journal(out / "evaluations.jsonl").read().chained
    before = snapshot(out)
    refused(_extend(specs, out), "legacy journal", "migrate")
    assert snapshot(out) == before


@pytest.mark.slow  # a tiny run killed after its checkpoint, then resumed: a whole run (~40 s loaded)
def test_a_checkpoint_ahead_of_its_completion_event_resumes(reference, specs, tmp_path):
    """Killed between the checkpoint and the completion event: the event is journaled from the checkpoint."""
    out = tmp_path / "run"
    killed = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), env={"LATCHOPT_FAULT": "after-checkpoint:2"})
    assert killed.returncode == -9
    events = [o for o in _lines(out) if o.get("_event") == "generation"]
    assert [e["generation"] for e in events] == [1] and _checkpoint(out)["generation"] == 2
    resumed = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming after generation 2" in resumed.stdout
    import pandas as pd

    pd.testing.assert_frame_equal(table(out), table(reference[0]))
    assert cli("verify", str(out)).returncode == 0


# ---- another machine ------------------------------------------------------------------------------
def _another_machine(monkeypatch):
    """Stand-in for a CPU whose floating point differs: each offspring of pymoo's variation
    operators moves by one rounding step (towards the middle of its bounds, so it stays inside),
    and every number the model returns moves by a relative 1e-12."""
    import numpy as np
    from pymoo.core.mating import Mating

    from latchopt.optimize import evaluation, parallel

    do = Mating.do

    def nudged(self, problem_, pop, n_offsprings, **kwargs):
        off = do(self, problem_, pop, n_offsprings, **kwargs)
        mid = (problem_.xl + problem_.xu) / 2
        for ind in off:
            ind.X = np.nextafter(ind.X, mid)
        return off

    monkeypatch.setattr(Mating, "do", nudged)
    evaluate = evaluation.evaluate_design

    def perturbed(spec, x, xtol_g=None):
        rec = evaluate(spec, x, xtol_g)
        keep = set(spec.variables) | {"simulations", "seconds", "worker"}
        return {k: (v * (1 + 1e-12) if isinstance(v, float) and k not in keep else v) for k, v in rec.items()}

    monkeypatch.setattr(parallel, "evaluate_design", perturbed)
    monkeypatch.setattr(evaluation, "evaluate_design", perturbed)


@pytest.mark.slow  # a real generation of ga-friction, in this process (~30 s on CI)
def test_an_archived_run_extends_on_another_machine(tmp_path, monkeypatch):
    """ga-friction, extended by one generation as on another CPU: the archived rows stay bit for bit,
    verify calls the state rebuildable, and its re-simulation sees the 1e-12 as rounding level."""
    import dataclasses

    import pandas as pd

    from latchopt.optimize.runner import run
    from latchopt.optimize.specs import load_run
    from latchopt.report.run_state import resimulate_findings
    from latchopt.report.verify import verify_run

    root = Path(__file__).parent.parent
    out = tmp_path / "ga-friction"
    shutil.copytree(root / "runs" / "ga-friction", out)
    archived = pd.read_parquet(out / "evaluations.parquet")
    monkeypatch.setenv("LATCHOPT_KEY_FILE", str(tmp_path / "key"))
    _another_machine(monkeypatch)
    spec = dataclasses.replace(load_run("ga-friction", root), generations=8, n_jobs=1, backend="sequential")
    lines = []
    run(spec, out, progress=lines.append)
    assert any("resuming after generation 7" in s for s in lines), lines
    ev = pd.read_parquet(out / "evaluations.parquet")
    assert sorted(ev.generation.unique()) == list(range(1, 9))
    pd.testing.assert_frame_equal(ev[ev.generation <= 7].reset_index(drop=True), archived)
    found = verify_run(out)
    assert not found.problems, found.problems
    assert any("can be rebuilt here" in s for s in found.ok)
    from latchopt.archive.rundir import RunDirectory

    # generation 8 came from "the other machine"; re-simulated as on this one, it differs by the 1e-12
    monkeypatch.undo()
    monkeypatch.chdir(root)  # the run's spec is found by its name
    meta = json.loads((out / "run.json").read_text())
    ok, problems = resimulate_findings(RunDirectory(out), meta, Journal(out / "evaluations.jsonl").read(), 3,
                                       generations=(8,))
    assert not problems and "rounding level 1e-12" in ok[0] and "search precision" not in ok[0], (ok, problems)


def test_show_names_the_generation_where_the_machine_changed(reference, tmp_path):
    out = _copy(reference, tmp_path)
    meta = json.loads((out / "run.json").read_text())
    later = dict(meta["sessions"][-1], from_generation=3,
                 platform=dict(meta["sessions"][-1]["platform"], cpu="Another CPU", flags=["avx512f"]))
    meta["sessions"].append(later)
    (out / "run.json").write_text(json.dumps(meta))
    r = cli("show", str(out))
    assert r.returncode == 0 and "machine changed after generation 3" in r.stdout, r.stdout
    assert "no longer reproducible from its seed alone" in r.stdout


@pytest.mark.parametrize("key", ["directory", "dev-null", "short", "open"])
def test_an_unusable_key_is_refused_before_anything_runs(reference, specs, tmp_path, key):
    out = _copy(reference, tmp_path)
    path = tmp_path / "key"
    if key == "directory":
        path.mkdir()
    elif key == "dev-null":
        path = Path("/dev/null")
    elif key == "short":
        path.write_bytes(b"x" * 5)
        path.chmod(0o600)
    else:
        path.write_bytes(b"x" * 32)
        path.chmod(0o644)
    before = snapshot(out)
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "4",
            env={"LATCHOPT_KEY_FILE": str(path)})
    refused(r, "signing key")
    assert snapshot(out) == before


# ---- found by an attack on the archive (each once let damage through) ------------------------------
@pytest.mark.parametrize("edit", ["generation", "rank", "crowding", "population", "rng", "has_uint32"])
def test_any_edit_of_the_checkpoint_is_refused(reference, specs, tmp_path, edit):
    """The journal records the checkpoint's digest: an edit of any field, consistent or not, is refused."""
    out = _copy(reference, tmp_path)
    ck = _checkpoint(out)
    if edit == "generation":  # would pose as "killed between the checkpoint and its completion"
        ck["generation"] += 1
    elif edit in ("rank", "crowding"):
        ck["population"][0]["data"][edit] = 3
    elif edit == "population":
        ck["population"] = ck["population"][:3]
    elif edit == "rng":
        ck["rng"]["state"]["state"] += 1
    else:
        ck["rng"]["has_uint32"] = 2**80
    (out / "checkpoint.json").write_text(json.dumps(ck))
    before = snapshot(out)
    refused(_extend(specs, out), "checkpoint")
    assert snapshot(out) == before
    assert cli("verify", str(out)).returncode == 1


def test_a_journal_is_never_continued_by_another_spec(reference, specs, tmp_path):
    out = _copy(reference, tmp_path)
    (out / "run.json").unlink()
    (out / "checkpoint.json").unlink()
    other = tmp_path / "other"
    shutil.copytree(specs, other)
    text = (other / "tiny-nsga2.toml").read_text().replace("ref = [1.0, 20.0]", "ref = [1.0, 30.0]")
    (other / "tiny-nsga2.toml").write_text(text)
    before = snapshot(out)
    r = cli("run", str(other / "tiny-nsga2.toml"), "--out", str(out), "--generations", "4")
    refused(r, "another spec or seed")
    assert snapshot(out) == before


@pytest.mark.parametrize("damage", ["spec-null", "platform-text", "journal-record-text"])
def test_a_malformed_run_json_is_one_line(reference, specs, tmp_path, damage):
    out = _copy(reference, tmp_path)
    meta = json.loads((out / "run.json").read_text())
    if damage == "spec-null":
        meta["spec"] = None
    elif damage == "platform-text":
        meta["sessions"][0]["platform"] = "x"
    else:
        meta["journal"]["lines"] = str(meta["journal"]["lines"])
    (out / "run.json").write_text(json.dumps(meta))
    before = snapshot(out)
    for r in (_extend(specs, out), cli("show", str(out)), cli("verify", str(out))):
        # show still shows (status 0, or 2 for a run.json it cannot read) and warns in one line
        assert r.returncode in (0, 1, 2) and "Traceback" not in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) <= 1, r.stderr
    refused(_extend(specs, out), "run.json")
    assert snapshot(out) == before


def test_verify_sees_a_column_of_another_type(reference, tmp_path):
    import pandas as pd

    out = _copy(reference, tmp_path)
    ev = pd.read_parquet(out / "evaluations.parquet")
    ev["feasible"] = ev["feasible"].astype(int)
    ev.to_parquet(out / "evaluations.parquet", index=False)
    r = cli("verify", str(out))
    assert r.returncode == 1 and "feasible" in r.stdout


def test_a_torn_identity_line_is_set_aside_and_the_run_starts(specs, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "evaluations.jsonl").write_bytes(b'{"_event": "run", "run_id": "0c41')  # a crash in the first write
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--out", str(out), "--generations", "1")
    assert r.returncode == 0, r.stderr
    assert list(out.glob("evaluations.jsonl.torn-*")) and Journal(out / "evaluations.jsonl").read().run is not None


def _legacy_copy(tmp_path):
    """runs/ga-friction as the previous version left it (commit 87122b2): a format-1 run."""
    import subprocess

    root = Path(__file__).parent.parent
    out = tmp_path / "legacy"
    out.mkdir()
    for name in ("evaluations.jsonl", "evaluations.parquet", "generations.parquet", "result.parquet", "result.csv",
                 "run.json"):
        data = subprocess.run(["git", "show", f"87122b2:runs/ga-friction/{name}"], cwd=root, capture_output=True,
                              check=True).stdout
        (out / name).write_bytes(data)
    return out


def test_migrate_refuses_a_legacy_table_without_a_generation(tmp_path):
    import pandas as pd

    out = _legacy_copy(tmp_path)
    gens = pd.read_parquet(out / "generations.parquet")
    gens[gens.generation != 3].to_parquet(out / "generations.parquet", index=False)
    before = snapshot(out)
    refused(cli("migrate", str(out)), "generation 3", "does not list")
    assert snapshot(out) == before


def test_migrate_refuses_an_edited_result_and_a_stripped_chained_run(tmp_path):
    import pandas as pd

    out = _legacy_copy(tmp_path)
    res = pd.read_parquet(out / "result.parquet")
    res.loc[0, "footprint_mm2"] = 1.0
    res.to_parquet(out / "result.parquet", index=False)
    before = snapshot(out)
    refused(cli("migrate", str(out)), "result.parquet")
    assert snapshot(out) == before
    (tmp_path / "b").mkdir()
    out = _legacy_copy(tmp_path / "b")
    meta = json.loads((out / "run.json").read_text())
    meta["run_id"] = "f8f5aa0000000000"
    (out / "run.json").write_text(json.dumps(meta))
    before = snapshot(out)
    refused(cli("migrate", str(out)), "chained run")
    assert snapshot(out) == before


def test_a_table_that_disagrees_with_the_journal_is_kept_aside_before_it_is_rebuilt(reference, specs, tmp_path):
    import pandas as pd

    out = _copy(reference, tmp_path)
    ev = pd.read_parquet(out / "evaluations.parquet")
    ev.loc[0, "footprint_mm2"] = 1.0  # valid, but not the journal's
    ev.to_parquet(out / "evaluations.parquet", index=False)
    edited = (out / "evaluations.parquet").read_bytes()
    r = _extend(specs, out)
    assert r.returncode == 0, r.stderr
    aside = list(out.glob("evaluations.parquet.damaged-*"))
    assert len(aside) == 1 and aside[0].read_bytes() == edited and "differs from the table" in r.stdout
    assert cli("verify", str(out)).returncode == 0

"""The archive never loses or executes anything: journal damage, tables, checkpoints, scoring, paths."""

import json
import os
import pickle
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import TIMING, table
from conftest import cli_forked as cli

from latchopt.archive.journal import Journal
from latchopt.cli import main
from latchopt.optimize.evaluation import constraint_vector, evaluate_design, objective_vector
from latchopt.optimize.objectives import OBJECTIVES
from latchopt.optimize.specs import load_problem
from latchopt.report.verify import verify_run


def _snapshot(path):
    return {p.relative_to(path): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def _flip_a_data_byte(path):
    """Flip one byte in the middle of the largest column chunk (page data, not footer statistics)."""
    import pyarrow.parquet as pq

    md = pq.ParquetFile(path).metadata
    chunks = [md.row_group(g).column(c) for g in range(md.num_row_groups) for c in range(md.num_columns)]
    big = max(chunks, key=lambda c: c.total_compressed_size)
    start = big.dictionary_page_offset if big.has_dictionary_page else big.data_page_offset
    data = bytearray(path.read_bytes())
    data[start + big.total_compressed_size // 2] ^= 0xFF
    path.write_bytes(bytes(data))


def _interrupted_copy(reference, tmp_path, name="run"):
    """A copy of the finished tiny run that looks interrupted, so the next run replays it."""
    out = tmp_path / name
    shutil.copytree(reference[0], out)
    meta = json.loads((out / "run.json").read_text())
    meta["status"] = "interrupted"
    (out / "run.json").write_text(json.dumps(meta))
    return out


def _run(specs, out, *extra):
    code = main(["run", str(specs / "tiny-nsga2.toml"), "--out", str(out), *extra])
    return code


# ---- the journal ---------------------------------------------------------------------------------
def test_new_journal_lines_are_numbered_and_chained(reference):
    from latchopt.archive.journal import CHAIN_SEED, chain_digest

    lines = (reference[0] / "evaluations.jsonl").read_text().splitlines()
    objs = [json.loads(x) for x in lines]
    assert [o["_seq"] for o in objs] == list(range(1, len(lines) + 1))
    assert objs[0]["_event"] == "run" and objs[0]["run_id"] == json.loads((reference[0] / "run.json").read_text())[
        "run_id"]
    previous = CHAIN_SEED
    for o in objs:  # each line's checksum covers the one before it
        assert o["_chain"] == chain_digest(previous, o) and "_crc32" not in o
        previous = o["_chain"]
    assert [o["generation"] for o in objs if o.get("_event") == "generation"] == [1, 2, 3]


def test_torn_last_line_is_skipped_and_kept(reference, specs, tmp_path, capsys):
    out = _interrupted_copy(reference, tmp_path)
    journal = out / "evaluations.jsonl"
    original = journal.read_bytes()
    journal.write_bytes(original + b'{"stage": "nsga2", "generation": 4, "ind')  # a crash mid-write
    assert _run(specs, out) == 0
    said = capsys.readouterr().out
    assert "cut short by a crash" in said
    aside = list(out.glob("evaluations.jsonl.torn-*"))
    assert len(aside) == 1 and aside[0].read_bytes().startswith(original)  # the whole file, kept
    assert journal.read_bytes().startswith(original + b'{"stage": "nsga2", "generation": 4, "ind\n')  # appended only
    pd.testing.assert_frame_equal(table(out), table(reference[0]))
    assert Journal(journal).read(warn=False).torn_line is None  # closed by its "torn" event: no warning again


@pytest.mark.parametrize("damage", ["garbage", "flip", "delete", "duplicate", "swap", "empty"])
@pytest.mark.parametrize("line", [1, 5, 10, 19, 21])
def test_damaged_journal_line_stops_the_run_and_changes_nothing(reference, specs, tmp_path, damage, line, capsys):
    """Any single damaged line (but a torn last one) stops the run with one line; nothing on disk changes."""
    out = _interrupted_copy(reference, tmp_path)
    journal = out / "evaluations.jsonl"
    lines = journal.read_bytes().split(b"\n")[:-1]
    n = len(lines)
    k = min(line, n) - 1
    if damage == "garbage":
        lines[k] = b"this is not json"
    elif damage == "flip":
        lines[k] = lines[k].replace(b'"generation": ', b'"generation": 9', 1) if b"generation" in lines[k] else b"{}"
    elif damage == "delete":
        del lines[k]
    elif damage == "duplicate":
        lines.insert(k, lines[k])
    elif damage == "swap":
        j = k + 1 if k + 1 < n else k - 1
        lines[k], lines[j] = lines[j], lines[k]
    else:
        lines[k] = b""
    journal.write_bytes(b"\n".join(lines) + b"\n")
    before = _snapshot(out)
    code = _run(specs, out)
    err = capsys.readouterr().err
    if code == 0:  # the damage did not touch a record: everything must still be there
        assert len(table(out)) >= len(table(reference[0]))
    else:
        assert code == 2 and len(err.strip().splitlines()) == 1 and "journal" in err, err
        # it names the damaged line, or (the last line removed: no gap to see) the chain head run.json and
        # the checkpoint recorded, or the count run.json claims
        assert f"{journal}: line" in err or "was changed or replaced" in err or "holds" in err, err
        assert _snapshot(out) == before


@pytest.mark.parametrize("line", [
    b'{"_seq": 5, "x": 1}',  # parses, but is not a record
    b"[" * 100000 + b"]" * 100000,  # nested past the parser's recursion limit
    b'{"_event": "surprise", "_seq": 5}',  # an event of no known kind
    b'{"stage": "nsga2", "generation": 1, "index": 4, "_seq": 5}',  # a record without its fields
])
def test_crafted_journal_lines_stop_the_run_with_one_line(reference, specs, tmp_path, line, capsys):
    """A checksum proves a line unchanged, not well formed (anyone can compute one): the content is checked too."""
    from latchopt.archive.journal import chain_digest

    out = _interrupted_copy(reference, tmp_path)
    journal = out / "evaluations.jsonl"
    lines = journal.read_bytes().split(b"\n")[:-1]
    if line.startswith(b"{"):
        obj = json.loads(line)
        obj["_chain"] = chain_digest(json.loads(lines[3])["_chain"], obj)
        line = json.dumps(obj).encode()
    lines[4] = line
    journal.write_bytes(b"\n".join(lines) + b"\n")
    before = _snapshot(out)
    assert _run(specs, out) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "journal" in err and "Traceback" not in err, err
    assert _snapshot(out) == before
    assert verify_run(out).problems


def test_deleted_journal_with_tables_present_is_refused(reference, specs, tmp_path, capsys):
    out = _interrupted_copy(reference, tmp_path)
    (out / "evaluations.jsonl").unlink()
    before = _snapshot(out)
    assert _run(specs, out) == 2
    err = capsys.readouterr().err
    assert "the journal lost lines" in err and len(err.strip().splitlines()) == 1
    assert _snapshot(out) == before


@pytest.mark.parametrize("name", ["evaluations", "generations", "result"])
@pytest.mark.parametrize("how", ["delete", "flip", "truncate"])
def test_damaged_or_missing_table_is_rebuilt_from_the_journal(reference, specs, tmp_path, name, how, capsys):
    out = _interrupted_copy(reference, tmp_path)
    p = out / f"{name}.parquet"
    if how == "delete":
        p.unlink()
    elif how == "flip":
        _flip_a_data_byte(p)
    else:
        p.write_bytes(p.read_bytes()[:100])
    assert _run(specs, out) == 0
    for t in ("evaluations", "generations", "result"):
        a = pd.read_parquet(out / f"{t}.parquet", page_checksum_verification=True)
        b = pd.read_parquet(reference[0] / f"{t}.parquet")
        pd.testing.assert_frame_equal(a.drop(columns=TIMING + ["elapsed_s"], errors="ignore"),
                                      b.drop(columns=TIMING + ["elapsed_s"], errors="ignore"))
    if how != "delete":
        assert list(out.glob(f"{name}.parquet.damaged-*")), "a damaged table is set aside, not overwritten"


def test_generations_table_follows_from_the_journal_alone(reference, specs, tmp_path):
    out = _interrupted_copy(reference, tmp_path)
    (out / "generations.parquet").unlink()
    assert _run(specs, out) == 0
    pd.testing.assert_frame_equal(pd.read_parquet(out / "generations.parquet"),
                                  pd.read_parquet(reference[0] / "generations.parquet"))  # elapsed_s included


# ---- checkpoints ---------------------------------------------------------------------------------
class _Payload:
    """Unpickling this writes a marker file: what a crafted checkpoint would do."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.mark.parametrize("path", ["extend", "interrupted", "no-run-json", "verify"])
def test_a_pickled_checkpoint_is_never_loaded(reference, specs, tmp_path, path, capsys):
    """A checkpoint.pkl (the format-1 name) holding code lies beside the data checkpoint: nothing reads it."""
    out = _interrupted_copy(reference, tmp_path)
    marker = tmp_path / "executed"
    (out / "checkpoint.pkl").write_bytes(pickle.dumps({"format": 1, "algorithm": _Payload(marker)}))
    if path == "no-run-json":
        (out / "run.json").unlink()
    if path == "verify":
        found = verify_run(out)
        assert any("never loaded" in m for m in found.ok)
    elif path == "extend":
        assert _run(specs, out, "--generations", "4") == 0
    else:
        assert _run(specs, out) == 0
    assert not marker.exists()
    if path != "verify":
        assert "resuming after generation 3 from" in capsys.readouterr().out
        assert (out / "checkpoint.pkl").is_file()  # left as it was


@pytest.mark.core
def test_the_package_never_unpickles():
    """No pickle, dill or joblib load anywhere in latchopt: checkpoints are data."""
    import re

    root = Path(__file__).parent.parent / "latchopt"
    pattern = re.compile(r"\b(pickle|dill|cloudpickle)\.loads?\b|joblib\.load\b|allow_pickle\s*=\s*True")
    hits = [f"{p}:{n}" for p in root.rglob("*.py") for n, line in enumerate(p.read_text().splitlines(), 1)
            if pattern.search(line)]
    assert not hits, hits


def test_a_checkpoint_from_a_longer_run_is_refused(reference, extended, specs, tmp_path, capsys):
    longer, r = extended  # the reference run, extended to 4 generations
    assert r.returncode == 0 and json.loads((longer / "checkpoint.json").read_text())["generation"] == 4
    out = _interrupted_copy(reference, tmp_path)
    shutil.copy(longer / "checkpoint.json", out / "checkpoint.json")
    before = _snapshot(out)
    capsys.readouterr()
    assert _run(specs, out, "--generations", "5") == 2
    err = capsys.readouterr().err
    assert "checkpoint" in err and "journal line" in err and len(err.strip().splitlines()) == 1, err
    assert _snapshot(out) == before


# ---- paths ---------------------------------------------------------------------------------------
def test_fresh_never_moves_a_directory_that_is_not_this_run(specs, tmp_path, capsys):
    other = tmp_path / "problems"
    other.mkdir()
    (other / "keep.toml").write_text("x = 1\n")
    assert _run(specs, other, "--fresh") == 2
    assert "nothing was changed" in capsys.readouterr().err
    assert (other / "keep.toml").read_text() == "x = 1\n" and not list(tmp_path.glob("problems.old-*"))
    assert _run(specs, other) == 2  # nor is a run written into it
    assert sorted(p.name for p in other.iterdir()) == ["keep.toml"]


def test_out_pointing_at_a_file_is_one_line(specs, tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("")
    assert _run(specs, f) == 2
    assert "is a file" in capsys.readouterr().err


# ---- scoring -------------------------------------------------------------------------------------
def test_non_latching_designs_are_infeasible_and_worst_without_a_window(tmp_path):
    """With window_g = 0 a design that does not latch must lose to every latching one, objective by objective."""
    p = tmp_path / "p.toml"
    p.write_text('objectives = ["friction_sensitivity", "footprint", "threshold_error"]\n'
                 '[variables]\nwl = ["3um", "18um"]\nll = ["200um", "600um"]\nLf = ["1mm", "2mm"]\n'
                 '[constraint]\nwindow_g = 0.0\n[search]\nmax_g = 150.0\n')
    spec = load_problem(p)
    latching = evaluate_design(spec, (3e-6, 600e-6, 2e-3))  # soft latch: ~100 g
    stiff = evaluate_design(spec, (18e-6, 200e-6, 1e-3))  # does not latch at 150 g
    assert latching["latches"] and not stiff["latches"]
    assert constraint_vector(spec, latching)[0] <= 0 < constraint_vector(spec, stiff)[0]
    f_ok, f_bad = objective_vector(spec, latching), objective_vector(spec, stiff)
    for name, good, bad in zip(spec.objectives, f_ok, f_bad, strict=True):
        assert bad > good and np.isfinite(bad), name
        assert bad == OBJECTIVES[name].penalty(spec)
    # and the penalties bound every latching design in the box, not just this one
    assert OBJECTIVES["friction_sensitivity"].penalty(spec) > spec.max_g / spec.xtol_g - 1
    assert OBJECTIVES["threshold_error"].penalty(spec) > max(spec.max_g - spec.target_g, spec.target_g)


# ---- verify --------------------------------------------------------------------------------------
def test_verify_a_good_run_and_a_damaged_one(reference, tmp_path):
    r = cli("verify", str(reference[0]))
    assert r.returncode == 0 and "everything agrees" in r.stdout, r.stdout + r.stderr
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    _flip_a_data_byte(out / "evaluations.parquet")
    before = _snapshot(out)
    r = cli("verify", str(out))
    assert r.returncode == 1 and "evaluations.parquet is damaged" in r.stdout
    assert _snapshot(out) == before  # verify changes nothing


@pytest.mark.parametrize("name", ["/tmp/latchopt-escape", "../../escape", "..", "a/b", ".hidden", "x y"])
def test_a_spec_name_cannot_leave_its_runs_directory(specs, tmp_path, name, capsys):
    runs = tmp_path / "runs"
    runs.mkdir()
    spec = runs / "escape.toml"
    spec.write_text(f"name = {json.dumps(name)}\n" + (specs / "tiny-nsga2.toml").read_text().replace(
        'problem = "tiny-problem.toml"', f'problem = "{specs / "tiny-problem.toml"}"'))
    before = {p for p in tmp_path.parent.rglob("*")}
    assert main(["run", str(spec)]) == 2
    err = capsys.readouterr().err
    assert "cannot name a run directory" in err and len(err.strip().splitlines()) == 1
    assert {p for p in tmp_path.parent.rglob("*")} == before
    assert not os.path.exists("/tmp/latchopt-escape")


def test_a_symlinked_run_directory_is_refused(specs, tmp_path, capsys):
    runs = tmp_path / "runs"
    runs.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    spec = runs / "linked.toml"
    spec.write_text((specs / "tiny-nsga2.toml").read_text().replace('problem = "tiny-problem.toml"',
                                                                    f'problem = "{specs / "tiny-problem.toml"}"'))
    (runs / "linked").symlink_to(elsewhere)
    assert main(["run", str(spec)]) == 2
    assert "leads outside" in capsys.readouterr().err
    assert not any(elsewhere.iterdir())


@pytest.mark.parametrize("content", [b"[1, 2]", b"\xff\xfe", b"{" * 5000 + b"}" * 5000,
                                     b'{"generations_done": "3"}', b'{"spec": {"problem": {"objectives": [1]}}}'])
def test_a_damaged_run_json_is_one_line_everywhere(reference, specs, tmp_path, content, capsys):
    out = _interrupted_copy(reference, tmp_path)
    (out / "run.json").write_bytes(content)
    before = _snapshot(out)
    assert _run(specs, out) == 2
    assert main(["show", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("run.json is corrupt" in e for e in err)
    assert any("run.json is corrupt" in m for m in verify_run(out).problems)
    assert _snapshot(out) == before


def test_a_table_without_its_key_columns_is_damaged(reference, specs, tmp_path):
    out = _interrupted_copy(reference, tmp_path)
    p = out / "generations.parquet"
    pd.read_parquet(p).rename(columns={"stage": "phase"}).to_parquet(p)
    assert any("has no 'stage' column" in m for m in verify_run(out).problems)
    assert _run(specs, out) == 0
    pd.testing.assert_frame_equal(pd.read_parquet(p), pd.read_parquet(reference[0] / "generations.parquet"))


@pytest.mark.parametrize("link", [".lock.12345.tmp", "evaluations.jsonl", "front.png", "evaluations.jsonl.torn-x"])
def test_a_run_directory_with_symlinks_is_never_written_through(reference, specs, tmp_path, link, capsys):
    out = _interrupted_copy(reference, tmp_path)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    target = out / link
    if target.exists():
        target.replace(tmp_path / "moved")
    target.symlink_to(victim)
    before = _snapshot(out)
    assert _run(specs, out, "--generations", "4") == 2
    assert main(["report", str(specs / "tiny-nsga2.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "symbolic links" in err[0]  # report may refuse first: the run is not finished
    assert victim.read_text() == "precious" and _snapshot(out) == before


def test_report_refuses_symlinks_in_a_finished_run(reference, specs, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (out / "front.png").unlink(missing_ok=True)
    (out / "front.png").symlink_to(victim)
    assert main(["report", str(specs / "tiny-nsga2.toml"), "--out", str(out)]) == 2
    assert victim.read_text() == "precious"


def test_an_unnumbered_line_among_numbered_ones_is_damage(reference, specs, tmp_path, capsys):
    """Dropping _seq/_crc32 from a line must not turn it into an unchecked older-format line."""
    out = _interrupted_copy(reference, tmp_path)
    journal = out / "evaluations.jsonl"
    lines = journal.read_bytes().split(b"\n")[:-1]
    obj = json.loads(lines[9])
    del obj["_seq"], obj["_chain"]
    obj["friction_sensitivity"] = 1e-9
    lines[9] = json.dumps(obj).encode()
    journal.write_bytes(b"\n".join(lines) + b"\n")
    before = _snapshot(out)
    assert _run(specs, out, "--generations", "4") == 2
    assert "line 10 has no checksum" in capsys.readouterr().err
    assert _snapshot(out) == before

"""verify checks every value users read (the tables and result.csv) against the journal, and what
show and report do with it: a warning when a run does not verify, a report that never overwrites."""

import dataclasses
import errno
import json
import os
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest
from conftest import cli_forked as cli

from latchopt.archive.journal import Journal
from latchopt.cli import main
from latchopt.optimize.history import rebuild_generations
from latchopt.optimize.objectives import objective_columns
from latchopt.report import run_report
from latchopt.report.verify import journal_generations, verify_run

#: its module fixture (the `other` run) is built once: all its tests on one xdist worker
pytestmark = pytest.mark.xdist_group("verify")


def _snapshot(path):
    return {p.relative_to(path): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def other(specs, tmp_path_factory):
    """The tiny run of the reference fixture with another seed: other designs, another front."""
    out = tmp_path_factory.mktemp("other") / "run"
    r = cli("run", str(specs / "tiny-nsga2.toml"), "--seed", "4", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def _copy(reference, tmp_path, name="run"):
    out = tmp_path / name
    shutil.copytree(reference[0], out)
    return out


def _problems(path):
    return verify_run(path).problems


def _write_parquet(df, path):
    df.to_parquet(path, index=False, write_page_checksum=True)


# ---- verify: every value of every table ----------------------------------------------------------
def test_an_untouched_run_verifies(reference):
    r = cli("verify", str(reference[0]))
    assert r.returncode == 0 and "everything agrees" in r.stdout, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    for table in ("evaluations.parquet", "generations.parquet", "result.parquet", "result.csv"):
        assert any(line.startswith(f"ok       {table}") and "identical" in line for line in lines), table


@pytest.mark.parametrize("name", ["result.parquet", "result.csv"])
def test_a_result_from_another_run_is_a_problem(reference, other, tmp_path, name):
    out = _copy(reference, tmp_path)
    shutil.copy(other / name, out / name)
    assert (out / name).read_bytes() != (reference[0] / name).read_bytes()
    before = _snapshot(out)
    r = cli("verify", str(out))
    assert r.returncode == 1, r.stdout
    problems = [line for line in r.stdout.splitlines() if line.startswith("PROBLEM")]
    assert len(problems) == 1 and problems[0].startswith(f"PROBLEM  {name} differs"), problems
    assert _snapshot(out) == before  # verify changes nothing


def _nudge(value):
    return float(np.nextafter(value, np.inf))  # the smallest change a float can take


@pytest.mark.parametrize("table, column", [("evaluations", "Wf"), ("generations", "hypervolume"),
                                           ("result", "friction_sensitivity"), ("result", "feasible"),
                                           ("result", "stage")])
def test_one_changed_value_in_a_table_is_a_problem(reference, tmp_path, table, column):
    out = _copy(reference, tmp_path)
    path = out / f"{table}.parquet"
    df = pd.read_parquet(path)
    row = len(df) // 2
    old = df.loc[row, column]
    df[column] = df[column].astype(object) if column == "stage" else df[column]
    df.loc[row, column] = ({"feasible": not old, "stage": "ga"}.get(column) if column in ("feasible", "stage")
                           else _nudge(old))
    _write_parquet(df, path)
    problems = _problems(out)
    assert len(problems) == 1 and problems[0].startswith(f"{table}.parquet differs"), problems
    assert f"row {row}, column {column!r}" in problems[0]


def test_one_changed_digit_in_result_csv_is_a_problem(reference, tmp_path):
    out = _copy(reference, tmp_path)
    csv = out / "result.csv"
    res = pd.read_parquet(out / "result.parquet")
    text = csv.read_text()
    value = repr(float(res["footprint_mm2"].iloc[1]))
    changed = repr(_nudge(float(value)))
    assert text.count(value) == 1 and changed != value
    csv.write_text(text.replace(value, changed))
    problems = _problems(out)
    assert len(problems) == 1 and problems[0].startswith("result.csv differs"), problems
    assert "row 1, column 'footprint_mm2'" in problems[0]


def test_result_csv_is_compared_by_value_exactly(reference, tmp_path):
    """Another spelling of the same floats is the same table; six digits of them is not."""
    out = _copy(reference, tmp_path)
    res = pd.read_parquet(out / "result.parquet")
    res.to_csv(out / "result.csv", index=False, float_format="%.17e")
    assert (out / "result.csv").read_text() != (reference[0] / "result.csv").read_text()
    assert _problems(out) == []
    res.to_csv(out / "result.csv", index=False, float_format="%.6g")
    problems = _problems(out)
    assert len(problems) == 1 and problems[0].startswith("result.csv differs"), problems


def test_a_missing_or_unparsable_result_csv_is_a_problem(reference, tmp_path):
    out = _copy(reference, tmp_path)
    (out / "result.csv").write_bytes(b"\xff\xfe\x00garbage")
    assert any(p.startswith("result.csv differs") for p in _problems(out))
    (out / "result.csv").unlink()
    assert any("result.csv is missing" in p for p in _problems(out))


def test_a_result_with_a_row_less_is_a_problem(reference, tmp_path):
    out = _copy(reference, tmp_path)
    res = pd.read_parquet(out / "result.parquet")
    _write_parquet(res.iloc[1:], out / "result.parquet")
    res.iloc[1:].to_csv(out / "result.csv", index=False)
    problems = _problems(out)
    assert len(problems) == 2 and "it has" in problems[0] and problems[1].startswith("result.csv differs"), problems


def test_an_extended_run_keeps_the_result_of_the_session_that_finished_it(reference, extended, tmp_path):
    """A run extended after it finished, and stopped before it finished again, still holds the
    result of its first finish: that result, of the journal's records up to then, verifies."""
    out = _copy(extended, tmp_path)  # the reference run, extended to 4 generations
    assert extended[1].returncode == 0
    assert verify_run(out).problems == []
    for name in ("result.parquet", "result.csv"):  # as they were after generation 3
        shutil.copy(reference[0] / name, out / name)
    assert any(p.startswith("result.parquet differs") for p in _problems(out))  # finished: the front of 4
    meta = json.loads((out / "run.json").read_text())
    meta["status"] = "interrupted"
    (out / "run.json").write_text(json.dumps(meta))
    found = verify_run(out)
    assert not any(p.startswith("result") for p in found.problems), found.problems
    assert any(line.startswith("result.parquet:") and "first 18 records" in line for line in found.ok), found.ok


# ---- the generations table, rebuilt fast ---------------------------------------------------------
def _generations(contents, meta, legacy=None):
    cols = objective_columns(meta["spec"]["problem"]["objectives"])
    ref = meta["spec"]["hv_ref"]
    return (pd.DataFrame(journal_generations(contents, cols, ref, legacy)),
            pd.DataFrame(rebuild_generations(contents, cols, ref, legacy)))


def test_journal_generations_is_rebuild_generations(reference):
    contents = Journal(reference[0] / "evaluations.jsonl").read(warn=False)
    meta = json.loads((reference[0] / "run.json").read_text())
    fast, slow = _generations(contents, meta)
    pd.testing.assert_frame_equal(fast, slow, check_exact=True)
    # ties and duplicates, the cases the front's order and its deduplication turn on: equal
    # footprints, S of 0.0 and -0.0, a design evaluated twice, a key journaled twice
    rows = contents.rows
    for r in rows[::3]:
        r["footprint_mm2"] = rows[0]["footprint_mm2"]
    rows[1]["friction_sensitivity"], rows[2]["friction_sensitivity"] = 0.0, -0.0
    rows[7] = dict(rows[4], generation=rows[7]["generation"], index=rows[7]["index"])
    rows.insert(10, dict(rows[9], footprint_mm2=rows[9]["footprint_mm2"] * 0.5))
    for e in contents.events:
        e["_rows"] += e["_rows"] > 10
    fast, slow = _generations(contents, meta)
    pd.testing.assert_frame_equal(fast, slow, check_exact=True)
    # a journal of the oldest kind (no completion events), with and without its old table
    legacy = dataclasses.replace(contents, events=[], legacy_rows=len(rows))
    for table in (None, pd.read_parquet(reference[0] / "generations.parquet")):
        fast, slow = _generations(legacy, meta, table)
        pd.testing.assert_frame_equal(fast, slow, check_exact=True)
    # a record without a column, or with a number that is not one: the runner's own rebuild
    del rows[5]["simulations"]
    rows[6]["footprint_mm2"] = True
    fast, slow = _generations(contents, meta)
    pd.testing.assert_frame_equal(fast, slow, check_exact=True)


# ---- show ----------------------------------------------------------------------------------------
def test_show_warns_in_one_line_when_the_run_does_not_verify(reference, other, tmp_path):
    r = cli("show", str(reference[0]))
    assert r.returncode == 0 and r.stderr == "", r.stderr
    out = _copy(reference, tmp_path)
    shutil.copy(other / "result.parquet", out / "result.parquet")
    r = cli("show", str(out))
    assert r.returncode == 0 and "front:" in r.stdout
    err = r.stderr.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"warning: {out} does not verify: result.parquet differs")
    assert err[0].endswith(f"; run python -m latchopt verify {out}")


# ---- report --------------------------------------------------------------------------------------
def _report(*args):
    return main(["report", *map(str, args)])


def test_report_of_a_run_directory_with_the_spec_it_recorded(reference, tmp_path, capsys):
    out = _copy(reference, tmp_path)
    meta = json.loads((out / "run.json").read_text())
    assert _report(out) == 0
    said = capsys.readouterr()
    assert said.out.splitlines() == [f"wrote {out / 'front.png'}", f"wrote {out / 'hypervolume.png'}"]
    assert said.err == ""
    after = json.loads((out / "run.json").read_text())
    assert after["report"] == {"files": ["front.png", "hypervolume.png"], "command": f"python -m latchopt report {out}"}
    assert {k: v for k, v in after.items() if k != "report"} == meta
    # the spec is the one run.json recorded, not one looked up by name
    assert run_report.recorded_spec(meta).fingerprint() == meta["fingerprint"]
    assert json.loads(json.dumps(run_report.recorded_spec(meta).to_dict())) == meta["spec"]


def test_report_never_overwrites_a_file(reference, tmp_path, capsys):
    out = _copy(reference, tmp_path)
    assert _report(out) == 0
    front, hv = (out / "front.png").read_bytes(), out / "hypervolume.png"
    (out / "front.png").write_bytes(b"an archived figure")
    os.utime(hv, (1_000_000_000, 1_000_000_000))
    capsys.readouterr()
    assert _report(out) == 0
    said = capsys.readouterr().out.splitlines()
    assert (out / "front.png").read_bytes() == b"an archived figure"  # kept
    dated = sorted(out.glob("front.report-*.png"))
    assert len(dated) == 1 and dated[0].read_bytes() == front
    assert said[0] == f"wrote {dated[0]} (front.png holds another version and is kept)"
    assert said[1].startswith(f"unchanged {hv}") and hv.stat().st_mtime == 1_000_000_000  # same bytes: untouched
    assert json.loads((out / "run.json").read_text())["report"]["files"] == [dated[0].name, "hypervolume.png"]
    before = _snapshot(out)
    assert _report(out) == 0  # the same report again: nothing new
    assert capsys.readouterr().out.splitlines()[0].startswith(f"unchanged {dated[0]}")
    assert _snapshot(out) == before


def test_report_into_another_directory_leaves_the_run_alone(reference, tmp_path, capsys):
    out = _copy(reference, tmp_path)
    before = _snapshot(out)
    dest = tmp_path / "figures" / "tiny"
    assert _report(out, "--out", dest) == 0
    assert sorted(p.name for p in dest.iterdir()) == ["front.png", "hypervolume.png"]
    assert _snapshot(out) == before
    other_run = _copy(reference, tmp_path, "other-run")
    assert _report(out, "--out", other_run) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds another run" in err[0]


def test_report_spec_out_rundir_reports_that_run(reference, specs, tmp_path, capsys):
    """``report SPEC --out DIR`` names the run ``run SPEC --out DIR`` made, as it did before."""
    out = _copy(reference, tmp_path)
    assert _report(specs / "tiny-nsga2.toml", "--out", out) == 0
    assert (out / "front.png").is_file()
    assert _report(specs / "tiny-sweep.toml", "--out", out) == 2  # another spec than the run's
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not the spec" in err[0]


@pytest.mark.parametrize("name", ["/etc", "", "empty"])
def test_report_of_what_is_not_a_run_is_one_line(tmp_path, capsys, name):
    if name == "empty":
        name = str(tmp_path / "empty")
        os.mkdir(name)
    assert _report(name) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ("not a run directory" in err[0] or "neither a run name" in err[0]), err


def test_report_warns_when_the_run_does_not_verify(reference, other, tmp_path, capsys):
    out = _copy(reference, tmp_path)
    shutil.copy(other / "result.csv", out / "result.csv")
    assert _report(out, "--out", tmp_path / "figures") == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"warning: {out} does not verify: result.csv differs")


def _read_only_mount(path):
    """Make ``path`` a read-only bind mount of itself (root), or return False."""
    ok = subprocess.run(["mount", "--bind", str(path), str(path)], capture_output=True).returncode == 0
    if ok and subprocess.run(["mount", "-o", "remount,bind,ro", str(path)], capture_output=True).returncode == 0:
        return True
    if ok:
        subprocess.run(["umount", str(path)], capture_output=True)
    return False


@pytest.mark.parametrize("how", ["chmod", "mount", "write fails"])
@pytest.mark.parametrize("where", ["run directory", "--out"])
def test_report_into_a_read_only_directory_is_one_line(reference, tmp_path, capsys, monkeypatch, how, where):
    out = _copy(reference, tmp_path)
    target = out if where == "run directory" else tmp_path / "figures"
    target.mkdir(exist_ok=True)
    args = [out] + (["--out", target] if where == "--out" else [])
    mounted = False
    if how == "chmod":
        if os.geteuid() == 0:
            pytest.skip("root writes into a directory without write permission")
        target.chmod(0o555)
    elif how == "mount":
        if os.geteuid() != 0 or not shutil.which("mount") or not _read_only_mount(target):
            pytest.skip("a read-only bind mount needs root and mount")
        mounted = True
    else:  # the directory looks writable, but writing fails (a read-only file system found late)
        def fail(path, data, **kw):
            raise OSError(errno.EROFS, "Read-only file system", str(path))

        monkeypatch.setattr(run_report, "atomic_write_bytes", fail)
    before = _snapshot(out) | (_snapshot(target) if target != out else {})
    try:
        assert _report(*args) == 2
    finally:
        if mounted:
            subprocess.run(["umount", str(target)], check=True)
        target.chmod(0o755)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert ("not writable" in err[0] if how != "write fails" else "read-only file system" in err[0]), err
    assert (_snapshot(out) | (_snapshot(target) if target != out else {})) == before

"""A spec named without a path is looked up like a command: the user's folder, then the shipped specs."""

import shutil
from pathlib import Path

import pytest
from conftest import DATA, cli_forked

from latchopt.optimize.specs import SpecError, find_spec, load_run
from latchopt.paths import CHECKOUT, spec_roots

pytestmark = pytest.mark.core


@pytest.fixture
def workspace(tmp_path, monkeypatch):
    """A designer's folder with its own problems/ and runs/: one problem and a run of it, and a
    problem named like a shipped one."""
    (tmp_path / "problems").mkdir()
    (tmp_path / "runs").mkdir()
    shutil.copy(DATA / "tiny-problem.toml", tmp_path / "problems" / "my-problem.toml")
    shutil.copy(DATA / "tiny-problem.toml", tmp_path / "problems" / "footprint-friction.toml")
    run = (DATA / "tiny-nsga2.toml").read_text().replace('problem = "tiny-problem.toml"', 'problem = "my-problem"')
    (tmp_path / "runs" / "my-run.toml").write_text(run)
    # a run of the user's that names a shipped problem
    (tmp_path / "runs" / "on-shipped.toml").write_text(run.replace('"my-problem"', '"footprint-friction-full"'))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_users_folder_comes_first_then_the_shipped_specs(workspace):
    assert spec_roots() == (workspace, CHECKOUT)
    assert find_spec("my-run") == Path("runs/my-run.toml").absolute()
    assert find_spec("nsga2-footprint-thesis") == CHECKOUT / "runs" / "nsga2-footprint-thesis.toml"
    assert find_spec("friction-sensitivity", "problem") == CHECKOUT / "problems" / "friction-sensitivity.toml"
    # the user's footprint-friction shadows the shipped one
    assert find_spec("footprint-friction", "problem") == workspace / "problems" / "footprint-friction.toml"
    assert load_run("my-run").problem.name == "tiny"
    assert load_run("on-shipped").problem.name == "footprint-friction-full"
    # the shipped runs, their shipped problems
    assert load_run("nsga2-footprint-thesis").problem.name == "footprint-friction"
    assert load_run("nsga2-footprint").problem.name == "footprint-friction-full"


def test_a_name_found_nowhere_says_where_it_looked(workspace):
    with pytest.raises(SpecError) as err:
        find_spec("no-such-run")
    msg = str(err.value)
    assert "\n" not in msg and str(workspace / "runs") in msg and str(CHECKOUT / "runs") in msg
    assert "my-run" in msg and "nsga2-footprint-thesis" in msg  # known names from both folders


def test_list_shows_where_each_spec_comes_from_and_show_finds_a_shipped_run(workspace):
    r = cli_forked("list", cwd=workspace)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    here = lines.index(f"problems (here, {workspace / 'problems'}):")
    shipped = lines.index(f"problems (shipped, {CHECKOUT / 'problems'}):")
    assert here < shipped
    assert any(s.split()[0] == "my-problem" for s in lines[here + 1:shipped])
    ff = [s for s in lines[shipped:] if s.split() and s.split()[0] == "footprint-friction"]
    assert ff and ff[0].endswith("[shadowed by the one above]")
    assert f"runs (shipped, {CHECKOUT / 'runs'}):" in lines and any(s.split()[:1] == ["my-run"] for s in lines)
    r = cli_forked("show", "nsga2-footprint-thesis", cwd=workspace)
    assert r.returncode == 0 and "nsga2-footprint-thesis" in r.stdout, r.stderr


def test_the_checkout_itself_is_searched_once(monkeypatch):
    monkeypatch.chdir(CHECKOUT)
    assert spec_roots() == (CHECKOUT,)


def _tree(path: Path) -> dict:
    return {p.relative_to(path): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def test_a_shipped_archive_is_read_from_a_project_folder_but_never_written(workspace):
    shipped = CHECKOUT / "runs" / "nsga2-reset"
    before = _tree(shipped)
    for argv in (["run", "nsga2-reset"], ["run", "nsga2-reset", "--generations", "30"],
                 ["run", "nsga2-reset", "--fresh"], ["migrate", "nsga2-reset"]):
        r = cli_forked(*argv, cwd=workspace)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "is a shipped run" in lines[0], (argv, r.stderr)
        assert str(workspace / "runs") in lines[0] and "--out" in lines[0]
    for argv in (["show", "nsga2-reset"], ["verify", "nsga2-reset"]):  # reading it is fine
        r = cli_forked(*argv, cwd=workspace)
        assert r.returncode == 0, (argv, r.stderr)
    assert _tree(shipped) == before


def test_a_broken_spec_in_the_users_folder_shadows_the_shipped_one(workspace):
    (workspace / "runs" / "nsga2-reset.toml").mkdir()
    (workspace / "runs" / "ga-friction.toml").symlink_to(workspace / "nowhere.toml")
    for name in ("nsga2-reset", "ga-friction"):
        with pytest.raises(SpecError, match="not a run spec file.*shadows any shipped run"):
            find_spec(name)
        r = cli_forked("show", name, cwd=workspace)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_verify_show_and_run_mean_the_same_directory(tmp_path, monkeypatch):
    (tmp_path / "runs").mkdir()  # a project folder with runs/ only: its problems are the shipped ones
    run = (DATA / "tiny-nsga2.toml").read_text().replace('problem = "tiny-problem.toml"',
                                                         'problem = "footprint-friction"')
    (tmp_path / "runs" / "my-run.toml").write_text(run)
    r = cli_forked("verify", "my-run", cwd=tmp_path)
    assert r.returncode == 2 and str(tmp_path / "runs" / "my-run") in r.stderr, r.stderr
    r = cli_forked("show", "my-run", cwd=tmp_path)
    assert str(tmp_path / "runs" / "my-run") in r.stdout + r.stderr


def test_a_copied_shipped_run_finds_its_problem_not_itself(tmp_path, monkeypatch):
    (tmp_path / "runs").mkdir()
    shutil.copy(CHECKOUT / "runs" / "yield-100g.toml", tmp_path / "runs")
    monkeypatch.chdir(tmp_path)
    assert load_run("yield-100g").problem.name == load_run(str(CHECKOUT / "runs" / "yield-100g.toml")).problem.name


@pytest.mark.parametrize("ref", ["../pyproject", "sub/footprint-friction", "..", "."])
def test_a_problem_name_cannot_walk_out_of_problems(tmp_path, ref):
    spec = tmp_path / "runs" / "walk.toml"
    spec.parent.mkdir()
    spec.write_text(f'problem = "{ref}"\n')
    with pytest.raises(SpecError, match="neither a problem name") as err:
        load_run(str(spec))
    assert str(spec) in str(err.value)


def test_generations_0_on_a_finished_run_changes_nothing(reference, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(reference[0], out)
    spec = reference[0].parent / "tiny-nsga2.toml"
    before = _tree(out)
    r = cli_forked("run", str(spec), "--out", str(out), "--generations", "0")
    assert r.returncode == 0 and "This run is finished" in r.stdout, r.stderr
    assert _tree(out) == before


# ---- a non-editable install: the shipped specs are package data --------------------------------
@pytest.fixture
def installed(tmp_path, monkeypatch):
    """The package as a wheel installs it: no problems/ beside latchopt/, the shipped specs in
    latchopt/shipped/ (copies of the checkout's .toml files, as the wheel carries them)."""
    from latchopt import paths

    site = tmp_path / "site"
    for kind in ("problems", "runs"):
        (site / "latchopt" / "shipped" / kind).mkdir(parents=True)
        for p in (CHECKOUT / kind).glob("*.toml"):
            shutil.copy(p, site / "latchopt" / "shipped" / kind / p.name)
    monkeypatch.setattr(paths, "CHECKOUT", site)
    monkeypatch.setattr(paths, "SHIPPED", site / "latchopt" / "shipped")
    user = tmp_path / "user"
    user.mkdir()
    monkeypatch.chdir(user)
    return site / "latchopt" / "shipped"


def test_an_installed_package_finds_its_shipped_specs_and_writes_no_archive_into_itself(installed):
    from latchopt import paths
    from latchopt.cli.common import UserError, run_directory

    assert paths.installed() and spec_roots() == (installed,)
    assert find_spec("friction-sensitivity", "problem") == installed / "problems" / "friction-sensitivity.toml"
    spec = load_run("ga-friction")  # a shipped run finds its shipped problem
    assert spec.problem.name == "friction-sensitivity"
    assert run_directory("ga-friction", spec, write=False) == installed / "runs" / "ga-friction"
    with pytest.raises(UserError, match="shipped with the installed package") as exc:
        run_directory("ga-friction", spec, write=True)
    assert "--out" in str(exc.value) and "\n" not in str(exc.value)


def test_a_wheel_carries_the_shipped_specs_not_the_archives(tmp_path):
    """Built from a copy of the sources (setuptools writes build/ into the tree it builds)."""
    import subprocess
    import sys
    import zipfile

    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(CHECKOUT / name, src / name)
    shutil.copytree(CHECKOUT / "latchopt", src / "latchopt", symlinks=True,
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    for kind in ("problems", "runs"):
        (src / kind).mkdir()
        for p in (CHECKOUT / kind).glob("*.toml"):
            shutil.copy(p, src / kind / p.name)
    (src / "runs" / "ga-friction").mkdir()
    (src / "runs" / "ga-friction" / "evaluations.parquet").write_bytes(b"an archive")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
                        "-q", "-w", str(tmp_path / "dist"), str(src)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    (wheel,) = (tmp_path / "dist").glob("latchopt-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for kind in ("problems", "runs"):
        shipped = {f"latchopt/shipped/{kind}/{p.name}" for p in (CHECKOUT / kind).glob("*.toml")}
        assert shipped and shipped <= names, kind
    assert not [n for n in names if n.endswith(".parquet")]

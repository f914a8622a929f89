"""Every bad input is one line (issue 12).

A bad command-line value, spec field or design-file field exits with status 2 and exactly one
line on stderr naming the field, the value and the file (where there is one), before any
simulation, with nothing on disk changed. Generated bad inputs: wrong types, NaN/inf,
negative, huge, wrong-dimension units, non-integral integers, bools, binary files, TOML
syntax errors, unknown keys. Most run in-process (``latchopt.cli.main`` or the loaders); a
representative subset runs the real CLI in subprocesses, concurrently. Valid inputs of the
same kinds must still be accepted, so every check here can fail.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from conftest import DATA, cli_many
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from latchopt import SensorDesign
from latchopt.cli import build_parser, main, model, runs
from latchopt.cli.common import OneLineArgumentParser
from latchopt.errors import DesignError, InputError, SpecError
from latchopt.model.design import NAMED_DESIGNS, TABLE_4_3_BOUNDS
from latchopt.optimize.algorithms import ALGORITHMS
from latchopt.optimize.specs import load_problem, load_run
from latchopt.units import check_number, parse_quantity

ROOT = Path(__file__).parent.parent
RUN = "sweep-fig4.26-mu"  # the smallest archive: the run directory every bad `run` must leave alone

def _doc(name: str) -> dict:
    return tomllib.loads((DATA / name).read_text())


PROBLEM = _doc("tiny-problem.toml")
PROBLEM["pulse"] = {"kind": "half-sine", "duration": "5.9ms"}
PROBLEM["search"] = {"max_g": 1000.0, "xtol_g": 0.01}
PROBLEM["fixed"] = {"base": "design2", "t": "20um"}
PROBLEM["fab"] = {"bias_step": "0.1um", "spread_bias": ["0um", "1um"],
                  "yield": {"bias_mean": "1um", "bias_sigma": "0.3um", "mu": [0.55, 0.8], "samples": 8, "seed": 1,
                            "window_g": 5.0}}
RUNDOC = _doc("tiny-nsga2.toml")
# no [local]: nsga2 has no local stage (the local.* cases below add the table they test)
RUNDOC["algorithm"]["elitism"] = 2

FUZZ = settings(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


# ---- helpers --------------------------------------------------------------------------------
def snapshot(path: Path) -> dict:
    """Names, sizes and mtimes of everything under ``path``."""
    return {str(p.relative_to(path)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(path.rglob("*"))}


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def to_toml(doc: dict) -> str:
    """A small TOML writer: top-level scalars, then one [table] per dict."""
    lines = [f"{k} = {toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{k}]")
            lines += [f"{kk} = {toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


def tokens(value) -> set[str]:
    """Ways a message may quote ``value``."""
    out = {repr(value), str(value)}
    if isinstance(value, float):
        out.add(f"{value:g}")
    if isinstance(value, str) and value:
        out.add(value)
    return out


def assert_one_line(text: str, *must: str, value=None) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1, f"expected one line, got {len(lines)}: {text!r}"
    line = lines[0]
    assert "Traceback" not in line
    for m in must:
        assert m in line, f"{m!r} not in {line!r}"
    if value is not None:
        assert any(t in line for t in tokens(value)), f"the value {value!r} is not named in {line!r}"
    return line


def run_main(capsys, argv: list[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


# ---- fixtures -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def work(tmp_path_factory, specs):
    """A scratch area: a copied archive (the run directory), files of every bad kind."""
    w = tmp_path_factory.mktemp("validation")
    shutil.copytree(ROOT / "runs" / RUN, w / "rundir")
    (w / "binary.toml").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe")
    (w / "syntax.toml").write_text('problem = "tiny-problem.toml"\n[algorithm\nname = "nsga2"\n')
    (w / "afile").write_text("not a directory\n")
    (w / "adir.toml").mkdir()
    (w / "huge.toml").write_text("# " + "x" * 1_100_000 + "\n")
    for i, (which, path, value, _, _) in enumerate(SPEC_FILE_CASES):
        if which == "run":
            _write_spec(w, _set(RUNDOC, path, value), PROBLEM, name=f"bad{i}")
        else:
            _write_spec(w, RUNDOC, _set(PROBLEM, path, value), name=f"bad{i}")
    return w


@pytest.fixture
def unchanged(work):
    """The copied run directory (and its parent: no `--fresh` move-aside) is untouched."""
    before = snapshot(work)
    yield work
    assert snapshot(work) == before, "a bad input changed files on disk"


def fill(argv: list[str], work: Path, specs: Path) -> list[str]:
    return [a.format(w=work, out=work / "rundir", specs=specs) for a in argv]


# ---- bad command-line values ----------------------------------------------------------------
SIM = ["simulate", "--accel", "100"]
THR = ["threshold", "--mu", "0.3"]
RUNA = ["run", RUN, "--out", "{out}", "--fresh"]

CLI_CASES: list[tuple[list[str], str, str]] = []  # (argv, field named, value named)


def _add(prefix, option, values, field=None):
    for v in values:
        CLI_CASES.append((prefix + [option, v], field or option, v))


_add(["simulate"], "--accel", ["abc", "nan", "inf", "-1", "1e9", "true", "1.5mm", "1e999", "", "0x10"])
_add(SIM, "--mu", ["-0.1", "nan", "6", "x", "0.3um"])
_add(SIM, "--damping", ["-1", "inf", "1e9", "abc", "2ms"])
_add(SIM, "--duration", ["0", "-5", "1e9", "nan", "abc", "5mm", "20s", "1e999", "10001"])
_add(THR, "--duration", ["1e9", "0", "2GPa"])
_add(THR, "--xtol", ["0", "nan", "-1", "2000", "abc"])
_add(THR, "--guess", ["0", "inf", "x", "-3", "1e9"])
_add(THR, "--max-g", ["0", "inf", "1e9", "-5", "abc"])
_add(["threshold"], "--mu", ["nan", "-1", "abc", "9"])
_add(SIM, "--plot", ["/nonexistent-dir/x.png", "{w}/x.xyz", "{w}", "{w}/noext", "{w}/afile/x.png"])
for text, field, value in [
    ("Lf=1.6ms", "Lf", "1.6ms"), ("Lf=-2mm", "Lf", "-2mm"), ("Lf=abc", "Lf", "abc"), ("Lf=2parsecs", "Lf", "2parsecs"),
    ("youngs_modulus=160um", "youngs_modulus", "160um"), ("ybar=1nm", "ybar", "1e-09"), ("wl=500um", "wl", "0.0005"),
    ("Wf=2mm", "Wf", "0.002"), ("n_series=2.5", "n_series", "2.5"), ("n_series=true", "n_series", "true"),
    ("bogus=1", "bogus", "bogus"), ("Lf", "--set", "Lf"), ("=2mm", "--set", "=2mm"), ("Lf=", "Lf", "''"),
    ("Lf=nan", "Lf", "nan"), ("Lf=1e300", "Lf", "1e300"), ("density=5mm", "density", "5mm"),
    ("contact_poisson=0.7", "contact_poisson", "0.7"), ("t=1e-12", "t", "1e-12"), ("di=50um", "di", "5e-05"),
    ("Hm=2ms", "Hm", "2ms"), ("contact_load=3GPa", "contact_load", "3GPa"), ("n_parallel=0", "n_parallel", "0"),
    ("Lf=1e-300", "Lf", "1e-300"), ("Lf=2 mm mm", "Lf", "2 mm mm"),
]:
    CLI_CASES.append((SIM + ["--set", text], field, value))
_add(SIM, "--design", ["design9", "{w}/binary.toml", "{w}/syntax.toml", "{w}/missing.toml", "{w}/adir.toml",
                       "{w}/huge.toml"])
_add(RUNA, "--seed", ["-1", "1.5", "abc", "1e20", "true", "4294967296"])
_add(RUNA, "--generations", ["1.7", "-1", "1e9", "x", "nan"])
_add(RUNA, "--pop-size", ["1", "1e9", "2.5", "abc", "-3"])
_add(RUNA, "--n-jobs", ["0", "1000", "1.5", "inf"])
_add(RUNA, "--scheduler", ["foo", "tcp://host", "tcp://host:0", "tcp://host:99999", "http://h:1", "tcp://h:1/path",
                           "tcp://:8786", "tcp://h:port"])
_add(["run", RUN, "--fresh"], "--out", ["{w}/afile", "{w}/afile/sub", ""])
for name in ["no-such-run", "{w}/binary.toml", "{w}/syntax.toml", "{w}/adir.toml", "{w}/missing.toml",
             "{w}/huge.toml"]:
    CLI_CASES.append((["run", name, "--out", "{out}", "--fresh"], name.replace("{w}/", ""), name.replace("{w}/", "")))
CLI_CASES.append((["run", RUN, "--out", "{out}", "--fresh", "--backend", "loky", "--scheduler", "tcp://h:1"],
                  "--scheduler", "tcp://h:1"))

# bad fields in spec files, through `run`: (document, field path, bad value, field named, value named)
SPEC_FILE_CASES = [
    ("run", ("algorithm", "pop_size"), "abc", "algorithm.pop_size", "abc"),
    ("run", ("algorithm", "pop_size"), 1e9, "algorithm.pop_size", "1e+09"),
    ("run", ("termination", "generations"), 1.7, "termination.generations", "1.7"),
    ("run", ("termination", "generations"), True, "termination.generations", "True"),
    ("run", ("seed",), -1, "seed", "-1"),
    ("run", ("problem",), 5, "problem", "5"),
    ("run", ("n_jobs",), 0, "n_jobs", "0"),
    ("run", ("hypervolume", "ref", 0), math.nan, "hypervolume.ref", "nan"),
    ("run", ("backend",), "mpi", "backend", "mpi"),
    ("problem", ("friction", "mu"), ["x"], "friction.mu", "'x'"),
    ("problem", ("friction", "mu", 0), math.nan, "friction.mu", "nan"),
    ("problem", ("constraint", "window_g"), math.nan, "window_g", "nan"),
    ("problem", ("search", "xtol_g"), math.nan, "xtol_g", "nan"),
    ("problem", ("search", "max_g"), math.inf, "max_g", "inf"),
    ("problem", ("variables", "Lf"), [True, 2], "variables.Lf", "True"),
    ("problem", ("variables", "Lf", 0), "1.9ms", "variables.Lf", "1.9ms"),
    ("problem", ("fixed", "base"), 5, "fixed.base", "5"),
    ("problem", ("fixed", "youngs_modulus"), "160um", "fixed.youngs_modulus", "160um"),
    ("problem", ("fixed", "ybar"), "1nm", "ybar", "1e-09"),
    ("problem", ("pulse", "duration"), "1e9s", "pulse.duration", "1e9s"),
]
SPEC_FILE_CLI = [(["run", f"{{w}}/rbad{i}.toml", "--out", "{out}", "--fresh"], c[3], c[4])
                 for i, c in enumerate(SPEC_FILE_CASES)]
CLI_CASES += SPEC_FILE_CLI


@pytest.mark.parametrize("argv, field, value", CLI_CASES, ids=[" ".join(c[0][:1] + c[0][-2:]) for c in CLI_CASES])
def test_bad_cli_value_is_one_line(capsys, unchanged, specs, argv, field, value):
    code, out, err = run_main(capsys, fill(argv, unchanged, specs))
    assert code == 2, (code, out, err)
    assert_one_line(err, "error:", field.format(w=unchanged), value=value.format(w=unchanged))


# ---- argparse's own errors ------------------------------------------------------------------
ARGPARSE_CASES = [
    ["simulate", "--accel", "100", "--bogus"],
    ["simulate"],  # --accel missing
    ["simulate", "--accel", "100", "--model", "nope"],
    ["curve", "--criterion", "nope"],  # --pulse is checked by the command (tests/test_criterion.py)
    ["threshold", "--method", "bisect"],
    ["run", RUN, "--backend", "mpi"],
    ["run"],
    ["nosuchcommand"],
    ["simulate", "--accel"],
]


def _real_parser_tree() -> OneLineArgumentParser:
    parser = OneLineArgumentParser(prog="python -m latchopt")
    sub = parser.add_subparsers(dest="command", required=True)
    model.add_commands(sub)
    runs.add_commands(sub)
    return parser


@pytest.mark.parametrize("argv", ARGPARSE_CASES, ids=" ".join)
def test_one_line_parser_reports_argparse_errors_in_one_line(capsys, argv):
    with pytest.raises(SystemExit) as exc:
        _real_parser_tree().parse_args(argv)
    assert exc.value.code == 2
    assert_one_line(capsys.readouterr().err, "error:")


@pytest.mark.xfail(not isinstance(build_parser(), OneLineArgumentParser), strict=True,
                   reason="latchopt/cli/__init__.py still builds a plain argparse.ArgumentParser "
                          "(switch it to latchopt.cli.common.OneLineArgumentParser)")
@pytest.mark.parametrize("argv", ARGPARSE_CASES[:4], ids=" ".join)
def test_cli_argparse_errors_are_one_line(capsys, argv):
    code, _, err = run_main(capsys, argv)
    assert code == 2
    assert_one_line(err, "error:")


# ---- bad spec fields, generated -------------------------------------------------------------
nan, inf = math.nan, math.inf
letters = st.text(alphabet="abcdefghijklmnopqrstuvwxyz", min_size=1, max_size=8)
not_numbers = st.one_of(st.booleans(), letters, st.lists(st.integers(0, 9), max_size=2),
                        st.sampled_from(["", "nan", "inf", "1.5.5", "2 mm mm", "0x1f", "1e999"]))
non_finite = st.sampled_from([nan, inf, -inf])


def bad_int(lo: int, hi: int):
    non_integral = st.floats(-1e6, 1e6, allow_nan=False).filter(lambda x: x % 1 != 0)
    return st.one_of(not_numbers, non_finite, non_integral, st.integers(-2**63, lo - 1),
                     st.integers(hi + 1, 2**63 - 1), st.sampled_from([float(hi) * 10, 1e9, 1e300]))


def bad_real(lo: float, hi: float, *, lo_open: bool = True, hi_open: bool = False, wrong_units=("3mm", "2ms", "5GPa")):
    """Values outside (lo, hi] (the bounds themselves bad when open), and values of no number at all."""
    below = st.floats(max_value=lo, allow_nan=False, allow_infinity=False, exclude_max=not lo_open)
    above = st.floats(min_value=hi, allow_nan=False, allow_infinity=False, exclude_min=not hi_open)
    return st.one_of(not_numbers, non_finite, below, above, st.sampled_from(list(wrong_units)))


def bad_length(lo=1e-9, hi=1.0, *, lo_open=False, hi_open=False):
    return bad_real(lo, hi, lo_open=lo_open, hi_open=hi_open,
                    wrong_units=("1.9ms", "2s", "160GPa", "5kPa", "3us", "4mN", "2kg/m3"))


# (document, path of the field, how the message names it, bad values)
SPEC_FIELDS = [
    ("run", ("algorithm", "pop_size"), "algorithm.pop_size", bad_int(2, 100_000)),
    ("run", ("algorithm", "elitism"), "algorithm.elitism", bad_int(0, 100_000)),
    ("run", ("termination", "generations"), "termination.generations", bad_int(0, 100_000)),
    ("run", ("seed",), "seed", bad_int(0, 2**32 - 1)),
    ("run", ("n_jobs",), "n_jobs", bad_int(1, 256)),
    ("run", ("local", "maxiter"), "local.maxiter", bad_int(1, 100_000)),
    ("run", ("local", "fd_step"), "local.fd_step", bad_real(0.0, 0.5, wrong_units=("1mm",))),
    ("run", ("local", "xtol_g"), "local.xtol_g", bad_real(0.0, 1000.0, hi_open=True, wrong_units=("1mm",))),
    ("run", ("hypervolume", "ref", 1), "hypervolume.ref", st.one_of(not_numbers, non_finite)),
    ("run", ("problem",), "problem", st.one_of(st.integers(), st.floats(allow_nan=False), st.booleans(),
                                              st.lists(letters, min_size=1, max_size=2))),
    ("run", ("backend",), "backend", st.one_of(letters.filter(lambda s: s not in ("loky", "dask", "sequential")),
                                              st.integers(), st.booleans())),
    ("run", ("algorithm", "name"), "algorithm.name",
     st.one_of(letters.filter(lambda s: s not in ALGORITHMS), st.integers(), st.lists(letters, max_size=1))),
    ("problem", ("variables", "Lf", 0), "variables.Lf", bad_length()),
    ("problem", ("variables", "wl", 1), "wl", bad_real(1e-9, 0.00055, lo_open=False, hi_open=True,  # wl < ll
                                                       wrong_units=("3ms", "2GPa"))),
    ("problem", ("fixed", "t"), "fixed.t", bad_length()),
    ("problem", ("fixed", "youngs_modulus"), "fixed.youngs_modulus",
     bad_real(1.0, 1e13, lo_open=False, wrong_units=("160um", "3ms", "2mN"))),
    ("problem", ("fixed", "n_series"), "fixed.n_series", bad_int(1, 1000)),
    ("problem", ("fixed", "contact_poisson"), "fixed.contact_poisson", bad_real(0.0, 0.5, wrong_units=("1mm",))),
    # a list of distinct durations in (0, 10] s is a valid pulse.duration (several pulses)
    ("problem", ("pulse", "duration"), "pulse.duration", bad_real(0.0, 10.0, wrong_units=("5mm", "5GPa")).filter(
        lambda v: not (isinstance(v, list) and v and len(set(v)) == len(v) and all(0 < x <= 10 for x in v)))),
    ("problem", ("friction", "mu", 0), "friction.mu", bad_real(0.0, 5.0, lo_open=False, wrong_units=("0.3mm",))),
    ("problem", ("constraint", "target_g"), "target_g", bad_real(0.0, 1000.0, hi_open=True, wrong_units=("1mm",))),
    ("problem", ("constraint", "window_g"), "constraint.window_g",
     bad_real(0.0, 1e6, lo_open=False, wrong_units=("1mm",))),
    ("problem", ("search", "max_g"), "max_g", bad_real(100.0, 1e6, wrong_units=("1mm",))),
    ("problem", ("search", "xtol_g"), "xtol_g", bad_real(0.0, 1000.0, hi_open=True, wrong_units=("1mm",))),
    ("problem", ("fab", "bias_step"), "fab.bias_step", bad_length(0.0, 1e-3, lo_open=True)),
    ("problem", ("fab", "spread_bias", 1), "fab.spread_bias", bad_length(0.0, 8e-6 - 1e-9)),
    ("problem", ("fab", "yield", "bias_sigma"), "fab.yield.bias_sigma", bad_length(0.0, 1e-3, lo_open=True)),
    ("problem", ("fab", "yield", "bias_mean"), "fab.yield.bias_mean", bad_length(0.0, 1e-3)),
    ("problem", ("fab", "yield", "mu", 1), "fab.yield.mu", bad_real(0.55, 5.0, lo_open=False, wrong_units=("1mm",))),
    ("problem", ("fab", "yield", "samples"), "fab.yield.samples",
     st.one_of(bad_int(2, 4096), st.sampled_from([3, 6, 100, 4095]))),
    ("problem", ("fab", "yield", "window_g"), "fab.yield.window_g", bad_real(0.0, 1e6, wrong_units=("1mm",))),
]


def _set(doc: dict, path: tuple, value) -> dict:
    doc = copy.deepcopy(doc)
    node = doc
    for k in path[:-1]:
        node = node.setdefault(k, {})
    node[path[-1]] = value
    return doc


_counter = itertools.count()


def _write_spec(d: Path, run_doc: dict, problem_doc: dict, *, name: str | None = None) -> tuple[Path, Path]:
    """Write a problem and a run spec using it (unless the run's own problem key is the bad field)."""
    name = name or str(next(_counter))
    prob, run = d / f"p{name}.toml", d / f"r{name}.toml"
    prob.write_text(to_toml(problem_doc))
    keep = run_doc.get("problem") != RUNDOC["problem"]
    run.write_text(to_toml(run_doc if keep else {**run_doc, "problem": prob.name}))
    return prob, run


@pytest.fixture(scope="module")
def specdir(tmp_path_factory):
    return tmp_path_factory.mktemp("specs-fuzz")


def test_the_fuzzed_base_specs_are_valid(specdir):
    _, run = _write_spec(specdir, RUNDOC, PROBLEM)
    spec = load_run(str(run))
    assert spec.pop_size == 6 and spec.problem.base["t"] == 20e-6 and spec.problem.pulse_duration == 5.9e-3


@settings(FUZZ, max_examples=160)
@given(case=st.sampled_from(SPEC_FIELDS).flatmap(lambda c: st.tuples(st.just(c), c[3])))
def test_bad_spec_field_is_one_line_naming_file_field_and_value(specdir, case):
    (which, path, label, _), value = case
    if which == "run":
        prob, run = _write_spec(specdir, _set(RUNDOC, path, value), PROBLEM)
    else:
        prob, run = _write_spec(specdir, RUNDOC, _set(PROBLEM, path, value))
    with pytest.raises(SpecError) as err:
        load_run(str(run))
    where = str(run if which == "run" else prob)
    assert_one_line(str(err.value), where, label, value=value)


SWEEP = {"problem": "tiny-single.toml", "n_jobs": 1, "algorithm": {"name": "sweep"}, "sweep": {"wl": ["3um", "4um"]}}
STRUCTURE_CASES = [  # (run doc changes or raw text, fragments the line must hold)
    ({"sweep": {"wl": {"start": "3um", "stop": "4um", "num": 1e9}}}, ["sweep.wl.num", "1e+09"]),
    ({"sweep": {"wl": {"start": "3um", "stop": "4um", "num": 2.5}}}, ["sweep.wl.num", "2.5"]),
    ({"sweep": {"wl": {"start": "3ms", "stop": "4um"}}}, ["sweep.wl.start", "'3ms'", "is a time"]),
    ({"sweep": {"wl": {"stop": "4um"}}}, ["sweep.wl", "start"]),
    ({"sweep": {"wl": ["3um", True]}}, ["sweep.wl[1]", "True"]),
    ({"sweep": {"wl": ["3um", "700um"]}}, ["sweep.wl[1] = '700um'", "above the upper bound 4e-06 m"]),
    ({"sweep": {"wl": {"start": "3um", "stop": "4um", "num": 10_000}, "ll": {"start": "550um", "stop": "600um",
                                                                         "num": 10_000}}}, ["[sweep]", "100000000"]),
    ({"sweep": {"zz": [1]}}, ["sweep.zz"]),
    ({"sweep": 5}, ["sweep", "5"]),
    ({"termination": 7}, ["termination", "7"]),
    ({"bogus": 1}, ["unknown key(s) bogus"]),
    ({"name": "../escape"}, ["name", "'../escape'"]),
    ({"scheduler": "tcp://h:1"}, ["scheduler", "tcp://h:1", "backend"]),
    ({"backend": "dask", "scheduler": "nowhere"}, ["scheduler", "'nowhere'"]),
    ({"description": 5}, ["description", "5"]),
]


@pytest.mark.parametrize("changes, fragments", STRUCTURE_CASES, ids=[str(i) for i in range(len(STRUCTURE_CASES))])
def test_bad_run_structure_is_one_line(tmp_path, changes, fragments):
    shutil.copy(DATA / "tiny-single.toml", tmp_path / "tiny-single.toml")
    p = tmp_path / "bad.toml"
    p.write_text(to_toml({**SWEEP, **changes}))
    with pytest.raises(SpecError) as err:
        load_run(str(p))
    assert_one_line(str(err.value), str(p), *fragments)


PROBLEM_TEXT_CASES = [
    ('name = "x"\n[variables\nLf = "table4.3"\n', ["not valid TOML", "line 2"]),
    ('[variables]\nLf = "table4.3"\nLf = "table4.3"\n', ["not valid TOML"]),
    ('[variables]\nLf = ["1mm", "2mm"\n', ["not valid TOML"]),
    ('= 5\n', ["not valid TOML"]),
    ('objectives = ["footprint"]\n[variables]\nLf = "table4.3"\n[pulse]\nkind = "square"\n', ["pulse.kind", "square"]),
    ('objectives = "footprint"\n[variables]\nLf = "table4.3"\n', ["objectives", "'footprint'"]),
    ('objectives = ["footprint", "footprint"]\n[variables]\nLf = "table4.3"\n', ["objectives", "twice"]),
    ('objectives = [5]\n[variables]\nLf = "table4.3"\n', ["objectives[0]", "5"]),
    ('[variables]\nLf = "table4.4"\n', ["variables.Lf", "'table4.4'"]),
    ('[variables]\nLf = [1, 2, 3]\n', ["variables.Lf", "[1, 2, 3]"]),
    ('[variables]\nLf = "table4.3"\n[friction]\nmu = [0.3, 0.3]\n', ["friction.mu", "twice"]),
    ('[variables]\nLf = "table4.3"\n[friction]\nmu = 0.3\n', ["friction.mu", "0.3"]),
    ('[variables]\nLf = "table4.3"\n[friction]\nmu = []\n', ["friction.mu", "[]"]),
    ('[variables]\nLf = "table4.3"\n[fixed]\nbase = 5\n', ["fixed.base", "5"]),
    ('[variables]\nLf = "table4.3"\n[fixed]\nbase = "design9"\n', ["fixed.base", "'design9'"]),
    ('[variables]\nLf = "table4.3"\n[fixed]\nybar = "1nm"\n', ["ybar = 1e-09", "contact-onset"]),
    ('[variables]\nLf = "table4.3"\n[fixed]\nbogus = 1\n', ["fixed.bogus"]),
    ('[variables]\nWf = ["3um", "1.5mm"]\n', ["[variables]", "Wf = 0.0015"]),
    ('[variables]\nLf = "table4.3"\n"a\\nb" = 1\n', ["'a\\nb'"]),
    ('pulse = 5\n[variables]\nLf = "table4.3"\n', ["pulse", "5"]),
    ('name = 5\n[variables]\nLf = "table4.3"\n', ["name", "5"]),
    ('[variables]\nLf = "table4.3"\n[constraint]\ntarget_g = 5000.0\n', ["target_g = 5000", "max_g"]),
    # latch criterion and pulses
    ('criterion = "last-stop"\n[variables]\nLf = "table4.3"\n', ["criterion", "'last-stop'", "full, first-stop"]),
    ('criterion = 1\n[variables]\nLf = "table4.3"\n', ["criterion", "1"]),
    ('[variables]\nLf = "table4.3"\n[pulse]\nkind = "square"\n', ["pulse.kind", "'square'"]),
    ('[variables]\nLf = "table4.3"\n[pulse]\nduration = 0\n', ["pulse.duration", "0"]),
    ('[variables]\nLf = "table4.3"\n[pulse]\nduration = "-1ms"\n', ["pulse.duration", "-1ms"]),
    ('[variables]\nLf = "table4.3"\n[pulse]\nduration = ["1ms", "2um"]\n', ["pulse.duration[1]", "length"]),
    ('[variables]\nLf = "table4.3"\n[pulse]\nduration = ["1ms", "1ms"]\n', ["pulse.duration", "twice"]),
    ('[variables]\nLf = "table4.3"\n[pulse]\nduration = []\n', ["pulse.duration", "[]"]),
    ('[variables]\nLf = "table4.3"\n[pulse]\nkind = "sampled"\n', ["pulse.kind", "pulse.file"]),
    ('[variables]\nLf = "table4.3"\n[pulse]\nkind = "sampled"\nfile = "none.csv"\n', ["pulse.file", "none.csv",
                                                                                          "not found"]),
    ('[variables]\nLf = "table4.3"\n[pulse]\nfile = "a.csv"\n', ["pulse.file", "only for"]),
    ('objectives = ["duration_spread"]\n[variables]\nLf = "table4.3"\n', ["duration_spread", "several"]),
]


@pytest.mark.parametrize("text, fragments", PROBLEM_TEXT_CASES, ids=[str(i) for i in range(len(PROBLEM_TEXT_CASES))])
def test_bad_problem_text_is_one_line(tmp_path, text, fragments):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(SpecError) as err:
        load_problem(p)
    assert_one_line(str(err.value), str(p), *fragments)


@pytest.mark.parametrize("name", ["binary.toml", "syntax.toml", "adir.toml", "huge.toml", "missing.toml"])
def test_unreadable_spec_files_name_the_file(work, name):
    for load in (load_problem, load_run):
        with pytest.raises(SpecError) as err:
            load(str(work / name))
        assert_one_line(str(err.value), str(work / name))


# ---- bad design files -----------------------------------------------------------------------
DESIGN_FIELDS = [
    ("Lf", bad_length()), ("wl", bad_length(hi=0.00046, hi_open=True)), ("ybar", bad_length(lo=5.8e-5, lo_open=True)),
    ("youngs_modulus", bad_real(1.0, 1e13, lo_open=False, wrong_units=("160um", "1s"))),
    ("density", bad_real(1e-3, 1e5, lo_open=False, wrong_units=("2mm", "3GPa"))),
    ("contact_load", bad_real(1e-12, 1e3, lo_open=False, wrong_units=("5mm", "5GPa"))),
    ("n_parallel", bad_int(1, 1000)),
]


@settings(FUZZ, max_examples=60)
@given(case=st.sampled_from(DESIGN_FIELDS).flatmap(lambda c: st.tuples(st.just(c[0]), c[1])))
def test_bad_design_file_field_is_one_line(specdir, case):
    field, value = case
    p = specdir / f"design{next(_counter)}.toml"
    p.write_text(to_toml({"design": {"base": "design2", field: value}}))
    with pytest.raises(DesignError) as err:
        SensorDesign.from_toml(p)
    assert_one_line(str(err.value), str(p), field, value=value)


@pytest.mark.parametrize("text, fragments", [
    ('[design]\nLf = "1.6ms"\n', ["Lf = '1.6ms' is a time, Lf needs a length"]),
    ('[design]\nbase = 5\n', ["base", "5"]),
    ('[design]\nbase = "design9"\n', ["'design9'"]),
    ('design = 5\n', ["design", "5"]),
    ('[design]\nLf = "2mm"\n[other]\nx = 1\n', ["other"]),
    ('[design]\nbogus = 1\n', ["bogus"]),
    ('[design\nLf = 1\n', ["not valid TOML"]),
])
def test_bad_design_file_structure(tmp_path, text, fragments):
    p = tmp_path / "d.toml"
    p.write_text(text)
    with pytest.raises(DesignError) as err:
        SensorDesign.from_toml(p)
    assert_one_line(str(err.value), str(p), *fragments)


# ---- quantities -----------------------------------------------------------------------------
@settings(FUZZ, max_examples=60)
@given(number=st.decimals(min_value=-1e6, max_value=1e6, allow_nan=False, places=3),
       unit=st.sampled_from(["mm", "um", "nm", "m", "ms", "s", "us", "GPa", "kPa", "MPa", "Pa"]),
       dimension=st.sampled_from(["length", "time", "pressure", "dimensionless"]))
def test_quantities_of_the_wrong_dimension_are_refused(number, unit, dimension):
    text = f"{number}{unit}"
    unit_dim = {"m": "length", "s": "time", "a": "pressure"}[unit[-1]]
    if unit_dim == dimension:
        assert parse_quantity(text, dimension) == parse_quantity(text)
        assert check_number("x", text, dimension=dimension) == parse_quantity(text)
    else:
        with pytest.raises(InputError, match="is a"):
            parse_quantity(text, dimension)
        with pytest.raises(InputError) as err:
            check_number("field", text, dimension=dimension, where="f.toml")
        assert_one_line(str(err.value), "f.toml: field", text, f"is a {unit_dim}")


@pytest.mark.parametrize("value, limits, fragment", [
    (True, {}, "must be a number (got True)"), (1.7, {"integer": True}, "whole number (got 1.7)"),
    (math.nan, {}, "must be finite (got nan)"), (-math.inf, {}, "must be finite"),
    ("1e400", {}, "must be finite"), (10**400, {"hi": 5}, "outside"), (10**400, {}, "must be finite"),
    ([1], {}, "must be a number (got [1])"), (None, {}, "got None"), (5, {"lo": 5, "lo_open": True}, "5 < x"),
    ("3", {"integer": True, "hi": 2}, "'3' is outside"),
])
def test_check_number_refusals(value, limits, fragment):
    with pytest.raises(InputError) as err:
        check_number("x", value, **limits)
    assert_one_line(str(err.value), fragment)


@pytest.mark.parametrize("value, limits, expected", [
    ("7", {"integer": True}, 7), (7.0, {"integer": True}, 7), ("1e3", {"integer": True}, 1000),
    (2**40, {"integer": True}, 2**40), ("0.3", {}, 0.3), (0, {"lo": 0}, 0.0), ("10s", {"dimension": "time"}, 10.0),
    ("5.9ms", {"dimension": "time"}, 5.9e-3), ("160GPa", {"dimension": "pressure"}, 160e9),
    ("9007199254740993", {"integer": True}, 9007199254740993),
])
def test_check_number_accepts(value, limits, expected):
    got = check_number("x", value, **limits)
    assert got == expected and type(got) is type(expected)


# ---- valid inputs stay valid ----------------------------------------------------------------
def test_named_designs_and_the_table_4_3_box_are_valid():
    for name in NAMED_DESIGNS:
        SensorDesign.named(name)
    base = SensorDesign.named("design2")
    for corner in itertools.product(*TABLE_4_3_BOUNDS.values()):
        base.replace(**dict(zip(TABLE_4_3_BOUNDS, corner, strict=True)))


def test_design_files_take_units_like_set(tmp_path):
    assert SensorDesign.from_toml(DATA / "table4.4-units.toml") == SensorDesign.named("table4.4")
    p = tmp_path / "flat.toml"
    p.write_text('Lf = "1.6mm"\nwl = 7.5e-6\nn_series = 5.0\n')
    assert SensorDesign.from_toml(p) == SensorDesign.named("design2").replace(Lf=1.6e-3, wl=7.5e-6)


@pytest.mark.parametrize("path", sorted((ROOT / "runs").glob("*/run.json")), ids=lambda p: p.parent.name)
def test_shipped_runs_keep_their_archived_fingerprints(path):
    assert load_run(path.parent.name, ROOT).fingerprint() == json.loads(path.read_text())["fingerprint"]


def test_all_shipped_specs_load():
    for p in sorted((ROOT / "problems").glob("*.toml")):
        load_problem(p)
    for p in sorted((ROOT / "runs").glob("*.toml")) + [DATA / f"tiny-{k}.toml" for k in ("gradient", "hybrid",
                                                                                          "nsga2", "sweep")]:
        load_run(str(p), ROOT)


def test_valid_values_at_the_limits_are_accepted(capsys, specs):
    from latchopt.cli.runs import _spec_with_overrides
    from latchopt.optimize.specs import machine_jobs

    most = machine_jobs()[0]  # --n-jobs: at most this machine's workers (a spec's n_jobs: 1-256)

    class Args:
        name = str(specs / "tiny-nsga2.toml")
        generations, pop_size, seed, n_jobs, backend, scheduler, out = "100000", "100000", "4294967295", str(most), \
            None, "tcp://[::1]:8786", str(specs / "new" / "dir")

    spec = _spec_with_overrides(Args)
    assert (spec.generations, spec.pop_size, spec.seed, spec.n_jobs, spec.backend) == (100_000, 100_000, 2**32 - 1,
                                                                                         most, "dask")
    assert not (specs / "new").exists()


def test_a_valid_simulation_is_accepted(capsys):
    code, out, err = run_main(capsys, ["simulate", "--accel", "120", "--set", "Lf=1.6mm", "--duration", "0.0059s",
                                       "--json"])
    assert code == 0 and err == ""
    ref = json.loads(out)
    code, out, _ = run_main(capsys, ["simulate", "--accel", "120", "--set", "Lf=1.6e-3", "--json"])
    assert json.loads(out) == ref  # 0.0059 s is the default 5.9 ms, to the bit


# ---- the real command line, in subprocesses -------------------------------------------------
SUBPROCESS_CASES = CLI_CASES[: -len(SPEC_FILE_CLI)][::3] + SPEC_FILE_CLI + [
    (["simulate", "--accel", "100", "--bogus"], "--bogus", "--bogus"),
]


@pytest.fixture(scope="module")
def subprocess_results(work, specs):
    """Every subprocess case, each its own process, forked from one interpreter that imported the
    CLI once (a fresh interpreter per case paid ~2 s of imports each: 2 min of the default tier)."""
    before = snapshot(work)
    results = cli_many([fill(c[0], work, specs) for c in SUBPROCESS_CASES], cwd=ROOT)
    return results, before, snapshot(work)


@pytest.mark.parametrize("i", range(len(SUBPROCESS_CASES)),
                         ids=[" ".join(c[0][:1] + c[0][-2:]) for c in SUBPROCESS_CASES])
def test_cli_subprocess(subprocess_results, work, i):
    results, before, after = subprocess_results
    argv, field, value = SUBPROCESS_CASES[i]
    r = results[i]
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    if field == "--bogus" and not isinstance(build_parser(), OneLineArgumentParser):
        pytest.xfail("argparse errors are one line once cli/__init__.py uses OneLineArgumentParser")
    assert_one_line(r.stderr, "error:", field.format(w=work), value=value.format(w=work))
    assert after == before


@pytest.mark.parametrize("argv", [["simulate", "--accel", "120"], ["list"]])
def test_broken_pipe_is_quiet(tmp_path, argv):
    """`simulate ... | head`, `list | head`: the reader has gone; no traceback, nothing on stderr."""
    with open(tmp_path / "err", "w+") as err:
        p = subprocess.Popen([sys.executable, "-m", "latchopt", *argv],
                             stdout=subprocess.PIPE, stderr=err, cwd=ROOT)
        p.stdout.close()  # the reader is gone before anything is written
        code = p.wait(timeout=300)
        err.seek(0)
        text = err.read()
    assert code == 141 and text == "", (code, text)


# ---- hardening: case of units, empty and deep files, devices, quoted numbers, bounds, jobs -----
def test_units_are_case_sensitive(capsys):
    """'MM' is not 'mm' (m is milli, M mega): refused with a hint, in every reader."""
    for text, hint in [("1.6MM", "'mm'?"), ("160gpa", "'GPa'?"), ("5KHZ", "'kHz'?"), ("2Mm", "'mm'?"),
                       ("3MS", "'ms'?"), ("4UN", "'uN'?")]:
        with pytest.raises(InputError) as err:
            parse_quantity(text)
        assert_one_line(str(err.value), "unknown unit", hint, value=text)
    with pytest.raises(InputError) as err:
        check_number("Lf", "1.6MM", dimension="length", where="f.toml")
    assert_one_line(str(err.value), "f.toml: Lf", "'1.6MM'", "case-sensitive")
    code, out, err = run_main(capsys, SIM + ["--set", "Lf=1.6MM"])
    assert code == 2 and out == ""
    assert_one_line(err, "error:", "Lf", "'1.6MM'", "'mm'?")
    # the documented spellings keep working, exactly scaled
    for text, value in [("20.5um", 20.5e-6), ("20.5µm", 20.5e-6), ("20.5μm", 20.5e-6), ("12mA", 12e-3),
                        ("50mW", 50e-3), ("18.79kHz", 18790.0), ("294.8Hz", 294.8), ("160GPa", 160e9),
                        ("5kPa", 5e3), ("2MPa", 2e6), ("5mN", 5e-3), ("3uN", 3e-6), ("5.9ms", 5.9e-3),
                        ("2.33g/cm3", 2330.0), ("12us", 12e-6), ("3 nm", 3e-9), ("7uA", 7e-6), ("2uW", 2e-6)]:
        assert parse_quantity(text) == value, text


def test_quantity_parsing_is_linear_time():
    """A long string that is no number fails fast (the old pattern backtracked cubically: 10 s at 1000 digits)."""
    import time

    for text in ("1" * 100_000 + "!", "1" + " " * 100_000 + "!", "1." + "1" * 100_000 + "mm", "1" * 5000):
        start = time.monotonic()
        with pytest.raises(InputError):
            parse_quantity(text)
        with pytest.raises(InputError):
            check_number("x", text, integer=True, where="f.toml")
        assert time.monotonic() - start < 1.0


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "[design]\n", "[design]\n# nothing\n"])
def test_an_empty_design_file_is_refused(tmp_path, capsys, text):
    p = tmp_path / "empty.toml"
    p.write_text(text)
    with pytest.raises(DesignError) as err:
        SensorDesign.from_toml(p)
    assert_one_line(str(err.value), str(p), "no design fields")
    code, out, err = run_main(capsys, SIM + ["--design", str(p)])
    assert code == 2 and out == ""
    assert_one_line(err, "error:", str(p), "no design fields")


def test_a_design_file_of_only_a_base_is_that_design(tmp_path):
    p = tmp_path / "d.toml"
    p.write_text('base = "table4.4"\n')
    assert SensorDesign.from_toml(p) == SensorDesign.named("table4.4")


def test_simulate_trajectory_without_json_prints_it_as_csv(capsys, tmp_path):
    """--trajectory without --json is not ignored: the summary, then the trajectory as CSV (as --csv writes it)."""
    csv = tmp_path / "t.csv"
    code, out, err = run_main(capsys, ["simulate", "--accel", "120", "--mu", "0.1", "--trajectory", "--csv", str(csv)])
    assert code == 0 and err == ""
    lines = out.splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("  trajectory, "))
    assert "rows (SI: t s, y m" in lines[at]
    assert "\n".join(lines[at + 1:]) + "\n" == csv.read_text()
    assert lines[at + 1] == "t,y,v,x,u,F_N,phase" and int(lines[at].split()[1]) == len(lines) - at - 2
    code, out, _ = run_main(capsys, ["simulate", "--accel", "120", "--mu", "0.1"])
    assert code == 0 and "t,y,v,x,u,F_N,phase" not in out  # without the option, the summary alone
    help_text = build_parser()._subparsers._group_actions[0].choices["simulate"].format_help()
    assert "as CSV rows after the summary" in " ".join(help_text.split())


@pytest.mark.parametrize("mus, named", [(["0.3", "0.3"], "'0.3'"), (["0.3", "0.6", "0.30"], "'0.30'"),
                                        (["0.3", "3e-1"], "'3e-1'")])
def test_threshold_refuses_a_repeated_mu(capsys, mus, named):
    code, out, err = run_main(capsys, ["threshold", "--mu", *mus])
    assert code == 2 and out == ""
    assert_one_line(err, "error:", "--mu", named, "twice")


def test_threshold_refuses_too_many_mu(capsys):
    code, _, err = run_main(capsys, ["threshold", "--mu", *[f"0.{i:03d}" for i in range(65)]])
    assert code == 2
    assert_one_line(err, "error:", "--mu", "at most 64")


@pytest.mark.parametrize("mu", [[0.3, 0.3], [0.3, 0.6, 0.30], [0.6, "0.3"]])
def test_spec_friction_mu_is_each_once(tmp_path, mu):
    p = tmp_path / "p.toml"
    p.write_text(f'[variables]\nLf = "table4.3"\n[friction]\nmu = {toml_value(mu)}\n')
    with pytest.raises(SpecError) as err:
        load_problem(p)
    assert_one_line(str(err.value), str(p), "friction.mu")


def _identify(capsys, *args):
    code, out, err = run_main(capsys, ["identify", *args])
    assert code == 0, err
    return out, [line for line in err.splitlines() if line.strip()]


def test_identify_warns_in_one_line_on_implausible_inputs(capsys):
    out, err = _identify(capsys, "--sensor-frequency", "1Hz")
    assert len(err) == 1
    assert err[0].startswith("warning: implausible for a sensor of this kind: sensor frequency = 1 Hz is below 10 Hz")
    assert "k ~ 1e-05 N/m" in err[0] and "sensor etch bias = 11.76 um is above 3 um" in err[0]
    assert "Traceback" not in err[0]
    assert "k 1.025e-05 N/m" in out  # still answered
    out, err = _identify(capsys, "--sensor-frequency", "50kHz", "--json")
    assert len(err) == 1 and "above 10000 Hz" in err[0]
    assert json.loads(out)["warnings"] == [err[0].removeprefix("warning: ")]
    _, err = _identify(capsys, "--latch-frequency", "50Hz", "--density", "8000")
    assert len(err) == 2 and "latch frequency = 50 Hz is below 100 Hz" in err[0] and "density = 8000" in err[1]
    # the thesis' own measurements (Tables 3.2-3.3) are plausible, and so is a 2.5 um bias (Table 3.3's)
    out, err = _identify(capsys, "--sensor-frequency", "294.8Hz", "--q", "11.2", "--latch-frequency", "18.79kHz",
                         "--latch-youngs-modulus", "169GPa", "--json")
    assert err == [] and "warnings" not in json.loads(out)
    built = SensorDesign.named("table4.4").replace(etch_bias=2.5e-6).lumped()
    _, err = _identify(capsys, "--design", "table4.4", "--sensor-frequency", f"{built.natural_frequency}",
                       "--latch-frequency", f"{built.latch_frequency}")
    assert err == []
    # a refusal comes alone, without the warning its value would also earn
    code, _, err = run_main(capsys, ["identify", "--sensor-frequency", "1e8"])
    assert code == 2
    assert_one_line(err, "error:", "1e+08")


def test_identify_api_warns_with_identification_warning():
    from latchopt.fab.identify import PLAUSIBLE, IdentificationWarning, identify_latch, identify_sensor

    d2 = SensorDesign.named("design2")
    with pytest.warns(IdentificationWarning, match="sensor frequency = 1 Hz"):
        identify_sensor(d2, "1Hz")
    with pytest.warns(IdentificationWarning) as caught:  # the E, and the bias a 300 Hz sensor of it implies
        identify_sensor(d2, 300.0, youngs_modulus=1e12)
    assert any("youngs_modulus = 1e+12 Pa is above 2.5e+11 Pa" in str(w.message) for w in caught)
    with pytest.warns(IdentificationWarning, match="latch Q = 1e\\+07"):
        identify_latch(d2, 18.79e3, q=1e7)
    lo, hi = PLAUSIBLE["sensor frequency"][:2]
    for name in NAMED_DESIGNS:  # every thesis design, and the whole Table 4.3 box, is plausible
        assert lo <= SensorDesign.named(name).lumped().natural_frequency <= hi
    base = SensorDesign.named("design2")
    for corner in itertools.product(*[TABLE_4_3_BOUNDS[k] for k in ("Lf", "Wf", "Hm", "wl", "ll")]):
        lp = base.replace(**dict(zip(("Lf", "Wf", "Hm", "wl", "ll"), corner, strict=True))).lumped()
        assert lo <= lp.natural_frequency <= hi
        assert PLAUSIBLE["latch frequency"][0] <= lp.latch_frequency <= PLAUSIBLE["latch frequency"][1]


QUOTED_NUMBERS = [  # (document, path, quoted value, field named)
    ("run", ("termination", "generations"), "3", "termination.generations"),
    ("run", ("n_jobs",), "2", "n_jobs"),
    ("run", ("seed",), "1", "seed"),
    ("run", ("algorithm", "pop_size"), "6", "algorithm.pop_size"),
    ("run", ("hypervolume", "ref"), ["1.0", 20.0], "hypervolume.ref[0]"),
    ("problem", ("friction", "mu"), ["0.3", 0.6], "friction.mu[0]"),
    ("problem", ("constraint", "target_g"), "100", "constraint.target_g"),
    ("problem", ("search", "xtol_g"), "0.01", "search.xtol_g"),
    ("problem", ("fixed", "n_series"), "5", "fixed.n_series"),
    ("problem", ("fixed", "t"), "2e-5", "fixed.t"),
    ("problem", ("variables", "Lf"), ["0.0019", "2mm"], "variables.Lf[0]"),
    ("problem", ("pulse", "duration"), "5.9", "pulse.duration"),
    ("problem", ("fab", "yield", "samples"), "8", "fab.yield.samples"),
]


@pytest.mark.parametrize("which, path, value, label", QUOTED_NUMBERS, ids=[c[3] for c in QUOTED_NUMBERS])
def test_quoted_numbers_in_spec_files_are_refused(specdir, which, path, value, label):
    if which == "run":
        prob, run = _write_spec(specdir, _set(RUNDOC, path, value), PROBLEM)
    else:
        prob, run = _write_spec(specdir, RUNDOC, _set(PROBLEM, path, value))
    with pytest.raises(SpecError) as err:
        load_run(str(run))
    assert_one_line(str(err.value), str(run if which == "run" else prob), label, "is text", "without quotes")


def test_quoted_numbers_stay_fine_on_the_command_line(specs):
    from latchopt.cli.common import UserError
    from latchopt.optimize.specs import check_run_setting

    assert check_run_setting("generations", "3", name="--generations", error=UserError) == 3
    assert check_run_setting("n_jobs", "1", name="--n-jobs", error=UserError) == 1


@pytest.mark.parametrize("text", ['n_series = "5"', 'Lf = "0.002"', 'etch_mass = "true"', 'ybar = "150e-6"'])
def test_quoted_numbers_in_design_files_are_refused(tmp_path, text):
    p = tmp_path / "d.toml"
    p.write_text(f'[design]\nbase = "design2"\n{text}\n')
    with pytest.raises(DesignError) as err:
        SensorDesign.from_toml(p)
    assert_one_line(str(err.value), str(p), text.split(" =")[0])


@pytest.mark.parametrize("sweep, fragments", [
    ({"wl": ["3um", "5um"]}, ["sweep.wl[1] = '5um'", "above the upper bound 4e-06 m", "tiny-single.toml"]),
    ({"Lf": ["1mm", "2mm"]}, ["sweep.Lf[0] = '1mm'", "below the lower bound 0.0019 m", "variables.Lf"]),
    ({"Lf": ["1mm", "5mm"]}, ["sweep.Lf[0] = '1mm'", "lower bound"]),
    ({"Hm": {"start": "2.1mm", "stop": "2.5mm", "num": 3}}, ["sweep.Hm.stop = '2.5mm'", "upper bound 0.0024 m"]),
    ({"ll": {"start": 1e-4, "stop": "600um"}}, ["sweep.ll.start = 0.0001", "lower bound 0.00055 m"]),
])
def test_sweep_values_outside_the_problems_bounds_are_refused(tmp_path, sweep, fragments):
    shutil.copy(DATA / "tiny-single.toml", tmp_path / "tiny-single.toml")
    p = tmp_path / "bad.toml"
    p.write_text(to_toml({**SWEEP, "sweep": sweep}))
    with pytest.raises(SpecError) as err:
        load_run(str(p))
    assert_one_line(str(err.value), str(p), *fragments)


def test_sweep_values_at_the_bounds_are_accepted(tmp_path):
    shutil.copy(DATA / "tiny-single.toml", tmp_path / "tiny-single.toml")
    p = tmp_path / "ok.toml"
    p.write_text(to_toml({**SWEEP, "sweep": {"wl": ["3um", "4um"], "ll": {"start": "550um", "stop": "600um",
                                                                          "num": 3}}}))
    assert dict(load_run(str(p)).sweep)["ll"] == (550e-6, 575e-6, 600e-6)


def test_n_jobs_on_the_command_line_is_limited_by_the_machine(monkeypatch):
    from latchopt.cli.common import UserError
    from latchopt.optimize.specs import check_run_setting, machine_jobs

    most, why = machine_jobs()
    assert 1 <= most <= (os.cpu_count() or 1) and "core" in why
    assert check_run_setting("n_jobs", str(most), name="--n-jobs", error=UserError) == most
    with pytest.raises(UserError) as err:
        check_run_setting("n_jobs", str(most + 1), name="--n-jobs", error=UserError)
    assert_one_line(str(err.value), f"--n-jobs = '{most + 1}'", f"at most {most}", why)
    # a spec may be written for a bigger machine: it loads, and the run is capped (below)
    assert check_run_setting("n_jobs", 256, where="runs/x.toml") == 256
    # memory: ~0.5 GB a worker
    pages = {"SC_PHYS_PAGES": 3 * 2**30 // 4096 // 2, "SC_PAGE_SIZE": 4096}  # 1.5 GB
    monkeypatch.setattr(os, "sysconf", lambda k: pages[k])
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(64)), raising=False)
    got, why = machine_jobs()
    assert got == 3 and "GB of memory" in why and "64 usable cores" in why


def _loky_workers() -> set[int]:
    """Live loky worker processes of this one (their command line runs popen_loky)."""
    out = set()
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
                cmd = Path(f"/proc/{d}/cmdline").read_bytes()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2:].split()
            if int(fields[1]) == os.getpid() and fields[0] != "Z" and b"popen_loky" in cmd:
                out.add(int(d))
    return out


def test_the_pool_never_has_more_workers_than_designs_or_cores(monkeypatch, caplog):
    import numpy as np

    from latchopt.optimize import parallel
    from latchopt.optimize.parallel import Evaluator

    spec = load_problem(DATA / "tiny-problem.toml")
    lo, hi = np.array(spec.lower), np.array(spec.upper)
    X = lo + np.random.default_rng(5).random((2, len(lo))) * (hi - lo)
    monkeypatch.setattr(parallel, "machine_jobs", lambda: (16, "16 usable cores"))
    before = _loky_workers()
    with Evaluator(spec, n_jobs=16) as ev:
        assert _loky_workers() == before  # nothing started before the first batch
        ev(X)
        started = _loky_workers() - before
        assert ev._pool_size == 2 and len(started) == 2, started  # a population of 2: two workers, not 16
    monkeypatch.setattr(parallel, "machine_jobs", lambda: (3, "3 usable cores"))
    with Evaluator(spec, n_jobs=4) as ev:  # a batch of one starts two workers; a larger batch grows the pool
        ev(X[:1])
        assert ev._pool_size == 2 and len(_loky_workers() - before) == 2
        ev(np.vstack([X, X[:1] * 1.0001]))  # two new designs: still two
        assert ev._pool_size == 2
        ev(np.vstack([X * 0.9999, X[:1] * 0.9998]))  # three new: three workers, the machine's most
        assert ev._pool_size == 3 and len(_loky_workers() - before) == 3
    monkeypatch.setattr(parallel, "machine_jobs", lambda: (2, "2 usable cores"))
    with caplog.at_level("WARNING", logger="latchopt"):
        ev = Evaluator(spec, n_jobs=16)
    assert ev.workers == 2
    assert any("n_jobs = 16 is more workers than this machine runs at once (2 usable cores): using 2" in r.message
               for r in caplog.records)
    assert Evaluator(spec, n_jobs=16, backend="sequential").workers == 16  # no pool: nothing to cap


DEEP = {
    "arrays": lambda n: "[design]\nLf = " + "[" * n + "]" * n + "\n",
    "inline tables": lambda n: "[design]\nLf = " + "{a = " * n + "1" + "}" * n + "\n",
    "dotted keys": lambda n: "[design]\n" + ".".join(["a"] * n) + " = 1\n",
    "table headers": lambda n: "[" + ".".join(["t"] * n) + "]\nx = 1\n",
}


@pytest.mark.parametrize("depth", [20, 3000, 5000])
@pytest.mark.parametrize("kind", list(DEEP))
def test_deeply_nested_toml_is_one_line(tmp_path, capsys, kind, depth):
    p = tmp_path / "deep.toml"
    p.write_text(DEEP[kind](depth))
    with pytest.raises(DesignError) as err:
        SensorDesign.from_toml(p)
    assert_one_line(str(err.value), str(p), "nested more than 16 deep")
    for load in (load_problem, load_run):
        with pytest.raises(SpecError) as err:
            load(str(p))
        assert_one_line(str(err.value), str(p), "nested")
    code, _, err = run_main(capsys, SIM + ["--design", str(p)])
    assert code == 2
    assert_one_line(err, "error:", "nested")


def test_large_csv_files_are_refused_before_reading(tmp_path, monkeypatch, capsys):
    from latchopt import units

    trace = tmp_path / "trace.csv"
    trace.write_text("t,a\n" + "".join(f"{i * 1e-4},1\n" for i in range(60)))
    assert units.MAX_TOML_BYTES == 1_000_000 and units.MAX_CSV_BYTES == 50_000_000
    monkeypatch.setattr(units, "MAX_CSV_BYTES", 100)
    code, _, err = run_main(capsys, SIM + ["--pulse", str(trace)])
    assert code == 2
    assert_one_line(err, "error:", str(trace), "too large", "at most 100 bytes")
    code, _, err = run_main(capsys, ["calibrate", str(trace)])
    assert code == 2
    assert_one_line(err, "error:", str(trace), "too large")


@pytest.fixture
def devices(tmp_path):
    """A FIFO and symlinks to /dev/zero, named as a design file and a trace would be."""
    os.mkfifo(tmp_path / "fifo.toml")
    os.mkfifo(tmp_path / "fifo.csv")
    (tmp_path / "zero.toml").symlink_to("/dev/zero")
    (tmp_path / "zero.csv").symlink_to("/dev/zero")
    return tmp_path


DEVICE_CASES = [
    (["simulate", "--accel", "100", "--design", "/dev/zero"], "/dev/zero"),
    (["simulate", "--accel", "100", "--design", "{d}/zero.toml"], "zero.toml"),
    (["simulate", "--accel", "100", "--design", "{d}/fifo.toml"], "fifo.toml"),
    (["simulate", "--accel", "100", "--pulse", "{d}/zero.csv"], "zero.csv"),
    (["simulate", "--accel", "100", "--pulse", "{d}/fifo.csv"], "fifo.csv"),
    (["threshold", "--design", "/dev/stdin"], "/dev/stdin"),
    (["identify", "--sensor-frequency", "300", "--design", "/dev/zero"], "/dev/zero"),
    (["calibrate", "{d}/zero.csv"], "zero.csv"),
    (["run", "{d}/zero.toml"], "zero.toml"),
]


@pytest.mark.parametrize("argv, named", DEVICE_CASES, ids=[" ".join(c[0][:1] + c[0][-1:]) for c in DEVICE_CASES])
def test_devices_and_fifos_are_refused_before_reading(devices, argv, named):
    """/dev/zero never ends and a FIFO blocks: refused by what they are, in a subprocess with a timeout."""
    r = subprocess.run([sys.executable, "-m", "latchopt", *[a.format(d=devices) for a in argv]], cwd=ROOT,
                       capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert_one_line(r.stderr, "error:", named, "not a regular file")


@pytest.mark.parametrize("text, ok", [("1nm", False), ("0.5um", False), ("999nm", False), ("2mm", False),
                                      ("1um", True), ("20um", True), ("1mm", True), (5e-7, False), (2e-5, True)])
def test_thickness_is_that_of_an_soi_device_layer(tmp_path, capsys, text, ok):
    value = toml_value(text)
    p = tmp_path / "p.toml"
    p.write_text(f'[variables]\nLf = "table4.3"\n[fixed]\nt = {value}\n')
    d = tmp_path / "d.toml"
    d.write_text(f'base = "design2"\nt = {value}\n')
    if ok:
        load_problem(p)
        SensorDesign.from_toml(d)
        return
    with pytest.raises(SpecError) as err:
        load_problem(p)
    assert_one_line(str(err.value), str(p), "fixed.t", "1 um <= t <= 1 mm", "DRIE", value=text)
    with pytest.raises(DesignError) as err:
        SensorDesign.from_toml(d)
    assert_one_line(str(err.value), str(d), "t = ", "1 um <= t <= 1 mm", value=text)
    code, _, err = run_main(capsys, SIM + ["--set", f"t={text}"])
    assert code == 2
    assert_one_line(err, "error:", "t = ", "SOI")

"""Fuzzing the input boundary: spec and design TOML text, and command lines of the cheap commands.

Generated inputs keep a valid structure (the tiny problem and run of tests/data) with some
values replaced by malicious ones: deep nesting, huge strings, quoted numbers, NaN/inf,
negative and huge numbers, wrong units and unit case, unicode and control characters, dates,
bools, empty and nested lists, unknown keys. Every case must end with status 0 or 2, never a
traceback, a failure as exactly one ``error: ...`` line on stderr, within PER_CASE_SECONDS.

Nothing here runs an optimisation: ``run`` is only given a spec the loader refused (a valid one
is passed to ``show`` instead), and a fuzzed design file goes to ``simulate`` with a bad
``--pulse``, which is read after the design, so no simulation starts whatever the design.
Command lines of ``simulate``, ``threshold`` and ``identify`` draw each value from a pool of
bad ones and a few cheap good ones; a case that is all good runs a cheap simulation or search.

Everything runs in-process (``latchopt.cli.main``). The default tier is small (~50 examples a
test, well under a minute); ``-m slow`` runs ~1000 each.
"""

from __future__ import annotations

import io
import itertools
import math
import time
from contextlib import redirect_stderr, redirect_stdout
from datetime import timedelta
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from latchopt import SensorDesign
from latchopt.cli import main
from latchopt.errors import DesignError, SpecError
from latchopt.optimize.specs import load_run

#: the most one case may take (s): a refusal takes milliseconds, a valid cheap search a few seconds
PER_CASE_SECONDS = 30.0


def _settings(max_examples: int, *, derandomize: bool) -> settings:
    return settings(max_examples=max_examples, deadline=timedelta(seconds=PER_CASE_SECONDS),
                    derandomize=derandomize, database=None, print_blob=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture, HealthCheck.large_base_example])


FAST = _settings(50, derandomize=True)
LONG = _settings(1000, derandomize=False)


# ---- running the command line in-process ----------------------------------------------------
def run_cli(argv: list[str]) -> tuple[int, str, str, float]:
    out, err = io.StringIO(), io.StringIO()
    start = time.monotonic()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's own errors
            code = exc.code
    return code, out.getvalue(), err.getvalue(), time.monotonic() - start


def check_outcome(argv: list[str], result: tuple[int, str, str, float]) -> int:
    code, out, err, seconds = result
    shown = [a if len(a) < 80 else a[:77] + "..." for a in argv]
    assert code in (0, 2), (shown, code, out[-500:], err[-2000:])
    assert "Traceback" not in err, (shown, err[-2000:])
    if code == 2:
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), (shown, err[-2000:])
    assert seconds < PER_CASE_SECONDS, (shown, seconds)
    return code


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """A scratch directory, and the kernel compiled (or loaded from its cache) before any case is timed."""
    code, _, err, _ = run_cli(["simulate", "--accel", "120"])
    assert code == 0, err
    return tmp_path_factory.mktemp("fuzz")


_case = itertools.count()


def _case_dir(scratch: Path) -> Path:
    d = scratch / f"case{next(_case)}"
    d.mkdir()
    return d


# ---- malicious TOML values, as TOML text ------------------------------------------------------
def toml_string(text: str) -> str:
    """A TOML basic string holding ``text``: controls escaped, other characters as they are (a
    lone surrogate, escaped, is bad TOML: that case is wanted too)."""
    out = []
    for c in text:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F or 0xD800 <= ord(c) <= 0xDFFF:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def toml_float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


UNIT_TEXT = ["2mm", "20.5um", "3 µm", "5.9ms", "160GPa", "1.6MM", "160gpa", "5KHZ", "1.9ms", "2s", "1nm", "1e999mm",
             "-2mm", "2 mm mm", "0x10", "1e-300m", "3", "0.3", "7.0", "", " ", "nan", "inf", "-inf", "true", "1,5mm",
             "design2", "table4.3", "half-sine", "first-stop", "nsga2", "loky", "../escape", "runs/x"]
numbers = st.one_of(
    st.integers(min_value=-2**70, max_value=2**70).map(str),
    st.sampled_from([0, 1, 2, 3, -1, 10**6, 2**63 - 1, 2**64]).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(toml_float),
    st.sampled_from([0.0, -0.0, 0.3, 1e-9, 1e-6, 5e-324, 1e308, 1.7, 100.0, 1e9]).map(toml_float),
)
strings = st.one_of(
    st.sampled_from(UNIT_TEXT).map(toml_string),
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=40).map(toml_string),  # unicode, controls
    st.text(max_size=4).map(toml_string),  # with lone surrogates: bad TOML
    st.builds(lambda c, n: toml_string(c * n), st.sampled_from(["x", "1", "é", "\u202e", "\n", "\x00"]),
              st.sampled_from([1000, 100_000, 600_000])),  # huge strings (the last: over 1 MB as TOML)
)
nested = st.one_of(  # deep nesting, written directly (no recursion here either)
    st.integers(1, 5000).map(lambda n: "[" * n + "1" + "]" * n),
    st.integers(1, 5000).map(lambda n: "{a = " * n + "1" + "}" * n),
    st.integers(1, 3000).map(lambda n: "[" * n + "]" * n),
)
scalars = st.one_of(numbers, strings, st.sampled_from(["true", "false", "1979-05-27", "07:32:00", "{}", "[]"]))

# the valid documents the cases start from (values as TOML text)
PROBLEM: dict[str, dict[str, str] | str] = {
    "name": '"fuzz"', "objectives": '["friction_sensitivity", "footprint"]',
    "variables": {"Lf": '["1.9mm", "2mm"]', "Wf": '["19um", "20.5um"]', "Hm": '["2.1mm", "2.4mm"]',
                  "wl": '["3um", "4um"]', "ll": '["550um", "600um"]'},
    "fixed": {"base": '"design2"', "t": '"20um"'},
    "pulse": {"kind": '"half-sine"', "duration": '"5.9ms"'},
    "friction": {"mu": "[0.3, 0.6]"},
    "constraint": {"target_g": "100.0", "window_g": "10.0"},
    "search": {"max_g": "1000.0", "xtol_g": "0.01"},
}
RUN: dict[str, dict[str, str] | str] = {
    "problem": '"problem.toml"', "seed": "3", "n_jobs": "2", "backend": '"loky"',
    "algorithm": {"name": '"nsga2"', "pop_size": "6"},
    "termination": {"generations": "3"},
    "hypervolume": {"ref": "[1.0, 20.0]"},
}
DESIGN: dict[str, dict[str, str] | str] = {
    "design": {"base": '"design2"', "Lf": '"2mm"', "Wf": '"20.5um"', "Hm": '"2.25mm"', "wl": '"3 µm"',
               "ll": '"600um"', "youngs_modulus": '"160GPa"', "n_series": "5", "t": "2e-5", "etch_bias": "0.0"},
}


def _paths(doc: dict) -> list[tuple[str, ...]]:
    return [(k, kk) for k, v in doc.items() if isinstance(v, dict) for kk in v] + \
           [(k,) for k, v in doc.items() if not isinstance(v, dict)]


def _edit(doc: dict, path: tuple[str, ...], value: str | None) -> dict:
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in doc.items()}
    node = out if len(path) == 1 else out.setdefault(path[0], {})
    if not isinstance(node, dict):  # a table replaced by a scalar earlier: replace it back
        node = out[path[0]] = {}
    key = path[-1]
    if value is None:
        node.pop(key, None)
    else:
        node[key] = value
    return out


def render(doc: dict) -> str:
    """TOML text: top-level values first, then one [table] per table (values are TOML text)."""
    lines = [f"{_key(k)} = {v}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{_key(k)}]")
            lines += [f"{_key(kk)} = {vv}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k.isascii() else toml_string(k)


keys = st.one_of(st.sampled_from(["bogus", "Lf", "mu", "design", "variables", "é", "a b", ""]), st.text(max_size=8))


def weighted(*choices: tuple[int, st.SearchStrategy]) -> st.SearchStrategy:
    """One of the strategies, each with its weight (hypothesis' one_of draws them evenly)."""
    table = [s for w, s in choices for _ in range(w)]
    return st.integers(0, len(table) - 1).flatmap(lambda i: table[i])


values = weighted((6, scalars), (3, st.lists(scalars, max_size=4).map(lambda v: "[" + ", ".join(v) + "]")),
                  (1, nested))


def documents(base: dict) -> st.SearchStrategy[str]:
    """TOML text of ``base``: as it is, with 1-3 values replaced (or removed) or keys added, or garbage."""
    paths = _paths(base)
    where = weighted((8, st.sampled_from(paths)), (1, st.tuples(keys)),
                     (1, st.tuples(st.sampled_from(list(base)), keys)))
    edit = st.tuples(where, weighted((9, values), (1, st.none())))
    edited = st.lists(edit, min_size=1, max_size=3).map(lambda edits: render(_apply(base, edits)))
    garbage = st.one_of(st.text(max_size=200), st.just(""), st.just("[design]\n"),
                        st.binary(max_size=64).map(lambda b: b.decode("latin-1")))
    return weighted((2, st.just(render(base))), (7, edited), (1, garbage))  # unedited: the other file's case


def _apply(base: dict, edits) -> dict:
    doc = base
    for path, value in edits:
        doc = _edit(doc, path, value)
    return doc


def _write(path: Path, text: str) -> None:
    path.write_bytes(text.encode("utf-8", "surrogatepass"))


# ---- the fuzz tests -------------------------------------------------------------------------------
def _spec_case(scratch: Path, problem: str, run: str) -> None:
    d = _case_dir(scratch)
    _write(d / "problem.toml", problem)
    _write(d / "run.toml", run)
    start = time.monotonic()
    try:
        load_run(str(d / "run.toml"))
        refused = False
    except SpecError as exc:  # one line naming the file; nothing else may escape
        message = str(exc)
        assert "\n" not in message and ("run.toml" in message or "problem.toml" in message), message
        refused = True
    assert time.monotonic() - start < PER_CASE_SECONDS
    out = d / "out"
    if refused:  # only a refused spec goes to `run`: a valid one would start an optimisation
        argv = ["run", str(d / "run.toml"), "--out", str(out)]
        assert check_outcome(argv, run_cli(argv)) == 2
        assert not out.exists(), "a refused spec changed files on disk"
    else:
        argv = ["show", str(d / "run.toml")]
        check_outcome(argv, run_cli(argv))
    assert sorted(p.name for p in d.iterdir()) == ["problem.toml", "run.toml"]


def _design_case(scratch: Path, text: str) -> None:
    d = _case_dir(scratch)
    path = d / "design.toml"
    _write(path, text)
    try:
        SensorDesign.from_toml(path)
    except DesignError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc), str(exc)
    # --pulse is read after the design: the command refuses one or the other, never simulates
    argv = ["simulate", "--accel", "100", "--design", str(path), "--pulse", "no-such-pulse"]
    assert check_outcome(argv, run_cli(argv)) == 2


@FAST
@given(problem=documents(PROBLEM), run=documents(RUN))
def test_fuzzed_specs(scratch, problem, run):
    _spec_case(scratch, problem, run)


@FAST
@given(text=documents(DESIGN))
def test_fuzzed_design_files(scratch, text):
    _design_case(scratch, text)


# command-line values: each option from bad values and a few cheap good ones
BAD_TEXT = st.one_of(
    st.sampled_from(["", " ", "abc", "nan", "inf", "-inf", "-1", "0", "1e999", "1e-400", "1e9", "1.5.5", "0x10", "true",
                     "1.6MM", "2parsecs", "5GPa", "3ms", "-0", "+", "é", "\u202e1", "1\n2", "1\x00", "--", "-5"]),
    st.text(max_size=20),
    st.sampled_from(["1" * 100_000, "1" * 1000 + "!", "9" * 400, "." * 500]),
)


def option(name: str, good: list[str], *, bad: st.SearchStrategy[str] = BAD_TEXT,
           required: bool = False) -> st.SearchStrategy[list[str]]:
    """``[name, value]`` or nothing: mostly absent or a good value, sometimes a bad one (so that
    a fair share of the cases is all good and runs, and a bad value sits anywhere in the chain)."""
    present = weighted((6, st.sampled_from(good).map(lambda v: [name, v])), (2, bad.map(lambda v: [name, v])))
    return present if required else weighted((5, st.just([])), (8, present))


def choice(name: str, good: list[str]) -> st.SearchStrategy[list[str]]:
    return option(name, good, bad=st.sampled_from(["", "nope", "2DOF", "Full"]))


def set_option() -> st.SearchStrategy[list[str]]:
    good = ["Lf=1.6mm", "wl=3um", "youngs_modulus=169GPa", "ll=550um", "t=20um", "etch_bias=0.5um"]
    bad = st.one_of(BAD_TEXT, st.builds(lambda f, v: f"{f}={v}", st.sampled_from(
        ["Lf", "t", "ybar", "n_series", "etch_bias", "etch_mass", "density", "bogus", ""]), BAD_TEXT),
        st.sampled_from(["Lf=1.6MM", "t=1nm", "wl=500um", "ybar=1nm", "n_series=2.5", "Lf"]))
    return option("--set", good, bad=bad)


DESIGNS = ["design2", "table4.4", "design9", "/dev/null", "/nonexistent/d.toml", "tests/data/table4.4-units.toml",
           "tests", "", "-"]
PULSES = ["half-sine", "step:2ms", "triangle:8", "half-sine:0", "square", "half-sine:1e9s", "tests/data", "x.csv",
          "/dev/null", "half-sine:"]


def _command(name: str, parts: list[list[str]]) -> list[str]:
    return [name] + [a for p in parts for a in p]


simulate_argv = st.tuples(
    option("--accel", ["120", "80"], required=True),
    option("--mu", ["0.1", "0.3"]), option("--damping", ["0", "1e-6"]), option("--duration", ["5.9", "2ms"]),
    option("--pulse", PULSES[:3], bad=st.sampled_from(PULSES[3:])), option("--design", DESIGNS[:3],
                                                                           bad=st.sampled_from(DESIGNS[3:])),
    set_option(), set_option(), choice("--model", ["2dof", "1dof"]), choice("--criterion", ["first-stop"]),
    st.sampled_from([[], ["--json"], ["--trajectory", "--json"], ["--trajectory"]]),
).map(lambda parts: _command("simulate", list(parts)))
threshold_argv = st.tuples(
    weighted((3, st.just([])), (3, st.just(["--mu", "0.3"])),
             (2, st.lists(weighted((3, st.sampled_from(["0.3", "0.6", "0.30"])), (1, BAD_TEXT)), min_size=1,
                          max_size=3).map(lambda mus: ["--mu", *mus]))),
    option("--xtol", ["0.5", "1"]), option("--max-g", ["1000", "300"]), option("--guess", ["100"]),
    option("--duration", ["5.9"]), option("--pulse", PULSES[:2], bad=st.sampled_from(PULSES[3:])),
    option("--design", DESIGNS[:2], bad=st.sampled_from(DESIGNS[2:])), set_option(),
    choice("--method", ["margin"]), st.sampled_from([[], ["--json"]]),
).map(lambda parts: _command("threshold", list(parts)))
identify_argv = st.tuples(
    option("--sensor-frequency", ["294.8Hz", "1Hz", "50kHz"]), option("--q", ["11.2"]),
    option("--latch-frequency", ["18.79kHz", "300Hz"]), option("--latch-q", ["332"]),
    option("--latch-reference-frequency", ["30.97kHz"]), option("--youngs-modulus", ["160GPa", "1e12"]),
    option("--density", ["2330", "8000"]), option("--design", DESIGNS[:2], bad=st.sampled_from(DESIGNS[2:])),
    set_option(), st.sampled_from([[], ["--json"]]),
).map(lambda parts: _command("identify", list(parts)))
show_argv = st.one_of(BAD_TEXT, st.sampled_from(["no-such-run", "tests", "/dev/null", "runs/none.toml"])).map(
    lambda name: ["show", name])
argvs = st.one_of(simulate_argv, threshold_argv, identify_argv, show_argv)


@FAST
@given(argv=argvs)
def test_fuzzed_command_lines(scratch, argv):
    check_outcome(argv, run_cli(argv))


# ---- the long versions ----------------------------------------------------------------------------
@pytest.mark.slow  # 1000 random examples: the long version, in CI's slow tier (issue 20)
@LONG
@given(problem=documents(PROBLEM), run=documents(RUN))
def test_fuzzed_specs_long(scratch, problem, run):
    _spec_case(scratch, problem, run)


@pytest.mark.slow  # 1000 random examples: the long version, in CI's slow tier (issue 20)
@LONG
@given(text=documents(DESIGN))
def test_fuzzed_design_files_long(scratch, text):
    _design_case(scratch, text)


@pytest.mark.slow  # 1000 random examples: the long version, in CI's slow tier (issue 20)
@LONG
@given(argv=argvs)
def test_fuzzed_command_lines_long(scratch, argv):
    check_outcome(argv, run_cli(argv))

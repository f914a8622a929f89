"""latchopt.problem(name_or_path): the ready pymoo Problem of a problem spec, as the README shows it."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import latchopt
from latchopt.errors import SpecError
from latchopt.optimize import problem
from latchopt.optimize.evaluation import LatchProblem, constraint_vector, evaluate_design, objective_vector

ROOT = Path(__file__).parent.parent


def _readme_snippet() -> str:
    """The python block of the README's pymoo section, run as printed (so the README cannot drift)."""
    text = (ROOT / "README.md").read_text()
    section = re.search(r"^## pymoo[^\n]*\n(.*?)(?=^## )", text, re.S | re.M)
    assert section, "README.md has no '## pymoo' section"
    block = re.search(r"```python\n(.*?)```", section.group(1), re.S)
    assert block, "the README's pymoo section has no python block"
    return block.group(1)


def test_the_readme_pymoo_example_runs_and_its_result_is_evaluate_design():
    code = _readme_snippet()
    assert "minimize(problem(" in code and 'seed=1' in code
    ns: dict = {}
    exec(compile(code, "README.md (pymoo)", "exec"), ns)
    res = ns["res"]
    assert res.X is not None, "the README's DE run found no feasible design"
    spec = res.problem.spec
    assert len(res.problem.evaluator.memo) <= 12  # a tiny budget: the README says so
    rec = evaluate_design(spec, tuple(float(v) for v in res.X))
    np.testing.assert_array_equal(res.F, objective_vector(spec, rec))
    np.testing.assert_array_equal(res.G, constraint_vector(spec, rec))


def test_names_and_paths_give_the_same_problem():
    by_name = problem("footprint-friction")
    by_path = problem(ROOT / "problems" / "footprint-friction.toml")
    assert isinstance(by_name, LatchProblem)
    assert by_name.spec == by_path.spec
    assert (by_name.n_var, by_name.n_obj, by_name.n_ieq_constr) == (5, 2, 1)
    np.testing.assert_array_equal(by_name.xl, by_name.spec.lower)
    assert latchopt.problem is problem


@pytest.mark.parametrize("arg, message", [
    ("no-such-problem", r"^no problem named 'no-such-problem' \(.*problems/no-such-problem\.toml not found\); "
                        r"known problems: .*footprint-friction"),
    ("missing.toml", r"^'missing\.toml': problem spec not found$"),
    (str(ROOT / "README.md"), r"README\.md': is not a problem spec: its name must end in \.toml$"),
    (str(ROOT / "problems"), r"problems': is a directory, not a problem spec$"),
    ("problems/parametric", r"^'problems/parametric': problem spec not found$"),  # a path, not a name
    (str(ROOT / "runs" / "ga-friction.toml"), r"ga-friction\.toml: unknown key\(s\) algorithm"),
    ("", r"^a problem is named by"),
])
def test_an_unknown_name_or_a_bad_file_is_one_spec_error_line(arg, message):
    with pytest.raises(SpecError, match=message) as info:
        problem(arg)
    assert "\n" not in str(info.value)


def test_a_bad_file_says_what_the_command_line_says(tmp_path):
    bad = tmp_path / "mine.toml"
    bad.write_text((ROOT / "problems" / "parametric.toml").read_text().replace('Lf = ["1mm", "3mm"]',
                                                                               'Lf = ["1.9ms", "3mm"]'))
    with pytest.raises(SpecError, match=r"mine\.toml: variables\.Lf\[0\] = '1\.9ms' is a time"):
        problem(bad)


def test_the_factory_is_imported_only_when_asked_for():
    """``import latchopt`` and ``import latchopt.optimize`` stay light: the lazy names load on first use."""
    code = ("import sys, latchopt, latchopt.optimize\n"
            "assert 'latchopt.optimize.factory' not in sys.modules and 'pymoo' not in sys.modules\n"
            "latchopt.problem\n"
            "assert 'latchopt.optimize.factory' in sys.modules\n"
            "try:\n    latchopt.no_such_name\nexcept AttributeError:\n    pass\nelse:\n    raise SystemExit(1)\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=600)

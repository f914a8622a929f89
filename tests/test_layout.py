"""The package layout: every module imports alone, and imports only from its own or lower layers."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
PACKAGE = ROOT / "latchopt"

#: lowest first; a module may import from its own layer and the ones before it
LAYERS = [("errors", "paths", "units"), ("model",), ("fab",), ("actuators",), ("mask",), ("archive",), ("optimize",),
          ("die",), ("report",), ("cli",)]


def _modules() -> list[str]:
    out = []
    for p in sorted(PACKAGE.rglob("*.py")):
        parts = list(p.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out.append(".".join(parts))
    return out


MODULES = _modules()


#: the package root re-exports the model's public API, so it sits in the model's layer
ROOT_LAYER = 1


def _layer(module: str) -> int | None:
    """Layer index of a latchopt module (None for __main__, which only calls the CLI)."""
    parts = module.split(".")
    if len(parts) < 2:
        return ROOT_LAYER
    for i, names in enumerate(LAYERS):
        if parts[1] in names:
            return i
    return None


def _source(module: str) -> tuple[str, bool]:
    path = ROOT / Path(*module.split("."))
    path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
    return path.read_text(), path.name == "__init__.py"


def _imports(module: str, source: str | None = None, is_package: bool = False) -> set[str]:
    """Absolute names of the latchopt modules ``module`` imports (relative imports resolved)."""
    if source is None:
        source, is_package = _source(module)
    package = module if is_package else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [f"{target}.{a.name}" for a in node.names]
            found |= {n if n in MODULES else target for n in names}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
    return {m for m in found if m == "latchopt" or m.startswith("latchopt.")}


def test_every_module_is_in_a_layer():
    loose = [m for m in MODULES if _layer(m) is None and m != "latchopt.__main__"]
    assert not loose, f"modules outside the layers {LAYERS}: {loose}"


def _violations(module: str, source: str | None = None) -> set[str]:
    mine = _layer(module)
    imports = _imports(module, source)
    bad = {m for m in imports if m != module and (_layer(m) or 0) > mine}
    if mine <= ROOT_LAYER and module != "latchopt" and "latchopt" in imports:
        bad.add("latchopt")  # the root imports the model: a model module importing it is a cycle
    return bad


@pytest.mark.parametrize("module", [m for m in MODULES if _layer(m) is not None])
def test_no_module_imports_a_higher_layer(module):
    source = None
    if module == "latchopt":
        # the root's module __getattr__ imports the optimize layer on first use of latchopt.problem (the pymoo
        # factory), never at import (tests/test_pymoo_problem.py checks that): scan the root without it
        tree = ast.parse(_source(module)[0])
        tree.body = [n for n in tree.body if not (isinstance(n, ast.FunctionDef) and n.name == "__getattr__")]
        source = ast.unparse(tree)
    bad = _violations(module, source)
    assert not bad, f"{module} (layer {LAYERS[_layer(module)]}) imports higher layers: {sorted(bad)}"


def test_the_layer_check_can_fail():
    """The import scan sees relative imports, and an upward import is reported."""
    assert "latchopt.archive.rundir" in _imports("latchopt.report.summary")
    assert "latchopt.model.pulses" in _imports("latchopt.model.dynamics.field")
    assert "latchopt" in _imports("latchopt.optimize.runner")  # from .. import __version__
    assert _layer("latchopt.cli.runs") > _layer("latchopt.optimize.runner") > _layer("latchopt.model.threshold")
    assert not _violations("latchopt.cli.runs")
    assert _violations("latchopt.model.threshold", "from ..optimize.specs import RunSpec\n") == {
        "latchopt.optimize.specs"}
    assert _violations("latchopt.model.design", "from .. import __version__\n") == {"latchopt"}


def test_every_module_imports_on_its_own():
    """Each module first in an interpreter that has imported no latchopt module: an import cycle
    fails here whatever the import order. One fresh interpreter imports the package's third-party
    dependencies, then forks a child per module (a fresh interpreter per module cost ~1 min)."""
    import json

    each = r"""
import importlib, json, os, sys, traceback
modules, preload = json.loads(sys.argv[1]), json.loads(sys.argv[2])
for name in preload:  # third-party only (numpy, numba, pandas, ...): their import is most of the cost
    try:
        importlib.import_module(name)
    except Exception:  # a private submodule that only imports through its parent: the child loads it
        pass
assert not [m for m in sys.modules if m == "latchopt" or m.startswith("latchopt.")]
failures = {}
for m in modules:
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # this child has imported no latchopt module yet
        os.close(r)
        code = 0
        try:
            importlib.import_module(m)
        except BaseException:
            code = 1
            os.write(w, traceback.format_exc().strip().splitlines()[-1].encode())
        os._exit(code)
    os.close(w)
    with os.fdopen(r, "rb") as f:
        msg = f.read().decode()
    if os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]):
        failures[m] = msg or "died"
print(json.dumps(failures))
"""
    modules = [m for m in MODULES if m != "latchopt.__main__"]  # __main__ runs the CLI on import, by design
    # a fresh interpreter imports every module (and warms the numba cache): which third-party modules it loads
    probe = r"""
import contextlib, importlib, json, sys
for m in json.loads(sys.argv[1]):
    with contextlib.suppress(Exception):  # a module that fails is reported by the forked check below
        importlib.import_module(m)
skip = set(sys.stdlib_module_names) | {"latchopt", "__main__"}
third = {n for n, mod in list(sys.modules.items())
         if getattr(mod, "__spec__", None) and n.split(".")[0] not in skip and not n.startswith("_")}
print(json.dumps(sorted(third)))  # submodules too: scipy.optimize is most of scipy's cost
"""
    r = subprocess.run([sys.executable, "-c", probe, json.dumps(modules)], capture_output=True, text=True,
                       timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    preload = json.loads(r.stdout.strip().splitlines()[-1])
    missing = "latchopt.no_such_module"  # the check can fail: a module that does not import is reported
    r = subprocess.run([sys.executable, "-c", each, json.dumps([*modules, missing]), json.dumps(preload)],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    failures = json.loads(r.stdout.strip().splitlines()[-1])
    assert list(failures) == [missing] and "No module named" in failures[missing], failures
    del failures[missing]
    assert not failures, failures


def test_readme_layout_matches_the_tree():
    """The layout block of docs/layout.md (the README links it) names every package module, and only existing ones."""
    text = (ROOT / "docs" / "layout.md").read_text()
    block = re.search(r"^# Layout\n.*?```\n(.*?)```", text, re.S | re.M)
    assert block, "docs/layout.md has no '# Layout' page with a code block"
    named = set(re.findall(r"([a-z_]+\.py)", block.group(1)))
    files = {p.name for p in PACKAGE.rglob("*.py") if p.name not in ("__init__.py", "__main__.py")}
    assert named == files, (f"only in docs/layout.md: {sorted(named - files)}; "
                            f"only in the tree: {sorted(files - named)}")
    # __pycache__ holds numba's per-digest cache folders (model/compiled_cache.py): not package folders
    dirs = {p.name for p in PACKAGE.rglob("*") if p.is_dir() and "__pycache__" not in p.relative_to(PACKAGE).parts}
    for d in dirs:
        assert re.search(rf"\b{d}/", block.group(1)), f"docs/layout.md does not show the folder {d}/"

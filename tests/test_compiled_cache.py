"""numba's cache of latchopt's compiled code follows all of its sources (latchopt.model.compiled_cache)."""

import importlib
import json
import os
import re
import shutil
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest
from numba import njit

import latchopt
from latchopt.model import compiled_cache as C

PACKAGE_DIR = Path(latchopt.__file__).resolve().parent
KERNEL = "latchopt.model.dynamics.kernel"
#: the compiled modules of dynamics/ (driver, field, RODAS4 step; the 1DOF "full" event)
KERNEL_MODULES = (KERNEL, "latchopt.model.dynamics.field", "latchopt.model.dynamics.rodas",
                  "latchopt.model.dynamics.one_dof_full")


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _sources(root: Path = PACKAGE_DIR) -> list[Path]:
    return sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)


def _grep_file(name: str) -> Path | None:
    base = PACKAGE_DIR.joinpath(*name.split(".")[1:])
    for p in ([base / "__init__.py"] if name == "latchopt" else [base.with_suffix(".py"), base / "__init__.py"]):
        if p.is_file():
            return p
    return None


_FROM = re.compile(r"^[ \t]*from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([^\n]*)", re.M)


def _grep_imports(name: str) -> set[str]:
    """The latchopt modules a module imports, by a regular expression over its text: a second,
    independent reading of the imports (no ast, no importlib) to check the walk against."""
    path = _grep_file(name)
    assert path is not None, name
    text = path.read_text()
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for dots, mod, names in _FROM.findall(text):
        if dots:
            base = package[: len(package) - (len(dots) - 1)]
            target = ".".join(base + ([mod] if mod else []))
        else:
            target = mod
        if target.split(".")[0] != "latchopt":
            continue
        found.add(target)
        for n in names.strip("()").split(","):
            n = n.split("#")[0].split(" as ")[0].strip()
            if n and _grep_file(f"{target}.{n}") is not None:
                found.add(f"{target}.{n}")
    for names in _IMPORT.findall(text):
        for n in names.split("#")[0].split(","):
            mod, _, alias = n.strip().partition(" as ")
            parts = mod.strip().split(".")
            if parts[0] == "latchopt":
                found.update([mod.strip()] if alias else [".".join(parts[:i]) for i in range(1, len(parts) + 1)])
    found.discard(name)
    return found


def _grep_closure(name: str) -> set[str]:
    seen, todo = {name}, [name]
    while todo:
        for dep in _grep_imports(todo.pop()) - seen:
            seen.add(dep)
            todo.append(dep)
    return seen


def _compiled_modules() -> list[str]:
    decorated = re.compile(r"^[ \t]*@compiled(_inline)?\b", re.M)
    return [_module_name(p) for p in _sources() if decorated.search(p.read_text())]


def test_walk_from_the_kernel_finds_its_sources():
    deps = C.dependencies(KERNEL)
    files = {C.module_file(m) for m in deps}
    for rel in ("model/dynamics/kernel.py", "model/dynamics/field.py", "model/dynamics/rodas.py", "model/pulses.py",
                "model/compiled.py", "model/compiled_cache.py"):
        assert PACKAGE_DIR / rel in files, rel
    assert deps == _grep_closure(KERNEL)
    # the Python driver and the scipy references are not compiled into the kernel
    assert "latchopt.model.dynamics.simulate" not in deps
    assert "latchopt.model.dynamics.reference" not in deps


def test_every_compiled_module_is_walked_and_cached_by_digest():
    """Checked: the walk misses no import the grep sees, every module with @compiled got its
    digest when its functions were decorated, and their dispatchers use the locator."""
    modules = _compiled_modules()
    assert {"latchopt.model.compiled", "latchopt.model.pulses", *KERNEL_MODULES} <= set(modules)
    for name in modules:
        mod = importlib.import_module(name)
        missed = _grep_closure(name) - C.dependencies(name)
        assert not missed, f"the import walk from {name} misses {sorted(missed)}"
        dig = C.computed_digests().get(name)
        assert dig == C.digest(name), f"{name}: no digest computed when its functions were decorated"
        dispatchers = [v for v in vars(mod).values() if getattr(getattr(v, "py_func", None), "__module__", "") == name]
        assert dispatchers, name
        for d in dispatchers:
            locator = d._cache._impl.locator
            assert isinstance(locator, C.LatchoptCacheLocator), d
            assert locator.get_source_stamp() == dig
            assert os.path.basename(d.stats.cache_path) == f"numba-{dig[:16]}"


def test_direct_imports_match_a_grep_over_the_whole_package():
    for path in _sources():
        name = _module_name(path)
        assert C.direct_imports(name) == _grep_imports(name), name


def test_other_packages_keep_numbas_locators():
    @njit(cache=True)
    def f(x):  # pragma: no cover - never compiled
        return x

    assert not isinstance(f._cache._impl.locator, C.LatchoptCacheLocator)
    assert C.LatchoptCacheLocator.from_function(f.py_func, __file__) is None


def test_a_latchopt_global_the_walk_did_not_find_is_refused():
    from latchopt.model import threshold

    fn = types.FunctionType(compile("def g(): pass", "x", "exec").co_consts[0], {"threshold": threshold})
    with pytest.raises(C.DependencyError, match="latchopt.model.threshold"):
        C._check_globals(fn, "latchopt.model.compiled", C.dependencies("latchopt.model.compiled"))


# ---- the key test: edit pulses.py in a copy of the package, the kernel's result follows ----

_SCRIPT = r"""
import json, sys
import numpy as np
import latchopt
from latchopt import SensorDesign, Tolerances, half_sine
from latchopt.model import compiled_cache
from latchopt.model.dynamics import field as F
from latchopt.model.dynamics import kernel as K
from latchopt.model.dynamics.simulate import parameter_vector
from latchopt.model.pulses import G, PULSE_HALF_SINE

design = SensorDesign.named("design2")
if sys.argv[1] == "rhs":  # the kernel's field, which calls pulses.pulse_shape: compiles in seconds
    p = parameter_vector(design.lumped(), 100 * G, 0.3, half_sine(), "2dof", Tolerances(), 0.0, None, "first-stop")
    out = np.zeros(4)
    F.rhs(1e-3, np.array([0.0, 0.1, 0.0, 0.0]), 0, 0, 0, 0, p, (PULSE_HALF_SINE, 5.9e-3, np.zeros(1), np.zeros(1)), out)
    result, fn = out.tolist(), F.rhs
else:  # a whole simulation: compiles the kernel driver, ~1 min
    r = latchopt.simulate(design, 60.0, 0.3, criterion="first-stop")
    result, fn = [r.outcome, r.end_time, r.max_travel, r.steps], K.simulate_event
from latchopt.model.dynamics import rodas as R
copies = {f"{m.__name__}.{n}": len(d.signatures) for m in (K, F, R) for n, d in vars(m).items()
          if getattr(getattr(d, "py_func", None), "__module__", "") == m.__name__}
print(json.dumps({"copies": copies, "package": latchopt.__file__, "result": result, "cache_path": fn.stats.cache_path,
                  "digest": compiled_cache.digest(fn.py_func.__module__),
                  "kernel_digests": [compiled_cache.digest(m) for m in sys.argv[2:]],
                  "hits": sum(fn.stats.cache_hits.values()), "misses": sum(fn.stats.cache_misses.values())}))
"""

_HALF_SINE = "return math.sin(w * t), w * math.cos(w * t)"
_DOUBLED = "return 2.0 * math.sin(w * t), 2.0 * w * math.cos(w * t)"


def _run(tmp: Path, what: str) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=str(tmp), XDG_CACHE_HOME=str(tmp / "user-cache"))
    p = subprocess.run([sys.executable, str(tmp / "run.py"), what, *KERNEL_MODULES], cwd=tmp, env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert Path(out["package"]).resolve() == (tmp / "latchopt" / "__init__.py").resolve()
    return out


# This test fails with plain ``cache=True`` (numba's own locators): checked by commenting out
# the ``compiled_cache.install()`` call in latchopt/model/compiled.py. The run after the edit
# of pulses.py then loads the kernel's machine code cached by the first run (a cache hit, the
# kernel's own file being unchanged) and fails at ``edited["result"] != first["result"]``
# with the old, single-amplitude result.
@pytest.mark.parametrize("what", ["rhs", pytest.param("simulate", marks=pytest.mark.slow)])
def test_editing_pulses_recompiles_the_unchanged_kernel(tmp_path, what):
    shutil.copytree(PACKAGE_DIR, tmp_path / "latchopt", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    (tmp_path / "run.py").write_text(_SCRIPT)
    pulses = tmp_path / "latchopt" / "model" / "pulses.py"
    kernel = tmp_path / "latchopt" / "model" / "dynamics" / "kernel.py"
    kernel_files = [kernel.with_name(m.rpartition(".")[2] + ".py") for m in KERNEL_MODULES]
    kernel_bytes = [f.read_bytes() for f in kernel_files]
    pycache = kernel.parent / "__pycache__"

    t0 = time.perf_counter()
    first = _run(tmp_path, what)
    assert first["misses"] > 0 and first["hits"] == 0  # compiled

    again = _run(tmp_path, what)
    assert again["hits"] > 0 and again["misses"] == 0  # loaded from the per-digest cache
    assert again["result"] == first["result"] and again["cache_path"] == first["cache_path"]

    text = pulses.read_text()
    assert text.count(_HALF_SINE) == 1, "the half-sine line of pulse_shape moved: update this test"
    pulses.write_text(text.replace(_HALF_SINE, _DOUBLED))
    edited = _run(tmp_path, what)
    print(f"{what}: three fresh interpreters in {time.perf_counter() - t0:.1f} s")

    assert [f.read_bytes() for f in kernel_files] == kernel_bytes
    assert edited["result"] != first["result"]  # (the stale machine code would give the old one)
    if what == "rhs":  # mass acceleration at y = 0, no contact: the pulse alone, now doubled
        assert edited["result"][1] == pytest.approx(2 * first["result"][1], rel=1e-12)
    assert edited["misses"] > 0 and edited["hits"] == 0  # recompiled
    if what == "simulate":
        # One machine-code copy per function. A constant argument at a call site (0, True)
        # is a literal type to numba, and type inference compiles a copy of the callee for it
        # before the loop's variables widen to int64: such copies of locate, rodas_step, rhs,
        # jacobian and _record were 44 of the kernel's 78 s cold compile. lu_solve4 is
        # compiled once per RODAS stage (its constant stage index, 0.4 s each), left so.
        extra = {name: n for name, n in edited["copies"].items() if n > 1 and not name.endswith(".lu_solve4")}
        assert not extra, f"compiled more than once: {extra}"

    # where: one directory per digest, the cache files in it
    assert edited["digest"] != first["digest"]
    cache_dir = Path(first["cache_path"])
    assert cache_dir == pycache / f"numba-{first['digest'][:16]}"
    fn = "field.rhs" if what == "rhs" else "kernel.simulate_event"
    assert list(cache_dir.glob(f"{fn}-*.nbi")) and list(cache_dir.glob(f"{fn}-*.nbc"))
    assert Path(edited["cache_path"]) == pycache / f"numba-{edited['digest'][:16]}"
    # every module of the kernel got a new digest (each imports pulses, through the field),
    # and a directory per digest (made when its functions are decorated)
    assert not set(first["kernel_digests"]) & set(edited["kernel_digests"])
    digests = sorted(p.name for p in pycache.glob("numba-*"))
    assert digests == sorted({f"numba-{d[:16]}" for d in first["kernel_digests"] + edited["kernel_digests"]})


# ---- the key follows every file of the kernel, not only the one its driver is in ----

def test_editing_any_kernel_source_changes_the_kernels_digest(tmp_path, monkeypatch):
    """The driver's digest (its cache key) changes with an edit of any file compiled into it:
    its own, the field, the RODAS4 step, the pulses, the numba conventions. Checked to fail when
    the import walk misses ``field`` and ``rodas`` (``direct_imports`` made to skip them)."""
    shutil.copytree(PACKAGE_DIR, tmp_path / "latchopt", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))

    def fresh_digest() -> str:
        for cached in (C.module_file, C.direct_imports, C.dependencies):
            cached.cache_clear()
        monkeypatch.setattr(C, "_DIGESTS", {})
        return C.digest(KERNEL)

    monkeypatch.setattr(C, "_ROOT", tmp_path / "latchopt")
    try:
        seen = {fresh_digest()}
        files = sorted(C.module_file(m) for m in C.dependencies(KERNEL))
        assert {f.name for f in files} >= {"kernel.py", "field.py", "rodas.py", "pulses.py", "compiled.py",
                                           "compiled_cache.py"}
        for f in files:
            assert tmp_path in f.parents
            data = f.read_bytes()
            f.write_bytes(data + b"\n# an edit\n")
            seen.add(fresh_digest())
            f.write_bytes(data)
        assert len(seen) == len(files) + 1  # one digest per edited file, and none repeats
        assert fresh_digest() in seen
    finally:
        monkeypatch.undo()
        for cached in (C.module_file, C.direct_imports, C.dependencies):
            cached.cache_clear()

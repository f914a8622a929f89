"""numba's on-disk cache for latchopt's compiled functions, keyed on all of their sources.

Why. ``njit(cache=True)`` stores a function's machine code in an index file whose freshness
stamp is taken from the function's OWN source file only (numba 0.68:
``_SourceFileBackedLocatorMixin.get_source_stamp``, a sha256 of that one file; older numba
used its mtime and size), and whose index key adds the function's own bytecode. Compiled
functions it calls from other files are compiled into the caller's machine code but tracked
by neither. So when ``pulses.py`` changes, the kernel in ``dynamics/kernel.py`` (unchanged)
loads its stale machine code, with the old ``pulse_shape`` linked in, and silently computes
the old physics. Inlined helpers (``compiled_inline``) and compile-time constants read from
other modules go stale the same way.

What. :class:`LatchoptCacheLocator` replaces numba's locator for functions defined in
modules of the ``latchopt`` package (other packages' numba functions keep numba's
locators). Its source stamp and its cache directory are a sha256 over the bytes of every
source file the function's module depends on inside ``latchopt``, found by an import walk
(:func:`dependencies`): each module's AST is parsed (nothing is imported) and its
``import`` / ``from ... import`` statements of ``latchopt`` modules, absolute and relative,
at any depth of the file (function bodies too), are followed transitively. Any edit of any
of those files gives a new digest, so a new, empty cache directory: the stale machine code
is never even looked at.

The walk is checked: a ``latchopt`` import that names no source file raises
:class:`DependencyError`, and so does a compiled function whose module globals hold a
``latchopt`` object (module, function, class, compiled function) from a module the walk did
not find (an import the AST does not show, e.g. ``importlib``): either would otherwise be a
dependency the digest misses.

Where, in numba's order (``CacheImpl._locator_classes``: ``UserProvidedCacheLocator``,
``InTreeCacheLocator``, ``UserWideCacheLocator``), the first directory that can be created
and written:

1. ``$NUMBA_CACHE_DIR/latchopt/<digest[:16]>/<dir>_<sha1 of dir>/``, if numba's cache dir is set;
2. ``<dir of the source>/__pycache__/numba-<digest[:16]>/``;
3. ``<user cache dir>/latchopt/numba/<digest[:16]>/<dir>_<sha1 of dir>/``, the user cache
   dir being numba's choice for its own (``$XDG_CACHE_HOME`` or ``~/.cache`` on Linux).

Old digest directories are never read again; nothing removes them (delete by hand).

The digest is computed once per module and process (the machine code of a process is
compiled from the sources it imported; numba fixes the stamp when the function is
decorated). ``install()`` must run before any latchopt function is decorated with
``cache=True``: numba picks the locator at decoration time. ``latchopt.model.compiled``
calls it on import, before it builds its decorators. Setting
``NUMBA_CACHE_LOCATOR_CLASSES`` replaces numba's list, and then this locator, unless listed
there (``latchopt.model.compiled_cache.LatchoptCacheLocator``); ``install()`` warns then.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import os
import types
import warnings
from pathlib import Path
from typing import Any

from numba.core import config
from numba.core.caching import CacheImpl, _CacheLocator, _SourceFileBackedLocatorMixin
from numba.misc.appdirs import AppDirs

__all__ = ["PACKAGE", "DependencyError", "LatchoptCacheLocator", "dependencies", "digest", "computed_digests",
           "module_file", "install"]

#: the package whose compiled functions this locator serves
PACKAGE = "latchopt"
#: its directory (this file is latchopt/model/compiled_cache.py)
_ROOT = Path(__file__).resolve().parent.parent
#: characters of the digest in a directory name
_DIR_DIGEST = 16


class DependencyError(RuntimeError):
    """The import walk cannot account for a dependency of a compiled module."""


def _inside(name: str) -> bool:
    return name == PACKAGE or name.startswith(PACKAGE + ".")


@functools.lru_cache(maxsize=None)
def module_file(name: str) -> Path | None:
    """Source file of the latchopt module ``name`` (a package: its ``__init__.py``), or None."""
    if not _inside(name):
        return None
    base = _ROOT.joinpath(*name.split(".")[1:])
    candidates = [base / "__init__.py"] if name == PACKAGE else [base.with_suffix(".py"), base / "__init__.py"]
    for path in candidates:
        if path.is_file():
            return path
    return None


def _is_package(name: str) -> bool:
    path = module_file(name)
    return path is not None and path.name == "__init__.py"


def _resolve(name: str) -> Path:
    path = module_file(name)
    if path is None:
        raise DependencyError(f"{name!r} is imported inside {PACKAGE} but has no source file under {_ROOT}")
    return path


@functools.lru_cache(maxsize=None)
def direct_imports(name: str) -> frozenset[str]:
    """The latchopt modules the source of module ``name`` imports, anywhere in the file.

    ``import a.b.c`` binds ``a`` and reaches c through a and b: all three (with ``as``, only
    a.b.c). ``from m import x``: m, and m.x if that is a module.
    """
    path = _resolve(name)
    tree = ast.parse(path.read_bytes(), filename=str(path))
    package = name if _is_package(name) else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if not _inside(alias.name):
                    continue
                parts = alias.name.split(".")
                if alias.asname:
                    found.add(alias.name)
                else:
                    found.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
        elif isinstance(node, ast.ImportFrom):
            target = node.module or ""
            if node.level:
                try:
                    target = importlib.util.resolve_name("." * node.level + target, package)
                except (ImportError, ValueError) as e:
                    raise DependencyError(f"{path}:{node.lineno}: {e}") from e
            if not _inside(target):
                continue
            found.add(target)
            for alias in node.names:
                if alias.name != "*" and module_file(f"{target}.{alias.name}") is not None:
                    found.add(f"{target}.{alias.name}")
    for dep in found:
        _resolve(dep)  # checked: every latchopt import names a source file
    found.discard(name)
    return frozenset(found)


@functools.lru_cache(maxsize=None)
def dependencies(name: str) -> frozenset[str]:
    """Module ``name`` and every latchopt module it imports, transitively."""
    _resolve(name)
    seen = {name}
    todo = [name]
    while todo:
        for dep in direct_imports(todo.pop()):
            if dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return frozenset(seen)


_DIGESTS: dict[str, str] = {}


def digest(name: str) -> str:
    """sha256 (hex) over the names and bytes of the source files of ``dependencies(name)``.

    Memoised per module for the life of the process (see the module docstring).
    """
    if name not in _DIGESTS:
        h = hashlib.sha256()
        for dep in sorted(dependencies(name)):
            data = _resolve(dep).read_bytes()
            h.update(dep.encode() + b"\0" + len(data).to_bytes(8, "little"))
            h.update(data)
        _DIGESTS[name] = h.hexdigest()
    return _DIGESTS[name]


def computed_digests() -> dict[str, str]:
    """module -> digest for every module whose digest this process computed so far."""
    return dict(_DIGESTS)


def _defining_module(value: Any) -> str | None:
    if isinstance(value, types.ModuleType):
        return value.__name__
    py_func = getattr(value, "py_func", None)  # a numba dispatcher
    if isinstance(py_func, types.FunctionType):
        return py_func.__module__
    if isinstance(value, (types.FunctionType, type)):
        return value.__module__
    return None


def _check_globals(py_func: types.FunctionType, module: str, deps: frozenset[str]) -> None:
    """Refuse a latchopt object in the function's globals from a module the walk missed."""
    for key, value in list(py_func.__globals__.items()):
        owner = _defining_module(value)
        if owner is not None and _inside(owner) and owner not in deps:
            raise DependencyError(f"{module}.{key} comes from {owner}, which the import walk from {module} did not "
                                  "find: its compiled code would not be recompiled when that file changes")


def _cache_dirs(py_file: str, dig: str) -> list[str]:
    """Candidate cache directories in numba's order (see the module docstring)."""
    short = dig[:_DIR_DIGEST]
    subpath = _CacheLocator.get_suitable_cache_subpath(py_file)
    dirs = []
    user_provided = getattr(config, "CACHE_DIR", "")  # NUMBA_CACHE_DIR (set at runtime: no static attribute)
    if user_provided:
        dirs.append(os.path.join(user_provided, PACKAGE, short, subpath))
    dirs.append(os.path.join(os.path.dirname(os.path.abspath(py_file)), "__pycache__", f"numba-{short}"))
    user = AppDirs(appname=PACKAGE, appauthor=False).user_cache_dir
    dirs.append(os.path.join(user, "numba", short, subpath))
    return dirs


class LatchoptCacheLocator(_SourceFileBackedLocatorMixin, _CacheLocator):
    """numba cache locator for latchopt's compiled functions, keyed on their sources' digest.

    The stamp numba compares with the index file is the full digest; the directory carries
    its first 16 hex digits. The disambiguator (the function's first line number) is
    numba's, from ``_SourceFileBackedLocatorMixin``.
    """

    def __init__(self, py_func: types.FunctionType, py_file: str, cache_path: str, source_digest: str):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = cache_path
        self._digest = source_digest

    def get_cache_path(self) -> str:
        return self._cache_path

    def get_source_stamp(self) -> str:
        return self._digest

    @classmethod
    def from_function(cls, py_func: types.FunctionType, py_file: str) -> LatchoptCacheLocator | None:
        """The locator for a function of a latchopt module; None (numba's locators) otherwise."""
        module = getattr(py_func, "__module__", None) or ""
        path = module_file(module)
        if path is None or not os.path.exists(py_file) or not os.path.samefile(path, py_file):
            return None
        dig = digest(module)
        _check_globals(py_func, module, dependencies(module))
        for cache_path in _cache_dirs(py_file, dig):
            self = cls(py_func, py_file, cache_path, dig)
            try:
                self.ensure_cache_path()
            except OSError:
                continue  # not writable: the next candidate, as numba does
            return self
        return None


def install() -> None:
    """Put :class:`LatchoptCacheLocator` first in numba's locator list (idempotent)."""
    classes: list[Any] = CacheImpl._locator_classes  # shared by numba's CacheImpl subclasses
    if LatchoptCacheLocator not in classes:
        classes.insert(0, LatchoptCacheLocator)
    override = getattr(config, "CACHE_LOCATOR_CLASSES", "")
    if override and "LatchoptCacheLocator" not in override:
        warnings.warn("NUMBA_CACHE_LOCATOR_CLASSES replaces latchopt's cache locator: cached kernels will not be "
                      "recompiled when a file they call into changes", RuntimeWarning, stacklevel=2)

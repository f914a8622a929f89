"""Declarative specs: ``problems/*.toml`` (what is evaluated) and ``runs/*.toml`` (how, how long).

Every key is checked before any simulation: unknown keys, reversed bounds, unknown
algorithms or a missing problem fail with a message naming the file, the key and the fix.
Units: variable bounds are SI in the file unless a unit string is given ("2mm", "20um").
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..errors import DesignError, SpecError
from ..model.design import DESIGN_VARIABLES, TABLE_4_3_BOUNDS, SensorDesign
from ..model.dynamics.simulate import MAX_FRICTION
from ..units import parse_quantity
from .algorithms import ALGORITHMS
from .objectives import OBJECTIVES

__all__ = ["SpecError", "ProblemSpec", "RunSpec", "load_problem", "load_run", "project_root", "find_run_spec"]

#: the repository holding this package (problems/ and runs/ live beside latchopt/)
_REPO = Path(__file__).resolve().parents[2]


def project_root() -> Path:
    """Directory holding ``problems/`` and ``runs/``: the current one if it has them, else the repo."""
    here = Path.cwd()
    if (here / "problems").is_dir() and (here / "runs").is_dir():
        return here
    return _REPO


def _value(where: str, key: str, v: Any) -> float:
    try:
        x = parse_quantity(v) if isinstance(v, str) else float(v)
    except (TypeError, ValueError) as exc:
        raise SpecError(f"{where}: {key}: {exc}") from None
    if not math.isfinite(x):
        raise SpecError(f"{where}: {key} must be finite")
    return x


def _check_keys(where: str, table: dict, allowed: set[str]) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise SpecError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")


@dataclass(frozen=True)
class ProblemSpec:
    """What is evaluated: variables and bounds (SI), fixed design, pulse, friction, objectives."""

    name: str
    variables: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    base: dict = field(default_factory=dict)  # fixed design fields (SI)
    pulse_duration: float = 5.9e-3
    mu: tuple[float, ...] = (0.3, 0.6)
    objectives: tuple[str, ...] = ("friction_sensitivity",)
    target_g: float = 100.0
    window_g: float = 3.0  # |T(mu[0]) - target| <= window (Eq 4.33); 0 = unconstrained
    max_g: float = 1000.0
    xtol_g: float = 0.01
    description: str = ""

    def base_design(self) -> SensorDesign:
        return SensorDesign.from_dict(self.base)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class RunSpec:
    """How a problem is searched: algorithm, its settings, termination, seed, n_jobs."""

    name: str
    problem: ProblemSpec
    algorithm: str
    pop_size: int = 100
    generations: int = 10
    seed: int = 1
    n_jobs: int = 2
    backend: str = "loky"
    scheduler: str | None = None
    elitism: int = 2
    local_maxiter: int = 50
    local_start: str | None = None  # named design for the gradient stage (gradient-only runs)
    fd_step: float = 1e-3  # finite-difference step in bound-normalised units
    local_xtol_g: float = 0.002
    hv_ref: tuple[float, ...] = ()  # hypervolume reference point in objective space
    description: str = ""
    sweep: tuple = ()  # ((variable, (values...)), ...) for algorithm "sweep"

    def to_dict(self) -> dict:
        d = asdict(self)
        d["problem"] = self.problem.to_dict()
        return d

    def fingerprint(self) -> str:
        """Hash of everything that determines the results (not generations, n_jobs, backend)."""
        d = self.to_dict()
        for k in ("generations", "n_jobs", "backend", "scheduler", "description", "name", "local_maxiter"):
            d.pop(k, None)
        if not d.get("sweep"):
            d.pop("sweep", None)  # keeps fingerprints of non-sweep archives as they were
        d["problem"].pop("description", None)
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


_PROBLEM_KEYS = {"name", "description", "variables", "fixed", "pulse", "friction", "objectives", "constraint",
                 "search"}


def load_problem(path: str | Path) -> ProblemSpec:
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise SpecError(f"{where}: problem spec not found")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{where}: not valid TOML ({exc})") from None
    _check_keys(where, data, _PROBLEM_KEYS)
    variables = data.get("variables")
    if not isinstance(variables, dict) or not variables:
        raise SpecError(f"{where}: [variables] must list at least one design variable with bounds")
    names, lower, upper = [], [], []
    for key, bounds in variables.items():
        if key not in DESIGN_VARIABLES:
            raise SpecError(f"{where}: variables.{key} is not a design variable; "
                            f"use one of {', '.join(DESIGN_VARIABLES)}")
        if isinstance(bounds, str) and bounds == "table4.3":
            lo, hi = TABLE_4_3_BOUNDS[key]
        elif isinstance(bounds, list) and len(bounds) == 2:
            lo, hi = (_value(where, f"variables.{key}", b) for b in bounds)
        else:
            raise SpecError(f"{where}: variables.{key} must be [lower, upper] or \"table4.3\"")
        if not 0 < lo < hi:
            raise SpecError(f"{where}: variables.{key} bounds must satisfy 0 < lower < upper (got {lo:g}, {hi:g})")
        names.append(key)
        lower.append(lo)
        upper.append(hi)
    fixed = data.get("fixed", {})
    if not isinstance(fixed, dict):
        raise SpecError(f"{where}: [fixed] must be a table of design fields")
    base_name = fixed.get("base", "design2")
    try:
        base = SensorDesign.named(base_name).to_dict()
        for k, v in fixed.items():
            if k == "base":
                continue
            if k not in base:
                raise SpecError(f"{where}: fixed.{k} is not a design field")
            base[k] = _value(where, f"fixed.{k}", v)
        SensorDesign.from_dict(base)
    except DesignError as exc:
        raise SpecError(f"{where}: [fixed]: {exc}") from None
    pulse = data.get("pulse", {})
    _check_keys(f"{where} [pulse]", pulse, {"kind", "duration"})
    if pulse.get("kind", "half-sine") != "half-sine":
        raise SpecError(f"{where}: pulse.kind: only \"half-sine\" is supported in problem specs")
    duration = _value(where, "pulse.duration", pulse.get("duration", 5.9e-3))
    if duration <= 0:
        raise SpecError(f"{where}: pulse.duration must be positive")
    friction = data.get("friction", {})
    _check_keys(f"{where} [friction]", friction, {"mu"})
    mu = tuple(float(m) for m in friction.get("mu", [0.3, 0.6]))
    if not mu or any(not (0 <= m <= MAX_FRICTION) for m in mu):
        raise SpecError(f"{where}: friction.mu must be a non-empty list of coefficients in [0, {MAX_FRICTION:g}]")
    objectives = tuple(data.get("objectives", ["friction_sensitivity"]))
    for o in objectives:
        if o not in OBJECTIVES:
            raise SpecError(f"{where}: objectives: unknown objective {o!r}; choose from {', '.join(OBJECTIVES)}")
    if "friction_sensitivity" in objectives and len(mu) < 2:
        raise SpecError(f"{where}: friction_sensitivity needs two friction coefficients in friction.mu")
    constraint = data.get("constraint", {})
    _check_keys(f"{where} [constraint]", constraint, {"target_g", "window_g"})
    search = data.get("search", {})
    _check_keys(f"{where} [search]", search, {"max_g", "xtol_g"})
    spec = ProblemSpec(
        name=data.get("name", path.stem), variables=tuple(names), lower=tuple(lower), upper=tuple(upper),
        base=base, pulse_duration=duration, mu=mu, objectives=objectives,
        target_g=float(constraint.get("target_g", 100.0)), window_g=float(constraint.get("window_g", 3.0)),
        max_g=float(search.get("max_g", 1000.0)), xtol_g=float(search.get("xtol_g", 0.01)),
        description=data.get("description", ""),
    )
    if spec.window_g < 0 or spec.target_g <= 0 or spec.max_g <= spec.target_g or spec.xtol_g <= 0:
        raise SpecError(f"{where}: need target_g > 0, window_g >= 0, max_g > target_g and xtol_g > 0")
    return spec


_RUN_KEYS = {"name", "description", "problem", "algorithm", "termination", "seed", "n_jobs", "backend",
             "scheduler", "hypervolume", "local", "sweep"}


def find_run_spec(name_or_path: str, root: Path | None = None) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml":
        if not p.is_file():
            raise SpecError(f"{p}: run spec not found")
        return p
    root = root or project_root()
    candidate = root / "runs" / f"{name_or_path}.toml"
    if not candidate.is_file():
        known = sorted(q.stem for q in (root / "runs").glob("*.toml"))
        raise SpecError(f"no run named {name_or_path!r} ({candidate} not found); known runs: {', '.join(known)}")
    return candidate


def load_run(name_or_path: str, root: Path | None = None) -> RunSpec:
    path = find_run_spec(name_or_path, root)
    where = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{where}: not valid TOML ({exc})") from None
    _check_keys(where, data, _RUN_KEYS)
    if "problem" not in data:
        raise SpecError(f"{where}: missing key 'problem' (name of a problems/*.toml file)")
    prob_path = Path(data["problem"])
    if prob_path.suffix != ".toml":
        name = f"{data['problem']}.toml"
        candidates = [path.parent.parent / "problems" / name, path.parent / name,
                      (root or project_root()) / "problems" / name]
    else:
        candidates = [prob_path if prob_path.is_absolute() else path.parent / prob_path]
    found = [c for c in candidates if c.is_file()]
    if not found:
        raise SpecError(f"{where}: problem: {data['problem']!r} not found (looked for "
                        f"{', '.join(str(c) for c in candidates)})")
    prob_path = found[0]
    problem = load_problem(prob_path)
    alg = data.get("algorithm", {})
    if not isinstance(alg, dict) or "name" not in alg:
        raise SpecError(f"{where}: [algorithm] needs name = one of {', '.join(ALGORITHMS)}")
    _check_keys(f"{where} [algorithm]", alg, {"name", "pop_size", "elitism"})
    if alg["name"] not in ALGORITHMS:
        raise SpecError(f"{where}: algorithm.name: unknown algorithm {alg['name']!r}; "
                        f"choose from {', '.join(ALGORITHMS)}")
    term = data.get("termination", {})
    _check_keys(f"{where} [termination]", term, {"generations"})
    local = data.get("local", {})
    _check_keys(f"{where} [local]", local, {"maxiter", "start", "fd_step", "xtol_g"})
    hv = data.get("hypervolume", {})
    _check_keys(f"{where} [hypervolume]", hv, {"ref"})
    n_obj = len(problem.objectives)
    hv_ref = tuple(float(v) for v in hv.get("ref", []))
    if hv_ref and len(hv_ref) != n_obj:
        raise SpecError(f"{where}: hypervolume.ref needs {n_obj} values (one per objective)")
    algorithm = ALGORITHMS[alg["name"]]
    if not algorithm.accepts(n_obj):
        need = "a single-objective problem" if algorithm.objectives == "single" else "two or more objectives"
        raise SpecError(f"{where}: {algorithm.name} needs {need} ({problem.name} has {n_obj})")
    sweep = []
    for key, val in data.get("sweep", {}).items():
        if key not in problem.variables:
            raise SpecError(f"{where}: sweep.{key} must be one of the problem's variables "
                            f"({', '.join(problem.variables)})")
        if isinstance(val, dict):
            _check_keys(f"{where} [sweep.{key}]", val, {"start", "stop", "num"})
            import numpy as np

            lo, hi = (_value(where, f"sweep.{key}.{b}", val[b]) for b in ("start", "stop"))
            values = tuple(float(v) for v in np.linspace(lo, hi, int(val.get("num", 11))))
        elif isinstance(val, list) and val:
            values = tuple(_value(where, f"sweep.{key}", v) for v in val)
        else:
            raise SpecError(f"{where}: sweep.{key} must be a list of values or {{start, stop, num}}")
        if any(v <= 0 for v in values):
            raise SpecError(f"{where}: sweep.{key} values must be positive")
        sweep.append((key, values))
    if alg["name"] == "sweep" and not 1 <= len(sweep) <= 2:
        raise SpecError(f"{where}: a sweep run needs a [sweep] table with one or two variables")
    if alg["name"] != "sweep" and sweep:
        raise SpecError(f"{where}: [sweep] is only for algorithm.name = \"sweep\"")
    start = local.get("start")
    if start is not None:
        try:
            SensorDesign.named(start)
        except DesignError as exc:
            raise SpecError(f"{where}: local.start: {exc}") from None
    if alg["name"] == "gradient" and start is None:
        raise SpecError(f"{where}: a gradient run needs local.start (a named design)")
    spec = RunSpec(
        name=data.get("name", path.stem), problem=problem, algorithm=alg["name"],
        pop_size=int(alg.get("pop_size", 100)), generations=int(term.get("generations", 10)),
        seed=int(data.get("seed", 1)), n_jobs=int(data.get("n_jobs", 2)), backend=data.get("backend", "loky"),
        scheduler=data.get("scheduler"), elitism=int(alg.get("elitism", 2)),
        local_maxiter=int(local.get("maxiter", 50)), local_start=start,
        fd_step=float(local.get("fd_step", 1e-3)), local_xtol_g=float(local.get("xtol_g", 0.002)),
        hv_ref=hv_ref, description=data.get("description", ""), sweep=tuple(sweep),
    )
    if spec.pop_size < 2 or spec.generations < 0 or spec.n_jobs < 1:
        raise SpecError(f"{where}: need pop_size >= 2, generations >= 0 and n_jobs >= 1")
    if spec.backend not in ("loky", "dask", "sequential"):
        raise SpecError(f"{where}: backend must be loky, dask or sequential")
    return spec

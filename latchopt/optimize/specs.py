"""Declarative specs: ``problems/*.toml`` (what is evaluated) and ``runs/*.toml`` (how, how long).

Every key is checked before any simulation, and every failure is one line naming the file,
the key and the value: unknown keys, values of the wrong type (a string for a count, a bool
for a number), NaN and infinities, non-integral counts, units of the wrong dimension,
reversed bounds, a search box holding impossible designs, unknown algorithms or a missing
problem. Sizes are bounded (population, generations, sweep grid, jobs) so that a typo cannot
ask for gigabytes. Units: lengths and times are SI in the file unless a unit string is given
("2mm", "20um", "5.9ms"); the parsing and the number checks are :mod:`latchopt.units`'.

Every key is declared once, in :mod:`.spec_keys` (type, dimension, default, bounds or choices,
help): the simple keys are read and checked through their declarations, the dataclass defaults
are theirs, and docs/specs.md is rendered from them. The checks across keys are code here.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import DesignError, InputError, SpecError
from ..fab.robust import WaferScatter
from ..model.design import DESIGN_VARIABLES, FIELD_DIMENSIONS, TABLE_4_3_BOUNDS, SensorDesign, check_field
from ..model.pulses import MAX_PULSE_DURATION, PULSE_SHAPES, Pulse, read_pulse_csv, sampled
from ..model.threshold import MIN_RELATIVE_XTOL
from ..paths import project_root, spec_roots
from ..units import check_address, check_number, one_line, read_toml, show, show_key, show_path
from .algorithms import ALGORITHMS
from .objectives import OBJECTIVES, WINDOW, duration_threshold_column
from .spec_keys import (
    ALWAYS,
    BACKENDS,
    MAX_FRICTION_VALUES,
    MAX_G,
    MAX_PULSE_DURATIONS,
    MAX_SPREAD_BIASES,
    MAX_SWEEP_POINTS,
    MIN_BIAS_STEP,
    PROBLEM_KEYS,
    RUN_KEYS,
    KeyTable,
    options_record,
    record,
    spec_field,
    unhashed,
)

__all__ = ["SpecError", "ProblemSpec", "RunSpec", "load_problem", "load_run", "project_root", "find_run_spec",
           "find_spec", "check_run_setting", "check_run_name", "machine_jobs", "BACKENDS", "MAX_G",
           "MAX_PULSE_DURATION", "MAX_FRICTION_VALUES", "MAX_SWEEP_POINTS", "MAX_PULSE_DURATIONS", "MAX_SPREAD_BIASES",
           "MIN_BIAS_STEP", "PROBLEM_KEYS", "RUN_KEYS"]

#: run settings the command line can override too (fields of RunSpec), checked by their keys
_RUN_SETTINGS = ("pop_size", "generations", "seed", "n_jobs", "elitism", "local_maxiter", "backend", "scheduler")


def check_run_setting(setting: str, value: Any, *, name: str | None = None, where: str | None = None,
                      error: type[InputError] = SpecError, text: bool | None = None) -> Any:
    """A run setting (pop_size, generations, seed, n_jobs, elitism, local_maxiter, backend,
    scheduler) checked against the one set of limits the specs and the command line share.

    ``where`` names the file a value comes from; without one it is the command line's. A value
    from a file must be a TOML number (``"3"`` is refused; ``text`` overrides), and the command
    line's ``n_jobs`` must also fit this machine (:func:`machine_jobs`: its cores and memory). A
    spec's n_jobs is only capped to the machine when the run starts (it may be written for another).
    """
    name = name or setting
    text = where is None if text is None else text
    if setting not in _RUN_SETTINGS:
        raise KeyError(f"{setting!r} is not a run setting; one of {', '.join(_RUN_SETTINGS)}")
    key = RUN_KEYS.by_field(setting)
    if setting == "backend":
        if not (isinstance(value, str) and value in key.options):
            message = f"{name} = {show(value)} is not a backend; choose one of {', '.join(key.options)}"
            raise error(f"{where}: {message}" if where else message)
        return value
    if setting == "scheduler":
        return check_address(name, value, where=where, error=error)
    x = check_number(name, value, **key.limits(), integer=True, where=where, error=error, text=text)
    if setting == "n_jobs" and where is None:
        most, why = machine_jobs()
        if x > most:
            raise error(f"{name} = {show(value)} is more workers than this machine runs at once: at most {most} "
                        f"({why})")
    return x


#: memory one loky worker needs (bytes): the interpreter, numpy/scipy/pymoo and the compiled
#: kernel (~0.3 GB resident when measured), with room for a simulation's trajectory
WORKER_MEMORY = 500 * 2**20


def machine_jobs() -> tuple[int, str]:
    """The most parallel workers this machine can run, and why: its usable cores
    (``sched_getaffinity``, else ``cpu_count``) and its memory at WORKER_MEMORY per worker."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        cores = os.cpu_count() or 1
    why = f"{cores} usable core{'s' if cores != 1 else ''}"
    try:
        memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):  # not POSIX: the cores alone
        return max(1, cores), why
    by_memory = max(1, memory // WORKER_MEMORY)
    if by_memory < cores:
        return by_memory, (f"{memory / 2**30:.1f} GB of memory at {WORKER_MEMORY / 2**30:.1f} GB per worker, "
                           f"of {why}")
    return max(1, cores), why




def _check_keys(where: str, table: dict, allowed: set[str]) -> None:
    unknown = sorted(show_key(k) for k in set(table) - allowed)
    if unknown:
        raise SpecError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")


def _table(where: str, data: dict, key: str, default: dict | None = None) -> dict:
    value = data.get(key, {} if default is None else default)
    if not isinstance(value, dict):
        raise SpecError(f"{where}: {key} must be a table ([{key}]), got {show(value)}")
    return value


_UNSET: Any = object()


def _get(keys: KeyTable, where: str, table: dict, path: str, *, default: Any = _UNSET, **bounds: Any) -> Any:
    """The declared key ``path`` of ``table`` (the table holding it), checked as declared; its
    declared default (or ``default``) when the table leaves it out."""
    key = keys[path]
    value = table.get(key.name, key.default if default is _UNSET else default)
    return key.check(value, where=where, **bounds)


def _problem_key(where: str, table: dict, path: str, **kw: Any) -> Any:
    return _get(PROBLEM_KEYS, where, table, path, **kw)


def _run_key(where: str, table: dict, path: str, **kw: Any) -> Any:
    return _get(RUN_KEYS, where, table, path, **kw)


def _list(where: str, key: str, value: Any, *, max_len: int | None, what: str) -> list:
    if not isinstance(value, list) or not value:
        raise SpecError(f"{where}: {key} must be a non-empty list of {what} (got {show(value)})")
    if max_len is not None and len(value) > max_len:
        raise SpecError(f"{where}: {key} has {len(value)} entries; at most {max_len}")
    return value


#: a run name is a slug: it names the directory ``runs/<name>/``. Upper case is allowed because
#: run names carry design-variable names (``sweep-fig4.14-Hm``).
_RUN_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")


def check_run_name(name: Any, *, where: str | None = None, key: str = "name") -> str:
    """A run name: a slug of letters, digits, '.', '_' and '-', starting with a letter or digit."""
    if not (isinstance(name, str) and _RUN_NAME.fullmatch(name) and ".." not in name):
        message = (f"{key} = {show(name)} cannot name a run directory: use up to 100 letters, digits, '.', '_' "
                   "or '-', starting with a letter or digit (no path separators)")
        raise SpecError(f"{where}: {message}" if where else message)
    return name


def _problem_name(where: str, name: Any) -> str:
    if not (isinstance(name, str) and 0 < len(name) <= 100 and name.isprintable()):
        raise SpecError(f"{where}: name = {show(name)} must be a one-line string of up to 100 characters")
    return name


def _check_box(where: str, what: str, base: SensorDesign, axes: list[tuple[str, tuple[float, ...]]]) -> None:
    """Every corner of a box of designs is a valid design (the geometry relations are linear in
    each variable, so the corners bound them): no search may meet an impossible design."""
    names = [n for n, _ in axes]
    for corner in itertools.product(*[sorted({min(v), max(v)}) for _, v in axes]):
        try:
            SensorDesign.from_dict(dict(zip(names, corner, strict=True)), base=base)
        except DesignError as exc:
            at = ", ".join(f"{n} = {x:g}" for n, x in zip(names, corner, strict=True))
            raise SpecError(f"{where}: {what} holds impossible designs: {exc} (at the corner {at})") from None
#: default half-range of the threshold_spread biases around the expected one (m): the thesis'
#: measured bias ran 1-2.5 um (Tables 3.2-3.3, Section 5.1)
SPREAD_HALF_RANGE = 0.5e-6


def _pk(path: str, **kw: Any) -> Any:
    return spec_field(PROBLEM_KEYS[path], **kw)


def _rk(path: str, **kw: Any) -> Any:
    return spec_field(RUN_KEYS[path], **kw)


@dataclass(frozen=True)
class ProblemSpec:
    """What is evaluated: variables and bounds (SI), fixed design, pulse, friction, objectives.

    The defaults are the keys' (:data:`~.spec_keys.PROBLEM_KEYS`); what ``to_dict()`` and the
    fingerprint leave out is declared at each field (:func:`~.spec_keys.spec_field`).
    """

    name: str
    variables: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    base: dict = spec_field(default_factory=dict, omit=ALWAYS)  # fixed design fields (SI)
    pulse_duration: float = _pk("pulse.duration", omit=ALWAYS)  # s; the nominal (first) duration
    mu: tuple[float, ...] = _pk("friction.mu", omit=ALWAYS)
    objectives: tuple[str, ...] = _pk("objectives", omit=ALWAYS)
    target_g: float = _pk("constraint.target_g", omit=ALWAYS)
    window_g: float = _pk("constraint.window_g", omit=ALWAYS)  # |T(mu[0]) - target| <= window (Eq 4.33); 0 = none
    max_g: float = _pk("search.max_g", omit=ALWAYS)
    xtol_g: float = _pk("search.xtol_g", omit=ALWAYS)
    description: str = _pk("description", omit=ALWAYS, hashed=False)  # the problem's name is hashed
    # an archive without "criterion" ran "first-stop", the rule before the criterion was a key
    criterion: str = _pk("criterion", omit="first-stop")  # latch criterion ("full" or "first-stop", A.2.5)
    # the fields below came after the first archives: each is left out at its default
    pulse_kind: str = _pk("pulse.kind")
    pulse_durations: tuple[float, ...] = spec_field(default=())  # s, all durations when the spec lists several
    pulse_samples: tuple = spec_field(default=())  # ((t, ...), (a, ...)) of a sampled pulse (its file's content)
    bias_step: float = _pk("fab.bias_step")  # m, half-step of the bias_sensitivity difference
    spread_biases: tuple[float, ...] = _pk("fab.spread_bias")  # m, the biases of threshold_spread
    scatter: WaferScatter | None = spec_field(default=None)  # the wafer of the yield objective ([fab.yield])
    yield_window_g: float = spec_field(default=0.0)  # g, the yield's window around target_g
    yield_estimator: str = _pk("fab.yield.estimator")  # "count", "surface" or "contour" (fab)
    reset: dict = spec_field(default_factory=dict)  # [reset]: actuator, mu, peak_temperature_limit (K), ...
    survival: dict = spec_field(default_factory=dict)  # [survival]: the latch checks (model.survival), SI
    closure: dict = spec_field(default_factory=dict)  # [closure]: the closure timing (model.closure), SI
    second_shock: dict = spec_field(default_factory=dict)  # [second_shock]: adhesion (N) (model.second_shock)
    gas_damping: dict = spec_field(default_factory=dict)  # [gas_damping]: pressure (Pa), substrate_gap (m)
    bias_band: tuple[float, ...] = _pk("constraint.bias_band")  # m: the window holds at these biases too
    search_method: str = _pk("search.method")  # latch_threshold's method: "margin" or "matched" (criterion "full")
    screen: str = _pk("search.screen")  # the screening fidelity: "none" or "1dof-single" (optimize.screening)
    skip_infeasible_objectives: bool = _pk("search.skip_infeasible_objectives")  # evaluation.run
    #: the keys declared without a field of their own: {TOML path: value}
    options: dict = spec_field(default_factory=dict)

    def base_design(self) -> SensorDesign:
        return SensorDesign.from_dict(self.base)

    @property
    def durations(self) -> tuple[float, ...]:
        """Every pulse duration a threshold is found at (s); the first is the nominal one."""
        return self.pulse_durations or (self.pulse_duration,)

    def pulses(self) -> list[Pulse]:
        """The pulses of the spec, one per duration."""
        if self.pulse_kind == "sampled":
            return [sampled(*self.pulse_samples)]
        return [PULSE_SHAPES[self.pulse_kind](d) for d in self.durations]

    def to_dict(self) -> dict:
        """The fields, less those their declaration leaves out at their value (the archives'
        fingerprints stay as they were) and the options at their keys' defaults."""
        return _with_options(record(self), PROBLEM_KEYS, self.options)


def _with_options(d: dict, keys: KeyTable, options: dict) -> dict:
    if "options" in d:
        d["options"] = options_record(keys, options)
        if not d["options"]:
            del d["options"]
    return d


@dataclass(frozen=True)
class RunSpec:
    """How a problem is searched: algorithm, its settings, termination, seed, n_jobs.

    The defaults are the keys' (:data:`~.spec_keys.RUN_KEYS`); the fingerprint hashes what
    determines the results: the fields declared ``hashed=False`` (budget, workers, names) are
    recorded in ``to_dict()`` but not hashed.
    """

    name: str = spec_field(hashed=False)
    problem: ProblemSpec = spec_field()
    algorithm: str = spec_field()
    pop_size: int = _rk("algorithm.pop_size", omit=ALWAYS)
    generations: int = _rk("termination.generations", omit=ALWAYS, hashed=False)
    seed: int = _rk("seed", omit=ALWAYS)
    n_jobs: int = _rk("n_jobs", omit=ALWAYS, hashed=False)
    backend: str = _rk("backend", omit=ALWAYS, hashed=False)
    scheduler: str | None = _rk("scheduler", omit=ALWAYS, hashed=False)
    elitism: int = _rk("algorithm.elitism", omit=ALWAYS)
    local_maxiter: int = _rk("local.maxiter", omit=ALWAYS, hashed=False)
    local_start: str | None = _rk("local.start", omit=ALWAYS)  # named design for the gradient stage
    fd_step: float = _rk("local.fd_step", omit=ALWAYS)  # finite-difference step in bound-normalised units
    local_xtol_g: float = _rk("local.xtol_g", omit=ALWAYS)
    hv_ref: tuple[float, ...] = _rk("hypervolume.ref", omit=ALWAYS)  # hypervolume reference point
    description: str = _rk("description", omit=ALWAYS, hashed=False)
    # ((variable, (values...)), ...) for algorithm "sweep"; the fingerprints of non-sweep archives have none
    sweep: tuple = spec_field(default=(), omit=ALWAYS, hash_omit=())
    # archives predating the pattern search ran SLSQP and record neither of these
    local_method: str = _rk("local.method")  # the local stage's search: LOCAL_METHODS
    local_step: float = _rk("local.step", omit=ALWAYS, omit_with="local_method")  # the pattern search's first step
    #: the keys declared without a field of their own: {TOML path: value}
    options: dict = spec_field(default_factory=dict)

    def to_dict(self) -> dict:
        d = _with_options(record(self), RUN_KEYS, self.options)
        d["problem"] = self.problem.to_dict()
        return d

    def fingerprint(self) -> str:
        """Hash of everything that determines the results (not generations, n_jobs, backend)."""
        d = self.to_dict()
        unhashed(self, d)
        unhashed(self.problem, d["problem"])
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


#: what [variables] may search: the Table 4.3 variables and the etch bias (a process variable)
SPEC_VARIABLES = (*DESIGN_VARIABLES, "etch_bias")


def load_problem(path: str | Path) -> ProblemSpec:
    path = Path(path)
    where = one_line(str(path))
    data = read_toml(path, what="problem spec", error=SpecError)
    _check_keys(where, data, PROBLEM_KEYS.allowed(""))
    name = _problem_name(where, data.get("name", path.stem))
    description = _problem_key(where, data, "description")

    # fixed design first: the search box is checked against it
    fixed = _table(where, data, "fixed")
    base_name = _problem_key(where, fixed, "fixed.base")
    try:
        base = SensorDesign.named(base_name).to_dict()
    except DesignError as exc:
        raise SpecError(f"{where}: fixed.base: {exc}") from None
    if "material" in fixed:  # a preset's fields, before the fields given one by one
        try:
            base = SensorDesign.from_dict(base).with_material(fixed["material"]).to_dict()
        except DesignError as exc:
            raise SpecError(f"{where}: fixed.material: {exc}") from None
    for k, v in fixed.items():
        if k in ("base", "material"):
            continue
        if k not in FIELD_DIMENSIONS:  # not base: to_dict() leaves out a zero etch_bias
            raise SpecError(f"{where}: fixed.{show_key(k)} is not a design field; "
                            f"known fields: {', '.join(FIELD_DIMENSIONS)}")
        base[k] = check_field(k, v, label=f"fixed.{k}", where=where, error=SpecError, text=False)
    try:
        base_design = SensorDesign.from_dict(base)
    except DesignError as exc:
        raise SpecError(f"{where}: [fixed]: {exc}") from None

    variables = data.get("variables")
    if not isinstance(variables, dict) or not variables:
        raise SpecError(f"{where}: [variables] must list at least one design variable with bounds")
    names, lower, upper = [], [], []
    for key, bounds in variables.items():
        if key not in SPEC_VARIABLES:
            raise SpecError(f"{where}: variables.{show_key(key)} is not a design variable; "
                            f"use one of {', '.join(SPEC_VARIABLES)}")
        if isinstance(bounds, str) and bounds == "table4.3" and key in TABLE_4_3_BOUNDS:
            lo, hi = TABLE_4_3_BOUNDS[key]
        elif isinstance(bounds, list) and len(bounds) == 2:
            lo, hi = (check_field(key, b, label=f"variables.{key}[{i}]", where=where, error=SpecError, text=False)
                      for i, b in enumerate(bounds))
        else:
            raise SpecError(f"{where}: variables.{key} must be [lower, upper] or \"table4.3\" (got {show(bounds)})")
        if not (0 <= lo if key == "etch_bias" else 0 < lo) or not lo < hi:
            least = "0 <= lower" if key == "etch_bias" else "0 < lower"
            raise SpecError(f"{where}: variables.{key} bounds must satisfy {least} < upper (got {lo:g}, {hi:g})")
        if key in fixed and key != "base":
            raise SpecError(f"{where}: {key} is both fixed (fixed.{key} = {show(fixed[key])}) and a variable "
                            f"(variables.{key}); give it once")
        names.append(key)
        lower.append(lo)
        upper.append(hi)
    _check_box(where, "[variables]", base_design,
               [(n, (lo, hi)) for n, lo, hi in zip(names, lower, upper, strict=True)])

    criterion = _problem_key(where, data, "criterion")
    pulse = _table(where, data, "pulse")
    _check_keys(f"{where} [pulse]", pulse, PROBLEM_KEYS.allowed("pulse"))
    kind = _problem_key(where, pulse, "pulse.kind")
    samples: tuple = ()
    durations: tuple[float, ...] = ()
    if kind == "sampled":
        if "file" not in pulse:
            raise SpecError(f"{where}: pulse.kind = \"sampled\" needs pulse.file (a CSV file of t, a samples)")
        if "duration" in pulse:
            raise SpecError(f"{where}: pulse.duration = {show(pulse['duration'])}: a sampled pulse ends at its "
                            "last sample; leave it out")
        ref = _problem_key(where, pulse, "pulse.file")
        if not ref.strip():
            raise SpecError(f"{where}: pulse.file = {show(ref)} must name a CSV file of t, a samples")
        try:
            trace = read_pulse_csv(path.parent / ref)
        except InputError as exc:
            raise SpecError(f"{where}: pulse.file: {exc}") from None
        duration = trace.duration
        samples = (tuple(trace.times.tolist()), tuple(trace.shape.tolist()))
    else:
        if "file" in pulse:
            raise SpecError(f"{where}: pulse.file = {show(pulse['file'])} is only for pulse.kind = \"sampled\"")
        key = PROBLEM_KEYS["pulse.duration"]
        raw = pulse.get(key.name, key.default)
        listed = raw if isinstance(raw, list) else [raw]
        if isinstance(raw, list):
            _list(where, key.path, raw, max_len=key.max_len, what="durations")
        try:
            values = tuple(key.check(v, where=where, label=f"{key.path}{f'[{i}]' if isinstance(raw, list) else ''}")
                           for i, v in enumerate(listed))
        except SpecError as err:  # a listed duration: name the whole list too
            if not isinstance(raw, list):
                raise
            raise SpecError(f"{err} (pulse.duration = {show(raw)})") from None
        if len({duration_threshold_column(d, 0.0) for d in values}) != len(values):
            raise SpecError(f"{where}: pulse.duration = {show(raw)} lists a duration twice")
        duration = values[0]
        durations = values if len(values) > 1 else ()

    friction = _table(where, data, "friction")
    _check_keys(f"{where} [friction]", friction, PROBLEM_KEYS.allowed("friction"))
    key = PROBLEM_KEYS["friction.mu"]
    mu_list = _list(where, key.path, friction.get(key.name, list(key.default)), max_len=key.max_len,
                    what=f"friction coefficients in [{key.lo:g}, {key.hi:g}]")
    mu = tuple(key.check(m, where=where, label=f"{key.path}[{i}]") for i, m in enumerate(mu_list))
    twice = next((m for i, m in enumerate(mu) if m in mu[:i]), None)
    if twice is not None:
        raise SpecError(f"{where}: friction.mu = {show(mu_list)} lists a coefficient twice ({twice:g}); "
                        "give each once")
    labels = [f"{m:g}" for m in mu]
    alike = sorted({x for x in labels if labels.count(x) > 1})
    if alike:  # the tables name a column per mu by its %g
        raise SpecError(f"{where}: friction.mu = {show(mu_list)}: coefficients look alike in 6 digits "
                        f"({', '.join(alike)}); give values that differ in 6 significant digits")

    key = PROBLEM_KEYS["objectives"]
    known = key.options  # the registry as it is now: objectives may be registered at run time
    objectives = tuple(_list(where, key.path, data.get(key.name, list(key.default)), max_len=len(known),
                             what=f"objectives ({', '.join(known)})"))
    for i, o in enumerate(objectives):
        if not isinstance(o, str) or o not in known:
            raise SpecError(f"{where}: objectives[{i}]: unknown objective {show(o)}; choose from {', '.join(known)}")
    if len(set(objectives)) != len(objectives):
        raise SpecError(f"{where}: objectives = {show(list(objectives))} lists an objective twice")
    if "duration_spread" in objectives and kind == "sampled" or "duration_spread" in objectives and not durations:
        raise SpecError(f"{where}: duration_spread needs several pulse durations (pulse.duration = [...])")
    if "friction_sensitivity" in objectives and len(mu) < 2:
        raise SpecError(f"{where}: friction_sensitivity needs two friction coefficients in friction.mu")

    fab = _fab(where, data, objectives, base_design, names, lower, upper)
    reset = _reset(where, data, objectives, mu)
    survival = _survival(where, data, objectives)
    closure = _closure(where, data, objectives, criterion)
    second = _second_shock(where, data, objectives)
    gas = _gas_damping(where, data)

    constraint = _table(where, data, "constraint")
    _check_keys(f"{where} [constraint]", constraint, PROBLEM_KEYS.allowed("constraint"))
    search = _table(where, data, "search")
    _check_keys(f"{where} [search]", search, PROBLEM_KEYS.allowed("search"))
    target_g = _problem_key(where, constraint, "constraint.target_g")
    window_g = _problem_key(where, constraint, "constraint.window_g")
    max_g = _problem_key(where, search, "search.max_g")
    xtol_g = _problem_key(where, search, "search.xtol_g")
    search_method = _problem_key(where, search, "search.method")
    if search_method == "matched" and criterion != "full":
        raise SpecError(f"{where}: search.method = \"matched\" searches criterion \"full\" (criterion is "
                        f"{criterion!r}); use search.method = \"margin\"")
    screen = _problem_key(where, search, "search.screen")
    if screen != "none" and criterion != "full":
        raise SpecError(f"{where}: search.screen = {show(screen)} screens criterion \"full\" (criterion is "
                        f"{criterion!r}); use search.screen = \"none\"")
    skip = _problem_key(where, search, "search.skip_infeasible_objectives")
    bias_band: tuple[float, ...] = ()
    if "bias_band" in constraint:
        key = PROBLEM_KEYS["constraint.bias_band"]
        raw = _list(where, key.path, constraint["bias_band"], max_len=key.max_len, what="etch biases")
        bias_band = tuple(key.check(v, where=where, label=f"{key.path}[{i}]") for i, v in enumerate(raw))
        if len(set(bias_band)) != len(bias_band):
            raise SpecError(f"{where}: constraint.bias_band = {show(raw)} lists a bias twice")
        if len({f"{b * 1e6:.6g}" for b in bias_band}) != len(bias_band):  # a column per bias, by its um
            raise SpecError(f"{where}: constraint.bias_band = {show(raw)}: two biases look alike in 6 digits of um; "
                            "give biases that differ in 6 significant digits")
        if window_g == 0:
            raise SpecError(f"{where}: constraint.bias_band needs a window (constraint.window_g > 0)")
        box = [(n, (lo, hi)) for n, lo, hi in zip(names, lower, upper, strict=True)]
        _check_biases(where, "constraint.bias_band", base_design, box, lambda d: bias_band)
    if screen != "none":
        from .screening import screenable

        needs = frozenset(WINDOW.needs).union(*(OBJECTIVES[n].needs for n in objectives))
        needs |= {"band"} if bias_band else set()
        needs |= {"reset"} if reset else set()
        needs |= {"survival"} if survival else set()
        needs |= {"closure"} if closure else set()
        needs |= {"second_shock"} if second else set()
        why = screenable(objectives, needs, window_g, mu[0])
        if gas:  # the screen's bounds were measured on undamped designs
            why = "cannot screen a damped design ([gas_damping]): its bounds were measured without damping"
        if why:
            raise SpecError(f"{where}: search.screen = {show(screen)} {why}")
    if not max_g > target_g:
        raise SpecError(f"{where}: search.max_g = {max_g:g} must exceed constraint.target_g = {target_g:g}")
    if not xtol_g < max_g:
        raise SpecError(f"{where}: search.xtol_g = {xtol_g:g} must be smaller than search.max_g = {max_g:g}")
    if xtol_g < MIN_RELATIVE_XTOL * max_g:
        raise SpecError(f"{where}: search.xtol_g = {xtol_g:g} must be at least {MIN_RELATIVE_XTOL:g} x search.max_g "
                        f"= {MIN_RELATIVE_XTOL * max_g:g} g (a narrower bracket is a few rounding steps wide)")
    if "yield" in objectives:
        window = fab["yield_window_g"] or window_g  # its own window, else the constraint's
        if not 0 < window < target_g:
            raise SpecError(f"{where}: the yield needs a window 0 < fab.yield.window_g < constraint.target_g = "
                            f"{target_g:g} (got {show(window)})")
        fab["yield_window_g"] = window
        if fab["yield_estimator"] == "contour" and criterion != "full":
            raise SpecError(f"{where}: fab.yield.estimator = \"contour\" is guided by the 1DOF \"full\" model "
                            f"(criterion is {criterion!r}); use \"count\" or \"surface\"")
    return ProblemSpec(
        name=name, variables=tuple(names), lower=tuple(lower), upper=tuple(upper),
        base=base, pulse_duration=duration, mu=mu, objectives=objectives,
        target_g=target_g, window_g=window_g, max_g=max_g, xtol_g=xtol_g, description=description,
        criterion=criterion, pulse_kind=kind, pulse_durations=durations, pulse_samples=samples, **fab,
        reset=reset, survival=survival, closure=closure, second_shock=second, bias_band=bias_band,
        search_method=search_method, screen=screen, skip_infeasible_objectives=skip, gas_damping=gas,
        options=PROBLEM_KEYS.read_options(data, where),
    )


def _reset(where: str, data: dict, objectives: tuple[str, ...], mu: tuple[float, ...]) -> dict:
    """The [reset] table of the reset_margin objective: which thesis actuator, at which mu
    (default the largest of friction.mu: friction adds to the reset force), under which limits."""
    table = _table(where, data, "reset")
    _check_keys(f"{where} [reset]", table, PROBLEM_KEYS.allowed("reset"))
    if not table and "reset_margin" not in objectives:
        return {}
    from ..actuators.reset import TEMPERATURE_LIMITS

    named = table.get("peak_temperature_limit")
    if isinstance(named, str):  # a named limit is its temperature (K); a number is written bare
        if named.strip().lower() not in TEMPERATURE_LIMITS:
            raise SpecError(f"{where}: reset.peak_temperature_limit = {show(named)}: give a temperature in K (a bare "
                            f"number) or one of {', '.join(TEMPERATURE_LIMITS)}")
        table = {**table, "peak_temperature_limit": TEMPERATURE_LIMITS[named.strip().lower()]}
    out = {}
    for key in PROBLEM_KEYS:
        if key.section == "reset":
            out[key.name] = _problem_key(where, table, key.path, **({"default": max(mu)} if key.name == "mu" else {}))
    return out


def _survival(where: str, data: dict, objectives: tuple[str, ...]) -> dict:
    """The [survival] table of the latch checks (latchopt.model.survival): a table, even an
    empty one, or the latch_survival objective turns them on."""
    table = _table(where, data, "survival")
    _check_keys(f"{where} [survival]", table, PROBLEM_KEYS.allowed("survival"))
    if "survival" not in data and "latch_survival" not in objectives:
        return {}
    return {key.name: _problem_key(where, table, key.path) for key in PROBLEM_KEYS if key.section == "survival"}


def _second_shock(where: str, data: dict, objectives: tuple[str, ...]) -> dict:
    """The [second_shock] table of the contact_opening objective (latchopt.model.second_shock)."""
    table = _table(where, data, "second_shock")
    _check_keys(f"{where} [second_shock]", table, PROBLEM_KEYS.allowed("second_shock"))
    if "second_shock" not in data and "contact_opening" not in objectives:
        return {}
    out = {key.name: _problem_key(where, table, key.path) for key in PROBLEM_KEYS if key.section == "second_shock"}
    if out["required"] and not out["rated_g"] > 0:
        raise SpecError(f"{where}: [second_shock] required = true needs a rated shock above 0 (rated_g = "
                        f"{show(out['rated_g'])}): give rated_g in g, e.g. the threshold target")
    return out


def _gas_damping(where: str, data: dict) -> dict:
    """The [gas_damping] table: the slide-film damping of every shock (latchopt.model.gas_damping)."""
    table = _table(where, data, "gas_damping")
    _check_keys(f"{where} [gas_damping]", table, PROBLEM_KEYS.allowed("gas_damping"))
    if "gas_damping" not in data:
        return {}
    return {key.name: _problem_key(where, table, key.path) for key in PROBLEM_KEYS if key.section == "gas_damping"}


def _closure(where: str, data: dict, objectives: tuple[str, ...], criterion: str) -> dict:
    """The [closure] table of the closure_time objective (latchopt.model.closure)."""
    table = _table(where, data, "closure")
    _check_keys(f"{where} [closure]", table, PROBLEM_KEYS.allowed("closure"))
    if "closure" not in data and "closure_time" not in objectives:
        return {}
    if criterion != "full":
        raise SpecError(f"{where}: the closure timing follows the whole event: it needs criterion \"full\" "
                        f"(criterion is {criterion!r})")
    return {key.name: _problem_key(where, table, key.path) for key in PROBLEM_KEYS if key.section == "closure"}


def _check_biases(where: str, key: str, base: SensorDesign, box: list[tuple[str, tuple[float, float]]],
                  biases) -> None:
    """Every design of the search box (its corners bound the narrowest line) can be built at
    each bias ``biases(design)`` asks for: a [fab] bias never etches a line away mid-run."""
    names = [n for n, _ in box]
    for corner in itertools.product(*[sorted(set(v)) for _, v in box]):
        design = SensorDesign.from_dict(dict(zip(names, corner, strict=True)), base=base)
        for b in biases(design):
            try:
                design.replace(etch_bias=b)
            except DesignError as exc:
                at = ", ".join(f"{n} = {x:g}" for n, x in zip(names, corner, strict=True)) or "the fixed design"
                raise SpecError(f"{where}: {key}: {exc} (at {at})") from None


def _fab(where: str, data: dict, objectives: tuple[str, ...], base: SensorDesign, names: list[str],
         lower: list[float], upper: list[float]) -> dict:
    """The [fab] table: bias_step, spread_bias = [...] and [fab.yield] (see docs/fabrication.md)."""
    fab = _table(where, data, "fab")
    _check_keys(f"{where} [fab]", fab, PROBLEM_KEYS.allowed("fab"))
    out: dict[str, Any] = {"yield_window_g": 0.0}
    box = [(n, (lo, hi)) for n, lo, hi in zip(names, lower, upper, strict=True)]

    def value(path: str, raw: Any, label: str | None = None) -> Any:
        return PROBLEM_KEYS[path].check(raw, where=where, label=label)

    if "bias_step" in fab:
        out["bias_step"] = value("fab.bias_step", fab["bias_step"])
    if "bias_sensitivity" in objectives:
        step = out.get("bias_step", PROBLEM_KEYS.default("fab.bias_step"))
        _check_biases(where, "fab.bias_step", base, box, lambda d: (d.etch_bias + step,))
    if "spread_bias" in fab:
        raw = _list(where, "fab.spread_bias", fab["spread_bias"], max_len=PROBLEM_KEYS["fab.spread_bias"].max_len,
                    what="etch biases")
        biases = tuple(value("fab.spread_bias", v, f"fab.spread_bias[{i}]") for i, v in enumerate(raw))
        if len(set(biases)) != len(biases):
            raise SpecError(f"{where}: fab.spread_bias = {show(raw)} lists a bias twice")
        _check_biases(where, "fab.spread_bias", base, box, lambda d: biases)
        out["spread_biases"] = biases
    elif "threshold_spread" in objectives:
        _check_biases(where, "threshold_spread (b0 + 0.5 um; set fab.spread_bias)", base, box,
                      lambda d: (d.etch_bias + SPREAD_HALF_RANGE,))
    table = fab.get("yield")
    if table is None:
        if "yield" in objectives:
            raise SpecError(f"{where}: the yield objective needs a [fab.yield] table (bias_sigma, mu = [low, high], "
                            "window_g)")
        return out
    if not isinstance(table, dict):
        raise SpecError(f"{where}: fab.yield must be a table ([fab.yield]), got {show(table)}")
    _check_keys(f"{where} [fab.yield]", table, PROBLEM_KEYS.allowed("fab.yield"))
    for key in PROBLEM_KEYS:
        if key.section == "fab.yield" and not key.has_default and key.name not in table:
            raise SpecError(f"{where}: [fab.yield] needs {key.name}")
    if "etch_bias" in names and "bias_mean" not in table:
        raise SpecError(f"{where}: etch_bias is a variable: give the wafer's fab.yield.bias_mean")
    mean = value("fab.yield.bias_mean", table["bias_mean"]) if "bias_mean" in table else base.etch_bias
    _check_biases(where, "fab.yield.bias_mean", base, [(n, v) for n, v in box if n != "etch_bias"],
                  lambda d: (mean,))
    sigma = value("fab.yield.bias_sigma", table["bias_sigma"])
    mu = _list(where, "fab.yield.mu", table["mu"], max_len=2, what="two friction coefficients [low, high]")
    if len(mu) != 2:
        raise SpecError(f"{where}: fab.yield.mu = {show(mu)} must be [low, high]")
    mu_lo, mu_hi = (value("fab.yield.mu", m, f"fab.yield.mu[{i}]") for i, m in enumerate(mu))
    if not mu_lo <= mu_hi:
        raise SpecError(f"{where}: fab.yield.mu = {show(mu)} must be [low, high] with low <= high")
    samples = _problem_key(where, table, "fab.yield.samples")
    if samples & (samples - 1):
        raise SpecError(f"{where}: fab.yield.samples = {show(samples)} must be a power of two (a balanced Sobol "
                        "sample)")
    seed = _problem_key(where, table, "fab.yield.seed")
    if "window_g" in table:
        out["yield_window_g"] = value("fab.yield.window_g", table["window_g"])
    out["yield_estimator"] = _problem_key(where, table, "fab.yield.estimator")
    out["scatter"] = WaferScatter(mean, sigma, mu_lo, mu_hi, samples, seed)
    return out


def _lexists(path: Path) -> bool:
    """Whether there is anything at ``path``, a broken link included (a name the system cannot
    look up is not there)."""
    try:
        return os.path.lexists(path)
    except (OSError, ValueError):
        return False


def _a_file(path: Path) -> bool:
    """Whether ``path`` is there and no directory (read_toml refuses a device or a FIFO). A name
    the system cannot look up (too long, a NUL in it) is not there."""
    try:
        return os.path.exists(path) and not os.path.isdir(path)
    except (OSError, ValueError):
        return False


#: what a spec names, and the project folder a bare name of it is looked up in
SPEC_FOLDERS = {"run": "runs", "problem": "problems"}


def find_spec(name_or_path: str | os.PathLike, kind: str = "run", root: Path | None = None) -> Path:
    """The file of a ``kind`` ("run" or "problem") spec: a bare name of ``runs/NAME.toml`` or
    ``problems/NAME.toml``, looked up in ``root`` if given, else along :func:`~latchopt.paths.spec_roots`
    (the user's folder first, then the shipped specs), else a path from the working directory
    (anything with a folder separator, or ending in ``.toml``). One :class:`SpecError` line when
    it names no spec file: not found, a directory (a run directory too), or not a .toml file."""
    folder = SPEC_FOLDERS[kind]
    if isinstance(name_or_path, os.PathLike):
        name_or_path = os.fspath(name_or_path)
    if not isinstance(name_or_path, str) or not name_or_path:
        raise SpecError(f"a {kind} is named by a {folder}/NAME.toml name or a spec path (got "
                        f"{show_path(name_or_path)})")
    p = Path(name_or_path)
    if p.suffix == ".toml" or os.sep in name_or_path or "/" in name_or_path:
        if _a_file(p) and p.suffix == ".toml":  # anything else, even a device or a FIFO, is refused by read_toml
            return p
        if os.path.isdir(p):
            what = (f"is a run directory, not a run spec (its spec is {folder}/{p.name}.toml, or name it {p.name!r})"
                    if kind == "run" and (p / "run.json").exists() else f"is a directory, not a {kind} spec")
        elif _a_file(p):
            what = f"is not a {kind} spec: its name must end in .toml"
        else:
            what = f"{kind} spec not found"
        raise SpecError(f"{show_path(name_or_path)}: {what}")
    roots = (root,) if root is not None else spec_roots()
    candidates = [r / folder / f"{name_or_path}.toml" for r in roots]
    for r, candidate in zip(roots, candidates, strict=True):
        if _a_file(candidate):
            return candidate
        # what is in the user's folder shadows the shipped spec, broken or not: a directory or a
        # dangling link by that name, or a folder that cannot be searched, is an error, never a
        # silent fall-through to the shipped spec of the same name
        if _lexists(candidate):
            raise SpecError(f"{one_line(str(candidate))} is not a {kind} spec file (a directory or a broken link); "
                            f"it shadows any shipped {kind} named {show_path(name_or_path)}")
        if os.path.isdir(r / folder) and not os.access(r / folder, os.R_OK | os.X_OK):
            raise SpecError(f"{one_line(str(r / folder))} cannot be searched (permission denied), so a {kind} "
                            f"named {show_path(name_or_path)} in it cannot be found")
    known = sorted({q.stem for r in roots for q in (r / folder).glob("*.toml")})
    looked = " or ".join(one_line(str(c)) for c in candidates)
    renamed = RENAMED_RUNS.get(name_or_path) if kind == "run" else None
    if renamed:
        raise SpecError(f"no run named {show_path(name_or_path)}: that shipped run was renamed {renamed!r} on "
                        "2026-12-24 (docs/runs.md)")
    raise SpecError(f"no {kind} named {show_path(name_or_path)} ({looked} not found); "
                    f"known {kind}s: {', '.join(known)}")


#: shipped runs that were renamed: a name looked up in vain says the new one. On 2026-12-24 the
#: full-criterion twins became the main jobs and the first-stop runs took the -thesis suffix
#: the algorithms whose selection never reads an infeasible design's objectives: pymoo's NSGA-II
#: sorts infeasible designs by their violation alone and breaks a tie in a tournament at random
#: (its GA breaks ties in the violation by the objective, and non-latching designs tie often), so
#: search.skip_infeasible_objectives is NSGA-II's
SKIPPING_ALGORITHMS = ("nsga2",)
RENAMED_RUNS = {"nsga2-footprint-full": "nsga2-footprint", "hybrid-friction-full": "hybrid-friction"}


def find_run_spec(name_or_path: str, root: Path | None = None) -> Path:
    """The file of a run spec: :func:`find_spec` of kind "run"."""
    return find_spec(name_or_path, "run", root)


def _find_problem(where: str, path: Path, ref: str, root: Path | None) -> Path:
    prob_path = Path(ref)
    if prob_path.suffix != ".toml":
        if prob_path.name != ref or ref in (".", "..") or "\\" in ref:
            raise SpecError(f"{where}: problem: {show(ref)} is neither a problem name (no folder in it) nor a "
                            "path to a .toml file")
        name = f"{ref}.toml"
        # beside the run spec's folder, in it, then along the spec search path (the user's
        # folder, then the shipped problems)
        candidates = [path.parent.parent / "problems" / name, path.parent / name,
                      *(r / "problems" / name for r in ((root,) if root is not None else spec_roots()))]
    else:
        candidates = [prob_path if prob_path.is_absolute() else path.parent / prob_path]
    # the same folder reached two ways is looked in once; the run spec itself is not its problem
    # (runs/yield-100g.toml names the problem yield-100g)
    candidates = [c for c in dict.fromkeys(candidates) if c.absolute() != path.absolute()]
    found = [c for c in candidates if _a_file(c)]
    if not found:
        raise SpecError(f"{where}: problem: {show(ref)} not found (looked for "
                        f"{', '.join(one_line(str(c)) for c in candidates)})")
    return found[0]


def _sweep(where: str, table: dict, problem: ProblemSpec, problem_path: Path | None = None) -> tuple:
    most = RUN_KEYS["sweep.<variable>"].max_len  # values of one variable, and designs of the grid
    assert most is not None
    sweep = []
    for key, val in table.items():
        if key not in problem.variables:
            raise SpecError(f"{where}: sweep.{show_key(key)} must be one of the problem's variables "
                            f"({', '.join(problem.variables)})")
        k = problem.variables.index(key)
        bound_lo, bound_hi = problem.lower[k], problem.upper[k]

        def inside(label: str, raw: Any, x: float, key: str = key, lo: float = bound_lo,
                   hi: float = bound_hi) -> float:
            """A swept value inside the problem's bounds of its variable (what its search box allows)."""
            if not lo <= x <= hi:
                side = f"below the lower bound {lo:g} m" if x < lo else f"above the upper bound {hi:g} m"
                source = f" of {one_line(str(problem_path))}" if problem_path is not None else ""
                raise SpecError(f"{where}: {label} = {show(raw)} ({x:g} m) is {side}: the problem's variables.{key} "
                                f"= [{lo:g}, {hi:g}]{source}")
            return x
        if isinstance(val, dict):
            _check_keys(f"{where} [sweep.{key}]", val, RUN_KEYS.allowed("sweep.<variable>"))
            if "start" not in val or "stop" not in val:
                raise SpecError(f"{where}: sweep.{key} needs start and stop (and num, "
                                f"{RUN_KEYS.default('sweep.<variable>.num')} by default)")
            lo, hi = (inside(f"sweep.{key}.{b}", val[b], check_field(key, val[b], label=f"sweep.{key}.{b}",
                                                                    where=where, error=SpecError, text=False))
                      for b in ("start", "stop"))
            num = _run_key(where, val, "sweep.<variable>.num", label=f"sweep.{key}.num")
            import numpy as np

            values = tuple(float(v) for v in np.linspace(lo, hi, num))
        elif isinstance(val, list) and val:
            if len(val) > most:
                raise SpecError(f"{where}: sweep.{key} has {len(val)} values; at most {most}")
            values = tuple(inside(f"sweep.{key}[{i}]", v, check_field(key, v, label=f"sweep.{key}[{i}]",
                                                                    where=where, error=SpecError, text=False))
                           for i, v in enumerate(val))
        else:
            raise SpecError(f"{where}: sweep.{key} must be a list of values or {{start, stop, num}} "
                            f"(got {show(val)})")
        sweep.append((key, values))
    points = 1
    for _, values in sweep:
        points *= len(values)
    if points > most:
        raise SpecError(f"{where}: [sweep] is a grid of {points} designs; at most {most}")
    if sweep:
        _check_box(where, "[sweep]", problem.base_design(), sweep)
    return tuple(sweep)


def load_run(name_or_path: str, root: Path | None = None) -> RunSpec:
    path = find_run_spec(name_or_path, root)
    where = one_line(str(path))
    data = read_toml(path, what="run spec", error=SpecError)
    if "variables" in data and "problem" not in data:
        raise SpecError(f"{where}: this is a problem spec ([variables]), not a run spec; run a runs/*.toml that "
                        f"names it (problem = \"{one_line(path.stem)}\")")
    _check_keys(where, data, RUN_KEYS.allowed(""))
    if "problem" not in data:
        raise SpecError(f"{where}: missing key 'problem' (name of a problems/*.toml file)")
    ref = data["problem"]
    if not isinstance(ref, str) or not ref:
        raise SpecError(f"{where}: problem must be the name of a problems/*.toml file or a path to one "
                        f"(got {show(ref)})")
    problem_path = _find_problem(where, path, ref, root)
    problem = load_problem(problem_path)
    alg = data.get("algorithm", {})
    algorithms = RUN_KEYS["algorithm.name"].options
    if not isinstance(alg, dict) or "name" not in alg:
        raise SpecError(f"{where}: [algorithm] needs name = one of {', '.join(algorithms)}")
    _check_keys(f"{where} [algorithm]", alg, RUN_KEYS.allowed("algorithm"))
    if not isinstance(alg["name"], str) or alg["name"] not in algorithms:
        raise SpecError(f"{where}: algorithm.name: unknown algorithm {show(alg['name'])}; "
                        f"choose from {', '.join(algorithms)}")
    term = _table(where, data, "termination")
    _check_keys(f"{where} [termination]", term, RUN_KEYS.allowed("termination"))
    local = _table(where, data, "local")
    _check_keys(f"{where} [local]", local, RUN_KEYS.allowed("local"))
    local_method = _run_key(where, local, "local.method")
    if "step" in local and local_method != "pattern":
        raise SpecError(f"{where}: local.step = {show(local['step'])} is the pattern search's first step; "
                        "it needs local.method = \"pattern\"")
    if "fd_step" in local and local_method == "pattern":
        raise SpecError(f"{where}: local.fd_step = {show(local['fd_step'])} is SLSQP's finite-difference step; "
                        "the pattern search takes local.step")

    hv = _table(where, data, "hypervolume")
    _check_keys(f"{where} [hypervolume]", hv, RUN_KEYS.allowed("hypervolume"))
    n_obj = len(problem.objectives)
    hv_ref: tuple[float, ...] = RUN_KEYS.default("hypervolume.ref")
    if "ref" in hv:
        ref_list = _list(where, "hypervolume.ref", hv["ref"], max_len=RUN_KEYS["hypervolume.ref"].max_len,
                         what="numbers (one per objective)")
        hv_ref = tuple(RUN_KEYS["hypervolume.ref"].check(v, where=where, label=f"hypervolume.ref[{i}]")
                       for i, v in enumerate(ref_list))
        if len(hv_ref) != n_obj:
            raise SpecError(f"{where}: hypervolume.ref needs {n_obj} values (one per objective)")
    algorithm = ALGORITHMS[alg["name"]]
    if not algorithm.accepts(n_obj):
        need = "a single-objective problem" if algorithm.objectives == "single" else "two or more objectives"
        raise SpecError(f"{where}: {algorithm.name} needs {need} ({problem.name} has {n_obj})")
    sweep_table = _table(where, data, "sweep")
    sweep = _sweep(where, sweep_table, problem, problem_path)
    if alg["name"] == "sweep" and not 1 <= len(sweep) <= 2:
        raise SpecError(f"{where}: a sweep run needs a [sweep] table with one or two variables")
    if alg["name"] != "sweep" and sweep:
        raise SpecError(f"{where}: [sweep] is only for algorithm.name = \"sweep\"")
    start = local.get("start")
    if start is not None:
        try:
            SensorDesign.named(_run_key(where, local, "local.start"))
        except DesignError as exc:
            raise SpecError(f"{where}: local.start: {exc}") from None
    if alg["name"] == "gradient" and start is None:
        raise SpecError(f"{where}: a gradient run needs local.start (a named design)")

    def setting(name: str, table: dict) -> Any:
        """The run setting of the field ``name`` from the table holding its key (its default when absent)."""
        key = RUN_KEYS.by_field(name)
        return check_run_setting(name, table.get(key.name, key.default), name=key.path, where=where)

    backend = setting("backend", data)
    scheduler = data.get("scheduler")
    if scheduler is not None:
        scheduler = setting("scheduler", data)
        if backend != "dask":
            raise SpecError(f"{where}: scheduler = {show(scheduler)} is only used with backend = \"dask\" "
                            f"(backend is {show(backend)})")
    spec = RunSpec(
        name=check_run_name(data.get("name", path.stem), where=where), problem=problem, algorithm=alg["name"],
        pop_size=setting("pop_size", alg), generations=setting("generations", term), seed=setting("seed", data),
        n_jobs=setting("n_jobs", data), backend=backend, scheduler=scheduler, elitism=setting("elitism", alg),
        local_maxiter=setting("local_maxiter", local), local_start=start,
        fd_step=_run_key(where, local, "local.fd_step"),
        local_xtol_g=_run_key(where, local, "local.xtol_g", hi=problem.max_g),
        hv_ref=hv_ref, description=_run_key(where, data, "description"), sweep=sweep,
        local_method=local_method, local_step=_run_key(where, local, "local.step"),
        options=RUN_KEYS.read_options(data, where),
    )
    if local and "local" not in ALGORITHMS[spec.algorithm].stages:  # after the values: each is named first
        raise SpecError(f"{where}: [local] is for the local stage of algorithm.name = \"hybrid\" or \"gradient\" "
                        f"({show(spec.algorithm)} has none)")
    if problem.skip_infeasible_objectives and spec.algorithm not in SKIPPING_ALGORITHMS:
        raise SpecError(f"{where}: search.skip_infeasible_objectives = true in problem {show(problem.name)} is for "
                        f"algorithm {' or '.join(SKIPPING_ALGORITHMS)}, which ranks infeasible designs by their "
                        f"violation alone (algorithm.name is {show(spec.algorithm)})")
    return spec

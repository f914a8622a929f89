"""Every key of a problem spec and a run spec, declared once: its TOML path, type, dimension,
default, bounds or choices and a one-line help (OpenMDAO ``options.declare`` style).

:mod:`.specs` reads the simple scalar keys through :meth:`Key.check` (so their validation and
messages follow the declared bounds), takes the defaults of ``ProblemSpec`` and ``RunSpec`` from
here (:func:`spec_field`) and derives the allowed keys of every table from the declared paths.
``docs/specs.md`` is rendered from these tables (:func:`render_spec_keys_markdown`,
``python docs/make_specs.py``).

The fingerprint rule is declared at the fields of the spec dataclasses (:func:`spec_field`):
a field whose value equals its declared ``omit`` value is left out of ``to_dict()`` and so of
the fingerprint. Fields older than the rule are ``omit=ALWAYS`` (always recorded, as the
archives hold them) or name the value the archives that predate them ran with; any new field,
and any key declared without a field of its own (it lands in ``options``), is left out while it
holds its default: adding a key never changes an existing archive's fingerprint.
"""

from __future__ import annotations

import contextlib
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping

from ..actuators.reset import ACTUATORS, PLASTIC_LIMIT
from ..errors import SpecError
from ..fab.robust import DEFAULT_BIAS_STEP, MAX_YIELD_SAMPLES, YIELD_ESTIMATORS, WaferScatter
from ..model.air import MIN_PRESSURE
from ..model.dynamics.simulate import CRITERIA, DEFAULT_CRITERION, MAX_FRICTION
from ..model.gas_damping import SUBSTRATE_GAP
from ..model.pulses import MAX_PULSE_DURATION, MIN_PULSE_DURATION, PULSE_SHAPES
from ..model.threshold import SEARCH_METHODS
from ..units import DIMENSIONS, check_address, check_number, show
from .algorithms import ALGORITHMS, INITIAL_SAMPLINGS, LOCAL_METHODS, PATTERN_MIN_STEP
from .objectives import OBJECTIVES
from .screening import SCREENS

__all__ = ["Key", "KeyTable", "PROBLEM_KEYS", "RUN_KEYS", "REQUIRED", "ALWAYS", "spec_field", "record",
           "omission_values", "omitted", "render_spec_keys_markdown", "MAX_G", "MAX_FRICTION_VALUES",
           "MAX_SWEEP_POINTS", "MAX_PULSE_DURATIONS", "MAX_SPREAD_BIASES", "MIN_BIAS_STEP", "MAX_FAB_LENGTH",
           "BACKENDS"]

# ---- limits: far beyond any real run, they keep a typo from asking for gigabytes or years ----
#: largest amplitude (g) of a threshold search, a target or a simulation
MAX_G = 1e6
MAX_FRICTION_VALUES = 64
MAX_SWEEP_POINTS = 100_000
#: most pulse durations one problem evaluates thresholds at
MAX_PULSE_DURATIONS = 16
#: most biases of a threshold_spread grid
MAX_SPREAD_BIASES = 16
#: smallest bias_step (m): the difference must move a threshold far above the 0.01 g search
#: noise (10 nm moves a 100 g sensor by ~0.3 g)
MIN_BIAS_STEP = 10e-9
#: largest etch bias or bias scatter of [fab] (m): far beyond any line width the model takes
MAX_FAB_LENGTH = 1e-3
BACKENDS = ("loky", "dask", "sequential")


class _Marker:
    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return self.name


#: the default of a key that must be given
REQUIRED: Any = _Marker("REQUIRED")
#: ``spec_field(omit=ALWAYS)``: a field every archive records, whatever its value
ALWAYS: Any = _Marker("ALWAYS")
_DEFAULT: Any = _Marker("DEFAULT")

#: kind -> how docs/specs.md names it
KINDS = {"number": "number", "integer": "whole number", "text": "string", "bool": "true or false",
         "address": "scheduler address", "numbers": "list of numbers", "texts": "list of strings",
         "number|numbers": "number or list of numbers", "bounds": "[lower, upper] or \"table4.3\"",
         "value": "number or unit string", "sweep": "list of values or table", "table": "table"}


@dataclass(frozen=True, eq=False)
class Key:
    """One key of a spec file. ``lo``/``hi`` may name another key (``"search.max_g"``): the
    caller then passes the bound, and the docs show the name. ``choices`` may be a live registry
    (a mapping): its keys are the choices at the time of the check. A path part in angle brackets
    (``sweep.<variable>``) stands for any name the code checks itself."""

    path: str
    kind: str
    help: str
    default: Any = REQUIRED
    default_text: str = ""  # the default as the docs show it, when it is not a plain value
    dimension: str = "dimensionless"
    unit: str = ""  # the unit of a plain number, for the docs (g, K)
    lo: float | str | None = None
    hi: float | str | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] | Mapping[str, Any] | None = None
    max_len: int | None = None  # most entries of a list
    field: str | None = None  # the spec field it fills (None: ProblemSpec/RunSpec.options[path])

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"{self.path}: unknown kind {self.kind!r}; one of {', '.join(KINDS)}")
        if self.dimension not in DIMENSIONS:
            raise ValueError(f"{self.path}: unknown dimension {self.dimension!r}")

    @property
    def name(self) -> str:
        """The key inside its table (``target_g`` of ``constraint.target_g``)."""
        return self.path.rsplit(".", 1)[-1]

    @property
    def section(self) -> str:
        """The table holding the key (``constraint``; ``""`` for the top level)."""
        return self.path.rsplit(".", 1)[0] if "." in self.path else ""

    @property
    def pattern(self) -> bool:
        return "<" in self.path

    @property
    def options(self) -> tuple[str, ...]:
        return tuple(self.choices) if self.choices is not None else ()

    @property
    def has_default(self) -> bool:
        return self.default is not REQUIRED

    def limits(self, **given: Any) -> dict[str, Any]:
        """lo, hi, lo_open and hi_open as check_number takes them; ``given`` sets the bounds
        declared as references to other keys (and may override any)."""
        out = {b: given.get(b, getattr(self, b)) for b in ("lo", "hi", "lo_open", "hi_open")}
        for b in ("lo", "hi"):
            if isinstance(out[b], str):
                raise TypeError(f"{self.path}: {b} is {out[b]}: give its value")
        return out

    def check(self, value: Any, *, where: str | None, label: str | None = None, **bounds: Any) -> Any:
        """``value`` checked as this key declares (a number, a whole number, a choice, a bool or
        an address) and converted; refusals are one-line SpecErrors naming ``where``, the key
        (``label``, e.g. ``friction.mu[1]``) and the value. ``bounds`` (lo=..., hi=...) give the
        bounds declared as references to other keys."""
        label = label or self.path
        if self.kind in ("number", "integer", "numbers", "number|numbers"):
            return check_number(label, value, **self.limits(**bounds), integer=self.kind == "integer",
                                dimension=self.dimension, where=where, error=SpecError, text=False)
        message = None
        if self.kind == "text":
            if not isinstance(value, str):
                message = f"{label} must be a string (got {show(value)})"
            elif self.choices is not None and value not in self.options:
                message = f"{label} = {show(value)}: choose one of {', '.join(self.options)}"
        elif self.kind == "bool":
            if not isinstance(value, bool):
                quoted = isinstance(value, str) and value.strip().lower() in ("true", "false")
                message = (f"{label} = {show(value)} must be true or false"
                           + (" (write it without quotes)" if quoted else ""))
        elif self.kind == "address":
            return check_address(label, value, where=where, error=SpecError)
        else:
            raise TypeError(f"{self.path}: a {self.kind} is checked by its own code")
        if message is not None:
            raise SpecError(f"{where}: {message}" if where else message)
        return value


class KeyTable:
    """The declared keys of one kind of spec file, in declaration order (the docs' order)."""

    def __init__(self, what: str) -> None:
        self.what = what
        self._keys: dict[str, Key] = {}

    def declare(self, path: str, kind: str, help: str, **attrs: Any) -> Key:
        """Declare the key ``path`` (see :class:`Key` for ``attrs``); returns it."""
        if path in self._keys:
            raise ValueError(f"{self.what} key {path} is declared twice")
        key = Key(path, kind, help, **attrs)
        self._keys[path] = key
        return key

    def undeclare(self, path: str) -> None:
        del self._keys[path]

    @contextlib.contextmanager
    def declared(self, path: str, kind: str, help: str, **attrs: Any) -> Iterator[Key]:
        """A key declared for the ``with`` block only (tests)."""
        key = self.declare(path, kind, help, **attrs)
        try:
            yield key
        finally:
            self.undeclare(path)

    def __getitem__(self, path: str) -> Key:
        return self._keys[path]

    def __iter__(self) -> Iterator[Key]:
        return iter(list(self._keys.values()))

    def __contains__(self, path: object) -> bool:
        return path in self._keys

    def default(self, path: str) -> Any:
        return self._keys[path].default

    def by_field(self, name: str) -> Key:
        """The key that fills the spec field ``name``."""
        found = [k for k in self._keys.values() if k.field == name]
        if len(found) != 1:
            raise KeyError(f"{len(found)} {self.what} keys fill the field {name!r}")
        return found[0]

    def allowed(self, section: str) -> set[str]:
        """The names a table may hold: its declared keys and sub-tables (not the <patterns>)."""
        prefix = f"{section}." if section else ""
        out = set()
        for path in self._keys:
            if path.startswith(prefix):
                head = path[len(prefix):].split(".", 1)[0]
                if "<" not in head:
                    out.add(head)
        return out

    def sections(self) -> list[str]:
        """Every table holding keys, in order of first declaration ("" is the top level)."""
        out: list[str] = []
        for key in self._keys.values():
            if key.section not in out:
                out.append(key.section)
        return out

    def unfielded(self) -> list[Key]:
        """The keys that have no spec field of their own: read into the spec's ``options``."""
        return [k for k in self._keys.values() if k.field is None and not k.pattern]

    def read_options(self, data: dict, where: str) -> dict[str, Any]:
        """``{path: value}`` of every key without a field of its own, its default when absent
        (a key without a field is a simple scalar with a default)."""
        out: dict[str, Any] = {}
        for key in self.unfielded():
            table: Any = data
            for part in key.section.split(".") if key.section else ():
                table = table.get(part, {}) if isinstance(table, dict) else {}
            if isinstance(table, dict) and key.name in table:
                out[key.path] = key.check(table[key.name], where=where)
            elif key.has_default:
                out[key.path] = key.default
            else:
                raise SpecError(f"{where}: missing key {key.path}")
        return out


# ---- the fingerprint rule, declared at the fields -------------------------------------------
def spec_field(key: Key | None = None, *, default: Any = _DEFAULT, default_factory: Any = None, omit: Any = _DEFAULT,
               omit_with: str | None = None, hashed: bool = True, hash_omit: Any = _DEFAULT) -> Any:
    """A field of ProblemSpec or RunSpec with its default (the ``key``'s unless given) and its
    place in ``to_dict()`` and the fingerprint:

    * ``omit``: the value at which the field is left out of ``to_dict()`` (and so of the
      fingerprint). By default the field's default: a field added later never changes an
      existing archive's fingerprint. ``ALWAYS``: recorded whatever its value (the fields the
      first archives recorded); another value: the one the archives predating the field ran with.
    * ``omit_with``: also left out whenever the field of that name is.
    * ``hashed=False``: recorded, never hashed (what does not change the results: budgets, names).
    * ``hash_omit``: left out of the fingerprint (not of ``to_dict()``) at that value.

    Without a ``key`` or a default the field is required (and always recorded).
    """
    required = default is _DEFAULT and default_factory is None and key is None
    if default is _DEFAULT and default_factory is None and key is not None:
        default = key.default
    if omit is _DEFAULT:
        omit = ALWAYS if required else default_factory() if default_factory is not None else default
    metadata = {"key": key.path if key is not None else None, "omit": omit, "omit_with": omit_with,
                "hashed": hashed, "hash_omit": hash_omit}
    if required:  # no default: given whenever a spec is made, so always recorded
        return dataclasses.field(metadata=metadata)
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def _same(a: Any, b: Any) -> bool:
    """Equal, a list and a tuple of the same items too."""
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return list(a) == list(b)
    return bool(a == b)


def omitted(spec: Any) -> set[str]:
    """The fields of the dataclass ``spec`` its ``to_dict()`` leaves out (the rule above)."""
    out = set()
    for f in dataclasses.fields(spec):
        omit = f.metadata.get("omit", ALWAYS) if f.metadata else _rule(f)
        if omit is not ALWAYS and _same(getattr(spec, f.name), omit):
            out.add(f.name)
    for f in dataclasses.fields(spec):
        if f.metadata and f.metadata.get("omit_with") in out:
            out.add(f.name)
    return out


def omission_values(cls: type) -> dict[str, Any]:
    """{field: value} a record of the dataclass ``cls`` stands for when it leaves the field out:
    what rebuilds a spec from an archive's ``to_dict()`` (:func:`omitted`'s inverse)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        omit = f.metadata.get("omit", ALWAYS) if f.metadata else _rule(f)
        if omit is not ALWAYS:
            out[f.name] = omit
        elif f.metadata and f.metadata.get("omit_with"):  # left out with another field: its default
            out[f.name] = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[operator]
    return out


def _rule(f: dataclasses.Field) -> Any:
    """A field declared without spec_field: left out at its default (a required field, never)."""
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return ALWAYS


def record(spec: Any) -> dict:
    """``dataclasses.asdict(spec)`` without the fields :func:`omitted` names."""
    d = dataclasses.asdict(spec)
    for name in omitted(spec):
        del d[name]
    return d


def unhashed(spec: Any, d: dict) -> None:
    """Drop from ``d`` (a :func:`record` of ``spec``) the fields the fingerprint leaves out."""
    for f in dataclasses.fields(spec):
        if not f.metadata or f.name not in d:
            continue
        omit = f.metadata.get("hash_omit", _DEFAULT)
        if not f.metadata.get("hashed", True) or (omit is not _DEFAULT and _same(getattr(spec, f.name), omit)):
            del d[f.name]


def options_record(table: KeyTable, options: dict) -> dict:
    """The ``options`` a spec records: only the values that differ from their key's default
    (a key declared later, at its default, is no part of an older archive's record)."""
    return {p: v for p, v in options.items() if not (p in table and _same(v, table.default(p)))}


# ---- the problem spec ------------------------------------------------------------------------
PROBLEM_KEYS = KeyTable("problem spec")
_p = PROBLEM_KEYS.declare
_p("name", "text", "the problem's name: a one-line string of up to 100 characters", default_text="the file's name",
   default=None, field="name")
_p("description", "text", "one line shown in reports", default="", field="description")
_p("criterion", "text", "the latch criterion: \"full\" latches past the tip, \"first-stop\" is the A.2.5 rule of "
   "the thesis numbers", default=DEFAULT_CRITERION, choices=CRITERIA, field="criterion")
_p("objectives", "texts", "what is minimised, in order (one objective: GA; several: NSGA-II)",
   default=("friction_sensitivity",), choices=OBJECTIVES, field="objectives")
_p("variables.<name>", "bounds", "a searched design variable (Table 4.3's or etch_bias) with its SI bounds or "
   "unit strings; at least one", field="variables")
_p("fixed.base", "text", "the named design every other field comes from", default="design2", field="base")
_p("fixed.material", "text", "a material preset (model.design.MATERIALS): \"thesis-optimisation\" (E 160 GPa, "
   "the thesis numbers; what a spec without it means) or \"silicon-110\" (E 169 GPa, <110> silicon)",
   default=None, default_text="none: the base's fields", field="base")
_p("fixed.<field>", "value", "a design field held at this value (SI or a unit string) instead of the base's",
   default_text="the base's", field="base")
_p("pulse.kind", "text", "the shape of the shock pulse; \"sampled\" reads pulse.file", default="half-sine",
   choices=(*PULSE_SHAPES, "sampled"), field="pulse_kind")
_p("pulse.duration", "number|numbers", "the pulse duration; a list evaluates thresholds at each (the first is "
   "the nominal one); not for a sampled pulse", default=5.9e-3, dimension="time", lo=MIN_PULSE_DURATION,
   hi=MAX_PULSE_DURATION, max_len=MAX_PULSE_DURATIONS, field="pulse_duration")
_p("pulse.file", "text", "a CSV file of t, a samples (relative to the problem file), for pulse.kind = \"sampled\"",
   default=None, default_text="none", field="pulse_samples")
_p("friction.mu", "numbers", "friction coefficients; the first is the threshold's, friction_sensitivity takes "
   "the first two", default=(0.3, 0.6), lo=0.0, hi=MAX_FRICTION, max_len=MAX_FRICTION_VALUES, field="mu")
_p("constraint.target_g", "number", "the target threshold at friction.mu[0]", default=100.0, unit="g", lo=0.0,
   lo_open=True, hi=MAX_G, field="target_g")
_p("constraint.window_g", "number", "feasible when |T(mu[0]) - target_g| <= window_g (Eq 4.33); 0 leaves it "
   "unconstrained", default=3.0, unit="g", lo=0.0, hi=MAX_G, field="window_g")
_p("constraint.bias_band", "numbers", "etch biases at which the window must hold too (at friction.mu[0], every "
   "pulse duration): a window that survives the fab's scatter", default=(), default_text="none",
   dimension="length", lo=0.0, hi=MAX_FAB_LENGTH, max_len=MAX_SPREAD_BIASES, field="bias_band")
_p("search.max_g", "number", "the highest amplitude searched; a design that does not latch there is infeasible "
   "(must exceed constraint.target_g)", default=1000.0, unit="g", lo=0.0, lo_open=True, hi=MAX_G, field="max_g")
_p("search.xtol_g", "number", "the precision of the threshold search (below search.max_g)", default=0.01, unit="g",
   lo=0.0, lo_open=True, hi=MAX_G, field="xtol_g")
_p("search.method", "text", "the threshold search: \"margin\" (every archive's), or \"matched\" for criterion "
   "\"full\" (guided by the 1DOF \"full\" event: a third of the simulations, thresholds equally valid to "
   "search.xtol_g)", default="margin", choices=SEARCH_METHODS, field="search_method")
_p("search.screen", "text", "a cheap fidelity that skips the 2DOF evaluation of designs sure to miss the window: "
   "\"none\", or \"1dof-single\" (criterion \"full\"; its rows say fidelity = \"1dof-single\" and are never "
   "feasible; optimize/screening.py)", default="none", choices=SCREENS, field="screen")
_p("search.skip_infeasible_objectives", "bool", "skip the evaluations that feed objectives alone (bias, spread, "
   "yield, closure, reset, survival and second shock unless required) for a design whose nominal thresholds "
   "already miss the window by 1 g or more (g = |T - target| - window >= 1): NSGA-II ranks an infeasible "
   "design by its violation alone, so the search is unchanged; those rows say which were skipped (algorithm "
   "nsga2 only)", default=False,
   field="skip_infeasible_objectives")
_p("fab.bias_step", "number", "half-step of the bias_sensitivity difference", default=DEFAULT_BIAS_STEP,
   dimension="length", lo=MIN_BIAS_STEP, hi=MAX_FAB_LENGTH, field="bias_step")
_p("fab.spread_bias", "numbers", "the etch biases of threshold_spread (each once)", default=(),
   default_text="b0 + 0.5 um", dimension="length", lo=0.0, hi=MAX_FAB_LENGTH, max_len=MAX_SPREAD_BIASES,
   field="spread_biases")
_p("fab.yield.bias_mean", "number", "the wafer's mean etch bias (needed when etch_bias is a variable)",
   default=None, default_text="the design's etch_bias", dimension="length", lo=0.0, hi=MAX_FAB_LENGTH,
   field="scatter")
_p("fab.yield.bias_sigma", "number", "the standard deviation of the wafer's etch bias", dimension="length",
   lo=0.0, lo_open=True, hi=MAX_FAB_LENGTH, field="scatter")
_p("fab.yield.mu", "numbers", "[low, high]: the wafer's friction, uniform between them", lo=0.0, hi=MAX_FRICTION,
   max_len=2, field="scatter")
_WAFER = {f.name: f.default for f in dataclasses.fields(WaferScatter)}
_p("fab.yield.samples", "integer", "Sobol points of the wafer (a power of two)", default=_WAFER["samples"], lo=2,
   hi=MAX_YIELD_SAMPLES, field="scatter")
_p("fab.yield.seed", "integer", "the seed of the wafer's Sobol points", default=_WAFER["seed"], lo=0, hi=2**32 - 1,
   field="scatter")
_p("fab.yield.window_g", "number", "the yield's window around constraint.target_g (below it)", default=None,
   default_text="constraint.window_g", unit="g", lo=0.0, lo_open=True, hi=MAX_G, field="yield_window_g")
_p("fab.yield.estimator", "text", "how the yield is found: \"count\" classifies each wafer sample by simulation "
   "(binomial error); \"surface\" integrates a response surface of T over (bias, mu) from 21 exact thresholds "
   "(fab/robust.py latch_yield_surface); \"contour\" integrates the window's two contours "
   "in the bias over mu, each bracketed by 2DOF runs (criterion \"full\"; fab/contour.py)", default="count",
   choices=YIELD_ESTIMATORS, field="yield_estimator")
_p("reset.actuator", "text", "the thesis actuator of the reset check (a [reset] table turns the check on)",
   default="rotational-thesis",
   choices=ACTUATORS, field="reset")
_p("reset.mu", "number", "the friction the reset works against", default=None, default_text="max(friction.mu)",
   lo=0.0, hi=MAX_FRICTION, field="reset")
_p("reset.peak_temperature_limit", "number", "the actuator's highest allowed temperature, in K or by name: "
   "\"melting\" (1687 K, the electro-thermal model's edge; the thesis limits its thermal actuators by melting, "
   "buckling and fracture, Sections 3.3 and 4.8.1) or \"plastic-onset\" (823.15 K, ~550 C, Section 4.8; "
   "contradicted by the thesis' own V-beam resets, docs/reset-demonstration.md). The default keeps the earlier "
   "specs' meaning; new problems name their limit", default=PLASTIC_LIMIT,
   unit="K", lo=298.0, lo_open=True, hi=1687.0, field="reset")
_p("reset.check_buckling", "bool", "refuse an actuator that buckles", default=True, field="reset")
_p("reset.required", "bool", "a design its actuator cannot reset is infeasible", default=False, field="reset")
_p("second_shock.adhesion", "number", "pull-off force of the latched contact per latch (latchopt.model.second_shock; "
   "a [second_shock] table or the contact_opening objective turns it on)", default=0.0, dimension="force", lo=0.0,
   hi=1.0, field="second_shock")
_p("second_shock.rated_g", "number", "the rated second shock: a forward pulse of this amplitude (the nominal pulse's "
   "shape and length) must leave the latched contact closed", default=0.0, unit="g", lo=0.0, hi=MAX_G,
   field="second_shock")
_p("second_shock.required", "bool", "a design whose contact the rated second shock opens is infeasible (needs "
   "rated_g > 0)", default=False, field="second_shock")
_p("gas_damping.pressure", "number", "the gas pressure around the sensor: the slide film under the proof mass damps "
   "every shock of the evaluation (latchopt.model.gas_damping; a [gas_damping] table turns it on)",
   default=101325.0, dimension="pressure", lo=MIN_PRESSURE, hi=1e7, field="gas_damping")
_p("gas_damping.substrate_gap", "number", "the gap under the proof mass (the 2 um buried oxide, Section 2.3)",
   default=SUBSTRATE_GAP, dimension="length", lo=1e-8, hi=1e-3, field="gas_damping")
_p("closure.shock_factor", "number", "the shock whose electrical closure is timed, as a multiple of T(mu1) "
   "(latchopt.model.closure; a [closure] table or the closure_time objective turns it on)", default=1.2, lo=1.0,
   hi=10.0, field="closure")
_p("closure.dwell", "number", "how long the contact must stay closed to count as closure", default=100e-6,
   dimension="time", lo=0.0, lo_open=True, hi=0.1, field="closure")
_p("survival.reverse_shock_g", "number", "the rated reverse shock on the latched mass, toward the latches "
   "(latchopt.model.survival)", default=0.0, unit="g", lo=0.0, hi=MAX_G, field="survival")
_p("survival.shock_factor", "number", "the forward shock simulated for the landing and the sliding bend, as a "
   "multiple of T(mu1)", default=1.2, lo=1.0, hi=10.0, field="survival")
_p("survival.effective_length_factor", "number", "K of the latch column's Euler load pi^2 E I / (K ll)^2: 2 a free "
   "tip (fixed-free), 0.699 a tip held by a stuck catch (fixed-pinned)", default=2.0, lo=0.1, hi=10.0,
   field="survival")
_p("survival.safety_factor", "number", "the factor on every latch load before the checks", default=1.5, lo=1.0,
   hi=100.0, field="survival")
_p("survival.fracture_stress", "number", "the latch's fracture strength (Section 4.8: 7 GPa for silicon)",
   default=7e9, dimension="pressure", lo=1e6, lo_open=True, hi=1e12, field="survival")
_p("survival.required", "bool", "a design whose latch buckles or breaks is infeasible", default=False,
   field="survival")

# ---- the run spec ----------------------------------------------------------------------------
RUN_KEYS = KeyTable("run spec")
_r = RUN_KEYS.declare
_r("name", "text", "the run's name and its directory runs/NAME/: up to 100 letters, digits, '.', '_' or '-'",
   default=None, default_text="the file's name", field="name")
_r("description", "text", "one line shown in reports", default="", field="description")
_r("problem", "text", "the problem: a problems/*.toml name or a path to one", field="problem")
_r("seed", "integer", "the seed of the search", default=1, lo=0, hi=2**32 - 1, field="seed")
_r("n_jobs", "integer", "parallel workers (capped to the machine when the run starts)", default=2, lo=1, hi=256,
   field="n_jobs")
_r("backend", "text", "where designs are evaluated", default="loky", choices=BACKENDS, field="backend")
_r("scheduler", "address", "the Dask scheduler tcp://HOST:PORT, for backend = \"dask\"", default=None,
   default_text="a local cluster", field="scheduler")
_r("algorithm.name", "text", "the search", choices=ALGORITHMS, field="algorithm")
_r("algorithm.pop_size", "integer", "the population", default=100, lo=2, hi=100_000, field="pop_size")
# MATLAB's ga kept an elite of 2 (Section 4.6). pymoo's (mu + lambda) survival keeps the best of
# parents and offspring, so an elite size has no effect there: only the thesis' 2 is accepted, and
# it stays in the fingerprint, as every archive recorded it
_r("algorithm.elitism", "integer", "the thesis GA's elite (MATLAB ga); pymoo's survival is elitist by "
   "construction, so only 2 is accepted", default=2, lo=2, hi=2, field="elitism")
_r("algorithm.initial", "text", "generation 1: \"uniform\" random, or \"window\": designs whose cheap 1DOF "
   "threshold estimate meets constraint.target_g (latchopt.optimize.seeding)", default="uniform",
   choices=INITIAL_SAMPLINGS)
_r("termination.generations", "integer", "generations of the population stage", default=10, lo=0, hi=100_000,
   field="generations")
_r("local.method", "text", "the local stage's search", default="slsqp", choices=LOCAL_METHODS,
   field="local_method")
_r("local.start", "text", "the named design the local stage starts from (needed by a gradient run)", default=None,
   default_text="the best GA design", field="local_start")
_r("local.maxiter", "integer", "iterations of the local stage", default=50, lo=1, hi=100_000, field="local_maxiter")
_r("local.fd_step", "number", "SLSQP's finite-difference step, bound-normalised (local.method = \"slsqp\")",
   default=1e-3, lo=0.0, lo_open=True, hi=0.5, field="fd_step")
_r("local.xtol_g", "number", "the threshold precision of the local stage (below search.max_g)", default=0.002,
   unit="g", lo=0.0, lo_open=True, hi="search.max_g", hi_open=True, field="local_xtol_g")
_r("local.step", "number", "the pattern search's first poll step, bound-normalised (local.method = \"pattern\")",
   default=0.1, lo=PATTERN_MIN_STEP, hi=0.5, field="local_step")
_r("hypervolume.ref", "numbers", "the hypervolume's reference point, one number per objective", default=(),
   default_text="none", max_len=16, field="hv_ref")
_r("sweep.<variable>", "sweep", "the values of a problem variable, inside its bounds: a list or "
   "{start, stop, num}; one or two variables, for algorithm.name = \"sweep\"",
   default_text="none (a sweep run needs one)", max_len=MAX_SWEEP_POINTS, field="sweep")
_r("sweep.<variable>.start", "value", "the first value of an evenly spaced sweep", field="sweep")
_r("sweep.<variable>.stop", "value", "the last value", field="sweep")
_r("sweep.<variable>.num", "integer", "the number of values", default=11, lo=1, hi=MAX_SWEEP_POINTS, field="sweep")
del _p, _r


# ---- docs/specs.md ---------------------------------------------------------------------------
def _number(x: Any) -> str:
    """A value as the docs show it: 1e6 as 1 000 000, 1e-07 as 1e-07."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        x = int(x)
    if isinstance(x, int):
        return f"{x:_}".replace("_", " ") if abs(x) >= 100_000 else str(x)
    return f"{x:g}"


def _default(key: Key) -> str:
    if key.default_text:
        return key.default_text
    if not key.has_default:
        return "required"
    d = key.default
    if isinstance(d, (tuple, list)):
        return "[" + ", ".join(f'"{v}"' if isinstance(v, str) else _number(v) for v in d) + "]"
    if isinstance(d, str):
        return f'"{d}"'
    return _number(d) if d is not None else "none"


def _unit(key: Key) -> str:
    return DIMENSIONS[key.dimension][0] or key.unit


def _allowed(key: Key) -> str:
    if key.choices is not None:
        return ", ".join(f'"{c}"' for c in key.options)
    parts = []
    if key.lo is not None or key.hi is not None:
        lo = "" if key.lo is None else f"{_number(key.lo) if not isinstance(key.lo, str) else key.lo} " \
                                       f"{'<' if key.lo_open else '<='} "
        hi = "" if key.hi is None else f" {'<' if key.hi_open else '<='} " \
                                       f"{_number(key.hi) if not isinstance(key.hi, str) else key.hi}"
        parts.append(f"{lo}x{hi}")
    if key.max_len is not None and key.kind == "sweep":
        parts.append(f"at most {_number(key.max_len)} values, and {_number(key.max_len)} designs in all")
    elif key.max_len is not None and key.kind not in ("number", "integer"):
        parts.append(f"at most {_number(key.max_len)} entries")
    return "; ".join(parts)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _table(table: KeyTable) -> list[str]:
    out: list[str] = []
    for section in table.sections():
        keys = [k for k in table if k.section == section]
        out += ["", f"### {'`[' + section + ']`' if section else 'Top level'}", "",
                "| key | type | unit | default | allowed | description |", "|---|---|---|---|---|---|"]
        for k in keys:
            units = DIMENSIONS[k.dimension][1]
            unit = _unit(k) + (f" (or {', '.join(units[1:])})" if len(units) > 1 else "")
            out.append(f"| `{_cell(k.name)}` | {KINDS[k.kind]} | {_cell(unit)} | {_cell(_default(k))} | "
                       f"{_cell(_allowed(k))} | {_cell(k.help)} |")
    return out


#: the example files shown in docs/specs.md (minimal, shipped)
EXAMPLES = ("problems/friction-sensitivity.toml", "runs/ga-friction.toml")


def render_spec_keys_markdown(root: Path | None = None) -> str:
    """docs/specs.md: what the spec files are, an example of each, a table per section."""
    from ..paths import project_root

    root = root or project_root()
    problem, run = ((root / p).read_text() for p in EXAMPLES)
    lines = [
        "# Problem and run specs",
        "",
        "<!-- Generated by `python docs/make_specs.py` from latchopt/optimize/spec_keys.py; do not edit. -->",
        "",
        "A **problem spec** (`problems/*.toml`) says *what* is evaluated: the design variables and their",
        "bounds, the fixed design, the shock pulse, the friction coefficients, the objectives and the",
        "threshold constraint. A **run spec** (`runs/*.toml`) says *how* a problem is searched: it names",
        "a problem and gives the algorithm, its settings, the budget, the seed and the workers; its",
        "archive is `runs/NAME/`. Both are checked before any simulation: an unknown key, a value of",
        "the wrong type, unit or range is one line naming the file, the key and the value.",
        "",
        "Numbers are SI in the file unless a unit string is given (`\"5.9ms\"`, `\"20um\"`); a quoted",
        "number without a unit is refused. Amplitudes are in g. A key left out takes its default.",
        "The fingerprint of a run (`run.json`) hashes what determines its results; a key added to",
        "latchopt is left out of it while it holds its default, so existing archives keep theirs.",
        "",
        "Two exceptions to \"a key left out takes its default\": a `[reset]` table, even one",
        "holding only defaults, turns the reset check on (its columns join the evaluations, and the",
        "fingerprint changes); and the `local.*` keys of one local method are refused with the other",
        "(`local.step` is for `local.method = \"pattern\"`, `local.fd_step` for `\"slsqp\"`).",
        "",
        f"A problem (`{EXAMPLES[0]}`):",
        "",
        "```toml",
        *problem.rstrip("\n").splitlines(),
        "```",
        "",
        f"A run of it (`{EXAMPLES[1]}`):",
        "",
        "```toml",
        *run.rstrip("\n").splitlines(),
        "```",
        "",
        "## Problem spec keys",
        *_table(PROBLEM_KEYS),
        "",
        "## Run spec keys",
        *_table(RUN_KEYS),
    ]
    return "\n".join(lines) + "\n"

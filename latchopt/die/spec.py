"""A ladder spec: the threshold levels of one die, their bins, the die's scatter and the search.

"If several sensors with different threshold levels are provided, the acceleration seen by the
system can be classified into one of several bins" (Section 1.1); each packaged die of the
thesis holds two sensors of different levels (Fig 2.10; Designs 1 and 2 are 50 and 100 g,
Table 4.1). A ladder spec (TOML) says::

    name = "ladder-25-400"
    levels_g = [25, 50, 100, 200, 400]    # the thresholds (g), increasing
    # bins_g = [17.7, 35.4, 70.7, ...]    # or the N + 1 bin edges (g); with levels_g each bin holds one
    guard = 0.1                           # a guard band between bins, as a fraction of the edge
    max_bin_probability = 0.01            # the die chosen from the die-level front
    criterion = "full"
    material = "silicon-110"
    axes = ["x", "y"]                     # optional: each level also rotated by 90 deg, the second axis
    [pulse]    kind = "half-sine", duration = "5.9ms"
    [scatter]  bias_mean = "1um", die_sigma = "0.3um", within_die_sigma = "0.05um", mu = [0.55, 0.8]
               angle_sigma = "2deg"       # optional: the die's misalignment to the shock, in the plane
    [search]   pop_size = 20, generations = 10, seed = 1, n_jobs = 2     (per level)
    [levels.400]  Wf = ["8um", "20um"]    # a level's own box (default Table 4.3)

**Bins.** Without ``bins_g`` the edges between two levels are their geometric mean (the levels
of a ladder are usually a geometric series: 25, 50, 100 ... g), and the outer edges lie half a
step beyond the end levels on the same log scale. The guard band shrinks every bin at both
ends by the factor 1 + guard / 2, so two neighbouring bins leave a gap of ~guard x the edge
between them: a sensor whose threshold falls in the gap classifies nothing.

**Scatter.** The etch bias of a sensor is b = b0 + b_die + b_within: b_die ~ N(0, die_sigma)
is shared by all the sensors of one die (it varies from die to die, Section 5.1's ~1 um being
the mean), b_within ~ N(0, within_die_sigma) is each sensor's own. Friction mu ~ U(mu_low,
mu_high) is each sensor's own (Sections 3.3 and 5.1 measured the range across devices and
conditions). One sensor alone thus sees b ~ N(b0, sqrt(die_sigma^2 + within_die_sigma^2)): the
wafer of the per-level searches (:meth:`DieScatter.sensor_scatter`). ``angle_sigma`` (default
0) is the die's in-plane misalignment theta ~ N(0, angle_sigma) to the axis of the shock it is to
classify (how the die sits in its package and the package on its board, Section 6.3's "slight
variations in the angle"): one angle for every sensor of a die, as they share the chip.

**Axes.** ``axes = ["x", "y"]`` places every level twice, once rotated by 90 degrees (Section
2.1.1: "by having an array of multiple devices and rotating the orientation, two axes of
sensing ... can be incorporated onto a single chip"). The rotated copy is the same design, with
its own within-die bias and friction; each copy classifies the shock along its own axis and
sees the die's misalignment theta to it. The footprint counts every copy.

Every value is checked before anything runs: one line naming the file, the key and the value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path
from typing import Any

from ..errors import SpecError
from ..model.design import MATERIALS, PHYSICAL_MATERIAL, TABLE_4_3_BOUNDS
from ..model.dynamics.simulate import CRITERIA, MAX_FRICTION
from ..model.pulses import PULSE_SHAPES
from ..units import check_number, one_line, read_toml, show, show_key, toml_value

__all__ = ["DieScatter", "Level", "LadderSpec", "load_ladder", "level_specs", "LADDER_VARIABLES", "MAX_LEVELS",
           "AXES", "MAX_ANGLE_SIGMA"]

#: the searched variables of every level (t does not change the threshold, Section 4.6)
LADDER_VARIABLES = ("Lf", "Wf", "Hm", "wl", "ll")
#: most levels on one die (the thesis' die holds 2; a 10-bin ladder is already a long search)
MAX_LEVELS = 12
#: the highest threshold searched, as a multiple of a bin's upper edge
MAX_G_FACTOR = 4.0
_KEYS = {"name", "description", "levels_g", "bins_g", "guard", "max_bin_probability", "criterion", "material",
         "pulse", "scatter", "search", "levels", "axes"}
#: the sensing axes a die may carry: along x, and x with a copy rotated by 90 degrees
AXES = (("x",), ("x", "y"))
#: the largest die misalignment sigma (rad): the check's angle grid reaches 4 sigma, and beyond
#: ~50 degrees the near latch of Design 2-like sensors self-locks (docs/ladder.md)
MAX_ANGLE_SIGMA = math.radians(10.0)
_SEARCH = {"pop_size": (20, 2, 10_000), "generations": (10, 1, 10_000), "seed": (1, 0, 2**32 - 1),
           "n_jobs": (2, 1, 512)}
_MAX_G = 1e5  # a level above this is no shock sensor's (the searches reach MAX_G_FACTOR x it)
_MIN_G = 0.1  # nor one below this (the searches' 0.01 g precision)


@dataclass(frozen=True)
class DieScatter:
    """The etch bias b = b0 + b_die + b_within (m; die-to-die and within-die standard
    deviations) and the friction mu ~ U(mu_low, mu_high) of each sensor."""

    bias_mean: float  # m: b0, the expected bias of a die
    die_sigma: float  # m: shared by the sensors of one die
    within_sigma: float  # m: each sensor's own
    mu_low: float
    mu_high: float
    angle_sigma: float = 0.0  # rad: the die's in-plane misalignment to the shock, shared by its sensors

    @property
    def sensor_sigma(self) -> float:
        """The standard deviation (m) of one sensor's bias over the wafer."""
        return math.hypot(self.die_sigma, self.within_sigma)

    @property
    def mu_mid(self) -> float:
        return 0.5 * (self.mu_low + self.mu_high)


@dataclass(frozen=True)
class Level:
    """One sensor of the die: its threshold level (g), its bin [low_g, high_g] after the guard
    bands, and its design box (variable, low m, high m)."""

    level_g: float
    low_g: float
    high_g: float
    box: tuple[tuple[str, float, float], ...]

    @property
    def label(self) -> str:
        """The level's folder name: ``level-25g``."""
        return f"level-{self.level_g:g}g".replace("+", "")

    @property
    def centre_g(self) -> float:
        """The middle of the bin: the per-level yield is of centre +- half-width."""
        return 0.5 * (self.low_g + self.high_g)

    @property
    def half_width_g(self) -> float:
        return 0.5 * (self.high_g - self.low_g)


@dataclass(frozen=True)
class LadderSpec:
    """A validated ladder spec (see the module docstring); SI inside, g for accelerations."""

    name: str
    description: str
    path: Path
    levels: tuple[Level, ...]
    edges_g: tuple[float, ...]  # the N + 1 bin edges before the guard bands
    guard: float
    max_bin_probability: float
    criterion: str
    material: str
    pulse_kind: str
    pulse_duration: float  # s
    scatter: DieScatter
    pop_size: int
    generations: int
    seed: int
    n_jobs: int
    axes: tuple[str, ...] = ("x",)

    @property
    def sensors(self) -> int:
        """The sensors on the die: every level once per axis."""
        return len(self.levels) * len(self.axes)


def _edges(where: str, levels: list[float]) -> list[float]:
    if len(levels) < 2:
        raise SpecError(f"{where}: levels_g = {show(levels)} has one level: give its bin as bins_g = [low, high]")
    inner = [math.sqrt(a * b) for a, b in pairwise(levels)]
    first = levels[0] ** 2 / inner[0]  # half a step below, on the log scale
    last = levels[-1] ** 2 / inner[-1]
    return [first, *inner, last]


def _numbers(where: str, key: str, value: Any) -> list[float]:
    if not isinstance(value, list):
        raise SpecError(f"{where}: {key} must be a list of accelerations in g, got {show(value)}")
    if not value:
        raise SpecError(f"{where}: {key} = [] is an empty ladder: give the levels, e.g. [50, 100]")
    if len(value) > MAX_LEVELS + 1:
        raise SpecError(f"{where}: {key} has {len(value)} entries; a die takes at most {MAX_LEVELS} levels")
    out = [check_number(f"{key}[{i}]", v, lo=_MIN_G, hi=_MAX_G, where=where, error=SpecError, text=False)
           for i, v in enumerate(value)]
    for i in range(1, len(out)):
        if not out[i] > out[i - 1]:
            raise SpecError(f"{where}: {key} = {show(value)} must increase ({key}[{i}] = {show(value[i])} is not "
                            f"above {show(value[i - 1])})")
    return out


def _box(where: str, label: str, table: Any) -> tuple[tuple[str, float, float], ...]:
    if not isinstance(table, dict):
        raise SpecError(f"{where}: levels.{label} must be a table of design bounds, got {show(table)}")
    unknown = sorted(show_key(k) for k in table if k not in LADDER_VARIABLES)
    if unknown:
        raise SpecError(f"{where}: [levels.{label}] has unknown key(s) {', '.join(unknown)}; allowed: "
                        f"{', '.join(LADDER_VARIABLES)}")
    box = []
    for v in LADDER_VARIABLES:
        if v not in table:
            box.append((v, *TABLE_4_3_BOUNDS[v]))
            continue
        pair = table[v]
        if not (isinstance(pair, list) and len(pair) == 2):
            raise SpecError(f"{where}: levels.{label}.{v} must be [low, high] lengths (\"1mm\"), got {show(pair)}")
        lo, hi = (check_number(f"levels.{label}.{v}[{i}]", x, lo=1e-7, hi=0.1, dimension="length", where=where,
                               error=SpecError, text=False) for i, x in enumerate(pair))
        if not lo < hi:
            raise SpecError(f"{where}: levels.{label}.{v} = {show(pair)} must be [low, high] with low < high")
        box.append((v, lo, hi))
    return tuple(box)


def _search(where: str, table: Any) -> dict[str, int]:
    if not isinstance(table, dict):
        raise SpecError(f"{where}: search must be a table ([search]), got {show(table)}")
    unknown = sorted(show_key(k) for k in table if k not in _SEARCH)
    if unknown:
        raise SpecError(f"{where}: [search] has unknown key(s) {', '.join(unknown)}; allowed: {', '.join(_SEARCH)}")
    return {k: check_number(f"search.{k}", table.get(k, d), lo=lo, hi=hi, integer=True, where=where,
                            error=SpecError, text=False) for k, (d, lo, hi) in _SEARCH.items()}


def _scatter(where: str, table: Any) -> DieScatter:
    if not isinstance(table, dict):
        raise SpecError(f"{where}: scatter must be a table ([scatter]), got {show(table)}")
    needed = ("bias_mean", "die_sigma", "within_die_sigma", "mu")
    allowed = (*needed, "angle_sigma")
    unknown = sorted(show_key(k) for k in table if k not in allowed)
    if unknown:
        raise SpecError(f"{where}: [scatter] has unknown key(s) {', '.join(unknown)}; allowed: {', '.join(allowed)}")
    missing = [k for k in needed if k not in table]
    if missing:
        raise SpecError(f"{where}: [scatter] needs {', '.join(missing)} (e.g. bias_mean = \"1um\", die_sigma = "
                        "\"0.3um\", within_die_sigma = \"0.05um\", mu = [0.55, 0.8])")

    def length(key: str, lo_open: bool) -> float:
        return check_number(f"scatter.{key}", table[key], lo=0.0, lo_open=lo_open, hi=1e-4, dimension="length",
                            where=where, error=SpecError, text=False)

    mean, die, within = length("bias_mean", False), length("die_sigma", True), length("within_die_sigma", False)
    mu = table["mu"]
    if not (isinstance(mu, list) and len(mu) == 2):
        raise SpecError(f"{where}: scatter.mu must be [low, high], got {show(mu)}")
    lo, hi = (check_number(f"scatter.mu[{i}]", m, lo=0.0, hi=MAX_FRICTION, where=where, error=SpecError, text=False)
              for i, m in enumerate(mu))
    if not lo < hi:
        raise SpecError(f"{where}: scatter.mu = {show(mu)} must be [low, high] with low < high")
    given = table.get("angle_sigma", "0deg")
    if not isinstance(given, str) and given != 0:  # a bare 2 would be 2 rad: say which unit
        raise SpecError(f"{where}: scatter.angle_sigma = {show(given)} needs its unit: write \"2deg\" or "
                        "\"0.035rad\"")
    angle = check_number("scatter.angle_sigma", given, lo=0.0, hi=MAX_ANGLE_SIGMA, dimension="angle", where=where,
                         error=SpecError, text=False)
    return DieScatter(mean, die, within, lo, hi, angle)


def _axes(where: str, value: Any) -> tuple[str, ...]:
    if isinstance(value, list) and tuple(value) in AXES:
        return tuple(value)
    raise SpecError(f"{where}: axes = {show(value)}: give [\"x\"] (one axis) or [\"x\", \"y\"] (every level also "
                    "rotated by 90 deg)")


def load_ladder(path: str | Path) -> LadderSpec:
    """Read and check a ladder spec (the module docstring); a :class:`SpecError` naming the file
    and the key otherwise."""
    path = Path(path)
    where = one_line(str(path))
    data = read_toml(path, what="ladder spec", error=SpecError)
    unknown = sorted(show_key(k) for k in data if k not in _KEYS)
    if unknown:
        raise SpecError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(_KEYS))}")
    from ..optimize.specs import check_run_name

    if "name" not in data:
        raise SpecError(f"{where}: a ladder needs a name (name = \"ladder-25-400\")")
    name = check_run_name(data["name"], where=where)
    description = data.get("description", "")
    if not (isinstance(description, str) and description.isprintable() and len(description) <= 300):
        raise SpecError(f"{where}: description must be one printable line of text, got {show(description)}")
    if "levels_g" not in data and "bins_g" not in data:
        raise SpecError(f"{where}: an empty ladder: give levels_g = [...] (the thresholds, g) or bins_g = [...] "
                        "(the bin edges, g)")
    levels = _numbers(where, "levels_g", data["levels_g"]) if "levels_g" in data else None
    if "bins_g" in data:
        edges = _numbers(where, "bins_g", data["bins_g"])
        if len(edges) < 2:
            raise SpecError(f"{where}: bins_g = {show(data['bins_g'])} needs at least two edges (one bin)")
        if levels is None:
            levels = [math.sqrt(a * b) for a, b in pairwise(edges)]
        for a, b in pairwise(edges):
            inside = [x for x in levels if a < x < b]
            if len(inside) != 1:
                what = "no level" if not inside else f"{len(inside)} levels ({', '.join(f'{x:g}' for x in inside)} g)"
                raise SpecError(f"{where}: the bin [{a:g}, {b:g}] g of bins_g holds {what}: each bin holds one of "
                                f"levels_g = {show(data.get('levels_g'))}")
        if len(edges) - 1 != len(levels):
            raise SpecError(f"{where}: bins_g has {len(edges) - 1} bins for {len(levels)} levels; give N + 1 edges")
    else:
        assert levels is not None
        if len(levels) > MAX_LEVELS:
            raise SpecError(f"{where}: levels_g has {len(levels)} levels; a die takes at most {MAX_LEVELS}")
        edges = _edges(where, levels)
    guard = check_number("guard", data.get("guard", 0.0), lo=0.0, hi=1.0, hi_open=True, where=where,
                         error=SpecError, text=False)
    shrink = 1.0 + guard / 2
    bins = [(a * shrink, b / shrink) for a, b in pairwise(edges)]
    for level, (lo, hi) in zip(levels, bins, strict=True):
        if not lo < level < hi:
            raise SpecError(f"{where}: guard = {show(data.get('guard'))} leaves the level {level:g} g outside its bin "
                            f"[{lo:.4g}, {hi:.4g}] g; give a smaller guard")
    p_max = check_number("max_bin_probability", data.get("max_bin_probability", 0.01), lo=0.0, lo_open=True, hi=1.0,
                         hi_open=True, where=where, error=SpecError, text=False)
    criterion = data.get("criterion", "full")
    if not isinstance(criterion, str) or criterion not in CRITERIA:
        raise SpecError(f"{where}: criterion = {show(criterion)}: choose one of {', '.join(CRITERIA)}")
    material = data.get("material", PHYSICAL_MATERIAL)
    if not isinstance(material, str) or material not in MATERIALS:
        raise SpecError(f"{where}: material = {show(material)}: choose one of {', '.join(MATERIALS)}")
    pulse = data.get("pulse", {})
    if not isinstance(pulse, dict) or set(pulse) - {"kind", "duration"}:
        raise SpecError(f"{where}: [pulse] takes kind and duration, got {show(pulse)}")
    kind = pulse.get("kind", "half-sine")
    if not isinstance(kind, str) or kind not in PULSE_SHAPES:
        raise SpecError(f"{where}: pulse.kind = {show(kind)}: choose one of {', '.join(PULSE_SHAPES)}")
    duration = check_number("pulse.duration", pulse.get("duration", "5.9ms"), lo=1e-6, hi=1.0, dimension="time",
                            where=where, error=SpecError, text=False)
    if "scatter" not in data:
        raise SpecError(f"{where}: a ladder needs a [scatter] table (bias_mean, die_sigma, within_die_sigma, mu)")
    scatter = _scatter(where, data["scatter"])
    search = _search(where, data.get("search", {}))
    boxes_table = data.get("levels", {})
    if not isinstance(boxes_table, dict):
        raise SpecError(f"{where}: levels must be a table of per-level boxes ([levels.25]), got {show(boxes_table)}")
    labels = {f"{x:g}": x for x in levels}
    stray = sorted(show_key(k) for k in boxes_table if k not in labels)
    if stray:
        raise SpecError(f"{where}: [levels] names level(s) {', '.join(stray)} g that the ladder does not have "
                        f"({', '.join(labels)})")
    out = []
    seen: dict[str, int] = {}
    for i, level in enumerate(levels):  # each level has a folder (level-<L>g) and a [levels.<L>] box
        label = f"{level:g}"
        if label in seen:
            raise SpecError(f"{where}: levels_g[{seen[label]}] and levels_g[{i}] ({levels[seen[label]]!r} and "
                            f"{level!r} g) both name the folder level-{label}g: give levels that differ in 6 "
                            "significant digits")
        seen[label] = i
    for level, (lo, hi) in zip(levels, bins, strict=True):
        box = _box(where, f"{level:g}", boxes_table.get(f"{level:g}", {}))
        narrowest = min(b[1] for b in box if b[0] in ("Wf", "wl"))
        if scatter.bias_mean >= narrowest:
            raise SpecError(f"{where}: scatter.bias_mean = {scatter.bias_mean * 1e6:g} um leaves no line of the "
                            f"{level:g} g box (its narrowest width is {narrowest * 1e6:g} um)")
        out.append(Level(level, lo, hi, box))
    axes = _axes(where, data.get("axes", ["x"]))
    return LadderSpec(name, description, path, tuple(out), tuple(edges), guard, p_max, criterion, material, kind,
                      duration, scatter, **search, axes=axes)


def level_specs(spec: LadderSpec, level: Level) -> tuple[str, str]:
    """The problem and run specs (TOML text) of one level's search.

    Two objectives: the bin loss (the ``yield`` objective's 1 - Y, Y the probability that the
    sensor's threshold lies in its bin over one sensor's scatter, estimated by the response
    surface of :func:`latchopt.fab.robust.latch_yield_surface`) and the footprint, by NSGA-II
    from a generation 1 aimed at the bin's middle. No window constraint: the bin is the aim.
    """
    s = spec.scatter
    variables = "\n".join(f"{v} = {toml_value([lo, hi])}" for v, lo, hi in level.box)
    name = f"{spec.name}-{level.label}"
    problem = f"""# Written by `python -m latchopt ladder` from {spec.path.name}: {level.level_g:g} g of {spec.name}.
name = {toml_value(name)}
description = {toml_value(f"{spec.name}: {level.level_g:g} g in [{level.low_g:.4g}, {level.high_g:.4g}] g; "
                          "minimise the bin loss and the footprint")}
objectives = ["yield", "footprint"]
criterion = {toml_value(spec.criterion)}

[variables]  # m
{variables}

[fixed]
base = "design2"
material = {toml_value(spec.material)}
etch_bias = {toml_value(s.bias_mean)}  # m: the expected bias; the nominal threshold is of the as-built design

[fab.yield]  # one sensor's scatter: the die's and its own bias together (docs/ladder.md)
bias_mean = {toml_value(s.bias_mean)}
bias_sigma = {toml_value(s.sensor_sigma)}
mu = {toml_value([s.mu_low, s.mu_high])}
samples = 32
seed = {spec.seed}
window_g = {toml_value(level.half_width_g)}  # the bin [{level.low_g:.6g}, {level.high_g:.6g}] g
estimator = "surface"

[pulse]
kind = {toml_value(spec.pulse_kind)}
duration = {toml_value(spec.pulse_duration)}

[friction]
mu = [{toml_value(s.mu_mid)}]

[constraint]
target_g = {toml_value(level.centre_g)}  # the bin's middle
window_g = 0.0  # no window on the nominal threshold: the bin is the aim

[search]
max_g = {toml_value(max(MAX_G_FACTOR * level.high_g, 1000.0))}
"""
    run = f"""# Written by `python -m latchopt ladder`; extend with that command and --generations N.
problem = "problem.toml"
name = {toml_value(name)}
seed = {spec.seed}
n_jobs = {spec.n_jobs}

[algorithm]
name = "nsga2"
pop_size = {spec.pop_size}
initial = "window"  # generation 1 aimed at the bin's middle by the 1DOF estimate

[termination]
generations = {spec.generations}
"""
    return problem, run

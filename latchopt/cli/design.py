"""``design``: from a datasheet target to a checked design, in one command.

    python -m latchopt design --threshold 250g --pulse half-sine:2ms [--tolerance 5g] [--bias 1um]
        [--mu 0.3,0.6] [--minimise footprint[,friction_sensitivity,...]] [--out DIR]

It writes the problem and run specs it uses into DIR (``problem.toml``, ``run.toml``), runs the
search into ``DIR/run/`` (an archive like any other: ``python -m latchopt run DIR/run.toml
--out DIR/run --generations N`` extends it, and the same ``design`` command resumes it), and
ends with the datasheet of the chosen design (single objective) or of each end of the front
(:mod:`latchopt.report.datasheet`), printed and written to ``DIR/datasheet.json`` and
``DIR/datasheet.png``.

* The search runs under the full criterion (``--criterion first-stop`` gives the thesis rule)
  over the Table 4.3 box, with generation 1 aimed at the target (``[algorithm] initial =
  "window"``, :mod:`latchopt.optimize.seeding`).
* ``--bias``: every threshold is of the as-built design (``[fixed] etch_bias``), and the
  datasheet gives the band over the bias +- 0.5 um.
* Every input is checked before anything is written: one line and status 2 otherwise.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

from ..errors import InputError, LatchoptError
from ..model.design import MATERIALS, PHYSICAL_MATERIAL
from ..model.dynamics.simulate import CRITERIA, MAX_FRICTION
from ..model.pulses import PULSE_SHAPES
from ..report.datasheet import BAND_HALF_WIDTH
from ..units import parse_quantity, show, show_path
from ..units import toml_value as _toml
from .common import ProgressLine, UserError, check_run_dir, emit, json_ready, parse_pulse

__all__ = ["add_commands"]

#: the design box: Table 4.3 (the thesis' optimisation bounds)
VARIABLES = ("Lf", "Wf", "Hm", "wl", "ll")
#: --tolerance without a value: a fraction of the threshold (250 g -> 5 g)
DEFAULT_TOLERANCE = 0.02
#: the search's default budget: ~3 min on 2 cores for a 250 g, 2 ms target under "full"
DEFAULT_POP_SIZE = 24
DEFAULT_GENERATIONS = 10
#: one objective: the GA, then a pattern search from its best design of this many polls (the
#: GA's offspring rarely stay inside a +-2 % window; at 250 g, 2 ms the pattern search took the
#: footprint from 4.27 to 3.93 mm^2, docs/design.md)
DEFAULT_POLLS = 30
#: highest threshold searched, as a multiple of the target (a design that does not latch there
#: is infeasible)
MAX_G_FACTOR = 4.0
#: highest target: its search reaches MAX_G_FACTOR x it, at most the specs' 1e6 g
MAX_THRESHOLD_G = 1e6 / MAX_G_FACTOR


def add_commands(sub) -> None:
    p = sub.add_parser("design", help="from a datasheet target to a checked design: specs, search, datasheet")
    p.add_argument("--threshold", required=True, metavar="G", help="the threshold to latch at: 250g (or 250)")
    p.add_argument("--tolerance", default=None, metavar="G",
                   help=f"the window half-width: 5g [{DEFAULT_TOLERANCE * 100:g} %% of the threshold]")
    p.add_argument("--pulse", default="half-sine:5.9ms", metavar="KIND:DURATION",
                   help=f"the shock: {', '.join(PULSE_SHAPES)} with a duration (half-sine:2ms) [half-sine:5.9ms]")
    p.add_argument("--bias", default=None, metavar="LENGTH",
                   help="the expected etch bias (total width lost), e.g. 1um: thresholds are of the as-built "
                        "design [none: as drawn]")
    p.add_argument("--band", default=None, metavar="LENGTH",
                   help=f"with --bias: the window must hold over the bias +- this [{BAND_HALF_WIDTH * 1e6:g}um]; "
                        "0 checks the bias alone")
    p.add_argument("--mu", default="0.3,0.6", help="friction coefficients; the window is checked at the first "
                                                   "[0.3,0.6]")
    p.add_argument("--minimise", "--minimize", dest="minimise", default="footprint",
                   help="objectives, comma-separated (footprint, friction_sensitivity, threshold_spread, ...) "
                        "[footprint]")
    p.add_argument("--criterion", default="full", help=f"latch criterion: {' or '.join(CRITERIA)} [full]")
    p.add_argument("--material", default=None, metavar="|".join(MATERIALS),
                   help=f"the material preset [{PHYSICAL_MATERIAL}: E 169 GPa, <110> silicon; thesis-optimisation "
                        "is the thesis' E 160 GPa set]")
    p.add_argument("--no-survival", action="store_true",
                   help="leave out the latch checks (by default a design whose latch buckles or breaks under its "
                        "preload, a reverse shock of the threshold, or its landing is infeasible: docs/survival.md)")
    p.add_argument("--pop-size", type=int, default=None, help=f"population [{DEFAULT_POP_SIZE}]")
    p.add_argument("--generations", type=int, default=None, help=f"generations [{DEFAULT_GENERATIONS}]")
    p.add_argument("--polls", type=int, default=None, dest="local_maxiter",
                   help=f"one objective: pattern-search polls after the GA [{DEFAULT_POLLS}]")
    p.add_argument("--seed", type=int, default=None, help="seed of the search [1]")
    p.add_argument("--n-jobs", type=int, default=None, help="parallel workers [2, capped to the machine]")
    p.add_argument("--name", default=None, help="the design's name [design-<T>g-<pulse>]")
    p.add_argument("--out", default=None, metavar="DIR", help="where the specs, archive and datasheet go "
                                                              "[designs/NAME/]")
    p.add_argument("--fresh", action="store_true", help="start the search over (old results moved aside)")
    p.add_argument("--json", action="store_true", help="print the datasheet as JSON")
    p.set_defaults(func=cmd_design)


def _label(x: float) -> str:
    """A number as a run name takes it: 250 -> '250', 1e5 -> '1e05' (no '+')."""
    return f"{x:g}".replace("+", "")


def _g(option: str, text: str) -> float:
    """An amplitude in g from '250g' or '250' (finite, > 0)."""
    raw = text.strip()
    number = raw[:-1].strip() if raw.endswith("g") else raw
    try:
        value = parse_quantity(number, "dimensionless")
    except InputError:
        raise UserError(f"{option} = {show(text)} is not an acceleration in g (250g or 250)") from None
    if not (math.isfinite(value) and value > 0):
        raise UserError(f"{option} = {show(text)} must be a positive acceleration in g")
    return value


def _length(option: str, text: str, what: str = "") -> float:
    """A length >= 0 (m) from '1um', '0.5um', ..."""
    try:
        value = parse_quantity(text, "length")
    except InputError as exc:
        raise UserError(f"{option} = {show(text)}: {exc}") from None
    if not (math.isfinite(value) and value >= 0):
        raise UserError(f"{option} = {show(text)} must be a length >= 0{what}")
    return value


def _mu(text: str) -> tuple[float, ...]:
    values = []
    for part in text.split(","):
        try:
            v = float(part)
        except ValueError:
            raise UserError(f"--mu = {show(text)}: {show(part.strip())} is not a number") from None
        if not (math.isfinite(v) and 0 <= v <= MAX_FRICTION):
            raise UserError(f"--mu = {show(text)}: {show(part.strip())} must be in [0, {MAX_FRICTION:g}]")
        values.append(v)
    if len(set(values)) != len(values):
        raise UserError(f"--mu = {show(text)} repeats a value")
    if len({f"{v:g}" for v in values}) != len(values):  # the tables name a column per mu by its %g
        alike = ", ".join(f"{v:g}" for v in values)
        raise UserError(f"--mu = {show(text)}: two values look alike in 6 digits ({alike}); give friction "
                        "coefficients that differ in 6 significant digits")
    return tuple(values)


def _objectives(text: str) -> list[str]:
    from ..optimize.objectives import OBJECTIVES

    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise UserError(f"--minimise = {show(text)} names no objective; choose from {', '.join(OBJECTIVES)}")
    for n in names:
        if n not in OBJECTIVES:
            raise UserError(f"--minimise = {show(text)}: unknown objective {show(n)}; choose from "
                            f"{', '.join(OBJECTIVES)}")
    if len(set(names)) != len(names):
        raise UserError(f"--minimise = {show(text)} repeats an objective")
    for n in names:
        if n in NEEDS_A_SPEC:
            raise UserError(f"--minimise = {show(text)}: {n} {NEEDS_A_SPEC[n]}; write a problem spec for it "
                            "(docs/specs.md) and run it with python -m latchopt run")
    return names


#: objectives a design target cannot state on its own
NEEDS_A_SPEC = {"yield": "needs a wafer model ([fab.yield]: bias scatter, friction range)",
                "duration_spread": "needs several pulse durations",
                "reset_margin": "needs a [reset] actuator table"}


def _specs(args) -> tuple[str, str, str, dict]:
    """(name, problem TOML, run TOML, target) from the command line, each value checked."""
    from ..optimize.specs import check_run_name, check_run_setting
    from ..report.datasheet import band_biases

    threshold = _g("--threshold", args.threshold)
    if threshold > MAX_THRESHOLD_G:
        raise UserError(f"--threshold = {show(args.threshold)} must be at most {MAX_THRESHOLD_G:g} g (the search "
                        f"reaches {MAX_G_FACTOR:g} x the target, at most 1e6 g)")
    tolerance = _g("--tolerance", args.tolerance) if args.tolerance is not None else DEFAULT_TOLERANCE * threshold
    if tolerance >= threshold:
        raise UserError(f"--tolerance = {show(args.tolerance)} must be smaller than --threshold = "
                        f"{show(args.threshold)} (a window reaching 0 g is no threshold)")
    pulse = parse_pulse("--pulse", args.pulse)
    if pulse.kind not in PULSE_SHAPES:
        raise UserError(f"--pulse = {show(args.pulse)}: design takes a pulse shape with a duration "
                        f"({', '.join(PULSE_SHAPES)}:DURATION), not a sampled trace")
    mu = _mu(args.mu)
    objectives = _objectives(args.minimise)
    if "friction_sensitivity" in objectives and len(mu) < 2:
        raise UserError(f"--minimise friction_sensitivity needs two --mu values (got --mu = {show(args.mu)})")
    if args.criterion not in CRITERIA:
        raise UserError(f"--criterion = {show(args.criterion)}: choose one of {', '.join(CRITERIA)}")
    from ..model.design import TABLE_4_3_BOUNDS

    narrowest = min(TABLE_4_3_BOUNDS[v][0] for v in ("Wf", "wl"))
    bias = None
    half = BAND_HALF_WIDTH
    if args.band is not None:
        if args.bias is None:
            raise UserError(f"--band = {show(args.band)} is the band around --bias; give --bias too")
        half = _length("--band", args.band)
    if args.bias is not None:
        bias = _length("--bias", args.bias, " (the total width lost)")
        if max(band_biases(bias, half)) > 0.5 * narrowest:
            what = f"--band = {show(args.band)}" if args.band is not None else f"--bias = {show(args.bias)}"
            raise UserError(f"{what}: the band up to {max(band_biases(bias, half)) * 1e6:g} um "
                            f"is beyond half the narrowest line of the box ({narrowest * 1e6:g} um, Table 4.3)")
    settings = {}
    for field, option, default in (("pop_size", "--pop-size", DEFAULT_POP_SIZE),
                                   ("generations", "--generations", DEFAULT_GENERATIONS),
                                   ("seed", "--seed", 1), ("n_jobs", "--n-jobs", 2),
                                   ("local_maxiter", "--polls", DEFAULT_POLLS)):
        value = getattr(args, field)
        settings[field] = check_run_setting(field, default if value is None else value, name=option,
                                            error=UserError)
    if settings["generations"] < 1:
        raise UserError(f"--generations = {settings['generations']}: a design needs at least one generation")
    dur = f"{pulse.duration * 1e3:g}ms"
    if args.name is not None and not args.name:
        raise UserError("--name = '' is empty: give a name, or leave --name out for design-<T>g-<pulse>")
    name = args.name or (f"design-{_label(threshold)}g-{pulse.kind}-{_label(pulse.duration * 1e3)}ms"
                         + (f"-b{_label(bias * 1e6)}um" if bias is not None else ""))
    try:
        name = check_run_name(name, key="--name")
    except LatchoptError as exc:
        raise UserError(str(exc)) from None
    variables = "\n".join(f'{v} = "table4.3"' for v in VARIABLES)
    material = getattr(args, "material", None)
    material = PHYSICAL_MATERIAL if material is None else material
    if material not in MATERIALS:
        raise UserError(f"--material = {show(material)}: choose one of {', '.join(MATERIALS)}")
    fixed = (f'base = "design2"\nmaterial = {_toml(material)}  # docs/specs.md: the E, density and contact of the '
             'material' + (f"\netch_bias = {_toml(bias)}  # m: every threshold is of the as-built design"
                           if bias is not None else ""))
    fab = ""
    if "threshold_spread" in objectives:
        fab = f"\n[fab]\nspread_bias = {_toml(list(band_biases(bias, half)))}  # m: the datasheet's band\n"
    band = ""
    if bias is not None and half > 0:
        others = [b for b in band_biases(bias, half) if b != bias]
        band = f"\nbias_band = {_toml(others)}  # m: the window holds over the bias band too"
    description = f"Latch at {threshold:g} +- {tolerance:g} g ({pulse.kind} {dur}); minimise " + ", ".join(objectives)
    survival = ("" if getattr(args, "no_survival", False) else
                f"\n[survival]  # a latch that buckles or breaks is infeasible (docs/survival.md)\n"
                f"reverse_shock_g = {_toml(threshold)}  # rated: a reverse shock as large as the threshold\n"
                "required = true\n")
    problem = f"""# Written by `python -m latchopt design` ({args.threshold} +- {tolerance:g} g, {pulse.kind} {dur}).
name = {_toml(name)}
description = {_toml(description)}
objectives = {_toml(objectives)}
criterion = {_toml(args.criterion)}

[variables]
{variables}

[fixed]
{fixed}

[pulse]
kind = {_toml(pulse.kind)}
duration = {_toml(pulse.duration)}

[friction]
mu = {_toml(list(mu))}

[constraint]
target_g = {_toml(threshold)}
window_g = {_toml(tolerance)}{band}

[search]
max_g = {_toml(max(MAX_G_FACTOR * threshold, 1000.0))}
{fab}{survival}"""
    algorithm = "hybrid" if len(objectives) == 1 else "nsga2"
    local = (f"\n[local]\nmethod = \"pattern\"  # from the GA's best design, feasibility first\n"
             f"maxiter = {settings['local_maxiter']}\n" if algorithm == "hybrid" else "")
    run = f"""# Written by `python -m latchopt design`: extend with
#   python -m latchopt run run.toml --out run --generations N   (in this folder)
problem = "problem.toml"
name = {_toml(name)}
seed = {settings['seed']}
n_jobs = {settings['n_jobs']}

[algorithm]
name = {_toml(algorithm)}
pop_size = {settings['pop_size']}
initial = "window"  # generation 1 aimed at the target by the 1DOF estimate

[termination]
generations = {settings['generations']}
{local}"""
    target = {"threshold_g": threshold, "tolerance_g": tolerance, "pulse": pulse, "mu": mu,
              "criterion": args.criterion, "bias": bias, "band": half,
              "max_g": max(MAX_G_FACTOR * threshold, 1000.0)}
    return name, problem, run, target


def _write_new(path: Path, text: str) -> None:
    """Write ``path`` atomically, readable by all as the archive's files are."""
    from ..archive.atomic import atomic_write_bytes

    atomic_write_bytes(path, text.encode())


def _check_archive_dir(out: Path) -> None:
    """``DIR/run`` can take the run: absent, an empty directory or a run (as the runner checks)."""
    from ..archive.rundir import RunDirectory

    run = out / "run"
    if run.is_symlink() or (os.path.lexists(run) and not run.is_dir()):
        raise UserError(f"--out {show_path(str(out))}: {show_path(str(run))} is a file or a link, not the run's "
                        "directory; give another --out DIR")
    rd = RunDirectory(run)
    if run.is_dir() and not rd.is_empty() and not rd.exists():
        raise UserError(f"--out {show_path(str(out))}: {show_path(str(run))} is not empty and holds no run; "
                        "nothing was changed; give another --out DIR")


def _differences(old, new) -> str:
    """What differs between the run spec in DIR and the one this command asks for."""
    if old.problem.to_dict() != new.problem.to_dict():
        return f"the specs of another design ({old.problem.description or old.problem.name})"
    diff = [f"{f} {getattr(old, f)} (asked: {getattr(new, f)})" for f in ("pop_size", "seed", "algorithm")
            if getattr(old, f) != getattr(new, f)]
    return "the same design searched with " + (", ".join(diff) or "other run settings")


def _chosen(rd, spec) -> list[tuple[str, dict]]:
    """(why, result row) of the designs the datasheet describes: the best feasible design of a
    single objective, or the feasible front's end in each objective."""
    from ..optimize.objectives import OBJECTIVES, WINDOW_CONSTRAINT_COLUMN

    res = rd.tables.read("result")
    feasible = res[res["feasible"]] if res is not None and not res.empty else None
    if feasible is None or feasible.empty:
        ev = rd.tables.read("evaluations")
        latching = ev[ev["latches"]] if ev is not None and not ev.empty else None
        if latching is None or latching.empty:
            return []
        return [("closest (infeasible)", latching.loc[latching[WINDOW_CONSTRAINT_COLUMN].idxmin()].to_dict())]
    out: list[tuple[str, dict]] = []
    seen: set[tuple] = set()
    for name in spec.problem.objectives:
        col = OBJECTIVES[name].column
        row = feasible.loc[feasible[col].idxmin()].to_dict()
        key = tuple(row[v] for v in spec.problem.variables)
        if key not in seen:
            seen.add(key)
            out.append((f"least {name}" if len(spec.problem.objectives) > 1 else "best", row))
    return out


def cmd_design(args) -> int:
    from argparse import Namespace

    from ..archive.atomic import atomic_write_bytes
    from ..archive.rundir import RunDirectory
    from ..model.design import SensorDesign
    from ..optimize.specs import load_run
    from ..report.datasheet import Target, datasheet, plot_datasheet, summary_lines
    from .runs import cmd_run

    name, problem_text, run_text, tgt = _specs(args)
    out = check_run_dir("--out", args.out) if args.out is not None else Path("designs") / name
    if not args.out:
        check_run_dir("--out", str(out))
    _check_archive_dir(out)
    plot_path = out / "datasheet.png"
    # the specs are checked as `run` will read them before anything is written
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "problem.toml").write_text(problem_text)
        (Path(tmp) / "run.toml").write_text(run_text)
        try:
            new = load_run(str(Path(tmp) / "run.toml"))
        except LatchoptError as exc:  # a combination the options cannot say (each was checked)
            raise UserError(f"design: the problem it would write is refused: {str(exc).replace(tmp + '/', '')}") \
                from None
    problem_path, run_path = out / "problem.toml", out / "run.toml"
    if run_path.exists() or problem_path.exists():
        try:
            old = load_run(str(run_path))
        except LatchoptError as exc:
            raise UserError(f"--out {show_path(str(out))} holds specs that do not load ({exc}); "
                            "give another --out DIR") from None
        if old.fingerprint() != new.fingerprint():
            raise UserError(f"--out {show_path(str(out))} holds {_differences(old, new)}; give another --out DIR, "
                            f"or continue that one with python -m latchopt run {show_path(str(run_path))} --out "
                            f"{show_path(str(out / 'run'))}")
    else:
        out.mkdir(parents=True, exist_ok=True)
        _write_new(problem_path, problem_text)
        _write_new(run_path, run_text)
    # with --json, stdout holds the datasheet alone: the run's lines go to stderr
    with contextlib.redirect_stdout(sys.stderr) if args.json else contextlib.nullcontext():
        code = cmd_run(Namespace(name=str(run_path), out=str(out / "run"), generations=args.generations,
                                 pop_size=None, seed=None, n_jobs=args.n_jobs, backend=None, scheduler=None,
                                 fresh=args.fresh))
    if code != 0:
        return code
    spec = load_run(str(run_path))
    rd = RunDirectory(out / "run")
    chosen = _chosen(rd, spec)
    if not chosen:
        print(f"[{name}] no design latches below {tgt['max_g']:g} g yet; extend the search with --generations N",
              file=sys.stderr if args.json else sys.stdout)
        return 1
    target = Target(tgt["threshold_g"], tgt["tolerance_g"], tgt["pulse"], tgt["mu"], tgt["criterion"], tgt["bias"],
                    spec.problem.xtol_g, tgt["max_g"], tgt["band"])
    sheets = []
    line = ProgressLine(sys.stderr if args.json else sys.stdout)
    start = time.perf_counter()
    for k, (why, row) in enumerate(chosen):
        design = SensorDesign.from_dict({v: float(row[v]) for v in spec.problem.variables},
                                        base=spec.problem.base_design())
        def show_progress(s: str, k: int = k) -> None:
            line(f"[{name}] design {k + 1}/{len(chosen)}: {s}")

        # the precision the archive found this design's thresholds at (the local stage's is finer)
        xtol = float(row.get("xtol_g", spec.problem.xtol_g))
        sheet = datasheet(design, dataclasses.replace(target, xtol_g=xtol), progress=show_progress)
        sheet["chosen_as"] = why
        sheets.append(sheet)
    line.done(f"[{name}] datasheet of {len(sheets)} design{'s' if len(sheets) > 1 else ''} in "
              f"{time.perf_counter() - start:.0f} s")
    doc = {"name": name, "target": {"threshold_g": target.threshold_g, "tolerance_g": target.tolerance_g,
                                    "pulse": {"kind": target.pulse.kind, "duration_s": target.pulse.duration},
                                    "mu": list(target.mu), "criterion": target.criterion, "etch_bias_m": target.bias},
           "run": str(out / "run"), "designs": sheets}
    text = json.dumps(json_ready(doc), indent=2, default=float, allow_nan=False)
    _write_new(out / "datasheet.json", text + "\n")
    png = io.BytesIO()
    plot_datasheet(sheets[0], target, png, title=f"{name}: {sheets[0]['chosen_as']} design")
    atomic_write_bytes(plot_path, png.getvalue())
    if args.json:
        emit(text)
        return 0
    lines = [f"\n[{name}] datasheet ({len(sheets)} design{'s' if len(sheets) > 1 else ''}; "
             f"{out / 'datasheet.json'}, {plot_path}):"]
    for sheet in sheets:
        lines.append(f"-- {sheet['chosen_as']} --")
        lines += ["  " + s for s in summary_lines(sheet, target)]
    if chosen[0][0].startswith("closest"):
        lines.append(_why_infeasible(sheets[0], target))
    emit(*lines)
    return 0


def _why_infeasible(sheet: dict, target) -> str:
    """What the closest design says about the target: the window it would need."""
    mu0 = f"{target.mu[0]:g}"
    ts = [sheet["threshold_g"][mu0]]
    if target.bias is not None and target.band > 0:
        ts += sheet["bias_band"]["threshold_g"][mu0]
    need = max(abs(t - target.threshold_g) for t in ts)
    where = (f" over the etch bias band {', '.join(f'{b * 1e6:g}' for b in sheet['bias_band']['etch_bias_m'])} um"
             if target.bias is not None and target.band > 0 else "")
    fixes = [f"widen --tolerance (to {need:.1f}g)" if need < target.threshold_g else "",
             "narrow --band" if where else "", "extend the search with --generations N"]
    return (f"No design found holds {target.threshold_g:g} +- {target.tolerance_g:g} g{where}; the closest needs "
            f"+- {need:.1f} g: " + ", ".join(f for f in fixes if f) + ".")

"""``actuator`` and ``reset``: the reset actuators against current (Sections 4.7, 4.8, A.2.1), and
whether one of them resets a sensor design (Sections 2.1-2.2).

    python -m latchopt reset --design table4.4 --actuator rotational-thesis [--mu 0.3] [--json]

    python -m latchopt actuator vbeam|rotational [--set NAME=VALUE ...] [--current 0:12mA:13]
                                                  [--variant a2.1|text|conservative] [--ambient air|vacuum]
                                                  [--plot FILE] [--json]

The defaults are the thesis' designs: A.2.1's inputs for the rotational actuator, the
§3.2.1 / Table 4.5 V-beam. ``--current`` is one current or START:STOP:NUM (a unit on any of
START and STOP, mA when bare); ``--json`` prints a list of points with ``current_A``,
``rotation_deg`` (rotational) or ``displacement_m`` (V-beam), ``peak_temperature_K`` and
``power_W``.
"""

from __future__ import annotations

import io
import json
import math
import sys
from typing import Any

import numpy as np

from ..errors import InputError, IntegrationError
from ..units import check_number, one_line, show, split_assignment
from .common import UserError, check_plot_path, emit, json_ready

__all__ = ["add_commands", "parse_currents", "ACTUATOR_KINDS"]

ACTUATOR_KINDS = ("vbeam", "rotational")
#: most points of one current sweep
MAX_CURRENT_POINTS = 10_000
_MAX_CURRENT = 10.0  # A: far beyond any MEMS actuator (they melt at tens of mA)


def _current(option: str, text: str) -> float:
    """A current, mA when bare (the thesis' unit), A with a unit."""
    text = text.strip()
    if text and (text[-1].isdigit() or text[-1] == "."):
        text += "mA"
    return check_number(option, text, lo=0.0, hi=_MAX_CURRENT, dimension="current", error=UserError)


def parse_currents(option: str, text: str) -> list[float]:
    """``"5mA"`` or ``"0:12mA:13"`` (START:STOP:NUM; STOP's unit applies to a bare START)."""
    if not isinstance(text, str) or not text.strip():
        raise UserError(f"{option} = {show(text)} must be a current (5mA) or START:STOP:NUM (0:12mA:13)")
    parts = text.split(":")
    if len(parts) == 1:
        return [_current(option, parts[0])]
    if len(parts) != 3:
        raise UserError(f"{option} = {show(text)} must be a current (5mA) or START:STOP:NUM (0:12mA:13)")
    start, stop, num = parts
    unit = stop.strip().lstrip("0123456789.eE+-")
    lo = _current(option, start + unit if start.strip() and (start.strip()[-1].isdigit()) else start)
    hi = _current(option, stop)
    n = check_number(f"{option} NUM", num, lo=1, hi=MAX_CURRENT_POINTS, integer=True, error=UserError)
    if n > 1 and not lo < hi:
        raise UserError(f"{option} = {show(text)}: START must be below STOP")
    return [float(c) for c in np.linspace(lo, hi, n)]


def _actuator(kind: str, sets: list[str] | None):
    from ..actuators.rotational import RotationalActuator
    from ..actuators.vbeam import VBeamActuator

    changes: dict[str, Any] = {}
    for text in sets or []:
        try:
            field, value = split_assignment(text)
        except InputError as exc:
            raise UserError(one_line(f"--set {text}: {exc}")) from None
        changes[field] = value
    try:
        if kind == "vbeam":
            if "angle_degrees" in changes and "angle" in changes:
                raise UserError("--set angle_degrees and --set angle give the same angle twice: give one")
            degrees = changes.pop("angle_degrees", None)
            base = VBeamActuator() if degrees is None else VBeamActuator.from_degrees(degrees)
            return base.replace(**changes)
        return RotationalActuator().replace(**changes)
    except InputError as exc:
        raise UserError(one_line(f"--set {' '.join(sets or [])}: {exc}")) from None


#: the fields a --sweep may vary, with their dimension
SWEEP_FIELDS = {"length": "length", "width": "length", "height": "length", "gap": "length", "offset": "length",
                "yoke_length": "length"}


def parse_sweep(text: str) -> tuple[str, list[float]]:
    """``FIELD=START:STOP:NUM`` (START and STOP with units, or SI) of a rotational actuator field."""
    try:
        field, spec = split_assignment(text, "--sweep")
    except InputError as exc:
        raise UserError(one_line(str(exc))) from None
    if field not in SWEEP_FIELDS:
        raise UserError(f"--sweep {show(text)}: {show(field)} is not a sweepable field; use one of "
                        f"{', '.join(SWEEP_FIELDS)}")
    parts = spec.split(":")
    if len(parts) != 3:
        raise UserError(f"--sweep {show(text)} must be FIELD=START:STOP:NUM (length=100um:800um:8)")
    lo, hi = (check_number(f"--sweep {field}", v, lo=0.0, lo_open=True, hi=1.0, dimension=SWEEP_FIELDS[field],
                           error=UserError) for v in parts[:2])
    n = check_number(f"--sweep {field} NUM", parts[2], lo=1, hi=1000, integer=True, error=UserError)
    if n > 1 and not lo < hi:
        raise UserError(f"--sweep {show(text)}: START must be below STOP")
    return field, [float(v) for v in np.linspace(lo, hi, n)]


def _study(actuator, sweeps: list[tuple[str, list[float]]], power: float | None, current: float | None,
           args) -> list[dict]:
    """Section 4.8.1: the actuator over a grid of one or two fields at a constant power (or current)."""
    import itertools

    from ..actuators.rotational import current_for_power, solve

    grid = list(itertools.product(*[values for _, values in sweeps]))
    names = [f for f, _ in sweeps]
    rows = []
    for k, point in enumerate(grid):
        print(f"[actuator] {k + 1}/{len(grid)}: " + ", ".join(f"{n} {v * 1e6:.4g} um" for n, v in zip(names, point,
                                                                                                     strict=True)),
              file=sys.stderr, flush=True)
        try:
            a = actuator.replace(**dict(zip(names, point, strict=True)))
        except InputError as exc:
            raise UserError(one_line(f"--sweep at {dict(zip(names, point, strict=True))}: {exc}")) from None
        kw = dict(variant=args.variant, ambient=args.ambient)
        try:
            p = current_for_power(a, power, **kw) if power is not None else solve(a, current, **kw)
        except IntegrationError:  # no steady state (thermal runaway): the point is recorded as such
            rows.append({**{f"{n}_m": v for n, v in zip(names, point, strict=True)}, "runaway": True,
                         "k_theta_Nm_per_rad": a.rotational_stiffness})
            continue
        rows.append({"runaway": False, **{f"{n}_m": v for n, v in zip(names, point, strict=True)},
                     "current_A": p.current,
                     "rotation_deg": p.rotation_deg, "torque_Nm": p.torque, "blocked_force_N": p.blocked_force,
                     "peak_temperature_K": p.peak_temperature, "power_W": p.power, "resistance_ohm": p.resistance,
                     "k_theta_Nm_per_rad": a.rotational_stiffness})
    return rows


def _write_study(rows: list[dict], sweeps, out, title: str) -> list:
    import pandas as pd

    from ..archive.atomic import atomic_write_bytes
    from ..report.plots import plot_actuator_study

    out.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out / "study.csv", pd.DataFrame(rows).to_csv(index=False).encode())
    png = io.BytesIO()
    plot_actuator_study(rows, [f for f, _ in sweeps], png, title=title)
    atomic_write_bytes(out / "study.png", png.getvalue())
    return [out / "study.csv", out / "study.png"]


def _points(kind: str, actuator, currents: list[float], args) -> list[dict]:
    rows = []
    if kind == "rotational":
        from ..actuators.rotational import rotation_curve

        curve = rotation_curve(actuator, currents, variant=args.variant, ambient=args.ambient)
        for p in curve.points:
            rows.append({"current_A": p.current, "rotation_deg": p.rotation_deg, "rotation_rad": p.rotation,
                         "torque_Nm": p.torque, "blocked_force_N": p.blocked_force,
                         "peak_temperature_K": p.peak_temperature, "resistance_ohm": p.resistance,
                         "power_W": p.power, "voltage_V": p.voltage})
        return rows
    for c in currents:  # a few ms each: no progress lines
        p = actuator.operate(c)
        rows.append({"current_A": p.current, "displacement_m": p.displacement, "blocked_force_N": p.blocked_force,
                     "stiffness_N_per_m": p.stiffness, "peak_temperature_K": p.max_temperature,
                     "resistance_ohm": p.resistance, "power_W": p.power, "voltage_V": p.voltage})
    return rows


def _plot(kind: str, rows: list[dict], path, title: str) -> None:
    from ..archive.atomic import atomic_write_bytes
    from ..report.plots import plot_actuator_curve

    png = io.BytesIO()
    plot_actuator_curve(kind, rows, png, title=title, fmt=path.suffix.lstrip(".").lower())
    try:
        atomic_write_bytes(path, png.getvalue())
    except OSError as exc:
        raise UserError(f"--plot {one_line(str(path))}: cannot write there ({one_line(exc.strerror or str(exc))})") \
            from None


def _refuse_unused(args) -> None:
    """An option the chosen mode does not use is an error, never silently dropped."""
    optimise, sweep = args.optimize, bool(args.sweep)
    unused = []
    if not optimise:
        unused += [o for o, v in (("--generations", args.generations), ("--pop-size", args.pop_size),
                                  ("--seed", args.seed)) if v is not None]
    if optimise:
        unused += [o for o, v in (("--current", args.current), ("--plot", args.plot)) if v is not None]
        unused += [o for o, v in (("--variant", args.variant != "a2.1"), ("--ambient", args.ambient != "air")) if v]
    if sweep and args.power is not None and args.current is not None:
        unused.append("--current (the study runs at --power)")
    if sweep and args.plot is not None:
        unused.append("--plot (a study writes study.png in --out)")
    if unused:
        mode = "--optimize" if optimise else "--sweep" if sweep else "a current curve"
        raise UserError(f"{', '.join(unused)} is not used by {mode}; leave it out (see actuator --help)")


def _optimise(args) -> int:
    """``--optimize``: the rotational actuator's rotation per mW at --power, archived in --out."""
    import datetime as dt
    import shlex

    from ..errors import RunError
    from ..optimize.actuator import optimise_rotational
    from ..report.actuator_archive import check_actuator_out, write_actuator_optimisation
    from .common import check_run_dir

    if args.kind != "rotational":
        raise UserError("--optimize is for the rotational actuator")
    if args.power is None or args.out is None:
        raise UserError("--optimize needs --power (the constant drive, e.g. 50mW) and --out DIR")
    if args.set or args.sweep:
        raise UserError("--optimize searches length, width and offset over fixed bounds; leave out --set and --sweep")
    power = check_number("--power", args.power, lo=0.0, lo_open=True, hi=10.0, dimension="power", error=UserError)
    generations = check_number("--generations", args.generations or "30", lo=1, hi=10_000, integer=True,
                               error=UserError)
    pop = check_number("--pop-size", args.pop_size or "40", lo=2, hi=10_000, integer=True, error=UserError)
    seed = check_number("--seed", args.seed or "1", lo=0, hi=2**32 - 1, integer=True, error=UserError)
    out = check_run_dir("--out", args.out)
    try:
        check_actuator_out(out)
    except RunError as exc:
        raise UserError(str(exc)) from None
    started = dt.datetime.now(dt.timezone.utc).isoformat()
    rows, best = optimise_rotational(power, pop_size=pop, generations=generations, seed=seed,
                                     progress=lambda line: print(f"[actuator] {line}", file=sys.stderr, flush=True))
    write_actuator_optimisation(out, rows, best, power=power, generations=generations, pop_size=pop, seed=seed,
                                command="python -m latchopt " + shlex.join(sys.argv[1:]) if sys.argv[1:] else "",
                                started=started)
    if args.json:
        emit(json.dumps(best))
        return 0
    if best.get("runaway"):
        emit(f"rotational actuator at {power * 1e3:g} mW: no design of the search box has a steady state there "
             f"(thermal runaway); {len(rows)} evaluations written to {out}")
        return 0
    emit(f"rotational actuator at {power * 1e3:g} mW: best L {best['length_m'] * 1e6:.1f} um, w "
         f"{best['width_m'] * 1e6:.2f} um, r1 {best['offset_m'] * 1e6:.2f} um: {best['rotation_deg']:.4f} deg "
         f"({best['rotation_per_mW']:.5f} deg/mW) at {best['current_A'] * 1e3:.2f} mA, peak "
         f"{best['peak_temperature_K']:.0f} K, stress {best['stress_Pa'] / 1e9:.3f} GPa, buckling ratio "
         f"{best['buckling_ratio']:.3f}, feasible {best['feasible']}",
         f"  {len(rows)} evaluations; wrote {out}/evaluations.csv, result.csv, convergence.png, optimisation.json")
    return 0


def cmd_actuator(args) -> int:
    if args.kind not in ACTUATOR_KINDS:
        raise UserError(f"actuator = {show(args.kind)}: choose one of {', '.join(ACTUATOR_KINDS)}")
    _refuse_unused(args)
    if args.optimize:
        return _optimise(args)
    plot = check_plot_path("--plot", args.plot) if args.plot is not None else None
    if args.kind == "vbeam" and (args.variant != "a2.1" or args.ambient != "air"):
        raise UserError("--variant and --ambient are options of the rotational actuator's model")
    sweeps = [parse_sweep(t) for t in args.sweep or []]
    if len(sweeps) > 2 or len({f for f, _ in sweeps}) != len(sweeps):
        raise UserError("--sweep takes one or two different fields")
    if sweeps and args.kind != "rotational":
        raise UserError("--sweep (the Section 4.8.1 studies) is for the rotational actuator")
    power = (check_number("--power", args.power, lo=0.0, lo_open=True, hi=10.0, dimension="power", error=UserError)
             if args.power is not None else None)
    if power is not None and not sweeps:
        raise UserError("--power sets the constant power of a --sweep study")
    out = None
    if args.out is not None:
        from .common import check_run_dir

        if not sweeps:
            raise UserError("--out is where a --sweep study writes study.csv and study.png")
        out = check_run_dir("--out", args.out)
        for name in ("study.csv", "study.png"):
            if (out / name).exists():
                raise UserError(f"--out {one_line(str(out))}: {name} exists; choose another directory (nothing is "
                                "overwritten)")
    currents = parse_currents("--current", args.current or "0:12mA:13")
    if sweeps and power is None and len(currents) != 1:
        raise UserError("a --sweep study runs at one --current (5mA) or at --power (50mW)")
    actuator = _actuator(args.kind, args.set)
    try:
        if sweeps:
            rows = _study(actuator, sweeps, power, currents[0], args)
        else:
            rows = _points(args.kind, actuator, currents, args)
    except InputError as exc:  # e.g. a current past the model's range (thermal runaway)
        raise UserError(one_line(str(exc))) from None
    if sweeps:
        at = f"{power * 1e3:g} mW" if power is not None else f"{currents[0] * 1e3:g} mA"
        title = f"rotational actuator at {at}" + (f" ({' '.join(args.set)})" if args.set else "")
        written = _write_study(rows, sweeps, out, title) if out is not None else []
        if args.json:
            emit(json.dumps(rows))
            return 0
        names = [f for f, _ in sweeps]
        lines = [f"{title}: {len(rows)} designs"]
        for r in rows:
            at = "  " + ", ".join(f"{n} {r[f'{n}_m'] * 1e6:.4g} um" for n in names)
            if r["runaway"]:
                lines.append(at + ": no steady state (thermal runaway)")
                continue
            lines.append(at + f": {r['current_A'] * 1e3:.3f} mA, rotation {r['rotation_deg']:.4f} deg, blocked moment "
                              f"{r['torque_Nm']:.3e} N m, peak {r['peak_temperature_K']:.1f} K")
        lines += [f"  wrote {p}" for p in written]
        emit(*lines)
        return 0
    if plot is not None:
        _plot(args.kind, rows, plot, f"{args.kind} actuator" + (f" ({' '.join(args.set)})" if args.set else ""))
    if args.json:
        emit(json.dumps(rows))
        return 0
    what = "rotation" if args.kind == "rotational" else "displacement"
    lines = [f"{args.kind} actuator, {len(rows)} currents" + (f" ({args.variant}, {args.ambient})"
                                                           if args.kind == "rotational" else "")]
    for r in rows:
        move = (f"{r['rotation_deg']:.4f} deg" if args.kind == "rotational" else f"{r['displacement_m'] * 1e6:.4f} um")
        lines.append(f"  {r['current_A'] * 1e3:7.3f} mA: {what} {move}, blocked force {r['blocked_force_N'] * 1e6:.1f} "
                     f"uN, peak {r['peak_temperature_K']:.1f} K, {r['power_W'] * 1e3:.3f} mW, "
                     f"{r['resistance_ohm']:.1f} ohm")
    if plot is not None:
        lines.append(f"  plot: {plot}")
    emit(*lines)
    return 0


def cmd_reset(args) -> int:
    from dataclasses import asdict

    from ..actuators.reset import (
        ACTUATORS,
        DEFAULT_TEMPERATURE_LIMIT,
        TEMPERATURE_LIMITS,
        actuator_named,
        reset_check,
        temperature_limit,
    )
    from .common import read_design

    names = [n.strip().lower() for n in args.actuator] if args.actuator else list(ACTUATORS)
    for i, name in enumerate(names):
        if name not in ACTUATORS:
            raise UserError(f"--actuator = {show(name)}: choose one of {', '.join(ACTUATORS)}")
        if name in names[:i]:
            raise UserError(f"--actuator = {show(name)} is given twice; give each actuator once")
    mu = check_number("--mu", args.mu, lo=0.0, hi=5.0, error=UserError)
    # a name of TEMPERATURE_LIMITS or K: above the 298 K ambient, up to silicon's melting point
    given = DEFAULT_TEMPERATURE_LIMIT if args.peak_temperature_limit is None else args.peak_temperature_limit
    limit = temperature_limit(given, name="--peak-temperature-limit", error=UserError)
    limit_name = next((k for k, v in TEMPERATURE_LIMITS.items() if v == limit), None)
    vbeam: dict = {}
    if args.pressure is not None:
        vbeam["pressure"] = check_number("--pressure", args.pressure, lo=1e-6, hi=1e7,
                                         dimension="pressure", error=UserError)
    if args.vbeam_resistivity is not None:
        vbeam["resistivity"] = check_number("--vbeam-resistivity", args.vbeam_resistivity, lo=0.0, lo_open=True,
                                            hi=1e3, error=UserError)
    if vbeam and "vbeam-thesis" not in names:
        raise UserError(f"--pressure and --vbeam-resistivity set the V-beam; --actuator {' '.join(names)} has none")
    design = read_design(args)

    def actuator(name: str):
        act = actuator_named(name)
        return act.replace(**vbeam) if vbeam and name == "vbeam-thesis" else act

    push = None
    if args.push_point is not None:
        push = check_number("--push-point", args.push_point, lo=design.wl, hi=design.ll, dimension="length",
                            error=UserError)  # from a latch width to the tip (reset_requirement)
    width = None
    if args.pulse_width is not None:
        width = check_number("--pulse-width", args.pulse_width, lo=1e-7, hi=1.0, dimension="time", error=UserError)
        if "vbeam-thesis" not in names:
            raise UserError(f"--pulse-width: a pulsed reset is modelled for the V-beam; --actuator {' '.join(names)} "
                            "has none")
    checks = [reset_check(design, actuator(n), mu=mu, peak_temperature_limit=limit, push_point=push,
                          check_buckling=not args.no_buckling_check) for n in names]
    pulsed = {n: _pulsed(c, width, design) for n, c in zip(names, checks, strict=True)
              if width is not None and c.kind == "vbeam"}
    if args.json:
        emit(json.dumps(json_ready([{"design": args.design, "actuator": n, "resettable": c.resettable,
                          "limited_by": c.limited_by, "reset_margin": c.reset_margin,
                          "current_margin": c.current_margin, "min_current_A": c.min_current,
                          "min_power_W": c.min_power, "min_voltage_V": c.min_voltage,
                          "min_peak_temperature_K": c.min_peak_temperature, "buckling_ratio": c.buckling_ratio,
                          "peak_temperature_limit_K": c.peak_temperature_limit,
                          "peak_temperature_limit": limit_name or "custom",
                          "above_plastic_onset": c.above_plastic_onset,
                          "min_peak_any_drive_K": c.min_peak_any_drive,
                          **({"pulse": pulsed[n]} if n in pulsed else {}),
                          "requirement": asdict(c.requirement)}
                         for n, c in zip(names, checks, strict=True)]), default=float, allow_nan=False))
        return 0
    req = checks[0].requirement
    where = ("at its tip" if push is None else
             f"{push * 1e6:g} um from its anchor, for a tip deflection of {req.deflection * 1e6:.1f} um,")
    lines = [f"{args.design} at mu {mu:g}: a reset pushes each latch {where} {req.travel * 1e6:.1f} um (the "
             f"{req.gap * 1e6:g} um gap + {req.push_deflection * 1e6:.1f} um deflection) with {req.force * 1e6:.1f} uN "
             f"(latch {req.latch_force * 1e6:.1f} uN + friction {req.friction_force * 1e6:.1f} uN"
             + ("" if push is None else f", both as pushed here; {req.mu * req.preload * 1e6:.1f} uN of friction "
                "at the tip") + f"; a {req.preload * 1e6:.1f} uN preload)",
             f"  limits: peak temperature {limit:g} K" + (f" ({limit_name})" if limit_name else "")
             + ("" if args.no_buckling_check else ", Euler buckling")]
    lines += [f"  {n}: {c.summary()}" for n, c in zip(names, checks, strict=True)]
    for n, r in pulsed.items():
        assert width is not None
        head = f"  {n}, a {width * 1e3:g} ms pulse: "
        if r["current_A"] is None:
            lines.append(head + r["why"])
            continue
        verdict = "resettable" if r["resettable"] else f"not resettable ({r['limited_by']})"
        lines.append(head + f"{verdict}; {r['current_A'] * 1e3:.2f} mA, peak {r['peak_temperature_K']:.0f} K at its "
                     f"end (held: {r['steady_current_A'] * 1e3:.2f} mA, {r['steady_peak_temperature_K']:.0f} K; no "
                     f"drive below {r['floor_K']:.0f} K)")
        if not r["quasi_static"]:
            lines.append(f"    note: the pulse is shorter than {QUASI_STATIC_PERIODS:g} periods of the latch "
                         f"({r['latch_period_s'] * 1e6:.0f} us each): its inertia, not modelled, matters")
    emit(*lines)
    return 0


#: a pulse this many latch periods long pushes the latch quasi-statically, as the model assumes
QUASI_STATIC_PERIODS = 10.0


def _pulsed(check, width: float, design) -> dict:
    """The reset of a V-beam check by a pulse of ``width`` (s), under the check's limits
    (:func:`latchopt.actuators.transient.pulsed_reset`), with the latch's quasi-static flag."""
    from ..actuators.transient import pulsed_reset
    from ..errors import LatchoptError

    lp = design.lumped()
    period = 2 * math.pi * math.sqrt(lp.m / lp.kl)  # the latch's lateral period (A.2.5 freql)
    base = {"width_s": width, "steady_current_A": check.min_current,
            "steady_peak_temperature_K": check.min_peak_temperature, "floor_K": check.min_peak_any_drive,
            "latch_period_s": period, "quasi_static": width >= QUASI_STATIC_PERIODS * period}
    if not math.isfinite(check.min_current):
        return {**base, "current_A": None, "why": "no current delivers the reset (held or pulsed)"}
    try:
        r = pulsed_reset(check, width)
    except LatchoptError as exc:
        return {**base, "current_A": None, "why": str(exc)}
    return {**base, "current_A": r.current, "peak_temperature_K": r.peak_temperature, "resettable": r.resettable,
            "limited_by": r.limited_by}


def add_commands(sub) -> None:
    p = sub.add_parser("actuator", help="a reset actuator against current: V-beam (4.7) or rotational (4.8, A.2.1)")
    p.add_argument("kind", metavar="vbeam|rotational", help="which actuator")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override an actuator field, SI or with units: width=5um (repeatable); "
                        "V-beam angle as angle_degrees=3")
    p.add_argument("--current", default=None, help="one current or START:STOP:NUM, mA when bare [0:12mA:13]")
    p.add_argument("--variant", default="a2.1", choices=("a2.1", "text", "conservative"),
                   help="rotational model variant [a2.1, the printed MATLAB]")
    p.add_argument("--ambient", default="air", choices=("air", "vacuum"), help="rotational: air or vacuum [air]")
    p.add_argument("--plot", metavar="FILE", help="write the curve (PNG, PDF, SVG, ...)")
    p.add_argument("--sweep", action="append", metavar="FIELD=START:STOP:NUM",
                   help="rotational: vary a field (length, width, height, gap, offset, yoke_length) over a grid, "
                        "at --power or one --current (Section 4.8.1); once or twice")
    p.add_argument("--power", help="constant power of a --sweep study, e.g. 50mW (Section 4.8.1)")
    p.add_argument("--out", metavar="DIR", help="a --sweep study writes study.csv and study.png here")
    p.add_argument("--optimize", action="store_true",
                   help="rotational: maximise the free rotation per mW at --power over length, width and offset, "
                        "with peak temperature, 7 GPa stress and Euler buckling as constraints; writes --out "
                        "(evaluations.csv, result.csv, convergence.png, optimisation.json)")
    p.add_argument("--generations", default=None, help="--optimize: GA generations [30]")
    p.add_argument("--pop-size", default=None, help="--optimize: GA population [40]")
    p.add_argument("--seed", default=None, help="--optimize: seed [1]")
    p.add_argument("--json", action="store_true", help="print a JSON list of points")
    p.set_defaults(func=cmd_actuator)

    p = sub.add_parser("reset", help="can the thesis' reset actuators reset this sensor? (Sections 2.1-2.2)")
    p.add_argument("--design", default="design2",
                   help="named design (design1, design2, table4.4, ga-best, hybrid-friction-thesis) or a TOML file "
                        "[design2]")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a design field (repeatable)")
    p.add_argument("--material", default=None, metavar="thesis-optimisation|silicon-110",
                   help="a material preset for the sensor, before --set [the design's own]")
    p.add_argument("--actuator", action="append", metavar="NAME",
                   help="rotational-thesis or vbeam-thesis (repeatable) [both]")
    p.add_argument("--mu", default="0.3", help="friction at the latch during the reset [0.3]")
    p.add_argument("--peak-temperature-limit", default=None, metavar="K|NAME",
                   help="hottest the actuator may get: K, or 'melting' (1687 K, the model's edge: the thesis' "
                        "limits of its thermal actuators are melting, buckling and fracture, Sections 3.3, 4.8.1) "
                        "or 'plastic-onset' (823.15 K, ~550 C, Section 4.8; contradicted by the thesis' own "
                        "V-beam resets, docs/reset-demonstration.md) [melting]")
    p.add_argument("--pulse-width", default=None, metavar="TIME",
                   help="V-beam: also the reset by a current pulse of this width (e.g. 1ms): its current and the "
                        "peak at its end (latchopt.actuators.transient)")
    p.add_argument("--push-point", default=None, metavar="LENGTH",
                   help="where the actuator pushes the latch, from its anchor (e.g. 300um) [the tip]")
    p.add_argument("--no-buckling-check", action="store_true",
                   help="do not require the actuator beams to stay below their Euler load")
    p.add_argument("--pressure", default=None,
                   help="gas pressure around the V-beam, Pa or with a unit (18.7Pa: 140 mTorr) [1 atm, the "
                        "thesis' air]")
    p.add_argument("--vbeam-resistivity", default=None,
                   help="the V-beam's resistivity at 298 K, ohm m [5e-5, A.2.1; 3.34e-5 fits Section 2.4's 15 V at "
                        "108 mA: docs/reset-demonstration.md]")
    p.add_argument("--json", action="store_true", help="print a JSON list, one object per actuator")
    p.set_defaults(func=cmd_reset)

"""Command line: ``python -m latchopt {simulate,threshold,run,list,show}``.

Errors in user input exit with status 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .design import DesignError, SensorDesign
from .pulses import Pulse, half_sine, step, triangle
from .units import parse_assignment


class UserError(Exception):
    """Bad input: reported as one line, exit status 2."""


def _design(args) -> SensorDesign:
    name = args.design
    try:
        if name.endswith(".toml") or Path(name).is_file():
            design = SensorDesign.from_toml(name)
        else:
            design = SensorDesign.named(name)
        changes = dict(parse_assignment(s) for s in (args.set or []))
        return design.replace(**changes) if changes else design
    except (DesignError, ValueError, OSError) as exc:
        raise UserError(str(exc)) from None


def _pulse(args) -> Pulse:
    duration = args.duration * 1e-3
    try:
        return {"half-sine": half_sine, "step": step, "triangle": triangle}[args.pulse](duration)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def _add_design_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", default="design2",
                   help="named design (design1, design2, table4.4, ga-best) or a TOML file [design2]")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a design field, SI or with units: Lf=2mm, wl=3um (repeatable)")
    p.add_argument("--pulse", choices=["half-sine", "step", "triangle"], default="half-sine")
    p.add_argument("--duration", type=float, default=5.9, help="pulse duration in ms [5.9]")
    p.add_argument("--model", choices=["2dof", "1dof", "1dof-single"], default="2dof")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def cmd_simulate(args) -> int:
    from .dynamics.simulate import simulate

    design = _design(args)
    want_traj = bool(args.plot)
    try:
        r = simulate(design, args.accel, args.mu, pulse=_pulse(args), model=args.model,
                     damping=args.damping, trajectory=want_traj)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    out = {
        "design": args.design, "accel_g": r.accel_g, "mu": r.mu, "model": r.model, "outcome": r.outcome,
        "latched": r.latched, "contact_time_s": r.contact_time, "latch_time_s": r.latch_time,
        "end_time_s": r.end_time, "end_travel_m": r.end_travel, "end_velocity_m_s": r.end_velocity,
        "max_bounce_m": r.max_bounce, "peak_contact_force_N": r.peak_contact_force,
        "contact_losses": r.contact_losses, "steps": r.steps,
    }
    if args.plot:
        from .plots import plot_trajectory

        plot_trajectory(r, args.plot, title=f"{args.design}, {r.accel_g:g} g, mu = {r.mu:g}")
        out["plot"] = str(args.plot)
    if args.json:
        print(json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in out.items()}))
    else:
        print(f"{args.design}: {r.accel_g:g} g, mu = {r.mu:g}, {r.model}: {r.outcome}")
        print(f"  first contact {r.contact_time * 1e3:.4f} ms, "
              + (f"latched at {r.latch_time * 1e3:.4f} ms ({r.end_velocity:.4g} m/s through ybar)"
                 if r.latched else f"stopped at {r.end_travel * 1e6:.3f} um of {design.ybar * 1e6:g} um"))
        print(f"  largest bounce {r.max_bounce * 1e6:.3f} um, peak contact force {r.peak_contact_force * 1e3:.3f} mN,"
              f" {r.contact_losses} losses of contact")
        if args.plot:
            print(f"  trajectory plot: {args.plot}")
    return 0


def cmd_threshold(args) -> int:
    from .threshold import friction_sensitivity, latch_threshold

    design = _design(args)
    pulse = _pulse(args)
    results = {}
    guess = args.guess  # None: each search starts from the single-factor 1DOF threshold
    for mu in args.mu:
        try:
            r = latch_threshold(design, mu, pulse=pulse, model=args.model, method=args.method,
                                xtol_g=args.xtol, guess_g=guess, max_g=args.max_g)
        except ValueError as exc:
            raise UserError(str(exc)) from None
        results[mu] = r
        if not args.json:
            if r.latches:
                print(f"mu = {mu:g}: threshold {r.threshold_g:.3f} g (bracket {r.bracket[0]:.3f}-{r.bracket[1]:.3f} g,"
                      f" {r.simulations} simulations, {r.seconds:.2f} s)")
            else:
                print(f"mu = {mu:g}: does not latch at {args.max_g:g} g ({r.simulations} simulation)")
    s = None
    if 0.3 in results and 0.6 in results and results[0.3].latches and results[0.6].latches:
        s = friction_sensitivity(results[0.3].threshold_g, results[0.6].threshold_g)
    if args.json:
        obj = {"design": args.design, "method": args.method,
               "thresholds": {f"{mu:g}": r.to_dict() for mu, r in results.items()}}
        if s is not None:
            obj["friction_sensitivity"] = s
        print(json.dumps(obj))
    elif s is not None:
        print(f"friction sensitivity S = T(0.6)/T(0.3) - 1 = {s:.4f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m latchopt", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="simulate one shock event")
    _add_design_args(p)
    p.add_argument("--accel", type=float, required=True, help="pulse amplitude in g")
    p.add_argument("--mu", type=float, default=0.3, help="friction coefficient [0.3]")
    p.add_argument("--damping", type=float, default=0.0, help="viscous damping on the mass, N s/m (Eq 4.32)")
    p.add_argument("--plot", metavar="PNG", help="write a trajectory plot (mass, latch, contact force)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("threshold", help="smallest latching amplitude per friction coefficient")
    _add_design_args(p)
    p.add_argument("--mu", type=float, nargs="+", default=[0.3, 0.6], help="friction coefficients [0.3 0.6]")
    p.add_argument("--method", choices=["margin", "thesis"], default="margin")
    p.add_argument("--xtol", type=float, default=None, help="bracket width in g [0.01; thesis 0.1]")
    p.add_argument("--guess", type=float, default=None,
                   help="starting guess in g [the 1DOF single-factor threshold; 100 for --method thesis]")
    p.add_argument("--max-g", type=float, default=1000.0, help="largest amplitude tried [1000]")
    p.set_defaults(func=cmd_threshold)

    try:
        from . import runcli
    except ImportError:  # pragma: no cover - optimisation layer not installed
        runcli = None
    if runcli is not None:
        runcli.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""``simulate`` and ``threshold``: one shock event, and the latching threshold per friction value."""

from __future__ import annotations

import json
import math

from .common import UserError, add_design_args, read_design, read_pulse

__all__ = ["add_commands"]


def cmd_simulate(args) -> int:
    from ..model.dynamics.simulate import simulate

    design = read_design(args)
    want_traj = bool(args.plot)
    try:
        r = simulate(design, args.accel, args.mu, pulse=read_pulse(args), model=args.model,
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
        from ..report.plots import plot_trajectory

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
    from ..model.threshold import friction_sensitivity, latch_threshold

    design = read_design(args)
    pulse = read_pulse(args)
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


def add_commands(sub) -> None:
    p = sub.add_parser("simulate", help="simulate one shock event")
    add_design_args(p)
    p.add_argument("--accel", type=float, required=True, help="pulse amplitude in g")
    p.add_argument("--mu", type=float, default=0.3, help="friction coefficient [0.3]")
    p.add_argument("--damping", type=float, default=0.0, help="viscous damping on the mass, N s/m (Eq 4.32)")
    p.add_argument("--plot", metavar="PNG", help="write a trajectory plot (mass, latch, contact force)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("threshold", help="smallest latching amplitude per friction coefficient")
    add_design_args(p)
    p.add_argument("--mu", type=float, nargs="+", default=[0.3, 0.6], help="friction coefficients [0.3 0.6]")
    p.add_argument("--method", choices=["margin", "thesis"], default="margin")
    p.add_argument("--xtol", type=float, default=None, help="bracket width in g [0.01; thesis 0.1]")
    p.add_argument("--guess", type=float, default=None,
                   help="starting guess in g [the 1DOF single-factor threshold; 100 for --method thesis]")
    p.add_argument("--max-g", type=float, default=1000.0, help="largest amplitude tried [1000]")
    p.set_defaults(func=cmd_threshold)


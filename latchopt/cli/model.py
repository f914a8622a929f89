"""``simulate`` and ``threshold``: one shock event, and the latching threshold per friction value."""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

from ..errors import IntegrationError
from ..model.air import MIN_PRESSURE
from ..model.dynamics.simulate import MAX_FRICTION
from ..model.threshold import METHODS
from ..optimize.specs import MAX_FRICTION_VALUES, MAX_G
from ..units import one_line, show
from .common import (
    ACCEL_LIMITS,
    MU_LIMITS,
    ProgressLine,
    UserError,
    add_design_args,
    check_plot_path,
    check_run_dir,
    describe_pulse,
    duration_option,
    emit,
    json_ready,
    number,
    read_criterion,
    read_design,
    read_pulse,
)

__all__ = ["add_commands"]

#: largest viscous damping the command line takes (N s/m): far above any MEMS device's
MAX_DAMPING = 1e3


def cmd_simulate(args) -> int:
    from ..model.dynamics.simulate import simulate

    # every value checked before the simulation: a bad one is one line, nothing written
    accel = number("--accel", args.accel, **ACCEL_LIMITS)
    mu = number("--mu", args.mu, **MU_LIMITS)
    damping = 0.0 if args.damping is None else number("--damping", args.damping, lo=0.0, hi=MAX_DAMPING)
    plot = check_plot_path("--plot", args.plot) if args.plot is not None else None
    csv = check_plot_path("--csv", args.csv, ("csv",)) if args.csv is not None else None
    design = read_design(args)
    pulse = read_pulse(args)
    criterion = read_criterion(args)
    if args.damping_ratio is not None:
        if args.damping is not None:
            raise UserError(f"--damping-ratio = {show(args.damping_ratio)} and --damping = {show(args.damping)} "
                            "both set the mass damping; give one")
        from ..model.closure import damping_from_ratio

        damping = damping_from_ratio(design, number("--damping-ratio", args.damping_ratio, lo=0.0, hi=10.0))
    timing = None
    if args.closure:
        if args.model != "2dof" or criterion != "full":
            raise UserError(f"--closure times the flat-back contact of the 2dof model under criterion full (got "
                            f"--model {args.model}, criterion {criterion})")
        from ..model.closure import MAX_DWELL

        text = args.dwell if args.dwell is not None else "100us"
        dwell = duration_option("--dwell", text)
        if dwell > MAX_DWELL:
            raise UserError(f"--dwell = {show(text)} is longer than the longest dwell, {MAX_DWELL:g} s "
                            "(a tenth of the longest window searched)")
    elif args.dwell is not None:
        raise UserError(f"--dwell = {show(args.dwell)} needs --closure")
    gas = _gas_damping(args, design)
    if args.gas_damping and (args.damping is not None or args.damping_ratio is not None):
        raise UserError("--gas-damping and --damping (or --damping-ratio) both set the mass damping; give one")
    damping += gas
    survival = _survival_options(args)
    want = plot is not None or csv is not None or args.trajectory
    try:
        if args.closure:
            from ..model.closure import closure_timing

            timing = closure_timing(design, accel, mu, pulse=pulse, damping=damping, dwell=dwell)
            r = timing.result
            assert r is not None
        else:
            r = simulate(design, accel, mu, pulse=pulse, model=args.model, damping=damping, trajectory=want,
                         criterion=criterion)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    out = {
        "design": args.design, "material": args.material, "gas_damping": _gas_record(args), "accel_g": r.accel_g,
        "mu": r.mu, "model": r.model, "criterion": r.criterion,
        "pulse": {"kind": pulse.kind, "duration_s": pulse.duration},
        "outcome": r.outcome, "reason": r.reason, "failure": r.failure, "latched": r.latched,
        "contact_time_s": r.contact_time,
        "latch_time_s": r.latch_time,
        "end_time_s": r.end_time, "end_travel_m": r.end_travel, "end_velocity_m_s": r.end_velocity,
        "max_bounce_m": r.max_bounce, "peak_contact_force_N": r.peak_contact_force,
        "contact_losses": r.contact_losses, "max_travel_m": r.max_travel, "mass_sticks": r.mass_sticks,
        "mass_reversals": r.mass_reversals, "steps": r.steps, "damping_N_s_m": damping,
    }
    if timing is not None:
        out["closure"] = timing.to_dict()
    checks = None
    if survival is not None:
        from ..model.survival import latch_survival

        try:
            checks = latch_survival(design, mu=mu, shock_g=accel if accel > 0 else None, pulse=pulse,
                                    damping=damping, **survival)
        except ValueError as exc:
            raise UserError(str(exc)) from None
        out["survival"] = json_ready(checks.to_dict())
    if plot is not None:
        from ..report.plots import plot_closure, plot_trajectory

        title = (f"{args.design}, {r.accel_g:g} g {describe_pulse(pulse)}, mu = {r.mu:g}, "
                 f"criterion {r.criterion}: {r.outcome}")
        try:
            if timing is not None and timing.latched:
                plot_closure(timing, plot, title=title)
            else:
                plot_trajectory(r, plot, title=title)
        except OSError as exc:  # checked above, but the disk may still be full
            raise UserError(f"--plot = {show(args.plot)}: cannot write it ({exc.strerror or exc})") from None
        out["plot"] = str(plot)
    assert r.trajectory is not None or not want
    if csv is not None and r.trajectory is not None:
        try:
            r.trajectory.to_csv(csv, index=False)
        except OSError as exc:
            raise UserError(f"--csv = {show(args.csv)}: cannot write it ({exc.strerror or exc})") from None
        out["csv"] = str(csv)
    if args.trajectory and r.trajectory is not None:
        # SI columns: t s, y m, v m/s, x m, u m/s, F_N N, phase
        out["trajectory"] = r.trajectory.to_dict("list")
    if args.json:
        emit(json.dumps(json_ready(out)))
    else:
        if r.latched:
            how = f"latched at {r.latch_time * 1e3:.4f} ms ({r.end_velocity:.4g} m/s through ybar)"
        elif r.criterion == "full" and r.outcome == "not latched":
            how = (f"not latched: farthest travel {r.max_travel * 1e6:.3f} um of {design.ybar * 1e6:g} um; "
                   f"run ended at {r.end_time * 1e3:.4f} ms: {r.reason}")
        elif r.outcome == "failed":
            how = f"failed: {r.failure}"
        else:
            how = f"{r.outcome} at {r.end_travel * 1e6:.3f} um of {design.ybar * 1e6:g} um: {r.reason}"
        emit(f"{args.design}: {r.accel_g:g} g {describe_pulse(pulse)}, mu = {r.mu:g}, {r.model}, "
             f"criterion {r.criterion}: {r.outcome}",
             (f"  first contact {r.contact_time * 1e3:.4f} ms, " if r.contact_time == r.contact_time
              else "  no contact with the latch, ") + how,
             f"  largest bounce {r.max_bounce * 1e6:.3f} um, peak contact force {r.peak_contact_force * 1e3:.3f} mN,"
             f" {r.contact_losses} losses of contact",
             *(_closure_lines(timing) if timing is not None else []),
             *(_survival_lines(checks) if checks is not None else []),
             *([f"  trajectory plot: {plot}"] if plot is not None else []),
             *([f"  trajectory table (t s, y m, v m/s, x m, u m/s, F_N N, phase): {csv}"] if csv is not None else []))
        if args.trajectory and r.trajectory is not None:  # the table itself, after the summary
            import io

            text = io.StringIO()
            r.trajectory.to_csv(text, index=False)
            emit(f"  trajectory, {len(r.trajectory)} rows (SI: t s, y m, v m/s, x m, u m/s, F_N N, phase), as CSV:",
                 text.getvalue().rstrip("\n"))
    return 0


def _gas_damping(args, design) -> float:
    """The slide-film damping of --gas-damping (N s/m; 0 without it), its options checked."""
    if not args.gas_damping:
        for option, value in (("--pressure", args.pressure), ("--substrate-gap", args.substrate_gap)):
            if value is not None:
                raise UserError(f"{option} = {show(value)} needs --gas-damping")
        return 0.0
    from ..model.air import ATMOSPHERE
    from ..model.gas_damping import SUBSTRATE_GAP, gas_damping

    pressure = (ATMOSPHERE if args.pressure is None else
                number("--pressure", args.pressure, lo=MIN_PRESSURE, hi=1e7, dimension="pressure"))
    gap = (SUBSTRATE_GAP if args.substrate_gap is None else
           number("--substrate-gap", args.substrate_gap, lo=1e-8, hi=1e-3, dimension="length"))
    return gas_damping(design, pressure=pressure, gap=gap)


def _gas_record(args) -> dict | None:
    """The gas-damping settings for the JSON output (None without --gas-damping)."""
    if not args.gas_damping:
        return None
    return {"pressure": args.pressure or "101325 Pa", "substrate_gap": args.substrate_gap or "2um"}


def _survival_options(args) -> dict | None:
    """The latch-check options (--survival ...), checked; None without --survival."""
    given = [o for o, v in (("--reverse-shock", args.reverse_shock), ("--effective-length-factor", args.k_factor),
                            ("--safety-factor", args.safety_factor), ("--fracture-stress", args.fracture_stress))
             if v is not None]
    if not args.survival:
        if given:
            raise UserError(f"{given[0]} needs --survival")
        return None
    from ..model.survival import DEFAULT_SAFETY_FACTOR, FIXED_FREE, FRACTURE_STRESS

    def given_or(value, default):
        return default if value is None else value

    return dict(
        reverse_shock_g=number("--reverse-shock", given_or(args.reverse_shock, "0"), lo=0.0, hi=MAX_G),
        effective_length_factor=number("--effective-length-factor", given_or(args.k_factor, str(FIXED_FREE)), lo=0.1,
                                       hi=10.0),
        safety_factor=number("--safety-factor", given_or(args.safety_factor, str(DEFAULT_SAFETY_FACTOR)), lo=1.0,
                             hi=100.0),
        fracture_stress=number("--fracture-stress", given_or(args.fracture_stress, str(FRACTURE_STRESS)), lo=1e6,
                               lo_open=True, hi=1e12, dimension="pressure"))


def _survival_lines(s) -> list[str]:
    """The latch checks in the text output."""
    verdict = "latch survives" if s.survives else f"latch FAILS ({s.limited_by})"
    shock = (f", landing after {s.shock_g:g} g {s.landing_load * 1e6:.0f} uN" if s.landing_load == s.landing_load
             else (f", {s.shock_g:g} g does not latch: no landing" if s.shock_g == s.shock_g else ""))
    return [f"  {verdict} (K {s.effective_length_factor:g}, safety factor {s.safety_factor:g}): buckling margin "
            f"{s.buckling_margin:+.3g}, stress margin {s.stress_margin:+.3g}",
            f"    loads per latch: preload {s.preload * 1e6:.1f} uN, reverse {s.reverse_shock_g:g} g "
            f"{s.reverse_load * 1e6:.1f} uN{shock}; Euler load {s.euler_load * 1e6:.1f} uN"]


def _closure_lines(c) -> list[str]:
    """The closure timing in the text output (ms)."""
    if not c.latched:
        return ["  no closure: the sensor did not latch"]
    ms = 1e3
    settled = (f"closed for {c.dwell * 1e6:g} us from {c.closure_time * ms:.4f} ms, after {c.reopenings} re-openings"
               if c.closes else f"never closed for {c.dwell * 1e6:g} us up to {c.window_end * ms:.4g} ms "
                                f"({c.reopenings} re-openings)")
    last = (f"last sliding loss of contact {c.last_sliding_loss_time * ms:.4f} ms"
            if c.last_sliding_loss_time == c.last_sliding_loss_time else "no loss of contact while sliding")
    return [f"  circuit: first closes at {c.first_closure_time * ms:.4f} ms; {settled}",
            f"  {last}; last opening {c.last_opening_time * ms:.4f} ms (window to {c.window_end * ms:.4g} ms)"]


def cmd_threshold(args) -> int:
    from ..model.dynamics.simulate import resolve_criterion
    from ..model.threshold import check_method, friction_sensitivity, latch_threshold

    if args.mu is None:  # off the axis one friction coefficient, on it the pair of S
        args.mu = ["0.3"] if (args.angle is not None or args.angle_curve is not None) else ["0.3", "0.6"]
    if len(args.mu) > MAX_FRICTION_VALUES:
        raise UserError(f"--mu takes at most {MAX_FRICTION_VALUES} friction coefficients (got {len(args.mu)})")
    mus = [number("--mu", m, **MU_LIMITS) for m in args.mu]
    for i, mu in enumerate(mus):
        if mu in mus[:i]:  # the same coefficient twice (also 0.3 and 0.30) would be searched twice, shown once
            first = args.mu[mus.index(mu)]
            raise UserError(f"--mu = {show(args.mu[i])} is given twice (as {show(first)} before); give each "
                            "friction coefficient once")
    max_g = number("--max-g", args.max_g, lo=0.0, lo_open=True, hi=MAX_G)
    xtol = None if args.xtol is None else number("--xtol", args.xtol, lo=0.0, lo_open=True, hi=max_g, hi_open=True)
    # None: each search starts from the single-factor 1DOF threshold
    guess = None if args.guess is None else number("--guess", args.guess, lo=0.0, lo_open=True, hi=MAX_G)
    design = read_design(args)
    pulse = read_pulse(args)
    criterion = read_criterion(args)
    try:
        check_method(args.method, resolve_criterion(criterion, args.model), args.model)
    except ValueError as exc:
        raise UserError(f"--method {args.method}: {exc}") from None
    survival = _survival_options(args)
    damping = _gas_damping(args, design)
    if args.angle is not None or args.angle_curve is not None:
        return _off_axis(args, design, pulse, criterion, mus, xtol, max_g, damping, survival)
    if args.plot is not None:
        raise UserError("--plot draws the --angle-curve; give --angle-curve MAX too")
    results = {}
    if not args.json:
        emit(f"{args.design}: {describe_pulse(pulse)} pulse, {args.model}, criterion {criterion}"
             + (f", material {args.material}" if args.material else "")
             + (f", gas damping {damping:.3g} N s/m" if damping else ""))
    for mu in mus:
        try:
            r = latch_threshold(design, mu, pulse=pulse, model=args.model, method=args.method,
                                xtol_g=xtol, guess_g=guess, max_g=max_g, criterion=criterion, damping=damping)
        except ValueError as exc:
            raise UserError(str(exc)) from None
        results[mu] = r
        if not args.json:
            if r.latches:
                emit(f"mu = {mu:g}: threshold {r.threshold_g:.3f} g (bracket {r.bracket[0]:.3f}-{r.bracket[1]:.3f} g,"
                     f" {r.simulations} simulations, {r.seconds:.2f} s)")
            else:
                emit(f"mu = {mu:g}: does not latch at {max_g:g} g ({r.simulations} simulation"
                     f"{'s' if r.simulations != 1 else ''})")
    s = None
    if 0.3 in results and 0.6 in results and results[0.3].latches and results[0.6].latches:
        s = friction_sensitivity(results[0.3].threshold_g, results[0.6].threshold_g)
    checks = None
    if survival is not None:  # the landing of a shock of 1.2 x the first friction's threshold (2dof full)
        from ..model.survival import latch_survival
        from ..report.datasheet import SURVIVAL_SHOCK_FACTOR

        first = results[mus[0]]
        checks = latch_survival(design, mu=mus[0], pulse=pulse, damping=damping, **survival,
                                shock_g=SURVIVAL_SHOCK_FACTOR * first.threshold_g if first.latches else None)
    if args.json:
        obj = {"design": args.design, "method": args.method, "criterion": criterion, "damping_N_s_m": damping,
               "material": args.material, "gas_damping": _gas_record(args),
               "pulse": {"kind": pulse.kind, "duration_s": pulse.duration},
               "thresholds": {f"{mu:g}": r.to_dict() for mu, r in results.items()}}
        if s is not None:
            obj["friction_sensitivity"] = s
        if checks is not None:
            obj["survival"] = json_ready(checks.to_dict())
        emit(json.dumps(obj))
    else:
        if s is not None:
            emit(f"friction sensitivity S = T(0.6)/T(0.3) - 1 = {s:.4f}")
        if checks is not None:
            emit(f"latch checks at mu = {mus[0]:g}, the landing after {SURVIVAL_SHOCK_FACTOR:g} x its threshold "
                 "(simulated with the 2dof model, criterion full):", *_survival_lines(checks))
    return 0


#: the default step of --angle-curve
ANGLE_STEP = "5deg"


def _angle(option: str, text: str) -> float:
    """An angle (rad) from '15deg', '15°', '0.26rad' or a bare number of degrees; |angle| < 90 deg."""
    raw = text.strip()
    for unit, scale in (("deg", math.pi / 180), ("°", math.pi / 180), ("rad", 1.0)):
        if raw.endswith(unit):
            number, factor = raw[: -len(unit)].strip(), scale
            break
    else:
        number, factor = raw, math.pi / 180
    try:
        value = float(number)
    except ValueError:
        raise UserError(f"{option} = {show(text)} is not an angle (15deg, 0.26rad, or a number of degrees)") from None
    from ..model.dynamics.simulate import MAX_ANGLE

    angle = value * factor
    if not (math.isfinite(angle) and abs(angle) <= MAX_ANGLE):
        raise UserError(f"{option} = {show(text)} is outside -{math.degrees(MAX_ANGLE):g}deg <= angle <= "
                        f"{math.degrees(MAX_ANGLE):g}deg (an angle in the plane to the sensor's axis)")
    return angle


def _off_axis(args, design, pulse, criterion, mus, xtol, max_g, damping, survival) -> int:
    """threshold --angle / --angle-curve: the off-axis thresholds (latchopt.model.off_axis)."""
    from ..model.off_axis import DEPARTURE, angle_curve, threshold_at_angle

    mu = mus[0]
    for given, what in ((args.model == "1dof", "--model 1dof (the printed A.2.2 factor)"),
                        (criterion is not None and criterion != "full", f"--criterion {criterion}"),
                        (args.method != "margin", f"--method {args.method}"), (damping, "gas damping"),
                        (survival is not None, "the latch checks"), (len(mus) > 1, "several --mu")):
        if given:
            raise UserError(f"--angle: an off-axis threshold is searched on the 1dof-single model under 'full' by "
                            f"method margin, at one --mu; {what} does not apply")
    if args.angle is not None and args.angle_curve is not None:
        raise UserError("give --angle or --angle-curve, not both")
    kw = dict(pulse=pulse, xtol_g=0.01 if xtol is None else xtol, max_g=max_g)
    head = (f"{args.design}: {describe_pulse(pulse)} pulse, model 1dof-single (latches slaved to the mass; the 2dof "
            f"kernel has no per-latch offsets yet), criterion full, mu = {mu:g}")
    if args.angle is not None:
        angle = _angle("--angle", args.angle)
        if args.plot is not None:
            raise UserError("--plot draws the --angle-curve; one --angle has no curve to draw")
        if args.angle_step != ANGLE_STEP:
            raise UserError("--angle-step is the step of --angle-curve; one --angle has none")
        try:
            r = threshold_at_angle(design, angle, mu, **kw)
        except IntegrationError as exc:
            raise IntegrationError(f"--angle {args.angle}: no threshold: far off the axis the slaved latch self-locks "
                                   f"against the mass and the event cannot be integrated ({exc})") from None
        if args.json:
            emit(json.dumps(json_ready({"design": args.design, "mu": mu, "angle_deg": math.degrees(angle),
                                        "threshold_g": r.threshold_g, "axial_threshold_g": r.axial_g,
                                        "axial_limit_g": r.axial_limit_g, "departure": r.departure,
                                        "transverse_travel_m": r.transverse_travel, "in_range": r.in_range,
                                        "model": "1dof-single", "criterion": "full"})))
            return 0
        if not math.isfinite(r.threshold_g):
            emit(head, f"angle {math.degrees(angle):g} deg: does not latch up to --max-g {max_g:g} g (T(0) = "
                       f"{r.axial_g:.3f} g, T(0)/cos = {r.axial_limit_g:.3f} g)")
            return 0
        emit(head, f"angle {math.degrees(angle):g} deg: threshold {r.threshold_g:.3f} g (T(0) = {r.axial_g:.3f} g, "
                   f"T(0)/cos = {r.axial_limit_g:.3f} g, departure {100 * r.departure:+.3f} %; the mass moves "
                   f"{r.transverse_travel * 1e6:.2f} um across at the peak"
                   + ("" if r.in_range else ", past the latch offset di: outside the model's geometry") + ")")
        return 0
    top = _angle("--angle-curve", args.angle_curve)
    step = _angle("--angle-step", args.angle_step)
    if top <= 0 or step <= 0:
        raise UserError("--angle-curve MAX and --angle-step STEP must be positive angles")
    n = int(math.floor(top / step + 1e-9))
    if n > 200:
        raise UserError(f"--angle-curve {args.angle_curve} in steps of {args.angle_step} is {n} thresholds; "
                        "at most 200")
    plot = check_plot_path("--plot", args.plot, ("png",)) if args.plot is not None else None
    angles = [k * step for k in range(n + 1)]
    line = ProgressLine(sys.stderr if args.json else sys.stdout)
    curve = angle_curve(design, angles, mu, progress=line, **kw)
    line.clear()
    first = None if curve.first_departure is None else math.degrees(curve.first_departure)
    if plot is not None:
        import io

        from ..archive.atomic import atomic_write_bytes
        from ..report.plots import plot_angle_curve

        png = io.BytesIO()
        plot_angle_curve(curve, png, title=f"{args.design}, mu {mu:g}, {describe_pulse(pulse)}", fmt="png")
        atomic_write_bytes(Path(plot), png.getvalue())
    if args.json:
        emit(json.dumps(json_ready({
            "design": args.design, "mu": mu, "model": "1dof-single", "criterion": "full",
            "axial_threshold_g": curve.axial_g, "first_departure_deg": first, "departure_limit": DEPARTURE,
            "points": [{"angle_deg": math.degrees(p.angle), "threshold_g": p.threshold_g,
                        "axial_limit_g": p.axial_limit_g, "departure": p.departure,
                        "transverse_travel_m": p.transverse_travel, "in_range": p.in_range, "failure": p.failure}
                       for p in curve.points]})))
        return 0
    rows = [head, "  angle    T (g)      T(0)/cos (g)   departure   travel across (um)"]
    for p in curve.points:
        if p.failure:
            rows.append(f"  {math.degrees(p.angle):5.1f}   failed: {p.failure}")
            continue
        rows.append(f"  {math.degrees(p.angle):5.1f}   {p.threshold_g:9.3f}  {p.axial_limit_g:9.3f}      "
                    f"{100 * p.departure:+7.3f} %   {p.transverse_travel * 1e6:7.2f}"
                    + ("" if p.in_range else "  (past di: outside the model's geometry)"))
    rows.append(f"first angle departing from T(0)/cos by more than {100 * DEPARTURE:g} %: "
                + (f"{first:.1f} deg" if first is not None else f"none up to {math.degrees(top):g} deg"))
    if plot is not None:
        rows.append(f"plot: {plot}")
    emit(*rows)
    return 0


def cmd_second_shock(args) -> int:
    from ..model.second_shock import second_shock

    adhesion = number("--adhesion", args.adhesion, lo=0.0, hi=1.0, dimension="force")
    damping = number("--damping", args.damping, lo=0.0, hi=MAX_DAMPING)
    k = number("--effective-length-factor", args.k_factor, lo=0.1, hi=10.0)
    sf = number("--safety-factor", args.safety_factor, lo=1.0, hi=100.0)
    design = read_design(args)
    pulse = read_pulse(args)
    try:
        s = second_shock(design, pulse=pulse, adhesion=adhesion, damping=damping, effective_length_factor=k,
                         safety_factor=sf)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    if args.json:
        emit(json.dumps(json_ready({"design": args.design, **s.to_dict(),
                                    "buckles_at_rest": s.unlatch_reverse_g == -math.inf})))
        return 0
    at_rest = s.unlatch_reverse_g == -math.inf
    unlatch = (f"{s.unlatch_reverse_g:.1f} g" if math.isfinite(s.unlatch_reverse_g)
               else "none: the latch gives way at rest" if at_rest else "beyond the largest shock checked")
    held = ("but the latch gives way at rest (docs/survival.md), so the mass is not held" if at_rest
            else "the mass stays latched")
    emit(f"{args.design}, latched: a second {describe_pulse(pulse)} shock",
         f"  forward (latching direction): the contact opens from {s.opening_g:.2f} g (static lift-off "
         f"{s.static_liftoff_g:.2f} g, dynamic amplification {s.peak_response:.3f}); {held}",
         f"  reverse (onto the latches): the contact stays closed; the mass is freed only if a latch buckles or "
         f"breaks: {unlatch} (K {k:g}, safety factor {sf:g})",
         f"  latched preload {s.preload * 1e6:.1f} uN per latch"
         + (f", contact adhesion {s.adhesion * 1e6:g} uN per latch" if s.adhesion else ""))
    return 0


def cmd_curve(args) -> int:
    import io
    import sys

    from ..archive.atomic import atomic_write_bytes
    from ..model.curve import duration_grid, threshold_curve
    from ..model.pulses import PULSE_SHAPES

    mu = number("--mu", args.mu, **MU_LIMITS)
    max_g = number("--max-g", args.max_g, lo=0.0, lo_open=True, hi=MAX_G)
    shortest = duration_option("--shortest", args.shortest)
    longest = duration_option("--longest", args.longest)
    points = number("--points", args.points, lo=2, hi=1000, integer=True)
    if not shortest < longest:
        raise UserError(f"--shortest = {show(args.shortest)} must be below --longest = {show(args.longest)}")
    if args.pulse not in PULSE_SHAPES:
        raise UserError(f"--pulse = {show(args.pulse)}: the curve takes a pulse kind, one of {', '.join(PULSE_SHAPES)}")
    criteria = ("full", "first-stop") if args.criterion == "both" else (args.criterion,)
    out = check_run_dir("--out", args.out) if args.out is not None else None
    for name in ("curve.csv", "curve.png") if out is not None and out.is_dir() else ():
        assert out is not None
        target = out / name  # the files too, before any simulation
        if target.is_dir() or (target.exists() and not os.access(target, os.W_OK)):
            raise UserError(f"--out {one_line(str(out))}: {name} there is "
                            f"{'a directory' if target.is_dir() else 'not writable'}, so the curve cannot be written")
    design = read_design(args)

    def show_point(p):
        value = f"{p.threshold_g:9.3f} g" if p.latches else f"  > {max_g:g} g"
        print(f"[curve] {p.criterion:10s} {p.duration_s * 1e3:9.4g} ms  {value}  ({p.simulations} simulations, "
              f"{p.seconds:.2f} s)", file=sys.stderr, flush=True)

    curve = threshold_curve(design, mu, durations=duration_grid(shortest, longest, points), criteria=criteria,
                            kind=args.pulse, max_g=max_g, progress=show_point)
    df = curve.frame()
    if out is not None:
        from ..report.plots import plot_threshold_curve

        out.mkdir(parents=True, exist_ok=True)
        text = io.StringIO()
        table = df.assign(design=args.design, mu=mu, pulse=args.pulse, quasi_static_g=curve.quasi_static_g,
                          period_s=curve.period_s)
        table.to_csv(text, index=False)
        atomic_write_bytes(out / "curve.csv", text.getvalue().encode())
        png = io.BytesIO()
        plot_threshold_curve(curve, png, title=f"{args.design}: latching threshold against pulse duration")
        atomic_write_bytes(out / "curve.png", png.getvalue())
    if args.json:
        rows = [{"duration_s": p.duration_s, "criterion": p.criterion,
                 "threshold_g": p.threshold_g if p.latches else None, "latches": p.latches,
                 "simulations": p.simulations} for p in curve.points]
        emit(json.dumps({"design": args.design, "mu": mu, "pulse": args.pulse, "max_g": max_g,
                         "quasi_static_g": curve.quasi_static_g, "period_s": curve.period_s, "rows": rows}))
        return 0
    wide = df.pivot(index="duration_s", columns="criterion", values="threshold_g")
    emit(f"{args.design}: threshold (g) at mu = {mu:g} against {args.pulse} pulse duration",
         f"  quasi-static limit {curve.quasi_static_g:.2f} g, sensor period {curve.period_s * 1e3:.3f} ms",
         "  duration ms  " + "".join(f"{c:>12s}" for c in criteria),
         *(f"  {d * 1e3:11.4g}  " + "".join(f"{wide.loc[d, c]:12.3f}" if wide.loc[d, c] < math.inf
                                            else f"{'> ' + format(max_g, 'g'):>12s}" for c in criteria)
           for d in wide.index),
         *([f"  curve.csv and curve.png in {out}"] if out is not None else []))
    return 0


def add_gas_args(p) -> None:
    """The gas damping options (latchopt.model.gas_damping) of simulate and threshold."""
    p.add_argument("--gas-damping", action="store_true",
                   help="damp the mass by the gas film under it (Couette slide film with slip; off in the thesis "
                        "runs; within 20 %% of Table 3.2's measured damping at its measured k)")
    p.add_argument("--pressure", default=None,
                   help="with --gas-damping: the gas pressure, Pa, kPa or MPa (18.67Pa is 140 mTorr) [101325 Pa]")
    p.add_argument("--substrate-gap", default=None,
                   help="with --gas-damping: the gap under the mass, m or with a unit [2um, the buried oxide]")


def add_survival_args(p, shock: str) -> None:
    """The latch-check options (latchopt.model.survival) of simulate and threshold."""
    p.add_argument("--survival", action="store_true",
                   help=f"also check the latch as a column and a beam: buckling and fracture under the latched "
                        f"preload, a --reverse-shock, and the landing and bend of {shock} (docs/survival.md)")
    p.add_argument("--reverse-shock", default=None, help="with --survival: the rated reverse shock in g [0]")
    p.add_argument("--effective-length-factor", dest="k_factor", default=None,
                   help="with --survival: K of the latch's Euler load, 2 a free tip, 0.699 a tip held by a stuck "
                        "catch [2]")
    p.add_argument("--safety-factor", default=None, help="with --survival: the factor on every latch load [1.5]")
    p.add_argument("--fracture-stress", default=None,
                   help="with --survival: the latch's fracture strength, Pa or with a unit (7GPa) [7 GPa, Section 4.8]")


def add_commands(sub) -> None:
    p = sub.add_parser("simulate", help="simulate one shock event")
    add_design_args(p)
    # numbers are read as text and checked in the command (one line per bad value, see common)
    p.add_argument("--accel", required=True, help=f"pulse amplitude in g (0-{MAX_G:g})")
    p.add_argument("--mu", default="0.3", help=f"friction coefficient (0-{MAX_FRICTION:g}) [0.3]")
    p.add_argument("--damping", default=None, help="viscous damping on the mass, N s/m (Eq 4.32) [0]")
    p.add_argument("--damping-ratio", default=None,
                   help="the mass damping as a ratio zeta, c = 2 zeta sqrt(k M) (Table 3.2: 0.102 Design 1, "
                        "0.045 Design 2); instead of --damping")
    p.add_argument("--closure", action="store_true",
                   help="also time the electrical closure after latching: first closure, the closure that lasts "
                        "--dwell, re-openings (2dof, criterion full; latchopt.model.closure)")
    p.add_argument("--dwell", default=None,
                   help="with --closure: how long the contact must stay closed to count, ms without a unit [100us]")
    p.add_argument("--plot", metavar="PNG",
                   help="write a trajectory plot (mass, latch, contact force; with --closure the closure plot) to "
                        "a .png, .pdf or .svg file")
    add_survival_args(p, "this shock")
    add_gas_args(p)
    p.add_argument("--csv", metavar="CSV", help="write the trajectory (t, y, v, x, u, F_N, phase; SI) to a .csv file")
    p.add_argument("--trajectory", action="store_true",
                   help="print the trajectory (t, y, v, x, u, F_N, phase; SI): as CSV rows after the summary, or "
                        "with --json as columns of the JSON object (--csv FILE writes it to a file instead)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("threshold", help="smallest latching amplitude per friction coefficient")
    add_design_args(p)
    p.add_argument("--mu", nargs="+", default=None, help="friction coefficients [0.3 0.6; with --angle 0.3]")
    p.add_argument("--method", choices=list(METHODS), default="margin",
                   help="search: margin (default), thesis (A.2.5's find_thresh), or for criterion full and 2dof "
                        "full-secant or matched (guided by the 1DOF full event, ~3 simulations; docs/criterion.md)")
    p.add_argument("--xtol", default=None, help="bracket width in g [0.01; thesis 0.1]")
    p.add_argument("--guess", default=None,
                   help="starting guess in g [the 1DOF single-factor threshold; 100 for --method thesis]")
    p.add_argument("--max-g", default="1000", help=f"largest amplitude tried, at most {MAX_G:g} [1000]")
    add_survival_args(p, "the first --mu's threshold")
    add_gas_args(p)
    p.add_argument("--angle", default=None, metavar="ANGLE",
                   help="a shock at this angle to the axis in the plane: 15deg, 0.26rad (a bare number is degrees), "
                        "|angle| < 90deg; the threshold is its magnitude, on the 1dof-single model under full "
                        "(docs/ladder.md, off-axis)")
    p.add_argument("--angle-curve", default=None, metavar="MAX",
                   help="thresholds from 0 to MAX (e.g. 45deg) in --angle-step steps, the first angle departing "
                        "from T(0)/cos by more than 1 %%; --plot FILE draws them")
    p.add_argument("--angle-step", default=ANGLE_STEP, metavar="STEP", help=f"the step of --angle-curve [{ANGLE_STEP}]")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="with --angle-curve: the curve as a PNG")
    p.set_defaults(func=cmd_threshold)

    p = sub.add_parser("second-shock", help="a second shock on a latched sensor: the level that opens the contact, "
                       "the reverse shock that frees the mass (Section 3.1.4)")
    p.add_argument("--design", default="design2",
                   help="named design (design1, design2, table4.4, ga-best, hybrid-friction-thesis) or a TOML file "
                        "[design2]")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a design field, SI or with units: Lf=2mm, etch_bias=1um (repeatable)")
    p.add_argument("--pulse", default="half-sine", metavar="KIND[:DURATION] | FILE.csv",
                   help="the second shock's pulse, as simulate takes it [half-sine]")
    p.add_argument("--duration", default=None, help="pulse duration, ms or with a unit [5.9 ms]")
    p.add_argument("--material", default=None, metavar="thesis-optimisation|silicon-110",
                   help="a material preset, before --set [the design's own]")
    p.add_argument("--adhesion", default="0", help="pull-off force of the latched contact per latch, N or with a "
                   "unit (10uN) [0: none; docs/fidelity.md]")
    p.add_argument("--damping", default="0", help="viscous damping on the mass, N s/m, besides A.2.5's zm [0]")
    p.add_argument("--effective-length-factor", dest="k_factor", default="2",
                   help="K of the latch's Euler load for the reverse case [2: a free tip]")
    p.add_argument("--safety-factor", default="1", help="the factor on the latch load for the reverse case [1]")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_second_shock)

    p = sub.add_parser("curve", help="threshold against pulse duration (the datasheet curve), both criteria")
    p.add_argument("--design", default="design2",
                   help="named design (design1, design2, table4.4, ga-best, hybrid-friction-thesis) or a TOML "
                        "file [design2]")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a design field, SI or with units: Lf=2mm, wl=3um (repeatable)")
    p.add_argument("--material", default=None, metavar="thesis-optimisation|silicon-110",
                   help="a material preset, before --set [the design's own]")
    p.add_argument("--mu", default="0.3", help=f"friction coefficient (0-{MAX_FRICTION:g}) [0.3]")
    p.add_argument("--pulse", default="half-sine", help="pulse kind: half-sine, step, triangle [half-sine]")
    p.add_argument("--shortest", default="0.1", help="shortest duration, ms or with a unit [0.1 ms]")
    p.add_argument("--longest", default="50", help="longest duration, ms or with a unit [50 ms]")
    p.add_argument("--points", default="25", help="durations on the log grid [25]")
    p.add_argument("--criterion", choices=["both", "full", "first-stop"], default="both")
    p.add_argument("--max-g", default="1000", help=f"largest amplitude tried, at most {MAX_G:g} [1000]")
    p.add_argument("--out", metavar="DIR", help="write curve.csv and curve.png into DIR")
    p.add_argument("--json", action="store_true", help="print one JSON object with the rows")
    p.set_defaults(func=cmd_curve)


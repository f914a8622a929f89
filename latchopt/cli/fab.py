"""``identify``: effective widths of a fabricated sensor from its measured resonances (Section 3.1.5)."""

from __future__ import annotations

import json
import sys
import time
import warnings

from ..units import check_number, one_line
from .common import OneLineArgumentParser, UserError, emit, read_design

__all__ = ["add_commands"]


def _frequency(option: str, value: str | None) -> float | None:
    if value is None:
        return None
    return check_number(option, value, lo=0.0, lo_open=True, dimension="frequency", error=UserError)


def _optional(option: str, value: str | None, **limits) -> float | None:
    return None if value is None else check_number(option, value, error=UserError, **limits)


def cmd_identify(args) -> int:
    from ..fab.identify import IdentificationWarning, identify

    # every option checked first, each error naming its option
    sensor_f = _frequency("--sensor-frequency", args.sensor_frequency)
    latch_f = _frequency("--latch-frequency", args.latch_frequency)
    reference = _frequency("--latch-reference-frequency", args.latch_reference_frequency)
    q = _optional("--q", args.q, lo=0.5, hi=1e9)
    latch_q = _optional("--latch-q", args.latch_q, lo=0.5, hi=1e9)
    e = _optional("--youngs-modulus", args.youngs_modulus, lo=1.0, hi=1e13, dimension="pressure")
    latch_e = _optional("--latch-youngs-modulus", args.latch_youngs_modulus, lo=1.0, hi=1e13, dimension="pressure")
    rho = _optional("--density", args.density, lo=1e-3, hi=1e5, dimension="density")
    if sensor_f is None and latch_f is None:
        raise UserError("give --sensor-frequency, --latch-frequency or both")
    if q is not None and sensor_f is None:
        raise UserError("--q is the sensor's quality factor: it needs --sensor-frequency")
    if (latch_q is not None or reference is not None or latch_e is not None) and latch_f is None:
        raise UserError("--latch-q, --latch-reference-frequency and --latch-youngs-modulus need --latch-frequency")
    design = read_design(args)
    with warnings.catch_warnings(record=True) as caught:  # implausible inputs: one line each, on stderr
        warnings.simplefilter("always", IdentificationWarning)
        ident = identify(design, sensor_frequency=sensor_f, q=q, latch_frequency=latch_f, latch_q=latch_q,
                         youngs_modulus=e, latch_youngs_modulus=latch_e, density=rho,
                         latch_reference_frequency=reference)
    notes = list(dict.fromkeys(one_line(str(w.message)) for w in caught
                               if issubclass(w.category, IdentificationWarning)))
    for note in notes:
        print(f"warning: {note}", file=sys.stderr, flush=True)
    if args.json:
        emit(json.dumps({"design": args.design, **ident.to_dict(), **({"warnings": notes} if notes else {})}))
        return 0
    lines = [f"{args.design}:"]
    s = ident.sensor
    if s is not None:
        lines += [
            f"  sensor: {s.measured_frequency:g} Hz measured, {s.design_frequency:.2f} Hz drawn "
            f"(E {s.youngs_modulus / 1e9:g} GPa, density {s.density:g} kg/m3, A.2.5 lumped, flexure mass included)",
            f"    Wf {s.effective_width * 1e6:.3f} um effective of {s.drawn_width * 1e6:g} um drawn: "
            f"etch bias {s.etch_bias * 1e6:.3f} um",
            f"    k {s.stiffness:.4g} N/m (drawn {s.design_stiffness:.4g}), "
            f"M {s.mass * 1e9:.2f} ug (drawn {s.design_mass * 1e9:.2f})",
        ]
        if s.quality_factor is not None:
            lines.append(f"    Q {s.quality_factor:g}: zeta = 1/(2Q) = {s.damping_ratio:.4g} (Eq 3.2), "
                         f"damping {s.damping:.4g} N s/m on the mass")
    lt = ident.latch
    if lt is not None:
        calibrated = (f", + {lt.added_mass * 1e12:.2f} ng so the drawn latch is at {lt.reference_frequency:g} Hz"
                      if lt.reference_frequency is not None else "")
        lines += [
            f"  latch: {lt.measured_frequency:g} Hz measured, {lt.design_frequency:.1f} Hz drawn "
            f"(E {lt.youngs_modulus / 1e9:g} GPa, density {lt.density:g} kg/m3, A.2.5 lumped{calibrated})",
            f"    wl {lt.effective_width * 1e6:.3f} um effective of {lt.drawn_width * 1e6:g} um drawn: "
            f"etch bias {lt.etch_bias * 1e6:.3f} um",
            f"    kl {lt.stiffness:.4g} N/m (drawn {lt.design_stiffness:.4g}), "
            f"m {lt.mass * 1e12:.2f} ng (drawn {lt.design_mass * 1e12:.2f})",
        ]
        if lt.quality_factor is not None:
            lines.append(f"    Q {lt.quality_factor:g}: zeta = 1/(2Q) = {lt.damping_ratio:.4g} (Eq 3.2)")
    emit(*lines)
    return 0


def cmd_calibrate(args) -> int:
    import io

    from ..archive.atomic import atomic_write_bytes
    from ..errors import InputError
    from ..fab.calibrate import calibrate, read_measurements
    from .common import ProgressLine, check_plot_path, json_ready, read_criterion

    plot = check_plot_path("--plot", args.plot) if args.plot is not None else None
    bias = None if args.bias is None else check_number("--bias", args.bias, lo=0.0, hi=1e-4, dimension="length",
                                                       error=UserError)
    args.model = "2dof"
    criterion = read_criterion(args) if args.criterion is not None else "full"
    try:
        measurements = read_measurements(args.data)  # errors name the file, line and column
    except InputError as exc:
        raise UserError(str(exc)) from None
    line = ProgressLine(sys.stderr)  # one updating line on a terminal
    start = time.perf_counter()
    try:
        cal = calibrate(measurements, criterion=criterion, bias=bias, progress=lambda s: line(f"[calibrate] {s}"))
    except InputError as exc:
        line.clear()
        raise UserError(f"{one_line(args.data)}: {exc}") from None
    line.done(f"[calibrate] {cal.thresholds_computed} 2DOF thresholds ({cal.simulations} simulations) in "
              f"{time.perf_counter() - start:.0f} s")
    if plot is not None:
        from ..report.plots import plot_calibration

        png = io.BytesIO()
        plot_calibration(cal, png, title=f"{args.data}: criterion {criterion}")
        atomic_write_bytes(plot, png.getvalue())
    if args.json:
        emit(json.dumps(json_ready({"data": args.data, **cal.to_dict()}), allow_nan=False))
        return 0
    b = cal.etch_bias * 1e6
    lines = [f"{args.data}: {len(cal.measured_g)} thresholds, {len(cal.mu)} condition(s), criterion {criterion}",
             f"  etch bias {b:.3f} um" + (" (fixed)" if cal.bias_fixed else
                                          f", 95 % interval [{cal.etch_bias_ci[0] * 1e6:.3f}, "
                                          f"{cal.etch_bias_ci[1] * 1e6:.3f}] um")]
    lines += [f"  mu {c}: {v:.4f}, 95 % interval [{cal.mu_ci[c][0]:.4f}, {cal.mu_ci[c][1]:.4f}]"
              for c, v in cal.mu.items()]
    lines.append("  (mu is model-effective: the friction that makes this model's thresholds match, with every "
                 "other loss folded in; not a material constant of the contact)")
    lines.append(f"  fit: {cal.fit_quality}")
    lines.append(f"  chi2 {cal.chi2:.4g} on {cal.dof} degrees of freedom; residuals (fitted - measured):")
    lines += [f"    {d} {c}: measured {m:.3f} g, fitted {f:.3f} g, residual {f - m:+.3f} g"
              for d, c, m, f in zip(cal.designs, cal.conditions, cal.measured_g, cal.fitted_g, strict=True)]
    if plot is not None:
        lines.append(f"  plot: {plot}")
    emit(*lines)
    return 0


def add_commands(sub) -> None:
    p: OneLineArgumentParser = sub.add_parser(
        "identify", help="effective spring/latch widths and etch bias from measured resonances (Section 3.1.5)",
        description="Effective spring/latch widths and etch bias from measured resonances (Section 3.1.5). "
                    "Implausible inputs (a sensor outside 10 Hz-10 kHz, a latch outside 100 Hz-1 MHz, an implied "
                    "etch bias above 3 um or below -1 um, E or density far from silicon's) are still identified, "
                    "with one warning line per measurement on stderr.")
    p.add_argument("--design", default="design2",
                   help="the drawn design: named (design1, design2, table4.4, ga-best) or a TOML file [design2]")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a design field, SI or with units: Lf=2mm (repeatable)")
    p.add_argument("--sensor-frequency", help="measured first sensor resonance, Hz or with a unit (294.8Hz)")
    p.add_argument("--q", help="measured sensor quality factor (Eq 3.1); gives zeta = 1/(2Q)")
    p.add_argument("--latch-frequency", help="measured latch resonance (18.79kHz)")
    p.add_argument("--latch-q", help="measured latch quality factor")
    p.add_argument("--latch-reference-frequency",
                   help="the drawn latch's frequency to calibrate the latch mass to (Table 3.3: 30.97kHz)")
    p.add_argument("--youngs-modulus", help="E for spring and latch [the design's, 160GPa]")
    p.add_argument("--latch-youngs-modulus", help="E for the latch [--youngs-modulus]; Table 3.3 used 169GPa")
    p.add_argument("--density", help="density [the design's, 2330 kg/m3]")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_identify)

    p = sub.add_parser("calibrate", help="etch bias and friction per condition from measured thresholds (Section 5.1)")
    p.add_argument("data", help="CSV: design, condition, threshold_g [, pulse, sigma_g] (one row per measurement)")
    p.add_argument("--criterion", default=None, metavar="full|first-stop",
                   help="latch criterion of the model thresholds [full]")
    p.add_argument("--bias", help="fix the etch bias (e.g. 1um) and fit the friction only")
    p.add_argument("--plot", metavar="PNG", help="measured vs fitted thresholds and mu per condition")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_calibrate)

"""Regenerate docs/reset-demonstration.md: python docs/make_reset_demonstration.py

The thesis reset its sensors with the V-beam actuators ("a sensor that resets at 15V/108mA in
air at atmospheric pressure will reset at 7V/50mA at an air pressure of 140mT", Section 2.4;
93 cycles, Fig 3.16). latchopt's reset check called the V-beam unable to reset Design 2 under
the 823 K plastic-onset limit. This script tests the model against the demonstration: one free
parameter (the resistivity rho0) fitted at the air point, the 140 mTorr point predicted, and
the mechanics' own floor on the peak temperature of any drive.
"""

from __future__ import annotations

import datetime as dt
import math
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from scipy.optimize import brentq  # noqa: E402

from latchopt import SensorDesign  # noqa: E402
from latchopt.actuators.reset import reset_check  # noqa: E402
from latchopt.actuators.vbeam import VBeamActuator  # noqa: E402
from latchopt.errors import InputError  # noqa: E402

AIR = dict(voltage=15.0, current=0.108)
LOW = dict(voltage=7.0, current=0.050, pressure=0.140 * 133.322)  # 140 mTorr in Pa
TC = 4.7e-8  # d rho / d T (ohm m / K), Section 4.8


def main() -> None:
    base = VBeamActuator()
    r_air, r_low = AIR["voltage"] / AIR["current"], LOW["voltage"] / LOW["current"]
    # the mean resistivity of a beam at each point: R_total = (rho_mean L / A) / n_beams
    rho_air = r_air * base.n_beams * base.area / base.length
    mean_t = [(rho0, 298 + (rho_air - rho0) / TC) for rho0 in (1e-5, 2e-5, 3e-5, 5e-5)]

    def volts(rho0: float) -> float:
        return base.replace(resistivity=rho0).operate(AIR["current"]).voltage

    rho_fit = brentq(lambda r: volts(r) - AIR["voltage"], 1e-5, 6e-5, xtol=1e-12)
    fit = base.replace(resistivity=rho_fit)
    air = fit.operate(AIR["current"])
    low = fit.replace(pressure=LOW["pressure"])

    def stroke_gap(act: VBeamActuator, i: float) -> float:  # the same expansion (stroke) as at the air point
        try:
            return act.operate(i).expansion - air.expansion
        except InputError:  # past melting: hotter than needed
            return 1.0

    i_low = brentq(lambda i: stroke_gap(low, i), 1e-3, AIR["current"], xtol=1e-7)
    pred = low.operate(i_low)
    vacuum = fit.replace(pressure=1e-6)
    i_vac = brentq(lambda i: stroke_gap(vacuum, i), 1e-3, AIR["current"], xtol=1e-7)
    p_low = LOW["voltage"] * LOW["current"]
    p_air = AIR["voltage"] * AIR["current"]
    from latchopt.actuators.materials import gas_conduction_factor

    rarefied = float(gas_conduction_factor(air.mean_temperature, LOW["pressure"], base.gap))
    # radiation from every face of the five beams at the air point's mean temperature, emissivity 1
    radiation = (5.670374e-8 * (air.mean_temperature**4 - 298.0**4) * 2 * (base.height + base.width)
                 * base.length * base.n_beams)
    d2 = SensorDesign.named("design2")
    verdicts = []
    needs = []
    for label, act in (("A.2.1 rho0 5e-5, air (the default)", base), (f"fitted rho0 {rho_fit:.3g}, air", fit),
                       (f"fitted rho0 {rho_fit:.3g}, 140 mTorr", low)):
        c = reset_check(d2, act, mu=0.3)
        onset = reset_check(d2, act, mu=0.3, peak_temperature_limit="plastic-onset")
        needs.append(c)
        need = (f"{c.min_current * 1e3:.1f} mA, {c.min_voltage:.2f} V, {c.min_peak_temperature:.0f} K peak"
                if math.isfinite(c.min_current) else "no current delivers the stroke before the beam melts")
        verdicts.append((label, "yes" if c.resettable else f"no ({c.limited_by})",
                         "yes" if onset.resettable else f"no ({onset.limited_by})", need))
    pushes = []
    for fraction in (1.0, 0.8, 0.65, 0.5):
        a = fraction * d2.ll
        c = reset_check(d2, fit, mu=0.3, push_point=a)
        onset = reset_check(d2, fit, mu=0.3, push_point=a, peak_temperature_limit="plastic-onset")
        pushes.append((f"{a * 1e6:.0f} um ({fraction:g} ll)", f"{c.requirement.travel * 1e6:.1f} um",
                       f"{c.requirement.force * 1e6:.0f} uN", f"{c.min_current * 1e3:.1f} mA",
                       f"{c.min_peak_temperature:.0f} K", f"{c.min_peak_any_drive:.0f} K",
                       "yes" if c.resettable else f"no ({c.limited_by})",
                       "yes" if onset.resettable else f"no ({onset.limited_by})"))
    from latchopt.actuators.transient import first_mode_rate, pulsed_reset

    tau = 1.0 / first_mode_rate(fit)
    held = reset_check(d2, fit, mu=0.3)
    held_default = reset_check(d2, base, mu=0.3)
    pulses = []
    for width in (10e-3, 3e-3, 1e-3, 0.3e-3):
        r, r0 = pulsed_reset(held, width), pulsed_reset(held_default, width)
        pulses.append((f"{width * 1e3:g} ms", f"{r.current * 1e3:.1f} mA", f"{r.peak_temperature:.0f} K",
                       f"{r0.current * 1e3:.1f} mA", f"{r0.peak_temperature:.0f} K"))
    near = reset_check(d2, base, mu=0.3, push_point=0.8 * d2.ll)
    near_short, near_long = pulsed_reset(near, 0.1e-3), pulsed_reset(near, 0.32e-3)
    floor = needs[0].min_peak_any_drive
    req = needs[0].requirement
    expansion = base.expansion_for(req.force, req.travel)
    free_only = base.uniform_temperature_for(base.expansion_for(0.0, req.travel))
    found = [c.min_peak_temperature for c in needs if math.isfinite(c.min_peak_temperature)]
    peaks = f"{min(found):.0f}-{max(found):.0f}"
    air_need = needs[1].min_current
    lines = [
        "# The V-beam reset against the thesis' demonstration",
        "",
        f"Generated by `python docs/make_reset_demonstration.py` on {dt.date.today()} ({platform.machine()}, "
        f"Python {platform.python_version()}). Back to the [README](../README.md); the reset check itself is",
        "in [actuators-reset.md](actuators-reset.md), the V-beam model in [actuators-vbeam.md](actuators-vbeam.md).",
        "",
        "Section 2.4: \"a sensor that resets at 15V/108mA in air at atmospheric pressure will reset at",
        "7V/50mA at an air pressure of 140mT\"; Fig 3.16 shows 93 latch-reset cycles. The sensor is not",
        "named; the reset actuator is the Section 2.1 one (five V-beams, 5 x 600 um segments; we take",
        "Section 3.3's 3 deg). The checks below are for Design 2 (its latch is Design 1's: the same",
        "reset stroke, 28 um, and a larger preload).",
        "",
        "## What the two points say without a thermal model",
        "",
        f"* Both points have the same resistance, {r_air:.1f} and {r_low:.1f} ohm, so the beams' mean",
        "  resistivity, and with rho(T) = rho0 + 4.7e-8 (T - 298) (Section 4.8) their mean temperature, is",
        "  the same at both: the reset happens at a fixed mean temperature, at 1.62 W in air and",
        f"  {p_low:.2f} W at 140 mTorr. The gas takes {(p_air - p_low) / p_air:.0%} of the air power at that"
        " temperature.",
        f"* The mean resistivity is {rho_air:.3g} ohm m. The mean temperature depends on rho0, which the thesis",
        "  gives two ways (Section 2.3: 1-3 mohm cm; A.2.1: 5 mohm cm):",
        "",
        "| rho0 (ohm m) | mean beam temperature at both reset points |",
        "|---|---|",
    ]
    lines += [f"| {r:.0e} | {t:.0f} K |" for r, t in mean_t]
    lines += [
        "",
        "  With Section 2.3's wafer (rho0 <= 3e-5) the beams' *mean* is 890-1300 K: above the 823 K (550 °C)",
        "  that the reset check applies to the *peak* temperature, at a reset demonstrated 93 times.",
        "",
        "## The model, fitted at the air point, predicting 140 mTorr",
        "",
        f"* One free parameter, rho0, fitted so the model draws 15.00 V at 108 mA in air: rho0 = {rho_fit:.4g}",
        f"  ohm m ({rho_fit * 100 * 1e3:.2f} mohm cm, just above Section 2.3's range). The model then has the",
        f"  beams at {air.mean_temperature:.0f} K mean and {air.max_temperature:.0f} K peak, with a free stroke of"
        f" {air.free_displacement * 1e6:.1f} um.",
        "* The gas pressure enters the air-gap loss through the temperature-jump factor (latchopt/actuators/",
        "  materials.py `gas_conduction_factor`: Kn = lambda / g, 1/(1 + 2 beta Kn), normalised to the",
        f"  thesis' atmospheric Eq 4.60; 1/{1 / rarefied:.0f} at 140 mTorr across the 2 um gap). Nothing is"
        " refitted.",
        f"* **Predicted at 140 mTorr** (the current that gives the air point's stroke): **{i_low * 1e3:.1f} mA**,"
        f" {pred.voltage:.2f} V,",
        f"  {pred.power * 1e3:.0f} mW, {pred.resistance:.0f} ohm, peak {pred.max_temperature:.0f} K. **Measured: 50 mA,"
        " 7 V, 350 mW, 140 ohm.**",
        f"  In a perfect vacuum the model gives {i_vac * 1e3:.1f} mA: the residual gas no longer matters at 140 mTorr.",
        "",
        "The model misses the low-pressure point by a factor 2 in current and 5 in power, and its",
        f"resistance there ({pred.resistance:.0f} ohm) is not the measured 140 ohm: without the gas, its beam"
        " loses heat",
        "only to the anchors, its temperature profile turns parabolic, and the same stroke comes at a",
        "far lower mean temperature and power than the device needed. The device has a heat path the",
        "model lacks, one that does not scale with the gas pressure: the yoke and the latch it pushes",
        "(the model's apex is adiabatic), the anchors' spreading into the substrate (the model holds",
        f"them at 298 K), radiation ({radiation * 1e3:.0f} mW from every face at the air point's mean"
        " temperature, emissivity 1: too small alone). Such a path also",
        f"carries heat in air, so the model's air temperatures ({air.max_temperature:.0f} K peak at 108 mA) are too"
        " high by an amount the two points",
        f"cannot fix without fitting both. A sink at the apex would also flatten the profile and lower the {peaks} K",
        "peaks a steady reset needs, but not below the floor of the next section.",
        "",
        "## The floor under any drive: the limit, not the thermal model, stands in the way",
        "",
        f"* The reset needs the stroke {req.travel * 1e6:.0f} um (3 um gap + the latch's"
        f" {req.deflection * 1e6:.0f} um) against {req.force * 1e6:.0f} uN: on the load line (Eq 3.4) a blocked"
        " force of F + n k travel, so by Eq 4.64",
        f"  an expansion of each half-beam of {expansion * 1e6:.3f} um (Eq 4.62: the integral of f(T) = alpha(T)"
        " (T - 298) over the half-beam).",
        "* f rises with T, so a temperature field's largest f is at least its mean: the hottest node of *any*",
        "  field with that expansion is at least the uniform temperature that gives it,",
        f"  **{floor:.0f} K** ({floor - 273.15:.0f} °C; `ResetCheck.min_peak_any_drive`,"
        " `VBeamActuator.uniform_temperature_for`).",
        "  No thermal model, heat path, pulse width or duty cycle enters: only the mechanics (Eq 4.53-4.64,",
        f"  the stroke and the force). The free stroke alone, without the latch's force, needs {free_only:.0f} K.",
        "  The anchors are held at 298 K, so no field reaches the floor: a short pulse flattens the profile",
        "  towards it, a steady drive sits above it (1014-1021 K).",
        f"* Independently, the measured resistance puts the beams' *mean* at {dict(mean_t)[3e-5]:.0f} K for"
        " rho0 = 3e-5 (the top of",
        "  Section 2.3's range) and higher below it. The two agree: the demonstrated device ran near 900 K at",
        "  every reset, and was reset 93 times.",
        "* So a peak limit of 823 K (550 °C) cannot be met by the thesis' device under any model of this",
        "  actuator. A missing heat path (above) changes the current a reset takes, not the temperature its",
        "  stroke needs. What was wrong is the way the limit was applied: as a failure bound.",
        "* The thesis does not apply it so either. Of the V-beams: \"the two constraints on the high end of the",
        "  applied force are overheating that can melt the actuator and buckling of the individual actuator",
        "  beams\" (Section 3.3). Of its actuators' limits: \"the fracture strength of silicon is taken to be",
        "  7 GPa. Plastic deformation is not considered because there is no reliable relationship between",
        "  yield stress and temperature available\" (Section 4.8.1), and plastic failures \"typically occurred",
        "  when the actuator was driven past the current required for maximum deflection\". 550 °C is the",
        "  *onset* of plastic deformation (Section 4.8, refs 65-66), which needs a stress as well.",
        "",
        "## The reset verdict (Design 2, mu 0.3)",
        "",
        "The default limit is now `melting` (1687 K, the electro-thermal model's edge) with Euler buckling, as",
        "Sections 3.3 and 4.8.1 limit the thesis' thermal actuators; `plastic-onset` (823.15 K) is kept by name,",
        "and every check says whether its peak passes 823 K.",
        "",
        "| V-beam model | resettable (melting, buckling: the default) | resettable (plastic-onset) | needs |",
        "|---|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in verdicts]
    lines += [
        "",
        f"* With the fitted rho0 the model resets Design 2 in air at {air_need * 1e3:.1f} mA,"
        f" {air_need / AIR['current'] - 1:+.1%} off the demonstrated 108 mA (within the +-15 % asked), with its",
        "  peak above the 550 °C onset, as the device's must have been.",
        "* At 140 mTorr the model cannot reset at all (the beam runs away first), while the device reset at",
        "  50 mA: the model's vacuum heat balance is wrong, as above. That row stays \"no\" and is not tuned.",
        "* Not modelled: the fatigue or creep of 93 cycles near 900 K, and a yield stress against temperature",
        "  (the thesis has none); the V-beams' fracture (7 GPa) is not checked by `reset`.",
        f"* `reset --vbeam-resistivity {rho_fit:.4g} [--pressure 18.67Pa] [--peak-temperature-limit plastic-onset]`",
        "  reproduces each row.",
        "",
        "## Where the actuator pushes the latch",
        "",
        "The rows above push the latch at its tip, where the catch is. Fig 2.2, which shows the release",
        "mechanism, is not in the text, so the push point is an assumption. Nearer the anchor the latch needs",
        "more force (`reset --push-point`, latchopt/actuators/reset.py: a point load on the cantilever against",
        "the catch's friction at the tip), and for Design 2's latch, whose stiffness dominates its need, a",
        "shorter stroke (a latch whose need is mostly friction, as Table 4.4's, needs a longer one). For the",
        "stiff V-beam (786 N/m against the latch's 4.2 N/m) the stroke decides, so the current and the peak",
        "fall (fitted rho0, air, mu 0.3):",
        "",
        "| push point from the anchor | stroke | force | current | steady peak | floor of any drive | resettable "
        "(default) | resettable (plastic-onset) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(r) + " |" for r in pushes]
    lines += [
        "",
        "A push point short of the tip would lower the model's 114 mA below the demonstrated 108 mA and",
        "bring the peak under 823 K. The demonstration does not say where the actuator pushed, so the push",
        "point is not fitted to it: the tip stays the default, the bound the catch's geometry sets.",
        "",
        "## A pulsed reset",
        "",
        "Section 2.1.1's remedy for overheating is \"a reset signal with a defined pulsewidth\". The transient",
        "model (`latchopt.actuators.transient`: the heat equation behind Eq 4.55 on the same grid, backward",
        "Euler, silicon's specific heat from ref [63]) gives the current whose pulse reaches the reset's",
        "expansion at its end, and the peak then (`reset --pulse-width 1ms`). The beam's slowest thermal mode",
        f"decays in {tau * 1e3:.2f} ms (conduction to the anchors and the gap; the thesis measured 270-350 Hz",
        "cut-offs for its rotational actuators, Fig 3.40). Design 2, mu 0.3, at the tip:",
        "",
        "| pulse | current (fitted rho0) | peak at its end | current (A.2.1 rho0 5e-5) | peak at its end |",
        "|---|---|---|---|---|",
        f"| held | {held.min_current * 1e3:.1f} mA | {held.min_peak_temperature:.0f} K | "
        f"{held_default.min_current * 1e3:.1f} mA | {held_default.min_peak_temperature:.0f} K |",
    ]
    lines += ["| " + " | ".join(r) + " |" for r in pulses]
    lines += [
        "",
        "A shorter pulse needs more current and ends cooler, toward the floor of any drive (897 K), never",
        "below it: pulsing cannot keep this reset under 823 K. Pushed at 0.8 ll (A.2.1 rho0; floor"
        f" {near.min_peak_any_drive:.0f} K) a 0.1 ms pulse would end at {near_short.peak_temperature:.0f} K,"
        " but that is shorter than ~10 periods of",
        "the latch (31 us for Design 2), where the model's quasi-static push no longer holds (`reset` says",
        f"so); a 0.32 ms pulse ends at {near_long.peak_temperature:.0f} K.",
        "With A.2.1's resistivity a 1 ms pulse needs about the demonstrated 108 mA; that is not a fit (the",
        "demonstration's pulse width is not given) and its voltage is not the 15 V.",
    ]
    lines += [
        "",
    ]
    Path(__file__).with_name("reset-demonstration.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

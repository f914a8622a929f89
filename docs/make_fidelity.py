"""Regenerate docs/fidelity.md from the committed model: python docs/make_fidelity.py"""

from __future__ import annotations

import datetime as dt
import math
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from latchopt import SensorDesign, Tolerances, friction_sensitivity, latch_threshold, simulate  # noqa: E402
from tests.test_fidelity import fig46_case  # noqa: E402

rows: list[tuple[str, str, str, str]] = []


def row(case, thesis, ours, diff):
    rows.append((case, thesis, ours, diff))


def main() -> None:
    d2 = SensorDesign.named("design2")
    opt = SensorDesign.named("table4.4")
    ga = SensorDesign.named("ga-best")
    d1 = SensorDesign.named("design1")

    lp = d2.lumped()
    row("Design 2 M (Table 4.1)", "2.65e-7 kg", f"{lp.M:.4g} kg", f"{(lp.M / 2.65e-7 - 1) * 100:+.2f} %")
    row("Design 2 k (Table 4.1)", "1.324 N/m", f"{lp.k:.4g} N/m", f"{(lp.k / 1.324 - 1) * 100:+.2f} %")
    row("contact stiffness kc (Table 4.1)", "5.57e5 N/m", f"{lp.kc:.4g} N/m", f"{(lp.kc / 5.57e5 - 1) * 100:+.2f} %")
    lo = opt.lumped()
    row("Table 4.4 M", "396 ug", f"{lo.M * 1e9:.1f} ug", f"{(lo.M / 396e-9 - 1) * 100:+.2f} %")
    row("Table 4.4 k", "2.76 N/m", f"{lo.k:.4g} N/m", f"{(lo.k / 2.76 - 1) * 100:+.2f} %")
    row("Table 4.4 m", "80 ng", f"{lo.m * 1e12:.1f} ng", f"{(lo.m / 80e-12 - 1) * 100:+.2f} %")
    row("Table 4.4 kl", "0.1 N/m", f"{lo.kl:.4g} N/m", f"{(lo.kl / 0.1 - 1) * 100:+.2f} %")
    row("Design 2 footprint (Fig 2.1)", "3.1 x 2.55 mm", f"{d2.mass_width * 1e3:.3g} x "
        f"{(d2.Hm + 2 * d2.suspension_band_height) * 1e3:.3g} mm", "0")

    t = {}
    g = 89.0
    for mu in (0.1, 0.3, 0.6, 0.8):
        t[mu] = latch_threshold(d2, mu, guess_g=g, criterion="first-stop").threshold_g
        g = t[mu]
    row("Design 2 T(mu=0.1) (Fig 4.19)", "89 g", f"{t[0.1]:.2f} g", f"{t[0.1] - 89:+.2f} g")
    row("Design 2 T(mu=0.8) (Fig 4.19)", "183 g", f"{t[0.8]:.2f} g", f"{t[0.8] - 183:+.2f} g")
    s2 = friction_sensitivity(t[0.3], t[0.6])
    row("Design 2 S (Section 4.6, 'about 0.3')", "0.3", f"{s2:.3f}", f"{s2 - 0.3:+.3f} (see note 1)")
    o3 = latch_threshold(opt, 0.3, criterion="first-stop").threshold_g
    o6 = latch_threshold(opt, 0.6, guess_g=o3, criterion="first-stop").threshold_g
    o1 = latch_threshold(opt, 0.1, guess_g=o3, criterion="first-stop").threshold_g
    o8 = latch_threshold(opt, 0.8, guess_g=o6, criterion="first-stop").threshold_g
    row("Table 4.4 T(0.3)", "98 g", f"{o3:.2f} g", f"{o3 - 98:+.2f} g")
    row("Table 4.4 T(0.6)", "98.6 g", f"{o6:.2f} g", f"{o6 - 98.6:+.2f} g")
    so = friction_sensitivity(o3, o6)
    row("Table 4.4 S", "0.006", f"{so:.4f}", f"{so - 0.006:+.4f}")
    row("Table 4.4 T(0.1)..T(0.8) (Fig 4.26)", "98.2-99.8 g", f"{o1:.2f}-{o8:.2f} g",
        f"{o1 - 98.2:+.2f} / {o8 - 99.8:+.2f} g")
    g3 = latch_threshold(ga, 0.3, criterion="first-stop").threshold_g
    g6 = latch_threshold(ga, 0.6, guess_g=1.2 * g3, criterion="first-stop").threshold_g
    sg = friction_sensitivity(g3, g6)
    row("GA best x0 of A.2.6: S (Fig 4.24/4.25)", "0.19", f"{sg:.3f} (T {g3:.1f} / {g6:.1f} g)", f"{sg - 0.19:+.3f}")

    f46 = simulate(fig46_case(), 120, 0.1, criterion="first-stop")
    row("Fig 4.6 case: first contact", "1.059 ms", f"{f46.contact_time * 1e3:.4f} ms",
        f"{(f46.contact_time - 1.059e-3) * 1e6:+.1f} us")
    row("Fig 4.6 case: past the latch", "~1.4 ms", f"{f46.latch_time * 1e3:.3f} ms",
        f"{(f46.latch_time - 1.4e-3) * 1e6:+.0f} us")
    row("Fig 4.6 case: largest bounce", "0.4-0.5 um", f"{f46.max_bounce * 1e6:.2f} um",
        "in range" if 0.4e-6 <= f46.max_bounce <= 0.5e-6 else f"{(f46.max_bounce - 0.4e-6) * 1e6:+.2f} um from 0.4")
    row("Fig 4.6 case: peak contact force (Fig 4.8)", "~2.5 mN", f"{f46.peak_contact_force * 1e3:.2f} mN",
        f"{(f46.peak_contact_force / 2.5e-3 - 1) * 100:+.0f} % (note 2)")
    row("Fig 4.6 case: losses of contact", "'many'", f"{f46.contact_losses}", "-")
    row("latch frequency (Table 4.1)", "44.7 kHz", f"{fig46_case().latch_frequency / 1e3:.1f} kHz", "0")

    for name, design, duration in (("Design 2", d2, 5.9e-3), ("Design 1", d1, 8e-3)):
        from latchopt.model.pulses import half_sine

        ratios = []
        for mu in (0.1, 0.3, 0.6):
            two = latch_threshold(design, mu, pulse=half_sine(duration), criterion="first-stop").threshold_g
            pulse = half_sine(duration)
            one = latch_threshold(design, mu, model="1dof", pulse=pulse, guess_g=1.4 * two, criterion="first-stop")
            single = latch_threshold(design, mu, model="1dof-single", pulse=pulse, guess_g=two, criterion="first-stop")
            ratios.append((mu, two, one.threshold_g, single.threshold_g))
        thesis = "+10 to +20 %" if name == "Design 2" else "~+30 %"
        ours = ", ".join(f"mu {mu}: {one / two - 1:+.0%} (single factor {s / two - 1:+.1%})"
                         for mu, two, one, s in ratios)
        row(f"1DOF vs 2DOF, {name} (Fig 4.13)", thesis, ours, "note 3")

    ladder = []
    for name, design, mu in (("Design 2", d2, 0.3), ("Table 4.4", opt, 0.3)):
        for f in (10.0, 3.0, 1.0, 0.1, 0.01):
            r = latch_threshold(design, mu, tolerances=Tolerances().scaled(f), guess_g=95.0, criterion="first-stop")
            ladder.append((name, f, r.threshold_g, r.simulations, r.seconds))

    lines = [
        "# Fidelity report",
        "",
        f"Generated by `python docs/make_fidelity.py` on {dt.date.today()} ({platform.machine()}, Python "
        f"{platform.python_version()}) from the committed model at default tolerances. The same rows are",
        "asserted, with the tolerances of MODEL.md, in `tests/test_fidelity.py`. Nothing was tuned to land here.",
        "",
        "| case | thesis | latchopt | difference |",
        "|---|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    lines += [
        "",
        "## Convergence ladder (threshold vs tolerance, mu = 0.3, cold start at 95 g)",
        "",
        "Factor multiplies rtol (1e-4) and the position tolerance (0.5 x the penetration scale",
        "kl (r - di) / kc). The search precision is 0.01 g.",
        "",
        "| design | tolerance factor | threshold (g) | simulations | seconds |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| {n} | {f:g} | {t_:.4f} | {s} | {sec:.2f} |" for n, f, t_, s, sec in ladder]
    lines += [
        "",
        "## Notes",
        "",
        "1. **Design 2 friction sensitivity.** Section 4.6 calls Design 2's sensitivity \"0.3\"; the",
        "   converged printed equations give T(0.3) and T(0.6) whose ratio is 0.35. Both thresholds at",
        "   mu = 0.1 and 0.8 match Fig 4.19 within 1 g, so the curve's end points agree and the thesis'",
        "   0.3 is a rounded figure read off a coarse (0.1 g bisection, unconverged ode45) curve. Left as is.",
        "2. **Peak contact force.** Sampled at step ends; the thesis' Fig 4.8 came from ode45 output",
        "   with MaxStep 0.1 us, whose first-contact penetration is larger (the text notes the bounce",
        "   and force grow with the time step). Our value is the converged one.",
        "3. **1DOF model (Fig 4.13).** The printed A.2.2 code carries the factor 2 twice (in F and in",
        "   2F/M); run as printed (`model=\"1dof\"`) it over-predicts the 2DOF threshold by 30-70 %",
        "   (Design 2) and 55-100 % (Design 1), more than Fig 4.13's 10-20 % / 30 %. With the single",
        "   factor of Eq 4.13 (`model=\"1dof-single\"`) it falls within 0.2 % of the 2DOF threshold: the",
        "   quasi-static limit of the 2DOF contact. Neither reproduces Fig 4.13's size, so Fig 4.13 was",
        "   probably made with other parameters (A.2.2 uses kl = 4.44 N/m from E = 169 GPa and a step",
        "   input). The direction (1DOF above 2DOF) is asserted; the printed factor is the default.",
        "4. **Numerics.** With the thesis' ode45 settings (AbsTol 1e-6 m on a nanometre contact) the",
        "   contact is not resolved. Our tolerances are set on the penetration scale; the ladder above",
        "   shows the threshold fixed to < 0.001 g once the factor is <= 1.",
    ]
    lines += fabricated_section()
    lines += actuator_section()
    Path(__file__).with_name("fidelity.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def fabricated_section() -> list[str]:
    """Tables 3.2 and 3.3 (harmonic tests) through latchopt.fab.identify, and Table 5.1's 1 um bias."""
    from latchopt.fab import identify_latch, identify_sensor

    def u(x, digits=3):  # metres as um
        return f"{x * 1e6:.{digits}f} um"

    out = [
        "",
        "## Fabricated devices: Tables 3.2 and 3.3",
        "",
        "Section 3.1.5 measured the first resonance of each sensor (latches broken off) and of a latch,",
        "and varied the spring (latch) width in the model until it gave the measured frequency.",
        "`latchopt.fab.identify_sensor` / `identify_latch` (CLI `python -m latchopt identify`) do the same",
        "on the lumped model of `SensorDesign.lumped()`, with brentq; Q and zeta = 1/(2Q) are Eq 3.1-3.2.",
        "Tolerance (asserted in `tests/test_fab.py`): every latchopt value rounds to the printed one,",
        "i.e. lies within half a unit of its last printed digit; rows marked *differs* are explained below.",
        "",
        "| quantity | thesis design | latchopt design | thesis measured | latchopt from measurement |",
        "|---|---|---|---|---|",
    ]
    sensors = {}
    for name, label, f, q in (("design1", "Design 1", 174.8, 4.9), ("design2", "Design 2", 294.8, 11.2)):
        s = identify_sensor(SensorDesign.named(name), f, q=q)
        sensors[name] = s
        printed = {"design1": ("211", "342", "0.601", "0.412", "0.102"),
                   "design2": ("356", "265", "1.324", "0.907", "0.045")}[name]
        out += [
            f"| {label} resonance (Table 3.2) | {printed[0]} Hz | {s.design_frequency:.2f} Hz | {f:g} Hz | (input) |",
            f"| {label} mass M | {printed[1]} ug | {s.design_mass * 1e9:.2f} ug | -- | {s.mass * 1e9:.2f} ug |",
            f"| {label} spring k | {printed[2]} N/m | {s.design_stiffness:.4f} N/m | {printed[3]} N/m | "
            f"{s.stiffness:.4f} N/m |",
            f"| {label} spring width Wf | 12 um | {u(s.drawn_width, 0)} | 10.6 um | {u(s.effective_width)} "
            f"(bias {u(s.etch_bias)}) |",
            f"| {label} Q, zeta (Eq 3.2) | -- | -- | {q:g}, {printed[4]} | {q:g}, {s.damping_ratio:.4f} |",
        ]
    d2 = SensorDesign.named("design2")
    latch_runs = (
        ("A.2.5 latch, E 160 GPa (default)", {}),
        ("A.2.5 latch, E 169 GPa", {"youngs_modulus": 169e9}),
        ("E 169 GPa, calibrated to 30.97 kHz", {"youngs_modulus": 169e9, "reference_frequency": 30.97e3}),
    )
    latches = {}
    for label, kw in latch_runs:
        lt = identify_latch(d2, 18.79e3, q=332, **kw)
        latches[label] = lt
        differs = "" if "reference_frequency" in kw else " *differs*"
        out += [
            f"| latch resonance (Table 3.3), {label} | 30.97 kHz | {lt.design_frequency / 1e3:.2f} kHz{differs} | "
            f"18.79 kHz | (input) |",
            f"| latch effective mass m, {label} | 0.117 ug | {lt.design_mass * 1e9:.4f} ug{differs} | 0.104 ug | "
            f"{lt.mass * 1e9:.4f} ug{differs} |",
            f"| latch stiffness kl, {label} | 4.44 N/m | {lt.design_stiffness:.3f} N/m"
            f"{' *differs*' if 'youngs_modulus' not in kw else ''} | 1.44 N/m | {lt.stiffness:.4f} N/m{differs} |",
            f"| latch width wl, {label} | 8 um | 8 um | 5.5 um | {u(lt.effective_width)} (bias {u(lt.etch_bias)})"
            f"{differs} |",
        ]
    out.append(f"| latch Q, zeta (Eq 3.2) | -- | -- | 332, 0.0015 | 332, {lt.damping_ratio:.5f} |")

    # Table 5.1: the shock-test fit with lines 1 um narrower than drawn (Section 5.1)
    built = {n: SensorDesign.named(n).replace(etch_bias=1e-6) for n in ("design1", "design2")}
    kl169 = built["design2"].replace(youngs_modulus=169e9).lumped().kl
    k1 = built["design1"].lumped().k
    k1_169 = built["design1"].replace(youngs_modulus=169e9).lumped().k
    out += [
        f"| Table 5.1 (etch_bias = 1 um): kl at 7 um, E 169 GPa | -- | -- | 2.98 N/m | {kl169:.3f} N/m |",
        f"| Table 5.1: latch m at 7 um | -- | -- | 97 ng | {built['design2'].lumped().m * 1e12:.1f} ng |",
        f"| Table 5.1: Design 1 k at 11 um | -- | -- | 0.529 N/m | {k1:.3f} N/m (E 160), {k1_169:.3f} (E 169) "
        "*differs* |",
    ]
    drawn_t = latch_threshold(d2, 0.3, criterion="first-stop").threshold_g
    biased_t = latch_threshold(built["design2"], 0.3, criterion="first-stop").threshold_g
    ident = d2.replace(Wf=sensors["design2"].effective_width, wl=latches[latch_runs[0][0]].effective_width)
    ident_t = latch_threshold(ident, 0.3, criterion="first-stop").threshold_g
    out += [
        f"| Design 2 threshold, mu 0.3, drawn / etch_bias 1 um / identified widths | -- | {drawn_t:.2f} g | -- | "
        f"{biased_t:.2f} g / {ident_t:.2f} g |",
    ]

    # what a bias would do to the proof mass, left out of the model (etch_bias thins Wf and wl only)
    area = d2.proof_mass_area
    loss = d2.Hm + d2.mass_width + d2.etch_holes * 2 * 20e-6 + 2 * 120e-6  # m^2 of mass lost per m of bias
    per_um = loss * 1e-6 / area
    b = sensors["design2"].etch_bias
    s2 = sensors["design2"]  # Wf with M held at the drawn value: k(W) = (2 pi f)^2 M_drawn, k ~ W^3
    fixed_m = s2.drawn_width * ((2 * math.pi * s2.measured_frequency) ** 2 * s2.design_mass
                                / s2.design_stiffness) ** (1 / 3)
    shift = per_um * b * 1e6 / 3 * sensors["design2"].effective_width  # f ~ W^1.5 / sqrt(M): dW/W = dM/M / 3
    out += [
        "",
        "Differences, and why:",
        "",
        "* **Sensor (Table 3.2): reproduced.** The thesis' sensor calculation is A.2.5's: E = 160 GPa, density",
        "  2330 kg/m3, and M *with* one third of the flexure mass (the printed 342 / 265 ug include it; without it",
        "  Design 2 would be 260 ug). latchopt solves Wf with the flexure mass at the width being solved for; holding",
        f"  M at the drawn value instead gives {u(fixed_m)} on Design 2 ({(fixed_m - s2.effective_width) * 1e9:+.0f}"
        " nm)."
        " Both designs give the same effective width",
        f"  ({u(sensors['design1'].effective_width)} and {u(sensors['design2'].effective_width)}), as the thesis says"
        " (10.6 um for both).",
        "* **Latch (Table 3.3): the thesis' latch model is not A.2.5's.** Table 3.3's kl = 4.44 N/m is Eq 4.30 at",
        "  E = 169 GPa (the value in A.2.3 and the A.2.5 comments), not A.2.5's 160 GPa (4.21 N/m). Its design",
        "  effective mass 0.117 ug (= kl / (2 pi 30.97 kHz)^2) is not A.2.5's m = 33/140 (ll + 40 um) wl t rho +",
        "  pi r^2/4 t rho = 0.1025 ug, nor Table 4.1's ll wl t rho / 3 = 56.4 ng. The difference between its two",
        "  columns (0.117 - 0.104 ug over 8 - 5.5 um) is A.2.5's width term to within the rounding, so its latch",
        "  carries a larger width-independent (tip) mass: 0.0734 ug against A.2.5's 0.0586 ug quarter disc. The",
        "  formula is not printed. With A.2.5's latch (what the 2DOF model simulates) the measured 18.79 kHz gives",
        f"  {u(latches[latch_runs[0][0]].effective_width)} (E 160 GPa) or"
        f" {u(latches[latch_runs[1][0]].effective_width)}"
        " (E 169 GPa); adding the constant",
        f"  mass that puts the drawn latch at 30.97 kHz ({latches[latch_runs[2][0]].added_mass * 1e12:.1f} ng,"
        " `reference_frequency=30.97e3`, `--latch-reference-frequency`)",
        f"  reproduces the whole Table 3.3 column: {u(latches[latch_runs[2][0]].effective_width)},"
        f" {latches[latch_runs[2][0]].stiffness:.3f} N/m, {latches[latch_runs[2][0]].mass * 1e9:.4f} ug.",
        "* **Etch bias.** The harmonic tests imply different biases for the spring (1.42 um) and the latch",
        "  (2.5-2.8 um); Section 5.1's shock-test fit used about 1 um for both (Table 5.1, reproduced above with",
        "  `etch_bias=1e-6`: kl 2.98 N/m at E 169 GPa, m 97 ng). Table 5.1's Design 1 k = 0.529 N/m is not Eq 4.29 at",
        "  11 um for either modulus (it is 11.5 um at 160 GPa); Table 5.1's Design 2 k is missing from the text.",
        "* **Proof mass left as drawn by default.** `etch_bias` thins Wf and wl only. Etching the mass too shrinks",
        f"  its outline and grows its 20 um holes ({d2.etch_holes} on Design 2): -{per_um * 100:.2f} % of Mm per um of"
        f" bias; at the identified {u(b, 2)} that would",
        f"  lower the identified Wf by {shift * 1e9:.0f} nm. That is the opt-in `etch_mass=True` variant of"
        " SensorDesign (its lumped() M); identify keeps the default.",
    ]
    return out


def actuator_section() -> list[str]:
    """The thesis' actuator numbers against latchopt's (issue 15); details in docs/actuators-*.md."""
    import numpy as np

    from latchopt.actuators.rotational import RotationalActuator, rotation_curve, thermal_cutoff
    from latchopt.actuators.vbeam import TABLE_4_5, VBeamActuator

    beam = VBeamActuator.table_4_5(3.0)
    limit = 192 * TABLE_4_5["E"] * TABLE_4_5["b"] * TABLE_4_5["t"] ** 3 / 12 / TABLE_4_5["L"] ** 3
    near_zero = VBeamActuator.table_4_5(1e-4).stiffness().stiffness
    worst = max(abs(VBeamActuator.table_4_5(d).stiffness().stiffness / VBeamActuator.table_4_5(d).frame_stiffness()
                    - 1) for d in np.linspace(0.25, 4.0, 16))
    t34 = {2: (138.9, 388.0, 648.5, 1014.9), 3: (324.1, 736.1, 1046, 1355.4), 4: (211.5, 313.6, 319.5, 790.3)}
    ratios = {d: [m / VBeamActuator.table_4_5(d).replace(n_beams=n + 1).total_stiffness for n, m in enumerate(v)]
              for d, v in t34.items()}
    k_meas = {5e-6: 3.03e-6, 7e-6: 4.94e-6, 10e-6: 8.59e-6}
    k_ours = {w: RotationalActuator(length=400e-6, width=w).rotational_stiffness for w in k_meas}
    cut = {w: thermal_cutoff(RotationalActuator(length=400e-6, width=w)) for w in k_meas}
    a21 = rotation_curve(RotationalActuator())
    rows = [
        ("V-beam k, theta -> 0 (Eq 4.54, Table 4.5)", f"192EI/L^3 = {limit:.3f} N/m", f"{near_zero:.3f} N/m", ""),
        ("V-beam k at 3 deg (Table 4.5, Fig 4.28)", "0-300 N/m over 0-4 deg (no values printed)",
         f"{beam.stiffness().stiffness:.2f} N/m", ""),
        ("Eq 4.53 vs FEA over 0-4 deg (Fig 4.28)", "within 1.2 %", f"within {worst * 100:.2f} % of an exact frame",
         "our FEA stand-in is a Timoshenko frame"),
        *[(f"Table 3.4, {d} deg, 1-4 beams: measured / ours", "1", " / ".join(f"{r:.2f}" for r in ratios[d]),
           "the thesis doubts these itself") for d in t34],
        *[(f"k_theta, L 400 um, w {w * 1e6:g} um (Fig 3.36)", f"{k:.3g} N m/rad", f"{k_ours[w]:.3g} N m/rad",
           f"{(k_ours[w] / k - 1) * 100:+.1f} %") for w, k in k_meas.items()],
        ("A.2.1 run, free rotation at 12 mA", "not printed (A.2.1 reproduced line by line in tests)",
         f"{a21.rotation_deg[-1]:.4f} deg", ""),
        *[(f"cutoff, L 400 um, w {w * 1e6:g} um (Fig 3.40)", f"~{c0:g} Hz", f"{cut[w]:.0f} Hz",
           f"{(cut[w] / c0 - 1) * 100:+.0f} %; handbook specific heat, not a thesis model")
          for w, c0 in zip(k_meas, (350, 285, 270), strict=True)],
    ]
    out = ["", "## Actuators (Sections 3.2, 4.7, 4.8, A.2.1)", "",
           "Every thesis number with its explanation is in docs/actuators-vbeam.md and docs/actuators-rotational.md;",
           "the reset check in docs/actuators-reset.md. The headline numbers, computed here:", "",
           "| case | thesis | latchopt | difference / note |", "|---|---|---|---|"]
    out += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    out += [
        "",
        "## See also",
        "",
        "* [Shock-test fit: Section 5.1](calibration-5.1.md) (issue 14; `python docs/fit_section_5_1.py`).",
        "* [V-beam actuator: every thesis number](actuators-vbeam.md) (Section 4.7, Table 3.4, Fig 3.33).",
        "* [Rotational actuator: every thesis number](actuators-rotational.md) (Section 4.8, A.2.1, Figs 3.36-5.8).",
        "* [Robustness to the fab](robustness.md) (issue 14; `python docs/make_robustness.py`).",
    ]
    return out


if __name__ == "__main__":
    main()

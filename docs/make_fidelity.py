"""Regenerate docs/fidelity.md from the committed model: python docs/make_fidelity.py"""

from __future__ import annotations

import datetime as dt
import math
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from latchopt import SensorDesign, Tolerances, friction_sensitivity, latch_threshold, simulate  # noqa: E402
from tests.test_fidelity import VIDEO_CASES, VIDEO_FRAME, fig46_case, video_case  # noqa: E402

rows: list[tuple[str, str, str, str]] = []


def _md_rows(table) -> list[str]:
    """Markdown table rows of ``table``'s tuples."""
    return ["| " + " | ".join(str(x) for x in r) + " |" for r in table]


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
    lines += _md_rows(rows)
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
    lines += video_section()
    lines += second_shock_section()
    lines += gas_section()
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
    out += _md_rows(rows)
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


def _frames(t0: float, t1: float) -> str:
    """The video frames (1-based, frame 1 at t = 0) with the mass in contact, between t0 and t1 (s)."""
    first = math.ceil(t0 / VIDEO_FRAME) + 1
    last = math.floor(t1 / VIDEO_FRAME) + 1
    return f"{first}-{last}" if last >= first else "none"


def _restitution(c, pulse_end: float) -> tuple[float, float, float, float]:
    """(smallest, largest ratio of successive flight times after the pulse over the first ten
    bounces, first landing after the pulse, its flight): a flight lasts in proportion to the
    landing speed under the spring's nearly constant pull, so the ratio is the bounce's
    effective restitution."""
    iv = [ab for ab in c.closed_intervals if ab[0] > pulse_end and ab[0] < c.closure_time]
    flights = [b0 - a1 for (_, a1), (b0, _) in zip(iv, iv[1:], strict=False)]
    flights = [f for f in flights if f > 5e-6]
    ratios = [b / a for a, b in zip(flights, flights[1:], strict=False)][:10] or [math.nan]
    return min(ratios), max(ratios), (iv[0][1] if iv else math.nan), (flights[0] if flights else math.nan)


def video_section() -> list[str]:
    """Section 5.2 (high-speed video) and 3.1.2-3.1.3 (electrical closure) against the model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from latchopt import simulate
    from latchopt.model.closure import closure_timing

    ms = 1e3
    runs = {name: (video_case(name), video_case(name, damped=False)) for name in VIDEO_CASES}
    rows = []
    for name, (c, c0) in runs.items():
        th = VIDEO_CASES[name]["thesis"]

        def show_t(v):
            return f"{v[0]:g}-{v[1]:g} ms" if isinstance(v, tuple) else f"~{v:g} ms"

        rows.append((f"{name}: first contact (92 um)", show_t(th["contact"]),
                     f"{c.first_contact_time * ms:.3f} ms", f"{c0.first_contact_time * ms:.3f} ms"))
        rows.append((f"{name}: latched (150 um)", show_t(th["latch"]), f"{c.latch_time * ms:.3f} ms",
                     f"{c0.latch_time * ms:.3f} ms"))
        rows.append((f"{name}: video frames with the mass on the latch (frame 1 at t = 0)",
                     "9-11" if name == "Design 1" else "not stated",
                     _frames(c.first_contact_time, c.latch_time), _frames(c0.first_contact_time, c0.latch_time)))
        rows.append((f"{name}: first electrical closure", show_t(th["first_closure"]) if "first_closure" in th
                     else "not monitored", f"{c.first_closure_time * ms:.3f} ms",
                     f"{c0.first_closure_time * ms:.3f} ms"))
        rows.append((f"{name}: closed for good (100 us dwell), re-openings",
                     f"{show_t(th['closure'])}, \"several\" bounces" if "closure" in th else "not monitored",
                     f"{c.closure_time * ms:.3f} ms, {c.reopenings}",
                     f"{c0.closure_time * ms:.3f} ms, {c0.reopenings}"))
    c2 = runs["Design 2"][0]
    e_lo, e_hi, landing, flight = _restitution(c2, VIDEO_CASES["Design 2"]["duration"])
    from latchopt.model.dynamics.simulate import POST_LATCH_ZM

    lp2 = SensorDesign.named("design2").replace(etch_bias=1e-6).lumped()
    c_zm = 2 * POST_LATCH_ZM * math.sqrt(lp2.k / lp2.M)  # A.2.5: cm = 2 zm sqrt(k/M), used in N s/m
    zeta_zm = c_zm / (2 * math.sqrt(lp2.k * lp2.M))
    zeta_contact = c_zm / (2 * math.sqrt((lp2.k + 2 * lp2.kaxial) * lp2.M))
    need = 1 - flight / (VIDEO_CASES["Design 2"]["thesis"]["closure"] / ms - landing)
    fig46 = simulate(fig46_case(), 120.0, 0.1, trajectory=True)
    f46 = closure_timing(fig46_case(), 120.0, 0.1)

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, (name, (c, c0)) in zip(axes, runs.items(), strict=True):
        for timing, style, label in ((c, "-", f"model, zeta {VIDEO_CASES[name]['zeta']} (Table 3.2)"),
                                     (c0, "--", "model, no mass damping")):
            tr = timing.result.trajectory
            ax.plot(tr.t * ms, tr.y * 1e6, style, lw=1.0, label=label)
        th = VIDEO_CASES[name]["thesis"]
        for key, colour in (("contact", "C1"), ("latch", "C3"), ("first_closure", "C2"), ("closure", "C4")):
            if key not in th:
                continue
            v = th[key]
            if isinstance(v, tuple):
                ax.axvspan(v[0], v[1], color=colour, alpha=0.15, label=f"thesis: {key} window")
            else:
                ax.axvline(v, color=colour, ls=":", lw=1.2, label=f"thesis: {key.replace('_', ' ')} ~{v:g} ms")
        ax.axhline(92, color="0.5", lw=0.6)
        ax.axhline(150, color="0.2", lw=0.6)
        for k in range(40):
            ax.axvline(k * VIDEO_FRAME * ms, color="0.85", lw=0.5, zorder=0)
        ax.set_xlim(0, min(c.closure_time * ms * 1.15, 14))
        ax.set_title(f"{name}: {VIDEO_CASES[name]['accel_g']:g} g, {VIDEO_CASES[name]['duration'] * ms:g} ms, "
                     f"mu 0.1, 1 um bias")
        ax.set_xlabel("time (ms; grey: video frames)")
        ax.set_ylabel("mass travel (um; 92 contact, 150 latched)")
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(Path(__file__).with_name("fidelity-video-5.2.png"), dpi=110)
    plt.close(fig)

    out = ["", "## High-speed video (Section 5.2) and electrical closure (Sections 3.1.2-3.1.3)", "",
           "The two filmed cases with the inputs the thesis gives (5.2: the 1 um narrowing of 5.1, mu = 0.1, the",
           "damping of the harmonic tests; the A.2.5 comments name 27.5 g / 7.52 ms and 103.72 g / 2.2 ms), the",
           "mass damping ratio of Table 3.2 (c = 2 zeta sqrt(k M)), half-sine pulses, criterion full;",
           "`latchopt.model.closure` times the circuit (closed while the mass rests on the metallised flat",
           "backs, y < ybar after latching). `tests/test_fidelity.py` pins these event times. CLI:",
           "`python -m latchopt simulate --design design2 --set etch_bias=1um --accel 103.72 --pulse",
           "half-sine:2.2ms --mu 0.1 --damping-ratio 0.045 --closure --plot closure.png`.", "",
           "| case | thesis | latchopt (Table 3.2 damping) | latchopt (no mass damping) |", "|---|---|---|---|"]
    out += _md_rows(rows)
    out += [
        "",
        "![the video cases](fidelity-video-5.2.png)",
        "",
        "* **Design 2 (frame-synchronised)**: first contact and latching fall inside the thesis' 0.75-1 ms",
        "  window.",
        "* **Design 1**: the thesis set its time zero by matching its own model, so its \"about 1.8 / 2.6 ms\"",
        "  is no independent clock. Without mass damping the model has the mass on the latch in frames",
        "  9-11, as Fig 5.2 says; the Table 3.2 damping (zeta 0.102) delays it by one frame. The latch's",
        "  own measured damping (Table 3.3, zeta 0.0015) is not modelled in the sliding phase (A.2.5",
        "  `latchfr` has none) and is negligible against its contact forces.",
        f"* **First closure, Design 2**: {c2.first_closure_time * ms:.2f} ms against ~1.3 ms: after passing",
        "  ybar the mass flies on to the 170 um frame stop of A.2.5 `shock_final` and back; the stop and its",
        "  stiffness (kaxial) are the printed code's, not a measured geometry.",
        f"* **Closed for good, Design 2**: {c2.closure_time * ms:.2f} ms after {c2.reopenings} re-openings, against",
        "  2.9 ms and \"several\" bounces. Not tuned away; the cause is the latched contact of A.2.5:",
        "  a linear axial spring (kaxial) whose only losses are viscous. The printed zm = 3e-7, used",
        f"  as A.2.5 uses it (cm = 2 zm sqrt(k/M) in N s/m), is a damping ratio of {zeta_zm:.2f} on the",
        "  suspension mode (25 x Table 3.2's), which is why the damped and undamped columns barely",
        f"  differ, but only {zeta_contact:.4f} on the mass ringing against the latch backs: the impact",
        "  itself loses almost nothing. The model's successive flights after the pulse shrink by",
        f"  ratios of {e_lo:.2f} to {e_hi:.2f} over the first ten bounces (rising: the drag acts in flight);",
        f"  its first landing after the pulse ends at {landing * ms:.3f} ms with a {flight * 1e6:.0f} us flight,",
        "  and a constant restitution whose geometric sum of flights ends at 2.9 ms would be",
        f"  e ~ {need:.2f}. Nothing in the thesis measures a restitution (the impact of the mass on the",
        "  Au-coated latch, the latch's bending and the squeeze film under the 2.5 x 3.1 mm mass all take",
        "  energy the model does not), so none is assumed: the model's closure time is an upper bound",
        "  for a contact that loses more per impact. A separation counts as an opening beyond 1 nm",
        "  (`min_gap`, the roughness scale of the metal films); counted from any separation the",
        "  closure comes later and with more re-openings.",
        "* **Sliding-phase bounce (Fig 4.9, \"after about 40 us there is no longer any loss of contact\")**:",
        "  in the Fig 4.6 case (A.2.3: 120 g, 5.9 ms, mu 0.1) our last loss of contact is",
        f"  {(f46.last_sliding_loss_time - fig46.contact_time) * 1e6:.0f} us after first contact"
        f" ({fig46.contact_losses} losses). The latch has no damping in",
        "  A.2.5 `latchfr`, so its contact-mode oscillation persists; the thesis' own text says the",
        "  bounce it saw grew with ode45's time step, and an explicit solver with MaxStep 0.1 us damps",
        "  that oscillation numerically. Our step control resolves it (docs/performance.md), so the",
        "  losses continue until the mass passes the latch.",
    ]
    return out


def gas_section() -> list[str]:
    """Table 3.2's measured damping against the slide film under the mass (model.gas_damping)."""
    from latchopt.model.gas_damping import gas_damping

    rows = []
    for name, k_meas, z_meas in (("design1", 0.412, 0.102), ("design2", 0.907, 0.045)):
        d = SensorDesign.named(name)
        z = gas_damping(d) / (2 * math.sqrt(k_meas * d.lumped().M))
        t0 = latch_threshold(d, 0.3).threshold_g
        t1 = latch_threshold(d, 0.3, damping=gas_damping(d)).threshold_g
        rows.append((f"{name}: damping ratio (Table 3.2, harmonic Q)", f"{z_meas:g}", f"{z:.3f}",
                     f"{(z / z_meas - 1) * 100:+.0f} %; the film only, nothing fitted"))
        rows.append((f"{name}: T(0.3), 5.9 ms, without / with the film", "no damping in the thesis runs",
                     f"{t0:.2f} / {t1:.2f} g", f"{(t1 / t0 - 1) * 100:+.1f} %"))
    out = ["", "## Gas damping (Section 6.3's open question; Table 3.2)", "",
           "`python -m latchopt threshold --design design2 --mu 0.3 --gas-damping [--pressure 18.67Pa]`: the",
           "Couette slide film under the mass across the 2 um gap, with slip (latchopt.model.gas_damping), at the",
           "damping ratios at the measured k of Table 3.2 (the model's own k, M give 0.069 and 0.041), the",
           "thresholds with the model's k and M. Off by default: the thesis' thresholds have no damping. A",
           "problem spec damps every shock of its evaluations with `[gas_damping] pressure = \"101.325kPa\"`",
           "(`substrate_gap`, default 2 um; docs/specs.md).", "",
           "| case | thesis | latchopt | note |", "|---|---|---|---|"]
    out += _md_rows(rows)
    return out


def second_shock_section() -> list[str]:
    """Section 3.1.4 (a second shock on a latched Design 1) against latchopt.model.second_shock."""
    from latchopt import half_sine
    from latchopt.model.pulses import G
    from latchopt.model.second_shock import second_shock

    measured = 53.7
    rows = []
    needs = {}
    for label, d in (("design values", SensorDesign.named("design1")),
                     ("1 um bias (Section 5.1)", SensorDesign.named("design1").replace(etch_bias=1e-6))):
        s = second_shock(d, pulse=half_sine(8.24e-3))
        short = second_shock(d, pulse=half_sine(0.1e-3))
        lp = d.lumped()
        needs[label] = (measured * lp.M * G - lp.k * lp.ybar) / (2 + lp.k / lp.kaxial)
        rows.append((f"Design 1, {label}: contact opens (8.24 ms / 0.1 ms pulse)", f"first at {measured:g} g "
                     "(lowest observed)", f"{s.opening_g:.2f} / {short.opening_g:.2f} g",
                     f"adhesion {needs[label] * 1e6:.0f} uN per latch would give {measured:g} g"))
        rows.append((f"Design 1, {label}: reverse shock that frees the mass (a latch buckles or breaks)",
                     "not tested", f"{s.unlatch_reverse_g:.0f} g", "K 2, no safety factor: the eccentric column "
                     "breaks just before its Euler load"))
    d1 = SensorDesign.named("design1")
    lengths = (0.02e-3, 0.05e-3, 0.1e-3, 0.5e-3, 1e-3, 2e-3, 8.24e-3)
    over = ", ".join(f"{t * 1e3:g} ms {second_shock(d1, pulse=half_sine(t)).opening_g:.1f} g" for t in lengths)
    rows.append(("Design 1, design values: opening level over half-sine lengths", f"<= {measured:g} g, length "
                 "not stated", over, "all below the measured bound"))
    out = ["", "## A second shock on a latched sensor (Section 3.1.4)", "",
           "`python -m latchopt second-shock --design design1 --pulse half-sine:8.24ms`"
           " (latchopt.model.second_shock; the thesis does not give the pulse length, 8.24 ms is its standard"
           " test pulse, A.2.5).", "",
           "| case | thesis | latchopt | note |", "|---|---|---|---|"]
    out += _md_rows(rows)
    out += [
        "",
        "* The thesis shocked a latched Design 1 \"with progressively higher pulses until contact was lost\":",
        f"  {measured:g} g is the first level that opened it, an upper bound on the opening level, and larger",
        "  pulses opened it \"at a similar acceleration level\", so the level is about fixed near 50 g.",
        "* The model's contact opens where the pulse overcomes the suspension's pull k ybar (any pulse",
        "  longer than ~0.7 ms, 60 periods of the mass on the latches, is quasi-static; a short pulse is",
        "  amplified up to 1.8x and opens lower). That is half the measured level at the design values and",
        "  40 % at the 1 um bias of Section 5.1. Not tuned away: the thesis' own harmonic k (Table 3.2,",
        "  0.412 N/m) would lower the model's level further. What would hold the contact harder is physics",
        "  the model leaves out; the likeliest is adhesion of the Au-on-Au contact (Section 2.3's",
        f"  metallisation): {needs['design values'] * 1e6:.0f}-{needs['1 um bias (Section 5.1)'] * 1e6:.0f} uN"
        " per latch would account for it,",
        "  but the thesis measures no pull-off force (and its contact resistance, 300 ohm over 93",
        "  cycles, says nothing of one), so the default is none (`--adhesion` takes one).",
    ]
    return out


if __name__ == "__main__":
    main()

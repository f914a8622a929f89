"""Regenerate docs/fidelity.md from the committed model: python docs/make_fidelity.py"""

from __future__ import annotations

import datetime as dt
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
        t[mu] = latch_threshold(d2, mu, guess_g=g).threshold_g
        g = t[mu]
    row("Design 2 T(mu=0.1) (Fig 4.19)", "89 g", f"{t[0.1]:.2f} g", f"{t[0.1] - 89:+.2f} g")
    row("Design 2 T(mu=0.8) (Fig 4.19)", "183 g", f"{t[0.8]:.2f} g", f"{t[0.8] - 183:+.2f} g")
    s2 = friction_sensitivity(t[0.3], t[0.6])
    row("Design 2 S (Section 4.6, 'about 0.3')", "0.3", f"{s2:.3f}", f"{s2 - 0.3:+.3f} (see note 1)")
    o3 = latch_threshold(opt, 0.3).threshold_g
    o6 = latch_threshold(opt, 0.6, guess_g=o3).threshold_g
    o1 = latch_threshold(opt, 0.1, guess_g=o3).threshold_g
    o8 = latch_threshold(opt, 0.8, guess_g=o6).threshold_g
    row("Table 4.4 T(0.3)", "98 g", f"{o3:.2f} g", f"{o3 - 98:+.2f} g")
    row("Table 4.4 T(0.6)", "98.6 g", f"{o6:.2f} g", f"{o6 - 98.6:+.2f} g")
    so = friction_sensitivity(o3, o6)
    row("Table 4.4 S", "0.006", f"{so:.4f}", f"{so - 0.006:+.4f}")
    row("Table 4.4 T(0.1)..T(0.8) (Fig 4.26)", "98.2-99.8 g", f"{o1:.2f}-{o8:.2f} g",
        f"{o1 - 98.2:+.2f} / {o8 - 99.8:+.2f} g")
    g3 = latch_threshold(ga, 0.3).threshold_g
    g6 = latch_threshold(ga, 0.6, guess_g=1.2 * g3).threshold_g
    sg = friction_sensitivity(g3, g6)
    row("GA best x0 of A.2.6: S (Fig 4.24/4.25)", "0.19", f"{sg:.3f} (T {g3:.1f} / {g6:.1f} g)", f"{sg - 0.19:+.3f}")

    f46 = simulate(fig46_case(), 120, 0.1)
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
            two = latch_threshold(design, mu, pulse=half_sine(duration)).threshold_g
            one = latch_threshold(design, mu, model="1dof", pulse=half_sine(duration), guess_g=1.4 * two)
            single = latch_threshold(design, mu, model="1dof-single", pulse=half_sine(duration), guess_g=two)
            ratios.append((mu, two, one.threshold_g, single.threshold_g))
        thesis = "+10 to +20 %" if name == "Design 2" else "~+30 %"
        ours = ", ".join(f"mu {mu}: {one / two - 1:+.0%} (single factor {s / two - 1:+.1%})"
                         for mu, two, one, s in ratios)
        row(f"1DOF vs 2DOF, {name} (Fig 4.13)", thesis, ours, "note 3")

    ladder = []
    for name, design, mu in (("Design 2", d2, 0.3), ("Table 4.4", opt, 0.3)):
        for f in (10.0, 3.0, 1.0, 0.1, 0.01):
            r = latch_threshold(design, mu, tolerances=Tolerances().scaled(f), guess_g=95.0)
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
    Path(__file__).with_name("fidelity.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

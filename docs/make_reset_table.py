"""Print the reset tables of docs/actuators-reset.md (Markdown) from latchopt.actuators.reset.

    python docs/make_reset_table.py

Every named design (NAMED_DESIGNS) and the archived optima (the full-criterion friction optimum,
both ends of the friction-footprint fronts, the yield-100g optimum and the nsga2-robust front's
lowest bias sensitivity) with both thesis actuators, mu = 0.3 and 0.8, the default
limits (melting, buckling checked), the verdict under the 823 K plastic onset, and the one with
buckling ignored; then the two thesis numbers the requirement can be compared with.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from latchopt.actuators.reset import ACTUATORS, reset_check, reset_requirement
from latchopt.model.design import NAMED_DESIGNS, SensorDesign

RUNS = Path(__file__).resolve().parents[1] / "runs"
VARIABLES = ("Lf", "Wf", "Hm", "wl", "ll")


def _archived() -> dict[str, SensorDesign]:
    """The archived optima, as built: each run's own fixed etch bias is kept."""
    from latchopt.optimize.specs import load_run

    picks = {"hybrid-friction": [("", lambda r: r.iloc[0])],
             "nsga2-footprint-thesis": [("lowest S", lambda r: r.loc[r.friction_sensitivity.idxmin()]),
                                 ("smallest", lambda r: r.loc[r.footprint_mm2.idxmin()])],
             "nsga2-footprint": [("lowest S", lambda r: r.loc[r.friction_sensitivity.idxmin()]),
                                      ("smallest", lambda r: r.loc[r.footprint_mm2.idxmin()])],
             "nsga2-robust": [("lowest bias sensitivity", lambda r: r.loc[r.bias_sensitivity_per_um.idxmin()])],
             "yield-100g": [("", lambda r: r.iloc[0])]}
    out = {}
    for run, rules in picks.items():
        path = RUNS / run / "result.csv"
        if not path.is_file():
            continue
        res = pd.read_csv(path)
        base = load_run(run, RUNS.parent).problem.base_design()
        for label, pick in rules:
            row = pick(res)
            out[f"{run} {label}".strip()] = base.replace(**{v: float(row[v]) for v in VARIABLES})
    return out


def designs() -> dict[str, SensorDesign]:
    return {**{name: SensorDesign.named(name) for name in NAMED_DESIGNS}, **_archived()}



def verdict(check) -> str:
    return "yes" if check.resettable else f"no ({check.limited_by})"


def table(mu: float) -> None:
    print(f"\nmu = {mu}\n")
    print("| design | need: travel, force (kl δ + μN) | actuator | min current | voltage | power | peak T "
          "| buckling ratio | resettable (defaults: melting, buckling) | current_margin | resettable "
          "(plastic-onset) | resettable (no buckling check) | no drive below |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, design in designs().items():
        req = reset_requirement(design, mu)
        need = (f"{req.travel * 1e6:.0f} µm, {req.force * 1e6:.1f} µN "
                f"({req.latch_force * 1e6:.1f} + {req.friction_force * 1e6:.1f})")
        for act in ACTUATORS:
            c = reset_check(design, act, mu=mu)
            onset = reset_check(design, act, mu=mu, peak_temperature_limit="plastic-onset")
            free = reset_check(design, act, mu=mu, check_buckling=False)
            floor = f"{c.min_peak_any_drive:.0f} K" if c.min_peak_any_drive == c.min_peak_any_drive else "—"
            print(f"| {name} | {need} | {act} | {c.min_current * 1e3:.2f} mA | {c.min_voltage:.2f} V "
                  f"| {c.min_power * 1e3:.0f} mW | {c.min_peak_temperature:.0f} K | {c.buckling_ratio:.2f} "
                  f"| {verdict(c)} | {c.current_margin:+.3f} | {verdict(onset)} | {verdict(free)} | {floor} |")


def requirements(mu: float) -> None:
    print(f"\nrequirement per latch, mu = {mu}\n")
    print("| design | kl | deflection r − di | travel | kl δ | preload k y_l / 2 | μ N | force | latch Euler ratio |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in NAMED_DESIGNS:
        r = reset_requirement(SensorDesign.named(name), mu)
        print(f"| {name} | {r.kl:.3f} N/m | {r.deflection * 1e6:.1f} µm | {r.travel * 1e6:.1f} µm "
              f"| {r.latch_force * 1e6:.1f} µN | {r.preload * 1e6:.1f} µN | {r.friction_force * 1e6:.1f} µN "
              f"| {r.force * 1e6:.1f} µN | {r.latch_buckling_ratio:.2f} |")


def main() -> None:
    requirements(0.3)
    for mu in (0.3, 0.8):
        table(mu)
    d1 = SensorDesign.named("design1")
    lp = d1.lumped()
    req = reset_requirement(d1, 0.3)
    print(f"\nDesign 1 latched preload on the mass 2 N = {2 * req.preload * 1e6:.1f} µN = "
          f"{2 * req.preload / lp.M / 9.81:.1f} g of acceleration away from the latch (Section 3.1.4: 53.7 g)")
    c = reset_check(SensorDesign.named("design2"), "vbeam-thesis", mu=0.3)
    print(f"Design 2, vbeam-thesis, mu 0.3: {c.min_current * 1e3:.1f} mA, {c.min_voltage:.1f} V, "
          f"{c.min_peak_temperature:.0f} K (Section 2.4: resets at 108 mA / 15 V in air)")


if __name__ == "__main__":
    main()

"""Regenerate docs/survival.md from the committed model: python docs/make_survival.py

The latch checks (latchopt.model.survival) of the thesis' designs and of latchopt's friction
optima, and where the friction optimum moves when the checks are required
(runs/hybrid-friction-survival against runs/hybrid-friction and Table 4.4).
"""

from __future__ import annotations

import datetime as dt
import math
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import pandas as pd  # noqa: E402

from latchopt import SensorDesign, latch_threshold  # noqa: E402
from latchopt.model.survival import FIXED_FREE, FIXED_PINNED, latch_survival  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
VARIABLES = ("Lf", "Wf", "Hm", "wl", "ll")
REVERSE_G = 100.0
SHOCK_FACTOR = 1.2


def _optimum(run: str) -> SensorDesign | None:
    path = ROOT / "runs" / run / "result.parquet"
    if not path.exists():
        return None
    row = pd.read_parquet(path).iloc[0]
    return SensorDesign.named("design2").replace(**{v: float(row[v]) for v in VARIABLES})


def _designs() -> dict[str, SensorDesign]:
    out = {"Design 1": SensorDesign.named("design1"), "Design 2": SensorDesign.named("design2"),
           "Table 4.4 optimum": SensorDesign.named("table4.4"),
           "hybrid-friction-thesis (first-stop optimum)": SensorDesign.named("hybrid-friction-thesis")}
    for run, label in (("hybrid-friction", "hybrid-friction (full-criterion optimum)"),
                       ("hybrid-friction-survival", "hybrid-friction-survival (checks required)")):
        d = _optimum(run)
        if d is not None:
            out[label] = d
    return out


def _fmt(x: float, scale: float = 1.0, digits: str = ".1f") -> str:
    return "inf" if math.isinf(x) else ("-" if math.isnan(x) else format(x * scale, digits))


RATED_SECOND_G = 100.0  # problems/friction-sensitivity-device.toml


def _verdict(check) -> str:
    return "yes" if check.resettable else f"no ({check.limited_by})"


def _device_lines() -> list[str]:
    """The device optimum (runs/hybrid-friction-device: the latch checks, a rated second shock and
    the V-beam reset required) beside the optima without those requirements."""
    from latchopt.actuators.reset import reset_check
    from latchopt.model.second_shock import second_shock

    device = _optimum("hybrid-friction-device")
    if device is None:
        return []
    rows = []
    for label, run in (("Table 4.4 (thesis)", None), ("`hybrid-friction`", "hybrid-friction"),
                       ("`hybrid-friction-survival`", "hybrid-friction-survival"),
                       ("`hybrid-friction-device`", "hybrid-friction-device")):
        d = SensorDesign.named("table4.4") if run is None else _optimum(run)
        if d is None:
            continue
        t3, t6 = latch_threshold(d, 0.3).threshold_g, latch_threshold(d, 0.6).threshold_g
        surv = latch_survival(d, mu=0.3, shock_g=SHOCK_FACTOR * t3, reverse_shock_g=REVERSE_G)
        sec = second_shock(d)
        reset = reset_check(d, "vbeam-thesis", mu=0.6)
        onset = reset_check(d, "vbeam-thesis", mu=0.6, peak_temperature_limit="plastic-onset")
        rows.append((label, " / ".join(f"{getattr(d, v) * 1e6:.4g}" for v in VARIABLES), f"{t3:.2f} / {t6:.2f}",
                     f"{t6 / t3 - 1:.4f}", f"{d.footprint_area * 1e6:.1f}",
                     f"{surv.buckling_margin:+.2f} / {surv.stress_margin:+.2f}", f"{sec.opening_g:.1f}",
                     f"{_verdict(reset)}, {reset.min_current * 1e3:.1f} mA, {reset.min_peak_temperature:.0f} K",
                     _verdict(onset)))
    res = pd.read_parquet(ROOT / "runs" / "hybrid-friction-device" / "result.parquet").iloc[0]
    ev = pd.read_parquet(ROOT / "runs" / "hybrid-friction-device" / "evaluations.parquet")
    gens = pd.read_parquet(ROOT / "runs" / "hybrid-friction-device" / "generations.parquet")
    feasible = ev[ev.feasible.astype(bool)]
    lines = [
        "",
        "## A device that survives, stays latched and resets",
        "",
        "`python -m latchopt run hybrid-friction-device` (problems/friction-sensitivity-device.toml): "
        "`hybrid-friction-survival`",
        f"with two more requirements, same seed and budget: a forward second shock of {RATED_SECOND_G:g} g (as "
        "large as the threshold,",
        "the nominal 5.9 ms half-sine) must leave the latched contact closed (`[second_shock] rated_g`, "
        "latchopt.model.second_shock),",
        "and the thesis' V-beam must reset it in air at mu 0.6 within the thesis' own actuator limits (melting "
        "and buckling,",
        "Sections 3.3 and 4.8.1; [reset-demonstration.md](reset-demonstration.md)). Each row recomputed here "
        "from its design (K 2,",
        f"reverse shock {REVERSE_G:g} g; the opening level of the nominal pulse; the V-beam at mu 0.6):",
        "",
        "| optimum | Lf / Wf / Hm / wl / ll (um) | T(0.3) / T(0.6) (g) | S | footprint (mm²) | buckling / stress "
        "margin | second shock that opens (g) | V-beam reset (default limits) | V-beam reset under plastic-onset |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    latching = ev[ev.latches.astype(bool)]
    window = latching[(latching["threshold_g_mu0.3"] - 100.0).abs() <= 3.0]

    def share(frame: pd.DataFrame) -> str:
        return (f"{int((~frame.latch_survives.astype(bool)).sum())} fail the latch checks, "
                f"{int((frame.opening_g < RATED_SECOND_G).sum())} open under the {RATED_SECOND_G:g} g second shock, "
                f"{int((~frame.resettable.astype(bool)).sum())} cannot be reset (the V-beam buckles)")

    lines += [
        "",
        f"Of the {len(latching)} latching designs the run evaluated, {share(latching)}; of the {len(window)} within "
        f"100 +- 3 g, {share(window)}.",
        "At the optimum neither new requirement binds: the contact opens near the static lift-off k ybar / M, which",
        "a 100 g threshold also sits near, and the V-beam's reset seldom binds (its beams buckle under the",
        "largest friction preloads). The",
        "device run ends lower than `hybrid-friction-survival` although its problem is the tighter one: the",
        "GA -> SLSQP route is local, and the extra constraints change which GA design seeds SLSQP, so the",
        "survival run's optimum is not its problem's minimum either (that minimum is at most the device",
        "run's). The thesis' Table 4.4 design, and `hybrid-friction`'s, fail the latch checks: their 3 um",
        "latches buckle.",
        "",
        f"The archived optimum: S = {res['friction_sensitivity']:.4f}, T(0.3) = {res['threshold_g_mu0.3']:.2f} g,"
        f" the contact opening at {res['opening_g']:.1f} g, reset at {res['reset_current_mA']:.1f} mA"
        f" ({len(ev)} evaluations, {len(feasible)} feasible; {float(gens.elapsed_s.max()) / 60:.0f} min on 2"
        " cores; `python -m latchopt verify runs/hybrid-friction-device` agrees).",
    ]
    return lines


def main() -> None:
    designs = _designs()
    thesis = [latch_survival(SensorDesign.named(n), shock_g=SHOCK_FACTOR * latch_threshold(SensorDesign.named(n), 0.3)
                             .threshold_g) for n in ("design1", "design2")]
    ratios = "/".join(f"{s.landing_load / s.euler_load:.1f}" for s in thesis) + " (Design 1/2)"
    check_rows = []
    for name, d in designs.items():
        t = latch_threshold(d, 0.3).threshold_g  # full criterion, the shock of the landing and the bend
        for k in (FIXED_FREE, FIXED_PINNED):
            s = latch_survival(d, mu=0.3, shock_g=SHOCK_FACTOR * t, reverse_shock_g=REVERSE_G,
                               effective_length_factor=k)
            check_rows.append((name, f"{d.wl * 1e6:.3g} x {d.ll * 1e6:.4g}", f"{k:g}", _fmt(s.euler_load, 1e6),
                               _fmt(s.preload, 1e6), _fmt(s.reverse_load, 1e6), _fmt(s.landing_load, 1e6, ".0f"),
                               _fmt(s.column_stress, 1e-6, ".0f"), _fmt(s.landing_stress, 1e-6, ".0f"),
                               _fmt(s.bending_stress, 1e-6, ".0f"), _fmt(s.buckling_margin, 1, "+.2f"),
                               _fmt(s.stress_margin, 1, "+.2f"), "yes" if s.survives else f"no ({s.limited_by})"))
    moves = []
    thesis = ("Table 4.4 (thesis)", "2000 / 20.5 / 2250 / 3 / 600", "98 / 98.6", "0.006", "-")
    moves.append(thesis)
    for run in ("hybrid-friction-thesis", "hybrid-friction", "hybrid-friction-survival"):
        path = ROOT / "runs" / run / "result.parquet"
        if not path.exists():
            continue
        row = pd.read_parquet(path).iloc[0]
        d = SensorDesign.named("design2").replace(**{v: float(row[v]) for v in VARIABLES})
        s = latch_survival(d, mu=0.3, shock_g=SHOCK_FACTOR * float(row["threshold_g_mu0.3"]),
                           reverse_shock_g=REVERSE_G)
        moves.append((f"`{run}`", " / ".join(f"{row[v] * 1e6:.4g}" for v in VARIABLES),
                      f"{row['threshold_g_mu0.3']:.2f} / {row['threshold_g_mu0.6']:.2f}",
                      f"{row['friction_sensitivity']:.4f} ({row['footprint_mm2']:.1f} mm²)",
                      f"{s.buckling_margin:+.2f} / {s.stress_margin:+.2f}"))
    lines = [
        "# Does the latch survive? Buckling and fracture of the latch",
        "",
        f"Generated by `python docs/make_survival.py` on {dt.date.today()} ({platform.machine()}, Python "
        f"{platform.python_version()}) from the committed model. The model and its derivation are in",
        "`latchopt/model/survival.py`; the checks run with `python -m latchopt simulate --design table4.4 --accel",
        "120 --survival --reverse-shock 100` (or `threshold --survival`), and a problem spec turns them on with a",
        "`[survival]` table (`required = true`: a failing latch is infeasible; docs/specs.md). The `design`",
        "command writes one (reverse shock = the target threshold) unless `--no-survival`. Back to the",
        "[README](../README.md).",
        "",
        "## The model in short",
        "",
        "* **Which way the latch is loaded.** The mass passes the tip's rounded face and then rests on its",
        "  flat back (Section 2.1), pushing it back toward the anchor, which lies on the side the mass came",
        "  from (Fig 2.2 as the mask draws it; A.2.5 `shock_final` loads the latch axially, kaxial). So the",
        "  latched preload **compresses** the latch; while the mass slides past, the contact pulls and bends it.",
        "* **The load is eccentric.** The catch bears on r - di = 25 um of the flat back, so its load acts",
        "  (r + di)/2 + wl/2 off the latch's axis (29-31.5 um): the secant formula gives the stress.",
        "* **End conditions.** Fixed at the anchor. At the tip the only lateral hold is the catch's static",
        "  friction, and it is lost whenever the catch slides (a shock, a reset): K = 2 (fixed-free) is the",
        "  default, the bound that holds whatever the catch does; K = 0.699 (fixed-pinned) is a tip held by a",
        "  stuck catch.",
        "* **Loads per latch**: the latched preload k y_l / 2 (as the reset check's); a rated reverse shock",
        f"  (here {REVERSE_G:g} g), quasi-static because the mass on the latches rings at ~100 kHz; the landing",
        f"  peak after a forward shock of {SHOCK_FACTOR:g} x T(0.3), from the simulated trajectory.",
        "* **The landing is not a buckling load.** It lasts half a period of the mass on 2 kaxial (~5 us for",
        "  Design 2), a tenth of the latch's lateral period (53 us measured, Table 3.3), too short for the",
        "  column to bow out. The thesis agrees: Design 1 and 2 sensors latched over 50 times each (Fig",
        f"  3.7-3.8; 93 reset cycles, Fig 3.16) while their landing loads exceed their fixed-free Euler loads {ratios}",
        "  times. It is",
        "  checked for stress.",
        "* **Limits**: Euler pi^2 E I / (K ll)^2 for the static loads; Section 4.8's 7 GPa fracture strength",
        "  (ref 67) for the column, landing and bending stresses; a safety factor 1.5 on every load.",
        "",
        f"## The checks (reverse shock {REVERSE_G:g} g, forward shock {SHOCK_FACTOR:g} x T(0.3), mu 0.3, "
        "safety factor 1.5)",
        "",
        "| design | latch wl x ll (um) | K | Euler load (uN) | preload (uN) | reverse (uN) | landing (uN) "
        "| column stress (MPa) | landing stress (MPa) | bend stress (MPa) | buckling margin | stress margin "
        "| survives |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(r) + " |" for r in check_rows]
    lines += [
        "",
        "Margins are allowed / needed - 1 at the safety factor: > 0 survives. Stresses are at the unfactored",
        "loads; `inf` is a column past its Euler load.",
        "",
        "* **The thesis' devices survive** with either K: their 8 um latches carry 45-230 uN against a 1.6 mN",
        "  fixed-free Euler load.",
        "* **The Table 4.4 optimum does not, with a free tip**: its 3 x 600 um latch carries its latched",
        "  preload at 4.2 x its fixed-free Euler load, so as modelled it buckles on its first latch unless",
        "  the catch holds its tip; held (K 0.699) it carries the preload but not a 100 g reverse shock. The",
        "  thesis optimised the threshold alone and never built that design.",
        "",
        "## Where the friction optimum moves",
        "",
        "`python -m latchopt run hybrid-friction-survival`: the GA → SLSQP route of `hybrid-friction`",
        "(full criterion, same seed and budget) with `[survival] required = true`, reverse shock 100 g",
        "(problems/friction-sensitivity-survival.toml). Variables Lf / Wf / Hm / wl / ll in um; the last",
        "column the latch checks of each optimum as above (K 2).",
        "",
        "| optimum | Lf / Wf / Hm / wl / ll (um) | T(0.3) / T(0.6) (g) | S (footprint) | buckling / stress margin |",
        "|---|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(r) + " |" for r in moves]
    plain, held = _optimum("hybrid-friction"), _optimum("hybrid-friction-survival")
    if plain is not None and held is not None:
        rows = {r: pd.read_parquet(ROOT / "runs" / r / "result.parquet").iloc[0]
                for r in ("hybrid-friction", "hybrid-friction-survival")}
        s0, s1 = (rows[r]["friction_sensitivity"] for r in rows)
        ev = pd.read_parquet(ROOT / "runs" / "hybrid-friction-survival" / "evaluations.parquet")
        gens = pd.read_parquet(ROOT / "runs" / "hybrid-friction-survival" / "generations.parquet")
        n_ev, n_ga = len(ev), int((ev.stage == "ga").sum())
        n_local = int((gens.stage == "local").sum())
        minutes = float(gens.elapsed_s.max()) / 60
        lines += [
            "",
            f"The friction optimum needs a latch far softer than its suspension: `hybrid-friction`'s kl is "
            f"{plain.lumped().kl:.3g} N/m",
            f"against k = {plain.lumped().k:.3g} N/m. A soft latch is a weak column, so the checks push it"
            f" back: {held.wl * 1e6:.3g} x {held.ll * 1e6:.4g} um,",
            f"kl = {held.lumped().kl:.3g} N/m, and S rises from {s0:.4f} to {s1:.4f} ({s1 / s0:.0f}x), at a"
            f" footprint of {rows['hybrid-friction-survival']['footprint_mm2']:.1f} mm²",
            "(Design 2 under the same criterion: S = 0.292). The optimum sits on both limits: the window's edge",
            f"(T(0.3) = {rows['hybrid-friction-survival']['threshold_g_mu0.3']:.2f} g) and the free-tip column "
            "(buckling margin just above 0). With a tip",
            "held by a stuck catch (K 0.699) the Euler load is 8.2x higher and the optimum could move back",
            "toward the soft latch; the default keeps the bound that holds whatever the catch does.",
            "",
            f"The run: {n_ev} evaluations ({n_ga} GA, {n_local} SLSQP batches), {minutes:.0f} min on 2 cores,"
            " regenerated with `--fresh`",
            "at a2543c2 (the continuous column margin; the first archive, 972bf18, is in git history at eaaa297).",
            "`python -m latchopt verify runs/hybrid-friction-survival` agrees.",
        ]
    lines += _device_lines()
    Path(__file__).with_name("survival.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

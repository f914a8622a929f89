"""Regenerate docs/ladder.md from the archived ladders: python docs/make_ladder.py

Reads runs/ladder-25-400 and runs/ladder-50-100 (made by ``python -m latchopt ladder
runs/<name>/ladder.toml``), checks the thesis' die (Designs 1 and 2, Fig 2.10, Table 4.1) in
ladder-50-100's bins and scatter with the same machinery (latchopt.die.check), and adds the
suspension's transverse stiffness of the designs (latchopt.model.suspension).
"""

from __future__ import annotations

import datetime as dt
import json
import platform
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from latchopt.die.check import ANGLE_SIGMAS, angle_departure, check_level, die_probabilities  # noqa: E402
from latchopt.die.spec import LADDER_VARIABLES, load_ladder  # noqa: E402
from latchopt.model.design import SensorDesign  # noqa: E402
from latchopt.model.off_axis import DEPARTURE, angle_curve, out_of_plane_travel_per_g  # noqa: E402
from latchopt.model.suspension import suspension_stiffness  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
G = 9.80665


def _table(doc: dict) -> list[str]:
    out = ["| level | bin (g) | Lf (mm) | Wf (µm) | Hm (mm) | wl (µm) | ll (µm) | nominal T (g) | band at b0 (g) "
           "| wafer band (g) | P(out of bin) | search's 1 − Y | footprint (mm²) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in doc["levels"]:
        out.append(f"| {c['level_g']:g} g | {c['bin_low_g']:.1f}–{c['bin_high_g']:.1f} | {c['Lf'] * 1e3:.3f} | "
                   f"{c['Wf'] * 1e6:.2f} | {c['Hm'] * 1e3:.3f} | {c['wl'] * 1e6:.2f} | {c['ll'] * 1e6:.0f} | "
                   f"{c['nominal_g']:.2f} | {c['band_low_g']:.2f}–{c['band_high_g']:.2f} | "
                   f"{c['wafer_band_low_g']:.1f}–{c['wafer_band_high_g']:.1f} | {c['bin_probability']:.2e} "
                   f"± {c['bin_probability_error']:.1e} | {c['search_bin_loss']:.3f} ± "
                   f"{c['search_bin_loss_error']:.3f} | {c['footprint_mm2']:.3f} |")
    parts = "; ".join(f"{k.replace('_', ' ')} alone: worst P(out) {v['worst_bin_probability']:.2e}, "
                      f"σ_T up to {v['threshold_sigma_pct']:.2f} %" for k, v in doc["parts"].items())
    out += ["", f"Total footprint **{doc['footprint_mm2']:.3f} mm²**; every sensor of a die in its bin: "
                f"**{doc['all_in_bins']:.4f}** of {doc['samples']} Sobol dies. {parts}: the "
                f"**{doc['driver'].replace('_', ' ')}** drives the bin error. The die-level front has "
                f"{len(doc['front'])} dies (front.png)."]
    return out


def _thesis_die(spec_path: Path) -> tuple[dict, list[str]]:
    """Designs 1 and 2 checked in the ladder's bins and scatter (as-drawn designs etched by b0)."""
    spec = load_ladder(spec_path)
    rows, designs, fine, coarse = [], [], [], []
    for name, level in zip(("design1", "design2"), spec.levels, strict=True):
        d = SensorDesign.named(name)
        row = {v: getattr(d, v) for v in LADDER_VARIABLES}
        built, nominal, band, wafer, (f, c) = check_level(spec, level, row)
        rows.append((name, level, built, nominal, band, wafer))
        designs.append(built)
        fine.append(f)
        coarse.append(c)
    p_out, p_err, all_in, parts = die_probabilities(spec, designs, fine, coarse)
    lines = ["| design | level | nominal T (g) | band at b0 (g) | wafer band (g) | P(out of bin) | footprint (mm²) |",
             "|---|---|---|---|---|---|---|"]
    out = {}
    for (name, level, built, nominal, band, wafer), p, e in zip(rows, p_out, p_err, strict=True):
        area = built.footprint_area * 1e6
        out[name] = {"nominal_g": nominal, "band": band, "p_out": float(p), "footprint_mm2": area}
        lines.append(f"| {name} | {level.level_g:g} g ({level.low_g:.1f}–{level.high_g:.1f}) | {nominal:.2f} | "
                     f"{band[0]:.2f}–{band[1]:.2f} | {wafer[0]:.1f}–{wafer[1]:.1f} | {p:.2e} ± {e:.1e} | {area:.3f} |")
    out["all_in_bins"] = all_in
    total = sum(out[n]["footprint_mm2"] for n in ("design1", "design2"))
    lines += ["", f"Every sensor in its bin: {all_in:.4f} of dies; worst P(out) {max(p_out):.2e}; the two "
                  f"footprints together {total:.3f} mm²."]
    return out, lines


def _misalignment_lines(spec_path: Path, doc: dict) -> list[str]:
    """The archived die re-checked misaligned (angle_sigma 0-10 deg) and on two axes."""
    import dataclasses
    import math

    spec = load_ladder(spec_path)
    designs, fine, coarse = [], [], []
    for level, c in zip(spec.levels, doc["levels"], strict=True):
        d, _, _, _, (f, rough) = check_level(spec, level, {v: c[v] for v in LADDER_VARIABLES})
        designs.append(d)
        fine.append(f)
        coarse.append(rough)
    lines = ["| die misalignment σ | axes | sensors | footprint (mm²) | worst P(out) | every sensor in its bin | "
             "q(4σ) − 1, worst level | misalignment alone: σ_T |", "|---|---|---|---|---|---|---|---|"]
    for deg in (0.0, 2.0, 5.0, 10.0):
        tilted = dataclasses.replace(spec, scatter=dataclasses.replace(spec.scatter, angle_sigma=math.radians(deg)))
        deps = [angle_departure(tilted, d) for d in designs] if deg else None
        worst_q = max(float(q(ANGLE_SIGMAS * math.radians(deg))) - 1 for q in deps) if deps else 0.0
        for axes in (("x",), ("x", "y")):
            s = dataclasses.replace(tilted, axes=axes)
            p_out, p_err, all_in, parts = die_probabilities(s, designs, fine, coarse, departures=deps)
            area = len(axes) * sum(c["footprint_mm2"] for c in doc["levels"])
            alone = f"{parts['angle']['threshold_sigma_pct']:.2f} %" if deg else "—"
            lines.append(f"| {deg:g}° | {', '.join(axes)} | {s.sensors} | {area:.3f} | {max(p_out):.2e} ± "
                         f"{max(p_err):.1e} | {all_in:.4f} | {worst_q:+.1e} | {alone} |")
    return lines


def _z_shock() -> tuple[float, float, float]:
    """Design 2's out-of-plane travel per g relative to its latches (um), its layer thickness
    (um), and the z shock (g) that moves it one thickness."""
    d = SensorDesign.named("design2")
    per_g = out_of_plane_travel_per_g(d) * 1e6
    return per_g, d.t * 1e6, d.t * 1e6 / per_g


def _suspension_lines() -> list[str]:
    lines = ["| design | etch bias | k along, Eq 4.29 (N/m) | k along, meander (N/m) | k across (N/m) | across / along "
             "| travel across per g (µm) | k out of plane (N/m) | travel out of plane per g, relative to the latches "
             "(µm) |", "|---|---|---|---|---|---|---|---|---|"]
    for name in ("design1", "design2", "table4.4"):
        for bias in (0.0, 1e-6):
            d = SensorDesign.named(name).replace(etch_bias=bias)
            s = suspension_stiffness(d)
            travel = d.lumped().M * G / s.transverse * 1e6
            lines.append(f"| {name} | {bias * 1e6:g} µm | {s.eq_4_29:.3f} | {s.axial:.3f} | {s.transverse:.2f} | "
                         f"{s.ratio:.1f} | {travel:.3f} | {s.out_of_plane:.2f} | "
                         f"{out_of_plane_travel_per_g(d) * 1e6:.3f} |")
    return lines


def _box_range() -> tuple[float, float, float, float]:
    """Quasi-static thresholds (g) over Table 4.3's box, as built at 1 um, mu 0.675: min, 5 %,
    median, max of a 256-point scrambled Sobol sample (seed 1)."""
    import numpy as np
    from scipy.stats import qmc

    from latchopt.model.design import TABLE_4_3_BOUNDS
    from latchopt.model.threshold import quasi_static_threshold

    u = qmc.Sobol(len(LADDER_VARIABLES), seed=1).random(256)
    lo = np.array([TABLE_4_3_BOUNDS[v][0] for v in LADDER_VARIABLES])
    hi = np.array([TABLE_4_3_BOUNDS[v][1] for v in LADDER_VARIABLES])
    base = SensorDesign.named("design2").with_material("silicon-110").replace(etch_bias=1e-6)
    t = np.array([quasi_static_threshold(base.replace(**dict(zip(LADDER_VARIABLES, x, strict=True))), 0.675)
                  for x in lo + u * (hi - lo)])
    return float(t.min()), float(np.percentile(t, 5)), float(np.median(t)), float(t.max())


def _angle_lines() -> list[str]:
    """Design 2's threshold against the angle (0-60 deg), and the first 1 % departure, at mu 0.3 and 0.6."""
    import math

    lines = []
    for mu in (0.3, 0.6):
        c = angle_curve(SensorDesign.named("design2"), [math.radians(a) for a in range(0, 61, 5)], mu)
        first = "none up to 60°" if c.first_departure is None else f"{math.degrees(c.first_departure):.1f}°"
        lines += [f"Design 2, µ {mu:g}, 5.9 ms half-sine (T(0) = {c.axial_g:.3f} g); first angle departing from "
                  f"T(0)/cos θ by more than {100 * DEPARTURE:g} %: **{first}**", "",
                  "| θ | T(θ) (g) | T(0)/cos θ (g) | departure | travel across at the peak (µm) |",
                  "|---|---|---|---|---|"]
        for p in c.points:
            lines.append(f"| {math.degrees(p.angle):.0f}° | {p.threshold_g:.3f} | {p.axial_limit_g:.3f} | "
                         f"{100 * p.departure:+.3f} % | {p.transverse_travel * 1e6:.2f} |")
        lines.append("")
    return lines


def main() -> None:
    box = _box_range()
    five = json.loads((ROOT / "runs" / "ladder-25-400" / "ladder.json").read_text())
    two = json.loads((ROOT / "runs" / "ladder-50-100" / "ladder.json").read_text())
    thesis, thesis_lines = _thesis_die(ROOT / "runs" / "ladder-50-100" / "ladder.toml")
    tilt_two = _misalignment_lines(ROOT / "runs" / "ladder-50-100" / "ladder.toml", two)
    tilt_five = _misalignment_lines(ROOT / "runs" / "ladder-25-400" / "ladder.toml", five)
    z_per_g, z_t, z_g = _z_shock()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout
    s = five["scatter"]
    text = [
        "# Threshold ladders: a die of sensors (issue 23)",
        "",
        "Generated by `python docs/make_ladder.py` from the archived ladders "
        f"(commit {commit.strip()}, {dt.date.today()}, Python {platform.python_version()}). Back to the "
        "[README](../README.md).",
        "",
        "\"If several sensors with different threshold levels are provided, the acceleration seen by the system "
        "can be classified into one of several bins\" (Section 1.1); each die of the thesis holds two (Fig 2.10: "
        "Designs 1 and 2, 50 and 100 g, Table 4.1). `python -m latchopt ladder SPEC` designs such a die:",
        "",
        "- **The spec** (`runs/ladder-25-400/ladder.toml`) lists the levels (or the bin edges), a guard band, the "
        "die's scatter and each level's search budget; every key is checked before anything runs "
        "(`latchopt.die.spec`). Without `bins_g` the bin edges are the geometric means of neighbouring levels, "
        "and the outer edges half a step beyond the end levels; the guard band `guard` shrinks each bin by "
        "1 + guard/2 at both ends, so neighbouring bins leave a gap of ~guard x the edge.",
        "- **Scatter as on a wafer.** A sensor's etch bias is b0 + b_die + b_within: b_die ~ N(0, "
        f"{s['die_sigma'] * 1e6:g} µm) is shared by the sensors of one die, b_within ~ N(0, "
        f"{s['within_sigma'] * 1e6:g} µm) is each sensor's own; the friction mu ~ U({s['mu_low']:g}, "
        f"{s['mu_high']:g}) is each sensor's own (Sections 3.3, 5.1). b0 = {s['bias_mean'] * 1e6:g} µm "
        "(Section 5.1's fit).",
        "- **Decomposed, no second optimiser.** Each level is one robust search of the existing NSGA-II "
        "(`objectives = [\"yield\", \"footprint\"]`, the yield over one sensor's scatter, b ~ N(b0, "
        "sqrt(die² + within²)), by the response surface of `latch_yield_surface`, in the level's bin), from a "
        "generation 1 aimed at the bin's middle: `DIR/level-<L>g/` holds its problem, run spec and archive. "
        "The die-level front (worst bin loss, total footprint) is then exact over the designs the searches "
        "evaluated (`latchopt.die.check.die_front`: for each bound on the worst loss, the smallest design of "
        "each level within it), and the chosen die, the smallest with a worst loss <= `max_bin_probability`, is "
        "checked on the die's scatter: Sobol dies (one die bias, a within-die bias and a mu per sensor) through "
        "a response surface per level, and the same with each part of the scatter alone.",
        "- **The band at the expected bias** is the range of exact thresholds over a die at b0: b0 ± 2 σ_within "
        "and mu at both ends of its range (T is monotone in both, so the corners bound it). The wafer band is "
        "the same over b0 ± 2 σ of one sensor, from the surface.",
        "- **The bins' aim.** Each level's search aims at its bin's arithmetic middle (the yield is of middle ± "
        "half-width: 26.12 g for the 25 g bin [18.56, 33.67]), so the nominal thresholds sit a little above "
        "their levels on geometric bins.",
        "- **The chosen die** is picked on the level searches' own loss estimates (1 − Y, the \"search's 1 − Y\" "
        "column); its check on the die's scatter may then put a level a little above `max_bin_probability` "
        "(the summary says so, and warns when no die of the front meets it).",
        "- **The ± of P(out)** is the stated error of the response surface, as `latch_yield_surface` states "
        "it: the probability of the dies whose classification a coarser surface disagrees with near a bin edge, "
        "plus the QMC term 1/sqrt(16384) = 0.0078. That term is conservative and dominates here, so a P(out) "
        "below ~0.01 reads as \"below 0.01\", not as its digits.",
        "- **\"The die bias drives the bin error\"**: of the three parts of the scatter, each alone (the others at "
        "their nominal values), the die-to-die bias gives the largest worst P(out): tighten the die-to-die "
        "etch control before the within-die one or the friction. The parts do not add up to the combined figure.",
        "- **The design box.** Every level searches Table 4.3's box. Over it the quasi-static threshold of the "
        f"as-built design (silicon-110, b0 = 1 µm, mu 0.675) runs from {box[0]:.1f} g to {box[3]:,.0f} g (a "
        f"256-point Sobol sample: 5 % of it below {box[1]:.1f} g, the median {box[2]:.0f} g), so 25 g and "
        "400 g lie inside it: no level needed a box of its own. "
        "A spec may still give one (`[levels.400] Wf = [\"8um\", \"20um\"]`).",
        "",
        "## The ladder spec and the command",
        "",
        "| key | meaning | default |",
        "|---|---|---|",
        "| `name` | the ladder's name (a run name) | required |",
        "| `levels_g` | the threshold levels (g, plain numbers, increasing, 0.1-1e5) | or from `bins_g` |",
        "| `bins_g` | the N + 1 bin edges (g); each bin must hold one level; without `levels_g` the levels are "
        "the bins' geometric middles | geometric means of the levels |",
        "| `guard` | the guard band: every bin (given or derived) shrinks by 1 + guard/2 at both ends, so a "
        "threshold in the gap between two bins classifies no shock | 0 |",
        "| `max_bin_probability` | the chosen die: the smallest whose worst search loss is at most this | 0.01 |",
        "| `criterion`, `material` | the latch criterion and the material preset of every level | \"full\", "
        "\"silicon-110\" |",
        "| `[pulse] kind, duration` | the shock | half-sine, 5.9 ms |",
        "| `[scatter] bias_mean, die_sigma, within_die_sigma, mu` | b0, the die-to-die and within-die bias "
        "sigmas (lengths), the friction range [low, high] | required |",
        "| `[scatter] angle_sigma` | the die's in-plane misalignment to the shock's axis, shared by its sensors "
        "(an angle: \"2deg\", at most 10deg) | 0 |",
        "| `axes` | `[\"x\"]`, or `[\"x\", \"y\"]`: every level also rotated by 90 deg for the second axis "
        "(Section 2.1.1); a top-level key, so it goes above the first `[table]` | [\"x\"] |",
        "| `[search] pop_size, generations, seed, n_jobs` | each level's NSGA-II | 20, 10, 1, 2 |",
        "| `[levels.<L>] Lf, Wf, Hm, wl, ll` | a level's own box, [low, high] lengths | Table 4.3 |",
        "",
        "`python -m latchopt ladder SPEC` runs every level's search not yet done and then assembles the die; "
        "`--generations N` (or a larger `[search] generations`) extends every level, `--fresh` starts them over "
        "(old results moved aside), `--assemble-only` re-assembles from the archives, `--json` prints the die, "
        "`--mask DIE.gds` also writes the checked die as a GDSII mask. "
        "A level's search is an archive like any other (`show`, `verify`, `report` take `DIR/level-<L>g/run`). "
        "An output that would change (ladder.csv, ladder.json, bands.png, front.png) is first kept as "
        "`<name>.old-<UTC time>`. The table's columns: the bin after the guard bands; the design (drawn, "
        "thinned by b0 as built); nominal T at b0 and the middle of the friction range; the bands below; P(out) "
        "over the die's scatter with its stated error; the search's own 1 − Y; the footprint.",
        "",
        "## The 5-level ladder, 25 to 400 g",
        "",
        "`python -m latchopt ladder runs/ladder-25-400/ladder.toml` (NSGA-II, pop 20, 10 generations per "
        "level, seed 1; the levels' archives under `runs/ladder-25-400/level-*/run/`). The table is "
        "`runs/ladder-25-400/ladder.csv`:",
        "",
        *_table(five),
        "",
        "![bands against bins](../runs/ladder-25-400/bands.png)",
        "",
        "The die as a mask, `python -m latchopt ladder runs/ladder-25-400/ladder.toml --assemble-only --mask "
        "runs/ladder-25-400/die.gds`: each level's sensor drawn with the per-edge pre-compensation b0 / 2 = "
        f"{s['bias_mean'] * 1e6 / 2:g} µm (its lines at the searched drawn widths, etching to the as-built ones the "
        "model simulated), side by side in one DIE cell with the bond ring and streets of `latchopt.mask`; the "
        "design-rule check passes (with `axes = [\"x\", \"y\"]` each sensor is placed again, turned by 90°). "
        "The file holds one cell per level, `L<level>g` (`L25g` ... `L400g`); a second axis' copies are "
        "the same cells placed again turned by 90° (listed as `L<level>g_Y`). The picture is "
        "`latchopt.mask.render.render_die` of that file:",
        "",
        "![the 5-level die](ladder-die-25-400.png)",
        "",
        "`tests/test_ladder.py::test_the_archived_ladder_re_evaluates_and_its_bands_do_not_overlap` re-evaluates "
        "the 50 and 100 g levels of this table and checks that their bands are as recorded, inside their bins, "
        "and apart.",
        "",
        "## The thesis' die: Designs 1 and 2 against a 2-level ladder at 50 and 100 g",
        "",
        "`python -m latchopt ladder runs/ladder-50-100/ladder.toml`: the same bins and scatter, with the thesis' "
        "material set (E 160 GPa, A.2.5) as Designs 1 and 2 were designed with:",
        "",
        *_table(two),
        "",
        "Designs 1 and 2 (drawn as in Table 4.1, etched by b0 like every sensor here) in the same bins and "
        "scatter, by the same check (computed by this page's generator, `docs/make_ladder.py`):",
        "",
        *thesis_lines,
        "",
        "## Across the motion: the suspension's transverse stiffness",
        "",
        "An off-axis shock pushes the mass across the motion too, and the two latches then see different "
        "overlaps. How far it moves is set by the suspension's stiffness across the motion "
        "(`latchopt.model.suspension`): the unit-load (Castigliano) compliance of the drawn meander "
        "(Lobontiu and Garcia 2005, Sections 3.4-3.5), checked against a finite-element frame of the same "
        "meander to 1e-6 and, with rigid folds, against Eq 4.29's k to 1e-6 (tests/test_suspension.py). It is "
        "not the beams in tension (E t w / L, ~2e4 N/m for Design 2): the transverse force acts "
        "(n − 1) h ~ 0.2 mm across the meander from its anchor, and the long beams bend under that moment.",
        "",
        *_suspension_lines(),
        "",
        "## A shock at an angle",
        "",
        "`python -m latchopt threshold --angle 15deg` and `--angle-curve 60deg --plot FILE` "
        "(`latchopt.model.off_axis`). A shock of magnitude A at θ in the plane drives the mass with A cos θ along "
        "the motion; A sin θ moves it across by u(t) = M a(t) sin θ / k_across, so the latch it moves towards "
        "overlaps it by u more (offset di − u) and the other by u less (di + u), each with its own force and "
        "contact onset. What is kept and what is neglected, and why:",
        "",
        "- **The model is the slaved-latch 1DOF event under \"full\"** (model `1dof-single`, "
        "`latchopt.model.dynamics.one_dof_full`, per-latch offsets added; "
        "0.002–0.31 % below the 2DOF threshold on axis, docs/criterion.md). The 2DOF kernel moves both latches "
        "in unison (A.2.5's factor 2) and has no per-latch offsets yet: off-axis thresholds are this model's, "
        "and θ = 0 is its axial call bit for bit (`tests/test_off_axis.py`); T(θ) = T(−θ) exactly.",
        "- **u is quasi-static**, in phase with the drive: the transverse mode (2 kHz for Design 2) lies well "
        "above a 5.9 ms pulse's content.",
        "- **Neglected:** the latches' own push across the motion (the x components of their contact forces, "
        "~2 kl against k_across: ~10–20 % less u for Design 2) and friction across the motion; rotation of the "
        "mass (the four flexures are mirror images).",
        "- **Checks:** a slow pulse (0.4 s half-sine) meets an independent quasi-static transcription of the "
        "per-latch offsets to 1e-5 at 0, 30 and 55°; at small angles T(θ) → T(0)/cos θ within the search's "
        "0.01 g; the departure grows as u² (20° against 40°).",
        "",
        "The two offsets' effects cancel to first order in u, so T(θ) stays at T(0)/cos θ far off the axis; "
        "what departs is second order and positive (the latch force is convex in the overlap). The tables are "
        "of the drawn Design 2 (no etch bias: `threshold` takes `--set etch_bias=1um` for the as-built one); "
        "`--angle 15` is 15 degrees (a bare number is degrees):",
        "",
        *_angle_lines(),
        "Past |u| = di (15 µm for Design 2: compare the last column) the near latch's tip passes the mass "
        "corner's centre line and the contact "
        "geometry no longer holds (`in_range`); far off the axis the slaved latch self-locks.",
        "",
        "**Out of the plane (z shocks).** The model has no z motion and cannot say whether a sensor latches "
        "under one. It can say how far a z shock moves the mass out of the plane relative to its latches "
        "(last column above: Eq 4.29 with t and w exchanged for the suspension, kl (t/wl)² for a latch; the "
        f"folds' torsion neglected, so the travel is a lower bound): {z_per_g:.2f} µm per g for Design 2, so a z "
        f"component of ~{z_g:.0f} g moves the mass a whole layer thickness ({z_t:g} µm) against its latches, "
        "where they may miss each other. That is the case for a z degree of freedom (or stops) in the package.",
        "",
        "## A misaligned die, and the second axis",
        "",
        "A die sits in its package, and the package on its board, at some angle θ to the axis of the shock it "
        "is to classify (Section 6.3: \"slight variations in the angle of the applied\" shock). The sensors of a "
        "die share that angle. `[scatter] angle_sigma` makes θ ~ N(0, σ) part of the die check: each threshold "
        "becomes T(b, µ) q(θ) / cos θ, the cosine exact and q, the off-axis departure above, found for each "
        f"level's design at b0 and µ mid on {ANGLE_SIGMAS:g} σ's grid (`latchopt.die.check.angle_departure`). "
        "With `axes = [\"x\", \"y\"]` every level is placed twice, the copy rotated by 90 degrees (Section "
        "2.1.1: \"by having an array of multiple devices and rotating the orientation, two axes of sensing and "
        "multiple threshold levels can be incorporated onto a single chip\"); each copy has its own within-die "
        "bias and friction and classifies the shock along its own axis, at the die's θ to it. The level "
        "searches do not change: a rotated copy is the same design.",
        "",
        "The archived dies re-checked so (computed by this page's generator from the archives' designs; the "
        "rows at 0° and one axis are the archived checks):",
        "",
        "**ladder-50-100:**",
        "",
        *tilt_two,
        "",
        "**ladder-25-400:**",
        "",
        *tilt_five,
        "",
        "A misalignment of a few degrees costs these dies little: 1/cos θ − 1 is 0.06 % at 2° and 0.4 % at 5°, "
        "against the die bias' ~11 % σ_T, and q − 1 stays far below that (the departure is second order in the "
        "transverse travel); at 10° (the largest the spec takes) the cosine reaches 1.5 % at 1 σ and the worst "
        "P(out) rises visibly. The second axis doubles the footprint and, with independent within-die scatter "
        "and friction, lowers the share of dies with every sensor in its bin. Differences in P(out) below its "
        "stated error (± ~0.008, mostly the conservative QMC term) are noise: the Sobol points change with the "
        "number of sensors and with the misalignment's dimension. What the check neglects: q's "
        "dependence on the bias and µ (found at b0, µ mid), the 1DOF model behind q (the 2DOF kernel has no "
        "per-latch offsets), an out-of-plane tilt (its cosine acts as in the plane, its z part as the z shock "
        "above), and a cross-axis shock large enough to latch the other axis' sensors through their own "
        "component (a sensor's own-axis part of an x shock at θ is A sin θ).",
        "",
        "The datasheet of `python -m latchopt design` reports the cross-axis sensitivity (T over ±5°, T at "
        "15°), and a problem spec may minimise `cross_axis` (T(5°)/T(0) − 1, at least 1/cos 5° − 1 = 0.38 %).",
        "",
    ]
    from latchopt.mask.render import render_die

    render_die(ROOT / "runs" / "ladder-25-400" / "die.gds", ROOT / "docs" / "ladder-die-25-400.png",
               title="ladder-25-400: the checked die (runs/ladder-25-400/die.gds)")
    (ROOT / "docs" / "ladder.md").write_text("\n".join(text))
    print("wrote docs/ladder.md")


if __name__ == "__main__":
    main()

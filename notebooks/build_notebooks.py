"""Write the notebooks (kept as code here so they review as text): python notebooks/build_notebooks.py"""

from pathlib import Path

import nbformat as nbf

HERE = Path(__file__).parent


def nb(cells):
    book = nbf.v4.new_notebook()
    book.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    book.cells = [nbf.v4.new_markdown_cell(c[3:]) if c.startswith("md:") else nbf.v4.new_code_cell(c.strip())
                  for c in cells]
    return book


SETUP = """
import json
from pathlib import Path
import pandas as pd
import matplotlib.pyplot as plt
from latchopt import SensorDesign, latch_threshold, simulate, friction_sensitivity
RUNS = Path("..") / "runs" if (Path("..") / "runs").is_dir() else Path("runs")
"""

pareto = [
    "md:# Friction sensitivity vs footprint: the Pareto front (thesis Section 6.3)\n"
    "Loads the archived main job, `nsga2-footprint` (the full latch criterion), with pandas, picks a design on "
    "the front and simulates it. Set `RUN = \"nsga2-footprint-thesis\"` for its twin under the thesis' "
    "first-stop rule.",
    SETUP,
    """
RUN = "nsga2-footprint"
CRITERION = json.loads((RUNS / RUN / "run.json").read_text())["criterion"]  # the criterion the run optimised
front = pd.read_parquet(RUNS / RUN / "result.parquet")
evals = pd.read_parquet(RUNS / RUN / "evaluations.parquet")
gens = pd.read_parquet(RUNS / RUN / "generations.parquet")
print(f"{len(evals)} evaluations, {int(evals.feasible.sum())} feasible, front of {len(front)} designs")
front[["Lf", "Wf", "Hm", "wl", "ll", "threshold_g_mu0.3", "threshold_g_mu0.6", "friction_sensitivity", "footprint_mm2"]].head()
""",
    """
d2 = SensorDesign.named("design2")
fig, ax = plt.subplots(1, 2, figsize=(11, 4))
feas = evals[evals.feasible]
ax[0].scatter(feas.footprint_mm2, feas.friction_sensitivity, s=6, c="0.8", label="feasible evaluations")
sc = ax[0].scatter(front.footprint_mm2, front.friction_sensitivity, c=front.wl * 1e6, s=30, cmap="viridis", label="front")
plt.colorbar(sc, ax=ax[0], label="latch width wl (µm)")
ax[0].axvline(d2.footprint_area * 1e6, color="k", ls=":", label="Design 2 footprint")
ax[0].set_yscale("log"); ax[0].set_xlabel("footprint (mm²)"); ax[0].set_ylabel("friction sensitivity S"); ax[0].legend()
ax[1].plot(gens.generation, gens.hypervolume, "o-"); ax[1].set_xlabel("generation"); ax[1].set_ylabel("hypervolume")
fig.tight_layout()
""",
    "md:Pick a design by a trade-off rule: the smallest sensor whose friction sensitivity is at most 0.02 "
    "(change the rule, or pick `front.iloc[i]` by index).",
    """
rule = front[front.friction_sensitivity <= 0.02]
pick = (rule if len(rule) else front).sort_values("footprint_mm2").iloc[0]
design = SensorDesign.named("design2").replace(**{v: float(pick[v]) for v in ["Lf", "Wf", "Hm", "wl", "ll"]})
lp = design.lumped()
pd.Series({"Lf (mm)": design.Lf * 1e3, "Wf (µm)": design.Wf * 1e6, "Hm (mm)": design.Hm * 1e3,
           "wl (µm)": design.wl * 1e6, "ll (µm)": design.ll * 1e6, "footprint (mm²)": design.footprint_area * 1e6,
           "M (µg)": lp.M * 1e9, "k (N/m)": lp.k, "m (ng)": lp.m * 1e12, "kl (N/m)": lp.kl,
           "f_n (Hz)": lp.natural_frequency, "S (archived)": pick.friction_sensitivity})
""",
    """
mus = [0.1, 0.3, 0.6, 0.8]
curve, guess = [], pick["threshold_g_mu0.3"]
for mu in mus:
    guess = latch_threshold(design, mu, guess_g=guess, criterion=CRITERION).threshold_g
    curve.append(guess)
base = [latch_threshold(d2, mu, guess_g=100, criterion=CRITERION).threshold_g for mu in mus]
plt.plot(mus, curve, "o-", label="picked design"); plt.plot(mus, base, "s--", label="Design 2")
plt.xlabel("friction coefficient µ"); plt.ylabel("threshold (g)"); plt.legend(); plt.ylim(0, None)
""",
    """
r = simulate(design, 1.1 * curve[1], 0.3, trajectory=True, criterion=CRITERION)
tr = r.trajectory
fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
ax[0].plot(tr.t * 1e3, tr.y * 1e6); ax[0].set_ylabel("mass y (µm)")
ax[1].plot(tr.t * 1e3, tr.x * 1e6, color="C1"); ax[1].set_ylabel("latch x (µm)")
ax[2].plot(tr.t * 1e3, tr.F_N * 1e3, color="C2", lw=0.5); ax[2].set_ylabel("contact force (mN)"); ax[2].set_xlabel("time (ms)")
print(r.outcome, f"contact {r.contact_time*1e3:.3f} ms, latched {r.latch_time*1e3:.3f} ms, bounce {r.max_bounce*1e6:.2f} µm")
""",
    "md:The picked design as a mask (`latchopt.mask`, [docs/mask.md](../docs/mask.md)): drawn with a 1 µm "
    "per-edge bias pre-compensation, beside its numbers, and measured back from the polygons against the "
    "lumped model. `python -m latchopt layout --run nsga2-footprint --index K --bias 1um --out front.gds` "
    "writes it as GDSII (K: the row of `result.parquet`).",
    """
from matplotlib.patches import Polygon as Patch
from latchopt.mask.check import compare, measure
from latchopt.mask.export import build_library
from latchopt.mask.geometry import draw_sensor

bias = 1e-6
drawing = draw_sensor(design, bias)
fig, ax = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1.3, 1]})
for part, colour in [("anchor", "0.45"), ("mass", "C0"), ("spring", "C2"), ("latch", "C3"), ("contact", "gold")]:
    for poly in drawing.parts[part]:
        ax[0].add_patch(Patch(poly.points, facecolor=colour, edgecolor="none"))
ax[0].autoscale_view(); ax[0].set_aspect("equal"); ax[0].set_xlabel("x (µm)"); ax[0].set_ylabel("y (µm)")
ax[0].set_title(f"picked design, bias {bias * 1e6:g} µm per edge")
cell = next(c for c in build_library({"PICK": drawing}).cells if c.name == "PICK")
rows = compare(measure(cell, design, bias), design, drawing.grid_sites, drawing.grid_sites - len(drawing.holes))
sheet = [[f"T(0.3), T(0.6)", f"{pick['threshold_g_mu0.3']:.2f}, {pick['threshold_g_mu0.6']:.2f} g"],
         ["S", f"{pick.friction_sensitivity:.4f}"], ["footprint", f"{pick.footprint_mm2:.3f} mm²"]]
sheet += [[f"{r.name} ({r.unit})", f"drawn {r.drawn:.5g} / model {r.model:.5g}"] for r in rows]
ax[1].axis("off"); ax[1].table(cellText=sheet, loc="center", cellLoc="left").scale(1, 1.4)
assert all(r.ok for r in rows), [r for r in rows if not r.ok]  # drawn = modelled, within the stated tolerances
""",
]

figures = [
    "md:# Chapter 4 figures regenerated from the model\nEach panel prints the thesis value beside ours.",
    SETUP,
    """
from latchopt.model.design import LumpedParameters
base = SensorDesign.named("design2").lumped()
fig46 = LumpedParameters(M=2.65e-7, k=1.324, m=5.64e-11, kl=4.44, kaxial=169e9 * 8e-6 * 20e-6 / 460e-6,
                         kc=base.kc, r=base.r, di=base.di, ybar=base.ybar, yc=base.yc)
r = simulate(fig46, 120, 0.1, trajectory=True, criterion="first-stop")
tr = r.trajectory
fig, ax = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
ax[0].plot(tr.t * 1e3, tr.y * 1e6); ax[0].set_ylabel("mass (µm)"); ax[0].set_xlim(0, 6)
ax[1].plot(tr.t * 1e3, tr.x * 1e6, color="C1"); ax[1].set_ylabel("latch (µm)"); ax[1].set_xlabel("time (ms)")
fig.suptitle("Fig 4.6: Design 2, µ = 0.1, 120 g x 5.9 ms")
print(f"first contact {r.contact_time*1e3:.3f} ms (thesis 1.059), past latch {r.latch_time*1e3:.3f} ms (thesis ~1.4), "
      f"bounce {r.max_bounce*1e6:.2f} µm (thesis 0.4-0.5), peak force {r.peak_contact_force*1e3:.2f} mN (thesis ~2.5)")
""",
    """
contact = tr[(tr.t > 1.05e-3) & (tr.t < 1.42e-3)]
plt.figure(figsize=(8, 3)); plt.plot(contact.t * 1e3, contact.F_N * 1e3, lw=0.4)
plt.xlabel("time (ms)"); plt.ylabel("contact force (mN)"); plt.title("Fig 4.8: contact force (rattling latch)")
""",
    """
mus = [0.1, 0.3, 0.6, 0.8]
d2, opt = SensorDesign.named("design2"), SensorDesign.named("table4.4")
t2 = [latch_threshold(d2, mu, guess_g=100, criterion="first-stop").threshold_g for mu in mus]
to = [latch_threshold(opt, mu, guess_g=98, criterion="first-stop").threshold_g for mu in mus]
plt.plot(mus, t2, "o-", label="Design 2 (thesis 89 ... 183 g)")
plt.plot(mus, to, "s-", label="Table 4.4 optimum (thesis 98.2 ... 99.8 g)")
plt.xlabel("µ"); plt.ylabel("threshold (g)"); plt.ylim(0, 200); plt.legend(); plt.title("Fig 4.19 / 4.26")
pd.DataFrame({"mu": mus, "Design 2 (g)": t2, "optimum (g)": to})
""",
    """
rows = []
for mu in (0.1, 0.3, 0.6):
    two = latch_threshold(d2, mu, criterion="first-stop").threshold_g
    one = latch_threshold(d2, mu, model="1dof", guess_g=1.4 * two, criterion="first-stop").threshold_g
    rows.append({"mu": mu, "2DOF (g)": two, "1DOF as printed (g)": one, "excess": one / two - 1})
pd.DataFrame(rows)  # Fig 4.13: thesis says 1DOF is 10-20 % higher for Design 2 (see docs/fidelity.md)
""",
    """
sweeps = {"Hm": [1.8e-3, 2.025e-3, 2.4e-3], "Lf": [1.3e-3, 1.495e-3, 1.7e-3], "Wf": [11e-6, 12e-6, 13e-6],
          "wl": [7e-6, 8e-6, 9e-6], "ll": [400e-6, 460e-6, 540e-6]}
fig, ax = plt.subplots(1, 5, figsize=(15, 3))
for a, (name, values) in zip(ax, sweeps.items()):
    ts = [latch_threshold(d2.replace(**{name: v}), 0.3, guess_g=106, criterion="first-stop").threshold_g for v in values]
    a.plot([v * 1e6 for v in values], ts, "o-"); a.set_xlabel(f"{name} (µm)"); a.set_ylabel("T (g)")
fig.suptitle("Fig 4.14-4.18 trends at µ = 0.3: falls with Hm, Lf, ll; rises with Wf, wl"); fig.tight_layout()
""",
]

compare = [
    "md:# Comparing the GA, the GA→gradient hybrid, the gradient alone and NSGA-II from their archives",
    SETUP,
    """
runs = {}
for name in ["ga-friction", "hybrid-friction-thesis", "gradient-design2", "nsga2-footprint-thesis"]:
    p = RUNS / name
    if (p / "result.parquet").is_file():  # finished archives only
        runs[name] = {t: pd.read_parquet(p / f"{t}.parquet") for t in ("evaluations", "generations", "result")}
summary = pd.DataFrame({n: {"evaluations": len(r["evaluations"]), "feasible": int(r["evaluations"].feasible.sum()),
                            "best S": r["result"].friction_sensitivity.min(),
                            "simulations": int(r["evaluations"].simulations.sum())} for n, r in runs.items()}).T
summary
""",
    """
fig, ax = plt.subplots(figsize=(8, 4))
for name, r in runs.items():
    g = r["generations"]
    col = "best_friction_sensitivity"
    if col in g:
        x = range(1, len(g) + 1)
        ax.plot(x, g[col], "o-", ms=3, label=name)
ax.set_yscale("log"); ax.set_xlabel("generation / gradient step (in order)"); ax.set_ylabel("best feasible S"); ax.legend()
""",
    """
# the hybrid's gradient stage starts where its GA stopped
if "hybrid-friction-thesis" in runs:
    ev = runs["hybrid-friction-thesis"]["evaluations"]
    print(ev.groupby("stage").apply(lambda d: d[d.feasible].friction_sensitivity.min(), include_groups=False))
""",
]

criterion = [
    "md:# The latch criterion: the whole shock event against the first stop (A.2.5)\n"
    "The thesis ends every run at the mass' first stop. The *full* criterion (latchopt's default) follows the "
    "whole event. Here: the archived threshold-vs-duration curves (`python -m latchopt curve --design NAME --mu 0.3 "
    "--out runs/curves/NAME`), and the optimum of `hybrid-friction-thesis` against its full-criterion twin.",
    SETUP,
    """
from latchopt.model.threshold import quasi_static_threshold
curves = {}
for path in sorted((RUNS / "curves").glob("*/curve.csv")):
    curves[path.parent.name] = pd.read_csv(path)
fig, axes = plt.subplots(1, len(curves), figsize=(5 * len(curves), 4), sharey=True, squeeze=False)
for ax, (name, df) in zip(axes[0], curves.items()):
    for crit, rows in df.groupby("criterion"):
        rows = rows[rows.latches]
        ax.plot(rows.duration_s * 1e3, rows.threshold_g, "o-" if crit == "full" else "s--", ms=3, label=crit)
    d = SensorDesign.named(name)
    ax.axhline(quasi_static_threshold(d, 0.3), color="k", ls=":", lw=1, label="quasi-static")
    ax.axvline(1e3 / d.lumped().natural_frequency, color="0.5", ls="-.", lw=1, label="sensor period")
    ax.set_xscale("log"); ax.set_title(name); ax.set_xlabel("half-sine duration (ms)"); ax.grid(alpha=0.3)
axes[0][0].set_ylabel("threshold at µ = 0.3 (g)"); axes[0][0].legend()
""",
    """
# where the two criteria part: the first duration at which they differ by more than 0.05 g
for name, df in curves.items():
    wide = df.pivot(index="duration_s", columns="criterion", values="threshold_g")
    apart = wide[(wide["first-stop"] - wide["full"]).abs() > 0.05]
    print(f"{name}: the criteria agree up to {wide.index[0] * 1e3:.3g} ms ... "
          f"part at {apart.index.min() * 1e3:.3g} ms" if len(apart) else f"{name}: agree everywhere")
""",
    """
rows = {}
for name in ("hybrid-friction-thesis", "hybrid-friction"):
    r = pd.read_parquet(RUNS / name / "result.parquet").iloc[0]
    rows[name] = r[["Lf", "Wf", "Hm", "wl", "ll", "threshold_g_mu0.3", "threshold_g_mu0.6",
                    "friction_sensitivity", "footprint_mm2"]]
pd.DataFrame(rows).T
""",
]

fab = [
    "md:# Designs that survive the fab, and the actuators that reset them (issues 14 and 15)\n"
    "The thesis measured lines 1-2.5 µm narrower than drawn. `nsga2-robust` trades friction sensitivity, etch-bias "
    "sensitivity |dT/db|/T and footprint at the expected 1 µm bias; `yield-100g` maximises the fraction of a "
    "simulated wafer (b ~ N(1 µm, 0.3 µm), µ ~ U(0.55, 0.8)) that lands in 100 ± 5 g. Then the reset actuators "
    "of Sections 4.7-4.8 against current, with the thesis' measured stiffnesses.",
    SETUP,
    """
front = pd.read_parquet(RUNS / "nsga2-robust" / "result.parquet")
evals = pd.read_parquet(RUNS / "nsga2-robust" / "evaluations.parquet")
print(f"{len(evals)} evaluations, {int(evals.feasible.sum())} feasible, front of {len(front)} designs")
feas = evals[evals.feasible]
fig, ax = plt.subplots(1, 2, figsize=(11, 4))
for a, (x, y) in zip(ax, [("friction_sensitivity", "bias_sensitivity_per_um"), ("footprint_mm2", "bias_sensitivity_per_um")]):
    a.scatter(feas[x], feas[y], s=5, c="0.8", label="feasible evaluations")
    sc = a.scatter(front[x], front[y], s=20, c=front.wl * 1e6, cmap="viridis", label="front")
    a.set_xlabel(x); a.set_ylabel(y); a.grid(alpha=0.3)
plt.colorbar(sc, ax=ax[1], label="drawn latch width wl (µm)"); ax[0].legend(); fig.tight_layout()
""",
    """
# the yield optimum's archived yield (the contour estimate, fab/contour.py) and 256 fresh wafer samples
from dataclasses import replace
from latchopt.fab.robust import latch_yield
from latchopt.optimize.specs import load_problem
problem = load_problem(Path("..") / "problems" / "yield-100g.toml" if (Path("..") / "problems").is_dir()
                       else Path("problems") / "yield-100g.toml")
best = pd.read_parquet(RUNS / "yield-100g" / "result.parquet").iloc[0]
design = SensorDesign.named("design2").replace(**{v: float(best[v]) for v in ["Lf", "Wf", "Hm", "wl", "ll"]},
                                               etch_bias=1e-6)
fresh = latch_yield(design, replace(problem.scatter, samples=256, seed=2), 100.0, problem.yield_window_g)
print(f"archived yield {best['yield']:.4f} ± {best['yield_stderr']:.4f} (the contour estimate's stated error); "
      f"{fresh.value:.3f} ± {fresh.stderr:.3f} on 256 fresh samples")
""",
    """
# threshold against the etch bias for the yield optimum and Design 2, at the wafer's friction range
import numpy as np
biases = np.linspace(0, 2e-6, 9)
fig, ax = plt.subplots(figsize=(6, 4))
for label, d in (("Design 2", SensorDesign.named("design2")), ("yield-100g optimum", design)):
    for mu, ls in ((0.55, "-"), (0.8, "--")):
        ax.plot(biases * 1e6, [latch_threshold(d.replace(etch_bias=b), mu).threshold_g for b in biases], ls,
                label=f"{label}, µ {mu}")
ax.axhspan(95, 105, color="C2", alpha=0.15, label="100 ± 5 g"); ax.set_xlabel("etch bias (µm)")
ax.set_ylabel("threshold (g)"); ax.legend(fontsize=8); ax.grid(alpha=0.3)
""",
    """
# the rotational actuator of A.2.1 and the V-beam against current
from latchopt.actuators.rotational import RotationalActuator, rotation_curve
from latchopt.actuators.vbeam import VBeamActuator
fig, ax = plt.subplots(1, 2, figsize=(11, 4))
for w in (5e-6, 7e-6, 10e-6):
    c = rotation_curve(RotationalActuator(length=400e-6, width=w), np.linspace(0, 12e-3, 13))
    ax[0].plot(c.current * 1e3, c.rotation_deg, "o-", ms=3, label=f"L 400 µm, w {w * 1e6:g} µm (Fig 5.6)")
c = rotation_curve(RotationalActuator())
ax[0].plot(c.current * 1e3, c.rotation_deg, "k--", label="A.2.1 inputs (L 600, w 7 µm)")
ax[0].set_xlabel("current (mA)"); ax[0].set_ylabel("free rotation (deg)"); ax[0].legend(fontsize=8)
v = VBeamActuator()
pts = [v.operate(i) for i in np.linspace(0, 10e-3, 11)]
ax[1].plot([p.current * 1e3 for p in pts], [p.displacement * 1e6 for p in pts], "o-")
ax[1].set_xlabel("current (mA)"); ax[1].set_ylabel("V-beam free displacement (µm)"); fig.tight_layout()
""",
    """
# k_theta against the thesis' measured values (Fig 3.36, L = 400 µm): the measured points beside the model
measured = {5e-6: 3.03e-6, 7e-6: 4.94e-6, 10e-6: 8.59e-6}
pd.DataFrame([{"w (µm)": w * 1e6, "k_theta measured (N m/rad)": k,
               "k_theta model (Eq 4.67)": RotationalActuator(length=400e-6, width=w).rotational_stiffness,
               "difference %": (RotationalActuator(length=400e-6, width=w).rotational_stiffness / k - 1) * 100}
              for w, k in measured.items()])
""",
]

for name, cells in (("pareto-front", pareto), ("thesis-figures", figures), ("resume-and-compare", compare),
                    ("latch-criterion", criterion), ("fab-and-reset", fab)):
    nbf.write(nb(cells), HERE / f"{name}.ipynb")
    print("wrote", HERE / f"{name}.ipynb")

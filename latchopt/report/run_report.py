"""Figures and comparison tables from a finished run's archive (``python -m latchopt report NAME``).

Reads only the archived tables (and, for Table 4.4, re-evaluates the two thesis designs with
the committed model); writes PNG/CSV files next to them and returns their paths.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..archive.rundir import RunDirectory, RunError
from ..model.design import SensorDesign
from ..model.threshold import friction_sensitivity, latch_threshold
from ..optimize.objectives import OBJECTIVES, is_latching_threshold, threshold_column, threshold_columns
from ..optimize.specs import ProblemSpec, RunSpec
from .plots import plt

__all__ = ["write_report", "table_4_4", "friction_curves"]

MU_CURVE = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)


def _design_from_row(problem: ProblemSpec, row) -> SensorDesign:
    return SensorDesign.from_dict({v: float(row[v]) for v in problem.variables}, base=problem.base_design())


def _row(label: str, design: SensorDesign, t3: float, t6: float) -> dict:
    lp = design.lumped()
    return {"design": label, "t_um": design.t * 1e6, "Lf_mm": design.Lf * 1e3, "Wf_um": design.Wf * 1e6,
            "Hm_mm": design.Hm * 1e3, "wl_um": design.wl * 1e6, "ll_um": design.ll * 1e6, "M_ug": lp.M * 1e9,
            "k_N_per_m": lp.k, "m_ng": lp.m * 1e12, "kl_N_per_m": lp.kl, "T_mu0.3_g": t3, "T_mu0.6_g": t6,
            "friction_sensitivity": friction_sensitivity(t3, t6), "footprint_mm2": design.footprint_area * 1e6}


def table_4_4(problem: ProblemSpec, best: pd.Series) -> pd.DataFrame:
    """Table 4.4 side by side: Design 2, the thesis optimum (our model), our optimum."""
    rows = []
    for label, name in (("Design 2", "design2"), ("thesis optimum (Table 4.4), our model", "table4.4")):
        d = SensorDesign.named(name)
        # under the run's own physics, so the rows compare like with like
        t3 = latch_threshold(d, 0.3, pulse=problem.pulses()[0], criterion=problem.criterion).threshold_g
        t6 = latch_threshold(d, 0.6, pulse=problem.pulses()[0], criterion=problem.criterion).threshold_g
        rows.append(_row(label, d, t3, t6))
    ours = _design_from_row(problem, best)
    rows.append(_row("latchopt optimum", ours, float(best[threshold_column(0.3)]), float(best[threshold_column(0.6)])))
    thesis = {"design": "thesis Table 4.4 printed optimum", "t_um": 20, "Lf_mm": 2, "Wf_um": 20.5, "Hm_mm": 2.25,
              "wl_um": 3, "ll_um": 600, "M_ug": 396, "k_N_per_m": 2.76, "m_ng": 80, "kl_N_per_m": 0.1,
              "T_mu0.3_g": 98.0, "T_mu0.6_g": 98.6, "friction_sensitivity": 0.006}
    return pd.DataFrame([thesis] + rows)


def friction_curves(designs: dict[str, SensorDesign], mus=MU_CURVE, criterion: str = "first-stop",
                    pulse=None) -> pd.DataFrame:
    """Threshold vs mu (Fig 4.19 / 4.26) for each design."""
    out = []
    for label, d in designs.items():
        for mu in mus:
            r = latch_threshold(d, mu, pulse=pulse, criterion=criterion)
            out.append({"design": label, "mu": mu, "threshold_g": r.threshold_g})
    return pd.DataFrame(out)


def write_report(spec: RunSpec, path: Path) -> list[Path]:
    path = Path(path)
    rd = RunDirectory(path)
    rd.check_no_links()
    tables: dict[str, pd.DataFrame] = {}
    for name in ("evaluations", "generations", "result"):
        table = rd.tables.read(name)  # checksums verified; a damaged table is one line
        if table is None:
            raise RunError(f"{rd.tables.path(name)} is missing: run the same run command to rebuild it")
        tables[name] = table
    ev, gens, res = tables["evaluations"], tables["generations"], tables["result"]
    problem = spec.problem
    written: list[Path] = []
    objectives = list(problem.objectives)
    if spec.algorithm == "sweep":
        written += _sweep_plot(spec, ev, path)
    elif len(objectives) > 1:
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        feas = ev[ev.feasible]
        # the problem's own first two objectives (S against footprint for the thesis' front)
        names = objectives[:2] if "footprint" not in objectives[:2] else \
            [o for o in objectives[:2] if o != "footprint"] + ["footprint"]
        y_obj, x_obj = OBJECTIVES[names[0]], OBJECTIVES[names[1]]
        ax.scatter(feas[x_obj.column], feas[y_obj.column], s=5, c="0.75", label="feasible evaluations")
        if "wl" in res:
            sc = ax.scatter(res[x_obj.column], res[y_obj.column], c=res.wl * 1e6, s=28, cmap="viridis",
                            label=f"non-dominated front ({len(res)})")
            fig.colorbar(sc, ax=ax, label="latch width wl (µm)")
        else:
            ax.scatter(res[x_obj.column], res[y_obj.column], s=28, label=f"non-dominated front ({len(res)})")
        if x_obj.name == "footprint":
            d2 = SensorDesign.named("design2")
            ax.axvline(d2.footprint_area * 1e6, color="k", ls=":", lw=1,
                       label=f"Design 2 footprint ({d2.footprint_area * 1e6:.1f} mm²)")
        if y_obj.name == "friction_sensitivity":
            ax.set_yscale("log")
        ax.set_xlabel(x_obj.axis_label)
        ax.set_ylabel(y_obj.axis_label)
        window = (f"|T({problem.mu[0]:g}) − {problem.target_g:g} g| ≤ {problem.window_g:g} g, "
                  if problem.window_g > 0 else "")
        ax.set_title(f"{spec.name}: {window}criterion {problem.criterion}", fontsize=10)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path / "front.png", dpi=120)
        plt.close(fig)
        written.append(path / "front.png")
        if len(objectives) >= 3:
            written.append(_front_3d(spec, ev, res, path / "front3d.png"))
        if spec.hv_ref:  # without a reference point there is no hypervolume to plot
            fig, ax = plt.subplots(figsize=(6, 3.5))
            g = gens[gens.stage != "local"]
            ax.plot(g.generation, g.hypervolume, "o-", ms=3)
            ax.set_xlabel("generation")
            ax.set_ylabel(f"hypervolume (ref {list(spec.hv_ref)})")
            fig.tight_layout()
            fig.savefig(path / "hypervolume.png", dpi=120)
            plt.close(fig)
            written.append(path / "hypervolume.png")
    else:
        obj = OBJECTIVES[objectives[0]]
        col = f"best_{obj.column}"
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for stage, g in gens.groupby("stage", sort=False):
            ax.plot(g.generation, g[col], "o-", ms=3, label=stage)
        if obj.name != "yield":  # a yield loss may be 0
            ax.set_yscale("log")
        ax.set_xlabel("generation / local step")
        ax.set_ylabel(f"best feasible {obj.axis_label}")
        ax.legend()
        fig.tight_layout()
        fig.savefig(path / "convergence.png", dpi=120)
        plt.close(fig)
        written.append(path / "convergence.png")
        if objectives == ["friction_sensitivity"] and len(res) and bool(res.feasible.iloc[0]):
            tab = table_4_4(problem, res.iloc[0])
            tab.to_csv(path / "table4.4.csv", index=False)
            written.append(path / "table4.4.csv")
            curves = friction_curves({"Design 2": SensorDesign.named("design2"),
                                      "thesis optimum": SensorDesign.named("table4.4"),
                                      "latchopt optimum": _design_from_row(problem, res.iloc[0])},
                                     criterion=problem.criterion, pulse=problem.pulses()[0])
            curves.to_csv(path / "fig4.26.csv", index=False)
            written.append(path / "fig4.26.csv")
            fig, ax = plt.subplots(figsize=(6, 4))
            for label, c in curves.groupby("design", sort=False):
                ax.plot(c.mu, c.threshold_g, "o-", label=label)
            ax.set_xlabel("friction coefficient µ")
            ax.set_ylabel("threshold (g)")
            ax.set_ylim(0, None)
            ax.legend()
            ax.set_title("Fig 4.26: threshold vs friction")
            fig.tight_layout()
            fig.savefig(path / "fig4.26.png", dpi=120)
            plt.close(fig)
            written.append(path / "fig4.26.png")
    meta = rd.read_meta()
    meta["report"] = {"files": [p.name for p in written], "command": f"python -m latchopt report {spec.name}"}
    rd.write_meta(meta)
    return written


def _front_3d(spec: RunSpec, ev: pd.DataFrame, res: pd.DataFrame, out: Path) -> Path:
    """The front of the first three objectives in 3-D, and its three pairwise projections
    over the feasible evaluations."""
    names = list(spec.problem.objectives)[:3]
    objs = [OBJECTIVES[n] for n in names]
    feas = ev[ev.feasible]
    fig = plt.figure(figsize=(12, 9))
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    ax3.scatter(*(res[o.column] for o in objs), c=res[objs[2].column], cmap="viridis", s=18)
    for setter, o in zip((ax3.set_xlabel, ax3.set_ylabel, ax3.set_zlabel), objs, strict=True):
        setter(o.axis_label, fontsize=8)
    ax3.set_title(f"non-dominated front ({len(res)})", fontsize=9)
    for k, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):
        ax = fig.add_subplot(2, 2, k + 2)
        ax.scatter(feas[objs[i].column], feas[objs[j].column], s=4, c="0.8", label="feasible evaluations")
        sc = ax.scatter(res[objs[i].column], res[objs[j].column], s=16, c=res[objs[3 - i - j].column],
                        cmap="viridis", label="front")
        fig.colorbar(sc, ax=ax, label=objs[3 - i - j].axis_label)
        ax.set_xlabel(objs[i].axis_label, fontsize=8)
        ax.set_ylabel(objs[j].axis_label, fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    p = spec.problem
    window = f"|T({p.mu[0]:g}) − {p.target_g:g} g| ≤ {p.window_g:g} g, " if p.window_g > 0 else ""
    fig.suptitle(f"{spec.name}: {window}criterion {p.criterion}", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _sweep_plot(spec: RunSpec, ev: pd.DataFrame, path: Path) -> list[Path]:
    names = [k for k, _ in spec.sweep]
    cols = threshold_columns(ev.columns)
    fig, ax = plt.subplots(figsize=(6, 4))
    if len(ev) == 1 and len(cols) > 1:  # one design, many friction values: threshold vs mu
        ax.plot(list(cols.values()), [ev[c].iloc[0] for c in cols], "o-")
        ax.set_xlabel("friction coefficient µ")
        ax.set_ylabel("threshold (g)")
        ax.set_ylim(0, None)
    elif len(names) == 1:
        v = names[0]
        d = ev.sort_values(v)
        for c, mu in cols.items():
            latches = d[c].map(lambda t: is_latching_threshold(t, spec.problem.max_g))
            ax.plot(d[v] * 1e6, d[c].where(latches), "o-", ms=3, label=f"µ = {mu:g}")
        ax.set_xlabel(f"{v} (µm)")
        ax.set_ylabel("threshold (g)")
        ax.legend()
    else:
        a, b = names[:2]
        first, mu = next(iter(cols.items()))
        piv = ev.pivot_table(index=b, columns=a, values=first)
        im = ax.pcolormesh(piv.columns * 1e6, piv.index * 1e6, piv.values, shading="auto")
        fig.colorbar(im, ax=ax, label=f"threshold (g), µ = {mu:g}")
        ax.set_xlabel(f"{a} (µm)")
        ax.set_ylabel(f"{b} (µm)")
    ax.set_title(spec.description or spec.name, fontsize=9)
    fig.tight_layout()
    fig.savefig(path / "sweep.png", dpi=120)
    plt.close(fig)
    return [path / "sweep.png"]

"""Figures and comparison tables from a finished run's archive (``python -m latchopt report NAME``).

Reads only the archived tables (and, for Table 4.4, re-evaluates the two thesis designs with
the committed model); writes PNG/CSV files next to them and returns their paths.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from .design import SensorDesign
from .plots import plt
from .specs import ProblemSpec, RunSpec

__all__ = ["write_report", "table_4_4", "friction_curves"]

MU_CURVE = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)


def _design_from_row(problem: ProblemSpec, row) -> SensorDesign:
    return SensorDesign.from_dict({v: float(row[v]) for v in problem.variables}, base=problem.base_design())


def _row(label: str, design: SensorDesign, t3: float, t6: float) -> dict:
    lp = design.lumped()
    return {"design": label, "t_um": design.t * 1e6, "Lf_mm": design.Lf * 1e3, "Wf_um": design.Wf * 1e6,
            "Hm_mm": design.Hm * 1e3, "wl_um": design.wl * 1e6, "ll_um": design.ll * 1e6, "M_ug": lp.M * 1e9,
            "k_N_per_m": lp.k, "m_pg": lp.m * 1e12, "kl_N_per_m": lp.kl, "T_mu0.3_g": t3, "T_mu0.6_g": t6,
            "friction_sensitivity": t6 / t3 - 1, "footprint_mm2": design.footprint_area * 1e6}


def table_4_4(problem: ProblemSpec, best: pd.Series) -> pd.DataFrame:
    """Table 4.4 side by side: Design 2, the thesis optimum (our model), our optimum."""
    from .threshold import latch_threshold

    rows = []
    for label, name in (("Design 2", "design2"), ("thesis optimum (Table 4.4), our model", "table4.4")):
        d = SensorDesign.named(name)
        t3 = latch_threshold(d, 0.3).threshold_g
        t6 = latch_threshold(d, 0.6).threshold_g
        rows.append(_row(label, d, t3, t6))
    ours = _design_from_row(problem, best)
    rows.append(_row("latchopt optimum", ours, float(best["threshold_g_mu0.3"]), float(best["threshold_g_mu0.6"])))
    thesis = {"design": "thesis Table 4.4 printed optimum", "t_um": 20, "Lf_mm": 2, "Wf_um": 20.5, "Hm_mm": 2.25,
              "wl_um": 3, "ll_um": 600, "M_ug": 396, "k_N_per_m": 2.76, "m_pg": 80, "kl_N_per_m": 0.1,
              "T_mu0.3_g": 98.0, "T_mu0.6_g": 98.6, "friction_sensitivity": 0.006}
    return pd.DataFrame([thesis] + rows)


def friction_curves(designs: dict[str, SensorDesign], mus=MU_CURVE) -> pd.DataFrame:
    """Threshold vs mu (Fig 4.19 / 4.26) for each design."""
    from .threshold import latch_threshold

    out = []
    for label, d in designs.items():
        for mu in mus:
            r = latch_threshold(d, mu)
            out.append({"design": label, "mu": mu, "threshold_g": r.threshold_g})
    return pd.DataFrame(out)


def write_report(spec: RunSpec, path: Path) -> list[Path]:
    path = Path(path)
    ev = pd.read_parquet(path / "evaluations.parquet")
    gens = pd.read_parquet(path / "generations.parquet")
    res = pd.read_parquet(path / "result.parquet")
    problem = spec.problem
    written: list[Path] = []
    objectives = list(problem.objectives)
    if spec.algorithm == "sweep":
        written += _sweep_plot(spec, ev, path)
    elif len(objectives) > 1:
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        feas = ev[ev.feasible]
        ax.scatter(feas.footprint_mm2, feas.friction_sensitivity, s=5, c="0.75", label="feasible evaluations")
        sc = ax.scatter(res.footprint_mm2, res.friction_sensitivity, c=res.wl * 1e6, s=28, cmap="viridis",
                        label=f"non-dominated front ({len(res)})")
        fig.colorbar(sc, ax=ax, label="latch width wl (µm)")
        d2 = SensorDesign.named("design2")
        ax.axvline(d2.footprint_area * 1e6, color="k", ls=":", lw=1, label="Design 2 footprint (7.9 mm²)")
        ax.set_yscale("log")
        ax.set_xlabel("sensor footprint (mm²)")
        ax.set_ylabel("friction sensitivity S = T(0.6)/T(0.3) − 1")
        ax.set_title(f"{spec.name}: |T(0.3) − 100 g| ≤ 3 g")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path / "front.png", dpi=120)
        plt.close(fig)
        written.append(path / "front.png")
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
        col = f"best_{'friction_sensitivity' if objectives[0] == 'friction_sensitivity' else 'threshold_error_g'}"
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for stage, g in gens.groupby("stage", sort=False):
            ax.plot(g.generation, g[col], "o-", ms=3, label=stage)
        ax.set_yscale("log")
        ax.set_xlabel("generation / gradient step")
        ax.set_ylabel("best feasible " + col[5:])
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
                                      "latchopt optimum": _design_from_row(problem, res.iloc[0])})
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
    meta_path = path / "run.json"
    meta = json.loads(meta_path.read_text())
    meta["report"] = {"files": [p.name for p in written], "command": f"python -m latchopt report {spec.name}"}
    meta_path.write_text(json.dumps(meta, indent=2, default=str) + "\n")
    return written


def _sweep_plot(spec: RunSpec, ev: pd.DataFrame, path: Path) -> list[Path]:
    names = [k for k, _ in spec.sweep]
    cols = [c for c in ev.columns if c.startswith("threshold_g_mu")]
    fig, ax = plt.subplots(figsize=(6, 4))
    if len(ev) == 1 and len(cols) > 1:  # one design, many friction values: threshold vs mu
        mus = [float(c[14:]) for c in cols]
        ax.plot(mus, [ev[c].iloc[0] for c in cols], "o-")
        ax.set_xlabel("friction coefficient µ")
        ax.set_ylabel("threshold (g)")
        ax.set_ylim(0, None)
    elif len(names) == 1:
        v = names[0]
        for c in cols:
            d = ev.sort_values(v)
            ax.plot(d[v] * 1e6, d[c].where(d[c] < 10 * spec.problem.max_g - 1), "o-", ms=3, label=f"µ = {c[14:]}")
        ax.set_xlabel(f"{v} (µm)")
        ax.set_ylabel("threshold (g)")
        ax.legend()
    else:
        a, b = names[:2]
        piv = ev.pivot_table(index=b, columns=a, values=cols[0])
        im = ax.pcolormesh(piv.columns * 1e6, piv.index * 1e6, piv.values, shading="auto")
        fig.colorbar(im, ax=ax, label=f"threshold (g), µ = {cols[0][14:]}")
        ax.set_xlabel(f"{a} (µm)")
        ax.set_ylabel(f"{b} (µm)")
    ax.set_title(spec.description or spec.name, fontsize=9)
    fig.tight_layout()
    fig.savefig(path / "sweep.png", dpi=120)
    plt.close(fig)
    return [path / "sweep.png"]

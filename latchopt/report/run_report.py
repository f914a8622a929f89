"""Figures and comparison tables from a finished run's archive (``python -m latchopt report RUN``).

Reads only the archived tables (and, for Table 4.4, re-evaluates the two thesis designs with
the committed model) and writes PNG/CSV files into a report directory: the run directory
unless another is given. Nothing there is overwritten: every file is made in memory first; a
file that exists with the same bytes is left as it is, and one that exists with other bytes
is kept and the new one is written beside it, ``<name>.report-<YYYYmmdd-HHMMSS>.<ext>``
(unless a file of that form already holds the same bytes). A report directory that cannot
be written to is refused before anything is computed.

The spec a report is made with is the one the run recorded in run.json (:func:`recorded_spec`).
"""

from __future__ import annotations

import datetime as _dt
import io
import json
import os
import re
from pathlib import Path
from typing import Any, Callable

import pandas as pd

from ..archive.atomic import atomic_write_bytes
from ..archive.rundir import RunDirectory, RunError
from ..errors import InputError
from ..fab.robust import WaferScatter
from ..model.design import SensorDesign
from ..model.threshold import friction_sensitivity, latch_threshold
from ..optimize.objectives import OBJECTIVES, is_latching_threshold, threshold_column, threshold_columns
from ..optimize.spec_keys import omission_values
from ..optimize.specs import ProblemSpec, RunSpec, find_run_spec, load_run
from .plots import plt

__all__ = ["write_report", "recorded_spec", "table_4_4", "friction_curves"]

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
        t3, t6 = (latch_threshold(d, mu, pulse=problem.pulses()[0], criterion=problem.criterion,
                                  method=problem.search_method).threshold_g for mu in (0.3, 0.6))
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


# ---- the spec a run recorded ---------------------------------------------------------------------
#: what ProblemSpec.to_dict and RunSpec.to_dict leave out, as declared at their fields
_PROBLEM_DEFAULTS: dict[str, Any] = omission_values(ProblemSpec)
_RUN_DEFAULTS: dict[str, Any] = omission_values(RunSpec)


def _tuples(value: Any) -> Any:
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def _from_dict(spec: dict) -> RunSpec:
    """A RunSpec from its ``to_dict()`` as run.json holds it (TypeError, ValueError, KeyError or
    InputError when it does not make one)."""
    problem = {k: _tuples(v) for k, v in (_PROBLEM_DEFAULTS | spec["problem"]).items()}
    if isinstance(problem["scatter"], dict):
        problem["scatter"] = WaferScatter(**problem["scatter"])
    problem["base"], problem["reset"] = dict(spec["problem"].get("base", {})), dict(problem["reset"])
    run = {k: _tuples(v) for k, v in (_RUN_DEFAULTS | spec).items()}
    run["problem"] = ProblemSpec(**problem)
    out = RunSpec(**run)
    out.problem.base_design()  # a design the model accepts
    out.problem.pulses()
    return out


def _same_spec(a: dict, b: dict) -> bool:
    return json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


def recorded_spec(meta: dict, where: str | Path = "run.json", given: RunSpec | None = None) -> RunSpec:
    """The spec the run of ``meta`` (its run.json, at ``where``) ran: rebuilt from the spec it
    recorded when that gives the same spec (the same dict and fingerprint), else ``given`` or
    the run spec of its name (``runs/NAME.toml``) when its fingerprint is the recorded one.
    RunError when none is."""
    fingerprint, recorded = meta.get("fingerprint"), meta.get("spec")
    if isinstance(recorded, dict):
        try:
            spec = _from_dict(recorded)
            if spec.fingerprint() == fingerprint and _same_spec(json.loads(json.dumps(spec.to_dict(), default=str)),
                                                                 recorded):
                return spec
        except (TypeError, ValueError, KeyError, AttributeError, InputError):
            pass  # an older or foreign run.json: look for its spec file instead
    candidates = [given] if given is not None else []
    name = meta.get("name")
    if isinstance(name, str):
        try:
            find_run_spec(name)
            candidates.append(load_run(name))
        except InputError:
            pass
    for spec in candidates:
        if spec.fingerprint() == fingerprint:
            return spec
    raise RunError(f"{where}: the spec this run ran (fingerprint {fingerprint}) cannot be read back from it, and no "
                   f"run spec{' named ' + repr(name) if isinstance(name, str) else ''} has that fingerprint; "
                   "give the spec: python -m latchopt report SPEC --out DIR")


# ---- writing the report -------------------------------------------------------------------------
def _png(fig, dpi: int = 120) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()


def _csv(df: pd.DataFrame) -> bytes:
    return df.to_csv(index=False).encode()


def _writable(path: Path) -> bool:
    """``path`` is a directory this process can add files to, or can be made in one."""
    q = path.absolute()
    while not q.exists() and q != q.parent:
        q = q.parent
    return q.is_dir() and os.access(q, os.W_OK | os.X_OK)


def _dated(path: Path) -> Path:
    """``<stem>.report-<YYYYmmdd-HHMMSS>[-n]<suffix>`` beside ``path``, not yet taken."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    target, n = path.with_name(f"{path.stem}.report-{stamp}{path.suffix}"), 1
    while os.path.lexists(target):
        target, n = path.with_name(f"{path.stem}.report-{stamp}-{n}{path.suffix}"), n + 1
    return target


def _versions(path: Path) -> list[Path]:
    """The dated versions of ``path`` a report wrote beside it, oldest first."""
    pattern = re.compile(re.escape(path.stem) + r"\.report-\d{8}-\d{6}(-\d+)?" + re.escape(path.suffix) + "$")
    if not path.parent.is_dir():
        return []
    return sorted(q for q in path.parent.iterdir() if pattern.fullmatch(q.name) and q.is_file() and not q.is_symlink())


def _place(outputs: list[tuple[str, bytes]], out: Path, say: Callable[[str], None]) -> list[Path]:
    """Write ``outputs`` (name, bytes) into ``out``, never over a file: (path, how) of each."""
    plan: list[tuple[Path, bytes | None, str]] = []
    for name, data in outputs:
        target = out / name
        if target.is_symlink() or (target.exists() and not target.is_file()):
            raise RunError(f"{target} is {'a symbolic link' if target.is_symlink() else 'not a file'}: the report is "
                           "not written through it; nothing was changed. Move it away or use --out DIR")
        if not target.exists():
            plan.append((target, data, f"wrote {target}"))
        elif target.read_bytes() == data:
            plan.append((target, None, f"unchanged {target} (it holds this report's {name} already)"))
        else:
            same = next((q for q in reversed(_versions(target)) if q.read_bytes() == data), None)
            if same is not None:
                plan.append((same, None, f"unchanged {same} (it holds this report's {name} already; {target.name} "
                                         "holds another version)"))
            else:
                new = _dated(target)
                plan.append((new, data, f"wrote {new} ({target.name} holds another version and is kept)"))
    for i, (target, content, message) in enumerate(plan):
        if content is not None:
            try:
                target.parent.mkdir(parents=True, exist_ok=True)
                atomic_write_bytes(target, content)
            except OSError as exc:
                done = sum(1 for _, d, _ in plan[:i] if d is not None)
                raise RunError(f"{target}: {(exc.strerror or str(exc)).rstrip('.').lower()}; the report stopped "
                               f"after writing {done} of its files (each complete)") from None
        say(message)
    return [target for target, _, _ in plan]


def write_report(spec: RunSpec, path: Path, out: Path | None = None, *, say: Callable[[str], None] | None = None,
                 command: str | None = None) -> list[Path]:
    """Write the report of the finished run in ``path`` into ``out`` (default: ``path``); returns
    the files that hold it (written now, or already there with the same bytes).

    ``say`` is told what happened to each file. Into the run directory, run.json records the
    report's files (and ``command``); a report elsewhere changes nothing in the run directory.
    """
    path = Path(path)
    out = Path(out) if out is not None else path
    say = say or (lambda message: None)
    rd = RunDirectory(path)
    rd.check_no_links()
    into_run = out.absolute() == path.absolute() or (out.exists() and out.resolve() == path.resolve())
    if not into_run and out.exists() and not out.is_dir():
        raise RunError(f"{out} is a file, not a report directory; nothing was changed")
    if not _writable(out):
        raise RunError(f"{out} is not writable, so the report cannot be written there; nothing was changed. Write it "
                       "elsewhere with --out DIR")
    tables: dict[str, pd.DataFrame] = {}
    for name in ("evaluations", "generations", "result"):
        table = rd.tables.read(name)  # checksums verified; a damaged table is one line
        if table is None:
            raise RunError(f"{rd.tables.path(name)} is missing: run the same run command to rebuild it")
        tables[name] = table
    placed = _place(_render(spec, tables), out, say)
    if into_run:
        meta = rd.read_meta()
        files = [p.name for p in placed]
        if (meta.get("report") or {}).get("files") != files:  # run.json is rewritten only for new files
            meta["report"] = {"files": files, "command": command or f"python -m latchopt report {spec.name}"}
            rd.write_meta(meta)
    return placed


def _render(spec: RunSpec, tables: dict[str, pd.DataFrame]) -> list[tuple[str, bytes]]:
    """The report's files, (name, bytes), from the run's tables."""
    ev, gens, res = tables["evaluations"], tables["generations"], tables["result"]
    problem = spec.problem
    written: list[tuple[str, bytes]] = []
    objectives = list(problem.objectives)
    if spec.algorithm == "sweep":
        written.append(("sweep.png", _sweep_plot(spec, ev)))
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
        positive = pd.concat([feas[y_obj.column], res[y_obj.column]]) > 0
        if y_obj.name == "friction_sensitivity" and positive.any():  # no feasible design: nothing to log-scale
            ax.set_yscale("log")
        ax.set_xlabel(x_obj.axis_label)
        ax.set_ylabel(y_obj.axis_label)
        window = (f"|T({problem.mu[0]:g}) − {problem.target_g:g} g| ≤ {problem.window_g:g} g, "
                  if problem.window_g > 0 else "")
        ax.set_title(f"{spec.name}: {window}criterion {problem.criterion}", fontsize=10)
        ax.legend(fontsize=8)
        fig.tight_layout()
        written.append(("front.png", _png(fig)))
        if len(objectives) >= 3:
            written.append(("front3d.png", _front_3d(spec, ev, res)))
        if spec.hv_ref:  # without a reference point there is no hypervolume to plot
            fig, ax = plt.subplots(figsize=(6, 3.5))
            g = gens[gens.stage != "local"]
            ax.plot(g.generation, g.hypervolume, "o-", ms=3)
            ax.set_xlabel("generation")
            ax.set_ylabel(f"hypervolume (ref {list(spec.hv_ref)})")
            fig.tight_layout()
            written.append(("hypervolume.png", _png(fig)))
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
        written.append(("convergence.png", _png(fig)))
        if objectives == ["friction_sensitivity"] and len(res) and bool(res.feasible.iloc[0]):
            written.append(("table4.4.csv", _csv(table_4_4(problem, res.iloc[0]))))
            curves = friction_curves({"Design 2": SensorDesign.named("design2"),
                                      "thesis optimum": SensorDesign.named("table4.4"),
                                      "latchopt optimum": _design_from_row(problem, res.iloc[0])},
                                     criterion=problem.criterion, pulse=problem.pulses()[0])
            written.append(("fig4.26.csv", _csv(curves)))
            fig, ax = plt.subplots(figsize=(6, 4))
            for label, c in curves.groupby("design", sort=False):
                ax.plot(c.mu, c.threshold_g, "o-", label=label)
            ax.set_xlabel("friction coefficient µ")
            ax.set_ylabel("threshold (g)")
            ax.set_ylim(0, None)
            ax.legend()
            ax.set_title("Fig 4.26: threshold vs friction")
            fig.tight_layout()
            written.append(("fig4.26.png", _png(fig)))
    return written


def _front_3d(spec: RunSpec, ev: pd.DataFrame, res: pd.DataFrame) -> bytes:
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
    return _png(fig, dpi=110)


def _sweep_plot(spec: RunSpec, ev: pd.DataFrame) -> bytes:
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
    return _png(fig)

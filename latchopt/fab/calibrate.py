"""Etch bias and friction from measured latching thresholds (thesis Section 5.1).

Section 5.1 fits the model to shock tests: one etch bias for the wafer ("about 1 um
narrower") and a friction coefficient per test condition (cycle, sign of the shock), by
matching simulated thresholds to the measured averages. Here that fit is a weighted least
squares problem over every measurement i (design d_i, condition c_i, pulse p_i)::

    r_i = (T(d_i.replace(etch_bias=b), mu_{c_i}, p_i) - T_i) / sigma_i

with unknowns b (shared) and one mu per condition, solved by scipy's ``least_squares``
(trust region, bounds b in [0, narrowest width - 0.5 um], mu in [0, 2]; a design's etch bias is
never negative). T is
``latch_threshold`` at 0.002 g under the chosen criterion. Each threshold depends on b and
on its own condition's mu only, so the Jacobian is assembled row by row from two forward
differences (0.02 um, 0.01: some 0.7 g and 1 g on Design 2, far above the 0.002 g search
noise) instead of one full model evaluation per unknown.

Cost (issue 22: a fit in minutes). Measured on a 4-row case, 2 designs x 2 conditions, with
``python benchmarks/bench_calibrate.py``; see docs/fabrication.md):

* the same fit on the single-factor 1DOF model first (A.2.2, ~1 ms a threshold) gives the
  start: it lands within a few % of the 2DOF optimum, which then takes 2-3 iterations;
* after the first Jacobian by differences, Broyden's rank-one update along each step: one
  threshold per row per iteration instead of three; the covariance still comes from
  differences at the optimum;
* a threshold belongs to (design, pulse, b, mu), so rows of one design under conditions whose
  mu coincide share it;
* the fit stops when a full Gauss-Newton step promises less than the noise of the cost
  (thresholds known to 0.002 g), where scipy's relative tolerances alone would chase that
  noise with ever smaller trust-region steps.

Dropped: warm-starting each threshold search from the nearest one already found, moved along
the Jacobian (6.6 simulations a search against 6.3 from the 1DOF start), and the full-secant
search (252 simulations against 266 for the fit).

Uncertainties: 95 % intervals from the Gauss-Newton covariance at the optimum,
(J^T J)^-1 with J the sigma-scaled Jacobian, times the residual variance chi^2 / (n - p) when
no sigma_g is given. That is the linearised (Wald) interval; the thresholds are close to
linear in b and mu over the intervals that matter here (tests/test_calibrate.py checks the
coverage on model data with 1 g noise).

Identifiability: a single design cannot separate b from mu (both move its threshold, and
one number per condition cannot give two unknowns), and neither can designs whose
thresholds respond to b and mu in the same ratio. Either shows as a rank-deficient J
(condition number above 1e6); ``calibrate`` then refuses with one line saying so, unless the
bias is fixed (``bias=``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import DesignError, InputError, IntegrationError
from ..model.design import SensorDesign
from ..model.dynamics.simulate import CRITERIA
from ..model.pulses import Pulse, half_sine, pulse_from_text
from ..model.threshold import latch_threshold
from ..units import check_number, one_line, read_csv_lines, show

__all__ = ["Measurement", "Calibration", "CalibrationError", "read_measurements", "calibrate", "COLUMNS"]

#: the CSV columns: required, then optional
COLUMNS = ("design", "condition", "threshold_g")
OPTIONAL_COLUMNS = ("pulse", "sigma_g")
#: most rows a calibration file may hold (each costs several threshold searches)
MAX_MEASUREMENTS = 1000

_BIAS_STEP = 0.02e-6  # m, forward-difference step of the bias
_MU_STEP = 0.01  # forward-difference step of a friction coefficient
_XTOL_G = 0.002  # threshold precision (g) inside the fit
_MAX_G = 1000.0  # the fit's search ceiling (g): latch_threshold's default
#: the fit's stop, besides the noise rule of ``settled`` (in calibrate): scipy's relative change
#: of x or of the cost, as tight as before; the 95 % intervals are 100-1000x wider than either
_FIT_XTOL = 1e-6
_FIT_FTOL = 1e-8
_MU_BOUNDS = (0.0, 2.0)
_MIN_LINE = 0.5e-6  # m: the narrowest as-built line the fit may assume
_RANK_LIMIT = 1e6  # condition number of J above which b and mu are not separable
_Z95 = 1.959963984540054  # two-sided 95 % normal quantile


class CalibrationError(InputError):
    """The data cannot give the fit (too few measurements, not identifiable): one line."""


@dataclass(frozen=True)
class Measurement:
    """One measured threshold (g) of a drawn design under a condition, with its pulse."""

    design_name: str
    design: SensorDesign
    condition: str
    threshold_g: float
    pulse: Pulse = field(default_factory=half_sine)
    sigma_g: float | None = None  # standard deviation of threshold_g (g); None: unknown
    line: int = 0  # line of the CSV file it came from (0: built in Python)


@dataclass(frozen=True)
class Calibration:
    """The fitted etch bias (m) and friction coefficients, with 95 % intervals and residuals."""

    etch_bias: float
    etch_bias_ci: tuple[float, float]
    mu: dict[str, float]
    mu_ci: dict[str, tuple[float, float]]
    fitted_g: tuple[float, ...]
    measured_g: tuple[float, ...]
    conditions: tuple[str, ...]  # of each measurement
    designs: tuple[str, ...]
    chi2: float
    dof: int
    criterion: str
    bias_fixed: bool
    thresholds_computed: int
    simulations: int = 0  # of every threshold search of the fit
    sigma_known: bool = False  # every measurement gave its sigma_g

    @property
    def residuals_g(self) -> tuple[float, ...]:
        return tuple(f - m for f, m in zip(self.fitted_g, self.measured_g, strict=True))

    @property
    def fit_quality(self) -> str:
        """What chi^2 says, in a sentence: with every sigma_g given, how likely a fit this poor is
        if the model and the sigmas are right (the chi^2 distribution's tail); without them, the
        residuals set the scatter, so chi^2 is only their sum of squares (g^2)."""
        rms = math.sqrt(sum(r * r for r in self.residuals_g) / len(self.residuals_g))
        if self.dof <= 0:
            return (f"{len(self.measured_g)} thresholds for as many unknowns: the fit passes through every "
                    "measurement and cannot test the model; the intervals are not defined without spare data")
        if not self.sigma_known:
            return (f"no sigma_g given: chi2 {self.chi2:.4g} is the sum of squared residuals in g^2 (rms "
                    f"{rms:.3g} g over {self.dof} spare degree(s) of freedom); the intervals take that scatter "
                    "as the measurements' own, so they widen with a poor fit; give sigma_g to test the model")
        from scipy.stats import chi2 as chi2_dist

        p = float(chi2_dist.sf(self.chi2, self.dof))
        if p >= 0.05:
            return (f"chi2 {self.chi2:.4g} on {self.dof} degree(s) of freedom (p = {p:.2g}): the residuals "
                    "are as large as the given sigma_g make likely; the model fits these data")
        return (f"chi2 {self.chi2:.4g} on {self.dof} degree(s) of freedom: if the model and the given sigma_g were "
                f"right, a fit this poor would happen with probability {p:.2g}; either the sigma_g are too "
                f"small (the residuals' rms is {rms:.3g} g) or one etch bias and one mu per condition cannot "
                "reproduce these thresholds (a model error: damping, the pulse, the criterion)")

    def to_dict(self) -> dict:
        return {"etch_bias": self.etch_bias, "etch_bias_ci": list(self.etch_bias_ci), "mu": dict(self.mu),
                "mu_ci": {c: list(v) for c, v in self.mu_ci.items()}, "criterion": self.criterion,
                "bias_fixed": self.bias_fixed, "chi2": self.chi2, "dof": self.dof,
                "measurements": [{"design": d, "condition": c, "measured_g": m, "fitted_g": f, "residual_g": f - m}
                                 for d, c, m, f in zip(self.designs, self.conditions, self.measured_g, self.fitted_g,
                                                       strict=True)],
                "thresholds_computed": self.thresholds_computed, "simulations": self.simulations,
                "fit_quality": self.fit_quality}


def _design(text: str, where: str, base: Path) -> SensorDesign:
    try:
        if text.endswith(".toml"):
            path = Path(text) if Path(text).is_absolute() else base / text
            return SensorDesign.from_toml(path)
        return SensorDesign.named(text)
    except DesignError as exc:
        raise InputError(f"{where}: {exc}") from None


def read_measurements(path: str | Path) -> list[Measurement]:
    """Measurements from a CSV file with columns design, condition, threshold_g [, pulse, sigma_g].

    ``design`` is a named design or a design TOML file (relative to the CSV); ``pulse`` is in
    the form ``--pulse`` takes (default: the thesis' 5.9 ms half-sine). Raises InputError
    naming the file, the line and the column of the first bad value.
    """
    path = Path(path)
    where = one_line(str(path))
    numbered = read_csv_lines(path, what="measurement file")
    if not numbered:
        raise InputError(f"{where}: empty; expected a header with columns {', '.join(COLUMNS)}")
    header_line, header = numbered[0]
    names = [h.strip() for h in header]
    missing = [c for c in COLUMNS if c not in names]
    if missing:
        raise InputError(f"{where}: line {header_line}: missing column(s) {', '.join(missing)} "
                         f"(the header must name {', '.join(COLUMNS)}, optionally {', '.join(OPTIONAL_COLUMNS)})")
    unknown = [n for n in names if n not in COLUMNS + OPTIONAL_COLUMNS]
    if unknown or len(set(names)) != len(names):
        bad = unknown or [n for n in names if names.count(n) > 1]
        raise InputError(f"{where}: line {header_line}: column {show(bad[0])} is "
                         f"{'unknown' if unknown else 'named twice'}; columns: {', '.join(COLUMNS + OPTIONAL_COLUMNS)}")
    body = numbered[1:]
    if not body:
        raise InputError(f"{where}: no measurements below the header")
    if len(body) > MAX_MEASUREMENTS:
        raise InputError(f"{where}: {len(body)} measurements; at most {MAX_MEASUREMENTS}")
    out = []
    for line, row in body:
        if len(row) != len(names):
            raise InputError(f"{where}: line {line}: {len(row)} values for {len(names)} columns")
        cell = dict(zip(names, (c.strip() for c in row), strict=True))
        at = f"{where}: line {line}"
        design = _design(cell["design"], f"{at}, column design", path.parent)
        condition = cell["condition"]
        if not condition or not condition.isprintable():
            raise InputError(f"{at}, column condition: {show(condition)} must name the condition (cycle, wafer, ...)")
        threshold = check_number("threshold_g", _as_number(cell["threshold_g"]), lo=0.0, lo_open=True, hi=1e6,
                                 where=f"{at}, column threshold_g")
        pulse = half_sine()
        if cell.get("pulse"):
            pulse = pulse_from_text(cell["pulse"], name=f"{at}, column pulse", base=path.parent)
        sigma = None
        if cell.get("sigma_g"):
            sigma = check_number("sigma_g", _as_number(cell["sigma_g"]), lo=0.0, lo_open=True, hi=1e6,
                                 where=f"{at}, column sigma_g")
        out.append(Measurement(cell["design"], design, condition, threshold, pulse, sigma, line))
    sigmas = {m.sigma_g is None for m in out}
    if len(sigmas) > 1:
        raise InputError(f"{where}: column sigma_g is filled on some lines only: give it on every line or none")
    return out


def _as_number(text: str):
    try:
        return float(text)
    except ValueError:
        return text  # check_number names it as not a number


def _width_limit(measurements: list[Measurement]) -> float:
    """Largest bias (m) that leaves every design's narrowest line at least _MIN_LINE wide."""
    return min(min(m.design.Wf, m.design.wl) for m in measurements) - _MIN_LINE


def calibrate(measurements: list[Measurement], *, criterion: str = "full", bias: float | None = None,
              start_bias: float = 1e-6, start_mu: float = 0.6,
              progress: Callable[[str], None] | None = None) -> Calibration:
    """Least-squares etch bias (m) and friction per condition from measured thresholds.

    ``bias`` fixes the etch bias (m) and fits the friction only. ``progress`` receives one
    line per model evaluation of the fit.
    """
    from scipy.optimize import least_squares

    if criterion not in CRITERIA:
        raise ValueError(f"unknown criterion {criterion!r}; choose one of {', '.join(CRITERIA)}")
    if not measurements:
        raise CalibrationError("no measurements to calibrate against")
    high = next((m for m in measurements if m.threshold_g >= _MAX_G), None)
    if high is not None:  # the model's searches stop there: such a threshold cannot be fitted
        where = f"line {high.line}: " if high.line else ""
        raise CalibrationError(f"{where}threshold_g = {high.threshold_g:g} g ({high.design_name}, {high.condition}) is "
                               f"at or above the fit's search ceiling of {_MAX_G:g} g")
    conditions = sorted({m.condition for m in measurements})
    limit = _width_limit(measurements)
    if bias is not None:
        bias = check_number("bias", bias, lo=0.0, error=CalibrationError)
        if bias > limit:
            narrowest = limit + _MIN_LINE
            raise CalibrationError(f"bias = {bias * 1e6:g} um leaves less than {_MIN_LINE * 1e6:g} um of the "
                                   f"narrowest drawn line ({narrowest * 1e6:g} um); the bias must be below "
                                   f"{limit * 1e6:g} um")
    if bias is None and len({(m.design, m.pulse) for m in measurements}) == 1:
        # every condition gives one threshold of one sensor: b and its mu trade off exactly
        raise CalibrationError(
            "etch bias and friction are not separately identifiable from these measurements (all from one design, "
            f"{measurements[0].design_name}, under one pulse); measure a second design or pulse, or fix the bias")
    n, p = len(measurements), len(conditions) + (bias is None)
    if n < p:
        raise CalibrationError(f"{n} measurement(s) for {p} unknowns (the etch bias and one friction coefficient per "
                               f"condition: {', '.join(conditions)}); add measurements or fix the bias")
    index = {c: i for i, c in enumerate(conditions)}
    sigma = np.array([m.sigma_g if m.sigma_g is not None else 1.0 for m in measurements])
    measured = np.array([m.threshold_g for m in measurements])
    # a threshold belongs to (design, pulse, b, mu), not to a row: rows of one design and pulse
    # under conditions whose mu coincide (the start, and the differences) share it
    sensors = {key: k for k, key in enumerate(dict.fromkeys((m.design, m.pulse) for m in measurements))}
    row_sensor = [sensors[(m.design, m.pulse)] for m in measurements]
    counts = {"simulations": 0, "thresholds": 0}

    def unpack(x):
        b = bias if bias is not None else x[0] * 1e-6
        mus = x[1:] if bias is None else x
        return b, mus

    def model_fit(model: str, rule: str, x0: np.ndarray, report: Callable[[str], None] | None):
        """least_squares of the thresholds of ``model`` under ``rule`` from ``x0``: (fit, the
        Jacobian by differences at its optimum, the thresholds there)."""
        cache: dict[tuple[int, float, float], float] = {}

        def threshold(i: int, b: float, mu: float) -> float:
            key = (row_sensor[i], b, mu)
            if key not in cache:
                m = measurements[i]
                try:
                    built = m.design.replace(etch_bias=float(b))
                except DesignError as exc:
                    raise CalibrationError(f"etch bias {b * 1e6:.4g} um is impossible for {m.design_name}: "
                                           f"{exc}") from None
                r = latch_threshold(built, mu, pulse=m.pulse, model=model, criterion=rule, xtol_g=_XTOL_G,
                                    max_g=_MAX_G)
                if model == "2dof":
                    counts["simulations"] += r.simulations
                    counts["thresholds"] += 1
                # a design that stops latching is far from any measurement: its max_g stands in
                cache[key] = r.threshold_g if r.latches else _MAX_G
            return cache[key]

        def residuals(x, quiet=False):
            b, mus = unpack(x)
            t = np.array([threshold(i, b, float(mus[index[m.condition]])) for i, m in enumerate(measurements)])
            if report is not None and not quiet:
                report(f"bias {b * 1e6:.4f} um, mu " + ", ".join(f"{c} {float(v):.4f}" for c, v in
                                                                 zip(conditions, mus, strict=True))
                       + f": rms residual {float(np.sqrt(np.mean((t - measured) ** 2))):.3f} g "
                       f"({counts['thresholds']} thresholds)")
            return (t - measured) / sigma

        def differences(x):
            """The Jacobian by forward differences: two thresholds per row (fewer where shared)."""
            b, mus = unpack(x)
            jac = np.zeros((n, p))
            for i, m in enumerate(measurements):
                c = index[m.condition]
                mu = float(mus[c])
                t0 = threshold(i, b, mu)
                # forward differences, stepping back at an upper bound
                dmu = _MU_STEP if mu + _MU_STEP <= _MU_BOUNDS[1] else -_MU_STEP
                jac[i, c + (bias is None)] = (threshold(i, b, mu + dmu) - t0) / dmu / sigma[i]
                if bias is None:
                    db = _BIAS_STEP if b + _BIAS_STEP <= limit else -_BIAS_STEP
                    jac[i, 0] = (threshold(i, b + db, mu) - t0) / (db * 1e6) / sigma[i]
            return jac

        last: dict = {}

        def jacobian(x):
            """Differences at the start, then Broyden's rank-one update along each step (the
            thresholds are close to linear in b and mu, so the secant along the step is what
            changed): one threshold per row per iteration instead of three."""
            r = residuals(x, quiet=True)
            if not last:
                jac = differences(x)
            else:
                dx, dr = x - last["x"], r - last["r"]
                step = float(dx @ dx)
                jac = last["jac"] + np.outer(dr - last["jac"] @ dx, dx) / step if step > 0 else last["jac"]
            last.update(x=np.array(x, dtype=float), r=r, jac=jac)
            return jac

        def settled(intermediate_result) -> None:
            """Stop when a full Gauss-Newton step promises less than the noise of the cost: the
            thresholds are known to _XTOL_G, so a smaller improvement is not one (scipy's
            relative ftol and xtol would chase that noise with ever smaller steps)."""
            f, jac = intermediate_result.fun, last.get("jac")
            if jac is None:
                return
            gain = jac @ np.linalg.lstsq(jac, f, rcond=None)[0]
            promised = 0.5 * float(gain @ gain)
            noise = float(np.sum(np.abs(f) * _XTOL_G / sigma) + 0.5 * np.sum((_XTOL_G / sigma) ** 2))
            if promised < noise:
                raise StopIteration

        fit = least_squares(residuals, x0, jac=jacobian, bounds=(lo, hi), x_scale="jac", xtol=_FIT_XTOL,
                            ftol=_FIT_FTOL, callback=settled)
        b, mus = unpack(fit.x)
        t_fit = tuple(threshold(i, b, float(mus[index[m.condition]])) for i, m in enumerate(measurements))
        return fit, differences(fit.x), t_fit

    x0 = np.array(([] if bias is not None else [min(start_bias, 0.5 * limit) * 1e6]) + [start_mu] * len(conditions))
    lo = ([] if bias is not None else [0.0]) + [_MU_BOUNDS[0]] * len(conditions)
    hi = ([] if bias is not None else [limit * 1e6]) + [_MU_BOUNDS[1]] * len(conditions)
    # the same fit on the single-factor 1DOF model first (A.2.2, ~1 ms a threshold): it lands
    # within a few % of the 2DOF optimum, which then needs 2-3 iterations instead of ~8
    try:
        x0 = model_fit("1dof-single", "first-stop", x0, None)[0].x
    except (CalibrationError, IntegrationError, ValueError):  # a self-locking latch: the plain start
        pass
    fit, jac, t_fit = model_fit("2dof", criterion, x0, progress)
    singular = np.linalg.svd(jac, compute_uv=False)
    if singular[-1] <= 0 or singular[0] / singular[-1] > _RANK_LIMIT:
        designs = sorted({m.design_name for m in measurements})
        raise CalibrationError(
            "etch bias and friction are not separately identifiable from these measurements "
            f"({'all from one design, ' + designs[0] if len(designs) == 1 else 'designs ' + ', '.join(designs)}, "
            "whose thresholds move alike with both); measure a second, different design or fix the bias")
    chi2 = float(np.sum(fit.fun**2))
    dof = n - p
    known = all(m.sigma_g is not None for m in measurements)
    scale = 1.0 if known else (chi2 / dof if dof > 0 else math.nan)
    cov = np.linalg.inv(jac.T @ jac) * scale
    half = _Z95 * np.sqrt(np.diag(cov))
    b, mus = unpack(fit.x)
    if bias is None:
        b_ci = (b - half[0] * 1e-6, b + half[0] * 1e-6)
        mu_half = half[1:]
    else:
        b_ci, mu_half = (b, b), half
    return Calibration(
        etch_bias=float(b), etch_bias_ci=(float(b_ci[0]), float(b_ci[1])),
        mu={c: float(mus[k]) for c, k in index.items()},
        mu_ci={c: (float(mus[k] - mu_half[k]), float(mus[k] + mu_half[k])) for c, k in index.items()},
        fitted_g=t_fit, measured_g=tuple(float(v) for v in measured),
        conditions=tuple(m.condition for m in measurements), designs=tuple(m.design_name for m in measurements),
        chi2=chi2, dof=dof, criterion=criterion, bias_fixed=bias is not None,
        thresholds_computed=counts["thresholds"], simulations=counts["simulations"], sigma_known=known,
    )

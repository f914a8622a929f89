"""Section 5.1 shock-test fit (issue 14): every number of docs/calibration-5.1.md.

    python docs/fit_section_5_1.py

Fits friction per condition to the measured averages of docs/data/section-5.1-thresholds.csv
with latchopt.fab.calibrate under both latch criteria, tries the joint bias + friction fit,
and evaluates the thresholds at the thesis' fitted friction. Prints markdown tables.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from scipy.optimize import brentq  # noqa: E402

from latchopt import SensorDesign, half_sine, latch_threshold  # noqa: E402
from latchopt.errors import IntegrationError  # noqa: E402
from latchopt.fab.calibrate import CalibrationError, Measurement, calibrate, read_measurements  # noqa: E402

DATA = Path(__file__).with_name("data") / "section-5.1-thresholds.csv"
CRITERIA = ("first-stop", "full")
BIAS = 1e-6  # Section 5.1: springs and latches "about 1 um narrower than the designed values"
D1_PULSE, D2_PULSE = half_sine(8.24e-3), half_sine(5.9e-3)  # A.2.5 comments / A.2.5 and Fig 4.13
# Section 5.1 / Fig 5.1: mu of the Fig 3.6 devices (the thesis gives none for the negative cycles)
THESIS_MU = {"fig3.6 cycle 1 positive": 0.76, "fig3.6 cycle 10 positive": 0.55, "fig3.6 cycle 1 negative": None}


def table(header, rows):
    print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
    for r in rows:
        print("| " + " | ".join(str(c) for c in r) + " |")
    print()


def drop(mu):
    """Relative change of mu from the first to the tenth positive cycle."""
    return mu["fig3.6 cycle 10 positive"] / mu["fig3.6 cycle 1 positive"] - 1


def table_5_1():
    """Table 5.1's calculated parameters against the named designs with etch_bias = 1 um."""
    printed = {"design1": ("0.529 N/m", "342 ug"), "design2": ("(not printed)", "265 ug")}
    rows = []
    for name in ("design1", "design2"):
        for label, d in (("E 160 GPa (latchopt)", SensorDesign.named(name)),
                         ("E 169 GPa (Table 5.1)", SensorDesign.named(name).replace(youngs_modulus=169e9))):
            lp = d.replace(etch_bias=BIAS).lumped()
            rows.append((f"{name}, {label}", f"{printed[name][0]} / {lp.k:.3f} N/m", f"{printed[name][1]} / "
                         f"{lp.M * 1e9:.1f} ug", f"2.98 N/m / {lp.kl:.3f} N/m", f"97 ng / {lp.m * 1e12:.1f} ng"))
    table(("design, bias 1 um", "k: Table 5.1 / latchopt", "M", "kL", "m"), rows)


def table_5_1_as_printed() -> SensorDesign:
    """Design 1 with every printed Table 5.1 value: E 169 GPa, wL 7 um, Wf giving k = 0.529 N/m."""
    d = SensorDesign.named("design1").replace(youngs_modulus=169e9, wl=7e-6)
    wf = (0.529 * d.n_series * d.Lf**3 / (d.n_parallel * d.youngs_modulus * d.t)) ** (1 / 3)
    return d.replace(Wf=wf)


def mu_fits(measurements):
    """(a) mu per condition at the fixed 1 um bias, both criteria, against the thesis' mu."""
    fits = {c: calibrate(measurements, criterion=c, bias=BIAS) for c in CRITERIA}
    rows = []
    for cond, mu_thesis in THESIS_MU.items():
        m = next(m for m in measurements if m.condition == cond)
        ours = [fits[c].mu[cond] for c in CRITERIA]
        rows.append((cond, f"{m.threshold_g:g} g", "--" if mu_thesis is None else f"{mu_thesis:.2f}",
                     *(f"{v:.4f}" + ("" if mu_thesis is None else f" ({v - mu_thesis:+.3f})") for v in ours)))
    table(("condition", "measured", "thesis mu", "mu first-stop (diff)", "mu full (diff)"), rows)
    for c in CRITERIA:
        f = fits[c]
        print(f"{c}: chi2 {f.chi2:.2g} on {f.dof} dof, residuals " +
              ", ".join(f"{r:+.4f} g" for r in f.residuals_g) + ", 95 % intervals " +
              ", ".join(f"[{lo:.3g}, {hi:.3g}]" for lo, hi in f.mu_ci.values()) + "\n")


def joint_fit(measurements):
    """(b) bias + mu: calibrate's answer, and the bias-mu trade-off on the first cycle."""
    for c in CRITERIA:
        try:
            f = calibrate(measurements, criterion=c)
            print(f"{c}: bias {f.etch_bias * 1e6:.3f} um, mu {f.mu}\n")
        except CalibrationError as exc:
            print(f"{c}: CalibrationError: {exc}\n")
    first = [m for m in measurements if m.condition == "fig3.6 cycle 1 positive"]
    rows = []
    for b in (0.0, 0.5e-6, 1.0e-6, 1.5e-6, 2.0e-6):
        cells = []
        for c in CRITERIA:
            try:
                cells.append(f"{calibrate(first, criterion=c, bias=b).mu['fig3.6 cycle 1 positive']:.4f}")
            except IntegrationError as exc:  # mu >= ~1 in a trial step: see the section's findings
                cells.append(f"IntegrationError: {str(exc)[:60]}...")
        rows.append((f"{b * 1e6:g} um", *cells))
    table(("fixed bias", "mu first-stop (49.1 g)", "mu full (49.1 g)"), rows)
    d = SensorDesign.named("design1").replace(etch_bias=2e-6)
    print("bias 2 um: T(mu 0.9) " + ", ".join(
        f"{c} {latch_threshold(d, 0.9, pulse=D1_PULSE, criterion=c).threshold_g:.2f} g" for c in CRITERIA) + "\n")
    d1 = SensorDesign.named("design1")
    for c in CRITERIA:  # the bias at which the thesis' mu 0.76 gives the measured 49.1 g
        b = brentq(lambda b, c=c: latch_threshold(d1.replace(etch_bias=b * 1e-6), 0.76, pulse=D1_PULSE,
                                                  criterion=c).threshold_g - 49.1, 1.0, 1.5, xtol=1e-3)
        mu = calibrate(measurements, criterion=c, bias=b * 1e-6).mu
        print(f"{c}: mu 0.76 gives 49.1 g at bias {b:.3f} um; there the fit gives mu "
              + " / ".join(f"{mu[k]:.3f}" for k in THESIS_MU) + f" (cycle 1 / 10 / negative 1), drop {drop(mu):+.0%}\n")


def thresholds_at_thesis_mu():
    """(c) thresholds at the thesis' fitted mu, bias 1 um, against the measured averages."""
    d1, d2 = (SensorDesign.named(n).replace(etch_bias=BIAS) for n in ("design1", "design2"))
    cases = [("Fig 3.6 cycle 1 (wafer 2 in 5.1)", d1, D1_PULSE, 0.76, "49.1 g"),
             ("Fig 3.6 cycle 10", d1, D1_PULSE, 0.55, "40.2 g"),
             ("Fig 3.7 cycle 1 (wafer 1 in 5.1)", d1, D1_PULSE, 0.77, "not in text (axis 40-70 g)"),
             ("Fig 3.7 cycle 10", d1, D1_PULSE, 0.58, "not in text"),
             ("Fig 3.7 cycle 50", d1, D1_PULSE, 0.65, "not in text"),
             ("Fig 3.8 cycle 1 (Design 2)", d2, D2_PULSE, 0.76, "not in text (axis 60-140 g)"),
             ("Fig 3.8 cycle 7 (Design 2)", d2, D2_PULSE, 0.72, "not in text")]
    rows = []
    for label, d, pulse, mu, measured in cases:
        cells = []
        for c in CRITERIA:
            t = latch_threshold(d, mu, pulse=pulse, criterion=c).threshold_g
            cells.append(f"{t:.2f}" + (f" ({t - float(measured[:-2]):+.2f})" if measured.endswith(" g") else ""))
        rows.append((label, f"{mu:.2f}", f"{pulse.duration * 1e3:g} ms", measured, *cells))
    table(("data (Section 5.1 label)", "thesis mu", "pulse", "measured", "T first-stop, g (diff)", "T full, g (diff)"),
          rows)


def variants(measurements):
    """The Fig 3.6 mu under Table 5.1's values and other pulses instead of the named design at 8.24 ms."""
    d1 = SensorDesign.named("design1")
    cases = [("named design1, bias 1 um, 8.24 ms (the fit above)", d1, BIAS, D1_PULSE),
             ("named, bias 1 um, 8 ms (Fig 4.13's Design 1 pulse)", d1, BIAS, half_sine(8e-3)),
             ("named, bias 1 um, 5.9 ms (calibrate's default pulse)", d1, BIAS, half_sine(5.9e-3)),
             ("E 169 GPa (Table 5.1), bias 1 um, 8.24 ms", d1.replace(youngs_modulus=169e9), BIAS, D1_PULSE),
             ("Table 5.1 as printed (k 0.529, kL 2.98 N/m), 8.24 ms", table_5_1_as_printed(), 0.0, D1_PULSE),
             ("Table 5.1 as printed, 5.9 ms", table_5_1_as_printed(), 0.0, half_sine(5.9e-3))]
    rows = []
    for label, d, b, pulse in cases:
        ms = [Measurement(m.design_name, d, m.condition, m.threshold_g, pulse) for m in measurements]
        mus = [calibrate(ms, criterion=c, bias=b).mu for c in CRITERIA]
        rows.append((label, *(" / ".join(f"{mu[k]:.3f}" for k in THESIS_MU) for mu in mus),
                     " / ".join(f"{drop(mu):+.0%}" for mu in mus)))
    print(f"Table 5.1 as printed: Wf {table_5_1_as_printed().Wf * 1e6:.3f} um, "
          f"M {table_5_1_as_printed().lumped().M * 1e9:.1f} ug\n")
    table(("model (bias fixed)", "mu first-stop: cycle 1 / 10 / negative 1", "mu full: cycle 1 / 10 / negative 1",
           "mu drop cycle 1 -> 10, first-stop / full"), rows)
    print(f"thesis: 0.76 / 0.55 / --, drop {drop(THESIS_MU):+.0%}\n")


def main():
    start = time.perf_counter()
    measurements = read_measurements(DATA)
    print("### Table 5.1 vs named designs\n")
    table_5_1()
    print("### (a) mu at bias 1 um\n")
    mu_fits(measurements)
    print("### (b) joint bias + mu\n")
    joint_fit(measurements)
    print("### (c) thresholds at the thesis' mu\n")
    thresholds_at_thesis_mu()
    print("### Variants of the bias-1-um mu fit\n")
    variants(measurements)
    print(f"runtime {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()

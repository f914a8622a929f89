"""Does the latch survive? (latchopt.model.survival): closed forms, limits, specs, CLI."""

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from latchopt import SensorDesign, half_sine
from latchopt.actuators.reset import reset_requirement
from latchopt.model.pulses import G
from latchopt.model.survival import FIXED_FREE, FIXED_PINNED, _column_stress, latch_survival

D2 = SensorDesign.named("design2")
T44 = SensorDesign.named("table4.4")


@pytest.mark.core
def test_the_euler_load_is_eq_4_30s_section_and_the_fixed_pinned_factor_solves_tan_kl_eq_kl():
    s = latch_survival(T44)
    lp = T44.lumped()
    assert s.euler_load == pytest.approx(math.pi**2 * lp.kl * T44.ll / 12, rel=1e-12)  # kl = 3 E I / ll^3
    assert s.euler_load * s.effective_length_factor**2 == pytest.approx(math.pi**2 * lp.kl * T44.ll / 3)
    # fixed-pinned: the smallest root of tan(kL) = kL gives K = pi / (kL)
    kl_root = brentq(lambda z: math.tan(z) - z, 4.4, 4.6)
    assert FIXED_PINNED == pytest.approx(math.pi / kl_root, abs=5e-4)
    pinned = latch_survival(T44, effective_length_factor=FIXED_PINNED)
    assert pinned.euler_load / s.euler_load == pytest.approx((FIXED_FREE / FIXED_PINNED) ** 2)


@pytest.mark.core
def test_the_static_loads_are_the_latched_rest_and_a_quasi_static_reverse_shock():
    s = latch_survival(D2, reverse_shock_g=100.0)
    assert s.preload == pytest.approx(reset_requirement(D2).preload, rel=1e-12)  # A.2.5 shock_final at rest
    assert s.reverse_load - s.preload == pytest.approx(D2.lumped().M * 100 * G / 2, rel=1e-12)
    assert math.isnan(s.landing_load) and math.isnan(s.bending_stress)  # no shock simulated


@pytest.mark.core
def test_the_secant_formula_has_its_limits():
    area, c, inertia, p_cr = 1e-10, 2e-6, 1e-21, 1e-3
    assert _column_stress(1e-4, p_cr, area, 0.0, c, inertia) == pytest.approx(1e-4 / area)  # no eccentricity
    small = _column_stress(1e-9, p_cr, area, 30e-6, c, inertia)
    assert small == pytest.approx(1e-9 / area + 1e-9 * 30e-6 * c / inertia, rel=1e-5)  # sec -> 1
    loads = np.linspace(1e-6, 0.999 * p_cr, 50)
    stresses = [_column_stress(p, p_cr, area, 30e-6, c, inertia) for p in loads]
    assert all(b > a for a, b in zip(stresses, stresses[1:], strict=False))
    assert _column_stress(p_cr, p_cr, area, 30e-6, c, inertia) == math.inf


def test_the_landing_is_the_mass_on_both_latches_and_the_bend_clears_the_catch():
    s = latch_survival(D2, shock_g=120.0, pulse=half_sine(5.9e-3))
    lp = D2.lumped()
    # the mass must push the tip out by the overlap r - di to pass; the root stress of that bend
    assert s.max_deflection >= (lp.r - lp.di) * (1 - 1e-4)  # sampled at step ends
    assert s.bending_stress == pytest.approx(3 * D2.youngs_modulus * D2.wl / 2 * s.max_deflection / D2.ll**2)
    # the landing peak lies between the static preload and the lossless bound of the fastest landing
    from latchopt import simulate

    r = simulate(D2, 120.0, 0.3, pulse=half_sine(5.9e-3), trajectory=True)
    post = r.trajectory[r.trajectory.phase == "post-latch"]
    omega = math.sqrt((lp.k + 2 * lp.kaxial) / lp.M)
    delta = lp.k * lp.ybar / (lp.k + 2 * lp.kaxial)
    v = float(post.v.abs().max())
    bound = lp.kaxial * (delta + math.hypot(delta, v / omega))
    assert s.preload < s.landing_load <= bound * (1 + 1e-6)
    assert s.landing_load > 0.5 * bound  # the landing is the dominant transient, not a graze


@pytest.mark.core
def test_a_thinner_longer_latch_loses_margin_and_the_safety_factor_scales_it():
    thick, thin = latch_survival(D2), latch_survival(D2.replace(wl=4e-6, ll=600e-6))
    assert thin.euler_load < thick.euler_load and thin.buckling_margin < thick.buckling_margin
    one, two = (latch_survival(D2, safety_factor=f) for f in (1.0, 2.0))
    assert (one.buckling_margin + 1) == pytest.approx(2 * (two.buckling_margin + 1))


def test_the_thesis_devices_survive_and_the_table_4_4_latch_does_not_with_a_free_tip():
    for name in ("design1", "design2"):
        assert latch_survival(SensorDesign.named(name), shock_g=100.0, reverse_shock_g=50.0).survives, name
    free = latch_survival(T44)
    assert not free.survives and free.limited_by == "buckling"
    assert free.preload / free.euler_load == pytest.approx(reset_requirement(T44).latch_buckling_ratio, rel=1e-9)
    assert latch_survival(T44, effective_length_factor=FIXED_PINNED).survives  # held by a stuck catch, at rest


@pytest.mark.core
@pytest.mark.parametrize("bad", [dict(mu=-1), dict(reverse_shock_g=-1), dict(effective_length_factor=0),
                                 dict(safety_factor=0.5), dict(fracture_stress=0), dict(shock_g=0),
                                 dict(shock_g=math.nan), dict(reverse_shock_g="x")])
def test_bad_survival_arguments_are_refused(bad):
    with pytest.raises(ValueError):
        latch_survival(D2, **bad)


# ---- specs -----------------------------------------------------------------------------------
def _problem(tmp_path, extra: str):
    from latchopt.optimize.specs import load_problem

    text = ('name = "toy"\nobjectives = ["friction_sensitivity"]\n[variables]\nwl = ["3um", "8um"]\n'
            '[fixed]\nbase = "design2"\n[friction]\nmu = [0.3, 0.6]\n[constraint]\ntarget_g = 100\nwindow_g = 30\n')
    path = tmp_path / "toy.toml"
    path.write_text(text + extra)
    return load_problem(path)


@pytest.mark.core
def test_no_survival_table_leaves_the_fingerprint_alone(tmp_path):
    plain = _problem(tmp_path, "")
    assert plain.survival == {} and "survival" not in plain.to_dict()
    on = _problem(tmp_path, "[survival]\n")
    assert on.survival["effective_length_factor"] == FIXED_FREE and on.to_dict()["survival"] == on.survival


@pytest.mark.core
@pytest.mark.parametrize("line, field", [
    ("reverse_shock_g = -5", "survival.reverse_shock_g"), ("safety_factor = 0.9", "survival.safety_factor"),
    ("fracture_stress = \"7 m\"", "survival.fracture_stress"), ("required = 1", "survival.required"),
    ("shock_factor = nan", "survival.shock_factor"), ("nonsense = 1", "nonsense"),
])
def test_bad_survival_keys_are_one_line(tmp_path, line, field):
    from latchopt.optimize.specs import SpecError

    with pytest.raises(SpecError, match=field) as exc:
        _problem(tmp_path, f"[survival]\n{line}\n")
    assert "\n" not in str(exc.value)


def test_a_required_survival_makes_a_failing_latch_infeasible(tmp_path):
    from latchopt.optimize.evaluation import constraint_vector, evaluate_design

    spec = _problem(tmp_path, '[survival]\nrequired = true\n')
    weak = evaluate_design(spec, (3e-6,))  # Table 4.4's 3 um latch on Design 2: a free tip buckles at rest
    assert weak["latch_survives"] is False and weak["latch_limited_by"] == "buckling"
    assert not weak["feasible"] and constraint_vector(spec, weak)[0] >= 1
    strong = evaluate_design(spec, (8e-6,))
    assert strong["latch_survives"] and strong["latch_buckling_margin"] > 0 and strong["feasible"]
    assert strong["latch_survival_shortfall"] == -min(strong["latch_buckling_margin"], strong["latch_stress_margin"])
    assert -1 < weak["latch_stress_margin"] < 0 and 0 < weak["latch_survival_shortfall"] < 1  # not saturated
    loose = _problem(tmp_path, '[survival]\n')  # recorded, not required
    assert evaluate_design(loose, (3e-6,))["feasible"] == (abs(weak["threshold_error_g"]) <= 30)


# ---- CLI -------------------------------------------------------------------------------------
def test_simulate_and_threshold_report_the_latch_checks():
    from conftest import cli

    r = cli("simulate", "--design", "table4.4", "--accel", "120", "--survival", "--reverse-shock", "100", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)["survival"]
    assert s["survives"] is False and s["limited_by"] == "buckling" and s["reverse_shock_g"] == 100
    t = cli("threshold", "--design", "design2", "--mu", "0.3", "--survival", "--effective-length-factor", "0.699")
    assert t.returncode == 0 and "latch survives" in t.stdout and "K 0.699" in t.stdout, t.stdout


@pytest.mark.parametrize("args, name", [
    (["--reverse-shock", "-1"], "--reverse-shock"), (["--reverse-shock", "5um"], "--reverse-shock"),
    (["--effective-length-factor", "0"], "--effective-length-factor"), (["--safety-factor", "0.2"], "--safety-factor"),
    (["--fracture-stress", "nan"], "--fracture-stress"),
])
def test_bad_survival_options_are_one_line(args, name):
    from conftest import cli

    r = cli("simulate", "--design", "design2", "--accel", "120", "--survival", *args)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and name in r.stderr, r.stderr


@pytest.mark.core
def test_the_shortfall_is_continuous_and_keeps_growing_through_the_euler_load():
    """The secant stress diverges at P_cr; the margins are in load terms and must not jump there."""
    loads = np.linspace(700.0, 780.0, 81)  # Design 2's reverse shocks around its Euler load at SF 1.5
    checks = [latch_survival(D2, reverse_shock_g=g) for g in loads]
    assert checks[0].buckling_margin > 0 > checks[-1].buckling_margin  # the range crosses buckling
    shortfall = np.array([s.shortfall for s in checks])
    assert np.all(np.diff(shortfall) > 0)  # grows with the load
    assert np.max(np.abs(np.diff(shortfall))) < 3 * np.median(np.abs(np.diff(shortfall)))  # no jump
    for s in checks:
        assert s.stress_margin <= s.buckling_margin  # the eccentric column breaks before it buckles
    ok = latch_survival(D2)
    assert ok.shortfall == -min(ok.buckling_margin, ok.stress_margin) < 0


@pytest.mark.core
def test_a_thin_device_layer_buckles_out_of_plane():
    thin = latch_survival(D2.replace(t=2e-6))  # wl 8 um in plane, t 2 um out of it
    assert thin.euler_load == pytest.approx(math.pi**2 * D2.youngs_modulus * 8e-6 * (2e-6) ** 3 / 12
                                            / (2 * D2.ll) ** 2, rel=1e-12)
    assert thin.buckling_margin < 0 < latch_survival(D2).buckling_margin



def _fd_buckling_load(E, inertia, length, tip="free", n=800):
    """The smallest P of E I w'''' + P w'' = 0 on a column fixed at x = 0, by finite differences
    (scipy.linalg eigensolvers on central-difference operators; independent of the closed form).

    free tip: the moment equation E I v'' + P v = 0 of v = w(L) - w, v'(0) = 0 and v(L) = 0
    (cell-centred nodes, so the Neumann end is a mirror); pinned tip: the fourth-order equation
    on the interior nodes with w_0 = w'_0 = 0 (ghost w_-1 = w_1) and w_n = w''_n = 0 (ghost
    w_n+1 = -w_n-1), a generalised eigenproblem.
    """
    from scipy.linalg import eig, eigh_tridiagonal

    if tip == "free":
        h = length / n  # cells centred at (i + 1/2) h: v'(0) = 0 mirrors cell 0, v(L) = 0 is a ghost -v
        diag = np.full(n, 2.0)
        diag[0], diag[-1] = 1.0, 3.0
        lam = eigh_tridiagonal(diag, np.full(n - 1, -1.0), select="i", select_range=(0, 0),
                               eigvals_only=True)[0] / h**2
        return float(E * inertia * lam)
    h = length / n
    m = n - 1  # unknowns w_1 .. w_n-1
    d4 = np.zeros((m, m))
    d2 = np.zeros((m, m))
    for r in range(m):
        i = r + 1
        for j, c in zip(range(i - 2, i + 3), (1.0, -4.0, 6.0, -4.0, 1.0), strict=True):
            if j == -1:
                j = 1  # the clamped end's ghost
            elif j == n + 1:
                j, c = n - 1, -c  # the pinned end's ghost
            if 1 <= j <= n - 1:
                d4[r, j - 1] += c
        for j, c in zip(range(i - 1, i + 2), (1.0, -2.0, 1.0), strict=True):
            if 1 <= j <= n - 1:
                d2[r, j - 1] += c
    vals = eig(E * inertia * d4 / h**4, -d2 / h**2, right=False).real
    return float(np.min(vals[vals > 0]))


@pytest.mark.parametrize("tip, k", [("free", FIXED_FREE), ("pinned", FIXED_PINNED)])
def test_the_euler_load_agrees_with_a_finite_difference_buckling_check(tip, k):
    s = latch_survival(T44, effective_length_factor=k)
    inertia = T44.t * T44.wl**3 / 12
    fd = _fd_buckling_load(T44.youngs_modulus, inertia, T44.ll, tip)
    assert fd == pytest.approx(s.euler_load, rel=1e-3)  # K = 0.699 is the root 0.6992 to 3 digits


# ---- material presets (issue 25: "the preset is an explicit spec key") ---------------------------
def _with_material(tmp_path, name: str):
    from latchopt.optimize.specs import load_problem

    _problem(tmp_path, "")  # writes toy.toml
    text = (tmp_path / "toy.toml").read_text().replace('base = "design2"', f'base = "design2"\nmaterial = "{name}"')
    (tmp_path / "m.toml").write_text(text)
    return load_problem(tmp_path / "m.toml")


@pytest.mark.core
def test_the_thesis_preset_is_the_default_and_the_physical_one_is_169_gpa(tmp_path):
    from latchopt.model.design import MATERIALS

    d2 = SensorDesign.named("design2")
    assert d2.with_material("thesis-optimisation") == d2  # a design naming no material means the thesis set
    si = d2.with_material("silicon-110")
    assert si.youngs_modulus == 169e9 and si.contact_modulus == 169e9
    assert set(MATERIALS) == {"thesis-optimisation", "silicon-110"}
    plain = _problem(tmp_path, "")
    for name, expect_same in (("thesis-optimisation", True), ("silicon-110", False)):
        spec = _with_material(tmp_path, name)
        assert (spec.to_dict()["base"] == plain.to_dict()["base"]) is expect_same, name
        assert spec.base_design().youngs_modulus == MATERIALS[name]["youngs_modulus"]


@pytest.mark.core
def test_an_unknown_material_is_one_line(tmp_path):
    from latchopt.optimize.specs import SpecError

    with pytest.raises(SpecError, match="fixed.material") as exc:
        _with_material(tmp_path, "steel")
    assert "\n" not in str(exc.value) and "steel" in str(exc.value)

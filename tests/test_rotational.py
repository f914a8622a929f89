"""The offset-beam rotational thermal actuator (thesis Section 4.8, Appendix A.2.1; docs/actuators-rotational.md)."""

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from latchopt.actuators.rotational import (
    A21_CURRENTS,
    VARIANTS,
    RotationalActuator,
    air_conductivity,
    current_for_power,
    rotation_curve,
    silicon_conductivity,
    silicon_expansion,
    silicon_resistivity,
    solve,
    thermal_cutoff,
    vacuum_closed_form,
)
from latchopt.errors import InputError, IntegrationError

FEW = settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])

#: Fig 3.36 trendlines, moment (N m) vs rotation (rad), L = 400 um: slope = -k_theta, intercept = blocked moment.
FIG_3_36 = {5e-6: (3.03e-6, 8.15e-8), 7e-6: (4.94e-6, 1.29e-7), 10e-6: (8.59e-6, 2.26e-7)}
#: Fig 3.37 trendlines, force (uN) vs displacement (um) at the yoke r2 = 485 um: slope (N/m), intercept (uN).
FIG_3_37 = {5e-6: (12.91, 168.1), 7e-6: (21.01, 266.7), 10e-6: (36.55, 466.7)}
#: Section 3.2.2: cutoff frequencies in air, L = 400 um (Hz).
CUTOFF = {5e-6: 350.0, 7e-6: 285.0, 10e-6: 270.0}


def one_line(exc: pytest.ExceptionInfo, *must: str) -> str:
    text = str(exc.value)
    assert "\n" not in text, text
    for m in must:
        assert m in text, (m, text)
    return text


# ---- A.2.1 transcribed line by line (no shared code with the model) --------------------------
def a21_transcription(L=600e-6, w=7e-6, h=20e-6, g=2e-6, offset=5e-6, curr=None):
    """therm_rot_iter2.m, statement by statement; MATLAB's 1-based loops kept as ranges."""
    if curr is None:
        curr = [k * 1e-3 for k in range(13)]  # curr=linspace(0,12e-3,13)
    p = (5.00e-3) / 100
    x = [2 * L * i / 99 for i in range(100)]  # x=linspace(0,2*L) -> 100 points
    A = w * h
    I = 1 / 12 * h * w**3  # noqa: E741 -- A.2.1's name
    E = 169e9
    S = 4 / w * (g + h / 50) + 1
    T_inf = 298
    k = 2 * E / L * (4 * I + A * offset**2)
    J = [c / A for c in curr]
    out = []
    for j in range(len(J)):
        N = len(x) // 2
        T = [T_inf] * N
        Told = [0.0] * N
        B = [[0.0] * N for _ in range(N)]
        for r in range(N):
            B[r][r] = 2.0
        for r in range(N - 1):
            B[r][r + 1] = -1.0
            B[r + 1][r] = -1.0
        B[N - 1][N - 2] = -2.0
        dx = max(x) / (len(x) - 1)
        it = 0
        while abs(max(T[i] - Told[i] for i in range(N))) > 1e-3:
            it += 1
            Told = list(T)
            ks = [math.exp(-1.28 * math.log(t) + 12.28) for t in T]
            ka = [-3.06e-8 * t**2 + 9.62e-5 * t + 1.05e-4 for t in T]
            rho = [p + 4.7e-8 * (t - T_inf) for t in T]
            C = [[B[r][c] * ks[r] / dx**2 + (S * ka[r] / g / h if r == c else 0.0) for c in range(N)]
                 for r in range(N)]
            D = [S * ka[r] * T_inf / g / h + J[j] ** 2 * rho[r] for r in range(N)]
            D[0] = D[0] + T_inf * ks[0] / dx**2
            T = list(np.linalg.solve(np.array(C), np.array(D)))  # T=C\D
        max_temp = max(T)
        delta = 0.0
        total_resistance = 0.0
        for s in range(1, N):
            avg_T = (T[s] + T[s - 1]) / 2
            alpha = (3.725 * (1 - math.exp(-5.88e-3 * (avg_T - 124))) + 5.548e-4 * avg_T) * 1e-6
            delta = delta + alpha * (x[s] - x[s - 1]) / 2 * ((T[s] - T_inf) + (T[s - 1] - T_inf))
            elem_resistance = (p + 4.7e-8 * (avg_T - T_inf)) * dx / A
            total_resistance = total_resistance + elem_resistance
        F = delta * E * w * h / L
        M = 2 * F * offset
        out.append({"theta_deg": M / k * 180 / math.pi, "iter": it, "max_temp": max_temp,
                    "total_resistance": total_resistance, "M": M, "delta": delta})
    return out


def test_the_default_variant_reproduces_a21_iteration_by_iteration():
    ref = a21_transcription()
    curve = rotation_curve(RotationalActuator())
    assert len(curve.points) == 13 and np.array_equal(curve.current, A21_CURRENTS)
    for r, p in zip(ref, curve.points, strict=True):
        assert p.iterations == r["iter"]
        assert p.rotation_deg == pytest.approx(r["theta_deg"], rel=1e-10, abs=1e-12)
        assert p.peak_temperature == pytest.approx(r["max_temp"], rel=1e-12)
        assert p.resistance == pytest.approx(2 * r["total_resistance"], rel=1e-12)  # A.2.1's is one beam
        assert p.torque == pytest.approx(r["M"], rel=1e-10, abs=1e-19)  # A.2.1 at 0 mA: round-off, ~1e-21 N m
    # and the transcription is not trivially satisfied: the other variants differ from it
    text = rotation_curve(RotationalActuator(), variant="text")
    assert abs(text.rotation_deg[-1] / ref[-1]["theta_deg"] - 1) > 5e-3


@pytest.mark.parametrize("L, w", [(400e-6, 5e-6), (400e-6, 7e-6), (400e-6, 10e-6), (500e-6, 7e-6)])
def test_a21_transcription_on_the_fig_5_6_5_7_geometries(L, w):
    curr = [0.0, 3e-3, 6e-3, 9e-3]
    ref = a21_transcription(L=L, w=w, curr=curr)
    curve = rotation_curve(RotationalActuator(length=L, width=w), curr)
    for r, p in zip(ref, curve.points, strict=True):
        assert p.iterations == r["iter"]
        assert p.rotation_deg == pytest.approx(r["theta_deg"], rel=1e-10, abs=1e-12)


# ---- convergence ----------------------------------------------------------------------------
@pytest.mark.parametrize("variant", VARIANTS)
def test_a_tolerance_100_times_tighter_moves_the_12mA_rotation_less_than_0p1_percent(variant):
    act = RotationalActuator()
    loose = solve(act, 12e-3, variant=variant)
    tight = solve(act, 12e-3, variant=variant, tol=1e-5)
    assert tight.iterations > loose.iterations
    assert abs(tight.rotation / loose.rotation - 1) < 1e-3


@pytest.mark.parametrize("variant", ["text", "conservative"])
def test_the_text_grid_converges_at_second_order(variant):
    act = RotationalActuator()
    r = [solve(act, 12e-3, variant=variant, n_nodes=n, tol=1e-8).rotation for n in (25, 50, 100)]
    e1, e2 = abs(r[0] - r[1]), abs(r[1] - r[2])
    assert 3.0 < e1 / e2 < 5.0  # halving dx quarters the change
    assert e2 / r[2] < 3e-4


def test_the_a21_grid_is_first_order_and_its_bias_is_about_1p4_percent_at_50_nodes():
    act = RotationalActuator()
    a21 = solve(act, 12e-3).rotation
    fine = solve(act, 12e-3, variant="text", n_nodes=400).rotation
    assert 0.008 < a21 / fine - 1 < 0.02  # the 1.0101 L thermal domain (docs: grid of A.2.1)


# ---- limits and balances ------------------------------------------------------------------------
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("ambient", ["air", "vacuum"])
def test_zero_current_is_zero_rotation_at_ambient_temperature(variant, ambient):
    act = RotationalActuator(ambient_temperature=310.0)
    p = solve(act, 0.0, variant=variant, ambient=ambient)
    assert p.rotation == 0.0 and p.torque == 0.0 and p.power == 0.0 and p.energy_imbalance == 0.0
    assert np.all(p.temperature == 310.0) and p.iterations == 1


def test_joule_power_equals_the_heat_conducted_out_in_the_flux_form():
    """I^2 R = heat through the air gap + heat into the anchors, from the profile alone."""
    act = RotationalActuator()
    for current in (3e-3, 8e-3, 12e-3):
        p = solve(act, current, variant="conservative", tol=1e-7)
        T, x, T_inf = p.temperature, p.position, act.ambient_temperature
        dx = x[1] - x[0]
        S = 4 / act.width * (act.gap + act.height / 50) + 1
        rise = T - T_inf
        # trapezoid over [0, L] (node 0 is the anchor, at T_inf); per unit length S k_a (T - T_inf) w / g
        per_length = S * air_conductivity(T) * rise * act.width / act.gap
        substrate = 2 * np.sum((per_length[1:] + per_length[:-1]) / 2) * dx
        k_face = (silicon_conductivity(T[0]) + silicon_conductivity(T[1])) / 2
        J = current / act.area
        anchors = 2 * (k_face * act.area * rise[1] / dx + J**2 * act.resistivity * act.area * dx / 2)
        rho = act.resistivity + act.resistivity_slope * rise
        joule = current**2 * 2 * np.sum((rho[1:] + rho[:-1]) / 2) * dx / act.area
        assert joule == pytest.approx(p.power, rel=1e-12)
        assert substrate + anchors == pytest.approx(joule, rel=1e-6)
        assert substrate == pytest.approx(p.heat_to_substrate, rel=1e-6)
        assert abs(p.energy_imbalance) < 1e-6


def test_the_printed_heat_equation_does_not_conserve_energy():
    """k_s T'' (Eq 4.55, A.2.1) drops k_s' T'^2: at 12 mA the heat out exceeds I^2 R by > 5 %."""
    act = RotationalActuator()
    for variant in ("a2.1", "text"):
        p = solve(act, 12e-3, variant=variant, tol=1e-7)
        assert p.energy_imbalance < -0.05
    assert abs(solve(act, 1e-3, variant="text", tol=1e-9).energy_imbalance) < 2e-3  # nearly constant k_s


def test_vacuum_matches_the_closed_form_of_eq_4_71_to_4_73_at_small_current():
    act = RotationalActuator()
    errors = []
    for current in (1e-3, 1e-4):
        fd = solve(act, current, variant="conservative", ambient="vacuum", tol=1e-10)
        cf = vacuum_closed_form(act, current)
        errors.append(fd.rotation / cf.rotation - 1)
        assert fd.peak_temperature - act.ambient_temperature == pytest.approx(
            cf.peak_temperature - act.ambient_temperature, rel=2 * abs(errors[-1]) + 1e-3)
        assert abs(fd.heat_to_anchors / fd.power - 1) < 1e-6  # no air: all heat to the anchors
    assert errors[0] < 0.03 and errors[1] < 5e-4
    assert errors[1] < errors[0] / 50  # the gap is the temperature dependence, ~ I^2


def test_closed_form_temperature_profile_is_the_fd_profile_with_constant_properties():
    act = RotationalActuator()
    cf = vacuum_closed_form(act, 2e-4)
    fd = solve(act, 2e-4, variant="conservative", ambient="vacuum", tol=1e-10)
    s = fd.position
    q = act.resistivity * (2e-4 / act.area) ** 2 / (2 * float(silicon_conductivity(act.ambient_temperature)))
    expected = act.ambient_temperature + q * s * (2 * act.length - s)
    assert np.allclose(fd.temperature - act.ambient_temperature, expected - act.ambient_temperature, rtol=2e-3)
    assert cf.peak_temperature == pytest.approx(expected[-1], rel=1e-12)


# ---- material laws ------------------------------------------------------------------------------
def test_material_laws_at_room_temperature():
    assert silicon_conductivity(298.0) == pytest.approx(146.5, rel=2e-3)  # Eq 4.59
    assert air_conductivity(298.0) == pytest.approx(0.0261, rel=5e-3)  # Eq 4.60 (table value 0.026)
    assert silicon_expansion(298.0) == pytest.approx(2.55e-6, rel=5e-3)  # Eq 4.63
    assert silicon_resistivity(398.0) == pytest.approx(5e-5 + 4.7e-6)


def test_shape_factors_eq_4_57_and_4_58_agree_at_50um_height():
    a = RotationalActuator(height=50e-6)
    assert a.shape_factor == pytest.approx(a.replace(shape_factor_model="maloney").shape_factor, rel=1e-12)
    assert RotationalActuator().shape_factor == pytest.approx(4 / 7e-6 * (2e-6 + 0.4e-6) + 1)


# ---- the thesis' numbers --------------------------------------------------------------------------
@pytest.mark.parametrize("w", sorted(FIG_3_36))
def test_torsion_stiffness_eq_4_67_against_fig_3_36(w):
    act = RotationalActuator(length=400e-6, width=w)
    measured = FIG_3_36[w][0]
    assert act.rotational_stiffness == pytest.approx(2 * 169e9 / 400e-6 * (4 * 20e-6 * w**3 / 12 + w * 20e-6 * 25e-12))
    assert abs(act.rotational_stiffness / measured - 1) < {5e-6: 0.08, 7e-6: 0.02, 10e-6: 0.16}[w]


def test_the_10um_stiffness_is_the_worst_match_as_section_5_4_says():
    err = {w: abs(RotationalActuator(length=400e-6, width=w).rotational_stiffness / FIG_3_36[w][0] - 1)
           for w in FIG_3_36}
    assert max(err, key=lambda w: err[w]) == 10e-6


@pytest.mark.parametrize("w", sorted(FIG_3_37))
def test_translational_stiffness_eq_4_69_against_fig_3_37(w):
    act = RotationalActuator(length=400e-6, width=w)
    assert act.translational_stiffness == pytest.approx(act.rotational_stiffness / 485e-6**2)
    assert abs(act.translational_stiffness / FIG_3_37[w][0] - 1) < {5e-6: 0.08, 7e-6: 0.02, 10e-6: 0.16}[w]


def test_fig_3_36_free_rotation_level_is_reached_within_fig_5_6_current_range():
    """Fig 3.36/3.37: the currents gave the same free rotation, intercept/slope ~ 0.026 rad."""
    level = np.mean([b / k for k, b in FIG_3_36.values()])
    assert level == pytest.approx(0.0264, abs=5e-4)
    currents = []
    for w in sorted(FIG_3_36):
        act = RotationalActuator(length=400e-6, width=w)
        i = brentq(lambda c, a=act: solve(a, c).rotation - level, 1e-4, 24e-3)  # Fig 5.6 axis: 0-24 mA
        p = solve(act, i)
        assert p.torque == pytest.approx(act.rotational_stiffness * level, rel=1e-9)  # blocked = k * free
        assert p.blocked_force == pytest.approx(p.torque / 485e-6)
        currents.append(i)
    assert currents == sorted(currents)  # wider beams need more current (Fig 3.34)


def test_fig_5_6_5_7_trends_rotation_grows_as_width_falls_and_length_grows():
    i = 9e-3
    by_w = [solve(RotationalActuator(length=400e-6, width=w), i).rotation for w in (5e-6, 7e-6, 10e-6)]
    by_l = [solve(RotationalActuator(length=L, width=7e-6), i).rotation for L in (400e-6, 500e-6, 600e-6)]
    assert by_w[0] > by_w[1] > by_w[2] and by_l[0] < by_l[1] < by_l[2]
    # "the free deflection benefit of a less wide actuator is much larger than the benefit of a longer actuator":
    # larger, 2.46x (7 -> 5 um) against 2.18x (400 -> 600 um) at 9 mA, but not "much" (docs)
    assert by_w[0] / by_w[1] > 1.05 * (by_l[2] / by_l[0])


def test_offset_optimum_is_w_over_sqrt3_the_slope_of_eq_4_74():
    act = RotationalActuator(length=400e-6, width=5e-6)
    offsets = np.linspace(1e-6, 8e-6, 141)
    rot = [solve(act.replace(offset=float(r)), 8e-3).rotation for r in offsets]
    best = offsets[int(np.argmax(rot))]
    assert best == pytest.approx(act.optimum_offset, abs=0.06e-6)
    assert act.optimum_offset / act.width == pytest.approx(0.577, abs=5e-4)


def test_section_4_8_1_at_50mW_rotation_grows_with_length_and_falls_with_height():
    base = RotationalActuator(length=400e-6, width=5e-6)
    by_l = [current_for_power(base.replace(length=L), 0.05) for L in (200e-6, 400e-6, 800e-6)]
    by_h = [current_for_power(base.replace(height=h), 0.05) for h in (10e-6, 20e-6, 50e-6)]
    assert all(p.power == pytest.approx(0.05, rel=1e-5) for p in by_l + by_h)
    rl, rh = [p.rotation for p in by_l], [p.rotation for p in by_h]
    assert rl[0] < rl[1] < rl[2] and rh[0] > rh[1] > rh[2]
    # blocked moment at 2 offsets: linear in r1 ("increase linearly with r1")
    m = [current_for_power(base.replace(offset=r), 0.05).torque for r in (2.5e-6, 5e-6)]
    assert m[1] == pytest.approx(2 * m[0], rel=1e-5)


def test_section_4_8_1_blocked_moment_has_an_optimum_length_at_50mW():
    base = RotationalActuator(length=400e-6, width=5e-6)
    m = [current_for_power(base.replace(length=L), 0.05).torque for L in (100e-6, 275e-6, 800e-6)]
    assert m[1] > m[0] and m[1] > m[2]


def test_the_variants_at_12mA():
    act = RotationalActuator()
    r = {v: solve(act, 12e-3, variant=v).rotation_deg for v in VARIANTS}
    assert r["a2.1"] == pytest.approx(1.7716, abs=1e-4)  # = the transcription, asserted above
    assert 0.01 < r["a2.1"] / r["text"] - 1 < 0.02  # the 1.01 L grid of A.2.1
    assert 0.05 < r["text"] / r["conservative"] - 1 < 0.08  # the dropped k_s' T'^2 term


def test_vacuum_runaway_of_the_default_actuator_is_near_6p09mA():
    act = RotationalActuator()
    assert solve(act, 6.0e-3, ambient="vacuum").peak_temperature > 550.0
    with pytest.raises(IntegrationError):
        solve(act, 6.2e-3, ambient="vacuum", max_iter=2000)


def test_fig_4_33_vacuum_runs_hotter_than_air():
    """L = 400 um, w = 5 um, 5 mA: the thesis says "nearly 90 C higher"; A.2.1's model gives 66 C."""
    act = RotationalActuator(length=400e-6, width=5e-6)
    air, vac = solve(act, 5e-3), solve(act, 5e-3, ambient="vacuum")
    assert 55.0 < vac.peak_temperature - air.peak_temperature < 95.0
    assert vac.rotation > 1.5 * air.rotation


def test_fig_3_39_vacuum_needs_less_current_voltage_and_power():
    """Thesis: -50 % current, -40 % voltage, -70 % power for the same deflection (geometry not given)."""
    act = RotationalActuator()
    air = solve(act, 6e-3)
    iv = brentq(lambda c: solve(act, c, ambient="vacuum").rotation - air.rotation, 1e-4, 6e-3)
    vac = solve(act, iv, ambient="vacuum")
    assert 0.3 < 1 - vac.current / air.current < 0.6
    assert 0.55 < 1 - vac.power / air.power < 0.8


def test_vacuum_runaway_is_one_line_error():
    with pytest.raises(IntegrationError) as exc:
        solve(RotationalActuator(), 9e-3, ambient="vacuum")
    one_line(exc, "did not converge", "0.009")


@pytest.mark.parametrize("w", sorted(CUTOFF))
def test_thermal_cutoff_against_section_3_2_2(w):
    """Model (with a handbook c_p, not in the thesis) 15-30 % above the measured 350/285/270 Hz."""
    f = thermal_cutoff(RotationalActuator(length=400e-6, width=w))
    assert 1.0 < f / CUTOFF[w] < 1.35


def test_thermal_cutoff_falls_with_width_and_length():
    f = [thermal_cutoff(RotationalActuator(length=400e-6, width=w)) for w in (5e-6, 7e-6, 10e-6)]
    assert f[0] > f[1] > f[2]
    assert thermal_cutoff(RotationalActuator(length=600e-6)) < thermal_cutoff(RotationalActuator(length=400e-6))


# ---- properties -----------------------------------------------------------------------------------
@FEW
@given(L=st.floats(300e-6, 800e-6), w=st.floats(4e-6, 12e-6), h=st.floats(10e-6, 50e-6), g=st.floats(1e-6, 3e-6),
       r1=st.floats(1e-6, 10e-6), fractions=st.lists(st.floats(0.0, 1.0), min_size=2, max_size=6))
def test_rotation_and_temperature_rise_with_current(L, w, h, g, r1, fractions):
    act = RotationalActuator(length=L, width=w, height=h, gap=g, offset=r1)
    # up to a current density that stays well below runaway (the 12 mA of A.2.1 is 8.6e7 A/m^2 at 600 um)
    i_max = 6e7 * (600e-6 / L) * act.area
    currents = sorted(f * i_max for f in fractions)
    curve = rotation_curve(act, currents)
    eps = 1e-12  # round-off of the solve (~1e-15 rad, ~1e-13 K) at currents ~ 0
    assert np.all(np.diff(curve.rotation) >= -eps) and np.all(np.diff(curve.peak_temperature) >= -1e-9)
    assert np.all(curve.rotation >= -eps) and np.all(np.diff(curve.resistance) >= -1e-9)


@FEW
@given(r1=st.floats(0.5e-6, 20e-6), current=st.floats(1e-3, 10e-3))
def test_blocked_torque_is_linear_in_the_offset_and_rotation_is_torque_over_stiffness(r1, current):
    act = RotationalActuator(offset=r1)
    p, ref = solve(act, current), solve(RotationalActuator(offset=1e-6), current)
    assert p.torque == pytest.approx(ref.torque * r1 / 1e-6, rel=1e-9)
    assert p.rotation == pytest.approx(p.torque / act.rotational_stiffness, rel=1e-12)


# ---- validation -----------------------------------------------------------------------------------
def test_defaults_are_the_inputs_of_a21():
    a = RotationalActuator()
    assert (a.length, a.width, a.height, a.gap, a.offset) == (600e-6, 7e-6, 20e-6, 2e-6, 5e-6)
    assert (a.youngs_modulus, a.resistivity, a.resistivity_slope, a.ambient_temperature) == (169e9, 5e-5, 4.7e-8, 298)
    assert np.allclose(A21_CURRENTS, np.arange(13) * 1e-3)
    units: dict[str, Any] = {"length": "600um", "width": "7um"}  # unit strings, as check_number takes them
    assert RotationalActuator(**units) == a


@pytest.mark.parametrize("field, value", [
    ("length", 0.0), ("length", -1e-6), ("width", True), ("height", float("nan")), ("gap", float("inf")),
    ("offset", 0.0), ("yoke_length", "5s"), ("youngs_modulus", -1.0), ("resistivity", 0.0),
    ("resistivity_slope", -1e-9), ("ambient_temperature", 20.0), ("width", "abc"), ("gap", None),
    ("shape_factor_model", "lin"), ("length", 2.0),
])
def test_bad_fields_are_one_line_errors_naming_field_and_value(field, value):
    with pytest.raises(InputError) as exc:
        RotationalActuator(**{field: value})
    one_line(exc, field)


def test_width_must_be_smaller_than_length():
    with pytest.raises(InputError) as exc:
        RotationalActuator(length=5e-6, width=7e-6)
    one_line(exc, "width", "length")


@pytest.mark.parametrize("kwargs, must", [
    ({"current": -1e-3}, "current"), ({"current": True}, "current"), ({"current": float("nan")}, "current"),
    ({"current": 1e-3, "variant": "A.2.1"}, "variant"), ({"current": 1e-3, "ambient": "water"}, "ambient"),
    ({"current": 1e-3, "tol": 0.0}, "tol"), ({"current": 1e-3, "n_nodes": 1}, "n_nodes"),
    ({"current": 1e-3, "max_iter": 2.5}, "max_iter"),
])
def test_bad_solver_inputs_are_one_line_errors(kwargs, must):
    with pytest.raises(InputError) as exc:
        solve(RotationalActuator(), **kwargs)
    one_line(exc, must)


def test_bad_current_lists_name_the_entry():
    with pytest.raises(InputError) as exc:
        rotation_curve(RotationalActuator(), [0.0, 1e-3, -2e-3])
    one_line(exc, "currents[2]")
    with pytest.raises(InputError):
        rotation_curve(RotationalActuator(), [])
    with pytest.raises(InputError):
        rotation_curve(RotationalActuator(), "0:12mA")


def test_replace_validates_and_refuses_unknown_fields():
    with pytest.raises(InputError) as exc:
        RotationalActuator().replace(lenght=1e-4)
    one_line(exc, "lenght")
    with pytest.raises(InputError):
        RotationalActuator().replace(width=-1.0)

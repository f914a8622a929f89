"""The V-beam actuator of Section 4.7 (latchopt.actuators.vbeam), checked against independent
calculations made here: the strain energy of Eq 4.37 integrated and minimised numerically, a
direct-stiffness frame assembled from element matrices, the fin equation solved analytically
and with scipy's solve_bvp, and the numbers the thesis prints (Table 4.5, Fig 4.28, Table 3.4,
Fig 3.33)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_bvp

from latchopt.actuators.vbeam import TABLE_4_5, VBeamActuator, frame_stiffness, transverse_stiffness
from latchopt.errors import DesignError, InputError

E, L, B, T_W = TABLE_4_5["E"], TABLE_4_5["L"], TABLE_4_5["b"], TABLE_4_5["t"]  # Table 4.5
A = B * T_W
I = B * T_W**3 / 12  # noqa: E741  in-plane: the 5 um width bends
NU = 0.28
G = E / (2 * (1 + NU))


def table(deg: float) -> VBeamActuator:
    return VBeamActuator.table_4_5(deg)


# ---- the straight limit (Eq 4.54) and the meaning of L -----------------------------------------
def test_straight_limit_is_a_clamped_clamped_beam_of_span_L():
    """theta -> 0 without shear gives 192 E I / L^3 with L the anchor-to-anchor span.

    Built here from a half: by symmetry each half (length L/2) is clamped at the anchor and
    guided at mid-span (no slope) carrying P/2, whose end deflection is (P/2) (L/2)^3 / (12 E I).
    If L were a half-beam the limit would be 24 E I / L^3, eight times smaller.
    """
    guided_half = (0.5 * (L / 2) ** 3) / (12 * E * I)  # deflection per unit P
    for angle in (1e-9, 1e-7):
        k = transverse_stiffness(L, T_W, B, angle, E, G, include_shear=False)
        assert k.stiffness == pytest.approx(1 / guided_half, rel=1e-9)
        assert k.straight_beam_stiffness == pytest.approx(1 / guided_half, rel=1e-14)
    assert 1 / guided_half == pytest.approx(3.912037, rel=1e-6)  # 192 E I / L^3 for Table 4.5
    with_shear = transverse_stiffness(L, T_W, B, 1e-9, E, G).stiffness
    # the shear of Eq 4.52 stays in series: V = P/2 over the span, form factor 6/5
    assert with_shear == pytest.approx(1 / (guided_half + 2 * (6 / 5) * (0.5**2) * (L / 2) / (G * A)), rel=1e-9)


def test_without_shear_eq_4_53_is_beam_plus_axial_bars():
    """docs/actuators-vbeam.md: Eq 4.53 without shear is exactly 192 E I / L^3 + 4 E A tan^2 / L."""
    for deg in (0.1, 1, 3, 4, 10, 30, 60, 89):
        th = math.radians(deg)
        k = transverse_stiffness(L, T_W, B, th, E, G, include_shear=False).stiffness
        assert k == pytest.approx(192 * E * I / L**3 + 4 * E * A * math.tan(th) ** 2 / L, rel=1e-11)


# ---- Castigliano: the stiffness is the second derivative of the strain energy (Eq 4.37) --------
_GL_X, _GL_W = np.polynomial.legendre.leggauss(6)  # exact for the quadratic integrands


def _strain_energy(P: float, F: float, M: float, th: float, shear: bool) -> float:
    """U of Eq 4.37 with the internal forces of Eq 4.39, both halves (0 <= x <= L/2, doubled)."""
    x = (L / 4) * (_GL_X + 1)
    moment = M - P * x / 2 + F * x * math.tan(th)
    density = moment**2 / (2 * E * I) + F**2 / (2 * A * E) + (shear * (6 / 5) * (P / 2) ** 2 / (2 * G * A))
    return 2 * (L / 4) * float(np.sum(_GL_W * density))


def _menabrea(P: float, th: float, shear: bool) -> tuple[float, float, float]:
    """Reactions (F_AX, M_A) making U stationary (Eq 4.36, 4.43), found from U alone, and U there.

    U is quadratic in (F, M): its gradient and Hessian from central differences are exact up to
    rounding. Scaled unknowns f = F / P and m = M / (P L).
    """
    def u(f: float, m: float) -> float:
        return _strain_energy(P, f * P, m * P * L, th, shear)

    h = 0.5  # U is quadratic: a large step is exact and keeps rounding small
    g = np.array([(u(h, 0) - u(-h, 0)) / (2 * h), (u(0, h) - u(0, -h)) / (2 * h)])
    hff = (u(h, 0) - 2 * u(0, 0) + u(-h, 0)) / h**2
    hmm = (u(0, h) - 2 * u(0, 0) + u(0, -h)) / h**2
    hfm = (u(h, h) - u(h, -h) - u(-h, h) + u(-h, -h)) / (4 * h**2)
    f, m = np.linalg.solve(np.array([[hff, hfm], [hfm, hmm]]), -g)
    return f * P, m * P * L, u(f, m)


@pytest.mark.parametrize("deg", [0.5, 2.0, 4.0, 10.0])
@pytest.mark.parametrize("shear", [False, True])
def test_stiffness_is_second_derivative_of_the_strain_energy(deg, shear):
    th = math.radians(deg)
    P = TABLE_4_5["P"]
    dP = P / 2
    u_star = [_menabrea(p, th, shear)[2] for p in (P - dP, P, P + dP)]
    d2u = (u_star[0] - 2 * u_star[1] + u_star[2]) / dP**2  # U*(P) = P^2 / (2 k)
    ours = transverse_stiffness(L, T_W, B, th, E, G, include_shear=shear)
    assert ours.stiffness == pytest.approx(1 / d2u, rel=1e-6)
    F, M, _ = _menabrea(P, th, shear)
    assert ours.axial_reaction == pytest.approx(F / P, rel=1e-6)  # Eq 4.47
    assert ours.moment_reaction == pytest.approx(M / P, rel=1e-6)  # Eq 4.48
    # Castigliano's w = dU/dP (Eq 4.50) at the stationary reactions: P / k
    w = (_strain_energy(P + 1e-3 * P, F, M, th, shear) - _strain_energy(P - 1e-3 * P, F, M, th, shear)) / (2e-3 * P)
    assert w == pytest.approx(P / ours.stiffness, rel=1e-6)


# ---- Fig 4.28: Eq 4.53 against a frame model ------------------------------------------------
def _assembled_frame(th: float, shear: bool = True) -> float:
    """Direct-stiffness frame of the V: two Timoshenko elements, anchors clamped, apex (u, v, phi)
    free and loaded by P in y. No symmetry assumed."""
    seg = L / (2 * math.cos(th))
    phi = 12 * E * I / (5 / 6 * G * A * seg**2) if shear else 0.0
    a, b = E * A / seg, E * I / ((1 + phi) * seg**3)
    kl = np.array([
        [a, 0, 0, -a, 0, 0],
        [0, 12 * b, 6 * seg * b, 0, -12 * b, 6 * seg * b],
        [0, 6 * seg * b, (4 + phi) * seg**2 * b, 0, -6 * seg * b, (2 - phi) * seg**2 * b],
        [-a, 0, 0, a, 0, 0],
        [0, -12 * b, -6 * seg * b, 0, 12 * b, -6 * seg * b],
        [0, 6 * seg * b, (2 - phi) * seg**2 * b, 0, -6 * seg * b, (4 + phi) * seg**2 * b],
    ])
    nodes = [(0.0, 0.0), (L / 2, L / 2 * math.tan(th)), (L, 0.0)]
    K = np.zeros((9, 9))
    for i, j in ((0, 1), (1, 2)):
        dx, dy = nodes[j][0] - nodes[i][0], nodes[j][1] - nodes[i][1]
        c, s = dx / math.hypot(dx, dy), dy / math.hypot(dx, dy)
        r = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
        T = np.kron(np.eye(2), r)
        idx = [3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2]
        K[np.ix_(idx, idx)] += T.T @ kl @ T
    free = [3, 4, 5]
    d = np.linalg.solve(K[np.ix_(free, free)], np.array([0.0, 1.0, 0.0]))
    return 1 / d[1]


def test_frame_stiffness_is_the_assembled_frame():
    for deg in (0.0, 0.5, 2, 4, 20):
        th = math.radians(deg)
        for shear in (False, True):
            assert frame_stiffness(L, T_W, B, th, E, G, include_shear=shear) == pytest.approx(
                _assembled_frame(th, shear), rel=1e-9)


def test_fig_4_28_eq_4_53_within_1_2_percent_of_the_frame_from_0_to_4_degrees():
    """Section 4.7: analytical and FEA stiffness differ by at most 1.2 % over 0-4 deg and both
    tend to the clamped-clamped value. Our FEA stand-in is the exact linear frame."""
    diffs = []
    for deg in np.linspace(0.0, 4.0, 81):
        a = table(deg) if deg > 0 else None
        th = math.radians(deg)
        k453 = a.stiffness().stiffness if a else transverse_stiffness(L, T_W, B, th, E, G).stiffness
        diffs.append(k453 / _assembled_frame(th) - 1)
    assert max(abs(x) for x in diffs) <= 0.012
    assert abs(diffs[0]) < 1e-12  # both converge to the clamped-clamped beam at 0 deg
    assert -0.009 < diffs[-1] < -0.006  # -0.77 % at 4 deg (docs/actuators-vbeam.md)


def test_fig_4_28_curve_rises_from_the_clamped_clamped_value_to_the_plotted_range():
    ks = [table(d).stiffness().stiffness for d in np.linspace(0.01, 4.0, 60)]
    assert all(b > a for a, b in zip(ks[:-1], ks[1:], strict=True))
    assert 3.9 < ks[0] < 4.0  # 192 E I / L^3 = 3.91 N/m, shear takes 0.02 %
    assert 250 < ks[-1] < 300  # Fig 4.28's axis ends at 300 N/m
    assert table(4.0).stiffness().stiffness == pytest.approx(275.18, abs=0.01)


# ---- Table 3.4 and Fig 3.33: the measured stiffnesses ----------------------------------------
TABLE_3_4 = [  # angle (deg), beams, total stiffness (N/m)
    (2, 1, 138.9), (2, 2, 388.0), (2, 3, 648.5), (2, 4, 1014.9),
    (3, 1, 324.1), (3, 2, 736.1), (3, 3, 1046), (3, 4, 1355.4),
    (4, 1, 211.5), (4, 2, 313.6), (4, 3, 319.5), (4, 4, 790.3),
]


def test_table_3_4_disagrees_as_documented():
    """The measured stiffnesses the thesis itself rejects: 2 deg 1.9-3.5x ours, 3 deg 2.0-2.3x,
    4 deg 0.38-0.77x (docs/actuators-vbeam.md)."""
    bounds = {2: (1.85, 3.55), 3: (2.0, 2.35), 4: (0.38, 0.78)}
    for deg, beams, measured in TABLE_3_4:
        ours = VBeamActuator.table_4_5(deg).replace(n_beams=beams).total_stiffness
        lo, hi = bounds[deg]
        assert lo < measured / ours < hi, (deg, beams, measured, ours)


def test_fig_3_33_free_deflection_needs_about_8_mA_not_1_mA():
    """Fig 3.33: y = -324.13 x + 1107.5 (uN, um): free deflection 3.417 um, 'at 1 mA'."""
    target = 1107.5 / 324.13 * 1e-6
    one = table(3.0)
    assert one.operate(1e-3).free_displacement < 0.05e-6  # 1 mA gives ~0.04 um
    assert one.operate(7.5e-3).free_displacement < target < one.operate(8.5e-3).free_displacement


# ---- the electro-thermal model ------------------------------------------------------------
def _properties(T):
    """Section 4.8 properties, written out again: Eq 4.59, 4.60, resistivity of A.2.1."""
    ks = np.exp(-1.28 * np.log(T) + 12.28)
    ka = -3.06e-8 * T**2 + 9.62e-5 * T + 1.05e-4
    return ks, ka


def test_small_current_is_the_linear_fin_solution():
    """At 0.1 mA the properties are those at 298 K: k T'' - q (T - T0) + J^2 rho = 0, T(0) = T0,
    T'(L/2) = 0 has the cosh solution."""
    a = table(3.0)
    i = 1e-4
    sol = a.thermal(i, elements=400)
    ks, ka = _properties(298.0)
    S = 4 / T_W * (2e-6 + B / 50) + 1  # Eq 4.58
    J = i / A
    q = S * ka / (2e-6 * B) - J**2 * 4.7e-8
    m = math.sqrt(q / ks)
    x = sol.positions
    exact = J**2 * 5e-5 / q * (1 - np.cosh(m * (x - L / 2)) / np.cosh(m * L / 2))
    assert np.max(np.abs(sol.temperatures - 298.0 - exact)) < 1e-3 * np.max(exact)


def test_thermal_solution_matches_solve_bvp_with_temperature_dependent_properties():
    a = table(3.0)
    i = 10e-3
    sol = a.thermal(i)
    S = 4 / T_W * (2e-6 + B / 50) + 1
    J = i / A

    half = L / 2

    def rhs(s, y):  # s = x / (L/2), y = (T - 298 K, dT/ds)
        T = 298.0 + y[0]
        ks, ka = _properties(T)
        rho = 5e-5 + 4.7e-8 * y[0]
        return np.vstack([y[1], -half**2 * (J**2 * rho - S * ka * y[0] / (2e-6 * B)) / ks])

    s = np.linspace(0, 1, 200)
    guess = np.vstack([100 * s * (2 - s), 100 * (2 - 2 * s)])
    ref = solve_bvp(rhs, lambda ya, yb: np.array([ya[0], yb[1]]), s, guess, tol=1e-9, max_nodes=100000)
    x = np.linspace(0, half, 2001)
    assert ref.success
    T_ref = 298.0 + ref.sol(x / half)[0]
    assert sol.max_temperature == pytest.approx(T_ref.max(), abs=0.05)
    alpha = (3.725 * (1 - np.exp(-5.88e-3 * (T_ref - 124))) + 5.548e-4 * T_ref) * 1e-6  # Eq 4.63
    assert sol.expansion == pytest.approx(np.trapezoid(alpha * (T_ref - 298.0), x), rel=2e-3)  # Eq 4.62
    rho = 5e-5 + 4.7e-8 * (T_ref - 298.0)
    assert sol.resistance == pytest.approx(2 * np.trapezoid(rho, x) / A, rel=1e-4)


def test_zero_current_does_nothing():
    op = VBeamActuator().operate(0.0, load_stiffness=100.0)
    assert (op.expansion, op.blocked_force, op.free_displacement, op.voltage, op.power) == (0, 0, 0, 0, 0)
    assert op.max_temperature == 298.0


def test_operating_point_follows_eq_3_4_and_eq_4_64():
    a = VBeamActuator()  # five 3-degree beams
    free = a.operate(20e-3)
    loaded = a.operate(20e-3, load_stiffness=300.0)
    assert loaded.free_displacement == free.free_displacement
    assert loaded.output_force == pytest.approx(loaded.stiffness * (loaded.free_displacement - loaded.displacement),
                                                rel=1e-12)  # Eq 3.4
    assert loaded.output_force == pytest.approx(300.0 * loaded.displacement, rel=1e-12)
    assert free.developed_force == pytest.approx(E * A * free.expansion / (L / 2), rel=1e-12)  # Eq 4.64
    assert free.blocked_force == pytest.approx(5 * 2 * free.developed_force * math.sin(math.radians(3)), rel=1e-12)
    assert free.axial_force == 0.0
    # Eq 4.47 at the blocked force: 2 sin(theta) F_AX/P = 0.974 of the developed force (bending and shear)
    assert free.blocked_axial_force == pytest.approx(free.developed_force, rel=0.03)
    assert free.voltage == pytest.approx(free.current * free.resistance, rel=1e-12)
    one = a.replace(n_beams=1).operate(4e-3)  # same current per beam: same displacement, 1/5 the force
    assert one.free_displacement == pytest.approx(free.free_displacement, rel=1e-12)
    assert one.blocked_force == pytest.approx(free.blocked_force / 5, rel=1e-12)


def test_free_displacement_is_expansion_over_the_angle_when_axial_dominates():
    """A stiff-bending-free V moves delta / tan(theta) (the truss kinematics); at 3 deg bending and
    shear take 3.3 % of the compliance."""
    op = table(3.0).operate(10e-3)
    kin = op.expansion / math.tan(math.radians(3))
    assert op.free_displacement == pytest.approx(kin, rel=0.04)
    assert op.free_displacement < kin


def test_at_voltage_inverts_operate():
    a = VBeamActuator()
    op = a.operate(23e-3, load_stiffness=150.0)
    back = a.at_voltage(op.voltage, load_stiffness=150.0)
    assert back.current == pytest.approx(23e-3, rel=1e-9)
    assert back.displacement == pytest.approx(op.displacement, rel=1e-8)


def test_too_much_current_is_an_input_error():
    with pytest.raises(InputError, match="melting point"):
        table(3.0).operate(40e-3)
    with pytest.raises(InputError, match="voltage"):
        table(3.0).at_voltage(100.0)


# ---- construction and validation --------------------------------------------------------------
def test_defaults_and_constructors():
    a = VBeamActuator()
    assert (a.length, a.width, a.height, a.n_beams, a.youngs_modulus) == (1200e-6, 5e-6, 20e-6, 5, 169e9)
    assert a.angle_degrees == pytest.approx(3.0, rel=1e-12)
    assert VBeamActuator.from_degrees(3.0) == a
    assert VBeamActuator(length="1200um", width="5um") == a
    assert table(3.0).n_beams == 1
    assert a.total_stiffness == pytest.approx(5 * table(3.0).stiffness().stiffness, rel=1e-12)
    assert VBeamActuator(**a.to_dict()) == a
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.width = 1e-6  # type: ignore[misc]
    assert a.buckling_load == pytest.approx(4 * math.pi**2 * E * I / L**2, rel=1e-12)
    with pytest.raises(DesignError, match="unknown V-beam field"):
        a.replace(widht=4e-6)


BAD_FIELDS = [
    ("width", 0.0), ("width", -5e-6), ("length", 0.0), ("length", -1e-3), ("height", 0.0),
    ("angle", 0.0), ("angle", math.pi / 2), ("angle", -0.01), ("angle", 2.0), ("angle", math.nan),
    ("angle", True), ("width", math.nan), ("width", math.inf), ("width", True), ("length", "12 ms"),
    ("n_beams", 0), ("n_beams", 2.5), ("n_beams", True), ("youngs_modulus", -1.0), ("poisson", 0.5),
    ("gap", 0.0), ("resistivity", 0.0), ("expansion_coefficient", -1e-6), ("expansion_coefficient", False),
    ("width", 600e-6),  # not narrower than half the span
]


@pytest.mark.parametrize("name,value", BAD_FIELDS)
def test_bad_fields_are_one_line_design_errors(name, value):
    with pytest.raises(InputError) as err:
        VBeamActuator(**{name: value})
    assert isinstance(err.value, DesignError)
    message = str(err.value)
    assert "\n" not in message and name in message


@pytest.mark.parametrize("deg", [0.0, 90.0, -3.0, 95.0, math.nan, True, "3"])
def test_bad_degrees(deg):
    if deg == "3":  # a plain-number string is accepted, as everywhere in latchopt
        assert VBeamActuator.from_degrees(deg).angle == pytest.approx(math.radians(3))
        return
    with pytest.raises(InputError, match="angle_degrees") as err:
        VBeamActuator.from_degrees(deg)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("call", [
    lambda a: a.operate(-1e-3), lambda a: a.operate(math.nan), lambda a: a.operate(True),
    lambda a: a.operate(1e-3, load_stiffness=-1.0), lambda a: a.at_voltage(-1.0), lambda a: a.thermal(-1e-3),
    lambda a: VBeamActuator.from_degrees(3.0, angle=0.05),
])
def test_bad_drive_is_a_one_line_input_error(call):
    with pytest.raises(InputError) as err:
        call(VBeamActuator())
    assert "\n" not in str(err.value)


# ---- properties -------------------------------------------------------------------------------
_widths = st.floats(1e-6, 40e-6)
_angles = st.floats(0.01, 30.0)


@settings(max_examples=200, deadline=None)
@given(w=_widths, factor=st.floats(1.001, 3.0), deg=_angles, span=st.floats(200e-6, 3000e-6),
       shear=st.booleans())
def test_stiffness_positive_and_rising_with_width(w, factor, deg, span, shear):
    w2 = min(w * factor, 0.49 * span)
    if not w2 > w:
        return
    th = math.radians(deg)
    k1 = transverse_stiffness(span, w, 20e-6, th, E, G, include_shear=shear).stiffness
    k2 = transverse_stiffness(span, w2, 20e-6, th, E, G, include_shear=shear).stiffness
    assert 0 < k1 < k2


@settings(max_examples=200, deadline=None)
@given(w=_widths, deg=_angles, more=st.floats(0.01, 20.0))
def test_stiffness_rises_with_angle_and_stays_between_its_parts(w, deg, more):
    th, th2 = math.radians(deg), math.radians(deg + more)
    k1 = transverse_stiffness(L, w, B, th, E, G)
    k2 = transverse_stiffness(L, w, B, th2, E, G)
    assert 0 < k1.stiffness < k2.stiffness
    no_shear = transverse_stiffness(L, w, B, th, E, G, include_shear=False).stiffness
    assert k1.stiffness < no_shear  # shear only adds compliance
    assert no_shear >= k1.straight_beam_stiffness  # the V is never softer than the straight beam

"""The reset check (latchopt.actuators.reset, issue 15): the latch requirement against closed forms
built here from the design fields (not from lumped()), the actuator load lines against the
actuator modules' own outputs, the brentq minimum current, and bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from latchopt.actuators.reset import (
    ACTUATORS,
    PLASTIC_LIMIT,
    RESET_GAP,
    actuator_named,
    actuator_output,
    reset_check,
    reset_requirement,
)
from latchopt.actuators.rotational import RotationalActuator, solve
from latchopt.actuators.vbeam import VBeamActuator
from latchopt.errors import InputError
from latchopt.model.design import NAMED_DESIGNS, SensorDesign

D2 = SensorDesign.named("design2")


def closed_form(d: SensorDesign, mu: float) -> tuple[float, float, float]:
    """(deflection, preload, force) from the fields: Eq 4.29, 4.30 and the A.2.5 latched rest."""
    E, t = d.youngs_modulus, d.t
    wl, Wf = d.wl - d.etch_bias, d.Wf - d.etch_bias
    kl = 3 * E * (t * wl**3 / 12) / d.ll**3
    kax = E * wl * t / d.ll
    k = d.n_parallel * E * t * Wf**3 / (d.n_series * d.Lf**3)
    y = d.ybar / (1 + k / (2 * kax))  # k y = 2 kax (ybar - y)
    preload = k * y / 2
    return d.r - d.di, preload, kl * (d.r - d.di) + mu * preload


# ---- the requirement ------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(NAMED_DESIGNS))
@pytest.mark.parametrize("mu", [0.0, 0.3, 0.8])
def test_requirement_matches_the_closed_form(name, mu):
    d = SensorDesign.named(name)
    req = reset_requirement(d, mu)
    deflection, preload, force = closed_form(d, mu)
    assert req.deflection == pytest.approx(deflection, rel=1e-12)
    assert req.preload == pytest.approx(preload, rel=1e-12)
    assert req.force == pytest.approx(force, rel=1e-12)
    assert req.force == pytest.approx(req.latch_force + req.friction_force, rel=1e-15)
    assert req.travel == pytest.approx(RESET_GAP + deflection, rel=1e-15)


def test_design2_numbers():
    """Design 2 (E = 160 GPa, A.2.5): kl 4.208 N/m, overlap 25 um, preload ~ k ybar / 2 = 99.3 uN."""
    req = reset_requirement(D2, 0.3)
    assert req.deflection == pytest.approx(25e-6, rel=1e-12)
    assert req.kl == pytest.approx(4.2081, rel=1e-4)
    assert req.latch_force == pytest.approx(105.2e-6, rel=1e-3)
    assert req.preload == pytest.approx(1.32392 * 150e-6 / 2, rel=2e-5)  # the latch compresses by 1.8 nm
    assert req.latched_travel < D2.ybar


def test_latch_euler_ratio_is_preload_over_the_fixed_free_column():
    for name in NAMED_DESIGNS:
        d = SensorDesign.named(name)
        req = reset_requirement(d, 0.3)
        inertia = d.t * d.wl**3 / 12
        assert req.latch_buckling_ratio == pytest.approx(
            req.preload / (math.pi**2 * d.youngs_modulus * inertia / (4 * d.ll**2)), rel=1e-12)


def test_mu_zero_has_no_friction_term():
    req = reset_requirement(D2, 0.0)
    assert req.friction_force == 0.0
    assert req.force == req.latch_force
    assert req.preload > 0


def test_requirement_is_linear_in_mu():
    f = [reset_requirement(D2, mu).force for mu in (0.0, 0.2, 0.4)]
    assert f[2] - f[1] == pytest.approx(f[1] - f[0], rel=1e-12)
    assert f[1] - f[0] == pytest.approx(0.2 * reset_requirement(D2, 0.0).preload, rel=1e-12)


def test_latch_force_scales_with_kl():
    """kl is linear in E (Eq 4.30); the preload barely moves (only through kaxial)."""
    base = reset_requirement(D2, 0.3)
    stiff = reset_requirement(D2.replace(youngs_modulus=2 * D2.youngs_modulus), 0.3)
    assert stiff.kl == pytest.approx(2 * base.kl, rel=1e-12)
    assert stiff.latch_force == pytest.approx(2 * base.latch_force, rel=1e-12)
    # kl ~ wl^3: doubling wl multiplies the elastic part by 8
    wide = reset_requirement(D2.replace(wl=16e-6), 0.0)
    assert wide.force == pytest.approx(8 * reset_requirement(D2, 0.0).force, rel=1e-12)


def test_stiffer_latch_and_larger_overlap_need_more_force():
    base = reset_requirement(D2, 0.3)
    assert reset_requirement(D2.replace(wl=10e-6), 0.3).force > base.force
    assert reset_requirement(D2.replace(ll=400e-6), 0.3).force > base.force  # shorter = stiffer
    assert reset_requirement(D2.replace(ll=550e-6), 0.3).force < base.force  # longer = softer
    small_di = reset_requirement(D2.replace(di=5e-6), 0.3)  # more overlap r - di
    assert small_di.deflection == pytest.approx(35e-6, rel=1e-12)
    assert small_di.force > base.force and small_di.travel > base.travel


def test_etch_bias_uses_the_as_built_latch():
    biased = D2.replace(etch_bias=1e-6)
    assert reset_requirement(biased, 0.3) == reset_requirement(biased.fabricated(), 0.3)
    assert reset_requirement(biased, 0.3).kl == pytest.approx(reset_requirement(D2, 0.3).kl * (7 / 8) ** 3,
                                                              rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(wl=st.floats(3e-6, 17e-6), step=st.floats(1e-8, 1e-6), mu=st.floats(0.0, 1.0))
def test_requirement_is_monotone_in_wl(wl, step, mu):
    a = reset_requirement(D2.replace(wl=wl), mu)
    b = reset_requirement(D2.replace(wl=wl + step), mu)
    assert b.force > a.force
    assert b.deflection == a.deflection  # the overlap is geometry: r - di


# ---- the actuators ---------------------------------------------------------------------------
def test_rotational_load_line_is_the_module_output():
    act = RotationalActuator()
    op = solve(act, 0.015)
    out = actuator_output(act, 0.015, 10e-6)
    assert out.blocked_force == pytest.approx(op.torque / act.yoke_length, rel=1e-14)
    assert out.free_travel == pytest.approx(op.rotation * act.yoke_length, rel=1e-12)  # r2 theta
    assert out.force == pytest.approx(op.blocked_force * (1 - 10e-6 / out.free_travel), rel=1e-12)
    # the beam compression is E A delta / L less the r1 theta the yoke lets each end move
    theta = 10e-6 / act.yoke_length
    assert out.axial_force == pytest.approx(op.force - act.youngs_modulus * act.area * act.offset * theta / act.length,
                                            rel=1e-12)
    assert out.buckling_load == pytest.approx(4 * math.pi**2 * act.youngs_modulus * act.inertia
                                              / (2 * act.length) ** 2, rel=1e-14)


def test_vbeam_without_gap_and_friction_is_the_latch_as_a_load_spring():
    """gap 0, mu 0: the latch is a plain spring kl on the V-beam, and at the minimum current the
    module's own load line (operate with load_stiffness = kl) stops exactly at r - di."""
    act = VBeamActuator()
    check = reset_check(D2, act, mu=0.0, gap=0.0, peak_temperature_limit=1600.0)
    req = check.requirement
    vp = act.operate(check.min_current, load_stiffness=req.kl)
    assert vp.displacement == pytest.approx(req.deflection, rel=1e-6)
    assert vp.output_force == pytest.approx(req.force, rel=1e-6)


@pytest.mark.parametrize("name", list(ACTUATORS))
def test_margin_flips_sign_at_the_brentq_current(name):
    check = reset_check(D2, name, mu=0.3, peak_temperature_limit=1600.0, check_buckling=False)
    i = check.min_current
    assert math.isfinite(i) and i > 0
    assert check.at_minimum is not None
    assert check.at_minimum.force == pytest.approx(check.requirement.force, rel=1e-6)
    assert abs(check.margin_at(i)) < 1e-6
    assert check.margin_at(i * (1 - 1e-6)) < 0 < check.margin_at(i * (1 + 1e-6))
    assert check.resettable and check.reset_margin > 0 and check.current_margin > 0


@pytest.mark.parametrize("name", list(ACTUATORS))
def test_margin_is_zero_when_the_current_limit_is_the_minimum(name):
    first = reset_check(D2, name, mu=0.3, peak_temperature_limit=1600.0, check_buckling=False)
    at = reset_check(D2, name, mu=0.3, peak_temperature_limit=1600.0, check_buckling=False,
                     current_limit=first.min_current * (1 + 1e-9))
    below = reset_check(D2, name, mu=0.3, peak_temperature_limit=1600.0, check_buckling=False,
                        current_limit=first.min_current * (1 - 1e-4))
    assert at.resettable and 0 <= at.reset_margin < 1e-5
    assert not below.resettable and below.limited_by == "current_limit" and below.reset_margin < 0
    assert below.min_current == pytest.approx(first.min_current, rel=1e-9)  # found past the limit too


def test_temperature_limit_sets_the_allowed_current():
    check = reset_check(D2, "vbeam-thesis", mu=0.3, peak_temperature_limit="plastic-onset")
    assert check.peak_temperature_limit == PLASTIC_LIMIT
    assert reset_check(D2, "vbeam-thesis", mu=0.3, peak_temperature_limit=PLASTIC_LIMIT) == check
    assert check.at_allowed.peak_temperature == pytest.approx(PLASTIC_LIMIT, rel=1e-9)
    # the V-beam needs more heat than 550 C for 28 um of stroke: refused, but the minimum is reported
    assert not check.resettable and check.limited_by == "peak_temperature_limit"
    assert check.min_peak_temperature > PLASTIC_LIMIT and check.reset_margin < 0
    assert check.above_plastic_onset


def test_the_default_limit_is_the_melting_point_and_the_model_edge_bounds_the_allowed_current():
    """By default (Sections 3.3, 4.8.1: melting and buckling limit a thermal actuator) the
    allowed current is the model's edge: just below melting, the largest current it solves."""
    from latchopt.actuators.reset import MELTING_LIMIT

    check = reset_check(D2, "vbeam-thesis", mu=0.3)
    assert check.peak_temperature_limit == MELTING_LIMIT == 1687.0
    assert check.resettable and check.limited_by == "" and check.above_plastic_onset
    assert 1400 < check.at_allowed.peak_temperature < MELTING_LIMIT
    with pytest.raises(InputError):  # 1 % past the edge the model melts
        VBeamActuator().operate(check.allowed_current * 1.01)
    assert check.min_current < check.allowed_current


def test_no_drive_resets_the_v_beam_below_the_uniform_temperature_bound():
    """min_peak_any_drive: the uniform beam at the reset's expansion. Its Eq 4.62 expansion is
    the need; every steady operating point that resets has a hotter peak; and the bound does
    not depend on the heat path (resistivity, gas pressure) but on the mechanics."""
    from latchopt.actuators.materials import silicon_expansion

    act = VBeamActuator()
    check = reset_check(D2, act, mu=0.3)
    req = check.requirement
    need = act.expansion_for(req.force, req.travel)
    T = check.min_peak_any_drive
    assert float(silicon_expansion(T)) * (T - 298.0) * act.segment_length == pytest.approx(need, rel=1e-9)
    # the steady point at the minimum current delivers exactly that expansion, with a hotter peak
    at = act.operate(check.min_current)
    assert at.expansion == pytest.approx(need, rel=1e-6)
    assert at.max_temperature > T > at.mean_temperature - 10
    for other in (act.replace(resistivity=3.344e-5), act.replace(pressure=10.0)):
        assert reset_check(D2, other, mu=0.3).min_peak_any_drive == pytest.approx(T, rel=1e-12)
    assert T > PLASTIC_LIMIT  # the thesis' device, reset 93 times, cannot have stayed below 550 C
    # a constant alpha: the closed form T_inf + need / (alpha L/2)
    fixed = act.replace(expansion_coefficient=3e-6)
    assert fixed.uniform_temperature_for(need) == pytest.approx(298.0 + need / (3e-6 * act.segment_length))
    assert math.isnan(reset_check(D2, "rotational-thesis", mu=0.3).min_peak_any_drive)  # V-beam only


def test_power_limit_binds():
    check = reset_check(D2, "rotational-thesis", mu=0.3, power_limit=0.1)
    assert check.limited_by == "power_limit"
    assert check.at_allowed.power == pytest.approx(0.1, rel=1e-9)
    assert check.min_power > 0.1


def test_buckling_is_part_of_the_verdict_only_when_asked():
    on = reset_check(D2, "rotational-thesis", mu=0.3)
    off = reset_check(D2, "rotational-thesis", mu=0.3, check_buckling=False)
    assert on.min_current == off.min_current
    assert on.buckling_ratio > 1  # the slender beams buckle (Section 2.2: reset needed stabilisation)
    assert not on.resettable and on.limited_by == "buckling"
    assert off.resettable


def test_more_friction_needs_more_current():
    currents = [reset_check(D2, "rotational-thesis", mu=mu, check_buckling=False).min_current
                for mu in (0.0, 0.3, 0.8)]
    assert currents[0] < currents[1] < currents[2]


def test_registry_and_instances_agree():
    assert actuator_named("vbeam-thesis") is ACTUATORS["vbeam-thesis"]
    by_name = reset_check(D2, "rotational-thesis", mu=0.3)
    by_instance = reset_check(D2, RotationalActuator(), mu=0.3)
    assert by_name.min_current == by_instance.min_current
    assert by_name.actuator_name == "rotational-thesis" and by_instance.actuator_name is None


# ---- bad input -------------------------------------------------------------------------------
@pytest.mark.parametrize("call, match", [
    (lambda: reset_requirement(D2, -0.1), "mu"),
    (lambda: reset_check(D2, "vbeam-thesis", mu=-1), "mu"),
    (lambda: reset_check(D2, "vbeam-thesis", mu=math.nan), "mu"),
    (lambda: reset_check(D2, "ac-motor", mu=0.3), "unknown actuator 'ac-motor'; known actuators: rotational-thesis"),
    (lambda: actuator_named(3), "unknown actuator 3"),
    (lambda: reset_check(D2, object(), mu=0.3), "actuator must be"),
    (lambda: reset_check(D2, "vbeam-thesis", mu=0.3, current_limit=0), "current_limit"),
    (lambda: reset_check(D2, "vbeam-thesis", mu=0.3, current_limit=-1e-3), "current_limit"),
    (lambda: reset_check(D2, "vbeam-thesis", mu=0.3, power_limit=0.0), "power_limit"),
    (lambda: reset_check(D2, "vbeam-thesis", mu=0.3, peak_temperature_limit=-5), "peak_temperature_limit"),
    (lambda: reset_check(D2, "vbeam-thesis", mu=0.3, peak_temperature_limit=298.0), "peak_temperature_limit"),
    (lambda: reset_check(D2, "vbeam-thesis", mu=0.3, gap=-1e-6), "gap"),
    (lambda: reset_check(D2, "vbeam-thesis", mu=0.3, check_buckling="yes"),  # type: ignore[arg-type]
     "check_buckling"),
    (lambda: reset_requirement("design2"), "design must be a SensorDesign"),  # type: ignore[arg-type]
])
def test_bad_input_is_one_line(call, match):
    with pytest.raises(InputError, match=match) as info:
        call()
    assert "\n" not in str(info.value)


def test_mu_is_required_by_the_check():
    with pytest.raises(TypeError):
        reset_check(D2, "vbeam-thesis")  # type: ignore[call-arg]


@pytest.mark.parametrize("fraction", [1.0, 0.8, 0.5, 0.25])
def test_the_push_point_meets_an_integrated_cantilever(fraction):
    """A push at a from the anchor against the friction at the tip: the closed form against the
    cantilever's curvature M(x) / EI integrated twice (scipy), the push found so the tip moves
    by r - di."""
    from scipy.integrate import cumulative_trapezoid

    d = SensorDesign.named("design2")
    req = reset_requirement(d, 0.6, push_point=fraction * d.ll)
    ll, a, f = d.ll, fraction * d.ll, 0.6 * req.preload  # the friction stays at the tip
    ei = req.kl * ll**3 / 3
    x = np.linspace(0.0, ll, 200_001)

    def deflection(p_push: float, f_tip: float) -> np.ndarray:
        moment = p_push * np.clip(a - x, 0.0, None) - f_tip * (ll - x)  # about the section at x
        slope = cumulative_trapezoid(moment / ei, x, initial=0.0)
        return cumulative_trapezoid(slope, x, initial=0.0)

    unit, friction_only = deflection(1.0, 0.0), deflection(0.0, f)
    p_push = (req.deflection - friction_only[-1]) / unit[-1]  # linear in P: the tip at r - di
    assert req.friction_force == pytest.approx(f * 2 * ll**3 / (a**2 * (3 * ll - a)), rel=1e-12)
    assert req.force == pytest.approx(p_push, rel=1e-8)
    at_a = np.interp(a, x, p_push * unit + friction_only)
    assert req.push_deflection == pytest.approx(at_a, rel=1e-8)
    assert req.travel == pytest.approx(req.gap + at_a, rel=1e-8)


def test_pushing_nearer_the_anchor_takes_more_force_over_a_shorter_stroke():
    d = SensorDesign.named("design2")
    tip = reset_requirement(d, 0.3)
    assert reset_requirement(d, 0.3, push_point=d.ll) == dataclasses.replace(tip, push_point=d.ll,
                                                                            push_deflection=tip.deflection)
    near = [reset_requirement(d, 0.3, push_point=f * d.ll) for f in (0.9, 0.6, 0.3)]
    assert all(a.force < b.force and a.travel > b.travel for a, b in zip([tip, *near], near, strict=False))
    with pytest.raises(InputError, match="push_point"):
        reset_requirement(d, 0.3, push_point=2 * d.ll)
    # the V-beam is stiff: the shorter stroke lowers its floor of peak temperature
    assert (reset_check(d, "vbeam-thesis", mu=0.3, push_point=0.6 * d.ll).min_peak_any_drive
            < reset_check(d, "vbeam-thesis", mu=0.3).min_peak_any_drive)


def test_a_push_point_nearer_the_anchor_than_a_latch_width_is_refused():
    d = SensorDesign.named("design2")
    for bad in (1e-200, 1e-9, 0.5 * d.wl, "3ms", math.nan):
        with pytest.raises(InputError, match="push_point"):
            reset_requirement(d, 0.3, push_point=bad)
    assert reset_requirement(d, 0.3, push_point=d.wl).force > reset_requirement(d, 0.3).force


def test_a_reset_out_of_reach_below_melting_says_so():
    """A 30 um latch (design2's r - di needs the same 25 um at its stiff tip): the V-beam cannot
    expand so far below melting, so the floor is infinite and the plastic onset unknown."""
    from latchopt.actuators.reset import temperature_limit

    d = SensorDesign.named("design2").replace(ll=30e-6)
    c = reset_check(d, "vbeam-thesis", mu=0.3)
    assert c.limited_by == "model" and c.min_peak_any_drive == math.inf and c.above_plastic_onset is None
    assert "no drive reaches its stroke below the melting point" in c.summary()
    act = VBeamActuator()
    assert act.expansion_for("100uN", "28um") == act.expansion_for(100e-6, 28e-6)
    with pytest.raises(InputError, match="force = '100um' is a length"):
        act.expansion_for("100um", "28um")
    assert temperature_limit(" Plastic-Onset ") == PLASTIC_LIMIT
    with pytest.raises(InputError, match="not above the ambient 900 K"):
        temperature_limit("plastic-onset", ambient=900.0)
    with pytest.raises(InputError, match=r"bare number of kelvin \(900\)"):
        temperature_limit("900K")

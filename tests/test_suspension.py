"""The suspension's axial and transverse stiffness (issue 23): the unit-load closed form against
an independent finite-element frame, Eq 4.29 in the rigid-fold limit, and the axial limit."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from latchopt.model.design import TABLE_4_3_BOUNDS, SensorDesign
from latchopt.model.suspension import flexure_compliance, frame_stiffness, suspension_stiffness


def _box(name):
    lo, hi = TABLE_4_3_BOUNDS[name]
    return st.floats(lo, hi)


@settings(max_examples=40, deadline=None)
@given(_box("Lf"), _box("Wf"), st.floats(0.0, 1.5e-6))
def test_the_closed_form_is_the_finite_element_frame(Lf, Wf, bias):
    """Euler-Bernoulli frame elements are exact for end loads, so the two agree to round-off,
    in x, in y and in the (small) coupling."""
    d = SensorDesign.named("design2").replace(Lf=Lf, Wf=Wf, etch_bias=min(bias, 0.5 * Wf))
    closed = np.linalg.inv(flexure_compliance(d))[:2, :2]
    frame = frame_stiffness(d, elements_per_segment=3)
    # the thinnest as-built beams bend ~1e-10 as stiffly as the folds stretch: the frame keeps 1e-9
    # with an extended-precision residual (x86's 80-bit long double), ~1e-6 where long double is double
    rel = 1e-6 if np.finfo(np.longdouble).eps < 1e-18 else 1e-5
    assert frame[0, 0] == pytest.approx(closed[0, 0], rel=rel)
    assert frame[1, 1] == pytest.approx(closed[1, 1], rel=rel)
    assert abs(frame[0, 1] - closed[0, 1]) <= rel * closed[0, 0]


def test_rigid_folds_give_eq_4_29_and_no_moment_arm_gives_the_beams_in_tension():
    d = SensorDesign.named("design2")
    rigid = suspension_stiffness(d, fold_width=2e-3)  # folds 100 x the beams' width: rigid
    assert rigid.axial == pytest.approx(d.lumped().k, rel=1e-6) == rigid.eq_4_29
    flat = suspension_stiffness(d, fold_width=2e-3, fold_gap=1e-9 - d.Wf)  # a 1 nm pitch: no moment arm
    assert flat.transverse == pytest.approx(flat.beams_in_tension, rel=1e-3)


def test_design2_is_tens_of_times_stiffer_across_than_along():
    s = suspension_stiffness(SensorDesign.named("design2"))
    assert s.axial == pytest.approx(s.eq_4_29, rel=0.05)  # the drawn folds add ~2 % compliance
    assert 10 < s.ratio < 100 and s.transverse < 0.01 * s.beams_in_tension  # bending, not tension
    thin = suspension_stiffness(SensorDesign.named("design2").replace(etch_bias=1e-6))
    assert thin.transverse < s.transverse and thin.axial < s.axial

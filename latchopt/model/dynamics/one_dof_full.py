"""The single-factor 1DOF model under the whole-shock ("full") criterion: a cheap fidelity.

The 2DOF "full" event (:mod:`.kernel`) resolves the latch's contact oscillation (~12 MHz),
~40,000 steps near the threshold. Here the latch is slaved to the mass, as in the 1DOF
models of A.2.2 (``latchfr``, single factor of Eq 4.13; :func:`.field.one_dof_force`), and
the event is followed to its end as under "full": reversal, stick and release of the mass
against the latches while the pulse lasts. No contact oscillation, so a few hundred steps.

Model. State (y, v). With sin th = (ybar - y)/2r and the slaved latch deflection
x = 2r cos th - r - di (Eq 4.13's geometry; x > 0 exactly when y > yc), the quasi-static latch
(m x'' neglected) balances kl x = N (cos th - s mu sin th), where s = sgn(u) = sgn(v) because
dx/dy = tan th > 0. The two latches push back on the mass with

    R_s(y) = 2 N (sin th + s mu cos th) = 2 kl x (sin th + s mu cos th) / (cos th - s mu sin th),

for s = +1 twice A.2.2's F1 with the single factor (its y'' = a - k y/M - 2 F1/M). Then

    M y'' = M a(t) - k y - c v - R_s(y)    (in contact, y > yc; R = 0 off contact)

and a mass at rest in contact sticks while R_-(y) <= M a(t) - k y <= R_+(y) (Coulomb, as
the 2DOF "full" event's ``mass_direction``). The frictionless part 2 kl x tan th is the
gradient of the latches' energy kl x^2 (two springs kl x^2/2), and R_+ > R_0 > R_-, so
friction only dissipates: after the pulse, E = M v^2/2 + k y^2/2 + kl x^2 below the energy
at ybar, k ybar^2/2 + kl (r - di)^2, proves the mass never latches (the 2DOF kernel's
SETTLED_ENERGY argument). Latched: y reaches ybar.

A latch that self-locks (cos th <= mu sin th while the mass pushes forward) makes R_+
infinite, as for the 1DOF first-stop models: the run ends "failed".

Off the axis (issue 23; :mod:`latchopt.model.off_axis`). A shock at an angle in the plane
drives the model with its axial part, and its transverse part moves the mass across the
motion by u(t) = M a_transverse(t) / k_across (:mod:`latchopt.model.suspension`), quasi-statically
(the transverse mode, 1-3 kHz, is well above a ms pulse's content). The latch it moves towards
then sits at the offset di - u, the other at di + u: x_i = 2r cos th - r - d_i, each pushing
with its own kl x_i (sin th + s mu cos th) / (cos th - s mu sin th) while x_i > 0, and contact
starts where the first one is met. On the axis (P_TRAVEL = 0) every function takes the axial
arithmetic itself, so an angle of 0 is the axial event bit for bit. After the pulse u = 0:
the energy proof is the axial one.

Integration: Dormand-Prince 5(4) with error control (rtol, atol on y and v), the step never
crossing a pulse breakpoint; events (contact entered/left, v = 0, release, latched) located by
the Illinois method on the cubic Hermite interpolant of the step, which is then re-taken to
the event.
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import compiled, compiled_inline
from ..pulses import pulse_shape
from .field import P_AMP, P_CMASS, P_DI, P_K, P_KL, P_M, P_MU, P_R, P_TPULSE, P_TRAVEL, P_YBAR, P_YC

# outcomes (result vector slot R1_OUTCOME)
OUT1_LATCHED = 1
OUT1_NOT_LATCHED = 2  # proven by the energy after the pulse
OUT1_TIMED_OUT = 3  # still undecided at t_end (counted as not latched)
OUT1_FAILED = 4  # self-locking latch or step underflow

R1_OUTCOME = 0
R1_T_CONTACT = 1
R1_T_END = 2
R1_Y_END = 3
R1_V_END = 4
R1_Y_MAX = 5  # largest travel at a step end before latching (m)
R1_V_MIN = 6  # slowest forward speed in contact before latching (m/s)
R1_STEPS = 7
R1_STICKS = 8
R1_REVERSALS = 9
R1_FAILURE = 10  # FAIL1_* code, 0 unless failed
R1_PEAK_FORCE = 11  # largest R_s / 2 (N): one latch's force along the travel, as the 1DOF first-stop F1
N1_RESULT = 12

FAIL1_SELF_LOCK = 1
FAIL1_STEP_BUDGET = 2
FAIL1_UNDERFLOW = 3
#: why a run failed, by FAIL1_* code
FAILURES = {FAIL1_SELF_LOCK: "the slaved latch self-locks (cos th <= mu sin th) with the mass pushing on",
            FAIL1_STEP_BUDGET: "step budget exhausted", FAIL1_UNDERFLOW: "step size underflow"}

# event kinds; each switching function is > 0 while the mode holds
_EV_LATCH = 0  # ybar - y (in contact, sliding)
_EV_ENTER = 1  # yc - y (off contact)
_EV_LEAVE = 2  # y - yc (in contact, sliding)
_EV_REVERSE = 3  # s v (in contact, sliding)
_EV_FORWARD = 4  # R_+ - D (stuck)
_EV_BACK = 5  # D - R_- (stuck)

#: accuracy of the 1DOF "full" event. Ten times tighter (rtol 1e-9, atol 1e-13 m) moves the
#: Design 2 threshold by 6e-7 of itself (tests/test_one_dof_full.py checks 1e-5), far inside
#: the 0.01 g precision of the searches; a run costs ~0.1 ms.
RTOL = 1e-7
ATOL_POSITION = 1e-11  # m; against a travel ybar of ~150 um and a latch engagement r - di of ~25 um
ATOL_VELOCITY = 1e-6  # m/s
MAX_STEP_FRACTION = 1e-2  # x pulse duration: the step cap during the pulse
MAX_STEP_PERIODS = 1e-2  # x 1/f_n: the step cap after it, where the pulse no longer sets the scale
END_PERIODS = 20.0  # undecided runs end at pulse end + 20 / f_n, "timed out" (not latched)

_SAFETY = 0.9
_LOCATE_ITERATIONS = 80
_LOCATE_XTOL = 1e-12  # fraction of the step


@compiled_inline
def _one_latch(y, s, d, p):
    """kl x (sin th + s mu cos th) / (cos th - s mu sin th) (N): one slaved latch at offset d (m)."""
    r = p[P_R]
    sn = (p[P_YBAR] - y) / (2.0 * r)
    if sn >= 1.0:
        return 0.0
    if sn < -1.0:
        sn = -1.0
    cs = math.sqrt(1.0 - sn * sn)
    x = 2.0 * r * cs - r - d
    if x <= 0.0:
        return 0.0
    mu = p[P_MU] * s
    den = cs - mu * sn
    if den <= 0.0:
        return math.inf
    return p[P_KL] * x * (sn + mu * cs) / den


@compiled
def resistance(y, s, p):
    """R_s(y) (N): the two slaved latches' force on the mass sliding with sgn(v) = s; 0 off contact.
    (Twice one latch's: a factor 2 scales every rounding exactly, so this is 2 kl x (...) / den.)"""
    return 2.0 * _one_latch(y, s, p[P_DI], p)


@compiled
def transverse_travel(t, p, pulse):
    """u(t) (m): the mass's quasi-static travel across the motion under an off-axis shock, in
    phase with the drive (P_TRAVEL x the axial acceleration); 0 on the axis."""
    if p[P_TRAVEL] == 0.0:
        return 0.0
    a, _ = pulse_shape(t, pulse[0], pulse[1], pulse[2], pulse[3])
    return p[P_TRAVEL] * p[P_AMP] * a


@compiled
def _off_axis_resistance(t, y, s, p, pulse):
    """R_s (N) off the axis: the two latches at offsets di - u(t) (the one the mass moves
    towards) and di + u(t)."""
    u = transverse_travel(t, p, pulse)
    return _one_latch(y, s, p[P_DI] - u, p) + _one_latch(y, s, p[P_DI] + u, p)


@compiled
def _off_axis_onset(t, p, pulse):
    """The travel (m) where the first latch, at offset di - |u(t)|, is met off the axis."""
    r = p[P_R]
    q = r + p[P_DI] - abs(transverse_travel(t, p, pulse))
    return p[P_YBAR] - math.sqrt(max(4.0 * r * r - q * q, 0.0))


# The off-axis work stays out of line: the right-hand side, the step's force record and the event
# functions branch on P_TRAVEL once and call it, so the axial code is what it was (bench_model.py:
# a 1dof-single threshold 1.02-1.03 x c320701's, against 1.3-1.5 x with the offsets inlined).
@compiled_inline
def resistance_at(t, y, s, p, pulse):
    """R_s (N) at time t: :func:`resistance` on the axis (the same arithmetic), else
    :func:`_off_axis_resistance`."""
    if p[P_TRAVEL] == 0.0:
        return resistance(y, s, p)
    return _off_axis_resistance(t, y, s, p, pulse)


@compiled_inline
def contact_onset(t, p, pulse):
    """The travel (m) where the first latch is met at time t: P_YC on the axis, else
    :func:`_off_axis_onset`."""
    if p[P_TRAVEL] == 0.0:
        return p[P_YC]
    return _off_axis_onset(t, p, pulse)


@compiled
def self_locks(y, p):
    """Whether the slaved latch self-locks at travel y: cos th <= mu sin th (R_+ infinite)."""
    sn = (p[P_YBAR] - y) / (2.0 * p[P_R])
    if sn >= 1.0 or sn <= -1.0:
        return False
    return math.sqrt(1.0 - sn * sn) - p[P_MU] * sn <= 0.0


@compiled
def latch_energy(y, p):
    """kl x^2 (J): the two slaved latches' spring energy at travel y."""
    r = p[P_R]
    sn = (p[P_YBAR] - y) / (2.0 * r)
    if sn >= 1.0 or sn <= -1.0:
        return 0.0
    x = 2.0 * r * math.sqrt(1.0 - sn * sn) - r - p[P_DI]
    return p[P_KL] * x * x if x > 0.0 else 0.0


@compiled
def _drive(t, y, p, pulse):
    """D = M a(t) - k y (N): what a stuck mass must hold against the latches."""
    a, _ = pulse_shape(t, pulse[0], pulse[1], pulse[2], pulse[3])
    return p[P_M] * p[P_AMP] * a - p[P_K] * y


@compiled
def _accel(t, y, v, contact, s, p, pulse):
    """y'' (m/s^2) in the mode (contact, s); 0 when stuck."""
    if contact == 1 and s == 0:
        return 0.0
    a, _ = pulse_shape(t, pulse[0], pulse[1], pulse[2], pulse[3])
    f = p[P_M] * p[P_AMP] * a - p[P_K] * y - p[P_CMASS] * v
    if contact == 1:  # resistance_at spelled out: inlined it cost the axial event ~20 % (bench_model)
        f -= resistance(y, s, p) if p[P_TRAVEL] == 0.0 else _off_axis_resistance(t, y, s, p, pulse)
    return f / p[P_M]


@compiled
def _step(t, y, v, h, contact, s, p, pulse):
    """One Dormand-Prince 5(4) step: (y1, v1, error estimate of y, of v). Never taken stuck: the
    driver holds a stuck mass itself."""
    k1y = v
    k1v = _accel(t, y, v, contact, s, p, pulse)
    y2 = y + h * (k1y / 5.0)
    v2 = v + h * (k1v / 5.0)
    k2y = v2
    k2v = _accel(t + h / 5.0, y2, v2, contact, s, p, pulse)
    y3 = y + h * (3.0 / 40.0 * k1y + 9.0 / 40.0 * k2y)
    v3 = v + h * (3.0 / 40.0 * k1v + 9.0 / 40.0 * k2v)
    k3y = v3
    k3v = _accel(t + 0.3 * h, y3, v3, contact, s, p, pulse)
    y4 = y + h * (44.0 / 45.0 * k1y - 56.0 / 15.0 * k2y + 32.0 / 9.0 * k3y)
    v4 = v + h * (44.0 / 45.0 * k1v - 56.0 / 15.0 * k2v + 32.0 / 9.0 * k3v)
    k4y = v4
    k4v = _accel(t + 0.8 * h, y4, v4, contact, s, p, pulse)
    y5 = y + h * (19372.0 / 6561.0 * k1y - 25360.0 / 2187.0 * k2y + 64448.0 / 6561.0 * k3y - 212.0 / 729.0 * k4y)
    v5 = v + h * (19372.0 / 6561.0 * k1v - 25360.0 / 2187.0 * k2v + 64448.0 / 6561.0 * k3v - 212.0 / 729.0 * k4v)
    k5y = v5
    k5v = _accel(t + 8.0 / 9.0 * h, y5, v5, contact, s, p, pulse)
    y6 = y + h * (9017.0 / 3168.0 * k1y - 355.0 / 33.0 * k2y + 46732.0 / 5247.0 * k3y + 49.0 / 176.0 * k4y
                  - 5103.0 / 18656.0 * k5y)
    v6 = v + h * (9017.0 / 3168.0 * k1v - 355.0 / 33.0 * k2v + 46732.0 / 5247.0 * k3v + 49.0 / 176.0 * k4v
                  - 5103.0 / 18656.0 * k5v)
    k6y = v6
    k6v = _accel(t + h, y6, v6, contact, s, p, pulse)
    y1 = y + h * (35.0 / 384.0 * k1y + 500.0 / 1113.0 * k3y + 125.0 / 192.0 * k4y - 2187.0 / 6784.0 * k5y
                  + 11.0 / 84.0 * k6y)
    v1 = v + h * (35.0 / 384.0 * k1v + 500.0 / 1113.0 * k3v + 125.0 / 192.0 * k4v - 2187.0 / 6784.0 * k5v
                  + 11.0 / 84.0 * k6v)
    k7y = v1
    k7v = _accel(t + h, y1, v1, contact, s, p, pulse)
    ey = h * (71.0 / 57600.0 * k1y - 71.0 / 16695.0 * k3y + 71.0 / 1920.0 * k4y - 17253.0 / 339200.0 * k5y
              + 22.0 / 525.0 * k6y - 1.0 / 40.0 * k7y)
    ev = h * (71.0 / 57600.0 * k1v - 71.0 / 16695.0 * k3v + 71.0 / 1920.0 * k4v - 17253.0 / 339200.0 * k5v
              + 22.0 / 525.0 * k6v - 1.0 / 40.0 * k7v)
    return y1, v1, ey, ev


@compiled
def _hermite(theta, h, y0, v0, a0, y1, v1, a1):
    """(y, v) at t0 + theta h on the cubic Hermite interpolant of y (v its derivative)."""
    t2 = theta * theta
    t3 = t2 * theta
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = t3 - 2.0 * t2 + theta
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = t3 - t2
    y = h00 * y0 + h10 * h * v0 + h01 * y1 + h11 * h * v1
    # v on the Hermite interpolant of v (a its derivative)
    v = h00 * v0 + h10 * h * a0 + h01 * v1 + h11 * h * a1
    return y, v


@compiled
def _off_axis_event_value(ev, t, y, v, s, p, pulse):
    """:func:`_event_value` off the axis: the contact onset and the resistance at time t."""
    if ev == _EV_LATCH:
        return p[P_YBAR] - y
    if ev == _EV_ENTER:
        return contact_onset(t, p, pulse) - y
    if ev == _EV_LEAVE:
        return y - contact_onset(t, p, pulse)
    if ev == _EV_REVERSE:
        return s * v
    if ev == _EV_FORWARD:
        return resistance_at(t, y, 1, p, pulse) - _drive(t, y, p, pulse)
    return _drive(t, y, p, pulse) - resistance_at(t, y, -1, p, pulse)  # _EV_BACK


@compiled
def _event_value(ev, t, y, v, s, p, pulse):
    if p[P_TRAVEL] != 0.0:  # out of line: the axial events stay as small as they were (they are hot)
        return _off_axis_event_value(ev, t, y, v, s, p, pulse)
    if ev == _EV_LATCH:
        return p[P_YBAR] - y
    if ev == _EV_ENTER:
        return p[P_YC] - y
    if ev == _EV_LEAVE:
        return y - p[P_YC]
    if ev == _EV_REVERSE:
        return s * v
    if ev == _EV_FORWARD:
        return resistance(y, 1, p) - _drive(t, y, p, pulse)
    return _drive(t, y, p, pulse) - resistance(y, -1, p)  # _EV_BACK


@compiled
def _locate(ev, t0, h, y0, v0, a0, y1, v1, a1, s, p, pulse, b_end=1.0):
    """Fraction theta in (0, b_end] of the step where event ``ev`` turns <= 0 (Illinois method on
    the interpolant); <= 0 at ``b_end`` by the caller's check."""
    a = 0.0
    ga = _event_value(ev, t0, y0, v0, s, p, pulse)
    b = b_end
    if b_end < 1.0:
        yb, vb = _hermite(b_end, h, y0, v0, a0, y1, v1, a1)
        gb = _event_value(ev, t0 + b_end * h, yb, vb, s, p, pulse)
    else:
        gb = _event_value(ev, t0 + h, y1, v1, s, p, pulse)
    side = 0
    for _ in range(_LOCATE_ITERATIONS):
        if b - a <= _LOCATE_XTOL:
            break
        c = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
        if not (a < c < b):
            c = 0.5 * (a + b)
        yc, vc = _hermite(c, h, y0, v0, a0, y1, v1, a1)
        gc = _event_value(ev, t0 + c * h, yc, vc, s, p, pulse)
        if gc <= 0.0:
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
    return b


@compiled
def _slide_after_stop(t, y, p, pulse):
    """Mass at rest in contact: +1 (pushed forward past R_+), -1 (pushed back past R_-) or 0 (sticks)."""
    d = _drive(t, y, p, pulse)
    if d > resistance_at(t, y, 1, p, pulse):
        return 1
    if d < resistance_at(t, y, -1, p, pulse):
        return -1
    return 0


@compiled
def simulate_one_dof_full(p, pulse, breaks, rtol, atol_y, atol_v, hmax, t_end, max_steps, hmax_after=0.0):
    """Integrate one shock event of the single-factor 1DOF model under "full"; the result vector (R1_*).

    ``hmax`` caps the step during the pulse, ``hmax_after`` (if larger) after it, where only the
    suspension's own period sets the scale."""
    res = np.zeros(N1_RESULT)
    res[R1_T_CONTACT] = np.nan
    res[R1_Y_MAX] = -np.inf
    res[R1_V_MIN] = np.inf
    t = 0.0
    y = 0.0
    v = 0.0
    contact = 0
    s = 1
    h = min(hmax, 1e-6)
    h_cap = hmax
    nb = 0
    steps = 0
    e_latch = 0.5 * p[P_K] * p[P_YBAR] * p[P_YBAR] + p[P_KL] * (p[P_R] - p[P_DI]) ** 2
    while True:
        if t >= t_end:
            res[R1_OUTCOME] = OUT1_TIMED_OUT
            break
        if steps > max_steps:
            res[R1_OUTCOME] = OUT1_FAILED
            res[R1_FAILURE] = FAIL1_STEP_BUDGET
            break
        if contact == 1 and s == 1 and self_locks(y, p):
            res[R1_OUTCOME] = OUT1_FAILED
            res[R1_FAILURE] = FAIL1_SELF_LOCK
            break
        h_cap = hmax if t < p[P_TPULSE] else max(hmax, hmax_after)
        hit = False
        while nb < breaks.shape[0] and breaks[nb] <= t:
            nb += 1
        if nb < breaks.shape[0] and t + h >= breaks[nb]:
            h = breaks[nb] - t
            hit = True
        if contact == 1 and s == 0:
            # stuck: nothing moves; the step only has to land on the release
            h = min(h, 5e-4 * p[P_TPULSE]) if t < p[P_TPULSE] else h
            y1 = y
            v1 = 0.0
            err = 0.0
        else:
            y1, v1, e_y, e_v = _step(t, y, v, h, contact, s, p, pulse)
            sy = atol_y + rtol * max(abs(y), abs(y1))
            sv = atol_v + rtol * max(abs(v), abs(v1))
            err = math.sqrt(0.5 * ((e_y / sy) ** 2 + (e_v / sv) ** 2))
            if not (err <= 1.0):
                fac = _SAFETY * err ** -0.2 if math.isfinite(err) else 0.1
                h *= max(0.1, fac)
                if not (t + h > t):
                    res[R1_OUTCOME] = OUT1_FAILED
                    res[R1_FAILURE] = FAIL1_UNDERFLOW
                    break
                continue
        # earliest event in the step
        a0 = _accel(t, y, v, contact, s, p, pulse)
        a1 = _accel(t + h, y1, v1, contact, s, p, pulse)
        first = -1
        theta = 2.0
        if contact == 0:
            evs = (_EV_ENTER, -1, -1)
        elif s == 0:
            evs = (_EV_FORWARD, _EV_BACK, -1)
        else:
            evs = (_EV_LATCH, _EV_LEAVE, _EV_REVERSE)
        for ev in evs:
            if ev < 0:
                continue
            if _event_value(ev, t + h, y1, v1, s, p, pulse) <= 0.0:
                th = _locate(ev, t, h, y, v, a0, y1, v1, a1, s, p, pulse)
                if th < theta:
                    theta = th
                    first = ev
        if first == _EV_REVERSE and s == 1:
            # the mass may have passed ybar and come back inside the step: its farthest point is
            # the reversal, where the step's end sign of ybar - y does not look
            y_rev, v_rev = _hermite(theta, h, y, v, a0, y1, v1, a1)
            if y_rev >= p[P_YBAR]:
                theta = _locate(_EV_LATCH, t, h, y, v, a0, y1, v1, a1, s, p, pulse, theta)
                first = _EV_LATCH
        if first >= 0 and theta < 1.0:
            h_ev = theta * h
            if contact == 1 and s == 0:
                y1 = y
                v1 = 0.0
            else:
                y1, v1, _, _ = _step(t, y, v, h_ev, contact, s, p, pulse)
            h_used = h_ev
            hit = False
        else:
            h_used = h
        t += h_used
        y = y1
        v = v1
        steps += 1
        if y > res[R1_Y_MAX]:
            res[R1_Y_MAX] = y
        if contact == 1:
            sf = s if s != 0 else 1
            f_one = 0.5 * (resistance(y, sf, p) if p[P_TRAVEL] == 0.0 else _off_axis_resistance(t, y, sf, p, pulse))
            if f_one > res[R1_PEAK_FORCE]:
                res[R1_PEAK_FORCE] = f_one
            if s == 1 and v < res[R1_V_MIN]:
                res[R1_V_MIN] = v
        # next step size (events restart it small, as the mode changes the field)
        if first < 0:
            if err > 0.0:
                h = h_used * min(5.0, _SAFETY * err ** -0.2)
            else:
                h = h_used * 5.0 if not hit else max(h_used, 1e-7)
            h = min(h, h_cap)
        if first == _EV_LATCH:
            res[R1_OUTCOME] = OUT1_LATCHED
            break
        if first == _EV_ENTER:
            contact = 1
            s = 1
            if math.isnan(res[R1_T_CONTACT]):
                res[R1_T_CONTACT] = t
            y = contact_onset(t, p, pulse)
            h = min(h, 1e-7)
        elif first == _EV_LEAVE:
            contact = 0
            y = contact_onset(t, p, pulse)
        elif first == _EV_REVERSE:
            v = 0.0
            res[R1_REVERSALS] += 1.0
            s = _slide_after_stop(t, y, p, pulse)
            if s == 0:
                res[R1_STICKS] += 1.0
            h = min(h, 1e-7)
        elif first == _EV_FORWARD:
            s = 1
            h = 1e-8
        elif first == _EV_BACK:
            s = -1
            h = 1e-8
        if t >= p[P_TPULSE] and first < 0:
            e = 0.5 * p[P_M] * v * v + 0.5 * p[P_K] * y * y + latch_energy(y, p)
            if e < e_latch:
                res[R1_OUTCOME] = OUT1_NOT_LATCHED
                break
    res[R1_T_END] = t
    res[R1_Y_END] = y
    res[R1_V_END] = v
    res[R1_STEPS] = steps
    return res

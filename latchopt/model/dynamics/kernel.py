"""Compiled event driver for one shock event (numba, ``cache=True``).

Everything here takes plain float arrays; the readable driver is :mod:`latchopt.model.dynamics.simulate`.
The kernel is three modules, in the manner of scipy's ``integrate/_ivp``:

* :mod:`.field`: the model (thesis Appendix A.2.5; Eq 4.16-4.26), the right-hand side,
  its analytic Jacobian, the contact geometry and the friction laws, and the parameter
  vector layout (``P_*``), the phases, models and criteria;
* :mod:`.rodas`: one RODAS4 step, its error norm, the step-size control, the dense output;
* this module: the phases and events of the shock event, and the result vector (``R_*``).

Events. The right-hand side is piecewise smooth; its switches are located as events rather
than stepped across: contact lost/regained (delta = 0), latch velocity reversal (u = 0) with
a Coulomb stick/slip decision (the converged limit of MATLAB's chattering sign(u)), stick
release, pulse breakpoints (steps never cross them), and the terminal thesis events
y = ybar rising (latched), v = 0 falling (stopped), t = T + 1/f_n (timed out).
Each event is located on a cubic Hermite interpolant of the step (Illinois method),
and the step is then re-taken to the event time, so every step integrates a smooth field.

Driver (``simulate_event``), per trial step: stop at the end time (timed out) or when the
step budget is spent (failed, ``FAIL_STEP_BUDGET``); clip the step to the next pulse
breakpoint or the end time (``clip_step``); take a RODAS4 step. A rejected step shrinks
(``step_factor``); one that shrinks until t + h == t ends the run (failed,
``FAIL_STEP_UNDERFLOW``). An accepted step: find the earliest switching function that turned
(``earliest_event``); take a grazing switch with the whole step (``grazing_step``) or
re-take the step to the event; keep the extremes (``track_extremes``); propose the next step
(``propose_step``); apply the event (``finish`` for latched / stopped, ``switch_mode`` for
the mode changes).


Speed. The numba conventions (numpy's error model, IR inlining, views without an owner,
the keep-alive) are described once in :mod:`latchopt.model.compiled`; here they are used so:
the switching-function helpers, called at every step end and in every event-location
iteration, and the driver's small phase helpers are inlined, because a call costs more than
their arithmetic; the Rosenbrock step is not (see :mod:`.rodas`). The driver hands its
callees, inlined or not, views without an owner of its inputs, result vector and scratch
arrays, so no reference count is touched per call.
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import compiled, compiled_inline, keep_alive, unowned, unowned2
from .field import (
    CRITERION_FULL,
    MODEL_2DOF,
    P_CRITERION,
    P_DI,
    P_HMAX,
    P_K,
    P_KC,
    P_KL,
    P_M,
    P_MAXSTEPS,
    P_ML,
    P_MODEL,
    P_MU,
    P_POST,
    P_R,
    P_TEND,
    P_TPOST,
    P_TPULSE,
    P_YBAR,
    P_YC,
    PHASE_CONTACT,
    PHASE_POST_LATCH,
    PHASE_PRE_CONTACT,
    contact_terms,
    latch_forces,
    latch_sign,
    mass_direction,
    mass_forces,
    mass_sign,
    one_dof_force,
    penetration,
    rhs,
    slide_direction,
    stick_tolerance,
)
from .rodas import hermite, propose_step, rodas_step, step_factor

# outcomes
OUT_LATCHED = 1
OUT_STOPPED = 2
OUT_TIMEOUT = 3
OUT_FAILED = 4  # the reason is in R_FAILURE
OUT_NOT_LATCHED = 5  # criterion "full": proven unable to latch; the proof is in R_REASON

# failure reasons (R_FAILURE; 0 unless the outcome is OUT_FAILED)
FAIL_STEP_BUDGET = 1  # steps + rejected steps exceeded P_MAXSTEPS
FAIL_STEP_UNDERFLOW = 2  # a rejected step shrank until t + h == t

# why a "full" run could stop not latched (R_REASON; see ``cannot_latch``)
SETTLED_NO_CONTACT = 1  # pulse over, free mass orbit cannot reach the latch's reach
SETTLED_ENERGY = 2  # pulse over, total energy below the spring energy at ybar
SETTLED_JAMMED = 3  # pulse over, mass and latch both stuck in contact: a static state

# result vector layout
R_OUTCOME = 0
R_T_CONTACT = 1
R_T_END = 2  # time of the deciding event (latch, stop, timeout, failure)
R_Y_END = 3
R_V_END = 4
R_MAX_BOUNCE = 5
R_PEAK_FORCE = 6
R_STEPS = 7
R_REJECTED = 8
R_EVENTS = 9
R_CONTACT_LOSSES = 10
R_STICKS = 11
R_V_MIN = 12  # smallest mass velocity at a step end in the contact phase
R_FAILURE = 13  # FAIL_* code, 0 unless failed
R_Y_MAX = 14  # largest travel at a step end (the margin of a "full" run that does not latch)
R_REASON = 15  # SETTLED_* code of a "full" run that does not latch
R_MASS_STICKS = 16  # times the mass stuck against the latch ("full")
R_MASS_REVERSALS = 17  # mass velocity reversals in contact ("full")
N_RESULT = 18

# ---- step caps and event location ------------------------------------------------------
_H_FIRST = 1e-6  # s, first trial step; the controller grows it within a few steps (hmax 20 us)
_H_CONTACT = 1e-9  # s, step cap on entering or regaining contact: ~1 % of the contact-mode
# period (sqrt(kc/m), 12-16 MHz), so the first step resolves the onset of the contact force
_H_POST_LATCH = 1e-7  # s, step cap on latching: ~1 % of the period of the mass on the latch's
# back (kaxial, ~100 kHz for Design 2)
_STUCK_STEP_FRACTION = 5e-4  # x pulse duration: step cap while the mass is stuck during the pulse
# (a release missed inside one step needs the amplitude within ~(pi h / 2T)^2 / 2 = 3e-7 of it)
_REST_SPEED = 1e-9  # m/s: a latch this slow moves < 1 fm per us, far below any length scale
_MAX_GRAZES = 8  # consecutive switches at one step start before the whole step is taken
GRAZING_INTERVAL = 1e-14  # s: a switch located this close after the step start is the
# residual of the switch just taken (~1e-7 of the contact-mode period, far above rounding of t)
_CONTACT_PROBE = 1e-9  # x r (m): push of the mass that decides the latch's first motion;
# below the penetration scale (pm to 0.2 nm, see Tolerances), far above the rounding of y
_LOCATE_XTOL = 1e-13  # event location stops when the bracket is this fraction of the step
_LOCATE_BISECTIONS = 60  # 2^-60 < _LOCATE_XTOL: sign-only bisection always reaches the tolerance
_LOCATE_ITERATIONS = 100  # a guard: the Illinois method converges superlinearly, and stops on
# _LOCATE_XTOL (or an exact zero) long before

# event kinds (switching functions, oriented so that "fine" is > 0)
EV_LATCH = 0  # ybar - y
EV_STOP = 1  # v (first-stop rule only: terminal)
EV_CONTACT_START = 2  # yc - y (pre-contact)
EV_LOSS = 3  # delta (in contact)
EV_REGAIN = 4  # -delta (out of contact)
EV_REVERSAL = 5  # sx * u (latch sliding in contact)
EV_SLIP = 6  # mu F sin - |N| (latch stuck)
EV_MASS_REVERSAL = 7  # sy * v (mass sliding in contact; "full")
EV_MASS_SLIP = 8  # 2 mu F cos - |N_m| (mass stuck; "full"; depends on t through a(t))
N_EVENTS = 9


@compiled_inline
def event_value(ev, t, s, p, pulse):
    y = s[0]
    if ev == EV_LATCH:
        return p[P_YBAR] - y
    if ev == EV_STOP:
        return s[1]
    if ev == EV_CONTACT_START:
        return p[P_YC] - y
    if ev == EV_LOSS:
        return penetration(y, s[2], p)
    if ev == EV_REGAIN:
        return -penetration(y, s[2], p)
    if ev == EV_SLIP:
        n, ff = latch_forces(y, s[2], p)
        return ff + stick_tolerance(p) - abs(n)
    if ev == EV_MASS_SLIP:
        n, bound = mass_forces(t, s, p, pulse)
        return bound + 2.0 * stick_tolerance(p) - abs(n)
    return 0.0  # EV_REVERSAL, EV_MASS_REVERSAL handled by the caller (need sx, sy)


@compiled_inline
def oriented_value(ev, t, s, sx, sy, p, pulse):
    if ev == EV_REVERSAL:
        return sx * s[3]
    if ev == EV_MASS_REVERSAL:
        return sy * s[1]
    return event_value(ev, t, s, p, pulse)


@compiled
def locate(ev, sx, sy, t0, h, s0, f0, s1, f1, p, pulse, tmp, b_end=1.0):
    """Fraction theta in (0, b_end] of the step where the oriented switching function turns <= 0.

    The function is > 0 at the start by construction (a value of the wrong sign there is
    the residual of a switch just taken and is ignored), and <= 0 at ``b_end``. Illinois
    method on the interpolant; t0 is the step start (the mass release depends on a(t)).
    """
    a = 0.0
    ga = oriented_value(ev, t0, s0, sx, sy, p, pulse)
    b = b_end
    if b_end < 1.0:
        hermite(b_end, h, s0, f0, s1, f1, tmp)
        gb = oriented_value(ev, t0 + b_end * h, tmp, sx, sy, p, pulse)
    else:
        gb = oriented_value(ev, t0 + h, s1, sx, sy, p, pulse)
    if not ga > 0.0:
        # residual of a previous switch: bisect on sign only
        for _ in range(_LOCATE_BISECTIONS):
            mid = 0.5 * (a + b)
            hermite(mid, h, s0, f0, s1, f1, tmp)
            if oriented_value(ev, t0 + mid * h, tmp, sx, sy, p, pulse) > 0.0:
                a = mid
            else:
                b = mid
            if b - a < _LOCATE_XTOL:
                break
        return b
    side = 0
    for _ in range(_LOCATE_ITERATIONS):
        if b - a < _LOCATE_XTOL:
            break
        c = b - gb * (b - a) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        hermite(c, h, s0, f0, s1, f1, tmp)
        gc = oriented_value(ev, t0 + c * h, tmp, sx, sy, p, pulse)
        if gc > 0.0:
            a = c
            ga = gc
            if side == 1:
                gb *= 0.5
            side = 1
        else:
            b = c
            gb = gc
            if side == -1:
                ga *= 0.5
            side = -1
            if gc == 0.0:
                break
    return b


# ---- trajectory buffer --------------------------------------------------------------------
@compiled
def _record(buf, n, t, s, f_n, phase):
    if n >= buf.shape[0]:
        new = np.empty((buf.shape[0] * 2, buf.shape[1]))
        for i in range(buf.shape[0]):
            for j in range(buf.shape[1]):
                new[i, j] = buf[i, j]
        buf = new
    buf[n, 0] = t
    buf[n, 1] = s[0]
    buf[n, 2] = s[1]
    buf[n, 3] = s[2]
    buf[n, 4] = s[3]
    buf[n, 5] = f_n
    buf[n, 6] = phase
    return buf, n + 1


@compiled
def _normal_force(phase, contact, s, p):
    if phase != PHASE_CONTACT:
        return 0.0
    if p[P_MODEL] != MODEL_2DOF:
        return one_dof_force(s[0], p)
    if contact == 0:
        return 0.0
    d = penetration(s[0], s[2], p)
    if d <= 0.0:
        return 0.0
    return contact_terms(s[0], s[2], p)[4]


# ---- driver phases --------------------------------------------------------------------------
@compiled_inline
def clip_step(t, h, t_end, breaks, nb):
    """(nb, h, hit_stop): the trial step cut so it never crosses a pulse breakpoint or t_end.

    ``nb`` is the index of the next breakpoint after t; ``hit_stop`` says the step ends on it
    (or on t_end).
    """
    while nb < breaks.shape[0] and breaks[nb] <= t:
        nb += 1
    t_stop = t_end
    if nb < breaks.shape[0] and breaks[nb] < t_stop:
        t_stop = breaks[nb]
    if t + h >= t_stop:
        return nb, t_stop - t, True
    return nb, h, False


@compiled_inline
def event_active(ev, phase, contact, sx, sy, moving, p):
    """Whether switching function ``ev`` can switch in the mode (phase, contact, sx, sy)."""
    full = p[P_CRITERION] == CRITERION_FULL
    if ev == EV_STOP:
        # first-stop: v = 0 only counts falling, once the mass has started to move;
        # "full" has no stop event: v = 0 is smooth off contact, EV_MASS_REVERSAL in it
        return moving and not full and phase != PHASE_POST_LATCH
    if phase == PHASE_PRE_CONTACT:
        return ev == EV_CONTACT_START
    if phase == PHASE_CONTACT:
        if ev == EV_LATCH:
            return True
        if p[P_MODEL] != MODEL_2DOF:
            return False
        if contact == 1:
            if ev == EV_MASS_REVERSAL:
                return full and sy != 0
            if ev == EV_MASS_SLIP:
                return full and sy == 0
            return ev == EV_LOSS or (ev == EV_REVERSAL and sx != 0) or (ev == EV_SLIP and sx == 0)
        return ev == EV_REGAIN
    return False


@compiled_inline
def earliest_event(phase, contact, sx, sy, moving, t, h, s0, f0, s1, f1, p, pulse, tmp):
    """Which switching functions turned in the accepted step (s0, f0) -> (s1, f1) of length h.

    Returns (first, theta_first, first_term, theta_term): the earliest event and its
    fraction of the step, and the earliest terminal one (latched or stopped); -1 and 2.0
    where there is none. ``tmp`` is scratch.
    """
    first = -1
    theta_first = 2.0
    first_term = -1
    theta_term = 2.0
    for ev in range(N_EVENTS):
        if not event_active(ev, phase, contact, sx, sy, moving, p):
            continue
        if oriented_value(ev, t + h, s1, sx, sy, p, pulse) > 0.0:
            continue
        theta = locate(ev, sx, sy, t, h, s0, f0, s1, f1, p, pulse, tmp, 1.0)
        if theta < theta_first:
            theta_first = theta
            first = ev
        if (ev == EV_LATCH or ev == EV_STOP) and theta < theta_term:
            theta_term = theta
            first_term = ev
    if first_term == EV_STOP or (first == EV_MASS_REVERSAL and first_term < 0):
        # The mass may have passed ybar (or yc, before contact) and turned back inside
        # this step: a crossing invisible at the step ends, but not at the turning point.
        theta_turn = theta_term if first_term == EV_STOP else theta_first
        cross = EV_LATCH if phase == PHASE_CONTACT else EV_CONTACT_START
        hermite(theta_turn, h, s0, f0, s1, f1, tmp)
        if event_value(cross, t + theta_turn * h, tmp, p, pulse) <= 0.0:
            theta = locate(cross, sx, sy, t, h, s0, f0, s1, f1, p, pulse, tmp, theta_turn)
            if theta <= theta_first:
                theta_first = theta
                first = cross
            if phase == PHASE_CONTACT:
                theta_term = theta
                first_term = EV_LATCH
            else:
                first_term = -1
    return first, theta_first, first_term, theta_term


@compiled_inline
def is_contact_switch(ev):
    """Contact lost/regained, latch or mass reversal or stick release: the events that can graze."""
    return (ev == EV_LOSS or ev == EV_REGAIN or ev == EV_REVERSAL or ev == EV_SLIP
            or ev == EV_MASS_REVERSAL or ev == EV_MASS_SLIP)


@compiled_inline
def grazing_step(t, s0, f0, s1, phase, sx, sy, p, pulse):
    """Accept the whole step across a grazing switch; the mode comes from its end state.

    Grazing: a switch located within GRAZING_INTERVAL of the step start, a residual of the
    previous one. Both sides of delta = 0 are the same continuous field and the friction
    jump is ~mu F with F ~ 0 here, so the whole step is taken and the mode set from its end
    state instead of chattering through zero-length steps. Copies s1 to s0, sets f0 = rhs at
    (t, s0) in the new mode and returns (contact, sx, sy).
    """
    for i in range(4):
        s0[i] = s1[i]
    d_end = penetration(s0[0], s0[2], p)
    contact = 1 if d_end > 0.0 else 0
    if contact == 1:
        sx = latch_sign(s0, p)
        if sx == 0:
            s0[3] = 0.0
        if p[P_CRITERION] == CRITERION_FULL:
            sy = mass_sign(t, s0, p, pulse)
            if sy == 0:
                s0[1] = 0.0
    rhs(t, s0, phase, contact, sx, sy, p, pulse, f0)
    return contact, sx, sy


@compiled_inline
def track_extremes(phase, contact, s, f_n, bounce, p, res):
    """Bookkeeping of an accepted step ending at s with normal force f_n.

    Keeps the slowest contact-phase velocity, the largest travel and the peak contact force
    in ``res``; returns the depth of the current loss of contact (``bounce``, updated out
    of contact).
    """
    if s[0] > res[R_Y_MAX] and phase != PHASE_POST_LATCH:
        res[R_Y_MAX] = s[0]
    if phase == PHASE_CONTACT and s[1] < res[R_V_MIN]:
        res[R_V_MIN] = s[1]
    if phase == PHASE_CONTACT and p[P_MODEL] == MODEL_2DOF:
        if contact == 1:
            if f_n > res[R_PEAK_FORCE]:
                res[R_PEAK_FORCE] = f_n
        else:
            dd = -penetration(s[0], s[2], p)
            if dd > bounce:
                bounce = dd
    elif phase == PHASE_CONTACT:
        fcur = one_dof_force(s[0], p)
        if fcur > res[R_PEAK_FORCE]:
            res[R_PEAK_FORCE] = fcur
    return bounce


@compiled_inline
def passive_contact(s, p):
    """Whether the contact at s dissipates energy whichever way the mass moves.

    The field's energy balance (E as in ``cannot_latch``): dE/dt = M a v - c v^2
    - 2 mu F (cos |v| + sin |u|) - 2 kl_eff delta sin v. The last term is the part of the
    mass' contact force, (kl_eff + kc) delta (Eq 4.22-4.24), that the latch does not feel
    back (it sees kc delta, Eq 4.25-4.26): only kc delta derives from the contact
    potential kc delta^2 / 2. With the mass sliding back it can feed energy, at most
    2 kl_eff delta sin |v|, less than the friction it slides against, 2 mu F cos |v|,
    whenever mu (kl_eff + kc) cos >= kl_eff sin. That holds up to contact angles of
    ~87 deg at mu = 0.1 (kc is ~1e5 kl_eff); checked at every contact step end after the pulse.
    """
    delta, sn, cs, kle, _ = contact_terms(s[0], s[2], p)
    if delta <= 0.0:
        return True
    return p[P_MU] * (kle + p[P_KC]) * cs >= kle * sn


@compiled_inline
def latch_at_rest(s, p):
    """A sliding latch that has come to rest in all but rounding: |u| < _REST_SPEED and its
    drive held by static friction, |N| <= mu F sin to within the force of a rounding-level
    penetration, kc x _REST_ULPS ulps of 2r (delta = 2r - D cancels ~9 digits at a 0.1 nm
    penetration, so N carries that error).

    Seen with the mass stuck on the latch's tip after the pulse: the latch ends on the edge
    of its friction cone, N = mu F sin to rounding, so its acceleration is zero and its speed
    (~1e-14 m/s) never reaches the u = 0 that would stick it.
    """
    if abs(s[3]) >= _REST_SPEED:
        return False
    n, ff = latch_forces(s[0], s[2], p)
    return abs(n) <= ff + stick_tolerance(p)


@compiled_inline
def cannot_latch(t, s, phase, contact, sx, sy, passive, p):
    """SETTLED_* reason why the mass can never latch from (t, s), or 0 if that is not proven.

    Only after the pulse (a = 0 for t > P_TPULSE, any pulse kind), where the field is
    autonomous and nothing but the contact feeds the mass:

    * SETTLED_NO_CONTACT, off contact: the mass and the latch are decoupled oscillators
      with energies that damping can only lower, E_m = M v^2/2 + k y^2/2 and
      kl x^2/2 + m u^2/2. The mass reaches at most Y = sqrt(2 E_m / k); the latch swings
      at most A = sqrt(x^2 + m u^2 / kl) toward it (0 before the first contact), so the
      earliest contact is at y_touch = ybar - sqrt(4 r^2 - (r + di - A)^2) (the delta = 0
      geometry of Eq 4.20). Y < y_touch: no contact ever again, so no latching.
    * SETTLED_ENERGY, off contact: latching needs y = ybar, where the total energy
      E = E_m + 2 (kl x^2/2 + m u^2/2) + 2 kc delta+^2/2 is at least k ybar^2 / 2. After
      the pulse E can only fall while every contact is passive (``passive_contact``): so
      E < k ybar^2 / 2 now means never.
    * SETTLED_JAMMED: mass and latch both stuck in contact: every derivative is zero and,
      with a = 0, neither release function changes: the state is static for ever. A latch
      that still slides at a speed below _REST_SPEED with its drive inside the friction cone
      counts as stuck (``latch_at_rest``).
    """
    if t < p[P_TPULSE]:
        return 0
    if phase == PHASE_POST_LATCH:
        return 0
    y = s[0]
    v = s[1]
    if phase == PHASE_CONTACT and contact == 1:
        if sy == 0 and (sx == 0 or latch_at_rest(s, p)):
            return SETTLED_JAMMED
        return 0
    e_mass = 0.5 * p[P_M] * v * v + 0.5 * p[P_K] * y * y
    x = 0.0
    u = 0.0
    if phase == PHASE_CONTACT:
        x = s[2]
        u = s[3]
    amp = math.sqrt(x * x + p[P_ML] * u * u / p[P_KL])
    r = p[P_R]
    q_min = max(r + p[P_DI] - amp, 0.0)
    y_touch = p[P_YBAR] - math.sqrt(max(4.0 * r * r - q_min * q_min, 0.0))
    if y_touch > 0.0 and e_mass < 0.5 * p[P_K] * y_touch * y_touch:
        return SETTLED_NO_CONTACT
    if passive and e_mass + p[P_KL] * x * x + p[P_ML] * u * u < 0.5 * p[P_K] * p[P_YBAR] * p[P_YBAR]:
        return SETTLED_ENERGY
    return 0


@compiled_inline
def finish(res, outcome, t, y, v):
    """Record the deciding event: outcome and (t, y, v) there."""
    res[R_OUTCOME] = outcome
    res[R_T_END] = t
    res[R_Y_END] = y
    res[R_V_END] = v


@compiled_inline
def fail(res, reason, t, y, v):
    """Record a failed integration: its FAIL_* reason and the state (t, y, v) it reached."""
    finish(res, OUT_FAILED, t, y, v)
    res[R_FAILURE] = reason


@compiled_inline
def switch_mode(ev, t, s, f, phase, contact, sx, sy, bounce, p, pulse, res):
    """The mode after non-terminal event ``ev`` at (t, s) (for EV_LATCH: into the post-latch phase).

    Sets f = rhs at (t, s) in the new mode (and u = 0 at a reversal); counts losses of
    contact and sticks, and records the contact time and the largest bounce in ``res``.
    Returns (phase, contact, sx, sy, bounce, h_cap): the new mode, the depth of the current
    loss of contact, and a cap on the next trial step (inf if none).
    """
    h_cap = math.inf
    if ev == EV_LATCH:
        phase = PHASE_POST_LATCH
        contact = 0
        h_cap = _H_POST_LATCH
    elif ev == EV_CONTACT_START:
        phase = PHASE_CONTACT
        res[R_T_CONTACT] = t
        sy = 1  # the mass arrives moving forward
        if p[P_MODEL] == MODEL_2DOF:
            contact = 1
            # the latch is at rest: decide its motion with a probe of the push to come
            probe = s.copy()
            probe[0] += _CONTACT_PROBE * p[P_R]
            sx = slide_direction(probe, p)
            if sx == 0:
                res[R_STICKS] += 1.0
        h_cap = _H_CONTACT
    elif ev == EV_LOSS:
        contact = 0
        res[R_CONTACT_LOSSES] += 1.0
        bounce = 0.0
    elif ev == EV_REGAIN:
        contact = 1
        if bounce > res[R_MAX_BOUNCE]:
            res[R_MAX_BOUNCE] = bounce
        sx = latch_sign(s, p)
        if p[P_CRITERION] == CRITERION_FULL:
            sy = mass_sign(t, s, p, pulse)
            if sy == 0:
                s[1] = 0.0
                res[R_MASS_STICKS] += 1.0
        h_cap = _H_CONTACT
    elif ev == EV_REVERSAL:
        s[3] = 0.0
        sx = slide_direction(s, p)
        if sx == 0:
            res[R_STICKS] += 1.0
    elif ev == EV_SLIP:
        n_drive, _ = latch_forces(s[0], s[2], p)
        sx = 1 if n_drive > 0.0 else -1
    elif ev == EV_MASS_REVERSAL:
        s[1] = 0.0
        res[R_MASS_REVERSALS] += 1.0
        sy = mass_direction(t, s, p, pulse)
        if sy == 0:
            res[R_MASS_STICKS] += 1.0
    elif ev == EV_MASS_SLIP:
        n_mass, _ = mass_forces(t, s, p, pulse)
        sy = 1 if n_mass > 0.0 else -1
    rhs(t, s, phase, contact, sx, sy, p, pulse, f)
    return phase, contact, sx, sy, bounce, h_cap


# ---- driver -------------------------------------------------------------------------------
@compiled
def simulate_event(p_in, pulse_in, breaks_in, record):
    """Integrate one shock event. Returns (result vector, trajectory rows [t y v x u F phase]).

    ``pulse_in`` is (kind, duration, times, shape) as ``pulses.pulse_shape`` takes them (a
    tuple: numba passes its members as separate arguments, at no cost).
    """
    # Unowned views also for the arrays the inlined helpers take: IR inlining keeps the
    # reference counting of an owned array argument at every inlined call.
    p = unowned(p_in, 0, p_in.shape[0])
    ts_in, shape_in = pulse_in[2], pulse_in[3]
    pulse = (pulse_in[0], pulse_in[1], unowned(ts_in, 0, ts_in.shape[0]), unowned(shape_in, 0, shape_in.shape[0]))
    breaks = unowned(breaks_in, 0, breaks_in.shape[0])
    result = np.zeros(N_RESULT)  # returned at the end, which keeps it alive for its view
    res = unowned(result, 0, N_RESULT)  # counters and extremes accumulate here
    res[R_T_CONTACT] = np.nan
    res[R_V_MIN] = np.inf
    res[R_Y_MAX] = -np.inf
    buf = np.empty((1024 if record else 1, 7))
    nrec = np.int64(0)
    work = np.zeros(7 * 4 + 14 * 4)  # scratch, owned here, kept alive to the end (see latchopt.model.compiled)
    ipiv = np.zeros(4, dtype=np.int64)
    s0 = unowned(work, 0, 4)
    s1 = unowned(work, 4, 4)
    f0 = unowned(work, 8, 4)
    f1 = unowned(work, 12, 4)
    tmp = unowned(work, 16, 4)  # also the driver's scratch for event location
    # the RODAS4 step's work arrays (see rodas.rodas_step): stages, matrix, pivots, Jacobian, f_t
    scratch = (unowned2(work, 28, 6, 4), unowned2(work, 52, 4, 4), unowned(ipiv, 0, 4), unowned2(work, 68, 4, 4),
               unowned(work, 24, 4), tmp, unowned(work, 20, 4))

    t = 0.0
    phase = np.int64(PHASE_PRE_CONTACT)
    contact = np.int64(0)
    sx = np.int64(0)
    sy = np.int64(1)  # mass friction sign; stays +1 under the first-stop rule
    full = p[P_CRITERION] == CRITERION_FULL
    passive = True  # every contact after the pulse dissipated (see passive_contact)
    hmax = p[P_HMAX]
    h = min(_H_FIRST, hmax)
    nb = 0  # next pulse breakpoint index
    steps = 0
    rejected = 0
    events = 0
    bounce = 0.0  # depth of the current loss of contact
    rhs(t, s0, phase, contact, sx, sy, p, pulse, f0)
    if record:
        buf, nrec = _record(buf, nrec, t, s0, 0.0, phase)
    max_steps = int(p[P_MAXSTEPS])
    moving = False  # the mass has moved forward (v > 0) at a step end
    grazes = 0  # consecutive mode switches at a step start ("full")
    retry: bool | np.bool_ = np.bool_(False)  # the next trial starts from the same point as the last (rejected) one
    while True:
        t_end = p[P_TPOST] if phase == PHASE_POST_LATCH else p[P_TEND]
        if t >= t_end:
            if phase != PHASE_POST_LATCH:
                finish(res, OUT_TIMEOUT, t, s0[0], s0[1])
            break
        if steps + rejected > max_steps:
            fail(res, FAIL_STEP_BUDGET, t, s0[0], s0[1])
            break
        if sy == 0 and t < p[P_TPULSE]:
            # a stuck mass is released by a(t): near its peak the release function can dip
            # below zero and back inside one step, unseen at the step ends, so steps stay short
            h = min(h, _STUCK_STEP_FRACTION * p[P_TPULSE])
        nb, h, hit_stop = clip_step(t, h, t_end, breaks, nb)
        err = rodas_step(t, s0, f0, h, phase, contact, sx, sy, p, pulse, s1, scratch, retry)
        retry = False
        if not (err <= 1.0):
            rejected += 1
            retry = True  # same (t, s0, mode): the Jacobian is still valid
            h *= step_factor(err)
            if not (t + h > t):
                fail(res, FAIL_STEP_UNDERFLOW, t, s0[0], s0[1])
                break
            continue
        t1 = t + h
        f_end = rhs(t1, s1, phase, contact, sx, sy, p, pulse, f1)  # F_N at s1
        first, theta, first_term, theta_term = earliest_event(phase, contact, sx, sy, moving, t, h, s0, f0, s1, f1,
                                                              p, pulse, tmp)
        if first >= 0 and theta * h < GRAZING_INTERVAL:
            if first_term >= 0:
                # a grazing switch at the step start never hides a terminal event in the step
                first = first_term
                theta = theta_term
            elif full and is_contact_switch(first) and grazes < _MAX_GRAZES:
                # "full": the step started on the far side of the switch (a located switch
                # lands within the location tolerance of it), so switch the mode at the
                # start and re-take the step from there. Accepting the whole step in the old
                # mode, as below, can integrate a penetrating latch without its contact
                # force when the drive turns the contact around (a sliding-back mass).
                grazes += 1
                events += 1
                phase, contact, sx, sy, bounce, h_cap = switch_mode(first, t, s0, f0, phase, contact, sx, sy,
                                                                    bounce, p, pulse, res)
                h = min(h, h_cap, _H_CONTACT)
                continue
            elif is_contact_switch(first):
                steps += 1
                if s1[1] > 0.0:
                    moving = True
                t = t1
                contact, sx, sy = grazing_step(t, s0, f0, s1, phase, sx, sy, p, pulse)
                if record:
                    buf, nrec = _record(buf, nrec, t, s0, _normal_force(phase, contact, s0, p), phase)
                continue
        if first >= 0 and theta < 1.0:
            # re-take the step to the event so the next step starts on the switching surface
            h_ev = theta * h
            err = rodas_step(t, s0, f0, h_ev, phase, contact, sx, sy, p, pulse, s1, scratch, np.bool_(True))
            t1 = t + h_ev
            f_end = rhs(t1, s1, phase, contact, sx, sy, p, pulse, f1)
            hit_stop = False
        steps += 1
        grazes = 0
        if s1[1] > 0.0:
            moving = True
        h_used = t1 - t
        bounce = track_extremes(phase, contact, s1, f_end, bounce, p, res)
        t = t1
        for i in range(4):
            s0[i] = s1[i]
            f0[i] = f1[i]
        if record:
            buf, nrec = _record(buf, nrec, t, s0, _normal_force(phase, contact, s0, p), phase)
        h = propose_step(err, h_used, h, hmax, first >= 0)

        if first >= 0:
            events += 1
            if first == EV_STOP:
                finish(res, OUT_STOPPED, t, s0[0], 0.0)
                break
            if first == EV_LATCH:  # only active in the contact phase
                finish(res, OUT_LATCHED, t, s0[0], s0[1])
                if p[P_POST] == 0.0:
                    break
            phase, contact, sx, sy, bounce, h_cap = switch_mode(first, t, s0, f0, phase, contact, sx, sy, bounce,
                                                                p, pulse, res)
            h = min(h, h_cap)
        elif hit_stop:
            # pulse breakpoint: the forcing changes smoothly-or-not here; restart the error history
            # (at the end time this is the last call, and harmless)
            rhs(t, s0, phase, contact, sx, sy, p, pulse, f0)
        if full and phase != PHASE_POST_LATCH:
            if contact == 1 and passive and t >= p[P_TPULSE] and not passive_contact(s0, p):
                passive = False
            reason = cannot_latch(t, s0, phase, contact, sx, sy, passive, p)
            if reason != 0:
                finish(res, OUT_NOT_LATCHED, t, s0[0], s0[1])
                res[R_REASON] = reason
                break
    if contact == 0 and phase == PHASE_CONTACT and bounce > res[R_MAX_BOUNCE]:
        res[R_MAX_BOUNCE] = bounce
    res[R_STEPS] = steps
    res[R_REJECTED] = rejected
    res[R_EVENTS] = events
    if keep_alive(work, ipiv):  # the owners of the unowned views live to here
        res[R_OUTCOME] = OUT_FAILED
    return result, buf[:nrec]

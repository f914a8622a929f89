"""Compiled integrator for one shock event (numba, ``cache=True``).

Everything here takes plain float arrays; the readable driver is :mod:`latchopt.dynamics.simulate`.

Model (thesis Appendix A.2.5, ``shock_init`` / ``latchfr`` / ``shock_final``; Eq 4.16-4.26):
state s = (y, v, x, u): mass travel and velocity, latch deflection and velocity.

* phase 0, pre-contact (``shock_init``): y'' = a(t) - k y/M - c v/M, latch at rest.
* phase 1, contact (``latchfr``), from the first y = yc::

      p = ybar - y, q = r + di + x, D = sqrt(p^2 + q^2), sin(th) = p/D, cos(th) = q/D
      delta = 2 r - D                                  (penetration, clamped at 0)
      kl_eff = 1 / (cos^2/kl + sin^2/kaxial),  F = (kl_eff + kc) delta+
      y'' = a - k y/M - c v/M - 2 F (sin + sgn(v) mu cos) / M
      x'' = (-kl x + kc delta+ cos - sgn(u) mu F sin) / m

  (A.2.5 divides the mass friction term by 2r - delta+, which equals D in contact.)
* phase 2, post-latch (``shock_final``, trajectories only): mass against the latch's flat
  back (kaxial below ybar, free to 170 um, kaxial beyond), damping zm = 3e-7 as printed;
  latch in free vibration with 10 % damping.
* 1DOF contact (A.2.2 ``latchfr``): latch slaved to the mass, th = asin(p/2r),
  F1 = f kl (2r cos - r - di)(sin + mu cos)/(cos - mu sin), y'' = a - k y/M - 2 F1/M,
  with f = 2 as printed ("thesis") or f = 1 (the single factor of Eq 4.13).

Numerics. The contact mode sqrt(kc/m) is 12-16 MHz while the mass moves at ~0.4 kHz,
so the stepper is RODAS4 (Hairer & Wanner, 4th order, L-stable, stiffly accurate;
coefficients as in rodas.f) with the analytic 4x4 Jacobian. The right-hand side is
piecewise smooth; its switches are located as events rather than stepped across:
contact lost/regained (delta = 0), latch velocity reversal (u = 0) with a Coulomb
stick/slip decision (the converged limit of MATLAB's chattering sign(u)), stick release,
pulse breakpoints (steps never cross them), and the terminal thesis events
y = ybar rising (latched), v = 0 falling (stopped), t = T + 1/f_n (timed out).
Each event is located on a cubic Hermite interpolant of the step (Illinois method),
and the step is then re-taken to the event time, so every step integrates a smooth field.

Speed notes (each measured on Design 2 near its threshold; 58 -> 27 ms per simulation in all).
Bit-identical: the small switching-function helpers, called at every step end and in every
event-location iteration, are inlined at numba-IR level, since a call cost more than their
arithmetic (-17 %, +6 s cold compile; inlining the Rosenbrock step as well was slower and
took 60-90 s to compile); numpy's error model drops the zero-divisor branch Python semantics
put on every division (-20 %; a zero divisor gives inf/nan, which the callers treat as a
failed trial or fall back to bisection on); the driver hands its callees scratch arrays
without an owner, so no atomic reference counting per call (-7 %, see ``_unowned``); a
rejected trial or an event re-take reuses the Jacobian. At rounding level (thresholds of 30
archived design/mu pairs unchanged to 1e-4 g; the archive test checks the committed runs):
the LU keeps its pivots inverted so the six solves per step multiply (-13 %), and the field
multiplies by 1/M, 1/m, 1/D and forms kl_eff with one division (-8 %).
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import compiled, compiled_inline, keep_alive, unowned, unowned2
from ..pulses import pulse_shape

# ---- parameter vector layout ------------------------------------------------------------
P_M = 0
P_K = 1
P_ML = 2  # latch effective mass m
P_KL = 3
P_KAX = 4
P_KC = 5
P_R = 6
P_DI = 7
P_YBAR = 8
P_YC = 9
P_MU = 10
P_CMASS = 11  # viscous damping on the mass, N s/m (Eq 4.32)
P_AMP = 12  # pulse amplitude, m/s^2
P_TEND = 13  # end of the latching simulation (T + 1/f_n), s
P_RTOL = 14
P_ATOL_POS = 15
P_ATOL_VEL = 16
P_HMAX = 17
P_MODEL = 18  # 0: 2DOF, 1: 1DOF thesis (factor 2 twice), 2: 1DOF single factor
P_POST = 19  # 1: continue after latching (post-latch phase) until P_TPOST
P_TPOST = 20
P_POST_CMASS = 21  # post-latch mass damping coefficient, N s/m
P_POST_ZETA = 22  # post-latch latch damping ratio
P_YFRAME = 23  # extension-frame stop after latching (170 um)
P_MAXSTEPS = 24
P_INV_M = 25  # 1/M, 1/m: the field multiplies (a division is ~4x a multiplication)
P_INV_ML = 26
P_KLKAX = 27  # kl * kaxial
N_PARAMS = 28

# outcomes
OUT_LATCHED = 1
OUT_STOPPED = 2
OUT_TIMEOUT = 3
OUT_FAILED = 4  # step budget exhausted

# result vector layout
R_OUTCOME = 0
R_T_CONTACT = 1
R_T_END = 2  # time of the deciding event (latch, stop, timeout)
R_Y_END = 3
R_V_END = 4
R_MAX_BOUNCE = 5
R_PEAK_FORCE = 6
R_STEPS = 7
R_REJECTED = 8
R_EVENTS = 9
R_CONTACT_LOSSES = 10
R_STICKS = 11
R_T_LOSS = 12  # time contact was lost on the final approach (nan if never)
R_V_MIN = 13  # smallest mass velocity at a step end in the contact phase
R_GRAZING = 14  # switches taken at zero step length (grazing contact, see below)
N_RESULT = 15

# RODAS4 (Hairer & Wanner 1996), in the "K-form": G K_i = f(Y_i) + sum_j C_ij/h K_j + h g_i f_t
_GAMMA = 0.25
_A21 = 1.544
_A31 = 0.9466785280815826
_A32 = 0.2557011698983284
_A41 = 3.314825187068521
_A42 = 2.896124015972201
_A43 = 0.9986419139977817
_A51 = 1.221224509226641
_A52 = 6.019134481288629
_A53 = 12.53708332932087
_A54 = -0.6878860361058950
_C21 = -5.6688
_C31 = -2.430093356833875
_C32 = -0.2063599157091915
_C41 = -0.1073529058151375
_C42 = -9.594562251023355
_C43 = -20.47028614809616
_C51 = 7.496443313967647
_C52 = -10.24680431464352
_C53 = -33.99990352819905
_C54 = 11.70890893206160
_C61 = 8.083246795921522
_C62 = -7.981132988064893
_C63 = -31.52159432874371
_C64 = 16.31930543123136
_C65 = -6.058818238834054
_AL2 = 0.386
_AL3 = 0.21
_AL4 = 0.63
_G1 = 0.25
_G2 = -0.1043
_G3 = 0.1035
_G4 = -0.3620000000000023e-01


# ---- contact geometry ---------------------------------------------------------------------
@compiled_inline
def penetration(y, x, p):
    """delta = 2r - D (m): positive when the cylinders overlap (A.2.5 ``int2``)."""
    pp = p[P_YBAR] - y
    q = p[P_R] + p[P_DI] + x
    return 2.0 * p[P_R] - math.sqrt(pp * pp + q * q)


@compiled
def contact_geometry(y, x, p):
    """(p, q, D, 1/D, sin th, cos th, delta) of the cylinder contact, lengths in m."""
    pp = p[P_YBAR] - y
    q = p[P_R] + p[P_DI] + x
    d = math.sqrt(pp * pp + q * q)
    inv_d = 1.0 / d
    return pp, q, d, inv_d, pp * inv_d, q * inv_d, 2.0 * p[P_R] - d


@compiled
def effective_latch_stiffness(sn, cs, p):
    """kl_eff = 1 / (cos^2/kl + sin^2/kaxial) (N/m), written with one division."""
    return p[P_KLKAX] / (cs * cs * p[P_KAX] + sn * sn * p[P_KL])


@compiled
def contact_terms(y, x, p):
    """(delta, sin th, cos th, kl_eff, F) with F = (kl_eff + kc) delta, unclamped."""
    _, _, _, _, s, c, delta = contact_geometry(y, x, p)
    kle = effective_latch_stiffness(s, c, p)
    return delta, s, c, kle, (kle + p[P_KC]) * delta


@compiled
def latch_forces(y, x, p):
    """(N, Ff): latch drive -kl x + kc delta cos, and the friction bound mu F sin (N)."""
    delta, s, c, kle, f = contact_terms(y, x, p)
    return -p[P_KL] * x + p[P_KC] * delta * c, p[P_MU] * f * s


@compiled
def one_dof_force(y, p):
    """F1 of A.2.2 (N) per latch times the printed factor; inf when the latch self-locks."""
    r = p[P_R]
    sn = (p[P_YBAR] - y) / (2.0 * r)
    if sn > 1.0:
        sn = 1.0
    if sn < -1.0:
        sn = -1.0
    cs = math.sqrt(1.0 - sn * sn)
    mu = p[P_MU]
    den = cs - mu * sn
    factor = 2.0 if p[P_MODEL] == 1.0 else 1.0
    if den <= 0.0:
        return math.inf
    return factor * p[P_KL] * (2.0 * r * cs - r - p[P_DI]) * (sn + mu * cs) / den


# ---- right-hand side and Jacobian -------------------------------------------------------
@compiled
def rhs(t, s, phase, contact, sx, sy, p, kind, duration, ts, shape, out):
    """ds/dt in the given mode. ``contact``/``sx``/``sy`` are frozen over a step."""
    y = s[0]
    v = s[1]
    x = s[2]
    u = s[3]
    a, _ = pulse_shape(t, kind, duration, ts, shape)
    a *= p[P_AMP]
    inv_m = p[P_INV_M]
    out[0] = v
    out[2] = u
    if phase == 0:
        out[1] = a - (p[P_K] * y + p[P_CMASS] * v) * inv_m
        out[2] = 0.0
        out[3] = 0.0
        return 0.0
    if phase == 2:
        fm = 0.0
        if y > p[P_YFRAME]:
            fm = p[P_KAX] * (y - p[P_YFRAME])
        elif y < p[P_YBAR]:
            fm = p[P_KAX] * (y - p[P_YBAR])
        out[1] = a - (p[P_K] * y + (p[P_CMASS] + p[P_POST_CMASS]) * v + 2.0 * fm) * inv_m
        cl = 2.0 * p[P_POST_ZETA] * math.sqrt(p[P_KL] * p[P_ML])
        out[3] = -(p[P_KL] * x + cl * u) * p[P_INV_ML]
        return 0.0
    if p[P_MODEL] != 0.0:
        f1 = one_dof_force(y, p)
        out[1] = a - (p[P_K] * y + p[P_CMASS] * v + 2.0 * f1) * inv_m
        out[2] = 0.0
        out[3] = 0.0
        return f1
    if contact == 0:
        out[1] = a - (p[P_K] * y + p[P_CMASS] * v) * inv_m
        out[3] = -p[P_KL] * x * p[P_INV_ML]
        return 0.0
    delta, sn, cs, kle, f = contact_terms(y, x, p)
    if delta < 0.0:
        # printed field: delta+ = max(delta, 0). The field is continuous across delta = 0
        # (F vanishes there); the contact mode only decides where the kink is located.
        delta = 0.0
        f = 0.0
    mu = p[P_MU]
    out[1] = a - (p[P_K] * y + p[P_CMASS] * v + 2.0 * f * (sn + sy * mu * cs)) * inv_m
    if sx == 0:
        out[2] = 0.0
        out[3] = 0.0
    else:
        out[3] = (-p[P_KL] * x + p[P_KC] * delta * cs - sx * mu * f * sn) * p[P_INV_ML]
    return f


@compiled
def jacobian(t, s, phase, contact, sx, sy, p, kind, duration, ts, shape, jac, ft, work):
    """Analytic d(rhs)/ds into ``jac`` (4x4) and d(rhs)/dt into ``ft``."""
    for i in range(4):
        ft[i] = 0.0
        for j in range(4):
            jac[i, j] = 0.0
    _, slope = pulse_shape(t, kind, duration, ts, shape)
    ft[1] = p[P_AMP] * slope
    inv_m = p[P_INV_M]
    inv_ml = p[P_INV_ML]
    jac[0, 1] = 1.0
    jac[1, 0] = -p[P_K] * inv_m
    jac[1, 1] = -p[P_CMASS] * inv_m
    if phase == 0:
        return
    if phase == 2:
        y = s[0]
        if y > p[P_YFRAME] or y < p[P_YBAR]:
            jac[1, 0] -= 2.0 * p[P_KAX] * inv_m
        jac[1, 1] -= p[P_POST_CMASS] * inv_m
        jac[2, 3] = 1.0
        jac[3, 2] = -p[P_KL] * inv_ml
        jac[3, 3] = -2.0 * p[P_POST_ZETA] * math.sqrt(p[P_KL] * p[P_ML]) * inv_ml
        return
    if p[P_MODEL] != 0.0:
        # 1DOF: not stiff; a central difference is ample for the Rosenbrock matrix.
        y = s[0]
        h = 1e-9 * p[P_R]
        fp = one_dof_force(y + h, p)
        fm = one_dof_force(y - h, p)
        if math.isfinite(fp) and math.isfinite(fm):
            jac[1, 0] -= (fp - fm) / h * inv_m
        return
    jac[2, 3] = 1.0
    if contact == 0:
        jac[3, 2] = -p[P_KL] * inv_ml
        return
    pp, q, _, inv_d, sn, cs, delta = contact_geometry(s[0], s[2], p)
    inv_d3 = inv_d * inv_d * inv_d
    if delta < 0.0:  # clamped: no contact force; latch free (or held, when stuck)
        if sx == 0:
            jac[2, 3] = 0.0
        else:
            jac[3, 2] = -p[P_KL] * inv_ml
        return
    kl = p[P_KL]
    kax = p[P_KAX]
    kc = p[P_KC]
    mu = p[P_MU]
    kle = effective_latch_stiffness(sn, cs, p)
    f = (kle + kc) * delta
    ds_dy = -q * q * inv_d3
    ds_dx = -pp * q * inv_d3
    dc_dy = pp * q * inv_d3
    dc_dx = pp * pp * inv_d3
    # d(kle)/ds = -kle^2 d(cos^2/kl + sin^2/kaxial)/ds
    dkle_dy = -kle * kle * 2.0 * (cs * dc_dy * kax + sn * ds_dy * kl) / p[P_KLKAX]
    dkle_dx = -kle * kle * 2.0 * (cs * dc_dx * kax + sn * ds_dx * kl) / p[P_KLKAX]
    df_dy = dkle_dy * delta + (kle + kc) * sn
    df_dx = dkle_dx * delta - (kle + kc) * cs
    hh = sn + sy * mu * cs
    jac[1, 0] -= 2.0 * (df_dy * hh + f * (ds_dy + sy * mu * dc_dy)) * inv_m
    jac[1, 2] = -2.0 * (df_dx * hh + f * (ds_dx + sy * mu * dc_dx)) * inv_m
    if sx == 0:
        jac[2, 3] = 0.0
        return
    jac[3, 0] = (kc * (sn * cs + delta * dc_dy) - sx * mu * (df_dy * sn + f * ds_dy)) * inv_ml
    jac[3, 2] = (-kl + kc * (-cs * cs + delta * dc_dx) - sx * mu * (df_dx * sn + f * ds_dx)) * inv_ml


# ---- linear algebra -----------------------------------------------------------------------
@compiled
def lu_factor4(a, piv):
    """In-place LU with partial pivoting of a 4x4 matrix. Returns False if singular."""
    n = 4
    for k in range(n):
        imax = k
        vmax = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > vmax:
                vmax = abs(a[i, k])
                imax = i
        piv[k] = imax
        if vmax == 0.0:
            return False
        if imax != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[imax, j]
                a[imax, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            a[i, k] *= inv
            for j in range(k + 1, n):
                a[i, j] -= a[i, k] * a[k, j]
        a[k, k] = inv  # stored inverted: the six solves per step multiply instead of divide
    return True


@compiled
def lu_solve4(a, piv, kk, row):
    """Solve in place for row ``row`` of ``kk`` (no row view: a view costs a refcount pair)."""
    n = 4
    for k in range(n):
        if piv[k] != k:
            tmp = kk[row, k]
            kk[row, k] = kk[row, piv[k]]
            kk[row, piv[k]] = tmp
    for i in range(n):
        acc = kk[row, i]
        for j in range(i):
            acc -= a[i, j] * kk[row, j]
        kk[row, i] = acc
    for i in range(n - 1, -1, -1):
        acc = kk[row, i]
        for j in range(i + 1, n):
            acc -= a[i, j] * kk[row, j]
        kk[row, i] = acc * a[i, i]


# ---- one RODAS4 step ----------------------------------------------------------------------
@compiled
def rodas_step(t, s0, f0, h, phase, contact, sx, sy, p, kind, duration, ts, shape, s1, kk, g, piv, jac, ft, tmp, ftmp,
               reuse_jac=False):
    """Advance (t, s0) by h; new state in s1. Returns the scaled RMS error estimate.

    ``reuse_jac``: ``jac``/``ft`` already hold the Jacobian at this (t, s0, mode), as after a
    rejected trial or when re-taking a step to an event; skips recomputing it.
    """
    if not reuse_jac:
        jacobian(t, s0, phase, contact, sx, sy, p, kind, duration, ts, shape, jac, ft, tmp)
    inv = 1.0 / (h * _GAMMA)
    for i in range(4):
        for j in range(4):
            g[i, j] = -jac[i, j]
        g[i, i] += inv
    regular = lu_factor4(g, piv)
    hinv = 1.0 / h
    # stage 1
    for i in range(4):
        kk[0, i] = f0[i] + h * _G1 * ft[i]
    lu_solve4(g, piv, kk, 0)
    # stage 2
    for i in range(4):
        tmp[i] = s0[i] + _A21 * kk[0, i]
    rhs(t + _AL2 * h, tmp, phase, contact, sx, sy, p, kind, duration, ts, shape, ftmp)
    for i in range(4):
        kk[1, i] = ftmp[i] + hinv * (_C21 * kk[0, i]) + h * _G2 * ft[i]
    lu_solve4(g, piv, kk, 1)
    # stage 3
    for i in range(4):
        tmp[i] = s0[i] + _A31 * kk[0, i] + _A32 * kk[1, i]
    rhs(t + _AL3 * h, tmp, phase, contact, sx, sy, p, kind, duration, ts, shape, ftmp)
    for i in range(4):
        kk[2, i] = ftmp[i] + hinv * (_C31 * kk[0, i] + _C32 * kk[1, i]) + h * _G3 * ft[i]
    lu_solve4(g, piv, kk, 2)
    # stage 4
    for i in range(4):
        tmp[i] = s0[i] + _A41 * kk[0, i] + _A42 * kk[1, i] + _A43 * kk[2, i]
    rhs(t + _AL4 * h, tmp, phase, contact, sx, sy, p, kind, duration, ts, shape, ftmp)
    for i in range(4):
        kk[3, i] = ftmp[i] + hinv * (_C41 * kk[0, i] + _C42 * kk[1, i] + _C43 * kk[2, i]) + h * _G4 * ft[i]
    lu_solve4(g, piv, kk, 3)
    # stage 5
    for i in range(4):
        tmp[i] = s0[i] + _A51 * kk[0, i] + _A52 * kk[1, i] + _A53 * kk[2, i] + _A54 * kk[3, i]
    rhs(t + h, tmp, phase, contact, sx, sy, p, kind, duration, ts, shape, ftmp)
    for i in range(4):
        kk[4, i] = ftmp[i] + hinv * (_C51 * kk[0, i] + _C52 * kk[1, i] + _C53 * kk[2, i] + _C54 * kk[3, i])
    lu_solve4(g, piv, kk, 4)
    # stage 6 (stiffly accurate: s1 = Y5 + K6, K6 is the error estimate)
    for i in range(4):
        tmp[i] += kk[4, i]
    rhs(t + h, tmp, phase, contact, sx, sy, p, kind, duration, ts, shape, ftmp)
    for i in range(4):
        kk[5, i] = ftmp[i] + hinv * (
            _C61 * kk[0, i] + _C62 * kk[1, i] + _C63 * kk[2, i] + _C64 * kk[3, i] + _C65 * kk[4, i]
        )
    lu_solve4(g, piv, kk, 5)
    err = 0.0
    rtol = p[P_RTOL]
    for i in range(4):
        s1[i] = tmp[i] + kk[5, i]
        atol = p[P_ATOL_POS] if (i == 0 or i == 2) else p[P_ATOL_VEL]
        sc = atol + rtol * max(abs(s0[i]), abs(s1[i]))
        e = kk[5, i] / sc
        err += e * e
    return math.sqrt(err / 4.0) if regular else math.inf


# ---- dense output (cubic Hermite) ---------------------------------------------------------
@compiled_inline
def hermite(theta, h, s0, f0, s1, f1, out):
    t2 = theta * theta
    t3 = t2 * theta
    h00 = 2 * t3 - 3 * t2 + 1
    h10 = t3 - 2 * t2 + theta
    h01 = -2 * t3 + 3 * t2
    h11 = t3 - t2
    for i in range(4):
        out[i] = h00 * s0[i] + h10 * h * f0[i] + h01 * s1[i] + h11 * h * f1[i]


# event kinds (switching functions, oriented so that "fine" is > 0)
EV_LATCH = 0  # ybar - y
EV_STOP = 1  # v
EV_CONTACT_START = 2  # yc - y (pre-contact)
EV_LOSS = 3  # delta (in contact)
EV_REGAIN = 4  # -delta (out of contact)
EV_REVERSAL = 5  # sx * u (sliding in contact)
EV_SLIP = 6  # mu F sin - |N| (stuck)
N_EVENTS = 7


@compiled_inline
def event_value(ev, s, p):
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
        return ff - abs(n)
    return 0.0  # EV_REVERSAL handled by the caller (needs sx)


@compiled_inline
def oriented_value(ev, s, sx, p):
    if ev == EV_REVERSAL:
        return sx * s[3]
    return event_value(ev, s, p)


@compiled
def locate(ev, sx, h, s0, f0, s1, f1, p, tmp, b_end=1.0):
    """Fraction theta in (0, b_end] of the step where the oriented switching function turns <= 0.

    The function is > 0 at the start by construction (a value of the wrong sign there is
    the residual of a switch just taken and is ignored), and <= 0 at ``b_end``. Illinois
    method on the interpolant.
    """
    a = 0.0
    ga = oriented_value(ev, s0, sx, p)
    b = b_end
    if b_end < 1.0:
        hermite(b_end, h, s0, f0, s1, f1, tmp)
        gb = oriented_value(ev, tmp, sx, p)
    else:
        gb = oriented_value(ev, s1, sx, p)
    if not ga > 0.0:
        # residual of a previous switch: bisect on sign only
        for _ in range(60):
            mid = 0.5 * (a + b)
            hermite(mid, h, s0, f0, s1, f1, tmp)
            if oriented_value(ev, tmp, sx, p) > 0.0:
                a = mid
            else:
                b = mid
            if b - a < 1e-13:
                break
        return b
    side = 0
    for _ in range(100):
        if b - a < 1e-13:
            break
        c = b - gb * (b - a) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        hermite(c, h, s0, f0, s1, f1, tmp)
        gc = oriented_value(ev, tmp, sx, p)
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


@compiled
def slide_direction(s, p):
    """Latch velocity sign after u = 0 in contact: +1, -1, or 0 (sticks; Coulomb/Filippov)."""
    n, ff = latch_forces(s[0], s[2], p)
    if ff < 0.0:
        ff = 0.0
    if n - ff > 0.0:
        return 1
    if n + ff < 0.0:
        return -1
    return 0


@compiled
def latch_sign(s, p):
    """Friction sign on (re)entering contact: the latch's direction of motion, or the
    Coulomb decision when it is momentarily at rest."""
    if s[3] > 0.0:
        return 1
    if s[3] < 0.0:
        return -1
    return slide_direction(s, p)


# ---- trajectory buffer --------------------------------------------------------------------
@compiled
def _record(buf, n, t, s, f_n, phase):
    if n >= buf.shape[0]:
        new = np.empty((buf.shape[0] * 2, buf.shape[1]))
        new[: buf.shape[0]] = buf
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
    if phase != 1:
        return 0.0
    if p[P_MODEL] != 0.0:
        return one_dof_force(s[0], p)
    if contact == 0:
        return 0.0
    d = penetration(s[0], s[2], p)
    if d <= 0.0:
        return 0.0
    return contact_terms(s[0], s[2], p)[4]


# ---- driver -------------------------------------------------------------------------------
@compiled
def simulate_event(p_in, kind, duration, ts_in, shape_in, breaks, record):
    """Integrate one shock event. Returns (result vector, trajectory rows [t y v x u F phase])."""
    p = unowned(p_in, 0, p_in.shape[0])
    ts = unowned(ts_in, 0, ts_in.shape[0])
    shape = unowned(shape_in, 0, shape_in.shape[0])
    res = np.zeros(N_RESULT)
    res[R_T_CONTACT] = np.nan
    res[R_T_LOSS] = np.nan
    res[R_V_MIN] = np.inf
    grazing = 0
    buf = np.empty((1024 if record else 1, 7))
    nrec = 0
    work = np.zeros(7 * 4 + 14 * 4)  # scratch, owned here, kept alive to the end (see latchopt.model.compiled)
    ipiv = np.zeros(4, dtype=np.int64)
    s0 = unowned(work, 0, 4)
    s1 = unowned(work, 4, 4)
    f0 = unowned(work, 8, 4)
    f1 = unowned(work, 12, 4)
    tmp = unowned(work, 16, 4)
    ftmp = unowned(work, 20, 4)
    ft = unowned(work, 24, 4)
    kk = unowned2(work, 28, 6, 4)
    g = unowned2(work, 52, 4, 4)
    jac = unowned2(work, 68, 4, 4)
    piv = unowned(ipiv, 0, 4)

    t = 0.0
    phase = 0
    contact = 0
    sx = 0
    sy = 1
    t_final = p[P_TEND]
    hmax = p[P_HMAX]
    h = min(1e-6, hmax)
    nb = 0  # next pulse breakpoint index
    steps = 0
    rejected = 0
    events = 0
    losses = 0
    sticks = 0
    max_bounce = 0.0
    peak = 0.0
    bounce_depth = 0.0
    rhs(t, s0, phase, contact, sx, sy, p, kind, duration, ts, shape, f0)
    if record:
        buf, nrec = _record(buf, nrec, t, s0, 0.0, phase)
    max_steps = int(p[P_MAXSTEPS])
    outcome = 0
    moving = False  # the mass has moved forward (v > 0) at a step end
    retry = False  # the next trial starts from the same point as the last (rejected) one
    while True:
        if steps + rejected > max_steps:
            outcome = OUT_FAILED
            break
        # never step across a pulse breakpoint or the end time
        while nb < breaks.shape[0] and breaks[nb] <= t:
            nb += 1
        t_stop = t_final
        if nb < breaks.shape[0] and breaks[nb] < t_stop:
            t_stop = breaks[nb]
        hit_stop = False
        if t + h >= t_stop:
            h = t_stop - t
            hit_stop = True
        if h <= 0.0:
            h = 1e-15
        err = rodas_step(t, s0, f0, h, phase, contact, sx, sy, p, kind, duration, ts, shape,
                         s1, kk, g, piv, jac, ft, tmp, ftmp, retry)
        retry = False
        if not (err <= 1.0):
            rejected += 1
            retry = True  # same (t, s0, mode): the Jacobian is still valid
            if math.isfinite(err):
                h *= max(0.2, 0.9 * err ** -0.25)
            else:
                h *= 0.1
            continue
        t1 = t + h
        f_end = rhs(t1, s1, phase, contact, sx, sy, p, kind, duration, ts, shape, f1)  # F_N at s1
        # which switching functions turned?
        first = -1
        theta_first = 2.0
        first_term = -1  # earliest terminal event (latched / stopped) in this step
        theta_term = 2.0
        for ev in range(N_EVENTS):
            active = False
            if phase == 0:
                active = ev == EV_STOP or ev == EV_CONTACT_START
            elif phase == 1:
                if ev == EV_LATCH or ev == EV_STOP:
                    active = True
                elif p[P_MODEL] == 0.0:
                    if contact == 1:
                        active = ev == EV_LOSS or (ev == EV_REVERSAL and sx != 0) or (ev == EV_SLIP and sx == 0)
                    else:
                        active = ev == EV_REGAIN
            if not active:
                continue
            if ev == EV_STOP and not moving:
                continue  # v = 0 only counts falling, once the mass has started to move
            if oriented_value(ev, s1, sx, p) > 0.0:
                continue
            theta = locate(ev, sx, h, s0, f0, s1, f1, p, tmp)
            if theta < theta_first:
                theta_first = theta
                first = ev
            if (ev == EV_LATCH or ev == EV_STOP) and theta < theta_term:
                theta_term = theta
                first_term = ev
        if first_term == EV_STOP:
            # The mass may have passed ybar (or yc, before contact) and turned back inside
            # this step: a crossing invisible at the step ends, but not at the stop point.
            cross = EV_LATCH if phase == 1 else EV_CONTACT_START
            hermite(theta_term, h, s0, f0, s1, f1, tmp)
            if event_value(cross, tmp, p) <= 0.0:
                theta = locate(cross, sx, h, s0, f0, s1, f1, p, tmp, theta_term)
                if theta <= theta_first:
                    theta_first = theta
                    first = cross
                if phase == 1:
                    theta_term = theta
                    first_term = EV_LATCH
                else:
                    first_term = -1
        if first >= 0 and theta_first * h < 1e-14 and first_term >= 0:
            # a grazing switch at the step start never hides a terminal event in the step
            first = first_term
            theta_first = theta_term
        if first >= 0 and theta_first * h < 1e-14 and (
            first == EV_LOSS or first == EV_REGAIN or first == EV_REVERSAL or first == EV_SLIP
        ):
            # Grazing: a switch located at the very start of the step (a residual of the
            # previous one). Both sides of delta = 0 are the same continuous field and the
            # friction jump is ~mu F with F ~ 0 here, so take the whole step and set the
            # mode from its end state instead of chattering through zero-length steps.
            grazing += 1
            steps += 1
            if s1[1] > 0.0:
                moving = True
            t = t1
            for i in range(4):
                s0[i] = s1[i]
            d_end = penetration(s0[0], s0[2], p)
            contact = 1 if d_end > 0.0 else 0
            if contact == 1:
                sx = latch_sign(s0, p)
                if sx == 0:
                    s0[3] = 0.0
            rhs(t, s0, phase, contact, sx, sy, p, kind, duration, ts, shape, f0)
            if record:
                buf, nrec = _record(buf, nrec, t, s0, _normal_force(phase, contact, s0, p), phase)
            continue
        if first >= 0 and theta_first < 1.0:
            # re-take the step to the event so the next step starts on the switching surface
            h_ev = theta_first * h
            err = rodas_step(t, s0, f0, h_ev, phase, contact, sx, sy, p, kind, duration, ts, shape,
                             s1, kk, g, piv, jac, ft, tmp, ftmp, True)
            t1 = t + h_ev
            f_end = rhs(t1, s1, phase, contact, sx, sy, p, kind, duration, ts, shape, f1)
            hit_stop = False
        steps += 1
        if s1[1] > 0.0:
            moving = True
        h_used = t1 - t
        # bookkeeping of the accepted step
        if phase == 1 and s1[1] < res[R_V_MIN]:
            res[R_V_MIN] = s1[1]
        if phase == 1 and p[P_MODEL] == 0.0:
            if contact == 1:
                if f_end > peak:
                    peak = f_end
            else:
                dd = -penetration(s1[0], s1[2], p)
                if dd > bounce_depth:
                    bounce_depth = dd
        elif phase == 1:
            fcur = one_dof_force(s1[0], p)
            if fcur > peak:
                peak = fcur
        t = t1
        for i in range(4):
            s0[i] = s1[i]
            f0[i] = f1[i]
        if record:
            buf, nrec = _record(buf, nrec, t, s0, _normal_force(phase, contact, s0, p), phase)
        # step-size proposal from the error of the (full) step
        if err > 0.0:
            fac = min(5.0, max(0.2, 0.9 * err ** -0.25))
        else:
            fac = 5.0
        h = min(hmax, max(h_used, h) * fac) if first < 0 else min(hmax, h)

        if first >= 0:
            events += 1
            if first == EV_LATCH:
                if phase == 1:
                    outcome = OUT_LATCHED
                    res[R_T_END] = t
                    res[R_Y_END] = s0[0]
                    res[R_V_END] = s0[1]
                    if p[P_POST] == 0.0:
                        break
                    phase = 2
                    t_final = p[P_TPOST]
                    contact = 0
                    rhs(t, s0, phase, contact, sx, sy, p, kind, duration, ts, shape, f0)
                    h = min(h, 1e-7)
                    continue
            elif first == EV_STOP:
                outcome = OUT_STOPPED
                res[R_T_END] = t
                res[R_Y_END] = s0[0]
                res[R_V_END] = 0.0
                break
            elif first == EV_CONTACT_START:
                phase = 1
                res[R_T_CONTACT] = t
                if p[P_MODEL] == 0.0:
                    contact = 1
                    sx = 0
                    # the latch is at rest: decide its motion with a probe of the push to come
                    probe = s0.copy()
                    probe[0] += 1e-9 * p[P_R]
                    sx = slide_direction(probe, p)
                    if sx == 0:
                        sticks += 1
                rhs(t, s0, phase, contact, sx, sy, p, kind, duration, ts, shape, f0)
                h = min(h, 1e-9)
            elif first == EV_LOSS:
                contact = 0
                losses += 1
                res[R_T_LOSS] = t
                bounce_depth = 0.0
                rhs(t, s0, phase, contact, sx, sy, p, kind, duration, ts, shape, f0)
            elif first == EV_REGAIN:
                contact = 1
                if bounce_depth > max_bounce:
                    max_bounce = bounce_depth
                sx = latch_sign(s0, p)
                res[R_T_LOSS] = np.nan
                rhs(t, s0, phase, contact, sx, sy, p, kind, duration, ts, shape, f0)
                h = min(h, 1e-9)
            elif first == EV_REVERSAL:
                s0[3] = 0.0
                sx = slide_direction(s0, p)
                if sx == 0:
                    sticks += 1
                rhs(t, s0, phase, contact, sx, sy, p, kind, duration, ts, shape, f0)
            elif first == EV_SLIP:
                n_drive, _ = latch_forces(s0[0], s0[2], p)
                sx = 1 if n_drive > 0.0 else -1
                rhs(t, s0, phase, contact, sx, sy, p, kind, duration, ts, shape, f0)
            continue
        if hit_stop and t >= t_final:
            if phase == 2:
                break
            outcome = OUT_TIMEOUT
            res[R_T_END] = t
            res[R_Y_END] = s0[0]
            res[R_V_END] = s0[1]
            break
        if hit_stop:
            # pulse breakpoint: the forcing changes smoothly-or-not here; restart the error history
            rhs(t, s0, phase, contact, sx, sy, p, kind, duration, ts, shape, f0)
    if contact == 0 and phase == 1 and bounce_depth > max_bounce:
        max_bounce = bounce_depth
    res[R_OUTCOME] = outcome
    res[R_MAX_BOUNCE] = max_bounce
    res[R_PEAK_FORCE] = peak
    res[R_STEPS] = steps
    res[R_REJECTED] = rejected
    res[R_EVENTS] = events
    res[R_CONTACT_LOSSES] = losses
    res[R_STICKS] = sticks
    res[R_GRAZING] = grazing
    if keep_alive(work, ipiv):  # the owners of the unowned views live to here
        res[R_OUTCOME] = OUT_FAILED
    return res, buf[:nrec]

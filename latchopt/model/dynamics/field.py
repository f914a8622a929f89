"""The field of one shock event: right-hand side, analytic Jacobian, contact and friction laws.

Compiled (numba, ``cache=True``) functions of plain float arrays, called by the RODAS4 step
(:mod:`.rodas`) and the event driver (:mod:`.kernel`); the parameter vector ``p`` is laid
out by the ``P_*`` indices below and filled by :func:`latchopt.model.dynamics.simulate.parameter_vector`.

Model (thesis Appendix A.2.5, ``shock_init`` / ``latchfr`` / ``shock_final``; Eq 4.16-4.26):
state s = (y, v, x, u): mass travel and velocity, latch deflection and velocity.

* phase 0 (``PHASE_PRE_CONTACT``, ``shock_init``): y'' = a(t) - k y/M - c v/M, latch at rest.
* phase 1 (``PHASE_CONTACT``, ``latchfr``), from the first y = yc::

      p = ybar - y, q = r + di + x, D = sqrt(p^2 + q^2), sin(th) = p/D, cos(th) = q/D
      delta = 2 r - D                                  (penetration, clamped at 0)
      kl_eff = 1 / (cos^2/kl + sin^2/kaxial),  F = (kl_eff + kc) delta+
      y'' = a - k y/M - c v/M - 2 F (sin + sgn(v) mu cos) / M
      x'' = (-kl x + kc delta+ cos - sgn(u) mu F sin) / m

  (A.2.5 divides the mass friction term by 2r - delta+, which equals D in contact.)
* phase 2 (``PHASE_POST_LATCH``, ``shock_final``, trajectories only): mass against the latch's flat
  back (kaxial below ybar, free to 170 um, kaxial beyond), damping zm = 3e-7 as printed;
  latch in free vibration with 10 % damping.
* 1DOF contact (``MODEL_1DOF_*``, A.2.2 ``latchfr``): latch slaved to the mass, th = asin(p/2r),
  F1 = f kl (2r cos - r - di)(sin + mu cos)/(cos - mu sin), y'' = a - k y/M - 2 F1/M,
  with f = 2 as printed ("thesis") or f = 1 (the single factor of Eq 4.13).

Friction is Coulomb with a frozen sign over a step (``sx`` for the latch, ``sy`` for the
mass); the stick/slip decisions at a velocity reversal (``slide_direction``,
``mass_direction``) are the converged limit of MATLAB's chattering sign(u).

Rounding. The field multiplies by 1/M, 1/m, 1/D and forms kl_eff with one division, since a
division costs several multiplications: at rounding level against the textbook formulation.
"""

from __future__ import annotations

import math

from ..compiled import compiled, compiled_inline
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
P_MODEL = 18  # MODEL_2DOF, MODEL_1DOF_THESIS or MODEL_1DOF_SINGLE
P_POST = 19  # 1: continue after latching (post-latch phase) until P_TPOST
P_TPOST = 20
P_POST_CMASS = 21  # post-latch mass damping coefficient, N s/m
P_POST_ZETA = 22  # post-latch latch damping ratio
P_YFRAME = 23  # extension-frame stop after latching (170 um)
P_MAXSTEPS = 24
P_INV_M = 25  # 1/M, 1/m: the field multiplies (a division is ~4x a multiplication)
P_INV_ML = 26
P_KLKAX = 27  # kl * kaxial
P_CRITERION = 28  # CRITERION_FIRST_STOP or CRITERION_FULL
P_TPULSE = 29  # end of the pulse (s): a(t) = 0 after it
#: an off-axis shock (1dof-single "full" only, :mod:`.one_dof_full`): the mass's transverse travel
#: (m) per m/s^2 of the axial drive, M tan(angle) / k_across; 0 on the axis
P_TRAVEL = 30
N_PARAMS = 31

# latch criteria (P_CRITERION)
CRITERION_FIRST_STOP = 0  # A.2.5: the first v = 0 (or t = T + 1/f_n) ends the run, not latched
CRITERION_FULL = 1  # the whole event, until latched or a proof that it cannot latch any more

# models (P_MODEL)
MODEL_2DOF = 0  # mass and latch, A.2.5
MODEL_1DOF_THESIS = 1  # latch slaved to the mass, A.2.2 as printed (factor 2 in F1 and in 2 F1/M)
MODEL_1DOF_SINGLE = 2  # the same with the single factor of Eq 4.13

# phases of the shock event (A.2.5 integrates each with its own ode45 call)
PHASE_PRE_CONTACT = 0  # shock_init: free spring-mass, latch at rest
PHASE_CONTACT = 1  # latchfr: from the first y = yc
PHASE_POST_LATCH = 2  # shock_final: after y = ybar, only when a trajectory is recorded

# ---- field constants ---------------------------------------------------------------------
_REST_ULPS = 8.0  # rounding allowance of the friction cone at rest, in ulps of 2r
_FD_STEP = 1e-9  # x r (m): central-difference step of the 1DOF Jacobian, which only has to
# be good enough for the Rosenbrock matrix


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
    factor = 2.0 if p[P_MODEL] == MODEL_1DOF_THESIS else 1.0
    if den <= 0.0:
        return math.inf
    return factor * p[P_KL] * (2.0 * r * cs - r - p[P_DI]) * (sn + mu * cs) / den


# ---- right-hand side and Jacobian -------------------------------------------------------
@compiled
def rhs(t, s, phase, contact, sx, sy, p, pulse, out):
    """ds/dt in the given mode. ``contact``/``sx``/``sy`` are frozen over a step; returns F_N.

    The pulse a(t) = p[P_AMP] x shape(t): ``pulse`` is the tuple (kind, duration, times, shape)
    that ``pulses.pulse_shape`` takes (times and shape: the samples of a sampled pulse).

    ``sy`` is the sign of the mass friction, sgn(v) (Eq 4.24): +1 under the first-stop rule,
    where the mass only moves forward in contact (v = 0 ends the run); under "full" also
    -1 (sliding back) or 0 (stuck against the latch: y and v held, the latch still free
    to move).
    """
    y = s[0]
    v = s[1]
    x = s[2]
    u = s[3]
    a, _ = pulse_shape(t, pulse[0], pulse[1], pulse[2], pulse[3])
    a *= p[P_AMP]
    inv_m = p[P_INV_M]
    out[0] = v
    out[2] = u
    if phase == PHASE_PRE_CONTACT:
        out[1] = a - (p[P_K] * y + p[P_CMASS] * v) * inv_m
        out[2] = 0.0
        out[3] = 0.0
        return 0.0
    if phase == PHASE_POST_LATCH:
        fm = 0.0
        if y > p[P_YFRAME]:
            fm = p[P_KAX] * (y - p[P_YFRAME])
        elif y < p[P_YBAR]:
            fm = p[P_KAX] * (y - p[P_YBAR])
        out[1] = a - (p[P_K] * y + (p[P_CMASS] + p[P_POST_CMASS]) * v + 2.0 * fm) * inv_m
        cl = 2.0 * p[P_POST_ZETA] * math.sqrt(p[P_KL] * p[P_ML])
        out[3] = -(p[P_KL] * x + cl * u) * p[P_INV_ML]
        return 0.0
    if p[P_MODEL] != MODEL_2DOF:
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
    if sy == 0:
        out[0] = 0.0
        out[1] = 0.0
    else:
        out[1] = a - (p[P_K] * y + p[P_CMASS] * v + 2.0 * f * (sn + sy * mu * cs)) * inv_m
    if sx == 0:
        out[2] = 0.0
        out[3] = 0.0
    else:
        out[3] = (-p[P_KL] * x + p[P_KC] * delta * cs - sx * mu * f * sn) * p[P_INV_ML]
    return f


@compiled
def jacobian(t, s, phase, contact, sx, sy, p, pulse, jac, ft):
    """Analytic d(rhs)/ds into ``jac`` (4x4) and d(rhs)/dt into ``ft``."""
    for i in range(4):
        ft[i] = 0.0
        for j in range(4):
            jac[i, j] = 0.0
    _, slope = pulse_shape(t, pulse[0], pulse[1], pulse[2], pulse[3])
    ft[1] = p[P_AMP] * slope
    inv_m = p[P_INV_M]
    inv_ml = p[P_INV_ML]
    jac[0, 1] = 1.0
    jac[1, 0] = -p[P_K] * inv_m
    jac[1, 1] = -p[P_CMASS] * inv_m
    if phase == PHASE_PRE_CONTACT:
        return
    if phase == PHASE_POST_LATCH:
        y = s[0]
        if y > p[P_YFRAME] or y < p[P_YBAR]:
            jac[1, 0] -= 2.0 * p[P_KAX] * inv_m
        jac[1, 1] -= p[P_POST_CMASS] * inv_m
        jac[2, 3] = 1.0
        jac[3, 2] = -p[P_KL] * inv_ml
        jac[3, 3] = -2.0 * p[P_POST_ZETA] * math.sqrt(p[P_KL] * p[P_ML]) * inv_ml
        return
    if p[P_MODEL] != MODEL_2DOF:
        # 1DOF: not stiff; a central difference is ample for the Rosenbrock matrix.
        y = s[0]
        h = _FD_STEP * p[P_R]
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
        if sy == 0:
            jac[0, 1] = 0.0
            jac[1, 0] = 0.0
            jac[1, 1] = 0.0
            ft[1] = 0.0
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
    if sy == 0:  # mass stuck: y and v held
        jac[0, 1] = 0.0
        jac[1, 0] = 0.0
        jac[1, 1] = 0.0
        ft[1] = 0.0
    else:
        smu = sy * mu
        hh = sn + smu * cs
        jac[1, 0] -= 2.0 * (df_dy * hh + f * (ds_dy + smu * dc_dy)) * inv_m
        jac[1, 2] = -2.0 * (df_dx * hh + f * (ds_dx + smu * dc_dx)) * inv_m
    if sx == 0:
        jac[2, 3] = 0.0
        return
    jac[3, 0] = (kc * (sn * cs + delta * dc_dy) - sx * mu * (df_dy * sn + f * ds_dy)) * inv_ml
    jac[3, 2] = (-kl + kc * (-cs * cs + delta * dc_dx) - sx * mu * (df_dx * sn + f * ds_dx)) * inv_ml


# ---- contact and friction laws ---------------------------------------------------------
@compiled
def mass_forces(t, s, p, pulse):
    """(N_m, B_m): the force on the stuck mass without friction, M a - k y - 2 F sin (N), and
    the friction bound 2 mu F cos (Eq 4.24 with v = 0; the damping term vanishes)."""
    delta, sn, cs, _, f = contact_terms(s[0], s[2], p)
    if delta < 0.0:
        f = 0.0
    a, _ = pulse_shape(t, pulse[0], pulse[1], pulse[2], pulse[3])
    n = a * p[P_AMP] * p[P_M] - p[P_K] * s[0] - 2.0 * f * sn
    return n, 2.0 * p[P_MU] * f * cs


@compiled_inline
def stick_tolerance(p):
    """Force (N) by which a drive must beat static friction to start a slide ("full"; 0 under
    the first-stop rule, which keeps the A.2.5 numbers): kc x _REST_ULPS ulps of 2r, the force
    of a rounding-level penetration (delta = 2r - D cancels ~9 digits at 0.1 nm). Without it a
    drive that sits on the edge of the friction cone to rounding (a retreating mass dragging
    the latch along) starts a slide of ~1e-20 m/s that reverses at once, for ever."""
    if p[P_CRITERION] != CRITERION_FULL:
        return 0.0
    return p[P_KC] * _REST_ULPS * 2.220446049250313e-16 * 2.0 * p[P_R]


@compiled
def slide_direction(s, p):
    """Latch velocity sign after u = 0 in contact: +1, -1, or 0 (sticks; Coulomb/Filippov)."""
    n, ff = latch_forces(s[0], s[2], p)
    if ff < 0.0:
        ff = 0.0
    tol = stick_tolerance(p)
    if n - ff > tol:
        return 1
    if n + ff < -tol:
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


@compiled
def mass_direction(t, s, p, pulse):
    """Mass velocity sign after v = 0 in contact ("full"): +1, -1, or 0 (sticks; Coulomb)."""
    n, bound = mass_forces(t, s, p, pulse)
    tol = 2.0 * stick_tolerance(p)  # two latches
    if n - bound > tol:
        return 1
    if n + bound < -tol:
        return -1
    return 0


@compiled
def mass_sign(t, s, p, pulse):
    """Mass friction sign on (re)entering contact: its direction, or Coulomb at rest."""
    if s[1] > 0.0:
        return 1
    if s[1] < 0.0:
        return -1
    return mass_direction(t, s, p, pulse)

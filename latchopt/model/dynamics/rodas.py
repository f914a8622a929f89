"""One RODAS4 step of the shock-event field, its error norm and the step-size control.

The contact mode sqrt(kc/m) is 12-16 MHz while the mass moves at ~0.4 kHz, so the stepper
is RODAS4 (Hairer & Wanner, 4th order, L-stable, stiffly accurate; coefficients as in
rodas.f) with the analytic 4x4 Jacobian of :mod:`.field`. The error estimate is the scaled
RMS norm of the embedded 3rd-order solution's difference (``rodas_step``); the controller
(``step_factor``, ``propose_step``) scales the step by SAFETY err^(-1/4) within
[FAC_MIN, FAC_MAX]. The step's dense output is a cubic Hermite interpolant (``hermite``),
on which the driver (:mod:`.kernel`) locates its events.

Speed (the numba conventions are in :mod:`latchopt.model.compiled`). The Rosenbrock step is
not inlined into the driver: inlining it is slower and compiles for minutes. A rejected
trial or an event re-take starts from the same (t, s, mode), so it reuses the Jacobian
(``reuse_jac``). The LU keeps its pivots inverted, so the six solves per step multiply
instead of divide (at rounding level against the textbook formulation).
"""

from __future__ import annotations

import math

from ..compiled import compiled, compiled_inline
from .field import P_ATOL_POS, P_ATOL_VEL, P_RTOL, jacobian, rhs

# ---- step-size control ------------------------------------------------------------------
# Step-size controller: h_new = h fac, fac = SAFETY err^ERR_EXPONENT clipped to
# [FAC_MIN, FAC_MAX], err the scaled RMS error estimate of the last trial (see step_factor).
_SAFETY = 0.9  # aim a little below the tolerance, so the next trial is usually accepted
_FAC_MIN = 0.2  # no collapse of the step on one pessimistic error estimate
_FAC_MAX = 5.0  # no jump beyond where the error model can be trusted after one good step
_ERR_EXPONENT = -0.25  # -1/4: the error estimate (the embedded 3rd-order solution) is O(h^4)
_SHRINK_NONFINITE = 0.1  # a non-finite error (singular matrix, overflow) has no size to scale by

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
def rodas_step(t, s0, f0, h, phase, contact, sx, sy, p, pulse, s1, scratch, reuse_jac=False):
    """Advance (t, s0) by h in the mode (phase, contact, sx, sy); new state in s1. Returns the
    scaled RMS error estimate.

    ``scratch`` is the tuple of work arrays (kk 6x4 stages, g 4x4 matrix and its LU, piv 4
    pivots, jac 4x4 Jacobian, ft 4 time derivative, tmp 4 stage state, ftmp 4 stage field).
    ``reuse_jac``: ``jac``/``ft`` already hold the Jacobian at this (t, s0, mode), as after a
    rejected trial or when re-taking a step to an event; skips recomputing it.
    """
    kk, g, piv, jac, ft, tmp, ftmp = scratch
    if not reuse_jac:
        jacobian(t, s0, phase, contact, sx, sy, p, pulse, jac, ft)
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
    rhs(t + _AL2 * h, tmp, phase, contact, sx, sy, p, pulse, ftmp)
    for i in range(4):
        kk[1, i] = ftmp[i] + hinv * (_C21 * kk[0, i]) + h * _G2 * ft[i]
    lu_solve4(g, piv, kk, 1)
    # stage 3
    for i in range(4):
        tmp[i] = s0[i] + _A31 * kk[0, i] + _A32 * kk[1, i]
    rhs(t + _AL3 * h, tmp, phase, contact, sx, sy, p, pulse, ftmp)
    for i in range(4):
        kk[2, i] = ftmp[i] + hinv * (_C31 * kk[0, i] + _C32 * kk[1, i]) + h * _G3 * ft[i]
    lu_solve4(g, piv, kk, 2)
    # stage 4
    for i in range(4):
        tmp[i] = s0[i] + _A41 * kk[0, i] + _A42 * kk[1, i] + _A43 * kk[2, i]
    rhs(t + _AL4 * h, tmp, phase, contact, sx, sy, p, pulse, ftmp)
    for i in range(4):
        kk[3, i] = ftmp[i] + hinv * (_C41 * kk[0, i] + _C42 * kk[1, i] + _C43 * kk[2, i]) + h * _G4 * ft[i]
    lu_solve4(g, piv, kk, 3)
    # stage 5
    for i in range(4):
        tmp[i] = s0[i] + _A51 * kk[0, i] + _A52 * kk[1, i] + _A53 * kk[2, i] + _A54 * kk[3, i]
    rhs(t + h, tmp, phase, contact, sx, sy, p, pulse, ftmp)
    for i in range(4):
        kk[4, i] = ftmp[i] + hinv * (_C51 * kk[0, i] + _C52 * kk[1, i] + _C53 * kk[2, i] + _C54 * kk[3, i])
    lu_solve4(g, piv, kk, 4)
    # stage 6 (stiffly accurate: s1 = Y5 + K6, K6 is the error estimate)
    for i in range(4):
        tmp[i] += kk[4, i]
    rhs(t + h, tmp, phase, contact, sx, sy, p, pulse, ftmp)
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


# ---- step-size control -------------------------------------------------------------------
@compiled_inline
def step_factor(err):
    """Step-size factor for the next trial from the scaled error ``err`` of the last one."""
    if not math.isfinite(err):
        return _SHRINK_NONFINITE
    if err > 0.0:
        return min(_FAC_MAX, max(_FAC_MIN, _SAFETY * err**_ERR_EXPONENT))
    return _FAC_MAX


@compiled_inline
def propose_step(err, h_used, h, hmax, event):
    """Next trial step after an accepted step of length ``h_used`` (trial step ``h``).

    A step cut short at an event says nothing about the step size the solution allows, so
    the trial step is kept; otherwise it is scaled from the error of the accepted step.
    """
    if event:
        return min(hmax, h)
    return min(hmax, max(h_used, h) * step_factor(err))

"""Compiled kernels: Taylor-series time stepping of the 1-DoF and 2-DoF oscillators.

Every quantity is carried as a truncated Taylor series ("jet") in normalised coefficients
x[k] = x^(k)(t) / k!.  The pre-defined displacement's phase is a jet, so z_pre and all its
derivatives are exact; the predictor's flows Q_A, Q_B and their derivatives follow by jet
arithmetic on the continuity equation (paper eq. 1) with the pre-defined pressures
(docs/design.md section 2.2).  The plant's state jets are built order by order from the ODE
x' = f(x, t) (for the pressures this is the paper's differentiated continuity equation,
eqs. 3-4), and the state is advanced by the truncated series of order n.  Order 1 is the
explicit Euler method; the same code with n = 1 is the right-hand side used by the RK4
integrator and by the ``solve_ivp`` reference.

Parameter vectors (built in :mod:`rigid.model.simulate`):

side vector ``sp`` (one per cylinder), indices ``S_*`` below; global vector ``gp`` for the
2-DoF (``G_*``) or 1-DoF (``G1_*``) mechanics.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__: list[str] = []

# fast-math without the no-NaN/no-Inf assumptions (the loop checks for divergence)
_FM = {"nsz", "arcp", "contract", "afn", "reassoc"}

NJ = 8  # jet length: order n <= 4 needs phase jets up to n + 2 = 6

# --- side vector ------------------------------------------------------------------------
S_A, S_V0, S_BETA, S_CI, S_CE, S_GAIN = 0, 1, 2, 3, 4, 5
S_FC, S_FS, S_VST, S_VS, S_CV = 6, 7, 8, 9, 10
P_M, P_C, P_K, P_F0 = 11, 12, 13, 14
P_FC, P_FS, P_VST, P_VS, P_CV, P_CI, P_CE = 15, 16, 17, 18, 19, 20, 21
P_PAFIX, P_PAST, P_SPLIT, P_KQ, P_S = 22, 23, 24, 25, 26
S_CI_AFTER, S_T_STEP, P_KP = 27, 28, 29
NSP = 30

# --- 2-DoF global vector ----------------------------------------------------------------
G_M, G_J, G_L1, G_L2, G_K00, G_K01, G_K11, G_C00, G_C01, G_C11, G_F0Z, G_M0 = range(12)
NGP = 12
# --- 1-DoF global vector ----------------------------------------------------------------
G1_M, G1_K, G1_C, G1_F0 = range(4)
NGP1 = 4

# --- workspace rows -----------------------------------------------------------------------
# predictor block (per side)
R_PH, R_S, R_C, R_ZP, R_ZD, R_ZDD, R_FY, R_FW, R_FG, R_FU, R_FGY, R_FF = range(12)
R_DP, R_PA, R_PB, R_PAD, R_PBD, R_VA, R_VB, R_QA, R_QB, R_T1, R_T2 = range(12, 23)
NPRED = 24
# plant block (per side)
Q_Z, Q_V, Q_FY, Q_FW, Q_FG, Q_FU, Q_FGY, Q_F, Q_VA, Q_VB = range(10)
Q_QA, Q_QB, Q_NA, Q_NB, Q_DPA, Q_DPB, Q_E, Q_FS = range(10, 18)
NPLANT = 20
# layout: [pred L | pred R | plant L | plant R | global rows]
W_PRED_L, W_PRED_R = 0, NPRED
W_PLANT_L, W_PLANT_R = 2 * NPRED, 2 * NPRED + NPLANT
W_FZ, W_MT = 2 * NPRED + 2 * NPLANT, 2 * NPRED + 2 * NPLANT + 1
NW = 2 * NPRED + 2 * NPLANT + 2


def workspace() -> np.ndarray:
    return np.zeros((NW, NJ))


@njit(cache=True, fastmath=_FM)
def _phase_jet(kind, ep, t, W, r, N):
    """Taylor coefficients of the excitation phase phi(t) into W[r] (see rigid.model.excitation)."""
    for k in range(N + 1):
        W[r, k] = 0.0
    twopi = 2.0 * math.pi
    if kind == 0:  # fixed sine: [f, phase0]
        W[r, 0] = twopi * ep[0] * t + ep[1]
        W[r, 1] = twopi * ep[0]
    elif kind == 1:  # linear chirp: [f0, f1, T]
        f0, f1, T = ep[0], ep[1], ep[2]
        rate = (f1 - f0) / T
        if t <= T:
            W[r, 0] = twopi * (f0 * t + 0.5 * rate * t * t)
            W[r, 1] = twopi * (f0 + rate * t)
            W[r, 2] = 0.5 * twopi * rate
        else:
            W[r, 0] = twopi * (f0 * T + 0.5 * rate * T * T + f1 * (t - T))
            W[r, 1] = twopi * f1
    elif kind == 2:  # log chirp: [f0, f1, T]
        f0, f1, T = ep[0], ep[1], ep[2]
        b = math.log(f1 / f0) / T
        if t <= T:
            e = math.exp(b * t)
            W[r, 0] = twopi * f0 / b * (e - 1.0)
            fact = 1.0
            bk = 1.0
            for k in range(1, N + 1):
                fact *= k
                bk *= b
                W[r, k] = twopi * f0 / b * e * bk / fact
        else:
            W[r, 0] = twopi * f0 / b * (math.exp(b * T) - 1.0) + twopi * f1 * (t - T)
            W[r, 1] = twopi * f1
    else:  # stepped sine: [dwell, n, f_1..f_n, phi_1..phi_n]
        dwell = ep[0]
        n = int(ep[1])
        i = int(t // dwell)
        if i > n - 1:
            i = n - 1
        if i < 0:
            i = 0
        f = ep[2 + i]
        W[r, 0] = ep[2 + n + i] + twopi * f * (t - i * dwell)
        W[r, 1] = twopi * f


@njit(cache=True, fastmath=_FM)
def _sincos_jet(W, rph, rs, rc, N):
    W[rs, 0] = math.sin(W[rph, 0])
    W[rc, 0] = math.cos(W[rph, 0])
    for k in range(1, N + 1):
        acc_s = 0.0
        acc_c = 0.0
        for j in range(1, k + 1):
            acc_s += j * W[rph, j] * W[rc, k - j]
            acc_c += j * W[rph, j] * W[rs, k - j]
        W[rs, k] = acc_s / k
        W[rc, k] = -acc_c / k


@njit(cache=True, fastmath=_FM)
def _fric_k(k, V, rv, W, r0, Fc, Fs, vst, vs, cv):
    """Coefficient k of F(v) = (Fc + Fs exp(-(v/vst)^2)) tanh(v/vs) + cv v.

    v is V[rv]; work rows W[r0 + 0..5] hold tanh, 1 - tanh^2, exp, its argument, their
    product and the force.
    """
    y, w, g, u, gy, F = r0, r0 + 1, r0 + 2, r0 + 3, r0 + 4, r0 + 5
    if k == 0:
        W[y, 0] = math.tanh(V[rv, 0] / vs)
        W[w, 0] = 1.0 - W[y, 0] * W[y, 0]
    else:
        acc = 0.0
        for j in range(1, k + 1):
            acc += j * V[rv, j] * W[w, k - j]
        W[y, k] = acc / (k * vs)
        acc = 0.0
        for j in range(0, k + 1):
            acc += W[y, j] * W[y, k - j]
        W[w, k] = -acc
    if Fs != 0.0:
        acc = 0.0
        for j in range(0, k + 1):
            acc += V[rv, j] * V[rv, k - j]
        W[u, k] = -acc / (vst * vst)
        if k == 0:
            W[g, 0] = math.exp(W[u, 0])
        else:
            acc = 0.0
            for j in range(1, k + 1):
                acc += j * W[u, j] * W[g, k - j]
            W[g, k] = acc / k
        acc = 0.0
        for j in range(0, k + 1):
            acc += W[g, j] * W[y, k - j]
        W[gy, k] = acc
        W[F, k] = Fc * W[y, k] + Fs * W[gy, k] + cv * V[rv, k]
    else:
        W[F, k] = Fc * W[y, k] + cv * V[rv, k]


@njit(cache=True, fastmath=_FM)
def _div_k(k, W, rnum, rden, rout):
    acc = W[rnum, k]
    for j in range(1, k + 1):
        acc -= W[rden, j] * W[rout, k - j]
    W[rout, k] = acc / W[rden, 0]


@njit(cache=True, fastmath=_FM)
def _mul_k(k, W, ra, rb):
    acc = 0.0
    for j in range(0, k + 1):
        acc += W[ra, j] * W[rb, k - j]
    return acc


@njit(cache=True, fastmath=_FM)
def predictor_jets(kind, ep, t, sp, n, W, b, share=-1):
    """Pre-defined displacement and pressure, and the entrance flows Q_A, Q_B (orders 0..n-1).

    Rows of ``W`` from ``b``: z_pre (R_ZP), Q_A (R_QA), Q_B (R_QB), P_A,pre (R_PA), ...
    """
    N = n + 2
    if share >= 0:  # same excitation as the other side: reuse its phase, sine and cosine
        for k in range(N + 1):
            W[b + R_PH, k] = W[share + R_PH, k]
            W[b + R_S, k] = W[share + R_S, k]
            W[b + R_C, k] = W[share + R_C, k]
    else:
        _phase_jet(kind, ep, t, W, b + R_PH, N)
        _sincos_jet(W, b + R_PH, b + R_S, b + R_C, N)
    S = sp[P_S]
    zp, zd, zdd, dP = b + R_ZP, b + R_ZD, b + R_ZDD, b + R_DP
    PA, PB, PAd, PBd, VA, VB = b + R_PA, b + R_PB, b + R_PAD, b + R_PBD, b + R_VA, b + R_VB
    for k in range(N + 1):
        W[zp, k] = S * W[b + R_S, k]
    for k in range(N):
        W[zd, k] = (k + 1) * W[zp, k + 1]
    for k in range(N - 1):
        W[zdd, k] = (k + 1) * (k + 2) * W[zp, k + 2]
    A = sp[S_A]
    fric = sp[P_FC] != 0.0 or sp[P_FS] != 0.0 or sp[P_CV] != 0.0
    for k in range(n + 1):
        f = 0.0
        if fric:
            _fric_k(k, W, zd, W, b + R_FY, sp[P_FC], sp[P_FS], sp[P_VST], sp[P_VS], sp[P_CV])
            f = W[b + R_FF, k]
        W[dP, k] = (sp[P_M] * W[zdd, k] + sp[P_C] * W[zd, k] + sp[P_K] * W[zp, k] + f) / A
    dP0 = sp[P_F0] / A
    W[dP, 0] += dP0
    split = sp[P_SPLIT]
    for k in range(n + 1):
        W[PA, k] = sp[P_PAST] * W[b + R_S, k] - split * W[dP, k]
        W[PB, k] = W[PA, k] + W[dP, k]
        W[VA, k] = -A * W[zp, k]
        W[VB, k] = A * W[zp, k]
    W[PA, 0] += sp[P_PAFIX] + split * dP0
    W[PB, 0] += sp[P_PAFIX] + split * dP0
    W[VA, 0] += sp[S_V0]
    W[VB, 0] += sp[S_V0]
    for k in range(n):
        W[PAd, k] = (k + 1) * W[PA, k + 1]
        W[PBd, k] = (k + 1) * W[PB, k + 1]
    beta = sp[S_BETA]
    ci = sp[P_CI]
    ce = sp[P_CE]
    for k in range(n):
        W[b + R_QA, k] = (-A * W[zd, k] + _mul_k(k, W, VA, PAd) / beta + ci * (W[PA, k] - W[PB, k])
                          + ce * W[PA, k])
        W[b + R_QB, k] = (A * W[zd, k] + _mul_k(k, W, VB, PBd) / beta + ci * (W[PB, k] - W[PA, k])
                          + ce * W[PB, k])


@njit(cache=True, fastmath=_FM)
def _side_k(k, t, sp, W, pb, b, X, ra, rb):
    """Order-k coefficients of one cylinder: friction, flows, pressure rates, force.

    Needs W[b + Q_Z, 0..k] (piston displacement), W[b + Q_V, 0..k] (velocity) and the
    chamber pressures X[ra], X[rb] up to k.  Fills Q_DPA, Q_DPB (pressure rates) and Q_FS
    (cylinder force on the mold) at k.
    """
    _fric_k(k, W, b + Q_V, W, b + Q_FY, sp[S_FC], sp[S_FS], sp[S_VST], sp[S_VS], sp[S_CV])
    A = sp[S_A]
    zk = W[b + Q_Z, k]
    W[b + Q_VA, k] = -A * zk
    W[b + Q_VB, k] = A * zk
    if k == 0:
        W[b + Q_VA, 0] += sp[S_V0]
        W[b + Q_VB, 0] += sp[S_V0]
    e = W[pb + R_ZP, k] - zk
    pa = X[ra, k]
    pbk = X[rb, k]
    g = sp[S_GAIN]
    kq = sp[P_KQ]
    # mean-pressure trim: equal flow into both chambers, restoring P_A + P_B to the predictor's
    trim = 0.5 * sp[P_KP] * (W[pb + R_PA, k] + W[pb + R_PB, k] - pa - pbk)
    qa = g * (W[pb + R_QA, k] - kq * e) + trim
    qb = g * (W[pb + R_QB, k] + kq * e) + trim
    W[b + Q_QA, k] = qa
    W[b + Q_QB, k] = qb
    ci = sp[S_CI] if t < sp[S_T_STEP] else sp[S_CI_AFTER]
    ce = sp[S_CE]
    beta = sp[S_BETA]
    v = W[b + Q_V, k]
    W[b + Q_NA, k] = beta * (qa + A * v - ci * (pa - pbk) - ce * pa)
    W[b + Q_NB, k] = beta * (qb - A * v - ci * (pbk - pa) - ce * pbk)
    _div_k(k, W, b + Q_NA, b + Q_VA, b + Q_DPA)
    _div_k(k, W, b + Q_NB, b + Q_VB, b + Q_DPB)
    W[b + Q_FS, k] = A * (pbk - pa) - W[b + Q_F, k]


@njit(cache=True, fastmath=_FM)
def jets2(t, x, n, spL, spR, gp, kindL, epL, kindR, epR, W, X):
    """State jets of the 2-DoF oscillator at (t, x) up to order n, in X[8, NJ].

    x = (z, theta, z', theta', P_LA, P_LB, P_RA, P_RB).
    """
    predictor_jets(kindL, epL, t, spL, n, W, W_PRED_L)
    same = kindL == kindR and epL.shape[0] == epR.shape[0]
    if same:
        for i in range(epL.shape[0]):
            if epL[i] != epR[i]:
                same = False
    predictor_jets(kindR, epR, t, spR, n, W, W_PRED_R, W_PRED_L if same else -1)
    for i in range(8):
        X[i, 0] = x[i]
    l1 = gp[G_L1]
    l2 = gp[G_L2]
    m = gp[G_M]
    J = gp[G_J]
    for k in range(n):
        W[W_PLANT_L + Q_Z, k] = X[0, k] - l1 * X[1, k]
        W[W_PLANT_R + Q_Z, k] = X[0, k] + l2 * X[1, k]
        W[W_PLANT_L + Q_V, k] = X[2, k] - l1 * X[3, k]
        W[W_PLANT_R + Q_V, k] = X[2, k] + l2 * X[3, k]
        _side_k(k, t, spL, W, W_PRED_L, W_PLANT_L, X, 4, 5)
        _side_k(k, t, spR, W, W_PRED_R, W_PLANT_R, X, 6, 7)
        fL = W[W_PLANT_L + Q_FS, k]
        fR = W[W_PLANT_R + Q_FS, k]
        fz = fL + fR - (gp[G_K00] * X[0, k] + gp[G_K01] * X[1, k]) - (gp[G_C00] * X[2, k] + gp[G_C01] * X[3, k])
        mt = -l1 * fL + l2 * fR - (gp[G_K01] * X[0, k] + gp[G_K11] * X[1, k]) - (gp[G_C01] * X[2, k] + gp[G_C11] * X[3, k])
        if k == 0:
            fz += gp[G_F0Z]
            mt += gp[G_M0]
        kk = k + 1.0
        X[0, k + 1] = X[2, k] / kk
        X[1, k + 1] = X[3, k] / kk
        X[2, k + 1] = fz / (m * kk)
        X[3, k + 1] = mt / (J * kk)
        X[4, k + 1] = W[W_PLANT_L + Q_DPA, k] / kk
        X[5, k + 1] = W[W_PLANT_L + Q_DPB, k] / kk
        X[6, k + 1] = W[W_PLANT_R + Q_DPA, k] / kk
        X[7, k + 1] = W[W_PLANT_R + Q_DPB, k] / kk


@njit(cache=True, fastmath=_FM)
def jets1(t, x, n, sp, gp, kind, ep, W, X):
    """State jets of the 1-DoF oscillator, x = (z, z', P_A, P_B)."""
    predictor_jets(kind, ep, t, sp, n, W, W_PRED_L)
    for i in range(4):
        X[i, 0] = x[i]
    m = gp[G1_M]
    for k in range(n):
        W[W_PLANT_L + Q_Z, k] = X[0, k]
        W[W_PLANT_L + Q_V, k] = X[1, k]
        _side_k(k, t, sp, W, W_PRED_L, W_PLANT_L, X, 2, 3)
        fz = W[W_PLANT_L + Q_FS, k] - gp[G1_K] * X[0, k] - gp[G1_C] * X[1, k]
        if k == 0:
            fz += gp[G1_F0]
        kk = k + 1.0
        X[0, k + 1] = X[1, k] / kk
        X[1, k + 1] = fz / (m * kk)
        X[2, k + 1] = W[W_PLANT_L + Q_DPA, k] / kk
        X[3, k + 1] = W[W_PLANT_L + Q_DPB, k] / kk


@njit(cache=True, fastmath=_FM)
def _jets(dof, t, x, n, spL, spR, gp, kindL, epL, kindR, epR, W, X):
    if dof == 2:
        jets2(t, x, n, spL, spR, gp, kindL, epL, kindR, epR, W, X)
    else:
        jets1(t, x, n, spL, gp, kindL, epL, W, X)


@njit(cache=True, fastmath=_FM)
def rhs(dof, t, x, spL, spR, gp, kindL, epL, kindR, epR, W, X, out):
    """x' = f(t, x): the order-1 jets."""
    _jets(dof, t, x, 1, spL, spR, gp, kindL, epL, kindR, epR, W, X)
    for i in range(x.shape[0]):
        out[i] = X[i, 1]


@njit(cache=True, fastmath=_FM)
def _record(dof, t, x, spL, spR, gp, kindL, epL, kindR, epR, W, X, row, out):
    """Write one output row: state, its derivative, flows and commands at time t."""
    _jets(dof, t, x, 1, spL, spR, gp, kindL, epL, kindR, epR, W, X)
    ns = x.shape[0]
    for i in range(ns):
        out[row, i] = x[i]
        out[row, ns + i] = X[i, 1]
    c = 2 * ns
    out[row, c] = W[W_PRED_L + R_ZP, 0]
    out[row, c + 1] = W[W_PLANT_L + Q_QA, 0]
    out[row, c + 2] = W[W_PLANT_L + Q_QB, 0]
    if dof == 2:
        out[row, c + 3] = W[W_PRED_R + R_ZP, 0]
        out[row, c + 4] = W[W_PLANT_R + Q_QA, 0]
        out[row, c + 5] = W[W_PLANT_R + Q_QB, 0]


@njit(cache=True, fastmath=_FM)
def _inside(dof, x, spL, spR, gp):
    """False once a piston has left its chamber (V_A or V_B <= 0) or the state is not finite."""
    for j in range(x.shape[0]):
        if not math.isfinite(x[j]):
            return False
    if dof == 2:
        zl = x[0] - gp[G_L1] * x[1]
        zr = x[0] + gp[G_L2] * x[1]
        return abs(zl) * spL[S_A] < spL[S_V0] and abs(zr) * spR[S_A] < spR[S_V0]
    return abs(x[0]) * spL[S_A] < spL[S_V0]


@njit(cache=True, fastmath=_FM)
def run(dof, x0, t0, dt, n_steps, sub, order, method, spL, spR, gp, kindL, epL, kindR, epR, out):
    """Advance from t0 for n_steps steps of dt, recording every ``sub`` steps into ``out``.

    method 0: Taylor series of order ``order``; method 1: classical RK4 on f(t, x).
    Returns the number of rows written (stops early if the state becomes non-finite).
    """
    ns = x0.shape[0]
    W = np.zeros((NW, NJ))
    X = np.zeros((ns, NJ))
    x = x0.copy()
    k1 = np.empty(ns)
    k2 = np.empty(ns)
    k3 = np.empty(ns)
    k4 = np.empty(ns)
    xt = np.empty(ns)
    rows = 0
    for i in range(n_steps + 1):
        t = t0 + i * dt
        if i % sub == 0:
            _record(dof, t, x, spL, spR, gp, kindL, epL, kindR, epR, W, X, rows, out)
            rows += 1
            if rows >= out.shape[0]:
                break
        if method == 0:
            _jets(dof, t, x, order, spL, spR, gp, kindL, epL, kindR, epR, W, X)
            for j in range(ns):
                acc = X[j, order]
                for k in range(order - 1, -1, -1):
                    acc = acc * dt + X[j, k]
                x[j] = acc
        else:
            rhs(dof, t, x, spL, spR, gp, kindL, epL, kindR, epR, W, X, k1)
            for j in range(ns):
                xt[j] = x[j] + 0.5 * dt * k1[j]
            rhs(dof, t + 0.5 * dt, xt, spL, spR, gp, kindL, epL, kindR, epR, W, X, k2)
            for j in range(ns):
                xt[j] = x[j] + 0.5 * dt * k2[j]
            rhs(dof, t + 0.5 * dt, xt, spL, spR, gp, kindL, epL, kindR, epR, W, X, k3)
            for j in range(ns):
                xt[j] = x[j] + dt * k3[j]
            rhs(dof, t + dt, xt, spL, spR, gp, kindL, epL, kindR, epR, W, X, k4)
            for j in range(ns):
                x[j] = x[j] + dt / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j])
        if not _inside(dof, x, spL, spR, gp):
            break
    return rows


@njit(cache=True, fastmath=_FM)
def predictor_state(kind, ep, t, sp, W):
    """Pre-defined (z, z', P_A, P_B) at t for one side (initial conditions)."""
    predictor_jets(kind, ep, t, sp, 1, W, W_PRED_L)
    out = np.empty(4)
    out[0] = W[W_PRED_L + R_ZP, 0]
    out[1] = W[W_PRED_L + R_ZD, 0]
    out[2] = W[W_PRED_L + R_PA, 0]
    out[3] = W[W_PRED_L + R_PB, 0]
    return out


@njit(cache=True, fastmath=_FM)
def predictor_table(kind, ep, t, sp, n, out):
    """Predictor jets at every time of ``t``: out[i, :] = (z, P_A, P_B, Q_A, Q_B) coefficients.

    Columns: for each of the 5 signals, Taylor coefficients 0..n-1 (derivatives k! c_k).
    """
    W = np.zeros((NW, NJ))
    for i in range(t.shape[0]):
        predictor_jets(kind, ep, t[i], sp, n, W, W_PRED_L)
        c = 0
        for r in (R_ZP, R_PA, R_PB, R_QA, R_QB):
            fact = 1.0
            for k in range(n):
                if k > 0:
                    fact *= k
                out[i, c] = W[W_PRED_L + r, k] * fact
                c += 1


# ===========================================================================================
# Specialised kernel: the same Taylor scheme, fused for speed.
#
# Identical equations and order of operations as ``jets1``/``jets2`` above (the agreement
# tests in tests/model/test_fast_kernel.py hold it to rounding level), arranged so the
# compiler can keep the step in registers:
#
# - one flat scratch vector ``J`` holds every jet at a fixed offset (row r -> J[r*NJ + k]),
#   the workspace rows of the generic path followed by the state rows, so every access has a
#   known base and offset (no possible aliasing between work and state arrays);
# - the helpers are inlined into the step (``inline="always"``) and the Cauchy products are
#   called with literal orders 0..4, so their loops are unrolled by the compiler;
# - what does not change within a run is decided once (same command on both sides: the
#   phase, sine and cosine jets computed once; friction terms present; leakage step time);
# - the record at an output sample reuses the step's own order-0/1 jets instead of a
#   second evaluation, and the state lives in the scratch vector, not in per-step arrays.
# ===========================================================================================

_XR = NW            # first state row in J
_NJROWS = NW + 8


def scratch() -> np.ndarray:
    """A flat scratch vector for the specialised kernel."""
    return np.zeros(_NJROWS * NJ)


@njit(cache=True, fastmath=_FM, inline="always")
def _f_phase(kind, ep, t, J, o, N):
    for k in range(N + 1):
        J[o + k] = 0.0
    twopi = 2.0 * math.pi
    if kind == 0:
        J[o] = twopi * ep[0] * t + ep[1]
        J[o + 1] = twopi * ep[0]
    elif kind == 1:
        f0, f1, T = ep[0], ep[1], ep[2]
        rate = (f1 - f0) / T
        if t <= T:
            J[o] = twopi * (f0 * t + 0.5 * rate * t * t)
            J[o + 1] = twopi * (f0 + rate * t)
            J[o + 2] = 0.5 * twopi * rate
        else:
            J[o] = twopi * (f0 * T + 0.5 * rate * T * T + f1 * (t - T))
            J[o + 1] = twopi * f1
    elif kind == 2:
        f0, f1, T = ep[0], ep[1], ep[2]
        b = math.log(f1 / f0) / T
        if t <= T:
            e = math.exp(b * t)
            J[o] = twopi * f0 / b * (e - 1.0)
            fact = 1.0
            bk = 1.0
            for k in range(1, N + 1):
                fact *= k
                bk *= b
                J[o + k] = twopi * f0 / b * e * bk / fact
        else:
            J[o] = twopi * f0 / b * (math.exp(b * T) - 1.0) + twopi * f1 * (t - T)
            J[o + 1] = twopi * f1
    else:
        dwell = ep[0]
        n = int(ep[1])
        i = int(t // dwell)
        if i > n - 1:
            i = n - 1
        if i < 0:
            i = 0
        f = ep[2 + i]
        J[o] = ep[2 + n + i] + twopi * f * (t - i * dwell)
        J[o + 1] = twopi * f


@njit(cache=True, fastmath=_FM, inline="always")
def _f_sc(J, ph, s, c, k, jmax):
    """Coefficient k >= 1 of sin/cos of the phase jet; phase terms above ``jmax`` are zero."""
    acc_s = 0.0
    acc_c = 0.0
    top = k if k < jmax else jmax
    for j in range(1, top + 1):
        acc_s += j * J[ph + j] * J[c + k - j]
        acc_c += j * J[ph + j] * J[s + k - j]
    J[s + k] = acc_s / k
    J[c + k] = -acc_c / k


@njit(cache=True, fastmath=_FM, inline="always")
def _f_fric(J, k, v, r0, Fc, Fs, vst, vs, cv):
    """As ``_fric_k`` on the flat vector: v and r0 are offsets (row * NJ)."""
    y, w, g, u, gy, F = r0, r0 + NJ, r0 + 2 * NJ, r0 + 3 * NJ, r0 + 4 * NJ, r0 + 5 * NJ
    if k == 0:
        yy = math.tanh(J[v] / vs)
        J[y] = yy
        J[w] = 1.0 - yy * yy
    else:
        acc = 0.0
        for j in range(1, k + 1):
            acc += j * J[v + j] * J[w + k - j]
        J[y + k] = acc / (k * vs)
        acc = 0.0
        for j in range(0, k + 1):
            acc += J[y + j] * J[y + k - j]
        J[w + k] = -acc
    if Fs != 0.0:
        acc = 0.0
        for j in range(0, k + 1):
            acc += J[v + j] * J[v + k - j]
        J[u + k] = -acc / (vst * vst)
        if k == 0:
            J[g] = math.exp(J[u])
        else:
            acc = 0.0
            for j in range(1, k + 1):
                acc += j * J[u + j] * J[g + k - j]
            J[g + k] = acc / k
        acc = 0.0
        for j in range(0, k + 1):
            acc += J[g + j] * J[y + k - j]
        J[gy + k] = acc
        J[F + k] = Fc * J[y + k] + Fs * J[gy + k] + cv * J[v + k]
    else:
        J[F + k] = Fc * J[y + k] + cv * J[v + k]


@njit(cache=True, fastmath=_FM, inline="always")
def _f_mul(J, k, a, b):
    acc = 0.0
    for j in range(0, k + 1):
        acc += J[a + j] * J[b + k - j]
    return acc


@njit(cache=True, fastmath=_FM, inline="always")
def _f_div(J, k, num, den, out):
    acc = J[num + k]
    for j in range(1, k + 1):
        acc -= J[den + j] * J[out + k - j]
    J[out + k] = acc / J[den]


@njit(cache=True, fastmath=_FM, inline="always")
def _f_pred_k(J, k, b, sp, fric):
    """Predictor friction and pressure difference at order k (rows of the side block b)."""
    o = b * NJ
    if fric:
        _f_fric(J, k, o + R_ZD * NJ, o + R_FY * NJ, sp[P_FC], sp[P_FS], sp[P_VST], sp[P_VS], sp[P_CV])
        f = J[o + R_FF * NJ + k]
    else:
        f = 0.0
    J[o + R_DP * NJ + k] = (sp[P_M] * J[o + R_ZDD * NJ + k] + sp[P_C] * J[o + R_ZD * NJ + k]
                            + sp[P_K] * J[o + R_ZP * NJ + k] + f) / sp[S_A]


@njit(cache=True, fastmath=_FM, inline="always")
def _f_pred_q(J, k, b, A, beta, ci, ce):
    o = b * NJ
    PA, PB, zd = o + R_PA * NJ, o + R_PB * NJ, o + R_ZD * NJ
    J[o + R_QA * NJ + k] = (-A * J[zd + k] + _f_mul(J, k, o + R_VA * NJ, o + R_PAD * NJ) / beta
                            + ci * (J[PA + k] - J[PB + k]) + ce * J[PA + k])
    J[o + R_QB * NJ + k] = (A * J[zd + k] + _f_mul(J, k, o + R_VB * NJ, o + R_PBD * NJ) / beta
                            + ci * (J[PB + k] - J[PA + k]) + ce * J[PB + k])


@njit(cache=True, fastmath=_FM, inline="always")
def _f_predictor(kind, ep, t, sp, n, J, b, share, jmax, fric):
    """As ``predictor_jets`` on the flat vector (b: first row of the side block)."""
    N = n + 2
    o = b * NJ
    ph, s, c = o + R_PH * NJ, o + R_S * NJ, o + R_C * NJ
    if share >= 0:
        so = share * NJ
        for k in range(N + 1):
            J[ph + k] = J[so + R_PH * NJ + k]
            J[s + k] = J[so + R_S * NJ + k]
            J[c + k] = J[so + R_C * NJ + k]
    else:
        _f_phase(kind, ep, t, J, ph, N)
        J[s] = math.sin(J[ph])
        J[c] = math.cos(J[ph])
        _f_sc(J, ph, s, c, 1, jmax)
        _f_sc(J, ph, s, c, 2, jmax)
        _f_sc(J, ph, s, c, 3, jmax)
        if N >= 4:
            _f_sc(J, ph, s, c, 4, jmax)
        if N >= 5:
            _f_sc(J, ph, s, c, 5, jmax)
        if N >= 6:
            _f_sc(J, ph, s, c, 6, jmax)
    S = sp[P_S]
    zp, zd, zdd = o + R_ZP * NJ, o + R_ZD * NJ, o + R_ZDD * NJ
    for k in range(N + 1):
        J[zp + k] = S * J[s + k]
    for k in range(N):
        J[zd + k] = (k + 1) * J[zp + k + 1]
    for k in range(N - 1):
        J[zdd + k] = (k + 1) * (k + 2) * J[zp + k + 2]
    A = sp[S_A]
    _f_pred_k(J, 0, b, sp, fric)
    _f_pred_k(J, 1, b, sp, fric)
    if n >= 2:
        _f_pred_k(J, 2, b, sp, fric)
    if n >= 3:
        _f_pred_k(J, 3, b, sp, fric)
    if n >= 4:
        _f_pred_k(J, 4, b, sp, fric)
    dP = o + R_DP * NJ
    dP0 = sp[P_F0] / A
    J[dP] += dP0
    split = sp[P_SPLIT]
    PA, PB, VA, VB = o + R_PA * NJ, o + R_PB * NJ, o + R_VA * NJ, o + R_VB * NJ
    past = sp[P_PAST]
    for k in range(n + 1):
        J[PA + k] = past * J[s + k] - split * J[dP + k]
        J[PB + k] = J[PA + k] + J[dP + k]
        J[VA + k] = -A * J[zp + k]
        J[VB + k] = A * J[zp + k]
    J[PA] += sp[P_PAFIX] + split * dP0
    J[PB] += sp[P_PAFIX] + split * dP0
    J[VA] += sp[S_V0]
    J[VB] += sp[S_V0]
    for k in range(n):
        J[o + R_PAD * NJ + k] = (k + 1) * J[PA + k + 1]
        J[o + R_PBD * NJ + k] = (k + 1) * J[PB + k + 1]
    beta, ci, ce = sp[S_BETA], sp[P_CI], sp[P_CE]
    _f_pred_q(J, 0, b, A, beta, ci, ce)
    if n >= 2:
        _f_pred_q(J, 1, b, A, beta, ci, ce)
    if n >= 3:
        _f_pred_q(J, 2, b, A, beta, ci, ce)
    if n >= 4:
        _f_pred_q(J, 3, b, A, beta, ci, ce)


@njit(cache=True, fastmath=_FM, inline="always")
def _f_side_k(J, k, ci, sp, pb, b, ra, rb):
    """As ``_side_k`` on the flat vector: pb, b predictor/plant first rows, ra, rb state rows."""
    p, q = pb * NJ, b * NJ
    _f_fric(J, k, q + Q_V * NJ, q + Q_FY * NJ, sp[S_FC], sp[S_FS], sp[S_VST], sp[S_VS], sp[S_CV])
    A = sp[S_A]
    zk = J[q + Q_Z * NJ + k]
    J[q + Q_VA * NJ + k] = -A * zk
    J[q + Q_VB * NJ + k] = A * zk
    if k == 0:
        J[q + Q_VA * NJ] += sp[S_V0]
        J[q + Q_VB * NJ] += sp[S_V0]
    e = J[p + R_ZP * NJ + k] - zk
    pa = J[ra * NJ + k]
    pbk = J[rb * NJ + k]
    g = sp[S_GAIN]
    kq = sp[P_KQ]
    trim = 0.5 * sp[P_KP] * (J[p + R_PA * NJ + k] + J[p + R_PB * NJ + k] - pa - pbk)
    qa = g * (J[p + R_QA * NJ + k] - kq * e) + trim
    qb = g * (J[p + R_QB * NJ + k] + kq * e) + trim
    J[q + Q_QA * NJ + k] = qa
    J[q + Q_QB * NJ + k] = qb
    ce = sp[S_CE]
    beta = sp[S_BETA]
    v = J[q + Q_V * NJ + k]
    J[q + Q_NA * NJ + k] = beta * (qa + A * v - ci * (pa - pbk) - ce * pa)
    J[q + Q_NB * NJ + k] = beta * (qb - A * v - ci * (pbk - pa) - ce * pbk)
    _f_div(J, k, q + Q_NA * NJ, q + Q_VA * NJ, q + Q_DPA * NJ)
    _f_div(J, k, q + Q_NB * NJ, q + Q_VB * NJ, q + Q_DPB * NJ)
    J[q + Q_FS * NJ + k] = A * (pbk - pa) - J[q + Q_F * NJ + k]


@njit(cache=True, fastmath=_FM, inline="always")
def _f_plant2_k(J, k, ciL, ciR, spL, spR, gp):
    """Order-k coefficients of the 2-DoF plant: fills the state rows at k + 1."""
    X = _XR * NJ
    l1 = gp[G_L1]
    l2 = gp[G_L2]
    x0, x1, x2, x3 = J[X + k], J[X + NJ + k], J[X + 2 * NJ + k], J[X + 3 * NJ + k]
    J[(W_PLANT_L + Q_Z) * NJ + k] = x0 - l1 * x1
    J[(W_PLANT_R + Q_Z) * NJ + k] = x0 + l2 * x1
    J[(W_PLANT_L + Q_V) * NJ + k] = x2 - l1 * x3
    J[(W_PLANT_R + Q_V) * NJ + k] = x2 + l2 * x3
    _f_side_k(J, k, ciL, spL, W_PRED_L, W_PLANT_L, _XR + 4, _XR + 5)
    _f_side_k(J, k, ciR, spR, W_PRED_R, W_PLANT_R, _XR + 6, _XR + 7)
    fL = J[(W_PLANT_L + Q_FS) * NJ + k]
    fR = J[(W_PLANT_R + Q_FS) * NJ + k]
    fz = fL + fR - (gp[G_K00] * x0 + gp[G_K01] * x1) - (gp[G_C00] * x2 + gp[G_C01] * x3)
    mt = -l1 * fL + l2 * fR - (gp[G_K01] * x0 + gp[G_K11] * x1) - (gp[G_C01] * x2 + gp[G_C11] * x3)
    if k == 0:
        fz += gp[G_F0Z]
        mt += gp[G_M0]
    kk = k + 1.0
    J[X + k + 1] = x2 / kk
    J[X + NJ + k + 1] = x3 / kk
    J[X + 2 * NJ + k + 1] = fz / (gp[G_M] * kk)
    J[X + 3 * NJ + k + 1] = mt / (gp[G_J] * kk)
    J[X + 4 * NJ + k + 1] = J[(W_PLANT_L + Q_DPA) * NJ + k] / kk
    J[X + 5 * NJ + k + 1] = J[(W_PLANT_L + Q_DPB) * NJ + k] / kk
    J[X + 6 * NJ + k + 1] = J[(W_PLANT_R + Q_DPA) * NJ + k] / kk
    J[X + 7 * NJ + k + 1] = J[(W_PLANT_R + Q_DPB) * NJ + k] / kk


@njit(cache=True, fastmath=_FM, inline="always")
def _f_plant1_k(J, k, ci, sp, gp):
    """Order-k coefficients of the 1-DoF plant: fills the state rows at k + 1."""
    X = _XR * NJ
    J[(W_PLANT_L + Q_Z) * NJ + k] = J[X + k]
    J[(W_PLANT_L + Q_V) * NJ + k] = J[X + NJ + k]
    _f_side_k(J, k, ci, sp, W_PRED_L, W_PLANT_L, _XR + 2, _XR + 3)
    fz = J[(W_PLANT_L + Q_FS) * NJ + k] - gp[G1_K] * J[X + k] - gp[G1_C] * J[X + NJ + k]
    if k == 0:
        fz += gp[G1_F0]
    kk = k + 1.0
    J[X + k + 1] = J[X + NJ + k] / kk
    J[X + NJ + k + 1] = fz / (gp[G1_M] * kk)
    J[X + 2 * NJ + k + 1] = J[(W_PLANT_L + Q_DPA) * NJ + k] / kk
    J[X + 3 * NJ + k + 1] = J[(W_PLANT_L + Q_DPB) * NJ + k] / kk


@njit(cache=True, fastmath=_FM, inline="always")
def _f_jets(dof, t, n, spL, spR, gp, kindL, epL, kindR, epR, J, same, jmaxL, jmaxR, fricL, fricR):
    """State jets at t up to order n from the state in J's order-0 state coefficients."""
    _f_predictor(kindL, epL, t, spL, n, J, W_PRED_L, -1, jmaxL, fricL)
    ciL = spL[S_CI] if t < spL[S_T_STEP] else spL[S_CI_AFTER]
    if dof == 2:
        _f_predictor(kindR, epR, t, spR, n, J, W_PRED_R, W_PRED_L if same else -1, jmaxR, fricR)
        ciR = spR[S_CI] if t < spR[S_T_STEP] else spR[S_CI_AFTER]
        _f_plant2_k(J, 0, ciL, ciR, spL, spR, gp)
        if n >= 2:
            _f_plant2_k(J, 1, ciL, ciR, spL, spR, gp)
        if n >= 3:
            _f_plant2_k(J, 2, ciL, ciR, spL, spR, gp)
        if n >= 4:
            _f_plant2_k(J, 3, ciL, ciR, spL, spR, gp)
    else:
        _f_plant1_k(J, 0, ciL, spL, gp)
        if n >= 2:
            _f_plant1_k(J, 1, ciL, spL, gp)
        if n >= 3:
            _f_plant1_k(J, 2, ciL, spL, gp)
        if n >= 4:
            _f_plant1_k(J, 3, ciL, spL, gp)


@njit(cache=True, fastmath=_FM, inline="always")
def _f_record(dof, ns, J, row, out):
    X = _XR * NJ
    for i in range(ns):
        out[row, i] = J[X + i * NJ]
        out[row, ns + i] = J[X + i * NJ + 1]
    c = 2 * ns
    out[row, c] = J[(W_PRED_L + R_ZP) * NJ]
    out[row, c + 1] = J[(W_PLANT_L + Q_QA) * NJ]
    out[row, c + 2] = J[(W_PLANT_L + Q_QB) * NJ]
    if dof == 2:
        out[row, c + 3] = J[(W_PRED_R + R_ZP) * NJ]
        out[row, c + 4] = J[(W_PLANT_R + Q_QA) * NJ]
        out[row, c + 5] = J[(W_PLANT_R + Q_QB) * NJ]


@njit(cache=True, fastmath=_FM)
def _f_inside(dof, J, spL, spR, gp):
    X = _XR * NJ
    ns = 8 if dof == 2 else 4
    for j in range(ns):
        if not math.isfinite(J[X + j * NJ]):
            return False
    if dof == 2:
        zl = J[X] - gp[G_L1] * J[X + NJ]
        zr = J[X] + gp[G_L2] * J[X + NJ]
        return abs(zl) * spL[S_A] < spL[S_V0] and abs(zr) * spR[S_A] < spR[S_V0]
    return abs(J[X]) * spL[S_A] < spL[S_V0]


@njit(cache=True, fastmath=_FM)
def _f_setup(kindL, epL, kindR, epR, spL, spR):
    same = kindL == kindR and epL.shape[0] == epR.shape[0]
    if same:
        for i in range(epL.shape[0]):
            if epL[i] != epR[i]:
                same = False
    jmaxL = NJ if kindL == 2 else 2
    jmaxR = NJ if kindR == 2 else 2
    fricL = spL[P_FC] != 0.0 or spL[P_FS] != 0.0 or spL[P_CV] != 0.0
    fricR = spR[P_FC] != 0.0 or spR[P_FS] != 0.0 or spR[P_CV] != 0.0
    return same, jmaxL, jmaxR, fricL, fricR


def _make_run_fast(order: int):  # noqa: ANN202 - returns a numba dispatcher
    """The specialised loop for one Taylor order, a compile-time constant of the closure (its
    loops over orders are then unrolled; numba caches one version per order)."""

    @njit(cache=True, fastmath=_FM)
    def _run_fast(dof, x0, t0, dt, n_steps, sub, spL, spR, gp, kindL, epL, kindR, epR, out):
        ns = x0.shape[0]
        J = np.zeros(_NJROWS * NJ)
        X = _XR * NJ
        for j in range(ns):
            J[X + j * NJ] = x0[j]
        same, jmaxL, jmaxR, fricL, fricR = _f_setup(kindL, epL, kindR, epR, spL, spR)
        rows = 0
        for i in range(n_steps + 1):
            t = t0 + i * dt
            _f_jets(dof, t, order, spL, spR, gp, kindL, epL, kindR, epR, J, same, jmaxL, jmaxR, fricL, fricR)
            if i % sub == 0:
                _f_record(dof, ns, J, rows, out)
                rows += 1
                if rows >= out.shape[0]:
                    break
            for j in range(ns):
                o = X + j * NJ
                acc = J[o + order]
                for k in range(order - 1, -1, -1):
                    acc = acc * dt + J[o + k]
                J[o] = acc
            if not _f_inside(dof, J, spL, spR, gp):
                break
        return rows

    return _run_fast


#: one compiled loop per Taylor order (compiled on first use, then loaded from numba's cache)
_RUN_FAST = {n: _make_run_fast(n) for n in (1, 2, 3, 4)}


def run_fast(dof, x0, t0, dt, n_steps, sub, order, spL, spR, gp, kindL, epL, kindR, epR, out):  # noqa: ANN001, ANN201
    """The specialised Taylor kernel: same arguments and output as ``run`` with method 0."""
    return _RUN_FAST[int(order)](dof, x0, t0, dt, n_steps, sub, spL, spR, gp, kindL, epL, kindR, epR, out)


@njit(cache=True, fastmath=_FM)
def run_fast_rk4(dof, x0, t0, dt, n_steps, sub, spL, spR, gp, kindL, epL, kindR, epR, out):
    """Classical RK4 on the specialised right-hand side (the order-1 jets of ``_f_jets``):
    same arguments (without ``order``) and output as ``run`` with method 1.  The record at an
    output sample reuses the first stage, which is evaluated at that sample's (t, x)."""
    ns = x0.shape[0]
    J = np.zeros(_NJROWS * NJ)
    X = _XR * NJ
    x = x0.copy()
    k1 = np.empty(ns)
    k2 = np.empty(ns)
    k3 = np.empty(ns)
    same, jmaxL, jmaxR, fricL, fricR = _f_setup(kindL, epL, kindR, epR, spL, spR)
    rows = 0
    h = 0.5 * dt
    for i in range(n_steps + 1):
        t = t0 + i * dt
        for j in range(ns):
            J[X + j * NJ] = x[j]
        _f_jets(dof, t, 1, spL, spR, gp, kindL, epL, kindR, epR, J, same, jmaxL, jmaxR, fricL, fricR)
        if i % sub == 0:
            _f_record(dof, ns, J, rows, out)
            rows += 1
            if rows >= out.shape[0]:
                break
        for j in range(ns):
            k1[j] = J[X + j * NJ + 1]
            J[X + j * NJ] = x[j] + h * k1[j]
        _f_jets(dof, t + h, 1, spL, spR, gp, kindL, epL, kindR, epR, J, same, jmaxL, jmaxR, fricL, fricR)
        for j in range(ns):
            k2[j] = J[X + j * NJ + 1]
            J[X + j * NJ] = x[j] + h * k2[j]
        _f_jets(dof, t + h, 1, spL, spR, gp, kindL, epL, kindR, epR, J, same, jmaxL, jmaxR, fricL, fricR)
        for j in range(ns):
            k3[j] = J[X + j * NJ + 1]
            J[X + j * NJ] = x[j] + dt * k3[j]
        _f_jets(dof, t + dt, 1, spL, spR, gp, kindL, epL, kindR, epR, J, same, jmaxL, jmaxR, fricL, fricR)
        for j in range(ns):
            x[j] = x[j] + dt / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + J[X + j * NJ + 1])
            J[X + j * NJ] = x[j]
        if not _f_inside(dof, J, spL, spR, gp):
            break
    return rows

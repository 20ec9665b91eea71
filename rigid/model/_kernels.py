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

Per chamber: ``S_A``, ``S_V0`` are chamber A's piston area and mid-stroke volume, ``S_AB``,
``S_V0B`` chamber B's (equal for a symmetric cylinder).  The force is A_B P_B - A_A P_A; the
predictor's pressures satisfy A_B P_B - A_A P_A = the force it wants,
P_B = P_A + F / A_B + (A_A / A_B - 1) P_A.  A symmetric cylinder takes its own branch, the
equations as they were written for it (A (P_B - P_A), P_B = P_A + F / A), so its numbers stay
those of a symmetric model to the last bit (fast-math may reorder a shared expression).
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
S_AB, S_V0B = 30, 31  # chamber B's piston area and mid-stroke volume (= S_A, S_V0: a symmetric cylinder)
NSP = 32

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
    Ab = sp[S_AB]
    rod = Ab != A or sp[S_V0B] != sp[S_V0]
    fric = sp[P_FC] != 0.0 or sp[P_FS] != 0.0 or sp[P_CV] != 0.0
    for k in range(n + 1):
        f = 0.0
        if fric:
            _fric_k(k, W, zd, W, b + R_FY, sp[P_FC], sp[P_FS], sp[P_VST], sp[P_VS], sp[P_CV])
            f = W[b + R_FF, k]
        W[dP, k] = (sp[P_M] * W[zdd, k] + sp[P_C] * W[zd, k] + sp[P_K] * W[zp, k] + f) / Ab
    dP0 = sp[P_F0] / Ab
    W[dP, 0] += dP0
    split = sp[P_SPLIT]
    for k in range(n + 1):
        W[PA, k] = sp[P_PAST] * W[b + R_S, k] - split * W[dP, k]
        W[PB, k] = W[PA, k] + W[dP, k]
        W[VA, k] = -A * W[zp, k]
        W[VB, k] = Ab * W[zp, k]
    W[PA, 0] += sp[P_PAFIX] + split * dP0
    W[PB, 0] += sp[P_PAFIX] + split * dP0
    if rod:  # A_B P_B - A_A P_A = the force: P_B = P_A + dP + (A_A / A_B - 1) P_A
        rm1 = A / Ab - 1.0
        for k in range(n + 1):
            W[PB, k] += rm1 * W[PA, k]
    W[VA, 0] += sp[S_V0]
    W[VB, 0] += sp[S_V0B]
    for k in range(n):
        W[PAd, k] = (k + 1) * W[PA, k + 1]
        W[PBd, k] = (k + 1) * W[PB, k + 1]
    beta = sp[S_BETA]
    ci = sp[P_CI]
    ce = sp[P_CE]
    for k in range(n):
        W[b + R_QA, k] = (-A * W[zd, k] + _mul_k(k, W, VA, PAd) / beta + ci * (W[PA, k] - W[PB, k])
                          + ce * W[PA, k])
        W[b + R_QB, k] = (Ab * W[zd, k] + _mul_k(k, W, VB, PBd) / beta + ci * (W[PB, k] - W[PA, k])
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
    Ab = sp[S_AB]
    zk = W[b + Q_Z, k]
    W[b + Q_VA, k] = -A * zk
    W[b + Q_VB, k] = Ab * zk
    if k == 0:
        W[b + Q_VA, 0] += sp[S_V0]
        W[b + Q_VB, 0] += sp[S_V0B]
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
    W[b + Q_NB, k] = beta * (qb - Ab * v - ci * (pbk - pa) - ce * pbk)
    _div_k(k, W, b + Q_NA, b + Q_VA, b + Q_DPA)
    _div_k(k, W, b + Q_NB, b + Q_VB, b + Q_DPB)
    if Ab != A:
        W[b + Q_FS, k] = Ab * pbk - A * pa - W[b + Q_F, k]
    else:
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
        return (abs(zl) * spL[S_A] < spL[S_V0] and abs(zr) * spR[S_A] < spR[S_V0]
                and abs(zl) * spL[S_AB] < spL[S_V0B] and abs(zr) * spR[S_AB] < spR[S_V0B])
    return abs(x[0]) * spL[S_A] < spL[S_V0] and abs(x[0]) * spL[S_AB] < spL[S_V0B]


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
# Specialised kernel: the same Taylor scheme written out per model structure and order.
#
# ``rigid/model/_fast_kernels.py`` is generated by ``rigid/model/_fastgen.py`` from the
# equations above: one local variable per jet coefficient, the step straight-line code with
# the Cauchy products at literal orders, what does not change within a run decided once
# (same command on both sides, friction terms present), the record only at output samples
# from the step's own jets.  Each loop compiles on its first use (a few seconds of CPU) and
# is then loaded from numba's disk cache; only the loop that a call needs is compiled.
# ===========================================================================================


def single_rod(dof, spL, spR):
    """Whether a cylinder's chambers differ (single-rod): the generated loops hold symmetric
    cylinders only, so such a model runs on the generic kernel (:func:`run`), whose jets carry
    chamber B's own area and volume (a fast path for ``rigid simulate`` of single-rod rigs would
    not shorten an analysis)."""
    sides = (spL, spR) if int(dof) == 2 else (spL,)
    return any(sp[S_AB] != sp[S_A] or sp[S_V0B] != sp[S_V0] for sp in sides)


def run_fast(dof, x0, t0, dt, n_steps, sub, order, spL, spR, gp, kindL, epL, kindR, epR, out):
    """The specialised Taylor kernel: same arguments and output as ``run`` with method 0."""
    from rigid.model import _fast_kernels as F

    fn = getattr(F, f"run_taylor{int(order)}_{int(dof)}")
    return fn(x0, t0, dt, n_steps, sub, spL, spR, gp, kindL, epL, kindR, epR, out)


def run_fast_rk4(dof, x0, t0, dt, n_steps, sub, spL, spR, gp, kindL, epL, kindR, epR, out):
    """Classical RK4 on the specialised right-hand side: same arguments (without ``order``) and
    output as ``run`` with method 1; the record at an output sample reuses the first stage."""
    from rigid.model import _fast_kernels as F

    fn = getattr(F, f"run_rk4_{int(dof)}")
    return fn(x0, t0, dt, n_steps, sub, spL, spR, gp, kindL, epL, kindR, epR, out)

"""Compiled time stepping of the independent simulator (classical RK4, digital controller).

The controller runs at ``ctrl_hz`` with a zero-order hold; the plant is integrated with a
fixed RK4 step ``nsub`` times per controller tick, and the mean of the plant's outputs over
each tick is recorded (a boxcar before the anti-alias FIR of :mod:`independent.sim`).

Plant state (2-DoF): ``[z, theta, v, omega, pLa, pLb, pRa, pRb, xvL, xvR]``.
1-DoF force drive: ``[x, v, F_act]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__: list[str] = []

# --- 2-DoF parameter vector ---------------------------------------------------------------
(M, J, L1, L2, LS1, LS2, K1, K2, C1, C2, FS1, FS2, G,
 A_L, A_R, V0_L, V0_R, BETA_L, BETA_R, CI_L, CI_R, CE_L, CE_R,
 FC_L, FC_R, FST_L, FST_R, VST, VEPS, CV_L, CV_R,
 KV_L, KV_R, U0, PS, PT, DP0, TAU_V,
 KP, KI, KFF, UMAX, ZOFF_L, ZOFF_R, ZGAIN_L, ZGAIN_R) = range(46)
# -- single-rod cylinders: chamber B's own piston area and volume (A_L/V0_L above are chamber A's;
#    equal values give the symmetric cylinder, bit for bit)
AB_L, AB_R, V0B_L, V0B_R = range(46, 50)
NP2 = 50
#: recorded per tick (2-DoF)
NREC2 = 18  # zL, zR, pLa, pLb, pRa, pRb, qLa, qLb, qRa, qRb, z, th, v, w, xvL, xvR, vL, vR

# --- 1-DoF parameter vector ---------------------------------------------------------------
(M1, K1_1, K3_1, C_1, FC_1, FST_1, VST_1, VEPS_1, CV_1, F0_1, TAU_F, KP_1, KD_1, KI_1, MFF_1, FMAX_1,
 XOFF_1, XGAIN_1) = range(18)
NP1 = 18
NREC1 = 4  # x, v, force on the mass, acceleration


@njit(cache=True)
def _sqrtdp(dp: float, dp0: float) -> float:
    """Orifice law sign(dp) sqrt(|dp|), made smooth within +-dp0."""
    return dp / (dp * dp + dp0 * dp0) ** 0.25


@njit(cache=True)
def _friction(v: float, fc: float, fst: float, vst: float, veps: float, cv: float) -> float:
    s = v / math.sqrt(v * v + veps * veps)
    return (fc + fst * math.exp(-(v / vst) ** 2)) * s + cv * v


@njit(cache=True)
def valve_flows(xv: float, pa: float, pb: float, kv: float, u0: float, ps: float, pt: float, dp0: float
                ) -> tuple[float, float]:
    """Flows into chambers A and B of a 4-way underlapped servo valve at spool ``xv``."""
    o1 = max(u0 + xv, 0.0)   # P -> B and A -> T
    o2 = max(u0 - xv, 0.0)   # P -> A and B -> T
    qb = kv * (o1 * _sqrtdp(ps - pb, dp0) - o2 * _sqrtdp(pb - pt, dp0))
    qa = kv * (o2 * _sqrtdp(ps - pa, dp0) - o1 * _sqrtdp(pa - pt, dp0))
    return qa, qb


@njit(cache=True)
def _rhs2(x: np.ndarray, uL: float, uR: float, p: np.ndarray, dx: np.ndarray) -> None:
    z, th, v, w = x[0], x[1], x[2], x[3]
    zl, zr = z - p[L1] * th, z + p[L2] * th
    vl, vr = v - p[L1] * w, v + p[L2] * w
    forces = np.empty(2)
    for s in range(2):
        zs = zl if s == 0 else zr
        vs = vl if s == 0 else vr
        a = p[A_L + s]
        pa, pb = x[4 + 2 * s], x[5 + 2 * s]
        qa, qb = valve_flows(x[8 + s], pa, pb, p[KV_L + s], p[U0], p[PS], p[PT], p[DP0])
        ab = p[AB_L + s]  # chamber B's area (single-rod: differs from chamber A's)
        va, vb = p[V0_L + s] - a * zs, p[V0B_L + s] + ab * zs
        qi = p[CI_L + s] * (pa - pb)
        beta = p[BETA_L + s]
        dx[4 + 2 * s] = beta / va * (qa + a * vs - qi - p[CE_L + s] * pa)
        dx[5 + 2 * s] = beta / vb * (qb - ab * vs + qi - p[CE_L + s] * pb)
        # p_b A_b - p_a A_a, written so that equal areas give a (pb - pa) exactly
        forces[s] = a * (pb - pa) + (ab - a) * pb - _friction(vs, p[FC_L + s], p[FST_L + s], p[VST], p[VEPS], p[CV_L + s])
        dx[8 + s] = ((uL if s == 0 else uR) - x[8 + s]) / p[TAU_V]
    # spring packs at -ls1 (left) and +ls2 (right)
    f1 = p[FS1] - p[K1] * (z - p[LS1] * th) - p[C1] * (v - p[LS1] * w)
    f2 = p[FS2] - p[K2] * (z + p[LS2] * th) - p[C2] * (v + p[LS2] * w)
    dx[0], dx[1] = v, w
    dx[2] = (forces[0] + forces[1] + f1 + f2 - p[M] * p[G]) / p[M]
    dx[3] = (-p[L1] * forces[0] + p[L2] * forces[1] - p[LS1] * f1 + p[LS2] * f2) / p[J]


@njit(cache=True)
def _rk4_2(x: np.ndarray, h: float, a1: float, a2: float, p: np.ndarray, k1: np.ndarray, k2: np.ndarray,
         k3: np.ndarray, k4: np.ndarray, tmp: np.ndarray) -> None:
    _rhs2(x, a1, a2, p, k1)
    for i in range(x.size):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    _rhs2(tmp, a1, a2, p, k2)
    for i in range(x.size):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    _rhs2(tmp, a1, a2, p, k3)
    for i in range(x.size):
        tmp[i] = x[i] + h * k3[i]
    _rhs2(tmp, a1, a2, p, k4)
    for i in range(x.size):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def run2(x: np.ndarray, p: np.ndarray, refL: np.ndarray, drefL: np.ndarray, refR: np.ndarray,
         drefR: np.ndarray, kq0L: float, kq0R: float, dt_ctrl: float, nsub: int, integ: np.ndarray,
         out: np.ndarray) -> int:
    """Run ``refL.size`` controller ticks; fills ``out[j]`` with tick means; returns ticks done."""
    n = refL.size
    h = dt_ctrl / nsub
    k1, k2, k3, k4, tmp = np.empty(x.size), np.empty(x.size), np.empty(x.size), np.empty(x.size), np.empty(x.size)
    rec = np.empty(NREC2)
    for j in range(n):
        # digital position loop: PI on each cylinder's measured position + velocity feed-forward
        uu = np.empty(2)
        for s in range(2):
            zs = x[0] - p[L1] * x[1] if s == 0 else x[0] + p[L2] * x[1]
            meas = p[ZGAIN_L + s] * zs + p[ZOFF_L + s]
            ref = refL[j] if s == 0 else refR[j]
            dref = drefL[j] if s == 0 else drefR[j]
            e = ref - meas
            integ[s] += e * dt_ctrl
            kq0 = kq0L if s == 0 else kq0R
            u = p[KP] * e + p[KI] * integ[s] + p[KFF] * (0.5 * (p[A_L + s] + p[AB_L + s])) * dref / kq0
            uu[s] = min(max(u, -p[UMAX]), p[UMAX])
        for i in range(NREC2):
            out[j, i] = 0.0
        for _ in range(nsub):
            _rk4_2(x, h, uu[0], uu[1], p, k1, k2, k3, k4, tmp)
            _record2(x, p, rec)
            for i in range(NREC2):
                out[j, i] += rec[i] / nsub
        if not np.all(np.isfinite(x)):
            return j
    return n


@njit(cache=True)
def _record2(x: np.ndarray, p: np.ndarray, rec: np.ndarray) -> None:
    z, th, v, w = x[0], x[1], x[2], x[3]
    rec[0], rec[1] = z - p[L1] * th, z + p[L2] * th
    for i in range(4):
        rec[2 + i] = x[4 + i]
    for s in range(2):
        qa, qb = valve_flows(x[8 + s], x[4 + 2 * s], x[5 + 2 * s], p[KV_L + s], p[U0], p[PS], p[PT], p[DP0])
        rec[6 + 2 * s], rec[7 + 2 * s] = qa, qb
    rec[10], rec[11], rec[12], rec[13] = z, th, v, w
    rec[14], rec[15] = x[8], x[9]
    rec[16], rec[17] = v - p[L1] * w, v + p[L2] * w


@njit(cache=True)
def _rhs1(x: np.ndarray, fcmd: float, unused: float, p: np.ndarray, dx: np.ndarray) -> None:
    xx, v, fa = x[0], x[1], x[2]
    fr = _friction(v, p[FC_1], p[FST_1], p[VST_1], p[VEPS_1], p[CV_1])
    dx[0] = v
    dx[1] = (fa - p[K1_1] * xx - p[K3_1] * xx**3 - p[C_1] * v - fr + p[F0_1]) / p[M1]
    dx[2] = (fcmd - fa) / p[TAU_F]


@njit(cache=True)
def _rk4_1(x: np.ndarray, h: float, a1: float, a2: float, p: np.ndarray, k1: np.ndarray, k2: np.ndarray,
         k3: np.ndarray, k4: np.ndarray, tmp: np.ndarray) -> None:
    _rhs1(x, a1, a2, p, k1)
    for i in range(x.size):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    _rhs1(tmp, a1, a2, p, k2)
    for i in range(x.size):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    _rhs1(tmp, a1, a2, p, k3)
    for i in range(x.size):
        tmp[i] = x[i] + h * k3[i]
    _rhs1(tmp, a1, a2, p, k4)
    for i in range(x.size):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def run1(x: np.ndarray, p: np.ndarray, ref: np.ndarray, dref: np.ndarray, ddref: np.ndarray, fff: np.ndarray,
         dt_ctrl: float, nsub: int, integ: np.ndarray, out: np.ndarray) -> int:
    """1-DoF force drive: PID position loop with mass feed-forward plus an open-loop force ``fff``."""
    n = ref.size
    h = dt_ctrl / nsub
    k1, k2, k3, k4, tmp = np.empty(x.size), np.empty(x.size), np.empty(x.size), np.empty(x.size), np.empty(x.size)
    d = np.empty(3)
    for j in range(n):
        meas = p[XGAIN_1] * x[0] + p[XOFF_1]
        e = ref[j] - meas
        integ[0] += e * dt_ctrl
        f = p[KP_1] * e + p[KD_1] * (dref[j] - p[XGAIN_1] * x[1]) + p[KI_1] * integ[0]
        f += p[MFF_1] * ddref[j] + fff[j]
        f = min(max(f, -p[FMAX_1]), p[FMAX_1])
        for i in range(NREC1):
            out[j, i] = 0.0
        for _ in range(nsub):
            _rk4_1(x, h, f, 0.0, p, k1, k2, k3, k4, tmp)
            _rhs1(x, f, 0.0, p, d)
            out[j, 0] += x[0] / nsub
            out[j, 1] += x[1] / nsub
            out[j, 2] += x[2] / nsub
            out[j, 3] += d[1] / nsub
        if not np.all(np.isfinite(x)):
            return j
    return n

"""Compiled kernel of :mod:`rigid.model.replay`: the plant driven by logged inputs.

Classical RK4 with a fixed step on the plant's ODE (the right-hand side of
:func:`rigid.model._kernels.jets2` / ``jets1`` at order 1, without the predictor): the
chamber pressures follow the continuity equation (paper eq. 1) with the *logged* entrance
flows, the mold follows the equation of motion (paper eq. 2, docs/design.md section 2.3).  The
logged inputs are interpolated linearly between samples.  The segments of one call are
shared out between threads (:func:`replay`).

Parameter vector ``rp`` (indices ``RP_*`` below), one layout for both DoF: the 1-DoF
model uses the left-side slots and ``K00``, ``C00``, ``F0``.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit

from rigid.model._kernels import _FM

__all__: list[str] = []

(RP_M, RP_J, RP_L1, RP_L2, RP_K00, RP_K01, RP_K11, RP_C00, RP_C01, RP_C11, RP_F0, RP_M0,
 RP_FCL, RP_FCR, RP_VS, RP_AL, RP_AR, RP_V0L, RP_V0R, RP_BETA, RP_CIL, RP_CIR, RP_CEL,
 RP_CER) = range(24)
# chamber B's piston area and volume (single-rod cylinders; equal to RP_AL.. for a symmetric one)
RP_ABL, RP_ABR, RP_V0BL, RP_V0BR = range(24, 28)
NRP = 28

#: drive codes
DRIVE_FLOWS, DRIVE_FORCES = 0, 1


@njit(cache=True, fastmath=_FM)
def _side_flows(z, v, pa, pb, qa, qb, A, V0, beta, ci, ce, Ab, V0b):
    """Pressure rates (dP_A/dt, dP_B/dt) [Pa/s] of one cylinder (paper eq. 1 solved for dP/dt;
    chamber B with its own area ``Ab`` and volume ``V0b``)."""
    dpa = beta * (qa + A * v - ci * (pa - pb) - ce * pa) / (V0 - A * z)
    dpb = beta * (qb - Ab * v - ci * (pb - pa) - ce * pb) / (V0b + Ab * z)
    return dpa, dpb


@njit(cache=True, fastmath=_FM)
def _rhs(dof, drive, rp, x, u, dx):
    """x' = f(x, u) for the plant; ``u`` holds the interpolated inputs at this time."""
    vs = rp[RP_VS]
    if dof == 2:
        l1 = rp[RP_L1]
        l2 = rp[RP_L2]
        zl = x[0] - l1 * x[1]
        zr = x[0] + l2 * x[1]
        vl = x[2] - l1 * x[3]
        vr = x[2] + l2 * x[3]
        if drive == DRIVE_FLOWS:
            AL = rp[RP_AL]
            AR = rp[RP_AR]
            beta = rp[RP_BETA]
            dx[4], dx[5] = _side_flows(zl, vl, x[4], x[5], u[0], u[1], AL, rp[RP_V0L], beta,
                                       rp[RP_CIL], rp[RP_CEL], rp[RP_ABL], rp[RP_V0BL])
            dx[6], dx[7] = _side_flows(zr, vr, x[6], x[7], u[2], u[3], AR, rp[RP_V0R], beta,
                                       rp[RP_CIR], rp[RP_CER], rp[RP_ABR], rp[RP_V0BR])
            fl = AL * (x[5] - x[4]) + (rp[RP_ABL] - AL) * x[5]
            fr = AR * (x[7] - x[6]) + (rp[RP_ABR] - AR) * x[7]
        else:
            fl = u[0]
            fr = u[1]
        fl -= rp[RP_FCL] * math.tanh(vl / vs)
        fr -= rp[RP_FCR] * math.tanh(vr / vs)
        fz = (fl + fr - rp[RP_K00] * x[0] - rp[RP_K01] * x[1] - rp[RP_C00] * x[2] - rp[RP_C01] * x[3]
              + rp[RP_F0])
        mt = (-l1 * fl + l2 * fr - rp[RP_K01] * x[0] - rp[RP_K11] * x[1] - rp[RP_C01] * x[2]
              - rp[RP_C11] * x[3] + rp[RP_M0])
        dx[0] = x[2]
        dx[1] = x[3]
        dx[2] = fz / rp[RP_M]
        dx[3] = mt / rp[RP_J]
    else:
        if drive == DRIVE_FLOWS:
            A = rp[RP_AL]
            dx[2], dx[3] = _side_flows(x[0], x[1], x[2], x[3], u[0], u[1], A, rp[RP_V0L], rp[RP_BETA],
                                       rp[RP_CIL], rp[RP_CEL], rp[RP_ABL], rp[RP_V0BL])
            f = A * (x[3] - x[2]) + (rp[RP_ABL] - A) * x[3]
        else:
            f = u[0]
        f += -rp[RP_FCL] * math.tanh(x[1] / vs) - rp[RP_K00] * x[0] - rp[RP_C00] * x[1] + rp[RP_F0]
        dx[0] = x[1]
        dx[1] = f / rp[RP_M]


@njit(cache=True, fastmath=_FM)
def _outputs(dof, drive, rp, x, out, row):
    """Measured quantities of state ``x`` into ``out[row]``: piston displacements (and pressures)."""
    if dof == 2:
        out[row, 0] = x[0] - rp[RP_L1] * x[1]
        out[row, 1] = x[0] + rp[RP_L2] * x[1]
        if drive == DRIVE_FLOWS:
            for i in range(4):
                out[row, 2 + i] = x[4 + i]
    else:
        out[row, 0] = x[0]
        if drive == DRIVE_FLOWS:
            out[row, 1] = x[2]
            out[row, 2] = x[3]


@njit(cache=True, fastmath=_FM, nogil=True)
def _replay_serial(dof, drive, rp, u, dt_log, sub, x0s, starts, length, outs):
    """:func:`replay` of the segments given, one after the other (a segment's integration is
    written out here, not a compiled function of its own: one level of compiled calls less on a
    cold cache)."""
    h = dt_log / sub
    ns = x0s.shape[1]
    nu = u.shape[1]
    x = np.empty(ns)
    xt = np.empty(ns)
    k1 = np.empty(ns)
    k2 = np.empty(ns)
    k3 = np.empty(ns)
    k4 = np.empty(ns)
    ua = np.empty(nu)
    um = np.empty(nu)
    ub = np.empty(nu)
    inv = 1.0 / sub
    for seg in range(x0s.shape[0]):
        out = outs[seg]
        start = starts[seg]
        for q in range(ns):
            x[q] = x0s[seg, q]
        for j in range(length):
            _outputs(dof, drive, rp, x, out, j)
            if j == length - 1:
                break
            i = start + j
            for s in range(sub):
                fa = s * inv
                fm = (s + 0.5) * inv
                fb = (s + 1.0) * inv
                for c in range(nu):
                    d = u[i + 1, c] - u[i, c]
                    ua[c] = u[i, c] + fa * d
                    um[c] = u[i, c] + fm * d
                    ub[c] = u[i, c] + fb * d
                _rhs(dof, drive, rp, x, ua, k1)
                for q in range(ns):
                    xt[q] = x[q] + 0.5 * h * k1[q]
                _rhs(dof, drive, rp, xt, um, k2)
                for q in range(ns):
                    xt[q] = x[q] + 0.5 * h * k2[q]
                _rhs(dof, drive, rp, xt, um, k3)
                for q in range(ns):
                    xt[q] = x[q] + h * k3[q]
                _rhs(dof, drive, rp, xt, ub, k4)
                for q in range(ns):
                    x[q] += h / 6.0 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q])
            finite = True
            for q in range(ns):
                if not math.isfinite(x[q]):
                    finite = False
            if not finite:
                for jj in range(j + 1, length):
                    for c in range(out.shape[1]):
                        out[jj, c] = np.nan
                break


_POOL: tuple[int, int, ThreadPoolExecutor] | None = None


def _pool(workers: int) -> ThreadPoolExecutor:
    """The threads that replay segments beside the calling thread: started on the first
    replay that shares its segments, one set per process (a replay takes a few milliseconds,
    starting threads for each would cost as much; a forked worker starts its own)."""
    global _POOL
    if _POOL is None or _POOL[0] != os.getpid() or _POOL[1] < workers:
        _POOL = (os.getpid(), workers, ThreadPoolExecutor(max_workers=workers, thread_name_prefix="rigid-replay"))
    return _POOL[2]


def replay(dof, drive, rp, u, dt_log, sub, x0s, starts, length, out):
    """Integrate every segment ``k`` from ``x0s[k]`` at sample ``starts[k]`` for ``length`` samples.

    ``u`` (n_samples, n_inputs) are the logged inputs on the uniform time base of step
    ``dt_log``; each sample interval is split into ``sub`` RK4 steps.  ``out`` (n_seg,
    length, n_out) receives the outputs at the samples (row 0 from the initial state); a
    segment that blows up is filled with NaN from there on.

    The segments are shared out in contiguous groups between the calling thread and
    ``numba.get_num_threads() - 1`` pool threads (the kernel releases the GIL); with one numba
    thread, or one segment, the calling thread runs them all.  Each segment is the same serial
    integration wherever it runs, so the numbers do not depend on the split.  (A numba
    ``prange`` loop did the same work, but its parallel lowering cost more on a cold cache than
    the whole serial kernel, and its workers' spinning cost CPU: benchmarks/README.md, "First run".)
    """
    import numba

    n_seg = x0s.shape[0]
    workers = min(numba.get_num_threads(), n_seg)
    if workers <= 1:
        _replay_serial(dof, drive, rp, u, dt_log, sub, x0s, starts, length, out)
        return
    bounds = [n_seg * i // workers for i in range(workers + 1)]
    futures = [_pool(workers - 1).submit(_replay_serial, dof, drive, rp, u, dt_log, sub, x0s[a:b], starts[a:b],
                                         length, out[a:b]) for a, b in zip(bounds[1:-1], bounds[2:])]
    try:
        _replay_serial(dof, drive, rp, u, dt_log, sub, x0s[:bounds[1]], starts[:bounds[1]], length,
                       out[:bounds[1]])
    finally:
        for f in futures:
            f.result()

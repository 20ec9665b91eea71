"""Compiled kernels of the estimation stage (numba, private).

Real-arithmetic, per-sample recursions that replace the Python loops and the complex modal
``lfilter`` passes of the fast path and of the noise likelihood:

* :func:`riccati_transient` - the exact (Joseph-form, as filterpy) covariance recursion until
  convergence, with its per-sample gains and covariances;
* :func:`filter_mean` - the filter mean ``x_k = F x_{k-1} + K_k (y_k - H F x_{k-1})`` over the
  whole log (time-varying gains for the first samples, the steady gain after), innovations
  included, one pass;
* :func:`smooth_mean` - the RTS mean ``x_s[k] = x_f[k] + G_k (x_s[k+1] - F x_f[k])`` backward,
  in place over the filtered means (one pass, no extra (n, m) array);
* :func:`smoothed_cov_tail`, :func:`smoothed_cov_head` - the smoothed covariance recursion at
  the end (until converged) and at the start;
* :func:`sda` - the structured doubling algorithm for the steady-state Riccati equation;
* :func:`allpole_sse` - the innovations of the steady filter as an all-pole recursion over
  the differenced samples (same direct-form-II-transposed arithmetic as ``lfilter``), summed
  squares only;
* :func:`acf` - autocorrelations of the standardised innovations in one pass.

The recursions are the textbook (filterpy) forms, not a re-parameterisation, so they agree
with the reference to rounding; they are latency bound (4 states, ~30 flops per sample), so
no fast-math.  ``nogil=True`` throughout: channels can run in threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__: list[str] = []

_OPTS = dict(cache=True, nogil=True)


@njit(**_OPTS)
def _rel_change(Pn, Po):
    m = Pn.shape[0]
    d = np.empty(m)
    for i in range(m):
        v = np.sqrt(abs(Pn[i, i]))
        d[i] = v if v != 0.0 else 1.0
    best = 0.0
    for i in range(m):
        for j in range(m):
            c = abs(Pn[i, j] - Po[i, j]) / (d[i] * d[j])
            if c > best:
                best = c
    return best


@njit(**_OPTS)
def _mm(A, B):
    m, p, q = A.shape[0], A.shape[1], B.shape[1]
    C = np.zeros((m, q))
    for i in range(m):
        for k in range(p):
            a = A[i, k]
            for j in range(q):
                C[i, j] += a * B[k, j]
    return C


@njit(**_OPTS)
def _mmt(A, B):
    """``A @ B.T``."""
    m, p, q = A.shape[0], A.shape[1], B.shape[0]
    C = np.zeros((m, q))
    for i in range(m):
        for j in range(q):
            s = 0.0
            for k in range(p):
                s += A[i, k] * B[j, k]
            C[i, j] = s
    return C


@njit(**_OPTS)
def riccati_transient(F, Q, r, P0, max_steps, tol, stall_steps, stall_level):
    """Exact covariance recursion from ``P0`` until the filtered covariance converges.

    Returns ``(K, Pf, Pp_next, S, converged)`` trimmed to the steps run: per sample ``k``
    the gain, filtered covariance, next prediction covariance and innovation variance.
    ``tol < 0`` never stops early.
    """
    m = F.shape[0]
    cap = min(max_steps, 1024)
    K_a = np.empty((cap, m))
    Pf_a = np.empty((cap, m, m))
    Ppn_a = np.empty((cap, m, m))
    S_a = np.empty(cap)
    Pp = P0.copy()
    IKH = np.empty((m, m))
    best = np.inf
    stall = 0
    converged = False
    n = 0
    for k in range(max_steps):
        if k == cap:
            cap = min(2 * cap, max_steps)
            K2 = np.empty((cap, m))
            Pf2 = np.empty((cap, m, m))
            Ppn2 = np.empty((cap, m, m))
            S2 = np.empty(cap)
            K2[:k] = K_a[:k]
            Pf2[:k] = Pf_a[:k]
            Ppn2[:k] = Ppn_a[:k]
            S2[:k] = S_a[:k]
            K_a, Pf_a, Ppn_a, S_a = K2, Pf2, Ppn2, S2
        S = Pp[0, 0] + r
        K = Pp[:, 0] / S
        for i in range(m):
            for j in range(m):
                IKH[i, j] = 1.0 if i == j else 0.0
            IKH[i, 0] -= K[i]
        Pf = _mmt(_mm(IKH, Pp), IKH)
        for i in range(m):
            for j in range(m):
                Pf[i, j] += r * K[i] * K[j]
        Ppn = _mmt(_mm(F, Pf), F)
        for i in range(m):
            for j in range(m):
                Ppn[i, j] += Q[i, j]
        K_a[k] = K
        Pf_a[k] = Pf
        Ppn_a[k] = Ppn
        S_a[k] = S
        n = k + 1
        if k > 0 and tol >= 0.0:
            ch = _rel_change(Pf, Pf_a[k - 1])
            if ch <= tol:
                converged = True
                break
            if ch < best * 0.999:
                best = ch
                stall = 0
            else:
                stall += 1
                if best < stall_level and stall >= stall_steps:
                    converged = True
                    break
        Pp = Ppn
    return K_a[:n].copy(), Pf_a[:n].copy(), Ppn_a[:n].copy(), S_a[:n].copy(), converged


@njit(**_OPTS)
def filter_mean(y, F, x0, K_head, K_ss, xf, innov):
    """Filter mean over the whole log into ``xf`` (n, m) and ``innov`` (n,).

    ``x_{k|k} = x_{k|k-1} + K_k e_k``, ``e_k = y_k - x_{k|k-1}[0]``, ``x_{k+1|k} = F x_{k|k}``,
    with ``K_k = K_head[k]`` for the first ``len(K_head)`` samples and ``K_ss`` after.
    ``F`` is upper triangular (Pascal).
    """
    n = y.shape[0]
    m = F.shape[0]
    nh = K_head.shape[0]
    x = x0.copy()
    xp = np.empty(m)
    for k in range(n):
        e = y[k] - x[0]
        innov[k] = e
        if k < nh:
            for i in range(m):
                x[i] = x[i] + K_head[k, i] * e
        else:
            for i in range(m):
                x[i] = x[i] + K_ss[i] * e
        for i in range(m):
            xf[k, i] = x[i]
        for i in range(m):
            s = 0.0
            for j in range(i, m):
                s += F[i, j] * x[j]
            xp[i] = s
        for i in range(m):
            x[i] = xp[i]


@njit(**_OPTS)
def smooth_mean(xf, F, G_head, G_ss):
    """RTS mean, in place: on return ``xf`` holds the smoothed means.

    ``x_s[k] = x_f[k] + G_k (x_s[k+1] - F x_f[k])`` for ``k = n-2 .. 0``, ``G_k = G_head[k]``
    for the first ``len(G_head)`` samples and ``G_ss`` after; ``x_s[n-1] = x_f[n-1]``.
    """
    n, m = xf.shape
    nh = G_head.shape[0]
    d = np.empty(m)
    for k in range(n - 2, -1, -1):
        for i in range(m):
            s = 0.0
            for j in range(i, m):
                s += F[i, j] * xf[k, j]
            d[i] = xf[k + 1, i] - s
        if k < nh:
            for i in range(m):
                s = 0.0
                for j in range(m):
                    s += G_head[k, i, j] * d[j]
                xf[k, i] += s
        else:
            for i in range(m):
                s = 0.0
                for j in range(m):
                    s += G_ss[i, j] * d[j]
                xf[k, i] += s


@njit(**_OPTS)
def smoothed_cov_tail(Pf_ss, Pp_ss, G_ss, max_steps, tol, stall_steps, stall_level):
    """Smoothed covariances backward from the last sample with the steady gain, until
    converged: ``(nt, m, m)``, first entry ``Pf_ss`` (the last sample), in backward order."""
    m = Pf_ss.shape[0]
    cap = 256
    out = np.empty((cap, m, m))
    out[0] = Pf_ss
    n = 1
    Ps = Pf_ss.copy()
    best = np.inf
    stall = 0
    D = np.empty((m, m))
    for _ in range(max_steps):
        for i in range(m):
            for j in range(m):
                D[i, j] = Ps[i, j] - Pp_ss[i, j]
        Pn = _mmt(_mm(G_ss, D), G_ss)
        for i in range(m):
            for j in range(m):
                Pn[i, j] += Pf_ss[i, j]
        ch = _rel_change(Pn, Ps)
        if n == cap:
            cap *= 2
            o2 = np.empty((cap, m, m))
            o2[:n] = out[:n]
            out = o2
        out[n] = Pn
        n += 1
        Ps = Pn
        if ch <= tol:
            break
        if ch < best * 0.999:
            best = ch
            stall = 0
        else:
            stall += 1
            if best < stall_level and stall >= stall_steps:
                break
    return out[:n].copy()


@njit(**_OPTS)
def smoothed_cov_head(Pf, Ppn, G, Ps_end):
    """Smoothed covariances ``Ps[k] = Pf[k] + G[k] (Ps[k+1] - Ppn[k]) G[k]'`` for
    ``k = len(Pf)-1 .. 0``, with ``Ps[len(Pf)] = Ps_end``."""
    nh, m = Pf.shape[0], Pf.shape[1]
    out = np.empty((nh, m, m))
    Ps = Ps_end.copy()
    D = np.empty((m, m))
    for k in range(nh - 1, -1, -1):
        for i in range(m):
            for j in range(m):
                D[i, j] = Ps[i, j] - Ppn[k, i, j]
        Pn = _mmt(_mm(G[k], D), G[k])
        for i in range(m):
            for j in range(m):
                Pn[i, j] += Pf[k, i, j]
        out[k] = Pn
        Ps = Pn
    return out


@njit(**_OPTS)
def sda(F, Q, r, max_iter):
    """Structured doubling for ``P = F P F' - F P H'(H P H' + r)^-1 H P F' + Q`` (see
    :func:`rigid.estimate._kinematic.steady_prediction_sda`); returns the symmetrised ``P``."""
    m = F.shape[0]
    A = F.T.copy()
    G = np.zeros((m, m))
    G[0, 0] = 1.0 / r
    Hk = Q.copy()
    eye = np.eye(m)
    for _ in range(max_iter):
        W = np.linalg.inv(eye + G @ Hk)
        AW = A @ W
        H_new = Hk + A.T @ Hk @ W @ A
        G = G + AW @ G @ A.T
        A = AW @ A
        done = np.max(np.abs(H_new - Hk)) <= 1e-15 * np.max(np.abs(H_new))
        Hk = H_new
        if done:
            break
    return 0.5 * (Hk + Hk.T)


@njit(**_OPTS)
def allpole_sse(d, den, zi):
    """Sum of squares of ``e`` with ``den(z^-1) e = d`` per row (``den[0] = 1``), started
    from the direct-form-II-transposed state ``zi`` (as ``lfilter([1], den, d, axis=1, zi=zi)``)."""
    b, L = d.shape
    m = den.shape[0] - 1
    z = np.empty(m)
    total = 0.0
    for r_ in range(b):
        for i in range(m):
            z[i] = zi[r_, i]
        for k in range(L):
            e = d[r_, k] + z[0]
            for i in range(m - 1):
                z[i] = z[i + 1] - den[i + 1] * e
            z[m - 1] = -den[m] * e
            total += e * e
    return total


@njit(**_OPTS)
def standardise(innov, S, start):
    """``innov[start:] / sqrt(S[start:])`` in one pass."""
    n = innov.shape[0] - start
    out = np.empty(max(n, 0))
    for k in range(n):
        out[k] = innov[start + k] / np.sqrt(S[start + k])
    return out

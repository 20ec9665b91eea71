"""Compiled kernels of the estimation stage (numba, private).

Real-arithmetic, per-sample recursions that replace the Python loops and the complex modal
``lfilter`` passes of the fast path and of the noise likelihood:

* :func:`riccati_transient` - the exact (Joseph-form, as filterpy) covariance recursion until
  convergence, with its per-sample gains and covariances;
* :func:`filter_mean` - the filter mean ``x_k = F x_{k-1} + K_k (y_k - H F x_{k-1})`` over the
  whole log (time-varying gains for the first samples, the steady gain after), innovations
  included, one pass (:func:`filter_innov`: the innovations alone);
* :func:`smooth_mean` - the RTS mean ``x_s[k] = x_f[k] + G_k (x_s[k+1] - F x_f[k])`` backward,
  in place over the filtered means (one pass, no extra (n, m) array);
* :func:`smoothed_cov_tail`, :func:`smoothed_cov_head` - the smoothed covariance recursion at
  the end (until converged) and at the start;
* :func:`sda` - the structured doubling algorithm for the steady-state Riccati equation;
* :func:`allpole_sse` - the innovations of the steady filter as an all-pole recursion over
  the differenced samples (same direct-form-II-transposed arithmetic as ``lfilter``), summed
  squares only, independent blocks interleaved;
* :func:`steady_mse` - one likelihood evaluation (start of each block + :func:`allpole_sse`);
* :func:`heave_pitch` - the derived heave and pitch states in one pass.

The least squares of the polynomial prior mean and the innovation autocorrelation sums are
numpy/scipy calls with BLAS held to one thread (:mod:`rigid.estimate._linalg`).

The recursions are the textbook (filterpy) forms, not a re-parameterisation, so they agree
with the reference to rounding; they are latency bound (4 states, ~30 flops per sample), so
no fast-math.  ``nogil=True`` throughout: channels can run in threads.
"""

from __future__ import annotations

from typing import Literal, TypedDict

import numpy as np
from numba import njit

__all__: list[str] = []


class _JitOptions(TypedDict):
    cache: bool
    nogil: bool


_OPTS: _JitOptions = {"cache": True, "nogil": True}


class _InlineOptions(_JitOptions):
    inline: Literal["always"]


#: small helpers of one compiled function only (:func:`sda`): their code is put into the
#: caller's before it is typed, instead of being compiled on its own and then optimised and
#: emitted again inside the caller (benchmarks/README.md, "First run"); the arithmetic is the same
_INLINE: _InlineOptions = {"cache": True, "nogil": True, "inline": "always"}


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


# Element loops instead of array-to-slice assignment (``a[k] = b``, ``a[:n] = b[:n]``): numba
# compiles a shape-mismatch error message (string formatting) for each such assignment's
# dimension, which was a sixth of the first run's compile time (benchmarks/README.md, "First run").
# The growing buffers are 2-D (one row a step, the matrices flattened), so that one compiled
# copy serves them all; the split into (n, m, m) stacks is numpy's, outside.
@njit(**_OPTS)
def _grow(a, n, cap):
    """A ``(cap, w)`` array whose first ``n`` rows are ``a``'s."""
    w = a.shape[1]
    out = np.empty((cap, w))
    for k in range(n):
        for i in range(w):
            out[k, i] = a[k, i]
    return out


@njit(**_OPTS)
def _riccati_rows(F, Q, r, P0, max_steps, tol, stall_steps, stall_level):
    """:func:`riccati_transient`, one row ``[K, Pf.ravel(), Pp_next.ravel(), S]`` a step:
    ``(rows, converged)``."""
    m = F.shape[0]
    mm = m * m
    w = m + 2 * mm + 1
    cap = min(max_steps, 1024)
    rec = np.empty((cap, w))
    Pp = P0.copy()
    Pf_prev = Pp
    IKH = np.empty((m, m))
    K = np.empty(m)
    best = np.inf
    stall = 0
    converged = False
    n = 0
    for k in range(max_steps):
        if k == cap:
            cap = min(2 * cap, max_steps)
            rec = _grow(rec, k, cap)
        S = Pp[0, 0] + r
        for i in range(m):
            K[i] = Pp[i, 0] / S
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
        for i in range(m):
            rec[k, i] = K[i]
            for j in range(m):
                rec[k, m + i * m + j] = Pf[i, j]
                rec[k, m + mm + i * m + j] = Ppn[i, j]
        rec[k, w - 1] = S
        n = k + 1
        if k > 0 and tol >= 0.0:
            ch = _rel_change(Pf, Pf_prev)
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
        Pf_prev = Pf
        Pp = Ppn
    return rec[:n], converged


def riccati_transient(F, Q, r, P0, max_steps, tol, stall_steps, stall_level):
    """Exact covariance recursion from ``P0`` until the filtered covariance converges.

    Returns ``(K, Pf, Pp_next, S, converged)`` trimmed to the steps run: per sample ``k``
    the gain, filtered covariance, next prediction covariance and innovation variance
    (C-contiguous arrays).  ``tol < 0`` never stops early.
    """
    rows, converged = _riccati_rows(F, Q, r, P0, max_steps, tol, stall_steps, stall_level)
    n, m = rows.shape[0], F.shape[0]
    mm = m * m
    K = np.ascontiguousarray(rows[:, :m])
    Pf = np.ascontiguousarray(rows[:, m:m + mm]).reshape(n, m, m)
    Ppn = np.ascontiguousarray(rows[:, m + mm:m + 2 * mm]).reshape(n, m, m)
    return K, Pf, Ppn, np.ascontiguousarray(rows[:, -1]), converged


@njit(**_OPTS)
def _filter_mean4(y, F, x0, K_head, K_ss, xf, innov, store):
    """:func:`filter_mean` for 4 states, unrolled, pairwise sums (shorter dependency chain);
    the means go to ``xf`` only when ``store`` (else ``xf`` is not touched)."""
    n = y.shape[0]
    nh = K_head.shape[0]
    f01, f02, f03 = F[0, 1], F[0, 2], F[0, 3]
    f12, f13, f23 = F[1, 2], F[1, 3], F[2, 3]
    f00, f11, f22, f33 = F[0, 0], F[1, 1], F[2, 2], F[3, 3]
    a0, a1, a2, a3 = x0[0], x0[1], x0[2], x0[3]
    k0, k1, k2, k3 = K_ss[0], K_ss[1], K_ss[2], K_ss[3]
    for k in range(n):
        e = y[k] - a0
        innov[k] = e
        if k < nh:
            a0 += K_head[k, 0] * e
            a1 += K_head[k, 1] * e
            a2 += K_head[k, 2] * e
            a3 += K_head[k, 3] * e
        else:
            a0 += k0 * e
            a1 += k1 * e
            a2 += k2 * e
            a3 += k3 * e
        if store:
            xf[k, 0] = a0
            xf[k, 1] = a1
            xf[k, 2] = a2
            xf[k, 3] = a3
        p0 = (f00 * a0 + f01 * a1) + (f02 * a2 + f03 * a3)
        p1 = f11 * a1 + (f12 * a2 + f13 * a3)
        p2 = f22 * a2 + f23 * a3
        a3 = f33 * a3
        a0, a1, a2 = p0, p1, p2


@njit(**_OPTS)
def _smooth_mean4(xf, F, G_head, G_ss):
    """:func:`smooth_mean` for 4 states, unrolled, pairwise sums."""
    n = xf.shape[0]
    nh = G_head.shape[0]
    f01, f02, f03 = F[0, 1], F[0, 2], F[0, 3]
    f12, f13, f23 = F[1, 2], F[1, 3], F[2, 3]
    f00, f11, f22, f33 = F[0, 0], F[1, 1], F[2, 2], F[3, 3]
    G = G_ss
    s0, s1, s2, s3 = xf[n - 1, 0], xf[n - 1, 1], xf[n - 1, 2], xf[n - 1, 3]
    for k in range(n - 2, -1, -1):
        if k < nh:
            G = G_head[k]
        b0, b1, b2, b3 = xf[k, 0], xf[k, 1], xf[k, 2], xf[k, 3]
        d0 = s0 - ((f00 * b0 + f01 * b1) + (f02 * b2 + f03 * b3))
        d1 = s1 - (f11 * b1 + (f12 * b2 + f13 * b3))
        d2 = s2 - (f22 * b2 + f23 * b3)
        d3 = s3 - f33 * b3
        s0 = b0 + ((G[0, 0] * d0 + G[0, 1] * d1) + (G[0, 2] * d2 + G[0, 3] * d3))
        s1 = b1 + ((G[1, 0] * d0 + G[1, 1] * d1) + (G[1, 2] * d2 + G[1, 3] * d3))
        s2 = b2 + ((G[2, 0] * d0 + G[2, 1] * d1) + (G[2, 2] * d2 + G[2, 3] * d3))
        s3 = b3 + ((G[3, 0] * d0 + G[3, 1] * d1) + (G[3, 2] * d2 + G[3, 3] * d3))
        xf[k, 0] = s0
        xf[k, 1] = s1
        xf[k, 2] = s2
        xf[k, 3] = s3


@njit(**_OPTS)
def _filter_means(y, F, x0, K_head, K_ss, xf, innov, store):
    """:func:`filter_mean` for any number of states, the means stored in ``xf`` only when
    ``store``."""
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
        if store:
            for i in range(m):
                xf[k, i] = x[i]
        for i in range(m):
            s = 0.0
            for j in range(i, m):
                s += F[i, j] * x[j]
            xp[i] = s
        for i in range(m):
            x[i] = xp[i]


# The 4-state forms are chosen here, in Python, not by a branch inside one compiled function:
# numba compiles every branch of a function, so the general loop would be compiled (and each
# level of nesting optimised and emitted again) on every first run that only needs the 4-state
# one (benchmarks/README.md, "First run").
def filter_mean(y, F, x0, K_head, K_ss, xf, innov):
    """Filter mean over the whole log into ``xf`` (n, m) and ``innov`` (n,).

    ``x_{k|k} = x_{k|k-1} + K_k e_k``, ``e_k = y_k - x_{k|k-1}[0]``, ``x_{k+1|k} = F x_{k|k}``,
    with ``K_k = K_head[k]`` for the first ``len(K_head)`` samples and ``K_ss`` after.
    ``F`` is upper triangular (Pascal).
    """
    (_filter_mean4 if F.shape[0] == 4 else _filter_means)(y, F, x0, K_head, K_ss, xf, innov, True)


def filter_innov(y, F, x0, K_head, K_ss, innov):
    """The innovations of :func:`filter_mean`, bit for bit, without the (n, m) means (a pass
    that needs only the innovations: a long log's first estimate of a channel held lazily)."""
    (_filter_mean4 if F.shape[0] == 4 else _filter_means)(y, F, x0, K_head, K_ss, np.empty((0, F.shape[0])),
                                                          innov, False)


@njit(**_OPTS)
def _smooth_means(xf, F, G_head, G_ss):
    """:func:`smooth_mean` for any number of states."""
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


def smooth_mean(xf, F, G_head, G_ss):
    """RTS mean, in place: on return ``xf`` holds the smoothed means.

    ``x_s[k] = x_f[k] + G_k (x_s[k+1] - F x_f[k])`` for ``k = n-2 .. 0``, ``G_k = G_head[k]``
    for the first ``len(G_head)`` samples and ``G_ss`` after; ``x_s[n-1] = x_f[n-1]``.
    """
    (_smooth_mean4 if xf.shape[1] == 4 else _smooth_means)(xf, F, G_head, G_ss)


@njit(**_OPTS)
def _smoothed_cov_rows(Pf_ss, Pp_ss, G_ss, max_steps, tol, stall_steps, stall_level):
    """:func:`smoothed_cov_tail`, one flattened matrix a row."""
    m = Pf_ss.shape[0]
    cap = 256
    out = np.empty((cap, m * m))
    for i in range(m):
        for j in range(m):
            out[0, i * m + j] = Pf_ss[i, j]
    n = 1
    Ps = Pf_ss.copy()
    best = np.inf
    stall = 0
    D = np.empty((m, m))
    for step in range(max_steps):
        for i in range(m):
            for j in range(m):
                D[i, j] = Ps[i, j] - Pp_ss[i, j]
        Pn = _mmt(_mm(G_ss, D), G_ss)
        for i in range(m):
            for j in range(m):
                Pn[i, j] += Pf_ss[i, j]
        ch = _rel_change(Pn, Ps)
        row = step + 1
        if row == cap:
            cap *= 2
            out = _grow(out, row, cap)
        for i in range(m):
            for j in range(m):
                out[row, i * m + j] = Pn[i, j]
        n = row + 1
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
    return out[:n]


def smoothed_cov_tail(Pf_ss, Pp_ss, G_ss, max_steps, tol, stall_steps, stall_level):
    """Smoothed covariances backward from the last sample with the steady gain, until
    converged: ``(nt, m, m)``, first entry ``Pf_ss`` (the last sample), in backward order."""
    rows = _smoothed_cov_rows(Pf_ss, Pp_ss, G_ss, max_steps, tol, stall_steps, stall_level)
    m = Pf_ss.shape[0]
    return rows.copy().reshape(rows.shape[0], m, m)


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
                out[k, i, j] = Pn[i, j]
        Ps = Pn
    return out


@njit(**_INLINE)
def _transpose(A):
    m, n = A.shape[0], A.shape[1]
    T = np.empty((n, m))
    for i in range(m):
        for j in range(n):
            T[j, i] = A[i, j]
    return T


@njit(**_INLINE)
def _inverse(M):
    """Inverse of a small square matrix: Gauss-Jordan elimination with partial pivoting
    (element loops: numba's ``np.linalg.inv`` compiles LAPACK wrappers that cost more than the
    4 x 4 inversions of :func:`sda` ever take)."""
    m = M.shape[0]
    a = M.copy()
    inv = np.zeros((m, m))
    for i in range(m):
        inv[i, i] = 1.0
    for c in range(m):
        p = c
        for i in range(c + 1, m):
            if abs(a[i, c]) > abs(a[p, c]):
                p = i
        if p != c:
            for j in range(m):
                a[c, j], a[p, j] = a[p, j], a[c, j]
                inv[c, j], inv[p, j] = inv[p, j], inv[c, j]
        d = a[c, c]
        for j in range(m):
            a[c, j] /= d
            inv[c, j] /= d
        for i in range(m):
            if i != c:
                f = a[i, c]
                if f != 0.0:
                    for j in range(m):
                        a[i, j] -= f * a[c, j]
                        inv[i, j] -= f * inv[c, j]
    return inv


@njit(**_OPTS)
def sda(F, Q, r, max_iter):
    """Structured doubling for ``P = F P F' - F P H'(H P H' + r)^-1 H P F' + Q`` (see
    :func:`rigid.estimate._kinematic.steady_prediction_sda`); returns the symmetrised ``P``.
    Element loops throughout (:func:`_mm`, :func:`_inverse`), no BLAS or LAPACK call."""
    m = F.shape[0]
    A = _transpose(F)
    G = np.zeros((m, m))
    G[0, 0] = 1.0 / r
    Hk = Q.copy()
    for _ in range(max_iter):
        IGH = _mm(G, Hk)
        for i in range(m):
            IGH[i, i] += 1.0
        W = _inverse(IGH)
        AW = _mm(A, W)
        At = _transpose(A)
        H_new = _mm(_mm(_mm(At, Hk), W), A)
        G_new = _mmt(_mm(AW, G), A)
        big = 0.0
        change = 0.0
        for i in range(m):
            for j in range(m):
                H_new[i, j] += Hk[i, j]
                G_new[i, j] += G[i, j]
                big = max(big, abs(H_new[i, j]))
                change = max(change, abs(H_new[i, j] - Hk[i, j]))
        A = _mm(AW, A)
        G = G_new
        Hk = H_new
        if change <= 1e-15 * big:
            break
    out = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            out[i, j] = 0.5 * (Hk[i, j] + Hk[j, i])
    return out


@njit(**_OPTS)
def _allpole_sse(d, den, zi):
    """:func:`allpole_sse` for any number of poles."""
    b, L = d.shape
    m = den.shape[0] - 1
    z = zi.copy()
    acc = np.zeros(b)
    for k in range(L):
        for r_ in range(b):
            e = d[r_, k] + z[r_, 0]
            for i in range(m - 1):
                z[r_, i] = z[r_, i + 1] - den[i + 1] * e
            z[r_, m - 1] = -den[m] * e
            acc[r_] += e * e
    return acc.sum()


def allpole_sse(d, den, zi):
    """Sum of squares of ``e`` with ``den(z^-1) e = d`` per row (``den[0] = 1``), started
    from the direct-form-II-transposed state ``zi`` (as ``lfilter([1], den, d, axis=1, zi=zi)``).

    The rows (independent blocks) advance together, so their recursions overlap in the
    pipeline instead of waiting on each other's latency.  (4 poles: :func:`_allpole_sse4`,
    chosen here, as in :func:`filter_mean`.)
    """
    return (_allpole_sse4 if den.shape[0] == 5 else _allpole_sse)(d, den, zi)


@njit(**_OPTS)
def _steady_start(blocks, x_prior, K, F, den):
    """The start of each block for :func:`steady_mse`: ``(sum e0², zi)``."""
    b = blocks.shape[0]
    m = F.shape[0]
    e0 = np.empty((b, m))
    x = x_prior.copy()
    xn = np.empty(m)
    for r_ in range(b):
        for k in range(m):
            e = blocks[r_, k] - x[r_, 0]
            e0[r_, k] = e
            for i in range(m):
                s = 0.0
                for j in range(m):
                    s += (x[r_, j] + e * K[j]) * F[i, j]
                xn[i] = s
            for i in range(m):
                x[r_, i] = xn[i]
    zi = np.zeros((b, m))
    for i in range(m):
        for j in range(i + 1, m + 1):
            for r_ in range(b):
                zi[r_, i] -= den[j] * e0[r_, m + i - j]
    s0 = 0.0
    for r_ in range(b):
        for k in range(m):
            s0 += e0[r_, k] * e0[r_, k]
    return s0, zi


def steady_mse(blocks, d, x_prior, K, F, den, n_total):
    """Mean squared innovation of the steady filter over independent blocks.

    Per block: ``m`` state-space steps from the prior mean ``x_prior`` (innovations ``e0``),
    the direct-form-II-transposed state of ``den(z^-1) e = d`` from those past outputs, then
    :func:`allpole_sse` over the differenced samples ``d``.  Returns ``(sum e0² + sum e²) /
    n_total``.  Two compiled calls (:func:`_steady_start`, then the all-pole pass of the
    model's order), so that only the order in use is compiled.
    """
    s0, zi = _steady_start(blocks, x_prior, K, F, den)
    return (s0 + allpole_sse(d, den, zi)) / n_total


@njit(**_OPTS)
def heave_pitch(xl, xr, wl, wr, L):
    """Heave and pitch states from the two displacement channels, one pass:
    ``wl xl + wr xr`` and ``(xr - xl) / L``."""
    n, m = xl.shape
    xh = np.empty((n, m))
    xp = np.empty((n, m))
    for k in range(n):
        for i in range(m):
            a = xl[k, i]
            b = xr[k, i]
            xh[k, i] = wl * a + wr * b
            xp[k, i] = (b - a) / L
    return xh, xp


@njit(**_OPTS)
def _allpole_sse4(d, den, zi):
    """:func:`allpole_sse` for 4 poles: rows in groups of four, states in registers, so four
    independent recursions overlap."""
    b, L = d.shape
    a1, a2, a3, a4 = den[1], den[2], den[3], den[4]
    total = 0.0
    r_ = 0
    while r_ + 4 <= b:
        p0, p1, p2, p3 = zi[r_, 0], zi[r_, 1], zi[r_, 2], zi[r_, 3]
        q0, q1, q2, q3 = zi[r_ + 1, 0], zi[r_ + 1, 1], zi[r_ + 1, 2], zi[r_ + 1, 3]
        u0, u1, u2, u3 = zi[r_ + 2, 0], zi[r_ + 2, 1], zi[r_ + 2, 2], zi[r_ + 2, 3]
        w0, w1, w2, w3 = zi[r_ + 3, 0], zi[r_ + 3, 1], zi[r_ + 3, 2], zi[r_ + 3, 3]
        sp = 0.0
        sq = 0.0
        su = 0.0
        sw = 0.0
        for k in range(L):
            ep = d[r_, k] + p0
            eq = d[r_ + 1, k] + q0
            eu = d[r_ + 2, k] + u0
            ew = d[r_ + 3, k] + w0
            p0 = p1 - a1 * ep
            p1 = p2 - a2 * ep
            p2 = p3 - a3 * ep
            p3 = -a4 * ep
            q0 = q1 - a1 * eq
            q1 = q2 - a2 * eq
            q2 = q3 - a3 * eq
            q3 = -a4 * eq
            u0 = u1 - a1 * eu
            u1 = u2 - a2 * eu
            u2 = u3 - a3 * eu
            u3 = -a4 * eu
            w0 = w1 - a1 * ew
            w1 = w2 - a2 * ew
            w2 = w3 - a3 * ew
            w3 = -a4 * ew
            sp += ep * ep
            sq += eq * eq
            su += eu * eu
            sw += ew * ew
        total += sp + sq + su + sw
        r_ += 4
    while r_ < b:
        p0, p1, p2, p3 = zi[r_, 0], zi[r_, 1], zi[r_, 2], zi[r_, 3]
        sp = 0.0
        for k in range(L):
            ep = d[r_, k] + p0
            p0 = p1 - a1 * ep
            p1 = p2 - a2 * ep
            p2 = p3 - a3 * ep
            p3 = -a4 * ep
            sp += ep * ep
        total += sp
        r_ += 1
    return total

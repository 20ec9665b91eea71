"""Fast path: exact time-varying start, steady-state middle via ``lfilter``, exact end (private).

The covariance recursion of a time-invariant model does not depend on the data.  It is run
exactly (same Joseph-form update as filterpy) until the filtered covariance has converged to
``tol`` in correlation-normalised terms; from there on the gain is constant and the filter
mean is the linear recursion ``x_k = A x_{k-1} + K y_k`` with ``A = (I - K H) F``.  The RTS
smoother mean in the steady region is ``x_k = G x_{k+1} + (I - G F) x_{k|k}`` with constant
``G``.  Both recursions are diagonalised (``A = V diag(lam) V^-1``) and each mode is a
first-order IIR filter run by :func:`scipy.signal.lfilter` with its initial condition, so the
result continues the exact recursion seamlessly.  At the end, the smoothed covariance is run
backward exactly until it, too, has converged; at the start, the smoother uses the stored
time-varying gains.  Short logs (transient longer than the log) use the exact loop only.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

from rigid.estimate._kinematic import ChainModel
from rigid.estimate._raw import CovSequence, RawSmooth

__all__ = ["smooth_fast", "riccati_transient", "DEFAULT_TOL"]

FloatArray = npt.NDArray[np.float64]

#: convergence tolerance of the covariance recursion (correlation-normalised change)
DEFAULT_TOL = 1e-15
#: after this many steps without improvement at rounding level, the recursion counts as converged
_STALL_STEPS = 20
_STALL_LEVEL = 1e-13
#: condition number of an eigenvector basis above which the modal recursion is not trusted
_MAX_COND = 1e8


def _rel_change(P_new: FloatArray, P_old: FloatArray) -> float:
    d = np.sqrt(np.abs(np.diag(P_new)))
    d[d == 0.0] = 1.0
    return float(np.max(np.abs(P_new - P_old) / np.outer(d, d)))


class _Transient:
    """Exact covariance recursion until convergence: gains and covariances per sample."""

    __slots__ = ("K", "Pf", "Pp_next", "S", "n", "converged")

    def __init__(self, model: ChainModel, max_steps: int, tol: float) -> None:
        m = model.m
        F, Q, r = model.F, model.Q, model.r
        eye = np.eye(m)
        Pp = model.P0.copy()
        K_l, Pf_l, Ppn_l, S_l = [], [], [], []
        best, stall, converged = np.inf, 0, False
        for k in range(max_steps):
            S = Pp[0, 0] + r
            K = Pp[:, 0] / S
            I_KH = eye.copy()
            I_KH[:, 0] -= K
            Pf = I_KH @ Pp @ I_KH.T + r * np.outer(K, K)
            Pp_new = F @ Pf @ F.T + Q
            K_l.append(K)
            Pf_l.append(Pf)
            Ppn_l.append(Pp_new)
            S_l.append(S)
            if k > 0 and tol >= 0.0:
                ch = _rel_change(Pf, Pf_l[-2])
                if ch <= tol:
                    converged = True
                    break
                if ch < best * 0.999:
                    best, stall = ch, 0
                else:
                    stall += 1
                    if best < _STALL_LEVEL and stall >= _STALL_STEPS:
                        converged = True
                        break
            Pp = Pp_new
        self.K = np.array(K_l)
        self.Pf = np.array(Pf_l)
        self.Pp_next = np.array(Ppn_l)
        self.S = np.array(S_l)
        self.n = len(S_l)
        self.converged = converged


def riccati_transient(model: ChainModel, *, max_steps: int = 200_000, tol: float = DEFAULT_TOL) -> int:
    """Number of samples the exact recursion needs before the gain is constant to ``tol``."""
    return _Transient(model, max_steps, tol).n


def _modal(A: FloatArray, d: FloatArray) -> tuple[npt.NDArray[np.complex128], npt.NDArray[np.complex128],
                                                  npt.NDArray[np.complex128]] | None:
    """Eigen-decomposition ``A = V diag(lam) V^-1`` computed on the balanced ``D^-1 A D``.

    ``d`` is the diagonal of ``D`` (the steady-state standard deviations): balancing makes
    the states comparable, which keeps the eigenvector basis well-conditioned (~10-100
    instead of ~1e3-1e4 measured) and the roundoff of the modal sum small in every state.
    """
    lam, Vb = np.linalg.eig(A * (d[None, :] / d[:, None]))
    if np.linalg.cond(Vb) > _MAX_COND:
        return None
    V = d[:, None] * Vb
    Vinv = np.linalg.inv(Vb) / d[None, :]
    return lam, V, Vinv


def _combine(modes: npt.NDArray[np.complex128], coef: npt.NDArray[np.complex128]) -> FloatArray:
    """``Re(coef @ modes)`` as two contiguous real matrix products, shape (m, N)."""
    return coef.real @ np.ascontiguousarray(modes.real) - coef.imag @ np.ascontiguousarray(modes.imag)


def _run_modes(lam, V, Vinv, drive_full: npt.NDArray[np.complex128], x_prev: FloatArray,
               reverse: bool) -> FloatArray:
    """Modal recursion ``X[j] = A X[j-1] + u[j]`` with modal drive ``Vinv @ u`` given as
    ``drive_full`` (all modes, (m, N)); ``reverse`` runs it from the last column backward.
    Returns ``X`` as (m, N) in the original column order.  Conjugate pairs run once and
    count twice.
    """
    w0 = Vinv @ x_prev
    sel = [i for i, li in enumerate(lam) if li.imag >= 0.0]
    N = drive_full.shape[1]
    modes = np.empty((len(sel), N), dtype=complex)
    for c, i in enumerate(sel):
        li = lam[i]
        d = drive_full[i, ::-1] if reverse else drive_full[i]
        out, _ = lfilter([1.0 + 0j], [1.0 + 0j, -li], d, zi=[li * w0[i]])
        modes[c] = out[::-1] if reverse else out
    coef = np.column_stack([(1.0 if lam[i].imag == 0.0 else 2.0) * V[:, i] for i in sel])
    return _combine(modes, coef)


def _gain(Pf: FloatArray, Pp_next: FloatArray, F: FloatArray) -> FloatArray:
    """RTS gain ``G = Pf F' Pp_next^-1``."""
    return np.linalg.solve(Pp_next, F @ Pf).T


def smooth_fast(y: FloatArray, model: ChainModel, *, tol: float = DEFAULT_TOL) -> RawSmooth:
    """Filter and smooth normalised samples ``y``; same answer as the filterpy reference.

    Parameters
    ----------
    y : (n,) array
        Normalised measurements.
    model : ChainModel
        Normalised model and prior.
    tol : float
        Convergence tolerance of the covariance recursions.
    """
    n = int(y.size)
    m = model.m
    F = model.F
    tr = _Transient(model, n, tol)
    nc = tr.n
    xf = np.empty((n, m))
    innov = np.empty(n)
    # exact forward start
    x = model.x0.copy()
    for k in range(nc):
        e = y[k] - x[0]
        innov[k] = e
        xk = x + tr.K[k] * e
        xf[k] = xk
        x = F @ xk
    Pf_ss, Pp_ss, K_ss = tr.Pf[-1], tr.Pp_next[-1], tr.K[-1]
    G_ss = _gain(Pf_ss, Pp_ss, F)
    eye = np.eye(m)
    A = (eye - np.outer(K_ss, eye[0])) @ F
    dsd = np.sqrt(np.diag(Pf_ss))
    modesA = _modal(A, dsd)
    modesG = _modal(G_ss, dsd)
    # smoothed-covariance tail (backward from the end, steady gain)
    tail: list[FloatArray] = [Pf_ss]
    Ps_prev = Pf_ss
    best, stall = np.inf, 0
    for _ in range(max(n - nc - 1, 0)):
        Ps_new = Pf_ss + G_ss @ (Ps_prev - Pp_ss) @ G_ss.T
        ch = _rel_change(Ps_new, Ps_prev)
        tail.append(Ps_new)
        Ps_prev = Ps_new
        if ch <= tol:
            break
        if ch < best * 0.999:
            best, stall = ch, 0
        else:
            stall += 1
            if best < _STALL_LEVEL and stall >= _STALL_STEPS:
                break
    nt = len(tail)
    fast_ok = tr.converged and modesA is not None and modesG is not None and n > nc + nt + 1
    if not fast_ok:
        return _finish_exact(y, model, tr, xf, innov, nc)
    # steady forward
    # states are held as (m, n) (one contiguous row per derivative) for the long passes
    lam, V, Vinv = modesA
    xfT = np.empty((m, n))
    xfT[:, :nc] = xf[:nc].T
    drive = np.outer(Vinv @ K_ss, y[nc:])
    xfT[:, nc:] = _run_modes(lam, V, Vinv, drive, xf[nc - 1], reverse=False)
    innov[nc:] = y[nc:] - F[0] @ xfT[:, nc - 1:-1]  # y_k - H F x_{k-1|k-1}
    # steady backward: x_s[k] = G x_s[k+1] + (I - G F) x_f[k], k = n-2 .. nc
    xsT = np.empty((m, n))
    xsT[:, n - 1] = xfT[:, n - 1]
    lamG, W, Winv = modesG
    drive = (Winv @ (eye - G_ss @ F)) @ xfT[:, nc:n - 1]
    xsT[:, nc:n - 1] = _run_modes(lamG, W, Winv, drive, xsT[:, n - 1], reverse=True)
    xs = xsT.T
    xf = xfT.T
    # exact backward start
    for k in range(nc - 1, -1, -1):
        G = _gain(tr.Pf[k], tr.Pp_next[k], F)
        xs[k] = xf[k] + G @ (xs[k + 1] - F @ xf[k])
    # smoothed covariance head
    Ps_ss = tail[-1]
    head = np.empty((nc, m, m))
    Ps_next = Ps_ss
    for k in range(nc - 1, -1, -1):
        G = _gain(tr.Pf[k], tr.Pp_next[k], F)
        Ps_next = tr.Pf[k] + G @ (Ps_next - tr.Pp_next[k]) @ G.T
        head[k] = Ps_next
    S = np.full(n, tr.S[-1])
    S[:nc] = tr.S
    return RawSmooth(
        xs=xs,
        Ps=CovSequence(head=head, steady=Ps_ss, tail=np.array(tail[::-1]), n=n),
        Pf=CovSequence(head=tr.Pf, steady=Pf_ss, tail=np.zeros((0, m, m)), n=n),
        innov=innov,
        S=S,
        n_transient=nc,
        n_tail=nt,
    )


def _finish_exact(y: FloatArray, model: ChainModel, tr: _Transient, xf: FloatArray,
                  innov: FloatArray, nc: int) -> RawSmooth:
    """Exact time-varying filter and smoother for the whole log (short logs, fallback)."""
    n, m, F = int(y.size), model.m, model.F
    full = tr if nc == n else _Transient(model, n, -1.0)  # tol < 0: never stop early
    x = model.x0.copy() if nc == 0 else F @ xf[nc - 1]
    for k in range(nc, n):
        e = y[k] - x[0]
        innov[k] = e
        xk = x + full.K[k] * e
        xf[k] = xk
        x = F @ xk
    xs = np.empty((n, m))
    Ps = np.empty((n, m, m))
    xs[-1], Ps[-1] = xf[-1], full.Pf[-1]
    for k in range(n - 2, -1, -1):
        G = _gain(full.Pf[k], full.Pp_next[k], F)
        xs[k] = xf[k] + G @ (xs[k + 1] - F @ xf[k])
        Ps[k] = full.Pf[k] + G @ (Ps[k + 1] - full.Pp_next[k]) @ G.T
    empty = np.zeros((0, m, m))
    return RawSmooth(
        xs=xs,
        Ps=CovSequence(head=Ps, steady=Ps[-1], tail=empty, n=n),
        Pf=CovSequence(head=full.Pf, steady=full.Pf[-1], tail=empty, n=n),
        innov=innov,
        S=full.S.copy(),
        n_transient=n,
        n_tail=0,
    )

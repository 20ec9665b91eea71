"""Fast path: exact time-varying start, steady-state middle, exact end (private).

The covariance recursion of a time-invariant model does not depend on the data.  It is run
exactly (same Joseph-form update as filterpy) until the filtered covariance has converged to
``tol`` in correlation-normalised terms; from there on the gain is constant.  The filter mean
``x_k = F x_{k-1} + K_k (y_k - H F x_{k-1})`` and the RTS mean ``x_s[k] = x_f[k] + G_k
(x_s[k+1] - F x_f[k])`` are then each one compiled real pass over the log
(:mod:`rigid.estimate._kernels`), with the stored time-varying gains for the first samples
and the constant gains after: the same recursion filterpy runs, so the same answer to
rounding.  At the end, the smoothed covariance is run backward exactly until it, too, has
converged; at the start the smoother uses the stored time-varying gains.  Short logs
(transient longer than the log) use the exact time-varying recursion throughout.

(Before: the steady recursions were diagonalised and run as four complex first-order
``lfilter`` passes per channel plus their recombination, memory bound, ~10x slower.)
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

import rigid.estimate._kernels as _k
from rigid.estimate._kinematic import ChainModel
from rigid.estimate._raw import CovSequence, RawSmooth

__all__ = ["smooth_fast", "riccati_transient", "DEFAULT_TOL"]

FloatArray = npt.NDArray[np.float64]

#: convergence tolerance of the covariance recursion (correlation-normalised change)
DEFAULT_TOL = 1e-15
#: after this many steps without improvement at rounding level, the recursion counts as converged
_STALL_STEPS = 20
_STALL_LEVEL = 1e-13


class _Transient:
    """Exact covariance recursion until convergence: gains and covariances per sample."""

    __slots__ = ("K", "Pf", "Pp_next", "S", "n", "converged")

    def __init__(self, model: ChainModel, max_steps: int, tol: float) -> None:
        self.K, self.Pf, self.Pp_next, self.S, self.converged = _k.riccati_transient(
            np.ascontiguousarray(model.F), np.ascontiguousarray(model.Q), float(model.r),
            np.ascontiguousarray(model.P0), int(max_steps), float(tol), _STALL_STEPS,
            _STALL_LEVEL)
        self.n = len(self.S)


def riccati_transient(model: ChainModel, *, max_steps: int = 200_000, tol: float = DEFAULT_TOL) -> int:
    """Number of samples the exact recursion needs before the gain is constant to ``tol``."""
    return _Transient(model, max_steps, tol).n


def _gain(Pf: FloatArray, Pp_next: FloatArray, F: FloatArray) -> FloatArray:
    """RTS gain ``G = Pf F' Pp_next^-1``."""
    return np.ascontiguousarray(np.linalg.solve(Pp_next, F @ Pf).T)


def _gains(Pf: FloatArray, Pp_next: FloatArray, F: FloatArray) -> FloatArray:
    """RTS gains ``G_k = Pf_k F' Pp_next_k^-1`` for a stack of covariances, (k, m, m)."""
    if len(Pf) == 0:
        return np.zeros((0,) + F.shape)
    return np.ascontiguousarray(np.linalg.solve(Pp_next, F @ Pf).transpose(0, 2, 1))


def smooth_fast(y: FloatArray, model: ChainModel, *, tol: float = DEFAULT_TOL, states: bool = True) -> RawSmooth:
    """Filter and smooth normalised samples ``y``; same answer as the filterpy reference.

    Parameters
    ----------
    y : (n,) array
        Normalised measurements.
    model : ChainModel
        Normalised model and prior.
    tol : float
        Convergence tolerance of the covariance recursions.
    states : bool
        False: no smoothed means (``xs`` has no rows), everything else the same, bit for bit
        (innovations, their variances, covariances); a long log's channel held lazily needs
        only those at first, and the (n, m) means would be four full-rate columns.  Short logs
        (the exact path) get their means anyway.
    """
    y = np.ascontiguousarray(y, dtype=np.float64)
    n = int(y.size)
    m = model.m
    F = np.ascontiguousarray(model.F)
    tr = _Transient(model, n, tol)
    nc = tr.n
    Pf_ss, Pp_ss, K_ss = tr.Pf[-1], tr.Pp_next[-1], tr.K[-1]
    G_ss = _gain(Pf_ss, Pp_ss, F)
    # smoothed-covariance tail (backward from the end, steady gain)
    tail = _k.smoothed_cov_tail(Pf_ss, Pp_ss, G_ss, max(n - nc - 1, 0), tol, _STALL_STEPS,
                                _STALL_LEVEL)
    nt = len(tail)
    if not (tr.converged and n > nc + nt + 1):
        return _finish_exact(y, model, tr)
    # filter mean: exact gains for the first nc samples, steady gain after (one pass)
    innov = np.empty(n)
    x0 = np.ascontiguousarray(model.x0, dtype=np.float64)
    G_head = _gains(tr.Pf, tr.Pp_next, F)
    if states:
        xs = np.empty((n, m))
        _k.filter_mean(y, F, x0, tr.K, K_ss, xs, innov)
        # RTS mean in place: exact gains for the first nc samples, steady gain after
        _k.smooth_mean(xs, F, G_head, G_ss)
    else:
        xs = np.empty((0, m))
        _k.filter_innov(y, F, x0, tr.K, K_ss, innov)
    # smoothed covariance head
    Ps_ss = tail[-1]
    head = _k.smoothed_cov_head(tr.Pf, tr.Pp_next, G_head, Ps_ss)
    S = np.full(n, tr.S[-1])
    S[:nc] = tr.S
    return RawSmooth(
        xs=xs,
        Ps=CovSequence(head=head, steady=Ps_ss, tail=tail[::-1].copy(), n=n),
        Pf=CovSequence(head=tr.Pf, steady=Pf_ss, tail=np.zeros((0, m, m)), n=n),
        innov=innov,
        S=S,
        n_transient=nc,
        n_tail=nt,
    )


def _finish_exact(y: FloatArray, model: ChainModel, tr: _Transient) -> RawSmooth:
    """Exact time-varying filter and smoother for the whole log (short logs, fallback)."""
    n, m = int(y.size), model.m
    F = np.ascontiguousarray(model.F)
    full = tr if tr.n == n else _Transient(model, n, -1.0)  # tol < 0: never stop early
    xs = np.empty((n, m))
    innov = np.empty(n)
    _k.filter_mean(y, F, np.ascontiguousarray(model.x0, dtype=np.float64), full.K, full.K[-1], xs, innov)
    G = _gains(full.Pf[:n - 1], full.Pp_next[:n - 1], F)
    _k.smooth_mean(xs, F, G, np.zeros((m, m)))
    Ps = np.empty((n, m, m))
    Ps[-1] = full.Pf[-1]
    Ps[:n - 1] = _k.smoothed_cov_head(full.Pf[:n - 1], full.Pp_next[:n - 1], G, full.Pf[-1])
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

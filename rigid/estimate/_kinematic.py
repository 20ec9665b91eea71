"""Kinematic-chain state-space model in normalised coordinates (private).

A channel ``y(t)`` is modelled as the first state of an integrator chain of ``m`` states
``[y, y', ..., y^(m-1)]`` driven by white noise in the ``m``-th derivative with intensity
``q`` (two-sided power spectral density, [unit² s^(1-2m)]) and observed with white noise of
variance ``r`` [unit²].

All numerics run in *normalised* coordinates: time in samples (unit ``dt``) and amplitude in
units of the channel's scale ``s`` (its standard deviation), i.e. the normalised state is
``x~_i = x_i dt^i / s``.  This is an exact similarity transform; it makes the transition
matrix the Pascal matrix and keeps every covariance O(1), so the same arithmetic is
well-conditioned for displacements (1e-3 m), pressures (1e7 Pa) and flows (1e-3 m³/s).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from math import factorial

import numpy as np
import numpy.typing as npt
from scipy.linalg import solve_discrete_are

__all__ = [
    "MODELS", "PRIOR_INFLATION", "ChainModel", "make_model", "process_noise",
    "prior_mean_batch", "steady_prediction", "steady_prediction_sda", "transition",
]

FloatArray = npt.NDArray[np.float64]

#: model name -> number of states
MODELS: dict[str, int] = {"constant_acceleration": 3, "constant_jerk": 4}

#: prior covariance = this factor times the steady-state prediction covariance
PRIOR_INFLATION = 100.0
#: the polynomial prior mean is fitted over this many steady-state time constants
_PRIOR_WINDOW_TAU = 3.0


def transition(m: int) -> FloatArray:
    """Normalised transition matrix (Pascal): ``F_ij = 1/(j-i)!`` for ``j >= i``."""
    F = np.zeros((m, m))
    for i in range(m):
        for j in range(i, m):
            F[i, j] = 1.0 / factorial(j - i)
    return F


def process_noise(m: int, q_n: float) -> FloatArray:
    """Normalised discrete process-noise covariance for white ``m``-th derivative.

    ``Q_ij = q_n / ((m-1-i)! (m-1-j)! (2m-1-i-j))`` with ``q_n = q dt^(2m-1) / s²``.
    """
    Q = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            Q[i, j] = 1.0 / (factorial(m - 1 - i) * factorial(m - 1 - j) * (2 * m - 1 - i - j))
    return q_n * Q


@dataclass(frozen=True, slots=True)
class ChainModel:
    """A normalised kinematic chain ready for filtering (internal).

    Attributes
    ----------
    F, Q : (m, m) arrays
        Normalised transition and process-noise covariance.
    r : float
        Normalised measurement-noise variance.
    x0, P0 : (m,), (m, m) arrays
        Prior mean and covariance of the state at the first sample.
    """

    F: FloatArray
    Q: FloatArray
    r: float
    x0: FloatArray
    P0: FloatArray

    @property
    def m(self) -> int:
        return int(self.F.shape[0])


def steady_prediction(F: FloatArray, Q: FloatArray, r: float) -> FloatArray:
    """Steady-state predicted covariance: :func:`scipy.linalg.solve_discrete_are`.

    Solves ``P = F P F' - F P H' (H P H' + r)^-1 H P F' + Q`` with ``H = [1, 0, ...]``.
    """
    m = F.shape[0]
    H = np.zeros((m, 1))
    H[0, 0] = 1.0
    P = solve_discrete_are(F.T, H, Q, np.array([[r]]))
    return 0.5 * (P + P.T)


def steady_prediction_sda(F: FloatArray, Q: FloatArray, r: float, *, max_iter: int = 80) -> FloatArray:
    """The same solution by the structured doubling algorithm (small, compiled).

    Used inside the likelihood search, called once per objective evaluation: the compiled
    iteration (:func:`rigid.estimate._kernels.sda`) is far cheaper per call than
    :func:`scipy.linalg.solve_discrete_are` (erratic with multi-threaded BLAS on tiny matrices)
    or the same iteration in numpy (figures in benchmarks/README.md, "State estimation fixed
    costs").  Writing the filter Riccati equation as ``P = A' P (I + G P)^-1 A + Q``
    with ``A = F'`` and ``G = H'H / r``, the doubling iteration (Chu, Fan, Lin 2005)
    ``W = (I + G_k H_k)^-1``, ``A_{k+1} = A_k W A_k``, ``G_{k+1} = G_k + A_k W G_k A_k'``,
    ``H_{k+1} = H_k + A_k' H_k W A_k`` converges quadratically to ``H_k -> P``.
    Tested against :func:`steady_prediction`.
    """
    from rigid.estimate._kernels import sda  # compiled (numba): no Python per iteration

    return sda(np.ascontiguousarray(F, dtype=np.float64), np.ascontiguousarray(Q, dtype=np.float64),
               float(r), int(max_iter))


def prior_mean_batch(Y: FloatArray, m: int) -> FloatArray:
    """Least-squares polynomial (degree ``m - 1``) value and derivatives at each row's start.

    Parameters
    ----------
    Y : (b, L) array
        Normalised samples, one stretch per row.
    m : int
        Number of states.

    Returns
    -------
    (b, m) array
        ``[y, y', ..., y^(m-1)]`` at the first sample of each row, per sample^i.
    """
    L = Y.shape[1]
    if L < m:
        out = np.zeros((Y.shape[0], m))
        out[:, 0] = Y[:, 0]
        return out
    from rigid.estimate._linalg import SMALL_WORK, one_blas_thread

    P = _prior_operator(L, m)
    Yt = np.asarray(Y, dtype=np.float64).T
    if P.size * Yt.shape[1] < SMALL_WORK:
        coef = P @ Yt  # (m, b)
    else:
        with one_blas_thread():  # a tall product: no threads to wake
            coef = P @ Yt
    scale = np.array([factorial(i) / L**i for i in range(m)])
    return (coef * scale[:, None]).T


@lru_cache(maxsize=16)
def _prior_operator(L: int, m: int) -> FloatArray:
    """The least-squares operator (m, L) of the degree ``m - 1`` polynomial over a window of ``L``
    samples (time in units of the window, for conditioning): pivoted QR with a rank check
    (:func:`rigid.estimate._linalg.lstsq_operator`), made once per window length."""
    from rigid.estimate._linalg import lstsq_operator, one_blas_thread

    V = np.vander(np.arange(L) / L, m, increasing=True)
    with one_blas_thread():
        P, _ = lstsq_operator(V, what="the polynomial prior mean")
    P.flags.writeable = False
    return P


def make_model(m: int, r_n: float, q_n: float, y: FloatArray) -> ChainModel:
    """Build the normalised model with a data-informed, well-conditioned prior.

    The prior (state at the first sample, before its update) has covariance
    ``PRIOR_INFLATION`` (100) times the steady-state prediction covariance: ten times the
    filter's own steady uncertainty in every state, in the right proportions.  Its mean is a
    least-squares polynomial of degree ``m - 1`` fitted to the first samples (three
    steady-state time constants), evaluated with its derivatives at the first sample.

    A zero-derivative prior would have to be made very diffuse to avoid biasing the start,
    and a very diffuse prior costs the covariance-form filter up to 1e-5 of relative
    accuracy in the first smoothed samples (measured); this prior keeps the first samples
    exact to ~1e-11.  The price is that the first samples inform the prior too, a double
    count of about 1 % of the steady-state information, at the start only.
    """
    F = transition(m)
    Q = process_noise(m, q_n)
    # compiled doubling, not scipy's Schur solver: same solution (Riccati residual as small or
    # smaller, checked over q/r 1e-24..1e-2), and no threaded-BLAS call (scipy's triangular
    # solves woke OpenBLAS threads, whose spinning slowed the compiled passes after them)
    Pp = steady_prediction_sda(F, Q, r_n)
    S = Pp[0, 0] + r_n
    K = Pp[:, 0] / S
    A = (np.eye(m) - np.outer(K, np.eye(m)[0])) @ F
    rho = float(np.max(np.abs(np.linalg.eigvals(A))))
    tau = 1.0 / max(1.0 - rho, 1e-12)
    n_fit = int(np.clip(round(_PRIOR_WINDOW_TAU * tau), 2 * m + 2, y.size))
    x0 = prior_mean_batch(y[None, :n_fit], m)[0]
    return ChainModel(F=F, Q=Q, r=float(r_n), x0=x0, P0=PRIOR_INFLATION * Pp)

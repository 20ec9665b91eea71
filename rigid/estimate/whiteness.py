"""Whiteness of Kalman innovations: normalised autocorrelation and the Ljung-Box test.

:meth:`Whiteness.summary` gives the statistics; :meth:`Whiteness.plain_words` what they mean
for an engineer (the warning text of :func:`rigid.estimate.estimate_states`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.stats import chi2

from rigid.estimate._linalg import one_blas_thread

__all__ = ["Whiteness", "check_whiteness"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class Whiteness:
    """Whiteness statistics of a standardised innovation sequence.

    Attributes
    ----------
    lags : (L,) int array
        Lags 1..L [samples].
    acf : (L,) array
        Normalised autocorrelation at those lags.
    ljung_box : float
        Ljung-Box statistic ``Q = n (n + 2) sum_k acf_k² / (n - k)``.
    p_value : float
        ``P(chi2_L > Q)``; small means not white.  With 1e5+ samples the test detects
        autocorrelations of 0.01, far below what matters: judge by :attr:`max_abs_acf` too.
    n : int
        Samples used.
    normalised_variance : float
        Mean square of the standardised innovations (1 when the noise levels fit).
    tol : float
        Largest ``|acf|`` accepted as white (see :attr:`white`).
    """

    lags: npt.NDArray[np.int64]
    acf: FloatArray
    ljung_box: float
    p_value: float
    n: int
    normalised_variance: float
    tol: float = 0.1

    @property
    def max_abs_acf(self) -> float:
        """Largest absolute autocorrelation over the lags."""
        return float(np.max(np.abs(self.acf))) if self.acf.size else 0.0

    @property
    def white(self) -> bool:
        """``max |acf| <= tol``: white enough for the reported covariances to be trusted."""
        return self.max_abs_acf <= self.tol

    def plain_words(self, channel: str) -> str:
        """What a coloured residual means for an engineer, in one sentence (no test statistics)."""
        lag1 = float(self.acf[0]) if self.acf.size else 0.0
        return (f"{channel}: the state smoother's residuals are not noise-like (correlation {lag1:.2f} between "
                f"neighbouring samples, up to {self.max_abs_acf:.2f}; white noise stays below {self.tol:g}): its "
                "simple motion model lags the sweep, so the error bars of the smoothed position, velocity and "
                "acceleration are too small; values identified from them carry their own, regression-based "
                "standard errors. Check the channel for steps or dropped samples only if its model fit is poor too")

    def summary(self) -> str:
        """One line."""
        return (f"max|acf(1..{self.lags[-1]})| = {self.max_abs_acf:.3f} (tol {self.tol}), "
                f"Ljung-Box Q = {self.ljung_box:.4g}, p = {self.p_value:.3g}, "
                f"mean nu^2 = {self.normalised_variance:.3f}")


def check_whiteness(nu: FloatArray, *, n_lags: int = 20, tol: float = 0.1) -> Whiteness:
    """Autocorrelation at lags ``1..n_lags`` and Ljung-Box p-value of standardised innovations.

    Parameters
    ----------
    nu : (n,) array
        Standardised innovations ``e_k / sqrt(S_k)`` (unit variance if the model fits).
    n_lags : int
        Number of lags.
    tol : float
        Largest ``|acf|`` still called white.

    Returns
    -------
    Whiteness

    Examples
    --------
    >>> import numpy as np
    >>> w = check_whiteness(np.random.default_rng(0).standard_normal(10000))
    >>> w.white, bool(w.p_value > 0.01)
    (True, True)
    """
    nu = np.asarray(nu, dtype=np.float64)
    n = int(nu.size)
    L = int(min(n_lags, max(n - 2, 1)))
    c = nu - nu.mean()
    sums = _lag_products(c, L)
    c0 = float(sums[0])
    lags = np.arange(1, L + 1)
    if c0 == 0.0 or n < 3:
        acf = np.zeros(L)
    else:
        acf = sums[1:] / c0
    Q = float(n * (n + 2) * np.sum(acf**2 / (n - lags)))
    del c
    return Whiteness(lags=lags, acf=acf, ljung_box=Q, p_value=float(chi2.sf(Q, L)), n=n,
                     normalised_variance=float(np.mean(nu**2)) if n else float("nan"), tol=float(tol))


def _lag_products(c: FloatArray, n_lags: int) -> FloatArray:
    """``[c @ c, c[:-1] @ c[1:], ..., c[:-L] @ c[L:]]`` (0 where the lag is not shorter than ``c``),
    with one BLAS thread (a long log's ``dot`` would wake the threaded BLAS for a few ms of work)."""
    n = c.size
    out = np.zeros(n_lags + 1)
    with one_blas_thread():
        for k in range(min(n_lags, n - 1) + 1):
            out[k] = np.dot(c[:n - k], c[k:])
    return out

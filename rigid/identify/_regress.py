"""Weighted least squares with a heteroscedasticity-and-autocorrelation-consistent covariance.

The regressions of :mod:`rigid.identify` run on low-passed, decimated signals whose residuals
are coloured (band-limited noise and model error at the excitation frequency), so the plain
OLS covariance s^2 (X^T X)^-1 would be far too optimistic.  We use the Newey-West (Bartlett
kernel) estimate with a lag window of about one period of the lowest excitation frequency.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

__all__ = ["LSFit", "fit_wls", "lowpass_decimate"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class LSFit:
    """A (weighted) least-squares fit.

    Attributes
    ----------
    names : tuple of str
        Parameter names, in the column order.
    values : (p,) array
    cov : (p, p) array
        Newey-West covariance (SI units of the parameters).
    cond : float
        Condition number of the column-scaled regressor matrix.
    rms_residual : float
        Weighted residual RMS.
    n_rows : int
    lag : int
        Lag window of the covariance.
    collinear : tuple of (str, str, float)
        Parameter pairs whose estimate correlation exceeds 0.95 in magnitude.
    """

    names: tuple[str, ...]
    values: FloatArray
    cov: FloatArray = field(repr=False)
    cond: float
    rms_residual: float
    n_rows: int
    lag: int
    collinear: tuple[tuple[str, str, float], ...] = ()

    @property
    def std(self) -> FloatArray:
        return np.sqrt(np.clip(np.diag(self.cov), 0.0, None))

    def get(self, name: str) -> tuple[float, float]:
        i = self.names.index(name)
        return float(self.values[i]), float(self.std[i])

    def corr(self) -> FloatArray:
        s = self.std
        with np.errstate(invalid="ignore", divide="ignore"):
            c = self.cov / np.outer(s, s)
        return np.nan_to_num(c)


def _newey_west(Xw: FloatArray, e: FloatArray, lag: int, groups: npt.NDArray[np.intp] | None) -> FloatArray:
    """Sum of Bartlett-weighted autocovariances of the score x_t e_t (within groups)."""
    g = Xw * e[:, None]
    S = g.T @ g
    n = g.shape[0]
    for l_ in range(1, min(lag, n - 1) + 1):
        w = 1.0 - l_ / (lag + 1.0)
        a, b = g[l_:], g[:-l_]
        if groups is not None:
            same = groups[l_:] == groups[:-l_]
            a, b = a[same], b[same]
        G = a.T @ b
        S += w * (G + G.T)
    return S


def fit_wls(X: FloatArray, y: FloatArray, names: list[str] | tuple[str, ...], *, weights: FloatArray | None = None,
            lag: int = 10, groups: npt.NDArray[np.intp] | None = None) -> LSFit:
    """Solve min || w (X b - y) ||^2 with a Newey-West covariance.

    Parameters
    ----------
    X : (n, p) array
        Regressors.
    y : (n,) array
        Target.
    names : sequence of str
        Parameter names.
    weights : (n,) array, optional
        Row weights (1 / residual std of each row's equation).
    lag : int
        Newey-West lag window [rows].
    groups : (n,) int array, optional
        Rows with different group ids (different equations or logs stacked one after the
        other) are not treated as neighbours in the autocovariance.
    """
    w = np.ones(y.size) if weights is None else weights
    Xw = X * w[:, None]
    yw = y * w
    scale = np.sqrt(np.sum(Xw**2, axis=0))
    scale[scale == 0] = 1.0
    Xs = Xw / scale
    U, s, Vt = np.linalg.svd(Xs, full_matrices=False)
    tol = s[0] * max(Xs.shape) * np.finfo(float).eps
    sinv = np.where(s > tol, 1.0 / np.where(s > tol, s, 1.0), 0.0)
    bs = Vt.T @ (sinv * (U.T @ yw))
    b = bs / scale
    e = yw - Xw @ b
    XtX_inv_s = (Vt.T * sinv**2) @ Vt          # (Xs^T Xs)^-1
    Sg = _newey_west(Xs, e, lag, groups)
    cov_s = XtX_inv_s @ Sg @ XtX_inv_s
    cov = cov_s / np.outer(scale, scale)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    pairs = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if np.isfinite(corr[i, j]) and abs(corr[i, j]) > 0.95:
                pairs.append((names[i], names[j], float(corr[i, j])))
    return LSFit(names=tuple(names), values=b, cov=cov, cond=cond, rms_residual=float(np.sqrt(np.mean(e**2))),
                 n_rows=int(y.size), lag=int(lag), collinear=tuple(pairs))


def lowpass_decimate(columns: dict[str, FloatArray], rate_hz: float, cutoff_hz: float, *, trim_s: float = 0.5
                     ) -> tuple[dict[str, FloatArray], float, np.ndarray]:
    """Apply one zero-phase low-pass to every column, trim the ends, decimate.

    The same linear filter on both sides of a linear-in-parameters equation keeps it exact
    (L[sum b_i x_i] = sum b_i L[x_i]) while removing the noise above ``cutoff_hz``; this is
    how derivative noise stops biasing the regression (DESIGN.md section 4, pitfalls).

    Returns the filtered columns, the decimated rate and the kept sample indices.
    """
    from scipy.signal import butter, sosfiltfilt

    nyq = 0.5 * rate_hz
    wn = min(cutoff_hz / nyq, 0.95)
    sos = butter(4, wn, output="sos")
    q = max(1, int(np.floor(rate_hz / (4.0 * cutoff_hz))))
    n = next(iter(columns.values())).size
    trim = int(round(trim_s * rate_hz))
    if n - 2 * trim < 50 * q:
        trim = 0
    idx = np.arange(trim, n - trim, q)
    out = {k: sosfiltfilt(sos, v)[idx] for k, v in columns.items()}
    return out, rate_hz / q, idx

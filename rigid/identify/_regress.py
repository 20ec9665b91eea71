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

__all__ = ["LSFit", "fit_wls", "lowpass_decimate", "Derivative", "N_BLOCKS", "collinear_pairs", "BartlettStream",
           "widen_by_jackknife"]

#: contiguous blocks per log (group) of the block-jackknife spread that widens the Newey-West
#: covariance where the model does not describe the log equally well throughout
N_BLOCKS = 8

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
    #: variance factors >= 1 applied to the Newey-West covariance (block jackknife over the
    #: Newey-West variance, where larger); None when not computed
    inflation: FloatArray | None = field(default=None, repr=False)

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


def _stack_scores(g: FloatArray, groups: npt.NDArray[np.intp], time_index: npt.NDArray[np.intp]
                  ) -> tuple[FloatArray, npt.NDArray[np.intp]]:
    """Sum the scores of the rows that share (group, time): equations stacked at one instant.

    Returns the per-instant scores, ordered by group then time, and their group ids.
    """
    ug, ginv = np.unique(groups, return_inverse=True)
    offs = np.zeros(ug.size + 1, dtype=np.intp)
    tmax = np.zeros(ug.size, dtype=np.intp)
    np.maximum.at(tmax, ginv, time_index)
    offs[1:] = np.cumsum(tmax + 1)
    key = offs[ginv] + time_index
    # one bincount per column: the same additions in the same (row) order as np.add.at
    out: FloatArray = np.column_stack(
        [np.bincount(key, weights=g[:, j], minlength=int(offs[-1])) for j in range(g.shape[1])])
    gid = np.repeat(np.arange(ug.size), tmax + 1)
    return out, gid


def _newey_west(Xw: FloatArray, e: FloatArray, lag: int, groups: npt.NDArray[np.intp] | None,
                time_index: npt.NDArray[np.intp] | None = None) -> FloatArray:
    """Sum of Bartlett-weighted autocovariances of the score x_t e_t (within groups).

    With ``time_index``, the scores of rows sharing a group and a time index (several
    equations of one log at one instant) are summed first, so that their cross-correlation
    (the same sensor noise enters the heave and the pitch equation, the A and the B chamber)
    is counted.
    """
    g = Xw * e[:, None]
    if time_index is not None:
        g, groups = _stack_scores(g, np.zeros(e.size, dtype=np.intp) if groups is None else groups, time_index)
    if groups is None:
        return _bartlett(g, lag)
    S = np.zeros((g.shape[1], g.shape[1]))
    # groups are contiguous runs of rows (stacked one after the other)
    cut = np.flatnonzero(np.diff(groups)) + 1
    for blk in np.split(g, cut):
        S += _bartlett(blk, lag)
    return S


def _bartlett(g: FloatArray, lag: int) -> FloatArray:
    """sum_{|l| <= L} (1 - |l| / (L + 1)) Gamma_l, computed in one pass.

    With h_t = sum_{s=t}^{t+L} g_s over the zero-padded scores (partial windows at both ends
    included), sum_t h_t h_t^T = sum_{s,s'} (L + 1 - |s - s'|)_+ g_s g_s'^T exactly, so the
    Bartlett sum is that divided by L + 1: O(n p^2) instead of O(n p^2 L).
    """
    L = int(max(0, min(lag, g.shape[0] - 1)))
    if L == 0:
        return g.T @ g
    c = np.zeros((g.shape[0] + 2 * L + 1, g.shape[1]))
    c[L + 1: L + 1 + g.shape[0]] = g
    np.cumsum(c, axis=0, out=c)
    out = np.zeros((g.shape[1], g.shape[1]))
    n_h = c.shape[0] - L - 1
    step = 1 << 16  # the window sums in pieces: no second array of the scores' size
    for a in range(0, n_h, step):
        b = min(a + step, n_h)
        h = c[a + L + 1: b + L + 1] - c[a:b]
        out += h.T @ h
    return out / (L + 1.0)


class BartlettStream:
    """:func:`_bartlett` of scores fed in time order, a piece at a time (no array of all the
    scores): the window sums h_t of the last ``lag + 1`` scores are formed per piece from the
    previous piece's last ``lag`` rows.

    Parameters
    ----------
    p : int
        Columns of the scores.
    lag : int
    n : int
        Rows that will be fed in total (the lag is capped at ``n - 1``, as in :func:`_bartlett`).
    """

    def __init__(self, p: int, lag: int, n: int) -> None:
        self.L = int(max(0, min(lag, n - 1)))
        self.carry = np.zeros((self.L, p))
        self.S = np.zeros((p, p))

    def feed(self, g: FloatArray) -> None:
        """Add the next rows of scores (time order)."""
        L = self.L
        if L == 0:
            self.S += g.T @ g
            return
        c = np.zeros((L + g.shape[0] + 1, g.shape[1]))
        c[1: L + 1] = self.carry
        c[L + 1:] = g
        np.cumsum(c, axis=0, out=c)
        h = c[L + 1:] - c[: g.shape[0]]
        self.S += h.T @ h
        self.carry = np.concatenate([self.carry, g])[-L:]

    def result(self) -> FloatArray:
        """The Bartlett-weighted sum (the windows running off the end included)."""
        if self.L:
            self.feed(np.zeros((self.L, self.S.shape[0])))
            self.carry[:] = 0.0
        return self.S / (self.L + 1.0)


def _require_finite(X: FloatArray, y: FloatArray, w: FloatArray, names: list[str] | tuple[str, ...]) -> None:
    """IdentificationError naming the non-finite regressors (an SVD of NaN fails obscurely)."""
    from rigid.exceptions import IdentificationError

    if np.all(np.isfinite(X)) and np.all(np.isfinite(y)) and np.all(np.isfinite(w)):
        return
    cols = [str(n) for n, ok in zip(names, np.all(np.isfinite(X), axis=0)) if not ok]
    what = ", ".join(cols + (["the target"] if not np.all(np.isfinite(y)) else [])
                     + (["the weights"] if not np.all(np.isfinite(w)) else []))
    raise IdentificationError(f"regression refused: {what} not finite; a sensor channel carries NaN or infinite "
                              "values: repair or cut that span of the log")


def fit_wls(X: FloatArray, y: FloatArray, names: list[str] | tuple[str, ...], *, weights: FloatArray | None = None,
            lag: int = 10, groups: npt.NDArray[np.intp] | None = None,
            time_index: npt.NDArray[np.intp] | None = None, noise_xtx: FloatArray | None = None,
            blocks: int = 0) -> LSFit:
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
    time_index : (n,) int array, optional
        Sample index of each row within its group.  Rows with equal ``groups`` and
        ``time_index`` are one instant: their scores are summed before the autocovariance
        (``groups`` then names the log, not the equation).
    noise_xtx : (p, p) array, optional
        Errors-in-variables correction: the expected contribution of regressor noise to the
        weighted X^T X (e.g. n sigma^2 for a column carrying white noise of known variance
        sigma^2), subtracted before solving.  Noise in a regressor otherwise biases its
        coefficient towards zero (attenuation).
    blocks : int
        With ``blocks >= 2``, each group's rows (in ``time_index`` order) are cut into that many
        contiguous blocks and the delete-one-block jackknife variance of every parameter is
        computed; the covariance becomes the Newey-West one plus the positive part of their
        difference, so that no parameter and no combination of them (a modal frequency) has
        less than its jackknife variance (the variance factors are in ``inflation``).  Noise alone
        gives both the same size; model-structure error (a friction law, a valve or a sensor
        the equations do not describe) moves the estimate from block to block as the
        excitation changes, and only the jackknife sees that.
    """
    w = np.ones(y.size) if weights is None else weights
    _require_finite(X, y, w, names)
    Xw = X * w[:, None]
    yw = y * w
    scale = np.sqrt(np.sum(Xw**2, axis=0))
    scale[scale == 0] = 1.0
    Xs = Xw / scale
    # the SVD of the tall Xs through its R factor: Xs = Q R, R = U_r S V^T, so U^T yw is
    # U_r^T (Q^T yw), the last column of the R factor of [Xs | yw] (no (n, p) U is formed)
    p = Xs.shape[1]
    if Xs.shape[0] > p:
        # (numpy's stubs type every mode of qr as the (Q, R) pair; mode="r" returns R alone)
        R: FloatArray = np.linalg.qr(np.column_stack([Xs, yw]), mode="r")  # type: ignore[assignment]
        Ur, s, Vt = np.linalg.svd(R[:p, :p])
        uty = Ur.T @ R[:p, p]
        del R
    else:  # no more rows than columns: the SVD itself
        U, s, Vt = np.linalg.svd(Xs, full_matrices=False)
        uty = U.T @ yw
    tol = s[0] * max(Xs.shape) * np.finfo(float).eps
    sinv = np.where(s > tol, 1.0 / np.where(s > tol, s, 1.0), 0.0)
    bs = Vt.T @ (sinv * uty)
    XtX_inv_s = (Vt.T * sinv**2) @ Vt          # (Xs^T Xs)^-1
    if noise_xtx is not None:
        A = Xs.T @ Xs - noise_xtx / np.outer(scale, scale)
        try:
            XtX_inv_s = np.linalg.inv(A)
            bs = XtX_inv_s @ (Xs.T @ yw)
        except np.linalg.LinAlgError:
            pass  # keep the uncorrected solution
    b = bs / scale
    e = yw - Xw @ b
    Sg = _newey_west(Xs, e, lag, groups, time_index)
    cov_s = XtX_inv_s @ Sg @ XtX_inv_s
    cov = cov_s / np.outer(scale, scale)
    inflation = None
    if blocks >= 2:
        cov, inflation = _jackknife_widened(cov, Xw, yw, _block_ids(y.size, groups, time_index, blocks),
                                            noise_xtx)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    return LSFit(names=tuple(names), values=b, cov=cov, cond=cond, rms_residual=float(np.sqrt(np.mean(e**2))),
                 n_rows=int(y.size), lag=int(lag), collinear=collinear_pairs(names, cov), inflation=inflation)


def collinear_pairs(names: list[str] | tuple[str, ...], cov: FloatArray) -> tuple[tuple[str, str, float], ...]:
    """Parameter pairs whose estimate correlation exceeds 0.95 in magnitude."""
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    pairs = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if np.isfinite(corr[i, j]) and abs(corr[i, j]) > 0.95:
                pairs.append((names[i], names[j], float(corr[i, j])))
    return tuple(pairs)


def _block_ids(n: int, groups: npt.NDArray[np.intp] | None, time_index: npt.NDArray[np.intp] | None,
               blocks: int) -> npt.NDArray[np.intp]:
    """Block id of every row: contiguous time blocks, the same instants in every equation of a
    log sharing a block (with ``time_index``), ``blocks`` per group."""
    g = np.zeros(n, dtype=np.intp) if groups is None else np.asarray(groups)
    ug, ginv = np.unique(g, return_inverse=True)
    if time_index is None:  # the row's position within its group
        t = np.empty(n, dtype=np.intp)
        for i in range(ug.size):
            m = ginv == i
            t[m] = np.arange(int(m.sum()))
    else:
        t = np.asarray(time_index)
    tmax = np.zeros(ug.size, dtype=np.intp)
    np.maximum.at(tmax, ginv, t)
    k = np.minimum((t * blocks) // (tmax[ginv] + 1), blocks - 1)
    return (ginv * blocks + k).astype(np.intp)


def _jackknife_widened(cov: FloatArray, Xw: FloatArray, yw: FloatArray, block: npt.NDArray[np.intp],
                       noise_xtx: FloatArray | None
                       ) -> tuple[FloatArray, FloatArray]:
    """``cov`` widened by the delete-one-block jackknife covariance where that is larger (its
    positive part over ``cov``), and the resulting variance factors."""
    ids = np.unique(block)
    G = ids.size
    p = Xw.shape[1]
    scale = np.sqrt(np.sum(Xw**2, axis=0))
    scale[scale == 0] = 1.0
    Xs = Xw / scale
    A = Xs.T @ Xs
    r = Xs.T @ yw
    if noise_xtx is not None:
        A = A - noise_xtx / np.outer(scale, scale)
    n = yw.size
    est = np.empty((G, p))
    for j, bid in enumerate(ids):
        m = block == bid
        Xj = Xs[m]
        Aj = A - Xj.T @ Xj
        if noise_xtx is not None:  # the noise energy of the rows left out goes with them
            Aj = Aj + (m.sum() / n) * noise_xtx / np.outer(scale, scale)
        est[j] = np.linalg.lstsq(Aj, r - Xj.T @ yw[m], rcond=None)[0] / scale
    return widen_by_jackknife(cov, est)


def widen_by_jackknife(cov: FloatArray, est: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``cov`` plus the positive part of (jackknife covariance of the delete-one-block solutions
    ``est`` (one row per block) - ``cov``), and the variance factors (>= 1) that makes.

    Every linear combination of the parameters (a modal frequency, a sum of frictions) gets at
    least its jackknife and its Newey-West variance."""
    G = est.shape[0]
    d = est - est.mean(axis=0)
    cov_jk = (G - 1) / G * (d.T @ d)
    w, V = np.linalg.eigh(0.5 * ((cov_jk - cov) + (cov_jk - cov).T))
    wider = cov + (V * np.clip(w, 0.0, None)) @ V.T
    var = np.diag(cov)
    with np.errstate(divide="ignore", invalid="ignore"):
        infl = np.where(var > 0, np.diag(wider) / var, 1.0)
    return wider, np.where(np.isfinite(infl), np.maximum(infl, 1.0), 1.0)


def lowpass_decimate(columns: dict, rate_hz: float, cutoff_hz: float, *, trim_s: float = 0.5,
                     full: tuple[str, ...] = ()) -> tuple[dict[str, FloatArray], float, np.ndarray]:
    """Apply one zero-phase low-pass to every column, trim the ends, decimate.

    A column may be an array or a zero-argument function returning it: functions are called
    one at a time as a block of up to :data:`BLOCK_COLUMNS` columns is filled, so only two blocks
    (one filtered, one filled) and one full-rate column being built are alive at once; a long log
    (one column a block) filters each column as it is built, one at a time.  The columns named in
    ``full`` are returned filtered at the full rate (not trimmed, not decimated).

    The same linear filter on both sides of a linear-in-parameters equation keeps it exact
    (L[sum b_i x_i] = sum b_i L[x_i]) while removing the noise above ``cutoff_hz``; this is
    how derivative noise stops biasing the regression (docs/design.md section 3, pitfalls).
    The filter is ``scipy.signal.sosfiltfilt`` of a 4th-order Butterworth, one call per block
    of columns (``axis=-1``).

    Returns the filtered columns, the decimated rate and the kept sample indices.
    """
    from concurrent.futures import ThreadPoolExecutor

    from scipy.signal import butter, sosfiltfilt

    nyq = 0.5 * rate_hz
    wn = min(cutoff_hz / nyq, 0.95)
    sos = butter(4, wn, output="sos")
    q = max(1, int(np.floor(rate_hz / (4.0 * cutoff_hz))))
    out: dict[str, FloatArray] = {}
    names = list(columns)
    if not names:
        raise ValueError("no column to filter")
    pending_first: list[FloatArray] = [_column(columns[names[0]])]
    n = pending_first[0].size
    trim = int(round(trim_s * rate_hz))
    if n - 2 * trim < 50 * q:
        trim = 0
    idx = np.arange(trim, n - trim, q)
    k = min(_block_width(n), len(names))
    chunks = [names[a:a + k] for a in range(0, len(names), k)]

    def fill(chunk: list[str]) -> FloatArray:
        if k == 1:  # one column a block: filtered as it is, no copy into a block
            x = pending_first.pop() if pending_first else _column(columns[chunk[0]])
            return np.asarray(x, dtype=np.float64)[None, :]
        block = np.empty((len(chunk), n))
        for j, name in enumerate(chunk):
            block[j] = pending_first.pop() if pending_first else _column(columns[name])
        return block

    def take(chunk: list[str], y: FloatArray) -> None:
        for j, name in enumerate(chunk):
            if isinstance(columns[name], Derivative):
                out[name] = np.ascontiguousarray(_derivative(y[j], rate_hz)[idx])
            elif name in full:
                out[name] = y[j] if k == 1 else y[j].copy()
            else:
                out[name] = y[j][idx]

    if k == 1:
        for chunk in chunks:
            take(chunk, sosfiltfilt(sos, fill(chunk), axis=-1))
        return out, rate_hz / q, idx
    # while one block is filtered in a worker thread (scipy's filter releases the GIL), the next
    # one is filled
    with ThreadPoolExecutor(max_workers=1) as ex:
        pending = None
        for chunk in chunks:
            job = ex.submit(sosfiltfilt, sos, fill(chunk), axis=-1)
            if pending is not None:
                take(pending[1], pending[0].result())
            pending = (job, chunk)
        if pending is not None:
            take(pending[1], pending[0].result())
    return out, rate_hz / q, idx


def _column(v) -> FloatArray:  # noqa: ANN001 - an array, a zero-argument function or a Derivative
    return v.of() if isinstance(v, Derivative) else (v() if callable(v) else v)


#: the most columns filtered together (one call of the zero-phase filter)
BLOCK_COLUMNS = 4
#: the largest block [bytes] (two are alive, and the filter's three copies of one: the odd
#: extension and the two passes): a long log filters fewer columns at once (a 1-h 2 kHz log one
#: at a time, as each is built, so that its peak memory stays within 3x its channel data)
_BLOCK_BYTES = 16 * 2**20


def _block_width(n: int) -> int:
    return int(max(1, min(BLOCK_COLUMNS, _BLOCK_BYTES // max(8 * n, 1))))


class Derivative:
    """A column given as the time derivative of a signal: d/dt L[x] = L[dx/dt] for the linear,
    time-invariant low-pass L, so the derivative of the filtered raw signal is exactly the
    filtered derivative - no smoother with its own bandwidth in between."""

    __slots__ = ("of",)

    def __init__(self, of) -> None:  # noqa: ANN001 - a zero-argument function returning the signal
        self.of = of


def derivative_noise_gain(rate_hz: float, cutoff_hz: float) -> float:
    """Variance of L[d/dt n] per unit variance of white sample noise n (same filter as
    :func:`lowpass_decimate`, same derivative as :class:`Derivative`)."""
    from scipy.signal import butter, sosfiltfilt

    sos = butter(4, min(cutoff_hz / (0.5 * rate_hz), 0.95), output="sos")
    n = int(max(64, 40 * rate_hz / cutoff_hz))
    imp = np.zeros(2 * n + 1)
    imp[n] = 1.0
    g = _derivative(sosfiltfilt(sos, imp), rate_hz)
    return float(np.sum(g[5:-5] ** 2))


def _derivative(y: FloatArray, rate_hz: float) -> FloatArray:
    """Fourth-order central difference (error ~ (w h)^4 / 30: 1e-6 at 21 Hz, 1 kHz)."""
    d = np.empty_like(y)
    d[2:-2] = (y[:-4] - 8 * y[1:-3] + 8 * y[3:-1] - y[4:]) * (rate_hz / 12.0)
    d[:2] = (y[1:3] - y[0:2]) * rate_hz
    d[-2:] = (y[-2:] - y[-3:-1]) * rate_hz
    return d

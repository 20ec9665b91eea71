"""Lock-in numerics: analytic phase, instantaneous frequency, moving and per-band harmonic fits.

Pure functions on arrays, public: :mod:`rigid.identify.spectra` wraps them with checks and
result objects, and the band metrics of :mod:`rigid.diagnose` measure amplitudes with them
(``rigid/diagnose/_fastfit.py`` has a faster :func:`harmonic_fit` for many bands, checked
against this one in ``tests/diagnose/test_fastfit.py``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "analytic_phase",
    "phase_frequency",
    "moving_sine_fit",
    "harmonic_fit",
]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]


def analytic_phase(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Unwrapped phase [rad] and magnitude of the analytic signal of ``x`` (mean removed).

    :func:`scipy.signal.hilbert` with the FFT length padded to a fast size (zero padding, then
    truncated), :func:`numpy.unwrap` of its angle block by block, in place (each block from the
    last unwrapped sample before it: the same corrections, and a long log's unwrapping holds a
    block's temporaries, not five full-length arrays).
    """
    from scipy import fft as sp_fft  # imported when used: diagnose imports this module
    from scipy.signal import hilbert

    x = np.asarray(x, dtype=np.float64)
    n = x.size
    with sp_fft.set_backend(_NumpyFFT, only=True):
        z = hilbert(x - np.mean(x), N=sp_fft.next_fast_len(n))[:n]
    amp = np.abs(z)
    phase = np.angle(z)
    del z
    for a in range(0, n - 1, _UNWRAP_BLOCK):
        b = min(a + _UNWRAP_BLOCK, n - 1)
        phase[a + 1:b + 1] = np.unwrap(phase[a:b + 1])[1:]
    return phase, amp


class _NumpyFFT:
    """:mod:`numpy.fft` behind scipy.fft's backend protocol (``scipy.fft.set_backend``), for
    :func:`scipy.signal.hilbert` of a whole log: scipy's own pocketfft keeps a plan for every
    length it has transformed, about 16 bytes per sample of the log for the rest of the process
    (on a 1-h 2 kHz log 110-165 MiB); numpy's keeps none."""

    __ua_domain__ = "numpy.scipy.fft"

    @staticmethod
    def __ua_function__(method: Any, args: Any, kwargs: dict[str, Any]) -> Any:
        fn = getattr(np.fft, method.__name__, None)
        if fn is None:
            return NotImplemented
        return fn(*args, **{k: v for k, v in kwargs.items() if k in ("n", "axis", "norm")})


#: samples unwrapped per call of :func:`numpy.unwrap` in :func:`analytic_phase`
_UNWRAP_BLOCK = 1 << 20


def phase_frequency(phase_rad: FloatArray, rate_hz: float, half_window: npt.NDArray[np.int64]
                    ) -> FloatArray:
    """Frequency [Hz] as the phase advance over a centred window of ``2*half_window`` samples.

    ``half_window`` may vary per sample (one local period, for instance): the result is the
    mean of the phase derivative over that window, computed from two phase samples.
    """
    n = phase_rad.size
    h = np.clip(half_window, 1, max(n // 2, 1))
    # the same arithmetic in place: a long log holds a few full-rate arrays, not ten
    lo = np.arange(n)
    lo -= h
    np.clip(lo, 0, n - 1, out=lo)
    hi = np.arange(n)
    hi += h
    np.clip(hi, 0, n - 1, out=hi)
    del h
    out = phase_rad[hi]
    out -= phase_rad[lo]
    span = hi
    span -= lo
    del lo
    np.maximum(span, 1, out=span)
    out *= rate_hz
    out /= (2.0 * np.pi) * span
    return out


def _window_sums(v: FloatArray, h: int) -> FloatArray:
    """Sum of ``v`` over the centred window ``[i-h, i+h]`` for each valid ``i`` (h <= i < n-h)."""
    c = np.concatenate(([0.0], np.cumsum(v)))
    n = v.size
    i = np.arange(h, n - h)
    return c[i + h + 1] - c[i - h]


def moving_sine_fit(y: FloatArray, phase_rad: FloatArray, window: int) -> tuple[ComplexArray, FloatArray]:
    """Sliding least-squares fit ``y ≈ c + Re(Y e^{iφ})`` over a centred window.

    Parameters
    ----------
    y : ndarray, shape (n,)
        Signal.
    phase_rad : ndarray, shape (n,)
        Reference phase φ(t) [rad] (the command's analytic phase).
    window : int
        Window length in samples (made odd).

    Returns
    -------
    Y : ndarray of complex, shape (n,)
        Complex amplitude at each sample (NaN where the window does not fit); ``|Y|`` is the
        amplitude, ``angle(Y)`` the phase against the reference [rad].
    offset : ndarray, shape (n,)
        The fitted constant.

    Notes
    -----
    The 3x3 normal equations are formed from moving sums (cumulative sums), so the cost is
    O(n) whatever the window; the fit is exact for windows that are not whole periods.
    """
    y = np.asarray(y, dtype=np.float64)
    n = y.size
    h = max(int(window) // 2, 1)
    Y = np.full(n, np.nan + 1j * np.nan, dtype=np.complex128)
    off = np.full(n, np.nan)
    if n < 2 * h + 1:
        return Y, off
    # centre y on its mean so the moving sums stay well conditioned
    ym = float(np.mean(y))
    yc = y - ym
    c = np.cos(phase_rad)
    s = np.sin(phase_rad)
    N = float(2 * h + 1)
    Scc = _window_sums(c * c, h)
    Sss = _window_sums(s * s, h)
    Scs = _window_sums(c * s, h)
    Sc = _window_sums(c, h)
    Ss = _window_sums(s, h)
    Syc = _window_sums(yc * c, h)
    Sys = _window_sums(yc * s, h)
    Sy = _window_sums(yc, h)
    m = Scc.size
    A = np.empty((m, 3, 3))
    A[:, 0, 0], A[:, 0, 1], A[:, 0, 2] = Scc, Scs, Sc
    A[:, 1, 0], A[:, 1, 1], A[:, 1, 2] = Scs, Sss, Ss
    A[:, 2, 0], A[:, 2, 1], A[:, 2, 2] = Sc, Ss, N
    b = np.stack([Syc, Sys, Sy], axis=1)[:, :, None]
    sol = np.linalg.solve(A, b)[:, :, 0]
    # y ≈ a cos φ + b sin φ = Re((a - i b) e^{iφ})
    Y[h:n - h] = sol[:, 0] - 1j * sol[:, 1]
    off[h:n - h] = sol[:, 2] + ym
    return Y, off


def harmonic_fit(y: FloatArray, phase_rad: FloatArray, t_s: FloatArray, n_harmonics: int
                 ) -> tuple[ComplexArray, FloatArray, FloatArray]:
    """Least-squares fit of harmonics of the reference phase plus a linear trend.

    ``y ≈ c0 + c1 (t - t_mid) + Σ_k Re(Y_k e^{i k φ})``, k = 1..n_harmonics.

    Parameters
    ----------
    y : ndarray, shape (n,) or (n, m)
        One signal, or m signals fitted at once (one design matrix).

    Returns
    -------
    Y : ndarray of complex, shape (n_harmonics,) or (n_harmonics, m)
        Complex amplitudes of harmonics 1..K (same units as ``y``).
    Y_std : ndarray, shape like ``Y``
        Standard error of ``|Y_k|`` (residual std · sqrt(2/n), white-residual approximation).
    resid_std : ndarray, shape () or (m,)
        Standard deviation of the residual.
    """
    y = np.asarray(y, dtype=np.float64)
    n = y.shape[0]
    tau = t_s - 0.5 * (t_s[0] + t_s[-1])
    cols = [np.ones(n), tau]
    for k in range(1, n_harmonics + 1):
        cols.append(np.cos(k * phase_rad))
        cols.append(np.sin(k * phase_rad))
    X = np.stack(cols, axis=1)
    Q, R = np.linalg.qr(X)
    coef = np.linalg.solve(R, Q.T @ y)
    resid = y - X @ coef
    dof = max(n - X.shape[1], 1)
    resid_std = np.sqrt(np.sum(resid**2, axis=0) / dof)
    Y = coef[2::2] - 1j * coef[3::2]
    Y_std = np.broadcast_to(resid_std * np.sqrt(2.0 / max(n, 1)), Y.shape).copy()
    return Y.astype(np.complex128), Y_std, resid_std

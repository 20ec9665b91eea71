"""Welch's PSD with every segment at once (private).

:func:`welch_density` is ``scipy.signal.welch(x, fs=fs, window=..., nperseg=..., noverlap=...)``
(a named window, constant detrend, density scaling, mean of the segments) for a 1-D float64
signal: the same operations in the same order on each segment, so the same numbers bit for bit
(``tests/identify/test_welch.py``).  scipy runs them one segment at a time in a Python loop
(about 1 ms per 1000 segments of overhead; a 10-min 1 kHz channel has 1170 segments of 1024);
here they run on blocks of segments as 2-D arrays.  Any other case is handed to scipy.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["welch_density"]

FloatArray = npt.NDArray[np.float64]

#: segments transformed together (bounds the temporaries of a long log)
_CHUNK = 512


def welch_density(x: FloatArray, fs: float, nperseg: int, *, window: str = "hann_periodic",
                  noverlap: int | None = None) -> tuple[FloatArray, FloatArray]:
    """``scipy.signal.welch(x, fs=fs, window=window, nperseg=nperseg, noverlap=noverlap)``:
    frequencies [Hz] and PSD."""
    from scipy.signal import ShortTimeFFT, get_window, welch

    x = np.asarray(x)
    nperseg = int(nperseg)
    given = noverlap
    noverlap = nperseg // 2 if noverlap is None else int(noverlap)
    if (x.ndim != 1 or x.dtype != np.float64 or nperseg < 2 or x.size < nperseg or not isinstance(window, str)
            or not 0 <= noverlap < nperseg):
        return welch(x, fs=fs, window=window, nperseg=nperseg, noverlap=given)
    n = x.size
    win = get_window(window, nperseg)
    sft = ShortTimeFFT(win, nperseg - noverlap, fs, fft_mode="onesided", mfft=nperseg, scale_to="psd",
                       phase_shift=None)
    hop, m = sft.hop, sft.m_num
    p1 = (n - noverlap) // hop
    k0 = -sft.m_num_mid + nperseg // 2  # scipy's first sample (0 for these segments)
    if k0 != 0 or p1 < 1:
        return welch(x, fs=fs, window=window, nperseg=nperseg, noverlap=given)
    k1 = p1 * hop + m
    x1 = np.pad(x[:min(k1, n)], (0, max(k1 - n, 0)), mode="constant", constant_values=(0, 0))
    segs = np.lib.stride_tricks.sliding_window_view(x1, m)[::hop][:p1]
    w = sft.win.conj()
    pxx = np.empty((sft.f_pts, p1))
    for a in range(0, p1, _CHUNK):
        s = segs[a:a + _CHUNK]
        s = s - np.mean(s, axis=-1, keepdims=True)  # scipy.signal.detrend(type="constant") per segment
        X = _rfft(s * w, sft.mfft)
        pxx[:, a:a + s.shape[0]] = (X.real**2 + X.imag**2).T
    pxx[1:-1 if sft.mfft % 2 == 0 else None] *= 2
    psd = pxx.mean(axis=-1) if p1 > 1 else pxx[:, 0]
    return sft.f, np.asarray(psd, dtype=np.float64)


def _rfft(a: FloatArray, nfft: int) -> npt.NDArray[np.complex128]:
    from scipy import fft as sp_fft

    return sp_fft.rfft(a, n=nfft, axis=-1)

"""Zero-phase low-pass of several columns at once (numba, private).

:func:`sosfiltfilt_block` is ``scipy.signal.sosfiltfilt(sos, x)`` (odd extension of the
default length, forward pass from ``sosfilt_zi * x[0]`` of the extension, backward pass from
``sosfilt_zi * y[-1]``) applied to each row of a ``(k, n)`` block: the same direct-form-II-transposed
arithmetic in the same order, so the same numbers bit for bit (``tests/identify/test_lowpass.py``).

What is faster: scipy filters one column at a time, each sample waiting for the previous one
(a latency-bound recursion); here the recursion runs over ``k`` independent signals side by side (SIMD
lanes), tile by tile of samples transposed into a small scratch.  No fast-math.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit

__all__ = ["sosfiltfilt_block", "pad_length", "new_block"]

FloatArray = npt.NDArray[np.float64]


def pad_length(sos: FloatArray) -> int:
    """The default ``padlen`` of ``scipy.signal.sosfiltfilt`` for ``sos``."""
    ntaps = 2 * sos.shape[0] + 1
    ntaps -= min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    return 3 * ntaps


def new_block(n: int, k: int, pad: int) -> FloatArray:
    """An empty block for ``k`` columns of ``n`` samples: fill ``block[j, pad:pad + n]``."""
    return np.empty((k, n + 2 * pad))


def sosfiltfilt_block(sos: FloatArray, block: FloatArray, pad: int) -> None:
    """Zero-phase filter every row of ``block`` (one signal per row) in place: its samples
    ``pad:-pad`` are the data, the ``pad`` samples at either end are overwritten by the odd
    extension.

    Raises ValueError when a signal is too short for the extension (as scipy does)."""
    from scipy.signal import sosfilt_zi

    n = block.shape[1] - 2 * pad
    if n <= pad:
        raise ValueError(f"the signal has {n} samples; the zero-phase filter needs more than {pad}")
    sos = np.ascontiguousarray(sos, dtype=np.float64)
    zi = np.ascontiguousarray(sosfilt_zi(sos), dtype=np.float64)
    _filtfilt(sos, zi, block, pad)


#: samples per tile: a tile of every signal is transposed into a (time, signal) scratch that stays
#: in the L1/L2 cache, filtered there with the signals in SIMD lanes, and written back
_TILE = 256


@njit(cache=True, nogil=True)
def _filtfilt(sos, zi, buf, pad):  # noqa: ANN001, ANN202 - numba kernel
    k, m = buf.shape
    n = m - 2 * pad
    for j in range(k):
        x = buf[j]
        x0 = x[pad]
        xe = x[pad + n - 1]
        for i in range(1, pad + 1):
            x[pad - i] = 2 * x0 - x[pad + i]
            x[pad + n - 1 + i] = 2 * xe - x[pad + n - 1 - i]
    _cascade(sos, zi, buf, buf[:, 0].copy(), False)
    _cascade(sos, zi, buf, buf[:, m - 1].copy(), True)


@njit(cache=True, nogil=True)
def _cascade(sos, zi, buf, start, backward):  # noqa: ANN001, ANN202 - numba kernel
    """One sosfilt pass over every signal, from the state ``zi * start`` (per signal)."""
    k, m = buf.shape
    ns = sos.shape[0]
    z0 = np.empty((ns, k))
    z1 = np.empty((ns, k))
    for s in range(ns):
        for j in range(k):
            z0[s, j] = zi[s, 0] * start[j]
            z1[s, j] = zi[s, 1] * start[j]
    tile = np.empty((_TILE, k))
    for t0 in range(0, m, _TILE):
        L = min(_TILE, m - t0)
        for j in range(k):
            x = buf[j]
            for r in range(L):
                tile[r, j] = x[m - 1 - t0 - r] if backward else x[t0 + r]
        for r in range(L):
            row = tile[r]
            for s in range(ns):
                b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
                zs0 = z0[s]
                zs1 = z1[s]
                for j in range(k):
                    xc = row[j]
                    xn = b0 * xc + zs0[j]
                    zs0[j] = b1 * xc - a1 * xn + zs1[j]
                    zs1[j] = b2 * xc - a2 * xn
                    row[j] = xn
        for j in range(k):
            x = buf[j]
            for r in range(L):
                if backward:
                    x[m - 1 - t0 - r] = tile[r, j]
                else:
                    x[t0 + r] = tile[r, j]

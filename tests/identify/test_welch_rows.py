"""welch_rows (the Welch spectra of identify) is scipy.signal.welch / csd over each whole signal, to
rounding, however the signals are cut into rows and blocks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from rigid.identify._spectra_peaks import welch_rows


@pytest.mark.parametrize("n, nperseg, noverlap", [(60000, 1024, None), (5000, 1024, 300), (2000, 2000, None),
                                                  (100000, 1000, 500), (3000, 64, 0), (40000, 333, 111)])
def test_equals_one_scipy_call(n: int, nperseg: int, noverlap: int | None) -> None:
    x = np.random.default_rng(n).standard_normal((3, n)).cumsum(axis=1)
    f0, p0 = signal.welch(x, fs=100.0, nperseg=nperseg, noverlap=noverlap, axis=-1)
    for got in (welch_rows(x, 100.0, nperseg, noverlap), welch_rows(list(x), 100.0, nperseg, noverlap, block=50000)):
        assert np.array_equal(got[0], f0)
        assert got[1].shape == p0.shape
        assert np.allclose(got[1], p0, rtol=1e-13, atol=0.0)
    f1, p1 = welch_rows(x[1], 100.0, nperseg, noverlap, block=20000)
    assert p1.shape == p0[1].shape and np.allclose(p1, p0[1], rtol=1e-13, atol=0.0)
    _, c0 = signal.csd(x, x[::-1], fs=100.0, nperseg=nperseg, noverlap=noverlap, window="hamming",
                       detrend="linear", axis=-1)
    _, c1 = welch_rows(x, 100.0, nperseg, noverlap, against=x[::-1], window="hamming", detrend="linear",
                       block=100000)
    assert np.allclose(c1, c0, rtol=1e-10, atol=1e-12 * float(np.max(np.abs(c0))))

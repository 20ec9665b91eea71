"""welch_density is scipy.signal.welch bit for bit (windows, overlaps, lengths, odd sizes)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import welch

from rigid.identify._welch import welch_density


@pytest.mark.parametrize("window", ["hann_periodic", "hann", "hamming"])
@pytest.mark.parametrize("nperseg", [256, 1023, 1024])
def test_equals_scipy_welch_bit_for_bit(window: str, nperseg: int) -> None:
    rng = np.random.default_rng(nperseg)
    for n in (nperseg, nperseg + 1, 2 * nperseg - 1, 5 * nperseg + 17, 30_001):
        x = rng.standard_normal(n) * 3.0 + 1.5 + np.sin(np.arange(n) * 0.01)
        for noverlap in (None, 0, nperseg // 4, 7 * nperseg // 8):
            f1, p1 = welch(x, fs=512.0, window=window, nperseg=nperseg, noverlap=noverlap)
            f2, p2 = welch_density(x, 512.0, nperseg, window=window, noverlap=noverlap)
            assert np.array_equal(f1, f2) and np.array_equal(p1, p2), (n, noverlap)


def test_other_cases_are_scipys() -> None:
    x = np.arange(100.0)
    with pytest.warns(UserWarning):  # shorter than a segment: scipy's warning and answer
        f, p = welch_density(x, 10.0, 256)
    assert np.array_equal(p, welch(x, fs=10.0, nperseg=100)[1])
    x32 = x.astype(np.float32)
    assert np.array_equal(welch_density(x32, 10.0, 32)[1], welch(x32, fs=10.0, nperseg=32)[1])

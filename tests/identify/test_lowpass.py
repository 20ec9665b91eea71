"""The block zero-phase low-pass is scipy's sosfiltfilt column by column, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from rigid.identify._lowpass import new_block, pad_length, sosfiltfilt_block
from rigid.identify._regress import Derivative, _derivative, lowpass_decimate


def _signals(n: int, k: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 1000.0
    return [np.cumsum(rng.standard_normal(n)) * 1e-3 + np.sin(2 * np.pi * (1 + j) * t) + 5.0 * j
            for j in range(k)]


@pytest.mark.parametrize("wn", [0.012, 0.042, 0.3, 0.95])
@pytest.mark.parametrize("k", [1, 3, 8])
def test_block_equals_sosfiltfilt_bit_for_bit(wn: float, k: int) -> None:
    sos = butter(4, wn, output="sos")
    pad = pad_length(sos)
    xs = _signals(3001, k)
    block = new_block(3001, k, pad)
    for j, x in enumerate(xs):
        block[j, pad:pad + 3001] = x
    sosfiltfilt_block(sos, block, pad)
    for j, x in enumerate(xs):
        assert np.array_equal(block[j, pad:pad + 3001], sosfiltfilt(sos, x))


def test_pad_length_is_scipys_default() -> None:
    # the default padlen of sosfiltfilt, 3 * (2 * sections + 1) for a 4th-order Butterworth
    assert pad_length(butter(4, 0.1, output="sos")) == 15
    assert pad_length(butter(3, 0.1, output="sos")) == 12  # one section with a zero at the origin


def test_too_short_is_refused() -> None:
    sos = butter(4, 0.1, output="sos")
    with pytest.raises(ValueError, match="samples"):
        sosfiltfilt_block(sos, new_block(10, 1, 15), 15)


def test_lowpass_decimate_equals_per_column_filtering() -> None:
    """Columns (arrays, functions, derivatives, full-rate ones) across several blocks: each is
    the per-column sosfiltfilt, trimmed and decimated as before."""
    import rigid.identify._regress as rg

    rate, fc, n = 1000.0, 21.0, 4001
    xs = _signals(n, 11, seed=3)
    cols: dict = {f"c{j}": (lambda x=x: x) for j, x in enumerate(xs[:8])}
    cols["arr"] = xs[8]
    cols["d"] = Derivative(lambda: xs[9])
    cols["full"] = lambda: xs[10]
    old_width = rg.BLOCK_COLUMNS
    try:
        rg.BLOCK_COLUMNS = 4  # three blocks, the last one partly filled
        out, rate_d, idx = lowpass_decimate(cols, rate, fc, full=("full",))
    finally:
        rg.BLOCK_COLUMNS = old_width
    sos = butter(4, fc / (0.5 * rate), output="sos")
    q = int(np.floor(rate / (4 * fc)))
    assert rate_d == rate / q
    assert np.array_equal(idx, np.arange(500, n - 500, q))
    assert list(out) == list(cols)
    for j in range(9):
        assert np.array_equal(out[f"c{j}" if j < 8 else "arr"], sosfiltfilt(sos, xs[j])[idx])
    assert np.array_equal(out["d"], _derivative(sosfiltfilt(sos, xs[9]), rate)[idx])
    assert np.array_equal(out["full"], sosfiltfilt(sos, xs[10]))

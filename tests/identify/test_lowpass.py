"""lowpass_decimate: each column is scipy's sosfiltfilt of it, trimmed and decimated, whatever the blocks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from rigid.identify._regress import Derivative, _derivative, lowpass_decimate


def _signals(n: int, k: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 1000.0
    return [np.cumsum(rng.standard_normal(n)) * 1e-3 + np.sin(2 * np.pi * (1 + j) * t) + 5.0 * j
            for j in range(k)]


def test_too_short_is_refused() -> None:
    with pytest.raises(ValueError, match="padlen"):
        lowpass_decimate({"x": np.ones(10)}, 1000.0, 21.0)


@pytest.mark.parametrize("width, nbytes", [(4, None), (8, 1)])
def test_lowpass_decimate_equals_per_column_filtering(width: int, nbytes: int | None) -> None:
    """Columns (arrays, functions, derivatives, full-rate ones) across several blocks: each is
    the per-column sosfiltfilt, trimmed and decimated as before (blocks of four columns; one column
    a block, as a long log)."""
    import rigid.identify._regress as rg

    rate, fc, n = 1000.0, 21.0, 4001
    xs = _signals(n, 11, seed=3)
    cols: dict = {f"c{j}": (lambda x=x: x) for j, x in enumerate(xs[:8])}
    cols["arr"] = xs[8]
    cols["d"] = Derivative(lambda: xs[9])
    cols["full"] = lambda: xs[10]
    old = rg.BLOCK_COLUMNS, rg._BLOCK_BYTES
    try:
        rg.BLOCK_COLUMNS = width  # four: three blocks, the last one partly filled
        if nbytes is not None:
            rg._BLOCK_BYTES = nbytes
        out, rate_d, idx = lowpass_decimate(cols, rate, fc, full=("full",))
    finally:
        rg.BLOCK_COLUMNS, rg._BLOCK_BYTES = old
    sos = butter(4, fc / (0.5 * rate), output="sos")
    q = int(np.floor(rate / (4 * fc)))
    assert rate_d == rate / q
    assert np.array_equal(idx, np.arange(500, n - 500, q))
    assert list(out) == list(cols)
    for j in range(9):
        assert np.array_equal(out[f"c{j}" if j < 8 else "arr"], sosfiltfilt(sos, xs[j])[idx])
    assert np.array_equal(out["d"], _derivative(sosfiltfilt(sos, xs[9]), rate)[idx])
    assert np.array_equal(out["full"], sosfiltfilt(sos, xs[10]))

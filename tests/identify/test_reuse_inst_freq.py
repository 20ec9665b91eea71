"""Within reuse_instantaneous_frequency, the same samples are analysed once, each caller gets
the same numbers in arrays of its own, and other samples or options are computed afresh."""

from __future__ import annotations

import numpy as np
import pytest

import rigid.identify.spectra as sp


def _chirp(n: int = 20_000, rate: float = 1000.0) -> np.ndarray:
    t = np.arange(n) / rate
    return 0.003 * np.sin(2 * np.pi * (1.0 * t + 0.1 * t**2))


def _same(a: sp.InstantaneousFrequency, b: sp.InstantaneousFrequency) -> bool:
    return (np.array_equal(a.phase_rad, b.phase_rad) and np.array_equal(a.f_hz, b.f_hz)
            and np.array_equal(a.amplitude, b.amplitude) and np.array_equal(a.valid, b.valid)
            and a.rate_hz == b.rate_hz)


def test_reused_within_the_block_only(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    compute = sp._instantaneous_frequency

    def counted(*a, **k):
        calls.append(1)
        return compute(*a, **k)

    monkeypatch.setattr(sp, "_instantaneous_frequency", counted)
    x = _chirp()
    fresh = sp.instantaneous_frequency(x, 1000.0)
    with sp.reuse_instantaneous_frequency():
        a = sp.instantaneous_frequency(x, 1000.0)
        a.f_hz[:] = -1.0  # a caller that scribbles on its arrays does not reach the next one
        b = sp.instantaneous_frequency(x.copy(), 1000.0)  # the same samples in another array
        c = sp.instantaneous_frequency(x, 500.0)  # another rate
        d = sp.instantaneous_frequency(x, 1000.0, smooth_periods=2.0)  # other options
        y = x.copy()
        y[100] += 1e-12  # other samples
        e = sp.instantaneous_frequency(y, 1000.0)
    assert len(calls) == 1 + 1 + 3  # fresh; a; b reused; c, d, e computed
    assert _same(b, fresh) and b.f_hz is not a.f_hz
    assert not _same(c, fresh) and not _same(d, fresh) and not _same(e, fresh)
    assert sp._REUSE["last"] is None  # let go at the end of the block
    sp.instantaneous_frequency(x, 1000.0)
    assert len(calls) == 6  # outside the block: computed each time

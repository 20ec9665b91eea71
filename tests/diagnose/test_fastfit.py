"""The fast per-band fits of rigid/diagnose/_fastfit.py agree with their references: the QR
lock-in fit of rigid.identify.lockin and plain NumPy band lookups."""

import numpy as np
import pytest

from rigid.diagnose._fastfit import BandLookup, harmonic_amplitudes
from rigid.identify.lockin import harmonic_fit


def _band(rng, n, m, n_harm, f_hz=3.0, rate_hz=1000.0):
    t = 100.0 + np.arange(n) / rate_hz  # an offset start, as a band deep inside a log
    phase = 2 * np.pi * f_hz * (t - t[0]) + 0.3 * np.sin(0.5 * t)  # a chirp-like phase
    truth = rng.normal(size=(n_harm, m)) + 1j * rng.normal(size=(n_harm, m))
    y = 0.5 + 0.02 * (t - t.mean())[:, None] + sum(
        np.real(truth[k][None, :] * np.exp(1j * (k + 1) * phase)[:, None]) for k in range(n_harm))
    return y + 1e-3 * rng.normal(size=(n, m)), phase, t, truth


@pytest.mark.parametrize("n, m, n_harm", [(5000, 3, 5), (2000, 1, 3), (30, 2, 5)])
def test_normal_equations_agree_with_the_qr_fit(rng, n, m, n_harm):
    y, phase, t, truth = _band(rng, n, m, n_harm)
    fast = harmonic_amplitudes(y, phase, t, n_harm)
    ref = harmonic_fit(y, phase, t, n_harm)[0]
    assert fast.shape == ref.shape == (n_harm, m)
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    if n >= 1000:  # and both find the truth within the noise
        np.testing.assert_allclose(ref, truth, atol=2e-3)


def test_ill_conditioned_band_falls_back_to_the_qr_fit(rng):
    n = 400
    t = np.arange(n) / 1000.0
    phase = np.full(n, 0.7)  # no excitation: the harmonic columns are constant, the Gram matrix singular
    y = rng.normal(size=(n, 2))
    with np.errstate(all="ignore"):
        fast = harmonic_amplitudes(y, phase, t, 2)
        ref = harmonic_fit(y, phase, t, 2)[0]
    np.testing.assert_array_equal(fast, ref)


def _longest_run(bi, band):
    best, start = None, None
    for i, v in enumerate(list(bi) + [None]):
        if v == band and start is None:
            start = i
        elif v != band and start is not None:
            if best is None or i - start > best[1] - best[0]:
                best = (start, i)
            start = None
    return best


def test_band_lookup_equals_plain_numpy(rng):
    bi = np.repeat(rng.integers(-1, 6, size=60), rng.integers(1, 40, size=60)).astype(np.int64)
    look = BandLookup(bi)
    for band in range(-2, 8):
        np.testing.assert_array_equal(look.samples(band), np.flatnonzero(bi == band))
        assert look.run(band) == _longest_run(bi, band)
    empty = BandLookup(np.empty(0, dtype=np.int64))
    assert empty.samples(0).size == 0 and empty.run(0) is None

"""Tests of rigid.identify.spectra on synthetic signals with known truth."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from rigid.identify.spectra import (
    frf,
    instantaneous_frequency,
    peak_drift,
    spectral_peaks,
    sweep_amplitudes,
)

FS = 1000.0


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


def _resonator(fn_hz: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    """Digital 2nd-order low pass, unit static gain, poles mapped exactly (ZOH)."""
    wn = 2.0 * np.pi * fn_hz
    b, a, _ = signal.cont2discrete(([wn**2], [1.0, 2.0 * zeta * wn, wn**2]), 1.0 / FS, method="zoh")
    return np.ravel(b), np.asarray(a)


def _wrap(x: float) -> float:
    return float((x + np.pi) % (2.0 * np.pi) - np.pi)


@pytest.mark.parametrize("noise_rel, k_sigma", [(0.02, 4.0), (0.5, 4.0)])
def test_frf_matches_known_system(rng, noise_rel, k_sigma):
    b, a = _resonator(46.0, 0.05)
    x = rng.standard_normal(120_000)
    y = signal.lfilter(b, a, x)
    y = y + noise_rel * np.std(y) * rng.standard_normal(y.size)
    r = frf(x, y, FS, nperseg=4096)
    for f0 in (10.0, 30.0, 46.0, 60.0):
        p = r.at(f0)
        h = signal.freqz(b, a, worN=[p.freq_hz], fs=FS)[1][0]
        # random error within k sigma, plus a 0.5 % allowance for the resolution bias
        assert abs(p.mag - abs(h)) <= k_sigma * p.mag_std + 0.005 * abs(h)
        assert abs(_wrap(p.phase_rad - np.angle(h))) <= k_sigma * p.phase_std_rad + 0.005
    assert r.n_eff == pytest.approx(0.947 * r.n_averages, rel=0.01)


def test_frf_coherence_drops_with_noise(rng):
    b, a = _resonator(46.0, 0.05)
    x = rng.standard_normal(60_000)
    y = signal.lfilter(b, a, x)
    clean = frf(x, y + 0.01 * np.std(y) * rng.standard_normal(y.size), FS, nperseg=2048)
    noisy = frf(x, y + 1.0 * np.std(y) * rng.standard_normal(y.size), FS, nperseg=2048)
    band = (clean.freq_hz > 5) & (clean.freq_hz < 60)
    assert np.median(clean.coherence[band]) > 0.99
    assert np.median(noisy.coherence[band]) < 0.9
    # std grows with noise
    assert np.median(noisy.mag_std[band] / noisy.mag[band]) > 5 * np.median(clean.mag_std[band] / clean.mag[band])
    assert "H1" in clean.summary()


def test_spectral_peaks_finds_mode_not_harmonics(rng):
    b, a = _resonator(46.0, 0.05)
    t = np.arange(0.0, 30.0, 1.0 / FS)
    f_exc = 3.0
    harm = [(1, 3e-3), (2, 1e-4), (3, 2e-4), (5, 5e-5), (7, 3e-5)]
    y = sum(A * np.sin(2 * np.pi * k * f_exc * t + k) for k, A in harm)
    y = y + 2e-6 * signal.lfilter(b, a, rng.standard_normal(t.size)) + 1e-6 * rng.standard_normal(t.size)
    peaks = spectral_peaks(y, FS, f_exc_hz=f_exc)
    assert peaks, "no peak found"
    top = peaks[0]
    assert abs(top.freq_hz - 46.0) < 1.0
    assert top.damping_ratio is not None and abs(top.damping_ratio - 0.05) < 0.02
    for p in peaks:  # no excitation harmonic reported
        k = round(p.freq_hz / f_exc)
        assert abs(p.freq_hz - k * f_exc) > 0.5 or k > 10
    # without f_exc, the strongest line (3 Hz) is taken as the excitation
    assert abs(spectral_peaks(y, FS)[0].freq_hz - 46.0) < 1.0


def test_instantaneous_frequency_linear_chirp():
    T = 40.0
    t = np.arange(0.0, T, 1.0 / FS)
    x = 3e-3 * signal.chirp(t, f0=1.0, t1=T, f1=7.0, method="linear")
    inst = instantaneous_frequency(x, FS)
    truth = 1.0 + 6.0 * t / T
    err = np.abs(inst.f_hz - truth)[inst.valid]
    assert inst.valid.mean() > 0.9
    assert np.max(err) < 0.01


def test_sweep_amplitudes_reproduce_amplitude_ramp(rng):
    T = 60.0
    t = np.arange(0.0, T, 1.0 / FS)
    ref = 3e-3 * signal.chirp(t, f0=1.0, t1=T, f1=7.0, method="linear", phi=-90)
    phase = np.unwrap(np.angle(signal.hilbert(ref)))
    amp = 2e-3 * (1.0 + 0.5 * t / T)  # ramp 2 -> 3 mm
    lag = np.deg2rad(20.0)
    z = amp * np.cos(phase - lag) + 0.05 * amp * np.cos(3 * phase) + 3e-6 * rng.standard_normal(t.size)
    res = sweep_amplitudes({"z_left": z}, rate_hz=FS, reference=ref)
    tab = res.table
    inner = (tab["t_s"] > 3) & (tab["t_s"] < T - 3)
    truth = 2e-3 * (1.0 + 0.5 * tab["t_s"][inner] / T)
    np.testing.assert_allclose(tab["z_left_amp"][inner], truth, rtol=0.02)
    np.testing.assert_allclose(tab["z_left_phase_deg"][inner], -20.0, atol=1.0)
    np.testing.assert_allclose(tab["f_exc_hz"][inner], 1.0 + 6.0 * tab["t_s"][inner] / T, atol=0.02)


def test_peak_drift_tracks_falling_mode(rng):
    T = 70.0
    t = np.arange(0.0, T, 1.0 / FS)
    fe = 1.0 + 6.0 * t / T
    ph = 2 * np.pi * np.cumsum(fe) / FS
    y = 3e-3 * np.cos(ph) + 1e-4 * np.cos(3 * ph) + 5e-5 * np.cos(7 * ph)
    e = rng.standard_normal(t.size)
    out = np.zeros_like(t)
    zi = np.zeros(2)
    for i0 in range(0, t.size, 500):  # mode 49 -> 43 Hz as the excitation goes 1 -> 7 Hz
        b, a = _resonator(49.0 - 6.0 * t[i0] / T, 0.02)
        out[i0:i0 + 500], zi = signal.lfilter(b, a, e[i0:i0 + 500], zi=zi)
    y = y + 2e-6 * out + 1e-6 * rng.standard_normal(t.size)
    inst = instantaneous_frequency(3e-3 * np.cos(ph), FS)
    d = peak_drift(y, FS, inst.f_hz, phase_rad=inst.phase_rad, valid=inst.valid, f_min_hz=20.0)
    assert len(d.table) == 6
    truth = 49.0 - (d.table["f_exc_hz"] - 1.0)
    assert np.all(np.abs(d.table["freq_hz"] - truth) < 1.0)
    assert d.slope_hz_per_hz == pytest.approx(-1.0, abs=max(0.25, 3 * d.slope_std))

"""Small signal helpers for the model tests (lock-in amplitude over whole periods)."""

import numpy as np


def amplitude(x: np.ndarray, t: np.ndarray, f_hz: float, t0: float, t1: float) -> float:
    """Amplitude of the f_hz component of x over [t0, t1), trimmed to whole periods."""
    n_per = int(np.floor((t1 - t0) * f_hz))
    t1 = t0 + n_per / f_hz
    m = (t >= t0) & (t < t1)
    ph = 2 * np.pi * f_hz * t[m]
    xm = x[m] - x[m].mean()
    return float(2 * abs(np.mean(xm * np.exp(-1j * ph))))


def dwell_amplitudes(x, t, freqs, dwell_s, settle_s):
    return np.array([amplitude(x, t, f, i * dwell_s + settle_s, (i + 1) * dwell_s) for i, f in enumerate(freqs)])

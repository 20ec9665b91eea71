"""Private: envelope modulation (beating) of a displacement at the excitation frequency."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from rigid.identify.lockin import moving_sine_fit

__all__ = ["envelope_modulation"]

FloatArray = npt.NDArray[np.float64]


def _strided_envelope(y: FloatArray, phase_rad: FloatArray, t_s: FloatArray, window: int,
                      stride: int) -> tuple[FloatArray, FloatArray]:
    """``|Y|`` of :func:`moving_sine_fit` at every ``stride``-th valid sample, and its times.

    The same moving sums and 3x3 solves as ``moving_sine_fit`` (so the same numbers), but the
    solves are done only where the envelope is sampled: ``stride`` times fewer.
    """
    y = np.asarray(y, dtype=np.float64)
    n = y.size
    h = max(int(window) // 2, 1)
    if n < 2 * h + 1:
        return np.empty(0), np.empty(0)
    yc = y - float(np.mean(y))
    c = np.cos(phase_rad)
    s = np.sin(phase_rad)
    i = np.arange(h, n - h)[::stride]

    def wsum(v: FloatArray) -> FloatArray:
        cs = np.concatenate(([0.0], np.cumsum(v)))
        return cs[i + h + 1] - cs[i - h]

    Scc, Sss, Scs, Sc, Ss = wsum(c * c), wsum(s * s), wsum(c * s), wsum(c), wsum(s)
    Syc, Sys, Sy = wsum(yc * c), wsum(yc * s), wsum(yc)
    N = float(2 * h + 1)
    A = np.empty((i.size, 3, 3))
    A[:, 0, 0], A[:, 0, 1], A[:, 0, 2] = Scc, Scs, Sc
    A[:, 1, 0], A[:, 1, 1], A[:, 1, 2] = Scs, Sss, Ss
    A[:, 2, 0], A[:, 2, 1], A[:, 2, 2] = Sc, Ss, N
    b = np.stack([Syc, Sys, Sy], axis=1)[:, :, None]
    sol = np.linalg.solve(A, b)[:, :, 0]
    return np.abs(sol[:, 0] - 1j * sol[:, 1]), np.asarray(t_s)[i]


def envelope_modulation(y: FloatArray, phase_rad: FloatArray, t_s: FloatArray, f_exc_hz: float,
                        rate_hz: float, *, periods: float = 1.0, min_beat_cycles: float = 1.5,
                        max_beat_hz: float = 10.0) -> tuple[float, float]:
    """Modulation depth and beat frequency [Hz] of ``y``'s envelope at the excitation.

    The envelope is ``|Y(t)|``, ``Y`` the complex amplitude of ``y`` against the excitation phase
    from a sliding least-squares fit over ``periods`` periods (this removes the noise, the
    harmonics and everything that is not near the excitation frequency).  A quadratic trend
    (the FRF slope across a chirp band) is removed; the beat frequency is the highest peak of
    the envelope's zero-padded spectrum in ``[min_beat_cycles / T, min(f_exc / 2, max_beat_hz)]``;
    the depth is the amplitude of a sinusoid at that frequency fitted to the envelope (with the
    trend) over the envelope's mean, corrected for the fit window's boxcar response
    ``sinc(f_b T_w)``.  For ``A (1 + m cos 2π f_b t) cos ωt`` the depth is m; for a forced
    response A plus a free mode B, ``B/A`` at ``|f_n - f_exc|``.

    Returns
    -------
    depth, beat_hz : float
        NaN when the run is too short to see ``min_beat_cycles`` of the slowest beat.
    """
    win = max(int(round(periods * rate_hz / f_exc_hz)) | 1, 3)
    stride = max(int(round(rate_hz / (40.0 * min(f_exc_hz / 2.0, max_beat_hz)))), 1)
    if np.all(np.isfinite(y)) and np.all(np.isfinite(phase_rad)):
        E, tt = _strided_envelope(y, phase_rad, t_s, win, stride)
    else:
        Y, _ = moving_sine_fit(y, phase_rad, win)
        ok = np.isfinite(Y)
        E = np.abs(Y[ok])[::stride]
        tt = t_s[ok][::stride]
    if E.size < 16:
        return float("nan"), float("nan")
    T = float(tt[-1] - tt[0])
    f_lo = min_beat_cycles / T if T > 0 else np.inf
    f_hi = min(0.5 * f_exc_hz, max_beat_hz)
    if not f_lo < f_hi:
        return float("nan"), float("nan")
    tau = (tt - 0.5 * (tt[0] + tt[-1])) / max(T, 1e-12)
    P = np.stack([np.ones_like(tau), tau, tau**2], axis=1)
    coef, *_ = np.linalg.lstsq(P, E, rcond=None)
    r = E - P @ coef
    mean_E = float(np.mean(E))
    if not mean_E > 0:
        return float("nan"), float("nan")
    dt = float(np.median(np.diff(tt)))
    nfft = 16 * int(2 ** np.ceil(np.log2(r.size)))
    spec = np.abs(np.fft.rfft(r * np.hanning(r.size), nfft))
    fr = np.fft.rfftfreq(nfft, dt)
    sel = np.flatnonzero((fr >= f_lo) & (fr <= f_hi))
    if sel.size < 3:
        return float("nan"), float("nan")
    i = int(sel[np.argmax(spec[sel])])
    fb = float(fr[i])
    if 0 < i < spec.size - 1:
        a, b, c = spec[i - 1], spec[i], spec[i + 1]
        den = a - 2.0 * b + c
        if den < 0:
            fb += float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)) * (fr[1] - fr[0])
    fb = float(np.clip(fb, f_lo, f_hi))
    X = np.concatenate([P, np.stack([np.cos(2 * np.pi * fb * tt), np.sin(2 * np.pi * fb * tt)], axis=1)], axis=1)
    c2, *_ = np.linalg.lstsq(X, E, rcond=None)
    amp = float(np.hypot(c2[3], c2[4]))
    x = fb * win / rate_hz
    corr = float(np.sinc(x)) if x < 0.9 else 1.0
    return amp / mean_E / max(corr, 0.1), fb

"""Forced lines: what in a pressure spectrum is the excitation's doing, not a resonance.

A stepped-sine or fixed-frequency log holds each excitation frequency long enough for the
response to become periodic: Coulomb friction, valve and orifice nonlinearities then put
sharp lines at every harmonic k f_i of each step frequency f_i.  With steps on a 0.5 Hz grid
those lines fill the spectrum every 0.5 Hz, and the strongest of them near the oil column's
resonance (7 x 6.5 Hz, 9 x 5 Hz) is easily taken for it.  This module finds the steps
(plateaus of the command's instantaneous frequency), removes every harmonic of each step
frequency in the time domain (least squares on cos/sin of k times the command's analytic
phase, one step at a time) and returns what is left: noise and, if anything excites it
broadband, the resonance itself.  A peak of that residual is a resonance; no peak means the
log cannot show one (the integrated mode is then not determined from the spectrum).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import scipy.fft as sp_fft

if TYPE_CHECKING:  # pragma: no cover
    from rigid.identify.spectra import InstantaneousFrequency

__all__ = ["Step", "excitation_steps", "harmonic_free", "is_harmonic", "forced_line", "excitation_period",
           "MIN_STEP_S", "STEP_RTOL", "N_SEGMENTS", "MIN_PERIODS"]

FloatArray = npt.NDArray[np.float64]

#: a plateau of the excitation frequency counts as a step when it lasts at least this long [s]
MIN_STEP_S = 1.0
#: ... and its frequency stays within this relative tolerance
STEP_RTOL = 0.01
#: the log is a stepped (or fixed-frequency) excitation when steps cover this share of it
MIN_STEP_COVER = 0.6
#: a continuous sweep is cut into this many time segments to see whether a line moves with it
N_SEGMENTS = 4
#: a line "moves" when its frequency spreads by more than this share over the segments
MOVE_RTOL = 0.04
#: ... "with the excitation" when its ratio to the segment's excitation frequency stays within this
RATIO_RTOL = 0.03
#: a command counts as periodic (a multisine, a repeated pattern) when it correlates this well
#: with itself one period later ...
PERIOD_CORRELATION = 0.95
#: ... and the log holds at least this many periods
MIN_PERIODS = 3
#: start and end of each step left out of the harmonic fit (transients of the step change) [s]
STEP_TRIM_S = 0.25


@dataclass(frozen=True, slots=True, kw_only=True)
class Step:
    """One held excitation frequency: samples [start, stop) at ``freq_hz``."""

    start: int
    stop: int
    freq_hz: float


def _runs(f: FloatArray, block: int) -> list[tuple[int, int, float]]:
    """Consecutive blocks whose median frequency stays within STEP_RTOL of the run's first."""
    n = f.size
    starts = list(range(0, n, block))
    nb = n // block
    med = np.median(f[: nb * block].reshape(nb, block), axis=1).tolist() if nb else []
    if n > nb * block:
        med.append(float(np.median(f[nb * block:])))
    runs: list[tuple[int, int, float]] = []
    a0, f0 = starts[0], med[0]
    for a, m in zip(starts[1:], med[1:]):
        if not (f0 > 0 and abs(m - f0) <= STEP_RTOL * f0):
            runs.append((a0, a, f0))
            a0, f0 = a, m
    runs.append((a0, n, f0))
    return runs


def excitation_steps(x: FloatArray, rate_hz: float, *, inst: "InstantaneousFrequency | None" = None
                     ) -> tuple[list[Step], FloatArray | None]:
    """The steps of a stepped-sine (or fixed-frequency) command, and its analytic phase.

    The steps are plateaus of the instantaneous frequency.  Returns ``([], None)`` when the command is not held at discrete frequencies (a chirp, a
    multisine, noise, pulses): steps must cover :data:`MIN_STEP_COVER` of the log and
    neighbouring steps must differ by more than twice :data:`STEP_RTOL`.  ``inst``: the
    :func:`~rigid.identify.spectra.instantaneous_frequency` of ``x`` when the caller has it already.
    """
    from rigid.exceptions import RigidError
    from rigid.identify.spectra import instantaneous_frequency

    if x.size < 4 * rate_hz or not np.ptp(x) > 0:
        return [], None
    if inst is None:
        try:
            inst = instantaneous_frequency(x, rate_hz)
        except RigidError:
            return [], None
    f = np.where(inst.valid, inst.f_hz, np.nan)
    f = np.where(np.isfinite(f), f, 0.0)
    runs = [r for r in _runs(f, max(int(0.1 * rate_hz), 1)) if r[2] > 0 and r[1] - r[0] >= MIN_STEP_S * rate_hz]
    if not runs or sum(b - a for a, b, _ in runs) < MIN_STEP_COVER * x.size:
        return [], None
    steps = [Step(start=a, stop=b, freq_hz=float(np.median(f[a:b]))) for a, b, _ in runs]
    for s, t in zip(steps[:-1], steps[1:]):
        if abs(t.freq_hz - s.freq_hz) <= 2 * STEP_RTOL * s.freq_hz:
            return [], None  # a slow continuous sweep, not steps
    return steps, inst.phase_rad


def _step_phase(x: FloatArray, rate_hz: float, f0_hz: float) -> FloatArray:
    """The phase 2 pi f t + phi0 of the sine in ``x`` (one held frequency near ``f0_hz``):
    frequency by a grid scan and a bounded 1-D search of the sine fit's residual, phase from the fit."""
    from scipy.optimize import minimize_scalar

    t = np.arange(x.size) / rate_hz
    xx = x - np.mean(x)
    xx = xx / max(float(np.std(xx)), np.finfo(float).tiny)

    def fit(f: float) -> tuple[float, FloatArray]:
        X = np.column_stack([np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t), np.ones_like(t)])
        c = np.linalg.lstsq(X, xx, rcond=None)[0]
        return float(np.sum((xx - X @ c) ** 2)), c

    grid = f0_hz * (1 + np.linspace(-2 * STEP_RTOL, 2 * STEP_RTOL, 81))
    best = int(np.argmin([fit(g)[0] for g in grid]))
    lo, hi = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
    res = minimize_scalar(lambda f: fit(f)[0], bounds=(lo, hi), method="bounded", options={"xatol": 1e-10 * f0_hz})
    f = float(res.x)
    c = fit(f)[1]
    return 2 * np.pi * f * t - np.arctan2(c[1], c[0])


def harmonic_free(y: FloatArray, reference: FloatArray, steps: list[Step], rate_hz: float, f_max_hz: float
                  ) -> FloatArray:
    """``y`` without every harmonic (up to ``f_max_hz``) of each step, the steps back to back.

    Within a step the excitation is one frequency, so its harmonics are exactly
    ``Re(Y_k e^{i k phi})`` with phi the step's linear phase (from a sine fit of ``reference``,
    the command, over the step): they are fitted by least squares
    (constant, cos and sin of ``k phi`` for k = 1..f_max/f) and subtracted.  The step's first and last
    :data:`STEP_TRIM_S` are left out.
    """
    trim = int(round(STEP_TRIM_S * rate_hz))
    parts = []
    for s in steps:
        a, b = s.start + trim, s.stop - trim
        if b - a < int(0.5 * rate_hz):
            continue
        ph = _step_phase(reference[a:b], rate_hz, s.freq_hz)
        seg = y[a:b] - np.mean(y[a:b])
        k_max = max(int(f_max_hz / s.freq_hz), 1)
        cols = [np.ones_like(ph)]
        for k in range(1, k_max + 1):
            cols += [np.cos(k * ph), np.sin(k * ph)]
        X = np.column_stack(cols)
        coef = np.linalg.lstsq(X, seg, rcond=None)[0]
        parts.append(seg - X @ coef)
    return np.concatenate(parts) if parts else np.zeros(0)


def is_harmonic(freq_hz: float, step_freqs_hz: list[float], tol_hz: float, *, intermod: bool = True) -> bool:
    """Whether ``freq_hz`` is within ``tol_hz`` of a harmonic k f_i of a step frequency, or of
    a second-order intermodulation product k f_i +- l f_j of two of them."""
    fs = np.asarray(step_freqs_hz, dtype=float)
    fs = fs[fs > 0]
    if fs.size == 0:
        return False
    k = np.round(freq_hz / fs)
    if np.any((k >= 1) & (np.abs(freq_hz - k * fs) <= tol_hz)):
        return True
    if not intermod or fs.size < 2:
        return False
    for i, fi in enumerate(fs):
        for fj in fs[i + 1:]:
            for kk in range(1, int(freq_hz / fi) + 2):
                rest = abs(freq_hz - kk * fi)
                ll = round(rest / fj)
                if ll >= 1 and abs(rest - ll * fj) <= tol_hz:
                    return True
    return False


def _segment_lines(y: FloatArray, f_inst: FloatArray, rate_hz: float, freq_hz: float
                   ) -> list[tuple[float, float, float]]:
    """Per time segment: (median excitation frequency, the strongest peak within +-25 % of
    ``freq_hz``, its std); segments without one are left out."""
    from rigid.identify._spectra_peaks import spectral_peaks

    out = []
    n = y.size // N_SEGMENTS
    for i in range(N_SEGMENTS):
        seg, fe = y[i * n:(i + 1) * n], f_inst[i * n:(i + 1) * n]
        fe = fe[np.isfinite(fe) & (fe > 0)]
        if fe.size < n // 2 or seg.size < 4 * rate_hz:
            continue
        f_e = float(np.median(fe))
        pk = spectral_peaks(seg, rate_hz, f_exc_hz=(float(fe.min()), float(fe.max())), n_harmonics=1,
                            f_min_hz=0.75 * freq_hz, f_max_hz=1.25 * freq_hz,
                            nperseg=int(min(seg.size // 2, 4 * rate_hz)), max_peaks=1)
        if pk:
            out.append((f_e, pk[0].freq_hz, pk[0].freq_std_hz))
    return out


def forced_line(y: FloatArray, f_inst: FloatArray | None, rate_hz: float, freq_hz: float,
                damping_ratio: float | None) -> str | None:
    """Why a spectral line of a continuous sweep at ``freq_hz`` is a forced line, or None.

    The log is cut into :data:`N_SEGMENTS` time segments and the line is looked for in each:

    - it **moves with the excitation** when its frequency spreads by more than
      :data:`MOVE_RTOL` while its ratio to the segment's excitation frequency stays within
      :data:`RATIO_RTOL` and it is a harmonic (:func:`is_harmonic`) of it in every segment (a
      harmonic k f(t) of a slow sweep);
    - it **stays put while the excitation moves** and is narrower than a resonance (its width
      unresolved: ``damping_ratio`` None) - a tone of a pump, a motor or the mains.  A
      resonance stays put too, but it has a width.

    ``f_inst``: the excitation's instantaneous frequency per sample [Hz] (None: no check).
    """
    if f_inst is None or y.size != f_inst.size:
        return None
    lines = _segment_lines(y, f_inst, rate_hz, freq_hz)
    if len(lines) < 3:
        return None
    fe = np.array([a for a, _, _ in lines])
    fp = np.array([b for _, b, _ in lines])
    spread = float(np.ptp(fp) / np.mean(fp))
    moving_exc = float(np.ptp(fe) / np.mean(fe)) > MOVE_RTOL
    ratio = fp / fe
    if spread > MOVE_RTOL and float(np.ptp(ratio) / np.mean(ratio)) <= RATIO_RTOL and all(
            is_harmonic(b, [a], max(3.0 * s, RATIO_RTOL * b), intermod=False) for a, b, s in lines):
        k = int(round(float(np.mean(ratio))))
        return (f"the line near {freq_hz:.2f} Hz moves with the excitation ({fp.min():.2f}-{fp.max():.2f} Hz, "
                f"{k} times the excitation frequency): a harmonic, not a resonance")
    if moving_exc and spread <= MOVE_RTOL and damping_ratio is None:
        return (f"the line at {freq_hz:.2f} Hz stays put while the excitation moves and is narrower than a resonance "
                "(no resolved width): a tone of a pump, motor or the mains, not a resonance")
    return None


def excitation_period(x: FloatArray, rate_hz: float) -> float | None:
    """The period [s] of a periodic command (a multisine repeated over the log), or None.

    The lag of the highest normalised autocorrelation between 1 s and 1 / :data:`MIN_PERIODS`
    of the log; the command is periodic when that correlation reaches
    :data:`PERIOD_CORRELATION` (amplitude ramps at both ends keep it below 1: 0.979 for three
    periods of a multisine with 1-s ramps).  A chirp, noise or irregular pulses are not
    periodic; a held sine is (its steps are handled first).
    """
    n = x.size
    lo, hi = int(rate_hz), n // MIN_PERIODS
    if hi <= lo or not np.ptp(x) > 0:
        return None
    xx = x - np.mean(x)
    lags = np.arange(lo, hi + 1)
    c = np.square(xx)
    np.cumsum(c, out=c)  # c[i]: energy of xx[:i + 1]
    e_tail = c[-1] - c[lags - 1]  # energy of xx[L:]
    e_head = c[n - 1 - lags]  # energy of xx[:n - L]
    del c
    # lags up to hi only: a transform of n + hi points (not the next power of two above 2n) keeps
    # them free of the circular wrap; the power spectrum as real squares.  numpy's FFT, not
    # scipy.fft's: scipy's pocketfft keeps a plan for every length it has transformed (on a 1-h
    # 2 kHz log about 220 MiB for the rest of the analysis)
    nfft = sp_fft.next_fast_len(n + hi, real=True)
    X = np.fft.rfft(xx, nfft)
    del xx
    power = np.square(X.real)
    power += np.square(X.imag)
    X.real = power
    X.imag = 0.0
    del power
    ac = np.fft.irfft(X, nfft)[:hi + 1].copy()  # not a view that keeps the whole transform alive
    del X
    r = ac[lags] / np.maximum(np.sqrt(e_tail * e_head), np.finfo(float).tiny)
    k = int(np.argmax(r))
    return float(lags[k] / rate_hz) if r[k] >= PERIOD_CORRELATION else None

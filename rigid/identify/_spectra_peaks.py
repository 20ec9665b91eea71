"""Spectral peaks that are not excitation harmonics, and their drift along a sweep.

Re-exported by :mod:`rigid.identify.spectra`.  The paper's section 4.4 (Fig. 15) shows extra
peaks at 49 → 43 Hz while the excitation goes 1 → 7 Hz: the integrated (oil column) mode.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy import signal as sp_signal

from rigid.exceptions import ParameterError

__all__ = ["Peak", "spectral_peaks", "noise_prominence_db", "PeakDrift", "peak_drift"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class Peak:
    """One spectral peak.

    Attributes
    ----------
    freq_hz : float
        Peak frequency [Hz] (parabolic interpolation of the log-PSD around the maximum bin).
    freq_std_hz : float
        Uncertainty [Hz]: ``sqrt(Δf²/12 + (w/2)²/n_eff)`` with Δf the bin width, w the half-power
        width and n_eff the equivalent number of averages (a heuristic: the peak of an averaged
        PSD wanders by about a half-width over sqrt(n_eff); the bin width bounds it below).
    psd : float
        PSD at the peak [unit²/Hz].
    prominence_db : float
        Prominence of the peak above the surrounding floor [dB] (harmonics masked out).
    width_hz : float
        Full width where the (smoothed) PSD falls to half way between the peak and the median
        floor of the search range [Hz] (≈ half-power bandwidth of a resonance).
    damping_ratio : float or None
        ``width_hz / (2 freq_hz)`` when the width spans at least 3 bins, else None (unresolved).
    """

    freq_hz: float
    freq_std_hz: float
    psd: float
    prominence_db: float
    width_hz: float
    damping_ratio: float | None


def _exc_range(f_exc_hz: float | tuple[float, float]) -> tuple[float, float]:
    """The excitation band ``(lo, hi)`` [Hz] of one frequency or of a band."""
    if isinstance(f_exc_hz, (int, float, np.number)):
        return float(f_exc_hz), float(f_exc_hz)
    return float(f_exc_hz[0]), float(f_exc_hz[1])


def _excluded(f: FloatArray, f_exc_hz: float | tuple[float, float], n_harmonics: int, tol_hz: float
              ) -> npt.NDArray[np.bool_]:
    lo, hi = _exc_range(f_exc_hz)
    mask = np.zeros(f.size, dtype=bool)
    for k in range(1, n_harmonics + 1):
        mask |= (f >= k * lo - tol_hz) & (f <= k * hi + tol_hz)
    return mask


#: samples (all rows together) transformed in one call by :func:`welch_rows`: a long log never
#: holds all its segments and their spectra at once
WELCH_BLOCK = 1 << 20
#: segments per row of a call of :func:`welch_rows` (a long signal is cut into rows of this many
#: whole segments: recent scipy (its welch built on ShortTimeFFT) transforms a call's segments
#: one at a time in a Python loop, each of them over all the rows at once)
WELCH_GROUP = 32


def welch_rows(x: FloatArray | Sequence[FloatArray], rate_hz: float, nperseg: int, noverlap: int | None = None, *,
               window: str = "hann", detrend: str = "constant", against: FloatArray | Sequence[FloatArray] | None = None,
               block: int = WELCH_BLOCK) -> tuple[FloatArray, npt.NDArray[np.float64] | npt.NDArray[np.complex128]]:
    """``scipy.signal.welch(x, rate_hz, window, nperseg, noverlap, detrend=detrend)`` of a 1-D signal or of
    every row of ``x`` (a 2-D array or a sequence of equally long 1-D signals), or with ``against`` the
    cross-spectral density ``scipy.signal.csd(x, against, ...)`` row by row.

    The same segments and their mean (equal to rounding) as one call over each whole signal: each
    signal is cut into rows of :data:`WELCH_GROUP` whole segments (strided views, the segments they
    share overlapping), and scipy transforms these rows of all the signals in one call (``axis=-1``)
    per block of about ``block`` samples, the block means accumulated weighted by their segment
    counts.  Returns the frequencies [Hz] and the densities, ``(rows, bins)`` (``(bins,)`` for a 1-D
    ``x``).
    """
    one = isinstance(x, np.ndarray) and x.ndim == 1
    rows = _as_rows(x)
    other = None if against is None else _as_rows(against)
    n = int(rows[0].shape[-1])
    nperseg = int(nperseg)
    noverlap = nperseg // 2 if noverlap is None else int(noverlap)
    step = nperseg - noverlap
    n_seg = 1 + (n - nperseg) // step
    K = WELCH_GROUP
    G = n_seg // K if n_seg > K else 0  # rows of K segments; the rest in one more call
    glen = (K - 1) * step + nperseg
    per_call = max(1, block // (len(rows) * glen))

    def stack(parts: list[FloatArray]) -> FloatArray:
        """``(signals, rows, samples)``: a view for one signal, a copy of this call's rows for several."""
        return parts[0][None] if len(parts) == 1 else np.stack(parts)

    def add(total: FloatArray | None, parts: list[FloatArray], others: list[FloatArray] | None, kseg: int
            ) -> tuple[FloatArray, FloatArray]:
        kw = dict(fs=rate_hz, window=window, nperseg=nperseg, noverlap=noverlap, detrend=detrend, axis=-1)
        if others is None:
            f, p = sp_signal.welch(stack(parts), **kw)
        else:
            f, p = sp_signal.csd(stack(parts), stack(others), **kw)
        part = kseg * p.sum(axis=1)  # each row of the call is the mean of kseg segments
        return f, (part if total is None else total + part)

    def groups(r: FloatArray, g0: int, g1: int) -> FloatArray:
        """Rows ``g0:g1`` of K segments of ``r`` (a strided view)."""
        return np.lib.stride_tricks.sliding_window_view(r[g0 * K * step:(g1 - 1) * K * step + glen], glen)[::K * step]

    f: FloatArray | None = None
    total = None
    for g0 in range(0, G, per_call):
        g1 = min(G, g0 + per_call)
        f, total = add(total, [groups(r, g0, g1) for r in rows],
                       None if other is None else [groups(r, g0, g1) for r in other], K)
    rest = n_seg - G * K
    if rest:
        a = G * K * step
        b = a + (rest - 1) * step + nperseg if G else n
        f, total = add(total, [r[None, a:b] for r in rows], None if other is None else [r[None, a:b] for r in other],
                       rest)
    assert f is not None and total is not None
    out = total / n_seg
    return np.asarray(f, dtype=np.float64), (out[0] if one else out)


def _as_rows(x: FloatArray | Sequence[FloatArray]) -> list[FloatArray]:
    """The signals of ``x`` (a 1-D signal, the rows of a 2-D array, or a sequence of 1-D signals)."""
    if isinstance(x, np.ndarray) and x.ndim == 1:
        return [x]
    return [np.asarray(r, dtype=np.float64) for r in x]


def spectral_peaks(y: npt.ArrayLike, rate_hz: float, *, f_exc_hz: float | tuple[float, float] | None = None,
                   n_harmonics: int = 10, harmonic_tol_hz: float | None = None,
                   f_min_hz: float | None = None, f_max_hz: float | None = None,
                   nperseg: int | None = None, min_prominence_db: float = 6.0,
                   max_peaks: int = 5, smooth_bins: int = 5, flatten_hz: Sequence[float] = ()) -> list[Peak]:
    """Spectral peaks of ``y`` that are not harmonics of the excitation.

    Parameters
    ----------
    y : array_like, shape (n,)
        Signal (displacement [m] or pressure [Pa]).
    rate_hz : float
        Sample rate [Hz].
    f_exc_hz : float or (float, float), optional
        Excitation frequency [Hz], or its range within the segment (a band of a sweep).  Bins
        within ``harmonic_tol_hz`` of ``k f_exc`` (k = 1..n_harmonics; of ``[k lo, k hi]`` for a
        range) are masked (interpolated over in dB) before peak finding.  None: the strongest
        PSD line is taken as the excitation.
    n_harmonics : int
        Harmonics to mask.
    harmonic_tol_hz : float, optional
        Half-width of each mask [Hz]; default 3 bins.
    f_min_hz, f_max_hz : float, optional
        Search range [Hz]; default from 1.5 × the (highest) excitation frequency to 0.45 × rate.
    nperseg : int, optional
        Welch segment length; default ``min(n // 2, 4 s)``.
    min_prominence_db : float
        Minimum prominence [dB].
    max_peaks : int
        At most this many peaks, most prominent first.
    smooth_bins : int
        Moving-average length applied to the PSD before peak finding [bins].
    flatten_hz : sequence of float
        Frequencies of local maxima that are known not to be resonances (the top end of a
        sweep's harmonic band, where the sweep stops and the spectrum steps down): each is cut
        down to its lower foot (the lowest level within 10 % of its frequency) before peak
        finding, so that it is not found and does not lower the prominence of a resonance beside
        it (a peak's prominence is measured against the higher peak next to it).

    Returns
    -------
    list of Peak
        Most prominent first (may be empty).
    """
    yy = np.asarray(y, dtype=np.float64)
    if yy.ndim != 1 or yy.size < 64:
        raise ParameterError("y", f"shape {yy.shape}", "a 1-D signal of at least 64 samples", "spectral_peaks")
    n = yy.size
    if nperseg is None:
        nperseg = int(min(n // 2, round(4.0 * rate_hz)))
    nperseg = int(min(max(nperseg, 32), n))
    noverlap = nperseg // 2
    f, P = welch_rows(yy, rate_hz, nperseg, noverlap)
    df = float(f[1] - f[0])
    n_seg = 1 + (n - nperseg) // (nperseg - noverlap)
    n_eff = 0.95 * n_seg  # Hann, 50 % overlap (see rigid.identify.spectra.frf)
    if f_exc_hz is None:
        lo_bin = max(int(np.ceil(0.5 / df)), 1)
        f_exc_hz = float(f[lo_bin + int(np.argmax(P[lo_bin:]))])
    tol = 3.0 * df if harmonic_tol_hz is None else float(harmonic_tol_hz)
    f_top = _exc_range(f_exc_hz)[1]
    f_lo = 1.5 * f_top if f_min_hz is None else float(f_min_hz)
    f_hi = 0.45 * rate_hz if f_max_hz is None else float(f_max_hz)
    mask = _excluded(f, f_exc_hz, n_harmonics, tol)
    mask[0] = True
    keep = ~mask
    if keep.sum() < 3:
        return []
    # harmonics are interpolated over (in dB), then the PSD is smoothed over `smooth_bins` bins
    # so that the chi-square scatter of a few averages does not make peaks of its own
    tiny = np.finfo(float).tiny
    L = 10.0 * np.log10(np.maximum(P, tiny))
    L[mask] = np.interp(f[mask], f[keep], L[keep])
    Plin = 10.0 ** (L / 10.0)
    if smooth_bins > 1:
        Plin = np.convolve(Plin, np.ones(smooth_bins) / smooth_bins, mode="same")
    L = 10.0 * np.log10(np.maximum(Plin, tiny))
    if len(flatten_hz):
        L = _flattened(L, f, flatten_hz)
        Plin = 10.0 ** (L / 10.0)
    idx, props = sp_signal.find_peaks(L, prominence=min_prominence_db)
    inside = (f[idx] >= f_lo) & (f[idx] <= f_hi) & ~mask[idx]
    idx = idx[inside]
    prom = props["prominences"][inside]
    if idx.size == 0:
        return []
    rng_sel = (f >= f_lo) & (f <= f_hi) & keep
    floor = float(np.median(Plin[rng_sel])) if rng_sel.any() else 0.0
    peaks: list[Peak] = []
    for i, p in zip(idx, prom):
        fi = float(f[i])
        if 0 < i < f.size - 1:
            a, b, c = L[i - 1], L[i], L[i + 1]
            den = a - 2.0 * b + c
            if den < 0:
                fi += float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)) * df
        w = _half_power_width(f, Plin, int(i), floor)
        std = float(np.sqrt(df**2 / 12.0 + (0.5 * w) ** 2 / max(n_eff, 1.0)))
        zeta = float(w / (2.0 * fi)) if w >= 3.0 * df and fi > 0 else None
        peaks.append(Peak(freq_hz=fi, freq_std_hz=std, psd=float(Plin[i]), prominence_db=float(p),
                          width_hz=float(w), damping_ratio=zeta))
    peaks.sort(key=lambda pk: -pk.prominence_db)
    return peaks[:max_peaks]


#: draws of white noise behind :func:`noise_prominence_db`
NOISE_DRAWS = 40
#: the most Welch segments :func:`noise_prominence_db` simulates (a longer log's scatter is
#: smaller still: its threshold is taken from this many, which errs on the high side)
NOISE_MAX_SEGMENTS = 32


def noise_prominence_db(n: int, rate_hz: float, *, quantile: float = 0.95, nperseg: int | None = None,
                        **kw: Any) -> float:
    """The prominence [dB] the most prominent peak of a noise spectrum stays below with
    probability ``quantile``, for a signal of ``n`` samples searched by :func:`spectral_peaks`
    with the same arguments (``kw``: ``f_exc_hz``, ``n_harmonics``, ``f_min_hz``, ``f_max_hz``,
    ``smooth_bins``, ``flatten_hz``).

    An averaged spectrum scatters about its mean (a chi-square of about 2 n_eff x smooth_bins
    degrees of freedom per bin), and over a search range of hundreds of bins its largest local
    maximum stands several dB out of its surroundings with no resonance at all: 7-11 dB (median
    of the largest) on 5-10 s logs at 250 Hz-1.5 kHz, 3-4 Welch segments.  A peak that stands
    out less than this is not told from the scatter.  Measured on seeded white noise (the same
    draws on every call: the result is a function of the arguments), through the same spectral
    path; the level of a noise floor does not change a prominence (a ratio), its colour little
    (the prominence is local).  At most :data:`NOISE_MAX_SEGMENTS` segments are simulated.
    """
    n = int(n)
    nps = int(min(n // 2, round(4.0 * rate_hz))) if nperseg is None else int(nperseg)
    nps = int(min(max(nps, 32), n))
    step = nps - nps // 2
    n = min(n, (NOISE_MAX_SEGMENTS - 1) * step + nps)
    if n < 64:
        return 0.0
    rng = np.random.default_rng(20240601)
    top = []
    for _ in range(NOISE_DRAWS):
        pk = spectral_peaks(rng.standard_normal(n), rate_hz, nperseg=nps, min_prominence_db=0.0, max_peaks=1,
                            **kw)
        top.append(pk[0].prominence_db if pk else 0.0)
    return float(np.quantile(top, quantile))


@dataclass(frozen=True, slots=True, kw_only=True)
class PeakDrift:
    """The most prominent non-harmonic peak per excitation band of a sweep.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per band with a peak: ``f_exc_lo_hz``, ``f_exc_hi_hz``, ``f_exc_hz`` (mean in the
        band) [Hz], ``freq_hz``, ``freq_std_hz``, ``width_hz`` [Hz], ``prominence_db`` [dB].
    slope_hz_per_hz : float or None
        Slope of the peak frequency against the excitation frequency (weighted least squares),
        None with fewer than 3 bands.
    slope_std : float or None
        Its standard error.
    notes : tuple of str
    """

    table: pd.DataFrame
    slope_hz_per_hz: float | None
    slope_std: float | None
    notes: tuple[str, ...] = field(default=())


def peak_drift(y: npt.ArrayLike, rate_hz: float, f_exc_hz: npt.ArrayLike, *, band_width_hz: float = 1.0,
               phase_rad: npt.ArrayLike | None = None, valid: npt.ArrayLike | None = None, f_min_hz: float | None = None,
               f_max_hz: float | None = None, n_harmonics: int = 10,
               min_prominence_db: float = 6.0, nperseg_s: float = 4.0) -> PeakDrift:
    """Track the strongest non-harmonic peak band by band along a sweep.

    Parameters
    ----------
    y : array_like, shape (n,)
        Signal.
    rate_hz : float
        Sample rate [Hz].
    f_exc_hz : array_like, shape (n,)
        Instantaneous excitation frequency per sample [Hz] (see
        :func:`rigid.identify.spectra.instantaneous_frequency`).
    band_width_hz : float
        Width of the excitation bands [Hz].
    phase_rad : array_like, shape (n,), optional
        The excitation's analytic phase [rad].  When given, harmonics 1..n_harmonics are removed
        in the time domain (sliding least-squares fit of ``Re(Y_k e^{ikφ})`` over two local
        periods, i.e. order tracking) before the PSD, instead of masking the bands
        ``[k f_lo, k f_hi]``, which at high k would hide a mode lying among them (the 7th
        harmonic of a 6–7 Hz band covers 42–49 Hz).
    valid : array_like of bool, optional
        Samples to use.
    f_min_hz, f_max_hz : float, optional
        Peak search range [Hz] (see :func:`spectral_peaks`).
    n_harmonics, min_prominence_db : see :func:`spectral_peaks`.
    nperseg_s : float
        Welch segment length [s] (capped at half the band's samples).

    Returns
    -------
    PeakDrift
    """
    yy = np.asarray(y, dtype=np.float64)
    fe = np.asarray(f_exc_hz, dtype=np.float64)
    ok = np.ones(yy.size, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    ok = ok & np.isfinite(fe)
    ph = None if phase_rad is None else np.asarray(phase_rad, dtype=np.float64)
    if not ok.any():
        return PeakDrift(table=pd.DataFrame(), slope_hz_per_hz=None, slope_std=None,
                         notes=("no valid excitation frequency",))
    edges = np.arange(np.floor(fe[ok].min() / band_width_hz) * band_width_hz,
                      fe[ok].max() + band_width_hz, band_width_hz)
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = ok & (fe >= lo) & (fe < hi)
        run = _longest_run(sel)
        if run is None or run[1] - run[0] < 4 * 64:
            continue
        seg = yy[run[0]:run[1]]
        n_mask = n_harmonics
        if ph is not None:
            seg = _remove_harmonics(seg, ph[run[0]:run[1]], int(round(2.0 * rate_hz / lo if lo > 0 else 2.0 * rate_hz / hi)), n_harmonics)
            n_mask = 1
        nps = int(min(round(nperseg_s * rate_hz), seg.size // 2))
        if nps < 64:
            continue
        pk = spectral_peaks(seg, rate_hz, f_exc_hz=(float(lo), float(hi)), n_harmonics=n_mask,
                            f_min_hz=f_min_hz, f_max_hz=f_max_hz, nperseg=nps,
                            min_prominence_db=min_prominence_db, max_peaks=1)
        if pk:
            rows.append({"f_exc_lo_hz": float(lo), "f_exc_hi_hz": float(hi),
                         "f_exc_hz": float(np.mean(fe[run[0]:run[1]])), "freq_hz": pk[0].freq_hz,
                         "freq_std_hz": pk[0].freq_std_hz, "width_hz": pk[0].width_hz,
                         "prominence_db": pk[0].prominence_db})
    table = pd.DataFrame(rows, columns=["f_exc_lo_hz", "f_exc_hi_hz", "f_exc_hz", "freq_hz",
                                        "freq_std_hz", "width_hz", "prominence_db"])
    if len(table) < 3:
        return PeakDrift(table=table, slope_hz_per_hz=None, slope_std=None,
                         notes=("fewer than 3 bands with a peak: no drift estimate",))
    x = table["f_exc_hz"].to_numpy()
    yv = table["freq_hz"].to_numpy()
    w = 1.0 / np.maximum(table["freq_std_hz"].to_numpy(), 1e-9) ** 2
    X = np.stack([np.ones_like(x), x], axis=1)
    cov = np.linalg.inv(X.T @ (w[:, None] * X))
    beta = cov @ X.T @ (w * yv)
    resid = yv - X @ beta
    s2 = float(np.sum(w * resid**2) / max(len(x) - 2, 1))
    return PeakDrift(table=table, slope_hz_per_hz=float(beta[1]),
                     slope_std=float(np.sqrt(cov[1, 1] * max(s2, 1.0))), notes=())


def _flattened(L: FloatArray, f: FloatArray, at_hz: Sequence[float], rwin: float = 0.1) -> FloatArray:
    """``L`` (a dB spectrum) with the local maximum nearest each of ``at_hz`` (within 3 bins)
    cut down to its lower foot: the lowest level within ``rwin`` of its frequency on either
    side; the run around it above that level is set to it (a step down leaves no maximum)."""
    out = L.copy()
    df = float(f[1] - f[0])
    for fa in at_hz:
        maxima, _ = sp_signal.find_peaks(out)
        if maxima.size == 0:
            break
        i = int(maxima[np.argmin(np.abs(f[maxima] - fa))])
        if abs(float(f[i]) - fa) > 3.0 * df:
            continue
        w = max(int(round(rwin * float(f[i]) / df)), 3)
        level = float(np.min(out[max(i - w, 0):i + w + 1]))
        j = i
        while j > 0 and out[j - 1] > level:
            j -= 1
        k = i
        while k < out.size - 1 and out[k + 1] > level:
            k += 1
        out[j:k + 1] = level
    return out


def _half_power_width(f: FloatArray, P: FloatArray, i: int, floor: float) -> float:
    """Full width [Hz] where ``P`` falls below ``floor + (P[i] - floor)/2`` on both sides of ``i``."""
    level = floor + 0.5 * (P[i] - floor)
    j = i
    while j > 0 and P[j] > level:
        j -= 1
    k = i
    while k < P.size - 1 and P[k] > level:
        k += 1

    def cross(a: int, b: int) -> float:  # linear interpolation of the level crossing
        if P[a] == P[b]:
            return float(f[a])
        return float(f[a] + (level - P[a]) * (f[b] - f[a]) / (P[b] - P[a]))

    left = cross(j, j + 1) if j < i else float(f[i])
    right = cross(k - 1, k) if k > i else float(f[i])
    return max(right - left, float(f[1] - f[0]))


def _remove_harmonics(y: FloatArray, phase_rad: FloatArray, window: int, n_harmonics: int) -> FloatArray:
    """``y`` minus its sliding-fit harmonics 1..K of ``phase_rad`` (edges of half a window trimmed)."""
    from rigid.identify.lockin import moving_sine_fit

    r = y - np.mean(y)
    for k in range(1, n_harmonics + 1):
        Y, _ = moving_sine_fit(r, k * phase_rad, window)
        fit = np.real(Y * np.exp(1j * k * phase_rad))
        r = r - np.where(np.isfinite(fit), fit, 0.0)
    h = window // 2
    return r[h:r.size - h] if r.size > 2 * h + 64 else r


def _longest_run(sel: npt.NDArray[np.bool_]) -> tuple[int, int] | None:
    """(start, stop) of the longest run of True in ``sel``, or None."""
    if not sel.any():
        return None
    d = np.diff(np.concatenate(([0], sel.astype(np.int8), [0])))
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k])

"""Spectral identification: FRF (H1 + coherence), sweep amplitudes, spectral peaks.

docs/design.md section 3, step 3.  The FRF uses Welch-averaged cross and auto spectra
(:func:`scipy.signal.csd`, :func:`scipy.signal.welch`); the sweep amplitudes use the
command's analytic phase (Hilbert transform) as a lock-in reference; the peak finder lives in
:mod:`rigid.identify._spectra_peaks` and is re-exported here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy import signal as sp_signal

from rigid.exceptions import DataQualityError, ParameterError
from rigid.identify.lockin import analytic_phase, moving_sine_fit, phase_frequency
from rigid.identify._spectra_peaks import Peak, PeakDrift, peak_drift, spectral_peaks, welch_rows

if TYPE_CHECKING:  # pragma: no cover
    from rigid.io.sweeplog import SweepLog

__all__ = [
    "FRF",
    "FRFPoint",
    "frf",
    "InstantaneousFrequency",
    "instantaneous_frequency",
    "SweepAmplitudes",
    "sweep_amplitudes",
    "Peak",
    "PeakDrift",
    "spectral_peaks",
    "peak_drift",
]

FloatArray = npt.NDArray[np.float64]


# ----------------------------------------------------------------------------------- FRF
@dataclass(frozen=True, slots=True, kw_only=True)
class FRFPoint:
    """The FRF at one frequency bin (see :meth:`FRF.at`)."""

    freq_hz: float
    H: complex
    mag: float
    phase_rad: float
    coherence: float
    mag_std: float
    phase_std_rad: float


@dataclass(frozen=True, slots=True, kw_only=True)
class FRF:
    """An H1 frequency-response estimate ``H = G_xy / G_xx`` with its random error.

    Attributes
    ----------
    freq_hz : ndarray, shape (m,)
        Frequencies [Hz].
    H : ndarray of complex, shape (m,)
        H1 estimate [unit of y / unit of x].
    coherence : ndarray, shape (m,)
        Ordinary coherence γ² in [0, 1].
    mag_std : ndarray, shape (m,)
        Standard deviation of ``|H|`` (Bendat & Piersol): ``|H| sqrt(1-γ²) / (|γ| sqrt(2 n_eff))``.
    phase_std_rad : ndarray, shape (m,)
        Standard deviation of the phase [rad]: ``sqrt(1-γ²) / (|γ| sqrt(2 n_eff))``.
    n_averages : int
        Number of Welch segments.
    n_eff : float
        Equivalent number of independent averages (overlap accounted for, see Notes of :func:`frf`).
    nperseg : int
        Segment length [samples].
    rate_hz : float
        Sample rate [Hz].
    """

    freq_hz: FloatArray
    H: npt.NDArray[np.complex128]
    coherence: FloatArray
    mag_std: FloatArray
    phase_std_rad: FloatArray
    n_averages: int
    n_eff: float
    nperseg: int
    rate_hz: float

    @property
    def mag(self) -> FloatArray:
        """``|H|``."""
        return np.abs(self.H)

    @property
    def phase_rad(self) -> FloatArray:
        """Phase of H [rad], in (-π, π]."""
        return np.angle(self.H)

    def at(self, freq_hz: float) -> FRFPoint:
        """The FRF at the bin nearest ``freq_hz`` [Hz] (no interpolation)."""
        i = int(np.argmin(np.abs(self.freq_hz - float(freq_hz))))
        return FRFPoint(freq_hz=float(self.freq_hz[i]), H=complex(self.H[i]), mag=float(abs(self.H[i])),
                        phase_rad=float(np.angle(self.H[i])), coherence=float(self.coherence[i]),
                        mag_std=float(self.mag_std[i]), phase_std_rad=float(self.phase_std_rad[i]))

    def summary(self) -> str:
        """A short text summary with diagnostic notes."""
        df = self.freq_hz[1] - self.freq_hz[0] if self.freq_hz.size > 1 else float("nan")
        good = self.coherence > 0.9
        lines = [
            "FRF (H1 estimator, Welch averaging)",
            f"  bins: {self.freq_hz.size}, resolution {df:.4g} Hz, segments {self.n_averages} "
            f"(equivalent independent averages {self.n_eff:.1f})",
            f"  coherence > 0.9 on {100.0 * np.mean(good):.0f} % of bins",
        ]
        if self.n_eff < 10:
            lines.append("  note: fewer than 10 averages; the random error of |H| is large.")
        return "\n".join(lines)


def _welch_n_eff(window: FloatArray, step: int, n_seg: int) -> float:
    """Equivalent number of independent averages of a Welch estimate with overlap.

    ``n_eff = K / (1 + 2 Σ_{j=1}^{K-1} (1 - j/K) ρ(j))``, ``ρ(j) = (Σ w[n] w[n+jS])² / (Σ w²)²``
    (Welch 1967), for Gaussian data whose spectrum is flat across the window's bandwidth.
    """
    w = np.asarray(window, dtype=np.float64)
    L = w.size
    den = np.sum(w * w) ** 2
    acc = 0.0
    j = 1
    while j < n_seg and j * step < L:
        rho = np.sum(w[: L - j * step] * w[j * step:]) ** 2 / den
        acc += (1.0 - j / n_seg) * rho
        j += 1
    return float(n_seg / (1.0 + 2.0 * acc))


def frf(x_ref: npt.ArrayLike, y: npt.ArrayLike, rate_hz: float, *, nperseg: int | None = None,
        noverlap: int | None = None, window: str = "hann", detrend: str = "constant") -> FRF:
    """H1 frequency response of ``y`` to ``x_ref`` with coherence and random errors.

    Parameters
    ----------
    x_ref : array_like, shape (n,)
        Input (e.g. the command ``z_ref``) [any unit].
    y : array_like, shape (n,)
        Output (e.g. ``z_left`` [m] or ``p_left_b`` [Pa]).
    rate_hz : float
        Sample rate [Hz].
    nperseg : int, optional
        Segment length [samples]; default ``min(n // 8, 4 s of data)``, at least 64.
    noverlap : int, optional
        Overlap [samples]; default ``nperseg // 2``.
    window, detrend : str
        Passed to :func:`scipy.signal.csd` / :func:`scipy.signal.welch`.

    Returns
    -------
    FRF

    Notes
    -----
    ``H1 = G_xy / G_xx`` is unbiased for noise on the output only.  Random errors follow Bendat &
    Piersol (Random Data, 4th ed., Table 9.6): ``std(|H|)/|H| ≈ std(φ) ≈ sqrt(1-γ²)/(|γ| sqrt(2 n_d))``.
    With overlapping segments the segments are not independent; ``n_d`` is replaced by the
    equivalent number of averages ``n_eff`` of Welch (1967) computed from the actual window
    (Hann at 50 % overlap: ``n_eff ≈ 0.95 K`` for K segments).  The bias error from finite
    resolution (leakage at a sharp resonance) is not included: keep the half-power bandwidth
    ``2 ζ f_n`` several bins wide.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> x = rng.standard_normal(20000)
    >>> r = frf(x, 2.0 * x + 0.1 * rng.standard_normal(20000), 1000.0, nperseg=1000)
    >>> bool(abs(r.at(50.0).mag - 2.0) < 0.02)
    True
    """
    x = np.asarray(x_ref, dtype=np.float64)
    yy = np.asarray(y, dtype=np.float64)
    if x.shape != yy.shape or x.ndim != 1:
        raise ParameterError("y", f"shape {yy.shape}", f"a 1-D array of the shape of x_ref {x.shape}", "frf")
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ParameterError("rate_hz", rate_hz, "a finite positive sample rate [Hz]", "frf")
    n = x.size
    if nperseg is None:
        nperseg = int(max(64, min(n // 8, round(4.0 * rate_hz))))
    if nperseg < 8 or nperseg > n:
        raise ParameterError("nperseg", nperseg, f"an integer between 8 and the signal length {n}", "frf")
    if noverlap is None:
        noverlap = nperseg // 2
    # G_xx, G_yy and G_xy: scipy.signal.csd of the rows (x, y, x) against (x, y, y), one call per block
    f, G = welch_rows([x, yy, x], rate_hz, nperseg, noverlap, window=window, detrend=detrend, against=[x, yy, yy])
    Gxx, Gyy, Gxy = G[0].real, G[1].real, G[2]
    step = nperseg - noverlap
    n_seg = 1 + (n - nperseg) // step
    w = sp_signal.get_window(window, nperseg)
    n_eff = _welch_n_eff(w, step, n_seg)
    with np.errstate(divide="ignore", invalid="ignore"):
        H = np.where(Gxx > 0, Gxy / Gxx, np.nan + 0j)
        coh = np.where((Gxx > 0) & (Gyy > 0), np.abs(Gxy) ** 2 / (Gxx * Gyy), 0.0)
        coh = np.clip(coh, 0.0, 1.0)
        rel = np.sqrt(1.0 - coh) / (np.sqrt(coh) * np.sqrt(2.0 * n_eff))
    rel = np.where(np.isfinite(rel), rel, np.inf)
    return FRF(freq_hz=f, H=H.astype(np.complex128), coherence=coh, mag_std=np.abs(H) * rel,
               phase_std_rad=rel, n_averages=int(n_seg), n_eff=n_eff, nperseg=int(nperseg),
               rate_hz=float(rate_hz))


# -------------------------------------------------------------- instantaneous frequency
@dataclass(frozen=True, slots=True, kw_only=True)
class InstantaneousFrequency:
    """Instantaneous excitation frequency from a signal's analytic phase.

    Attributes
    ----------
    phase_rad : ndarray, shape (n,)
        Unwrapped analytic phase φ(t) [rad]; ``Re(A e^{iφ})`` reproduces the (mean-free) signal.
    f_hz : ndarray, shape (n,)
        ``dφ/dt / 2π`` averaged over ``smooth_periods`` local periods [Hz].
    amplitude : ndarray, shape (n,)
        Magnitude of the analytic signal (envelope) [unit of the signal].
    valid : ndarray of bool, shape (n,)
        False within one period (at the 5th-percentile frequency) of either end (Hilbert end effects), where the envelope is below
        ``min_rel_amplitude`` of its median, or where the frequency is not positive.
    rate_hz : float
        Sample rate [Hz].
    """

    phase_rad: FloatArray
    f_hz: FloatArray
    amplitude: FloatArray
    valid: npt.NDArray[np.bool_]
    rate_hz: float


def instantaneous_frequency(x: npt.ArrayLike, rate_hz: float, *, smooth_periods: float = 1.0,
                            min_rel_amplitude: float = 0.1) -> InstantaneousFrequency:
    """Instantaneous frequency of a (swept or stepped) sine from its Hilbert phase.

    Parameters
    ----------
    x : array_like, shape (n,)
        The command (``z_ref``) or, failing that, a displacement [m].
    rate_hz : float
        Sample rate [Hz].
    smooth_periods : float
        The phase derivative is averaged over this many local periods (two passes: a first
        estimate sets the local period of the second), which cancels the phase wobble that
        harmonics and noise cause.
    min_rel_amplitude : float
        Samples whose envelope is below this fraction of the median envelope are invalid.

    Returns
    -------
    InstantaneousFrequency
    """
    xx = np.asarray(x, dtype=np.float64)
    if xx.ndim != 1 or xx.size < 16:
        raise ParameterError("x", f"shape {xx.shape}", "a 1-D signal of at least 16 samples",
                             "instantaneous_frequency")
    if not np.all(np.isfinite(xx)):
        raise DataQualityError("<array>", "the reference signal contains NaN or Inf",
                               "repair or drop the bad rows before the analysis")
    phase, amp = analytic_phase(xx)
    n = xx.size
    f_med = (phase[-1] - phase[0]) / (2.0 * np.pi) * rate_hz / max(n - 1, 1)
    if not f_med > 0:
        raise DataQualityError("<array>", "the reference signal does not oscillate",
                               "check the command channel (z_ref)")
    # a long log holds few full-rate arrays at a time: the first window is one number, the
    # second is built in place, the first estimate goes once it has given its 5th percentile
    k0 = int(round(0.5 * smooth_periods * rate_hz / f_med))
    f1 = phase_frequency(phase, rate_hz, np.asarray(k0, dtype=np.int64))
    pos = f1 > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.divide(0.5 * smooth_periods * rate_hz, f1)
        np.round(w, out=w)
        np.copyto(w, float(k0), where=~pos)
        h1 = w.astype(np.int64)
    del w
    f_low = float(np.percentile(f1[pos], 5)) if np.any(pos) else f_med
    del f1, pos
    f2 = phase_frequency(phase, rate_hz, h1)
    del h1
    edge = int(round(rate_hz / f_low))
    valid = np.ones(n, dtype=bool)
    valid[:edge] = False
    valid[max(n - edge, 0):] = False
    valid &= amp >= min_rel_amplitude * np.median(amp)
    valid &= f2 > 0
    return InstantaneousFrequency(phase_rad=phase, f_hz=f2, amplitude=amp, valid=valid,
                                  rate_hz=float(rate_hz))


# ----------------------------------------------------------------------- sweep amplitudes
@dataclass(frozen=True, slots=True, kw_only=True)
class SweepAmplitudes:
    """Amplitude and phase of channels at the excitation frequency along a sweep.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per output instant: ``t_s`` [s], ``f_exc_hz`` [Hz], ``reference_amp`` [unit of
        the reference], and per channel ``<ch>_amp`` [unit of the channel: m, Pa] and
        ``<ch>_phase_deg`` [deg, against the reference; positive leads].
    reference : str
        Name of the reference channel (e.g. ``"z_ref"``).
    channels : tuple of str
    window_s : float
        Lock-in window [s].
    notes : tuple of str
    """

    table: pd.DataFrame
    reference: str
    channels: tuple[str, ...]
    window_s: float
    notes: tuple[str, ...] = field(default=())

    def amplitude(self, channel: str) -> FloatArray:
        """Amplitude of ``channel`` along the sweep."""
        return self.table[f"{channel}_amp"].to_numpy()

    def summary(self) -> str:
        lines = [f"Sweep amplitudes against {self.reference}, lock-in window {self.window_s:.3g} s",
                 f"  {len(self.table)} instants, f_exc {self.table['f_exc_hz'].min():.3g}–"
                 f"{self.table['f_exc_hz'].max():.3g} Hz, channels: {', '.join(self.channels)}"]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


_DEFAULT_CHANNELS = ("z_left", "z_right", "z", "p_left_a", "p_left_b", "p_right_a", "p_right_b",
                     "p_a", "p_b")


def sweep_amplitudes(data: "SweepLog | Mapping[str, npt.ArrayLike]", *, rate_hz: float | None = None,
                     reference: npt.ArrayLike | None = None, channels: tuple[str, ...] | None = None,
                     window_periods: float = 3.0, window_s: float | None = None,
                     step_s: float = 0.05) -> SweepAmplitudes:
    """Lock-in amplitudes and phases along a sweep, at the instantaneous excitation frequency.

    Parameters
    ----------
    data : SweepLog or mapping of str to array
        A log, or named channels (arrays of one length).
    rate_hz : float, optional
        Sample rate [Hz]; required with a mapping.
    reference : array_like, optional
        The reference signal; default: the log's command (``z_ref_left``/``z_ref``), else the mean
        of the displacement channels (noted).
    channels : tuple of str, optional
        Channels to demodulate; default: displacement and pressure channels present.
    window_periods : float
        Lock-in window, in periods of the 10th-percentile excitation frequency.
    window_s : float, optional
        Window [s], overriding ``window_periods``.
    step_s : float
        Output interval [s].

    Returns
    -------
    SweepAmplitudes

    Notes
    -----
    The reference phase φ(t) is the unwrapped Hilbert phase of the reference; each channel is
    fitted in a sliding window by ``c + a cos φ + b sin φ`` (exact least squares, O(n) by moving
    sums), giving the amplitude ``sqrt(a² + b²)`` and phase ``angle((a - i b)/Y_ref)``.  An
    amplitude that changes linearly across the window is returned at its centre value.
    """
    notes: list[str] = []
    if isinstance(data, Mapping):
        if rate_hz is None:
            raise ParameterError("rate_hz", None, "the sample rate [Hz] when data is a mapping",
                                 "sweep_amplitudes")
        arrays = {k: np.asarray(v, dtype=np.float64) for k, v in data.items()}
        fs = float(rate_hz)
        ref_name = "reference"
    else:
        fs = float(data.rate_hz)
        arrays = {c: data.channel(c) for c in data.channels if c != "t"}
        ref_name = "z_ref_left" if data.has("z_ref_left") else "z_ref"
    if reference is None and not isinstance(data, Mapping):
        cmd = data.command("left")
        if cmd is not None:
            reference = cmd
        else:
            disp = [arrays[c] for c in ("z_left", "z_right", "z") if c in arrays]
            if not disp:
                raise DataQualityError(data.source.path, "no command and no displacement channel",
                                       "log z_ref or z_left/z_right")
            reference = np.mean(disp, axis=0)
            ref_name = "mean displacement"
            notes.append("no command channel: the excitation phase is taken from the displacement")
    if reference is None:
        raise ParameterError("reference", None, "a reference signal with a mapping", "sweep_amplitudes")
    ref = np.asarray(reference, dtype=np.float64)
    if channels is None:
        channels = tuple(c for c in _DEFAULT_CHANNELS if c in arrays)
    for c in channels:
        if c not in arrays or arrays[c].shape != ref.shape:
            raise ParameterError("channels", c, f"a channel of length {ref.size} among {sorted(arrays)}",
                                 "sweep_amplitudes")
    inst = instantaneous_frequency(ref, fs)
    fv = inst.f_hz[inst.valid]
    f_low = float(np.percentile(fv, 10)) if fv.size else float(np.median(inst.f_hz))
    win_s = float(window_s) if window_s is not None else window_periods / f_low
    win = max(int(round(win_s * fs)) | 1, 3)
    Yr, _ = moving_sine_fit(ref, inst.phase_rad, win)
    n = ref.size
    stride = max(int(round(step_s * fs)), 1)
    idx = np.arange(win // 2, n - win // 2, stride)
    idx = idx[inst.valid[idx] & np.isfinite(Yr[idx])]
    cols: dict[str, FloatArray] = {
        "t_s": idx / fs if isinstance(data, Mapping) else data.t[idx],
        "f_exc_hz": inst.f_hz[idx],
        "reference_amp": np.abs(Yr[idx]),
    }
    for c in channels:
        Y, _ = moving_sine_fit(arrays[c], inst.phase_rad, win)
        cols[f"{c}_amp"] = np.abs(Y[idx])
        cols[f"{c}_phase_deg"] = np.degrees(np.angle(Y[idx] / Yr[idx]))
    return SweepAmplitudes(table=pd.DataFrame(cols), reference=ref_name, channels=tuple(channels),
                           window_s=win / fs, notes=tuple(notes))

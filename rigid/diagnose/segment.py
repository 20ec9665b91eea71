"""Sweep segmentation: which tests a log holds, instantaneous excitation frequency, bands.

The excitation phase comes from the command (``z_ref_left`` or ``z_ref``) through its Hilbert
transform, or from the mean displacement when the log has no command channel.

Bands are a property of a sweep.  A log is first cut into *tests* (:func:`split_tests`): short
windows of the reference are called idle, tonal (one sine: a sweep or a hold) or broadband
(multisine, random, PRBS, pulses); idle stretches, frequency resets (a second sweep) and long
constant-frequency holds before or after a sweep separate tests.  Only sweep tests are cut into
bands; a fixed-frequency test gives one band that is measured but never flagged; a log without
a sweep gets no band and says why (:attr:`Segmentation.bands_reason`).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from rigid.exceptions import DataQualityError, ParameterError
from rigid.identify.spectra import InstantaneousFrequency, instantaneous_frequency

if TYPE_CHECKING:  # pragma: no cover
    from rigid.io.sweeplog import SweepLog

__all__ = ["Segmentation", "TestSpan", "segment_sweep", "excitation_reference", "split_tests"]

FloatArray = npt.NDArray[np.float64]
_KINDS = ("auto", "chirp", "stepped")
#: most bands a chirp is cut into (500 bands of 0.5 Hz: a 250 Hz wide sweep); more means the
#: time or frequency scale is wrong, and the work must stay bounded by the data, not a label
MAX_BANDS = 500
_SWEEP_KINDS = ("linear_chirp", "log_chirp", "chirp", "stepped")


@dataclass(frozen=True, slots=True, kw_only=True)
class TestSpan:
    """One test of a log (a sweep, a hold at one frequency, a broadband excitation).

    Attributes
    ----------
    index : int
        Position in :attr:`Segmentation.tests`.
    kind : str
        ``"linear_chirp"``, ``"log_chirp"``, ``"chirp"``, ``"stepped"`` (sweeps), ``"fixed"``
        (one excitation frequency), ``"broadband"`` (multisine, random, PRBS) or ``"pulses"``
        (steps or moves of a piecewise-constant command).
    start, stop : int
        Sample range ``[start, stop)``.
    t_start_s, t_stop_s : float
        Its time span [s].
    f_lo_hz, f_hi_hz : float or None
        Excitation frequency range (5th-95th percentile of the windows' peak frequency) [Hz];
        None for broadband and pulse tests.
    reason : str
        Why the test has no bands ("" for a sweep).
    """

    index: int
    kind: str
    start: int
    stop: int
    t_start_s: float
    t_stop_s: float
    f_lo_hz: float | None = None
    f_hi_hz: float | None = None
    reason: str = ""

    @property
    def is_sweep(self) -> bool:
        """Whether bands are cut from this test."""
        return self.kind in _SWEEP_KINDS

    def to_json(self, n_bands: int = 0) -> dict[str, Any]:
        """``{"index", "kind", "t_start_s", "t_stop_s", "f_lo_hz", "f_hi_hz", "sweep", "n_bands", "reason"}``."""
        def r(v: float | None) -> float | None:
            return None if v is None or not np.isfinite(v) else round(float(v), 6)
        return {"index": self.index, "kind": self.kind, "t_start_s": r(self.t_start_s), "t_stop_s": r(self.t_stop_s),
                "f_lo_hz": r(self.f_lo_hz), "f_hi_hz": r(self.f_hi_hz), "sweep": self.is_sweep,
                "n_bands": int(n_bands), "reason": self.reason}


@dataclass(frozen=True, slots=True, kw_only=True)
class Segmentation:
    """A sweep cut into excitation bands.

    Attributes
    ----------
    kind : str
        ``"linear_chirp"``, ``"log_chirp"``, ``"chirp"`` (neither fits well) or ``"stepped"``.
    reference : str
        Where the excitation phase came from: ``"z_ref_left"``, ``"z_ref"`` or ``"displacement"``.
    f_exc_hz : ndarray, shape (n,)
        Instantaneous excitation frequency per sample [Hz].
    phase_rad : ndarray, shape (n,)
        Unwrapped excitation phase [rad]; the command is ``≈ A cos(phase)``.
    valid : ndarray of bool, shape (n,)
        Samples where the frequency is trustworthy.
    steady : ndarray of bool, shape (n,)
        Valid samples outside the transients (after the start and after each frequency step).
    band_index : ndarray of int, shape (n,)
        Band of each sample, -1 for none.
    bands : pandas.DataFrame
        One row per band: ``band`` (int), ``f_lo_hz``, ``f_hi_hz``, ``f_center_hz`` [Hz] (for a
        dwell: 5th and 95th percentiles and mean of the measured frequency), ``t_start_s``, ``t_stop_s`` [s],
        ``n_samples``, ``duration_s`` [s] (steady samples used), ``test`` (index into
        :attr:`tests`) and ``sweep`` (False for the one band of a fixed-frequency test: measured,
        never flagged).
    rate_hz : float
    notes : tuple of str
    tests : tuple of TestSpan
        The tests the log holds, in time order (idle stretches are not tests).
    bands_reason : str
        Why the log has no sweep band ("" when a sweep was found).
    """

    kind: str
    reference: str
    f_exc_hz: FloatArray
    phase_rad: FloatArray
    valid: npt.NDArray[np.bool_]
    steady: npt.NDArray[np.bool_]
    band_index: npt.NDArray[np.int64]
    bands: pd.DataFrame
    rate_hz: float
    notes: tuple[str, ...] = field(default=())
    tests: tuple["TestSpan", ...] = field(default=())
    bands_reason: str = ""

    @property
    def sweep_tests(self) -> tuple["TestSpan", ...]:
        """The tests that are sweeps (chirps or stepped sines)."""
        return tuple(x for x in self.tests if x.is_sweep)

    def band_run(self, band: int) -> tuple[int, int] | None:
        """(start, stop) of the longest contiguous run of ``band``'s samples, or None."""
        sel = self.band_index == band
        if not sel.any():
            return None
        d = np.diff(np.concatenate(([0], sel.astype(np.int8), [0])))
        starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
        k = int(np.argmax(stops - starts))
        return int(starts[k]), int(stops[k])


def excitation_reference(log: "SweepLog") -> tuple[FloatArray, str]:
    """The signal whose phase defines the excitation, and its name.

    ``z_ref_left`` (or ``z_ref``) when present, else the mean of the displacement channels.
    """
    if log.has("z_ref_left"):
        return np.asarray(log.channel("z_ref_left")), "z_ref_left"
    if log.has("z_ref"):
        return np.asarray(log.channel("z_ref")), "z_ref"
    disp = [log.channel(c) for c in ("z_left", "z_right", "z") if log.has(c)]
    if not disp:
        raise DataQualityError(log.source.path, "no command (z_ref) and no displacement channel",
                               "log z_ref or z_left/z_right (z for a 1-DoF rig)")
    return np.mean(disp, axis=0), "displacement"


def _dwells(f: FloatArray, valid: npt.NDArray[np.bool_], rate_hz: float, tol_rel: float,
            tol_abs_hz: float, min_dwell_s: float) -> list[tuple[int, int]]:
    """Runs (start, stop) where the frequency stays within tolerance for at least ``min_dwell_s``."""
    stride = max(int(round(0.01 * rate_hz)), 1)
    idx = np.arange(0, f.size, stride)
    fd = np.ascontiguousarray(f[idx], dtype=np.float64)
    vd = np.ascontiguousarray(valid[idx], dtype=np.bool_)
    scan = _dwell_runs
    if "numba" in sys.modules:  # compiled when the analysis has loaded numba (a standalone call does not)
        from rigid.diagnose._dwell_kernel import dwell_runs as scan
    runs = [(int(a), int(b)) for a, b in scan(fd, vd, float(tol_abs_hz), float(tol_rel))]
    min_len = min_dwell_s * rate_hz / stride
    return [(int(idx[a]), int(idx[b - 1]) + stride) for a, b in runs if b - a >= min_len]


def _dwell_runs(fd, vd, tol_abs_hz, tol_rel):  # noqa: ANN001, ANN202 - also compiled by numba
    """Runs ``(start, stop)`` (rows of the result) of the decimated frequency ``fd`` where it
    stays within ``max(tol_abs_hz, tol_rel * mean)`` of the run's running mean, ``vd`` valid.
    The plain loop: :mod:`rigid.diagnose._dwell_kernel` compiles this very function."""
    m = fd.size
    out = np.empty((m + 1, 2), np.int64)
    k = 0
    start, acc, cnt = -1, 0.0, 0
    for j in range(m):
        if not vd[j]:
            if start >= 0:
                out[k, 0], out[k, 1] = start, j
                k += 1
            start, acc, cnt = -1, 0.0, 0
            continue
        if start >= 0:
            mean = acc / cnt
            if abs(fd[j] - mean) <= max(tol_abs_hz, tol_rel * mean):
                acc, cnt = acc + fd[j], cnt + 1
                continue
            out[k, 0], out[k, 1] = start, j
            k += 1
        start, acc, cnt = j, fd[j], 1
    if start >= 0:
        out[k, 0], out[k, 1] = start, m
        k += 1
    return out[:k]


def _chirp_kind(t: FloatArray, f: FloatArray) -> str:
    def r2(y: FloatArray) -> float:
        p = np.polyfit(t, y, 1)
        res = y - np.polyval(p, t)
        var = np.var(y)
        return float(1.0 - np.var(res) / var) if var > 0 else 0.0

    lin, log = r2(f), r2(np.log(f))
    if max(lin, log) < 0.98:
        return "chirp"
    return "linear_chirp" if lin >= log else "log_chirp"


# ------------------------------------------------------------------------------- tests
#: window length and hop of the test classification [s]
_WIN_S, _HOP_S = 2.0, 1.0
#: share of a window's power within +-2 bins of its peak above which the window is one sine
_TONAL = 0.75
#: window RMS below this fraction of the log's 90th-percentile window RMS is idle
_IDLE = 0.05


def _window_features(x: FloatArray, fs: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, int, int]:
    """Per window: RMS, peak concentration, peak frequency [Hz] and flatness of the command."""
    n = x.size
    w = min(max(int(round(_WIN_S * fs)), 16), n)
    h = max(int(round(_HOP_S * fs)), 1)
    starts = np.arange(0, max(n - w, 0) + 1, h)
    hann = np.hanning(w)
    rms, conc, fpk, flat = (np.zeros(starts.size) for _ in range(4))
    tt = np.arange(w) - 0.5 * (w - 1)
    for c0 in range(0, starts.size, 256):  # chunks keep memory bounded on long logs
        idx = starts[c0:c0 + 256, None] + np.arange(w)[None, :]
        seg = x[idx]
        seg = seg - seg.mean(axis=1, keepdims=True)
        slope = (seg * tt).sum(axis=1, keepdims=True) / float((tt**2).sum())
        seg = seg - slope * tt
        rms[c0:c0 + 256] = seg.std(axis=1)
        d = np.abs(np.diff(x[idx], axis=1))
        dmax = d.max(axis=1, keepdims=True)
        flat[c0:c0 + 256] = np.mean(d <= 1e-3 * np.maximum(dmax, 1e-300), axis=1)
        P = np.abs(np.fft.rfft(seg * hann, axis=1)) ** 2
        P[:, 0] = 0.0
        k = np.argmax(P, axis=1)
        tot = np.maximum(P.sum(axis=1), 1e-300)
        near = np.zeros(k.size)
        for j in range(-2, 3):
            kk = np.clip(k + j, 1, P.shape[1] - 1)
            near += np.where((k + j >= 1) & (k + j < P.shape[1]), P[np.arange(k.size), kk], 0.0)
        conc[c0:c0 + 256] = near / tot
        # parabolic interpolation of the peak on the log power
        km, kp = np.clip(k - 1, 0, P.shape[1] - 1), np.clip(k + 1, 0, P.shape[1] - 1)
        a, b, c = (np.log(np.maximum(P[np.arange(k.size), q], 1e-300)) for q in (km, k, kp))
        den = a - 2 * b + c
        delta = np.where(np.abs(den) > 1e-12, 0.5 * (a - c) / np.where(den == 0, 1.0, den), 0.0)
        fpk[c0:c0 + 256] = (k + np.clip(delta, -0.5, 0.5)) * fs / w
    return rms, conc, fpk, flat, w, h


def _runs(labels: list[str]) -> list[tuple[str, int, int]]:
    out: list[tuple[str, int, int]] = []
    for i, lab in enumerate(labels):
        if out and out[-1][0] == lab:
            out[-1] = (lab, out[-1][1], i + 1)
        else:
            out.append((lab, i, i + 1))
    return out


def _smooth_labels(labels: list[str]) -> list[str]:
    """A single window between two runs of the same label takes that label."""
    lab = list(labels)
    for i in range(1, len(lab) - 1):
        if lab[i - 1] == lab[i + 1] != lab[i]:
            lab[i] = lab[i - 1]
    return lab


def _split_tonal(f: FloatArray, a: int, b: int) -> list[tuple[int, int, str]]:
    """Cut a tonal run of windows [a, b) at frequency resets and long holds; (a, b, "sweep"|"fixed")."""
    fr = f[a:b]
    span = float(np.percentile(fr, 95) - np.percentile(fr, 5)) if fr.size else 0.0
    tol = lambda x: max(0.01 * abs(x), 0.04)  # noqa: E731 - a frequency's "same" tolerance [Hz]
    if fr.size < 2 or span <= tol(float(np.median(fr))):
        return [(a, b, "fixed")]
    d = np.diff(fr)
    direction = np.sign(np.median(d[np.abs(d) > 1e-9])) if np.any(np.abs(d) > 1e-9) else 1.0
    cuts = [a + int(i) + 1 for i in np.flatnonzero((np.sign(d) == -direction) & (np.abs(d) > 0.3 * span))]
    pieces: list[tuple[int, int]] = []
    lo = a
    for c in [*cuts, b]:
        if c - lo >= 1:
            pieces.append((lo, c))
        lo = c
    out: list[tuple[int, int, str]] = []
    for pa, pb in pieces:
        out += _split_holds(f, pa, pb, tol)
    return out


def _stretches(fr: FloatArray, tol) -> list[int]:  # noqa: ANN001 - ``tol``: a callable frequency -> tolerance [Hz]
    """Lengths (in windows) of the runs whose frequency stays within ``tol`` of their span."""
    out: list[int] = []
    i = 0
    while i < fr.size:
        j = i + 1
        lo = hi = fr[i]
        while j < fr.size:
            lo2, hi2 = min(lo, fr[j]), max(hi, fr[j])
            if hi2 - lo2 > tol(0.5 * (lo2 + hi2)):
                break
            lo, hi = lo2, hi2
            j += 1
        out.append(j - i)
        i = j
    return out


def _split_holds(f: FloatArray, a: int, b: int, tol) -> list[tuple[int, int, str]]:  # noqa: ANN001 - ``tol``: a callable frequency -> tolerance [Hz]
    """A constant-frequency stretch at the start or the end of a sweep, much longer than its dwells."""
    fr = f[a:b]
    st = _stretches(fr, tol)
    if len(st) == 1:
        return [(a, b, "fixed")]
    need = max(8.0 / _HOP_S, 2.5 * float(np.median(st)))
    lo, hi = a, b
    head: list[tuple[int, int, str]] = []
    tail: list[tuple[int, int, str]] = []
    if st[0] >= need:
        head.append((a, a + st[0], "fixed"))
        lo = a + st[0]
    if st[-1] >= need and b - st[-1] > lo:
        tail.append((b - st[-1], b, "fixed"))
        hi = b - st[-1]
    return [*head, (lo, hi, "sweep"), *tail]


def _tidy(pieces: list[tuple[str, int, int]]) -> list[tuple[str, int, int]]:
    """Short idle gaps and short tonal pieces inside a broadband or pulse test belong to it."""
    out = list(pieces)
    changed = True
    while changed:
        changed = False
        for i, (k, a, b) in enumerate(out):
            prev = out[i - 1][0] if i > 0 else None
            nxt = out[i + 1][0] if i + 1 < len(out) else None
            short = b - a < (3 if k == "idle" else 4)
            if k == "idle" and short and prev not in (None, "idle") and (nxt in (None, prev)):
                out[i] = (prev, a, b)
                changed = True
            elif k in ("sweep", "fixed") and b - a < 6 and {prev, nxt} & {"broadband", "pulses"}:
                label = prev if prev in ("broadband", "pulses") else nxt
                assert label is not None  # one of prev, nxt is "broadband" or "pulses"
                out[i] = (label, a, b)
                changed = True
            elif k in ("broadband", "pulses") and b - a < 3 and "idle" in (prev, nxt):
                out[i] = ("idle", a, b)  # a window half idle, half moving: the edge of a test
                changed = True
        merged: list[tuple[str, int, int]] = []
        for k, a, b in out:
            if merged and merged[-1][0] == k and k not in ("sweep", "fixed") or (
                    merged and k == "idle" == merged[-1][0]):
                merged[-1] = (k, merged[-1][1], b)
            else:
                merged.append((k, a, b))
        out = merged
    return out


def split_tests(ref: npt.ArrayLike, rate_hz: float) -> list[tuple[str, int, int, float | None, float | None]]:
    """Cut a log into tests from its excitation reference.

    Returns ``[(kind, start, stop, f_lo_hz, f_hi_hz), ...]`` with kind ``"sweep"``, ``"fixed"``,
    ``"broadband"`` or ``"pulses"`` (idle stretches are left out; sample ranges ``[start, stop)``).
    """
    x = np.asarray(ref, dtype=np.float64)
    n = x.size
    if n < 16:
        return []
    rms, conc, fpk, flat, w, h = _window_features(x, rate_hz)
    top = float(np.percentile(rms, 90)) if rms.size else 0.0
    if not top > 0:
        return []
    labels = ["idle" if r < _IDLE * top else "pulses" if fl >= 0.3 else "tonal" if c >= _TONAL else "broadband"
              for r, c, fl in zip(rms, conc, flat)]
    labels = _smooth_labels(labels)
    pieces: list[tuple[str, int, int]] = []
    for lab, a, b in _runs(labels):
        if lab == "tonal":
            pieces += [(k, pa, pb) for pa, pb, k in _split_tonal(fpk, a, b)]
        else:
            pieces.append((lab, a, b))
    pieces = _tidy(pieces)
    centres = np.arange(rms.size) * h + 0.5 * w
    bounds = [0] + [int(round(0.5 * (centres[pa - 1] + centres[pa]))) for _, pa, _ in pieces[1:]] + [n]
    out = []
    for (kind, pa, pb), s0, s1 in zip(pieces, bounds[:-1], bounds[1:]):
        if kind == "idle" or s1 - s0 < 16:
            continue
        fr = fpk[pa:pb]
        tonal = kind in ("sweep", "fixed")
        out.append((kind, int(s0), int(s1), float(np.percentile(fr, 5)) if tonal else None,
                    float(np.percentile(fr, 95)) if tonal else None))
    return out


def _no_band_reason(kind: str, f_lo: float | None, f_hi: float | None) -> str:
    if kind == "fixed":
        fm = 0.5 * ((f_lo or 0.0) + (f_hi or 0.0))
        return (f"a single excitation frequency ({fm:.2f} Hz), not a sweep: it is measured as one band "
                "(stroke gap, phase gap, THD in band_summary) but flags and an operating window need a sweep")
    if kind == "pulses":
        return ("pulses/steps (a piecewise-constant command), not a sweep: bands, band flags and an operating "
                "window need a sine sweep")
    return ("broadband excitation (multisine, random or PRBS), not a sweep: there is no single excitation "
            "frequency to cut bands at; bands, band flags and an operating window need a sine sweep")


def segment_sweep(log: "SweepLog", *, band_width_hz: float = 0.5, kind: str = "auto",
                  settle_periods: float = 3.0, min_dwell_s: float = 2.0, step_tol_rel: float = 0.01,
                  step_tol_hz: float = 0.02, min_band_periods: float = 4.0,
                  reference_frequency: InstantaneousFrequency | None = None) -> Segmentation:
    """Cut a log into its tests and each sweep test into excitation bands of steady-state samples.

    Parameters
    ----------
    log : SweepLog
        The log.
    band_width_hz : float
        Width of the bands of a chirp [Hz]; band edges are multiples of it.
    kind : {"auto", "chirp", "stepped"}
        Force the sweep type; ``"auto"`` calls it stepped when dwells cover at least 60 % of the
        valid samples.  A forced type also treats the whole log as one sweep (no test split).
    settle_periods : float
        Transient skipped after the start of each test and after each frequency step [periods].
    min_dwell_s : float
        Shortest dwell of a stepped sine [s].
    step_tol_rel, step_tol_hz : float
        A dwell ends when the frequency leaves its running mean by more than
        ``max(step_tol_hz, step_tol_rel · f)``.
    min_band_periods : float
        Bands with fewer excitation periods of steady samples are dropped.
    reference_frequency : InstantaneousFrequency, optional
        :func:`~rigid.identify.spectra.instantaneous_frequency` of the whole reference
        (:func:`excitation_reference`) when the caller has it already; used for a test that
        spans the whole log.

    Returns
    -------
    Segmentation
        With no band (and :attr:`Segmentation.bands_reason` saying why) for a log that holds
        no sweep: pulses, steps, random, multisine, one fixed frequency, or no motion.
    """
    if kind not in _KINDS:
        raise ParameterError("kind", kind, "'auto', 'chirp' or 'stepped'", "segment_sweep")
    if not band_width_hz > 0:
        raise ParameterError("band_width_hz", band_width_hz, "a positive width [Hz]", "segment_sweep")
    ref, ref_name = excitation_reference(log)
    fs = float(log.rate_hz)
    t = np.asarray(log.t)
    n = t.size
    notes: list[str] = []
    if ref_name == "displacement":
        notes.append("no command channel: the excitation frequency is taken from the displacement phase")
    if kind == "auto":
        spans = split_tests(ref, fs)
    else:
        spans = [("sweep", 0, n, None, None)]
    opts = dict(band_width_hz=band_width_hz, kind=kind, ref_name=ref_name, settle_periods=settle_periods,
                min_dwell_s=min_dwell_s,
                step_tol_rel=step_tol_rel, step_tol_hz=step_tol_hz, min_band_periods=min_band_periods)
    f = np.zeros(n)
    phase = np.zeros(n)
    valid = np.zeros(n, dtype=bool)
    steady = np.zeros(n, dtype=bool)
    band_index = np.full(n, -1, dtype=np.int64)
    rows: list[tuple] = []
    tests: list[TestSpan] = []
    whole = len(spans) == 1 and spans[0][0] == "sweep"
    for j, (sk, a, b, flo, fhi) in enumerate(spans):
        if whole:
            a, b = 0, n
        test_kind, reason = sk, ""
        if sk in ("sweep", "fixed"):
            got = _span_bands(log, ref, t, fs, a, b, j, len(rows), opts, fixed=sk == "fixed",
                              inst=reference_frequency if (a, b) == (0, n) else None)
            if got is None:
                test_kind = "fixed" if sk == "fixed" else "broadband"
                reason = "too few samples with a measurable excitation frequency in this test"
            else:
                test_kind, sl_f, sl_ph, sl_valid, sl_steady, sl_bi, new_rows, span_notes = got
                f[a:b], phase[a:b], valid[a:b], steady[a:b] = sl_f, sl_ph, sl_valid, sl_steady
                band_index[a:b] = sl_bi
                rows += new_rows
                notes += span_notes
                if sk == "sweep" and not new_rows:
                    reason = "no band has enough steady samples"
        if test_kind not in _SWEEP_KINDS and not reason:
            reason = _no_band_reason(test_kind, flo, fhi)
        tests.append(TestSpan(index=j, kind=test_kind, start=int(a), stop=int(b), t_start_s=float(t[a]),
                              t_stop_s=float(t[b - 1]), f_lo_hz=flo, f_hi_hz=fhi, reason=reason))
    bands = pd.DataFrame(rows, columns=["band", "f_lo_hz", "f_hi_hz", "f_center_hz", "t_start_s",
                                        "t_stop_s", "n_samples", "test", "sweep"])
    bands["duration_s"] = bands["n_samples"] / fs
    sweeps = [x for x in tests if x.is_sweep]
    bands_reason = ""
    if not sweeps:
        bands_reason = tests[0].reason if len(tests) == 1 else (
            "no sweep in the log: " + "; ".join(f"test {x.index + 1}: {x.reason}" for x in tests) if tests
            else "no excitation: the reference does not move")
    if bands.empty and sweeps:
        notes.append("no band has enough steady samples")
    if len(tests) > 1:
        notes.append(f"the log holds {len(tests)} tests: " + ", ".join(
            f"{x.kind} {x.t_start_s:.1f}-{x.t_stop_s:.1f} s" for x in tests))
    seg_kind = sweeps[0].kind if len(sweeps) == 1 and len(tests) == 1 else (
        "multi" if len(tests) > 1 else (tests[0].kind if tests else "idle"))
    return Segmentation(kind=seg_kind, reference=ref_name, f_exc_hz=f, phase_rad=phase, valid=valid,
                        steady=steady, band_index=band_index, bands=bands, rate_hz=fs, notes=tuple(notes),
                        tests=tuple(tests), bands_reason=bands_reason)


def _resolved_bands(f: FloatArray, steady: npt.NDArray[np.bool_], edges: FloatArray, fs: float,
                    min_periods: float) -> list[tuple[float, float]]:
    """The chirp's bands ``(lo, hi)`` [Hz]: neighbouring ``edges`` intervals joined until each holds
    ``min_periods`` excitation periods of steady samples (counted at the band's centre).

    A slow sweep keeps one band per interval.  A fast sweep (10 s over 1-7 Hz: 0.6 Hz/s) spends
    less than 4 periods in a 0.5-Hz interval below about 5 Hz; its intervals are joined into
    wider bands instead of dropped, so the bands cover the whole range the sweep resolves.  The
    lowest interval, cut by the settling after the start, is dropped as before when the sweep
    is slow enough that a whole interval would hold the periods (its few steady samples are the
    sweep's first); an interval with no steady sample ends a band (no band spans a gap); a short
    top piece joins the band below it.
    """
    fsteady = f[steady]
    if not fsteady.size:
        return []
    counts = np.histogram(fsteady, bins=edges)[0]
    out: list[tuple[float, float]] = []
    start, cnt = None, 0
    joinable = False  # whether the last band closed right below the current interval
    first = int(np.flatnonzero(counts)[0]) if counts.any() else -1
    for i, c in enumerate(counts):
        lo, hi = float(edges[i]), float(edges[i + 1])
        if c == 0:
            start, cnt, joinable = None, 0, False
            continue
        if i == first and c * 0.5 * (lo + hi) / fs < min_periods:
            inside = fsteady[(fsteady >= lo) & (fsteady < hi)]
            span = float(inside.max() - inside.min()) if inside.size > 1 else 0.0
            if span > 0 and c * (hi - lo) / span * 0.5 * (lo + hi) / fs >= min_periods:
                continue  # a slow sweep's settling cut: the next interval starts the bands
        if start is None:
            start, cnt = lo, 0
        cnt += int(c)
        if cnt * 0.5 * (start + hi) / fs >= min_periods:
            out.append((start, hi))
            start, cnt, joinable = None, 0, True
    if start is not None and out and joinable:
        out[-1] = (out[-1][0], float(edges[int(np.flatnonzero(counts)[-1]) + 1]))  # the short top piece
    return out


def _span_bands(log: "SweepLog", ref: FloatArray, t: FloatArray, fs: float, a: int, b: int, test: int, band0: int,
                opts: dict[str, Any], *, fixed: bool, inst: InstantaneousFrequency | None = None) -> tuple | None:
    """Bands of one test: the instantaneous frequency of ``ref[a:b]`` (``inst`` when known) and its
    dwells or chirp bands."""
    x = ref[a:b]
    if inst is None:
        try:
            inst = instantaneous_frequency(x, fs)
        except (DataQualityError, ParameterError):
            return None
    f, valid = inst.f_hz, inst.valid
    if valid.sum() < 2 * fs / max(np.median(f[valid]) if valid.any() else 1.0, 1e-3):
        return None
    tt = t[a:b]
    m = f.size
    steady = np.zeros(m, dtype=bool)
    band_index = np.full(m, -1, dtype=np.int64)
    rows: list[tuple] = []
    notes: list[str] = []
    dwells = _dwells(f, valid, fs, opts["step_tol_rel"], opts["step_tol_hz"], opts["min_dwell_s"])
    covered = sum(q - p for p, q in dwells) / max(int(valid.sum()), 1)
    if fixed:
        dwells = [(int(np.flatnonzero(valid)[0]), int(np.flatnonzero(valid)[-1]) + 1)]
    is_stepped = fixed or opts["kind"] == "stepped" or (opts["kind"] == "auto" and covered >= 0.6)
    if is_stepped:
        sweep_kind = "fixed" if fixed else "stepped"
        if not dwells:
            return None
        for p, q in dwells:
            fc = float(np.mean(f[p:q]))
            p2 = min(p + int(round(opts["settle_periods"] * fs / fc)), q)
            msk = np.zeros(m, dtype=bool)
            msk[p2:q] = True
            msk &= valid
            steady |= msk
            if msk.sum() * fc / fs < opts["min_band_periods"]:
                continue
            k = band0 + len(rows)
            band_index[msk] = k
            rows.append((k, float(np.percentile(f[msk], 5)), float(np.percentile(f[msk], 95)), float(np.mean(f[msk])),
                         float(tt[p2]), float(tt[q - 1]), int(msk.sum()), test, not fixed))
        if covered < 0.6 and not fixed:
            notes.append(f"dwells cover only {100 * covered:.0f} % of the log")
    else:
        fv, tv = f[valid], tt[valid]
        sweep_kind = _chirp_kind(tv, fv)
        first = int(np.flatnonzero(valid)[0])
        skip = int(round(opts["settle_periods"] * fs / max(float(f[first]), 1e-3)))
        steady = valid.copy()
        steady[: first + skip] = False
        bw = opts["band_width_hz"]
        lo0 = np.floor(fv.min() / bw) * bw
        n_bands = int(np.ceil((fv.max() - lo0) / bw))
        if n_bands > MAX_BANDS:
            raise DataQualityError(log.source.path, f"the excitation frequency spans {fv.min():.4g}-{fv.max():.4g} Hz: "
                                   f"{n_bands} bands of {bw:g} Hz, at most {MAX_BANDS} are analysed",
                                   "check the unit of the time column (t [s]) and the sample rate",
                                   channel=opts["ref_name"])
        edges = np.arange(lo0, fv.max() + bw, bw)
        for lo, hi in _resolved_bands(f, steady, edges, fs, opts["min_band_periods"]):
            msk = steady & (f >= lo) & (f < hi)
            cnt = int(msk.sum())
            k = band0 + len(rows)
            band_index[msk] = k
            wv = np.flatnonzero(msk)
            rows.append((k, float(lo), float(hi), float(np.mean(f[msk])), float(tt[wv[0]]), float(tt[wv[-1]]), cnt,
                         test, True))
    return sweep_kind, f, inst.phase_rad, valid, steady, band_index, rows, notes

"""Sweep segmentation: instantaneous excitation frequency, dwells, steady-state bands.

docs/design.md section 3, step 5.  The excitation phase comes from the command
(``z_ref_left`` or ``z_ref``) through its Hilbert transform, or from the mean displacement when
the log has no command channel.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pandas as pd

from rigid.exceptions import DataQualityError, ParameterError
from rigid.identify.spectra import instantaneous_frequency

if TYPE_CHECKING:  # pragma: no cover
    from rigid.io.sweeplog import SweepLog

__all__ = ["Segmentation", "segment_sweep", "excitation_reference"]

FloatArray = npt.NDArray[np.float64]
_KINDS = ("auto", "chirp", "stepped")
#: most bands a chirp is cut into (500 bands of 0.5 Hz: a 250 Hz wide sweep); more means the
#: time or frequency scale is wrong, and the work must stay bounded by the data, not a label
MAX_BANDS = 500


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
        ``n_samples``, ``duration_s`` [s] (steady samples used).
    rate_hz : float
    notes : tuple of str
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
    fd, vd = f[idx], valid[idx]
    runs: list[tuple[int, int]] = []
    start, acc, cnt = -1, 0.0, 0
    for j in range(idx.size):
        if not vd[j]:
            if start >= 0:
                runs.append((start, j))
            start, acc, cnt = -1, 0.0, 0
            continue
        if start >= 0:
            mean = acc / cnt
            if abs(fd[j] - mean) <= max(tol_abs_hz, tol_rel * mean):
                acc, cnt = acc + fd[j], cnt + 1
                continue
            runs.append((start, j))
        start, acc, cnt = j, float(fd[j]), 1
    if start >= 0:
        runs.append((start, idx.size))
    min_len = min_dwell_s * rate_hz / stride
    return [(int(idx[a]), int(idx[b - 1]) + stride) for a, b in runs if b - a >= min_len]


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


def segment_sweep(log: "SweepLog", *, band_width_hz: float = 0.5, kind: str = "auto",
                  settle_periods: float = 3.0, min_dwell_s: float = 2.0, step_tol_rel: float = 0.01,
                  step_tol_hz: float = 0.02, min_band_periods: float = 4.0) -> Segmentation:
    """Cut a sweep log into excitation bands of steady-state samples.

    Parameters
    ----------
    log : SweepLog
        The sweep.
    band_width_hz : float
        Width of the bands of a chirp [Hz]; band edges are multiples of it.
    kind : {"auto", "chirp", "stepped"}
        Force the sweep type; ``"auto"`` calls it stepped when dwells cover at least 60 % of the
        valid samples.
    settle_periods : float
        Transient skipped after the start of the log and after each frequency step [periods].
    min_dwell_s : float
        Shortest dwell of a stepped sine [s].
    step_tol_rel, step_tol_hz : float
        A dwell ends when the frequency leaves its running mean by more than
        ``max(step_tol_hz, step_tol_rel · f)``.
    min_band_periods : float
        Bands with fewer excitation periods of steady samples are dropped.

    Returns
    -------
    Segmentation
    """
    if kind not in _KINDS:
        raise ParameterError("kind", kind, "'auto', 'chirp' or 'stepped'", "segment_sweep")
    if not band_width_hz > 0:
        raise ParameterError("band_width_hz", band_width_hz, "a positive width [Hz]", "segment_sweep")
    ref, ref_name = excitation_reference(log)
    fs = float(log.rate_hz)
    t = np.asarray(log.t)
    notes: list[str] = []
    if ref_name == "displacement":
        notes.append("no command channel: the excitation frequency is taken from the displacement phase")
    inst = instantaneous_frequency(ref, fs)
    f, valid = inst.f_hz, inst.valid
    if valid.sum() < 2 * fs / max(np.median(f[valid]) if valid.any() else 1.0, 1e-3):
        raise DataQualityError(log.source.path, "too few samples with a measurable excitation frequency",
                               "log at least a few periods of the sweep")
    n = f.size
    dwells = _dwells(f, valid, fs, step_tol_rel, step_tol_hz, min_dwell_s)
    covered = sum(b - a for a, b in dwells) / max(int(valid.sum()), 1)
    is_stepped = kind == "stepped" or (kind == "auto" and covered >= 0.6)
    steady = np.zeros(n, dtype=bool)
    band_index = np.full(n, -1, dtype=np.int64)
    rows = []
    if is_stepped:
        sweep_kind = "stepped"
        if not dwells:
            raise DataQualityError(log.source.path, "no dwell found in a stepped sweep",
                                   f"dwells must last at least {min_dwell_s} s")
        for a, b in dwells:
            fc = float(np.mean(f[a:b]))
            a2 = min(a + int(round(settle_periods * fs / fc)), b)
            m = np.zeros(n, dtype=bool)
            m[a2:b] = True
            m &= valid
            steady |= m
            if m.sum() * fc / fs < min_band_periods:
                continue
            k = len(rows)
            band_index[m] = k
            rows.append((k, float(np.percentile(f[m], 5)), float(np.percentile(f[m], 95)), float(np.mean(f[m])),
                         float(t[a2]), float(t[b - 1]), int(m.sum())))
        if covered < 0.6:
            notes.append(f"dwells cover only {100 * covered:.0f} % of the log")
    else:
        fv, tv = f[valid], t[valid]
        sweep_kind = _chirp_kind(tv, fv)
        first = int(np.flatnonzero(valid)[0])
        skip = int(round(settle_periods * fs / max(float(f[first]), 1e-3)))
        steady = valid.copy()
        steady[: first + skip] = False
        lo0 = np.floor(fv.min() / band_width_hz) * band_width_hz
        n_bands = int(np.ceil((fv.max() - lo0) / band_width_hz))
        if n_bands > MAX_BANDS:
            raise DataQualityError(log.source.path, f"the excitation frequency spans {fv.min():.4g}-{fv.max():.4g} Hz: "
                                   f"{n_bands} bands of {band_width_hz:g} Hz, at most {MAX_BANDS} are analysed",
                                   "check the unit of the time column (t [s]) and the sample rate", channel=ref_name)
        edges = np.arange(lo0, fv.max() + band_width_hz, band_width_hz)
        for lo, hi in zip(edges[:-1], edges[1:]):
            m = steady & (f >= lo) & (f < hi)
            cnt = int(m.sum())
            fc = 0.5 * (lo + hi)
            if cnt * fc / fs < min_band_periods:
                continue
            k = len(rows)
            band_index[m] = k
            w = np.flatnonzero(m)
            rows.append((k, float(lo), float(hi), float(np.mean(f[m])), float(t[w[0]]), float(t[w[-1]]), cnt))
    bands = pd.DataFrame(rows, columns=["band", "f_lo_hz", "f_hi_hz", "f_center_hz", "t_start_s",
                                        "t_stop_s", "n_samples"])
    bands["duration_s"] = bands["n_samples"] / fs
    if bands.empty:
        notes.append("no band has enough steady samples")
    return Segmentation(kind=sweep_kind, reference=ref_name, f_exc_hz=f, phase_rad=inst.phase_rad,
                        valid=valid, steady=steady, band_index=band_index, bands=bands, rate_hz=fs,
                        notes=tuple(notes))

"""The 1st integrated mode seen in the chamber pressures: a spectral peak of their summed
differences that is not a forced line, or the oil column's free ringing after the friction
reversals of a stepped sine (:func:`find_peak`).  Without flow channels it is the only route
to the bulk modulus (:mod:`rigid.identify.oil_column`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from rigid.identify.ringing import Ringing

if TYPE_CHECKING:  # pragma: no cover
    from rigid.identify._forced import Step
    from rigid.identify._spectra_peaks import Peak
    from rigid.identify.spectra import InstantaneousFrequency
    from rigid.io import SweepLog

__all__ = ["IntegratedPeak", "PeakSearch", "find_peak", "has_pressures", "pooled_sets", "PRESSURES", "NO_PRESSURES"]

FloatArray = npt.NDArray[np.float64]

#: chamber pressure channels of a 2-DoF and of a 1-DoF log
PRESSURES = {2: ("p_left_a", "p_left_b", "p_right_a", "p_right_b"), 1: ("p_a", "p_b")}
NO_PRESSURES = ("no chamber pressures in the log ({}): without them there is no oil column to identify "
                "(no bulk modulus, no hydraulic stiffness, no integrated mode)")


@dataclass(frozen=True, slots=True, kw_only=True)
class IntegratedPeak:
    """The 1st integrated mode as a spectral peak of the summed pressure differences, or as
    their free ringing after the friction reversals of a stepped sine.

    ``ringings``: for a ringing, the resolved ringings of each way of fitting them (background
    model, window start; :mod:`rigid.identify.ringing`; ``freq_hz`` is then their damped
    frequency, ``prominence_db`` NaN); empty for a spectral peak.
    """

    log: str
    freq_hz: float
    freq_std_hz: float
    prominence_db: float
    damping_ratio: float | None = None
    ringings: tuple[tuple[Ringing, ...], ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class PeakSearch:
    """What one log's pressures give: the peak, or why there is none (``no_pressures``: the log
    has no chamber pressures at all)."""

    peak: IntegratedPeak | None = None
    why: str | None = None
    no_pressures: bool = False


def has_pressures(log: SweepLog) -> bool:
    """Whether every chamber pressure of the log's kind is present."""
    return all(log.has(n) for n in PRESSURES[log.dof])


def _pressure_sum(log: SweepLog) -> FloatArray:
    """The summed pressure differences P_B - P_A of the cylinders (the oil columns' signal)."""
    if log.dof == 2:
        return np.asarray(log.channel("p_left_b") - log.channel("p_left_a") + log.channel("p_right_b")
                          - log.channel("p_right_a"), dtype=float)
    return np.asarray(log.channel("p_b") - log.channel("p_a"), dtype=float)


def _to_peak(log: SweepLog, peaks: list[Peak]) -> IntegratedPeak:
    p = min(peaks[:3], key=lambda p: p.freq_hz)  # the lowest prominent peak: the 1st integrated mode
    return IntegratedPeak(log=log.name, freq_hz=p.freq_hz, freq_std_hz=p.freq_std_hz, prominence_db=p.prominence_db,
                          damping_ratio=p.damping_ratio)


def _peak_of_steps(log: SweepLog, y: FloatArray, steps: list[Step], reference: FloatArray,
                   f_exc: tuple[float, float], f_min: float, f_max: float) -> PeakSearch:
    """The resonance peak of a stepped-sine (or fixed-frequency) log: every harmonic of each
    step removed first, so that no forced line can be taken for it."""
    from rigid.identify._forced import STEP_TRIM_S, harmonic_free
    from rigid.identify.spectra import spectral_peaks

    rate = log.rate_hz
    r = harmonic_free(y, reference, steps, rate, f_max)
    kept = [s.stop - s.start - 2 * int(round(STEP_TRIM_S * rate)) for s in steps]
    nps = int(min(2.0 * rate, max(min(k for k in kept if k > 0) if any(k > 0 for k in kept) else 0, 0.5 * rate)))
    freqs = sorted({round(s.freq_hz, 3) for s in steps})
    what = (f"{len(freqs)} step frequencies ({freqs[0]:g}-{freqs[-1]:g} Hz)" if len(freqs) > 1
            else f"the excitation frequency {freqs[0]:g} Hz")
    why = (f"the lines of the pressure spectrum above {f_min:.3g} Hz are harmonics of {what} (forced lines); "
           "once they are removed no resonance remains: log the entrance flows (continuity fit) or sweep "
           "as a chirp")
    peaks = (spectral_peaks(r, rate, f_exc_hz=f_exc, n_harmonics=1, f_min_hz=f_min, f_max_hz=f_max, nperseg=nps)
             if r.size >= 4 * nps else [])
    ring = _ringing_peak(log, y, steps, reference, f_min, f_max)
    if peaks and ring is not None:
        return PeakSearch(peak=_better_of(_to_peak(log, peaks), ring))
    if peaks or ring is not None:
        return PeakSearch(peak=_to_peak(log, peaks) if peaks else ring)
    return PeakSearch(why=why.replace("no resonance remains", "no resonance remains and no free ringing after the "
                                      "reversals is resolved"))


def _better_of(spectral: IntegratedPeak, ring: IntegratedPeak) -> IntegratedPeak:
    """Of a stepped sine's two routes to the integrated mode (a peak of the harmonic-free
    residual's spectrum, the free ringing of each step's average cycle) the one with the smaller
    error; where they disagree beyond 3 combined standard errors, its error is widened by half
    their difference."""
    best, other = (ring, spectral) if ring.freq_std_hz <= spectral.freq_std_hz else (spectral, ring)
    gap = abs(best.freq_hz - other.freq_hz)
    if gap > 3.0 * math.hypot(best.freq_std_hz, other.freq_std_hz):
        best = replace(best, freq_std_hz=math.hypot(best.freq_std_hz, 0.5 * gap))
    return best


def _ringing_peak(log: SweepLog, y: FloatArray, steps: list[Step], reference: FloatArray, f_min: float,
                  f_max: float) -> IntegratedPeak | None:
    """The oil column's free ringing after the friction reversals of each step, with both
    background models of the fit and two window starts (:func:`rigid.identify.ringing.step_ringings`),
    or None when one of them leaves too few agreeing ringings."""
    from rigid.identify.ringing import RING_DELAY_LATE_S, RING_DELAY_S, pooled_ringing, ringings_by_way

    z = 0.5 * (log.channel("z_left") + log.channel("z_right")) if log.dof == 2 else log.channel("z")
    ways = [(forced, delay) for forced in (False, True) for delay in (RING_DELAY_S, RING_DELAY_LATE_S)]
    sets = tuple(tuple(r) for r in ringings_by_way(y, z, reference, steps, log.rate_hz, (f_min, f_max), ways))
    if any(pooled_ringing(r) is None for r in sets):
        return None
    f, std, zeta = pooled_sets(sets)
    return IntegratedPeak(log=log.name, freq_hz=f, freq_std_hz=std, prominence_db=float("nan"),
                          damping_ratio=zeta, ringings=sets)


def pooled_sets(sets: tuple[tuple[Ringing, ...], ...]) -> tuple[float, float, float]:
    """(damped frequency, std, damping ratio) of ringings fitted several ways (background
    models, window starts): the mean of the pooled values, the largest pooled std and half
    their spread combined."""
    from rigid.identify.ringing import pooled_ringing

    pooled = [pooled_ringing(r) for r in sets]
    ok = [p for p in pooled if p is not None]
    f = [p[0] for p in ok]
    std = math.hypot(max(p[1] for p in ok), 0.5 * (max(f) - min(f)))
    return float(np.mean(f)), std, float(np.mean([p[2] for p in ok]))


def find_peak(log: SweepLog, f_exc: tuple[float, float], command_steps: tuple[Step, ...] | None = None,
              command_frequency: InstantaneousFrequency | None = None) -> PeakSearch:
    """The 1st integrated mode as a pressure-spectrum peak that is not a forced line, or the reason
    (``command_steps``: the command's steps when the preparation has found them already;
    ``command_frequency``: the command's instantaneous frequency when the caller has it)."""
    from rigid.identify._forced import excitation_period, excitation_steps, forced_line
    from rigid.identify._spectra_peaks import noise_prominence_db
    from rigid.identify.spectra import spectral_peaks

    if not has_pressures(log):
        return PeakSearch(why=NO_PRESSURES.format(", ".join(PRESSURES[log.dof])), no_pressures=True)
    y = _pressure_sum(log)
    if y.size < 4 * log.rate_hz:
        return PeakSearch(why="the log is shorter than 4 s: too short for a pressure spectrum")
    lo, hi = f_exc
    f_min, f_max = max(3.2 * hi, 10.0), 0.45 * log.rate_hz
    cmd = log.command("left") if log.dof == 2 else log.command()
    if command_steps is not None:
        steps = list(command_steps)
    else:
        steps = excitation_steps(cmd, log.rate_hz, inst=command_frequency)[0] if cmd is not None else []
    if steps and cmd is not None:
        return _peak_of_steps(log, y, steps, cmd, (lo, hi), f_min, f_max)
    period = excitation_period(cmd, log.rate_hz) if cmd is not None else None
    if period is not None:
        # a periodic excitation's response is periodic: its spectrum is lines on the 1/T grid
        # (harmonics and intermodulation of every frequency it holds), finer than the spectral
        # resolution; no peak can be told apart from a forced line
        return PeakSearch(why=(
            f"the excitation repeats every {period:.3g} s (a multisine): its pressure spectrum consists of "
            f"forced lines on a {1 / period:.3g} Hz grid (harmonics and intermodulation of every frequency "
            "it holds), and no peak can be told apart from them: log the entrance flows (continuity fit) "
            "or sweep as a chirp"))
    f_inst = _excitation_frequency(cmd, log.rate_hz, command_frequency)
    top = sweep_top_hz(f_inst)
    if top is not None and top > hi:
        hi = top
        f_min = max(3.2 * hi, 10.0)
    # the top end of a harmonic's band (k x the sweep's top frequency, where the sweep stops and
    # the spectrum steps down) is a local maximum that can stand out more than the column's own
    # wide peak beside it: each one found is cut down and the spectrum searched again
    edges: list[float] = []
    why: list[str] = []
    for _ in range(3):
        peaks = spectral_peaks(y, log.rate_hz, f_exc_hz=(lo, hi), n_harmonics=3, f_min_hz=f_min, f_max_hz=f_max,
                               flatten_hz=edges)
        tops = [(p, w) for p in peaks[:3] if (w := band_top(y, f_inst, log.rate_hz, (lo, hi), p, f_min, f_max))]
        if not tops:
            break
        edges += [p.freq_hz for p, _ in tops]
        why += [w for _, w in tops]
    if not peaks:
        return PeakSearch(why="; ".join(why) if why else "no clear integrated-mode peak in the pressure spectra")
    scatter = noise_prominence_db(y.size, log.rate_hz, f_exc_hz=(lo, hi), n_harmonics=3, f_min_hz=f_min,
                                  f_max_hz=f_max, flatten_hz=edges)
    clear = [p for p in peaks if p.prominence_db > scatter]
    if not clear:
        why.append(_scatter_why(peaks[0], scatter, log.duration_s))
        return PeakSearch(why="; ".join(why))
    kept: list[Peak] = []
    for p in clear[:3]:
        w = forced_line(y, f_inst, log.rate_hz, p.freq_hz, p.damping_ratio)
        if w:
            why.append(w)
        else:
            kept.append(p)
    if not kept:
        return PeakSearch(why="; ".join(why))
    return PeakSearch(peak=_to_peak(log, kept))


def _scatter_why(strongest: Peak, scatter_db: float, duration_s: float) -> str:
    """Why no peak of a pressure spectrum is taken for the oil column: none stands out of the
    spectrum's own scatter (:func:`~rigid.identify._spectra_peaks.noise_prominence_db`)."""
    return (f"no peak of the pressure spectrum stands out of its scatter: the strongest, at "
            f"{strongest.freq_hz:.1f} Hz, stands {strongest.prominence_db:.1f} dB out, and on a log of "
            f"{duration_s:.0f} s noise alone makes peaks of up to {scatter_db:.1f} dB; the oil column is not "
            "resolved: log the entrance flows (continuity fit), or a longer sweep, or one with more stroke")


def sweep_top_hz(f_inst: FloatArray | None) -> float | None:
    """The top frequency [Hz] a sweep reaches (the 99.5th percentile of the command's valid
    instantaneous frequency), or None when the excitation is not a sweep (its frequency does not
    move monotonically with time: correlation below 0.95).

    The excitation range of the preparation is read off the command's spectrum, whose window
    weights a short log's ends down: a 10-s 1-7 Hz chirp gave 1.5-5.25 Hz, the search for the
    integrated mode then began inside the 3rd harmonic's band (3-21 Hz) and took a peak at
    18.1 Hz for the column (beta 85 % low at z = -74).
    """
    if f_inst is None:
        return None
    ok = np.isfinite(f_inst)
    if ok.sum() < max(0.5 * f_inst.size, 64):
        return None
    t = np.flatnonzero(ok).astype(float)
    fv = f_inst[ok]
    if not np.ptp(fv) > 0 or abs(float(np.corrcoef(t, fv)[0, 1])) < 0.95:
        return None
    return float(np.percentile(fv, 99.5))


#: a pressure peak this close below k times a sweep's top frequency (k >= 2; up to 1 % above it)
#: may be the top end of the k-th harmonic's band rather than a resonance (:func:`band_top`; the
#: independent simulator's 1-7 Hz plant chirps of 30-130 s: the 5th harmonic's band top, 35 Hz,
#: peaked 1.0-1.9 Hz, 2.7-5.5 %, below it, the nearer the longer the log)
EDGE_RTOL = 0.08
#: the sweep's top end cut off for the test of :func:`band_top` [fraction of the band; at least
#: 10 % of the top frequency, so that the band top moves clear of its window]
EDGE_CUT = 0.15
#: the prominence a peak of the cut log needs for that test [dB] (a band top moved below a
#: resonance stands out less: 3.3-3.6 dB on those chirps)
EDGE_PROMINENCE_DB = 3.0


def band_top(y: FloatArray, f_inst: FloatArray | None, rate_hz: float, f_exc: tuple[float, float], peak: Peak,
             f_min: float, f_max: float) -> str | None:
    """Why the spectral peak ``peak`` of a continuous sweep is the top end of a harmonic's band,
    or None.

    The k-th harmonic of a sweep from ``lo`` to ``hi`` fills the band ``k lo``-``k hi`` and ends
    where the sweep stops: the spectrum steps down at ``k hi``, and below a resonance, where it
    rises towards it, the step is a local maximum (the 5th harmonic's band top of a 1-7 Hz
    chirp stood 12-13 dB out at 33.6-34.0 Hz, more than the column's wide peak at 46.8 Hz beside
    it, and was taken for the column: beta 48 % low).  A peak within :data:`EDGE_RTOL` below
    ``k hi`` is tested by cutting the sweep's top end off (the longest stretch of the log whose
    excitation stays below ``hi - delta``, :data:`EDGE_CUT`): a band top moves down with it to
    ``k (hi - delta)``, a resonance stays where it is (looked for once more with the cut log's
    band top cut down, :func:`~rigid.identify.spectra.spectral_peaks` ``flatten_hz``: a wide
    resonance's peak is hidden beside it as well).  None (the peak kept) when the peak is not
    near a band top, the excitation frequency is unknown, the cut log shows no band top, or the
    peak stays.
    """
    from rigid.identify._spectra_peaks import _longest_run, spectral_peaks

    lo, hi = f_exc
    if f_inst is None or f_inst.size != y.size or not hi > lo > 0:
        return None
    k = int(round(peak.freq_hz / hi))
    if k < 2 or not -EDGE_RTOL <= peak.freq_hz / (k * hi) - 1.0 <= 0.01:
        return None
    delta = max(EDGE_CUT * (hi - lo), 0.1 * hi)
    cut = hi - delta
    if cut < lo + 0.5 * (hi - lo):
        return None
    above = np.isfinite(f_inst) & (f_inst > cut)
    run = _longest_run(~above)
    if run is None or run[1] - run[0] < max(4 * rate_hz, 0.5 * y.size):
        return None
    part = y[run[0]:run[1]]
    def search(flatten: list[float]) -> list[Peak]:
        return spectral_peaks(part, rate_hz, f_exc_hz=(lo, cut), n_harmonics=3, f_min_hz=f_min, f_max_hz=f_max,
                              min_prominence_db=EDGE_PROMINENCE_DB, flatten_hz=flatten)

    found = search([])
    moved = [q for q in found if -EDGE_RTOL <= q.freq_hz / (k * cut) - 1.0 <= 0.01]
    if not moved:
        return None
    # the cut log's own band top of that harmonic may hide a resonance beside it as well
    tol = max(3.0 * peak.freq_std_hz, 0.01 * peak.freq_hz)
    if any(abs(q.freq_hz - peak.freq_hz) <= tol for q in found + search([q.freq_hz for q in moved])):
        return None
    return (f"the line at {peak.freq_hz:.2f} Hz is the top end of the sweep's {k}th harmonic ({k} x {hi:.3g} Hz, "
            f"where the sweep stops): with the sweep cut at {cut:.3g} Hz it moves to {moved[0].freq_hz:.2f} Hz; "
            "not a resonance")


def _excitation_frequency(cmd: FloatArray | None, rate_hz: float, inst: InstantaneousFrequency | None = None
                          ) -> FloatArray | None:
    """The command's instantaneous frequency per sample [Hz] (NaN where invalid), or None
    (``inst``: :func:`~rigid.identify.spectra.instantaneous_frequency` of ``cmd`` when known)."""
    from rigid.exceptions import RigidError
    from rigid.identify.spectra import instantaneous_frequency

    if cmd is None or not np.ptp(cmd) > 0:
        return None
    if inst is None:
        try:
            inst = instantaneous_frequency(cmd, rate_hz)
        except RigidError:
            return None
    return np.where(inst.valid, inst.f_hz, np.nan)

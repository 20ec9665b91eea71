"""Whether the 1-DoF model describes a force log at all: the resonances of its receptance
(:func:`receptance_modes`); a log with more than one gets no mass, stiffness or mode
(:func:`one_dof_misfit`, :func:`misfit_mechanics`); a mode far above the band its force excites
is not read from the log (:func:`unexcited_modes`).  A step of :func:`rigid.identify.identify`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from rigid.identify.containers import Modes
from rigid.identify.mechanics import MechanicsFit
from rigid.identify.modal import null_mode, sorted_modes

if TYPE_CHECKING:  # pragma: no cover
    from rigid.io import SweepLog

__all__ = ["MODE_PEAK_DB", "MODE_COHERENCE", "MODE_BEYOND_BAND", "ForceSpectra", "force_spectra", "receptance_modes",
           "force_band_hz", "one_dof_misfit", "misfit_mechanics", "unexcited_modes"]

#: Welch spectra of a force log: frequencies, the force's auto spectrum, the force-to-displacement
#: cross spectrum, their coherence and the band the force excites (its spectrum within 20 dB of
#: its peak), from :func:`force_spectra`
ForceSpectra = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


#: the receptance peaks counted by :func:`one_dof_misfit` stand out of their surroundings by
#: this much (dB) where the force explains the displacement (coherence) at least this well
MODE_PEAK_DB = 10.0
MODE_COHERENCE = 0.3
#: a force log's mechanical mode is read from the log only up to this multiple of the top of the
#: band its force excites: beyond it the 1-DoF model's sqrt(k/m) is an extrapolation of a
#: quasi-static fit, which the log cannot check (a structure of two masses driven at 0.5-3.5 Hz,
#: modes 11.3 and 22.5 Hz, gave 12.7 +- 0.05 Hz)
MODE_BEYOND_BAND = 2.0


def force_spectra(log: SweepLog) -> ForceSpectra | None:
    """The :data:`ForceSpectra` of a force log; None without a usable force and displacement.
    Computed once per log by :func:`rigid.identify.identify` for the fit-quality steps."""
    from scipy.signal import coherence, csd, welch

    if not (log.has("force") and log.has("z")):
        return None
    f_, z_ = log.channel("force"), log.channel("z")
    rate = log.rate_hz
    nper = int(min(f_.size, max(256, 2 * rate)))
    if f_.size < 256 or np.ptp(f_) <= 0 or np.ptp(z_) <= 0:
        return None
    fr, pff = welch(f_, rate, nperseg=nper)
    _, pfz = csd(f_, z_, rate, nperseg=nper)
    _, coh = coherence(f_, z_, rate, nperseg=nper)
    sel = (fr > 0) & (pff >= 0.01 * np.max(pff[1:]))
    return fr, pff, pfz, coh, sel


def force_band_hz(sp: ForceSpectra | None) -> tuple[float, float] | None:
    """The band a force log's force excites (its Welch spectrum within 20 dB of its peak) [Hz],
    from its :func:`force_spectra`."""
    if sp is None or not np.any(sp[4]):
        return None
    band = sp[0][sp[4]]
    return float(band[0]), float(band[-1])


def receptance_modes(sp: ForceSpectra | None) -> int:
    """Resonances of the receptance (displacement over force) in the band the force excites (its
    spectrum within 20 dB of its peak): the peaks that stand :data:`MODE_PEAK_DB` out of the
    receptance around them where the force explains the displacement (coherence; a sweep's
    Welch coherence is low at a sharp resonance, hence the low floor); ``sp``: the log's
    :func:`force_spectra`."""
    from scipy.signal import find_peaks

    if sp is None:
        return 0
    _, pff, pfz, coh, sel = sp
    if np.count_nonzero(sel) < 5:
        return 0
    from scipy.ndimage import maximum_filter1d

    mag = 20 * np.log10(np.abs(pfz[sel]) / pff[sel] + 1e-300)
    ok = maximum_filter1d(coh[sel], size=5) >= MODE_COHERENCE
    peaks, _ = find_peaks(mag, prominence=MODE_PEAK_DB, distance=3)
    return int(np.count_nonzero(ok[peaks]))


def one_dof_misfit(spectra: Sequence[ForceSpectra | None]) -> str | None:
    """The 1-DoF model m z'' + k z + c z' = F has one resonance at most: why it does not describe
    a force log whose receptance shows two or more in the excitation band (a structure of
    several masses), or None where it may."""
    n = max((receptance_modes(sp) for sp in spectra), default=0)
    if n < 2:
        return None
    return (f"the 1-DoF model does not fit this log ({n} modes in the band): the force-to-displacement response "
            "has more resonances than one mass on a spring can have; a structure of several masses needs a "
            "model of its own")


def misfit_mechanics(fit: MechanicsFit, reason: str) -> MechanicsFit:
    """``fit`` with its mass, stiffness, damping and Coulomb friction not determined for ``reason``."""
    und = {**fit.undetermined, **{c: reason for c in ("m", "k", "c", "Fc")}}
    return replace(fit, undetermined=und, notes=(*fit.notes, reason))


def unexcited_modes(modes: Modes, spectra: Sequence[ForceSpectra | None]) -> tuple[Modes, list[str]]:
    """``modes`` with each mechanical mode of a force log above :data:`MODE_BEYOND_BAND` times
    the top of the band the logs' force excites made null with the reason, and those reasons.

    Below its resonance the 1-DoF model's mass is read from an inertia force that is a small
    part of the spring force, and its mode sqrt(k/m) is the model's extrapolation: right for one
    mass on a spring, wrong for a structure whose modes the force never reached; the log cannot
    tell them apart.  Logs without a force channel are left as they are."""
    bands = [b for b in (force_band_hz(sp) for sp in spectra) if b is not None]
    if not bands:
        return modes, []
    top = max(b[1] for b in bands)
    out, notes = [], []
    for m in modes.mechanical:
        if m.freq_hz is not None and m.freq_hz > MODE_BEYOND_BAND * top:
            why = (f"not determined by this log: the force excites up to {top:.3g} Hz and the 1-DoF model's "
                   f"{m.dof} mode ({m.freq_hz:.3g} Hz) lies beyond {MODE_BEYOND_BAND:g}x that, an extrapolation "
                   "the log cannot check (a structure of several masses has other modes there); excite up to "
                   "the mode to measure it")
            out.append(null_mode("mechanical", m.dof, why, {m.dof: m.excited_by}))
            notes.append(f"mechanical {m.dof} mode {why}")
        else:
            out.append(m)
    return replace(modes, mechanical=sorted_modes(out)), notes

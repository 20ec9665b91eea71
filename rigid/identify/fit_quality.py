"""Whether the 1-DoF model describes a force log at all: the resonances of its receptance
(:func:`receptance_modes`); a log with more than one gets no mass, stiffness or mode
(:func:`one_dof_misfit`, :func:`misfit_mechanics`).  A step of :func:`rigid.identify.identify`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from rigid.identify.mechanics import MechanicsFit

if TYPE_CHECKING:  # pragma: no cover
    from rigid.io import SweepLog

__all__ = ["MODE_PEAK_DB", "MODE_COHERENCE", "receptance_modes", "one_dof_misfit", "misfit_mechanics"]


#: the receptance peaks counted by :func:`one_dof_misfit` stand out of their surroundings by
#: this much (dB) where the force explains the displacement (coherence) at least this well
MODE_PEAK_DB = 10.0
MODE_COHERENCE = 0.3


def receptance_modes(log: SweepLog) -> int:
    """Resonances of the receptance (displacement over force) in the band the force excites (its
    spectrum within 20 dB of its peak): the peaks that stand :data:`MODE_PEAK_DB` out of the
    receptance around them where the force explains the displacement (coherence; a sweep's
    Welch coherence is low at a sharp resonance, hence the low floor)."""
    from scipy.signal import coherence, csd, find_peaks, welch

    if not (log.has("force") and log.has("z")):
        return 0
    f_, z_ = log.channel("force"), log.channel("z")
    rate = log.rate_hz
    nper = int(min(f_.size, max(256, 2 * rate)))
    if f_.size < 256 or np.ptp(f_) <= 0 or np.ptp(z_) <= 0:
        return 0
    fr, pff = welch(f_, rate, nperseg=nper)
    _, pfz = csd(f_, z_, rate, nperseg=nper)
    _, coh = coherence(f_, z_, rate, nperseg=nper)
    sel = (fr > 0) & (pff >= 0.01 * np.max(pff[1:]))
    if np.count_nonzero(sel) < 5:
        return 0
    from scipy.ndimage import maximum_filter1d

    mag = 20 * np.log10(np.abs(pfz[sel]) / pff[sel] + 1e-300)
    ok = maximum_filter1d(coh[sel], size=5) >= MODE_COHERENCE
    peaks, _ = find_peaks(mag, prominence=MODE_PEAK_DB, distance=3)
    return int(np.count_nonzero(ok[peaks]))


def one_dof_misfit(logs: Sequence[SweepLog]) -> str | None:
    """The 1-DoF model m z'' + k z + c z' = F has one resonance at most: why it does not describe
    a force log whose receptance shows two or more in the excitation band (a structure of
    several masses), or None where it may."""
    n = max((receptance_modes(lg) for lg in logs), default=0)
    if n < 2:
        return None
    return (f"the 1-DoF model does not fit this log ({n} modes in the band): the force-to-displacement response "
            "has more resonances than one mass on a spring can have; a structure of several masses needs a "
            "model of its own")


def misfit_mechanics(fit: MechanicsFit, reason: str) -> MechanicsFit:
    """``fit`` with its mass, stiffness, damping and Coulomb friction not determined for ``reason``."""
    und = {**fit.undetermined, **{c: reason for c in ("m", "k", "c", "Fc")}}
    return replace(fit, undetermined=und, notes=(*fit.notes, reason))

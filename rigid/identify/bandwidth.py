"""The common low-pass the equation of motion rests on: a wider one where the viscous/Coulomb
split needs the instants at speed resolved (:func:`split_at_speed`), and the estimate's
sensitivity to it added to its covariance (:func:`cutoff_sensitivity`).  Steps of
:func:`rigid.identify.identify`."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from rigid.exceptions import IdentifiabilityWarning
from rigid.identify._prep import Geometry, LogData, prepare
from rigid.identify.mechanics import MechanicsFit, fit_mechanics

if TYPE_CHECKING:  # pragma: no cover
    from rigid.estimate.result import StateEstimate
    from rigid.io import SweepLog

__all__ = ["AtSpeed", "SPLIT_CUTOFF_FACTORS", "split_at_speed", "cutoff_sensitivity"]


@dataclass(frozen=True, slots=True, kw_only=True)
class AtSpeed:
    """The mechanics and the common low-pass of each log they rest on."""

    mech: MechanicsFit
    cutoffs: list[float]


#: common low-pass cutoffs tried, as multiples of the default, when the viscous/Coulomb split
#: needs the instants at speed resolved (short moves of a pulse or step log)
SPLIT_CUTOFF_FACTORS = (2.0, 4.0, 8.0)


def split_at_speed(mech: MechanicsFit, logs: list[SweepLog], states: list[StateEstimate], data: list[LogData],
                    geo: Geometry, known: dict[str, float], v_s: float | None) -> AtSpeed:
    """Where viscous damping and Coulomb friction are strongly correlated and the default
    low-pass leaves too few instants at speed (the moves of a pulse log last a few samples of
    the decimated log), solve the equations again with a wider common low-pass (2x, 4x, 8x,
    up to 0.4x the sample rate) until the at-speed solution of :func:`fit_mechanics` applies.

    Returns the mechanics and the common low-pass of each log they rest on (the input ones'
    when unchanged); the wider preparations are let go here (long logs: they are large).
    """
    from rigid.identify.mechanics import split_uncertain

    same = [d.cutoff_hz for d in data]
    if not split_uncertain(mech.fit) or mech.split_compared:
        return AtSpeed(mech=mech, cutoffs=same)
    for factor in SPLIT_CUTOFF_FACTORS:
        fcs = [min(factor * d.cutoff_hz, 0.4 * lg.rate_hz) for lg, d in zip(logs, data)]
        if all(fc <= 1.2 * d.cutoff_hz for fc, d in zip(fcs, data)):
            break
        wide = [prepare(lg, st, geo, cutoff_hz=fc, v_s=v_s, include_flows=False, like=d)
                for lg, st, fc, d in zip(logs, states, fcs, data)]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            other = fit_mechanics(wide, geo, known=known, smoothing_m_s=v_s)
        del wide
        if other.split_compared and other.fit.names == mech.fit.names:
            return _agreeing(mech, other, same, fcs)
    return AtSpeed(mech=mech, cutoffs=same)


#: the wider band's fit disagrees with the default band's when the chi-square of their difference
#: (physical columns, in the sum of their covariances) is beyond this upper quantile
BAND_REFUTED_P = 1e-3
#: the note that says the wider band's fit was not kept starts with this
BAND_NOTE = "the fit on a wider common low-pass"


def _agreeing(mech: MechanicsFit, other: MechanicsFit, same: list[float], fcs: list[float]) -> AtSpeed:
    """``other`` (the fit on the wider band) where it agrees with ``mech`` (the default band's),
    else ``mech`` with their difference added to its covariance as a correlated error.

    The wider band is there to resolve short moves; it also admits the band the default one
    leaves out, where a model error of the equation of motion (the estimator's acceleration near
    the Nyquist frequency, an oil column's resonance) is not averaged by the excitation.  Both
    fits estimate the same parameters: beyond the :data:`BAND_REFUTED_P` quantile their
    difference is that error, not noise.  A 25.8-s 6.1-Hz sine at 200 Hz (the oil column near
    45 Hz) gave heave damping -44718 +- 1.3e4 N s/m against 10000 and Coulomb friction 3434 and
    3853 N against 1600 and 1300 at speed on a 75-Hz low-pass (the whole log on it: 2234 +- 1900,
    1897 +- 70 N); the default 18.75-Hz one gives 11897 +- 2900, 1578 +- 140, 1228 +- 69.  The
    20-s load-cell pulse log the wider band is for agrees (chi-square within its quantile).
    """
    from scipy.stats import chi2

    base = mech.with_rest().fit
    names = list(base.names)
    phys = [i for i, n in enumerate(names) if not n.startswith(("F0_", "M0_"))
            and n not in mech.undetermined and n not in other.undetermined]
    d = other.fit.values - base.values
    dp = d[phys]
    stat = float(dp @ np.linalg.pinv((base.cov + other.with_rest().fit.cov)[np.ix_(phys, phys)]) @ dp)
    limit = float(chi2.isf(BAND_REFUTED_P, max(len(phys), 1)))
    if stat <= limit:
        return AtSpeed(mech=other, cutoffs=fcs)
    note = (f"{BAND_NOTE} (to {max(fcs):.3g} Hz, to resolve the instants at speed) disagrees with the default band's "
            f"(chi-square {stat:.3g} > {limit:.3g}): the default band's fit is kept, their difference added to the "
            "errors")
    warnings.warn(note, IdentifiabilityWarning, stacklevel=3)
    return AtSpeed(mech=replace(mech, fit=replace(mech.fit, cov=mech.fit.cov + np.outer(d, d)),
                                notes=(*mech.notes, note)), cutoffs=same)


def cutoff_sensitivity(mech: MechanicsFit, logs: list[SweepLog], states: list[StateEstimate], data: list[LogData],
                        cutoffs: list[float], geo: Geometry, known: dict[str, float]) -> MechanicsFit:
    """Widen the mechanics' covariance by the estimate's sensitivity to the common low-pass.

    With the right model the equation of motion holds at every frequency and the cutoff only
    trades noise for information; where the model misses something (valve or loop dynamics,
    a friction law) the estimate moves with the band it is fitted on.  The equations are
    solved once more with twice the cutoff (``cutoffs``: the ones ``mech`` rests on) and the
    shift is added as a correlated error.
    """
    wide = []
    for lg, st, d, fc in zip(logs, states, data, cutoffs):
        fc2 = min(2.0 * fc, 0.4 * lg.rate_hz)
        if fc2 <= 1.2 * fc:
            return mech
        wide.append(prepare(lg, st, geo, cutoff_hz=fc2, v_s=mech.smoothing_m_s, include_flows=False, like=d))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        other = fit_mechanics(wide, geo, known=known, smoothing_m_s=mech.smoothing_m_s, at_speed=mech.at_speed)
    del wide
    if other.fit.names != mech.fit.names:
        return mech
    dv = other.fit.values - mech.fit.values
    return replace(mech, fit=replace(mech.fit, cov=mech.fit.cov + np.outer(dv, dv)))

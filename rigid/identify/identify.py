"""``identify``: from one or several sweep logs of one rig to modes and parameters.

Steps (docs/design.md section 3), each a named function here: Kalman/RTS states per log
(:func:`_states`) -> one low-pass on both sides (:func:`_prepare`) -> equation-of-motion least
squares, all logs jointly with per-log offsets (:func:`_mechanics`) -> continuity least squares
per cylinder where flows are logged (:func:`_hydraulics`) -> the pressure peak of the integrated
mode per log (:func:`rigid.identify.pressure_peak.find_peak`) -> the oil column and the modes
with delta-method standard errors (:func:`_modal`) -> the parameter table
(:func:`rigid.identify.params.parameter_table`).  What the logs cannot determine is reported as
None with the reason and the remedy.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from rigid.exceptions import IdentifiabilityWarning, IdentificationError
from rigid.identify._prep import Geometry, LogData, geometry_of, prepare
from rigid.identify.areas import AreaCheck, area_problems, check_areas
from rigid.identify.bandwidth import cutoff_sensitivity, split_at_speed
from rigid.identify.containers import CrossCheck, Modes, ReadOnlyMap
from rigid.identify.fit_quality import force_spectra, misfit_mechanics, one_dof_misfit, unexcited_modes
from rigid.identify.hydraulics import SideHydraulics, fit_hydraulics
from rigid.identify.mechanics import MechanicsFit, fit_mechanics
from rigid.identify.modal import mech_vector, mechanical_modes, sides_of, sorted_modes
from rigid.identify.oil_column import BETA_PLAUSIBLE_PA, OilColumn, cross_check, oil_column
from rigid.identify.params import ParameterEstimate, parameter_table, physical_friction
from rigid.identify.pressure_peak import NO_PRESSURES, PRESSURES, IntegratedPeak, PeakSearch, find_peak, has_pressures

if TYPE_CHECKING:  # pragma: no cover
    from rigid.estimate.result import StateEstimate
    from rigid.identify.spectra import InstantaneousFrequency
    from rigid.io import SweepLog

__all__ = ["Identification", "identify", "IntegratedPeak", "state_channels", "has_pressures", "PRESSURES",
           "NO_PRESSURES", "BETA_PLAUSIBLE_PA"]

T = TypeVar("T")


@dataclass(frozen=True, slots=True, kw_only=True)
class Identification:
    """Identified modes and parameters of one rig.

    Attributes
    ----------
    dof : int
    logs : tuple of str
        Names of the logs analysed jointly.
    modes : Modes
        ``modes.mechanical``, ``modes.integrated``: tuples of :class:`IdentifiedMode`,
        ascending (also readable as ``modes["mechanical"]``).
    parameters : Mapping[str, ParameterEstimate]
        Report name -> :class:`ParameterEstimate` (read-only, report order).
    mechanics : MechanicsFit
    hydraulics : Mapping[str, SideHydraulics]
        side -> :class:`SideHydraulics` (empty without flow channels; read-only).
    peaks : tuple of IntegratedPeak
    cross_check : CrossCheck
        Integrated frequency from the continuity fit against the pressure peak.
    oil_column : OilColumn
        The bulk modulus, where it came from, the integrated modes it implies (or the reason).
    notes : tuple of str
        Diagnostics in words (identifiability, collinearity, agreement).
    timings_s : dict
        Wall time of each stage [s]: ``states``, ``prepare``, ``mechanics``, ``hydraulics``,
        ``peaks``, ``modes``.
    area_checks : tuple of AreaCheck
        The dynamic force balance's verdict on each cylinder's piston areas
        (:mod:`rigid.identify.areas`); one that ``contradicts`` is a data problem of the whole
        log (:attr:`area_problems`): every force-derived number is wrong.
    """

    dof: int
    logs: tuple[str, ...]
    modes: Modes
    parameters: Mapping[str, ParameterEstimate]
    mechanics: MechanicsFit
    hydraulics: Mapping[str, SideHydraulics]
    peaks: tuple[IntegratedPeak, ...]
    cross_check: CrossCheck
    geometry: Geometry
    oil_column: OilColumn = field(default_factory=OilColumn)
    notes: tuple[str, ...] = field(default_factory=tuple)
    timings_s: dict[str, float] = field(default_factory=dict)
    area_checks: tuple[AreaCheck, ...] = ()

    @property
    def area_problems(self) -> tuple[str, ...]:
        """The messages of the area checks that found the rig file's piston areas contradicted."""
        return area_problems(self.area_checks)

    def modes_json(self) -> dict[str, list[dict[str, Any]]]:
        return self.modes.to_json()

    def parameters_json(self) -> dict[str, dict[str, Any]]:
        return {k: p.to_json() for k, p in self.parameters.items()}

    def conf_int(self, alpha: float = 0.05) -> dict[str, tuple[float, float] | None]:
        from scipy.stats import norm

        z = float(norm.ppf(1 - alpha / 2))
        return {k: (p.value - z * p.std, p.value + z * p.std) if p.value is not None and p.std is not None else None
                for k, p in self.parameters.items()}

    def summary(self) -> str:
        lines = [f"Identification of {', '.join(self.logs)} ({self.dof}-DoF)"]
        for kind in ("mechanical", "integrated"):
            for i, m in enumerate(self.modes[kind], 1):
                if m.freq_hz is None:
                    lines.append(f"  {kind} {i} ({m.dof}): not determined - {m.reason}")
                else:
                    lines.append(f"  {kind} {i} ({m.dof}): {m.freq_hz:.3f} +- {m.freq_std_hz or 0.0:.2g} Hz"
                                 + (f", zeta {m.damping_ratio:.3f}" if m.damping_ratio is not None else ""))
        for p in self.parameters.values():
            lines.append("  " + p.line())
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


@dataclass(frozen=True, slots=True, kw_only=True)
class _Rig:
    """What the first log's rig file and the logs' channels allow."""

    geo: Geometry
    known: dict[str, float]
    volumes: bool
    pressures: bool

    def flows(self, log: SweepLog) -> bool:
        """Whether the continuity fit runs on ``log``."""
        return bool(log.has_flows and self.volumes and self.pressures)


@dataclass(frozen=True, slots=True, kw_only=True)
class _Prepared:
    """The low-passed regression data of every log, and of the logs with flows."""

    data: list[LogData]
    flows: list[LogData]


@dataclass(frozen=True, slots=True, kw_only=True)
class _Mechanics:
    """The equation-of-motion fit and its notes."""

    fit: MechanicsFit
    notes: list[str]


@dataclass(frozen=True, slots=True, kw_only=True)
class _Peaks:
    """The pressure peak of each log that has one; why none has, where none has."""

    peaks: tuple[IntegratedPeak, ...]
    miss: PeakSearch | None
    durations_s: Mapping[str, float] = field(default_factory=dict)  # each log's length by name


@dataclass(frozen=True, slots=True, kw_only=True)
class _Modal:
    """Modes, the oil column, the cross-check of its two routes and their notes."""

    modes: Modes
    column: OilColumn
    cross: CrossCheck
    notes: list[str]


def _as_list(x: T | Sequence[T]) -> list[T]:
    return list(x) if isinstance(x, (list, tuple)) else [x]  # type: ignore[list-item]


def identify(logs: SweepLog | Sequence[SweepLog], *, states: StateEstimate | Sequence[StateEstimate] | None = None,
             cutoff_hz: float | None = None, smoothing_m_s: float | None = None,
             command_frequencies: Sequence[InstantaneousFrequency | None] | None = None) -> Identification:
    """Identify modes and parameters from one or several logs of one rig.

    Parameters
    ----------
    logs : SweepLog or sequence of SweepLog
        Logs of the same rig (a heave and a pitch sweep, several strokes, ...).  The rig
        description (areas, arms, chamber volumes, ``[known]``) is taken from the first log.
    states : StateEstimate or sequence, optional
        Precomputed :func:`rigid.estimate.estimate_states` results (same order).
    cutoff_hz : float, optional
        The common low-pass; default 3x the highest excitation frequency.
    smoothing_m_s : float, optional
        Velocity scale v_s of the Coulomb regressor tanh(v / v_s) [m/s].  Default: profiled
        over :data:`rigid.identify._prep.V_S_GRID_M_S` (best weighted residual), the grid's
        resolution propagated into the standard errors.
    command_frequencies : sequence, optional
        The instantaneous frequency of each log's command when the caller has it already
        (:func:`rigid.identify.response.command_frequency`, same order; None entries are computed).

    Returns
    -------
    Identification
    """
    lgs: list[SweepLog] = _as_list(logs)
    insts: list[InstantaneousFrequency | None] = (list(command_frequencies) if command_frequencies is not None
                                                  else [None] * len(lgs))
    rig = _rig(lgs)
    geo = rig.geo
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    sts = _states(lgs, states, rig)
    t0 = _lap(timings, "states", t0)
    prep = _prepare(lgs, sts, rig, cutoff_hz, smoothing_m_s, insts)
    t0 = _lap(timings, "prepare", t0)
    mech = _mechanics(lgs, sts, prep.data, rig, cutoff_hz, smoothing_m_s)
    fspec = [force_spectra(lg) for lg in lgs] if geo.dof == 1 else []
    misfit = one_dof_misfit(fspec) if geo.dof == 1 else None
    if misfit is not None:
        mech = _Mechanics(fit=misfit_mechanics(mech.fit, misfit), notes=[*mech.notes, misfit])
    areas = check_areas(prep.data, geo, mech.fit)
    t0 = _lap(timings, "mechanics", t0)
    hyd = _hydraulics(prep.flows, geo)
    t0 = _lap(timings, "hydraulics", t0)
    found = _peaks(lgs, prep.data, insts)
    t0 = _lap(timings, "peaks", t0)
    modal = _modal(mech.fit, hyd, found, geo)
    if geo.dof == 1:
        modes, beyond = unexcited_modes(modal.modes, fspec)
        modal = _Modal(modes=modes, column=modal.column, cross=modal.cross, notes=modal.notes + beyond)
    table = physical_friction(parameter_table(mech.fit, hyd, geo, modal.column, has_flows=bool(prep.flows),
                                              volumes=rig.volumes))
    notes = list(area_problems(areas)) + mech.notes + modal.notes + list(table.notes)
    _lap(timings, "modes", t0)
    for n_ in notes:
        warnings.warn(n_, IdentifiabilityWarning, stacklevel=2)
    return Identification(dof=geo.dof, logs=tuple(lg.name for lg in lgs), modes=modal.modes,
                          parameters=ReadOnlyMap(table.parameters), mechanics=mech.fit, hydraulics=ReadOnlyMap(hyd),
                          peaks=found.peaks, cross_check=modal.cross, oil_column=modal.column, geometry=geo,
                          notes=tuple(notes), timings_s=timings, area_checks=areas)


def _rig(logs: list[SweepLog]) -> _Rig:
    """The rig of the logs (from the first one's rig file); refuses none or a mix of rigs."""
    if not logs:
        raise IdentificationError("no log to identify")
    if len({lg.dof for lg in logs}) > 1:
        raise IdentificationError("the logs mix 1-DoF and 2-DoF rigs; analyse them separately")
    geo = geometry_of(logs[0])
    known = dict(logs[0].rig.known) if logs[0].rig is not None else {}
    volumes = geo.volumes_known
    return _Rig(geo=geo, known=known, volumes=volumes, pressures=all(has_pressures(lg) for lg in logs))


def _states(logs: list[SweepLog], states: StateEstimate | Sequence[StateEstimate] | None, rig: _Rig
            ) -> list[StateEstimate]:
    """The given smoothed states, else estimated here (the channels :func:`state_channels` names)."""
    from rigid.estimate import estimate_states

    if states is not None:
        return _as_list(states)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return [estimate_states(lg, channels=state_channels(lg, flows=rig.flows(lg))) for lg in logs]


def _prepare(logs: list[SweepLog], states: list[StateEstimate], rig: _Rig, cutoff_hz: float | None,
             v_s: float | None, insts: list[InstantaneousFrequency | None]) -> _Prepared:
    """Each log low-passed into its regression columns (flows where the continuity fit runs)."""
    data: list[LogData] = []
    flows: list[LogData] = []
    for lg, st, inst in zip(logs, states, insts):
        d = prepare(lg, st, rig.geo, cutoff_hz=cutoff_hz, v_s=v_s, include_flows=rig.flows(lg),
                    command_frequency=inst)
        _require_finite(d)
        data.append(d)
        if rig.flows(lg):
            flows.append(d)
    return _Prepared(data=data, flows=flows)


def _mechanics(logs: list[SweepLog], states: list[StateEstimate], data: list[LogData], rig: _Rig,
               cutoff_hz: float | None, v_s: float | None) -> _Mechanics:
    """The equation-of-motion fit (at speed with a wider low-pass where the viscous/Coulomb
    split needs it, widened by its sensitivity to the low-pass when that is the default)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentifiabilityWarning)
        mech = fit_mechanics(data, rig.geo, known=rig.known, smoothing_m_s=v_s)
    notes = [str(w.message) for w in caught]
    if cutoff_hz is None:
        first = mech
        split = split_at_speed(mech, logs, states, data, rig.geo, rig.known, v_s)
        mech = split.mech
        if mech is not first:
            notes = [n_ for n_ in notes if n_ not in first.notes] + list(mech.notes)
        mech = cutoff_sensitivity(mech, logs, states, data, split.cutoffs, rig.geo, rig.known)
    return _Mechanics(fit=mech.with_rest(), notes=notes)


def _hydraulics(flows: list[LogData], geo: Geometry) -> dict[str, SideHydraulics]:
    """The continuity fit of each cylinder (none without flows)."""
    return {side: fit_hydraulics(flows, geo, side) for side in sides_of(geo.dof)} if flows else {}


def _peaks(logs: list[SweepLog], data: list[LogData], insts: list[InstantaneousFrequency | None]) -> _Peaks:
    """The integrated-mode peak of each log's pressures; the first reason where no log has one."""
    found = [find_peak(lg, d.f_exc_hz, d.command_steps, inst) for lg, d, inst in zip(logs, data, insts)]
    peaks = tuple(f.peak for f in found if f.peak is not None)
    miss = next((f for f in found if f.why is not None), None) if not peaks else None
    return _Peaks(peaks=peaks, miss=miss, durations_s={lg.name: lg.duration_s for lg in logs})


def _modal(mech: MechanicsFit, hyd: Mapping[str, SideHydraulics], found: _Peaks, geo: Geometry) -> _Modal:
    """Mechanical modes, the oil column (bulk modulus and integrated modes) and the cross-check
    of the continuity fit against the pressure peak."""
    mv = mech_vector(mech, geo)
    column = oil_column(mech, mv, hyd, found.peaks, found.miss)
    cross = cross_check(column, hyd, mv, found.durations_s)
    modes = Modes(mechanical=sorted_modes(mechanical_modes(mech, mv)), integrated=column.integrated)
    return _Modal(modes=modes, column=column, cross=cross,
                  notes=list(column.notes) + ([cross.note] if cross.note is not None else []))


def state_channels(log: SweepLog, *, flows: bool) -> list[str]:
    """The channels identification needs smoothed: displacements (velocity, acceleration) and,
    for the continuity fit, the pressures (their rates).  Forces, pressures in the equation of
    motion and flows are used raw (through the common low-pass only).  The shared rule
    :func:`rigid.estimate.analysis_channels`."""
    from rigid.estimate import analysis_channels

    return analysis_channels(log, flows=flows)


def _lap(timings: dict[str, float], name: str, t0: float) -> float:
    t = time.perf_counter()
    timings[name] = t - t0
    return t


def _require_finite(d: LogData) -> None:
    """Refuse a log whose regression columns are not finite (IdentificationError, not a NaN fit)."""
    bad = [k for k, v in d.cols.items() if not np.all(np.isfinite(v))]
    if bad:
        raise IdentificationError(f"{d.name}: the regression columns {', '.join(bad)} are not finite; a sensor "
                                  "channel carries NaN or infinite values: repair or cut that span of the log")

"""``identify``: from one or several sweep logs of one rig to modes and parameters.

Steps (docs/design.md section 3): Kalman/RTS states per log -> one low-pass on both sides ->
equation-of-motion least squares (all logs jointly, per-log offsets) -> continuity least
squares per cylinder where flows are logged -> spectral peaks of the pressures (the
integrated mode) -> modes with delta-method standard errors.  What the logs cannot determine
is reported as None with the reason and the remedy.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from rigid.exceptions import IdentifiabilityWarning, IdentificationError
from rigid.identify._prep import Geometry, LogData, geometry_of, prepare
from rigid.identify.containers import Modes, ReadOnlyMap
from rigid.identify.hydraulics import SideHydraulics, fit_hydraulics
from rigid.identify.mechanics import AT_SPEED_NOTE, MechanicsFit, fit_mechanics
from rigid.identify.modal import IdentifiedMode, hydraulic_matrix, solve_modes
from rigid.identify.params import ParameterEstimate, parameter_table
from rigid.model import hydraulic_stiffness

if TYPE_CHECKING:  # pragma: no cover
    from rigid.estimate.result import StateEstimate
    from rigid.identify.spectra import InstantaneousFrequency
    from rigid.io import SweepLog

__all__ = ["Identification", "identify", "IntegratedPeak"]


@dataclass(frozen=True, slots=True, kw_only=True)
class IntegratedPeak:
    """The 1st integrated mode as a spectral peak of the summed pressure differences, or as
    their free ringing after the friction reversals of a stepped sine.

    ``ringings``: for a ringing, the resolved ringings of each way of fitting them (background
    model, window start;
    :mod:`rigid.identify.ringing`; ``freq_hz`` is then their damped frequency, ``prominence_db``
    NaN); empty for a spectral peak.
    """

    log: str
    freq_hz: float
    freq_std_hz: float
    prominence_db: float
    damping_ratio: float | None = None
    ringings: tuple[tuple[Any, ...], ...] = ()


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
    cross_check : Mapping
        Integrated frequency from the continuity fit against the spectral peak (read-only).
    notes : tuple of str
        Diagnostics in words (identifiability, collinearity, agreement).
    timings_s : dict
        Wall time of each stage [s]: ``states``, ``prepare``, ``mechanics``, ``hydraulics``,
        ``peaks``, ``modes``.
    """

    dof: int
    logs: tuple[str, ...]
    modes: Modes
    parameters: Mapping[str, ParameterEstimate]
    mechanics: MechanicsFit
    hydraulics: Mapping[str, SideHydraulics]
    peaks: tuple[IntegratedPeak, ...]
    cross_check: Mapping[str, object]
    geometry: Geometry
    notes: tuple[str, ...] = field(default_factory=tuple)
    timings_s: dict = field(default_factory=dict)

    def modes_json(self) -> dict:
        return self.modes.to_json()

    def parameters_json(self) -> dict:
        return {k: p.to_json() for k, p in self.parameters.items()}

    def conf_int(self, alpha: float = 0.05) -> dict[str, tuple[float, float] | None]:
        from scipy.stats import norm

        z = norm.ppf(1 - alpha / 2)
        return {k: (p.value - z * p.std, p.value + z * p.std) if p.value is not None and p.std is not None else None
                for k, p in self.parameters.items()}

    def summary(self) -> str:
        lines = [f"Identification of {', '.join(self.logs)} ({self.dof}-DoF)"]
        for kind in ("mechanical", "integrated"):
            for i, m in enumerate(self.modes[kind], 1):
                if m.freq_hz is None:
                    lines.append(f"  {kind} {i} ({m.dof}): not determined - {m.reason}")
                else:
                    lines.append(f"  {kind} {i} ({m.dof}): {m.freq_hz:.3f} +- {m.freq_std_hz:.2g} Hz"
                                 + (f", zeta {m.damping_ratio:.3f}" if m.damping_ratio is not None else ""))
        for k, p in self.parameters.items():
            lines.append("  " + p.line())
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def _as_list(x: Any) -> list[Any]:
    return list(x) if isinstance(x, (list, tuple)) else [x]


#: chamber pressure channels of a 2-DoF and of a 1-DoF log
PRESSURES = {2: ("p_left_a", "p_left_b", "p_right_a", "p_right_b"), 1: ("p_a", "p_b")}
NO_PRESSURES = ("no chamber pressures in the log ({}): without them there is no oil column to identify "
                "(no bulk modulus, no hydraulic stiffness, no integrated mode)")
#: a bulk modulus from a spectral peak outside this range [Pa] is not an oil column's: the peak
#: is then not taken for the integrated mode (mineral oils 1.4-1.8 GPa; hoses, entrained air and
#: soft seals bring the effective value down, rarely below a tenth of that)
BETA_PLAUSIBLE_PA = (1.0e8, 3.0e9)


def has_pressures(log) -> bool:  # noqa: ANN001 - SweepLog
    """Whether every chamber pressure of the log's kind is present."""
    return all(log.has(n) for n in PRESSURES[log.dof])


def _pressure_sum(log) -> np.ndarray:  # noqa: ANN001 - SweepLog
    """The summed pressure differences P_B - P_A of the cylinders (the oil columns' signal)."""
    if log.dof == 2:
        return (log.channel("p_left_b") - log.channel("p_left_a") + log.channel("p_right_b")
                - log.channel("p_right_a"))
    return log.channel("p_b") - log.channel("p_a")


def _to_peak(log, peaks: list) -> IntegratedPeak:  # noqa: ANN001
    p = min(peaks[:3], key=lambda p: p.freq_hz)  # the lowest prominent peak: the 1st integrated mode
    return IntegratedPeak(log=log.name, freq_hz=p.freq_hz, freq_std_hz=p.freq_std_hz, prominence_db=p.prominence_db,
                          damping_ratio=p.damping_ratio)


def _peak_of_steps(log, y: np.ndarray, steps: list, reference: np.ndarray, f_exc: tuple[float, float],  # noqa: ANN001
                   f_min: float, f_max: float) -> tuple[IntegratedPeak | None, str | None]:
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
        return _better_of(_to_peak(log, peaks), ring), None
    if peaks or ring is not None:
        return (_to_peak(log, peaks) if peaks else ring), None
    return None, why.replace("no resonance remains", "no resonance remains and no free ringing after the "
                             "reversals is resolved")


def _better_of(spectral: IntegratedPeak, ring: IntegratedPeak) -> IntegratedPeak:
    """Of a stepped sine's two routes to the integrated mode (a peak of the harmonic-free
    residual's spectrum, the free ringing of each step's average cycle) the one with the smaller
    error; where they disagree beyond 3 combined standard errors, its error is widened by half
    their difference."""
    from dataclasses import replace

    best, other = (ring, spectral) if ring.freq_std_hz <= spectral.freq_std_hz else (spectral, ring)
    gap = abs(best.freq_hz - other.freq_hz)
    if gap > 3.0 * math.hypot(best.freq_std_hz, other.freq_std_hz):
        best = replace(best, freq_std_hz=math.hypot(best.freq_std_hz, 0.5 * gap))
    return best


def _ringing_peak(log, y: np.ndarray, steps: list, reference: np.ndarray, f_min: float,  # noqa: ANN001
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
    f, std, zeta = _pooled_sets(sets)
    return IntegratedPeak(log=log.name, freq_hz=f, freq_std_hz=std, prominence_db=float("nan"),
                          damping_ratio=zeta, ringings=sets)


def _pooled_sets(sets: tuple[tuple[Any, ...], ...]) -> tuple[float, float, float]:
    """(damped frequency, std, damping ratio) of ringings fitted several ways (background
    models, window starts): the mean of the pooled values, the largest pooled std and half
    their spread combined."""
    from rigid.identify.ringing import pooled_ringing

    pooled = [pooled_ringing(r) for r in sets]
    ok = [p for p in pooled if p is not None]
    f = [p[0] for p in ok]
    std = math.hypot(max(p[1] for p in ok), 0.5 * (max(f) - min(f)))
    return float(np.mean(f)), std, float(np.mean([p[2] for p in ok]))


def _peak(log, f_exc: tuple[float, float], command_steps: tuple | None = None,  # noqa: ANN001
          command_frequency: InstantaneousFrequency | None = None) -> tuple[IntegratedPeak | None, str | None]:
    """The 1st integrated mode as a pressure-spectrum peak that is not a forced line, or the reason
    (``command_steps``: the command's steps when the preparation has found them already;
    ``command_frequency``: the command's instantaneous frequency when the caller has it)."""
    from rigid.identify._forced import excitation_period, excitation_steps, forced_line
    from rigid.identify.spectra import spectral_peaks

    if not has_pressures(log):
        return None, NO_PRESSURES.format(", ".join(PRESSURES[log.dof]))
    y = _pressure_sum(log)
    if y.size < 4 * log.rate_hz:
        return None, "the log is shorter than 4 s: too short for a pressure spectrum"
    lo, hi = f_exc
    f_min, f_max = max(3.2 * hi, 10.0), 0.45 * log.rate_hz
    cmd = log.command("left") if log.dof == 2 else log.command()
    if command_steps is not None:
        steps = list(command_steps)
    else:
        steps, _ = excitation_steps(cmd, log.rate_hz, inst=command_frequency) if cmd is not None else ([], None)
    if steps:
        return _peak_of_steps(log, y, steps, cmd, (lo, hi), f_min, f_max)
    period = excitation_period(cmd, log.rate_hz) if cmd is not None else None
    if period is not None:
        # a periodic excitation's response is periodic: its spectrum is lines on the 1/T grid
        # (harmonics and intermodulation of every frequency it holds), finer than the spectral
        # resolution; no peak can be told apart from a forced line
        return None, (f"the excitation repeats every {period:.3g} s (a multisine): its pressure spectrum consists of "
                      f"forced lines on a {1 / period:.3g} Hz grid (harmonics and intermodulation of every frequency "
                      "it holds), and no peak can be told apart from them: log the entrance flows (continuity fit) "
                      "or sweep as a chirp")
    peaks = spectral_peaks(y, log.rate_hz, f_exc_hz=(lo, hi), n_harmonics=3, f_min_hz=f_min, f_max_hz=f_max)
    if not peaks:
        return None, "no clear integrated-mode peak in the pressure spectra"
    f_inst = _excitation_frequency(cmd, log.rate_hz, command_frequency)
    why: list[str] = []
    kept: list = []
    for p in peaks[:3]:
        w = forced_line(y, f_inst, log.rate_hz, p.freq_hz, p.damping_ratio)
        (why if w else kept).append(w or p)
    if not kept:
        return None, "; ".join(why)
    return _to_peak(log, kept), None


def _excitation_frequency(cmd: np.ndarray | None, rate_hz: float, inst: InstantaneousFrequency | None = None
                          ) -> np.ndarray | None:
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
    from rigid.estimate import estimate_states

    logs = _as_list(logs)
    if not logs:
        raise IdentificationError("no log to identify")
    dofs = {lg.dof for lg in logs}
    if len(dofs) > 1:
        raise IdentificationError("the logs mix 1-DoF and 2-DoF rigs; analyse them separately")
    geo = geometry_of(logs[0])
    known = dict(logs[0].rig.known) if logs[0].rig is not None else {}
    volumes = geo.volume_left_m3 is not None and (geo.dof == 1 or geo.volume_right_m3 is not None)
    pressures = all(has_pressures(lg) for lg in logs)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    if states is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            states = [estimate_states(lg, channels=state_channels(lg, flows=lg.has_flows and volumes and pressures))
                      for lg in logs]
    states = _as_list(states)
    t0 = _lap(timings, "states", t0)
    insts = list(command_frequencies) if command_frequencies is not None else [None] * len(logs)
    data: list[LogData] = []
    flows: list[LogData] = []
    for lg, st, inst in zip(logs, states, insts):
        use_flows = lg.has_flows and volumes and pressures
        d = prepare(lg, st, geo, cutoff_hz=cutoff_hz, v_s=smoothing_m_s, include_flows=use_flows,
                    command_frequency=inst)
        _require_finite(d)
        data.append(d)
        if use_flows:
            flows.append(d)
    t0 = _lap(timings, "prepare", t0)
    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentifiabilityWarning)
        mech = fit_mechanics(data, geo, known=known, smoothing_m_s=smoothing_m_s)
    notes += [str(w.message) for w in caught]
    if cutoff_hz is None:
        first = mech
        mech, cutoffs = _split_at_speed(mech, logs, states, data, geo, known, smoothing_m_s)
        if mech is not first:
            notes = [n_ for n_ in notes if n_ not in first.notes] + list(mech.notes)
        mech = _cutoff_sensitivity(mech, logs, states, data, cutoffs, geo, known)
    t0 = _lap(timings, "mechanics", t0)
    hyd: dict[str, SideHydraulics] = {}
    sides = ("left", "right") if geo.dof == 2 else ("left",)
    if flows:
        for side in sides:
            hyd[side] = fit_hydraulics(flows, geo, side)
    t0 = _lap(timings, "hydraulics", t0)
    found = [_peak(lg, d.f_exc_hz, d.command_steps, inst) for lg, d, inst in zip(logs, data, insts)]
    peaks = tuple(p for p, _ in found if p is not None)
    peak_why = next((w for p, w in found if w is not None), None) if not peaks else None
    t0 = _lap(timings, "peaks", t0)
    modes, cross, more, beta_why = _modes(mech, hyd, peaks, geo, peak_why=peak_why)
    notes += more
    params = parameter_table(mech, hyd, geo, modes, cross, has_flows=bool(flows), volumes=volumes)
    if beta_why is not None:
        params = _null_hydraulics(params, beta_why)
    params, more = _physical_friction(params)
    notes += more
    _lap(timings, "modes", t0)
    for n_ in notes:
        warnings.warn(n_, IdentifiabilityWarning, stacklevel=2)
    return Identification(dof=geo.dof, logs=tuple(lg.name for lg in logs), modes=modes,
                          parameters=ReadOnlyMap(params), mechanics=mech, hydraulics=ReadOnlyMap(hyd), peaks=peaks,
                          cross_check=ReadOnlyMap(cross), geometry=geo,
                          notes=tuple(notes), timings_s=timings)


#: common low-pass cutoffs tried, as multiples of the default, when the viscous/Coulomb split
#: needs the instants at speed resolved (short moves of a pulse or step log)
SPLIT_CUTOFF_FACTORS = (2.0, 4.0, 8.0)


def _split_at_speed(mech: MechanicsFit, logs: list, states: list, data: list[LogData], geo: Geometry,
                    known: dict[str, float], v_s: float | None) -> tuple[MechanicsFit, list[float]]:
    """Where viscous damping and Coulomb friction are strongly correlated and the default
    low-pass leaves too few instants at speed (the moves of a pulse log last a few samples of
    the decimated log), solve the equations again with a wider common low-pass (2x, 4x, 8x,
    up to 0.4x the sample rate) until the at-speed solution of :func:`fit_mechanics` applies.

    Returns the mechanics and the common low-pass of each log they rest on (the input ones'
    when unchanged); the wider preparations are let go here (long logs: they are large).
    """
    from rigid.identify.mechanics import split_uncertain

    same = [d.cutoff_hz for d in data]
    if not split_uncertain(mech.fit) or any(n.startswith(AT_SPEED_NOTE) for n in mech.notes):
        return mech, same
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
        if any(n.startswith(AT_SPEED_NOTE) for n in other.notes) and other.fit.names == mech.fit.names:
            return other, fcs
    return mech, same


def _cutoff_sensitivity(mech: MechanicsFit, logs: list, states: list, data: list[LogData], cutoffs: list[float],
                        geo: Geometry, known: dict[str, float]) -> MechanicsFit:
    """Widen the mechanics' covariance by the estimate's sensitivity to the common low-pass.

    With the right model the equation of motion holds at every frequency and the cutoff only
    trades noise for information; where the model misses something (valve or loop dynamics,
    a friction law) the estimate moves with the band it is fitted on.  The equations are
    solved once more with twice the cutoff (``cutoffs``: the ones ``mech`` rests on) and the
    shift is added as a correlated error.
    """
    from dataclasses import replace

    wide = []
    for lg, st, d, fc in zip(logs, states, data, cutoffs):
        fc2 = min(2.0 * fc, 0.4 * lg.rate_hz)
        if fc2 <= 1.2 * fc:
            return mech
        wide.append(prepare(lg, st, geo, cutoff_hz=fc2, v_s=mech.smoothing_m_s, include_flows=False, like=d))
    at_speed = any(n.startswith(AT_SPEED_NOTE) for n in mech.notes)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        other = fit_mechanics(wide, geo, known=known, smoothing_m_s=mech.smoothing_m_s, at_speed=at_speed or False)
    del wide
    if other.fit.names != mech.fit.names:
        return mech
    dv = other.fit.values - mech.fit.values
    return replace(mech, fit=replace(mech.fit, cov=mech.fit.cov + np.outer(dv, dv)))


def _lap(timings: dict[str, float], name: str, t0: float) -> float:
    t = time.perf_counter()
    timings[name] = t - t0
    return t


def state_channels(log, *, flows: bool) -> list[str]:  # noqa: ANN001 - SweepLog
    """The channels identification needs smoothed: displacements (velocity, acceleration) and,
    for the continuity fit, the pressures (their rates).  Forces, pressures in the equation of
    motion and flows are used raw (through the common low-pass only).  The shared rule
    :func:`rigid.estimate.analysis_channels`."""
    from rigid.estimate import analysis_channels

    return analysis_channels(log, flows=flows)


def _kh(beta: float, area: float, v0: float) -> float:
    return hydraulic_stiffness(beta, area, v0)


@dataclass(frozen=True, slots=True, kw_only=True)
class _ModalModel:
    """How the identified parameter vector becomes (M, K) on the coordinates the logs excite.

    ``p`` is ``(m, J, k_zz, k_zt, k_tt)`` (2-DoF) or ``(m, k)`` (1-DoF), optionally followed by
    one bulk modulus per side (integrated modes); ``sel`` lists the coordinates kept (0 heave,
    1 pitch).
    """

    geo: Geometry
    sel: tuple[int, ...]
    n_mech: int

    def reduce(self, A: np.ndarray) -> np.ndarray:
        return A[np.ix_(self.sel, self.sel)]

    def mechanical(self, pv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.geo.dof == 1:
            return np.array([[pv[0]]]), np.array([[pv[1]]])
        M = np.diag([pv[0], pv[1] if pv[1] > 0 else 1.0])
        K = np.array([[pv[2], pv[3]], [pv[3], pv[4]]])
        return self.reduce(M), self.reduce(K)

    def hydraulic(self, beta_left: float, beta_right: float) -> np.ndarray:
        """The oil columns' stiffness on the full coordinates (1x1 or 2x2)."""
        g = self.geo
        kl = _kh(beta_left, g.area_left_m2, g.volume_left_m3)
        if g.dof == 1:
            return np.array([[kl]])
        return hydraulic_matrix(kl, _kh(beta_right, g.area_right_m2, g.volume_right_m3), g.arm_left_m, g.arm_right_m)

    def integrated(self, pv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        M, K = self.mechanical(pv[: self.n_mech])
        bl = pv[self.n_mech]
        if self.geo.dof == 1:
            return M, K + _kh(bl, self.geo.area_left_m2, self.geo.volume_left_m3)
        return M, K + self.reduce(self.hydraulic(bl, pv[self.n_mech + 1]))

    def first_integrated_hz(self, p: np.ndarray, beta: float) -> float:
        """The lowest integrated frequency with one bulk modulus on every side [Hz]."""
        import scipy.linalg

        n_sides = 2 if self.geo.dof == 2 else 1
        M, K = self.integrated(np.concatenate([p, [beta] * n_sides]))
        w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
        return float(np.sqrt(max(float(np.min(w2)), 0.0)) / (2 * math.pi))


@dataclass(frozen=True, slots=True, kw_only=True)
class _MechVector:
    """The mechanics' parameter vector for the modes, its covariance and what is excited."""

    p: np.ndarray
    cov: np.ndarray
    heave_ok: bool
    pitch_ok: bool
    model: _ModalModel
    C: np.ndarray
    K_full: np.ndarray
    excited: dict[str, tuple[str, ...]]


def _mech_vector(mech: MechanicsFit, geo: Geometry) -> _MechVector:
    """Values (known or fitted) and covariance of the mass and stiffness columns."""
    dof = geo.dof
    fit = mech.fit
    names = ["m", "J", "kzz", "kzt", "ktt"] if dof == 2 else ["m", "k"]
    p = np.zeros(len(names))
    cov = np.zeros((len(names), len(names)))
    for i, n in enumerate(names):
        if n in mech.known:
            p[i] = mech.known[n]
        elif n in fit.names:
            p[i] = fit.get(n)[0]
    free = [i for i, n in enumerate(names) if n in fit.names and n not in mech.known]
    idx = [fit.names.index(names[i]) for i in free]
    cov[np.ix_(free, free)] = fit.cov[np.ix_(idx, idx)]
    heave_ok = "m" not in mech.undetermined
    pitch_ok = dof == 2 and "J" not in mech.undetermined
    sel = ((0,) if heave_ok else ()) if dof == 1 else tuple(c for c, ok in ((0, heave_ok), (1, pitch_ok)) if ok)
    model = _ModalModel(geo=geo, sel=sel, n_mech=len(names))
    _, K_, C_ = mech.matrices()
    return _MechVector(p=p, cov=cov, heave_ok=heave_ok, pitch_ok=pitch_ok, model=model,
                       C=model.reduce(C_) if dof == 2 else C_, K_full=K_,
                       excited={k: tuple(v) for k, v in mech.excited_by.items()})


def _null_mode(kind: str, dof: str, reason: str, excited: dict[str, tuple[str, ...]]) -> IdentifiedMode:
    return IdentifiedMode(kind=kind, dof=dof, freq_hz=None, freq_std_hz=None, damping_ratio=None,
                          shape={}, excited_by=excited.get(dof, ()), reason=reason)


def _missing_directions(mech: MechanicsFit, mv: _MechVector, dof: int) -> list[tuple[str, str]]:
    """(direction, reason) for the directions of a 2-DoF rig that the logs do not excite."""
    missing = []
    if dof == 1 and not mv.heave_ok:
        missing.append(("heave", mech.undetermined["m"]))
    if dof == 2 and not mv.heave_ok:
        missing.append(("heave", mech.undetermined["m"]))
    if dof == 2 and not mv.pitch_ok:
        missing.append(("pitch", mech.undetermined["J"]))
    return missing


def _single(mv: _MechVector) -> str:
    return "pitch" if mv.model.sel == (1,) else "heave"


def _mechanical_modes(mech: MechanicsFit, mv: _MechVector, geo: Geometry) -> list[IdentifiedMode]:
    """Eigen-solutions of the identified M, K; null where there is no spring (or no excitation)."""
    out: list[IdentifiedMode] = []
    dof = geo.dof
    if mv.model.sel:
        for m in solve_modes(mv.p, mv.cov, mv.model.mechanical, kind="mechanical", l_ref=geo.l_ref_m,
                             excited_by=mv.excited, C=mv.C, single=_single(mv)):
            kcol = "k" if dof == 1 else ("kzz" if m.dof == "heave" else "ktt")
            kv, ks = mech.value(kcol)
            if kv is None or kv <= 3.0 * (ks or 0.0) or m.freq_hz < 0.05:
                out.append(_null_mode("mechanical", m.dof, (
                    f"no spring stiffness detected ({kcol} = {kv:.4g} +- {ks:.2g}): a rig without springs has no "
                    "mechanical mode" if kv is not None else "stiffness not determined"), mv.excited))
            else:
                if len(mv.model.sel) == 1 and dof == 2:
                    m = _reduced(m, mv.K_full, geo.l_ref_m)
                out.append(m)
    out += [_null_mode("mechanical", d, r, mv.excited) for d, r in _missing_directions(mech, mv, dof)]
    return out


def _undamped_column_hz(mv: _MechVector, peak: IntegratedPeak) -> tuple[float, float] | None:
    """The frequency the peak's oil columns would give without the valve's leak, and its std.

    A real valve's pressure-flow coefficient is a leak in series with the oil spring (a
    Maxwell element: stiffness K_h, relaxation rate a = beta K_c / V): it damps the integrated
    mode and softens it, and the pressure spectrum peaks below the damped mode's natural
    frequency.  From the peak's frequency and its width (damping ratio zeta) the pole is
    ``s = w_n (-zeta + i sqrt(1 - zeta^2))`` with ``w_n = w_peak / sqrt(1 - 2 zeta^2)``; the heave
    characteristic equation ``(m s^2 + c s + k)(s + a) + K_h s = 0`` is linear in (a, K_h) and
    gives the column's own stiffness K_h; the frequency returned is ``sqrt((k + K_h) / m)``
    scaled onto the peak (so the full model's brentq sees it).  Half the correction is added to
    the std (the one-element leak model is a simplification).  Without a resolved width, or
    when the inversion is not physical, the peak frequency is returned as it is.  A free ringing
    (``peak.ringings``) goes to :func:`_ringing_column_hz` (None when its poles are not a leaky
    column's).
    """
    if peak.ringings:
        return _ringing_column_hz(mv, peak)
    f_p, s_p = peak.freq_hz, peak.freq_std_hz
    zeta = peak.damping_ratio
    M, K = mv.model.mechanical(mv.p)
    m, k = float(M[0, 0]), float(K[0, 0])
    c = float(mv.C[0, 0]) if np.all(np.isfinite(mv.C)) else 0.0
    if zeta is None or not 0.0 < zeta < 0.5 or not m > 0:
        return f_p, s_p
    wp = 2 * math.pi * f_p
    wn = wp / math.sqrt(1 - 2 * zeta**2)
    sp = complex(-zeta * wn, wn * math.sqrt(1 - zeta**2))
    P = m * sp * sp + c * sp + k
    try:
        a, kh = np.linalg.solve(np.array([[P.real, sp.real], [P.imag, sp.imag]]), -np.array([(P * sp).real, (P * sp).imag]))
    except np.linalg.LinAlgError:
        return f_p, s_p
    kh0 = m * wp**2 - k
    if not (a >= 0 and kh > 0 and kh0 > 0):
        return f_p, s_p
    f_t = f_p * math.sqrt((k + kh) / (k + kh0))
    return f_t, math.hypot(s_p * f_t / f_p, 0.5 * (f_t - f_p))


def _stroke_factor(geo: Geometry | None, z_m: float) -> float:
    """K_h(0) / K_h(z): the heave columns' stiffness at mid-stroke over the one at displacement
    ``z_m``, each side ``beta A^2 (1 / (V0 - A z) + 1 / (V0 + A z))`` (1 without the geometry)."""
    if geo is None or z_m == 0.0:
        return 1.0
    sides = [(geo.area_left_m2, geo.volume_left_m3)] + ([(geo.area_right_m2, geo.volume_right_m3)] if geo.dof == 2
                                                        else [])
    known = [(float(a), float(v)) for a, v in sides if a is not None and v is not None and v > 0]
    if len(known) < len(sides):
        return 1.0
    at0 = sum(a * a / v for a, v in known)
    atz = sum(a * a / v / max(1.0 - (a * z_m / v) ** 2, 1e-3) for a, v in known)
    return float(at0 / atz)


def _column_of_pole(mv: _MechVector, sp: complex, position_m: float = 0.0) -> float | None:
    """The undamped column frequency [Hz] ``sqrt((k + K_h) / m) / 2 pi`` of a damped integrated
    pole ``sp`` [1/s]: the heave equation ``(m s^2 + c s + k)(s + a) + K_h s = 0`` solved for the
    leak rate a and the column's stiffness K_h (see :func:`_undamped_column_hz`), K_h taken back
    to mid-stroke from the (rms) displacement ``position_m`` it rang at (:func:`_stroke_factor`).
    A pole less damped than the mechanics' own damping allows (a < 0: a tight valve, the damping
    within its error) is taken without a leak, ``K_h = m |sp|^2 - k``; None when no column fits
    (K_h <= 0)."""
    M, K = mv.model.mechanical(mv.p)
    m, k = float(M[0, 0]), float(K[0, 0])
    c = float(mv.C[0, 0]) if np.all(np.isfinite(mv.C)) else 0.0
    if not m > 0:
        return None
    P = m * sp * sp + c * sp + k
    try:
        a, kh = np.linalg.solve(np.array([[P.real, sp.real], [P.imag, sp.imag]]), -np.array([(P * sp).real, (P * sp).imag]))
    except np.linalg.LinAlgError:
        return None
    if a < 0:
        kh = m * abs(sp) ** 2 - k
    kh *= _stroke_factor(getattr(mv.model, "geo", None), position_m)
    if not (kh > 0 and k + kh > 0):
        return None
    return math.sqrt((k + kh) / m) / (2 * math.pi)


def _ringing_column_hz(mv: _MechVector, peak: IntegratedPeak) -> tuple[float, float] | None:
    """The undamped column frequency and its std from free ringings: each ringing's pole turned
    into a column frequency (:func:`_column_of_pole`; the leak differs from step to step, the
    column does not), the median per way of fitting them (background model, window start), the
    mean of those.  The std holds the robust spread over the ringings (over the square root of
    the number of steps), half the spread of the ways and the whole leak correction (the
    one-element leak model is a simplification, and more so here than for a spectral peak: the
    leak grows while the column rings, as the spool opens after the reversal; the mid-stroke
    correction is geometry and adds nothing).  None when most poles are not those of a leaky
    column on the identified mechanics (:func:`_column_of_pole`)."""
    from rigid.identify.ringing import robust_std

    meds, spreads, corrs = [], [], []
    for rings in peak.ringings:
        ft = [(_column_of_pole(mv, r.pole, r.position_rms_m), r) for r in rings]
        ok = [(f, r) for f, r in ft if f is not None]
        if len(ok) < max(len(rings) // 2, 2):
            return None
        f = np.array([f for f, _ in ok])
        n_steps = len({round(r.step_hz, 6) for _, r in ok})
        meds.append(float(np.median(f)))
        spreads.append(robust_std(f) / math.sqrt(n_steps))
        leak = [(_column_of_pole(mv, r.pole) or r.fit.freq_hz) - r.fit.freq_hz for _, r in ok]  # at the pole's place
        corrs.append(float(np.median(leak)))
    f_t = float(np.mean(meds))
    std = math.sqrt(max(spreads) ** 2 + (0.5 * (max(meds) - min(meds))) ** 2 + float(np.mean(corrs)) ** 2)
    own = _pooled_sets(peak.ringings)[1]
    widened = math.sqrt(max(peak.freq_std_hz**2 - own**2, 0.0))  # a disagreement with the spectral route
    return f_t, math.hypot(std, widened * f_t / peak.freq_hz)


def _beta_from_peak(mv: _MechVector, peak: IntegratedPeak) -> tuple[float, float] | None:
    """The bulk modulus whose 1st integrated (heave) frequency, with the identified mechanics,
    is the peak's (corrected for the valve's leak, :func:`_undamped_column_hz`); its error from
    the frequency's by the slope df/dbeta.  None if there is none."""
    from scipy.optimize import brentq

    column = _undamped_column_hz(mv, peak)
    if column is None:
        return None
    f_t, f_std = column

    def gap(beta: float) -> float:
        return mv.model.first_integrated_hz(mv.p, beta) - f_t

    try:
        b0 = brentq(gap, 1e6, 1e12, xtol=1.0, rtol=1e-10)
    except ValueError:
        return None
    h = 1e-4 * b0
    dfdb = (mv.model.first_integrated_hz(mv.p, b0 + h) - mv.model.first_integrated_hz(mv.p, b0 - h)) / (2 * h)
    bstd = abs(f_std / dfdb) if dfdb != 0 else float("inf")
    return float(b0), float(bstd)


def _integrated_modes(mv: _MechVector, geo: Geometry, hyd: Mapping[str, SideHydraulics],
                      betas: dict[str, tuple[float, float]], method: str) -> list[IdentifiedMode]:
    """Eigen-solutions of M, K + K_h with the bulk modulus of each side and its error."""
    sides = ("left", "right") if geo.dof == 2 else ("left",)
    p, model = mv.p, mv.model
    pb = np.concatenate([p, [betas[s][0] for s in sides]])
    cb = np.zeros((pb.size, pb.size))
    cb[: p.size, : p.size] = mv.cov
    for j, s in enumerate(sides):
        cb[p.size + j, p.size + j] = betas[s][1] ** 2
    Mi, _ = model.integrated(pb)
    modes = solve_modes(pb, cb, model.integrated, kind="integrated", l_ref=geo.l_ref_m, excited_by=mv.excited,
                        C=mv.C, single=_single(mv))
    zetas = _integrated_damping(Mi, mv.C, geo, list(model.sel), hyd, betas, [m.freq_hz for m in modes],
                                model.mechanical(p)[1])
    modes = [_with(m, method=method, damping_ratio=z) for m, z in zip(modes, zetas)]
    if len(model.sel) == 1 and geo.dof == 2:
        Kh_full = model.hydraulic(betas["left"][0], betas["right"][0])
        modes = [_reduced(m, mv.K_full + Kh_full, geo.l_ref_m) for m in modes]
    return modes


def _cross_check(peak: IntegratedPeak | None, int_modes: list[IdentifiedMode], hyd: Mapping[str, SideHydraulics],
                 mv: _MechVector | None = None) -> tuple[dict, list[str]]:
    """The 1st integrated (heave) mode from the continuity fit against the pressure peak (a
    free ringing as its undamped column frequency, with ``mv``: its damped frequency is lowered
    by the valve's leak by more than its small error)."""
    from dataclasses import replace

    notes: list[str] = []
    heave_int = [m for m in int_modes if m.dof == "heave" and m.freq_hz is not None]
    if peak is not None and peak.ringings and mv is not None and mv.model.sel:
        column = _ringing_column_hz(mv, peak)
        if column is not None:
            peak = replace(peak, freq_hz=column[0], freq_std_hz=column[1])
    if peak is not None and heave_int and hyd:  # the peak is the 1st integrated (heave) mode
        f_c, s_c = heave_int[0].freq_hz, heave_int[0].freq_std_hz or 0.0
        z = (peak.freq_hz - f_c) / math.hypot(peak.freq_std_hz, s_c) if (peak.freq_std_hz or s_c) else 0.0
        cross = {"integrated_from_continuity_hz": f_c, "integrated_from_continuity_std_hz": s_c,
                 "integrated_peak_hz": peak.freq_hz, "integrated_peak_std_hz": peak.freq_std_hz,
                 "peak_log": peak.log, "difference_hz": peak.freq_hz - f_c, "z": z, "agree": abs(z) < 3}
        if abs(z) >= 3:
            notes.append(f"the 1st integrated mode from the continuity fit ({f_c:.2f} Hz) and the pressure peak "
                         f"({peak.freq_hz:.2f} Hz) disagree (z = {z:.1f}); check chamber_volume_m3 in the rig file")
        return cross, notes
    if peak is not None:
        return {"integrated_peak_hz": peak.freq_hz, "integrated_peak_std_hz": peak.freq_std_hz,
                "peak_log": peak.log}, notes
    return {}, notes


def _sorted(modes: list[IdentifiedMode]) -> tuple[IdentifiedMode, ...]:
    key = {"heave": 0, "pitch": 1}
    return tuple(sorted(modes, key=lambda m: (m.freq_hz is None, m.freq_hz or 0.0, key[m.dof])))


def _peak_beta(mv: _MechVector, peak: IntegratedPeak, sides: tuple[str, ...]
               ) -> tuple[dict[str, tuple[float, float]], str, dict | None, str | None]:
    """The bulk modulus from the pressure peak, if the model prior accepts it: (betas per side,
    method, the cross-check entry, or the reason it is not determined)."""
    bp = _beta_from_peak(mv, peak)
    lo, hi = BETA_PLAUSIBLE_PA
    what = "free ringing of the pressures" if peak.ringings else "pressure peak"
    if bp is None:
        return {}, "", None, (f"the {what} at {peak.freq_hz:.2f} Hz cannot be an integrated mode of the "
                              "identified mechanics; bulk modulus not determined")
    if not lo <= bp[0] <= hi:
        return {}, "", None, (
            f"the {what} at {peak.freq_hz:.2f} Hz would need a bulk modulus of {bp[0]:.3g} Pa, outside the "
            f"range of hydraulic oil columns ({lo:.0e}-{hi:.0e} Pa): it is not taken for the integrated mode; "
            "check chamber_volume_m3 and piston_area_m2, or log the flows")
    method = (f"free ringing at {peak.freq_hz:.2f} Hz after the friction reversals in the pressures of {peak.log}"
              if peak.ringings else f"spectral peak at {peak.freq_hz:.2f} Hz in the pressures of {peak.log}")
    return ({s: bp for s in sides}, method,
            {"value": bp[0], "std": bp[1], "method": method + " (one beta for both sides)"}, None)


def _integrated_why(have_v: bool, peak_why: str | None, beta_why: str | None, mechanics_ok: bool) -> str:
    """Why the integrated modes are not determined."""
    if peak_why is not None and peak_why.startswith("no chamber pressures"):
        return peak_why
    if not have_v:
        return "the rig file gives no chamber volume (chamber_volume_m3)"
    if not mechanics_ok:
        return ("mass and stiffness are not determined, so neither a pressure peak nor the continuity fit can be "
                "turned into an integrated mode")
    return "no flow channels and " + (beta_why or peak_why or "no clear integrated-mode peak in the pressure spectra")


def _modes(mech: MechanicsFit, hyd: Mapping[str, SideHydraulics], peaks: tuple[IntegratedPeak, ...],
           geo: Geometry, *, peak_why: str | None = None) -> tuple[Modes, dict, list[str], str | None]:
    """Mechanical and integrated modes, the bulk modulus from a peak where no flows are logged,
    and the cross-check of the two routes to the integrated mode.

    ``peak_why``: why no log gave a pressure peak.  Returns the modes, the cross-check, notes
    and, when the bulk modulus is not determined, the reason (None otherwise).
    """
    notes: list[str] = []
    beta_why: str | None = None
    dof = geo.dof
    mv = _mech_vector(mech, geo)
    mech_modes = _mechanical_modes(mech, mv, geo)
    sides = ("left", "right") if dof == 2 else ("left",)
    vols = {"left": geo.volume_left_m3, "right": geo.volume_right_m3}
    have_v = all(vols[s] is not None for s in sides)
    # the peak stands for the 1st integrated (heave) mode: only logs that excite heave count (a
    # pitch sweep's summed pressure differences cancel the heave column and show other lines)
    heave_logs = set(mech.excited_by.get("heave", ())) if dof == 2 else {pk.log for pk in peaks}
    usable = [pk for pk in peaks if pk.log in heave_logs]
    peak = min(usable, key=lambda pk: pk.freq_std_hz) if usable else None
    betas: dict[str, tuple[float, float]] = {}
    method = ""
    if hyd:
        betas = {s: (hyd[s].bulk_modulus_Pa, hyd[s].bulk_modulus_std_Pa) for s in sides}
        method = "continuity least squares (logged flows)"
    beta_peak: dict | None = None
    if not betas and peak is not None and have_v and mv.model.sel and (dof == 1 or mv.heave_ok):
        betas, method, beta_peak, beta_why = _peak_beta(mv, peak, sides)
        if beta_why is not None:
            notes.append(beta_why)
    if betas and have_v and mv.model.sel:
        int_modes = _integrated_modes(mv, geo, hyd, betas, method)
        int_modes += [_null_mode("integrated", d, r, mv.excited) for d, r in _missing_directions(mech, mv, dof)]
    else:
        why = _integrated_why(have_v, peak_why, beta_why, bool(mv.model.sel))
        beta_why = why if not betas else beta_why
        unexcited = {} if why == peak_why else dict(_missing_directions(mech, mv, dof))
        int_modes = [_null_mode("integrated", d, unexcited.get(d, why), mv.excited)
                     for d in (("heave", "pitch") if dof == 2 else ("heave",))]
    cross, more = _cross_check(peak, int_modes, hyd, mv)
    notes += more
    if beta_peak is not None:
        cross["bulk_modulus_from_peak_Pa"] = beta_peak["value"]
        cross["bulk_modulus_from_peak_std_Pa"] = beta_peak["std"]
        cross["bulk_modulus_from_peak_method"] = beta_peak["method"]
    return Modes(mechanical=_sorted(mech_modes), integrated=_sorted(int_modes)), cross, notes, beta_why


def _physical_friction(params: dict[str, ParameterEstimate]) -> tuple[dict[str, ParameterEstimate], list[str]]:
    """A Coulomb friction below zero by more than 3 standard errors is not a friction: null
    with the reason (and a note), never a number."""
    from dataclasses import replace

    out, notes = dict(params), []
    for name, p in params.items():
        if not name.startswith("friction_coulomb") or p.value is None or p.std is None:
            continue
        if p.value + 3.0 * p.std < 0.0:
            why = (f"the fit gives a negative Coulomb friction ({p.value:.3g} +- {p.std:.2g} N): the log shows no "
                   "friction of the tanh(v / v_s) kind (none at all, or force errors such as a nonlinear spring "
                   "or a load-cell offset that moves with the stroke); not reported")
            out[name] = replace(p, value=None, std=None, reason=why, method="")
            notes.append(f"{name}: {why}")
    return out, notes


def _null_hydraulics(params: dict[str, ParameterEstimate], reason: str) -> dict[str, ParameterEstimate]:
    """The bulk modulus and the hydraulic stiffnesses as null with ``reason`` (where null or
    without any pressure to rest on)."""
    from dataclasses import replace

    out = dict(params)
    for name, p in params.items():
        if name.startswith(("bulk_modulus", "hydraulic_stiffness")):
            out[name] = replace(p, value=None, std=None, reason=reason, method="")
    return out


def _require_finite(d: LogData) -> None:
    """Refuse a log whose regression columns are not finite (IdentificationError, not a NaN fit)."""
    bad = [k for k, v in d.cols.items() if not np.all(np.isfinite(v))]
    if bad:
        raise IdentificationError(f"{d.name}: the regression columns {', '.join(bad)} are not finite; a sensor "
                                  "channel carries NaN or infinite values: repair or cut that span of the log")


def _reduced(m: IdentifiedMode, K: np.ndarray, l_ref: float) -> IdentifiedMode:
    """A mode computed with one direction alone: corrected for the coupling it ignores, and its
    error widened by the size of that correction.

    The neglected heave-pitch coupling pushes the two frequencies apart by a relative amount of
    about (e / r)^2 / 2, with e = k_zt / k_zz the offset of the elastic centre and r ~ l_ref (a
    proxy for the radius of gyration).  On a mold oscillator the pitch modes lie above the heave
    ones: the heave mode found alone is lowered by that amount, the pitch mode raised, and the
    same amount is added to the standard error (the estimate of the shift is uncertain by its own
    size).  Checked on the plant preset's heave log: the heave-alone mechanical mode is 0.27 %
    above the coupled one (estimate 0.30 %), the integrated 0.029 % (estimate 0.021 %); the
    calibrated model, which couples, then agrees with the analysis within its error.
    """
    if not np.all(np.isfinite([K[0, 0], K[0, 1]])) or m.freq_hz is None:
        return m
    if m.dof == "heave":
        rel = (K[0, 1] / K[0, 0] / l_ref) ** 2 if K[0, 0] != 0 else 0.0
    else:
        rel = (K[0, 1] * l_ref / K[1, 1]) ** 2 if np.isfinite(K[1, 1]) and K[1, 1] != 0 else 0.0
    shift = 0.5 * rel * m.freq_hz
    freq = m.freq_hz - shift if m.dof == "heave" else m.freq_hz + shift
    std = float(np.hypot(m.freq_std_hz or 0.0, shift))
    other = "pitch" if m.dof == "heave" else "heave"
    return _with(m, freq_hz=float(freq), freq_std_hz=std, method=(m.method + "; " if m.method else "")
                 + f"{m.dof} alone ({other} not determined; corrected for the coupling, which widens the error)")


def _integrated_damping(M: np.ndarray, C: np.ndarray, geo: Geometry, sel: list[int],
                        hyd: Mapping[str, SideHydraulics], betas: dict[str, tuple[float, float]],
                        freqs: list[float | None], K_red: np.ndarray) -> list[float | None]:
    """Damping ratios of the integrated modes from the linearised mechanics + oil columns
    (leakage included where it was identified)."""
    from rigid.model.modes import hydraulic_state_matrices

    if not (np.all(np.isfinite(C)) and np.all(np.isfinite(M)) and np.all(np.isfinite(K_red))) or None in freqs:
        return [None] * len(freqs)
    sides = ("left", "right") if geo.dof == 2 else ("left",)
    Bq = np.array([[1.0, 1.0], [-geo.arm_left_m, geo.arm_right_m]])[sel, :] if geo.dof == 2 else np.array([[1.0]])
    cyl = []
    for s in sides:
        a = geo.area_left_m2 if s == "left" else geo.area_right_m2
        v0 = geo.volume_left_m3 if s == "left" else geo.volume_right_m3
        ci = ce = 0.0
        if s in hyd:
            ci = max(hyd[s].fit.get("c_int")[0], 0.0)
            ce = max(hyd[s].fit.get("c_ext")[0], 0.0)
        cyl.append((a, v0, betas[s][0], ci, ce))
    A, _ = hydraulic_state_matrices(M, K_red, C, Bq, cyl)
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 1e-6]
    out: list[float | None] = []
    for f in freqs:
        if lam.size == 0 or f is None:
            out.append(None)
            continue
        j = int(np.argmin(np.abs(np.abs(lam) - 2 * math.pi * f)))
        out.append(float(-lam[j].real / abs(lam[j])))
    return out


def _with(m: IdentifiedMode, **kw) -> IdentifiedMode:  # noqa: ANN003
    from dataclasses import replace

    return replace(m, **kw)

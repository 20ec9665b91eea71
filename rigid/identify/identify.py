"""``identify``: from one or several sweep logs of one rig to modes and parameters.

Steps (DESIGN.md section 4): Kalman/RTS states per log -> one low-pass on both sides ->
equation-of-motion least squares (all logs jointly, per-log offsets) -> continuity least
squares per cylinder where flows are logged -> spectral peaks of the pressures (the
integrated mode) -> modes with delta-method standard errors.  What the logs cannot determine
is reported as None with the reason and the remedy.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rigid.exceptions import IdentifiabilityWarning, IdentificationError
from rigid.identify._prep import Geometry, LogData, geometry_of, prepare
from rigid.identify.hydraulics import SideHydraulics, fit_hydraulics
from rigid.identify.mechanics import MechanicsFit, fit_mechanics
from rigid.identify.modal import IdentifiedMode, hydraulic_matrix, solve_modes
from rigid.identify.params import ParameterEstimate, parameter_table

__all__ = ["Identification", "identify", "IntegratedPeak"]


@dataclass(frozen=True, slots=True, kw_only=True)
class IntegratedPeak:
    """The 1st integrated mode as a spectral peak of the summed pressure differences."""

    log: str
    freq_hz: float
    freq_std_hz: float
    prominence_db: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Identification:
    """Identified modes and parameters of one rig.

    Attributes
    ----------
    dof : int
    logs : tuple of str
        Names of the logs analysed jointly.
    modes : dict
        ``{"mechanical": [IdentifiedMode, ...], "integrated": [...]}``, ascending.
    parameters : dict
        CONTRACT.md section 4 name -> :class:`ParameterEstimate`.
    mechanics : MechanicsFit
    hydraulics : dict
        side -> :class:`SideHydraulics` (empty without flow channels).
    peaks : tuple of IntegratedPeak
    cross_check : dict
        Integrated frequency from the continuity fit against the spectral peak.
    notes : tuple of str
        Diagnostics in words (identifiability, collinearity, agreement).
    timings_s : dict
        Wall time of each stage [s]: ``states``, ``prepare``, ``mechanics``, ``hydraulics``,
        ``peaks``, ``modes``.
    """

    dof: int
    logs: tuple[str, ...]
    modes: dict
    parameters: dict
    mechanics: MechanicsFit
    hydraulics: dict
    peaks: tuple[IntegratedPeak, ...]
    cross_check: dict
    geometry: Geometry
    notes: tuple[str, ...] = field(default_factory=tuple)
    timings_s: dict = field(default_factory=dict)

    def modes_json(self) -> dict:
        return {k: [m.to_json() for m in v] for k, v in self.modes.items()}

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
                    lines.append(f"  {kind} {i} ({m.dof}): {m.freq_hz:.3f} +- {m.freq_std_hz:.3f} Hz"
                                 + (f", zeta {m.damping_ratio:.3f}" if m.damping_ratio is not None else ""))
        for k, p in self.parameters.items():
            lines.append("  " + p.line())
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def _as_list(x):  # noqa: ANN001, ANN202
    return list(x) if isinstance(x, (list, tuple)) else [x]


def _peak(log, f_exc: tuple[float, float]) -> IntegratedPeak | None:  # noqa: ANN001
    from rigid.identify.spectra import spectral_peaks

    if log.dof == 2:
        y = (log.channel("p_left_b") - log.channel("p_left_a") + log.channel("p_right_b") - log.channel("p_right_a"))
    else:
        y = log.channel("p_b") - log.channel("p_a") if log.has("p_b") else log.channel("force")
    if y.size < 4 * log.rate_hz:
        return None
    lo, hi = f_exc
    peaks = spectral_peaks(y, log.rate_hz, f_exc_hz=(lo, hi), n_harmonics=3, f_min_hz=max(3.2 * hi, 10.0),
                           f_max_hz=0.45 * log.rate_hz)
    if not peaks:
        return None
    p = min(peaks[:3], key=lambda p: p.freq_hz)  # the lowest prominent peak: the 1st integrated mode
    return IntegratedPeak(log=log.name, freq_hz=p.freq_hz, freq_std_hz=p.freq_std_hz, prominence_db=p.prominence_db)


def identify(logs, *, states=None, cutoff_hz: float | None = None, smoothing_m_s: float | None = None  # noqa: ANN001
             ) -> Identification:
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
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    if states is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            states = [estimate_states(lg, channels=state_channels(lg, flows=lg.has_flows and volumes))
                      for lg in logs]
    states = _as_list(states)
    t0 = _lap(timings, "states", t0)
    data: list[LogData] = []
    flows: list[LogData] = []
    for lg, st in zip(logs, states):
        use_flows = lg.has_flows and volumes
        d = prepare(lg, st, geo, cutoff_hz=cutoff_hz, v_s=smoothing_m_s, include_flows=use_flows)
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
    t0 = _lap(timings, "mechanics", t0)
    hyd: dict[str, SideHydraulics] = {}
    sides = ("left", "right") if geo.dof == 2 else ("left",)
    if flows:
        for side in sides:
            hyd[side] = fit_hydraulics(flows, geo, side)
    t0 = _lap(timings, "hydraulics", t0)
    peaks = tuple(p for p in (_peak(lg, d.f_exc_hz) for lg, d in zip(logs, data)) if p is not None)
    t0 = _lap(timings, "peaks", t0)
    modes, cross, more = _modes(mech, hyd, peaks, geo, logs)
    notes += more
    params = parameter_table(mech, hyd, geo, modes, cross, has_flows=bool(flows), volumes=volumes)
    _lap(timings, "modes", t0)
    for n_ in notes:
        warnings.warn(n_, IdentifiabilityWarning, stacklevel=2)
    return Identification(dof=geo.dof, logs=tuple(lg.name for lg in logs), modes=modes, parameters=params,
                          mechanics=mech, hydraulics=hyd, peaks=peaks, cross_check=cross, geometry=geo,
                          notes=tuple(notes), timings_s=timings)


def _lap(timings: dict[str, float], name: str, t0: float) -> float:
    t = time.perf_counter()
    timings[name] = t - t0
    return t


def state_channels(log, *, flows: bool) -> list[str]:  # noqa: ANN001 - SweepLog
    """The channels identification needs smoothed: displacements (velocity, acceleration) and,
    for the continuity fit, the pressures (their rates).  Forces, pressures in the equation of
    motion and flows are used raw (through the common low-pass only)."""
    if log.dof == 2:
        ch = ["z_left", "z_right"]
        if flows:
            ch += ["p_left_a", "p_left_b", "p_right_a", "p_right_b"]
    else:
        ch = ["z"] + (["p_a", "p_b"] if flows else [])
    return [c for c in ch if log.has(c)]


def _kh(beta: float, area: float, v0: float) -> float:
    return 2.0 * beta * area**2 / v0


def _modes(mech: MechanicsFit, hyd: dict, peaks: tuple[IntegratedPeak, ...], geo: Geometry, logs  # noqa: ANN001
           ) -> tuple[dict, dict, list[str]]:
    notes: list[str] = []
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
    excited = {k: tuple(v) for k, v in mech.excited_by.items()}
    M_, K_, C_ = mech.matrices()
    l_ref = geo.l_ref_m

    # which coordinates the eigen-problem can use
    if dof == 1:
        sel = [0]
    else:
        sel = [c for c, ok in ((0, heave_ok), (1, pitch_ok)) if ok]

    def reduce(A):  # noqa: ANN001, ANN202
        return A[np.ix_(sel, sel)]

    def mk(pv):  # noqa: ANN001, ANN202
        if dof == 1:
            return np.array([[pv[0]]]), np.array([[pv[1]]])
        M = np.diag([pv[0], pv[1] if pv[1] > 0 else 1.0])
        K = np.array([[pv[2], pv[3]], [pv[3], pv[4]]])
        return reduce(M), reduce(K)

    C = reduce(C_) if dof == 2 else C_
    missing = []
    if dof == 2 and not heave_ok:
        missing.append(("heave", mech.undetermined["m"]))
    if dof == 2 and not pitch_ok:
        missing.append(("pitch", mech.undetermined["J"]))

    def null_mode(kind: str, dof_: str, reason: str) -> IdentifiedMode:
        return IdentifiedMode(kind=kind, dof=dof_, freq_hz=None, freq_std_hz=None, damping_ratio=None,
                              shape={}, excited_by=excited.get(dof_, ()), reason=reason)

    # mechanical modes
    mech_modes: list[IdentifiedMode] = []
    if sel:
        single = "pitch" if sel == [1] else "heave"
        solved, why_not = _solve_or_reason(p, cov, mk, kind="mechanical", l_ref=l_ref, excited_by=excited, C=C,
                                           single=single)
        mech_modes += [null_mode("mechanical", d, why_not) for d in (_sel_dofs(sel, dof) if why_not else ())]
        for m in solved:
            kcol = "k" if dof == 1 else ("kzz" if m.dof == "heave" else "ktt")
            kv, ks = mech.value(kcol)
            if kv is None or kv <= 3.0 * (ks or 0.0) or m.freq_hz < 0.05:
                mech_modes.append(null_mode("mechanical", m.dof, (
                    f"no spring stiffness detected ({kcol} = {kv:.4g} +- {ks:.2g}): a rig without springs has no "
                    "mechanical mode" if kv is not None else "stiffness not determined")))
            else:
                if len(sel) == 1 and dof == 2:
                    m = _reduced(m, K_, l_ref)
                mech_modes.append(m)
    mech_modes += [null_mode("mechanical", d, r) for d, r in missing]

    # integrated modes: need beta per side (continuity fit, else the spectral peak)
    cross: dict = {}
    betas: dict[str, tuple[float, float]] = {}
    method = ""
    areas = {"left": geo.area_left_m2, "right": geo.area_right_m2}
    vols = {"left": geo.volume_left_m3, "right": geo.volume_right_m3}
    sides = ("left", "right") if dof == 2 else ("left",)
    peak = None
    if peaks:
        peak = min(peaks, key=lambda pk: pk.freq_std_hz)
    if hyd:
        for s in sides:
            betas[s] = (hyd[s].bulk_modulus_Pa, hyd[s].bulk_modulus_std_Pa)
        method = "continuity least squares (logged flows)"
    int_modes: list[IdentifiedMode] = []
    have_v = all(vols[s] is not None for s in sides)

    def mk_int(pv):  # noqa: ANN001, ANN202
        M, K = mk(pv[: len(names)])
        bl = pv[len(names)]
        br = pv[len(names) + 1] if dof == 2 else bl
        if dof == 1:
            return M, K + _kh(bl, areas["left"], vols["left"])
        Kh = hydraulic_matrix(_kh(bl, areas["left"], vols["left"]), _kh(br, areas["right"], vols["right"]),
                              geo.arm_left_m, geo.arm_right_m)
        return M, K + reduce(Kh)

    beta_peak: dict | None = None
    if not betas and peak is not None and have_v and sel and (dof == 1 or heave_ok):
        # bulk modulus from the peak: the beta whose 1st integrated (heave) frequency is the peak's
        from scipy.optimize import brentq

        def f1(beta: float) -> float:
            pv = np.concatenate([p, [beta] * len(sides)])
            import scipy.linalg

            M, K = mk_int(pv)
            w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
            return float(np.sqrt(max(float(np.min(w2)), 0.0)) / (2 * math.pi))

        try:
            b0 = brentq(lambda b: f1(b) - peak.freq_hz, 1e6, 1e12, xtol=1.0, rtol=1e-10)
            h = 1e-4 * b0
            dfdb = (f1(b0 + h) - f1(b0 - h)) / (2 * h)
            bstd = abs(peak.freq_std_hz / dfdb) if dfdb != 0 else float("inf")
            betas = {s: (b0, bstd) for s in sides}
            method = f"spectral peak at {peak.freq_hz:.2f} Hz in the pressures of {peak.log}"
            beta_peak = {"value": b0, "std": bstd, "method": method + " (one beta for both sides)"}
        except ValueError:
            notes.append(f"the pressure peak at {peak.freq_hz:.2f} Hz cannot be an integrated mode of the "
                         "identified mechanics; bulk modulus not determined")
    if betas and have_v and sel:
        pb = np.concatenate([p, [betas[s][0] for s in sides]])
        cb = np.zeros((pb.size, pb.size))
        cb[: p.size, : p.size] = cov
        for j, s in enumerate(sides):
            cb[p.size + j, p.size + j] = betas[s][1] ** 2
        Mi, Ki = mk_int(pb)
        int_modes, why_not = _solve_or_reason(pb, cb, mk_int, kind="integrated", l_ref=l_ref, excited_by=excited,
                                              C=C, single="pitch" if sel == [1] else "heave")
        zetas = [] if why_not else _integrated_damping(Mi, Ki - reduce(K_) if dof == 2 else Ki - K_, C, geo, sel, hyd, betas,
                                    [m.freq_hz for m in int_modes], mk(p)[1])
        int_modes = [_with(m, method=method, damping_ratio=z) for m, z in zip(int_modes, zetas)]
        if len(sel) == 1 and dof == 2:
            Kh_full = hydraulic_matrix(_kh(betas["left"][0], areas["left"], vols["left"]),
                                       _kh(betas["right"][0], areas["right"], vols["right"]),
                                       geo.arm_left_m, geo.arm_right_m)
            int_modes = [_reduced(m, K_ + Kh_full, l_ref) for m in int_modes]
        int_modes += [null_mode("integrated", d, why_not) for d in (_sel_dofs(sel, dof) if why_not else ())]
        int_modes += [null_mode("integrated", d, r) for d, r in missing]
    else:
        why = ("no flow channels and no clear integrated-mode peak in the pressure spectra" if not betas
               else "the rig file gives no chamber volume (chamber_volume_m3)")
        int_modes = [null_mode("integrated", d, why) for d in (("heave", "pitch") if dof == 2 else ("heave",))]
    heave_int = [m for m in int_modes if m.dof == "heave" and m.freq_hz is not None]
    if peak is not None and heave_int and hyd:  # the peak is the 1st integrated (heave) mode
        f_c, s_c = heave_int[0].freq_hz, heave_int[0].freq_std_hz or 0.0
        z = (peak.freq_hz - f_c) / math.hypot(peak.freq_std_hz, s_c) if (peak.freq_std_hz or s_c) else 0.0
        cross = {"integrated_from_continuity_hz": f_c, "integrated_from_continuity_std_hz": s_c,
                 "integrated_peak_hz": peak.freq_hz, "integrated_peak_std_hz": peak.freq_std_hz,
                 "peak_log": peak.log, "difference_hz": peak.freq_hz - f_c, "z": z, "agree": abs(z) < 3}
        if abs(z) >= 3:
            notes.append(f"the 1st integrated mode from the continuity fit ({f_c:.2f} Hz) and the pressure peak "
                         f"({peak.freq_hz:.2f} Hz) disagree (z = {z:.1f}); check chamber_volume_m3 in the rig file")
    elif peak is not None:
        cross = {"integrated_peak_hz": peak.freq_hz, "integrated_peak_std_hz": peak.freq_std_hz, "peak_log": peak.log}
    key = {"heave": 0, "pitch": 1}
    mech_modes.sort(key=lambda m: (m.freq_hz is None, m.freq_hz or 0.0, key[m.dof]))
    int_modes.sort(key=lambda m: (m.freq_hz is None, m.freq_hz or 0.0, key[m.dof]))
    if beta_peak is not None:
        cross["bulk_modulus_from_peak_Pa"] = beta_peak["value"]
        cross["bulk_modulus_from_peak_std_Pa"] = beta_peak["std"]
        cross["bulk_modulus_from_peak_method"] = beta_peak["method"]
    return {"mechanical": mech_modes, "integrated": int_modes}, cross, notes


def _require_finite(d: LogData) -> None:
    """Refuse a log whose regression columns are not finite (IdentificationError, not a NaN fit)."""
    bad = [k for k, v in d.cols.items() if not np.all(np.isfinite(v))]
    if bad:
        raise IdentificationError(f"{d.name}: the regression columns {', '.join(bad)} are not finite; a sensor "
                                  "channel carries NaN or infinite values: repair or cut that span of the log")


def _sel_dofs(sel: list[int], dof: int) -> tuple[str, ...]:
    """The directions (``heave``/``pitch``) of the coordinates an eigen-problem used."""
    return ("heave",) if dof == 1 else tuple(("heave", "pitch")[c] for c in sel)


def _solve_or_reason(p, cov, build, **kw) -> tuple[list[IdentifiedMode], str]:  # noqa: ANN001, ANN003
    """:func:`solve_modes`, or ``([], reason)`` when the identified matrices cannot give modes."""
    from rigid.exceptions import ModalInputError

    try:
        return solve_modes(p, cov, build, **kw), ""
    except ModalInputError as e:
        return [], (f"not determined: {e}; a swapped or sign-flipped sensor channel is the likely cause "
                    "(see data_faults), else the log does not determine the mass")


def _reduced(m: IdentifiedMode, K: np.ndarray, l_ref: float) -> IdentifiedMode:
    """A mode computed with one direction alone: widen its error by the coupling it ignores.

    The neglected heave-pitch coupling shifts the frequency by a relative amount of the order
    of (e / r)^2 with e = k_zt / k_zz the offset of the elastic centre and r ~ l_ref (a proxy
    for the radius of gyration); half of that is added to the standard error (a heuristic
    bound, checked on the plant preset: the reduced heave mode is 0.24 % high, the bound
    0.28 %).
    """
    if not np.all(np.isfinite([K[0, 0], K[0, 1]])) or m.freq_hz is None:
        return m
    if m.dof == "heave":
        rel = (K[0, 1] / K[0, 0] / l_ref) ** 2 if K[0, 0] != 0 else 0.0
    else:
        rel = (K[0, 1] * l_ref / K[1, 1]) ** 2 if np.isfinite(K[1, 1]) and K[1, 1] != 0 else 0.0
    std = float(np.hypot(m.freq_std_hz or 0.0, 0.5 * rel * m.freq_hz))
    other = "pitch" if m.dof == "heave" else "heave"
    return _with(m, freq_std_hz=std, method=(m.method + "; " if m.method else "")
                 + f"{m.dof} alone ({other} not determined; the coupling widens the error)")


def _integrated_damping(M, Kh_red, C, geo, sel, hyd, betas, freqs, K_red):  # noqa: ANN001, ANN202
    """Damping ratios of the integrated modes from the linearised mechanics + oil columns
    (leakage included where it was identified)."""
    from rigid.model.modes import hydraulic_state_matrices

    if not np.all(np.isfinite(C)):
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
    out = []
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

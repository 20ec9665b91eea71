"""Output-error refinement of plant parameters against a sweep log (docs/design.md section 3, step 4).

The plant is replayed (:func:`rigid.model.replay.replay_segments`) on a few short segments of
the log, each started from the smoothed states, driven by the logged entrance flows (full
hydraulic plant) or by the logged hydraulic forces (mechanics only), and the free parameters
are adjusted by :func:`scipy.optimize.least_squares` until the replayed displacements (and
pressures) match the measured ones.  The fit is reported as NRMSE per channel, before and
after, so a user can see whether the model explains the log.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares
from scipy.stats import norm

from rigid.exceptions import DataQualityError, MissingChannelError, ParameterError
from rigid.io.sweeplog import PRESSURES_2DOF, pressure_channels
from rigid.model.replay import Drive, ReplayParams, replay_inputs, replay_outputs, replay_segments

if TYPE_CHECKING:  # pragma: no cover
    from rigid.estimate.result import StateEstimate
    from rigid.io import SweepLog

__all__ = ["OutputErrorResult", "refine_output_error"]

FloatArray = npt.NDArray[np.float64]

#: parameters that may change sign (fitted linearly, not in log-space)
_SIGNED = ("offset_force_N", "offset_moment_Nm", "k_zt", "c_zt")
#: a replayed segment that blew up contributes this residual per sample [noise stds]
_BLOWUP_RESIDUAL = 1e3


@dataclass(frozen=True, slots=True, kw_only=True)
class OutputErrorResult:
    """Refined plant parameters and how well the replayed model explains the log.

    Attributes
    ----------
    names : tuple of str
        Free parameters, in the order of ``values``, ``std``, ``cov``.
    values, std : (p,) arrays
        Refined values and standard errors (SI units of each parameter).
    cov : (p, p) array
        Covariance of the refined values: ``s^2 (J^T J)^-1`` with each variance inflated by
        ``inflation`` (correlations kept).
    cov_white : (p, p) array
        ``s^2 (J^T J)^-1`` alone (what white residuals would give).
    inflation : (p,) array
        Variance factors >= 1: segment-clustered sandwich variance over the white one.
    residual_lag1 : float
        Lag-1 autocorrelation of the standardised residuals, pooled over channels and
        segments (a diagnostic: near 1 means the residuals are drift, not noise).
    params, initial : ReplayParams
        Refined and starting plant.
    drive : str
        ``"flows"`` or ``"forces"``.
    channels : tuple of str
        Fitted output channels.
    noise_std : Mapping[str, float]
        Measurement-noise std per channel [SI] (from the state estimate) dividing the residuals.
    nrmse_initial, nrmse_final : Mapping[str, float]
        RMS(replayed - measured) / RMS(measured - its mean) per channel, over the segments.
    cost_initial, cost_final : float
        Half the sum of squared standardised residuals.
    success : bool
    message : str
        From :func:`scipy.optimize.least_squares`.
    nfev, njev : int
        Function and Jacobian evaluations counted by the optimiser; ``n_replays`` counts every
        replay including those of the finite-difference Jacobian.
    condition_number : float
        Of the scaled Jacobian at the solution.
    starts : (n_seg,) int array
        First sample of each segment; ``segment_samples`` their length.
    elapsed_s : float
        Wall time of the refinement [s].
    notes : tuple of str
    """

    names: tuple[str, ...]
    values: FloatArray
    std: FloatArray
    cov: FloatArray = field(repr=False)
    cov_white: FloatArray = field(repr=False)
    inflation: FloatArray
    residual_lag1: float
    params: ReplayParams = field(repr=False)
    initial: ReplayParams = field(repr=False)
    drive: str
    channels: tuple[str, ...]
    noise_std: Mapping[str, float]
    nrmse_initial: Mapping[str, float]
    nrmse_final: Mapping[str, float]
    cost_initial: float
    cost_final: float
    success: bool
    message: str
    nfev: int
    njev: int
    n_replays: int
    condition_number: float
    starts: npt.NDArray[np.int64] = field(repr=False)
    segment_samples: int
    elapsed_s: float
    notes: tuple[str, ...] = ()

    def value(self, name: str) -> float:
        """Refined value of free parameter ``name``."""
        return float(self.values[self._index(name)])

    def stderr(self, name: str) -> float:
        """Standard error of free parameter ``name``."""
        return float(self.std[self._index(name)])

    def _index(self, name: str) -> int:
        if name not in self.names:
            raise ParameterError("name", name, f"one of the free parameters {list(self.names)}",
                                 "OutputErrorResult")
        return self.names.index(name)

    def conf_int(self, alpha: float = 0.05) -> FloatArray:
        """Gaussian confidence intervals ``(p, 2)`` of the free parameters, rows as ``names``."""
        z = norm.ppf(1.0 - alpha / 2.0)
        return np.column_stack([self.values - z * self.std, self.values + z * self.std])

    def fit_json(self) -> dict[str, dict[str, float]]:
        """``{channel: {"nrmse": float}}`` of the refined model (for the JSON report)."""
        return {ch: {"nrmse": float(self.nrmse_final[ch])} for ch in self.channels}

    def summary(self) -> str:
        """Parameter table, fit per channel and diagnostic notes."""
        init = self.initial.to_vector(self.names)
        lines = [f"Output-error refinement ({self.drive} drive, {self.starts.size} segments of "
                 f"{self.segment_samples} samples): {'converged' if self.success else 'NOT converged'}"
                 f" - {self.message}",
                 f"  cost {self.cost_initial:.6g} -> {self.cost_final:.6g}, nfev {self.nfev}, "
                 f"{self.n_replays} replays, {self.elapsed_s:.3g} s",
                 f"  {'parameter':<34}{'initial':>14}{'refined':>14}{'std':>12}"]
        for n, a, v, s in zip(self.names, init, self.values, self.std):
            lines.append(f"  {n:<34}{a:>14.6g}{v:>14.6g}{s:>12.3g}")
        lines.append(f"  {'channel':<34}{'NRMSE initial':>14}{'refined':>14}")
        for ch in self.channels:
            lines.append(f"  {ch:<34}{self.nrmse_initial[ch]:>14.4g}{self.nrmse_final[ch]:>14.4g}")
        lines.append(f"  covariance s^2 (J^T J)^-1 built from the final Jacobian, variances inflated "
                     f"x{self.inflation.min():.3g}..{self.inflation.max():.3g} (segment-clustered sandwich); "
                     f"residual lag-1 autocorrelation {self.residual_lag1:.3g}")
        if self.condition_number > 1e8:
            lines.append(f"  note: the condition number is large ({self.condition_number:.3g}); some free "
                         "parameters are nearly collinear in this log.")
        lines.extend(f"  note: {n}" for n in self.notes)
        return "\n".join(lines)


# -- helpers ------------------------------------------------------------------------------
def _segment_starts(n: int, rate_hz: float, length: int, n_segments: int, path: str) -> npt.NDArray[np.int64]:
    skip = int(round(rate_hz))  # one second at either end
    lo, hi = skip, n - 1 - skip - length
    if hi < lo:
        lo, hi = 0, n - length
        if hi < 0:
            raise DataQualityError(path, f"log of {n} samples is shorter than one segment of {length}",
                                   "use a shorter segment_s")
    return np.unique(np.linspace(lo, hi, n_segments).round().astype(np.int64))


def _initial_states(states: "StateEstimate", p: ReplayParams, drive: str, starts: npt.NDArray[np.int64]) -> FloatArray:
    def val(ch: str, order: int = 0) -> FloatArray:
        return states[ch].derivative(order)[starts]

    if p.dof == 2:
        l1, l2 = p.arm_left_m, p.arm_right_m
        L = l1 + l2
        zl, zr, vl, vr = val("z_left"), val("z_right"), val("z_left", 1), val("z_right", 1)
        cols = [(l2 * zl + l1 * zr) / L, (zr - zl) / L, (l2 * vl + l1 * vr) / L, (vr - vl) / L]
        if drive == "flows":
            cols += [val(c) for c in PRESSURES_2DOF]
    else:
        cols = [val("z"), val("z", 1)]
        if drive == "flows":
            cols += [val("p_a"), val("p_b")]
    return np.column_stack(cols)


def _drive_inputs(log: "SweepLog", states: "StateEstimate", p: ReplayParams, drive: str) -> dict[str, FloatArray]:
    """Drive inputs: the raw logged flows, or the smoothed pressures for the forces drive.

    Flows are integrated by the replay: only their low-frequency noise matters, which the
    smoother does not remove (on the plant preset, raw flows replay the pressures ~10 %
    closer than smoothed ones).  Forces are only filtered by the mechanics, and the
    smoothed pressures take the sensor noise out of them.
    """
    if drive == "flows":
        names: Sequence[str] = replay_inputs(p.dof, "flows")
        missing = [n for n in names if not log.has(n)]
        if missing:
            raise MissingChannelError(log.source.path, missing, list(log.channels), fix="the flows drive needs it")
        return {n: log.channel(n) for n in names}
    names = pressure_channels(p.dof)
    out = {}
    for n in names:
        if n in states:
            out[n] = states[n].value
        elif log.has(n):
            out[n] = log.channel(n)
        else:
            raise MissingChannelError(log.source.path, [n], list(log.channels), fix="the forces drive needs it")
    return out


def _compact(inputs: Mapping[str, FloatArray], starts: npt.NDArray[np.int64], length: int
             ) -> tuple[dict[str, FloatArray], npt.NDArray[np.int64]]:
    """Only the segments' samples of the inputs, back to back (the replay then copies little)."""
    idx = (starts[:, None] + np.arange(length)[None, :]).ravel()
    return {k: np.ascontiguousarray(np.asarray(v)[idx]) for k, v in inputs.items()}, \
        np.arange(starts.size, dtype=np.int64) * length


def _cluster_cov(J: FloatArray, r: FloatArray, n_seg: int) -> FloatArray:
    """Segment-clustered sandwich (JᵀJ)⁻¹ (Σ_k J_kᵀ r_k r_kᵀ J_k) (JᵀJ)⁻¹ · G/(G-1)."""
    p = J.shape[1]
    bread = np.linalg.pinv(J.T @ J)
    Jk = J.reshape(n_seg, -1, p)
    rk = r.reshape(n_seg, -1)
    g = np.einsum("kip,ki->kp", Jk, rk)
    meat = g.T @ g
    corr = n_seg / (n_seg - 1) if n_seg > 1 else 1.0
    return corr * bread @ meat @ bread


def _lag1(r: FloatArray) -> float:
    """Pooled lag-1 autocorrelation of residual series r (n_seg, length, n_out)."""
    d = r - r.mean(axis=1, keepdims=True)
    num = float(np.sum(d[:, 1:] * d[:, :-1]))
    den = float(np.sum(d * d))
    return num / den if den > 0 else 0.0


def _nrmse(sim: FloatArray, meas: FloatArray, channels: Sequence[str]) -> dict[str, float]:
    out = {}
    for i, ch in enumerate(channels):
        e = sim[:, :, i] - meas[:, :, i]
        ref = meas[:, :, i] - meas[:, :, i].mean()
        e = np.where(np.isfinite(e), e, np.nan)
        out[ch] = float(np.sqrt(np.nanmean(e * e)) / max(np.sqrt(np.mean(ref * ref)), 1e-300))
    return out


def _checked_arguments(log: "SweepLog", states: "StateEstimate", initial: ReplayParams, free: Sequence[str],
                       drive: Literal["auto", "flows", "forces"], segment_s: float, n_segments: int,
                       weights: Mapping[str, float] | None
                       ) -> tuple[Drive, tuple[str, ...], FloatArray, tuple[str, ...], dict[str, float]]:
    """Validate the arguments of :func:`refine_output_error`; (drive, free, p0, channels, weights)."""
    if drive not in ("auto", "flows", "forces"):
        raise ParameterError("drive", drive, "'auto', 'flows' or 'forces'", "refine_output_error")
    if log.dof != initial.dof:
        raise ParameterError("initial", f"dof={initial.dof}", f"a {log.dof}-DoF model like the log",
                             "refine_output_error")
    mode: Drive = ("flows" if log.has_flows else "forces") if drive == "auto" else drive
    free = tuple(free)
    if not free or len(set(free)) != len(free):
        raise ParameterError("free", free, "a non-empty list of distinct parameter names", "refine_output_error")
    p0 = initial.to_vector(free)  # checks the names
    if not (math.isfinite(segment_s) and segment_s > 0):
        raise ParameterError("segment_s", segment_s, "a positive length [s]", "refine_output_error")
    if not (isinstance(n_segments, (int, np.integer)) and n_segments >= 1):
        raise ParameterError("n_segments", n_segments, "an integer >= 1", "refine_output_error")
    channels = replay_outputs(initial.dof, mode)
    weights = dict(weights or {})
    unknown = sorted(set(weights) - set(channels))
    if unknown:
        raise ParameterError("weights", unknown, f"keys among the fitted channels {list(channels)}",
                             "refine_output_error")
    missing = [c for c in channels if c not in states or not log.has(c)]
    if missing:
        raise MissingChannelError(log.source.path, missing, list(log.channels),
                                  fix="estimate_states must include every fitted channel")

    return mode, free, p0, tuple(channels), weights


def _covariance(J: FloatArray, r1: FloatArray, p_hat: FloatArray, logv: npt.NDArray[np.bool_],
                lin_scale: FloatArray, n_seg: int) -> tuple[FloatArray, FloatArray, FloatArray, float, list[str]]:
    """(cov, cov_white, inflation, condition number, notes) of the refined parameters.

    ``s^2 (J^T J)^-1`` in the optimiser's variables, chain rule to the parameters, each variance
    inflated by the segment-clustered sandwich where that is larger (residuals correlated within
    a segment).
    """
    n_res, n_par = J.shape
    s2 = float(r1 @ r1) / max(n_res - n_par, 1)
    notes: list[str] = []
    JtJ = J.T @ J
    try:
        cov_u = s2 * np.linalg.inv(JtJ)
    except np.linalg.LinAlgError:
        cov_u = s2 * np.linalg.pinv(JtJ)
        notes.append("J^T J is singular; a pseudo-inverse was used and the stds are not meaningful")
    sv = np.linalg.svd(J, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    D = np.where(logv, p_hat, lin_scale)
    cov_white = cov_u * np.outer(D, D)
    cov_cl = _cluster_cov(J, r1, n_seg)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.diag(cov_cl) / np.diag(cov_u)
    inflation = np.where(np.isfinite(ratio), np.maximum(ratio, 1.0), 1.0)
    f = np.sqrt(inflation)
    return cov_white * np.outer(f, f), cov_white, inflation, cond, notes


def _measured(log: "SweepLog", states: "StateEstimate", channels: Sequence[str], weights: Mapping[str, float],
              starts: npt.NDArray[np.int64], length: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The measured outputs on the segments (n_seg, length, n_out), their noise stds and the
    residual scale (weight / noise std) of each channel."""
    idx = starts[:, None] + np.arange(length)[None, :]
    meas = np.stack([log.channel(c)[idx] for c in channels], axis=-1)
    sigma = np.array([states.measured(c).noise.sigma for c in channels])
    w = np.array([weights.get(c, 1.0) for c in channels])
    if not np.all(np.isfinite(sigma) & (sigma > 0)):
        raise DataQualityError(log.source.path, f"noise std of the fitted channels is {sigma.tolist()}",
                               "a channel without noise cannot weight residuals; give noise= to estimate_states")
    return meas, sigma, w / sigma


def _outcome_notes(sol, sim1: FloatArray, n_seg: int, free: Sequence[str], u_hat: FloatArray,  # noqa: ANN001 - ``sol``: scipy's least-squares result
                   lb: FloatArray) -> list[str]:
    """What the user should know about the refinement's outcome."""
    notes: list[str] = []
    if n_seg < 10:
        notes.append(f"only {n_seg} segments: the clustered variance behind the stds is itself "
                     "uncertain (use more segments)")
    if np.any(~np.isfinite(sim1)):
        notes.append("some replayed segments blew up at the refined parameters")
    if not sol.success:
        notes.append(f"least_squares stopped: {sol.message}")
    bound_hit = [n for n, a, b in zip(free, u_hat, lb) if np.isfinite(b) and a <= b + 1e-9]
    if bound_hit:
        notes.append(f"at the lower bound 0: {', '.join(bound_hit)}")
    return notes


# -- the refinement -----------------------------------------------------------------------
def refine_output_error(
    log: "SweepLog",
    states: "StateEstimate",
    initial: ReplayParams,
    *,
    free: Sequence[str],
    drive: Literal["auto", "flows", "forces"] = "auto",
    segment_s: float = 0.5,
    n_segments: int = 20,
    max_nfev: int = 30,
    weights: Mapping[str, float] | None = None,
    dt_s: float = 5e-4,
) -> OutputErrorResult:
    """Refine plant parameters by output error on short replayed segments of a log.

    Parameters
    ----------
    log : SweepLog
        The sweep log (uniform 1 kHz-ish time base, SI channels).
    states : StateEstimate
        :func:`rigid.estimate.estimate_states` of the same log: segment initial states
        (smoothed displacement, velocity and pressures), smoothed drive inputs, and the
        measurement-noise std of each output channel (``states.measured(ch).noise.sigma``).
    initial : ReplayParams
        Starting plant (e.g. from the linear least squares of item 2); fixed parameters keep
        these values.
    free : sequence of str
        Parameters to refine (names of :meth:`ReplayParams.to_vector`).
    drive : {"auto", "flows", "forces"}
        ``"flows"``: the full hydraulic plant on the logged flows, fitted to displacements
        and the four (two) chamber pressures; ``"forces"``: the mechanics on the logged
        forces ``A (P_B - P_A)``, fitted to displacements; ``"auto"``: flows if the log has
        them.
    segment_s : float
        Length of each segment [s].  Short segments keep the open-loop drift (flow-meter
        noise integrated into the pressures) small and the refinement fast: on the plant
        preset 0.5 s gives Coulomb friction within ~3 %, 1 s within ~2-10 % and twice the
        time.
    n_segments : int
        Number of segments, spread evenly over the log without its first and last second.
    max_nfev : int
        Largest number of optimiser function evaluations (Jacobian evaluations excluded).
    weights : mapping of str to float, optional
        Extra factor on each channel's standardised residuals (default 1).
    dt_s : float
        Largest RK4 step of the replay [s] (5e-4 s is well inside RK4's accuracy for modes
        below ~100 Hz; the model's own test uses 2e-4 s).

    Returns
    -------
    OutputErrorResult

    Notes
    -----
    Residuals are ``(replayed - measured) / sigma_ch`` stacked over channels, segments and
    samples.  Positive parameters are optimised as ``ln(p / p_0)``, parameters that may
    change sign (offsets, cross terms) or start at 0 as ``(p - p_0) / scale``, so every
    variable is O(1) (``x_scale = 1``).  ``least_squares`` returns a Jacobian, not a
    covariance: it is built here as ``s^2 (J^T J)^-1`` from the final Jacobian with
    ``s^2 = 2 cost / (N - p)`` and mapped to parameter units by the chain rule.  That
    formula assumes white residuals; output-error residuals are not: the open-loop replay
    integrates the flow meters' noise into a pressure random walk, so residuals within a
    segment are strongly correlated (lag-1 autocorrelation 0.3-0.9 on the plant preset).
    Segments start from independent smoothed states, so they are treated as independent
    blocks: the segment-clustered sandwich ``(J^T J)^-1 (sum_k J_k^T r_k r_k^T J_k)
    (J^T J)^-1 G/(G-1)`` (a block-jackknife-like variance with G segments as blocks) is
    computed, and each parameter's variance is multiplied by its ratio to the white
    variance when that ratio exceeds 1 (``inflation``).  With G = 20 the clustered variance
    is itself uncertain by about +-30 %; systematic model error shared by all segments is
    not covered.

    Examples
    --------
    >>> res = refine_output_error(log, states, ReplayParams.from_oscillator(osc),
    ...                           free=["mass_kg", "bulk_modulus_Pa"])   # doctest: +SKIP
    >>> res.value("mass_kg"), res.stderr("mass_kg")                    # doctest: +SKIP
    """
    t_start = time.perf_counter()
    drive, free, p0, channels, weights = _checked_arguments(log, states, initial, free, drive, segment_s,
                                                            n_segments, weights)

    t = log.t
    length = max(2, int(round(segment_s * log.rate_hz)))
    starts = _segment_starts(t.size, log.rate_hz, length, int(n_segments), log.source.path)
    x0s = _initial_states(states, initial, drive, starts)
    inputs, seg_starts = _compact(_drive_inputs(log, states, initial, drive), starts, length)
    t_seg = np.arange(starts.size * length) * log.dt_s
    meas, sigma, scale_res = _measured(log, states, channels, weights, starts, length)

    # variable transform: u = ln(p / p0) for positive p0 (not signed), else (p - p0) / s
    logv = np.array([(n not in _SIGNED) and v > 0 for n, v in zip(free, p0)])
    lin_scale = np.array([_linear_scale(initial, n, v) for n, v in zip(free, p0)])
    nonneg = np.array([n not in _SIGNED for n in free])
    lb = np.where(logv, -np.inf, np.where(nonneg, -p0 / lin_scale, -np.inf))
    lb = np.minimum(lb, -1e-12)  # least_squares needs x0 strictly inside

    def to_p(u: FloatArray) -> FloatArray:
        return np.where(logv, p0 * np.exp(np.where(logv, u, 0.0)), p0 + lin_scale * u)

    counter = {"n": 0}

    def simulate_u(u: FloatArray) -> FloatArray:
        counter["n"] += 1
        par = initial.with_vector(free, np.maximum(to_p(u), np.where(nonneg, 0.0, -np.inf)))
        return replay_segments(par, t_seg, inputs, x0s, seg_starts, length, drive=drive, dt_s=dt_s)

    def residuals_of(sim: FloatArray) -> FloatArray:
        r = (sim - meas) * scale_res
        return np.where(np.isfinite(r), r, _BLOWUP_RESIDUAL).ravel()

    u0 = np.zeros(len(free))
    sim0 = simulate_u(u0)
    r0 = residuals_of(sim0)
    sol = least_squares(lambda u: residuals_of(simulate_u(u)), u0, method="trf", x_scale=1.0,
                        bounds=(lb, np.full(len(free), np.inf)), max_nfev=int(max_nfev), diff_step=1e-6)
    u_hat = sol.x
    p_hat = np.maximum(to_p(u_hat), np.where(nonneg, 0.0, -np.inf))
    refined = initial.with_vector(free, p_hat)
    sim1 = simulate_u(u_hat)
    r1 = residuals_of(sim1)

    # covariance: s^2 (J^T J)^-1 in u, chain rule to p, inflated by the segment-clustered
    # sandwich where that is larger (residuals correlated within a segment)
    cov, cov_white, inflation, cond, notes = _covariance(sol.jac, r1, p_hat, logv, lin_scale, starts.size)
    rho = _lag1((sim1 - meas) * scale_res)
    notes += _outcome_notes(sol, sim1, starts.size, free, u_hat, lb)
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return OutputErrorResult(
        names=free, values=p_hat, std=std, cov=cov, cov_white=cov_white, inflation=inflation,
        residual_lag1=float(rho), params=refined, initial=initial, drive=drive, channels=channels,
        noise_std={c: float(s) for c, s in zip(channels, sigma)},
        nrmse_initial=_nrmse(sim0, meas, channels), nrmse_final=_nrmse(sim1, meas, channels),
        cost_initial=0.5 * float(r0 @ r0), cost_final=0.5 * float(r1 @ r1), success=bool(sol.success),
        message=str(sol.message), nfev=int(sol.nfev), njev=int(sol.njev or 0), n_replays=counter["n"],
        condition_number=cond, starts=starts, segment_samples=length,
        elapsed_s=time.perf_counter() - t_start, notes=tuple(notes),
    )


def _linear_scale(p: ReplayParams, name: str, value: float) -> float:
    """Scale of a linearly fitted parameter: its magnitude, or a physical one when it is 0."""
    if value != 0.0:
        return abs(value)
    weight = p.mass_kg * 9.81
    arm = 0.5 * (p.arm_left_m + p.arm_right_m)
    typical = {
        "offset_force_N": 0.01 * weight, "offset_moment_Nm": 0.01 * weight * arm,
        "k_zt": 0.1 * abs(p.K[0]) * arm, "c_zt": 0.1 * abs(p.C[0]) * arm,
    }
    if name in typical and typical[name] > 0:
        return typical[name]
    if "leakage" in name:
        return 1e-12
    if "coulomb" in name:
        return 0.005 * weight
    return 1.0

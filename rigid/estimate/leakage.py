"""Tracking internal leakage and bulk modulus of a cylinder from logged entrance flows.

The paper's first guideline is to "check the entrance flow in the left and right hydraulic
cylinder".  With the flows logged, the continuity equation (paper eq. 1, docs/design.md section 2.1)

    Q_A + A z' = (V0 - A z) P_A' (1/beta) + (P_A - P_B) C_int + P_A C_ext
    Q_B - A z' = (V0 + A z) P_B' (1/beta) + (P_B - P_A) C_int + P_B C_ext

is linear in ``theta = (1/beta, C_int, C_ext)`` once ``z, z', P, P'`` are known (smoothed
states).  With ``theta`` a random walk, the extended Kalman filter's linearisation is exact:
it is a linear Kalman filter with a time-varying measurement matrix, run here with
filterpy's ``KalmanFilter`` (``H`` passed per update) and its ``rts_smoother``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from filterpy.kalman import KalmanFilter

from rigid.estimate._changepoint import two_segment_fit
from rigid.estimate.errors import FlowsMissingError
from rigid.exceptions import MissingChannelError, ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from rigid.estimate.result import StateEstimate
    from rigid.io.sweeplog import SweepLog

__all__ = ["LeakageTrack", "LeakageChange", "track_leakage", "detect_leakage_change"]

FloatArray = npt.NDArray[np.float64]
_PARAMS = ("inv_bulk_modulus", "leakage_internal", "leakage_external")
_SCALE = np.array([1e-9, 1e-11, 1e-12])  # typical magnitudes [1/Pa, m5/(N s), m5/(N s)]


@dataclass(frozen=True, slots=True, kw_only=True)
class LeakageChange:
    """A step in internal leakage found by a two-segment maximum-likelihood fit.

    Attributes
    ----------
    detected : bool
        Likelihood ratio above ``threshold``.
    t_s : float
        Most likely step time [s].
    t_conf_int_s : (2,) array
        95 % profile-likelihood interval of the step time [s].
    before, after : float
        Internal leakage before/after the step [m⁵/(N s)].
    before_std, after_std : float
        Their standard errors (inflated for correlated residuals).
    lr : float
        Likelihood-ratio statistic against "no step".
    threshold : float
        Detection threshold on ``lr``.
    """

    detected: bool
    t_s: float
    t_conf_int_s: FloatArray
    before: float
    after: float
    before_std: float
    after_std: float
    lr: float
    threshold: float

    @property
    def t_std_s(self) -> float:
        """Step-time uncertainty, half the 95 % interval divided by 1.96 [s]."""
        return float(np.diff(self.t_conf_int_s)[0] / (2 * 1.96))

    def summary(self) -> str:
        if not self.detected:
            return f"no leakage step (LR {self.lr:.1f} < {self.threshold:.1f})"
        return (f"leakage step at {self.t_s:.2f} s [{self.t_conf_int_s[0]:.2f}, "
                f"{self.t_conf_int_s[1]:.2f}]: C_int {self.before:.3g} +- {self.before_std:.2g} -> "
                f"{self.after:.3g} +- {self.after_std:.2g} m5/(N s) (LR {self.lr:.1f})")


@dataclass(frozen=True, slots=True, kw_only=True)
class LeakageTrack:
    """Bulk modulus and leakage of one cylinder tracked along a log.

    Attributes
    ----------
    side : str or None
        ``"left"``/``"right"`` (2-DoF) or None (1-DoF).
    t : (nb,) array
        Block-centre times [s].
    theta, theta_std : (nb, 3) arrays
        Smoothed ``[1/beta [1/Pa], C_int [m⁵/(N s)], C_ext [m⁵/(N s)]]`` and standard deviations.
    theta_filtered, theta_filtered_std : (nb, 3) arrays
        Causal (filtered) estimates.
    drift : (3,) array
        Random-walk intensities used [unit/sqrt(s)].
    change : LeakageChange or None
        Change-point result (None if not requested).
    piston_area_m2, chamber_volume_m3 : float
        Geometry used.
    notes : tuple of str
    """

    side: str | None
    t: FloatArray = field(repr=False)
    theta: FloatArray = field(repr=False)
    theta_std: FloatArray = field(repr=False)
    theta_filtered: FloatArray = field(repr=False)
    theta_filtered_std: FloatArray = field(repr=False)
    drift: FloatArray
    change: LeakageChange | None
    piston_area_m2: float
    chamber_volume_m3: float
    notes: tuple[str, ...] = ()

    @property
    def leakage_internal(self) -> FloatArray:
        """Tracked internal leakage C_int [m⁵/(N s)]."""
        return self.theta[:, 1]

    @property
    def leakage_external(self) -> FloatArray:
        """Tracked external leakage C_ext [m⁵/(N s)]."""
        return self.theta[:, 2]

    @property
    def bulk_modulus(self) -> FloatArray:
        """Tracked effective bulk modulus beta [Pa]."""
        return 1.0 / self.theta[:, 0]

    @property
    def bulk_modulus_std(self) -> FloatArray:
        """Its standard deviation (delta method) [Pa]."""
        return self.theta_std[:, 0] / self.theta[:, 0] ** 2

    def std(self, name: str) -> FloatArray:
        """Standard deviation of ``"leakage_internal"``, ``"leakage_external"`` or ``"bulk_modulus"``."""
        if name == "bulk_modulus":
            return self.bulk_modulus_std
        if name not in _PARAMS:
            raise ParameterError("name", name, "'leakage_internal', 'leakage_external' or 'bulk_modulus'")
        return self.theta_std[:, _PARAMS.index(name)]

    def summary(self) -> str:
        k = self.t.size // 2
        lines = [f"LeakageTrack ({self.side or 'single cylinder'}), {self.t.size} updates",
                 f"  mid-log: beta = {self.bulk_modulus[k]:.4g} +- {self.bulk_modulus_std[k]:.2g} Pa, "
                 f"C_int = {self.theta[k, 1]:.3g} +- {self.theta_std[k, 1]:.2g}, "
                 f"C_ext = {self.theta[k, 2]:.3g} +- {self.theta_std[k, 2]:.2g} m5/(N s)"]
        if self.change is not None:
            lines.append("  " + self.change.summary())
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def _names(log: "SweepLog", side: str | None) -> dict[str, str]:
    if log.dof == 2:
        if side not in ("left", "right"):
            raise ParameterError("side", side, "'left' or 'right' for a 2-DoF log")
        s = f"_{side}"
    else:
        if side is not None:
            raise ParameterError("side", side, "None for a 1-DoF log")
        s = ""
    return {"z": f"z{s}", "pa": f"p{s}_a", "pb": f"p{s}_b", "qa": f"q{s}_a", "qb": f"q{s}_b"}


def _geometry(log: "SweepLog", side: str | None, area: float | None, vol: float | None) -> tuple[float, float]:
    cyl = None
    if log.rig is not None:
        cyl = getattr(log.rig, f"cylinder_{side or 'left'}", None)
    area = area if area is not None else getattr(cyl, "piston_area_m2", None)
    vol = vol if vol is not None else getattr(cyl, "chamber_volume_m3", None)
    if area is None or vol is None:
        raise ParameterError("piston_area_m2/chamber_volume_m3", (area, vol),
                             "both, from the rig file [cylinder] table or as arguments",
                             where=log.source.path)
    return float(area), float(vol)


def _regression(log: SweepLog, states: StateEstimate, side: str | None, area: float, vol: float, update_rate_hz: float
                ) -> tuple:
    nm = _names(log, side)
    missing = [nm[k] for k in ("qa", "qb") if not log.has(nm[k])]
    if missing:
        raise FlowsMissingError(log.source.path, missing, list(log.channels))
    for k in ("z", "pa", "pb"):
        if nm[k] not in states:
            raise MissingChannelError("state estimate", [nm[k]], list(states.estimates),
                                      fix="estimate it with estimate_states first")
    ez, ea, eb = states[nm["z"]], states[nm["pa"]], states[nm["pb"]]
    z, v = ez.value, ez.d1
    pa, pb, dpa, dpb = ea.value, eb.value, ea.d1, eb.d1
    qa, qb = log.channel(nm["qa"]), log.channel(nm["qb"])
    dp = pa - pb
    n = z.size
    yA, yB = qa + area * v, qb - area * v
    HA = np.column_stack([(vol - area * z) * dpa, dp, pa]) * _SCALE
    HB = np.column_stack([(vol + area * z) * dpb, -dp, pb]) * _SCALE
    stride = max(1, int(round(log.rate_hz / update_rate_hz)))
    nb = n // stride
    cut = nb * stride

    def blockmean(x: FloatArray) -> FloatArray:
        return x[:cut].reshape(nb, stride, *x.shape[1:]).mean(axis=1)

    # first pass: ordinary LS on all samples for the nominal 1/beta (error-variance weights)
    H_all = np.vstack([HA, HB])
    th0 = np.linalg.lstsq(H_all, np.concatenate([yA, yB]), rcond=None)[0]
    inv_beta = max(th0[0] * _SCALE[0], 1e-12)
    rq = {}
    for key in ("qa", "qb"):
        qn = states.measured(nm[key]).noise.r if nm[key] in states else float(np.var(np.diff(log.channel(nm[key])))) / 2
        rq[key] = qn
    varA = rq["qa"] / stride + area**2 * ez.std(1) ** 2 + ((vol - area * z) * inv_beta) ** 2 * ea.std(1) ** 2
    varB = rq["qb"] / stride + area**2 * ez.std(1) ** 2 + ((vol + area * z) * inv_beta) ** 2 * eb.std(1) ** 2
    t = blockmean(log.t)
    return (t, blockmean(HA), blockmean(HB), blockmean(yA), blockmean(yB), blockmean(varA),
            blockmean(varB), th0, stride)


def track_leakage(
    log: "SweepLog",
    states: "StateEstimate",
    *,
    side: str | None = "left",
    update_rate_hz: float = 100.0,
    drift: Mapping[str, float] | None = None,
    piston_area_m2: float | None = None,
    chamber_volume_m3: float | None = None,
    detect: bool = True,
    threshold: float = 25.0,
) -> LeakageTrack:
    """Track ``1/beta``, ``C_int`` and ``C_ext`` of one cylinder along the log.

    Parameters
    ----------
    log : SweepLog
        With entrance flows ``q_<side>_a``, ``q_<side>_b`` (or ``q_a``, ``q_b``).
    states : StateEstimate
        From :func:`estimate_states` on the same log (needs the side's displacement and both
        pressures; flows too, for their noise levels).
    side : {"left", "right"} or None
        Cylinder of a 2-DoF log; None for a 1-DoF log.
    update_rate_hz : float
        The continuity rows are averaged over blocks of ``rate / update_rate_hz`` samples
        (exact: the equation is linear in the parameters) and the filter updates once per block.
    drift : mapping, optional
        Random-walk intensities [unit/sqrt(s)] by ``"inv_bulk_modulus"``,
        ``"leakage_internal"``, ``"leakage_external"``; default 1 %, 5 % and 5 % per sqrt(s)
        of the whole-log least-squares values (with floors 1e-12 and 1e-13 m⁵/(N s)).
    piston_area_m2, chamber_volume_m3 : float, optional
        Override the rig description.
    detect : bool
        Also run :func:`detect_leakage_change`.
    threshold : float
        Likelihood-ratio threshold of the change detection.

    Returns
    -------
    LeakageTrack

    Raises
    ------
    FlowsMissingError
        The log has no flow channels for this side: leakage cannot be tracked.
    ParameterError
        Geometry missing (no rig description and no arguments), bad ``side``.

    Notes
    -----
    Measurement noise per block row: flow-sensor variance / block length plus the
    propagated smoothed-state variances ``A² var(z') + ((V0 -+ A z)/beta)² var(P')`` (not
    reduced by averaging: smoothed errors are correlated over a block).
    """
    area, vol = _geometry(log, side, piston_area_m2, chamber_volume_m3)
    t, HA, HB, yA, yB, vA, vB, th0, stride = _regression(log, states, side, area, vol, update_rate_hz)
    dt_b = stride * log.dt_s
    base = np.abs(th0 * _SCALE)
    d_default = np.array([0.01 * max(base[0], 1e-11), 0.05 * max(base[1], 1e-12), 0.05 * max(base[2], 1e-13)])
    dr = dict(drift or {})
    bad = sorted(set(dr) - set(_PARAMS))
    if bad:
        raise ParameterError("drift", bad, f"keys among {list(_PARAMS)}")
    d = np.array([dr.get(k, d_default[i]) for i, k in enumerate(_PARAMS)])
    kf = KalmanFilter(dim_x=3, dim_z=2)
    kf.x = th0.copy()
    kf.P = np.diag((10 * np.maximum(np.abs(th0), [1.0, 0.1, 0.1])) ** 2)
    kf.F = np.eye(3)
    kf.Q = np.diag((d / _SCALE) ** 2 * dt_b)
    nb = t.size
    xf, Pf = np.empty((nb, 3)), np.empty((nb, 3, 3))
    for k in range(nb):
        kf.predict()
        kf.update(np.array([yA[k], yB[k]]), R=np.diag([vA[k], vB[k]]), H=np.vstack([HA[k], HB[k]]))
        xf[k], Pf[k] = kf.x, kf.P
    xs, Ps, _, _ = kf.rts_smoother(xf, Pf)
    sd = lambda P: np.sqrt(np.clip(np.diagonal(P, axis1=1, axis2=2), 0, None)) * _SCALE  # noqa: E731 - one expression, applied to each covariance below
    change = _detect(t, HA, HB, yA, yB, vA, vB, threshold) if detect else None
    return LeakageTrack(side=side, t=t, theta=xs * _SCALE, theta_std=sd(Ps),
                        theta_filtered=xf * _SCALE, theta_filtered_std=sd(Pf), drift=d,
                        change=change, piston_area_m2=area, chamber_volume_m3=vol,
                        notes=(f"rows averaged over {stride} samples ({1 / dt_b:.4g} Hz updates)",))


def _detect(t: FloatArray, HA: FloatArray, HB: FloatArray, yA: FloatArray, yB: FloatArray,
            vA: FloatArray, vB: FloatArray, threshold: float, min_blocks: int = 20) -> LeakageChange:
    wA, wB = 1.0 / vA, 1.0 / vB
    N = np.einsum("k,ki,kj->kij", wA, HA, HA) + np.einsum("k,ki,kj->kij", wB, HB, HB)
    b = (wA * yA)[:, None] * HA + (wB * yB)[:, None] * HB
    yy = float(np.sum(wA * yA**2 + wB * yB**2))

    def resid(theta: FloatArray, j: int) -> FloatArray:
        # theta layout: [1/beta, C_ext, C_int before, C_int after] (kept first, split last)
        c = np.where(np.arange(t.size) < j, theta[2], theta[3])
        rA = (yA - HA[:, 0] * theta[0] - HA[:, 2] * theta[1] - HA[:, 1] * c) * np.sqrt(wA)
        rB = (yB - HB[:, 0] * theta[0] - HB[:, 2] * theta[1] - HB[:, 1] * c) * np.sqrt(wB)
        return rA + rB

    fit = two_segment_fit(N, b, yy, 2 * t.size, split=1, min_blocks=min_blocks, resid_fn=resid)
    s = _SCALE[1]
    sd = np.sqrt(np.diag(fit.cov))
    return LeakageChange(detected=fit.lr > threshold, t_s=float(0.5 * (t[fit.j - 1] + t[fit.j])),
                         t_conf_int_s=np.array([t[fit.j_lo - 1], t[fit.j_hi]]),
                         before=float(fit.theta[2] * s), after=float(fit.theta[3] * s),
                         before_std=float(sd[2] * s), after_std=float(sd[3] * s), lr=fit.lr,
                         threshold=float(threshold))


def detect_leakage_change(
    log: "SweepLog",
    states: "StateEstimate",
    *,
    side: str | None = "left",
    update_rate_hz: float = 100.0,
    piston_area_m2: float | None = None,
    chamber_volume_m3: float | None = None,
    threshold: float = 25.0,
) -> LeakageChange:
    """Find one step in internal leakage by two-segment maximum likelihood.

    Every split time (at least 20 blocks from either end) is tried: the weighted continuity
    regression with ``1/beta`` and ``C_ext`` common and ``C_int`` different before and after
    is solved from cumulative normal-equation sums (O(n)).  The split with the smallest
    residual is the estimate; the step time's interval is the set of splits within the 95 %
    chi-square(1) likelihood-ratio bound, and the standard errors are inflated by the lag-1
    residual autocorrelation factor ``(1 + rho)/(1 - rho)``.  Parameters as
    :func:`track_leakage`.
    """
    area, vol = _geometry(log, side, piston_area_m2, chamber_volume_m3)
    t, HA, HB, yA, yB, vA, vB, _, _ = _regression(log, states, side, area, vol, update_rate_hz)
    return _detect(t, HA, HB, yA, yB, vA, vB, threshold)

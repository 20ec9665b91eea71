"""Continuity least squares (paper eq. 1), per cylinder, where entrance flows are logged:

    Q_A + A_a z' = (V_a - A_a z) dP_A/dt * (1/beta) + (P_A - P_B) C_int + P_A C_ext
    Q_B - A_b z' = (V_b + A_b z) dP_B/dt * (1/beta) + (P_B - P_A) C_int + P_B C_ext

(each chamber with its own piston area and mid-stroke volume: a single-rod cylinder's differ)

linear in (1/beta, C_int, C_ext) once the piston velocity and pressure rates are known.  They
are the derivatives of the raw signals formed at full rate (d/dt commutes with the low-pass),
then every column passes the same low-pass as the equation of motion; the differentiated
pressure noise in the 1/beta column is corrected for (errors in variables).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from rigid.identify._prep import Geometry, LogData
from rigid.identify._regress import N_BLOCKS, LSFit, fit_wls

__all__ = ["SideHydraulics", "fit_hydraulics", "EIV_MAX_SHARE", "OFFSET_CHI2_P", "PRESSURE_ZERO_STD_PA"]

#: largest share of the 1/beta column's energy that regressor noise may have for the
#: errors-in-variables correction to be applied
EIV_MAX_SHARE = 0.25
#: constant flows per chamber and log count as present when their chi-square exceeds the
#: quantile of this tail probability
OFFSET_CHI2_P = 1e-3
#: the standard deviation of a pressure sensor's zero offset the continuity fit's error allows
#: for, each sensor on its own: 0.1 % of a 25-MPa transducer's span [Pa]
PRESSURE_ZERO_STD_PA = 25e3


def _offset_sensitivity(fit: LSFit, X: np.ndarray, y: np.ndarray, g: np.ndarray, t: np.ndarray, lag: int,
                        noise_xtx: np.ndarray | None, chamber: np.ndarray) -> LSFit:
    """Widen the covariance by the estimate's sensitivity to constant flows (sensor offsets).

    Zero offsets of the pressure sensors enter the leak terms as a constant flow (C_int
    (off_A - off_B): 7 % of the internal leakage flow at a 50 kPa offset difference and a
    0.75 MPa static load pressure), flow-meter offsets directly; the fit without constants
    then absorbs them into C_int and C_ext.  The equations are solved once more with a constant
    per chamber and log; when those constants are significant (chi-square beyond the
    :data:`OFFSET_CHI2_P` quantile), the shift of every parameter is added as a correlated
    error (the values stay those of the better determined fit without constants).
    """
    from scipy.stats import chi2

    groups = [(gi, ch) for gi in np.unique(g) for ch in (0.0, 1.0)]
    C = np.column_stack([((g == gi) & (chamber == ch)).astype(float) for gi, ch in groups])
    p = X.shape[1]
    nx = None
    if noise_xtx is not None:
        nx = np.zeros((p + C.shape[1], p + C.shape[1]))
        nx[:p, :p] = noise_xtx
    names = list(fit.names) + [f"q0_{k}" for k in range(C.shape[1])]
    other = fit_wls(np.hstack([X, C]), y, names, lag=lag, groups=g, time_index=t, noise_xtx=nx)
    q0 = other.values[p:]
    cq = other.cov[p:, p:]
    try:
        stat = float(q0 @ np.linalg.solve(cq, q0))
    except np.linalg.LinAlgError:
        return fit
    if not np.isfinite(stat) or stat <= chi2.isf(OFFSET_CHI2_P, q0.size):
        return fit
    d = other.values[:p] - fit.values
    return replace(fit, cov=fit.cov + np.outer(d, d))


def _pressure_zero_sensitivity(fit: LSFit, X: np.ndarray, chamber: np.ndarray) -> LSFit:
    """Widen the covariance by the zero offsets a pressure sensor may have (:data:`PRESSURE_ZERO_STD_PA`).

    An offset o_A of chamber A's sensor shifts the leak columns by a constant (P_A - P_B and
    P_A by o_A, P_B - P_A by -o_A), which the fit without constants answers with the flow
    -(C_int + C_ext) o_A in chamber A's equation and C_int o_A in B's.  Where the pressure
    difference hardly moves about its static load value (a small stroke, a short log), that
    constant flow is indistinguishable from leakage: the constants of
    :func:`_offset_sensitivity` are then too poorly determined to be significant while they
    bias C_int by (o_A - o_B) / (P_A - P_B) all the same (+8.6 % at z = 6.6 on a 3.7-s plant
    sweep with offsets of 30 and -20 kPa; z = 1.2 with this term).  Each sensor's first-order
    shift of every parameter at that offset is added as a correlated error (one sensor per
    chamber, common to every log of the side); the values are unchanged.
    """
    ci, ce = float(fit.get("c_int")[0]), float(fit.get("c_ext")[0])
    a = chamber == 0.0
    scale = np.sqrt(np.sum(X**2, axis=0))
    scale[scale == 0] = 1.0
    cov = fit.cov.copy()
    for own in (a, ~a):  # the sensor of chamber A, then of chamber B
        r = np.where(own, ci + ce, -ci) * PRESSURE_ZERO_STD_PA
        shift = np.linalg.lstsq(X / scale, r, rcond=None)[0] / scale
        cov += np.outer(shift, shift)
    return replace(fit, cov=cov)


@dataclass(frozen=True, slots=True, kw_only=True)
class SideHydraulics:
    """Continuity regression of one cylinder.

    Attributes
    ----------
    side : str
    fit : LSFit
        Columns ``inv_beta`` [1/Pa], ``c_int`` and ``c_ext`` [m^5/(N s)].
    bulk_modulus_Pa, bulk_modulus_std_Pa : float
        beta = 1 / inv_beta and its delta-method standard error.
    leak_fraction : float
        RMS internal-leakage flow over RMS piston flow A z' (how well leakage is excited).
    """

    side: str
    fit: LSFit
    bulk_modulus_Pa: float
    bulk_modulus_std_Pa: float
    leak_fraction: float


def fit_hydraulics(data: list[LogData], geo: Geometry, side: str) -> SideHydraulics:
    """Fit 1/beta, C_int, C_ext of one side jointly over all logs."""
    side_key = "left" if geo.dof == 1 else side
    areas = geo.chambers(side_key).areas
    if areas is None:
        raise ValueError(f"no piston areas for the {side_key} cylinder")  # geometry_of refuses such a rig
    area_a, area_b = areas
    area = 0.5 * (area_a + area_b)  # the piston flow's scale (leak_fraction)
    Xs, ys, gs, ts = [], [], [], []
    piston, leak_reg = [], []
    eiv = 0.0  # expected regressor-noise energy of the 1/beta column (errors in variables)
    for i, d in enumerate(data):
        c = d.cols
        v = c[f"vp_{side_key}"]
        pa, pb = c[f"p_{side_key}_a"], c[f"p_{side_key}_b"]
        qa, qb = c[f"q_{side_key}_a"], c[f"q_{side_key}_b"]
        # the chamber-volume products (V0 -+ A z) dP/dt are formed at full rate, then filtered
        # (L[V dP/dt], not L[V] L[dP/dt]: the pitch mode's ringing is in both factors and their
        # product would otherwise bias beta by ~1 % on pitch sweeps); see _prep._volume_rate
        vdpa, vdpb = c[f"vdp_{side_key}_a"], c[f"vdp_{side_key}_b"]
        XA = np.column_stack([vdpa, pa - pb, pa])
        XB = np.column_stack([vdpb, pb - pa, pb])
        n = v.size
        eiv += n * (d.noise_var.get(f"vdp_{side_key}_a", 0.0) + d.noise_var.get(f"vdp_{side_key}_b", 0.0))
        Xs += [XA, XB]
        ys += [qa + area_a * v, qb - area_b * v]
        gs += [np.full(n, i), np.full(n, i)]
        ts += [np.arange(n), np.arange(n)]
        piston.append(area * v)
        leak_reg.append(pa - pb)
    X, y, g = np.vstack(Xs), np.concatenate(ys), np.concatenate(gs)
    lag = int(np.clip(max(int(np.ceil(d.rate_hz / max(d.f_exc_hz[0], 0.2))) for d in data), 5, 400))
    # both chambers' equations at one instant share the pressure noise: their scores are summed
    # errors in variables: the differentiated pressure noise in the 1/beta column attenuates it
    # (beta comes out high, ~1 % on pitch sweeps).  Correct for the known noise energy when it is
    # a modest share of the column's energy; when it is not (the correction would rest on the
    # noise estimate itself), leave the estimate and widen its error by the possible bias.
    share = eiv / float(X[:, 0] @ X[:, 0]) if eiv > 0 else 0.0
    noise_xtx = np.zeros((3, 3))
    noise_xtx[0, 0] = eiv
    fit = fit_wls(X, y, ["inv_beta", "c_int", "c_ext"], lag=lag, groups=g, time_index=np.concatenate(ts),
                  noise_xtx=noise_xtx if 0 < share <= EIV_MAX_SHARE else None, blocks=N_BLOCKS)
    if share > EIV_MAX_SHARE:
        cov = fit.cov.copy()
        cov[0, 0] += (share * fit.values[0]) ** 2
        fit = replace(fit, cov=cov)
    chamber = np.concatenate([np.zeros(len(a)) if k % 2 == 0 else np.ones(len(a)) for k, a in enumerate(ys)])
    fit = _offset_sensitivity(fit, X, y, g, np.concatenate(ts), lag, noise_xtx if 0 < share <= EIV_MAX_SHARE else None,
                              chamber)
    fit = _pressure_zero_sensitivity(fit, X, chamber)
    inv_b, inv_b_std = fit.get("inv_beta")
    beta = 1.0 / inv_b if inv_b > 0 else float("nan")
    beta_std = inv_b_std * beta**2 if inv_b > 0 else float("nan")
    ci = fit.get("c_int")[0]
    frac = float(np.sqrt(np.mean((ci * np.concatenate(leak_reg)) ** 2)) / np.sqrt(np.mean(np.concatenate(piston) ** 2)))
    return SideHydraulics(side=side, fit=fit, bulk_modulus_Pa=beta, bulk_modulus_std_Pa=beta_std,
                          leak_fraction=abs(frac))

"""Continuity least squares (paper eq. 1), per cylinder, where entrance flows are logged:

    Q_A + A z' = (V0 - A z) dP_A/dt * (1/beta) + (P_A - P_B) C_int + P_A C_ext
    Q_B - A z' = (V0 + A z) dP_B/dt * (1/beta) + (P_B - P_A) C_int + P_B C_ext

linear in (1/beta, C_int, C_ext) once the piston velocity and pressure rates are known (from
the smoother).  Both sides pass through the same low-pass as the equation of motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rigid.identify._prep import Geometry, LogData
from rigid.identify._regress import LSFit, fit_wls

__all__ = ["SideHydraulics", "fit_hydraulics"]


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
    area = geo.area_left_m2 if side == "left" else geo.area_right_m2
    v0 = geo.volume_left_m3 if side == "left" else geo.volume_right_m3
    if geo.dof == 1:
        area, v0, side_key = geo.area_left_m2, geo.volume_left_m3, "left"
    else:
        side_key = side
    Xs, ys, gs, ts = [], [], [], []
    piston, leak_reg = [], []
    for i, d in enumerate(data):
        c = d.cols
        z, v = c[f"zp_{side_key}"], c[f"vp_{side_key}"]
        pa, pb = c[f"p_{side_key}_a"], c[f"p_{side_key}_b"]
        dpa, dpb = c[f"dp_{side_key}_a"], c[f"dp_{side_key}_b"]
        qa, qb = c[f"q_{side_key}_a"], c[f"q_{side_key}_b"]
        XA = np.column_stack([(v0 - area * z) * dpa, pa - pb, pa])
        XB = np.column_stack([(v0 + area * z) * dpb, pb - pa, pb])
        Xs += [XA, XB]
        ys += [qa + area * v, qb - area * v]
        gs += [np.full(z.size, i), np.full(z.size, i)]
        ts += [np.arange(z.size), np.arange(z.size)]
        piston.append(area * v)
        leak_reg.append(pa - pb)
    X, y, g = np.vstack(Xs), np.concatenate(ys), np.concatenate(gs)
    lag = int(np.clip(max(int(np.ceil(d.rate_hz / max(d.f_exc_hz[0], 0.2))) for d in data), 5, 400))
    # both chambers' equations at one instant share the pressure noise: their scores are summed
    fit = fit_wls(X, y, ["inv_beta", "c_int", "c_ext"], lag=lag, groups=g, time_index=np.concatenate(ts))
    inv_b, inv_b_std = fit.get("inv_beta")
    beta = 1.0 / inv_b if inv_b > 0 else float("nan")
    beta_std = inv_b_std * beta**2 if inv_b > 0 else float("nan")
    ci = fit.get("c_int")[0]
    frac = float(np.sqrt(np.mean((ci * np.concatenate(leak_reg)) ** 2)) / np.sqrt(np.mean(np.concatenate(piston) ** 2)))
    return SideHydraulics(side=side, fit=fit, bulk_modulus_Pa=beta, bulk_modulus_std_Pa=beta_std,
                          leak_fraction=abs(frac))

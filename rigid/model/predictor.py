"""The entrance-flow predictor (docs/design.md section 2.2, paper Table 2) as a table.

The servo's feed-forward: from the pre-defined displacement z_pre = S sin(phi(t)) and chamber-A
pressure P_A,pre, the pressure difference the predictor believes the motion needs,

    dP_pre = (m z_pre'' + c z_pre' + k z_pre + m g - F_preload + F_fric(z_pre')) / A,

gives P_B,pre = P_A,pre + dP_pre, and the continuity equation (paper eq. 1) gives the entrance
flows Q_A, Q_B and all their time derivatives, exactly (Taylor-series arithmetic).  What the
predictor knows (spring, friction, leakage, geometry) is the model's ``servo``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt
import pandas as pd

from rigid.exceptions import ParameterError
from rigid.model import _kernels as K
from rigid.model.excitation import Excitation

__all__ = ["predict_flows"]


def predict_flows(osc, excitation: Excitation | tuple[Excitation, Excitation],  # noqa: ANN001 - ``osc``: an Oscillator (any object with its fields)
                  t: npt.ArrayLike, *, mode: Literal["heave", "pitch"] = "heave",
                  side: Literal["left", "right"] = "left", derivatives: int = 2) -> pd.DataFrame:
    """Pre-defined displacement and pressures, entrance flows and their derivatives.

    Parameters
    ----------
    osc : Oscillator1DoF or Oscillator2DoF
    excitation : Excitation or pair
        As for :func:`rigid.model.simulate`.
    t : array_like
        Times [s].
    mode, side
        2-DoF: which command (heave / pitch) and which cylinder's predictor.
    derivatives : int
        Highest time derivative to return (0-3).

    Returns
    -------
    pandas.DataFrame
        Columns ``z_pre`` [m], ``p_a_pre``, ``p_b_pre`` [Pa], ``q_a``, ``q_b`` [m^3/s] and their
        derivatives ``d1_q_a`` [m^3/s^2], ``d2_q_a`` ..., ``d1_z_pre`` [m/s], ... .

    Examples
    --------
    >>> from rigid.model import get_preset, FixedSine
    >>> from rigid.model.predictor import predict_flows
    >>> df = predict_flows(get_preset("paper-1dof"), FixedSine(freq_hz=5, stroke_m=0.1, duration_s=1), [0.0])
    >>> round(float(df["d1_z_pre"][0]), 4)   # z_pre' at t = 0: S 2 pi f = 0.1 x 2 pi x 5
    3.1416
    """
    from rigid.model.simulate import pack

    if not (isinstance(derivatives, int) and 0 <= derivatives <= 3):
        raise ParameterError("derivatives", derivatives, "an integer 0..3", "predict_flows")
    if side not in ("left", "right"):
        raise ParameterError("side", side, "'left' or 'right'", "predict_flows")
    p = pack(osc, excitation, mode=mode)
    sp, kind, ep = (p.spL, p.kindL, p.epL) if side == "left" or p.dof == 1 else (p.spR, p.kindR, p.epR)
    tt = np.ascontiguousarray(np.asarray(t, dtype=np.float64).ravel())
    n = derivatives + 1
    out = np.empty((tt.size, 5 * n))
    K.predictor_table(kind, ep, tt, sp, n, out)
    cols = {}
    for j, name in enumerate(("z_pre", "p_a_pre", "p_b_pre", "q_a", "q_b")):
        for k in range(n):
            cols[name if k == 0 else f"d{k}_{name}"] = out[:, j * n + k]
    return pd.DataFrame({"t": tt, **cols})

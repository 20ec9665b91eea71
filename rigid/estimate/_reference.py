"""Reference path: filterpy ``KalmanFilter`` + ``rts_smoother``, time-varying, exact (private).

Slow (a Python loop with several small matrix products per sample) but written with the
library everyone trusts; the fast path is tested against it.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from rigid.estimate._kinematic import ChainModel
from rigid.estimate._raw import CovSequence, RawSmooth

__all__ = ["smooth_reference"]


def smooth_reference(y: npt.NDArray[np.float64], model: ChainModel) -> RawSmooth:
    """Filter and smooth normalised samples ``y`` with filterpy (update first, then predict).

    Parameters
    ----------
    y : (n,) array
        Normalised measurements.
    model : ChainModel
        Normalised model and prior (prior = state at the first sample, before its update).
    """
    from filterpy.kalman import KalmanFilter  # imported when used: the fast path needs no filterpy

    m = model.m
    n = int(y.size)
    kf = KalmanFilter(dim_x=m, dim_z=1)
    kf.x = model.x0.copy()
    kf.P = model.P0.copy()
    kf.F = model.F.copy()
    kf.Q = model.Q.copy()
    H = np.zeros((1, m))
    H[0, 0] = 1.0
    kf.H = H
    kf.R = np.array([[model.r]])
    xf, Pf, xp, Pp = kf.batch_filter(y, update_first=True)
    xs, Ps, _, _ = kf.rts_smoother(xf, Pf, Fs=[model.F] * n, Qs=[model.Q] * n)
    # priors for sample k: x0/P0 for k = 0, else the prediction saved at k - 1
    x_prior0 = np.concatenate([model.x0[None, 0], xp[:-1, 0]])
    P_prior00 = np.concatenate([model.P0[None, 0, 0], Pp[:-1, 0, 0]])
    innov = y - x_prior0
    S = P_prior00 + model.r
    empty = np.zeros((0, m, m))
    return RawSmooth(
        xs=np.asarray(xs),
        Ps=CovSequence(head=np.asarray(Ps), steady=np.asarray(Ps[-1]), tail=empty, n=n),
        Pf=CovSequence(head=np.asarray(Pf), steady=np.asarray(Pf[-1]), tail=empty, n=n),
        innov=innov,
        S=S,
        n_transient=0,
        n_tail=0,
    )

"""Two-segment maximum-likelihood change point in one coefficient of a linear regression."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.stats import chi2

__all__ = ["SplitFit", "two_segment_fit"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class SplitFit:
    """Internal result: best split block, coefficients, covariance, statistics."""

    j: int
    j_lo: int
    j_hi: int
    theta: FloatArray        # (p + 1,): common..., before, after (split coefficient last two)
    cov: FloatArray
    lr: float
    rss_curve: FloatArray
    inflation: float


def two_segment_fit(N_blocks: FloatArray, b_blocks: FloatArray, yy: float, n_rows: int,
                    split: int, min_blocks: int, resid_fn: Callable[[FloatArray, int], FloatArray]) -> SplitFit:
    """Best split of coefficient ``split`` into before/after values, by weighted least squares.

    Parameters
    ----------
    N_blocks : (nb, p, p) array
        Per-block normal matrices ``sum w h h'`` of the weighted rows.
    b_blocks : (nb, p) array
        Per-block ``sum w h y``.
    yy : float
        ``sum w y²``.
    n_rows : int
        Number of rows (for the residual variance).
    split : int
        Index of the coefficient allowed to step.
    min_blocks : int
        Fewest blocks on either side of the split.
    resid_fn : callable
        ``resid_fn(theta_before, theta_after, j)`` -> weighted residuals, to measure their
        lag-1 autocorrelation (variance inflation for correlated errors).
    """
    nb, p, _ = N_blocks.shape
    cN = np.concatenate([np.zeros((1, p, p)), np.cumsum(N_blocks, axis=0)])
    cb = np.concatenate([np.zeros((1, p)), np.cumsum(b_blocks, axis=0)])
    js = np.arange(min_blocks, nb - min_blocks + 1)
    keep = [i for i in range(p) if i != split]
    q = p + 1
    Ns = np.zeros((js.size, q, q))
    bs = np.zeros((js.size, q))
    Nb, Na = cN[js], cN[-1][None] - cN[js]
    bb, ba = cb[js], cb[-1][None] - cb[js]
    # layout: kept coefficients (in order), then split-before, split-after
    kk = np.ix_(range(len(keep)), range(len(keep)))
    Ns[:, kk[0], kk[1]] = (Nb + Na)[:, keep][:, :, keep]
    Ns[:, :len(keep), len(keep)] = Nb[:, keep, split]
    Ns[:, :len(keep), len(keep) + 1] = Na[:, keep, split]
    Ns[:, len(keep), :len(keep)] = Nb[:, split, keep]
    Ns[:, len(keep) + 1, :len(keep)] = Na[:, split, keep]
    Ns[:, len(keep), len(keep)] = Nb[:, split, split]
    Ns[:, len(keep) + 1, len(keep) + 1] = Na[:, split, split]
    bs[:, :len(keep)] = (bb + ba)[:, keep]
    bs[:, len(keep)] = bb[:, split]
    bs[:, len(keep) + 1] = ba[:, split]
    theta = np.linalg.solve(Ns, bs[:, :, None])[:, :, 0]
    rss = yy - np.einsum("ij,ij->i", theta, bs)
    theta0 = np.linalg.solve(cN[-1], cb[-1])
    rss0 = yy - float(theta0 @ cb[-1])
    i = int(np.argmin(rss))
    s2 = float(rss[i]) / max(n_rows - q, 1)
    r = resid_fn(theta[i], int(js[i]))
    rho = float(np.clip(np.corrcoef(r[:-1], r[1:])[0, 1], -0.95, 0.95)) if r.size > 3 else 0.0
    infl = max((1 + rho) / (1 - rho), 1.0)
    s2e = s2 * infl
    crit = chi2.ppf(0.95, 1)
    ok = np.flatnonzero((rss - rss[i]) / s2e <= crit)
    cov = s2e * np.linalg.inv(Ns[i])
    return SplitFit(j=int(js[i]), j_lo=int(js[ok.min()]), j_hi=int(js[ok.max()]), theta=theta[i],
                    cov=cov, lr=float((rss0 - rss[i]) / s2e), rss_curve=rss, inflation=infl)

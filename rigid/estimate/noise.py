"""Maximum-likelihood noise levels of a kinematic-chain channel.

Measurement-noise variance ``r`` and process intensity ``q`` of the model in
:mod:`rigid.estimate._kinematic` are estimated per channel from the innovations of the
steady-state Kalman filter.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize_scalar

from rigid.estimate._fast import smooth_fast
from rigid.estimate._kernels import steady_mse
from rigid.estimate._kinematic import (
    _PRIOR_WINDOW_TAU, MODELS, make_model, prior_mean_batch, process_noise, steady_prediction_sda, transition,
)
from rigid.exceptions import ConvergenceWarning, DataQualityError, ParameterError

__all__ = ["NoiseParameters", "estimate_noise", "NOISE_METHODS", "quantum_of", "quantisation_variance"]

FloatArray = npt.NDArray[np.float64]

#: allowed values of ``method``
NOISE_METHODS = ("steady", "exact")
_LOG10_BOUNDS = (-30.0, 8.0)
#: longest stretch of samples used by the steady-state likelihood (blocks beyond): a 1-h log at
#: 2 kHz whole.  Blocks of a sweep are not a sample of its likelihood: eight blocks of 8 192
#: samples put q/r of a 1-7 Hz sweep's displacement 0.6 decades low (the smoother then too
#: narrow: the mass of a 10-min log moved with the low-pass by twice its standard error)
MAX_SAMPLES = 1 << 23
#: samples of the scout likelihood that places the coarse grid's bracket on long series
SCOUT_SAMPLES = 1 << 13
#: series at least this long (samples of the likelihood) use the scout
SCOUT_MIN_SAMPLES = 1 << 15


@dataclass(frozen=True, slots=True, kw_only=True)
class NoiseParameters:
    """Noise levels of one channel's kinematic model.

    Attributes
    ----------
    channel : str
        Channel name.
    model : str
        ``"constant_acceleration"`` or ``"constant_jerk"``.
    r : float
        Measurement-noise variance [unit²] (e.g. m² for a displacement).
    q : float
        Process intensity: two-sided PSD of the white ``m``-th derivative driving the chain
        (jerk for 3 states, snap for 4) [unit² s^(1-2m)].
    source : str
        ``"mle"`` (estimated) or ``"user"`` (given through ``noise=``).
    log_r_std, log_q_std : float
        Standard errors of ``ln r`` and ``ln q`` from the curvature of the likelihood
        (NaN for user values).  Relative standard errors of ``r`` and ``q``, to first order.
    corr_log_rq : float
        Correlation of the two log estimates.
    log_likelihood : float
        Maximised Gaussian log-likelihood of the innovations (NaN for user values).
    n_samples : int
        Samples used.
    success : bool
        Whether the optimiser converged inside its bounds.
    message : str
        Optimiser / bounds diagnostics.
    """

    channel: str
    model: str
    r: float
    q: float
    source: str = "mle"
    log_r_std: float = float("nan")
    log_q_std: float = float("nan")
    corr_log_rq: float = float("nan")
    log_likelihood: float = float("nan")
    n_samples: int = 0
    success: bool = True
    message: str = ""

    @property
    def sigma(self) -> float:
        """Measurement-noise standard deviation ``sqrt(r)`` [unit]."""
        return float(np.sqrt(self.r))

    def r_conf_int(self, alpha: float = 0.05) -> FloatArray:
        """Confidence interval ``[lo, hi]`` of ``r`` (log-normal approximation)."""
        from scipy.stats import norm

        z = norm.ppf(1 - alpha / 2)
        return np.array([self.r * np.exp(-z * self.log_r_std), self.r * np.exp(z * self.log_r_std)])

    def summary(self) -> str:
        """One line: channel, sigma and q with relative standard errors."""
        return (f"{self.channel}: sigma = {self.sigma:.4g} (+-{100 * self.log_r_std / 2:.2g} %), "
                f"q = {self.q:.4g} (+-{100 * self.log_q_std:.2g} %), {self.source}")


#: steady filters by (m, lam): they depend on the ratio only, and the coarse grid's are the
#: same for every channel and log (bounded: cleared when full)
_FILTERS: dict[tuple[int, float], tuple[FloatArray, float, FloatArray, float] | None] = {}
_FILTERS_MAX = 4096
_MISSING = object()


def _steady_filter(m: int, lam: float) -> tuple[FloatArray, float, FloatArray, float] | None:
    """``(K, S, den, rho)`` of the normalised chain's steady filter at ``q/r = lam`` (``r = 1``):
    gain, innovation variance, all-pole polynomial ``np.poly(eigvals(A))`` of the innovations
    and spectral radius of ``A = (I - K e_1') F``; None where the doubling fails.  Cached."""
    key = (m, float(lam))
    got = _FILTERS.get(key, _MISSING)  # one lookup: another channel's thread may clear the cache
    if got is not _MISSING:
        return got  # type: ignore[return-value]
    F = transition(m)
    out = None
    try:
        Pp = steady_prediction_sda(F, lam * process_noise(m, 1.0), 1.0)
    except (np.linalg.LinAlgError, ValueError):
        Pp = None
    if Pp is not None and np.all(np.isfinite(Pp)):
        S = Pp[0, 0] + 1.0
        K = np.ascontiguousarray(Pp[:, 0] / S)
        A = (np.eye(m) - np.outer(K, np.eye(m)[0])) @ F
        poles = np.linalg.eigvals(A)
        rho = float(np.max(np.abs(poles)))
        den = np.ascontiguousarray(np.poly(poles).real)
        out = (K, float(S), den, rho)
    if len(_FILTERS) >= _FILTERS_MAX:
        _FILTERS.clear()
    _FILTERS[key] = out
    return out


class _Objective:
    """Innovation variance of the steady-state filter as a function of ``lam = q/r``.

    The steady-state filter's innovations obey ``den(z^-1) e = (1 - z^-1)^m y`` exactly for
    ``k >= m`` (matrix determinant lemma: ``1 - H (zI - A_p)^-1 F K = det(zI - F) /
    det(zI - A_p)``), whatever the initial state.  So ``e`` is one all-pole recursion
    (compiled, the arithmetic of :func:`scipy.signal.lfilter`) over the differenced samples,
    started from the first ``m`` innovations of the state-space filter initialised with the
    same polynomial prior mean as the smoother (a zero start would add a transient of order
    ``1/(1-rho)^m`` that measurably moves the optimum by decades).  Long logs are evaluated on
    ``n_blocks`` evenly spread blocks: the prior means of all the blocks in one least squares
    (:func:`rigid.estimate._kinematic.prior_mean_batch`), the recursions of all the blocks in one
    compiled call (:func:`rigid.estimate._kernels.steady_mse`).  The gain depends on ``lam`` only
    (:func:`_steady_filter`, cached);
    with ``r`` profiled out, ``-2 log L / n = log(mean e²) + const``.
    """

    def __init__(self, y: FloatArray, m: int, method: str, max_samples: int, *,
                 n_blocks: int = 8) -> None:
        self.m = m
        self.method = method
        self.y = y
        self.F = transition(m)
        n = y.size
        if method == "steady":
            if n <= max_samples:
                blocks = y[None, :]
            else:
                nb = n_blocks
                L = max_samples // nb
                starts = np.linspace(0, n - L, nb).astype(int)
                blocks = np.stack([y[s0:s0 + L] for s0 in starts])
            self.blocks = np.ascontiguousarray(blocks)
            self.d = np.ascontiguousarray(np.diff(blocks, n=m, axis=1))
        self.n = int(self.blocks.size) if method == "steady" else int(n)
        self._cache: dict[float, tuple[float, float]] = {}

    def gain(self, lam: float) -> tuple[FloatArray, float] | None:
        """Steady gain and innovation variance ``(K, S)`` at ``lam``, None where the DARE fails."""
        f = _steady_filter(self.m, lam)
        return None if f is None else (f[0], f[1])

    def _mse_steady(self, K: FloatArray, den: FloatArray, rho: float) -> float:
        m = self.m
        if rho >= 1.0:
            return np.inf
        # polynomial prior mean per block (as the smoother's) over three time constants, the
        # first m innovations from the state-space steps, the DF2T state of the all-pole filter
        # from them, then the recursion over the differenced samples (compiled)
        n_fit = min(max(round(_PRIOR_WINDOW_TAU / max(1.0 - rho, 1e-12)), 2 * m + 2),
                    self.blocks.shape[1])
        x0 = np.ascontiguousarray(prior_mean_batch(self.blocks[:, :n_fit], m))
        return steady_mse(self.blocks, self.d, x0, K, self.F, den, self.n)

    def _mse_exact(self, lam: float) -> float:
        raw = smooth_fast(self.y, make_model(self.m, 1.0, lam, self.y))
        Ssteady = raw.S[-1]
        return float(np.mean(raw.innov**2 / raw.S) * Ssteady)

    def eval(self, lam: float) -> tuple[float, float]:
        """``(mean e², S)`` at ``lam``, cached; ``(inf, nan)`` where the DARE fails."""
        if lam in self._cache:
            return self._cache[lam]
        f = _steady_filter(self.m, lam)
        if f is None:
            out = (np.inf, np.nan)
        else:
            K, S, den, rho = f
            mse = self._mse_steady(K, den, rho) if self.method == "steady" else self._mse_exact(lam)
            out = (mse, S)
        self._cache[lam] = out
        return out

    def __call__(self, log10_lam: float) -> float:
        v = self.eval(10.0**log10_lam)[0]
        return float(np.log(v)) if np.isfinite(v) and v > 0 else 1e300


def _grid_argmin(obj: _Objective, grid: FloatArray) -> int:
    """Index of the grid point (log10 lam) with the smallest objective: the bracket of the
    bounded search.

    On a long series the coarse grid (two decades of ``q/r`` a step) is first scanned on a
    *scout*, the same likelihood on :data:`SCOUT_SAMPLES` samples in four evenly spread
    blocks, and the full likelihood then walks the grid downhill from the scout's point until
    neither neighbour is lower: three to five evaluations of the full likelihood instead of
    twenty.  The scout only has to land in the right valley: its short blocks move its optimum
    by up to ~1.5 decades (measured on 1-7 Hz sweeps of 60 s and 10 min, where its grid
    argmin was the full grid's on every channel), and the walk corrects a step or two.  The
    full profile is unimodal except for shallow wiggles far below the optimum (``q/r`` below
    ~1e-20, the filter a near-polynomial fit, log-variance ~0 against ~-13 at the optimum), so
    the walk ends at the full grid's argmin.  Where it ends on a failed evaluation, the whole
    grid is evaluated (the former scan).
    """
    if obj.method != "steady" or obj.n < SCOUT_MIN_SAMPLES:
        return int(np.argmin([obj(g) for g in grid]))
    scout = _Objective(obj.y, obj.m, "steady", SCOUT_SAMPLES, n_blocks=4)
    vals: dict[int, float] = {}

    def f(k: int) -> float:
        if k not in vals:
            vals[k] = obj(grid[k])
        return vals[k]

    j = _walk_down(f, int(np.argmin([scout(g) for g in grid])), grid.size)
    if f(j) >= 1e300:  # no finite likelihood where the walk ended: scan the whole grid
        return int(np.argmin([f(k) for k in range(grid.size)]))
    return j


def _walk_down(f: Callable[[int], float], j: int, size: int) -> int:
    """From index ``j``, step to the lower neighbour of ``f`` on ``0 .. size-1`` until neither
    neighbour is lower: a local minimum of the grid (the global one on a unimodal profile)."""
    while True:
        nb = [k for k in (j - 1, j + 1) if 0 <= k < size]
        best = min(nb, key=f)
        if f(best) < f(j):
            j = best
        else:
            return j


def quantum_of(y: npt.ArrayLike, *, max_samples: int = 200_000) -> float:
    """The converter's step of a quantised channel (its distinct values on one grid), else 0.

    The smallest difference between distinct values of the first ``max_samples`` samples, when
    every distinct value lies on that grid (to 1e-3 of a step); 0 for an unquantised channel.
    """
    u = np.unique(np.asarray(y, dtype=np.float64)[:max_samples])
    if u.size < 3:
        return 0.0
    q = float(np.min(np.diff(u)))
    k = (u - u[0]) / q
    return q if q > 0 and bool(np.all(np.abs(k - np.round(k)) <= 1e-3)) else 0.0


def quantisation_variance(y: npt.ArrayLike) -> float:
    """The variance a converter's rounding adds to a channel, ``q^2 / 12`` (:func:`quantum_of`):
    the floor of its white measurement noise."""
    return quantum_of(y) ** 2 / 12.0


def estimate_noise(
    y: FloatArray,
    dt_s: float,
    *,
    model: str = "constant_jerk",
    method: str = "steady",
    channel: str = "",
    max_samples: int = MAX_SAMPLES,
) -> NoiseParameters:
    """Estimate measurement variance ``r`` and process intensity ``q`` by maximum likelihood.

    Parameters
    ----------
    y : (n,) array
        Channel samples [unit], uniformly sampled.
    dt_s : float
        Sample interval [s].
    model : {"constant_jerk", "constant_acceleration"}
        Kinematic chain (4 or 3 states).
    method : {"steady", "exact"}
        ``"steady"``: likelihood of the steady-state filter's innovations (one compiled all-pole
        recursion per evaluation; logs longer than ``max_samples`` are evaluated on
        eight evenly spread blocks of ``max_samples / 8`` samples).  ``"exact"``: innovations of the
        exact time-varying filter over the whole log (slower; for validation).
    channel : str
        Name, for messages and the result.
    max_samples : int
        Sample budget of the ``"steady"`` likelihood.

    Returns
    -------
    NoiseParameters

    Notes
    -----
    The innovations ``e_k`` have variance ``r S(q/r)``; the gain and the innovation sequence
    depend on the ratio ``q/r`` only, so ``r`` is profiled out in closed form,
    ``r = mean(e²) / S``, and the remaining 1-D search is over ``log10(q/r)`` (a grid, then
    bounded Brent, :func:`scipy.optimize.minimize_scalar`).  This is the same optimum as
    maximising over ``(log r, log q)`` jointly; the standard errors of ``ln r`` and ``ln q``
    come from a finite-difference Hessian of the 2-D negative log-likelihood.  They assume
    white innovations; check :attr:`ChannelEstimate.whiteness`.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> t = np.arange(20000) / 1000.0
    >>> y = 1e-3 * np.sin(2 * np.pi * 3 * t) + 2e-6 * rng.standard_normal(t.size)
    >>> est = estimate_noise(y, 1e-3, channel="z")
    >>> bool(abs(est.sigma / 2e-6 - 1) < 0.1)
    True
    """
    if model not in MODELS:
        raise ParameterError("model", model, "'constant_jerk' or 'constant_acceleration'")
    if method not in NOISE_METHODS:
        raise ParameterError("method", method, "'steady' or 'exact'")
    y = np.asarray(y, dtype=np.float64)
    m = MODELS[model]
    where = channel or "<array>"
    if y.size < 20 * m or not np.all(np.isfinite(y)):
        raise DataQualityError(where, f"needs >= {20 * m} finite samples for noise estimation, "
                               f"got {y.size}", "check the channel", channel=channel or None)
    s = float(np.std(y))
    if s == 0.0:
        raise DataQualityError(where, "channel is constant; noise cannot be estimated",
                               channel=channel or None)
    yn = (y - np.mean(y)) / s
    return _noise_normalised(yn, s, dt_s, m=m, model=model, method=method, channel=channel,
                             max_samples=max_samples, stacklevel=3)


def _noise_normalised(yn: FloatArray, s: float, dt_s: float, *, m: int, model: str, method: str,
                      channel: str, max_samples: int, stacklevel: int = 2) -> NoiseParameters:
    """:func:`estimate_noise` on samples already normalised, ``yn = (y - mean(y)) / s`` with
    ``s = std(y) > 0`` (checked by the caller): :func:`rigid.estimate.smooth_channel` has them."""
    where = channel or "<array>"
    obj = _Objective(yn, m, method, int(max_samples))
    grid = np.arange(_LOG10_BOUNDS[0], _LOG10_BOUNDS[1] + 0.5, 2.0)
    i = _grid_argmin(obj, grid)
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    res = minimize_scalar(obj, bounds=(lo, hi), method="bounded", options={"xatol": 1e-4})
    u = float(res.x)
    success = bool(res.success)
    message = str(getattr(res, "message", ""))
    if u - _LOG10_BOUNDS[0] < 0.5 or _LOG10_BOUNDS[1] - u < 0.5:
        success = False
        message = (f"q/r = 1e{u:.1f} per sample^(2m-1) is at the search bound; the channel may be "
                   "pure noise or noise-free")
        warnings.warn(f"{where}: noise estimation hit a bound ({message})", ConvergenceWarning,
                      stacklevel=stacklevel)
    lam = 10.0**u
    mse, S = obj.eval(lam)
    r_n = mse / S
    n = obj.n

    x0 = np.array([np.log(r_n), np.log(lam * r_n)])
    h = 0.02
    # the likelihood depends on log q - log r only through lam: the 16 points of the
    # finite-difference Hessian below need lam at three values (lam e^{-2h}, lam, lam e^{2h}),
    # evaluated once each, not one likelihood evaluation per point
    at_du: dict[int, tuple[float, float]] = {0: (mse, S)}

    def nll(i_r: int, i_q: int) -> float:
        """Negative log-likelihood at ``x0 + h (i_r, i_q)``."""
        k = i_q - i_r
        if k not in at_du:
            at_du[k] = obj.eval(float(lam * np.exp(k * h)))
        v, Sl = at_du[k]
        var = float(np.exp(x0[0] + i_r * h)) * Sl
        return 0.5 * n * (np.log(2 * np.pi * var) + v / var)

    Hm = np.empty((2, 2))
    eye = np.eye(2, dtype=int)
    for a in range(2):
        for b in range(2):
            ea, eb = eye[a], eye[b]
            Hm[a, b] = (nll(*(ea + eb)) - nll(*(ea - eb)) - nll(*(-ea + eb))
                        + nll(*(-ea - eb))) / (4 * h * h)
    sd, corr = np.array([np.nan, np.nan]), float("nan")
    if np.all(np.isfinite(Hm)):
        try:
            C = np.linalg.inv(0.5 * (Hm + Hm.T))
            if np.all(np.diag(C) > 0):
                sd = np.sqrt(np.diag(C))
                corr = float(C[0, 1] / (sd[0] * sd[1]))
        except np.linalg.LinAlgError:
            pass
    return NoiseParameters(
        channel=channel,
        model=model,
        r=float(r_n * s**2),
        q=float(lam * r_n * s**2 / dt_s ** (2 * m - 1)),
        source="mle",
        log_r_std=float(sd[0]),
        log_q_std=float(sd[1]),
        corr_log_rq=corr,
        log_likelihood=float(-nll(0, 0) - 0.5 * n * np.log(s**2)),
        n_samples=n,
        success=success,
        message=message,
    )

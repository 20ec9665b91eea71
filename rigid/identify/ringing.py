"""Free ringing of the oil column after the friction reversals of a stepped-sine log.

While a stepped sine holds one frequency the response is periodic, so every line of its pressure
spectrum is a harmonic of the step (a forced line) and the oil column's resonance shows no peak
of its own.  It shows in time instead: at each reversal of the motion the friction force
switches sign, and the summed pressure difference of the cylinders rings at the damped
integrated frequency until the next reversal.  The ringing is periodic too, so each step's
periodic part (its harmonics, fitted by least squares on the command's phase: the average cycle,
far above the sensor noise) is taken over one cycle, and in a window after each of the two
reversals a damped sinusoid on a smooth background is fitted,

    y(t) = c0 + c1 t + c2 t^2 + g1 cos(phi) + g2 sin(phi) + exp(-sigma t) (A cos(w t) + B sin(w t)),

``phi`` the step's phase (the forced motion over the window).  The frequency ``w`` and the decay
``sigma`` are found by variable projection (a grid, then Gauss-Newton on the separable
residual); each ringing gives one damped pole ``s = -sigma + i w``.  A real valve's
pressure-flow coefficient leaks the column in proportion to the spool opening, which grows
with the step frequency: the decay differs from step to step while the column's stiffness does
not, so the poles are turned into column frequencies one by one (with the mechanics, by the
caller) and pooled there.

A ringing counts when it is resolved: damping ratio at most :data:`MAX_RING_DAMPING`, at least
:data:`MIN_RING_CYCLES` cycles in its window, an amplitude :data:`MIN_RING_SNR` times the fit's
residual, the frequency inside the search band; the log gives a ringing estimate when at least
:data:`MIN_RINGINGS` of them, from :data:`MIN_RING_STEPS` steps, agree within
:data:`MAX_RING_SPREAD` (robust relative spread of the damped frequencies).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["Ringing", "DampedSine", "fit_damped_ringing", "step_ringings", "ringings_by_way", "pooled_ringing",
           "robust_std",
           "MAX_RING_DAMPING", "MIN_RING_CYCLES", "MIN_RING_SNR", "MIN_RINGINGS", "MIN_RING_STEPS",
           "MAX_RING_SPREAD", "RING_DELAY_S", "RING_DELAY_LATE_S", "RING_WINDOW_S", "RING_MAX_STEP_S",
           "RING_MAX_HARMONIC_HZ"]

FloatArray = npt.NDArray[np.float64]

#: a ringing whose damping ratio sigma / |s| exceeds this is not resolved (the leak of a wide-open
#: valve damps it within a cycle and changes while it rings)
MAX_RING_DAMPING = 0.2
#: ... nor one with fewer cycles than this in its window
MIN_RING_CYCLES = 1.5
#: ... nor one whose amplitude is below this many times the residual of the fit
MIN_RING_SNR = 5.0
#: the log gives a ringing estimate with at least this many resolved ringings ...
MIN_RINGINGS = 6
#: ... from at least this many steps ...
MIN_RING_STEPS = 3
#: ... whose damped frequencies spread by at most this (robust relative std)
MAX_RING_SPREAD = 0.03
#: the fit window starts this long after the reversal (the friction switch itself) [s]
RING_DELAY_S = 0.004
#: ... or this long (a second fit: what the switch's own transient does to the estimate) [s]
RING_DELAY_LATE_S = 0.010
#: ... and lasts at most this long, and at most 0.45 of the step's period [s]
RING_WINDOW_S = 0.08
#: each step's average cycle is taken from at most this much of it [s] ...
RING_MAX_STEP_S = 4.0
#: ... with its harmonics up to at most this frequency [Hz] (the cost of the harmonic fit grows
#: with the samples times the square of the harmonics: a 1 Hz step of a 2 kHz log held 10 s
#: would otherwise be a 20000 x 1800 least squares); ringings above it are not resolved
RING_MAX_HARMONIC_HZ = 300.0


@dataclass(frozen=True, slots=True, kw_only=True)
class DampedSine:
    """A damped sinusoid fitted to a transient: ``exp(-decay t) (A cos(w t) + B sin(w t))``.

    ``freq_hz = w / 2 pi`` (the damped frequency), ``decay_1_s = sigma``, their standard errors
    from the Gauss-Newton covariance (scaled by the residual variance), ``amplitude = |A + iB|``
    at the window's start and ``rms`` of the residual.
    """

    freq_hz: float
    decay_1_s: float
    freq_std_hz: float
    decay_std_1_s: float
    amplitude: float
    rms: float

    @property
    def damping_ratio(self) -> float:
        w = 2 * math.pi * self.freq_hz
        return self.decay_1_s / math.hypot(self.decay_1_s, w)

    @property
    def pole(self) -> complex:
        """The damped pole ``-sigma + i w`` [1/s]."""
        return complex(-self.decay_1_s, 2 * math.pi * self.freq_hz)


@dataclass(frozen=True, slots=True, kw_only=True)
class Ringing:
    """The free ringing after one reversal of one step: the step frequency, which reversal (0:
    after the upper turning point of the displacement, 1: the lower one), the fitted sinusoid
    and where the piston was while it rang."""

    step_hz: float
    reversal: int
    fit: DampedSine
    #: rms displacement over the ringing (weighted by its energy) [m]: the oil columns are stiffer
    #: away from mid-stroke, and a ringing happens near a turning point
    position_rms_m: float = 0.0

    @property
    def pole(self) -> complex:
        return self.fit.pole


def _background(t: FloatArray, phi: FloatArray | None) -> FloatArray:
    cols = [np.ones_like(t), t, t * t]
    if phi is not None:
        cols += [np.cos(phi), np.sin(phi)]
    return np.column_stack(cols)


def _projected(y: FloatArray, Xb: FloatArray, t: FloatArray, sigma: float, w: float
               ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Residual, coefficients and design of the separable fit at (sigma, w)."""
    e = np.exp(-sigma * t)
    X = np.column_stack([Xb, e * np.cos(w * t), e * np.sin(w * t)])
    c, *_ = np.linalg.lstsq(X, y, rcond=None)
    return y - X @ c, c, X


def _jacobian(t: FloatArray, c: FloatArray, sigma: float, w: float) -> FloatArray:
    """d model / d (sigma, w) at the linear coefficients ``c`` (the last two: A, B)."""
    e = np.exp(-sigma * t)
    a, b = c[-2], c[-1]
    osc = a * np.cos(w * t) + b * np.sin(w * t)
    dosc = -a * np.sin(w * t) + b * np.cos(w * t)
    return np.column_stack([-t * e * osc, t * e * dosc])


def _grid_start(t: FloatArray, y: FloatArray, Xb: FloatArray, freqs: FloatArray, decays: FloatArray
                ) -> FloatArray:
    """(sigma, w) of the grid point whose damped pair explains most of ``y`` beyond the
    background (all points at once: the background projected out, a 2x2 solve each)."""
    Q, _ = np.linalg.qr(Xb)
    yb = y - Q @ (Q.T @ y)
    S2, W2 = np.meshgrid(decays, 2 * math.pi * freqs, indexing="ij")
    S, W = S2.ravel(), W2.ravel()
    e = np.exp(-np.outer(t, S))
    C = np.stack([e * np.cos(np.outer(t, W)), e * np.sin(np.outer(t, W))], axis=2)  # n x G x 2
    C = C - np.einsum("nk,kgj->ngj", Q, np.einsum("nk,ngj->kgj", Q, C))
    G = np.einsum("ngi,ngj->gij", C, C)
    b = np.einsum("ngi,n->gi", C, yb)
    det = G[:, 0, 0] * G[:, 1, 1] - G[:, 0, 1] ** 2
    ok = det > 1e-12 * np.maximum(G[:, 0, 0] * G[:, 1, 1], np.finfo(float).tiny)
    gain = np.where(ok, (G[:, 1, 1] * b[:, 0] ** 2 - 2 * G[:, 0, 1] * b[:, 0] * b[:, 1] + G[:, 0, 0] * b[:, 1] ** 2)
                    / np.where(ok, det, 1.0), -np.inf)
    j = int(np.argmax(gain))
    return np.array([S[j], W[j]])


def fit_damped_ringing(t: npt.ArrayLike, y: npt.ArrayLike, band_hz: tuple[float, float], *,
                       phi: npt.ArrayLike | None = None, max_decay_1_s: float | None = None) -> DampedSine | None:
    """Fit ``background + exp(-sigma t) (A cos(w t) + B sin(w t))`` to a transient.

    Parameters
    ----------
    t : array_like
        Time from the transient's start [s] (a window; uniform or not).
    y : array_like
        The signal over the window.
    band_hz : (float, float)
        The damped frequency is searched in this band [Hz].
    phi : array_like, optional
        A phase [rad] over the window whose cos and sin join the quadratic background (the
        forced motion).
    max_decay_1_s : float, optional
        Upper end of the decay grid [1/s]; default the band's upper edge times 2 pi times 0.5.

    Returns
    -------
    DampedSine or None
        None when the fit has no interior optimum in the band or no finite covariance.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    Xb = _background(t, None if phi is None else np.asarray(phi, dtype=float))
    lo, hi = band_hz
    smax = max_decay_1_s if max_decay_1_s is not None else math.pi * hi
    n_df = int(np.clip(4 * (hi - lo) * (t[-1] - t[0]), 12, 200))
    theta = _grid_start(t, y, Xb, np.linspace(lo, hi, n_df), np.linspace(0.0, smax, 9)[1:])
    for _ in range(50):  # Gauss-Newton with step halving on the separable problem
        r, c, X = _projected(y, Xb, t, *theta)
        J = _jacobian(t, c, *theta)
        Q, _ = np.linalg.qr(X)
        Jp = J - Q @ (Q.T @ J)  # the Jacobian of the variable-projection residual (Kaufman)
        step, *_ = np.linalg.lstsq(Jp, r, rcond=None)
        rr = float(r @ r)
        lam = 1.0
        while lam > 1e-4:
            cand = theta + lam * step
            if cand[0] > 0 and float(np.sum(_projected(y, Xb, t, *cand)[0] ** 2)) < rr:
                break
            lam *= 0.5
        else:
            break
        theta = cand
        if np.all(np.abs(lam * step) <= 1e-9 * np.maximum(np.abs(theta), 1.0)):
            break
    sigma, w = (float(v) for v in theta)
    r, c, X = _projected(y, Xb, t, sigma, w)
    f = w / (2 * math.pi)
    dof = t.size - X.shape[1] - 2
    if not (lo < f < hi and sigma > 0 and dof > 0):
        return None
    J = _jacobian(t, c, sigma, w)
    Jfull = np.column_stack([X, J])
    s2 = float(r @ r) / dof
    try:
        cov = s2 * np.linalg.inv(Jfull.T @ Jfull)
    except np.linalg.LinAlgError:
        return None
    vs, vw = cov[-2, -2], cov[-1, -1]
    if not (np.isfinite(vs) and np.isfinite(vw) and vs >= 0 and vw >= 0):
        return None
    return DampedSine(freq_hz=f, decay_1_s=sigma, freq_std_hz=math.sqrt(vw) / (2 * math.pi),
                      decay_std_1_s=math.sqrt(vs), amplitude=float(math.hypot(c[-2], c[-1])),
                      rms=float(math.sqrt(s2)))


def _harmonics(seg: FloatArray, ph: FloatArray, k_max: int, *, sweeps: int = 6) -> FloatArray:
    """Least-squares coefficients (constant, cos k ph, sin k ph for k = 1..k_max) of a segment
    that holds a whole number of periods of ``ph`` (within a sample): the columns are then
    orthogonal but for that sample, so the projection ``2/n X^T y`` plus a few corrections
    ``c += (X^T X)_diag^-1 X^T (y - X c)`` reach the least-squares solution (within 1e-6 of the
    largest coefficient after 4 on a 1.5 Hz step with 200 harmonics) at O(n k_max) instead of
    O(n k_max^2)."""
    X = np.empty((ph.size, 2 * k_max + 1))
    X[:, 0] = 1.0
    k = np.arange(1, k_max + 1)
    arg = np.outer(ph, k)
    X[:, 1::2] = np.cos(arg)
    X[:, 2::2] = np.sin(arg)
    d = np.einsum("ij,ij->j", X, X)
    c = np.zeros(X.shape[1])
    r = np.asarray(seg, dtype=float).copy()
    for _ in range(sweeps):
        dc = (X.T @ r) / d
        c += dc
        r -= X @ dc
    return c


def _synth(coef: FloatArray, ph: FloatArray) -> FloatArray:
    out = np.full_like(ph, coef[0])
    for k in range(1, (coef.size - 1) // 2 + 1):
        out += coef[2 * k - 1] * np.cos(k * ph) + coef[2 * k] * np.sin(k * ph)
    return out


def _resolved(fit: DampedSine | None, window_s: float) -> bool:
    return (fit is not None and fit.damping_ratio <= MAX_RING_DAMPING
            and fit.freq_hz * window_s >= MIN_RING_CYCLES and fit.amplitude >= MIN_RING_SNR * fit.rms)


def step_ringings(y: FloatArray, z: FloatArray, reference: FloatArray, steps: Sequence, rate_hz: float,
                  band_hz: tuple[float, float], *, forced: bool = True, delay_s: float = RING_DELAY_S,
                  trim_s: float = 0.25) -> list[Ringing]:
    """The resolved free ringings of ``y`` after the two reversals of every step.

    Parameters
    ----------
    y : ndarray
        The oil columns' signal (summed pressure differences) [Pa or N].
    z : ndarray
        The displacement (its fundamental gives the reversals) [m].
    reference : ndarray
        The command (its phase per step, a sine fit).
    steps : sequence of rigid.identify._forced.Step
    rate_hz : float
    band_hz : (float, float)
        The damped frequency's search band [Hz] (the harmonics of each step are fitted up to
        twice its upper edge, at most 0.45 the sample rate and :data:`RING_MAX_HARMONIC_HZ`,
        which also caps the band; at most :data:`RING_MAX_STEP_S` of each step is used).
    forced : bool
        Whether the background holds the step's fundamental (cos and sin of its phase) besides
        the quadratic; the two backgrounds bracket the forced motion's share of the window.
    delay_s : float
        The fit window starts this long after each reversal [s] (the friction switch itself,
        and a Stribeck hump, are left out).
    trim_s : float
        Start and end of each step left out (the step change's transient) [s].

    Returns
    -------
    list of Ringing
        Only those that pass the resolution checks (:func:`_resolved`).
    """
    return ringings_by_way(y, z, reference, steps, rate_hz, band_hz, ((forced, delay_s),), trim_s=trim_s)[0]


def ringings_by_way(y: FloatArray, z: FloatArray, reference: FloatArray, steps: Sequence, rate_hz: float,
                    band_hz: tuple[float, float], ways: Sequence[tuple[bool, float]], *, trim_s: float = 0.25
                    ) -> list[list[Ringing]]:
    """:func:`step_ringings` for several ways of fitting, ``(forced, delay_s)`` each: one list of
    resolved ringings per way (each step's average cycle is computed once)."""
    from rigid.identify._forced import _step_phase

    trim = int(round(trim_s * rate_hz))
    out: list[list[Ringing]] = [[] for _ in ways]
    f_top = min(max(2.0 * band_hz[1], band_hz[1] + 10.0), 0.45 * rate_hz, RING_MAX_HARMONIC_HZ)
    band_hz = (band_hz[0], min(band_hz[1], f_top))
    for s in steps:
        a, b = s.start + trim, s.stop - trim
        b = min(b, a + int(RING_MAX_STEP_S * rate_hz))
        k_max = max(int(f_top / s.freq_hz), 1)
        periods = int((b - a) * s.freq_hz / rate_hz)
        b = a + int(round(periods * rate_hz / s.freq_hz))  # a whole number of periods
        if periods < 2 or b - a < 2 * (2 * k_max + 1):
            continue
        ph = _step_phase(reference[a:b], rate_hz, s.freq_hz)
        cy, cz = _harmonics(y[a:b], ph, k_max), _harmonics(z[a:b], ph, 1)
        window = min(RING_WINDOW_S, 0.45 / s.freq_hz)
        phase_z = math.atan2(-cz[2], cz[1])  # z ~ R cos(ph + phase_z): turning points at ph = -phase_z + n pi
        for found, (forced, delay_s) in zip(out, ways):
            t = np.arange(max(int(math.ceil(delay_s * rate_hz)), 2), int(window * rate_hz)) / rate_hz
            if t.size < 12:
                continue
            for rev in (0, 1):
                phi = -phase_z + rev * math.pi + 2 * math.pi * s.freq_hz * t
                fit = fit_damped_ringing(t, _synth(cy, phi), band_hz, phi=phi if forced else None)
                if fit is not None and _resolved(fit, window):
                    zt = cz[0] + (1 - 2 * rev) * math.hypot(cz[1], cz[2]) * np.cos(2 * math.pi * s.freq_hz * t)
                    w = np.exp(-2.0 * fit.decay_1_s * (t - t[0]))
                    found.append(Ringing(step_hz=float(s.freq_hz), reversal=rev, fit=fit,
                                         position_rms_m=float(math.sqrt(np.sum(w * zt * zt) / np.sum(w)))))
    return out


def robust_std(x: npt.ArrayLike) -> float:
    """1.4826 x the median absolute deviation (the std of normal data, robust to outliers)."""
    x = np.asarray(x, dtype=float)
    return float(1.4826 * np.median(np.abs(x - np.median(x)))) if x.size else math.nan


def pooled_ringing(ringings: Sequence[Ringing]) -> tuple[float, float, float] | None:
    """(median damped frequency [Hz], its std [Hz], median damping ratio) of agreeing ringings,
    or None when there are too few or they spread too much (see the module's checks).

    The std is the robust spread over the ringings divided by the square root of the number of
    steps they come from (the two reversals of one step are not independent)."""
    if len(ringings) < MIN_RINGINGS:
        return None
    n_steps = len({round(r.step_hz, 6) for r in ringings})
    if n_steps < MIN_RING_STEPS:
        return None
    f = np.array([r.fit.freq_hz for r in ringings])
    med = float(np.median(f))
    spread = robust_std(f)
    if not spread <= MAX_RING_SPREAD * med:
        return None
    zeta = float(np.median([r.fit.damping_ratio for r in ringings]))
    return med, spread / math.sqrt(n_steps), zeta

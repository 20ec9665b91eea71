"""Command signals of the independent simulator (numpy functions of time, no rigid import).

Every function returns ``(ref, dref)`` on a time grid: the commanded displacement [m] (or a
force [N] for an open-loop force drive) and its time derivative, used by the controller's
velocity feed-forward.  Amplitudes ramp in over ``ramp_s`` (a real test starts smoothly).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["KINDS", "signal", "composite", "stepped_frequencies"]

FloatArray = npt.NDArray[np.float64]

#: excitation names accepted by :func:`signal`
KINDS = ("linear_chirp", "log_chirp", "stepped", "multisine", "random", "prbs", "pulses", "steps", "fixed",
         "idle", "positioning", "production")


def _ramp(t: FloatArray, ramp_s: float, duration_s: float) -> tuple[FloatArray, FloatArray]:
    """Amplitude envelope (raised cosine in and out) and its derivative."""
    if ramp_s <= 0:
        return np.ones_like(t), np.zeros_like(t)
    env = np.ones_like(t)
    denv = np.zeros_like(t)
    a = t < ramp_s
    env[a] = 0.5 - 0.5 * np.cos(np.pi * t[a] / ramp_s)
    denv[a] = 0.5 * np.pi / ramp_s * np.sin(np.pi * t[a] / ramp_s)
    b = t > duration_s - ramp_s
    tb = duration_s - t[b]
    env[b] = 0.5 - 0.5 * np.cos(np.pi * np.clip(tb, 0, None) / ramp_s)
    denv[b] = -0.5 * np.pi / ramp_s * np.sin(np.pi * np.clip(tb, 0, None) / ramp_s)
    return env, denv


def _sine(phase: FloatArray, dphase: FloatArray, amp: float, env: FloatArray, denv: FloatArray
          ) -> tuple[FloatArray, FloatArray]:
    return amp * env * np.sin(phase), amp * (denv * np.sin(phase) + env * dphase * np.cos(phase))


def stepped_frequencies(f0_hz: float, f1_hz: float, step_hz: float) -> FloatArray:
    """Dwell frequencies f0, f0 + step, ..., f1 [Hz]."""
    return np.arange(f0_hz, f1_hz + 0.5 * step_hz, step_hz)


def _stepped_phase(t: FloatArray, freqs: FloatArray, dwell_s: float) -> tuple[FloatArray, FloatArray]:
    k = np.minimum((t // dwell_s).astype(int), freqs.size - 1)
    starts = np.arange(freqs.size) * dwell_s
    # continuous phase: accumulated phase at each dwell start
    acc = np.concatenate(([0.0], np.cumsum(2 * np.pi * freqs[:-1] * dwell_s)))
    phase = acc[k] + 2 * np.pi * freqs[k] * (t - starts[k])
    return phase, 2 * np.pi * freqs[k]


def _multisine(t: FloatArray, f0: float, f1: float, period_s: float, amp: float, rng: np.random.Generator
               ) -> tuple[FloatArray, FloatArray]:
    """Random-phase multisine on the grid 1/period_s between f0 and f1, peak about ``amp``."""
    df = 1.0 / period_s
    freqs = np.arange(np.ceil(f0 / df), np.floor(f1 / df) + 1) * df
    ph = rng.uniform(0, 2 * np.pi, freqs.size)
    x = np.zeros_like(t)
    dx = np.zeros_like(t)
    for f, p in zip(freqs, ph):
        x += np.sin(2 * np.pi * f * t + p)
        dx += 2 * np.pi * f * np.cos(2 * np.pi * f * t + p)
    # scale by the crest over one period (same for every period)
    tt = np.linspace(0, period_s, 4096, endpoint=False)
    peak = np.max(np.abs(np.sum(np.sin(2 * np.pi * freqs[:, None] * tt[None, :] + ph[:, None]), axis=0)))
    return amp * x / peak, amp * dx / peak


def _smooth_steps(t: FloatArray, levels: FloatArray, hold_s: float, move_s: float) -> tuple[FloatArray, FloatArray]:
    """Moves between ``levels`` with a bang-bang acceleration (parabolic blends) over ``move_s``."""
    k = np.minimum((t // hold_s).astype(int), levels.size - 1)
    tau = t - k * hold_s
    prev = np.concatenate(([0.0], levels[:-1]))[k]
    d = levels[k] - prev
    s = np.clip(tau / move_s, 0.0, 1.0)
    shape = np.where(s < 0.5, 2 * s**2, 1 - 2 * (1 - s) ** 2)
    dshape = np.where(s < 0.5, 4 * s, 4 * (1 - s)) / move_s * ((tau > 0) & (tau < move_s))
    return prev + d * shape, d * dshape


def signal(kind: str, t: FloatArray, *, stroke_m: float = 0.006, f0_hz: float = 1.0, f1_hz: float = 7.0,
           freq_hz: float = 3.2, step_hz: float = 0.5, dwell_s: float | None = None, ramp_s: float = 1.0,
           period_s: float = 10.0, clock_hz: float = 8.0, hold_s: float = 1.0, move_s: float = 0.15,
           speed_m_s: float = 0.1, accel_m_s2: float = 1.0, seed: int = 0, speed_m_min: tuple[float, float] = (0.9, 1.6),
           hz_per_m_min: float = 2.0, nonsinusoidal: float = 0.25, speed_change_s: float = 6.0,
           **_: Any) -> tuple[FloatArray, FloatArray]:
    """The command ``kind`` on the time grid ``t`` (starting at 0), amplitude ``stroke_m``.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`: ``linear_chirp``/``log_chirp`` (f0 -> f1 over the grid),
        ``stepped`` (dwells of ``dwell_s`` at f0, f0 + step, ..., f1; default: the duration
        split evenly), ``multisine`` (random phases on a 1/period_s grid between f0 and f1),
        ``random`` (band-limited Gaussian noise, f0-f1), ``prbs`` (a pseudo-random binary
        sequence at ``clock_hz``, smoothed), ``pulses``/``steps`` (moves between random or
        alternating levels with bang-bang acceleration, a move every ``hold_s``), ``fixed``
        (one sine at ``freq_hz``), ``idle`` (zero), ``positioning`` (a positioning drive's
        point-to-point moves between random levels: trapezoidal velocity, cruise ``speed_m_s``,
        acceleration ``accel_m_s2``, a hold of ``hold_s`` after each move), ``production`` (the
        oscillation of a caster in production: a non-sinusoidal wave whose frequency follows the
        casting speed, see :func:`_production`).
    t : ndarray
        Times [s], ``t[0] == 0``.
    stroke_m : float
        Amplitude (a sine's amplitude, a step's height, a multisine's peak).

    Returns
    -------
    (ref, dref) : ndarray, ndarray
    """
    dur = float(t[-1]) if t.size else 0.0
    rng = np.random.default_rng(seed)
    env, denv = _ramp(t, ramp_s, dur)
    if kind == "idle":
        return np.zeros_like(t), np.zeros_like(t)
    if kind == "fixed":
        w = 2 * np.pi * freq_hz
        return _sine(w * t, np.full_like(t, w), stroke_m, env, denv)
    if kind == "linear_chirp":
        rate = (f1_hz - f0_hz) / max(dur, 1e-9)
        phase = 2 * np.pi * (f0_hz * t + 0.5 * rate * t**2)
        return _sine(phase, 2 * np.pi * (f0_hz + rate * t), stroke_m, env, denv)
    if kind == "log_chirp":
        k = np.log(f1_hz / f0_hz) / max(dur, 1e-9)
        phase = 2 * np.pi * f0_hz * (np.exp(k * t) - 1) / k
        return _sine(phase, 2 * np.pi * f0_hz * np.exp(k * t), stroke_m, env, denv)
    if kind == "stepped":
        freqs = stepped_frequencies(f0_hz, f1_hz, step_hz)
        dw = dwell_s if dwell_s is not None else dur / freqs.size
        phase, dphase = _stepped_phase(t, freqs, dw)
        return _sine(phase, dphase, stroke_m, env, denv)
    if kind == "multisine":
        x, dx = _multisine(t, f0_hz, f1_hz, period_s, stroke_m, rng)
        return x * env + 0 * denv, dx * env + x * denv
    if kind in ("random", "prbs"):
        return _random(kind, t, stroke_m, f0_hz, f1_hz, clock_hz, rng, env, denv)
    if kind in ("pulses", "steps"):
        n = int(np.ceil(dur / hold_s)) + 1
        if kind == "steps":
            levels = stroke_m * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
        else:
            levels = stroke_m * rng.uniform(-1.0, 1.0, n)
        levels[-1] = 0.0
        return _smooth_steps(t, levels, hold_s, move_s)
    if kind == "positioning":
        return _positioning(t, stroke_m, speed_m_s, accel_m_s2, hold_s, rng)
    if kind == "production":
        return _production(t, stroke_m, speed_m_min, hz_per_m_min, nonsinusoidal, speed_change_s, rng, env, denv)
    raise ValueError(f"unknown excitation {kind!r}; one of {', '.join(KINDS)}")


def _positioning(t: FloatArray, amp: float, vmax: float, amax: float, hold_s: float, rng: np.random.Generator
                 ) -> tuple[FloatArray, FloatArray]:
    """Point-to-point moves between random levels in +-amp (at least amp / 4 apart), each a
    trapezoidal velocity profile (a triangle when too short to reach ``vmax``), then a hold."""
    ref = np.zeros_like(t)
    dref = np.zeros_like(t)
    dur = float(t[-1]) if t.size else 0.0
    start, level = 0.0, 0.0
    while start < dur:
        target = level
        while abs(target - level) < 0.25 * amp:
            target = float(rng.uniform(-amp, amp))
        d = target - level
        sgn, dist = np.sign(d), abs(d)
        ta = min(vmax / amax, math.sqrt(dist / amax))   # acceleration time
        vp = amax * ta                                   # peak speed
        tc = max(dist - vp * ta, 0.0) / vp               # cruise time
        tm = 2 * ta + tc
        m = (t >= start) & (t < start + tm)
        tau = t[m] - start
        v = np.where(tau < ta, amax * tau, np.where(tau < ta + tc, vp, np.maximum(vp - amax * (tau - ta - tc), 0.0)))
        x = np.where(tau < ta, 0.5 * amax * tau**2,
                     np.where(tau < ta + tc, 0.5 * vp * ta + vp * (tau - ta),
                              dist - 0.5 * np.maximum(tm - tau, 0.0) * v))
        ref[m], dref[m] = level + sgn * x, sgn * v
        ref[t >= start + tm] = target
        level, start = target, start + tm + hold_s
    return ref, dref


# ---- production: non-sinusoidal oscillation following the casting speed ----------------------
def _production(t: FloatArray, amp: float, speed_m_min: tuple[float, float], hz_per_m_min: float, alpha: float,
                change_s: float, rng: np.random.Generator, env: FloatArray, denv: FloatArray
                ) -> tuple[FloatArray, FloatArray]:
    """A mold oscillating as in production: the casting speed ``v`` wanders smoothly between
    ``speed_m_min`` (a new random level every ``change_s``, raised-cosine blends), the frequency
    is ``hz_per_m_min * v`` and the wave is non-sinusoidal, ``amp sin(phi - alpha sin phi)``
    (``alpha``: the deviation from a sine; the downstroke faster than the upstroke)."""
    from scipy.integrate import cumulative_trapezoid

    if not 0.0 <= alpha < 1.0:
        raise ValueError(f"nonsinusoidal must be in [0, 1), not {alpha}")
    dur = float(t[-1]) if t.size else 0.0
    n = int(np.ceil(dur / change_s)) + 2
    knots = rng.uniform(speed_m_min[0], speed_m_min[1], n)
    k = np.minimum((t // change_s).astype(int), n - 2)
    w = 0.5 - 0.5 * np.cos(np.pi * (t - k * change_s) / change_s)
    freq = hz_per_m_min * (knots[k] + (knots[k + 1] - knots[k]) * w)
    phi = 2 * np.pi * cumulative_trapezoid(freq, t, initial=0.0)
    psi = phi - alpha * np.sin(phi)
    dpsi = (1.0 - alpha * np.cos(phi)) * 2 * np.pi * freq
    return amp * env * np.sin(psi), amp * (denv * np.sin(psi) + env * np.cos(psi) * dpsi)


def _random(kind: str, t: FloatArray, amp: float, f0: float, f1: float, clock_hz: float, rng: np.random.Generator,
            env: FloatArray, denv: FloatArray) -> tuple[FloatArray, FloatArray]:
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    if kind == "prbs":
        n_bits = int(np.ceil(t[-1] * clock_hz)) + 2
        bits = rng.integers(0, 2, n_bits) * 2.0 - 1.0
        raw = bits[np.minimum((t * clock_hz).astype(int), n_bits - 1)]
        lo, hi = 0.0, f1
    else:
        raw = rng.standard_normal(t.size)
        lo, hi = f0, f1
    spec = np.fft.rfft(raw)
    f = np.fft.rfftfreq(t.size, dt)
    spec[(f > hi) | (f < lo)] = 0.0
    x = np.fft.irfft(spec, t.size)
    x *= amp / max(3.0 * np.std(x), 1e-300) if kind == "random" else amp / max(np.max(np.abs(x)), 1e-300)
    dx = np.fft.irfft(np.fft.rfft(x) * 2j * np.pi * f, t.size)
    return x * env, dx * env + x * denv


def composite(segments: Sequence[tuple[str, float, dict]], t: FloatArray,
              make: Callable[..., tuple[FloatArray, FloatArray]] = signal) -> tuple[FloatArray, FloatArray]:
    """Several tests in one log: ``[(kind, duration_s, params), ...]`` one after the other."""
    ref = np.zeros_like(t)
    dref = np.zeros_like(t)
    start = 0.0
    for kind, dur, params in segments:
        m = (t >= start) & (t < start + dur)
        if m.any():
            r, d = make(kind, t[m] - start, **params)
            ref[m], dref[m] = r, d
        start += dur
    return ref, dref

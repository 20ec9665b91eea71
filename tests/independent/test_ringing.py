"""The oil column's free ringing (:mod:`rigid.identify.ringing`) on closed forms: a damped
sinusoid in noise, a stepped sine whose every reversal starts a known ringing, the pooling
checks, and the inversion of a leaky column's damped pole."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from rigid.identify._forced import Step
from rigid.identify._prep import Geometry
from rigid.identify.oil_column import column_of_pole, stroke_factor
from rigid.identify.ringing import (
    MAX_RING_SPREAD,
    MIN_RINGINGS,
    DampedSine,
    Ringing,
    fit_damped_ringing,
    pooled_ringing,
    robust_std,
    step_ringings,
)

RATE = 500.0
F_RING, SIGMA = 46.9, 30.0


def _ringing(t: np.ndarray, rng: np.random.Generator, noise: float) -> np.ndarray:
    bg = 3.0 + 20.0 * t - 80.0 * t * t
    return bg + np.exp(-SIGMA * t) * (4.0 * np.cos(2 * np.pi * F_RING * t) - 2.5 * np.sin(2 * np.pi * F_RING * t)) \
        + noise * rng.standard_normal(t.size)


def test_damped_sine_in_noise_within_its_std_and_the_std_calibrated() -> None:
    """Frequency and decay of a damped sinusoid on a quadratic background, 300 noise draws:
    the errors over the reported std are standard normal (mean ~0, std ~1, 99 % within 3)."""
    t = np.arange(2, 40) / RATE
    zf, zs = [], []
    for seed in range(300):
        fit = fit_damped_ringing(t, _ringing(t, np.random.default_rng(seed), 0.3), (20.0, 120.0))
        assert fit is not None
        zf.append((fit.freq_hz - F_RING) / fit.freq_std_hz)
        zs.append((fit.decay_1_s - SIGMA) / fit.decay_std_1_s)
    for z in (np.array(zf), np.array(zs)):
        assert abs(np.mean(z)) < 0.25 and 0.8 < np.std(z) < 1.25
        assert np.mean(np.abs(z) < 3) >= 0.98


def test_noise_free_ringing_is_exact_and_no_ringing_is_none() -> None:
    t = np.arange(2, 40) / RATE
    fit = fit_damped_ringing(t, _ringing(t, np.random.default_rng(0), 0.0), (20.0, 120.0))
    assert fit is not None and fit.freq_hz == pytest.approx(F_RING, rel=1e-6)
    assert fit.decay_1_s == pytest.approx(SIGMA, rel=1e-5)
    assert fit.damping_ratio == pytest.approx(SIGMA / math.hypot(SIGMA, 2 * math.pi * F_RING), rel=1e-5)
    assert fit.pole == pytest.approx(complex(-SIGMA, 2 * math.pi * F_RING), rel=1e-6)
    # a ringing below the band has no interior optimum in it
    assert fit_damped_ringing(t, _ringing(t, np.random.default_rng(0), 0.0), (60.0, 120.0)) is None


def _stepped(freqs: list[float], dwell_s: float, rng: np.random.Generator, noise: float
             ) -> tuple[np.ndarray, np.ndarray, list[Step]]:
    """A stepped-sine command and the pressure a friction reversal makes ring: at every turning
    point of the command a damped sinusoid (F_RING, SIGMA) starts, with alternating sign."""
    n = int(dwell_s * RATE)
    cmd, y, steps = [], [], []
    for i, f in enumerate(freqs):
        t = np.arange(n) / RATE
        ph = 2 * np.pi * f * t + 0.3
        c = 0.006 * np.sin(ph)
        yy = 5e5 * np.sin(ph - 0.2)
        turns = (np.arange(0, 2 * f * dwell_s + 2) * np.pi + np.pi / 2 - 0.3) / (2 * np.pi * f)
        for j, tr in enumerate(turns):
            d = t - tr
            on = d >= 0
            yy[on] += (-1) ** j * 2e5 * np.exp(-SIGMA * d[on]) * np.sin(2 * np.pi * F_RING * d[on])
        cmd.append(c)
        y.append(yy + noise * rng.standard_normal(n))
        steps.append(Step(start=i * n, stop=(i + 1) * n, freq_hz=f))
    return np.concatenate(cmd), np.concatenate(y), steps


@pytest.mark.parametrize("forced", [False, True])
def test_step_ringings_find_the_ringing_after_every_reversal(forced: bool) -> None:
    cmd, y, steps = _stepped([1.5, 2.0, 2.5, 3.0, 3.5], 2.5, np.random.default_rng(1), 4e4)
    rings = step_ringings(y, cmd, cmd, steps, RATE, (22.0, 225.0), forced=forced)
    assert len(rings) == 10 and {r.reversal for r in rings} == {0, 1}
    for r in rings:
        assert r.fit.freq_hz == pytest.approx(F_RING, abs=max(3 * r.fit.freq_std_hz, 0.01 * F_RING))
    pooled = pooled_ringing(rings)
    assert pooled is not None
    f, std, zeta = pooled
    assert abs(f - F_RING) <= 3 * std + 0.005 * F_RING
    assert zeta == pytest.approx(SIGMA / math.hypot(SIGMA, 2 * math.pi * F_RING), rel=0.2)


def test_pressures_without_a_ringing_give_none() -> None:
    """Pressures that only follow the command (and noise): no resolved ringing to pool."""
    cmd, _, steps = _stepped([1.5, 2.0, 2.5, 3.0, 3.5], 2.5, np.random.default_rng(2), 0.0)
    y = 5e5 * cmd / 0.006 + 4e4 * np.random.default_rng(3).standard_normal(cmd.size)
    assert pooled_ringing(step_ringings(y, cmd, cmd, steps, RATE, (22.0, 225.0))) is None


def _ring(step: float, f: float) -> Ringing:
    return Ringing(step_hz=step, reversal=0, fit=DampedSine(freq_hz=f, decay_1_s=20.0, freq_std_hz=0.1,
                                                            decay_std_1_s=1.0, amplitude=1.0, rms=0.01))


def test_pooling_needs_enough_agreeing_ringings() -> None:
    good = [_ring(1.0 + 0.5 * (i // 2), 46.9 + 0.05 * (-1) ** i) for i in range(MIN_RINGINGS)]
    f, std, _ = pooled_ringing(good)
    assert f == pytest.approx(46.9, abs=0.05) and 0 < std < 0.1
    assert pooled_ringing(good[:-1]) is None  # too few
    assert pooled_ringing([_ring(2.0 + 0.001 * i, 46.9) for i in range(MIN_RINGINGS)][:2] * 3) is None  # 2 steps
    spread = [_ring(1.0 + 0.5 * i, 46.9 * (1 + 3 * MAX_RING_SPREAD * (-1) ** i)) for i in range(MIN_RINGINGS)]
    assert pooled_ringing(spread) is None
    assert robust_std([1.0, 2.0, 3.0, 100.0]) == pytest.approx(1.4826 * 1.0)


def test_column_of_pole_inverts_the_leaky_column() -> None:
    """A damped pole of (m s^2 + c s + k)(s + a) + K_h s = 0 gives back sqrt((k + K_h) / m)."""
    m, c, k, a, kh = 12000.0, 9800.0, 2.98e6, 90.0, 1.04e9
    roots = np.roots(np.polymul([m, c, k], [1.0, a]) + np.array([0.0, 0.0, kh, 0.0]))
    sp = complex(roots[np.argmax(roots.imag)])
    mv = SimpleNamespace(p=None, C=np.array([[c]]),
                         model=SimpleNamespace(mechanical=lambda _p: (np.array([[m]]), np.array([[k]]))))
    assert column_of_pole(mv, sp) == pytest.approx(math.sqrt((k + kh) / m) / (2 * math.pi), rel=1e-9)
    assert abs(sp.imag) / (2 * math.pi) < math.sqrt((k + kh) / m) / (2 * math.pi)  # the leak softens it
    # an undamped ringing on damped mechanics would need a negative leak: taken without one
    assert column_of_pole(mv, complex(0.0, sp.imag)) == pytest.approx(sp.imag / (2 * math.pi), rel=1e-12)
    # a ringing below the mechanical mode is no column
    assert column_of_pole(mv, complex(-1.0, 2 * math.pi * 2.0)) is None


def _leaky_poles(m: float, c: float, k: float, kh: float, leaks: list[float]) -> list[complex]:
    out = []
    for a in leaks:
        roots = np.roots(np.polymul([m, c, k], [1.0, a]) + np.array([0.0, 0.0, kh, 0.0]))
        out.append(complex(roots[np.argmax(roots.imag)]))
    return out


def test_ringings_with_leaks_that_differ_give_one_column_and_unphysical_ones_none() -> None:
    """Ringings whose leak grows from step to step (the valve opens wider) all give the same
    column frequency; poles no leaky column makes give no beta, with the reason."""
    from rigid.identify.oil_column import peak_beta, ringing_column_hz
    from rigid.identify.pressure_peak import IntegratedPeak

    m, c, k, kh = 12000.0, 9800.0, 2.98e6, 1.04e9
    mv = SimpleNamespace(p=None, C=np.array([[c]]),
                         model=SimpleNamespace(mechanical=lambda _p: (np.array([[m]]), np.array([[k]]))))

    def peak(poles: list[complex]) -> IntegratedPeak:
        rings = tuple(Ringing(step_hz=1.0 + 0.5 * i, reversal=0, fit=DampedSine(
            freq_hz=p.imag / (2 * math.pi), decay_1_s=-p.real, freq_std_hz=0.1, decay_std_1_s=1.0, amplitude=1.0,
            rms=0.01)) for i, p in enumerate(poles))
        return IntegratedPeak(log="x", freq_hz=float(np.mean([r.fit.freq_hz for r in rings])), freq_std_hz=0.05,
                              prominence_db=float("nan"), ringings=(rings, rings))

    good = peak(_leaky_poles(m, c, k, kh, [20.0, 40.0, 60.0, 80.0, 100.0, 120.0]))
    f_t, std = ringing_column_hz(mv, good)
    truth = math.sqrt((k + kh) / m) / (2 * math.pi)
    assert f_t == pytest.approx(truth, rel=1e-9)
    corrections = [truth - r.fit.freq_hz for r in good.ringings[0]]
    assert std == pytest.approx(float(np.median(corrections)), rel=1e-6)  # the leak correction
    bad = peak([complex(-1.0, 2 * math.pi * (2.0 + 0.01 * i)) for i in range(6)])  # below the mechanical mode
    assert ringing_column_hz(mv, bad) is None
    pb = peak_beta(mv, bad)
    assert pb.beta is None and pb.reason is not None
    assert "free ringing" in pb.reason and "cannot be an integrated mode" in pb.reason


def test_columns_are_taken_back_to_mid_stroke() -> None:
    """A ringing near a turning point sees stiffer columns, beta A^2 (1/(V0 - A z) + 1/(V0 + A z)):
    K_h(0) / K_h(z) = 1 - (A z / V0)^2 per side; without the geometry nothing changes."""
    a, v = 0.0159, 1.2e-3
    geo1 = Geometry(dof=1, arm_left_m=0.0, arm_right_m=0.0, piston_area_left_m2=a, piston_area_right_m2=None,
                    chamber_volume_left_m3=v, chamber_volume_right_m3=None, arms_given=False)
    assert stroke_factor(geo1, 0.006) == pytest.approx(1 - (a * 0.006 / v) ** 2, rel=1e-12)
    assert stroke_factor(geo1, -0.006) == stroke_factor(geo1, 0.006) and stroke_factor(geo1, 0.0) == 1.0
    geo2 = Geometry(dof=2, arm_left_m=1.25, arm_right_m=1.15, piston_area_left_m2=a, piston_area_right_m2=a,
                    chamber_volume_left_m3=v, chamber_volume_right_m3=None, arms_given=True)
    assert stroke_factor(geo2, 0.006) == 1.0 and stroke_factor(None, 0.006) == 1.0


def test_average_cycle_harmonics_are_the_least_squares_ones() -> None:
    """A periodic signal over whole periods (a non-integer number of samples each): its known
    harmonics come back, and equal the full least-squares solution."""
    from rigid.identify.ringing import _harmonics

    f, k_max = 1.5001, 150
    n = int(round(3 * RATE / f))
    ph = 2 * np.pi * f * np.arange(n) / RATE + 0.4
    rng = np.random.default_rng(4)
    true = rng.standard_normal(2 * k_max + 1) / np.repeat(np.arange(k_max + 1), 2)[1:].clip(1)
    X = np.column_stack([np.ones(n)] + [g(k * ph) for k in range(1, k_max + 1) for g in (np.cos, np.sin)])
    y = X @ true + 0.01 * rng.standard_normal(n)
    c = _harmonics(y, ph, k_max)
    assert np.max(np.abs(c - np.linalg.lstsq(X, y, rcond=None)[0])) < 1e-6 * np.max(np.abs(true))
    assert np.max(np.abs(c - true)) < 0.01

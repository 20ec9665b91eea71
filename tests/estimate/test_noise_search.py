"""The noise fit's search shortcuts give the estimate of the plain search.

The coarse grid is placed by a scout likelihood on long series, the curvature needs three
likelihood evaluations instead of sixteen, and steady filters are cached by ``q/r``: each
is checked against the plain computation it replaces (correctness only, no timings).
"""

from __future__ import annotations

import numpy as np
import pytest

from rigid.estimate import estimate_noise
from rigid.estimate import noise as N
from _estimate_helpers import Z_NOISE_M, Z_QUANTUM_M, make_chirp, noisy


def _long_chirp(rng: np.random.Generator, n: int = 40_000) -> np.ndarray:
    assert n >= N.SCOUT_MIN_SAMPLES  # the scout is used
    return noisy(make_chirp(n).z, Z_NOISE_M, Z_QUANTUM_M, rng)


def test_scout_search_gives_the_full_grid_estimate(rng, monkeypatch):
    z = _long_chirp(rng)
    fast = estimate_noise(z, 1e-3, channel="z")
    monkeypatch.setattr(N, "SCOUT_MIN_SAMPLES", 10**12)  # the former scan of the whole grid
    plain = estimate_noise(z, 1e-3, channel="z")
    assert fast.success and plain.success
    assert fast.r == plain.r and fast.q == plain.q  # the same bracket, the same search
    assert fast.log_q_std == pytest.approx(plain.log_q_std, rel=1e-9)
    assert abs(fast.sigma / Z_NOISE_M - 1) < 0.1  # and the right answer (quantisation adds ~1 %)


def test_scout_search_on_eight_blocks_gives_the_full_grid_estimate(rng, monkeypatch):
    z = _long_chirp(rng, 80_000)
    fast = estimate_noise(z, 1e-3, max_samples=1 << 15)  # 8 blocks of 4096 samples
    monkeypatch.setattr(N, "SCOUT_MIN_SAMPLES", 10**12)
    plain = estimate_noise(z, 1e-3, max_samples=1 << 15)
    assert fast.r == plain.r and fast.q == plain.q


def _std_sixteen_points(y: np.ndarray, est: N.NoiseParameters, s: float, dt: float):
    """Standard errors from the finite-difference Hessian with one likelihood evaluation per
    point (the formulation before the three-evaluation shortcut)."""
    obj = N._Objective((y - y.mean()) / s, 4, "steady", N.MAX_SAMPLES)
    r_n = est.r / s**2
    lam = est.q * dt**7 / s**2 / r_n

    def nll(log_r, log_q):
        v, S = obj.eval(float(np.exp(log_q - log_r)))
        var = np.exp(log_r) * S
        return 0.5 * obj.n * (np.log(2 * np.pi * var) + v / var)

    x0, h, eye = np.array([np.log(r_n), np.log(lam * r_n)]), 0.02, np.eye(2)
    H = np.empty((2, 2))
    for a in range(2):
        for b in range(2):
            ea, eb = eye[a] * h, eye[b] * h
            H[a, b] = (nll(*(x0 + ea + eb)) - nll(*(x0 + ea - eb)) - nll(*(x0 - ea + eb))
                       + nll(*(x0 - ea - eb))) / (4 * h * h)
    return np.sqrt(np.diag(np.linalg.inv(0.5 * (H + H.T))))


def test_curvature_from_three_evaluations_equals_sixteen_point_formula(rng):
    z = noisy(make_chirp(6000).z, Z_NOISE_M, Z_QUANTUM_M, rng)
    est = estimate_noise(z, 1e-3)
    ref = _std_sixteen_points(z, est, float(np.std(z)), 1e-3)
    assert est.log_r_std == pytest.approx(ref[0], rel=1e-6)
    assert est.log_q_std == pytest.approx(ref[1], rel=1e-6)


def test_walk_down_finds_the_valley_floor():
    prof = np.array([0.0, -0.1, 0.0, -0.2, -3.0, -9.0, -14.0, -13.0, -11.0, -10.0])
    for start in range(3, prof.size):  # anywhere in the deep valley
        assert N._walk_down(lambda k: prof[k], start, prof.size) == 6
    # a start in the shallow wiggles ends there: the scout must land in the valley
    assert N._walk_down(lambda k: prof[k], 1, prof.size) == 1
    mono = np.linspace(5.0, -5.0, 8)  # minimum at the bound
    assert N._walk_down(lambda k: mono[k], 0, mono.size) == 7


@pytest.mark.parametrize("m", [3, 4])
def test_cached_steady_filter_is_the_fresh_one(m):
    lam = 10.0**-7.3
    N._FILTERS.pop((m, lam), None)
    K, S, den, rho = N._steady_filter(m, lam)
    assert N._steady_filter(m, lam)[0] is K  # second call: from the cache
    from rigid.estimate._kinematic import process_noise, steady_prediction, transition

    F = transition(m)
    P = steady_prediction(F, process_noise(m, lam), 1.0)  # scipy's DARE
    assert S == pytest.approx(P[0, 0] + 1.0, rel=1e-9)
    assert np.allclose(K, P[:, 0] / (P[0, 0] + 1.0), rtol=1e-9, atol=0)
    A = (np.eye(m) - np.outer(K, np.eye(m)[0])) @ F
    assert np.allclose(den, np.poly(A), rtol=1e-12, atol=1e-14)
    assert 0 < rho < 1

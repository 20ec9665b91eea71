"""Fast path == filterpy reference path; covariance properties; DARE solvers agree."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rigid.estimate._fast import smooth_fast
from rigid.estimate._kinematic import (
    make_model, process_noise, steady_prediction, steady_prediction_sda, transition,
)
from rigid.estimate._reference import smooth_reference
from _estimate_helpers import Z_NOISE_M, make_chirp, noisy

REL_TOL_STATES = 1e-9


def _normalised_chirp(n, rng):
    c = make_chirp(n)
    z = noisy(c.z, Z_NOISE_M, 0.5e-6, rng)
    s = z.std()
    return (z - z.mean()) / s, s


@pytest.mark.parametrize("m", [3, 4])
@pytest.mark.parametrize("log10_q", [-15.0, -11.0, -6.0])
def test_fast_equals_filterpy(rng, m, log10_q):
    y, s = _normalised_chirp(4000, rng)
    model = make_model(m, (Z_NOISE_M / s) ** 2, 10.0**log10_q, y)
    fast = smooth_fast(y, model)
    ref = smooth_reference(y, model)
    assert 0 < fast.n_transient < 4000  # the steady-state machinery was actually used
    scale = np.max(np.abs(ref.xs), axis=0)
    err = np.max(np.abs(fast.xs - ref.xs) / scale)
    assert err < REL_TOL_STATES
    # including the very first samples
    assert np.max(np.abs(fast.xs[:50] - ref.xs[:50]) / scale) < REL_TOL_STATES
    d = np.sqrt(np.diagonal(ref.Ps.head, axis1=1, axis2=2))
    Ps_fast = np.array([fast.Ps[k] for k in range(y.size)])
    assert np.max(np.abs(Ps_fast - ref.Ps.head) / (d[:, :, None] * d[:, None, :])) < REL_TOL_STATES
    df = np.sqrt(np.diagonal(ref.Pf.head, axis1=1, axis2=2))
    Pf_fast = np.array([fast.Pf[k] for k in range(y.size)])
    assert np.max(np.abs(Pf_fast - ref.Pf.head) / (df[:, :, None] * df[:, None, :])) < REL_TOL_STATES
    np.testing.assert_allclose(fast.innov, ref.innov, rtol=0, atol=1e-9 * np.max(np.abs(ref.innov)))
    np.testing.assert_allclose(fast.S, ref.S, rtol=1e-9)


def test_short_log_falls_back_to_exact(rng):
    y, s = _normalised_chirp(120, rng)
    model = make_model(4, (Z_NOISE_M / s) ** 2, 1e-15, y)
    fast = smooth_fast(y, model)
    ref = smooth_reference(y, model)
    assert fast.n_transient == y.size
    np.testing.assert_allclose(fast.xs, ref.xs, rtol=0, atol=1e-9 * np.max(np.abs(ref.xs)))


@pytest.mark.parametrize("m", [3, 4])
@pytest.mark.parametrize("log10_lam", [-20.0, -12.0, -6.0, 0.0, 4.0])
def test_doubling_dare_matches_scipy(m, log10_lam):
    F, Q = transition(m), process_noise(m, 10.0**log10_lam)
    P = steady_prediction(F, Q, 1.0)
    P2 = steady_prediction_sda(F, Q, 1.0)
    d = np.sqrt(np.diag(P))
    assert np.max(np.abs(P - P2) / np.outer(d, d)) < 1e-8


@settings(max_examples=25, deadline=None)
@given(m=st.sampled_from([3, 4]), log10_r=st.floats(-6, 0), log10_q=st.floats(-14, 0),
       seed=st.integers(0, 2**16), fast=st.booleans())
def test_smoothed_covariance_psd_and_below_filtered(m, log10_r, log10_q, seed, fast):
    rng = np.random.default_rng(seed)
    n = 400
    y = np.cumsum(np.cumsum(rng.standard_normal(n))) * 1e-3 + 10**(log10_r / 2) * rng.standard_normal(n)
    y = (y - y.mean()) / (y.std() or 1.0)
    model = make_model(m, 10.0**log10_r, 10.0**log10_q, y)
    raw = smooth_fast(y, model) if fast else smooth_reference(y, model)
    for k in np.linspace(0, n - 1, 25).astype(int):
        Ps, Pf = raw.Ps[k], raw.Pf[k]
        scale = np.sqrt(np.outer(np.diag(Pf), np.diag(Pf)))
        np.testing.assert_allclose(Ps, Ps.T, rtol=0, atol=1e-10 * np.max(scale))
        d = np.sqrt(np.diag(Pf))
        Ps_n, Pf_n = Ps / np.outer(d, d), Pf / np.outer(d, d)   # scale-free comparison
        assert np.min(np.linalg.eigvalsh(0.5 * (Ps_n + Ps_n.T))) > -1e-9
        assert np.min(np.linalg.eigvalsh(0.5 * ((Pf_n - Ps_n) + (Pf_n - Ps_n).T))) > -1e-9

"""The compiled kernels (rigid.estimate._kernels) agree with plain numpy / scipy / filterpy.

Correctness only, no timings: the fast path's compiled recursions against filterpy on longer
logs and wide noise ratios, each kernel against a direct numpy transcription, the likelihood
evaluation against the former ``lfilter`` formulation, threads against serial.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.signal import lfilter

from rigid.estimate import _kernels as K
from rigid.estimate import estimate_states
from rigid.estimate._fast import _Transient, smooth_fast
from rigid.estimate._kinematic import (
    _PRIOR_WINDOW_TAU, make_model, prior_mean_batch, process_noise, steady_prediction,
    steady_prediction_sda, transition,
)
from rigid.estimate._reference import smooth_reference
from rigid.estimate.noise import _Objective
from _estimate_helpers import Z_NOISE_M, make_chirp, noisy

REL = 1e-9


def _chirp(n, rng):
    z = noisy(make_chirp(n).z, Z_NOISE_M, 0.5e-6, rng)
    return (z - z.mean()) / z.std(), z.std()


@pytest.mark.parametrize("m", [3, 4])
@pytest.mark.parametrize("log10_q", [-18.0, -13.0, -8.0, -3.0])
def test_fast_kernels_equal_filterpy(rng, m, log10_q):
    y, s = _chirp(6000, rng)
    model = make_model(m, (Z_NOISE_M / s) ** 2, 10.0**log10_q, y)
    fast, ref = smooth_fast(y, model), smooth_reference(y, model)
    assert 0 < fast.n_transient < y.size
    scale = np.max(np.abs(ref.xs), axis=0)
    assert np.max(np.abs(fast.xs - ref.xs) / scale) < REL
    assert np.max(np.abs(fast.innov - ref.innov)) < REL * np.max(np.abs(ref.innov))
    d = ref.Ps.diagonal()
    # at q/r ~ 1e-3 filterpy's own smoothed-covariance recursion loses digits (the former
    # modal path differed from it by the same 5.6e-9 there, and from this one by 3e-12)
    tol = REL if log10_q <= -6.0 else 1e-7
    assert np.max(np.abs(fast.Ps.diagonal() - d) / d) < tol


def _filter_numpy(y, F, x0, Kh, Kss):
    n, m = y.size, F.shape[0]
    xf, e = np.empty((n, m)), np.empty(n)
    x = x0.copy()
    for k in range(n):
        e[k] = y[k] - x[0]
        x = x + (Kh[k] if k < len(Kh) else Kss) * e[k]
        xf[k] = x
        x = F @ x
    return xf, e


def _smooth_numpy(xf, F, Gh, Gss):
    xs = xf.copy()
    for k in range(len(xf) - 2, -1, -1):
        G = Gh[k] if k < len(Gh) else Gss
        xs[k] = xf[k] + G @ (xs[k + 1] - F @ xf[k])
    return xs


@pytest.mark.parametrize("m", [2, 3, 4])
def test_filter_and_smoother_kernels_match_numpy_loops(rng, m):
    n, nh = 3000, 37
    F = transition(m)
    y = np.cumsum(rng.standard_normal(n)) * 0.01
    x0 = rng.standard_normal(m)
    Kh = rng.uniform(0.0, 0.5, (nh, m))
    Kss = rng.uniform(0.0, 0.3, m) / np.arange(1, m + 1)
    Gh = rng.uniform(-0.2, 0.2, (nh, m, m)) + np.eye(m) * 0.5
    Gss = rng.uniform(-0.2, 0.2, (m, m)) + np.eye(m) * 0.5
    xf = np.empty((n, m))
    e = np.empty(n)
    K.filter_mean(y, F, x0, Kh, Kss, xf, e)
    xf_np, e_np = _filter_numpy(y, F, x0, Kh, Kss)
    sc = np.max(np.abs(xf_np), axis=0)
    assert np.max(np.abs(xf - xf_np) / sc) < 1e-12
    assert np.max(np.abs(e - e_np)) < 1e-12 * np.max(np.abs(e_np))
    xs = xf.copy()
    K.smooth_mean(xs, F, Gh, Gss)
    xs_np = _smooth_numpy(xf, F, Gh, Gss)
    assert np.max(np.abs(xs - xs_np) / np.max(np.abs(xs_np), axis=0)) < 1e-10


@pytest.mark.parametrize("m", [3, 4])
@pytest.mark.parametrize("log10_lam", [-16.0, -8.0, 0.0])
def test_transient_kernel_matches_numpy_joseph_recursion(m, log10_lam):
    F, Q = transition(m), process_noise(m, 10.0**log10_lam)
    model = make_model(m, 1.0, 10.0**log10_lam, np.zeros(50))
    Pp = model.P0.copy()
    tr = _Transient(model, 400, -1.0)  # fixed length
    eye = np.eye(m)
    for k in range(400):
        S = Pp[0, 0] + 1.0
        Kk = Pp[:, 0] / S
        IKH = eye.copy()
        IKH[:, 0] -= Kk
        Pf = IKH @ Pp @ IKH.T + np.outer(Kk, Kk)
        d = np.sqrt(np.diag(Pf))
        assert abs(tr.S[k] / S - 1) < 1e-11
        assert np.max(np.abs(tr.Pf[k] - Pf) / np.outer(d, d)) < 1e-11
        Pp = F @ Pf @ F.T + Q


@pytest.mark.parametrize("m", [3, 4])
@pytest.mark.parametrize("rows", [1, 5, 8])
def test_allpole_kernel_matches_lfilter(rng, m, rows):
    poles = rng.uniform(0.5, 0.99, m) * np.exp(1j * rng.uniform(-0.3, 0.3, m))
    poles = np.concatenate([poles[: m // 2], np.conj(poles[: m // 2]), poles.real[m // 2 * 2:]])
    den = np.poly(poles).real
    d = rng.standard_normal((rows, 4000))
    zi = rng.standard_normal((rows, m))
    e, _ = lfilter([1.0], den, d, axis=1, zi=zi)
    assert abs(K.allpole_sse(d, den, zi) / np.sum(e**2) - 1) < 1e-12


def _mse_lfilter(obj: _Objective, K_: np.ndarray) -> float:
    """The former numpy/scipy evaluation of the steady likelihood (before the kernel)."""
    m, F = obj.m, obj.F
    A = (np.eye(m) - np.outer(K_, np.eye(m)[0])) @ F
    poles = np.linalg.eigvals(A)
    rho = float(np.max(np.abs(poles)))
    den = np.poly(poles).real
    n_fit = int(np.clip(round(_PRIOR_WINDOW_TAU / max(1.0 - rho, 1e-12)), 2 * m + 2,
                        obj.blocks.shape[1]))
    x = prior_mean_batch(obj.blocks[:, :n_fit], m)
    e0 = np.empty((obj.blocks.shape[0], m))
    for k in range(m):
        e0[:, k] = obj.blocks[:, k] - x[:, 0]
        x = (x + np.outer(e0[:, k], K_)) @ F.T
    zi = np.zeros((obj.blocks.shape[0], m))
    for i in range(m):
        for j in range(i + 1, m + 1):
            zi[:, i] -= den[j] * e0[:, m + i - j]
    e, _ = lfilter([1.0], den, obj.d, axis=1, zi=zi)
    return float((np.sum(e0**2) + np.sum(e**2)) / obj.n)


@pytest.mark.parametrize("m", [3, 4])
@pytest.mark.parametrize("n", [5000, 40000])
def test_likelihood_kernel_matches_lfilter_formulation(rng, m, n):
    y, _ = _chirp(n, rng)
    obj = _Objective(y, m, "steady", 16384)  # 40000 > 16384: eight blocks
    for log10_lam in (-20.0, -12.0, -7.0, -2.0, 3.0):
        g = obj.gain(10.0**log10_lam)
        assert g is not None
        mse = obj.eval(10.0**log10_lam)[0]
        # far below the optimum (lam <= 1e-16, 4 poles within ~1e-2 of 1) the recursion
        # amplifies rounding of its start by ~tau^3: 6e-9 between two equally valid roundings
        tol = 1e-10 if log10_lam > -14.0 else 1e-7
        assert abs(mse / _mse_lfilter(obj, g[0]) - 1) < tol


@pytest.mark.parametrize("m", [3, 4])
@pytest.mark.parametrize("log10_lam", [-24.0, -14.0, -4.0, 2.0, 6.0])
def test_compiled_doubling_matches_scipy_dare(m, log10_lam):
    F, Q = transition(m), process_noise(m, 10.0**log10_lam)
    P = steady_prediction(F, Q, 1.0)
    d = np.sqrt(np.diag(P))
    assert np.max(np.abs(steady_prediction_sda(F, Q, 1.0) - P) / np.outer(d, d)) < 1e-8


def _two_dof_log(rng, n=8000):
    from rigid.io import SweepLog

    c = make_chirp(n)
    zl = noisy(c.z, Z_NOISE_M, 0.5e-6, rng)
    zr = noisy(0.8 * c.z + 1e-4, Z_NOISE_M, 0.5e-6, rng)
    pa = noisy(c.p, 2e4, 1e3, rng)
    return SweepLog(data=pd.DataFrame({"t": c.t, "z_left": zl, "z_right": zr, "p_left_a": pa}))


def test_threads_give_the_serial_answer_and_fused_heave_pitch(rng, monkeypatch):
    log = _two_dof_log(rng)
    monkeypatch.setenv("RIGID_ESTIMATE_THREADS", "1")
    a = estimate_states(log)
    monkeypatch.setenv("RIGID_ESTIMATE_THREADS", "3")
    b = estimate_states(log)
    for k in a:
        np.testing.assert_array_equal(a[k].states, b[k].states)
        for i in range(a[k].n_states):
            np.testing.assert_array_equal(a[k].std(i), b[k].std(i))
    for ch in a.channels:
        assert a[ch].noise == b[ch].noise
    # heave / pitch from the fused kernel = the formulas on the channel estimates
    zl, zr = a["z_left"], a["z_right"]
    L, wl, wr = 2.0, 0.5, 0.5
    np.testing.assert_allclose(a["heave"].states, wl * zl.states + wr * zr.states, rtol=1e-14, atol=0)
    np.testing.assert_allclose(a["pitch"].states, (zr.states - zl.states) / L, rtol=1e-14, atol=0)
    for i in range(4):
        np.testing.assert_allclose(a["heave"].std(i), np.sqrt(wl**2 * zl.std(i) ** 2 + wr**2 * zr.std(i) ** 2),
                                   rtol=1e-13)
        np.testing.assert_allclose(a["pitch"].std(i), np.sqrt(zl.std(i) ** 2 + zr.std(i) ** 2) / L,
                                   rtol=1e-13)


@pytest.mark.filterwarnings("ignore::rigid.estimate.WhitenessWarning")
def test_reference_path_heave_pitch_and_fast_agree(rng):
    log = _two_dof_log(rng, 3000)
    noise = {"z_left": (Z_NOISE_M**2, 1e5), "z_right": (Z_NOISE_M**2, 1e5),
             "p_left_a": (4e8, 1e26)}
    f = estimate_states(log, noise=noise)
    r = estimate_states(log, noise=noise, fast=False)
    for k in ("z_left", "heave", "pitch"):
        sc = np.max(np.abs(r[k].states - r[k].states.mean(0)), axis=0)
        assert np.max(np.abs(f[k].states - r[k].states) / sc) < REL
        for i in range(4):
            assert np.max(np.abs(f[k].std(i) / r[k].std(i) - 1)) < REL


_GENERAL_ORDER = r"""
import numpy as np
from numba.core import event
from rigid.estimate import _kernels as K

compiled = []


class Names(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__name__)

    def on_end(self, ev):
        pass


F = np.triu(np.ones((4, 4)))
with event.install_listener("numba:compile", Names()):
    K.filter_mean(np.zeros(50), F, np.zeros(4), np.zeros((3, 4)), np.zeros(4), np.empty((50, 4)), np.empty(50))
    K.smooth_mean(np.zeros((50, 4)), F, np.zeros((3, 4, 4)), np.zeros((4, 4)))
    K.steady_mse(np.zeros((2, 8)), np.zeros((2, 20)), np.zeros((2, 4)), np.zeros(4), F, np.ones(5), 40)
print(sorted(set(compiled) & {"_filter_means", "_smooth_means", "_allpole_sse"}), "_filter_mean4" in compiled)
"""


def test_constant_jerk_estimate_compiles_no_general_order_loop(tmp_path):
    """On a cold cache, the 4-state (constant-jerk) filter, smoother and likelihood compile
    the 4-state loops only: the general-order loops are chosen in Python, not by a branch
    inside one compiled function (numba compiles every branch of a function)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(Path(__file__).resolve().parents[2]), os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, "-W", "ignore", "-c", _GENERAL_ORDER], capture_output=True, text=True,
                       timeout=600, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[] True"

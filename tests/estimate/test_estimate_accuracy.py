"""Accuracy against known truth: analytic chirps and the plant simulator."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from rigid.estimate import estimate_noise, estimate_states
from _estimate_helpers import (
    P_NOISE_PA, Z_NOISE_M, Z_QUANTUM_M, chirp_log, make_chirp, noisy, plant_rig,
)

VEL_TOL = 0.02      # RMS error / RMS of the truth
ACC_TOL = 0.05
NOISE_TOL = 0.20    # relative error of the estimated sensor std
COVERAGE = (0.90, 0.99)  # fraction of samples with |error| <= 2 sigma
EDGE = 200          # samples excluded at each end from the RMS figures


def _rel_rms(x, truth):
    return float(np.sqrt(np.mean((x - truth) ** 2)) / np.sqrt(np.mean(truth**2)))


def _coverage(x, s, truth):
    return float(np.mean(np.abs(x - truth) <= 2.0 * s))


@pytest.fixture(scope="module")
def chirp_estimate():
    rng = np.random.default_rng(7)
    c = make_chirp(30000, duration_s=30.0)
    log = chirp_log(c, rng)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return c, estimate_states(log)


def test_chirp_velocity_acceleration_accuracy(chirp_estimate):
    c, est = chirp_estimate
    sl = slice(EDGE, -EDGE)
    z = est["z"]
    assert _rel_rms(z.d1[sl], c.v[sl]) <= VEL_TOL
    assert _rel_rms(z.d2[sl], c.a[sl]) <= ACC_TOL
    assert _rel_rms(est["p_a"].d1[sl], c.dp[sl]) <= 0.05


@pytest.mark.parametrize("order", [0, 1, 2])
def test_chirp_std_conservative(chirp_estimate, order):
    # A pure sinusoidal chirp has no broadband snap: the white-snap model over-reports the
    # derivative uncertainty (measured: actual/reported error std 0.95, 0.8, 0.6 for value,
    # velocity, acceleration).  Calibration proper is tested on the plant simulator below.
    c, est = chirp_estimate
    truth = (c.z, c.v, c.a)[order]
    z = est["z"]
    cov = _coverage(z.derivative(order), z.std(order), truth)
    assert COVERAGE[0] <= cov <= 1.0
    if order == 0:
        assert cov <= COVERAGE[1]


def test_chirp_noise_estimates(chirp_estimate):
    _, est = chirp_estimate
    assert est["z"].noise.sigma == pytest.approx(Z_NOISE_M, rel=NOISE_TOL)
    assert est["p_a"].noise.sigma == pytest.approx(P_NOISE_PA, rel=NOISE_TOL)
    assert est["p_b"].noise.sigma == pytest.approx(P_NOISE_PA, rel=NOISE_TOL)
    assert est["z"].noise.source == "mle"
    # standard errors are reported and small for 30 000 samples
    assert 0 < est["z"].noise.log_r_std < 0.05


def test_noise_steady_likelihood_matches_exact(rng):
    c = make_chirp(4000)
    z = noisy(c.z, Z_NOISE_M, Z_QUANTUM_M, rng)
    steady = estimate_noise(z, 1e-3, method="steady")
    exact = estimate_noise(z, 1e-3, method="exact")
    assert steady.r == pytest.approx(exact.r, rel=1e-3)
    assert steady.q == pytest.approx(exact.q, rel=1e-2)


def test_constant_acceleration_model_also_accurate(rng):
    c = make_chirp(20000, duration_s=20.0)
    log = chirp_log(c, rng)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est = estimate_states(log, model="constant_acceleration", channels=["z"])
    sl = slice(EDGE, -EDGE)
    assert est["z"].n_states == 3
    assert _rel_rms(est["z"].d1[sl], c.v[sl]) <= VEL_TOL
    assert est["z"].noise.sigma == pytest.approx(Z_NOISE_M, rel=NOISE_TOL)


# -- simulator truth -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def plant_estimate(plant_sim):
    from rigid.io import SweepLog

    log = SweepLog(data=plant_sim.table, rig=plant_rig(plant_sim.oscillator))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return estimate_states(log)


@pytest.mark.parametrize("side", ["left", "right"])
def test_plant_velocity_acceleration(plant_sim, plant_estimate, side):
    tr = plant_sim.truth_table
    sl = slice(EDGE, -EDGE)
    z = plant_estimate[f"z_{side}"]
    assert _rel_rms(z.d1[sl], tr[f"v_{side}"].to_numpy()[sl]) <= VEL_TOL
    assert _rel_rms(z.d2[sl], tr[f"a_{side}"].to_numpy()[sl]) <= ACC_TOL
    for order, col in ((1, f"v_{side}"), (2, f"a_{side}")):
        cov = _coverage(z.derivative(order)[sl], z.std(order)[sl], tr[col].to_numpy()[sl])
        assert COVERAGE[0] <= cov <= COVERAGE[1]


def test_plant_noise_estimates(plant_sim, plant_estimate):
    noise = plant_sim.settings["noise"] if isinstance(plant_sim.settings, dict) and "noise" in plant_sim.settings else None
    from rigid.model import SensorNoise

    sn = noise if isinstance(noise, SensorNoise) else SensorNoise()
    expected = {"z": sn.displacement_std_m, "p": sn.pressure_std_Pa, "q": sn.flow_std_m3_s}
    for ch in plant_estimate.channels:
        assert plant_estimate[ch].noise.sigma == pytest.approx(expected[ch[0]], rel=NOISE_TOL), ch


def test_plant_heave_pitch(plant_sim, plant_estimate):
    tr = plant_sim.truth_table
    sl = slice(EDGE, -EDGE)
    heave = plant_estimate["heave"]
    assert _rel_rms(heave.d1[sl], tr["v_heave"].to_numpy()[sl]) <= VEL_TOL
    assert _rel_rms(heave.value[sl], tr["z_heave"].to_numpy()[sl]) <= 0.002
    osc = plant_sim.oscillator
    L = osc.arm_left_m + osc.arm_right_m
    zl, zr = plant_estimate["z_left"], plant_estimate["z_right"]
    np.testing.assert_allclose(plant_estimate["pitch"].d1, (zr.d1 - zl.d1) / L, rtol=1e-12)
    np.testing.assert_allclose(plant_estimate["pitch"].std(1) ** 2,
                               (zl.std(1) ** 2 + zr.std(1) ** 2) / L**2, rtol=1e-12)
    assert plant_estimate.l_h_left_m == pytest.approx(osc.arm_left_m)

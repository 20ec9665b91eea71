"""Leakage / bulk-modulus tracking and leakage-step detection from logged flows."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from rigid.estimate import FlowsMissingError, estimate_states
from rigid.estimate.leakage import detect_leakage_change, track_leakage
from rigid.io import SweepLog
from rigid.io.rig import CylinderSpec, RigDescription
from _estimate_helpers import make_chirp, noisy, plant_rig

A_M2, V0_M3, BETA_PA = 0.016, 1.15e-3, 1.1e9
C_BEFORE, C_AFTER, T_STEP_S, C_EXT = 2e-12, 8e-12, 30.0, 1e-13
STEP_TIME_TOL_S = 1.0
NEW_VALUE_RTOL = 0.25


@pytest.fixture(scope="module")
def step_log():
    """1-DoF log with flows synthesised from the continuity equation; C_int steps at 30 s."""
    rng = np.random.default_rng(11)
    c = make_chirp(60000)
    t, z, v = c.t, c.z, c.v
    phi = 2 * np.pi * (t + 0.05 * t**2)
    w = 2 * np.pi * (1 + 0.1 * t)
    pa, dpa = 7e6 + 3e5 * np.sin(phi + 0.4), 3e5 * w * np.cos(phi + 0.4)
    pb, dpb = 1.05e7 - 2e5 * np.sin(phi + 0.2), -2e5 * w * np.cos(phi + 0.2)
    cint = np.where(t < T_STEP_S, C_BEFORE, C_AFTER)
    qa = -A_M2 * v + (V0_M3 - A_M2 * z) / BETA_PA * dpa + cint * (pa - pb) + C_EXT * pa
    qb = A_M2 * v + (V0_M3 + A_M2 * z) / BETA_PA * dpb + cint * (pb - pa) + C_EXT * pb
    df = pd.DataFrame({"t": t, "z": noisy(z, 2e-6, 0.5e-6, rng), "p_a": noisy(pa, 2e4, 1e3, rng),
                       "p_b": noisy(pb, 2e4, 1e3, rng), "q_a": noisy(qa, 2e-6, 1e-7, rng),
                       "q_b": noisy(qb, 2e-6, 1e-7, rng)})
    cyl = CylinderSpec(piston_area_m2=A_M2, chamber_volume_m3=V0_M3)
    log = SweepLog(data=df, rig=RigDescription(dof=1, cylinder_left=cyl, cylinder_right=cyl))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return log, estimate_states(log)


def test_leakage_step_detected(step_log):
    log, est = step_log
    tr = track_leakage(log, est, side=None)
    ch = tr.change
    assert ch is not None and ch.detected
    assert abs(ch.t_s - T_STEP_S) <= STEP_TIME_TOL_S
    assert ch.after == pytest.approx(C_AFTER, rel=NEW_VALUE_RTOL)
    assert ch.before == pytest.approx(C_BEFORE, rel=NEW_VALUE_RTOL)
    assert abs(ch.after - C_AFTER) <= 5 * ch.after_std + 0.05 * C_AFTER
    assert ch.t_conf_int_s[0] <= ch.t_s <= ch.t_conf_int_s[1]


def test_tracked_leakage_and_bulk_modulus(step_log):
    log, est = step_log
    tr = track_leakage(log, est, side=None, detect=False)
    assert tr.change is None
    before = (tr.t > 5) & (tr.t < 25)
    after = (tr.t > 35) & (tr.t < 55)
    assert np.median(tr.leakage_internal[before]) == pytest.approx(C_BEFORE, rel=0.1)
    assert np.median(tr.leakage_internal[after]) == pytest.approx(C_AFTER, rel=0.1)
    assert np.median(tr.bulk_modulus) == pytest.approx(BETA_PA, rel=0.05)
    assert np.all(tr.std("leakage_internal") > 0)
    # the tracked value is within 3 sigma of the truth on most of the log (away from the step)
    truth = np.where(tr.t < T_STEP_S, C_BEFORE, C_AFTER)
    away = np.abs(tr.t - T_STEP_S) > 2.0
    z = np.abs(tr.leakage_internal - truth)[away] / tr.std("leakage_internal")[away]
    assert np.mean(z < 3) > 0.9


def test_no_step_not_detected(step_log):
    log, est = step_log
    first_half = SweepLog(data=log.data.iloc[:25000].reset_index(drop=True), rig=log.rig)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est1 = estimate_states(first_half)
    ch = detect_leakage_change(first_half, est1, side=None)
    assert not ch.detected
    assert ch.lr < ch.threshold


def test_without_flows_raises(step_log):
    log, est = step_log
    noflow = SweepLog(data=log.data.drop(columns=["q_a", "q_b"]), rig=log.rig)
    with pytest.raises(FlowsMissingError, match="q_a"):
        track_leakage(noflow, est, side=None)


def test_plant_simulator_leakage_step():
    model = pytest.importorskip("rigid.model")
    osc = model.get_preset("plant")
    exc = model.LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=40.0, stroke_m=0.006)
    res = model.simulate(osc, exc, mode="heave", rate_hz=1000.0, noise=model.SensorNoise(), seed=5,
                         flows=True, leakage_step=model.LeakageStep(t_s=20.0, side="left",
                                                                   internal_m5_per_Ns=8e-12))
    log = SweepLog(data=res.table, rig=plant_rig(osc))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est = estimate_states(log, channels=["z_left", "p_left_a", "p_left_b", "q_left_a", "q_left_b"])
    ch = track_leakage(log, est, side="left").change
    assert ch.detected
    assert abs(ch.t_s - 20.0) <= STEP_TIME_TOL_S
    assert ch.after == pytest.approx(8e-12, rel=NEW_VALUE_RTOL)

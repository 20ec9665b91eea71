"""Output-error refinement: synthetic-truth round trips on the plant preset."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from rigid.estimate import estimate_states
from rigid.exceptions import MissingChannelError, ParameterError
from rigid.identify.output_error import OutputErrorResult, refine_output_error
from rigid.io import SweepLog, rig_from_dict
from rigid.model import LinearChirp, SensorNoise, get_preset, simulate
from rigid.model.replay import ReplayParams

FLOW_FREE = ("mass_kg", "coulomb_left_N", "coulomb_right_N", "bulk_modulus_Pa",
             "leakage_internal_left_m5_per_Ns", "leakage_internal_right_m5_per_Ns")
#: starting point: truth times these factors (+-10..20 %)
FLOW_START = np.array([1.15, 1.2, 0.85, 1.1, 1.2, 0.8])
#: relative tolerance per parameter
FLOW_RTOL = {"mass_kg": 0.02, "coulomb_left_N": 0.10, "coulomb_right_N": 0.10, "bulk_modulus_Pa": 0.05,
             "leakage_internal_left_m5_per_Ns": 0.25, "leakage_internal_right_m5_per_Ns": 0.25}
K_STD = 3.0


def _log(flows: bool, seed: int) -> tuple[SweepLog, ReplayParams]:
    osc = get_preset("plant")
    res = simulate(osc, LinearChirp(f0_hz=1, f1_hz=7, duration_s=24, stroke_m=0.006), rate_hz=1000,
                   noise=SensorNoise(), seed=seed, flows=flows)
    cl, cr = osc.cylinder_left, osc.cylinder_right
    rig = rig_from_dict({"rig": {"name": "plant", "dof": 2},
                         "cylinder": {"left": {"piston_area_m2": cl.piston_area_m2,
                                               "chamber_volume_m3": cl.chamber_volume_m3},
                                      "right": {"piston_area_m2": cr.piston_area_m2,
                                                "chamber_volume_m3": cr.chamber_volume_m3}},
                         "geometry": {"l_h_left_m": osc.arm_left_m, "l_h_right_m": osc.arm_right_m}})
    return SweepLog(data=res.table, rig=rig), ReplayParams.from_oscillator(osc)


@pytest.fixture(scope="module")
def flow_case():
    log, truth = _log(True, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        states = estimate_states(log)
    init = truth.with_vector(FLOW_FREE, truth.to_vector(FLOW_FREE) * FLOW_START)
    res = refine_output_error(log, states, init, free=FLOW_FREE)
    return log, states, truth, res


def test_flows_drive_recovers_truth(flow_case):
    _, _, truth, res = flow_case
    assert isinstance(res, OutputErrorResult)
    assert res.drive == "flows" and res.success
    tv = truth.to_vector(FLOW_FREE)
    for name, v, s, t in zip(res.names, res.values, res.std, tv):
        np.testing.assert_allclose(v, t, rtol=FLOW_RTOL[name], err_msg=name)
    z = np.abs(res.values - tv) / res.std
    assert np.sum(z < K_STD) >= len(FLOW_FREE) - 1, dict(zip(res.names, z.round(2)))


def test_flows_drive_fit_improves(flow_case):
    _, _, _, res = flow_case
    assert res.cost_final < 0.1 * res.cost_initial
    for ch in res.channels:
        assert res.nrmse_final[ch] < res.nrmse_initial[ch], ch
    assert res.nrmse_final["z_left"] < 2e-3
    fj = res.fit_json()
    assert set(fj) == set(res.channels) and all(isinstance(v["nrmse"], float) for v in fj.values())


def test_result_accessors(flow_case):
    _, _, truth, res = flow_case
    ci = res.conf_int()
    assert ci.shape == (len(FLOW_FREE), 2) and np.all(ci[:, 0] < res.values) and np.all(res.values < ci[:, 1])
    assert np.all(res.inflation >= 1.0)
    np.testing.assert_allclose(res.cov, res.cov.T, rtol=1e-10, atol=0)
    assert np.all(np.linalg.eigvalsh(res.cov) >= -1e-12 * np.abs(res.cov).max())
    assert res.value("mass_kg") == res.params.mass_kg
    assert res.stderr("mass_kg") > 0
    text = res.summary()
    assert "mass_kg" in text and "NRMSE" in text and "s^2 (J^T J)^-1" in text
    with pytest.raises(ParameterError):
        res.value("inertia_kgm2")


def test_forces_drive_without_flows():
    log, truth = _log(False, seed=2)
    assert not log.has_flows
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        states = estimate_states(log)
    free = ("mass_kg", "k_zz", "coulomb_left_N", "coulomb_right_N")
    init = truth.with_vector(free, truth.to_vector(free) * np.array([1.15, 0.9, 1.2, 0.85]))
    res = refine_output_error(log, states, init, free=free)
    assert res.drive == "forces" and res.channels == ("z_left", "z_right")
    tv = truth.to_vector(free)
    rtol = {"mass_kg": 0.02, "k_zz": 0.05, "coulomb_left_N": 0.10, "coulomb_right_N": 0.10}
    for name, v, t in zip(res.names, res.values, tv):
        np.testing.assert_allclose(v, t, rtol=rtol[name], err_msg=name)
    z = np.abs(res.values - tv) / res.std
    assert np.sum(z < K_STD) >= len(free) - 1, dict(zip(res.names, z.round(2)))
    assert all(res.nrmse_final[c] < res.nrmse_initial[c] for c in res.channels)


def test_bad_arguments(flow_case):
    log, states, truth, _ = flow_case
    with pytest.raises(ParameterError, match="'auto', 'flows' or 'forces'"):
        refine_output_error(log, states, truth, free=["mass_kg"], drive="pressure")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="names"):
        refine_output_error(log, states, truth, free=["mass"])
    with pytest.raises(ParameterError, match="free"):
        refine_output_error(log, states, truth, free=[])
    with pytest.raises(ParameterError, match="weights"):
        refine_output_error(log, states, truth, free=["mass_kg"], weights={"q_left_a": 2.0})
    one = ReplayParams(dof=1, mass_kg=1.0, K=(1.0,), C=(0.0,), piston_area_left_m2=1.0, chamber_volume_left_m3=1.0,
                       bulk_modulus_Pa=1e9)
    with pytest.raises(ParameterError, match="dof"):
        refine_output_error(log, states, one, free=["mass_kg"])
    no_flow = SweepLog(data=log.data.drop(columns=["q_left_a"]), rig=log.rig)
    with pytest.raises(MissingChannelError, match="q_left_a"):
        refine_output_error(no_flow, states, truth, free=["mass_kg"], drive="flows")

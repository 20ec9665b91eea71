"""Shared fixtures: one short simulated plant sweep (2-DoF), its diagnosis and contract-form inputs."""

from __future__ import annotations

import copy

import pytest

model = pytest.importorskip("rigid.model")

from rigid.diagnose import diagnose  # noqa: E402 - after the importorskip of rigid.model
from rigid.io.sweeplog import Source, SweepLog  # noqa: E402 - after the importorskip of rigid.model


def contract_modes(preset: str = "plant") -> dict:
    """The model's own modes in the CONTRACT section 4 form (freq_std_hz, excited_by added)."""
    m = model.modes(model.get_preset(preset)).to_json()["modes"]
    out = {}
    for family, entries in m.items():
        out[family] = [dict(e, freq_std_hz=0.002 * e["freq_hz"], excited_by=["sweep_heave.csv"]) for e in entries]
    return out


PARAMETERS = {
    "mass_kg": {"value": 12000.0, "std": 35.0, "unit": "kg"},
    "inertia_kgm2": {"value": None, "std": None, "unit": "kg m^2",
                     "reason": "a heave sweep does not excite pitch; run a pitch sweep"},
    "stiffness_heave_N_per_m": {"value": 2.96e6, "std": 2.0e4, "unit": "N/m"},
    "friction_coulomb_left_N": {"value": 900.0, "std": 60.0, "unit": "N"},
    "friction_coulomb_right_N": {"value": 850.0, "std": 60.0, "unit": "N"},
    "bulk_modulus_Pa": {"value": 1.4e9, "std": 2.0e7, "unit": "Pa"},
    "leakage_internal_left_m5_per_Ns": {"value": 2e-12, "std": 1e-13, "unit": "m^5/(N s)"},
    "leakage_internal_right_m5_per_Ns": {"value": 2.1e-12, "std": 1e-13, "unit": "m^5/(N s)"},
}
FIT = {"z_left": {"nrmse": 0.012}, "z_right": {"nrmse": 0.011}, "p_left_a": {"nrmse": 0.04}}


@pytest.fixture(scope="session")
def plant_log() -> SweepLog:
    res = model.simulate(model.get_preset("plant"),
                         model.LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=24.0, stroke_m=0.006),
                         mode="heave", rate_hz=1000.0, noise=model.SensorNoise(), seed=0)
    return SweepLog(data=res.table, source=Source(path="sweep_heave.csv", sha256="ab" * 32, format="csv"))


@pytest.fixture(scope="session")
def plant_diagnosis(plant_log):
    return diagnose(plant_log, modes=contract_modes())


@pytest.fixture(scope="session")
def log_1dof() -> SweepLog:
    res = model.simulate(model.get_preset("paper-1dof-spring"),
                         model.LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=20.0, stroke_m=0.006),
                         rate_hz=1000.0, noise=model.SensorNoise(), seed=1)
    return SweepLog(data=res.table, source=Source(path="single.csv", sha256="cd" * 32, format="csv"))


@pytest.fixture
def inputs(plant_log, plant_diagnosis) -> dict:
    return {"logs": plant_log, "modes": contract_modes(), "parameters": copy.deepcopy(PARAMETERS),
            "fit": copy.deepcopy(FIT), "diagnosis": plant_diagnosis}

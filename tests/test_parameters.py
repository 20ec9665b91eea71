"""The parameter registry (rigid.parameters) is the one source of names, units, words, thresholds,
regression columns, replay slots and parameter-file keys."""

import math

import pytest

import rigid
from rigid.identify.mechanics import COLUMN_OF
from rigid.model.paramfile import params_to_dict
from rigid.model.replay import ReplayParams
from rigid.parameters import ALIASES, PARAMETERS, known_columns, report_name, report_names, spec_of
from rigid.report._names import PARAMETER_ORDER, label_of, relevance_of, unit_of

CONTRACT_2DOF = (
    "mass_kg", "inertia_kgm2", "stiffness_heave_N_per_m", "stiffness_pitch_Nm_per_rad", "damping_heave_Ns_per_m",
    "friction_coulomb_left_N", "friction_coulomb_right_N", "friction_viscous_left_Ns_per_m",
    "friction_viscous_right_Ns_per_m", "bulk_modulus_Pa", "hydraulic_stiffness_left_N_per_m",
    "hydraulic_stiffness_right_N_per_m", "leakage_internal_left_m5_per_Ns", "leakage_internal_right_m5_per_Ns",
    "leakage_external_left_m5_per_Ns", "leakage_external_right_m5_per_Ns",
)


def test_contract_names_and_order():
    assert report_names(2, contract_only=True) == CONTRACT_2DOF == PARAMETER_ORDER
    # a 1-DoF report drops only the side suffix, and has no right side
    assert report_names(1, contract_only=True) == (
        "mass_kg", "stiffness_heave_N_per_m", "damping_heave_Ns_per_m", "friction_coulomb_N",
        "friction_viscous_Ns_per_m", "bulk_modulus_Pa", "hydraulic_stiffness_N_per_m", "leakage_internal_m5_per_Ns",
        "leakage_external_m5_per_Ns")


def test_known_names_are_the_regression_columns():
    # the names accepted under [known] (docs/contract.md section 2) and their regression columns
    assert known_columns(2) == {
        "mass_kg": "m", "inertia_kgm2": "J", "stiffness_heave_N_per_m": "kzz", "stiffness_pitch_Nm_per_rad": "ktt",
        "stiffness_coupling_N_per_rad": "kzt", "damping_heave_Ns_per_m": "czz", "damping_pitch_Nms_per_rad": "ctt",
        "damping_coupling_Ns_per_rad": "czt", "friction_coulomb_left_N": "FcL", "friction_coulomb_right_N": "FcR"}
    assert known_columns(1) == {
        "mass_kg": "m", "stiffness_heave_N_per_m": "k", "damping_heave_Ns_per_m": "c", "friction_coulomb_N": "Fc",
        "stiffness_N_per_m": "k", "damping_Ns_per_m": "c"}
    assert set(ALIASES) <= set(known_columns(1))
    for dof in (1, 2):  # the equation-of-motion fit reads them from the registry
        assert COLUMN_OF[dof] == known_columns(dof)


@pytest.mark.parametrize("dof", [1, 2])
def test_report_words_units_and_thresholds_come_from_the_registry(dof):
    for spec in PARAMETERS.values():
        if dof not in spec.dof:
            continue
        name = report_name(spec, dof)
        assert spec_of(name) is spec
        assert unit_of(name) == spec.unit
        assert relevance_of(name) == spec.relevance
        label = label_of(name)
        assert label == (spec.label if dof == 2 or not spec.side else spec.label.replace(f" {spec.side}", ""))
    assert unit_of("mechanical_1_hz") == "Hz" and label_of("integrated_2_hz") == "2nd integrated mode"
    assert relevance_of("mechanical_2_hz") == 0.02


def test_engineering_units_closed_forms():
    # C_int = 1e-12 m^5/(N s) at 1 bar (1e5 Pa) leaks 1e-7 m^3/s = 6e-3 l/min
    assert math.isclose(PARAMETERS["leakage_internal_left_m5_per_Ns"].to_eng(1e-12), 6e-3, rel_tol=1e-12)
    assert PARAMETERS["bulk_modulus_Pa"].to_eng(1.1e9) == pytest.approx(1100.0)  # MPa
    assert PARAMETERS["stiffness_heave_N_per_m"].to_eng(3e6) == pytest.approx(3.0)  # kN/mm
    for spec in PARAMETERS.values():
        assert spec.from_eng(spec.to_eng(123.0)) == pytest.approx(123.0)


@pytest.mark.parametrize("preset", ["plant", "paper-1dof-spring"])
def test_replay_slots_and_paramfile_keys_exist(preset):
    osc = rigid.get_preset(preset)
    dof = 2 if isinstance(osc, rigid.model.Oscillator2DoF) else 1
    rp = ReplayParams.from_oscillator(osc)
    values = rp.report_values()
    d = params_to_dict(osc)
    for spec in PARAMETERS.values():
        if dof not in spec.dof:
            continue
        name = report_name(spec, dof)
        if spec.replay_slot is not None:
            # a report name and its replay slot read the same value
            assert rp.to_vector([name])[0] == rp.to_vector([spec.replay_slot])[0] == values[name]
        key = spec.paramfile_key.get(dof)
        if key is not None and key != "cylinder.bulk_modulus_Pa":  # whatif's both-sides key
            node = d
            for part in key.split("."):
                node = node[part]
            assert isinstance(node, (int, float)), key
    assert values["mass_kg"] == osc.mass_kg


def test_hydraulic_stiffness_is_one_formula():
    osc = rigid.get_preset("paper-1dof")
    c = osc.cylinder
    k = rigid.model.hydraulic_stiffness(c.bulk_modulus_Pa, c.piston_area_m2, c.chamber_volume_m3)
    assert k == c.hydraulic_stiffness_N_per_m == 2.0 * c.bulk_modulus_Pa * c.piston_area_m2**2 / c.chamber_volume_m3
    # paper section 4.1: omega_h = sqrt(k_h / m) = 22.9504 Hz
    assert math.sqrt(k / osc.mass_kg) / (2 * math.pi) == pytest.approx(22.9504, abs=1e-3)

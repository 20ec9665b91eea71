"""Parameter objects: validation, derived quantities, parameter files."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rigid.exceptions import ParameterError, RigFileError
from rigid.model import Cylinder, Friction, Oscillator1DoF, Servo, SpringPack, get_preset, modes
from rigid.model.paramfile import params_from_dict, params_text, read_params, write_params


def test_paper_cylinder_area_from_radii():
    c = Cylinder.from_radii(r_outer_m=1.0, r_inner_m=0.2, chamber_volume_m3=1.0, bulk_modulus_Pa=1e9)
    np.testing.assert_allclose(c.piston_area_m2, math.pi * 0.96, rtol=1e-15)


def test_area_from_bore_and_rod():
    c = Cylinder.from_bore_rod(bore_m=0.18, rod_m=0.11, chamber_volume_m3=1e-3, bulk_modulus_Pa=1e9)
    np.testing.assert_allclose(c.piston_area_m2, math.pi / 4 * (0.18**2 - 0.11**2), rtol=1e-15)


@pytest.mark.parametrize(
    "build, name",
    [
        (lambda: Oscillator1DoF(mass_kg=-1.0, cylinder=get_preset("paper-1dof").cylinder), "mass_kg"),
        (lambda: Cylinder(piston_area_m2=0.016, chamber_volume_m3=1e-4, bulk_modulus_Pa=1e9, max_stroke_m=0.01),
         "chamber_volume_m3"),
        (lambda: Cylinder(piston_area_m2=0.0, chamber_volume_m3=1e-3, bulk_modulus_Pa=1e9), "piston_area_m2"),
        (lambda: Cylinder(piston_area_m2=0.01, chamber_volume_m3=1e-3, bulk_modulus_Pa=float("nan")),
         "bulk_modulus_Pa"),
        (lambda: Cylinder.from_bore_rod(bore_m=0.1, rod_m=0.12, chamber_volume_m3=1e-3, bulk_modulus_Pa=1e9), "rod_m"),
        (lambda: Friction(coulomb_N=-5.0), "coulomb_N"),
        (lambda: SpringPack(stiffness_N_per_m=-1.0), "stiffness_N_per_m"),
        (lambda: Servo(pressure_split=1.5), "pressure_split"),
    ],
)
def test_bad_parameters_raise_a_clear_error(build, name):
    with pytest.raises(ParameterError) as e:
        build()
    assert e.value.name == name
    assert name in str(e.value)


def test_parameters_are_frozen():
    osc = get_preset("plant")
    with pytest.raises(AttributeError):
        osc.mass_kg = 1.0  # type: ignore[misc]


@settings(max_examples=60, deadline=None)
@given(m=st.floats(1.0, 1e5), k=st.floats(1.0, 1e8), kh_scale=st.floats(0.1, 100.0))
def test_1dof_closed_forms(m, k, kh_scale):
    """omega_mech = sqrt(k/m), omega_int = sqrt((k + k_h)/m) (paper eq. 7)."""
    area = 0.01
    beta = 1e9
    kh = kh_scale * k
    v0 = 2 * beta * area**2 / kh
    osc = Oscillator1DoF(mass_kg=m, cylinder=Cylinder(piston_area_m2=area, chamber_volume_m3=v0, bulk_modulus_Pa=beta),
                         spring=SpringPack(stiffness_N_per_m=k))
    ms = modes(osc)
    np.testing.assert_allclose(ms.mechanical[0].freq_hz, math.sqrt(k / m) / (2 * math.pi), rtol=1e-9)
    np.testing.assert_allclose(ms.integrated[0].freq_hz, math.sqrt((k + kh) / m) / (2 * math.pi), rtol=1e-9)


@pytest.mark.parametrize("name", ["paper-1dof", "paper-1dof-spring", "paper-2dof", "plant"])
def test_parameter_file_round_trip(name, tmp_path):
    osc = get_preset(name)
    path = tmp_path / "m.toml"
    write_params(osc, path, extra={"modes": {"note": "ignored on reading"}})
    assert read_params(path) == osc


def test_parameter_file_errors_name_file_and_table(tmp_path):
    text = params_text(get_preset("plant")).replace("mass_kg = 12000.0", "mass_kg = -3.0")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    with pytest.raises(RigFileError, match=r"bad\.toml.*mass_kg"):
        read_params(bad)
    typo = tmp_path / "typo.toml"
    typo.write_text(params_text(get_preset("plant")).replace("bulk_modulus_Pa", "bulk_modulus"))
    with pytest.raises(RigFileError, match=r"typo\.toml.*unknown key.*bulk_modulus"):
        read_params(typo)
    with pytest.raises(RigFileError, match="no \\[model\\]"):
        params_from_dict({"cylinder": {}}, path="x.toml")


def test_static_forces_balance_weight_and_moment():
    osc = get_preset("plant")
    fl, fr = osc.static_forces_N
    w = osc.mass_kg * osc.gravity_m_s2 - osc.spring_left.preload_N - osc.spring_right.preload_N
    np.testing.assert_allclose(fl + fr, w, rtol=1e-12)
    moment = (-osc.arm_left_m * fl + osc.arm_right_m * fr - osc.spring_left.arm_m * osc.spring_left.preload_N
              + osc.spring_right.arm_m * osc.spring_right.preload_N)
    np.testing.assert_allclose(moment, 0.0, atol=1e-9 * w)


def test_replace_makes_validated_variants():
    osc = get_preset("plant")
    with pytest.raises(ParameterError):
        replace(osc.cylinder_left, bulk_modulus_Pa=-1.0)

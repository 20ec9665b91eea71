import math

import pytest

from rigid.exceptions import RigFileError
from rigid.io import CylinderSpec, RigDescription, read_rig, rig_from_dict, rig_to_dict, write_rig

TOML = """
[rig]
name = "caster 2 oscillator"
dof = 2

[cylinder]
piston_area_m2 = 0.016
chamber_volume_m3 = 1.15e-3

[cylinder.right]
chamber_volume_m3 = 1.2e-3

[geometry]
l_h_left_m = 1.25
l_h_right_m = 1.15
l_s_left_m = 0.9
l_s_right_m = 0.95

[known]
mass_kg = 12000

[channels]
"LVDT_L" = "z_left"
"P 1" = "p_left_a"

[sensors]
serial = "A-17"
"""


def test_read_rig(tmp_path):
    p = tmp_path / "r.rig.toml"
    p.write_text(TOML)
    rig = read_rig(p)
    assert rig.name == "caster 2 oscillator" and rig.dof == 2
    assert rig.cylinder_left == CylinderSpec(piston_area_m2=0.016, chamber_volume_m3=1.15e-3)
    assert rig.cylinder_right == CylinderSpec(piston_area_m2=0.016, chamber_volume_m3=1.2e-3)
    assert (rig.l_h_left_m, rig.l_h_right_m, rig.l_s_left_m, rig.l_s_right_m) == (1.25, 1.15, 0.9, 0.95)
    assert rig.known == {"mass_kg": 12000.0} and isinstance(rig.known["mass_kg"], float)
    assert rig.channels == {"LVDT_L": "z_left", "P 1": "p_left_a"}
    assert rig.extra == {"sensors": {"serial": "A-17"}}
    with pytest.raises(TypeError):
        rig.known["x"] = 1.0  # read-only mapping


def test_round_trip_exact(tmp_path):
    p = tmp_path / "r.rig.toml"
    p.write_text(TOML)
    rig = read_rig(p)
    q = tmp_path / "w.rig.toml"
    write_rig(rig, q)
    assert read_rig(q) == rig
    assert rig_from_dict(rig_to_dict(rig)) == rig


def test_bore_and_rod():
    rig = rig_from_dict({"rig": {"dof": 1}, "cylinder": {"bore_m": 0.2, "rod_m": 0.1}})
    assert math.isclose(rig.cylinder.piston_area_m2, math.pi / 4 * (0.04 - 0.01), rel_tol=1e-15)
    assert rig.cylinder is rig.cylinder_left


@pytest.mark.parametrize("d, match", [
    ({"rig": {"dof": 3}}, r"dof = 3 must be 1 or 2"),
    ({"cylinder": {"piston_area_m2": -0.01}}, r"\[cylinder\] piston_area_m2 = -0.01 must be a positive"),
    ({"cylinder": {"right": {"chamber_volume_m3": 0.0}}}, r"\[cylinder.right\] chamber_volume_m3 = 0.0"),
    ({"cylinder": {"bore_m": 0.1, "rod_m": 0.2}}, r"rod_m = 0.2 must be smaller than bore_m"),
    ({"cylinder": {"piston_area": 0.01}}, r"unknown key 'piston_area'"),
    ({"geometry": {"l_h_left_m": "far"}}, r"\[geometry\] l_h_left_m = 'far'"),
    ({"known": {"mass_kg": "heavy"}}, r"\[known\] mass_kg = 'heavy' must be a finite number"),
    ({"channels": {"A": "z_left", "B": "z_left"}}, r"several columns map to z_left"),
])
def test_bad_values_name_file_and_key(d, match):
    with pytest.raises(RigFileError, match=r"^my\.rig\.toml: .*" + match):
        rig_from_dict(d, "my.rig.toml")


def test_bad_toml(tmp_path):
    p = tmp_path / "bad.rig.toml"
    p.write_text("[rig\nname = 'x'\n")
    with pytest.raises(RigFileError, match=r"bad\.rig\.toml: not valid TOML"):
        read_rig(p)


def test_dataclass_validates_directly():
    with pytest.raises(RigFileError, match="piston_area_m2"):
        CylinderSpec(piston_area_m2=float("nan"))
    with pytest.raises(RigFileError, match="dof"):
        RigDescription(dof=0)


# -- single-rod (differential) cylinders: per-chamber areas and volumes ---------------------
def test_single_rod_from_bore_and_rod_per_side():
    rig = rig_from_dict({"rig": {"dof": 2}, "cylinder": {
        "bore_m": 0.2, "rod_a_m": 0.14, "chamber_volume_a_m3": 1.0e-3, "chamber_volume_b_m3": 2.0e-3,
        "right": {"piston_area_a_m2": 0.015, "piston_area_b_m2": 0.03}}})
    left, right = rig.cylinder_left, rig.cylinder_right
    assert math.isclose(left.piston_area_a_m2, math.pi / 4 * (0.04 - 0.0196), rel_tol=1e-15)
    assert math.isclose(left.piston_area_b_m2, math.pi / 4 * 0.04, rel_tol=1e-15)
    assert left.piston_area_m2 is None and left.chamber_volume_m3 is None and left.single_rod
    assert (left.chamber_volume_a_m3, left.chamber_volume_b_m3) == (1.0e-3, 2.0e-3)
    assert (right.piston_area_a_m2, right.piston_area_b_m2) == (0.015, 0.03)
    assert right.chamber_volume_b_m3 == 2.0e-3  # the shared table's, not overridden
    assert rig_from_dict(rig_to_dict(rig)) == rig
    assert rig_to_dict(rig)["cylinder"]["right"]["piston_area_b_m2"] == 0.03


def test_one_area_is_both_chambers():
    one = CylinderSpec(piston_area_m2=0.016, chamber_volume_m3=1e-3)
    assert (one.piston_area_a_m2, one.piston_area_b_m2, one.chamber_volume_a_m3, one.chamber_volume_b_m3) == \
        (0.016, 0.016, 1e-3, 1e-3)
    assert one == CylinderSpec(piston_area_a_m2=0.016, piston_area_b_m2=0.016, chamber_volume_m3=1e-3)
    assert not one.single_rod
    # an area written to three digits beside the bore and rod it comes from is no contradiction
    rig = rig_from_dict({"rig": {"dof": 1}, "cylinder": {"bore_m": 0.18, "rod_m": 0.11, "piston_area_m2": 0.0159}})
    assert rig.cylinder.piston_area_m2 == 0.0159


@pytest.mark.parametrize("cyl, match", [
    ({"bore_m": 0.2, "rod_a_m": 0.14, "piston_area_a_m2": 0.02, "piston_area_b_m2": 0.0314},
     r"\[cylinder\] piston_area_a_m2 = 0.02 contradicts bore_m and rod"),
    ({"bore_m": 0.2, "rod_a_m": 0.14, "piston_area_m2": 0.016},
     r"\[cylinder\] piston_area_m2 = 0.016 contradicts bore_m and rod: pi/4 \(bore\^2 - rod\^2\) = 0.0314159"),
    ({"piston_area_m2": 0.016, "piston_area_a_m2": 0.016}, r"give either piston_area_m2 .* not both"),
    ({"piston_area_a_m2": 0.016}, r"piston_area_a_m2 given without piston_area_b_m2"),
    ({"chamber_volume_b_m3": 1e-3}, r"chamber_volume_b_m3 given without chamber_volume_a_m3"),
    ({"bore_m": 0.2, "rod_m": 0.1, "rod_a_m": 0.1}, r"give either rod_m .* or rod_a_m / rod_b_m, not both"),
    ({"rod_a_m": 0.1}, r"rod_a_m given without bore_m"),
    ({"bore_m": 0.2, "rod_b_m": 0.25}, r"rod_b_m = 0.25 must be smaller than bore_m"),
    ({"left": {"piston_area_b_m2": -1.0}}, r"\[cylinder.left\] piston_area_b_m2 = -1.0 must be a positive"),
])
def test_contradictory_chamber_specs_one_line(cyl, match):
    with pytest.raises(RigFileError, match=r"^my\.rig\.toml: .*" + match) as e:
        rig_from_dict({"rig": {"dof": 2}, "cylinder": cyl}, "my.rig.toml")
    assert "\n" not in str(e.value)

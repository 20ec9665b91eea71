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

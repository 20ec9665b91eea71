"""Rig values at the edge of the float range (1e308, the denormal 5e-324) are one-line rig-file
errors naming the entry and its implausible magnitude, never an internal error deeper down."""

from __future__ import annotations

import pytest

from rigid.exceptions import RigFileError
from rigid.io import rig_from_toml

BASE = """[rig]
name = "edge"
dof = 2

[cylinder.left]
piston_area_m2 = {area}
chamber_volume_m3 = 0.0012

[cylinder.right]
piston_area_m2 = 0.016
chamber_volume_m3 = 0.00115

[geometry]
l_h_left_m = {lever}
l_h_right_m = 1.15

[known]
mass_kg = {mass}
stiffness_heave_N_per_m = {k}
"""

GOOD = dict(area="0.016", lever="1.25", mass="12000.0", k="2.0e7")


def _toml(**kw: str) -> str:
    return BASE.format(**{**GOOD, **kw})


def test_plausible_values_are_taken():
    rig = rig_from_toml(_toml(), "r.rig.toml")
    assert rig.known["mass_kg"] == 12000.0 and rig.l_h_left_m == 1.25
    rig_from_toml(_toml(k="0"), "r.rig.toml")  # a rig without springs


@pytest.mark.parametrize("entry, value", [(e, v) for e in ("area", "lever", "mass", "k")
                                          for v in ("1e308", "5e-324", "1.7976931348623157e308", "2.2e-308")])
def test_edge_of_the_float_range_is_a_rig_file_error(entry, value):
    names = {"area": "piston_area_m2", "lever": "l_h_left_m", "mass": "mass_kg", "k": "stiffness_heave_N_per_m"}
    with pytest.raises(RigFileError) as e:
        rig_from_toml(_toml(**{entry: value}), "r.rig.toml")
    text = str(e.value)
    assert "\n" not in text and "r.rig.toml" in text and names[entry] in text
    assert "implausible magnitude" in text


def test_edge_value_through_the_cli_is_one_line(plant_log, tmp_path):
    from tests.hostile.conftest import run_cli

    log = tmp_path / "e.csv"
    log.write_bytes(plant_log.read_bytes())
    rig = plant_log.with_name("sweep.rig.toml").read_text()
    assert "\nl_h_left_m = " in rig
    lines = [("l_h_left_m = 5e-324" if ln.startswith("l_h_left_m = ") else ln) for ln in rig.splitlines()]
    (tmp_path / "e.rig.toml").write_text("\n".join(lines) + "\n")
    r = run_cli("analyze", str(log), "--json", str(tmp_path / "r.json"), timeout=300)
    assert r.returncode == 1, r.stdout + r.stderr
    assert r.stderr.count("\n") == 1 and "implausible magnitude" in r.stderr and "internal error" not in r.stderr

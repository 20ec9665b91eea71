"""Strict rig files: unknown [known] names refused with the valid list, values range-checked,
deep nesting and huge integers in TOML and JSON are one-line errors (never an internal error)."""

from __future__ import annotations

import json

import pytest

from rigid.exceptions import RigFileError
from rigid.io.rig import read_rig, rig_from_toml
from rigid.report.errors import ReportError

RIG = """[rig]
name = "plant"
dof = 2

[cylinder]
piston_area_m2 = 0.016
chamber_volume_m3 = 1.15e-3

[geometry]
l_h_left_m = 1.25
l_h_right_m = 1.15
"""


def test_valid_known_names_are_the_names_the_identification_consumes():
    from rigid.identify.mechanics import COLUMN_OF
    from rigid.io.rig import valid_known_names

    for dof in (1, 2):
        assert set(valid_known_names(dof)) == set(COLUMN_OF[dof])
    assert set(valid_known_names()) == set(COLUMN_OF[1]) | set(COLUMN_OF[2])


@pytest.mark.parametrize("line", ["mass = 12000.0", "bulk_modulus_Pa = 1.4e9", "friction_coulomb_N = 100.0"])
def test_unknown_known_name_is_refused_with_the_valid_names(line):
    # friction_coulomb_N is a 1-DoF name: on a 2-DoF rig it would be ignored silently as well
    with pytest.raises(RigFileError) as e:
        rig_from_toml(RIG + "\n[known]\n" + line + "\n", "r.rig.toml")
    msg = str(e.value)
    assert msg.startswith("r.rig.toml") and repr(line.split(" ")[0]) in msg
    assert "mass_kg" in msg and "friction_coulomb_left_N" in msg  # the list of valid names
    assert "\n" not in msg


def test_valid_known_values_are_kept():
    rig = rig_from_toml(RIG + "\n[known]\nmass_kg = 12000\nstiffness_coupling_N_per_rad = -5e4\n", "r")
    assert rig.known == {"mass_kg": 12000.0, "stiffness_coupling_N_per_rad": -5e4}


@pytest.mark.parametrize("line", ["mass_kg = -1.0", "mass_kg = 0", "damping_heave_Ns_per_m = -3.0",
                                  "friction_coulomb_left_N = -1e3", "mass_kg = nan", "mass_kg = inf"])
def test_known_values_are_range_checked(line):
    with pytest.raises(RigFileError, match=line.split(" ")[0]):
        rig_from_toml(RIG + "\n[known]\n" + line + "\n", "r")


def test_new_tables_are_accepted():
    text = RIG + '\n[units]\nz_left = "mm"\n\n[thresholds]\nimbalance = 0.1\n\n[limits]\nmass_kg = [11000.0, 13000.0]\n'
    rig = rig_from_toml(text, "r")
    assert set(rig.extra) >= {"units", "thresholds", "limits"}


HOSTILE_TOML = {
    "deeply nested array": "[rig]\nname = 'x'\n[known]\nmass_kg = " + "[" * 50_000 + "]" * 50_000 + "\n",
    "deeply nested inline table": "[rig]\nx = " + "{a = " * 5_000 + "1" + "}" * 5_000 + "\n",
    "integer of 5000 digits": "[known]\nmass_kg = 1" + "0" * 5_000 + "\n",
    "integer too large for a float": RIG + "[known]\nmass_kg = 1" + "0" * 400 + "\n",
    "huge geometry integer": RIG.replace("1.25", "1" + "0" * 400),
}


@pytest.mark.parametrize("case", sorted(HOSTILE_TOML))
def test_hostile_toml_is_a_rig_file_error(case, tmp_path):
    p = tmp_path / "r.rig.toml"
    p.write_text(HOSTILE_TOML[case])
    with pytest.raises(RigFileError) as e:
        read_rig(p)
    msg = str(e.value)
    assert str(p) in msg and "\n" not in msg and len(msg) < 400


@pytest.mark.parametrize("case", sorted(HOSTILE_TOML)[:3])
def test_hostile_toml_parameter_file_is_a_rig_file_error(case, tmp_path):
    from rigid.model.paramfile import read_params

    p = tmp_path / "m.toml"
    p.write_text(HOSTILE_TOML[case])
    with pytest.raises(RigFileError):
        read_params(p)


HOSTILE_JSON = {
    "deep arrays": "[" * 100_000 + "]" * 100_000,
    "deep objects": '{"a":' * 20_000 + "1" + "}" * 20_000,
    "integer of 5000 digits": '{"schema": "rigid.report/1", "n": 1' + "0" * 5_000 + "}",
}


@pytest.mark.parametrize("case", sorted(HOSTILE_JSON))
def test_hostile_json_baseline_is_a_report_error(case, tmp_path):
    from rigid.report.health import load_report

    p = tmp_path / "old.json"
    p.write_text(HOSTILE_JSON[case])
    with pytest.raises(ReportError) as e:
        load_report(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


def test_hostile_json_for_modes_from_report_is_one_line(tmp_path, capsys):
    from rigid.cli import main

    p = tmp_path / "old.json"
    p.write_text(HOSTILE_JSON["deep arrays"])
    assert main(["modes", "--from-report", str(p)]) == 1
    err = capsys.readouterr().err
    assert "internal error" not in err and err.count("\n") == 1


def test_known_typo_through_the_command_line_is_exit_1(plant_log, capsys):
    from rigid.cli import main

    rig = plant_log.with_name("sweep.rig.toml")
    rig.write_text(rig.read_text() + "\n[known]\nmass = 12000.0\n")
    assert main(["analyze", str(plant_log), "--json", str(plant_log.with_name("r.json"))]) == 1
    err = capsys.readouterr().err
    assert "'mass'" in err and "mass_kg" in err and err.count("\n") == 1
    assert not plant_log.with_name("r.json").exists()


def test_json_report_roundtrip_is_not_affected(tmp_path):
    # a sane JSON that is not a report still gets the ordinary message
    from rigid.report.health import load_report

    p = tmp_path / "x.json"
    p.write_text(json.dumps([1, 2, 3]))
    with pytest.raises(ReportError, match="not a rigid report"):
        load_report(p)

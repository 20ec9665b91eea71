"""Single-rod (differential) cylinders, through ``rigid analyze`` on the independent simulator's logs.

Bore 200 mm, rod 140 mm in chamber A (A_a = 0.0160 m^2, A_b = 0.0314 m^2), chamber B larger too.
With the rig file the simulator writes (per-chamber areas and volumes) the mass, the Coulomb
friction and the bulk modulus are within 3 standard errors of the truth; with the one area a
symmetric cylinder would have, the log is a data problem naming the cylinders (exit 1), not a
confident mass 37 % low with the verdict "Healthy".
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from independent.sim import PLANT, chambers, write_log

ROOT = Path(__file__).resolve().parents[2]
AREA_A, AREA_B = math.pi / 4 * (0.2**2 - 0.14**2), math.pi / 4 * 0.2**2
SINGLE_ROD = {"piston_area_left_a_m2": AREA_A, "piston_area_left_b_m2": AREA_B,
              "piston_area_right_a_m2": AREA_A, "piston_area_right_b_m2": AREA_B,
              "chamber_volume_left_a_m3": 1.2e-3, "chamber_volume_left_b_m3": 2.0e-3,
              "chamber_volume_right_a_m3": 1.15e-3, "chamber_volume_right_b_m3": 1.9e-3}


def _analyze(log: Path, rig: Path, out: Path) -> tuple[subprocess.CompletedProcess, dict[str, Any]]:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-m", "rigid.cli", "analyze", str(log), "--rig", str(rig), "--json", str(out),
                        "--html", str(out.with_suffix(".html"))], capture_output=True, text=True, timeout=1800,
                       env=env, cwd=out.parent)
    return r, json.loads(out.read_text())


@pytest.fixture(scope="module")
def single_rod(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    d = tmp_path_factory.mktemp("singlerod")
    log = d / "sr.csv"
    truth = write_log(log, "plant", "linear_chirp", duration_s=30, fs_hz=500,
                      excitation_params={"f0_hz": 1.0, "f1_hz": 7.0, "stroke_m": 0.006}, **SINGLE_ROD)
    from rigid.io import rig_from_dict, write_rig

    write_rig(rig_from_dict(truth["rig"]), d / "right.rig.toml")
    one = {**truth["rig"], "cylinder": {s: {"piston_area_m2": AREA_A,
                                            "chamber_volume_m3": truth["rig"]["cylinder"][s]["chamber_volume_a_m3"]}
                                        for s in ("left", "right")}}
    write_rig(rig_from_dict(one), d / "one.rig.toml")
    return {"dir": d, "log": log, "truth": truth}


def test_simulator_writes_per_chamber_areas(single_rod: dict[str, Any]) -> None:
    cyl = single_rod["truth"]["rig"]["cylinder"]["left"]
    assert (cyl["piston_area_a_m2"], cyl["piston_area_b_m2"]) == (AREA_A, AREA_B)
    assert (cyl["chamber_volume_a_m3"], cyl["chamber_volume_b_m3"]) == (1.2e-3, 2.0e-3)
    # the hydraulic stiffness is both chambers' columns in parallel, each with its own area and volume
    kh = single_rod["truth"]["parameters"]["hydraulic_stiffness_left_N_per_m"]
    assert kh == pytest.approx(PLANT["bulk_modulus_Pa"] * (AREA_A**2 / 1.2e-3 + AREA_B**2 / 2.0e-3), rel=1e-12)
    assert chambers(PLANT, "left") == (PLANT["piston_area_left_m2"],) * 2 + (PLANT["chamber_volume_left_m3"],) * 2


def test_right_rig_file_gives_the_truth(single_rod: dict[str, Any]) -> None:
    d = single_rod["dir"]
    r, rep = _analyze(single_rod["log"], d / "right.rig.toml", d / "right.json")
    assert r.returncode == 0, r.stderr
    assert rep["status"] == "ok" and not rep["data_problems"]
    truth = single_rod["truth"]["parameters"]
    for name in ("mass_kg", "friction_coulomb_left_N", "friction_coulomb_right_N", "bulk_modulus_Pa",
                 "hydraulic_stiffness_left_N_per_m", "hydraulic_stiffness_right_N_per_m"):
        p = rep["parameters"][name]
        assert p["value"] is not None, (name, p.get("reason"))
        assert abs(p["value"] - truth[name]) <= 3 * p["std"], (name, p["value"], p["std"], truth[name])
    assert rep["parameters"]["bulk_modulus_Pa"].get("reason") is None


def test_one_area_rig_file_is_a_data_problem_naming_the_cylinders(single_rod: dict[str, Any]) -> None:
    d = single_rod["dir"]
    r, rep = _analyze(single_rod["log"], d / "one.rig.toml", d / "one.json")
    assert r.returncode == 1, r.stderr  # a data problem (docs/cli.md)
    assert rep["status"] == "data_problem"
    assert "Healthy" not in r.stdout
    msgs = [p["message"] for p in rep["data_problems"]]
    for side in ("left", "right"):
        assert any(f"piston areas of the {side} cylinder contradict the logged pressures" in m for m in msgs), msgs
    assert rep["parameters"]["mass_kg"]["value"] is None
    assert r.stdout.startswith("Data problem: ") or "Data problem: " in r.stderr + r.stdout


def test_calibrated_model_reproduces_the_integrated_mode(single_rod: dict[str, Any]) -> None:
    """rigid's model holds symmetric cylinders: the single-rod ones become the symmetric cylinder of
    the same mean area and oil-column stiffness, which keeps the modes (said in the assumptions)."""
    from rigid.calibrate import calibrate
    from rigid.model import integrated_modes

    cal = calibrate([str(single_rod["log"])], rig=str(single_rod["dir"] / "right.rig.toml"))
    assert any(a.startswith("single-rod cylinders (left, right) modelled as the symmetric cylinder")
               for a in cal.provenance["assumptions"])
    heave = next(m for m in integrated_modes(cal.model) if m.dof == "heave")
    ident = next(m for m in cal.identification.modes.integrated if m.dof == "heave")
    truth = single_rod["truth"]["modes"]["integrated"]["heave"]
    assert abs(heave.freq_hz - ident.freq_hz) <= 3 * ident.freq_std_hz
    assert abs(ident.freq_hz - truth) <= 3 * ident.freq_std_hz
    kh = cal.model.cylinder_left.hydraulic_stiffness_N_per_m
    assert kh == pytest.approx(single_rod["truth"]["parameters"]["hydraulic_stiffness_left_N_per_m"], rel=1e-3)

"""Single-rod (differential) cylinders, through ``rigid analyze`` on the independent simulator's logs.

Bore 200 mm, rod 140 mm in chamber A (A_a = 0.0160 m^2, A_b = 0.0314 m^2), chamber B larger too.
With the rig file the simulator writes (per-chamber areas and volumes) the mass, the Coulomb
friction and the bulk modulus are within 3 standard errors of the truth (also on a log of rigid's
own simulator with those cylinders); with the one area a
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

import numpy as np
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


def test_calibrated_model_keeps_the_chambers(single_rod: dict[str, Any]) -> None:
    """rigid's model holds single-rod cylinders: calibration keeps each chamber's area and volume
    (no symmetric stand-in, no assumption about it), and the model's integrated mode is the
    identified one and the truth."""
    from rigid.calibrate import calibrate
    from rigid.model import integrated_modes

    cal = calibrate([str(single_rod["log"])], rig=str(single_rod["dir"] / "right.rig.toml"))
    assert not any("single-rod" in a for a in cal.provenance["assumptions"])
    rig = single_rod["truth"]["rig"]["cylinder"]
    for side, cyl in (("left", cal.model.cylinder_left), ("right", cal.model.cylinder_right)):
        assert cyl.single_rod
        assert (cyl.piston_area_m2, *cyl.chamber_b) == pytest.approx(
            (AREA_A, AREA_B, rig[side]["chamber_volume_b_m3"]), rel=1e-12)
        assert cyl.chamber_volume_m3 == pytest.approx(rig[side]["chamber_volume_a_m3"], rel=1e-12)
    heave = next(m for m in integrated_modes(cal.model) if m.dof == "heave")
    ident = next(m for m in cal.identification.modes.integrated if m.dof == "heave")
    truth = single_rod["truth"]["modes"]["integrated"]["heave"]
    assert abs(heave.freq_hz - ident.freq_hz) <= 3 * ident.freq_std_hz
    assert abs(ident.freq_hz - truth) <= 3 * ident.freq_std_hz
    kh = cal.model.cylinder_left.hydraulic_stiffness_N_per_m
    assert kh == pytest.approx(single_rod["truth"]["parameters"]["hydraulic_stiffness_left_N_per_m"], rel=1e-3)


# -- rigid's own simulator with single-rod cylinders --------------------------------------------


def _rigid_single_rod_plant() -> Any:
    """The bundled plant preset with the single-rod cylinders of the independent simulator's test."""
    import dataclasses

    from rigid.model import get_preset

    osc = get_preset("plant")
    cyl = {side: dataclasses.replace(getattr(osc, f"cylinder_{side}"), piston_area_m2=AREA_A, piston_area_b_m2=AREA_B,
                                     chamber_volume_m3=SINGLE_ROD[f"chamber_volume_{side}_a_m3"],
                                     chamber_volume_b_m3=SINGLE_ROD[f"chamber_volume_{side}_b_m3"])
           for side in ("left", "right")}
    return dataclasses.replace(osc, cylinder_left=cyl["left"], cylinder_right=cyl["right"])


def test_rigid_model_integrated_mode_is_the_independent_truth() -> None:
    """The independent simulator's single-rod plant, written as rigid's model: the linearised
    model's (damped) heave and pitch integrated modes are the independent simulator's undamped
    ones within their damping shift."""
    import dataclasses

    from independent.sim import plant_truth
    from rigid.model import Cylinder, Oscillator2DoF, SpringPack, integrated_modes

    r = {**PLANT, **SINGLE_ROD}
    truth = plant_truth(r)["modes"]["integrated"]

    def cyl(side: str) -> Cylinder:
        aa, ab, va, vb = chambers(r, side)
        return Cylinder(piston_area_m2=aa, piston_area_b_m2=ab, chamber_volume_m3=va, chamber_volume_b_m3=vb,
                        bulk_modulus_Pa=r["bulk_modulus_Pa"])

    def spring(side: str) -> SpringPack:
        return SpringPack(stiffness_N_per_m=r[f"spring_{side}_N_per_m"], arm_m=r[f"spring_arm_{side}_m"])

    osc = Oscillator2DoF(mass_kg=r["mass_kg"], inertia_kgm2=r["inertia_kgm2"], cylinder_left=cyl("left"),
                         cylinder_right=cyl("right"), arm_left_m=r["arm_left_m"], arm_right_m=r["arm_right_m"],
                         spring_left=spring("left"), spring_right=spring("right"))
    got = {m.dof: m.freq_hz for m in integrated_modes(osc)}
    for dof in ("heave", "pitch"):
        assert got[dof] == pytest.approx(truth[dof], rel=1e-9), dof
    # the simulator's own linearisation (the state matrix, per-chamber continuity) has the same poles
    from rigid.model.modes import linearize

    A = linearize(dataclasses.replace(osc, name="x"), as_arrays=True)[0]
    f = sorted(lam.imag / (2 * math.pi) for lam in np.linalg.eigvals(A) if lam.imag > 2 * math.pi)
    assert f == pytest.approx(sorted(truth[d] for d in ("heave", "pitch")), rel=1e-9)


def test_rigid_simulator_single_rod_runs_on_the_generic_kernel() -> None:
    """A single-rod model runs on the generic jet code (the generated loops hold symmetric
    cylinders only), RK4 agrees with its Taylor series, and the pistons carry at rest the
    static cylinder force A_B P_B - A_A P_A."""
    from rigid.model import FixedSine, simulate

    osc = _rigid_single_rod_plant()
    exc = FixedSine(freq_hz=4.0, stroke_m=0.003, duration_s=0.5)
    res = simulate(osc, exc)
    fast, gen = res.truth_table, simulate(osc, exc, kernel="generic").truth_table
    assert res.settings["kernel"] == "generic"
    for c in ("z_left", "p_left_a", "p_left_b", "p_right_b", "q_right_a"):
        assert np.array_equal(fast[c].to_numpy(), gen[c].to_numpy()), c
    rk4 = simulate(osc, exc, method="rk4").truth_table
    assert float(np.max(np.abs(rk4["z_left"] - gen["z_left"]))) <= 1e-6 * 0.003
    # at t = 0 on the predictor's trajectory (z = 0, a stroke too small for friction and damping to
    # count): the chambers hold the static force, and
    # a symmetric force formula A_A (P_B - P_A) would miss it by (A_B - A_A) P_B
    fl, fr = osc.static_forces_N
    row = simulate(osc, FixedSine(freq_hz=4.0, stroke_m=1e-7, duration_s=0.01)).truth_table.iloc[0]
    pa, pb = row["p_left_a"], row["p_left_b"]
    assert AREA_B * pb - AREA_A * pa == pytest.approx(fl, rel=1e-4)
    assert AREA_B * row["p_right_b"] - AREA_A * row["p_right_a"] == pytest.approx(fr, rel=1e-4)
    assert abs(AREA_A * (pb - pa) - fl) > 0.2 * fl


def test_rigid_simulator_single_rod_round_trip(tmp_path: Path) -> None:
    """``rigid simulate`` of a single-rod model writes a per-chamber rig file; ``rigid analyze``
    with it gives mass, Coulomb friction, bulk modulus and k_h within 3 std, no data problem
    (the area check finds no contradiction)."""
    from rigid.model.paramfile import write_params

    osc = _rigid_single_rod_plant()
    write_params(osc, tmp_path / "sr.toml")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    sim = subprocess.run([sys.executable, "-m", "rigid.cli", "simulate", "--params", str(tmp_path / "sr.toml"),
                          "--duration", "30", "--rate", "500", "--stroke", "6mm", "--noise", "-o",
                          str(tmp_path / "rt.csv")], capture_output=True, text=True, timeout=900, env=env)
    assert sim.returncode == 0, sim.stderr
    import tomllib

    rig = tomllib.loads((tmp_path / "rt.rig.toml").read_text())["cylinder"]
    assert rig["left"]["piston_area_b_m2"] == AREA_B and rig["left"]["piston_area_a_m2"] == AREA_A
    r, rep = _analyze(tmp_path / "rt.csv", tmp_path / "rt.rig.toml", tmp_path / "rt.json")
    assert r.returncode == 0, r.stderr
    assert rep["status"] == "ok" and not rep["data_problems"]
    cl, cr = osc.cylinder_left, osc.cylinder_right
    truth = {"mass_kg": osc.mass_kg, "friction_coulomb_left_N": osc.friction_left.coulomb_N,
             "friction_coulomb_right_N": osc.friction_right.coulomb_N, "bulk_modulus_Pa": cl.bulk_modulus_Pa,
             "hydraulic_stiffness_left_N_per_m": cl.hydraulic_stiffness_N_per_m,
             "hydraulic_stiffness_right_N_per_m": cr.hydraulic_stiffness_N_per_m}
    for name, value in truth.items():
        p = rep["parameters"][name]
        assert p["value"] is not None, (name, p.get("reason"))
        assert abs(p["value"] - value) <= 3 * p["std"], (name, p["value"], p["std"], value)

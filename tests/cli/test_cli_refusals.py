"""Refusals need strong evidence (through the command line, on logs the independent simulator
makes): a declared unit is trusted, the plausible stroke depends on the rig, a sample rate is
refused only when it cannot resolve the excitation, one implausible value is that value's
problem (null with the reason, the others kept), and ``[known]`` takes 0 for a rig without
springs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from independent.sim import simulate_log

RUN = [sys.executable, "-m", "rigid.cli"]
pytestmark = pytest.mark.xdist_group("cli_refusals")


def _analyze(path: Path, *extra: str) -> tuple[subprocess.CompletedProcess, dict]:
    out = path.with_suffix(".json")
    r = subprocess.run([*RUN, "analyze", str(path), "--json", str(out), *extra], capture_output=True, text=True,
                       timeout=900)
    assert "Traceback" not in r.stderr, r.stderr
    return r, json.loads(out.read_text())


def _drive(tmp: Path, name: str, *, units: dict | None, rig_units: dict | None = None) -> Path:
    """A real-style positioning drive: 95 kg on a weak spring, ±0.12 m stroke pulses, a load cell."""
    from rigid.io import rig_from_dict, save_sweep, write_rig

    log, _ = simulate_log("1dof", "pulses", fs_hz=1000.0, duration_s=20.0, seed=3, mass_kg=95.0,
                          stiffness_N_per_m=2.0e3, force_max_N=2.0e5, viscous_Ns_per_m=200.0, coulomb_N=20.0,
                          excitation_params={"stroke_m": 0.12})
    path = tmp / f"{name}.csv"
    save_sweep(log, path, units=units)
    rig = {"rig": {"name": "drive", "dof": 1}}
    if rig_units:
        rig["units"] = rig_units
    write_rig(rig_from_dict(rig), tmp / f"{name}.rig.toml")
    return path


def test_a_declared_metre_stroke_of_a_drive_is_trusted(tmp_path):
    for name, units, rig_units in (("header", {"z": "m"}, None), ("rigfile", None, {"z": "m"})):
        path = _drive(tmp_path, name, units=units, rig_units=rig_units)
        r, rep = _analyze(path)
        assert rep["status"] != "data_problem", rep.get("data_problems")
        assert "implausible" not in r.stdout and r.returncode == 0, r.stdout + r.stderr
        assert rep["parameters"]["mass_kg"]["value"] is not None


def test_an_undeclared_metre_stroke_of_a_mold_oscillator_is_still_a_units_problem(tmp_path):
    from rigid.io import save_sweep

    log, _ = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=15.0, seed=4)
    data = log.data.copy()
    for c in ("z_left", "z_right", "z_ref_left", "z_ref_right", "z_ref"):
        if c in data:
            data[c] = data[c] * 1000.0  # millimetres written without a unit: read as metres
    path = tmp_path / "mm_as_m.csv"
    save_sweep(type(log)(data=data, rig=log.rig, source=log.source), path)
    r, rep = _analyze(path)
    assert rep["status"] == "data_problem" and r.returncode == 1
    assert any("millimetres read as metres" in p["message"] for p in rep["data_problems"])


def test_a_610_hz_log_of_a_70_hz_resonator_is_not_refused_for_its_rate(tmp_path):
    from rigid.io import rig_from_dict, save_sweep, write_rig

    k = (2 * 3.141592653589793 * 70.0) ** 2 * 25.0
    log, _ = simulate_log("1dof", "multisine", fs_hz=610.0, duration_s=30.0, seed=5, stiffness_N_per_m=k,
                          force_max_N=1.0e6, loop_crossover_hz=40.0,
                          excitation_params={"f0_hz": 5.0, "f1_hz": 200.0, "stroke_m": 0.0005})
    path = tmp_path / "resonator.csv"
    save_sweep(log, path, units={"z": "m", "force": "N"})
    write_rig(rig_from_dict({"rig": {"name": "resonator", "dof": 1}}), tmp_path / "resonator.rig.toml")
    r, rep = _analyze(path)
    assert not any(p["kind"] == "sampling" and p["channel"] == "t" and "too low a sample rate" in p["message"]
                   for p in rep.get("data_problems", [])), rep.get("data_problems")


def test_a_rate_that_cannot_resolve_the_sweep_is_still_refused(tmp_path):
    from rigid.io import save_sweep

    log, _ = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=30.0, seed=6)
    data = log.data.iloc[::50].reset_index(drop=True)  # 10 Hz: the 7 Hz top is beyond its Nyquist frequency
    path = tmp_path / "slow.csv"
    save_sweep(type(log)(data=data, rig=log.rig, source=log.source), path)
    r, rep = _analyze(path)
    assert r.returncode == 1 and any("too low a sample rate" in p["message"] for p in rep["data_problems"])


def test_known_stiffness_zero_is_accepted_for_a_rig_without_springs(tmp_path):
    path = _drive(tmp_path, "nospring", units={"z": "m"})
    rig = path.with_suffix("").with_suffix(".rig.toml")
    rig.write_text(rig.read_text() + "\n[known]\nstiffness_heave_N_per_m = 0\n", encoding="utf-8")
    r, rep = _analyze(path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert rep["parameters"]["stiffness_heave_N_per_m"]["value"] == 0.0


def test_one_implausible_value_is_withheld_alone():
    from rigid.report.build import withhold_values
    from rigid.report.problems import log_wide, result_problems

    log, _ = simulate_log("plant", "linear_chirp", fs_hz=500.0, duration_s=5.0, seed=7)
    params = {"mass_kg": {"value": 12000.0, "std": 5.0, "unit": "kg"},
              "stiffness_heave_N_per_m": {"value": -4.0e6, "std": 2.0e5, "unit": "N/m"},
              "bulk_modulus_Pa": {"value": 1.2e9, "std": 1e7, "unit": "Pa"},
              "hydraulic_stiffness_left_N_per_m": {"value": 3e8, "std": 1e6, "unit": "N/m"},
              "leakage_internal_left_m5_per_Ns": {"value": 3e-12, "std": 1e-13, "unit": "m^5/(N s)"}}
    modes = {"mechanical": [{"dof": "heave", "freq_hz": 2.5, "freq_std_hz": 0.1, "damping_ratio": 0.1}],
             "integrated": [{"dof": "heave", "freq_hz": 60.0, "freq_std_hz": 1.0, "damping_ratio": 0.1}]}
    problems = result_problems([log], params, modes)
    assert problems and not any(log_wide(p) for p in problems)
    report = {"parameters": {k: dict(v) for k, v in params.items()},
              "modes": {k: [dict(m) for m in v] for k, v in modes.items()},
              "operating_window_hz": [1.0, 2.0], "operating_window_reason": None, "warnings": []}
    withhold_values(report, problems)
    p = report["parameters"]
    assert p["stiffness_heave_N_per_m"]["value"] is None and "negative beyond" in p["stiffness_heave_N_per_m"]["reason"]
    assert report["modes"]["mechanical"][0]["freq_hz"] is None and report["operating_window_hz"] is None
    for kept in ("mass_kg", "bulk_modulus_Pa", "hydraulic_stiffness_left_N_per_m", "leakage_internal_left_m5_per_Ns"):
        assert p[kept]["value"] is not None, kept
    assert report["modes"]["integrated"][0]["freq_hz"] == 60.0 and report["warnings"]

"""Acceptance on logs rigid did not make: ``rigid analyze`` (the CLI, a subprocess) on the
independent simulator's logs, against its truth.

Plant logs are short (30-40 s at 500 Hz) to keep the suite fast; each log is simulated once per
module.  A test that needs the identification to handle these logs better than it does is to be
a strict xfail naming what is still short (none is, today).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from independent.sim import write_log

ROOT = Path(__file__).resolve().parents[2]
#: acceptance tolerances (relative) of reported values with a truth
TOL = {"mass_kg": 0.02, "inertia_kgm2": 0.02, "friction_coulomb_left_N": 0.10, "friction_coulomb_right_N": 0.10,
       "friction_coulomb_N": 0.10, "bulk_modulus_Pa": 0.05, "hydraulic_stiffness_left_N_per_m": 0.05,
       "hydraulic_stiffness_right_N_per_m": 0.05, "stiffness_heave_N_per_m": 0.05, "stiffness_pitch_Nm_per_rad": 0.05,
       "damping_heave_Ns_per_m": 0.25, "leakage_internal_left_m5_per_Ns": 0.20,
       "leakage_internal_right_m5_per_Ns": 0.20, "mechanical": 0.01, "integrated": 0.02}
HYDRAULIC = ("bulk_modulus", "hydraulic_stiffness", "leakage")
SWEEP = {"f0_hz": 1.0, "f1_hz": 7.0, "stroke_m": 0.006}


_REPORTS: dict[tuple[str, ...], tuple[subprocess.CompletedProcess, dict[str, Any] | None]] = {}


def analyze(tmp: Path, *logs: Path, check: bool = True) -> tuple[subprocess.CompletedProcess, dict[str, Any] | None]:
    """``python -m rigid.cli analyze LOGS --json`` (run once per set of logs; the report is read back)."""
    key = tuple(map(str, logs))
    if key not in _REPORTS:
        _REPORTS[key] = _run_cli(tmp, *logs)
    r, rep = _REPORTS[key]
    if check:
        assert r.returncode == 0, r.stderr[-2000:]
    return r, rep


def _run_cli(tmp: Path, *logs: Path) -> tuple[subprocess.CompletedProcess, dict[str, Any] | None]:
    out = tmp / f"report-{'-'.join(p.stem for p in logs)}.json"
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    r = subprocess.run([sys.executable, "-m", "rigid.cli", "analyze", *map(str, logs), "--json", str(out)],
                       capture_output=True, text=True, cwd=tmp, env=env, timeout=600)
    rep = json.loads(out.read_text()) if r.returncode == 0 and out.exists() else None
    return r, rep


def misses(rep: dict[str, Any], truth: dict[str, Any]) -> list[str]:
    """Reported values beyond their tolerance *and* 3 std of the truth."""
    bad = []
    for name, p in rep["parameters"].items():
        t = truth["parameters"].get(name)
        if p.get("value") is None or t in (None, 0) or name not in TOL:
            continue
        err = p["value"] - t
        std = p.get("std") or 0.0
        if abs(err) > TOL[name] * abs(t) and abs(err) > 3 * std:
            bad.append(f"{name}: {p['value']:.5g} ± {std:.2g} against {t:.5g} ({100 * err / t:+.2f} %)")
    for fam in ("mechanical", "integrated"):
        for m in rep["modes"][fam]:
            t = truth["modes"][fam].get(m.get("dof"))
            if m.get("freq_hz") is None or t is None:
                continue
            err = m["freq_hz"] - t
            std = m.get("freq_std_hz") or 0.0
            if abs(err) > TOL[fam] * t and abs(err) > 3 * std:
                bad.append(f"{fam} {m['dof']}: {m['freq_hz']:.4f} ± {std:.2g} Hz against {t:.4f} Hz")
    return bad


def param(rep: dict[str, Any], name: str) -> dict[str, Any]:
    return rep["parameters"][name]


def mode(rep: dict[str, Any], family: str, dof: str) -> dict[str, Any]:
    return next(m for m in rep["modes"][family] if m.get("dof") == dof)


def rel(value: float, truth: float) -> float:
    return abs(value - truth) / abs(truth)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, dict[str, Any]]]:
    """Every log of this module, simulated once (lazily, by name)."""
    tmp = tmp_path_factory.mktemp("independent")
    specs: dict[str, dict[str, Any]] = {
        "stepped": dict(rig="plant", excitation="stepped", fs_hz=500.0, duration_s=32.5, flows=False,
                        excitation_params={**SWEEP, "step_hz": 0.5, "dwell_s": 2.5, "ramp_s": 0.5}),
        "chirp": dict(rig="plant", excitation="linear_chirp", fs_hz=500.0, duration_s=30.0, flows=False,
                      excitation_params=SWEEP),
        "heave": dict(rig="plant", excitation="linear_chirp", fs_hz=500.0, duration_s=30.0, flows=True,
                      excitation_params=SWEEP, seed=1),
        "pitch": dict(rig="plant", excitation="linear_chirp", fs_hz=500.0, duration_s=30.0, flows=True, mode="pitch",
                      excitation_params={**SWEEP, "stroke_m": 0.004}, seed=2),
        "fixed": dict(rig="plant", excitation="fixed", fs_hz=500.0, duration_s=40.0, flows=False,
                      excitation_params={"freq_hz": 3.2, "stroke_m": 0.005}),
        "pulses": dict(rig="1dof", excitation="pulses", fs_hz=1000.0, duration_s=20.0,
                       excitation_params={"stroke_m": 0.01, "hold_s": 0.5, "move_s": 0.1}),
        "multisine": dict(rig="1dof", excitation="multisine", fs_hz=1000.0, duration_s=20.0, closed_loop=0.0,
                          coulomb_N=0.0, stribeck_N=0.0, viscous_Ns_per_m=0.0, stiffness_cubic_N_per_m3=1.25e8,
                          force_amplitude_N=300.0, excitation_params={"f0_hz": 2.0, "f1_hz": 40.0, "period_s": 5.0}),
        "tests": dict(rig="plant", excitation=[("idle", 3.0, {}), ("linear_chirp", 24.0, SWEEP),
                                               ("fixed", 12.0, {"freq_hz": 3.2, "stroke_m": 0.005}), ("idle", 3.0, {})],
                      fs_hz=500.0, flows=False),
    }
    cache: dict[str, tuple[Path, dict[str, Any]]] = {}

    class Lazy(dict):
        def __missing__(self, key: str) -> tuple[Path, dict[str, Any]]:
            spec = dict(specs[key])
            path = tmp / f"{key}.csv"
            truth = write_log(path, spec.pop("rig"), spec.pop("excitation"), **spec)
            cache[key] = (path, truth)
            self[key] = cache[key]
            return cache[key]

    return Lazy()


# ------------------------------------------------------------------------ heave sweeps, no flows
@pytest.mark.parametrize("key", ["stepped", "chirp"])
def test_heave_sweep_without_flows(logs, tmp_path: Path, key: str) -> None:
    """Stepped-sine and chirp heave sweeps without flow channels: integrated mode <= 2 %, bulk
    modulus <= 5 %, and no reported value off by more than its tolerance and 3 std."""
    path, truth = logs[key]
    _, rep = analyze(tmp_path, path)
    f = mode(rep, "integrated", "heave")
    assert f["freq_hz"] is not None and rel(f["freq_hz"], truth["modes"]["integrated"]["heave"]) <= 0.02
    beta = param(rep, "bulk_modulus_Pa")
    assert beta["value"] is not None and rel(beta["value"], truth["parameters"]["bulk_modulus_Pa"]) <= 0.05
    assert not misses(rep, truth)


def test_heave_sweep_bands_and_window_caveat(logs, tmp_path: Path) -> None:
    """A heave sweep does not determine the pitch mode: the window stops at the measured mode's
    region and says the upper edge is not established."""
    path, truth = logs["chirp"]
    _, rep = analyze(tmp_path, path)
    assert rep["bands_reason"] is None and rep["tests"][0]["kind"] == "linear_chirp"
    caveat = rep["operating_window_caveat"]
    assert caveat and "upper edge not established" in caveat and "pitch sweep" in caveat
    lo, hi = rep["operating_window_hz"]
    f2 = truth["modes"]["mechanical"]["pitch"]
    f1 = truth["modes"]["mechanical"]["heave"]
    assert hi < f2 * 0.9 and lo <= f1 <= hi


def test_heave_and_pitch_pair_window_stops_below_the_2nd_mechanical_mode(logs, tmp_path: Path) -> None:
    (heave, truth), (pitch, _) = logs["heave"], logs["pitch"]
    _, rep = analyze(tmp_path, heave, pitch)
    f2 = mode(rep, "mechanical", "pitch")["freq_hz"]
    assert f2 is not None and rel(f2, truth["modes"]["mechanical"]["pitch"]) < 0.01
    lo, hi = rep["operating_window_hz"]
    assert hi <= 0.9 * f2 + 1e-6
    assert lo <= truth["modes"]["mechanical"]["heave"] <= hi
    assert rep["operating_window_caveat"] is None


def test_pitch_sweep_does_not_call_its_mode_the_1st_mechanical(logs, tmp_path: Path) -> None:
    path, truth = logs["pitch"]
    _, rep = analyze(tmp_path, path)
    f_pitch = truth["modes"]["mechanical"]["pitch"]
    texts = [b["note"] for b in rep["bands"]] + [rep["operating_window_reason"]]
    for text in texts:
        if "1st mechanical" in text or "safe region" in text:
            # whatever it calls the 1st mechanical mode / the safe region is not the pitch mode
            assert f"{f_pitch:.2f} Hz" not in text and "near 1st mechanical" not in text, text
    pm = [b for b in rep["bands"] if b["kind"] == "pressure_minimum"]
    assert pm and "pitch" in pm[0]["note"] and "not the heave safe region" in pm[0]["note"]
    if rep["operating_window_hz"] is not None:
        assert rep["operating_window_hz"][1] <= 0.9 * f_pitch * 1.01
        assert "lower edge not established" in (rep["operating_window_caveat"] or "")


# ------------------------------------------------------------------------ logs without a sweep
def test_fixed_frequency_production_log(logs, tmp_path: Path) -> None:
    """Exit 0; friction per side and the stroke gap are reported; no window from one frequency."""
    path, truth = logs["fixed"]
    _, rep = analyze(tmp_path, path)
    for side in ("left", "right"):
        p = param(rep, f"friction_coulomb_{side}_N")
        assert p["value"] is not None and rel(p["value"], truth["parameters"][f"friction_coulomb_{side}_N"]) <= 0.10
    gap = rep["band_summary"]["stroke_gap_pct"]
    assert gap["median"] is not None and gap["max"] is not None
    assert rep["operating_window_hz"] is None and "single excitation frequency" in rep["operating_window_reason"]
    assert rep["bands"] == [] and "single excitation frequency" in rep["bands_reason"]


def test_fixed_frequency_stiffness_and_mass_within_tolerance_or_null(logs, tmp_path: Path) -> None:
    path, truth = logs["fixed"]
    _, rep = analyze(tmp_path, path)
    for name in ("mass_kg", "stiffness_heave_N_per_m"):
        p = param(rep, name)
        if p["value"] is None:
            assert p.get("reason")
        else:
            err = p["value"] - truth["parameters"][name]
            assert abs(err) <= TOL[name] * truth["parameters"][name] or abs(err) <= 3 * (p.get("std") or 0.0)


def test_pulse_log_diagnosis_has_no_bands_with_the_reason(logs) -> None:
    """The diagnose side alone: a pulse log is not a sweep (no abort, no band, no window)."""
    from rigid.diagnose import diagnose
    from rigid.io import load_sweep

    path, _ = logs["pulses"]
    d = diagnose(load_sweep(path)).to_json()
    assert d["bands"] == [] and "not a sweep" in d["bands_reason"] and d["operating_window_hz"] is None
    assert [t["kind"] for t in d["tests"]] == ["pulses"]


def test_one_dof_load_cell_pulse_log(logs, tmp_path: Path) -> None:
    path, truth = logs["pulses"]
    r, rep = analyze(tmp_path, path, check=False)
    assert r.returncode == 0, r.stderr
    tp = truth["parameters"]
    assert rel(param(rep, "mass_kg")["value"], tp["mass_kg"]) <= 0.03
    assert rel(param(rep, "damping_heave_Ns_per_m")["value"], tp["damping_heave_Ns_per_m"]) <= 0.05
    assert rel(param(rep, "friction_coulomb_N")["value"], tp["friction_coulomb_N"]) <= 0.10
    for name, p in rep["parameters"].items():
        if name.startswith(HYDRAULIC):
            assert p["value"] is None and p.get("reason"), name
    assert all(m.get("freq_hz") is None for m in rep["modes"]["integrated"])
    assert rep["bands"] == [] and rep["bands_reason"]


def test_multisine_diagnosis_has_no_band_flags(logs) -> None:
    from rigid.diagnose import diagnose
    from rigid.io import load_sweep

    path, _ = logs["multisine"]
    d = diagnose(load_sweep(path)).to_json()
    assert d["bands"] == [] and "broadband" in d["bands_reason"] and d["operating_window_hz"] is None


def test_multisine_log(logs, tmp_path: Path) -> None:
    path, truth = logs["multisine"]
    r, rep = analyze(tmp_path, path, check=False)
    assert r.returncode == 0, r.stderr
    assert rep["bands"] == [] and rep["bands_reason"]
    fc = param(rep, "friction_coulomb_N")
    if fc["value"] is not None:
        assert fc["value"] >= -3 * (fc.get("std") or 0.0)
    f = mode(rep, "mechanical", "heave")["freq_hz"]
    assert f is not None and rel(f, truth["bla"]["mode_hz"]) <= 0.01


# ------------------------------------------------------------------------ several tests in one log
def test_log_with_idle_head_a_sweep_and_a_hold_is_split(logs, tmp_path: Path) -> None:
    path, _ = logs["tests"]
    _, rep = analyze(tmp_path, path)
    kinds = [t["kind"] for t in rep["tests"]]
    assert kinds == ["linear_chirp", "fixed"], rep["tests"]
    sweep, hold = rep["tests"]
    assert sweep["t_start_s"] == pytest.approx(3.0, abs=1.5) and sweep["t_stop_s"] == pytest.approx(27.0, abs=1.5)
    assert hold["t_stop_s"] == pytest.approx(39.0, abs=1.5)
    assert sweep["n_bands"] >= 8 and hold["n_bands"] == 1 and hold["bands"] == []
    assert rep["operating_window_hz"] == sweep["operating_window_hz"]
    assert all(b["f_hi_hz"] <= 7.5 for b in rep["bands"])

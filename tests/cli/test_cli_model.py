"""`rigid presets`, `rigid modes`, `rigid simulate` (docs/contract.md section 3)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from rigid.cli import main
from rigid.io import load_sweep
from rigid.model import get_preset, modes
from rigid.model.paramfile import read_params


def test_presets_lists_the_contract_presets(capsys):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    for name in ("paper-1dof", "paper-1dof-spring", "paper-2dof", "plant"):
        assert name in out


def test_modes_json(capsys):
    assert main(["modes", "--preset", "plant", "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    mech = js["modes"]["mechanical"]
    np.testing.assert_allclose([m["freq_hz"] for m in mech], [2.499, 5.446], atol=0.005)
    assert [m["dof"] for m in mech] == ["heave", "pitch"]
    assert set(mech[0]) == {"freq_hz", "damping_ratio", "dof", "shape"}
    assert main(["modes", "--preset", "paper-1dof", "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["modes"]["mechanical"] == []
    np.testing.assert_allclose(js["modes"]["integrated"][0]["freq_hz"], 22.9504, atol=1e-4)


def test_simulate_writes_log_rig_and_truth_that_modes_reads(tmp_path, capsys):
    out = tmp_path / "sweep.csv.gz"
    assert main(["simulate", "--preset", "plant", "--stroke", "6mm", "--duration", "3", "--rate", "500",
                 "--noise", "--seed", "3", "-o", str(out)]) == 0
    log = load_sweep(out)
    assert log.dof == 2 and log.has_flows and abs(log.rate_hz - 500) < 1e-9
    np.testing.assert_allclose(np.abs(log.channel("z_ref")).max(), 0.006, rtol=1e-3)
    assert log.rig is not None and log.rig.l_h_left_m == 1.25
    truth = tmp_path / "sweep.truth.toml"
    assert read_params(truth) == get_preset("plant")
    capsys.readouterr()
    assert main(["modes", "--params", str(truth), "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js == json.loads(json.dumps(modes(get_preset("plant")).to_json()))


def test_simulate_pitch_mcap(tmp_path):
    out = tmp_path / "pitch.mcap"
    assert main(["simulate", "--preset", "plant", "--excitation", "pitch", "--duration", "2", "--rate", "500",
                 "--no-flows", "-o", str(out)]) == 0
    log = load_sweep(out)
    assert log.has("z_ref_left") and log.has("z_ref_right") and not log.has_flows
    np.testing.assert_allclose(log.channel("z_ref_left"), -log.channel("z_ref_right"), atol=1e-15)


@pytest.mark.parametrize("argv, status, needle", [
    (["modes", "--preset", "nope"], 2, "invalid choice"),
    (["modes", "--params", "missing.toml"], 1, "missing.toml"),
    (["simulate", "--preset", "plant", "--stroke", "80mm", "-o", "x.csv"], 1, "stroke_m"),
    (["simulate", "--preset", "plant", "--sweep", "7", "-o", "x.csv"], 2, "F0:F1"),
    (["simulate", "--preset", "paper-1dof", "--excitation", "pitch", "-o", "x.csv"], 2, "2-DoF"),
    (["simulate", "--preset", "plant", "-o", "x.xlsx"], 2, "format"),
])
def test_bad_usage_is_one_line_no_traceback(argv, status, needle, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = subprocess.run([sys.executable, "-m", "rigid.cli", *argv], capture_output=True, text=True, timeout=120)
    assert r.returncode == status
    assert "Traceback" not in r.stderr
    assert needle in r.stderr
    if status == 1:
        assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.csv").exists()

"""Joint runs: a log given twice is refused with one line; logs that disagree beyond their errors
(a log from another date: internal leakage x2) are reported before they are blended; the rig
file used is recorded.  Through the command line."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

SAMPLES = Path(__file__).resolve().parents[1] / "data_samples"
HEAVE = SAMPLES / "plant_heave_6mm.csv.gz"


def _rigid(*args, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rigid.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=1800)


@pytest.mark.parametrize("command", ["analyze", "calibrate"])
def test_the_same_file_twice_is_refused(command, tmp_path):
    out = ["-o", tmp_path / "m.toml"] if command == "calibrate" else ["--json", tmp_path / "r.json"]
    r = _rigid(command, HEAVE, HEAVE, *out, cwd=tmp_path)
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "same file" in lines[0] and "pass each log once" in lines[0]
    assert not list(tmp_path.iterdir())                 # nothing written


def test_the_same_samples_in_another_format_are_refused(tmp_path):
    from rigid.io import load_sweep, save_sweep

    save_sweep(load_sweep(HEAVE), tmp_path / "copy.parquet")
    r = _rigid("analyze", HEAVE, tmp_path / "copy.parquet", "--json", tmp_path / "r.json", cwd=tmp_path)
    assert r.returncode == 1
    assert "same samples" in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def three_logs(tmp_path_factory):
    """Two logs of the plant (different noise seeds) and one whose left internal leakage doubled."""
    from rigid.model import get_preset
    from rigid.model.paramfile import write_params

    d = tmp_path_factory.mktemp("joint")
    plant = get_preset("plant")
    worn = replace(plant, cylinder_left=replace(plant.cylinder_left, leakage_internal_m5_per_Ns=2 * plant.cylinder_left
                                                .leakage_internal_m5_per_Ns))
    write_params(plant, d / "plant.toml")
    write_params(worn, d / "worn.toml")
    for name, model, seed in (("a", "plant", 1), ("b", "plant", 2), ("c", "worn", 3)):
        r = _rigid("simulate", "--params", d / f"{model}.toml", "--stroke", "4mm", "--duration", "20", "--rate",
                   "500", "--noise", "--seed", seed, "-o", d / f"{name}.csv.gz", cwd=d)
        assert r.returncode == 0, r.stderr
    r = _rigid("analyze", d / "a.csv.gz", d / "b.csv.gz", d / "c.csv.gz", "--json", d / "r.json", "--html",
               d / "r.html", cwd=d)
    assert r.returncode == 0, r.stderr
    return json.loads((d / "r.json").read_text()), (d / "r.html").read_text(), d


def test_a_log_from_another_state_is_reported_as_inconsistent(three_logs):
    report, _, _ = three_logs
    j = report["joint"]
    assert j["consistent"] is False
    pairs = {(e["parameter"], tuple(e["logs"])) for e in j["inconsistent"]}
    assert ("leakage_internal_left_m5_per_Ns", ("a.csv.gz", "c.csv.gz")) in pairs
    assert ("leakage_internal_left_m5_per_Ns", ("b.csv.gz", "c.csv.gz")) in pairs
    # the two logs of the same state never disagree
    assert not any(e["logs"] == ["a.csv.gz", "b.csv.gz"] for e in j["inconsistent"])
    # only the leakage that changed
    assert {e["parameter"] for e in j["inconsistent"]} == {"leakage_internal_left_m5_per_Ns"}
    ratio = next(e["ratio"] for e in j["inconsistent"] if e["logs"] == ["a.csv.gz", "c.csv.gz"])
    assert ratio == pytest.approx(2.0, rel=0.1)
    assert any("disagree on internal leakage left" in w for w in report["warnings"])


def test_the_rig_file_used_is_in_the_report(three_logs):
    import hashlib

    report, page, d = three_logs
    rig = report["rig"]
    assert Path(rig["path"]).name == "a.rig.toml"
    assert rig["sha256"] == hashlib.sha256((d / "a.rig.toml").read_bytes()).hexdigest()
    assert rig["values"]["geometry"]["l_s_left_m"] == 1.45
    assert rig["sha256"][:12] in page and "1.2 l" in page         # HTML: hash and volumes in litres


def test_figures_and_fit_for_every_log_each_labelled(three_logs):
    report, page, _ = three_logs
    for i, name in enumerate(("a.csv.gz", "b.csv.gz", "c.csv.gz")):
        sfx = f"-{i + 1}" if i else ""
        assert f"Figures — {name}" in page
        assert f'id="fig-time{sfx}"' in page and f'id="fig-compare{sfx}"' in page
        assert f"Measured against model — {name}" in page
        fit = report["fit_by_log"][name]
        # simulated truth: displacements replayed within noise, pressures close to what noise leaves
        assert all(f["fit_pct"] > f["fit_noise_only_pct"] - 10 for f in fit.values())
    fits = report["fit_by_log"]
    # the model refined on the first log replays the logs of the same state within noise ...
    assert fits["a.csv.gz"]["z_left"]["fit_pct"] > 99.5 and fits["b.csv.gz"]["z_left"]["fit_pct"] > 99.5
    # ... and shows that the worn log's left cylinder (leakage x2) does not fit it as well
    assert fits["c.csv.gz"]["z_left"]["fit_pct"] < fits["a.csv.gz"]["z_left"]["fit_pct"] - 0.5
    assert abs(fits["c.csv.gz"]["z_right"]["fit_pct"] - fits["a.csv.gz"]["z_right"]["fit_pct"]) < 0.1
    # the bundled-samples complaint: no statistician's sentence among the warnings
    assert not any("Ljung" in w or "innovations" in w for w in report["warnings"])


def test_figures_log_must_name_an_analysed_log(tmp_path):
    r = _rigid("analyze", HEAVE, "--figures-log", "other.csv", "--json", tmp_path / "r.json", cwd=tmp_path)
    assert r.returncode == 2 and "--figures-log" in r.stderr and "plant_heave_6mm.csv.gz" in r.stderr
    assert not list(tmp_path.iterdir())

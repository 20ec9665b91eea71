"""Joint runs: a log given twice is refused with one line; logs that disagree beyond their errors
(a log from another date: internal leakage x2) are a data problem, not a blend; the rig file used
is recorded; every log of a joint run has its figures and fit.  Through the command line
(tests/cli/test_cli_joint.py: a year apart and agreeing logs, both simulators)."""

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
    """Three logs of the plant (different noise seeds) analysed jointly, and one whose left
    internal leakage doubled (``c``), analysed with the first two."""
    from rigid.model import get_preset
    from rigid.model.paramfile import write_params

    d = tmp_path_factory.mktemp("joint")
    plant = get_preset("plant")
    worn = replace(plant, cylinder_left=replace(plant.cylinder_left, leakage_internal_m5_per_Ns=2 * plant.cylinder_left
                                                .leakage_internal_m5_per_Ns))
    write_params(plant, d / "plant.toml")
    write_params(worn, d / "worn.toml")
    for name, model, seed in (("a", "plant", 1), ("b", "plant", 2), ("c", "worn", 3), ("e", "plant", 4)):
        r = _rigid("simulate", "--params", d / f"{model}.toml", "--stroke", "4mm", "--duration", "20", "--rate",
                   "500", "--noise", "--seed", seed, "-o", d / f"{name}.csv.gz", cwd=d)
        assert r.returncode == 0, r.stderr
    r = _rigid("analyze", d / "a.csv.gz", d / "b.csv.gz", d / "e.csv.gz", "--json", d / "r.json", "--html",
               d / "r.html", cwd=d)
    assert r.returncode == 0, r.stderr
    w = _rigid("analyze", d / "a.csv.gz", d / "b.csv.gz", d / "c.csv.gz", "--json", d / "w.json", "--html",
               d / "w.html", cwd=d)
    assert w.returncode == 1, (w.stdout, w.stderr)       # a data problem
    return json.loads((d / "r.json").read_text()), (d / "r.html").read_text(), d, json.loads((d / "w.json")
                                                                                          .read_text()), w


def test_a_log_from_another_state_is_a_data_problem(three_logs):
    *_, report, run = three_logs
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
    # the verdict: one data problem naming the leakage and the three logs; nothing blended
    assert report["status"] == "data_problem"
    (p,) = report["data_problems"]
    assert p["kind"] == "joint" and p["disagreement"] == "leakage_internal_left_m5_per_Ns"
    assert "internal leakage left" in p["message"] and "separately" in p["fix"]
    assert all(n in p["message"] for n in ("a.csv.gz", "b.csv.gz", "c.csv.gz"))
    assert all(q["value"] is None for q in report["parameters"].values())
    assert p["log"] == "a.csv.gz, b.csv.gz and c.csv.gz"
    words = " ".join(run.stdout.split())  # the summary wraps its lines
    assert "disagree on internal leakage left" in words and run.stdout.startswith("Data problem")


def test_logs_of_one_state_are_consistent(three_logs):
    report, *_ = three_logs
    assert report["status"] == "ok" and report["data_problems"] == []
    assert report["joint"]["consistent"] is True and report["joint"]["inconsistent"] == []


def test_the_rig_file_used_is_in_the_report(three_logs):
    import hashlib

    report, page, d, *_ = three_logs
    rig = report["rig"]
    assert Path(rig["path"]).name == "a.rig.toml"
    assert rig["sha256"] == hashlib.sha256((d / "a.rig.toml").read_bytes()).hexdigest()
    assert rig["values"]["geometry"]["l_s_left_m"] == 1.45
    assert rig["sha256"][:12] in page and "1.2 l" in page         # HTML: hash and volumes in litres


def test_figures_and_fit_for_every_log_each_labelled(three_logs):
    report, page, *_ = three_logs
    names = ("a.csv.gz", "b.csv.gz", "e.csv.gz")
    for i, name in enumerate(names):
        sfx = f"-{i + 1}" if i else ""
        assert f"Figures — {name}" in page
        assert f'id="fig-time{sfx}"' in page and f'id="fig-compare{sfx}"' in page
        assert f"Measured against model — {name}" in page
        fit = report["fit_by_log"][name]
        # simulated truth: displacements replayed within noise, pressures close to what noise leaves
        assert all(f["fit_pct"] > f["fit_noise_only_pct"] - 10 for f in fit.values())
        # the model refined on the first log replays every log of the same state within noise
        assert fit["z_left"]["fit_pct"] > 99.5 and fit["z_right"]["fit_pct"] > 99.5
    # the bundled-samples complaint: no statistician's sentence among the warnings
    assert not any("Ljung" in w or "innovations" in w for w in report["warnings"])


def test_figures_log_must_name_an_analysed_log(tmp_path):
    r = _rigid("analyze", HEAVE, "--figures-log", "other.csv", "--json", tmp_path / "r.json", cwd=tmp_path)
    assert r.returncode == 2 and "--figures-log" in r.stderr and "plant_heave_6mm.csv.gz" in r.stderr
    assert not list(tmp_path.iterdir())


def test_joint_problems_name_the_value_every_log_and_its_start():
    """One problem per disagreeing value, its logs in the analysis's order, values in engineering units."""
    from rigid.report.problems import joint_problems, log_wide, problem_line

    pair = {"parameter": "friction_coulomb_left_N", "logs": ["new.csv", "old.csv"],
            "start_times": ["2026-06-03T09:30:00+02:00", ""], "values": [2560.0, 1600.0], "stds": [28.0, 22.0],
            "z": -26.9, "ratio": 0.625}
    leak = {**pair, "parameter": "leakage_internal_left_m5_per_Ns", "values": [9e-12, 3e-12], "stds": [2e-14, 2e-14],
            "z": -212.1, "ratio": 1 / 3}
    ps = joint_problems({"logs": ["new.csv", "old.csv"], "inconsistent": [pair, leak]})
    assert [p["disagreement"] for p in ps] == [leak["parameter"], pair["parameter"]]   # the larger change first
    fric = ps[1]
    assert fric["kind"] == "joint" and fric["log"] == "new.csv and old.csv" and log_wide(fric)
    assert ("new.csv (started 2026-06-03T09:30:00+02:00) 2.560 ± 0.028 kN, old.csv 1.600 ± 0.022 kN"
            in fric["message"])
    assert "Coulomb friction left" in fric["message"] and "neither" in fric["message"]
    assert "l/min/bar" in ps[0]["message"]
    assert problem_line(fric).endswith("analyse them separately (the older log first, then the newer one with "
                                       "--baseline OLD.json)")
    assert joint_problems({}) == [] and joint_problems(None) == []
    assert joint_problems({"logs": ["a", "b"], "consistent": True, "inconsistent": []}) == []

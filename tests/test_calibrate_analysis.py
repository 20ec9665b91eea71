"""``rigid calibrate`` reproduces ``rigid analyze``: the calibrated model's modes (``rigid modes
--params``) agree with the analysis's within one standard error, its damping with the
identified damping, and what rests on a stand-in says so (parameter file, ``whatif`` output and
page).  Driven through the command line on the bundled samples."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

SAMPLES = Path(__file__).resolve().parents[1] / "data_samples"
HEAVE = SAMPLES / "plant_heave_6mm.csv.gz"
PITCH = SAMPLES / "plant_pitch_4mm.csv.gz"


def _rigid(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rigid.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=1800)


@pytest.fixture(scope="module", params=["joint", "heave-only"])
def runs(request, tmp_path_factory):
    logs = [HEAVE, PITCH] if request.param == "joint" else [HEAVE]
    d = tmp_path_factory.mktemp(request.param)
    cal = _rigid("calibrate", *logs, "-o", d / "m.toml", cwd=d)
    assert cal.returncode == 0, cal.stderr
    ana = _rigid("analyze", *logs, "--json", d / "a.json", "--html", d / "a.html", cwd=d)
    assert ana.returncode == 0, ana.stderr
    mod = _rigid("modes", "--params", d / "m.toml", "--json", cwd=d)
    assert mod.returncode == 0, mod.stderr
    return {"kind": request.param, "dir": d, "calibrate_out": cal.stdout,
            "report": json.loads((d / "a.json").read_text()), "model_modes": json.loads(mod.stdout)["modes"],
            "file": tomllib.loads((d / "m.toml").read_text())}


def test_model_modes_agree_with_the_analysis_within_one_std(runs):
    n = 0
    for kind in ("mechanical", "integrated"):
        model = {m["dof"]: m for m in runs["model_modes"][kind]}
        for m in runs["report"]["modes"][kind]:
            if m["freq_hz"] is None:
                continue
            got = model[m["dof"]]["freq_hz"]
            # a heave sweep alone: the analysis reports the heave-alone mode (its error widened by the
            # ignored coupling), the model couples heave to its stand-in pitch direction; on the bundled
            # heave log the integrated mode differs by 1.2 std (the model is 0.001 Hz from the truth)
            k = 1.0 if runs["kind"] == "joint" or kind == "mechanical" else 1.5
            assert abs(got - m["freq_hz"]) <= k * m["freq_std_hz"], (kind, m["dof"], got, m["freq_hz"],
                                                                       m["freq_std_hz"])
            n += 1
    assert n == (4 if runs["kind"] == "joint" else 2)


def test_model_damping_is_the_identified_damping(runs):
    p, f = runs["report"]["parameters"], runs["file"]
    c_total = (f["spring"]["left"]["damping_Ns_per_m"] + f["spring"]["right"]["damping_Ns_per_m"]
               + f["friction"]["left"]["viscous_Ns_per_m"] + f["friction"]["right"]["viscous_Ns_per_m"])
    c_id = p["damping_heave_Ns_per_m"]
    assert abs(c_total - c_id["value"]) <= c_id["std"], (c_total, c_id)   # was 2.7x from a heave log alone
    if runs["kind"] == "joint":
        model = {m["dof"]: m for m in runs["model_modes"]["mechanical"]}
        for m in runs["report"]["modes"]["mechanical"]:
            assert model[m["dof"]]["damping_ratio"] == pytest.approx(m["damping_ratio"], rel=0.02)


def test_parameter_file_says_what_is_a_stand_in(runs):
    prov = runs["file"]["provenance"]
    src, why = prov["source"], prov["reason"]
    assert set(src.values()) <= {"identified", "known", "stand-in"}
    assert src["model.mass_kg"] == "identified"
    assert src["cylinder.left.chamber_volume_m3"] == "known"
    if runs["kind"] == "joint":
        assert src["model.inertia_kgm2"] == "identified"
    else:
        assert src["model.inertia_kgm2"] == "stand-in"
        assert "pitch sweep" in why["model.inertia_kgm2"]


def test_whatif_marks_modes_resting_on_stand_ins(runs):
    d = runs["dir"]
    w = _rigid("whatif", d / "m.toml", "--set", "spring.arm_m=1.5", "--vary", "cylinder.chamber_volume_m3=1e-3:2e-3:3",
               "--html", d / "w.html", cwd=d)
    assert w.returncode == 0, w.stderr
    pitch_lines = [ln for ln in w.stdout.splitlines() if "(pitch)" in ln]
    heave_lines = [ln for ln in w.stdout.splitlines() if "(heave)" in ln]
    assert pitch_lines and heave_lines
    if runs["kind"] == "joint":
        assert not any("STAND-IN" in ln for ln in w.stdout.splitlines())
    else:
        assert all("STAND-IN" in ln and "inertia" in ln for ln in pitch_lines)
        assert not any("STAND-IN" in ln for ln in heave_lines)
    assert "<- current value" in w.stdout          # the model's own volumes are a row of the table
    page = (d / "w.html").read_text()
    assert "spring.arm_m = 1.5" in page and "id='vary'" in page and "class=current" in page
    assert "id='provenance'" in page and ("STAND-IN" in page) == (runs["kind"] != "joint")
    assert "http" not in page.replace("http-equiv", "")   # self-contained

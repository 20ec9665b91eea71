"""``rigid calibrate`` reproduces ``rigid analyze``: the calibrated model's modes (``rigid modes
--params``) agree with the analysis's within one standard error, its damping with the
identified damping, and what rests on a stand-in says so (parameter file, ``whatif`` output and
page).  Driven through the command line on the bundled samples (a heave sweep alone, a heave and
a pitch sweep together) and a simulated 1-DoF log."""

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


#: a 1-DoF rig of the plant's size (one cylinder, one spring pack): 2.52 and 44.3 Hz
ONE_DOF = """[model]
name = "one"
dof = 1
mass_kg = 6000.0
gravity_m_s2 = 9.81
[cylinder]
piston_area_m2 = 0.0159
chamber_volume_m3 = 0.0012
bulk_modulus_Pa = 1.1e9
leakage_internal_m5_per_Ns = 3e-12
leakage_external_m5_per_Ns = 1e-13
[friction]
coulomb_N = 1500.0
[spring]
stiffness_N_per_m = 1.5e6
damping_Ns_per_m = 5000.0
preload_N = 58860.0
"""


@pytest.fixture(scope="module", params=["joint", "heave-only", "one-dof"])
def runs(request, tmp_path_factory):
    d = tmp_path_factory.mktemp(request.param)
    if request.param == "one-dof":
        (d / "one.toml").write_text(ONE_DOF)
        sim = _rigid("simulate", "--params", d / "one.toml", "--noise", "--duration", "20", "--rate", "500",
                     "--stroke", "5mm", "--seed", "3", "-o", d / "one.csv.gz", cwd=d)
        assert sim.returncode == 0, sim.stderr
        logs = [d / "one.csv.gz"]
    else:
        logs = [HEAVE, PITCH] if request.param == "joint" else [HEAVE]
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
            # a heave sweep alone: the analysis corrects its heave-alone modes for the coupling to
            # the pitch direction that the model (which couples) carries; before, the integrated
            # mode differed by 1.2 std on the bundled heave log
            assert abs(got - m["freq_hz"]) <= m["freq_std_hz"], (kind, m["dof"], got, m["freq_hz"], m["freq_std_hz"])
            n += 1
    assert n == {"joint": 4, "heave-only": 2, "one-dof": 2}[runs["kind"]]


def _side_sum(table: dict, key: str) -> float:
    """A 2-DoF file's left + right value, or a 1-DoF file's one value."""
    return table[key] if key in table else table["left"][key] + table["right"][key]


def test_model_damping_is_the_identified_damping(runs):
    p, f = runs["report"]["parameters"], runs["file"]
    c_total = _side_sum(f["spring"], "damping_Ns_per_m") + _side_sum(f["friction"], "viscous_Ns_per_m")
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
    if runs["kind"] == "one-dof":
        assert src["cylinder.chamber_volume_m3"] == "known" and src["spring.stiffness_N_per_m"] == "identified"
        assert runs["file"]["stderr"]["spring.stiffness_N_per_m"] > 0     # the registry's std, by path
        return
    assert src["cylinder.left.chamber_volume_m3"] == "known"
    if runs["kind"] == "joint":
        assert src["model.inertia_kgm2"] == "identified"
    else:
        assert src["model.inertia_kgm2"] == "stand-in"
        assert "pitch sweep" in why["model.inertia_kgm2"]


def test_whatif_marks_modes_resting_on_stand_ins(runs):
    if runs["kind"] == "one-dof":
        pytest.skip("a 1-DoF model has no pitch direction (no stand-in in it)")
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

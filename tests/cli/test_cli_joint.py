"""Joint runs through the command line: logs that disagree beyond their errors are a data problem,
logs of one rig state are analysed jointly.

The same rig a year apart (left internal leakage x3, left Coulomb friction x1.6) analysed as one
run would blend two states into numbers that describe neither: ``rigid analyze`` exits 1 with a
data problem naming the disagreement (each log's value ± std, name and start time, "analyse them
separately") and withholds every value; ``rigid calibrate`` exits 1 and writes no model.  Softer
spring packs shift the mechanical heave mode: named too.  A heave
and a pitch sweep of one rig state, and two heave sweeps of different strokes, are one state:
exit 0, no data problem (two noise seeds each).  Logs from rigid's simulator and from the
independent one (tests/independent/sim.py, which shares no code with rigid's model).
"""

from __future__ import annotations

import datetime as dt
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from independent.sim import PLANT, write_log

RUN = [sys.executable, "-m", "rigid.cli"]
pytestmark = pytest.mark.xdist_group("cli_joint")

LAST_YEAR, THIS_YEAR = "2025-06-02T08:00:00+02:00", "2026-06-03T09:30:00+02:00"
LEAK, FRIC = "leakage_internal_left_m5_per_Ns", "friction_coulomb_left_N"
#: what a year of wear changed: only these may be named
CHANGED = {LEAK, FRIC}


def _rigid(*args: object, cwd: Path) -> subprocess.CompletedProcess:
    r = subprocess.run([*RUN, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=1800)
    assert "Traceback" not in r.stderr, r.stderr
    return r


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> Path:
    """``r_*``: rigid's simulator (the plant preset); ``i_*``: the independent simulator.  ``*_y1``
    last year, ``*_y2`` this year with the wear; the others are last year's rig state."""
    from rigid._start_stamp import stamp_start_time
    from rigid.model import get_preset
    from rigid.model.paramfile import write_params

    d = tmp_path_factory.mktemp("joint_cli")
    plant = get_preset("plant")
    worn = replace(plant, cylinder_left=replace(plant.cylinder_left, leakage_internal_m5_per_Ns=3 * plant
                                                .cylinder_left.leakage_internal_m5_per_Ns),
                   friction_left=replace(plant.friction_left, coulomb_N=1.6 * plant.friction_left.coulomb_N))
    soft = replace(plant, spring_left=replace(plant.spring_left, stiffness_N_per_m=0.85 * plant.spring_left
                                              .stiffness_N_per_m),
                   spring_right=replace(plant.spring_right, stiffness_N_per_m=0.85 * plant.spring_right
                                        .stiffness_N_per_m))
    write_params(plant, d / "plant.toml")
    write_params(worn, d / "worn.toml")
    write_params(soft, d / "soft.toml")
    for name, model, seed, stroke, exc, when in (
            ("r_y1", "plant", 1, "4mm", "heave", LAST_YEAR), ("r_y2", "worn", 2, "4mm", "heave", THIS_YEAR),
            ("r_pitch", "plant", 3, "4mm", "pitch", LAST_YEAR), ("r_heave8", "plant", 4, "8mm", "heave", LAST_YEAR),
            ("r_heave_b", "plant", 5, "4mm", "heave", LAST_YEAR), ("r_pitch_b", "plant", 6, "4mm", "pitch", LAST_YEAR),
            ("r_soft", "soft", 7, "4mm", "heave", THIS_YEAR)):
        r = _rigid("simulate", "--params", d / f"{model}.toml", "--stroke", stroke, "--duration", "20", "--rate",
                   "500", "--noise", "--seed", seed, "--excitation", exc, "--start-time", when,
                   "-o", d / f"{name}.csv.gz", cwd=d)
        assert r.returncode == 0, r.stderr
    wear = {LEAK: 3 * PLANT[LEAK], "coulomb_left_N": 1.6 * PLANT["coulomb_left_N"]}
    for name, seed, kw, when in (
            ("i_y1", 1, {}, LAST_YEAR), ("i_y2", 2, wear, THIS_YEAR), ("i_pitch", 3, {"mode": "pitch"}, LAST_YEAR),
            ("i_heave3", 4, {"excitation_params": {"stroke_m": 0.003}}, LAST_YEAR),
            ("i_heave_b", 5, {}, LAST_YEAR), ("i_pitch_b", 6, {"mode": "pitch"}, LAST_YEAR)):
        path = d / f"{name}.csv.gz"
        write_log(path, "plant", "linear_chirp", fs_hz=500.0, duration_s=20.0, seed=seed, **kw)
        stamp_start_time(path, "csv.gz", dt.datetime.fromisoformat(when))
    return d


def _analyze(d: Path, *names: str) -> tuple[subprocess.CompletedProcess, dict]:
    out = d / ("-".join(names) + ".json")
    r = _rigid("analyze", *(d / f"{n}.csv.gz" for n in names), "--json", out, "--html", out.with_suffix(".html"),
               cwd=d)
    return r, json.loads(out.read_text())


@pytest.mark.parametrize("sim", ["r", "i"])
def test_a_year_apart_is_a_data_problem_naming_the_disagreement(logs, sim):
    r, rep = _analyze(logs, f"{sim}_y1", f"{sim}_y2")
    assert r.returncode == 1, r.stdout + r.stderr
    assert rep["status"] == "data_problem"
    problems = rep["data_problems"]
    assert problems and all(p["kind"] == "joint" for p in problems)
    named = {p["disagreement"] for p in problems}
    # friction x1.6 is named by both simulators' logs; the leakage x3 where its error allows
    # (the independent rig's pressure-sensor offsets widen the leakage's error: named when beyond it)
    assert FRIC in named and named <= CHANGED
    if sim == "r":
        assert LEAK in named
    beyond = {e["parameter"] for e in rep["joint"]["inconsistent"]}
    assert named == beyond
    for p in problems:
        text = p["message"]
        assert f"{sim}_y1.csv.gz" in text and f"{sim}_y2.csv.gz" in text
        assert LAST_YEAR in text and THIS_YEAR in text and " ± " in text
        assert "separately" in p["fix"]
    fric = next(p for p in problems if p["disagreement"] == FRIC)
    assert "Coulomb friction left" in fric["message"] and "kN" in fric["message"]
    # nothing blended: every value withheld with the reason
    assert all(q["value"] is None and "withheld" in q["reason"] for q in rep["parameters"].values())
    assert all(m["freq_hz"] is None for fam in ("mechanical", "integrated") for m in rep["modes"][fam])
    assert rep["bands"] == [] and rep["operating_window_hz"] is None and "output_error" not in rep
    # the terminal: the data problem first, naming the friction, and no blended value
    lines, words = r.stdout.splitlines(), " ".join(r.stdout.split())   # the summary wraps its lines
    assert lines[0].startswith("Data problem:") and "Coulomb friction left" in words
    assert "analyse them separately" in words and "withheld" in words
    assert not any(ln.lstrip().startswith(("mass", "mechanical heave", "verdict:")) for ln in lines)


def test_a_shifted_mode_is_named(logs):
    """Softer spring packs (x0.85, another rig state): the heave stiffness and the mechanical heave
    mode (-8 %, beyond the 2 % of a mode frequency) disagree."""
    r, rep = _analyze(logs, "r_y1", "r_soft")
    assert r.returncode == 1, r.stdout + r.stderr
    named = {p["disagreement"] for p in rep["data_problems"]}
    assert {"stiffness_heave_N_per_m", "mechanical_heave_hz"} <= named
    mode = next(p for p in rep["data_problems"] if p["disagreement"] == "mechanical_heave_hz")
    assert "mechanical heave mode" in mode["message"] and " Hz" in mode["message"]
    assert not named & {LEAK, FRIC}


@pytest.mark.parametrize("sim", ["r", "i"])
def test_calibrate_a_year_apart_writes_no_model(logs, sim):
    model = logs / f"{sim}_model.toml"
    model.write_text("# an earlier model, kept\n")
    r = _rigid("calibrate", logs / f"{sim}_y1.csv.gz", logs / f"{sim}_y2.csv.gz", "-o", model, cwd=logs)
    assert r.returncode == 1, r.stdout + r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert "data problem" in line and "Coulomb friction left" in line and "separately" in line
    assert f"{sim}_y1.csv.gz" in line and f"{sim}_y2.csv.gz" in line
    if sim == "r":
        assert "internal leakage left" in line
    assert "internal error" not in line and not r.stdout.strip()
    assert model.read_text() == "# an earlier model, kept\n"     # nothing overwritten
    assert not list(logs.glob(f"{sim}_model.toml.*")) and not list(logs.glob(f".{sim}_model.toml*"))


@pytest.mark.parametrize("names", [
    ("r_y1", "r_pitch"), ("r_heave_b", "r_pitch_b"), ("r_y1", "r_heave8"),
    ("i_y1", "i_pitch"), ("i_heave_b", "i_pitch_b"), ("i_y1", "i_heave3"),
], ids=lambda n: "+".join(n))
def test_logs_of_one_rig_state_are_analysed_jointly(logs, names):
    """A heave and a pitch sweep, or two strokes, of one rig state: no false alarm."""
    r, rep = _analyze(logs, *names)
    assert r.returncode == 0, r.stdout + r.stderr
    assert rep["status"] == "ok" and rep["data_problems"] == []
    assert rep["joint"]["consistent"] is True and rep["joint"]["inconsistent"] == []
    assert rep["joint"]["logs"] == [f"{n}.csv.gz" for n in names]
    assert rep["parameters"]["mass_kg"]["value"] is not None
    assert not r.stdout.startswith("Data problem")

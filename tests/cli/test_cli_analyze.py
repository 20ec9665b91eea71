"""`rigid analyze` and `rigid demo` end to end (docs/contract.md sections 3-4)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rigid.cli import main
from rigid.report import validate_report


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sweep")
    out = d / "heave.csv.gz"
    assert main(["simulate", "--preset", "plant", "--stroke", "6mm", "--duration", "30", "--rate", "1000",
                 "--noise", "--seed", "11", "-o", str(out)]) == 0
    return out


def _run(*argv, cwd=None):
    return subprocess.run([sys.executable, "-m", "rigid.cli", *argv], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


def test_analyze_writes_a_valid_report(sweep, tmp_path):
    js, html = tmp_path / "r.json", tmp_path / "r.html"
    r = _run("analyze", str(sweep), "--json", str(js), "--html", str(html))
    assert r.returncode == 0, r.stderr
    rep = json.loads(js.read_text())
    validate_report(rep)
    assert rep["schema"] == "rigid.report/1"
    mech = rep["modes"]["mechanical"]
    np.testing.assert_allclose(mech[0]["freq_hz"], 2.499, rtol=0.01)
    assert mech[0]["dof"] == "heave"
    assert any(m["freq_hz"] is None and "pitch sweep" in m["reason"] for m in mech)  # heave sweep: no pitch mode
    np.testing.assert_allclose(rep["parameters"]["mass_kg"]["value"], 12000.0, rtol=0.02)
    assert rep["parameters"]["friction_viscous_left_Ns_per_m"]["value"] is None
    assert '<svg id="fig-time" class="figure"' in html.read_text()
    assert "mechanical modes" in r.stdout


def test_analyze_is_deterministic_apart_from_the_timestamp(sweep, tmp_path):
    outs = []
    for i in range(2):
        js = tmp_path / f"r{i}.json"
        assert _run("analyze", str(sweep), "--json", str(js)).returncode == 0
        rep = json.loads(js.read_text())
        rep.pop("generated")
        outs.append(json.dumps(rep, sort_keys=True))
    assert outs[0] == outs[1]


def test_joint_heave_and_pitch_and_baseline(sweep, tmp_path):
    pitch = tmp_path / "pitch.csv.gz"
    assert main(["simulate", "--preset", "plant", "--excitation", "pitch", "--stroke", "4mm", "--duration", "30",
                 "--noise", "--seed", "12", "-o", str(pitch)]) == 0
    js = tmp_path / "joint.json"
    r = _run("analyze", str(sweep), str(pitch), "--json", str(js), "--html", str(tmp_path / "joint.html"))
    assert r.returncode == 0, r.stderr
    rep = json.loads(js.read_text())
    validate_report(rep)
    freqs = sorted(m["freq_hz"] for m in rep["modes"]["mechanical"])
    np.testing.assert_allclose(freqs, [2.499, 5.446], rtol=0.01)
    pitch_mode = [m for m in rep["modes"]["mechanical"] if m["dof"] == "pitch"][0]
    assert pitch_mode["excited_by"] == ["pitch.csv.gz"]
    # health against itself: nothing significant
    js2 = tmp_path / "again.json"
    r = _run("analyze", str(sweep), str(pitch), "--json", str(js2), "--baseline", str(js))
    assert r.returncode == 0, r.stderr
    health = json.loads(js2.read_text())["health"]
    assert health["baseline"] == str(js)
    assert not any(c.get("significant") for c in health["changes"].values())


@pytest.mark.parametrize("case", ["missing", "garbage", "output_is_input", "bad_baseline"])
def test_analyze_bad_input_one_line_exit_1(case, sweep, tmp_path):
    before = sweep.read_bytes()
    if case == "missing":
        argv = ["analyze", str(tmp_path / "nope.csv")]
    elif case == "garbage":
        bad = tmp_path / "bad.csv"
        bad.write_text("t,z_left\n0,abc\n")
        argv = ["analyze", str(bad)]
    elif case == "output_is_input":
        argv = ["analyze", str(sweep), "--json", str(sweep)]
    else:
        b = tmp_path / "old.json"
        b.write_text("{not json")
        argv = ["analyze", str(sweep), "--baseline", str(b), "--json", str(tmp_path / "x.json")]
    r = _run(*argv)
    assert r.returncode in (1, 2)
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert sweep.read_bytes() == before
    assert not (tmp_path / "x.json").exists()


def test_demo_from_an_empty_folder(tmp_path):
    r = _run("demo", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "rigid-demo" / "report.json").read_text())
    validate_report(rep)
    assert (tmp_path / "rigid-demo" / "report.html").stat().st_size > 50_000

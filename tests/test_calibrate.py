"""rigid.calibrate: calibrated model from logs; what-if studies; the CLI commands."""

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from rigid.calibrate import calibrate, set_parameter, whatif, window_from_modes
from rigid.cli import main
from rigid.exceptions import ParameterError
from rigid.model import get_preset, modes
from rigid.model.paramfile import read_params

SAMPLES = Path(__file__).resolve().parents[1] / "data_samples"
JOINT = [SAMPLES / "plant_heave_6mm.csv.gz", SAMPLES / "plant_pitch_4mm.csv.gz"]


@pytest.fixture(scope="module")
def cal():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return calibrate([str(p) for p in JOINT])


def test_calibrated_model_has_the_truths_modes(cal):
    truth = modes(read_params(SAMPLES / "plant_heave_6mm.truth.toml"))
    got = modes(cal.model)
    np.testing.assert_allclose([m.freq_hz for m in got.mechanical], [m.freq_hz for m in truth.mechanical], rtol=0.01)
    np.testing.assert_allclose([m.freq_hz for m in got.integrated], [m.freq_hz for m in truth.integrated], rtol=0.02)
    np.testing.assert_allclose(cal.model.mass_kg, 12000.0, rtol=0.02)
    # spring arms from the rig file: the preloads (weight carried by the springs) come back
    np.testing.assert_allclose([cal.model.spring_left.preload_N, cal.model.spring_right.preload_N], 47000.0, rtol=0.02)
    assert cal.stderr["model.mass_kg"] > 0


def test_calibration_file_round_trip(cal, tmp_path):
    out = tmp_path / "model.toml"
    cal.write(out)
    assert read_params(out) == cal.model
    text = out.read_text()
    assert "[stderr]" in text and "[provenance]" in text and "plant_pitch_4mm" in text


def test_whatif_line_volume_closed_form():
    """Integrated modes scale as 1/sqrt(V0) when the oil column dominates (k_h >> springs)."""
    osc = get_preset("plant")
    v0 = osc.cylinder_left.chamber_volume_m3
    res = whatif(osc, {"cylinder.left.chamber_volume_m3": 2 * v0, "cylinder.right.chamber_volume_m3":
                       2 * osc.cylinder_right.chamber_volume_m3})
    ratio = res.after.integrated[0].freq_hz / res.before.integrated[0].freq_hz
    np.testing.assert_allclose(ratio, 1 / math.sqrt(2), rtol=0.01)
    np.testing.assert_allclose(res.after.mechanical[0].freq_hz, res.before.mechanical[0].freq_hz, rtol=1e-12)


def test_whatif_spring_stiffness_moves_the_mechanical_modes_and_window():
    osc = get_preset("plant")
    res = whatif(osc, {"spring.stiffness_N_per_m": 4 * osc.spring_left.stiffness_N_per_m})
    # both packs x4 (asymmetric packs: not exactly x2 in frequency, but close)
    np.testing.assert_allclose(res.after.mechanical[0].freq_hz / res.before.mechanical[0].freq_hz, 2.0, rtol=0.03)
    lo, hi = res.window_after
    assert lo <= res.after.mechanical[0].freq_hz <= hi
    assert hi <= 0.9 * res.after.mechanical[1].freq_hz + 1e-9 or hi == 7.0


def test_window_rule_avoids_the_other_modes():
    w, why = window_from_modes(modes(get_preset("plant")), (1.0, 7.0))
    assert w == [1.0, round(0.9 * 5.446, 3)]
    assert "1st mechanical" in why


def test_set_parameter_errors():
    with pytest.raises(ParameterError, match="parameter-file path"):
        set_parameter(get_preset("plant"), "bogus.x", 1.0)
    with pytest.raises(ParameterError):
        set_parameter(get_preset("plant"), "model.mass_kg", -5.0)


def test_cli_calibrate_and_whatif(tmp_path, capsys):
    out = tmp_path / "cal.toml"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["calibrate", *map(str, JOINT), "-o", str(out)]) == 0
    assert read_params(out).dof == 2
    html = tmp_path / "w.html"
    assert main(["whatif", str(out), "--set", "spring.left.arm_m=1.6", "--vary",
                 "cylinder.chamber_volume_m3=0.8e-3:2e-3:3", "--html", str(html)]) == 0
    text = capsys.readouterr().out
    assert "operating window" in text
    assert '<svg id="fig-vary"' in html.read_text()
    assert main(["whatif", str(out), "--set", "nope"]) == 2
    assert main(["whatif", str(out), "--set", "model.mass_kg=-1"]) == 1


def test_model_values_come_through_the_parameter_registry(cal):
    """Every identified value with a parameter-file key is the model's value at that key, and
    its std is the file's ``[stderr]`` entry (the registry, not a list of report names)."""
    from rigid.calibrate import identified_values
    from rigid.model.paramfile import params_to_dict
    from rigid.parameters import PARAMETERS

    reg = identified_values(cal.identification)
    assert {"model.mass_kg", "model.inertia_kgm2", "cylinder.left.bulk_modulus_Pa",
            "friction.right.coulomb_N", "spring.left.stiffness_N_per_m"} <= set(reg)
    assert set(reg) <= {k for s in PARAMETERS.values() for k in s.paramfile_key.values()}
    d = params_to_dict(cal.model)
    for key, (value, std) in reg.items():
        if key == "cylinder.bulk_modulus_Pa" or key.startswith("spring."):
            continue   # both sides' key; packs: split from the stiffness matrix at the (scaled) arms
        node = d
        for part in key.split("."):
            node = node[part]
        assert node == pytest.approx(max(value, 0.0), rel=1e-12), key
        assert cal.stderr[key] == std, key


def test_calibrate_on_a_data_problem_is_one_line_exit_1(tmp_path):
    """A log rigid analyze refuses (flows in l/min read as m3/s) is refused by calibrate too."""
    import subprocess
    import sys

    import gzip

    src = SAMPLES / "plant_heave_2mm.csv.gz"
    lines = gzip.decompress(src.read_bytes()).decode().splitlines()
    qa = lines[0].split(",").index('"q_left_a"')
    rows = [lines[0]]
    for ln in lines[1:3000]:
        v = ln.split(",")
        v[qa] = repr(float(v[qa]) * 6e4)      # l/min, read as m3/s
        rows.append(",".join(v))
    log = tmp_path / "bad.csv"
    log.write_text("\n".join(rows) + "\n")
    (tmp_path / "bad.rig.toml").write_text((SAMPLES / "plant_heave_2mm.rig.toml").read_text())
    r = subprocess.run([sys.executable, "-m", "rigid.cli", "calibrate", str(log), "-o", str(tmp_path / "m.toml")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert len(r.stderr.strip().splitlines()) == 1 and "data problem" in r.stderr and "q_left_a" in r.stderr
    assert "internal error" not in r.stderr and not (tmp_path / "m.toml").exists()

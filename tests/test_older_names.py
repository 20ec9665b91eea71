"""One name per quantity: ``piston_area_m2`` and ``chamber_volume_m3`` (``..._left_..`` / ``..._right_..``
per side) everywhere; files, calls and ``--set`` paths of earlier versions that use an older name
(rigid.parameters.OLDER_NAMES) are read as the current name, never silently ignored."""

import re
from pathlib import Path

import pytest

from rigid.calibrate import set_parameter, whatif
from rigid.cli import main
from rigid.exceptions import RigFileError
from rigid.io.rig import rig_from_toml
from rigid.model import Cylinder, get_preset
from rigid.model.paramfile import params_text, read_params, read_provenance
from rigid.model.replay import ReplayParams
from rigid.parameters import OLDER_NAMES, current_name, with_current_names
from rigid.report.health import same_rig

SAMPLES = Path(__file__).resolve().parents[1] / "data_samples"
ROOT = Path(__file__).resolve().parents[1]


def _older(text: str) -> str:
    """``text`` as an earlier version wrote it: the older names in place of the current ones."""
    for old, new in OLDER_NAMES.items():
        text = re.sub(rf"\b{new}\b", old, text)
    return text


def test_the_mapping_names_only_the_two_quantities():
    assert set(OLDER_NAMES.values()) == {"piston_area_m2", "piston_area_left_m2", "piston_area_right_m2",
                                         "chamber_volume_m3", "chamber_volume_left_m3", "chamber_volume_right_m3"}
    assert current_name("cylinder.left.area_m2") == "cylinder.left.piston_area_m2"
    assert current_name("volume_right_m3") == "chamber_volume_right_m3"
    assert current_name("cylinder.bulk_modulus_Pa") == "cylinder.bulk_modulus_Pa"
    with pytest.raises(ValueError, match="piston_area_m2 given twice"):
        with_current_names({"area_m2": 1.0, "piston_area_m2": 1.0})


def test_no_older_name_is_left_in_the_code_or_docs():
    """Only the mapping itself, the aliases' own docs and this test spell an older name."""
    pattern = re.compile(r"(?<![A-Za-z_])(" + "|".join(OLDER_NAMES) + r")\b")
    allowed = {"rigid/parameters.py", "tests/test_older_names.py"}
    hits = []
    for sub in ("rigid", "tests", "docs", "notebooks", "benchmarks", "tools", "data_samples"):
        for f in (ROOT / sub).rglob("*"):
            rel = f.relative_to(ROOT).as_posix()
            if not f.is_file() or rel in allowed or f.suffix not in (".py", ".md", ".toml", ".ipynb"):
                continue
            for i, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
                if pattern.search(line) and "older name" not in line:
                    hits.append(f"{rel}:{i}: {line.strip()}")
    assert not hits, "\n".join(hits)


@pytest.mark.parametrize("preset", ["plant", "paper-1dof-spring"])
def test_parameter_file_of_an_earlier_version_reads_the_same(preset, tmp_path):
    osc = get_preset(preset)
    text = params_text(osc)
    assert "area_m2" in text and not re.search(r"(?<!piston_)\barea_m2", text)
    old = tmp_path / "old.toml"
    old.write_text(_older(text), encoding="utf-8")
    assert "piston_area_m2" not in old.read_text(encoding="utf-8")
    assert read_params(old) == osc


def test_truth_file_of_an_earlier_version_reads_the_same(tmp_path):
    new = SAMPLES / "plant_pitch_4mm.truth.toml"
    old = tmp_path / "old.truth.toml"
    old.write_text(_older(new.read_text(encoding="utf-8")), encoding="utf-8")
    assert read_params(old) == read_params(new)


def test_parameter_file_with_both_names_is_refused(tmp_path):
    text = params_text(get_preset("plant")).replace("piston_area_m2 =", "area_m2 = 0.02\npiston_area_m2 =", 1)
    bad = tmp_path / "both.toml"
    bad.write_text(text, encoding="utf-8")
    with pytest.raises(RigFileError, match=r"both\.toml.*\[cylinder\.left\] piston_area_m2 given twice"):
        read_params(bad)


def test_provenance_and_set_paths_of_an_earlier_version(tmp_path):
    osc = get_preset("plant")
    path = tmp_path / "model.toml"
    path.write_text(params_text(osc, extra={"provenance": {
        "source": {"cylinder.left.area_m2": "known", "cylinder.right.volume_m3": "known"},
        "reason": {"cylinder.left.area_m2": "rig file [cylinder]"}}}), encoding="utf-8")
    source, reason = read_provenance(path)
    assert source == {"cylinder.left.piston_area_m2": "known", "cylinder.right.chamber_volume_m3": "known"}
    assert reason == {"cylinder.left.piston_area_m2": "rig file [cylinder]"}
    new = set_parameter(osc, "cylinder.left.chamber_volume_m3", 1.4e-3)
    assert set_parameter(osc, "cylinder.left.volume_m3", 1.4e-3) == new
    assert set_parameter(osc, "cylinder.area_m2", 0.02) == set_parameter(osc, "cylinder.piston_area_m2", 0.02)
    res = whatif(osc, {"cylinder.left.volume_m3": 1.4e-3}, source=source)
    assert res.model_after == new and "cylinder.left.chamber_volume_m3" in res.changes


def test_cli_whatif_set_with_an_older_name(tmp_path, capsys):
    truth = str(SAMPLES / "plant_pitch_4mm.truth.toml")
    assert main(["whatif", truth, "--set", "cylinder.chamber_volume_m3=1.4e-3"]) == 0
    new = capsys.readouterr().out
    assert main(["whatif", truth, "--set", "cylinder.volume_m3=1.4e-3"]) == 0
    assert capsys.readouterr().out == new


def test_rig_file_of_an_earlier_version_reads_the_same():
    new = (SAMPLES / "plant_pitch_4mm.rig.toml").read_text(encoding="utf-8")
    old = new.replace("piston_area_m2", "area_m2").replace("chamber_volume_m3", "volume_m3")
    assert rig_from_toml(old, "old.rig.toml") == rig_from_toml(new)
    shared = "[rig]\ndof = 1\n[cylinder]\narea_m2 = 0.016\nvolume_m3 = 1e-3\n"
    rig = rig_from_toml(shared)
    assert (rig.cylinder.piston_area_m2, rig.cylinder.chamber_volume_m3) == (0.016, 1e-3)
    with pytest.raises(RigFileError, match=r"both\.rig\.toml.*\[cylinder\] piston_area_m2 given twice"):
        rig_from_toml(shared + "piston_area_m2 = 0.016\n", "both.rig.toml")


def test_report_of_an_earlier_version_is_the_same_rig():
    def rep(geometry):
        return {"source": {"rig": {"name": "plant", "dof": 2, "geometry": geometry}}}

    now = rep({"l_h_left_m": 1.25, "piston_area_left_m2": 0.016, "piston_area_right_m2": 0.016})
    assert same_rig(now, rep({"l_h_left_m": 1.25, "area_left_m2": 0.016, "area_right_m2": 0.016})) == ""
    assert "piston_area_right_m2" in same_rig(now, rep({"area_left_m2": 0.016, "area_right_m2": 0.02}))


def test_older_keywords_and_attributes_warn_but_work():
    new = Cylinder(piston_area_m2=0.016, chamber_volume_m3=1e-3, bulk_modulus_Pa=1e9)
    with pytest.warns(DeprecationWarning, match="area_m2 is the older name of piston_area_m2"):
        old = Cylinder(area_m2=0.016, chamber_volume_m3=1e-3, bulk_modulus_Pa=1e9)
    assert old == new
    with pytest.warns(DeprecationWarning, match="use piston_area_m2"):
        assert new.area_m2 == 0.016
    with pytest.raises(TypeError, match="give piston_area_m2 only"):
        Cylinder(area_m2=0.016, piston_area_m2=0.016, chamber_volume_m3=1e-3, bulk_modulus_Pa=1e9)

    rp = ReplayParams.from_oscillator(get_preset("plant"))
    with pytest.warns(DeprecationWarning, match="volume_left_m3 is the older name of chamber_volume_left_m3"):
        assert rp.volume_left_m3 == rp.chamber_volume_left_m3
    assert list(rp.to_vector(["area_left_m2", "volume_right_m3"])) == [rp.piston_area_left_m2,
                                                                      rp.chamber_volume_right_m3]
    assert rp.with_vector(["volume_left_m3"], [2e-3]).chamber_volume_left_m3 == 2e-3
    one = ReplayParams.from_oscillator(get_preset("paper-1dof-spring"))
    assert list(one.to_vector(["area_m2", "volume_m3"])) == list(one.to_vector(["piston_area_m2",
                                                                                "chamber_volume_m3"]))

"""Rig and parameter files keep every TOML value (dates, times, nested tables, arrays of tables)
through reading, analysis, recording and writing (docs/contract.md section 2)."""

import datetime as dt
import hashlib
import json
import shutil
import tomllib
from pathlib import Path

import pytest

import rigid
from rigid.cli import main
from rigid.io import load_sweep, read_rig, rig_from_toml, rig_to_toml, save_sweep, write_rig
from rigid.model.paramfile import read_params, read_provenance

SAMPLES = Path(__file__).resolve().parents[1] / "data_samples"

#: tables rigid does not read, with every kind of TOML value
EXTRA = """
[maintenance]
last_seal_change = 2026-01-01
inspected = 2026-01-02T08:30:00Z
logged_local = 2026-01-02T08:30:00.250
shift_start = 06:00:00
intervals_h = [500, 1000.5]
note = "seals \\"A\\" and B: ± 0.1 mm"

[maintenance.crew]
lead = "A. Smith"

[[sensor]]
name = "LVDT_L"
serial = 1234
calibrated = 2025-11-30

[[sensor]]
name = "LVDT_R"
serial = 1235
calibrated = 2025-12-01
ranges_mm = [[-10, 10], [-25, 25]]
"""

EXPECTED_EXTRA = {
    "rig": {"commissioned": dt.date(2019, 5, 1)},
    "maintenance": {
        "last_seal_change": dt.date(2026, 1, 1),
        "inspected": dt.datetime(2026, 1, 2, 8, 30, tzinfo=dt.timezone.utc),
        "logged_local": dt.datetime(2026, 1, 2, 8, 30, 0, 250000),
        "shift_start": dt.time(6, 0),
        "intervals_h": [500, 1000.5],
        "note": 'seals "A" and B: ± 0.1 mm',
        "crew": {"lead": "A. Smith"},
    },
    "sensor": [
        {"name": "LVDT_L", "serial": 1234, "calibrated": dt.date(2025, 11, 30)},
        {"name": "LVDT_R", "serial": 1235, "calibrated": dt.date(2025, 12, 1), "ranges_mm": [[-10, 10], [-25, 25]]},
    ],
}


def _with_extra(rig_text: str) -> str:
    """The sample's rig file with a date in ``[rig]`` and the tables of :data:`EXTRA`."""
    assert "dof = 2\n" in rig_text
    return rig_text.replace("dof = 2\n", "dof = 2\ncommissioned = 2019-05-01\n") + EXTRA


@pytest.fixture(scope="module")
def sample(tmp_path_factory) -> dict:
    d = tmp_path_factory.mktemp("toml")
    log = d / "heave.csv.gz"
    shutil.copy(SAMPLES / "plant_heave_6mm.csv.gz", log)
    rig = d / "heave.rig.toml"
    rig.write_text(_with_extra((SAMPLES / "plant_heave_6mm.rig.toml").read_text()), encoding="utf-8")
    return {"dir": d, "log": log, "rig": rig}


def test_the_rig_file_keeps_every_value(sample):
    r = read_rig(sample["rig"])
    assert dict(r.extra) == EXPECTED_EXTRA
    assert r.name == "plant" and r.dof == 2


def test_a_rig_with_dates_and_arrays_of_tables_is_written_back(sample, tmp_path):
    r = read_rig(sample["rig"])
    write_rig(r, tmp_path / "back.rig.toml")
    back = read_rig(tmp_path / "back.rig.toml")
    assert back == r
    assert dict(back.extra) == EXPECTED_EXTRA
    assert rig_from_toml(rig_to_toml(back)) == r
    assert rig_to_toml(back) == rig_to_toml(r)  # canonical text: the record's hash is stable


@pytest.mark.parametrize("fmt", ["mcap", "parquet"])
def test_the_rig_embedded_in_a_log_keeps_every_value(sample, tmp_path, fmt):
    log = load_sweep(sample["log"], rig=sample["rig"])
    out = tmp_path / f"heave.{fmt}"
    save_sweep(log, out)
    back = load_sweep(out)
    assert back.rig == log.rig
    assert dict(back.rig.extra) == EXPECTED_EXTRA


def _check_record(record: dict, rig_path: Path) -> None:
    values = record["values"]
    assert values["maintenance"] == {
        "last_seal_change": "2026-01-01", "inspected": "2026-01-02T08:30:00+00:00",
        "logged_local": "2026-01-02T08:30:00.250000", "shift_start": "06:00:00", "intervals_h": [500, 1000.5],
        "note": 'seals "A" and B: ± 0.1 mm', "crew": {"lead": "A. Smith"}}
    assert [s["calibrated"] for s in values["sensor"]] == ["2025-11-30", "2025-12-01"]
    assert values["sensor"][1]["ranges_mm"] == [[-10, 10], [-25, 25]]
    assert values["rig"] == {"name": "plant", "dof": 2, "commissioned": "2019-05-01"}
    assert record["sha256"] == hashlib.sha256(rig_path.read_bytes()).hexdigest()
    # the hash of the values is that of the rig written back, which reads back equal
    text = rig_to_toml(read_rig(rig_path))
    assert record["values_sha256"] == hashlib.sha256(text.encode("utf-8")).hexdigest()
    assert rig_from_toml(text) == read_rig(rig_path)


@pytest.fixture(scope="module")
def analysis(sample):
    return rigid.analyze(sample["log"], rig=sample["rig"])


def test_analyze_records_the_whole_rig(sample, analysis):
    assert analysis.logs[0].rig == read_rig(sample["rig"])
    _check_record(analysis.report["rig"], sample["rig"])


def test_rigid_analyze_records_the_whole_rig(sample, tmp_path):
    out = tmp_path / "r.json"
    assert main(["analyze", str(sample["log"]), "--rig", str(sample["rig"]), "--json", str(out), "-q"]) == 0
    _check_record(json.loads(out.read_text(encoding="utf-8"))["rig"], sample["rig"])


def test_rigid_calibrate_with_such_a_rig_writes_a_model_that_reads_back(sample, tmp_path):
    out = tmp_path / "m.toml"
    assert main(["calibrate", str(sample["log"]), "--rig", str(sample["rig"]), "-o", str(out)]) == 0
    doc = tomllib.loads(out.read_text(encoding="utf-8"))
    assert read_params(out).name == doc["model"]["name"]
    source, reason = read_provenance(out)
    assert source and set(reason) <= set(source)


def test_the_calibrated_model_round_trips(sample, analysis, tmp_path):
    cal = rigid.calibrate_model(sample["log"], rig=sample["rig"], analysis=analysis)
    out = tmp_path / "m.toml"
    cal.write(out)
    assert read_params(out) == cal.model
    doc = tomllib.loads(out.read_text(encoding="utf-8"))
    assert doc["stderr"] == pytest.approx(dict(cal.stderr), rel=0, abs=0)
    prov = json.loads(json.dumps(cal.provenance))  # tuples as lists, as TOML arrays read back
    assert doc["provenance"] == prov
    assert out.read_text(encoding="utf-8").startswith("# calibrated by rigid calibrate")

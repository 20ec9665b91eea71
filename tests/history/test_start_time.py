"""The start time of a log, per format, and where it came from."""

from __future__ import annotations

import datetime as dt
import os

import numpy as np
import pandas as pd
import pytest

from rigid.io import SweepLog, load_sweep, save_sweep
from rigid.io._start_time import parse_start_time, start_time_of

WHEN = dt.datetime(2026, 6, 1, 8, 30, tzinfo=dt.timezone(dt.timedelta(hours=2)))


def _log() -> SweepLog:
    t = np.arange(200) * 0.002
    return SweepLog(data=pd.DataFrame({"t": t, "z": 1e-3 * np.sin(2 * np.pi * 3 * t),
                                       "p_a": 7e6 + 1e5 * np.sin(2 * np.pi * 3 * t),
                                       "p_b": 7e6 - 1e5 * np.sin(2 * np.pi * 3 * t)}))


def test_parse_start_time():
    assert parse_start_time("2026-06-01T08:30:00+02:00") == WHEN.isoformat()
    assert parse_start_time("2026-06-01T06:30:00Z") == "2026-06-01T06:30:00+00:00"
    assert parse_start_time("2026-06-01 06:30") == "2026-06-01T06:30:00+00:00"  # naive: UTC
    assert parse_start_time(b"2026-06-01") == "2026-06-01T00:00:00+00:00"
    assert parse_start_time("yesterday") == "" and parse_start_time(3.5) == ""


def test_csv_comment_line(tmp_path):
    p = tmp_path / "a.csv"
    p.write_text("# rig: test\n# start_time = 2026-06-01T08:30:00+02:00\nt,z\n0,1\n", encoding="utf-8")
    assert start_time_of(str(p), "csv") == (WHEN.isoformat(), "metadata")
    q = tmp_path / "b.csv"
    q.write_text("t,z\n# start_time = 2026-06-01T08:30:00+02:00\n", encoding="utf-8")  # after the header: data
    assert start_time_of(str(q), "csv")[1] == "mtime"


def test_parquet_metadata_and_load_sweep_fills_the_source(tmp_path):
    import pyarrow.parquet as pq

    p = tmp_path / "a.parquet"
    save_sweep(_log(), p)
    table = pq.read_table(p)
    pq.write_table(table.replace_schema_metadata({**table.schema.metadata, b"start_time": WHEN.isoformat().encode()}), p)
    src = load_sweep(p).source
    assert (src.start_time, src.start_time_from) == (WHEN.isoformat(), "metadata")


def test_mtime_when_the_file_says_nothing(tmp_path):
    p = tmp_path / "a.csv"
    save_sweep(_log(), p)
    os.utime(p, (WHEN.timestamp(), WHEN.timestamp()))
    src = load_sweep(p).source
    assert src.start_time_from == "mtime"
    assert dt.datetime.fromisoformat(src.start_time) == WHEN


def test_mcap_metadata_record(tmp_path):
    from mcap.writer import Writer

    p = tmp_path / "a.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="test")
        w.add_metadata("start_time", {"start_time": "2026-06-01T08:30:00+02:00"})
        w.finish()
    assert start_time_of(str(p), "mcap") == (WHEN.isoformat(), "metadata")


def test_mdf_header_start_time(tmp_path):
    asammdf = pytest.importorskip("asammdf")
    p = tmp_path / "a.mf4"
    save_sweep(_log(), p)
    mdf = asammdf.MDF(str(p))
    mdf.header.start_time = WHEN
    mdf.save(str(p), overwrite=True)
    mdf.close()
    iso, where = start_time_of(str(p), "mdf")
    assert where == "metadata" and dt.datetime.fromisoformat(iso) == WHEN


def test_tdms_property(tmp_path):
    nptdms = pytest.importorskip("nptdms")
    p = tmp_path / "a.tdms"
    root = nptdms.RootObject(properties={"start_time": np.datetime64("2026-06-01T06:30:00")})
    ch = nptdms.ChannelObject("sweep", "t", np.arange(3.0))
    with nptdms.TdmsWriter(str(p)) as w:
        w.write_segment([root, nptdms.GroupObject("sweep"), ch])
    assert start_time_of(str(p), "tdms") == ("2026-06-01T06:30:00+00:00", "metadata")


def test_report_says_where_the_time_came_from(tmp_path):
    from rigid.report.build import _source_entry

    p = tmp_path / "a.csv"
    save_sweep(_log(), p)
    entry = _source_entry(load_sweep(p))
    assert entry["start_time_from"] == "mtime" and entry["start_time"]

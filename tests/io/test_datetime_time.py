"""Datetime time columns become seconds from the start; the start is kept as the log's time stamp."""

import numpy as np
import pandas as pd
import pytest

from rigid.exceptions import RigFileError
from rigid.io import load_sweep

N, RATE = 400, 200.0


def _frame() -> pd.DataFrame:
    t = np.arange(N) / RATE
    return pd.DataFrame({"t": t, "z": 0.003 * np.sin(2 * np.pi * 2 * t),
                         "p_a": 5e6 + 1e5 * np.sin(6 * t), "p_b": 5e6 - 1e5 * np.sin(6 * t)})


def test_iso_text_time_column_in_csv(tmp_path):
    df = _frame()
    stamps = pd.Timestamp("2025-11-03 06:30:00") + pd.to_timedelta(df["t"], unit="s")
    df["t"] = stamps.dt.strftime("%Y-%m-%d %H:%M:%S.%f")
    p = tmp_path / "iso.csv"
    df.to_csv(p, index=False)
    log = load_sweep(p)
    np.testing.assert_allclose(log.t, np.arange(N) / RATE, atol=1e-9)
    assert log.source.start_time == "2025-11-03T06:30:00" and log.source.start_time_from == "column"


def test_unnamed_datetime_index_in_parquet_is_the_time(tmp_path):
    df = _frame()
    df.index = pd.Timestamp("2025-11-03T06:30:00Z") + pd.to_timedelta(df.pop("t"), unit="s")
    p = tmp_path / "idx.parquet"
    df.to_parquet(p)
    log = load_sweep(p)
    assert log.rate_hz == RATE and log.source.start_time == "2025-11-03T06:30:00+00:00"
    np.testing.assert_allclose(log.channel("z"), df["z"].to_numpy())


def test_numeric_time_has_no_start_time(tmp_path):
    p = tmp_path / "plain.csv"
    _frame().to_csv(p, index=False)
    log = load_sweep(p)
    # no datetime column: the start time is the file's modification time, and says so
    assert log.source.start_time_from == "mtime" and log.source.start_time


def test_units_table_converts_and_a_contradiction_is_refused(tmp_path):
    df = _frame()
    df["z"] *= 1e3
    p = tmp_path / "mm.csv"
    df.to_csv(p, index=False)
    rig = tmp_path / "mm.rig.toml"
    rig.write_text('[rig]\nname = "r"\ndof = 1\n[units]\nz = "mm"\n')
    np.testing.assert_allclose(load_sweep(p).channel("z"), _frame()["z"].to_numpy(), rtol=1e-12)
    df.rename(columns={"z": "z [m]"}).to_csv(p, index=False)
    with pytest.raises(RigFileError, match=r"\[units\] z = 'mm' contradicts the file"):
        load_sweep(p)

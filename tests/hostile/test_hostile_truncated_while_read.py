"""A log truncated by another program while rigid reads it: a one-line error (or, in a batch, a
retry), never a crash of the process (no memory map to fault on: SIGBUS)."""

from __future__ import annotations

import datetime as dt
import os

import numpy as np
import pandas as pd
import pytest

import rigid.io._csv as C
from rigid.exceptions import RigidError
from rigid.io import SweepLog, load_sweep, save_sweep


def _frame(n: int = 60_000) -> pd.DataFrame:
    t = np.arange(n) / 1000.0
    return pd.DataFrame({"t": t, "z": 1e-3 * np.sin(7 * t), "p_a": 5e6 + 1e3 * np.cos(t), "p_b": 5e6 - t})


def _datetime_csv(path) -> None:
    df = _frame()
    start = dt.datetime(2026, 3, 2, 8, 0, tzinfo=dt.timezone.utc)
    stamps = [(start + dt.timedelta(milliseconds=int(i))).isoformat(timespec="milliseconds") for i in range(len(df))]
    df = df.assign(t=stamps)
    df.to_csv(path, index=False)


def test_csv_with_a_datetime_column_truncated_while_it_is_read(tmp_path, monkeypatch):
    p = tmp_path / "dt.csv"
    _datetime_csv(p)
    assert load_sweep(p).source.start_time.startswith("2026-03-02T08:00")
    size = p.stat().st_size
    monkeypatch.setattr(C, "BLOCK_SIZE", 1 << 14)
    real = C._Reader._take
    cut = []

    def take(self, n):
        b = real(self, n)
        if not cut:  # after the first block: another program cuts the file mid-row
            cut.append(1)
            os.truncate(p, size // 2 + 7)
        return b

    monkeypatch.setattr(C._Reader, "_take", take)
    try:
        log = load_sweep(p)
    except RigidError as e:
        assert "\n" not in str(e) and str(p) in str(e)
    else:  # what was there when read: a shorter log, hashed as read
        assert log.n_samples < 60_000 and log.source.sha256


@pytest.mark.parametrize("when", ["before", "during"])
def test_parquet_truncated_before_or_while_it_is_read(tmp_path, monkeypatch, when):
    import rigid.io.load as L

    p = tmp_path / "s.parquet"
    save_sweep(SweepLog(data=_frame()), p)
    size = p.stat().st_size
    if when == "before":
        os.truncate(p, size // 2)
    else:
        real = L._read_bytes

        def read(path):
            with open(path, "rb") as f:
                head = f.read(size // 3)
                os.truncate(path, size // 2)  # cut while the bytes are being read
                return head + f.read()

        monkeypatch.setattr(L, "_read_bytes", read)
        assert real is not read
    with pytest.raises(RigidError) as e:
        load_sweep(p)
    assert "\n" not in str(e.value) and str(p) in str(e.value)


def test_batch_over_a_log_truncated_while_read_records_no_old_hash(tmp_path, monkeypatch):
    """In a batch, the truncated file is read again (it changed while read) and recorded under
    the hash of what it holds now."""
    import hashlib
    import types

    import rigid.pipeline
    from rigid.history import open_history, run_batch
    from rigid.history import worker as W

    p = tmp_path / "logs" / "dt.csv"
    p.parent.mkdir()
    _datetime_csv(p)
    (tmp_path / "logs" / "dt.rig.toml").write_text('[rig]\nname = "rig T"\ndof = 1\n')
    monkeypatch.setattr(C, "BLOCK_SIZE", 1 << 14)
    monkeypatch.setattr(W, "_SETTLE_S", 0.01)
    monkeypatch.setattr(rigid.pipeline, "analyze", lambda logs, **kw: types.SimpleNamespace(
        report={}, timings={}, logs=logs, diagnoses=[None]))
    size = p.stat().st_size
    real = C._Reader._take
    cut = []

    def take(self, n):
        b = real(self, n)
        if not cut:
            cut.append(1)
            os.truncate(p, size // 2 + 7)
        return b

    monkeypatch.setattr(C._Reader, "_take", take)
    s = run_batch([tmp_path / "logs"], tmp_path / "h.db", workers=0, progress=False)
    assert s.analysed + s.failed == 1 and s.not_run == 0, s.line()
    with open_history(tmp_path / "h.db") as h:
        assert list(h.logs()["sha256"]) == [hashlib.sha256(p.read_bytes()).hexdigest()]

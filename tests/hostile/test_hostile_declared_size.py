"""A small file declaring a huge size is refused before anything is read, with one line, exit 1:
an MDF4 log whose channel group declares 10^11 records, a .csv.gz whose gzip trailer declares
4 GB; and a .csv.gz is decompressed once (no separate counting pass) when it fits the budget."""

from __future__ import annotations

import os
import struct

import numpy as np
import pandas as pd
import pytest

from tests.hostile.conftest import run_cli


def _frame(n: int) -> pd.DataFrame:
    t = np.arange(n) / 1000.0
    return pd.DataFrame({"t": t, "z": 1e-3 * np.sin(7 * t), "p_a": 5e6 + 1e3 * np.cos(t), "p_b": 5e6 - t})


def _env(limit: str | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "RIGID_MEMORY_LIMIT"}
    if limit is not None:
        env["RIGID_MEMORY_LIMIT"] = limit
    return env


def _refused(path, limit: str | None, declared: str) -> None:
    r = run_cli("analyze", str(path), "--json", str(path) + ".json", env=_env(limit))
    assert r.returncode == 1, r.stdout + r.stderr
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "would need" in err[0] and declared in err[0], r.stderr
    assert "RIGID_MEMORY_LIMIT" in err[0] and "corrupt" not in err[0] and "Traceback" not in r.stderr
    assert not os.path.exists(str(path) + ".json")


@pytest.mark.parametrize("limit", [None, "1G"])   # the default budget and a set one
def test_mdf4_declaring_1e11_records_is_refused_before_reading(tmp_path, limit):
    pytest.importorskip("asammdf")
    from rigid.io import SweepLog, load_sweep, save_sweep

    p = tmp_path / "huge.mf4"
    save_sweep(SweepLog(data=_frame(2000)), p)
    assert load_sweep(p).n_samples == 2000            # the same file as written reads
    b = bytearray(p.read_bytes())
    i = b.find(b"##CG")                                # the channel group block: cycle count after the links
    _, links = struct.unpack_from("<QQ", b, i + 8)
    off = i + 24 + 8 * links + 8
    assert struct.unpack_from("<Q", b, off)[0] == 2000
    struct.pack_into("<Q", b, off, 10**11)
    p.write_bytes(bytes(b))
    assert p.stat().st_size < 100_000
    _refused(p, limit, "MDF4 channel groups: 1e+11 records x 4 channels")


def test_csv_gz_whose_trailer_declares_4_gb_is_refused_at_once(tmp_path):
    from rigid.io import SweepLog, save_sweep

    p = tmp_path / "s.csv.gz"
    save_sweep(SweepLog(data=_frame(20_000)), p)
    b = bytearray(p.read_bytes())
    b[-4:] = (0xFFFFFF00).to_bytes(4, "little")        # ISIZE: 4.29 GB decompressed
    p.write_bytes(bytes(b))
    _refused(p, "1G", "the gzip trailer declares 4.29 GB decompressed")


def test_csv_gz_is_decompressed_once(tmp_path, monkeypatch):
    """Under a budget that deflate's largest ratio could exceed, the log is read through the
    line-counting stream (no counting pass before it) and its values are the written ones."""
    import rigid.io._budget as budget
    from rigid.io import SweepLog, load_sweep, save_sweep

    p = tmp_path / "s.csv.gz"
    df = _frame(20_000)
    save_sweep(SweepLog(data=df), p)
    assert p.stat().st_size * 1032 / 2 * 64 > 1 << 30  # the cheap bound alone cannot clear it
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "1G")

    def no_pass(*a, **k):
        raise AssertionError("a separate decompression pass")

    monkeypatch.setattr(budget, "gzip_text_stats", no_pass)
    reads = []
    real = budget.CappedGzip.readinto
    monkeypatch.setattr(budget.CappedGzip, "readinto", lambda self, b: reads.append(self) or real(self, b))
    log = load_sweep(p)
    assert reads and log.n_samples == 20_000
    np.testing.assert_array_equal(log.data["p_a"].to_numpy(), df["p_a"].to_numpy())
    assert reads[-1].lines == 20_001                  # the one decompression counted every line
    # a trailer that understates (0 bytes): the count while reading stops at the budget
    b = bytearray(p.read_bytes())
    b[-4:] = bytes(4)
    p.write_bytes(bytes(b))
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "1M")   # 20000 x 4 x 64 B = 5.1 MB
    with pytest.raises(budget.DataQualityError, match="would need more than .* rows x 4 columns"):
        load_sweep(p)
    assert 4096 < reads[-1].lines < 20_001           # stopped part-way
    assert p.read_bytes() == bytes(b)                # the input is not touched

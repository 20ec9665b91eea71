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


# -- what every loader declares, checked before anything is decompressed ---------------------
def _zstd_rle_zeros(n: int) -> bytes:
    """A zstd frame of ``n`` zero bytes made of RLE blocks (4 bytes per 128 KiB: 3.3 GB in 100 kB),
    without a content size in its header."""
    out = bytearray(struct.pack("<I", 0xFD2FB528)) + bytes([0x00, 0x38])  # no content size, 128 KiB window
    block = 1 << 17
    while n > 0:
        m = min(block, n)
        n -= m
        out += ((1 if n == 0 else 0) | (1 << 1) | (m << 3)).to_bytes(3, "little") + b"\0"
    return bytes(out)


def _mcap_bomb(path, n: int) -> None:
    """An MCAP file of one zstd chunk that declares (and holds) ``n`` bytes, without a summary."""
    def rec(op: int, body: bytes) -> bytes:
        return struct.pack("<BQ", op, len(body)) + body

    def text(x: str) -> bytes:
        return struct.pack("<I", len(x)) + x.encode()

    data = _zstd_rle_zeros(n)
    chunk = rec(0x06, struct.pack("<QQQI", 0, 0, n, 0) + text("zstd") + struct.pack("<Q", len(data)) + data)
    magic = b"\x89MCAP0\r\n"
    path.write_bytes(magic + rec(0x01, text("") + text("bomb")) + chunk + rec(0x0F, struct.pack("<I", 0))
                     + rec(0x02, struct.pack("<QQI", 0, 0, 0)) + magic)


def test_mcap_chunk_declaring_3_gb_without_summary_is_refused(tmp_path):
    p = tmp_path / "bomb.mcap"
    _mcap_bomb(p, 3_300_000_000)
    assert p.stat().st_size < 110_000
    _refused(p, "2G", "3.3 GB of messages in 1 chunk")  # not decompressed (3.45 GB resident) and called corrupt
    from rigid.io._mcap import declared_chunks

    assert declared_chunks(str(p)) == (3.3e9, 3.3e9, 1)


def test_mcap_frame_content_size_beyond_the_chunk_record_counts(tmp_path):
    """A chunk record that understates: the zstd frame header's own content size is taken."""
    zstandard = pytest.importorskip("zstandard")
    from rigid.io._mcap import declared_chunks

    p = tmp_path / "lie.mcap"
    _mcap_bomb(p, 1000)
    b = bytearray(p.read_bytes())
    frame = zstandard.ZstdCompressor().compress(bytes(5_000_000))
    i = b.find(struct.pack("<I", 0xFD2FB528))
    j = b.find(b"\x0f", i)  # the DataEnd record after the old frame
    body_start = b.find(b"\x06") + 9
    new_chunk = struct.pack("<QQQI", 0, 0, 1000, 0) + struct.pack("<I", 4) + b"zstd" + struct.pack("<Q", len(frame)) + frame
    out = bytes(b[: body_start - 9]) + struct.pack("<BQ", 0x06, len(new_chunk)) + new_chunk + bytes(b[j:])
    p.write_bytes(out)
    assert declared_chunks(str(p))[0] == 5_000_000


def test_mdf4_deflate_block_declaring_3_gb_is_refused(tmp_path):
    asammdf = pytest.importorskip("asammdf")
    from rigid.io import load_sweep

    n = 200_000
    t = np.arange(n) / 1000.0
    sigs = [asammdf.Signal(samples=s, timestamps=t, name=k, unit="")
            for k, s in (("z", 1e-3 * np.sin(7 * t)), ("p_a", 5e6 + 1e3 * np.cos(t)), ("p_b", 5e6 - t))]
    p = tmp_path / "z.mf4"
    m = asammdf.MDF(version="4.10")
    m.append(sigs)
    m.save(str(p), overwrite=True, compression=1)   # deflate (DZ) blocks
    m.close()
    assert load_sweep(p).n_samples == n              # the honest file reads
    b = bytearray(p.read_bytes())
    i = b.find(b"##DZ")
    assert i > 0
    while i >= 0:  # DZ: id, reserved, length, link count, then type, zip type, reserved, parameter, original size
        struct.pack_into("<Q", b, i + 32, 3_000_000_000)
        i = b.find(b"##DZ", i + 1)
    p.write_bytes(bytes(b))
    assert p.stat().st_size < 8_000_000
    _refused(p, "2G", "data blocks of 3 GB decompressed")


def test_tdms_small_decoy_first_group_hides_no_other(tmp_path, monkeypatch):
    nptdms = pytest.importorskip("nptdms")
    from rigid.exceptions import DataQualityError
    from rigid.io import load_sweep

    df = _frame(20_000)
    p = tmp_path / "decoy.tdms"
    chans = [nptdms.ChannelObject("sweep", k, df[k].to_numpy()) for k in df.columns]
    with nptdms.TdmsWriter(str(p)) as w:
        w.write_segment([nptdms.RootObject(), nptdms.GroupObject("a"), nptdms.ChannelObject("a", "x", np.zeros(4)),
                         nptdms.GroupObject("sweep"), *chans])
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "1M")   # 20000 x 4 x 64 B = 5.1 MB: the sweep group alone is over
    with pytest.raises(DataQualityError, match=r"TDMS index: 8e\+04 values in 5 channels"):
        load_sweep(p)
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "none")
    assert load_sweep(p).n_samples == 20_000


_UNDER_ULIMIT = """
import resource, subprocess, sys
def limit():
    resource.setrlimit(resource.RLIMIT_AS, (int(sys.argv[1]), int(sys.argv[1])))
r = subprocess.run(sys.argv[2:], capture_output=True, text=True, preexec_fn=limit, timeout=600)
sys.stdout.write(f"{r.returncode}\\n{r.stderr}")
"""


def test_default_budget_honours_the_address_space_limit(tmp_path):
    """Under ``ulimit -v`` (RLIMIT_AS) a log that fits the machine but not the limit is refused
    before it is read, by the budget (not "damaged ... MemoryError" at the cap)."""
    import sys

    p = tmp_path / "bomb.mcap"
    _mcap_bomb(p, 1_500_000_000)   # 1.5 GB decompressed: 3.9 GB to analyse
    env = _env(None)
    r = __import__("subprocess").run([sys.executable, "-c", _UNDER_ULIMIT, str(3 << 30), sys.executable, "-m",
                                      "rigid.cli", "analyze", str(p), "--json", str(p) + ".json"],
                                     capture_output=True, text=True, env=env, timeout=900)
    rc, err = r.stdout.split("\n", 1)
    assert rc == "1", r.stdout + r.stderr
    assert err.count("\n") == 1 and "would need" in err and "damaged" not in err and "MemoryError" not in err, err


def test_budget_takes_the_least_of_the_limits(monkeypatch):
    import rigid.io._budget as budget

    monkeypatch.delenv("RIGID_MEMORY_LIMIT", raising=False)
    monkeypatch.setattr(budget, "_meminfo_available", lambda: 16e9)
    monkeypatch.setattr(budget, "_cgroup_room", lambda: 4e9)
    monkeypatch.setattr(budget, "_address_space_room", lambda: None)
    assert budget.memory_limit_bytes() == 2e9
    monkeypatch.setattr(budget, "_address_space_room", lambda: 1e9)
    assert budget.memory_limit_bytes() == 0.5e9
    monkeypatch.setattr(budget, "_cgroup_room", lambda: None)
    monkeypatch.setattr(budget, "_address_space_room", lambda: None)
    assert budget.memory_limit_bytes() == 8e9


def test_cgroup_room_is_the_limit_less_the_usage_that_is_not_page_cache(tmp_path, monkeypatch):
    import rigid.io._budget as budget

    (tmp_path / "memory.max").write_text("4000000000\n")
    (tmp_path / "memory.current").write_text("3000000000\n")
    (tmp_path / "memory.stat").write_text("anon 1000000000\nfile 2000000000\n")
    files = ((str(tmp_path / "memory.max"), str(tmp_path / "memory.current"), str(tmp_path / "memory.stat"), "file"),)
    monkeypatch.setattr(budget, "_CGROUP_FILES", files)
    assert budget._cgroup_room() == 3e9
    (tmp_path / "memory.max").write_text("max\n")
    assert budget._cgroup_room() is None

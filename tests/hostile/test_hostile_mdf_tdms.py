"""Hostile MDF4 and TDMS files (truncated, bytes flipped, a 64-bit length or count forged): each
is one SweepFormatError (or another documented RigidError) naming the file, and the decoding
libraries print nothing (no log lines, no "Exception ignored" tracebacks)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rigid.exceptions import RigidError


def _variants(raw: bytes, seed: int) -> list[tuple[str, bytes]]:
    rng = np.random.default_rng(seed)
    out = [(f"truncated at {k}", raw[:k]) for k in (16, len(raw) // 3, len(raw) // 2, len(raw) - 7)]
    for i in range(6):
        b = bytearray(raw)
        for _ in range(4):
            b[int(rng.integers(0, len(b)))] = int(rng.integers(0, 256))
        out.append((f"4 bytes flipped ({i})", bytes(b)))
    for off in range(0, min(len(raw) - 8, 720), 24):  # 64-bit fields of the headers
        b = bytearray(raw)
        b[off:off + 8] = (1 << 62).to_bytes(8, "little")
        out.append((f"u64 forged at {off}", bytes(b)))
    return out


@pytest.mark.parametrize("suffix, module", [(".mf4", "asammdf"), (".tdms", "nptdms")])
def test_hostile_binary_logs_are_one_quiet_error(tmp_path, capfd, suffix, module):
    pytest.importorskip(module)
    from rigid.io import SweepLog, load_sweep, save_sweep

    t = np.arange(2000) / 1000.0
    df = pd.DataFrame({"t": t, "z": 1e-3 * np.sin(7 * t), "p_a": 5e6 + 1e4 * np.sin(3 * t),
                       "p_b": 5e6 - 1e4 * np.sin(3 * t)})
    good = tmp_path / f"good{suffix}"
    save_sweep(SweepLog(data=df), good)
    capfd.readouterr()
    bad = tmp_path / f"bad{suffix}"
    loaded = 0
    for what, data in _variants(good.read_bytes(), seed=7):
        bad.write_bytes(data)
        try:
            load_sweep(bad)
            loaded += 1  # a flip in padding or in a sample value: still a valid file
        except RigidError as e:
            assert str(bad) in str(e) and "\n" not in str(e), what
        err = capfd.readouterr().err
        assert err == "" or all("DataQualityWarning" in ln or ln.startswith("  ") for ln in err.splitlines()), \
            f"{what}: the decoder printed {err[:300]!r}"
    assert loaded < 0.8 * len(_variants(good.read_bytes(), seed=7))  # most variants were really damaged


def test_library_log_lines_stay_off_the_terminal(tmp_path):
    """npTDMS creates its module loggers (own level, own console handler) when first imported,
    inside the quiet block: a TDMS whose channels declare more values than it holds makes it log
    a WARNING; nothing of it reaches stdout or stderr, the error is rigid's one line."""
    pytest.importorskip("nptdms")
    import struct

    from rigid.io import SweepLog, save_sweep
    from tests.hostile.conftest import run_cli

    t = np.arange(2000) / 1000.0
    p = tmp_path / "short.tdms"
    save_sweep(SweepLog(data=pd.DataFrame({"t": t, "z": 1e-3 * np.sin(7 * t), "p_a": 5e6 + t, "p_b": 5e6 - t})), p)
    b = bytearray(p.read_bytes())
    pat = struct.pack("<IIIQ", 20, 10, 1, 2000)  # raw data index: length, float64, dimension, count
    i, k = b.find(pat), 0
    while i >= 0:
        struct.pack_into("<Q", b, i + 12, 3 * 10**8)
        i, k = b.find(pat, i + 1), k + 1
    assert k == 4
    p.write_bytes(bytes(b))
    r = run_cli("analyze", str(p), "--json", str(tmp_path / "r.json"))
    assert r.returncode == 1, r.stderr
    assert "nptdms" not in r.stderr and "WARNING" not in r.stderr and r.stdout == ""
    assert r.stderr.count("\n") == 1 and str(p) in r.stderr

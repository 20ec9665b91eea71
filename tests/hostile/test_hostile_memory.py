"""No hang, bounded memory: a wrong time unit is an error (not 10^7 bands), and a log's declared
size is checked against the memory budget before it is read (the gzip bomb fails at once)."""

from __future__ import annotations

import os
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from tests.hostile.conftest import run_cli

HEADER = "t,z_left [mm],z_right [mm],p_left_a [bar],p_left_b [bar],p_right_a [bar],p_right_b [bar]," \
         "q_left [l/min],q_right [l/min],z_ref_left [mm],z_ref_right [mm]\n"


def _gzip_member(data: bytes) -> bytes:
    c = zlib.compressobj(9, zlib.DEFLATED, 31)
    return c.compress(data) + c.flush()


def make_bomb(path: Path, expanded_gb: float = 5.0) -> int:
    """A .csv.gz of identical rows that expands to ``expanded_gb`` GB: the same 8 MB gzip member
    repeated (a valid multi-member gzip file), written in a fraction of a second."""
    row = b"0.5,1.2345678,1.2345678,50.123456,49.876543,50.123456,49.876543,1.234567,1.234567,1.2345678,1.2345678\n"
    block = row * ((8 << 20) // len(row))
    member = _gzip_member(block)
    n = int(expanded_gb * 1e9 / len(block)) + 1
    with open(path, "wb") as f:
        f.write(_gzip_member(HEADER.encode()))
        for _ in range(n):
            f.write(member)
    return n * len(block)


_MEASURE = """
import resource, subprocess, sys
def limit():
    # a guard for the machine when the code under test does not bound its memory: 6 GiB of address space
    resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))
r = subprocess.run(sys.argv[1:], capture_output=True, text=True, preexec_fn=limit, timeout=600)
peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
sys.stdout.write(f"{r.returncode}\\n{peak}\\n{r.stderr}")
"""


def _peak_rss_run(argv: list[str], env: dict | None = None) -> tuple[int, int, str]:
    """(exit status, peak RSS [KiB] of the child alone, its stderr)."""
    r = subprocess.run([sys.executable, "-c", _MEASURE, *argv], capture_output=True, text=True, env=env,
                       timeout=900)
    rc, peak, err = r.stdout.split("\n", 2)
    return int(rc), int(peak), err


def test_csv_gz_bomb_fails_with_one_line_under_2_gib(tmp_path):
    bomb = tmp_path / "bomb.csv.gz"
    expanded = make_bomb(bomb)
    assert bomb.stat().st_size < 20e6 and expanded > 5e9
    env = {k: v for k, v in os.environ.items() if k != "RIGID_MEMORY_LIMIT"}  # the default budget
    rc, peak_kib, err = _peak_rss_run([sys.executable, "-m", "rigid.cli", "analyze", str(bomb),
                                       "--json", str(tmp_path / "r.json")], env=env)
    assert rc == 1, err
    assert err.count("\n") == 1 and "would need" in err and "RIGID_MEMORY_LIMIT" in err, err
    assert str(bomb) in err
    assert peak_kib < 2 * 1024 * 1024, f"peak RSS {peak_kib / 1024:.0f} MiB"
    assert not (tmp_path / "r.json").exists()


def test_budget_is_overridable_and_names_the_numbers(tmp_path, monkeypatch):
    from rigid.exceptions import DataQualityError
    from rigid.io import load_sweep

    rows = 2000
    t = np.arange(rows) / 1000.0
    p = tmp_path / "s.csv"
    p.write_text("t,z [mm],p_a [bar],p_b [bar]\n" + "".join(f"{x:.3f},1.0,50.0,49.0\n" for x in t))
    from rigid.io._budget import ANALYSIS_FACTOR

    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "100k")  # 2000 x 4 values x 8 B x 4 = 256 kB > 100 KiB
    need_kb = rows * 4 * 8 * ANALYSIS_FACTOR / 1e3
    with pytest.raises(DataQualityError, match=rf"would need {need_kb:.3g} kB .*limit 102 kB"):
        load_sweep(p)
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "1G")
    assert load_sweep(p).n_samples == rows
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "lots")
    with pytest.raises(DataQualityError, match="RIGID_MEMORY_LIMIT"):
        load_sweep(p)


def test_parquet_footer_row_count_is_checked(tmp_path, monkeypatch):
    import pandas as pd

    from rigid.exceptions import DataQualityError
    from rigid.io import SweepLog, load_sweep, save_sweep

    t = np.arange(5000) / 1000.0
    df = pd.DataFrame({"t": t, "z": 1e-3 * np.sin(t), "p_a": 5e6 + t, "p_b": 5e6 - t})
    p = tmp_path / "s.parquet"
    save_sweep(SweepLog(data=df), p)
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "500k")  # 5000 x 4 x 8 B x 4 = 640 kB
    with pytest.raises(DataQualityError, match="Parquet footer: 5000 rows x 4 columns"):
        load_sweep(p)


def test_seconds_labelled_microseconds_is_an_error_not_a_hang(plant_log, tmp_path):
    text = plant_log.read_text()
    header, rest = text.split("\n", 1)
    cols = header.split(",")
    assert cols[0].strip('"') in ("t", "t [s]")
    bad = tmp_path / "us.csv"
    bad.write_text(",".join(['"t [us]"', *cols[1:]]) + "\n" + rest)
    (tmp_path / "us.rig.toml").write_text(plant_log.with_name("sweep.rig.toml").read_text())
    r = run_cli("analyze", str(bad), "--json", str(tmp_path / "r.json"), timeout=300)
    assert r.returncode == 1, r.stderr
    assert "t [us]" in r.stderr and "sample rate" in r.stderr and r.stderr.count("\n") == 1


def test_segmentation_caps_the_number_of_bands():
    import pandas as pd

    from rigid.diagnose.segment import MAX_BANDS, segment_sweep
    from rigid.exceptions import DataQualityError
    from rigid.io import SweepLog

    fs = 50_000.0  # a plausible rate, but a chirp over 10 kHz: 20 000 bands of 0.5 Hz
    t = np.arange(int(0.4 * fs)) / fs
    phase = 2 * np.pi * (100.0 * t + 0.5 * (10_000 / 0.4) * t**2)
    df = pd.DataFrame({"t": t, "z_ref": 1e-3 * np.cos(phase), "z": 1e-3 * np.cos(phase),
                       "p_a": 5e6 + 0 * t, "p_b": 5e6 + 0 * t})
    # kind="chirp": the test split alone may already call so fast a sweep broadband (no bands);
    # the cap must hold on the chirp path itself
    with pytest.raises(DataQualityError, match=f"at most {MAX_BANDS}"):
        segment_sweep(SweepLog(data=df), kind="chirp")


@pytest.mark.parametrize("suffix, declared", [(".mcap", "MCAP summary"), (".tdms", "TDMS index"),
                                              (".csv.gz", "decompressed")])
def test_declared_sizes_of_other_formats_are_checked(tmp_path, monkeypatch, suffix, declared):
    import pandas as pd

    from rigid.exceptions import DataQualityError
    from rigid.io import SweepLog, load_sweep, save_sweep

    if suffix == ".tdms":
        pytest.importorskip("nptdms")
    t = np.arange(20_000) / 1000.0
    df = pd.DataFrame({"t": t, "z": 1e-3 * np.sin(t), "p_a": 5e6 + t, "p_b": 5e6 - t})
    p = tmp_path / f"s{suffix}"
    save_sweep(SweepLog(data=df), p)
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "1M")  # 20000 x 4 x 64 B = 5.1 MB
    with pytest.raises(DataQualityError, match=declared):
        load_sweep(p)
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "none")
    assert load_sweep(p).n_samples == 20_000


def test_gzip_count_is_exact_over_members_and_stops_early(tmp_path):
    from rigid.io._budget import gzip_text_stats

    p = tmp_path / "m.csv.gz"
    rows = [b"1,2,3\n" * 1000, b"4,5,6\n" * 2500]
    p.write_bytes(b"".join(_gzip_member(r) for r in rows))
    assert gzip_text_stats(str(p), None, chunk=4096) == (6 * 3500, 3500, True)
    size, lines, complete = gzip_text_stats(str(p), 1500, chunk=4096)
    assert not complete and 1500 < lines < 3500

"""Large logs end to end: ``rigid analyze`` on a 10-min 1 kHz and a 1-h 2 kHz plant log.

The logs are simulated by the test (Parquet in a temporary folder, nothing committed).  The
analysis runs in a child process whose peak resident memory is measured
(``getrusage(RUSAGE_CHILDREN)`` in a small wrapper process, so nothing else is counted) and must
stay within 3x the log's float64 channel data; stage timings are printed (``pytest -s``).

The 1-h log takes several minutes on 2 cores: it runs only with ``RIGID_LARGE=1``.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from rigid.cli import rig_for
from rigid.io import SweepLog, rig_from_dict, save_sweep
from rigid.model import LinearChirp, SensorNoise, get_preset, simulate

MEMORY_FACTOR = 3.0

_WRAPPER = textwrap.dedent("""
    import json, resource, subprocess, sys, time
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "rigid.cli", *sys.argv[1:]], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
    print(json.dumps({"rc": r.returncode, "stdout": r.stdout, "stderr": r.stderr, "peak_bytes": peak, "wall_s": wall}))
""")


def _make_log(path: Path, *, duration_s: float, rate_hz: float) -> int:
    """Simulate the plant (heave sweep 1-7 Hz, 6 mm, with flows and noise); returns the data bytes."""
    osc = get_preset("plant")
    res = simulate(osc, LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=duration_s, stroke_m=0.006),
                   rate_hz=rate_hz, noise=SensorNoise(), seed=8)
    nbytes = int(res.table.shape[0] * res.table.shape[1] * 8)
    save_sweep(SweepLog(data=res.table, rig=rig_from_dict(rig_for(osc))), path)
    del res
    return nbytes


def _analyze_measured(log: Path, out: Path) -> dict:
    r = subprocess.run([sys.executable, "-c", _WRAPPER, "analyze", str(log), "--json", str(out), "-v"],
                       capture_output=True, text=True, timeout=3600)
    assert r.returncode == 0, r.stderr[-2000:]
    res = json.loads(r.stdout)
    assert res["rc"] == 0, res["stderr"][-2000:]
    m = re.search(r"stage times: (.*)", res["stdout"])
    res["stages"] = {k: float(v) for k, v in re.findall(r"(\w+) ([0-9.]+) s", m.group(1))} if m else {}
    return res


def _run_case(tmp_path: Path, *, duration_s: float, rate_hz: float, label: str) -> dict:
    log = tmp_path / f"{label}.parquet"
    t0 = time.perf_counter()
    nbytes = _make_log(log, duration_s=duration_s, rate_hz=rate_hz)
    t_sim = time.perf_counter() - t0
    res = _analyze_measured(log, tmp_path / f"{label}.json")
    ratio = res["peak_bytes"] / nbytes
    st = res["stages"]
    print(f"\n{label}: {duration_s:.0f} s at {rate_hz:.0f} Hz, channel data {nbytes / 2**20:.0f} MiB "
          f"(simulated + written in {t_sim:.1f} s); analyze wall {res['wall_s']:.1f} s, "
          f"peak RSS {res['peak_bytes'] / 2**20:.0f} MiB = {ratio:.2f}x the data; stages: "
          + ", ".join(f"{k} {v:.2f} s" for k, v in st.items())
          + f"; identify + output-error {st.get('identify', 0) + st.get('output_error', 0):.2f} s")
    report = json.loads((tmp_path / f"{label}.json").read_text())
    assert report["modes"]["mechanical"][0]["freq_hz"] is not None
    res["ratio"] = ratio
    return res


def test_ten_minute_log_end_to_end(tmp_path):
    res = _run_case(tmp_path, duration_s=600.0, rate_hz=1000.0, label="10min_1kHz")
    # a 10-min log is small against the interpreter and libraries: memory is checked on the 1-h log
    assert res["peak_bytes"] < 4 * 2**30


@pytest.mark.skipif(not os.environ.get("RIGID_LARGE"), reason="1 h at 2 kHz: several minutes and ~2 GiB; "
                    "set RIGID_LARGE=1")
def test_one_hour_2khz_log_within_3x_memory(tmp_path):
    """1 h at 2 kHz end to end (~2-3 min under load): completes, prints stage timings, memory within 3x
    (2.87x measured, 85 s)."""
    res = _run_case(tmp_path, duration_s=3600.0, rate_hz=2000.0, label="1h_2kHz")
    assert res["wall_s"] < 600
    assert res["ratio"] <= MEMORY_FACTOR, f"peak memory {res['ratio']:.2f}x the log's channel data"

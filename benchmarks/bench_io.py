"""Load throughput and peak memory of rigid.io per format, beside plain pandas/pyarrow.

Usage::

    python benchmarks/bench_io.py [--rows N] [--dir DIR]

Writes a synthetic 2-DoF log (12 channels, 2 kHz) as CSV, Parquet and MCAP (1000-sample blocks,
binary ``rigid-f64le`` as ``save_sweep`` writes them, and JSON), then loads each in a fresh subprocess and prints MB/s of float64 channel data (rows x 12 x 8
bytes), the ratio to the plain baseline (``pandas.read_csv``, ``pyarrow.parquet.read_table``) and
the peak memory growth of the load (max RSS minus RSS before the load) relative to the channel
data size, and the CPU time of the load (all threads; less sensitive to a loaded machine than the
wall time) with its ratio to the baseline's.  Each reader runs 3 times in a subprocess; baseline and rigid subprocesses alternate
``--rounds`` times and the fastest time (and the highest peak) is reported, with the median and range of
the per-round ratios (the figure to quote on a shared machine).  A script, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

__all__ = ["main"]

CHANNELS = 12


def _make(rows: int, d: str, formats: tuple[str, ...] = ("csv", "parquet", "mcap", "mcap-json")) -> dict[str, str]:
    import numpy as np
    import pandas as pd

    from rigid.io import check_sweep, save_sweep

    rng = np.random.default_rng(0)
    t = np.arange(rows) / 2000.0
    ph = 2 * np.pi * (1.0 * t + 3.0 * t**2 / t[-1])
    cols = {"t": t, "z_ref": 0.005 * np.sin(ph)}
    for s in ("left", "right"):
        cols[f"z_{s}"] = np.round(0.005 * np.sin(ph - 0.1) + 1e-6 * rng.standard_normal(rows), 7)
        for c in ("a", "b"):
            sign = 1 if c == "a" else -1
            cols[f"p_{s}_{c}"] = np.round(6e6 + sign * 4e5 * np.sin(ph) + 2e3 * rng.standard_normal(rows), 0)
            cols[f"q_{s}_{c}"] = np.round(sign * 1e-4 * np.cos(ph) + 1e-7 * rng.standard_normal(rows), 10)
    log = check_sweep(pd.DataFrame(cols))
    paths = {f: os.path.join(d, f"bench.{f}") for f in ("csv", "parquet", "mcap") if f in formats}
    for p in paths.values():
        save_sweep(log, p)
    if "mcap-json" in formats:
        paths["mcap-json"] = os.path.join(d, "bench-json.mcap")
        save_sweep(log, paths["mcap-json"], mcap_encoding="json")
    return paths


def _rss_kb(field: str) -> int:
    """Current (VmRSS) or peak (VmHWM) resident memory [kB] from /proc (Linux; 0 elsewhere)."""
    from rigid.bench import _status_kib

    return _status_kib(field) or 0


def _child(kind: str, path: str) -> None:
    import numpy as np  # noqa: F401  (imports before the baseline RSS)
    import pandas as pd
    import pyarrow.parquet as pq

    import rigid.io
    import rigid.io._csv
    import rigid.io._mcap
    import rigid.io._parquet

    best, best_cpu, peak = float("inf"), float("inf"), 0
    for _ in range(3):  # best of 3; the first run also pays one-off costs (lazy imports, page cache)
        rss0 = _rss_kb("VmRSS")
        try:  # reset the high-water mark so that earlier peaks do not hide this one
            with open("/proc/self/clear_refs", "w") as fh:
                fh.write("5")
        except OSError:
            pass
        ru0 = resource.getrusage(resource.RUSAGE_SELF)
        t0 = time.perf_counter()
        if kind == "pandas.read_csv":
            n = len(pd.read_csv(path))
        elif kind == "pyarrow.read_table":
            n = pq.read_table(path).num_rows
        else:
            n = rigid.io.load_sweep(path).n_samples
        best = min(best, time.perf_counter() - t0)
        ru1 = resource.getrusage(resource.RUSAGE_SELF)  # every thread's CPU time: robust to a loaded machine
        best_cpu = min(best_cpu, ru1.ru_utime - ru0.ru_utime + ru1.ru_stime - ru0.ru_stime)
        rss1 = _rss_kb("VmHWM") or resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        peak = max(peak, rss1 - rss0)
    print(json.dumps({"seconds": best, "cpu": best_cpu, "rows": n, "peak_kb": peak}))


def _run(kind: str, path: str) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", kind, path], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _spread(fmt: str, ratios: list[float]) -> str:
    """The ratio of each round (each side's best of 3 in its subprocess): median and range, the
    figure to quote on a shared machine."""
    import statistics

    return (f"{fmt:9s} ratio per round: median {statistics.median(ratios):.2f}, range {min(ratios):.2f}-"
            f"{max(ratios):.2f} over {len(ratios)} rounds")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--dir", default=None)
    ap.add_argument("--rounds", type=int, default=2,
                    help="alternate baseline and rigid subprocesses this often, keep the best (noisy machines)")
    ap.add_argument("--formats", default="csv,parquet,mcap,mcap-json",
                    help="comma-separated formats to measure (default all: csv,parquet,mcap,mcap-json)")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        _child(*a.child)
        return
    with tempfile.TemporaryDirectory(dir=a.dir) as d:
        t0 = time.perf_counter()
        paths = _make(a.rows, d, tuple(a.formats.split(",")))
        mb = a.rows * CHANNELS * 8 / 1e6
        print(f"{a.rows} rows x {CHANNELS} channels = {mb:.0f} MB of float64 channel data "
              f"(files written in {time.perf_counter() - t0:.0f} s)")
        for f, p in paths.items():
            print(f"  {f:8s} file {os.path.getsize(p) / 1e6:8.0f} MB")
        print(f"{'format':9s} {'reader':22s} {'s':>7s} {'MB/s':>7s} {'ratio':>6s} {'cpu s':>7s} {'cpu ratio':>9s} "
              f"{'peak/data':>9s}")
        for fmt, base in (("csv", "pandas.read_csv"), ("parquet", "pyarrow.read_table"), ("mcap", None),
                          ("mcap-json", None)):
            if fmt not in a.formats.split(","):
                continue
            kinds = ([base] if base else []) + ["rigid"]
            best: dict[str, dict] = {}
            per_round: list[dict[str, float]] = []
            for _ in range(max(a.rounds, 1)):  # interleaved: both see the same load drift
                per_round.append({})
                for k in kinds:
                    r = _run(k, paths[fmt])
                    per_round[-1][k] = r["seconds"]
                    if k not in best or r["seconds"] < best[k]["seconds"]:
                        best[k] = {**r, "peak_kb": max(r["peak_kb"], best.get(k, r)["peak_kb"]),
                                   "cpu": min(r["cpu"], best.get(k, r)["cpu"])}
                    else:
                        best[k]["cpu"] = min(best[k]["cpu"], r["cpu"])
            rows = [(k if k != "rigid" else "rigid.load_sweep", best[k]) for k in kinds]
            base_rate = base_cpu = None
            for name, r in rows:
                rate = mb / r["seconds"]
                base_rate = base_rate or rate
                base_cpu = base_cpu or r["cpu"]
                ratio = f"{rate / base_rate:6.2f}" if base else "   -  "
                cpu_ratio = f"{base_cpu / r['cpu']:9.2f}" if base else "      -  "
                print(f"{fmt:9s} {name:22s} {r['seconds']:7.2f} {rate:7.0f} {ratio} {r['cpu']:7.2f} {cpu_ratio} "
                      f"{r['peak_kb'] * 1024 / 1e6 / mb:9.2f}")
            if base and len(per_round) > 1:
                print(_spread(fmt, [r[base] / r["rigid"] for r in per_round]))


if __name__ == "__main__":
    main()

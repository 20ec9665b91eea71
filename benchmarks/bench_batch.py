"""Throughput of ``rigid batch``: logs per minute in the calling process (``workers=0``, what a
small batch gets by default), with 1 and 2 worker processes and on a Dask ``LocalCluster`` (2
worker processes on 127.0.0.1), each into a fresh SQLite database.

Usage::

    python benchmarks/bench_batch.py [--logs N] [--duration S] [--dir DIR] [--no-dask]

Writes N short plant heave sweeps (default 16 logs of 10 s at 500 Hz with flows and noise, as
Parquet), then runs :func:`rigid.history.run_batch` on them for each configuration and prints
wall time, logs per minute and the ratio to one worker.  The wall time includes starting the
workers (each loads numba's cached kernels once): with few logs that start-up weighs in.  A
script, not a test.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["main"]


def _write_logs(folder: Path, n: int, duration: float) -> list[Path]:
    from rigid.cli import rig_for
    from rigid.io import SweepLog, rig_from_dict, save_sweep
    from rigid.model import LinearChirp, SensorNoise, get_preset, simulate

    osc = get_preset("plant")
    rig = rig_for(osc)
    rig["rig"]["name"] = "bench rig"
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=duration, stroke_m=0.004)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for i in range(n):
        res = simulate(osc, exc, rate_hz=500.0, noise=SensorNoise(), seed=i)
        p = folder / f"log{i:03d}.parquet"
        save_sweep(SweepLog(data=res.table, rig=rig_from_dict(rig)), p)
        out.append(p)
    return out


def _cpu_s() -> float:
    """CPU seconds of this process and of its finished children (the worker processes)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=16)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--dir", default=None)
    ap.add_argument("--no-dask", action="store_true", help="leave out the Dask configuration")
    args = ap.parse_args(argv)
    from rigid.history import run_batch

    root = Path(args.dir or tempfile.mkdtemp(prefix="rigid-bench-batch-"))
    logs = _write_logs(root / "logs", args.logs, args.duration)
    print(f"{len(logs)} logs ({args.duration:g} s at 500 Hz, plant heave sweep with flows); "
          f"load average {' '.join(f'{x:.1f}' for x in os.getloadavg())}; {os.cpu_count()} cores")
    rows: list[tuple[str, float, float, float]] = []
    configs: list[tuple[str, dict]] = [("1 worker process", {"workers": 1}), ("in this process", {"workers": 0}),
                                       ("2 worker processes", {"workers": 2})]
    if not args.no_dask:
        configs.append(("Dask LocalCluster, 2 workers", {"workers": 2, "dask": "local"}))
    for label, kw in configs:
        db = root / f"bench-{len(rows)}.db"
        t0, c0 = time.perf_counter(), _cpu_s()
        s = run_batch([root / "logs"], db, progress=False, **kw)
        wall, cpu = time.perf_counter() - t0, _cpu_s() - c0
        assert s.analysed == len(logs), s.line()
        rows.append((label, wall, 60 * len(logs) / wall, cpu))
    print(f"{'configuration':<30} {'wall [s]':>9} {'logs/min':>9} {'vs 1 worker':>12} {'CPU [s]':>8}")
    for label, wall, rate, cpu in rows:
        print(f"{label:<30} {wall:9.1f} {rate:9.1f} {rate / rows[0][2]:11.2f}x {cpu:8.1f}")
    print(f"load average after: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The benchmark suite: each pipeline stage timed beside a plain baseline, in one run.

Run:  python benchmarks/suite.py [--quick] [--duration S]   (benchmarks/README.md)

| stage | rigid | baseline |
|---|---|---|
| load csv / parquet / mcap | ``rigid.io.load_sweep`` (validated, SI) | ``pandas.read_csv`` / ``pyarrow.parquet.read_table`` (mcap: none) |
| estimate | ``rigid.estimate.estimate_states`` (the analysis channels; kernels loaded by a first call on the log's 5-s head, timed as its own row) | filterpy ``KalmanFilter.batch_filter`` + ``rts_smoother`` on a 20 000-sample subset, scaled to the log and channels |
| identify | ``rigid.identify.identify`` | finite differences + one ``numpy.linalg.lstsq`` of the heave force balance |
| output-error | ``refine_from_identification`` | none |
| diagnose, report | ``diagnose``, ``build_report`` + ``render_html`` | none |
| simulate | ``rigid.model.simulate`` (Taylor, numba) | ``simulate_reference`` (``solve_ivp`` RK45, rtol 1e-6) on a 10-s window, scaled |

Peak memory is the growth of the process's peak resident set during the stage over its resident
set before it (Linux VmHWM, reset before each stage), in MiB and as a multiple of the log's
float64 channel data.
"""

from __future__ import annotations

import os
import tempfile
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from _machine import machine_line, peak_mib, reset_peak, rss_mib  # beside this file

__all__ = ["run_suite"]


def _timed(fn: Callable[[], Any]) -> tuple[Any, float, float]:
    """(result, wall [s], peak memory growth during the call [MiB])."""
    before = rss_mib()
    reset_peak()
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, max(peak_mib() - before, 0.0)


def _filterpy_estimate_s(z: np.ndarray, dt: float, n_sub: int = 20_000) -> float:
    """filterpy constant-acceleration KF + RTS on the first n_sub samples of one channel [s]."""
    from filterpy.kalman import KalmanFilter

    kf = KalmanFilter(dim_x=3, dim_z=1)
    kf.F = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    kf.H = np.array([[1.0, 0.0, 0.0]])
    kf.R *= 1e-12
    kf.Q = np.diag([0.0, 0.0, 1e-6])
    kf.x = np.array([z[0], 0.0, 0.0])
    zs = z[:n_sub]
    t0 = time.perf_counter()
    mu, cov, _, _ = kf.batch_filter(zs)
    kf.rts_smoother(mu, cov)
    return time.perf_counter() - t0


def _naive_identify(log) -> np.ndarray:  # noqa: ANN001
    """Finite-difference accelerations and one least squares of A (p_b - p_a) = m a + c v + k z + f0."""
    t = log.t
    dt = float(t[1] - t[0])
    rows, rhs = [], []
    for s in ("left", "right"):
        z = log.channel(f"z_{s}")
        v = np.gradient(z, dt)
        a = np.gradient(v, dt)
        f = 0.016 * (log.channel(f"p_{s}_b") - log.channel(f"p_{s}_a"))
        rows.append(np.stack([a, v, z, np.ones_like(z)], axis=1))
        rhs.append(f)
    coef, *_ = np.linalg.lstsq(np.concatenate(rows), np.concatenate(rhs), rcond=None)
    return coef


def _fmt_ratio(a: float, b: float | None) -> str:
    return f"{b / a:7.2f}x" if b else "      -"


def run_suite(*, duration_s: float = 600.0, quick: bool = False, rate_hz: float = 1000.0) -> list[dict]:
    """Run every stage and its baseline on a simulated plant log; print and return the rows."""
    import pandas as pd
    import pyarrow.parquet as pq

    from rigid.diagnose import diagnose
    from rigid.estimate import estimate_states
    from rigid.identify import identify
    from rigid.identify.refine import refine_from_identification
    from rigid.io import SweepLog, load_sweep, rig_from_dict, save_sweep
    from rigid.model import LinearChirp, SensorNoise, get_preset, simulate, simulate_reference
    from rigid.model.testrig import rig_tables
    from rigid.pipeline import ESTIMATE_CHANNELS
    from rigid.report import build_report, render_html

    print(machine_line())
    print(f"log: plant heave sweep 1-7 Hz, 6 mm, {duration_s:g} s at {rate_hz:g} Hz, with flows and noise")
    warnings.simplefilter("ignore")
    osc = get_preset("plant")
    rows: list[dict] = []

    def row(stage: str, t: float, base: float | None, peak: float, note: str = "") -> None:
        rows.append({"stage": stage, "rigid_s": t, "baseline_s": base, "peak_mib": peak, "note": note})

    simulate(osc, LinearChirp(f0_hz=1, f1_hz=7, duration_s=0.05, stroke_m=0.006))  # compile / cache load
    exc = LinearChirp(f0_hz=1, f1_hz=7, duration_s=duration_s, stroke_m=0.006)
    res, t_sim, pk = _timed(lambda: simulate(osc, exc, rate_hz=rate_hz, noise=SensorNoise(), seed=1))
    win = min(10.0, duration_s)
    short = LinearChirp(f0_hz=1, f1_hz=7, duration_s=win, stroke_m=0.006)
    t0 = time.perf_counter()
    simulate_reference(osc, short, rate_hz=rate_hz, rtol=1e-6)
    t_ivp = (time.perf_counter() - t0) * duration_s / win
    row("simulate", t_sim, t_ivp, pk, f"solve_ivp RK45 rtol 1e-6 on {win:g} s, scaled")
    data_mib = res.table.shape[0] * res.table.shape[1] * 8 / 2**20

    with tempfile.TemporaryDirectory(prefix="rigid-bench-") as d:
        rig = rig_from_dict(rig_tables(osc))
        paths = {}
        for fmt in ("csv", "parquet", "mcap"):
            p = os.path.join(d, f"bench.{fmt}")
            save_sweep(SweepLog(data=res.table, rig=rig), p)
            paths[fmt] = p
        del res
        base_fns = {"csv": lambda: pd.read_csv(paths["csv"]), "parquet": lambda: pq.read_table(paths["parquet"]),
                    "mcap": None}
        log = None
        for fmt, p in paths.items():
            lg, t_load, pk = _timed(lambda p=p: load_sweep(p))
            base = None
            if base_fns[fmt] is not None:
                _, base, _ = _timed(base_fns[fmt])
            row(f"load {fmt}", t_load, base, pk, f"{os.path.getsize(p) / 2**20:.0f} MiB file")
            log = lg if fmt == "parquet" else (log or lg)
        assert log is not None
        chans = ESTIMATE_CHANNELS(log)
        # the first call in a process loads numba's cached kernels: timed apart (once per
        # process, like the simulator's warm-up above), on the first 5 s of the log
        head = SweepLog(data=log.data.iloc[: int(5 * rate_hz)].reset_index(drop=True), rig=log.rig)
        _, t_first, _ = _timed(lambda: estimate_states(head, channels=chans))
        st, t_est, pk = _timed(lambda: estimate_states(log, channels=chans))
        n_sub = 20_000
        t_fp = _filterpy_estimate_s(log.channel("z_left"), log.dt_s, n_sub) * log.n_samples / n_sub * len(chans)
        row("estimate", t_est, t_fp, pk, f"filterpy KF+RTS, {n_sub} samples x1 channel scaled to {len(chans)}")
        row("estimate, first call", t_first, None, 0.0, "5-s head of the log, new process: loads the cached kernels")
        idn, t_id, pk = _timed(lambda: identify([log], states=[st]))
        _, t_naive, _ = _timed(lambda: _naive_identify(log))
        row("identify", t_id, t_naive, pk, "naive: finite differences + one lstsq (no errors, no modes)")
        oe, t_oe, pk = _timed(lambda: refine_from_identification(log, st, idn))
        row("output-error", t_oe, None, pk)
        modes = idn.modes_json()
        diag, t_dg, pk = _timed(lambda: diagnose(log, modes=modes))
        row("diagnose", t_dg, None, pk)

        def _report() -> None:
            rep = build_report([log], modes=modes, parameters=idn.parameters_json(),
                               fit=oe.fit_json() if oe is not None else {}, diagnosis=diag, generated=None)
            render_html(rep, [log], diag, path=os.path.join(d, "r.html"))

        _, t_rep, pk = _timed(_report)
        row("report (JSON + HTML)", t_rep, None, pk)

    print(f"channel data {data_mib:.0f} MiB (float64)")
    print(f"{'stage':<22}{'rigid [s]':>10}{'baseline [s]':>14}{'speed-up':>10}{'peak +MiB':>10}{'x data':>8}  baseline")
    for r in rows:
        b = r["baseline_s"]
        print(f"{r['stage']:<22}{r['rigid_s']:10.3f}{(f'{b:14.3f}' if b else '             -')}"
              f"{_fmt_ratio(r['rigid_s'], b):>10}{r['peak_mib']:10.0f}{r['peak_mib'] / data_mib:8.1f}  {r['note']}")
    ident = next(r["rigid_s"] for r in rows if r["stage"] == "identify")
    oe_s = next(r["rigid_s"] for r in rows if r["stage"] == "output-error")
    print(f"identify + output-error: {ident + oe_s:.2f} s (goal <= 5 s on a 10-min 1 kHz log)")
    return rows


def main(argv: list[str] | None = None) -> int:
    """``python benchmarks/suite.py [--quick] [--duration S]``."""
    import argparse

    ap = argparse.ArgumentParser(prog="python benchmarks/suite.py", description="rigid stage benchmarks beside baselines")
    ap.add_argument("--quick", action="store_true", help="a 60-s log instead of 10 minutes (about a minute in all)")
    ap.add_argument("--duration", type=float, default=None, help="log length [s] (default 600, --quick 60)")
    args = ap.parse_args(argv)
    duration = args.duration or (60.0 if args.quick else 600.0)
    run_suite(duration_s=duration, quick=args.quick)
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main())

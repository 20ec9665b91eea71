"""The benchmark suite: each pipeline stage timed beside a plain baseline, in one run.

Run::

    python -m rigid.bench [--quick] [--duration S] [--rate HZ] [--repeat N]

(``benchmarks/suite.py`` calls the same code; ``benchmarks/README.md`` has the figures.)

| stage | rigid | baseline |
|---|---|---|
| simulate | ``rigid.model.simulate`` (defaults; its truth table is built on first access, which this row does not make) | ``simulate_reference`` (``solve_ivp`` RK45) at the loosest rtol as accurate as rigid on a window, scaled |
| load csv / parquet / mcap | ``rigid.io.load_sweep`` (validated, SI, hashed; no speed goal: the figures are for information) | ``pandas.read_csv`` / ``pyarrow.parquet.read_table`` (mcap: none; MB/s in the note) |
| estimate | ``rigid.estimate.estimate_states`` (the analysis channels; kernels loaded by a first call on the log's 5-s head, timed as its own row) | filterpy ``KalmanFilter.batch_filter`` + ``rts_smoother`` on a subset of one channel, scaled to the log and channels |
| identify | ``rigid.identify.identify`` | finite differences + one ``numpy.linalg.lstsq`` of the heave force balance |
| output-error, diagnose, report | ``refine_from_identification``, ``diagnose``, ``build_report`` + ``render_html`` | none |

Peak memory is the growth of the process's peak resident set during the stage over its resident
set before it (Linux VmHWM, reset before each stage), in MiB and as a multiple of the log's
float64 channel data.  The run ends with one verdict line per goal (``MET``, ``NOT MET``, or
``SHORT LOG`` for a peak-memory goal missed by less than :data:`FIXED_MIB`: on a short log such a
growth is the libraries' fixed overhead, not a multiple of the data; run the default log).

Every baseline is a core dependency of rigid (pandas, pyarrow, filterpy, scipy).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from rigid.io import SweepLog
    import pandas as pd

    from rigid.model import Oscillator1DoF, Oscillator2DoF, SimResult

    Oscillator = Oscillator1DoF | Oscillator2DoF

__all__ = ["run_suite", "verdicts", "main", "Row", "Verdict", "machine_line", "reset_peak", "peak_mib", "rss_mib",
           "GOAL_ESTIMATE", "GOAL_SIMULATE", "GOAL_MEMORY", "FIXED_MIB"]

GOAL_ESTIMATE = 100.0  #: estimate: speed-up over filterpy
GOAL_SIMULATE = 5.0  #: simulate: speed-up over solve_ivp at equal accuracy
GOAL_MEMORY = 3.0  #: each stage: peak memory growth <= this multiple of the channel data
#: a peak-memory growth below this [MiB] that misses GOAL_MEMORY is reported as ``SHORT LOG``
FIXED_MIB = 64.0
#: solve_ivp rtol candidates (loosest first) for the equal-accuracy baseline
IVP_RTOLS = (1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9)
SIM_CHANNELS = ("z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b")


# -- machine and memory bookkeeping (Linux /proc; elsewhere: zeros / ru_maxrss) --------------
def machine_line() -> str:
    """CPU model, cores, load average, Python and numpy versions: one line."""
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        load = "?"
    return (f"machine: {cpu}, {os.cpu_count()} cores, load {load}; python {platform.python_version()}, "
            f"numpy {np.__version__}, {platform.system()} {platform.machine()}")


def reset_peak() -> None:
    """Reset the peak resident set size (VmHWM) of this process, where Linux allows it."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass


def _status_kib(field: str) -> int | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def peak_mib() -> float:
    """Peak resident set size [MiB] since the last :func:`reset_peak`."""
    kib = _status_kib("VmHWM")
    if kib is None:
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return kib / 1024.0


def rss_mib() -> float:
    """Current resident set size [MiB] (0 where /proc is missing)."""
    kib = _status_kib("VmRSS")
    return 0.0 if kib is None else kib / 1024.0


# -- rows and verdicts -----------------------------------------------------------------------
@dataclass
class Row:
    """One stage: rigid's wall time [s], the baseline's (None: none), peak growth [MiB]."""

    stage: str
    rigid_s: float
    baseline_s: float | None
    peak_mib: float
    note: str = ""
    goal: float | None = None  #: the speed-up goal against the baseline, if any
    memory: bool = True  #: whether the peak-memory goal applies (False: a row of fixed costs)


@dataclass
class Verdict:
    """One goal: what it is, the measured figure (text), and MET / NOT MET / SHORT LOG."""

    goal: str
    measured: str
    status: str

    def line(self) -> str:
        return f"verdict {self.status:<9} {self.goal}: {self.measured}"


def _timed(fn: Callable[[], Any]) -> tuple[Any, float, float]:
    """(result, wall [s], peak memory growth during the call [MiB])."""
    before = rss_mib()
    reset_peak()
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, max(peak_mib() - before, 0.0)


def _best(fn: Callable[[], Any], repeat: int) -> tuple[Any, float, float]:
    """Best wall of ``repeat`` calls; the peak growth is the largest seen."""
    out, best, peak = None, float("inf"), 0.0
    for _ in range(max(repeat, 1)):
        out, t, pk = _timed(fn)
        best, peak = min(best, t), max(peak, pk)
    return out, best, peak


def verdicts(rows: Sequence[Row], data_mib: float, *, sim_note: str = "") -> list[Verdict]:
    """One verdict per goal from the rows of :func:`run_suite` (none left out)."""
    out: list[Verdict] = []
    for r in rows:
        if r.goal is None or r.baseline_s is None:
            continue
        ratio = r.baseline_s / r.rigid_s
        extra = f" ({sim_note})" if r.stage == "simulate" and sim_note else ""
        out.append(Verdict(f"{r.stage} >= {r.goal:g}x faster than its baseline", f"{ratio:.2f}x{extra}",
                           "MET" if ratio >= r.goal else "NOT MET"))
    for r in rows:
        if not r.memory:
            continue
        mult = r.peak_mib / data_mib
        status = "MET" if mult <= GOAL_MEMORY else ("SHORT LOG" if r.peak_mib < FIXED_MIB else "NOT MET")
        more = (f"; under {FIXED_MIB:g} MiB on a {data_mib:.3g}-MiB log: fixed overhead, judge it on the default log"
                if status == "SHORT LOG" else "")
        out.append(Verdict(f"{r.stage} peak memory <= {GOAL_MEMORY:g}x the channel data",
                           f"+{r.peak_mib:.0f} MiB = {mult:.2f}x of {data_mib:.3g} MiB{more}", status))
    return out


# -- baselines -------------------------------------------------------------------------------
def _filterpy_estimate_s(z: np.ndarray, dt: float, n_sub: int) -> float:
    """filterpy constant-acceleration KF + RTS on the first ``n_sub`` samples of one channel [s]."""
    try:
        from filterpy.kalman import KalmanFilter
    except ImportError:  # a core dependency: only a broken install lacks it
        raise SystemExit("rigid.bench: the estimate baseline needs filterpy: pip install filterpy") from None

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


def _naive_identify(log: SweepLog) -> np.ndarray:
    """Finite-difference accelerations and one least squares of A (p_b - p_a) = m a + c v + k z + f0."""
    dt = float(log.t[1] - log.t[0])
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


def _rel_error(a: pd.DataFrame, ref: pd.DataFrame) -> float:
    """Largest relative RMS error of the displacements and pressures against ``ref``."""
    return max(float(np.sqrt(np.mean((a[c].to_numpy() - ref[c].to_numpy()) ** 2)) / np.std(ref[c].to_numpy()))
               for c in SIM_CHANNELS)


def _simulate_rows(osc: Oscillator, duration_s: float, rate_hz: float) -> tuple[Any, Row, str]:
    """rigid's simulator on the whole log; solve_ivp at equal accuracy on a window, scaled."""
    from rigid.model import LinearChirp, SensorNoise, simulate, simulate_reference

    simulate(osc, LinearChirp(f0_hz=1, f1_hz=7, duration_s=0.05, stroke_m=0.006))  # compile / cache load
    exc = LinearChirp(f0_hz=1, f1_hz=7, duration_s=duration_s, stroke_m=0.006)
    res, t_sim, pk = _timed(lambda: simulate(osc, exc, rate_hz=rate_hz, noise=SensorNoise(), seed=1))
    win = min(10.0, duration_s)
    short = LinearChirp(f0_hz=1, f1_hz=7, duration_s=win, stroke_m=0.006)
    ref = simulate_reference(osc, short, rate_hz=rate_hz, rtol=1e-11, ivp_method="DOP853").table
    err = _rel_error(simulate(osc, short, rate_hz=rate_hz).table, ref)
    rtol, t_ivp, err_ivp = IVP_RTOLS[-1], 0.0, float("nan")
    for r in IVP_RTOLS:  # the loosest rtol at least as accurate as rigid's default step
        t0 = time.perf_counter()
        tab = simulate_reference(osc, short, rate_hz=rate_hz, rtol=r).table
        rtol, t_ivp, err_ivp = r, time.perf_counter() - t0, _rel_error(tab, ref)
        if err_ivp <= err:
            break
    note = (f"rigid error {err:.1e}, solve_ivp RK45 rtol {rtol:g} error {err_ivp:.1e} "
            f"(vs DOP853 rtol 1e-11, {win:g}-s window, scaled)")
    row = Row("simulate", t_sim, t_ivp * duration_s / win, pk, note, goal=GOAL_SIMULATE)
    return res, row, f"rigid error {err:.1e}, solve_ivp rtol {rtol:g} error {err_ivp:.1e}"


def _load_rows(res: SimResult, osc: Oscillator, d: str, rate_hz: float, repeat: int) -> tuple[Any, list[Row]]:
    """Write the log in each format and time the loads beside their plain readers (no speed
    goal: the figures are for information; the peak-memory goal applies)."""
    import pandas as pd
    import pyarrow.parquet as pq

    from rigid.io import SweepLog, load_sweep, rig_from_dict, save_sweep
    from rigid.model.testrig import rig_tables

    rig = rig_from_dict(rig_tables(osc))
    head = res.table.iloc[: int(2 * rate_hz)].reset_index(drop=True)
    base_fns: dict[str, Callable[[str], Any] | None] = {"csv": pd.read_csv, "parquet": pq.read_table, "mcap": None}
    names = {"csv": "pandas.read_csv", "parquet": "pyarrow.read_table"}
    rows, log = [], None
    for fmt, base in base_fns.items():
        p, warm = os.path.join(d, f"bench.{fmt}"), os.path.join(d, f"warm.{fmt}")
        save_sweep(SweepLog(data=res.table, rig=rig), p)
        save_sweep(SweepLog(data=head, rig=rig), warm)
        os.sync()  # written back before the timing: the write-back of the file is no load's cost
        load_sweep(warm)  # the first load of a format imports its reader: not timed
        if base is not None:
            base(warm)
        lg, t_load, pk = _timed(partial(load_sweep, p))  # the peak: of the first timed load
        t_base: float | None = None
        for i in range(max(repeat, 1)):  # interleaved: both see the same load drift
            if base is not None:
                tb = _timed(partial(base, p))[1]
                t_base = tb if t_base is None else min(t_base, tb)
            if i > 0:
                t_load = min(t_load, _timed(partial(load_sweep, p))[1])
        mb = lg.n_samples * len(lg.channels) * 8 / 1e6
        note = (f"{os.path.getsize(p) / 2**20:.0f} MiB file; " + (f"baseline {names[fmt]}" if base else "no baseline")
                + f"; {mb / t_load:.0f} MB/s of channel data")
        rows.append(Row(f"load {fmt}", t_load, t_base, pk, note))
        log = lg if fmt == "parquet" else (log or lg)
        del lg
    return log, rows


def _analysis_rows(log: SweepLog, d: str, rate_hz: float) -> list[Row]:
    """estimate (beside filterpy), identify (beside the naive fit), output-error, diagnose, report."""
    from rigid.diagnose import diagnose
    from rigid.estimate import estimate_states
    from rigid.identify import identify
    from rigid.identify.refine import refine_from_identification
    from rigid.io import SweepLog
    from rigid.pipeline import ESTIMATE_CHANNELS
    from rigid.report import build_report, render_html

    rows: list[Row] = []
    chans = ESTIMATE_CHANNELS(log)
    # the first call in a process loads numba's cached kernels: a row of its own, on the log's head
    head = SweepLog(data=log.data.iloc[: int(5 * rate_hz)].reset_index(drop=True), rig=log.rig)
    _, t_first, _ = _timed(lambda: estimate_states(head, channels=chans))
    st, t_est, pk = _timed(lambda: estimate_states(log, channels=chans))
    n_sub = min(20_000, log.n_samples)
    t_fp = _filterpy_estimate_s(log.channel("z_left"), log.dt_s, n_sub) * log.n_samples / n_sub * len(chans)
    rows.append(Row("estimate", t_est, t_fp, pk, f"filterpy KF+RTS, {n_sub} samples x1 channel scaled to "
                    f"{len(chans)}", goal=GOAL_ESTIMATE))
    rows.append(Row("estimate, first call", t_first, None, 0.0, "5-s head, new process: loads the cached kernels",
                    memory=False))
    idn, t_id, pk = _timed(lambda: identify([log], states=[st]))
    _, t_naive, _ = _timed(lambda: _naive_identify(log))
    rows.append(Row("identify", t_id, t_naive, pk, "naive: finite differences + one lstsq (no errors, no modes)"))
    oe, t_oe, pk = _timed(lambda: refine_from_identification(log, st, idn))
    rows.append(Row("output-error", t_oe, None, pk))
    modes = idn.modes_json()
    diag, t_dg, pk = _timed(lambda: diagnose(log, modes=modes))
    rows.append(Row("diagnose", t_dg, None, pk))

    def _report() -> None:
        rep = build_report([log], modes=modes, parameters=idn.parameters_json(),
                           fit=oe.fit_json() if oe is not None else {}, diagnosis=diag, generated=None)
        render_html(rep, [log], diag, path=os.path.join(d, "r.html"))

    _, t_rep, pk = _timed(_report)
    rows.append(Row("report (JSON + HTML)", t_rep, None, pk))
    return rows


def _print_rows(rows: Sequence[Row], data_mib: float, out: Callable[[str], None]) -> None:
    out(f"{'stage':<22}{'rigid [s]':>10}{'baseline [s]':>14}{'speed-up':>10}{'peak +MiB':>10}{'x data':>8}  note")
    for r in rows:
        b = r.baseline_s
        ratio = f"{b / r.rigid_s:9.2f}x" if b else "         -"
        mult = f"{r.peak_mib / data_mib:8.2f}" if r.memory else "       -"
        out(f"{r.stage:<22}{r.rigid_s:10.3f}{(f'{b:14.3f}' if b else '             -')}{ratio}"
            f"{r.peak_mib:10.0f}{mult}  {r.note}")


def run_suite(*, duration_s: float = 1800.0, rate_hz: float = 1000.0, repeat: int = 3,
              out: Callable[[str], None] = print) -> tuple[list[Row], list[Verdict]]:
    """Run every stage and its baseline on a simulated plant log; print the table and verdicts.

    Parameters
    ----------
    duration_s, rate_hz : float
        The simulated log (plant heave sweep 1-7 Hz, 6 mm, with flows and sensor noise).
    repeat : int
        Loads and their baselines: best of this many (interleaved).
    out : callable
        Where the lines go (default ``print``).

    Returns
    -------
    (list of Row, list of Verdict)
    """
    from rigid.model import get_preset

    out(machine_line())
    out(f"log: plant heave sweep 1-7 Hz, 6 mm, {duration_s:g} s at {rate_hz:g} Hz, with flows and noise")
    warnings.simplefilter("ignore")
    osc = get_preset("plant")
    res, sim_row, sim_note = _simulate_rows(osc, duration_s, rate_hz)
    data_mib = res.table.shape[0] * res.table.shape[1] * 8 / 2**20
    with tempfile.TemporaryDirectory(prefix="rigid-bench-") as d:
        log, load_rows = _load_rows(res, osc, d, rate_hz, repeat)
        del res
        rows = [sim_row, *load_rows, *_analysis_rows(log, d, rate_hz)]
    out(f"channel data {data_mib:.1f} MiB (float64)")
    _print_rows(rows, data_mib, out)
    found = verdicts(rows, data_mib, sim_note=sim_note)
    for v in found:
        out(v.line())
    met = sum(v.status == "MET" for v in found)
    out(f"verdict summary: {met} of {len(found)} goals met"
        + (f", {sum(v.status == 'SHORT LOG' for v in found)} memory goals not judged on this short log"
           if any(v.status == "SHORT LOG" for v in found) else ""))
    return rows, found


def main(argv: list[str] | None = None, *, prog: str = "python -m rigid.bench") -> int:
    """``python -m rigid.bench [--quick] [--duration S] [--rate HZ] [--repeat N]``."""
    ap = argparse.ArgumentParser(prog=prog, description="rigid's stages timed beside plain baselines, with a "
                                 "verdict per performance goal")
    ap.add_argument("--quick", action="store_true", help="a 60-s log instead of 30 minutes (a minute or two)")
    ap.add_argument("--duration", type=float, default=None, help="log length [s] (default 1800, --quick 60)")
    ap.add_argument("--rate", type=float, default=1000.0, help="sample rate [Hz] (default 1000)")
    ap.add_argument("--repeat", type=int, default=3, help="loads: best of N (default 3)")
    args = ap.parse_args(argv)
    duration = args.duration or (60.0 if args.quick else 1800.0)
    if duration < 6.0 or args.rate < 100.0:
        ap.error("the log must be at least 6 s long at 100 Hz or more")
    run_suite(duration_s=duration, rate_hz=args.rate, repeat=args.repeat,
              out=lambda line: print(line, flush=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark rigid.estimate: fast path vs filterpy reference on a 600k-sample 2-DoF log.

Run:  python benchmarks/bench_estimate.py [--samples 600000] [--ref-samples 20000] [--repeat 3]

The log is the plant preset's 1-7 Hz heave chirp (rigid.model) at 1 kHz with sensor noise and
flows, 10 channels.  The fast path runs on all channels and all samples, with the noise
learned from the data (maximum likelihood) and with the noise given, serially
(``RIGID_ESTIMATE_THREADS=1``) and with the default channel threads; best of ``--repeat``
wall times, with the process CPU time of the same runs (on a loaded machine the CPU time is
the steadier figure).  Per channel: the smoother (noise given) and the noise MLE alone.
filterpy is far too slow for 600k samples x 10 channels (about 1.5 min per channel); it is
timed in the same run on the first ``--ref-samples`` samples of each channel and scaled
linearly (its cost is linear in n), and its answer on that subset is compared with the fast
path's on the same subset.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np


def _best(fn, repeat: int) -> tuple[float, float]:
    """Best wall time and the CPU time of that run [s]."""
    best = (np.inf, np.inf)
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        w, c = time.perf_counter() - t0, time.process_time() - c0
        if w < best[0]:
            best = (w, c)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=600_000)
    ap.add_argument("--ref-samples", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    from rigid.estimate import estimate_noise, estimate_states, smooth_channel
    from rigid.estimate.states import _n_workers
    from rigid.io import SweepLog
    from rigid.model import LinearChirp, SensorNoise, get_preset, simulate

    rate = 1000.0
    duration = args.samples / rate
    t0 = time.perf_counter()
    res = simulate(get_preset("plant"), LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=duration,
                                                    stroke_m=0.006),
                   mode="heave", rate_hz=rate, noise=SensorNoise(), seed=0, flows=True)
    log = SweepLog(data=res.table.iloc[: args.samples].reset_index(drop=True))
    print(f"simulated {log.n_samples} samples x {len(log.channels) - 2} channels "
          f"in {time.perf_counter() - t0:.1f} s")
    warnings.simplefilter("ignore")
    rep = args.repeat

    estimate_states(SweepLog(data=log.data.iloc[:5000]))  # warm-up (imports, numba cache)
    est = estimate_states(log)
    chans = est.channels
    nch = len(chans)
    noise = {ch: (est[ch].noise.r, est[ch].noise.q) for ch in chans}
    env0 = os.environ.get("RIGID_ESTIMATE_THREADS")
    timings = {}
    for label, threads in (("serial", "1"), ("threads", env0 or "")):
        if threads:
            os.environ["RIGID_ESTIMATE_THREADS"] = threads
        else:
            os.environ.pop("RIGID_ESTIMATE_THREADS", None)
        nw = _n_workers(nch)
        timings[label, "ml"] = _best(lambda: estimate_states(log), rep)
        timings[label, "given"] = _best(lambda: estimate_states(log, noise=noise), rep)
        sub4 = ["z_left", "z_right", "p_left_a", "p_left_b"]
        timings[label, "4ch"] = _best(lambda: estimate_states(log, channels=sub4), rep)
        print(f"[{label}, {nw} worker(s)] best of {rep} (wall / process CPU):")
        for key, what in (("ml", f"all {nch} channels, noise by ML"),
                          ("given", f"all {nch} channels, noise given"),
                          ("4ch", "z_left, z_right, p_left_a, p_left_b, noise by ML")):
            w, c = timings[label, key]
            print(f"  fast path, {what:<48s}: {w:.3f} s / {c:.3f} s")
    if env0 is None:
        os.environ.pop("RIGID_ESTIMATE_THREADS", None)
    else:
        os.environ["RIGID_ESTIMATE_THREADS"] = env0

    print(f"per channel, serial, best of {rep} (wall):  smoother (noise given) | noise MLE")
    dt = log.dt_s
    for ch in chans:
        y = log.channel(ch)
        t_s = _best(lambda: smooth_channel(y, dt, name=ch, noise=noise[ch]), rep)[0]
        t_n = _best(lambda: estimate_noise(y, dt, channel=ch), rep)[0]
        print(f"  {ch:10s} {1e3 * t_s:7.1f} ms | {1e3 * t_n:6.1f} ms")

    sub = SweepLog(data=log.data.iloc[: args.ref_samples].reset_index(drop=True))
    t0 = time.perf_counter()
    ref = estimate_states(sub, noise=noise, fast=False)
    t_ref_sub = time.perf_counter() - t0
    fast_sub = estimate_states(sub, noise=noise, fast=True)
    t_ref = t_ref_sub * log.n_samples / sub.n_samples
    err = 0.0
    for ch in ref.channels:
        for i in range(ref[ch].n_states):
            a, b = fast_sub[ch].derivative(i), ref[ch].derivative(i)
            scale = np.max(np.abs(b - b.mean())) if i == 0 else np.max(np.abs(b))
            err = max(err, float(np.max(np.abs(a - b)) / scale))
    print(f"filterpy reference on {sub.n_samples} samples x {nch} channels: {t_ref_sub:.2f} s "
          f"-> scaled to {log.n_samples}: {t_ref:.1f} s (not run in full: too slow)")
    print(f"max relative difference fast vs filterpy (states, all channels): {err:.2e}")
    best_ml = min(timings["serial", "ml"][0], timings["threads", "ml"][0])
    best_given = min(timings["serial", "given"][0], timings["threads", "given"][0])
    print(f"speed-up vs filterpy (noise given, like for like): {t_ref / best_given:.0f}x; "
          f"including the noise ML: {t_ref / best_ml:.0f}x "
          f"(serial: {t_ref / timings['serial', 'given'][0]:.0f}x / "
          f"{t_ref / timings['serial', 'ml'][0]:.0f}x)")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {os.cpu_count()} CPUs, load average {load:.2f}, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    goal = "met" if best_ml < 1.0 and t_ref / best_ml >= 100 else "NOT met"
    print(f"goal (>= 100x and < 1 s for all channels, noise by ML): {goal}")


if __name__ == "__main__":
    main()

"""Benchmark rigid.estimate: fast path vs filterpy reference on a 600k-sample 2-DoF log.

Run:  python benchmarks/bench_estimate.py [--samples 600000] [--ref-samples 20000]

The log is the plant preset's 1-7 Hz heave chirp (rigid.model) at 1 kHz with sensor noise and
flows, 10 channels.  The fast path runs on all channels and all samples, once with the noise
learned from the data (maximum likelihood) and once with the noise given.  filterpy is far too
slow for 600k samples x 10 channels (about 1.5 min per channel); it is timed on the first
``--ref-samples`` samples of each channel and scaled linearly (its cost is linear in n), and
its answer on that subset is compared with the fast path's on the same subset.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=600_000)
    ap.add_argument("--ref-samples", type=int, default=20_000)
    args = ap.parse_args()

    from rigid.estimate import estimate_states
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

    estimate_states(SweepLog(data=log.data.iloc[:5000]))  # warm-up (imports, caches)
    t0 = time.perf_counter()
    est = estimate_states(log)
    t_fast = time.perf_counter() - t0
    noise = {ch: (est[ch].noise.r, est[ch].noise.q) for ch in est.channels}
    t0 = time.perf_counter()
    estimate_states(log, noise=noise)
    t_fast_known = time.perf_counter() - t0
    nch = len(est.channels)
    print(f"fast path, all {nch} channels, noise by ML : {t_fast:.3f} s")
    print(f"fast path, all {nch} channels, noise given : {t_fast_known:.3f} s")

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
    print(f"speed-up (noise given, like for like): {t_ref / t_fast_known:.0f}x; "
          f"including the noise ML: {t_ref / t_fast:.0f}x")
    import os

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {os.cpu_count()} CPUs, load average {load:.2f}, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')} "
          "(on a loaded machine, threaded BLAS on small arrays costs 2x here; try =1)")
    goal = "met" if t_fast < 1.0 and t_ref / t_fast >= 100 else "NOT met"
    print(f"goal (>= 100x and < 1 s for all channels, noise by ML): {goal}")


if __name__ == "__main__":
    main()

"""Benchmark of ``rigid.identify`` end to end on a long log.

A 10-min, 1 kHz, 2-DoF plant heave sweep with flow channels is simulated (not timed), then
identified; the time of each stage is printed (state estimation, prepare, mechanics,
hydraulics, peaks, modes) as ``identify`` records it in ``Identification.timings_s``.
Goal: <= 5 s wall on a 2-core machine including the output-error refinement
(not part of this benchmark; leave about 1.5 s for it), so <= 3.5 s here.

Run:  python benchmarks/bench_identify.py [--duration 600] [--rate 1000] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

from rigid.cli import rig_for
from rigid.identify import identify
from rigid.io import Source, SweepLog, rig_from_dict
from rigid.model import LinearChirp, SensorNoise, get_preset, simulate


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    osc = get_preset("plant")
    t0 = time.perf_counter()
    res = simulate(osc, LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=a.duration, stroke_m=0.006),
                   rate_hz=a.rate, noise=SensorNoise(), seed=1, flows=True)
    log = SweepLog(data=res.table, rig=rig_from_dict(rig_for(osc)), source=Source(path="bench_heave.csv"))
    print(f"log: {log.n_samples} samples x {len(log.channels)} channels, {a.duration:.0f} s at {a.rate:.0f} Hz "
          f"(simulated in {time.perf_counter() - t0:.1f} s)")
    print(f"machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; "
          f"OMP/MKL/OPENBLAS threads: {os.environ.get('OMP_NUM_THREADS', '-')}/"
          f"{os.environ.get('MKL_NUM_THREADS', '-')}/{os.environ.get('OPENBLAS_NUM_THREADS', '-')}")
    best = None
    for i in range(a.repeat):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t = time.perf_counter()
            idn = identify(log)
            wall = time.perf_counter() - t
        stages = dict(idn.timings_s)
        print(f"run {i + 1}: total {wall:.2f} s  " + "  ".join(f"{k} {v:.2f}" for k, v in stages.items()))
        if best is None or wall < best[0]:
            best = (wall, stages, idn)
    wall, stages, idn = best
    print("\nbest run, per stage [s]:")
    for k, v in stages.items():
        print(f"  {k:18s} {v:6.2f}")
    print(f"  {'total':18s} {wall:6.2f}   (goal without output error: <= 3.5 s)")
    m = {f"{m_.kind} {m_.dof}": m_.freq_hz for ms in idn.modes.values() for m_ in ms}
    print("modes:", ", ".join(f"{k} {v:.3f} Hz" if v else f"{k} -" for k, v in m.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

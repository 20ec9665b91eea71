"""Benchmark of ``rigid.identify`` end to end on a long log.

Two modes:

- default: a 10-min, 1 kHz, 2-DoF plant heave sweep with flow channels is simulated (not
  timed), then identified; the time of each stage is printed (state estimation, prepare,
  mechanics, hydraulics, peaks, modes) as ``identify`` records it in
  ``Identification.timings_s``.  Goal: <= 5 s wall on a 2-core machine including the
  output-error refinement (not part of this benchmark; leave about 1.5 s for it), so <= 3.5 s
  here.
- ``--log PATH``: a logged file (with its rig embedded or beside it) is loaded and its states
  estimated as ``rigid analyze`` does (not timed), then ``identify`` alone is timed: wall and
  CPU time, the stage breakdown, and with ``--profile N`` the N functions of longest
  cumulative time (cProfile).

``--dump FILE`` writes every identified number (parameters, modes, the mechanics fit's values
and covariance, peaks) of the best run as JSON; ``--compare FILE`` prints the largest relative
difference of this run's numbers against such a dump (a rewrite that must leave the results
unchanged is checked this way).

Run:  python benchmarks/bench_identify.py [--duration 600] [--rate 1000] [--repeat 2]
      python benchmarks/bench_identify.py --log plant-600s-1000hz.parquet --profile 40
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import time
import warnings
from typing import Any


def _simulated(duration_s: float, rate_hz: float) -> Any:
    from rigid.cli import rig_for
    from rigid.io import Source, SweepLog, rig_from_dict
    from rigid.model import LinearChirp, SensorNoise, get_preset, simulate

    osc = get_preset("plant")
    t0 = time.perf_counter()
    res = simulate(osc, LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=duration_s, stroke_m=0.006),
                   rate_hz=rate_hz, noise=SensorNoise(), seed=1, flows=True)
    log = SweepLog(data=res.table, rig=rig_from_dict(rig_for(osc)), source=Source(path="bench_heave.csv"))
    print(f"log: {log.n_samples} samples x {len(log.channels)} channels, {duration_s:.0f} s at {rate_hz:.0f} Hz "
          f"(simulated in {time.perf_counter() - t0:.1f} s)")
    return log


def _loaded(path: str) -> tuple[Any, Any]:
    from rigid.estimate import estimate_states
    from rigid.io import load_sweep
    from rigid.pipeline import ESTIMATE_CHANNELS, WHITENESS_TOL

    t0 = time.perf_counter()
    log = load_sweep(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        st = estimate_states(log, channels=ESTIMATE_CHANNELS(log), whiteness_tol=WHITENESS_TOL)
    print(f"log: {path}: {log.n_samples} samples x {len(log.channels)} channels at {log.rate_hz:.0f} Hz "
          f"(loaded and estimated in {time.perf_counter() - t0:.1f} s)")
    return log, st


def numbers(idn: Any) -> dict[str, float]:
    """Every identified number of ``idn``, flat (name -> value; None as NaN)."""
    out: dict[str, float] = {}

    def put(k: str, v: Any) -> None:
        out[k] = float("nan") if v is None else float(v)

    for k, p in idn.parameters.items():
        put(f"param {k}", p.value)
        put(f"param {k} std", p.std)
    for kind, ms in idn.modes.to_json().items():
        for i, m in enumerate(ms):
            for f in ("freq_hz", "freq_std_hz", "damping_ratio"):
                put(f"mode {kind} {i} {f}", m.get(f))
    fit = idn.mechanics.fit
    for i, n in enumerate(fit.names):
        put(f"fit {n}", fit.values[i])
        for j in range(i, len(fit.names)):
            put(f"cov {n} {fit.names[j]}", fit.cov[i, j])
    put("fit cond", fit.cond)
    put("fit rms", fit.rms_residual)
    put("smoothing", idn.mechanics.smoothing_m_s)
    for i, pk in enumerate(idn.peaks):
        put(f"peak {i} freq", pk.freq_hz)
        put(f"peak {i} std", pk.freq_std_hz)
    for side, h in idn.hydraulics.items():
        for i, n in enumerate(h.fit.names):
            put(f"hyd {side} {n}", h.fit.values[i])
            put(f"hyd {side} {n} std", math.sqrt(max(h.fit.cov[i, i], 0.0)))
    out["notes"] = float(len(idn.notes))
    return out


def compare(now: dict[str, float], ref: dict[str, float]) -> tuple[float, str]:
    """Largest relative difference (covariances: relative to sqrt(var_i var_j)) and its key."""
    worst, key = 0.0, ""
    for k in sorted(set(now) | set(ref)):
        a, b = now.get(k, float("inf")), ref.get(k, float("inf"))
        if math.isnan(a) and math.isnan(b):
            continue
        if k.startswith("cov "):
            _, i, j = k.split(" ")
            den = math.sqrt(abs(ref.get(f"cov {i} {i}", 0.0) * ref.get(f"cov {j} {j}", 0.0)))
        else:
            den = abs(b)
        d = abs(a - b) / den if den > 0 else (0.0 if a == b else float("inf"))
        if not d <= worst:
            worst, key = d, k
    return worst, key


def _profile(log: Any, st: Any, top: int) -> None:
    import cProfile
    import pstats

    from rigid.identify import identify

    pr = cProfile.Profile()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pr.enable()
        identify([log], states=[st])
        pr.disable()
    pstats.Stats(pr).sort_stats("cumulative").print_stats(top)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--log", help="identify this log file (states estimated first, not timed)")
    ap.add_argument("--profile", type=int, default=0, metavar="N", help="print the N costliest functions")
    ap.add_argument("--dump", help="write every identified number to this JSON file")
    ap.add_argument("--compare", help="largest relative difference against a --dump file")
    a = ap.parse_args()
    from rigid.identify import identify

    if a.log:
        log, st = _loaded(a.log)
        states = [st]
    else:
        log, states = _simulated(a.duration, a.rate), None
    print(f"machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; "
          f"OMP/MKL/OPENBLAS threads: {os.environ.get('OMP_NUM_THREADS', '-')}/"
          f"{os.environ.get('MKL_NUM_THREADS', '-')}/{os.environ.get('OPENBLAS_NUM_THREADS', '-')}")
    best = None
    for i in range(a.repeat):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ru0 = resource.getrusage(resource.RUSAGE_SELF)
            t = time.perf_counter()
            idn = identify([log], states=states)
            wall = time.perf_counter() - t
            ru1 = resource.getrusage(resource.RUSAGE_SELF)
        cpu = ru1.ru_utime - ru0.ru_utime + ru1.ru_stime - ru0.ru_stime
        stages = dict(idn.timings_s)
        print(f"run {i + 1}: total {wall:.2f} s (CPU {cpu:.2f} s)  " + "  ".join(f"{k} {v:.2f}" for k, v in stages.items()))
        if best is None or wall < best[0]:
            best = (wall, stages, idn, cpu)
    wall, stages, idn, cpu = best
    print("\nbest run, per stage [s]:")
    for k, v in stages.items():
        print(f"  {k:18s} {v:6.2f}")
    print(f"  {'total':18s} {wall:6.2f}   CPU {cpu:.2f} s" + ("" if a.log else "   (goal without output error: <= 3.5 s)"))
    print(f"peak RSS of the process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    m = {f"{m_.kind} {m_.dof}": m_.freq_hz for ms in idn.modes.values() for m_ in ms}
    print("modes:", ", ".join(f"{k} {v:.3f} Hz" if v else f"{k} -" for k, v in m.items()))
    nums = numbers(idn)
    if a.dump:
        with open(a.dump, "w") as fh:
            json.dump(nums, fh, indent=0, sort_keys=True)
    if a.compare:
        with open(a.compare) as fh:
            worst, key = compare(nums, json.load(fh))
        print(f"largest relative difference against {a.compare}: {worst:.3g} ({key})")
    if a.profile:
        _profile(log, states[0] if states else None, a.profile) if states else print("--profile needs --log")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

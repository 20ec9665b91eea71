"""Simulator speed: simulated seconds per wall second for 60 s of the 2-DoF plant sweep.

Runs the Taylor-series simulator (order 3) at the step that gives 1e-4 relative accuracy,
measures that accuracy against solve_ivp (RK45, rtol 1e-10) on the first 10 s, and times
scipy's solve_ivp (RK45, rtol 1e-6) on the same ODE in the same process.  Not a test.

    python benchmarks/bench_simulate.py [--duration 60]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _rel(a, b, chs):  # noqa: ANN001, ANN202
    return max(float(np.sqrt(np.mean((a[c] - b[c]) ** 2)) / np.std(b[c])) for c in chs)


def run(duration_s: float = 60.0, *, quiet: bool = False) -> dict:
    from rigid.model import LinearChirp, get_preset, simulate, simulate_reference

    osc = get_preset("plant")
    chs = ["z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b"]
    out: dict = {}
    t0 = time.perf_counter()
    simulate(osc, LinearChirp(f0_hz=1, f1_hz=7, duration_s=0.01, stroke_m=0.006))
    out["first_call_s"] = time.perf_counter() - t0  # compile, or load from numba's disk cache
    short = LinearChirp(f0_hz=1, f1_hz=7, duration_s=10.0, stroke_m=0.006)
    ref = simulate_reference(osc, short, rtol=1e-10).table
    acc = {}
    for dt in (1e-4, 1.25e-4, 2e-4):
        acc[dt] = _rel(simulate(osc, short, dt_s=dt).table, ref, chs)
    dt = max([d for d, e in acc.items() if e <= 1e-4], default=1e-4)
    out["accuracy_by_dt"] = acc
    out["dt_s"] = dt
    exc = LinearChirp(f0_hz=1, f1_hz=7, duration_s=duration_s, stroke_m=0.006)
    walls = []
    for _ in range(3):
        res = simulate(osc, exc, dt_s=dt)
        walls.append(res.settings["wall_s"])
    out["taylor_wall_s"] = min(walls)
    rk = simulate(osc, exc, method="rk4", dt_s=2e-4)
    out["rk4_wall_s"] = rk.settings["wall_s"]
    t0 = time.perf_counter()
    simulate_reference(osc, exc, rtol=1e-6)
    out["solve_ivp_wall_s"] = time.perf_counter() - t0
    out["solve_ivp_accuracy"] = _rel(simulate_reference(osc, short, rtol=1e-6).table, ref, chs)
    out["duration_s"] = duration_s
    if not quiet:
        print(f"first call (compile or cache load): {out['first_call_s']:.2f} s")
        for d, e in acc.items():
            print(f"  order 3, dt = {d * 1e3:.3g} ms: relative RMS error {e:.2e}")
        print(f"step for 1e-4 relative accuracy: {dt * 1e3:.3g} ms")
        rt = duration_s / out["taylor_wall_s"]
        print(f"Taylor order 3: {duration_s:g} s simulated in {out['taylor_wall_s']:.3f} s -> {rt:.0f}x real time")
        print(f"RK4 at 0.2 ms: {out['rk4_wall_s']:.3f} s ({duration_s / out['rk4_wall_s']:.0f}x real time)")
        print(f"solve_ivp RK45 rtol 1e-6: {out['solve_ivp_wall_s']:.3f} s "
              f"({duration_s / out['solve_ivp_wall_s']:.0f}x real time, error {out['solve_ivp_accuracy']:.1e}) -> "
              f"Taylor is {out['solve_ivp_wall_s'] / out['taylor_wall_s']:.1f}x faster")
        print("goal: >= 500x real time and >= 5x faster than solve_ivp")
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=60.0)
    run(ap.parse_args().duration)

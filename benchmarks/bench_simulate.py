"""Simulator speed at equal accuracy: 2-DoF plant sweep, specialised kernel vs generic vs solve_ivp.

Accuracy is the largest relative RMS error over the displacement and pressure channels on a
10-s window of the 1-7 Hz plant sweep, against a tight reference (``solve_ivp`` DOP853,
rtol 1e-11).  The Taylor step (order 3, and order 4) is the largest that reaches 1e-4;
``solve_ivp`` (RK45) gets the loosest rtol that reaches the same accuracy.  All three are timed
in this process, side by side, best of N, CPU time (``time.process_time``): on a loaded
machine compare the ratios, not the seconds.  Not a test.

    python benchmarks/bench_simulate.py [--duration 60] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

CHANNELS = ["z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b"]
GOAL = 1e-4


def _rel(a, b) -> float:  # noqa: ANN001
    return max(float(np.sqrt(np.mean((a[c] - b[c]) ** 2)) / np.std(b[c])) for c in CHANNELS)


def _cpu(fn, repeat: int) -> float:  # noqa: ANN001
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def run(duration_s: float = 60.0, *, repeat: int = 3, quiet: bool = False) -> dict:
    from rigid.model import LinearChirp, get_preset, simulate, simulate_reference

    osc = get_preset("plant")
    out: dict = {"duration_s": duration_s}
    t0 = time.perf_counter()
    for kernel in ("fast", "generic"):
        simulate(osc, LinearChirp(f0_hz=1, f1_hz=7, duration_s=0.01, stroke_m=0.006), kernel=kernel)
        simulate(osc, LinearChirp(f0_hz=1, f1_hz=7, duration_s=0.01, stroke_m=0.006), method="rk4", kernel=kernel)
    out["first_call_s"] = time.perf_counter() - t0  # compile, or load from numba's disk cache
    short = LinearChirp(f0_hz=1, f1_hz=7, duration_s=10.0, stroke_m=0.006)
    ref = simulate_reference(osc, short, rtol=1e-11, ivp_method="DOP853").table
    steps = {}
    for order, dts in ((3, (1e-4, 1.25e-4, 2e-4)), (4, (1.25e-4, 2e-4, 2.5e-4))):
        acc = {dt: _rel(simulate(osc, short, order=order, dt_s=dt).table, ref) for dt in dts}
        out[f"order{order}_accuracy"] = acc
        steps[order] = max([d for d, e in acc.items() if e <= GOAL], default=min(dts))
    rk_acc = {dt: _rel(simulate(osc, short, method="rk4", dt_s=dt).table, ref) for dt in (1e-4, 2e-4)}
    out["rk4_accuracy"] = rk_acc
    rk_dt = max([d for d, e in rk_acc.items() if e <= GOAL], default=1e-4)
    ivp_acc = {r: _rel(simulate_reference(osc, short, rtol=r).table, ref) for r in (1e-6, 1e-7, 1e-8)}
    out["solve_ivp_accuracy"] = ivp_acc
    rtol = max([r for r, e in ivp_acc.items() if e <= GOAL], default=1e-8)
    out.update(steps=steps, rk4_dt=rk_dt, solve_ivp_rtol=rtol)
    # side by side on the 10-s window at equal accuracy ...
    w = {}
    for order, dt in steps.items():
        for kernel in ("fast", "generic"):
            w[(order, kernel)] = _cpu(lambda: simulate(osc, short, order=order, dt_s=dt, kernel=kernel), repeat)
    for kernel in ("fast", "generic"):
        w[("rk4", kernel)] = _cpu(lambda: simulate(osc, short, method="rk4", dt_s=rk_dt, kernel=kernel), repeat)
    w["ivp"] = _cpu(lambda: simulate_reference(osc, short, rtol=rtol), max(1, repeat - 1))
    out["cpu_10s"] = w
    # ... and the full sweep with the fastest Taylor setting
    best = min(steps, key=lambda o: w[(o, "fast")])
    exc = LinearChirp(f0_hz=1, f1_hz=7, duration_s=duration_s, stroke_m=0.006)
    out["full_cpu_s"] = _cpu(lambda: simulate(osc, exc, order=best, dt_s=steps[best], kernel="fast"), repeat)
    out["full_order"] = best
    if not quiet:
        _print(out, w, steps, rk_dt, rtol, best)
    return out


def _print(out: dict, w: dict, steps: dict, rk_dt: float, rtol: float, best: int) -> None:
    print(f"first calls (compile or cache load): {out['first_call_s']:.2f} s")
    for order in steps:
        for d, e in out[f"order{order}_accuracy"].items():
            print(f"  Taylor order {order}, dt = {d * 1e3:.3g} ms: relative RMS error {e:.2e}")
    for d, e in out["rk4_accuracy"].items():
        print(f"  RK4, dt = {d * 1e3:.3g} ms: relative RMS error {e:.2e}")
    for r, e in out["solve_ivp_accuracy"].items():
        print(f"  solve_ivp RK45 rtol {r:.0e}: relative RMS error {e:.2e}")
    print(f"equal accuracy (<= {GOAL:.0e} against DOP853 rtol 1e-11), CPU s for 10 s simulated (best of N):")
    ivp = w["ivp"]
    for order, dt in steps.items():
        f, g = w[(order, "fast")], w[(order, "generic")]
        print(f"  Taylor {order} dt {dt * 1e3:.3g} ms: fast {f:.3f} s ({10 / f:.0f}x real time, "
              f"{f / (10 / dt) * 1e6:.3f} us/step), generic {g:.3f} s; fast/generic {g / f:.2f}x, "
              f"vs solve_ivp {ivp / f:.1f}x")
    f, g = w[("rk4", "fast")], w[("rk4", "generic")]
    print(f"  RK4 dt {rk_dt * 1e3:.3g} ms: fast {f:.3f} s ({f / (10 / rk_dt) * 1e6:.3f} us/step), generic {g:.3f} s "
          f"({g / (10 / rk_dt) * 1e6:.3f} us/step); fast/generic {g / f:.2f}x, vs solve_ivp {ivp / f:.1f}x")
    print(f"  solve_ivp RK45 rtol {rtol:.0e}: {ivp:.3f} s ({10 / ivp:.0f}x real time)")
    d = out["duration_s"]
    print(f"full sweep, fast Taylor {best} dt {steps[best] * 1e3:.3g} ms: {d:g} s simulated in {out['full_cpu_s']:.3f} s "
          f"CPU -> {d / out['full_cpu_s']:.0f}x real time")
    print("goal: >= 500x real time and >= 5x solve_ivp at equal accuracy")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    run(a.duration, repeat=a.repeat)

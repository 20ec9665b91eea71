"""Simulator speed at equal accuracy: 2-DoF plant sweep, specialised kernel vs generic vs solve_ivp.

Accuracy is the largest relative RMS error over the displacement and pressure channels on a
10-s window of the 1-7 Hz plant sweep, against a tight reference (``solve_ivp`` DOP853,
rtol 1e-11).  The Taylor step (order 3, and order 4) and the RK4 step are the largest of the
candidates that reach 1e-4; ``solve_ivp`` (RK45) gets the loosest rtol that reaches the same
accuracy.  All are timed in this process, side by side, best of N, CPU time
(``time.process_time``): on a loaded machine compare the ratios, not the seconds.  The first
calls (compile, or load from numba's disk cache; ``--cold`` points NUMBA_CACHE_DIR at an empty
directory to force the compile) and a per-step profile of the specialised loop's pieces are
printed too.  Not a test.

    python benchmarks/bench_simulate.py [--duration 60] [--repeat 3] [--cold]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

CHANNELS = ["z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b"]
GOAL = 1e-4
#: candidate steps [s]; each divides the 1 ms output interval
TAYLOR_DT = {3: (1e-4, 1.25e-4, 1 / 7000, 2e-4), 4: (1.25e-4, 1 / 7000, 1 / 6000, 2e-4)}
RK4_DT = (1e-4, 2e-4, 2.5e-4, 1 / 3000)


def _rel(a, b) -> float:
    return max(float(np.sqrt(np.mean((a[c] - b[c]) ** 2)) / np.std(b[c])) for c in CHANNELS)


def _cpu(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def _first_calls(osc) -> dict:
    """CPU and wall time of the first call of each loop (compile or cache load)."""
    from rigid.model import LinearChirp, simulate

    tiny = LinearChirp(f0_hz=1, f1_hz=7, duration_s=0.01, stroke_m=0.006)
    res = {}
    for label, kw in (("fast Taylor 3", dict(kernel="fast")), ("fast RK4", dict(method="rk4", kernel="fast")),
                      ("generic Taylor 3", dict(kernel="generic")),
                      ("generic RK4", dict(method="rk4", kernel="generic"))):
        c, w = time.process_time(), time.perf_counter()
        simulate(osc, tiny, **kw)
        res[label] = (time.process_time() - c, time.perf_counter() - w)
    return res


def _pick(acc: dict) -> float:
    ok = [d for d, e in acc.items() if e <= GOAL]
    return max(ok) if ok else min(acc)


def run(duration_s: float = 60.0, *, repeat: int = 3, quiet: bool = False) -> dict:
    from rigid.model import LinearChirp, get_preset, simulate, simulate_reference

    osc = get_preset("plant")
    out: dict = {"duration_s": duration_s, "first_calls": _first_calls(osc)}
    short = LinearChirp(f0_hz=1, f1_hz=7, duration_s=10.0, stroke_m=0.006)
    ref = simulate_reference(osc, short, rtol=1e-11, ivp_method="DOP853").table
    steps = {}
    for order, dts in TAYLOR_DT.items():
        acc = {dt: _rel(simulate(osc, short, order=order, dt_s=dt).table, ref) for dt in dts}
        out[f"order{order}_accuracy"] = acc
        steps[order] = _pick(acc)
    rk_acc = {dt: _rel(simulate(osc, short, method="rk4", dt_s=dt).table, ref) for dt in RK4_DT}
    out["rk4_accuracy"] = rk_acc
    rk_dt = _pick(rk_acc)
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
    # ... and the full sweep with the fastest setting
    cands = {("taylor", o): (w[(o, "fast")], dict(order=o, dt_s=steps[o])) for o in steps}
    cands[("rk4", 4)] = (w[("rk4", "fast")], dict(method="rk4", dt_s=rk_dt))
    best = min(cands, key=lambda k: cands[k][0])
    exc = LinearChirp(f0_hz=1, f1_hz=7, duration_s=duration_s, stroke_m=0.006)
    out["full_cpu_s"] = _cpu(lambda: simulate(osc, exc, **cands[best][1]), repeat)
    out["full_setting"] = cands[best][1]
    out["profile_ns"] = _profile()
    out["step_us"] = _step_costs(osc, steps[3])
    if not quiet:
        _print(out, w, steps, rk_dt, rtol)
    return out


def _profile() -> dict:
    """ns per call of the transcendental pieces of one step, in compiled loops (same machine,
    same moment as the rows above)."""
    from numba import njit

    @njit(cache=False)
    def _tanh(n):
        acc = 0.0
        for i in range(n):
            acc += np.tanh(1e-4 * i - 0.3)
        return acc

    @njit(cache=False)
    def _sincos(n):
        acc = 0.0
        for i in range(n):
            x = 1e-4 * i
            acc += np.sin(x) + np.cos(x)
        return acc

    @njit(cache=False)
    def _div(n):
        acc = 1.0
        for i in range(n):
            acc += 1.0 / (acc + i)
        return acc

    res = {}
    n = 2_000_000
    for name, fn in (("tanh", _tanh), ("sin + cos", _sincos), ("division (dependent)", _div)):
        fn(10)
        res[name] = 1e9 * _cpu(lambda fn=fn: fn(n), 3) / n
    return res


def _step_costs(osc, dt: float, seconds: float = 10.0) -> dict:
    """us per step of the order-3 specialised loop on its own (no tables), recording at the
    1 kHz output rate and at every step, and of the generic loop."""
    import math

    from rigid.model import LinearChirp
    from rigid.model import _kernels as K
    from rigid.model.simulate import pack

    p = pack(osc, LinearChirp(f0_hz=1, f1_hz=7, duration_s=seconds, stroke_m=0.006))
    sub = int(math.ceil(1e-3 / dt - 1e-9))
    h = 1e-3 / sub
    n_steps = int(round(seconds * 1000)) * sub
    args = (p.spL, p.spR, p.gp, p.kindL, p.epL, p.kindR, p.epR)
    res = {}
    for label, every in (("fast, record at 1 kHz", sub), ("fast, record every step", 1), ("generic", sub)):
        out = np.full((n_steps // every + 1, 22), np.nan)
        if label == "generic":
            fn = lambda: K.run(2, p.x0, 0.0, h, n_steps, every, 3, 0, *args, out)  # noqa: E731 - the timed call, rebound per configuration
        else:
            fn = lambda: K.run_fast(2, p.x0, 0.0, h, n_steps, every, 3, *args, out)  # noqa: E731 - the timed call, rebound per configuration
        res[label] = 1e6 * _cpu(fn, 3) / n_steps
    return res


def _print(out: dict, w: dict, steps: dict, rk_dt: float, rtol: float) -> None:
    for label, (c, wall) in out["first_calls"].items():
        print(f"first call {label}: CPU {c:.2f} s, wall {wall:.2f} s (compile, or load from numba's cache)")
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
        print(f"  Taylor {order} dt {dt * 1e3:.3g} ms: fast {f:.4f} s ({10 / f:.0f}x real time, "
              f"{f / (10 / dt) * 1e6:.3f} us/step), generic {g:.3f} s ({g / (10 / dt) * 1e6:.3f} us/step); "
              f"fast/generic {g / f:.1f}x, vs solve_ivp {ivp / f:.1f}x")
    f, g = w[("rk4", "fast")], w[("rk4", "generic")]
    print(f"  RK4 dt {rk_dt * 1e3:.3g} ms: fast {f:.4f} s ({10 / f:.0f}x real time, {f / (10 / rk_dt) * 1e6:.3f} "
          f"us/step), generic {g:.3f} s ({g / (10 / rk_dt) * 1e6:.3f} us/step); fast/generic {g / f:.1f}x, "
          f"vs solve_ivp {ivp / f:.1f}x")
    print(f"  solve_ivp RK45 rtol {rtol:.0e}: {ivp:.3f} s ({10 / ivp:.1f}x real time)")
    d = out["duration_s"]
    print(f"full sweep, fastest setting {out['full_setting']}: {d:g} s simulated in {out['full_cpu_s']:.3f} s "
          f"CPU -> {d / out['full_cpu_s']:.0f}x real time")
    print("order-3 loop alone, us per step: " + ", ".join(f"{k} {v:.3f}" for k, v in out["step_us"].items()))
    print("profile, ns per call: " + ", ".join(f"{k} {v:.1f}" for k, v in out["profile_ns"].items()))
    print("goal: >= 500x real time and >= 5x solve_ivp at equal accuracy")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cold", action="store_true", help="compile the kernels from scratch (empty numba cache)")
    a = ap.parse_args()
    if a.cold:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="rigid-numba-")
    run(a.duration, repeat=a.repeat)

"""Benchmark of the output-error refinement on a 10-minute 1 kHz 2-DoF plant log with flows.

Run:  python benchmarks/bench_output_error.py [--duration 600] [--cold]

Prints the replay kernel's first-call time (numba compile, or cache load when the on-disk
cache is warm; ``--cold`` points NUMBA_CACHE_DIR at an empty directory to force a compile),
the time of one residual evaluation (one replay of all segments), and the refinement's total
time, iterations and accuracy against the simulated truth.  Simulation and state estimation
are timed too but are other stages' budgets.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import warnings


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0, help="log length [s]")
    ap.add_argument("--cold", action="store_true", help="compile the kernels from scratch")
    ap.add_argument("--repeat", type=int, default=3, help="refinements timed after the first")
    args = ap.parse_args()
    if args.cold:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="rigid-numba-")

    import numpy as np

    from rigid.estimate import estimate_states
    from rigid.identify.output_error import _compact, _drive_inputs, _initial_states, _segment_starts, \
        refine_output_error
    from rigid.io import SweepLog, rig_from_dict
    from rigid.model import LinearChirp, SensorNoise, get_preset, simulate
    from rigid.model.replay import ReplayParams, replay_segments

    warnings.simplefilter("ignore")
    osc = get_preset("plant")
    t0 = time.perf_counter()
    res = simulate(osc, LinearChirp(f0_hz=1, f1_hz=7, duration_s=args.duration, stroke_m=0.006),
                   rate_hz=1000, noise=SensorNoise(), seed=1)
    t_sim = time.perf_counter() - t0
    cl, cr = osc.cylinder_left, osc.cylinder_right
    rig = rig_from_dict({"rig": {"name": "plant", "dof": 2},
                         "cylinder": {"left": {"piston_area_m2": cl.piston_area_m2,
                                               "chamber_volume_m3": cl.chamber_volume_m3},
                                      "right": {"piston_area_m2": cr.piston_area_m2,
                                                "chamber_volume_m3": cr.chamber_volume_m3}},
                         "geometry": {"l_h_left_m": osc.arm_left_m, "l_h_right_m": osc.arm_right_m}})
    log = SweepLog(data=res.table, rig=rig)
    t0 = time.perf_counter()
    states = estimate_states(log)
    t_est = time.perf_counter() - t0

    truth = ReplayParams.from_oscillator(osc)
    free = ("mass_kg", "coulomb_left_N", "coulomb_right_N", "bulk_modulus_Pa",
            "leakage_internal_left_m5_per_Ns", "leakage_internal_right_m5_per_Ns")
    init = truth.with_vector(free, truth.to_vector(free) * np.array([1.15, 1.2, 0.85, 1.1, 1.2, 0.8]))

    # first call of the compiled replay kernel (compile or cache load), on a tiny problem
    t0 = time.perf_counter()
    x0 = np.zeros((1, 8))
    x0[0, 4:] = 7e6
    replay_segments(truth, log.t[:10], {k: log.channel(k)[:10] for k in
                    ("q_left_a", "q_left_b", "q_right_a", "q_right_b")}, x0, [0], 5, drive="flows")
    t_compile = time.perf_counter() - t0

    # one residual evaluation = one replay of the default 20 segments x 0.5 s
    length = 500
    starts = _segment_starts(log.n_samples, log.rate_hz, length, 20, "")
    inputs, seg_starts = _compact(_drive_inputs(log, states, init, "flows"), starts, length)
    x0s = _initial_states(states, init, "flows", starts)
    tseg = np.arange(starts.size * length) * log.dt_s
    n_eval = 50
    t0 = time.perf_counter()
    for _ in range(n_eval):
        replay_segments(init, tseg, inputs, x0s, seg_starts, length, drive="flows", dt_s=5e-4)
    t_eval = (time.perf_counter() - t0) / n_eval

    totals = []
    for _ in range(1 + args.repeat):
        r = refine_output_error(log, states, init, free=free)
        totals.append(r.elapsed_s)
    tv = truth.to_vector(free)
    print(f"log: {args.duration:.0f} s at 1 kHz, 2-DoF plant with flows ({log.n_samples} samples)")
    print(f"simulate: {t_sim:.2f} s   estimate_states: {t_est:.2f} s   (other stages)")
    print(f"replay kernel first call ({'compile' if args.cold else 'compile or cache load'}): {t_compile:.3f} s")
    print(f"one residual evaluation (20 segments x 0.5 s, RK4 dt 0.5 ms): {1e3 * t_eval:.2f} ms")
    print(f"refinement total: first {totals[0]:.3f} s, then {', '.join(f'{x:.3f}' for x in totals[1:])} s")
    print(f"  nfev {r.nfev}, njev {r.njev}, replays {r.n_replays} ({1e3 * r.elapsed_s / r.n_replays:.1f} ms "
          f"per replay incl. overhead), {r.message}")
    for n, v, s, t in zip(r.names, r.values, r.std, tv):
        print(f"  {n:36s} {v:12.5g}  truth {t:12.5g}  err {100 * (v - t) / t:+6.2f} %  "
              f"std {s:10.3g}  |z| {abs(v - t) / s:5.2f}")
    print("  NRMSE " + ", ".join(f"{c} {r.nrmse_initial[c]:.3g}->{r.nrmse_final[c]:.3g}" for c in r.channels))
    return 0


if __name__ == "__main__":
    sys.exit(main())

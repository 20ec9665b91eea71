"""Validation of ``rigid.identify`` on synthetic truth (the acceptance study of docs/identify.md).

Simulates plant-like and 1-DoF logs under varied conditions (seeds, sensor noise 0.5-3x,
left/right asymmetry, friction level and shape, leakage, stroke, sample rate, with and
without flow channels), identifies them and compares every reported value with the truth:
relative error against the acceptance tolerance and the z-score (error / reported std).

Run:  python benchmarks/validate_identify.py [--quick] [--seeds N] [--jobs J] [--json OUT]

Prints one table of errors per condition and quantity, and the calibration coverage (share
of reported values whose truth lies within +-3 std), with the failures listed.  docs/identify.md
quotes its output.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "identify"))

from _identify_truth import compare, make_log

from rigid.model import Friction, LinearChirp, SensorNoise, get_preset

#: acceptance tolerances (relative) per quantity; None = reported but not in the acceptance
TOL = {
    "mechanical_heave_hz": 0.01, "mechanical_pitch_hz": 0.01, "integrated_heave_hz": 0.02,
    "integrated_pitch_hz": 0.02, "mass_kg": 0.02, "inertia_kgm2": 0.02,
    "friction_coulomb_left_N": 0.10, "friction_coulomb_right_N": 0.10, "friction_coulomb_N": 0.10,
    "bulk_modulus_Pa": 0.05, "leakage_internal_left_m5_per_Ns": 0.20,
    "leakage_internal_right_m5_per_Ns": 0.20, "leakage_internal_m5_per_Ns": 0.20,
}


def noise(scale: float) -> SensorNoise:
    n = SensorNoise()
    return SensorNoise(displacement_std_m=scale * n.displacement_std_m, pressure_std_Pa=scale * n.pressure_std_Pa,
                       flow_std_m3_s=scale * n.flow_std_m3_s, force_std_N=scale * n.force_std_N)


def _fric(f: Friction, **kw) -> Friction:
    return replace(f, **kw)


def plant_variant(name: str):
    """(oscillator, log options) of a named condition."""
    osc = get_preset("plant")
    cl, cr = osc.cylinder_left, osc.cylinder_right
    opts: dict = {"stroke_m": 0.006, "rate_hz": 1000.0, "noise": 1.0, "flows": True}
    if name == "base":
        pass
    elif name.startswith("noise"):
        opts["noise"] = float(name[5:])
    elif name == "asym":
        osc = replace(osc, arm_left_m=1.35, arm_right_m=1.05,
                      cylinder_left=replace(cl, valve_gain=0.95, leakage_internal_m5_per_Ns=3e-11),
                      cylinder_right=replace(cr, valve_gain=1.0, leakage_internal_m5_per_Ns=1e-11))
    elif name == "leak":
        osc = replace(osc, cylinder_left=replace(cl, leakage_internal_m5_per_Ns=3e-11),
                      cylinder_right=replace(cr, leakage_internal_m5_per_Ns=4e-11))
    elif name.startswith("coulomb"):
        fc = float(name[7:])
        osc = replace(osc, friction_left=_fric(osc.friction_left, coulomb_N=fc),
                      friction_right=_fric(osc.friction_right, coulomb_N=0.8 * fc))
    elif name == "stribeck":
        osc = replace(osc, friction_left=_fric(osc.friction_left, stribeck_N=500.0),
                      friction_right=_fric(osc.friction_right, stribeck_N=400.0))
    elif name == "vs3":
        osc = replace(osc, friction_left=_fric(osc.friction_left, smoothing_m_s=3e-3),
                      friction_right=_fric(osc.friction_right, smoothing_m_s=3e-3))
    elif name.startswith("stroke"):
        opts["stroke_m"] = float(name[6:]) * 1e-3
    elif name.startswith("rate"):
        opts["rate_hz"] = float(name[4:])
    elif name == "noflows":
        opts["flows"] = False
    else:
        raise ValueError(name)
    return osc, opts


def run_case(args: tuple[str, str, int, float]) -> list[dict]:
    """Identify one condition/seed; analysis in {"heave", "pitch", "joint"}."""
    from rigid.identify import identify

    cond, analysis, seed, duration = args
    warnings.simplefilter("ignore")
    osc, o = plant_variant(cond)
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=duration, stroke_m=o["stroke_m"])
    logs = []
    for mode in (("heave", "pitch") if analysis == "joint" else (analysis,)):
        logs.append(make_log(osc, exc, mode=mode, rate_hz=o["rate_hz"], noise=noise(o["noise"]),
                             seed=seed + (1000 if mode == "pitch" else 0), flows=o["flows"]))
    t0 = time.perf_counter()
    idn = identify(logs)
    wall = time.perf_counter() - t0
    rows = compare(idn, osc)
    for r in rows:
        r.update(cond=cond, analysis=analysis, seed=seed, wall_s=wall)
    # nulls that must be nulls, confident modes that must not be
    if analysis == "heave":
        pm = [m for m in idn.modes["mechanical"] if m.dof == "pitch"]
        rows.append(dict(name="check_pitch_mode_not_confident", cond=cond, analysis=analysis, seed=seed,
                         ok=all(m.freq_hz is None for m in pm)))
    if not o["flows"]:
        li = idn.parameters["leakage_internal_left_m5_per_Ns"]
        rows.append(dict(name="check_leakage_null_without_flows", cond=cond, analysis=analysis, seed=seed,
                         ok=li.value is None and bool(li.reason)))
    return rows


def one_dof_cases(seed: int, duration: float) -> list[dict]:
    """A plant cylinder on springs (pressures), the same with only a force channel, and no spring."""
    from _identify_truth import plant_1dof

    from rigid.identify import identify

    warnings.simplefilter("ignore")
    out = []
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=duration, stroke_m=0.006)
    for label, osc, kw in (("1dof-spring", plant_1dof(), {}),
                           ("1dof-force", plant_1dof(), {"force": True, "flows": False, "drop": ("p_a", "p_b")}),
                           ("1dof-nospring", plant_1dof(spring=False), {})):
        kw.setdefault("flows", True)
        lg = make_log(osc, exc, noise=SensorNoise(), seed=seed, **kw)
        idn = identify([lg])
        rows = compare(idn, osc)
        rows = [r for r in rows if np.isfinite(r["rel"])]
        if label == "1dof-nospring":
            mm = idn.modes["mechanical"]
            rows.append(dict(name="check_no_mechanical_mode", ok=all(m.freq_hz is None and m.reason for m in mm)))
        for r in rows:
            r.update(cond=label, analysis="1dof", seed=seed)
        out += rows
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds of the calibration study (base, joint)")
    ap.add_argument("--cond-seeds", type=int, default=3, help="seeds per other condition")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="3 seeds, fewer conditions")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    conds = ["noise0.5", "noise3", "asym", "leak", "coulomb500", "coulomb3000", "stribeck", "vs3", "stroke2",
             "stroke10", "rate500", "rate2000", "noflows"]
    if a.quick:
        a.seeds, a.cond_seeds, conds = 3, 1, ["noise3", "asym", "leak", "stribeck", "noflows"]
    cases = [("base", an, s, a.duration) for s in range(a.seeds) for an in ("joint",)]
    cases += [("base", an, s, a.duration) for s in range(a.cond_seeds) for an in ("heave", "pitch")]
    cases += [(c, "joint", s, a.duration) for c in conds for s in range(a.cond_seeds)]
    t0 = time.perf_counter()
    rows: list[dict] = []
    if a.jobs > 1:
        from multiprocessing import Pool

        with Pool(a.jobs) as pool:
            for r in pool.imap_unordered(run_case, cases):
                rows += r
            for r in pool.starmap(one_dof_cases, [(s, a.duration) for s in range(a.cond_seeds)]):
                rows += r
    else:
        for c in cases:
            rows += run_case(c)
            print(f"  {c[0]:12s} {c[1]:6s} seed {c[2]:2d}  done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
        for s in range(a.cond_seeds):
            rows += one_dof_cases(s, a.duration)
    report(rows)
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1, default=float))
    print(f"\n{len(cases)} 2-DoF identifications + {3 * a.cond_seeds} 1-DoF in {time.perf_counter() - t0:.0f} s")
    return 0


def report(rows: list[dict]) -> None:
    vals = [r for r in rows if "rel" in r]
    checks = [r for r in rows if "ok" in r]
    # accuracy: max |rel| per (condition, quantity) against tolerance
    print("Accuracy: largest |relative error| over seeds, per condition (x = beyond tolerance)")
    by = defaultdict(list)
    for r in vals:
        by[(r["cond"] + "/" + r["analysis"], r["name"])].append(abs(r["rel"]))
    names = [n for n in TOL if any(k[1] == n for k in by)]
    conds = sorted({k[0] for k in by}, key=lambda c: (c.split("/")[1], c))
    short = {n: n.replace("_m5_per_Ns", "").replace("friction_", "").replace("leakage_", "leak_") for n in names}
    print(f"{'condition':24s}" + "".join(f"{short[n][:14]:>15s}" for n in names))
    for c in conds:
        line = f"{c:24s}"
        for n in names:
            e = by.get((c, n))
            if not e:
                line += f"{'-':>15s}"
            else:
                m = max(e)
                line += f"{100 * m:>13.3f}%" + ("x" if m > TOL[n] else " ")
        print(line)
    # calibration
    print("\nCalibration: share of reported values with |value - truth| <= 3 std")
    for label, sel in (("20-seed base joint", lambda r: r["cond"] == "base" and r["analysis"] == "joint"),
                       ("all conditions", lambda r: True)):
        rr = [r for r in vals if sel(r)]
        if not rr:
            continue
        ok = sum(abs(r["z"]) <= 3 for r in rr)
        print(f"  {label}: {ok}/{len(rr)} = {100 * ok / len(rr):.1f} %")
    per = defaultdict(lambda: [0, 0, []])
    for r in vals:
        p = per[r["name"]]
        p[0] += 1
        p[1] += abs(r["z"]) <= 3
        p[2].append(r["z"])
    print(f"  {'quantity':40s} {'n':>4s} {'within 3 std':>13s} {'median |z|':>11s} {'max |z|':>8s}")
    for n, (tot, ok, zs) in sorted(per.items()):
        za = np.abs(zs)
        print(f"  {n:40s} {tot:4d} {100 * ok / tot:12.0f}% {np.median(za):11.2f} {za.max():8.2f}")
    fails = [r for r in vals if abs(r["z"]) > 3]
    if fails:
        print("  failures (|z| > 3):")
        for r in sorted(fails, key=lambda r: -abs(r["z"]))[:40]:
            print(f"    {r['cond']:12s} {r['analysis']:6s} seed {r['seed']:2d} {r['name']:38s} "
                  f"rel {100 * r['rel']:+.3f} %  z {r['z']:+.1f}")
    bad = [r for r in checks if not r["ok"]]
    print(f"\nChecks: {len(checks) - len(bad)}/{len(checks)} passed" + "".join(
        f"\n  FAILED {r['name']} ({r['cond']}, seed {r['seed']})" for r in bad))


if __name__ == "__main__":
    raise SystemExit(main())

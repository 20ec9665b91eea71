"""Validation of ``rigid.analyze`` on logs rigid did not make (the independent simulator).

Per condition (excitation x flow channels x sample rate x simulator) the logs are simulated,
analysed with :func:`rigid.analyze`, and every reported value with a truth (modes, mass,
inertia, stiffness, damping, per-side friction, bulk modulus, hydraulic stiffness, leakage) is
compared with it: the worst relative error (and which value), the share of values whose truth
lies within 3 reported std (coverage), and the values off by more than their tolerance *and*
3 std.  The independent simulator (``tests/independent``: servo valves with spool dynamics
and the orifice law, a PI position loop, sensor offsets, Stribeck friction) is the point;
rigid's own simulator runs the chirp/stepped conditions beside it as the reference.

Run:  python benchmarks/validate_independent.py [--quick] [--seeds N] [--duration S] [--jobs J]
                                                [--json OUT] [--markdown OUT.md]

Default: 1 seed, 30-s logs, 38 conditions, ten minutes on 2 cores under load.  docs/identify.md
("Validation on logs rigid did not make") quotes its table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "identify"))
sys.path.insert(0, str(ROOT))

#: acceptance tolerances (relative) per reported value; values not listed are compared for coverage only
TOL = {"mass_kg": 0.02, "inertia_kgm2": 0.02, "stiffness_heave_N_per_m": 0.05, "stiffness_pitch_Nm_per_rad": 0.05,
       "damping_heave_Ns_per_m": 0.25, "friction_coulomb_left_N": 0.10, "friction_coulomb_right_N": 0.10,
       "friction_coulomb_N": 0.10, "bulk_modulus_Pa": 0.05, "hydraulic_stiffness_left_N_per_m": 0.05,
       "hydraulic_stiffness_right_N_per_m": 0.05, "leakage_internal_left_m5_per_Ns": 0.20,
       "leakage_internal_right_m5_per_Ns": 0.20, "leakage_external_left_m5_per_Ns": 0.5,
       "leakage_external_right_m5_per_Ns": 0.5, "mechanical": 0.01, "integrated": 0.02}
SWEEP = {"f0_hz": 1.0, "f1_hz": 7.0, "stroke_m": 0.006}
#: reported values compared (those with a truth in both simulators)
COMPARED = tuple(k for k in TOL if k not in ("mechanical", "integrated"))


@dataclass(frozen=True)
class Condition:
    """One row of the table."""

    excitation: str           # linear_chirp, stepped, log_chirp, multisine, random, fixed, pulses, joint
    flows: bool
    rate_hz: float
    simulator: str            # "independent" or "rigid"
    rig: str = "plant"
    extra: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        return (f"{self.rig:5s} {self.excitation:12s} {'flows' if self.flows else 'no-q':5s} "
                f"{self.rate_hz:5.0f} Hz {self.simulator}")


#: single-rod (differential) cylinders: bore 200 mm, rod 140 mm in chamber A, both sides
_A_ROD, _A_BORE = 0.25 * 3.141592653589793 * (0.2**2 - 0.14**2), 0.25 * 3.141592653589793 * 0.2**2
SINGLE_ROD = {"piston_area_left_a_m2": _A_ROD, "piston_area_left_b_m2": _A_BORE,
              "piston_area_right_a_m2": _A_ROD, "piston_area_right_b_m2": _A_BORE,
              "chamber_volume_left_a_m3": 1.2e-3, "chamber_volume_left_b_m3": 2.0e-3,
              "chamber_volume_right_a_m3": 1.15e-3, "chamber_volume_right_b_m3": 1.9e-3}
#: pressures from a second acquisition card: 2 ms behind the displacements, 150 Hz transducers, 16-bit
SKEWED = {"delays_s": {"pressure": 2e-3}, "transducer_hz": {"pressure": 150.0}, "adc_bits": {"pressure": 16}}
#: flows from a second card as well: 3 ms behind, 300 Hz flow meters
SKEWED_FLOWS = {"delays_s": {"pressure": 2e-3, "flow": 3e-3}, "transducer_hz": {"pressure": 150.0, "flow": 300.0},
                "adc_bits": {"pressure": 16, "flow": 16}}


def conditions(quick: bool, long: bool = False) -> list[Condition]:
    out = []
    for exc in ("linear_chirp", "stepped"):
        for flows in (True, False):
            for rate in ((500.0,) if quick else (500.0, 1000.0)):
                for sim in ("independent", "rigid"):
                    out.append(Condition(exc, flows, rate, sim))
    extras = ["joint"] if quick else ["log_chirp", "multisine", "random", "fixed", "joint"]
    for exc in extras:
        for flows in ((True,) if quick else (True, False)):
            out.append(Condition(exc, flows, 500.0, "independent"))
    # standard errors that hold (docs/identify.md): a pitch sweep alone (noisy and clean), a worn
    # heave sweep whose left side lags (half the left valve, a lighter table), three sweeps in one
    # log while the oil warms (per-test bulk moduli), and longer logs of rigid's own simulator
    out.append(Condition("pitch_chirp", True, 500.0, "independent", extra={"mode": "pitch"}))
    out.append(Condition("pitch_chirp", True, 500.0, "independent", rig="clean",
                         extra={"mode": "pitch", "noise": False, "sensor_errors": False}))
    out.append(Condition("linear_chirp", True, 500.0, "independent", rig="worn",
                         extra={"inertia_kgm2": 2528.0, "valve_flow_left": 0.5 * 1e-2 / 3.5e6**0.5}))
    # rigs and acquisition set-ups outside rigid's simulator: single-rod cylinders (the rig file the
    # simulator writes, per-chamber areas and volumes) and channel groups logged late
    for flows in ((True,) if quick else (True, False)):
        out.append(Condition("linear_chirp", flows, 500.0, "independent", rig="1rod", extra=SINGLE_ROD))
    for flows in ((True,) if quick else (True, False)):
        out.append(Condition("linear_chirp", flows, 500.0, "independent", rig="skew", extra=SKEWED))
    out.append(Condition("linear_chirp", True, 500.0, "independent", rig="skewq", extra=SKEWED_FLOWS))
    for flows in ((True,) if quick else (True, False)):
        out.append(Condition("warming", flows, 500.0, "independent",
                             extra={"bulk_modulus_drift": [(0.0, 1.4e9), (1.0, 1.1e9)], "duration_s": 45.0}))
    if long:
        out.append(Condition("linear_chirp", True, 1000.0, "rigid", rig="10min", extra={"duration_s": 600.0}))
        out.append(Condition("linear_chirp", True, 2000.0, "rigid", rig="1h", extra={"duration_s": 3600.0}))
    out.append(Condition("pulses", False, 1000.0, "independent", rig="1dof"))
    out.append(Condition("multisine", False, 1000.0, "independent", rig="1dof",
                         extra={"closed_loop": 0.0, "coulomb_N": 0.0, "stribeck_N": 0.0, "viscous_Ns_per_m": 0.0,
                                "stiffness_cubic_N_per_m3": 1.25e8, "force_amplitude_N": 300.0}))
    return out


# --------------------------------------------------------------------------------------------
def _independent_logs(c: Condition, seed: int, duration: float) -> tuple[list, dict[str, Any]]:
    from independent.sim import simulate_log

    if c.rig == "1dof":
        params = {"stroke_m": 0.01, "hold_s": 0.5, "move_s": 0.1} if c.excitation == "pulses" else \
            {"f0_hz": 2.0, "f1_hz": 40.0, "period_s": 5.0}
        log, truth = simulate_log("1dof", c.excitation, fs_hz=c.rate_hz, duration_s=min(duration, 20.0), seed=seed,
                                  excitation_params=params, **c.extra)
        return [log], truth
    params: dict[str, Any] = dict(SWEEP)
    kw = dict(c.extra)
    duration = float(kw.pop("duration_s", duration))
    if c.excitation == "warming":  # three sweeps in one log, the drift's knots in fractions of it
        third = duration / 3.0
        drift = [(f * duration, b) for f, b in kw.pop("bulk_modulus_drift")]
        log, truth = simulate_log("plant", [("linear_chirp", third, params)] * 3, fs_hz=c.rate_hz, flows=c.flows,
                                  seed=seed, bulk_modulus_drift=drift, **kw)
        return [log], truth
    if c.excitation == "pitch_chirp":
        params["stroke_m"] = 0.004
        log, truth = simulate_log("plant", "linear_chirp", fs_hz=c.rate_hz, duration_s=duration, flows=c.flows,
                                  seed=seed, excitation_params=params, **kw)
        return [log], truth
    if c.excitation == "stepped":
        params.update(step_hz=0.5, dwell_s=duration / 13.0, ramp_s=0.5)
    if c.excitation == "fixed":
        params = {"freq_hz": 3.2, "stroke_m": 0.005}
    if c.excitation == "joint":
        h, truth = simulate_log("plant", "linear_chirp", fs_hz=c.rate_hz, duration_s=duration, flows=c.flows,
                                seed=seed, excitation_params=params, name=f"heave-{seed}.csv")
        p, _ = simulate_log("plant", "linear_chirp", fs_hz=c.rate_hz, duration_s=duration, flows=c.flows,
                            seed=seed + 1000, mode="pitch", excitation_params={**params, "stroke_m": 0.004},
                            name=f"pitch-{seed}.csv")
        return [h, p], truth
    log, truth = simulate_log("plant", c.excitation, fs_hz=c.rate_hz, duration_s=duration, flows=c.flows, seed=seed,
                              excitation_params=params, **kw)
    return [log], truth


def _rigid_logs(c: Condition, seed: int, duration: float) -> tuple[list, dict[str, Any]]:
    from _identify_truth import make_log, truth_modes, truth_parameters

    from rigid.model import LinearChirp, SensorNoise, SteppedSine, get_preset

    osc = get_preset("plant")
    duration = float(c.extra.get("duration_s", duration))
    if c.excitation == "stepped":
        freqs = tuple(1.0 + 0.5 * i for i in range(13))
        exc = SteppedSine(freqs_hz=freqs, dwell_s=duration / len(freqs), stroke_m=SWEEP["stroke_m"])
    else:
        exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=duration, stroke_m=SWEEP["stroke_m"])
    log = make_log(osc, exc, rate_hz=c.rate_hz, noise=SensorNoise(), seed=seed, flows=c.flows)
    return [log], {"parameters": truth_parameters(osc), "modes": truth_modes(osc)}


#: whole-log values that are an average where the bulk modulus drifts (compared per test instead)
DRIFTING = ("bulk_modulus_Pa", "hydraulic_stiffness_left_N_per_m", "hydraulic_stiffness_right_N_per_m")


def _per_test_rows(rep: dict[str, Any], drift: list) -> list[dict[str, Any]]:
    """Each test's bulk modulus against the range the true one sweeps over in that test (z: the
    distance outside it in reported std); rel against its middle; none given: a miss."""
    from independent.sim import bulk_modulus_mean

    p = rep["parameters"].get("bulk_modulus_Pa", {})
    tests = p.get("per_test")
    if not tests:
        return [dict(name="bulk_modulus_Pa per test", rel=float("inf"), z=float("inf"), tol=TOL["bulk_modulus_Pa"])]
    rows = []
    for x in tests:
        a, b = sorted(bulk_modulus_mean(drift, t, t) for t in (x["t_start_s"], x["t_stop_s"]))
        out = max(a - x["value"], x["value"] - b, 0.0)
        mid = 0.5 * (a + b)
        rows.append(dict(name=f"bulk_modulus_Pa test {x['test'] + 1}", rel=(x["value"] - mid) / mid,
                         z=out / x["std"] if x["std"] else float("inf"), tol=TOL["bulk_modulus_Pa"] + 0.5 * (b - a) / mid))
    return rows


def compare(rep: dict[str, Any], truth: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per reported value with a truth: name, rel error, z, within tolerance."""
    rows = []
    drift = truth.get("bulk_modulus_drift")
    if drift:
        rows += _per_test_rows(rep, drift)
    for name, p in rep["parameters"].items():
        t = truth["parameters"].get(name)
        if name not in COMPARED or p.get("value") is None or t is None or (drift and name in DRIFTING):
            continue
        if t == 0:
            continue
        std = p.get("std")
        err = p["value"] - t
        rows.append(dict(name=name, rel=err / t, z=err / std if std else float("inf"), tol=TOL[name]))
    for fam in ("mechanical", "integrated"):
        for m in rep["modes"][fam]:
            t = truth["modes"][fam].get(m.get("dof"))
            if m.get("freq_hz") is None or t is None or (drift and fam == "integrated"):
                continue
            t = truth.get("bla", {}).get("mode_hz", t) if fam == "mechanical" and "bla" in truth else t
            std = m.get("freq_std_hz")
            err = m["freq_hz"] - t
            rows.append(dict(name=f"{fam}_{m['dof']}_hz", rel=err / t, z=err / std if std else float("inf"),
                             tol=TOL[fam]))
    return rows


def run_one(args: tuple[Condition, int, float]) -> dict[str, Any]:
    import rigid

    c, seed, duration = args
    warnings.simplefilter("ignore")
    t0 = time.perf_counter()
    logs, truth = (_rigid_logs if c.simulator == "rigid" else _independent_logs)(c, seed, duration)
    t1 = time.perf_counter()
    out: dict[str, Any] = dict(condition=c.label, seed=seed, sim_s=t1 - t0)
    try:
        a = rigid.analyze(logs, generated=None)
    except Exception as e:  # noqa: BLE001 - a refusal is a result of the validation
        out.update(error=f"{type(e).__name__}: {str(e).splitlines()[0][:120]}", rows=[])
        return out
    rep = a.report
    out.update(rows=compare(rep, truth), analyze_s=time.perf_counter() - t1,
               bands=len(rep["bands"]), bands_reason=rep.get("bands_reason"),
               window=rep["operating_window_hz"], caveat=rep.get("operating_window_caveat"),
               invented=[n for n, p in rep["parameters"].items() if p.get("value") is not None
                         and n.startswith(("bulk_modulus", "hydraulic_stiffness")) and c.rig == "1dof"])
    return out


# --------------------------------------------------------------------------------------------
def table(results: Sequence[dict[str, Any]]) -> list[str]:
    """Markdown table: per condition the worst error, coverage and misses."""
    by: dict[str, list[dict[str, Any]]] = {}
    for r in results:
        by.setdefault(r["condition"], []).append(r)
    lines = ["| rig | excitation | flows | rate | simulator | values | worst relative error | within 3 std | "
             "beyond tolerance and 3 std |",
             "|---|---|---|---|---|---|---|---|---|"]
    for cond, rs in by.items():
        rig, exc, flows, rate, _hz, sim = cond.split()
        errors = [r["error"] for r in rs if r.get("error")]
        rows = [x for r in rs for x in r["rows"]]
        if errors and not rows:
            lines.append(f"| {rig} | {exc} | {flows} | {rate} Hz | {sim} | 0 | refused: {errors[0]} | – | – |")
            continue
        worst = max(rows, key=lambda x: abs(x["rel"])) if rows else None
        cov = sum(abs(x["z"]) <= 3 for x in rows)
        bad = sorted({f"{x['name']} {100 * x['rel']:+.1f} % (z {x['z']:+.0f})" for x in rows
                      if abs(x["rel"]) > x["tol"] and abs(x["z"]) > 3})
        inv = sorted({n for r in rs for n in r.get("invented", [])})
        extra = ("; invented: " + ", ".join(inv)) if inv else ""
        w = f"{100 * abs(worst['rel']):.2f} % ({worst['name']})" if worst else "–"
        lines.append(f"| {rig} | {exc} | {flows} | {rate} Hz | {sim} | {len(rows)} | {w} | "
                     f"{cov}/{len(rows)} ({100 * cov / max(len(rows), 1):.0f} %) | {'; '.join(bad) or 'none'}{extra} |")
    rows = [x for r in results for x in r["rows"]]
    for sim in ("independent", "rigid"):
        rr = [x for r in results if r["condition"].endswith(sim) for x in r["rows"]]
        if rr:
            cov = sum(abs(x["z"]) <= 3 for x in rr)
            lines.append(f"\n{sim} simulator: {cov}/{len(rr)} reported values within 3 std "
                         f"({100 * cov / len(rr):.0f} %)")
    if not rows:
        lines.append("\nno value compared")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=1, help="seeds per condition (default 1)")
    ap.add_argument("--duration", type=float, default=30.0, help="log duration [s] (default 30)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="500 Hz only, fewer excitations")
    ap.add_argument("--long", action="store_true", help="also the 10-min (1 kHz) and 1-h (2 kHz) logs of rigid's "
                    "simulator (minutes each)")
    ap.add_argument("--only", default=None, help="only the conditions whose label contains this")
    ap.add_argument("--json", default=None, help="write every row here")
    ap.add_argument("--markdown", default=None, help="write the table here")
    ap.add_argument("--write-docs", action="store_true",
                    help="replace the table of docs/identify.md (between its validate_independent markers)")
    a = ap.parse_args()
    cases = [(c, s, a.duration) for c in conditions(a.quick, a.long) for s in range(a.seeds)
             if a.only is None or a.only in c.label]
    t0 = time.perf_counter()
    results: list[dict[str, Any]] = []
    if a.jobs > 1:
        from multiprocessing import Pool

        with Pool(a.jobs) as pool:
            results = list(pool.imap(run_one, cases))
    else:
        for case in cases:
            results.append(run_one(case))
            r = results[-1]
            what = r.get("error") or f"{len(r['rows'])} values"
            print(f"  {r['condition']} seed {r['seed']}: {what} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    lines = table(results)
    print("\n".join(lines))
    print(f"\n{len(cases)} analyses in {time.perf_counter() - t0:.0f} s")
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=1, default=float))
    if a.markdown:
        Path(a.markdown).write_text("\n".join(lines) + "\n")
    if a.write_docs:
        write_docs(lines)
    return 0


def write_docs(lines: Sequence[str], path: Path = ROOT / "docs" / "identify.md") -> None:
    """Replace the table between the ``validate_independent`` markers of ``path``."""
    begin, end = "<!-- validate_independent:begin -->", "<!-- validate_independent:end -->"
    text = path.read_text(encoding="utf-8")
    if begin not in text or end not in text:
        raise SystemExit(f"{path}: markers {begin} ... {end} not found")
    rows = "\n".join(x for x in lines if x.startswith("|"))
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    path.write_text(f"{head}{begin}\n{rows}\n{end}{tail}", encoding="utf-8")
    print(f"wrote the table into {path}; update its date and the coverage sentence below it", file=sys.stderr)


if __name__ == "__main__":
    raise SystemExit(main())

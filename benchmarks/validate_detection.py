"""Detection quality of every detector: false alarms on clean logs, detection of injected faults,
the trend's time to detect and its false-alarm rate, joint disagreement.

Four parts, each on logs (or histories) the benchmark makes itself:

1. **Clean corpus** (false alarms): logs of both simulators (rigid's :mod:`rigid.model` and the
   independent ``tests/independent/sim.py``) - chirps, stepped sines, multisines, random,
   pulses, production (a non-sinusoidal oscillation following the casting speed), 500 Hz to
   2 kHz, oil columns ringing at 40-150 Hz, slow valves, strong friction, standstills - each
   analysed by :func:`rigid.analyze` as a user runs it.  Every ``data_faults`` entry, every data
   problem (``data_problems``, a value withheld, a refusal, a clipping or unit warning of the
   loader) and every band flag of warning or danger severity that the same log without sensor
   noise and offsets does not raise is a false finding; reported per log-hour.
2. **Injected sensor faults and data problems** (detection): each fault at the smallest size
   that matters to a maintenance engineer and at ten times that, injected into every clean
   plant log it applies to, then the first stage of :func:`rigid.analyze` (``check_sweep``, the
   sensor-fault scan with its physics checks, the data-problem rules of the loaded log; a too
   low sample rate through the whole analysis).  Detected: a finding of the right kind on the
   right channel; misnamed: a finding of another kind on it.
3. **Trend** (``rigid.history.trend.series_trend``, fed with weekly parameter histories): the
   logs until a step or a 30 %/week growth is flagged, a limit crossing, for each baseline
   setting; the false alarms per rig-year on healthy rigs (every series of the report, weekly
   values scattered by their reported standard errors, assessed after every log).
4. **Joint runs** (``rigid.analyze`` with two logs): disagreement when the logs come from two
   states of the rig (internal leakage changed), none when they come from one.

Run:  python benchmarks/validate_detection.py [--quick] [--json OUT] [--markdown OUT.md]
                                              [--write-docs]

docs/detection.md quotes the table of a full run; ``tests/faults/test_detection_quality.py``
runs ``--quick``'s parts and asserts the goals.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT / "tests" / "faults", ROOT / "tests", ROOT):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

#: goals (docs/detection.md)
GOAL_DETECTION = 0.95
GOAL_GROWTH_LOGS = 4

Table = tuple[pd.DataFrame, dict[str, Any] | None]


# ============================================================================================
# 1. the clean corpus
# ============================================================================================
@dataclass(frozen=True)
class Case:
    """One clean log: how it is made and how the same log is made without sensor noise and
    offsets (to tell a band flag of the machine from one of the sensors)."""

    name: str
    simulator: str  # "independent" or "rigid"
    build: Callable[[], Table]
    noiseless: Callable[[], Table] | None = None
    plant: bool = True  # a 2-DoF plant log (faults are injected into these)


def _ind(*args: Any, **kw: Any) -> Table:
    from independent.sim import simulate_log

    log, truth = simulate_log(*args, **kw)
    return log.data, truth["rig"]


def _ind_case(name: str, excitation: Any, *, fs: float = 1000.0, dur: float = 20.0, flows: bool = True,
              seed: int = 1, params: dict[str, Any] | None = None, rig: str = "plant", **over: Any) -> Case:
    kw: dict[str, Any] = dict(fs_hz=fs, duration_s=dur, flows=flows, seed=seed, excitation_params=params or {},
                              **over)
    return Case(name, "independent", lambda: _ind(rig, excitation, **kw),
                lambda: _ind(rig, excitation, noise=False, sensor_errors=False, **kw), plant=rig == "plant")


_SWEEP = {"f0_hz": 1.0, "f1_hz": 7.0, "stroke_m": 0.004}


def _rigid_case(name: str, osc: Callable[[], Any], exc: Callable[[], Any], *, rate: float = 1000.0,
                flows: bool = True, seed: int = 2) -> Case:
    from rigid.cli import rig_for
    from rigid.model import SensorNoise, simulate

    def make(noise: Any) -> Table:
        o = osc()
        return simulate(o, exc(), rate_hz=rate, noise=noise, seed=seed, flows=flows).table, rig_for(o)
    return Case(name, "rigid", lambda: make(SensorNoise()), lambda: make(None))


def _plant() -> Any:
    from rigid.model import get_preset

    return get_preset("plant")


def _plant_beta(beta: float) -> Callable[[], Any]:
    def make() -> Any:
        osc = _plant()
        return replace(osc, cylinder_left=replace(osc.cylinder_left, bulk_modulus_Pa=beta),
                       cylinder_right=replace(osc.cylinder_right, bulk_modulus_Pa=beta))
    return make


def _chirp(f1: float = 7.0, dur: float = 20.0, stroke: float = 0.002) -> Callable[[], Any]:
    from rigid.model import LinearChirp

    return lambda: LinearChirp(f0_hz=1.0, f1_hz=f1, duration_s=dur, stroke_m=stroke)


def _log_chirp() -> Any:
    from rigid.model import LogChirp

    return LogChirp(f0_hz=1.0, f1_hz=7.0, duration_s=20.0, stroke_m=0.002)


def _stepped() -> Any:
    from rigid.model import SteppedSine

    return SteppedSine(freqs_hz=tuple(1.0 + 0.5 * i for i in range(13)), dwell_s=1.6, stroke_m=0.002)


def _fixed() -> Any:
    from rigid.model import FixedSine

    return FixedSine(freq_hz=3.2, duration_s=15.0, stroke_m=0.003)


def _from_clean(key: str, plant: bool) -> Case:
    from _clean import CLEAN

    sim = key.split("/")[0]
    return Case(f"{key.split('/')[1]}", sim, CLEAN[key], None, plant=plant)


def corpus(quick: bool) -> list[Case]:
    """The clean logs (``quick``: a subset covering both simulators and the hard cases)."""
    production = {"stroke_m": 0.004, "speed_m_min": (0.8, 1.6), "hz_per_m_min": 2.0, "nonsinusoidal": 0.25}
    multisine = {"f0_hz": 1.0, "f1_hz": 7.0, "period_s": 10.0, "stroke_m": 0.004}
    cases = [
        _ind_case("chirp flows 1 kHz", "linear_chirp", params=_SWEEP),
        _ind_case("multisine flows 1 kHz", "multisine", dur=30.0, params=multisine),
        _ind_case("multisine 6 mm flows 1 kHz", "multisine", dur=30.0, params={**multisine, "stroke_m": 0.006}),
        _ind_case("production flows 1 kHz", "production", dur=30.0, params=production),
        _ind_case("random no-q 500 Hz", "random", fs=500.0, flows=False, params=_SWEEP),
        _rigid_case("chirp flows 1 kHz", _plant, _chirp()),
        _rigid_case("stepped no-q 500 Hz", _plant, _stepped, rate=500.0, flows=False),
    ]
    if quick:
        return cases
    cases += [
        _ind_case("chirp no-q 500 Hz", "linear_chirp", fs=500.0, flows=False, params=_SWEEP, seed=2),
        _ind_case("log chirp flows 2 kHz", "log_chirp", fs=2000.0, params=_SWEEP, seed=3),
        _ind_case("stepped flows 1 kHz", "stepped", dur=26.0, params={**_SWEEP, "step_hz": 0.5, "ramp_s": 0.5}),
        _ind_case("multisine no-q 500 Hz", "multisine", fs=500.0, dur=30.0, flows=False, params=multisine, seed=4),
        _ind_case("random flows 2 kHz", "random", fs=2000.0, params=_SWEEP, seed=5),
        _ind_case("prbs flows 1 kHz", "prbs", params={"stroke_m": 0.002, "clock_hz": 6.0, "f1_hz": 7.0}, seed=6),
        _ind_case("production no-q 500 Hz", "production", fs=500.0, dur=30.0, flows=False, params=production,
                  seed=7),
        _ind_case("production flows 2 kHz", "production", fs=2000.0, dur=30.0, params=production, seed=8),
        _ind_case("fixed 3.2 Hz flows 1 kHz", "fixed", params={"freq_hz": 3.2, "stroke_m": 0.005}),
        _ind_case("pitch chirp flows 1 kHz", "linear_chirp", params={**_SWEEP, "stroke_m": 0.003}, mode="pitch"),
        _ind_case("oil column 40 Hz", "linear_chirp", params={**_SWEEP, "f1_hz": 12.0}, bulk_modulus_Pa=0.87e9),
        _ind_case("oil column 100 Hz", "linear_chirp", params={**_SWEEP, "f1_hz": 15.0}, mass_kg=4000.0,
                  inertia_kgm2=1700.0, bulk_modulus_Pa=1.5e9),
        _ind_case("slow valve (20 Hz spool)", "linear_chirp", params=_SWEEP, spool_time_s=1 / (2 * math.pi * 20)),
        _ind_case("friction 3x", "linear_chirp", params=_SWEEP, coulomb_left_N=4800.0, coulomb_right_N=3900.0),
        _ind_case("1dof pulses 1 kHz", "pulses", rig="1dof", flows=False,
                  params={"stroke_m": 0.01, "hold_s": 0.5, "move_s": 0.1}),
        _rigid_case("chirp no-q 500 Hz", _plant, _chirp(), rate=500.0, flows=False, seed=3),
        _rigid_case("chirp flows 2 kHz", _plant, _chirp(), rate=2000.0, seed=4),
        _rigid_case("log chirp flows 1 kHz", _plant, _log_chirp, seed=5),
        _rigid_case("fixed 3.2 Hz flows 1 kHz", _plant, _fixed, seed=6),
        _rigid_case("oil column 40 Hz", _plant_beta(0.8e9), _chirp(12.0), seed=7),
    ]
    for key, plant in (("independent/stepped_500hz", True), ("independent/stiff_140hz", True),
                       ("independent/worn_leakage_5x", True), ("independent/warming_oil", True),
                       ("independent/standstill", False), ("independent/standstill_plant", True),
                       ("independent/force_1dof", False), ("rigid/stiff_140hz", True),
                       ("rigid/worn_leakage_5x", True), ("rigid/warming_oil", True),
                       ("rigid/standstill_plant", True), ("rigid/force_1dof", False)):
        cases.append(_from_clean(key, plant))
    return cases


def _load(table: pd.DataFrame, rig: dict[str, Any] | None, name: str) -> Any:
    """The log as ``rigid analyze`` loads it (``check_sweep``: clipping, gaps, jitter)."""
    from rigid.io import check_sweep, rig_from_dict

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return check_sweep(table, rig=rig_from_dict(rig) if rig else None, path=name)


#: words of a loader warning that is a finding (clipping, a unit), not a note (a resampled grid)
_ALARM_WORDS = ("clipp", "saturat", "unit", "implausible")


def findings(report: dict[str, Any], log_warnings: Sequence[str]) -> dict[str, list[str]]:
    """Every finding of an analysis, by detector: ``sensor`` (``data_faults`` of the signal scan
    and the physics checks), ``data`` (data problems, withheld values, the rate and plausibility
    findings, loader warnings about clipping or units), ``bands`` (warning or danger)."""
    out: dict[str, list[str]] = {"sensor": [], "data": [], "bands": []}
    for f in report.get("data_faults", []):
        key = "data" if f["kind"] in ("low_rate", "implausible_value") else "sensor"
        out[key].append(f"{f['kind']} {f['channel']}")
    for p in report.get("data_problems", []):
        out["data"].append(f"{p['kind']} {p.get('channel') or p.get('parameter') or ''}: {p['message'][:80]}")
    for n, p in report.get("parameters", {}).items():
        if str(p.get("reason", "")).startswith("withheld") and not report.get("data_problems"):
            out["data"].append(f"withheld {n}")
    out["data"] += [f"loader: {w[:80]}" for w in log_warnings if any(k in w.lower() for k in _ALARM_WORDS)]
    for b in report.get("bands", []):
        if b["severity"] in ("warning", "danger"):
            out["bands"].append(f"{b['kind']} {b['side']} {b['f_lo_hz']:.3g}-{b['f_hi_hz']:.3g} Hz")
    return out


def _analyse(logs: Sequence[Any]) -> dict[str, Any]:
    import rigid

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rigid.analyze(list(logs), generated=None, output_error=False).report


def run_clean(case: Case, built: Table | None = None) -> dict[str, Any]:
    """One clean log analysed (``built``: its table and rig when made already): its findings
    (band flags the noise-free log also raises are the machine's, not false)."""
    t0 = time.perf_counter()
    table, rig = built if built is not None else case.build()
    log = _load(table, rig, f"{case.simulator}-{case.name}.csv")
    out: dict[str, Any] = {"case": case.name, "simulator": case.simulator, "duration_s": float(log.t[-1] - log.t[0]),
                           "rate_hz": float(log.rate_hz)}
    try:
        rep = _analyse([log])
    except Exception as e:  # noqa: BLE001 - a refusal of a clean log is a false data problem
        out.update(found={"sensor": [], "data": [f"refused: {type(e).__name__}: {str(e)[:100]}"], "bands": []},
                   seconds=time.perf_counter() - t0)
        return out
    found = findings(rep, log.warnings)
    if found["bands"] and case.noiseless is not None:
        nt, nr = case.noiseless()
        machine = set(findings(_analyse([_load(nt, nr, "noiseless.csv")]), [])["bands"])
        kinds = {b.split()[0] + b.split()[1] for b in machine}
        out["machine_bands"] = sorted(machine)
        found["bands"] = [b for b in found["bands"] if b.split()[0] + b.split()[1] not in kinds]
    out.update(found=found, seconds=time.perf_counter() - t0)
    return out


# ============================================================================================
# 2. injected faults
# ============================================================================================
@dataclass(frozen=True)
class Fault:
    """A fault injected at ``sizes`` (the realistic one, then ten times it); ``kinds``: the
    finding that names it, on one of ``channels``; ``needs``: channels the log must have."""

    name: str
    kinds: tuple[str, ...]
    channels: tuple[str, ...]
    sizes: tuple[float, ...]
    unit: str
    inject: Callable[[pd.DataFrame, float, np.random.Generator], pd.DataFrame]
    needs: tuple[str, ...] = ()
    full: bool = False  # found only by the whole analysis (the identified modes)
    what: str = ""


def _times(df: pd.DataFrame, rng: np.random.Generator, n: int = 1, lo: float = 0.25, hi: float = 0.75) -> list[int]:
    """``n`` random rows in the middle of the log, away from each other."""
    m = len(df)
    return sorted(int(i) for i in rng.choice(np.arange(int(lo * m), int(hi * m)), size=n, replace=False))


def _add_at(df: pd.DataFrame, name: str, rows: Sequence[int], size: float, rng: np.random.Generator) -> pd.DataFrame:
    out = df.copy()
    x = out[name].to_numpy(dtype=float).copy()
    for i in rows:
        x[i] += size * (1.0 if rng.random() < 0.5 else -1.0)
    out[name] = x
    return out


def _spike(name: str) -> Callable[[pd.DataFrame, float, np.random.Generator], pd.DataFrame]:
    return lambda df, size, rng: _add_at(df, name, _times(df, rng), size, rng)


def _dropouts(df: pd.DataFrame, n: float, rng: np.random.Generator) -> pd.DataFrame:
    out = df.copy()
    x = out["p_left_a"].to_numpy(dtype=float).copy()
    x[_times(df, rng, int(n), 0.05, 0.95)] = 0.0  # the logger writes 0 for a sample it missed
    out["p_left_a"] = x
    return out


def _step(df: pd.DataFrame, size: float, rng: np.random.Generator) -> pd.DataFrame:
    out = df.copy()
    i = _times(df, rng, 1, 0.3, 0.7)[0]
    x = out["p_left_a"].to_numpy(dtype=float).copy()
    x[i:] += size * (1.0 if rng.random() < 0.5 else -1.0)
    out["p_left_a"] = x
    return out


def _stuck(df: pd.DataFrame, seconds: float, rng: np.random.Generator) -> pd.DataFrame:
    out = df.copy()
    t = out["t"].to_numpy()
    i = _times(df, rng, 1, 0.3, 0.6)[0]
    x = out["z_left"].to_numpy(dtype=float).copy()
    x[(t >= t[i]) & (t < t[i] + seconds)] = x[i]
    out["z_left"] = x
    return out


def _clip(df: pd.DataFrame, frac: float, rng: np.random.Generator) -> pd.DataFrame:
    """``p_left_a`` saturates: the top ``frac`` of its range is cut (the sensor's full scale)."""
    out = df.copy()
    x = out["p_left_a"].to_numpy(dtype=float)
    lo, hi = float(x.min()), float(x.max())
    out["p_left_a"] = np.minimum(x, hi - frac * (hi - lo))
    return out


def _gain(df: pd.DataFrame, err: float, rng: np.random.Generator) -> pd.DataFrame:
    out = df.copy()
    x = out["z_left"].to_numpy(dtype=float)
    out["z_left"] = x.mean() + (1.0 - err) * (x - x.mean())
    return out


def _drift(df: pd.DataFrame, rel: float, rng: np.random.Generator) -> pd.DataFrame:
    out = df.copy()
    t = out["t"].to_numpy()
    ref = out["z_ref_left" if "z_ref_left" in out else "z_ref"].to_numpy()
    size = rel * 0.5 * float(np.ptp(ref)) * (1.0 if rng.random() < 0.5 else -1.0)
    out["z_left"] = out["z_left"].to_numpy() + size * (t - t[0]) / (t[-1] - t[0])
    return out


def _negate(name: str) -> Callable[[pd.DataFrame, float, np.random.Generator], pd.DataFrame]:
    def f(df: pd.DataFrame, _size: float, _rng: np.random.Generator) -> pd.DataFrame:
        out = df.copy()
        out[name] = -df[name].to_numpy()
        return out
    return f


def _swap(a: str, b: str) -> Callable[[pd.DataFrame, float, np.random.Generator], pd.DataFrame]:
    def f(df: pd.DataFrame, _size: float, _rng: np.random.Generator) -> pd.DataFrame:
        out = df.copy()
        out[a], out[b] = df[b].to_numpy(), df[a].to_numpy()
        return out
    return f


def _dead_command(df: pd.DataFrame, _size: float, _rng: np.random.Generator) -> pd.DataFrame:
    out = df.copy()
    out["z_ref"] = 0.0
    return out


def _dead_pressure(df: pd.DataFrame, _size: float, rng: np.random.Generator) -> pd.DataFrame:
    """``p_right_b`` reads its noise around 0 (a broken cable)."""
    out = df.copy()
    out["p_right_b"] = np.round(2e4 * rng.standard_normal(len(df)) / 1e3) * 1e3
    return out


def _scale(name: str, factor: float) -> Callable[[pd.DataFrame, float, np.random.Generator], pd.DataFrame]:
    def f(df: pd.DataFrame, _size: float, _rng: np.random.Generator) -> pd.DataFrame:
        out = df.copy()
        for c in [c for c in df.columns if c.startswith(name)]:
            out[c] = df[c].to_numpy() * factor
        return out
    return f


def _decimate(df: pd.DataFrame, q: float, _rng: np.random.Generator) -> pd.DataFrame:
    return df.iloc[::int(q)].reset_index(drop=True)


FAULTS: tuple[Fault, ...] = (
    Fault("pressure spike", ("outlier",), ("p_left_a",), (10e5, 100e5), "bar", _spike("p_left_a"),
          what="one sample of p_left_a off by 10 bar (5 % of the supply pressure: a peak pressure read wrong)"),
    Fault("displacement spike", ("outlier",), ("z_left",), (1e-4, 1e-3), "mm", _spike("z_left"),
          what="one sample of z_left off by 0.1 mm (5 % of the stroke)"),
    Fault("dropouts (reads 0)", ("outlier",), ("p_left_a",), (1, 10), "samples", _dropouts,
          what="the logger writes 0 for 1 missed sample of p_left_a"),
    Fault("pressure zero step", ("offset_step",), ("p_left_a",), (5e5, 50e5), "bar", _step,
          what="p_left_a's zero jumps by 5 bar mid-log (8 kN on the force balance, 5x the friction)"),
    Fault("stuck displacement", ("stuck",), ("z_left",), (0.1, 1.0), "s", _stuck,
          what="z_left holds one value for 0.1 s (half a cycle at 5 Hz)"),
    Fault("clipped pressure", ("clipped", "stuck"), ("p_left_a",), (0.02, 0.2), "of range", _clip,
          what="p_left_a saturates: the top 2 % of its range is cut"),
    Fault("displacement gain", ("gain",), ("z_left",), (0.05, 0.5), "", _gain,
          what="z_left reads 5 % short (x 0.95)"),
    Fault("displacement drift", ("drift",), ("z_left",), (0.05, 0.5), "of amplitude", _drift,
          what="z_left's zero drifts by 5 % of the command amplitude over the log"),
    Fault("displacement sign", ("sign_flip",), ("z_left",), (1.0,), "", _negate("z_left")),
    Fault("pressure sign", ("sign_flip",), ("p_left_a",), (1.0,), "", _negate("p_left_a")),
    Fault("swapped chambers", ("swapped",), ("p_left_a", "p_left_b"), (1.0,), "", _swap("p_left_a", "p_left_b")),
    Fault("swapped displacements", ("swapped",), ("z_left", "z_right"), (1.0,), "", _swap("z_left", "z_right"),
          needs=("q_left_a",)),
    Fault("dead command", ("dead",), ("z_ref",), (1.0,), "", _dead_command, needs=("z_ref",)),
    Fault("dead pressure", ("dead", "stuck", "units"), ("p_right_b",), (1.0,), "", _dead_pressure),
    Fault("displacement in mm", ("units",), ("z_left", "z_right"), (1.0,), "", _scale("z_", 1000.0),
          what="z in mm read as m (no unit declared)"),
    Fault("pressure in bar", ("units",), ("p_left_a", "p_left_b", "p_right_a", "p_right_b"), (1.0,), "",
          _scale("p_", 1e-5), what="pressures in bar read as Pa (no unit declared)"),
    Fault("time in ms", ("sampling",), ("t",), (1.0,), "", _scale("t", 1000.0), what="t in ms read as s"),
    Fault("too low a rate", ("low_rate",), ("t",), (5.0, 10.0), "x decimated", _decimate, full=True,
          what="the log decimated 5x (200 Hz at 1 kHz: the oil column's 47 Hz mode has 4 samples per period)"),
)


def _scan(table: pd.DataFrame, rig: dict[str, Any] | None) -> tuple[list[tuple[str, str]], str]:
    """The first stage of ``rigid analyze``: (kind, channel) of every finding, and the refusal."""
    from rigid.exceptions import RigidError
    from rigid.io.faults import sensor_problems
    from rigid.pipeline import _sensor_faults
    from rigid.report.problems import log_problems

    try:
        log = _load(table, rig, "faulty.csv")
        found, fixed, _pieces = _sensor_faults(log)
    except RigidError as e:
        return [], str(e)
    hits = [(f.kind, c) for f in found for c in (f.channels or (f.channel,))]
    hits += [(p["kind"], p.get("channel") or "") for p in sensor_problems(found) + log_problems(fixed)]
    hits += [("clipped", w.split("channel ")[1].split()[0].strip(":,'\"") if "channel " in w else "")
             for w in log.warnings if "clipp" in w.lower() or "saturat" in w.lower()]
    return hits, ""


def _full(table: pd.DataFrame, rig: dict[str, Any] | None) -> tuple[list[tuple[str, str]], str]:
    try:
        rep = _analyse([_load(table, rig, "faulty.csv")])
    except Exception as e:  # noqa: BLE001 - a refusal is a result
        return [], str(e)
    return [(f["kind"], c) for f in rep["data_faults"] for c in f["channels"]] + \
        [(p["kind"], p.get("channel") or "") for p in rep.get("data_problems", [])], ""


def run_fault(fault: Fault, size: float, bases: Sequence[tuple[str, Table]], seed: int) -> dict[str, Any]:
    """``fault`` at ``size`` into every base log it applies to: detected, misnamed, missed."""
    rng = np.random.default_rng(seed)
    res = {"fault": fault.name, "size": size, "unit": fault.unit, "n": 0, "detected": 0, "misnamed": 0,
           "missed": []}
    for name, (table, rig) in bases:
        if not all(c in table.columns for c in fault.channels + fault.needs if c != "t"):
            continue
        bad = fault.inject(table, size, rng)
        if len(bad) == len(table):  # how many samples the fault changed (a small clip cuts only a few peaks)
            res.setdefault("changed", []).append(int(sum(
                np.count_nonzero(bad[c].to_numpy() != table[c].to_numpy()) for c in fault.channels if c in bad)))
        hits, refusal = (_full if fault.full else _scan)(bad, rig)
        mine = [k for k, c in hits if c in fault.channels]
        ok = any(k in fault.kinds for k in mine) or (
            bool(refusal) and any(f"channel {c}" in refusal or f"{c}:" in refusal for c in fault.channels))
        res["n"] += 1
        if ok:
            res["detected"] += 1
        else:
            res["missed"].append(f"{name}: {sorted(set(hits))[:4]} {refusal[:80]}")
            if mine:
                res["misnamed"] += 1
    return res


# ============================================================================================
# 3. the trend
# ============================================================================================
#: relative standard errors per log of the series of a plant report (typical figures of the
#: identification on 30-s logs, docs/identify.md) and whether the report has them per side
TREND_SERIES = {"leakage_internal_left_m5_per_Ns": 0.03, "leakage_internal_right_m5_per_Ns": 0.03,
                "leakage_external_left_m5_per_Ns": 0.15, "leakage_external_right_m5_per_Ns": 0.15,
                "friction_coulomb_left_N": 0.02, "friction_coulomb_right_N": 0.02,
                "bulk_modulus_Pa": 0.01, "hydraulic_stiffness_left_N_per_m": 0.01,
                "hydraulic_stiffness_right_N_per_m": 0.01, "mass_kg": 0.002, "inertia_kgm2": 0.003,
                "stiffness_heave_N_per_m": 0.01, "stiffness_pitch_Nm_per_rad": 0.01,
                "damping_heave_Ns_per_m": 0.05, "mechanical_1_hz": 0.002, "mechanical_2_hz": 0.003,
                "integrated_1_hz": 0.003, "integrated_2_hz": 0.004}
LEAK = "leakage_internal_left_m5_per_Ns"
T0 = _dt.datetime(2026, 1, 5, 6, 0, tzinfo=_dt.timezone.utc)
BASELINES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("default (8 logs)", {}), ("--baseline-logs 4", {"baseline_logs": 4}),
    ("--baseline-logs 12", {"baseline_logs": 12}), ("--baseline-until week 6", {"baseline_until": "2026-02-12"}))


def _frame(values: Sequence[float], stds: Sequence[float], unit: str = "SI") -> pd.DataFrame:
    n = len(values)
    return pd.DataFrame({"time": [T0 + _dt.timedelta(weeks=i) for i in range(n)], "value": list(values),
                         "std": list(stds), "unit": [unit] * n, "path": [f"week{i:02d}.csv" for i in range(n)]})


def _first_flag(name: str, values: Sequence[float], stds: Sequence[float], kw: dict[str, Any],
                limits: dict[str, Any] | None = None, wanted: tuple[str, ...] = ("look at", "act")) -> int | None:
    """The number of logs after which the series is first flagged (None: never)."""
    from rigid.history.trend import series_trend

    for k in range(1, len(values) + 1):
        s = series_trend(name, _frame(values[:k], stds[:k]), limits=limits, **kw)
        if s.status in wanted:
            return k
    return None


def _scatter(rng: np.random.Generator, level: float, rel: float, n: int, extra: float = 0.0) -> tuple[list, list]:
    """``n`` weekly values of a healthy series: the reported error ``rel`` (relative) and, on
    top, an unreported between-log scatter of ``extra`` times it."""
    s = rel * level
    x = level + s * rng.standard_normal(n) + extra * s * rng.standard_normal(n)
    return list(x), [s] * n


def run_trend(quick: bool) -> dict[str, Any]:
    """Logs until flagged (step, growth, limit) per baseline setting; false alarms per rig-year."""
    rng = np.random.default_rng(24)
    out: dict[str, Any] = {"detect": [], "healthy": []}
    lvl = 3e-12
    n_rep = 4 if quick else 25
    scenarios = [("growth 30 %/week from the first log", lambda i: 1.30 ** i, 16, None),
                 ("step +50 % at log 10", lambda i: 1.5 if i >= 9 else 1.0, 20, 10),
                 ("step x5 at log 10", lambda i: 5.0 if i >= 9 else 1.0, 20, 10),
                 ("limit 3x baseline, growth 25 %/week", lambda i: 1.25 ** i, 16, None)]
    for label, shape, n, start in scenarios:
        for bname, kw in (BASELINES if not quick else BASELINES[:2] + BASELINES[3:]):
            ks = []
            for _ in range(n_rep):
                x, s = _scatter(rng, lvl, TREND_SERIES[LEAK], n)
                x = [v * shape(i) for i, v in enumerate(x)]
                s = [sv * shape(i) for i, sv in enumerate(s)]
                if label.startswith("limit"):
                    k = _first_flag(LEAK, x, s, kw, limits={"leakage_internal_left": "3x baseline"}, wanted=("act",))
                else:
                    k = _first_flag(LEAK, x, s, kw)
                ks.append(k)
            cross = (math.ceil(math.log(3) / math.log(1.25)) + 1) if label.startswith("limit") else None
            out["detect"].append({"scenario": label, "baseline": bname, "logs": ks, "start": start,
                                  "true_crossing_log": cross})
    years = 4 if quick else 40
    series = list(TREND_SERIES) if not quick else [LEAK, "friction_coulomb_left_N", "integrated_1_hz"]
    for extra in (0.0, 0.5):
        alarms = 0
        what: list[str] = []
        for _y in range(years):
            for name in series:
                x, s = _scatter(rng, 1.0, TREND_SERIES[name], 52, extra)
                k = _first_flag(name, x, s, {})
                if k is not None:
                    alarms += 1
                    what.append(f"{name} after {k} logs")
        out["healthy"].append({"extra_scatter": extra, "rig_years": years, "series": len(series), "alarms": alarms,
                               "what": what[:5]})
    return out


# ============================================================================================
# 4. joint runs
# ============================================================================================
def run_joint(quick: bool) -> list[dict[str, Any]]:
    """Two logs of one rig analysed together: same state (no disagreement may be found) or the
    internal leakage of the left cylinder changed by ``factor`` (it must be)."""
    from rigid.cli import rig_for
    from rigid.model import SensorNoise, get_preset, simulate

    out = []
    factors = (1.0, 1.5) if quick else (1.0, 1.5, 6.0)
    pairs = 1 if quick else 3
    for sim in ("independent", "rigid"):
        for factor in factors:
            for k in range(pairs):
                if sim == "independent":
                    base = 3e-12
                    a = _ind("plant", "linear_chirp", fs_hz=1000.0, duration_s=20.0, seed=40 + k, excitation_params=_SWEEP)
                    b = _ind("plant", "stepped" if k % 2 else "linear_chirp", fs_hz=1000.0, duration_s=20.0,
                             seed=60 + k, excitation_params={**_SWEEP, "step_hz": 0.5, "ramp_s": 0.5},
                             leakage_internal_left_m5_per_Ns=base * factor)
                else:
                    osc = get_preset("plant")
                    osc2 = replace(osc, cylinder_left=replace(
                        osc.cylinder_left, leakage_internal_m5_per_Ns=osc.cylinder_left.leakage_internal_m5_per_Ns
                        * factor))
                    exc = _chirp(stroke=0.002)()
                    a = (simulate(osc, exc, rate_hz=1000.0, noise=SensorNoise(), seed=40 + k).table, rig_for(osc))
                    b = (simulate(osc2, _chirp(f1=6.0, stroke=0.0025)(), rate_hz=1000.0, noise=SensorNoise(),
                                  seed=60 + k).table, rig_for(osc))
                logs = [_load(a[0], a[1], f"a{k}.csv"), _load(b[0], b[1], f"b{k}.csv")]
                try:
                    rep = _analyse(logs)
                    joint = [p for p in rep.get("data_problems", []) if p["kind"] == "joint"]
                    named = [p.get("disagreement", "") for p in joint]
                except Exception as e:  # noqa: BLE001 - a refusal is a result
                    joint, named = [], [f"refused: {e}"]
                out.append({"simulator": sim, "factor": factor, "pair": k, "disagreement": bool(joint),
                            "leakage_named": any("leakage_internal_left" in n for n in named), "named": named})
    return out


# ============================================================================================
# the table
# ============================================================================================
def run(quick: bool, say: Callable[[str], None] = lambda m: None) -> dict[str, Any]:
    t0 = time.perf_counter()
    res: dict[str, Any] = {"quick": quick, "date": _dt.date.today().isoformat()}
    cases = corpus(quick)
    res["clean"] = []
    bases: list[tuple[str, Table]] = []
    for c in cases:
        built = c.build()
        r = run_clean(c, built)
        res["clean"].append(r)
        say(f"clean {c.simulator} {c.name}: {sum(len(v) for v in r['found'].values())} findings "
            f"({time.perf_counter() - t0:.0f} s)")
        if c.plant:
            bases.append((f"{c.simulator} {c.name}", built))
    res["faults"] = []
    for i, f in enumerate(FAULTS):
        for j, size in enumerate(f.sizes):
            use = bases[:3] if (f.full and quick) else bases[:6] if f.full else bases if quick else bases[::2]
            res["faults"].append(run_fault(f, size, use, seed=1000 * i + j))
            r = res["faults"][-1]
            say(f"fault {f.name} {size:g}: {r['detected']}/{r['n']} ({time.perf_counter() - t0:.0f} s)")
    res["trend"] = run_trend(quick)
    say(f"trend ({time.perf_counter() - t0:.0f} s)")
    res["joint"] = run_joint(quick)
    res["seconds"] = time.perf_counter() - t0
    return res


def _size_text(f: dict[str, Any]) -> str:
    v, u = f["size"], f["unit"]
    if u == "bar":
        return f"{v / 1e5:g} bar"
    if u == "mm":
        return f"{v * 1e3:g} mm"
    if u in ("of range", "of amplitude"):
        return f"{100 * v:g} % {u}"
    if u == "":
        return f"{100 * v:g} %" if v != 1.0 else "-"
    return f"{v:g} {u}"


def table(res: dict[str, Any]) -> list[str]:
    """The markdown tables of a run."""
    lines: list[str] = []
    clean = res["clean"]
    hours = sum(r["duration_s"] for r in clean) / 3600.0
    lines += ["| clean corpus | logs | log-hours | sensor faults | data problems | flagged bands |",
              "|---|---|---|---|---|---|"]
    for sim in ("independent", "rigid"):
        rs = [r for r in clean if r["simulator"] == sim]
        h = sum(r["duration_s"] for r in rs) / 3600.0
        cnt = {k: sum(len(r["found"][k]) for r in rs) for k in ("sensor", "data", "bands")}
        lines.append(f"| {sim} simulator | {len(rs)} | {h:.3f} | " + " | ".join(
            f"{cnt[k]} ({cnt[k] / h:.0f}/h)" for k in ("sensor", "data", "bands")) + " |")
    tot = {k: sum(len(r["found"][k]) for r in clean) for k in ("sensor", "data", "bands")}
    lines.append(f"| **both** | {len(clean)} | {hours:.3f} | " + " | ".join(
        f"**{tot[k]}** ({tot[k] / hours:.0f}/h)" for k in ("sensor", "data", "bands")) + " |")
    twin = {c.name for c in corpus(False) if c.noiseless is not None}
    false = [f"{r['simulator']} {r['case']}: {x}" + ("" if k != "bands" or r["case"] in twin else
                                                       " (no noise-free twin: not told from the machine)")
             for r in clean for k, v in r["found"].items() for x in v]
    if false:
        lines += ["", "Findings:", *[f"- {x}" for x in false[:30]]]
    lines += ["", "| injected fault | size | samples changed (median, fewest) | found as | detected | misnamed |",
              "|---|---|---|---|---|---|"]
    for f in res["faults"]:
        rate = f["detected"] / f["n"] if f["n"] else float("nan")
        ch = f.get("changed") or []
        changed = f"{int(np.median(ch))}, {min(ch)}" if ch else "-"
        lines.append(f"| {f['fault']} | {_size_text(f)} | {changed} | {', '.join(_fault(f['fault']).kinds)} | "
                     f"{f['detected']}/{f['n']} ({100 * rate:.0f} %) | {f['misnamed']} |")
    lines += ["", "| trend scenario | baseline | logs until flagged (median, worst) | flagged |", "|---|---|---|---|"]
    for d in res["trend"]["detect"]:
        ks = [k for k in d["logs"] if k is not None]
        med = f"{int(np.median(ks))}, {max(ks)}" if ks else "-"
        extra = ""
        if d["start"]:
            extra = f" (the change at log {d['start']})"
        if d["true_crossing_log"]:
            extra = f" (3x reached at log {d['true_crossing_log']})"
        lines.append(f"| {d['scenario']}{extra} | {d['baseline']} | {med} | {len(ks)}/{len(d['logs'])} |")
    lines += ["", "| healthy rigs (weekly logs) | rig-years | series | false alarms | per rig-year |",
              "|---|---|---|---|---|"]
    for h in res["trend"]["healthy"]:
        what = ("scatter as reported" if h["extra_scatter"] == 0 else
                f"an unreported scatter of {h['extra_scatter']:g} x the reported error on top")
        lines.append(f"| {what} | {h['rig_years']} | {h['series']} | {h['alarms']} | "
                     f"{h['alarms'] / h['rig_years']:.2f} |")
    lines += ["", "| joint run (two logs) | simulator | pairs | disagreement found | leakage named |",
              "|---|---|---|---|---|"]
    for sim in ("independent", "rigid"):
        for factor in sorted({j["factor"] for j in res["joint"]}):
            js = [j for j in res["joint"] if j["simulator"] == sim and j["factor"] == factor]
            if not js:
                continue
            what = "one rig state" if factor == 1.0 else f"left internal leakage x{factor:g}"
            lines.append(f"| {what} | {sim} | {len(js)} | {sum(j['disagreement'] for j in js)} | "
                         f"{sum(j['leakage_named'] for j in js)} |")
    return lines


def _fault(name: str) -> Fault:
    return next(f for f in FAULTS if f.name == name)


def write_docs(lines: Sequence[str], res: dict[str, Any], path: Path = ROOT / "docs" / "detection.md") -> None:
    """Replace the tables between the ``validate_detection`` markers of ``path``."""
    begin, end = "<!-- validate_detection:begin -->", "<!-- validate_detection:end -->"
    text = path.read_text(encoding="utf-8")
    if begin not in text or end not in text:
        raise SystemExit(f"{path}: markers {begin} ... {end} not found")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    stamp = f"Measured on {res['date']} ({'--quick' if res['quick'] else 'full run'}, {res['seconds']:.0f} s)."
    path.write_text(f"{head}{begin}\n{stamp}\n\n" + "\n".join(lines) + f"\n{end}{tail}", encoding="utf-8")
    print(f"wrote the tables into {path}", file=sys.stderr)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the CI subset (a few clean logs, fewer repetitions)")
    ap.add_argument("--json", default=None, help="write every result here")
    ap.add_argument("--markdown", default=None, help="write the tables here")
    ap.add_argument("--write-docs", action="store_true",
                    help="replace the tables of docs/detection.md (between its validate_detection markers)")
    a = ap.parse_args()
    res = run(a.quick, say=lambda m: print(f"  {m}", file=sys.stderr))
    lines = table(res)
    print("\n".join(lines))
    print(f"\n{res['seconds']:.0f} s")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1, default=float))
    if a.markdown:
        Path(a.markdown).write_text("\n".join(lines) + "\n")
    if a.write_docs:
        write_docs(lines, res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

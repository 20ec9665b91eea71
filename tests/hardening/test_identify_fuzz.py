"""Fuzzing the analysis with excitation shapes, lengths, rates, rigs and degenerate channels.

Each case is drawn from its seed: a rig (the independent simulator's ``plant`` in heave or pitch,
with or without flow meters, its ``1dof`` force drive closed-loop or open-loop, ``1dof-damper``,
``1dof-2mass``; rigid's own simulator, presets ``plant`` and ``paper-1dof-spring``), an
excitation (every kind of :data:`independent.excitations.KINDS`, a composite of several, with
random parameters; rigid's own excitations for its simulator), a length of 3-60 s, a rate of
200 Hz-2 kHz, and at times a degenerate channel (held constant, a NaN stretch, clipped, left out).
Each log goes through :func:`rigid.analyze`; a few also through ``rigid analyze`` as a subprocess.

Asserted for every case: no exception other than rigid's documented errors
(:class:`rigid.exceptions.RigidError`); from the command line an exit status of 0, 1 or 4 (never
3, the internal error) and a one-line stderr.  Where the truth is known (no degenerate channel),
every identified value with a truth lies within 3 std plus a tolerance of it, and a value the
log's rig does not have (a mass behind a damper, one mass for a two-mass structure) is null.

CI runs a fixed seeded set of short cases; ``RIGID_FUZZ_N=500`` draws that many cases of any
length (``RIGID_FUZZ_SEED`` moves the first seed) for a long run.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from independent.excitations import KINDS
from independent.sim import simulate_log
from rigid.exceptions import RigidError
from rigid.io import Source, SweepLog, rig_from_dict, save_sweep

LONG_N = int(os.environ.get("RIGID_FUZZ_N", "0"))
FIRST_SEED = int(os.environ.get("RIGID_FUZZ_SEED", "0"))
#: the CI set: this many seeded short cases, the first CLI_CASES of them also from the command line
CI_CASES = 24
CLI_CASES = 3

#: the rigs a case is drawn from
RIGS = ("plant-heave", "plant-pitch", "1dof", "1dof-open", "1dof-damper", "1dof-2mass",
        "rigid-plant", "rigid-paper-1dof-spring")
#: degenerate channels: none (most cases), or one of these
DEGENERATE = ("constant", "nan", "clipped", "missing")
#: a tolerance added to 3 std: relative, and absolute for values whose truth is near zero
REL_TOL = 0.02


@dataclass
class Case:
    seed: int
    rig: str
    excitation: Any
    params: dict[str, Any]
    duration_s: float
    rate_hz: float
    flows: bool = True
    degenerate: str | None = None
    channel: str | None = None
    notes: list[str] = field(default_factory=list)

    def label(self) -> str:
        exc = self.excitation if isinstance(self.excitation, str) else "+".join(s[0] for s in self.excitation)
        deg = f" {self.degenerate} {self.channel}" if self.degenerate else ""
        return (f"seed {self.seed}: {self.rig} {exc} {self.duration_s:.1f} s {self.rate_hz:.0f} Hz"
                f"{'' if self.flows else ' no flows'}{deg}")


# ---- drawing a case -------------------------------------------------------------------------
def _kind_params(kind: str, rng: np.random.Generator, rig: str, duration_s: float) -> dict[str, Any]:
    """Random parameters of one excitation kind, in ranges a rig of ``rig`` is driven with."""
    force_rig = rig in ("1dof-open", "1dof-2mass")
    lo, hi = (1.0, 40.0) if rig == "1dof-2mass" else (0.3, 9.0)
    f0 = float(rng.uniform(lo, 0.5 * hi))
    f1 = float(rng.uniform(f0 + 0.5, hi))
    p: dict[str, Any] = {"f0_hz": f0, "f1_hz": f1, "ramp_s": float(rng.uniform(0.0, min(1.5, duration_s / 4)))}
    if not force_rig:
        p["stroke_m"] = float(rng.choice([0.5e-3, 2e-3, 5e-3, 8e-3]))
    if kind == "fixed":
        p["freq_hz"] = float(rng.uniform(lo, hi))
    elif kind == "stepped":
        p["step_hz"] = float(rng.uniform(0.3, 2.0))
    elif kind == "multisine":
        p["period_s"] = float(rng.choice([2.0, 5.0, 10.0]))
    elif kind == "prbs":
        p["clock_hz"] = float(rng.uniform(2.0, 20.0))
    elif kind in ("pulses", "steps", "positioning"):
        p["hold_s"] = float(rng.uniform(0.2, 2.0))
        p["move_s"] = float(rng.uniform(0.05, 0.4))
        p["speed_m_s"] = float(rng.uniform(0.01, 0.2))
        p["accel_m_s2"] = float(rng.uniform(0.2, 3.0))
    elif kind == "production":
        p["nonsinusoidal"] = float(rng.uniform(0.0, 0.4))
        p["speed_change_s"] = float(rng.uniform(2.0, 8.0))
    return p


def draw(seed: int, *, short: bool) -> Case:
    """The case of ``seed``: short cases (CI) are 3-10 s at up to 1 kHz, long ones 3-60 s at up to 2 kHz."""
    rng = np.random.default_rng([7919, seed])
    rig = RIGS[seed % len(RIGS)] if short else str(rng.choice(RIGS))
    duration = float(rng.uniform(3.0, 10.0) if short else math.exp(rng.uniform(math.log(3.0), math.log(60.0))))
    rate = float(rng.choice([200.0, 250.0, 500.0, 1000.0] + ([] if short else [1500.0, 2000.0])))
    if rig == "1dof-2mass":
        rate = max(rate, 500.0)  # its modes near 13 and 30 Hz: a 200 Hz log barely holds them
    if rig.startswith("rigid-"):
        excitation: Any = str(rng.choice(["linear_chirp", "log_chirp", "stepped", "fixed"]))
        params = {"f0_hz": float(rng.uniform(0.5, 3.0)), "f1_hz": float(rng.uniform(4.0, 9.0)),
                  "stroke_m": float(rng.choice([1e-3, 3e-3, 6e-3])), "freq_hz": float(rng.uniform(1.0, 8.0)),
                  "dwell_s": float(rng.uniform(0.5, 3.0))}
    elif rng.uniform() < 0.25:  # several tests in one log
        n = int(rng.integers(2, 4))
        cuts = np.sort(rng.uniform(0.15, 0.85, n - 1))
        spans = np.diff(np.concatenate(([0.0], cuts, [1.0]))) * duration
        excitation = [(k, float(d), _kind_params(k, rng, rig, float(d)))
                      for k, d in zip(rng.choice(KINDS, n), spans)]
        params = {}
    else:
        excitation = str(rng.choice(KINDS))
        params = _kind_params(excitation, rng, rig, duration)
    case = Case(seed=seed, rig=rig, excitation=excitation, params=params, duration_s=duration, rate_hz=rate,
                flows=bool(rng.uniform() < 0.6))
    if rng.uniform() < 0.3:
        case.degenerate = str(rng.choice(DEGENERATE))
    return case


# ---- making its log ---------------------------------------------------------------------------
def _rigid_truth() -> Any:
    """tests/identify/_identify_truth.py (rigid's simulator's truth in the report's names)."""
    path = Path(__file__).resolve().parents[1] / "identify" / "_identify_truth.py"
    spec = importlib.util.spec_from_file_location("_identify_truth", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _rigid_log(case: Case) -> tuple[SweepLog, dict[str, Any]]:
    from rigid import model

    osc = model.get_preset(case.rig.removeprefix("rigid-"))
    p, d = case.params, case.duration_s
    freqs = np.arange(p["f0_hz"], p["f1_hz"], 0.5)
    exc = {"linear_chirp": lambda: model.LinearChirp(f0_hz=p["f0_hz"], f1_hz=p["f1_hz"], duration_s=d,
                                                     stroke_m=p["stroke_m"]),
           "log_chirp": lambda: model.LogChirp(f0_hz=p["f0_hz"], f1_hz=p["f1_hz"], duration_s=d, stroke_m=p["stroke_m"]),
           "stepped": lambda: model.SteppedSine(freqs_hz=tuple(freqs), dwell_s=d / freqs.size, stroke_m=p["stroke_m"]),
           "fixed": lambda: model.FixedSine(freq_hz=p["freq_hz"], stroke_m=p["stroke_m"], duration_s=d),
           }[case.excitation]()
    tr = _rigid_truth()
    res = model.simulate(osc, exc, rate_hz=case.rate_hz, noise=model.SensorNoise(), seed=case.seed,
                         flows=case.flows, force=osc.dof == 1)
    log = SweepLog(data=res.table, rig=rig_from_dict(tr.rig_dict(osc)), source=Source(path=f"fuzz-{case.seed}.csv"))
    return log, {"parameters": tr.truth_parameters(osc), "modes": tr.truth_modes(osc), "forbidden": (),
                 "any_mode_of": ()}


def _independent_log(case: Case) -> tuple[SweepLog, dict[str, Any]]:
    rig, kw = case.rig, {}
    if rig.startswith("plant-"):
        rig, kw = "plant", {"mode": rig.removeprefix("plant-"), "flows": case.flows}
    elif rig == "1dof-open":
        rig, kw = "1dof", {"closed_loop": 0.0}
    log, truth = simulate_log(rig, case.excitation, fs_hz=case.rate_hz, duration_s=case.duration_s, seed=case.seed,
                              excitation_params=case.params, name=f"fuzz-{case.seed}.csv", **kw)
    params, forbidden, any_of = dict(truth["parameters"]), (), ()
    if rig == "1dof-damper":  # no mass on the load cell's side, no spring
        params["stiffness_heave_N_per_m"], forbidden = 0.0, ("mass_kg",)
    elif rig == "1dof-2mass":
        # a band holding one of its modes (or none) is fitted by the 1-DoF model as that mode's
        # driving-point mass and stiffness (or the static ones): not asserted; a mode found must
        # be one of the structure's two
        any_of = tuple(truth["mode_names"].values())
    return log, {"parameters": params, "modes": truth["modes"], "forbidden": forbidden, "any_mode_of": any_of}


def _degrade(log: SweepLog, case: Case, rng: np.random.Generator) -> SweepLog:
    """``case.degenerate`` applied to one measured channel (named in ``case.channel``)."""
    data = log.data.copy()
    chans = [c for c in data.columns if c != "t" and not c.startswith("z_ref")]
    ch = case.channel = str(rng.choice(chans))
    x = data[ch].to_numpy(dtype=float).copy()
    n = x.size
    if case.degenerate == "constant":
        x[:] = float(np.nanmean(x))
    elif case.degenerate == "nan":
        i = int(rng.integers(0, n - 1))
        x[i:i + int(rng.integers(1, max(2, n // 5)))] = np.nan
    elif case.degenerate == "clipped":
        lo, hi = np.nanpercentile(x, [float(rng.uniform(2, 30)), float(rng.uniform(70, 98))])
        x = np.clip(x, lo, hi)
    else:  # missing
        data = data.drop(columns=[ch])
        return SweepLog(data=data, rig=log.rig, source=log.source)
    data[ch] = x
    return SweepLog(data=data, rig=log.rig, source=log.source)


def make(case: Case) -> tuple[SweepLog, dict[str, Any] | None]:
    """The case's log and its truth (None where a degenerate channel leaves no truth to compare)."""
    log, truth = _rigid_log(case) if case.rig.startswith("rigid-") else _independent_log(case)
    if case.degenerate:
        log = _degrade(log, case, np.random.default_rng([31, case.seed]))
        return log, None
    return log, truth


# ---- checking what came out -------------------------------------------------------------------
def beyond(report: dict[str, Any], truth: dict[str, Any]) -> list[str]:
    """Every value with a truth beyond 3 std + tolerance of it, and every value the rig has none of."""
    bad = []
    for name, p in report.get("parameters", {}).items():
        v = p.get("value")
        if v is None:
            continue
        if name in truth["forbidden"]:
            bad.append(f"{name} = {v:.5g} ± {p.get('std') or 0:.2g}: the rig has none")
            continue
        t = truth["parameters"].get(name)
        if t is None or name.startswith("leakage_external") or str(p.get("method", "")).startswith("given"):
            continue  # external leakage: far below what a short log resolves
        std = p.get("std") or 0.0
        if abs(v - t) > 3 * std + REL_TOL * abs(t):
            bad.append(f"{name}: {v:.5g} ± {std:.2g} against {t:.5g} (z = {(v - t) / std if std else math.inf:.1f})")
    for fam in ("mechanical", "integrated"):
        for m in report.get("modes", {}).get(fam, []):
            f = m.get("freq_hz")
            if f is not None and truth["any_mode_of"]:
                std = m.get("freq_std_hz") or 0.0
                if not any(abs(f - t) <= 3 * std + REL_TOL * t for t in truth["any_mode_of"]):
                    bad.append(f"{fam} mode {f:.4f} ± {std:.2g} Hz: none of the structure's "
                               + ", ".join(f"{t:.3f}" for t in truth["any_mode_of"]))
                continue
            t = truth["modes"][fam].get(m.get("dof"))
            if f is None or t is None:
                continue
            std = m.get("freq_std_hz") or 0.0
            if abs(f - t) > 3 * std + REL_TOL * t:
                bad.append(f"{fam} {m['dof']} mode: {f:.4f} ± {std:.2g} against {t:.4f} Hz")
    return bad


def run(case: Case) -> tuple[str, list[str]]:
    """Analyse the case: ("ok" | "data problem" | "error: <rigid error>", values beyond their truth).

    Anything but a rigid error propagates (the test fails with its traceback)."""
    import rigid

    log, truth = make(case)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            report = rigid.analyze(log, output_error=False, generated=None).report
    except RigidError as e:  # documented; its one line names the log (not an internal table)
        assert log.source.path in str(e), f"{case.label()}: the error does not name the log: {e}"
        return f"error: {type(e).__name__}: {e}", []
    json.dumps(report, allow_nan=False)  # the report is valid JSON (no NaN, no numpy scalars)
    if report.get("status") == "data_problem":
        return "data problem", []
    return "ok", ([] if truth is None else beyond(report, truth))


def run_cli(case: Case, folder: Path) -> subprocess.CompletedProcess[str]:
    log, _ = make(case)
    path = folder / f"fuzz-{case.seed}.csv"
    save_sweep(log, path)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).resolve().parents[2]),
                                                        os.environ.get("PYTHONPATH", "")])}
    env.pop("RIGID_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "rigid.cli", "analyze", str(path), "--json", str(folder / "r.json"),
                           "--quiet"], capture_output=True, text=True, env=env, timeout=600)


# ---- the tests --------------------------------------------------------------------------------
#: (seed, what is beyond its truth) found by the fuzz and not yet fixed: reported, not asserted
KNOWN_BEYOND: dict[int, tuple[str, ...]] = {}

CI_SEEDS = list(range(FIRST_SEED, FIRST_SEED + CI_CASES))
#: long-run cases (drawn as the long run draws them) that were beyond their truth, the shortest of
#: each group fixed: a force drive that sticks (3.3-s open-loop multisine: mass -24 % at z = -3.5,
#: stiffness -15 % at z = -4.9, both from where friction held it) and a pitch step log that
#: barely moves off its holds (5.1 s: pitch stiffness -63 % at z = -8.8); and a heave log without
#: flows whose pressure spectrum holds a weaker peak below the oil column's (5.2-s pulses: 9.9 dB
#: at 25.6 Hz beside the column's 25 dB at 44 Hz, taken as the lowest: beta 0.354 GPa at z = -16)
LONG_SEEDS = [10101, 10049, 10069]


@pytest.mark.parametrize("seed", CI_SEEDS)
def test_analyze_raises_only_rigid_errors_and_stays_within_3_std(seed: int) -> None:
    case = draw(seed, short=True)
    outcome, bad = run(case)
    bad = [b for b in bad if not any(b.startswith(k) for k in KNOWN_BEYOND.get(seed, ()))]
    assert not bad, f"{case.label()}: {outcome}; " + "; ".join(bad)


@pytest.mark.parametrize("seed", LONG_SEEDS)
def test_long_run_findings_stay_within_3_std(seed: int) -> None:
    case = draw(seed, short=False)
    outcome, bad = run(case)
    assert outcome == "ok" and not bad, f"{case.label()}: {outcome}; " + "; ".join(bad)


def _bulk_modulus(seed: int) -> tuple[dict[str, Any], float]:
    import rigid

    log, truth = make(draw(seed, short=False))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        report = rigid.analyze(log, output_error=False, generated=None).report
    return report["parameters"]["bulk_modulus_Pa"], truth["parameters"]["bulk_modulus_Pa"]


def test_short_chirp_whose_column_drowns_in_the_pressure_noise_gives_no_bulk_modulus() -> None:
    """paper-1dof-spring, 9.4-s chirp at 250 Hz, no flows: no peak stands out of the pressure
    spectrum's scatter (noise alone makes 8-10 dB peaks on 3 Welch segments); a 6.8-dB peak at
    31.1 Hz had been taken for the column (truth 25.0 Hz): beta 2.68 GPa at z = 15."""
    beta, _ = _bulk_modulus(10065)
    assert beta["value"] is None and "stands out of its scatter" in beta["reason"], beta


def test_peak_beta_carries_the_error_of_the_mass_it_rests_on() -> None:
    """10.3-s random log of 0.5 mm, no flows: the mass (1.04e4 +- 2.1e4 kg) is not told from
    zero, and beta from the pressure peak (m w^2 - k over the geometry) with it; it had been given
    as 1.085 +- 0.037 GPa (z = -3.1, truth 1.2; before the scatter test 0.415 GPa at z = -66)."""
    beta, true = _bulk_modulus(10116)
    assert beta["value"] is None or abs(beta["value"] - true) <= 3 * beta["std"], beta
    assert beta["value"] is None and "cannot be told from zero" in beta["reason"], beta


@pytest.mark.parametrize("seed", CI_SEEDS[:CLI_CASES])
def test_cli_exit_status_is_documented_and_stderr_one_line(seed: int, tmp_path: Path) -> None:
    case = draw(seed, short=True)
    r = run_cli(case, tmp_path)
    assert r.returncode in (0, 1, 4), (case.label(), r.returncode, r.stderr)
    assert len(r.stderr.strip().splitlines()) <= 1, (case.label(), r.stderr)


def test_given_log_missing_a_channel_or_with_nan_names_the_file_channel_and_row() -> None:
    """A SweepLog handed to analyze without a required channel, or with a NaN stretch: the error
    names the log, the channel and the row (it had named an internal table, "z_right missing in
    state estimate ... pass it in channels= to estimate_states", or the channel as the file)."""
    import rigid
    from rigid.exceptions import DataQualityError, MissingChannelError

    log, _ = simulate_log("plant", "linear_chirp", fs_hz=250.0, duration_s=4.0, flows=False, name="given.csv")
    with pytest.raises(MissingChannelError, match=r"^z_right missing in given\.csv; found: .*rig file"):
        rigid.analyze(SweepLog(data=log.data.drop(columns=["z_right"]), rig=log.rig, source=log.source))
    data = log.data.copy()
    data.loc[300:319, "z_left"] = np.nan
    with pytest.raises(DataQualityError, match=r"^given\.csv, channel z_left, row 301: 20 non-finite sample"):
        rigid.analyze(SweepLog(data=data, rig=log.rig, source=log.source))


def test_damper_chirp_from_the_command_line_gives_no_internal_error_nor_chamber_advice(tmp_path: Path) -> None:
    """A press's damper chirp (a force log), whole and trimmed by 1 s: exit 0 or 1, never 3, and
    no advice about swapped or mis-signed chamber pressures, which a force log has none of."""
    log, _ = simulate_log("1dof-damper", "linear_chirp", fs_hz=1000.0, duration_s=12.0,
                          excitation_params={"f0_hz": 0.5, "f1_hz": 8.0, "stroke_m": 0.005})
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).resolve().parents[2]),
                                                        os.environ.get("PYTHONPATH", "")])}
    for trim in (0.0, 1.0):
        d = log.data[log.data["t"] >= trim].reset_index(drop=True)
        d["t"] -= trim
        path = tmp_path / f"damper-{trim:g}.csv"
        save_sweep(SweepLog(data=d, rig=log.rig, source=log.source), path)
        r = subprocess.run([sys.executable, "-m", "rigid.cli", "analyze", str(path), "--json", str(path) + ".json"],
                           capture_output=True, text=True, env=env, timeout=600)
        assert r.returncode in (0, 1), (trim, r.returncode, r.stderr)
        text = (r.stdout + r.stderr + Path(str(path) + ".json").read_text()).lower()
        # (that the log has no chamber pressures, hence no oil column, may be said)
        for advice in ("swapped", "sign of the pressures", "chamber assignment", "chambers a and b"):
            assert advice not in text, (trim, advice)


@pytest.mark.skipif(LONG_N <= 0, reason="the long run: RIGID_FUZZ_N=500")
def test_long_run() -> None:
    """Draw RIGID_FUZZ_N cases of any length; print a tally and every finding; fail on any."""
    tally: dict[str, int] = {}
    findings: list[str] = []
    for seed in range(FIRST_SEED + 10_000, FIRST_SEED + 10_000 + LONG_N):
        case = draw(seed, short=False)
        try:
            outcome, bad = run(case)
        except Exception as e:  # noqa: BLE001 - the long run lists every internal error, then fails
            outcome, bad = "internal", [f"{type(e).__name__}: {e}"]
        key = outcome.split(":")[0] + (" beyond truth" if bad else "")
        tally[key] = tally.get(key, 0) + 1
        if bad or outcome == "internal":
            findings.append(f"{case.label()}: {outcome}; " + "; ".join(bad))
        print(f"{case.label()}: {outcome}" + ("; " + "; ".join(bad) if bad else ""), flush=True)
    print("tally:", tally)
    assert not findings, "\n".join(findings)


def _frame_only(case: Case) -> pd.DataFrame:  # pragma: no cover - a debugging aid
    return make(case)[0].data

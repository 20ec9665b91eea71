"""The whole job in one call: load -> estimate -> identify -> diagnose -> report.

:func:`analyze` is what ``rigid analyze`` runs; notebooks and scripts call it too.  It keeps
every stage's result so that a user can look inside.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rigid.exceptions import RigidWarning

__all__ = ["Analysis", "analyze", "ESTIMATE_CHANNELS", "WHITENESS_TOL"]

#: innovation autocorrelation (lags 1-20) above which a channel is reported as non-white.
#: A constant-jerk chain tracking a chirp leaves ~0.1 of colour in healthy, quantised
#: channels (measured on the bundled samples); 0.2 flags real misfits, not that.
WHITENESS_TOL = 0.2


def ESTIMATE_CHANNELS(log) -> list[str]:  # noqa: ANN001, N802 - a table of names
    """Channels whose smoothed derivatives identification needs (flows are used raw)."""
    if log.dof == 2:
        names = ["z_left", "z_right"]
        if log.has_flows:
            names += ["p_left_a", "p_left_b", "p_right_a", "p_right_b"]
    else:
        names = ["z"]
        if log.has_flows:
            names += ["p_a", "p_b"]
    return [n for n in names if log.has(n)]


@dataclass(frozen=True, slots=True, kw_only=True)
class Analysis:
    """Everything :func:`analyze` produced.

    Attributes
    ----------
    logs : tuple of SweepLog
        The logs as analysed: validated, and repaired where a sensor fault is certain (outliers
        interpolated, swapped or sign-flipped channels put right; see ``faults``).
    states : tuple of StateEstimate
        One per entry of ``pieces``.
    identification : Identification
    diagnoses : tuple of Diagnosis
        One per log (bands are a property of a sweep); bands over a span cut out for a sensor
        fault are left out.
    report : dict
        The ``rigid.report/1`` document.
    timings : dict
        Wall time of each stage [s].
    loaded : tuple of SweepLog
        The logs as loaded (validated, before the sensor-fault repairs and cuts).
    pieces : tuple of SweepLog
        What estimation and identification used: each log cut into its clean pieces (itself when
        no span is cut), the longest piece of each log first.
    faults : tuple of DataFault
        The sensor faults found (the report's ``data_faults``).
    """

    logs: tuple
    states: tuple
    identification: Any
    diagnoses: tuple
    report: dict
    timings: dict = field(default_factory=dict)
    output_error: Any = None
    loaded: tuple = ()
    pieces: tuple = ()
    faults: tuple = ()

    def summary(self) -> str:
        from rigid.report import summary_text

        return summary_text(self.report)


def _bands_of_all(diagnoses: Sequence[Any], names: Sequence[str]) -> list[dict]:
    out = []
    for d, n in zip(diagnoses, names):
        for b in d.bands_json():
            b = dict(b)
            if len(diagnoses) > 1:
                b["log"] = n
            out.append(b)
    return out


def _sensor_faults(log):  # noqa: ANN001, ANN202 - SweepLog -> (findings, repaired log, clean pieces)
    """Sensor faults of one log (signal, then physics checks), the repaired log and its clean
    pieces, longest first (see :mod:`rigid.io.faults`, :mod:`rigid.estimate.consistency`)."""
    from rigid.estimate.consistency import find_consistency_faults
    from rigid.exceptions import DataQualityError
    from rigid.io.faults import MIN_PIECE_S, find_signal_faults, repair, split

    found = find_signal_faults(log)
    fixed = repair(log, found)
    clean = split(fixed, found)
    more = find_consistency_faults(max(clean, key=lambda p: p.n_samples)) if clean else []
    found += more
    fixed = repair(fixed, more)
    pieces = split(fixed, found)
    if not pieces:
        raise DataQualityError(log.source.path, f"no clean stretch of at least {MIN_PIECE_S:g} s is left once the "
                               "sensor faults are left out (" + "; ".join(f"{f.kind} in {f.channel}" for f in found) + ")",
                               "repair the sensors and re-record")
    return found, fixed, sorted(pieces, key=lambda p: -p.n_samples)


def analyze(logs, *, rig=None, baseline: str | Path | None = None,  # noqa: ANN001
            output_error: bool = True, progress: Callable[[str], None] | None = None,
            generated: Any = "now") -> Analysis:
    """Analyse one or several sweep logs of one rig.

    Parameters
    ----------
    logs : path, SweepLog or a sequence of them
        Several logs of one rig are identified jointly (a heave and a pitch sweep, several
        strokes); bands are diagnosed per log.
    rig : path or RigDescription, optional
        Rig file for every log (default: ``<log stem>.rig.toml`` beside each log).
    baseline : path, optional
        An earlier report (JSON) to compare against (``health``).
    output_error : bool
        Run the output-error refinement for the fit quality (``fit``).
    progress : callable, optional
        Called with a short message as each stage starts.
    """
    from rigid.diagnose import diagnose
    from rigid.diagnose.faults import check_results
    from rigid.io.faults import masked_spans
    from rigid.estimate import estimate_states
    from rigid.identify import identify
    from rigid.io import SweepLog, load_sweep
    from rigid.report import build_report, load_report

    say = progress or (lambda _m: None)
    timings: dict[str, float] = {}
    items = list(logs) if isinstance(logs, (list, tuple)) else [logs]
    caught_all: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        # every rigid warning goes into the report (the logs' own validation notes are in
        # SweepLog.warnings and reach the report that way)
        warnings.simplefilter("always", RigidWarning)
        t0 = time.perf_counter()
        loaded = []
        for it in items:
            if isinstance(it, SweepLog):
                loaded.append(it)
            else:
                say(f"loading {it}")
                loaded.append(load_sweep(it, rig=rig))
        timings["load"] = time.perf_counter() - t0
        n_load_warnings = len(caught)
        base = None
        if baseline is not None:
            base = load_report(baseline)
        t0 = time.perf_counter()
        say("checking the sensors")
        faults: list = []
        fixed: list = []
        analysed: list = []
        for lg in loaded:
            found, repaired, pieces = _sensor_faults(lg)
            faults += found
            fixed.append(repaired)
            analysed += pieces
        timings["faults"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        say("estimating states (Kalman/RTS)")
        states = [estimate_states(lg, channels=ESTIMATE_CHANNELS(lg), whiteness_tol=WHITENESS_TOL) for lg in analysed]
        timings["estimate"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        say("identifying modes and parameters")
        idn = identify(analysed, states=states)
        timings["identify"] = time.perf_counter() - t0
        modes_json, params_json, more = check_results(
            idn.modes_json(), idn.parameters_json(), rate_hz=min(lg.rate_hz for lg in loaded), dof=loaded[0].dof,
            span=(float(loaded[0].t[0]), float(loaded[0].t[-1])), log=loaded[0].name, faults=faults)
        faults += more
        fit: dict = {}
        oe = None
        if output_error:
            t0 = time.perf_counter()
            say("output-error refinement")
            oe, fit = _output_error(analysed, states, idn)
            timings["output_error"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        say("diagnosing bands")
        diags = [diagnose(lg, modes=modes_json, exclude_s=masked_spans(faults, lg)) for lg in fixed]
        timings["diagnose"] = time.perf_counter() - t0
    for w in caught[n_load_warnings:]:
        msg = str(w.message)
        if msg not in caught_all:
            caught_all.append(msg)
    caught_all += [f"sensor fault: {f.log}: {f.kind} in {', '.join(f.channels)}: {f.detail}; {f.action}" for f in faults]
    t0 = time.perf_counter()
    report = build_report(loaded, modes=modes_json, parameters=params_json, fit=fit,
                          diagnosis=diags[0], baseline=base, baseline_path=str(baseline) if baseline else None,
                          warnings=caught_all, generated=generated, extra=_oe_extra(oe),
                          data_faults=[f.to_json() for f in faults])
    if len(diags) > 1:
        report["bands"] = _bands_of_all(diags, [lg.name for lg in loaded])
    timings["report"] = time.perf_counter() - t0
    return Analysis(logs=tuple(fixed), states=tuple(states), identification=idn, diagnoses=tuple(diags),
                    report=report, timings=timings, output_error=oe, loaded=tuple(loaded), pieces=tuple(analysed),
                    faults=tuple(faults))


def _oe_extra(oe) -> dict | None:  # noqa: ANN001
    """Report extension ``output_error``: the refined values beside the least-squares ones."""
    if oe is None:
        return None
    return {"output_error": {
        "drive": oe.drive, "success": bool(oe.success), "segments": int(oe.starts.size),
        "parameters": {n: {"value": float(v), "std": float(s)} for n, v, s in zip(oe.names, oe.values, oe.std)},
        "nrmse_initial": {k: float(v) for k, v in oe.nrmse_initial.items()},
    }}


def _output_error(logs, states, idn):  # noqa: ANN001, ANN202
    """Fit quality from the output-error stage when it is available (NRMSE per channel)."""
    from rigid.identify.refine import refine_from_identification

    res = refine_from_identification(logs[0], states[0], idn)
    return res, res.fit_json() if res is not None else {}

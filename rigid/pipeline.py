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
from typing import TYPE_CHECKING, Any

from rigid.exceptions import RigidWarning

if TYPE_CHECKING:  # pragma: no cover
    import os

    from rigid.io import RigDescription, SweepLog

__all__ = ["Analysis", "analyze", "ESTIMATE_CHANNELS", "WHITENESS_TOL"]

#: innovation autocorrelation (lags 1-20) above which a channel is reported as non-white.
#: A constant-jerk chain tracking a chirp leaves ~0.1 of colour in healthy, quantised
#: channels (measured on the bundled samples); 0.2 flags real misfits, not that.
WHITENESS_TOL = 0.2


def ESTIMATE_CHANNELS(log: SweepLog) -> list[str]:  # noqa: N802 - a table of names
    """Channels whose smoothed derivatives identification needs (flows are used raw):
    :func:`rigid.estimate.analysis_channels`, the rule ``identify`` and ``calibrate`` use too."""
    from rigid.estimate import analysis_channels

    return analysis_channels(log)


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
    comparisons: tuple = ()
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


def analyze(logs: str | os.PathLike | SweepLog | Sequence[str | os.PathLike | SweepLog], *,
            rig: str | os.PathLike | RigDescription | None = None, baseline: str | Path | None = None,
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
    from rigid.diagnose.flags import thresholds_from_rig
    from rigid.diagnose.faults import check_results
    from rigid.io.faults import masked_spans
    from rigid.estimate import estimate_states
    from rigid.identify import identify
    from rigid.io import SweepLog, load_sweep
    from rigid.report import build_report, load_report
    from rigid.report.build import withhold_results
    from rigid.report.problems import log_problems, result_problems

    say = progress or (lambda _m: None)
    timings: dict[str, float] = {}
    items: list[Any] = list(logs) if isinstance(logs, (list, tuple)) else [logs]
    with warnings.catch_warnings(record=True) as caught0:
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
        _trim_heap()
        from rigid.joint import refuse_duplicates

        refuse_duplicates(loaded)
        n_load_warnings = len(caught0)
        base = None
        if baseline is not None:
            base = load_report(baseline)
        ths = [thresholds_from_rig(lg.rig, lg.source.path) for lg in loaded]
        # sensor faults first: a single spike of 999 mm is an outlier to cut, not a stroke of metres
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
        _trim_heap()
        problems = [p for lg in fixed for p in log_problems(lg)]
    if problems:  # implausible units or sampling: nothing to estimate, the problem is the verdict
        report = build_report(loaded, modes={}, parameters={}, fit={}, diagnosis=None, baseline=base,
                              baseline_path=str(baseline) if baseline else None,
                              warnings=_messages(caught0[n_load_warnings:]),
                              generated=generated, data_problems=problems, extra=_thresholds_extra(ths[0]),
                              data_faults=[f.to_json() for f in faults])
        return Analysis(logs=tuple(fixed), states=(), identification=None, diagnoses=(), report=report,
                        timings=timings, loaded=tuple(loaded), faults=tuple(faults))
    from rigid.identify.spectra import reuse_instantaneous_frequency

    # the command's instantaneous frequency is needed by the preparation, the pressure-peak
    # search and the band segmentation: computed once (the same samples give the same result)
    with warnings.catch_warnings(record=True) as caught, reuse_instantaneous_frequency():
        warnings.simplefilter("always", RigidWarning)
        t0 = time.perf_counter()
        say("estimating states (Kalman/RTS)")
        states = [estimate_states(lg, channels=ESTIMATE_CHANNELS(lg), whiteness_tol=WHITENESS_TOL) for lg in analysed]
        timings["estimate"] = time.perf_counter() - t0
        _trim_heap()
        t0 = time.perf_counter()
        say("identifying modes and parameters")
        idn = identify(analysed, states=states)
        from rigid.identify.params import with_spring_sides
        from rigid.joint import check_consistency

        idn = with_spring_sides(idn, loaded[0].rig)
        joint = check_consistency(analysed, states, idn)
        timings["identify"] = time.perf_counter() - t0
        _trim_heap()
        raw_params = idn.parameters_json()  # before the fault checks null what is implausible
        modes_json, params_json, more = check_results(
            idn.modes_json(), raw_params, rate_hz=min(lg.rate_hz for lg in loaded), dof=loaded[0].dof,
            span=(float(loaded[0].t[0]), float(loaded[0].t[-1])), log=loaded[0].name, faults=faults)
        faults += more
        fit: dict = {}
        oe = None
        comparisons: list = []
        if output_error:
            t0 = time.perf_counter()
            say("output-error refinement")
            oe, fit = _output_error(analysed, states, idn)
            comparisons = _comparisons(analysed, states, oe)
            timings["output_error"] = time.perf_counter() - t0
            _trim_heap()
        t0 = time.perf_counter()
        say("diagnosing bands")
        diags = [diagnose(lg, modes=modes_json, thresholds=th, exclude_s=masked_spans(faults, lg))
                 for lg, (th, _) in zip(fixed, ths)]
        timings["diagnose"] = time.perf_counter() - t0
    from rigid.estimate import WhitenessWarning

    # a WhitenessWarning is about the smoother's own error bars, which no reported number uses
    # (identified standard errors come from the regression residuals): the HTML shows the
    # residual autocorrelation figure instead of a warning nobody can act on
    caught_all = _messages([w for w in (*caught0[n_load_warnings:], *caught)
                            if not issubclass(w.category, WhitenessWarning)])
    t0 = time.perf_counter()
    report = build_report(loaded, modes=modes_json, parameters=params_json, fit=fit,
                          diagnosis=diags[0], baseline=base, baseline_path=str(baseline) if baseline else None,
                          warnings=caught_all, generated=generated,
                          extra={**(_oe_extra(oe) or {}), **joint, **_rig_extra(loaded, rig),
                                 **_fit_by_log(comparisons), **_thresholds_extra(ths[0])},
                          data_faults=[f.to_json() for f in faults])
    if len(diags) > 1:
        report["bands"] = _bands_of_all(diags, [lg.name for lg in loaded])
    # implausible physics is judged on the identified values (a negative mass is a data problem,
    # not only a null), the modes as reported (a mode above the rate is already null)
    problems = result_problems(loaded, raw_params, report["modes"])
    if problems:  # implausible physics: the numbers are withheld, the problem is the verdict
        withhold_results(report, problems)
        if base is not None:
            from rigid.report.health import refused_health

            report["health"] = refused_health(base, str(baseline), "this report has a data problem; nothing compared")
    timings["report"] = time.perf_counter() - t0
    return Analysis(logs=tuple(fixed), states=tuple(states), identification=idn, diagnoses=tuple(diags),
                    report=report, timings=timings, output_error=oe, comparisons=tuple(comparisons),
                    loaded=tuple(loaded), pieces=tuple(analysed), faults=tuple(faults))


def _trim_heap() -> None:
    """Return the C heap's free pages to the system between stages (glibc ``malloc_trim``).

    The stages of a long log free many mid-sized arrays (decimated columns, regression
    matrices) that the allocator would otherwise keep: on a 1-h 2 kHz log several hundred MiB
    between stages.  Numbers are not affected; elsewhere than glibc this does nothing.
    """
    global _LIBC
    if _LIBC is None:
        import ctypes
        import ctypes.util

        try:
            lib = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            _LIBC = lib if hasattr(lib, "malloc_trim") else False
        except OSError:
            _LIBC = False
    if _LIBC:
        _LIBC.malloc_trim(0)


_LIBC: Any = None


def _comparisons(logs, states, oe) -> list:  # noqa: ANN001
    """Measured against the refined model on every log (``rigid.report._compare``)."""
    from rigid.report._compare import compare_log

    if oe is None:
        return []
    out = []
    for lg, st in zip(logs, states):
        try:
            out.append(compare_log(lg, st, oe))
        except Exception as e:  # noqa: BLE001 - a log the replay cannot drive has no comparison, said why
            warnings.warn(f"{lg.name}: no measured-against-model comparison ({e})", RigidWarning, stacklevel=2)
    return out


def _fit_by_log(comparisons) -> dict:  # noqa: ANN001
    """Report extension ``fit_by_log``: NRMSE and fit % per channel of every log."""
    from rigid.report._compare import fit_json

    return {"fit_by_log": {c.log: fit_json(c) for c in comparisons}} if comparisons else {}


def _rig_extra(loaded, rig) -> dict:  # noqa: ANN001
    """Report extension ``rig``: the rig description used (values and hash)."""
    from rigid.joint import rig_record

    rec = rig_record(loaded, rig)
    return {"rig": rec} if rec is not None else {}


def _messages(caught: Sequence[Any]) -> list[str]:
    """The distinct messages of caught warnings, in order."""
    return list(dict.fromkeys(str(w.message) for w in caught))


def _thresholds_extra(th: tuple[Any, tuple[str, ...]]) -> dict:
    """Report extension ``thresholds``: the flag thresholds used and which the rig file set."""
    from dataclasses import asdict

    values, from_rig = th
    return {"thresholds": {"values": asdict(values), "from_rig_file": sorted(from_rig)}}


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

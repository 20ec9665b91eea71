"""The whole job in one call: load -> estimate -> identify -> diagnose -> report.

:func:`analyze` is what ``rigid analyze`` runs; notebooks and scripts call it too.  It keeps
every stage's result so that a user can look inside.  Each stage is one named step below; what
one stage hands the next (the clean pieces with their log, the command's instantaneous
frequency, the state estimates) is passed as an argument, never kept in a module-level cache.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, cast

from rigid.diagnose import Diagnosis, diagnose
from rigid.diagnose.faults import check_results
from rigid.diagnose.flags import Thresholds, thresholds_from_rig
from rigid.estimate import WhitenessWarning, analysis_channels, estimate_states
from rigid.estimate.consistency import find_consistency_faults
from rigid.estimate.result import StateEstimate
from rigid.estimate.skew import AcquisitionOffsets, align, estimate_offsets, lag_bound
from rigid.exceptions import DataQualityError, RigidError, RigidWarning
from rigid.identify.containers import Modes, ReadOnlyMap
from rigid.identify.identify import Identification, identify
from rigid.identify.output_error import OutputErrorResult
from rigid.identify.params import with_spring_sides
from rigid.identify.refine import refine_from_identification
from rigid.identify.response import (Comparison, ModelFRF, Piece, SweptFRF, command_frequency, compare_pieces,
                                     model_frf, pieces_of, segmentation_frequency, swept_frf)
from rigid.identify.spectra import InstantaneousFrequency
from rigid.io import RigDescription, SweepLog, load_sweep
from rigid.io.faults import MIN_PIECE_S, DataFault, find_signal_faults, masked_spans, repair, sensor_problems, split
from rigid.joint import check_consistency, mark_per_test, per_test, refuse_duplicates, rig_record
from rigid.report.build import (acquisition_json, bands_of_logs, build_report, fit_by_log_json, output_error_json,
                                thresholds_json, withhold_results, withhold_values)
from rigid.report.health import load_report, refused_health
from rigid.report.problems import area_problems, joint_problems, log_problems, log_wide, result_problems
from rigid.report._names import mode_names
from rigid.report.summary import summary_text

#: the oil column's values (:data:`_Found.undetermined`): bulk modulus, hydraulic stiffnesses, integrated modes
OIL_COLUMN = ("bulk_modulus", "hydraulic_stiffness", "integrated_")

__all__ = ["Analysis", "analyze", "ESTIMATE_CHANNELS", "WHITENESS_TOL"]

#: innovation autocorrelation (lags 1-20) above which a channel is reported as non-white.
#: A constant-jerk chain tracking a chirp leaves ~0.1 of colour in healthy, quantised
#: channels (measured on the bundled samples); 0.2 flags real misfits, not that.
WHITENESS_TOL = 0.2


def ESTIMATE_CHANNELS(log: SweepLog) -> list[str]:  # noqa: N802 - a table of names
    """Channels whose smoothed derivatives identification needs (flows are used raw):
    :func:`rigid.estimate.analysis_channels`, the rule ``identify`` and ``calibrate`` use too."""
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
    identification : Identification or None
        None when the logs have a data problem (nothing was identified).
    diagnoses : tuple of Diagnosis
        One per log (bands are a property of a sweep); bands over a span cut out for a sensor
        fault are left out.
    report : dict
        The ``rigid.report/1`` document.
    timings : dict
        Wall time of each stage [s].
    output_error : OutputErrorResult or None
        The output-error refinement (on the first piece), None when not run or not possible.
    comparisons : tuple of Comparison
        The refined model replayed on every piece, measured against model (``fit_by_log``).
    frfs : tuple of SweptFRF
        One per log: the frequency response of its swept coordinate to its command (computed on
        first use, by the HTML report's FRF figure: a JSON-only run never computes it; kept on
        this analysis, and its time is the ``frf`` entry of ``timings``).
    loaded : tuple of SweepLog
        The logs as loaded (validated, before the sensor-fault repairs and cuts).
    pieces : tuple of Piece
        What estimation and identification used: each log cut into its clean pieces (itself when
        no span is cut), the longest piece of each log first; each names its log
        (``log_index`` into ``logs``, ``log_name``).  A channel group whose time offset against
        the displacements is significant is shifted onto them here (``report["acquisition"]``).
    faults : tuple of DataFault
        The sensor faults found (the report's ``data_faults``).
    """

    logs: tuple[SweepLog, ...]
    states: tuple[StateEstimate, ...]
    identification: Identification | None
    diagnoses: tuple[Diagnosis, ...]
    report: dict[str, Any]
    timings: dict[str, float] = field(default_factory=dict)
    output_error: OutputErrorResult | None = None
    comparisons: tuple[Comparison, ...] = ()
    loaded: tuple[SweepLog, ...] = ()
    pieces: tuple[Piece, ...] = ()
    faults: tuple[DataFault, ...] = ()
    #: what is computed on first use (this analysis's own, never shared between analyses)
    _lazy: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def frfs(self) -> tuple[SweptFRF, ...]:
        if "frfs" not in self._lazy:
            with _stage(self.timings, "frf", trim=False):
                self._lazy["frfs"] = tuple(swept_frf(lg) for lg in self.logs)
        out: tuple[SweptFRF, ...] = self._lazy["frfs"]
        return out

    @property
    def model_frfs(self) -> tuple[ModelFRF, ...]:
        """One per log: MATLAB's ``bode(data, model)``, the measured response of the swept
        coordinate to the net entrance flow against the identified model's, linearised about
        mid-stroke (:func:`rigid.identify.response.model_frf`; computed on first use, kept on
        this analysis; its time is the ``model_frf`` entry of ``timings``)."""
        if "model_frfs" not in self._lazy:
            with _stage(self.timings, "model_frf", trim=False):
                osc, why = self._linear_model()
                self._lazy["model_frfs"] = tuple(model_frf(lg, osc, why) for lg in self.logs)
        out: tuple[ModelFRF, ...] = self._lazy["model_frfs"]
        return out

    def _linear_model(self) -> tuple[Any, str]:
        """The model of the identified parameters (:func:`rigid.calibrate.model_from_identification`),
        or None and why there is none."""
        from rigid.calibrate import model_from_identification
        from rigid.exceptions import RigidError

        if self.identification is None or self.report.get("status") == "data_problem":
            return None, "the analysis identified no model"
        rig = self.logs[0].rig if self.logs else None
        arms = ((float(rig.l_s_left_m), float(rig.l_s_right_m))
                if rig is not None and rig.l_s_left_m is not None and rig.l_s_right_m is not None else (None, None))
        try:
            return model_from_identification(self.identification, spring_arms=arms)[0], ""
        except (RigidError, ValueError) as exc:
            return None, f"no model from these logs: {exc}"

    def summary(self) -> str:
        return summary_text(self.report)


#: one log for :func:`analyze`: a path, or a log in memory
LogInput = str | os.PathLike[str] | SweepLog


def analyze(logs: str | os.PathLike[str] | SweepLog | Sequence[str | os.PathLike[str] | SweepLog], *, rig: str | os.PathLike[str] | RigDescription | None = None,
            baseline: str | Path | None = None, output_error: bool = True,
            progress: Callable[[str], None] | None = None, generated: Any = "now") -> Analysis:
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
    generated : datetime, str, None or "now"
        The report's ``generated`` stamp (:func:`rigid.report.build_report`).
    """
    say = progress or (lambda _m: None)
    timings: dict[str, float] = {}
    items: list[LogInput] = list(logs) if isinstance(logs, (list, tuple)) else [cast(LogInput, logs)]
    with warnings.catch_warnings(record=True) as caught:
        # every rigid warning goes into the report (the logs' own validation notes are in
        # SweepLog.warnings and reach the report that way: the load's warnings are left out)
        warnings.simplefilter("always", RigidWarning)
        with _stage(timings, "load", trim=False):
            loaded = [_given(it) if isinstance(it, SweepLog) else _load(it, rig, say) for it in items]
        _trim_heap()
        refuse_duplicates(loaded)
        n_load = len(caught)
        base = load_report(baseline) if baseline is not None else None
        ths = [thresholds_from_rig(lg.rig, lg.source.path) for lg in loaded]
        # sensor faults first: a single spike of 999 mm is an outlier to cut, not a stroke of metres
        say("checking the sensors")
        with _stage(timings, "faults"):
            faults, fixed, pieces = _check_sensors(loaded)
        problems = sensor_problems(faults) + [p for lg in fixed for p in log_problems(lg)]
        if not problems:
            found = _run_stages(loaded, fixed, pieces, faults, ths, output_error=output_error, say=say,
                                timings=timings)
    if problems:  # implausible units or sampling: nothing to estimate, the problem is the verdict
        report = build_report(loaded, modes={}, parameters={}, fit={}, diagnosis=None, baseline=base,
                              baseline_path=str(baseline) if baseline else None,
                              warnings=_messages(caught[n_load:]), generated=generated, data_problems=problems,
                              extra=thresholds_json(ths[0]), data_faults=[f.to_json() for f in faults])
        return Analysis(logs=tuple(fixed), states=(), identification=None, diagnoses=(), report=report,
                        timings=timings, loaded=tuple(loaded), faults=tuple(faults))
    # a WhitenessWarning is about the smoother's own error bars, which no reported number uses
    # (identified standard errors come from the regression residuals): the HTML shows the
    # residual autocorrelation figure instead of a warning nobody can act on
    messages = _messages([w for w in caught[n_load:] if not issubclass(w.category, WhitenessWarning)])
    with _stage(timings, "report", trim=False):
        report = _report(loaded, found, ths, rig=rig, base=base, baseline=baseline, messages=messages,
                         generated=generated)
    return Analysis(logs=tuple(fixed), states=found.states, identification=found.identification,
                    diagnoses=found.diagnoses, report=report, timings=timings, output_error=found.output_error,
                    comparisons=found.comparisons, loaded=tuple(loaded), pieces=found.pieces,
                    faults=found.faults)


@dataclass(frozen=True, slots=True, kw_only=True)
class _Found:
    """What the estimation, identification, refinement and diagnosis found (see :func:`_run_stages`)."""

    states: tuple[StateEstimate, ...]
    identification: Identification
    joint: dict[str, Any]
    modes: dict[str, Any]
    parameters: dict[str, Any]
    raw_parameters: dict[str, Any]
    output_error: OutputErrorResult | None
    fit: dict[str, Any]
    comparisons: tuple[Comparison, ...]
    diagnoses: tuple[Diagnosis, ...]
    faults: tuple[DataFault, ...]
    pieces: tuple[Piece, ...]
    offsets: tuple[AcquisitionOffsets, ...]
    #: values that differ between the tests of one log (:func:`rigid.joint.per_test`)
    per_test: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    #: the oil column's values the whole log's identification leaves undetermined (its tests may give them)
    undetermined: frozenset[str] = frozenset()


@contextmanager
def _stage(timings: dict[str, float], name: str, *, trim: bool = True) -> Iterator[None]:
    """Time the block as stage ``name``; then give the freed heap back (:func:`_trim_heap`)."""
    t0 = time.perf_counter()
    yield
    timings[name] = time.perf_counter() - t0
    if trim:
        _trim_heap()


def _load(item: str | os.PathLike[str], rig: str | os.PathLike[str] | RigDescription | None,
          say: Callable[[str], None]) -> SweepLog:
    say(f"loading {item}")
    return load_sweep(item, rig=rig)


def _given(log: SweepLog) -> SweepLog:
    """A log handed in as a SweepLog (not read by :func:`rigid.io.load_sweep`, which checks these):
    refused with the file, channel and row when a required channel is missing or a sample is not
    finite, before any stage meets it (deep inside, such a log failed with an error naming an
    internal table, e.g. "z_right missing in state estimate")."""
    import numpy as np

    from rigid.exceptions import MissingChannelError
    from rigid.io.check import MAX_GAP, missing_channels

    path = log.source.path
    missing = missing_channels(log.channels, log.rig)
    if missing:
        raise MissingChannelError(path, missing, list(log.channels),
                                  fix="map it under [channels] in the rig file, or analyse a log that has it")
    for name in log.channels:
        bad = np.flatnonzero(~np.isfinite(log.channel(name)))
        if bad.size:
            raise DataQualityError(path, f"{bad.size} non-finite sample(s)",
                                   f"pass the log through rigid.check_sweep (it interpolates gaps of up to {MAX_GAP} "
                                   "samples) or cut the span", channel=name, row=int(bad[0]) + 1)
    return log


def _check_sensors(loaded: Sequence[SweepLog]) -> tuple[list[DataFault], list[SweepLog], list[Piece]]:
    """The sensor faults of every log, the repaired logs and their clean pieces (each naming its log)."""
    faults: list[DataFault] = []
    fixed: list[SweepLog] = []
    pieces: list[Piece] = []
    for i, lg in enumerate(loaded):
        found, repaired, spans = _sensor_faults(lg)
        faults += found
        fixed.append(repaired)
        pieces += pieces_of(repaired, i, spans)
    return faults, fixed, pieces


def _sensor_faults(log: SweepLog) -> tuple[list[DataFault], SweepLog, list[SweepLog]]:
    """Sensor faults of one log (signal, then physics checks), the repaired log and its clean
    pieces, longest first (see :mod:`rigid.io.faults`, :mod:`rigid.estimate.consistency`)."""
    found = find_signal_faults(log)
    fixed = repair(log, found)
    clean = split(fixed, found)
    more = find_consistency_faults(max(clean, key=lambda p: p.n_samples), prior=found) if clean else []
    found += more
    fixed = repair(fixed, more)
    pieces = split(fixed, found)
    if not pieces:
        raise DataQualityError(log.source.path, f"no clean stretch of at least {MIN_PIECE_S:g} s is left once the "
                               "sensor faults are left out (" + "; ".join(f"{f.kind} in {f.channel}" for f in found) + ")",
                               "repair the sensors and re-record")
    return found, fixed, sorted(pieces, key=lambda p: -p.n_samples)


def _run_stages(loaded: Sequence[SweepLog], fixed: Sequence[SweepLog], pieces: Sequence[Piece],
                faults: Sequence[DataFault], ths: Sequence[tuple[Thresholds, tuple[str, ...]]], *,
                output_error: bool, say: Callable[[str], None], timings: dict[str, float]) -> _Found:
    """Estimate the states of every piece, identify, check and refine the results, diagnose every log."""
    sweeps = [p.sweep for p in pieces]
    say("estimating states (Kalman/RTS)")
    with _stage(timings, "estimate"):
        states = tuple(estimate_states(s, channels=ESTIMATE_CHANNELS(s), whiteness_tol=WHITENESS_TOL) for s in sweeps)
    say("aligning the channel groups on the displacements")
    with _stage(timings, "align"):
        pieces, states, offsets = _aligned(pieces, states)
    sweeps = [p.sweep for p in pieces]
    say("identifying modes and parameters")
    with _stage(timings, "identify"):
        # the command's instantaneous frequency is needed by the preparation, the pressure-peak
        # search, the per-log check and the band segmentation: computed once per piece, handed on
        insts = [command_frequency(s) for s in sweeps]
        idn: Identification = with_spring_sides(identify(sweeps, states=states, command_frequencies=insts),
                                                loaded[0].rig)
        idn = _widened_for_lag(idn, sweeps, offsets, insts, loaded[0].rig)
        joint = check_consistency(sweeps, states, idn, command_frequencies=insts,
                                  log_of=[p.log_index for p in pieces])
    raw_params = idn.parameters_json()  # before the fault checks null what is implausible
    first = loaded[0]
    modes_json, params_json, more = check_results(
        idn.modes_json(), raw_params, rate_hz=min(lg.rate_hz for lg in loaded), dof=first.dof,
        span=(float(first.t[0]), float(first.t[-1])), log=first.name, faults=faults, rig=first.rig)
    all_faults = [*faults, *more]
    oe: OutputErrorResult | None = None
    fit: dict[str, Any] = {}
    comparisons: tuple[Comparison, ...] = ()
    if output_error:
        say("output-error refinement")
        with _stage(timings, "output_error"):
            oe = refine_from_identification(sweeps[0], states[0], idn)
            fit = oe.fit_json() if oe is not None else {}
            comparisons = compare_pieces(pieces, states, oe)
    say("diagnosing bands")
    with _stage(timings, "diagnose", trim=False):
        diags = tuple(diagnose(lg, modes=modes_json, thresholds=th, exclude_s=masked_spans(all_faults, lg),
                               reference_frequency=_reference_of(i, pieces, insts))
                      for i, (lg, (th, _)) in enumerate(zip(fixed, ths)))
    # the tests of a log cut from it on its displacements' time base (its offsets corrected)
    tested = [(_on_time_base(i, lg, pieces, offsets), d.segmentation.tests) for i, (lg, d) in enumerate(zip(fixed, diags))
              if len(d.segmentation.tests) > 1 and not masked_spans(all_faults, lg)]
    by_test: dict[str, list[dict[str, Any]]] = {}
    # the oil column's values the whole log's identification leaves undetermined (before the
    # checks of the results): without flows they come from the pressure peak, which the whole log
    # of several identical sweeps does not give (periodic: forced lines only) and each test may
    none = frozenset(k for k in ({k for k, p in raw_params.items() if p.get("value") is None}
                                 | {n for fam, ms in idn.modes_json().items() for n, m in zip(mode_names(fam, ms), ms)
                                    if m.get("freq_hz") is None})
                     if k.startswith(OIL_COLUMN))
    if tested:
        say("identifying the tests of a log one at a time")
        with _stage(timings, "tests"):
            by_test = per_test([lg for lg, _ in tested], [ts for _, ts in tested], _states_of, undetermined=none)
    return _Found(states=states, identification=idn, joint=joint, modes=modes_json, parameters=params_json,
                  raw_parameters=raw_params, output_error=oe, fit=fit, comparisons=comparisons, diagnoses=diags,
                  faults=tuple(all_faults), pieces=tuple(pieces), offsets=offsets,
                  per_test=by_test, undetermined=none)


def _widened_for_lag(idn: Identification, sweeps: Sequence[SweepLog], offsets: Sequence[AcquisitionOffsets],
                     insts: Sequence[InstantaneousFrequency | None], rig: RigDescription | None) -> Identification:
    """Where an offset was corrected, the identification widened by what the correction leaves
    uncertain (:mod:`rigid.estimate.skew`).

    Two more identifications, each shift of a value added to its standard error in quadrature:
    (a) the offset's own error: the groups shifted by one more standard error (the whole
    shift); (b) a transducer lag: in the band a first-order transducer's lag and a delay are the
    same phase, so the offset corrects both, but the lag also takes a little amplitude off the
    top of the band; the logs are read as if all of each offset were a lag (the droop restored,
    :func:`rigid.estimate.skew.lag_bound`) and half the shift is added, so that a lag anywhere
    between none and the whole offset is covered within 2 std.  ``sweeps`` are the aligned
    pieces.  A value or mode only one reading determines is left as it is.
    """
    if not any(o.any_applied for o in offsets):
        return idn
    readings = [([lag_bound(s, o) for s, o in zip(sweeps, offsets)], 0.5),
                ([align(s, o, scale=0.0, extra_std=1.0) for s, o in zip(sweeps, offsets)], 1.0)]
    params = dict(idn.parameters)
    modes = {k: list(idn.modes[k]) for k in ("mechanical", "integrated")}
    for alt_logs, weight in readings:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            alt_states = [estimate_states(s, channels=ESTIMATE_CHANNELS(s), whiteness_tol=WHITENESS_TOL)
                          for s in alt_logs]
            try:
                alt = with_spring_sides(identify(alt_logs, states=alt_states, command_frequencies=list(insts)), rig)
            except RigidError:
                continue
        for name, p in params.items():
            q = alt.parameters.get(name)
            o = idn.parameters[name]
            if p.value is None or p.std is None or o.value is None or q is None or q.value is None:
                continue
            params[name] = replace(p, std=math.hypot(p.std, weight * (q.value - o.value)))
        for kind, ms in modes.items():
            other = {m.dof: m.freq_hz for m in alt.modes[kind] if m.freq_hz is not None}
            ref = {m.dof: m.freq_hz for m in idn.modes[kind] if m.freq_hz is not None}
            modes[kind] = [m if m.freq_std_hz is None or m.dof not in other or m.dof not in ref else
                           replace(m, freq_std_hz=math.hypot(m.freq_std_hz, weight * (other[m.dof] - ref[m.dof])))
                           for m in ms]
    return replace(idn, parameters=ReadOnlyMap(params),
                   modes=Modes(mechanical=tuple(modes["mechanical"]), integrated=tuple(modes["integrated"])))


def _aligned(pieces: Sequence[Piece], states: tuple[StateEstimate, ...]
             ) -> tuple[list[Piece], tuple[StateEstimate, ...], tuple[AcquisitionOffsets, ...]]:
    """Each piece's channel groups (pressures or load cell, flows) put on its displacements' time
    base where their offset is significant (:mod:`rigid.estimate.skew`), the states of a shifted
    piece estimated again; the offsets found, one per piece."""
    out_p: list[Piece] = []
    out_s: list[StateEstimate] = []
    offsets: list[AcquisitionOffsets] = []
    for pc, st in zip(pieces, states):
        off = estimate_offsets(pc.sweep, st)
        offsets.append(off)
        if off.any_applied:
            sweep = align(pc.sweep, off)
            pc = replace(pc, sweep=sweep)
            st = estimate_states(sweep, channels=ESTIMATE_CHANNELS(sweep), whiteness_tol=WHITENESS_TOL)
        out_p.append(pc)
        out_s.append(st)
    return out_p, tuple(out_s), tuple(offsets)


def _on_time_base(index: int, log: SweepLog, pieces: Sequence[Piece], offsets: Sequence[AcquisitionOffsets]
                  ) -> SweepLog:
    """Log ``index`` with the channel-group offsets its piece was corrected for (if any) applied."""
    for pc, off in zip(pieces, offsets):
        if pc.log_index == index and off.any_applied:
            return align(log, off)
    return log


def _states_of(log: SweepLog) -> StateEstimate:
    """The state estimate of ``log`` by the analysis' own rule (channels, whiteness tolerance)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return estimate_states(log, channels=ESTIMATE_CHANNELS(log), whiteness_tol=WHITENESS_TOL)


def _reference_of(index: int, pieces: Sequence[Piece], insts: Sequence[InstantaneousFrequency | None]
                  ) -> InstantaneousFrequency | None:
    """The command frequency of log ``index`` for its band segmentation: its piece's when that
    piece is the whole log (:func:`rigid.identify.response.segmentation_frequency`)."""
    for pc, inst in zip(pieces, insts):
        if pc.log_index == index:
            return segmentation_frequency(pc, inst)
    return None


def _report(loaded: Sequence[SweepLog], found: _Found, ths: Sequence[tuple[Thresholds, tuple[str, ...]]], *,
            rig: str | os.PathLike[str] | RigDescription | None, base: dict[str, Any] | None,
            baseline: str | Path | None, messages: list[str], generated: Any) -> dict[str, Any]:
    """The ``rigid.report/1`` document of the results; withheld when the physics is implausible."""
    rec = rig_record(loaded, rig)
    report = build_report(loaded, modes=found.modes, parameters=found.parameters, fit=found.fit,
                          diagnosis=found.diagnoses[0], baseline=base,
                          baseline_path=str(baseline) if baseline else None, warnings=messages, generated=generated,
                          extra={**output_error_json(found.output_error), **found.joint,
                                 **({"rig": rec} if rec is not None else {}),
                                 **fit_by_log_json(found.comparisons), **thresholds_json(ths[0]),
                                 **acquisition_json(found.offsets, found.pieces)},
                          data_faults=[f.to_json() for f in found.faults])
    if len(found.diagnoses) > 1:
        report["bands"] = bands_of_logs(found.diagnoses, [lg.name for lg in loaded])
    report["warnings"] = list(report.get("warnings", [])) + mark_per_test(report, found.per_test, found.undetermined)
    # implausible physics is judged on the identified values (a negative mass is a data problem,
    # not only a null), the modes as reported (a mode above the rate is already null)
    problems = (area_problems(loaded, found.identification.area_checks)
                + result_problems(loaded, found.raw_parameters, report["modes"]))
    # logs of a joint run that disagree beyond their errors (another date): blended values describe neither
    wide = [p for p in problems if log_wide(p)] + joint_problems(found.joint.get("joint"))
    if not wide:
        # a problem of one value (a stiffness negative beyond its error, a bulk modulus no oil has):
        # that value and what is computed from it are null with the reason, the others stay
        withhold_values(report, problems)
    else:  # a problem of the whole log: the numbers are withheld, every problem found is the verdict
        withhold_results(report, wide + [p for p in problems if not log_wide(p)])
        if base is not None:
            report["health"] = refused_health(base, str(baseline), "this report has a data problem; nothing compared")
    return report


def _messages(caught: Sequence[warnings.WarningMessage]) -> list[str]:
    """The distinct messages of caught warnings, in order."""
    return list(dict.fromkeys(str(w.message) for w in caught))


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

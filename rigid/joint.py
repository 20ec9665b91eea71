"""Checks and records for the logs of one analysis (``rigid analyze`` with several logs).

* :func:`refuse_duplicates`: the same log twice (same file hash, or the same samples in
  another file) would count its information twice and shrink every standard error by
  sqrt(2): refused with one line.
* :func:`check_consistency`: each log is identified alone (cheap: the state estimates are
  reused) and the parameters and mode frequencies that two logs determine are compared; values
  that disagree far beyond their standard errors and beyond what matters (a log from another
  date: leakage x3) are a data problem of the joint run (the analysis withholds the blended
  values and names the disagreement: analyse such logs separately).
* :func:`per_test`: the tests of one log (three sweeps while the oil warms) identified one at a
  time; the values that differ between them beyond their errors are given per test, and the
  whole log's value is marked as their average (:func:`mark_per_test`).
* :func:`rig_record`: the rig description used (values and hash) for the report.
"""

from __future__ import annotations

import datetime
import hashlib
import math
import os
import warnings
from collections.abc import Callable, Collection, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from rigid.exceptions import SweepFormatError

__all__ = ["refuse_duplicates", "check_consistency", "per_test", "mark_per_test", "rig_record", "Z_INCONSISTENT",
           "TEST_MIN_S"]

#: |difference| / combined standard error above which two logs disagree on a parameter
Z_INCONSISTENT = 4.0


def _same_samples(a: Any, b: Any) -> bool:
    """Same channels, same length and the same values (to 1e-9 relative) in every channel."""
    if a.n_samples != b.n_samples or list(a.channels) != list(b.channels):
        return False
    for c in a.channels:
        x, y = a.channel(c), b.channel(c)
        if not np.allclose(x, y, rtol=1e-9, atol=1e-12 * max(float(np.nanmax(np.abs(x))), 1e-300), equal_nan=True):
            return False
    return True


def refuse_duplicates(logs: Sequence[Any]) -> None:
    """Raise :class:`~rigid.exceptions.SweepFormatError` when a log appears twice.

    Two logs are the same when their files have the same sha256, or when they hold the same
    samples (the same sweep exported twice, e.g. as CSV and as MCAP).
    """
    for j in range(1, len(logs)):
        for i in range(j):
            a, b = logs[i], logs[j]
            same_file = bool(a.source.sha256) and a.source.sha256 == b.source.sha256
            if same_file or _same_samples(a, b):
                how = (f"the same file as {a.source.path} (sha256 {a.source.sha256[:12]})" if same_file
                       else f"the same samples as {a.source.path}")
                raise SweepFormatError(b.source.path, f"{how}: a log given twice would count twice and shrink "
                                       "every standard error by sqrt(2)", "pass each log once")


def _determined(value: Any, std: Any) -> bool:
    return value is not None and std is not None and std > 0 and math.isfinite(value) and math.isfinite(std)


def _per_log(logs: Sequence[Any], states: Sequence[Any], insts: Sequence[Any]) -> list[dict[str, tuple[float, float]]]:
    """Each log identified alone: parameter or mode-frequency name (``mechanical_heave_hz``) ->
    (value, std), determined values only."""
    from rigid.identify.identify import identify
    from rigid.report._names import mode_names

    out: list[dict[str, tuple[float, float]]] = []
    for lg, st, inst in zip(logs, states, insts):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                idn = identify([lg], states=[st], command_frequencies=[inst])
            except Exception:  # noqa: BLE001 - a log that cannot stand alone is simply not compared
                out.append({})
                continue
        one = {k: (float(p.value), float(p.std)) for k, p in idn.parameters.items()
               if p.value is not None and p.std is not None and _determined(p.value, p.std)}
        for fam, ms in idn.modes_json().items():
            for n, m in zip(mode_names(fam, ms), ms):
                if _determined(m.get("freq_hz"), m.get("freq_std_hz")):
                    one[n] = (float(m["freq_hz"]), float(m["freq_std_hz"]))
        out.append(one)
    return out


def check_consistency(logs: Sequence[Any], states: Sequence[Any], idn: Any = None, *,
                      command_frequencies: Sequence[Any] | None = None,
                      log_of: Sequence[int] | None = None) -> dict[str, Any]:
    """Compare the logs' parameters and mode frequencies identified one log at a time.

    ``command_frequencies``: each entry's :func:`rigid.identify.response.command_frequency` when
    the caller has it; ``log_of``: the log each entry was cut from (the clean pieces of one log,
    longest first): only its first entry stands for a log, and a log is never compared with
    itself.  Default: every entry is a log of its own.

    Two logs disagree on a value when the values differ by more than :data:`Z_INCONSISTENT`
    combined standard errors *and* by more than the value's relevance threshold (the health
    thresholds of ``docs/report.md`` section 5, from :mod:`rigid.parameters`: 25 % leakage, 20 %
    friction, 5 % stiffness, 2 % a mode frequency ...): two states of the rig (another date,
    another repair), not the scatter of two logs of one state.  The analysis makes each such
    value a data problem (:func:`rigid.report.problems.joint_problems`): blended, it would
    describe neither state.

    Returns
    -------
    dict
        ``{}`` for a single log, else ``{"joint": {"logs": [...], "start_times": [...],
        "consistent": bool, "inconsistent": [{"parameter", "logs", "start_times", "values",
        "stds", "z", "ratio"}, ...]}}`` (``start_times``: ISO 8601, "" when unknown).
    """
    from rigid.report._names import relevance_of

    idx = list(range(len(logs))) if log_of is None else list(log_of)
    first = [idx.index(i) for i in dict.fromkeys(idx)]  # the first (longest) entry of each log
    if len(first) < 2:
        return {}
    chosen = [logs[k] for k in first]
    insts = list(command_frequencies) if command_frequencies is not None else [None] * len(logs)
    per = _per_log(chosen, [states[k] for k in first], [insts[k] for k in first])
    names = [lg.name for lg in chosen]
    starts = [str(getattr(lg.source, "start_time", "") or "") for lg in chosen]
    bad = []
    for j in range(1, len(chosen)):
        for i in range(j):
            for k in sorted(set(per[i]) & set(per[j])):
                (a, sa), (b, sb) = per[i][k], per[j][k]
                if a == 0:
                    continue
                z = (b - a) / math.hypot(sa, sb)
                ratio = b / a
                if abs(z) > Z_INCONSISTENT and abs(ratio - 1) > relevance_of(k):
                    bad.append({"parameter": k, "logs": [names[i], names[j]], "start_times": [starts[i], starts[j]],
                                "values": [a, b], "stds": [sa, sb], "z": float(z), "ratio": float(ratio)})
    return {"joint": {"logs": names, "start_times": starts, "consistent": not bad, "inconsistent": bad}}


#: a test of a log shorter than this is not identified alone [s]
TEST_MIN_S = 8.0
#: what a test's cut leaves out at each end [s]: the segmentation places a boundary between two
#: tests to within its window hop (1 s), and a cut that kept the previous test's last half second
#: (a chirp's top end, then the jump back to its start) holds harmonics of that end above the
#: test's own band, where the pressure peak is searched (a beta 85 % low at z = -30)
TEST_EDGE_S = 1.0


def _test_logs(log: Any, tests: Sequence[Any]) -> list[tuple[Any, Any]]:
    """(test, the log cut to its span less :data:`TEST_EDGE_S` at each end) for every test that
    leaves at least :data:`TEST_MIN_S`; the test's ``t_start_s`` / ``t_stop_s`` are those of the cut."""
    t = log.t
    out = []
    for ts in tests:
        t0, t1 = ts.t_start_s + TEST_EDGE_S, ts.t_stop_s - TEST_EDGE_S
        if t1 - t0 < TEST_MIN_S:
            continue
        a, b = (int(np.searchsorted(t, x)) for x in (t0, t1))
        sub = replace(log, data=log.data.iloc[a:b].reset_index(drop=True))
        out.append((replace(ts, t_start_s=float(t[a]), t_stop_s=float(t[b - 1])), sub))
    return out


def per_test(logs: Sequence[Any], tests: Sequence[Sequence[Any]], states_of: Callable[[Any], Any],
             undetermined: Collection[str] = ()) -> dict[str, list[dict[str, Any]]]:
    """The tests of each log that holds several, identified one at a time.

    ``tests``: each log's :class:`rigid.diagnose.segment.TestSpan` list (its diagnosis'
    segmentation); ``states_of``: the state estimate of a log (the analysis' own rule).  A
    value is given per test when two tests of one log differ by more than
    :data:`Z_INCONSISTENT` combined standard errors *and* by more than its relevance threshold
    (the rule of :func:`check_consistency`): the rig changed between them (oil warming, a
    valve drifting), and the value identified from the whole log is their average.  A value
    named in ``undetermined`` (the whole log gives none: three identical sweeps are periodic,
    their pressure spectrum forced lines only) is given per test wherever a test determines it.

    Returns
    -------
    dict
        Parameter or mode-frequency name (``bulk_modulus_Pa``, ``integrated_heave_hz``) ->
        ``[{"log", "test", "t_start_s", "t_stop_s", "value", "std"}, ...]`` (every test that
        determines it, in time order), only for the values that differ; ``{}`` when none does
        or no log holds two tests long enough.
    """
    from rigid.report._names import relevance_of

    out: dict[str, list[dict[str, Any]]] = {}
    for lg, ts in zip(logs, tests):
        cut = _test_logs(lg, ts)
        if len(cut) < 2:
            continue
        subs = [sub for _, sub in cut]
        per = _per_log(subs, [states_of(sub) for sub in subs], [None] * len(subs))
        for k in sorted({k for one in per for k in one}):
            have = [(span, one[k]) for (span, _), one in zip(cut, per) if k in one]
            differ = any(a != 0 and abs(b - a) > Z_INCONSISTENT * math.hypot(sa, sb)
                         and abs(b / a - 1) > relevance_of(k)
                         for j, (_, (b, sb)) in enumerate(have) for _, (a, sa) in have[:j])
            if have and (differ or k in undetermined):
                out.setdefault(k, []).extend(
                    {"log": lg.name, "test": int(span.index), "t_start_s": float(span.t_start_s),
                     "t_stop_s": float(span.t_stop_s), "value": v, "std": sd} for span, (v, sd) in have)
    return out


def mark_per_test(report: dict[str, Any], values: dict[str, list[dict[str, Any]]],
                  undetermined: Collection[str] = ()) -> list[str]:
    """Put :func:`per_test`'s values into ``report`` (``per_test`` beside each parameter or mode
    it concerns, whose whole-log value gets a note that it is an average, or, for a value of
    ``undetermined`` (the whole log's identification gives none), a note that its tests do) and
    return the notes.  A whole-log value the checks of the results withheld stays withheld."""
    from rigid.report._names import label_of, mode_names

    entries: dict[str, dict[str, Any]] = {k: p for k, p in report.get("parameters", {}).items()}
    for fam, ms in report.get("modes", {}).items():
        entries.update(zip(mode_names(fam, ms), ms))
    notes = []
    for k, tests in values.items():
        e = entries.get(k)
        if e is None:
            continue
        whole = e.get("value", e.get("freq_hz"))
        if whole is None and k not in undetermined:
            continue
        e["per_test"] = tests
        logs = list(dict.fromkeys(x["log"] for x in tests))
        spans = ", ".join(f"{x['t_start_s']:.0f}-{x['t_stop_s']:.0f} s: {x['value']:.4g} +- {x['std']:.2g}"
                          for x in tests)
        if whole is None:
            note = (f"the whole log gives none, {len(tests)} of its tests ({', '.join(logs)}) do ({spans}); "
                    "per_test gives each test's value")
            notes.append(f"{label_of(k)}: none from the whole log ({e['reason']}); its tests give {spans} "
                         "(per_test)")
        else:
            note = (f"an average over the {len(tests)} tests of {', '.join(logs)}, which differ beyond their errors "
                    f"({spans}); per_test gives each test's value")
            notes.append(f"{label_of(k)} differs between the tests of one log ({spans}): the whole log's value is "
                         "their average; per_test gives each test's value")
        e["note"] = f"{e['note']}; {note}" if e.get("note") else note
    return notes


def _json_dates(value: Any) -> Any:
    """``value`` with TOML's dates, times and datetimes as ISO 8601 text (JSON has none)."""
    if isinstance(value, (datetime.date, datetime.time)):  # datetime is a date
        return value.isoformat()
    if isinstance(value, dict):
        return {k: _json_dates(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_dates(v) for v in value]
    return value


def rig_record(logs: Sequence[Any], rig: Any = None) -> dict[str, Any] | None:
    """The rig description used: where it came from, its values and hashes.

    ``sha256`` is the file's hash when the rig came from a file; ``values_sha256`` hashes the
    canonical TOML of the values (the same for the same rig however it was written); in
    ``values`` the rig file's dates and times are ISO 8601 text.
    """
    from rigid.io.rig import rig_to_dict
    from rigid.io.load import sidecar_rig_path
    from rigid.io.rig import rig_to_toml

    r = logs[0].rig if logs else None
    if r is None:
        return None
    path = None
    if isinstance(rig, (str, os.PathLike)):
        path = os.fspath(rig)
    elif rig is None and os.path.isfile(sidecar_rig_path(logs[0].source.path)):
        path = sidecar_rig_path(logs[0].source.path)
    sha = ""
    if path is not None:
        with open(path, "rb") as f:
            sha = hashlib.sha256(f.read()).hexdigest()
    text = rig_to_toml(r)
    return {"path": path or ("embedded in the log" if rig is None else "given in memory"), "sha256": sha,
            "values_sha256": hashlib.sha256(text.encode("utf-8")).hexdigest(), "values": _json_dates(rig_to_dict(r))}

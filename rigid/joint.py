"""Checks and records for the logs of one analysis (``rigid analyze`` with several logs).

* :func:`refuse_duplicates`: the same log twice (same file hash, or the same samples in
  another file) would count its information twice and shrink every standard error by
  sqrt(2): refused with one line.
* :func:`check_consistency`: each log is identified alone (cheap: the state estimates are
  reused) and the parameters that two logs determine are compared; values that disagree far
  beyond their standard errors and beyond what matters (a log from another date: leakage x2)
  are reported before the logs are blended into one rig.
* :func:`rig_record`: the rig description used (values and hash) for the report.
"""

from __future__ import annotations

import datetime
import hashlib
import math
import os
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from rigid.exceptions import DataQualityWarning, SweepFormatError

__all__ = ["refuse_duplicates", "check_consistency", "InconsistentLogsWarning", "rig_record", "Z_INCONSISTENT"]

#: |difference| / combined standard error above which two logs disagree on a parameter
Z_INCONSISTENT = 4.0


class InconsistentLogsWarning(DataQualityWarning):
    """Logs analysed jointly disagree on a parameter beyond their standard errors."""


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


def _per_log(logs: Sequence[Any], states: Sequence[Any], insts: Sequence[Any]) -> list[dict[str, tuple[float, float]]]:
    """Each log identified alone: parameter name -> (value, std), determined values only."""
    from rigid.identify import identify

    out: list[dict[str, tuple[float, float]]] = []
    for lg, st, inst in zip(logs, states, insts):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                idn = identify([lg], states=[st], command_frequencies=[inst])
            except Exception:  # noqa: BLE001 - a log that cannot stand alone is simply not compared
                out.append({})
                continue
        out.append({k: (p.value, p.std) for k, p in idn.parameters.items()
                    if p.value is not None and p.std is not None and p.std > 0 and math.isfinite(p.value)})
    return out


def check_consistency(logs: Sequence[Any], states: Sequence[Any], idn: Any = None, *,
                      command_frequencies: Sequence[Any] | None = None) -> dict:
    """Compare the logs' parameters identified one log at a time (``command_frequencies``: each
    log's :func:`rigid.identify.response.command_frequency` when the caller has it).

    A pair of logs is inconsistent on a parameter when the values differ by more than
    :data:`Z_INCONSISTENT` combined standard errors and by more than the parameter's relevance
    threshold (the health thresholds of ``docs/report.md``: 25 % leakage, 20 % friction, 5 %
    stiffness ...).  Each such pair is warned about (:class:`InconsistentLogsWarning`: the
    joint values blend two states of the rig).

    Returns
    -------
    dict
        ``{}`` for a single log, else ``{"joint": {"logs": [...], "consistent": bool,
        "inconsistent": [{"parameter", "logs", "values", "stds", "z", "ratio"}, ...]}}``.
    """
    from rigid.report._names import label_of, relevance_of

    if len(logs) < 2:
        return {}
    per = _per_log(logs, states, command_frequencies or [None] * len(logs))
    names = [lg.name for lg in logs]
    bad = []
    for j in range(1, len(logs)):
        for i in range(j):
            for k in sorted(set(per[i]) & set(per[j])):
                (a, sa), (b, sb) = per[i][k], per[j][k]
                z = (b - a) / math.hypot(sa, sb)
                if a == 0:
                    continue
                ratio = b / a
                if abs(z) > Z_INCONSISTENT and abs(ratio - 1) > relevance_of(k):
                    bad.append({"parameter": k, "logs": [names[i], names[j]], "values": [a, b], "stds": [sa, sb],
                                "z": float(z), "ratio": float(ratio)})
                    warnings.warn(
                        f"{names[i]} and {names[j]} disagree on {label_of(k)}: {a:.4g} +- {sa:.2g} "
                        f"against {b:.4g} +- {sb:.2g} (x{ratio:.2f}, z = {z:.1f}); they do not look like the "
                        "same rig in the same state (another date?): the joint values blend both; analyse them "
                        "separately (the older one as --baseline)", InconsistentLogsWarning, stacklevel=2)
    return {"joint": {"logs": names, "consistent": not bad, "inconsistent": bad}}


def _json_dates(value: Any) -> Any:
    """``value`` with TOML's dates, times and datetimes as ISO 8601 text (JSON has none)."""
    if isinstance(value, (datetime.date, datetime.time)):  # datetime is a date
        return value.isoformat()
    if isinstance(value, dict):
        return {k: _json_dates(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_dates(v) for v in value]
    return value


def rig_record(logs: Sequence[Any], rig: Any = None) -> dict | None:
    """The rig description used: where it came from, its values and hashes.

    ``sha256`` is the file's hash when the rig came from a file; ``values_sha256`` hashes the
    canonical TOML of the values (the same for the same rig however it was written); in
    ``values`` the rig file's dates and times are ISO 8601 text.
    """
    from rigid.io import rig_to_dict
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

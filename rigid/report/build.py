"""``build_report``: the JSON report ``rigid.report/1`` (docs/contract.md section 4).

The report is assembled from plain dicts (identification) and the :class:`Diagnosis`; every
number is made strict JSON (no NaN/Infinity, numpy scalars turned into Python numbers).  A value
that is not finite becomes ``null`` and gets a ``reason``.  Everything except ``generated`` is a
deterministic function of the inputs: entries are emitted in a fixed order (contract order for
parameters, ascending frequency for modes, sorted channels for ``fit``).
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from rigid.report._ids import SCHEMA_ID
from rigid.report._names import PARAMETER_ORDER, unit_of
from rigid.report._sanitize import finite_or_none, jsonable
from rigid.report.errors import ReportError
from rigid.report.health import compare_health, refused_health

if TYPE_CHECKING:  # pragma: no cover
    from rigid.diagnose import Diagnosis
    from rigid.estimate.skew import AcquisitionOffsets
    from rigid.diagnose.flags import Thresholds
    from rigid.identify.output_error import OutputErrorResult
    from rigid.identify.response import Comparison
    from rigid.io.sweeplog import SweepLog

__all__ = ["build_report", "withhold_results", "rig_identity", "SCHEMA_ID", "CONTRACT_KEYS", "NOW", "fit_json",
           "fit_by_log_json", "output_error_json", "thresholds_json", "bands_of_logs"]

#: top-level keys of docs/contract.md section 4 (``extra`` may not override them)
CONTRACT_KEYS = ("schema", "source", "modes", "parameters", "fit", "bands", "operating_window_hz",
                 "health", "warnings")
#: default of ``generated``: the current UTC time
NOW = "now"
_RESERVED = (*CONTRACT_KEYS, "generated", "generator", "operating_window_reason", "operating_window_caveat",
             "bands_reason", "tests", "band_summary", "status", "data_problems",
             "data_faults")
#: the reason of every number a data problem withholds
WITHHELD = "withheld: the data have a problem (see data_problems)"


def rig_identity(rig: Any) -> dict[str, Any] | None:
    """What makes two reports the same rig: name, degrees of freedom, piston areas, arms.

    ``None`` for a log without a rig description.
    """
    if rig is None:
        return None
    geo = {k: getattr(rig, k) for k in ("l_h_left_m", "l_h_right_m", "l_s_left_m", "l_s_right_m")
           if getattr(rig, k, None) is not None}
    for side in ("left", "right") if rig.dof == 2 else ("left",):
        a = getattr(getattr(rig, f"cylinder_{side}"), "piston_area_m2", None)
        if a is not None:
            geo["piston_area_m2" if rig.dof == 1 else f"piston_area_{side}_m2"] = a
    return {"name": str(rig.name), "dof": int(rig.dof), "geometry": {k: float(v) for k, v in geo.items()}}


def _source_entry(log: "SweepLog") -> dict[str, Any]:
    return {"path": str(log.source.path), "sha256": str(log.source.sha256), "samples": int(log.n_samples),
            "rate_hz": finite_or_none(round(log.rate_hz, 9)), "duration_s": finite_or_none(round(log.duration_s, 9)),
            "channels": [str(c) for c in log.channels],
            **({"start_time": log.source.start_time, "start_time_from": log.source.start_time_from}
               if getattr(log.source, "start_time", "") else {})}


def _source(logs: Sequence["SweepLog"]) -> dict[str, Any]:
    src = _source_entry(logs[0])
    ident = rig_identity(logs[0].rig)
    if ident is not None:
        src["rig"] = ident
    if len(logs) > 1:
        src["logs"] = [_source_entry(lg) for lg in logs]
    return src


def _mode(entry: Mapping[str, Any], default_excited: list[str], family: str, i: int) -> dict[str, Any]:
    f = finite_or_none(entry.get("freq_hz"))
    shape_in = entry.get("shape") or {}
    shape = {k: finite_or_none(shape_in.get(k)) for k in ("z", "theta") if k in shape_in or k == "z"}
    excited = entry.get("excited_by")
    out: dict[str, Any] = {
        "freq_hz": f,
        "freq_std_hz": finite_or_none(entry.get("freq_std_hz")) if f is not None else None,
        "damping_ratio": finite_or_none(entry.get("damping_ratio")) if f is not None else None,
        "dof": str(entry.get("dof") or "heave"),
        "shape": shape,
        "excited_by": [str(x) for x in excited] if excited is not None else (list(default_excited) if f is not None else []),
    }
    if f is None:
        out["reason"] = str(entry.get("reason") or f"{family} mode {i} was not determined by the log(s)")
    elif entry.get("reason"):
        out["reason"] = str(entry["reason"])
    for k, v in entry.items():  # pass extensions through (e.g. damping_std, method)
        if k not in out and k not in ("freq_hz", "freq_std_hz", "damping_ratio", "dof", "shape", "excited_by"):
            out[k] = jsonable(v)
    return out


def _modes(modes: Mapping[str, Any], logs: Sequence["SweepLog"]) -> dict[str, list[dict[str, Any]]]:
    if "modes" in modes and isinstance(modes["modes"], Mapping):  # rigid.model ModeSet.to_json() form
        modes = modes["modes"]
    default = [logs[0].name] if len(logs) == 1 else []
    out: dict[str, list[dict[str, Any]]] = {}
    for family in ("mechanical", "integrated"):
        entries = [_mode(m, default, family, i + 1) for i, m in enumerate(modes.get(family) or [])]
        # ascending; undetermined modes keep their place relative to each other, at the end
        out[family] = sorted(entries, key=lambda m: (m["freq_hz"] is None, m["freq_hz"] or 0.0))
    return out


def _parameter(name: str, p: Any) -> dict[str, Any]:
    if not isinstance(p, Mapping):
        p = {"value": p}
    unit = str(p.get("unit") or unit_of(name))
    v, s = finite_or_none(p.get("value")), finite_or_none(p.get("std"))
    out: dict[str, Any] = {"value": v, "std": s if v is not None else None, "unit": unit}
    if v is None:
        raw = p.get("value")
        out["reason"] = str(p.get("reason") or (f"estimate was not finite ({raw!r})" if raw is not None
                                                 else "not determined by the log(s)"))
    elif s is None:
        out["reason"] = str(p.get("reason") or "standard error not available")
    elif p.get("reason"):
        out["reason"] = str(p["reason"])
    for k, val in p.items():
        if k not in ("value", "std", "unit", "reason"):
            out[k] = jsonable(val)
    return out


def _parameters(parameters: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    known = [n for n in PARAMETER_ORDER if n in parameters]
    oned = [n for n in (x.replace("_left", "").replace("_right", "") for x in PARAMETER_ORDER)
            if n in parameters and n not in known]
    order = list(dict.fromkeys(known + oned)) + sorted(n for n in parameters if n not in known and n not in oned)
    return {str(n): _parameter(str(n), parameters[n]) for n in order}


def _fit(fit: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for ch in sorted(fit, key=str):
        e = fit[ch] if isinstance(fit[ch], Mapping) else {"nrmse": fit[ch]}
        v = finite_or_none(e.get("nrmse"))
        d: dict[str, Any] = {"nrmse": v}
        if v is None:
            d["reason"] = str(e.get("reason") or "no finite fit error for this channel")
        for k, val in e.items():
            if k not in d:
                d[k] = jsonable(val)
        out[str(ch)] = d
    return out


def band_summary(diagnosis: "Diagnosis | None") -> dict[str, Any] | None:
    """Sweep-wide worst/median band metrics (the report's ``band_summary`` extension).

    Used by :func:`rigid.report.compare_health` to say "was 0.4 %" for a metric that did not
    raise a flag in the baseline.
    """
    if diagnosis is None or diagnosis.table.empty:
        return None
    tab = diagnosis.table
    sides = list(diagnosis.metrics.sides)

    def stat(col: str, how: str, scale: float = 1.0) -> float | None:
        if col not in tab:
            return None
        v = pd.to_numeric(tab[col], errors="coerce").to_numpy(dtype=float)
        v = np.abs(v[np.isfinite(v)])
        if v.size == 0:
            return None
        return finite_or_none((np.max(v) if how == "max" else np.median(v)) * scale)

    def most(col: str) -> str | None:
        if col not in tab or tab[col].dropna().empty:
            return None
        counts = tab[col].dropna().astype(str).value_counts()
        return str(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))[0][0])

    out: dict[str, Any] = {"sides": sides, "n_bands": int(len(tab)),
                           "f_lo_hz": finite_or_none(tab["f_lo_hz"].min()),
                           "f_hi_hz": finite_or_none(tab["f_hi_hz"].max()), "segmentation": str(diagnosis.segmentation.kind)}
    if sides == ["left", "right"]:
        out["stroke_gap_pct"] = {"median": stat("stroke_gap_pct", "median"), "max": stat("stroke_gap_pct", "max"),
                                 "short_side": most("short_side")}
        out["phase_gap_deg"] = {"median": stat("phase_gap_deg", "median"), "max": stat("phase_gap_deg", "max"),
                                "lag_side": most("lag_side")}
    for key, col, scale in (("mod_depth_pct", "mod_depth_{s}", 100.0), ("thd_pct", "thd_{s}", 100.0),
                            ("gain", "gain_{s}", 1.0)):
        out[key] = {s: stat(col.format(s=s), "max", scale) for s in sides}
    return out


def _generated(generated: Any) -> str | None:
    if generated is None:
        return None
    if generated == NOW:
        generated = _dt.datetime.now(_dt.timezone.utc)
    if isinstance(generated, _dt.datetime):
        if generated.tzinfo is None:
            generated = generated.replace(tzinfo=_dt.timezone.utc)
        return generated.astimezone(_dt.timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z")
    return str(generated)


def _version() -> str:
    from rigid._distribution import installed_version

    return installed_version()


def build_report(logs: "SweepLog | Sequence[SweepLog]", *, modes: Mapping[str, Any], parameters: Mapping[str, Any],
                 fit: Mapping[str, Any], diagnosis: "Diagnosis | None", baseline: Mapping[str, Any] | None = None,
                 baseline_path: str | None = None, warnings: Sequence[str] = (),
                 extra: Mapping[str, Any] | None = None, generated: Any = NOW,
                 data_problems: Sequence[Mapping[str, Any]] = (),
                 data_faults: Sequence[Mapping[str, Any]] = ()) -> dict[str, Any]:
    """Assemble the ``rigid.report/1`` document (docs/contract.md section 4).

    Parameters
    ----------
    logs : SweepLog or sequence of SweepLog
        The analysed log(s); the first one is ``source``, several add ``source.logs``.
    modes : mapping
        ``{"mechanical": [mode, ...], "integrated": [...]}`` (or the ``{"modes": {...}}`` form of
        :meth:`rigid.model.ModeSet.to_json`); a mode is ``{freq_hz, freq_std_hz, damping_ratio,
        dof, shape: {z, theta}, excited_by, [reason]}``.  Missing ``excited_by`` defaults to the
        log's name for a single log.
    parameters : mapping
        ``{name: {"value", "std", "unit", ["reason"]}}`` in SI (or ``{name: value}``); a missing unit
        is read from the name's suffix.
    fit : mapping
        ``{channel: {"nrmse": float}}`` or ``{channel: float}``.
    diagnosis : Diagnosis or None
        Source of ``bands``, ``operating_window_hz`` and ``operating_window_reason``.
    baseline : mapping, optional
        An earlier report; fills ``health`` through :func:`rigid.report.compare_health`.
    baseline_path : str, optional
        Where the baseline came from (the ``health.baseline`` field).
    warnings : sequence of str
        Added to the logs' own validation warnings.
    extra : mapping, optional
        Further top-level extension fields; may not replace a contract field.
    generated : datetime, str, None or "now"
        The ``generated`` timestamp (ISO-8601 UTC); None writes ``null`` for reproducible output.
    data_faults : sequence of mapping
        Sensor faults found in the logs (``DataFault.to_json()``: kind, channel, channels,
        t_start_s, t_end_s, detail, action, log); the ``data_faults`` field (``[]`` when none).

    Returns
    -------
    dict
        Strict-JSON-ready (``json.dumps(report, allow_nan=False)`` succeeds).

    Examples
    --------
    >>> rep = build_report(log, modes={"mechanical": [], "integrated": []}, parameters={},
    ...                    fit={}, diagnosis=None, generated=None)  # doctest: +SKIP
    >>> rep["schema"]                                               # doctest: +SKIP
    'rigid.report/1'
    """
    logs = [logs] if not isinstance(logs, Sequence) else list(logs)
    if not logs:
        raise ReportError("<report>", "build_report needs at least one log")
    if extra:
        clash = sorted(set(map(str, extra)) & set(_RESERVED))
        if clash:
            raise ReportError("<report>", f"extra fields {', '.join(clash)} would replace report fields",
                              "rename them")
    warn = [str(w) for w in warnings]
    for lg in logs:
        warn += [str(w) if str(w).startswith((lg.name, lg.source.path)) else f"{lg.name}: {w}" for w in lg.warnings]
    if diagnosis is not None:
        dj = diagnosis.to_json()
        bands, window, reason = dj["bands"], dj["operating_window_hz"], dj["operating_window_reason"]
        caveat, bands_reason, tests = dj.get("operating_window_caveat"), dj.get("bands_reason"), dj.get("tests", [])
    else:
        bands, window, reason = [], None, "no diagnosis was run"
        caveat, bands_reason, tests = None, "no diagnosis was run", []
    nulled: list[str] = []
    report: dict[str, Any] = {
        "schema": SCHEMA_ID,
        "generated": _generated(generated),
        "generator": {"name": "rigid", "version": _version()},
        "source": _source(logs),
        "modes": _modes(modes, logs),
        "parameters": _parameters(parameters),
        "fit": _fit(fit),
        "bands": jsonable(bands, nulled, "/bands"),
        "operating_window_hz": jsonable(window, nulled, "/operating_window_hz"),
        "operating_window_reason": str(reason),
        "operating_window_caveat": caveat,
        "bands_reason": bands_reason,
        "tests": jsonable(tests, nulled, "/tests"),
        "band_summary": band_summary(diagnosis),
        "health": None,
        "warnings": warn,
        "data_faults": [jsonable(dict(f), nulled, "/data_faults") for f in data_faults],
    }
    if report["operating_window_hz"] is not None and None in report["operating_window_hz"]:
        report["operating_window_hz"] = None
        report["operating_window_reason"] = f"window edges were not finite ({reason})"
    for k, v in (extra or {}).items():
        report[str(k)] = jsonable(v, nulled, f"/{k}")
    warn += [f"{p}: not a finite number, reported null" for p in nulled]
    report["status"] = "ok"
    report["data_problems"] = []
    if data_problems:
        withhold_results(report, data_problems)
    if baseline is not None:
        path = baseline_path or "<baseline>"
        report["health"] = (refused_health(baseline, path, "this report has a data problem; nothing compared")
                            if data_problems else compare_health(report, baseline, baseline_path=path))
    return report


def withhold_results(report: dict[str, Any], problems: Sequence[Mapping[str, Any]]) -> None:
    """Mark ``report`` as a data problem (in place): ``status``, ``data_problems``, and every mode,
    parameter, band and the operating window withheld (``null`` with the reason); the fit and the
    output-error refinement's values are left out."""
    report["status"] = "data_problem"
    report["data_problems"] = [jsonable(dict(p)) for p in problems]
    for fam in ("mechanical", "integrated"):
        for m in report["modes"].get(fam) or []:
            m.update(freq_hz=None, freq_std_hz=None, damping_ratio=None, reason=WITHHELD)
    for p in report["parameters"].values():
        p.update(value=None, std=None, reason=WITHHELD)
    report["fit"] = {}
    for k in ("output_error", "fit_by_log"):  # the refined values and the refined model's replay
        report.pop(k, None)
    report["bands"] = []
    report["band_summary"] = None
    report["operating_window_hz"] = None
    report["operating_window_reason"] = WITHHELD


#: the quantities whose value the mechanical modes (and the operating window) are computed from
_MODAL_QUANTITIES = ("mass", "inertia", "stiffness_heave", "stiffness_pitch", "stiffness_coupling")


def withhold_values(report: dict[str, Any], problems: Sequence[Mapping[str, Any]]) -> None:
    """Make the values that ``problems`` name ``null`` with the reason (in place), and what is
    computed from them: a stiffness -> the mechanical modes and the operating window; a bulk
    modulus -> the hydraulic stiffnesses and the integrated modes.  The other values stay; each
    problem is also one line of the report's ``warnings``."""
    from rigid.parameters import spec_of
    from rigid.report.problems import problem_line

    def null_modes(fam: str, why: str) -> None:
        for m in report["modes"].get(fam) or []:
            if m.get("freq_hz") is not None:
                m.update(freq_hz=None, freq_std_hz=None, damping_ratio=None, reason=why)

    for p in problems:
        why = f"withheld: {p['message']}" + (f"; {p['fix']}" if p.get("fix") else "")
        report.setdefault("warnings", []).append(problem_line(p))
        name = p.get("parameter")
        if name is not None:
            if name in report["parameters"]:
                report["parameters"][name].update(value=None, std=None, reason=why)
            spec = spec_of(name)
            if spec is not None and spec.quantity in _MODAL_QUANTITIES:
                null_modes("mechanical", f"computed from a withheld value ({name}): {why}")
                if report.get("operating_window_hz") is not None:
                    report["operating_window_hz"] = None
                    report["operating_window_reason"] = f"rests on the mechanical modes, withheld ({name})"
            if spec is not None and spec.quantity in ("bulk_modulus", "bulk_modulus_side"):
                for n, q in report["parameters"].items():
                    s2 = spec_of(n)
                    if s2 is not None and s2.quantity == "hydraulic_stiffness" and q.get("value") is not None:
                        q.update(value=None, std=None, reason=f"computed from a withheld value ({name}): {why}")
                null_modes("integrated", f"computed from a withheld value ({name}): {why}")
        mode = p.get("mode")
        if mode is not None:
            fam, _, idx = str(mode).partition(" ")
            ms = report["modes"].get(fam) or []
            if idx.isdigit() and int(idx) < len(ms):
                ms[int(idx)].update(freq_hz=None, freq_std_hz=None, damping_ratio=None, reason=why)


# ------------------------------------------------- extensions from the analysis's results
def fit_json(c: Comparison) -> dict[str, dict[str, float]]:
    """``{channel: {"nrmse", "fit_pct", ["fit_noise_only_pct"]}}`` of a comparison (finite values only)."""
    out: dict[str, dict[str, float]] = {}
    for ch in c.channels:
        if np.isfinite(c.nrmse[ch]):
            out[ch] = {"nrmse": float(c.nrmse[ch]), "fit_pct": float(c.fit_pct[ch])}
            if np.isfinite(c.fit_noise_pct[ch]):
                out[ch]["fit_noise_only_pct"] = float(c.fit_noise_pct[ch])
    return out


def fit_by_log_json(comparisons: Sequence[Comparison]) -> dict[str, Any]:
    """Report extension ``fit_by_log``: NRMSE and fit % per channel of every log (``{}`` without
    a comparison)."""
    return {"fit_by_log": {c.log: fit_json(c) for c in comparisons}} if comparisons else {}


def output_error_json(oe: OutputErrorResult | None) -> dict[str, Any]:
    """Report extension ``output_error``: the refined values beside the least-squares ones
    (``{}`` without a refinement)."""
    if oe is None:
        return {}
    return {"output_error": {
        "drive": oe.drive, "success": bool(oe.success), "segments": int(oe.starts.size),
        "parameters": {n: {"value": float(v), "std": float(s)} for n, v, s in zip(oe.names, oe.values, oe.std)},
        "nrmse_initial": {k: float(v) for k, v in oe.nrmse_initial.items()},
    }}


def thresholds_json(th: tuple[Thresholds, tuple[str, ...]]) -> dict[str, Any]:
    """Report extension ``thresholds``: the flag thresholds used and which the rig file set."""
    from dataclasses import asdict

    values, from_rig = th
    return {"thresholds": {"values": asdict(values), "from_rig_file": sorted(from_rig)}}


def acquisition_json(offsets: Sequence[AcquisitionOffsets], pieces: Sequence[Any]) -> dict[str, Any]:
    """Report extension ``acquisition``: each channel group's time offset against the
    displacements (:mod:`rigid.estimate.skew`), per analysed piece (``pieces``: the
    :class:`rigid.identify.response.Piece` each offset was estimated on), and whether it was
    corrected.  Empty when no offset was estimated."""
    rows = [{"log": pc.log_name, "piece": pc.label or None, **g.to_json()}
            for off, pc in zip(offsets, pieces) for g in off.groups]
    if not rows:
        return {}
    return {"acquisition": {"reference": "displacement", "corrected": any(r["applied"] for r in rows),
                            "offsets": rows}}


def bands_of_logs(diagnoses: Sequence[Diagnosis], names: Sequence[str]) -> list[dict[str, Any]]:
    """The ``bands`` of every log's diagnosis, each labelled with its log when there are several."""
    out = []
    for d, n in zip(diagnoses, names):
        for b in d.bands_json():
            b = dict(b)
            if len(diagnoses) > 1:
                b["log"] = n
            out.append(b)
    return out

"""Health against a baseline: what changed since an earlier report (docs/contract.md section 4 ``health``).

Every parameter and every mode frequency present in both reports is compared: ratio, the
difference over the combined standard error (``z``) and whether the change is *significant*:
statistically (``|z| > 3``) and in size (``|ratio - 1|`` above a per-quantity relevance threshold,
:data:`rigid.report._names.RELEVANCE`).  Flagged bands of the two reports are compared too.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rigid.parameters import DRIFT_OIL, DRIFT_OTHER, DRIFT_SPRINGS, current_name, spec_of
from rigid.report._ids import SCHEMA_ID
from rigid.report._names import label_of, mode_names, relevance_of
from rigid.report._sanitize import finite_or_none
from rigid.report.errors import ReportError
from rigid.report.validate import validate_report

__all__ = ["compare_health", "load_report", "refused_health", "same_rig", "drift_action", "Z_SIGNIFICANT"]

#: |z| above which a change is statistically significant
Z_SIGNIFICANT = 3.0


def load_report(path: str | Path) -> dict[str, Any]:
    """Read and validate a ``rigid.report/1`` JSON file (e.g. a baseline).

    Raises
    ------
    ReportError
        Naming the file when it cannot be read, is not JSON, or is not a rigid report.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ReportError(str(p), f"cannot read the report ({exc.__class__.__name__}: {exc})",
                          "pass a JSON report written by rigid analyze --json") from None
    try:
        doc = json.loads(text, parse_constant=lambda c: float(c))
    except json.JSONDecodeError as exc:
        raise ReportError(str(p), f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})",
                          "pass a JSON report written by rigid analyze --json") from None
    except (RecursionError, ValueError) as exc:  # nested too deeply; an integer of > 4300 digits
        what = "nested too deeply" if isinstance(exc, RecursionError) else str(exc).split(":")[0]
        raise ReportError(str(p), f"not a rigid report ({what})",
                          "pass a JSON report written by rigid analyze --json") from None
    try:
        _check_is_report(doc, str(p))
    except RecursionError:
        raise ReportError(str(p), "not a rigid report (nested too deeply)",
                          "pass a JSON report written by rigid analyze --json") from None
    return doc


def _check_is_report(doc: Any, path: str) -> None:
    if not isinstance(doc, Mapping):
        raise ReportError(path, f"not a rigid report (a JSON {type(doc).__name__}, not an object)",
                          "pass a JSON report written by rigid analyze --json")
    if doc.get("schema") != SCHEMA_ID:
        raise ReportError(path, f"not a rigid report (schema is {doc.get('schema')!r}, expected {SCHEMA_ID!r})",
                          "pass a JSON report written by rigid analyze --json")
    validate_report(doc, path=path)


def _quantities(rep: Mapping[str, Any]) -> dict[str, tuple[float | None, float | None, str]]:
    out: dict[str, tuple[float | None, float | None, str]] = {}
    for family in ("mechanical", "integrated"):
        ms = (rep.get("modes") or {}).get(family) or []
        for name, m in zip(mode_names(family, ms), ms):  # by degree of freedom, never by order
            out[name] = (finite_or_none(m.get("freq_hz")), finite_or_none(m.get("freq_std_hz")), "Hz")
    for name, p in (rep.get("parameters") or {}).items():
        if isinstance(p, Mapping):
            out[str(name)] = (finite_or_none(p.get("value")), finite_or_none(p.get("std")), str(p.get("unit", "")))
    return out


def _change(name: str, a: float, sa: float | None, b: float, sb: float | None, unit: str) -> dict[str, Any]:
    ratio = b / a if a != 0 else None
    se = math.hypot(sa, sb) if sa is not None and sb is not None else None
    z = (b - a) / se if se else None
    thr = relevance_of(name)
    relevant = abs(ratio - 1.0) > thr if ratio is not None else b != a
    stat = abs(z) > Z_SIGNIFICANT if z is not None else True
    return {"from": a, "to": b, "ratio": ratio, "unit": unit, "std_from": sa, "std_to": sb,
            "z": z, "significant": bool(relevant and stat), "threshold": thr,
            "basis": "z and size" if z is not None else "size only (no standard error in both reports)"}


def _words(name: str, c: Mapping[str, Any]) -> str:
    label, ratio, a, b, unit = label_of(name), c["ratio"], c["from"], c["to"], c["unit"]
    zs = f"z = {c['z']:.1f}" if c["z"] is not None else "no standard error"
    if name.startswith(("mechanical_", "integrated_")):
        return f"{label} moved {100 * (ratio - 1):+.1f} % ({a:.3f} -> {b:.3f} Hz, {zs})"
    if ratio is None:
        return f"{label} changed from {a:.4g} to {b:.4g} {unit} ({zs})"
    spec = spec_of(name)
    if spec is not None and spec.grows_with_wear:
        if ratio >= 1.5:
            what = f"grew {ratio:.1f}x"
        elif ratio <= 1 / 1.5:
            what = f"fell to {ratio:.2f}x"
        else:
            what = f"{'grew' if ratio > 1 else 'fell'} {100 * (ratio - 1):+.0f} %"
        return f"{label} {what} ({a:.3g} -> {b:.3g} {unit}, {zs})"
    return f"{label} changed {100 * (ratio - 1):+.1f} % ({a:.4g} -> {b:.4g} {unit}, {zs})"


def _band_key(b: Mapping[str, Any]) -> tuple[str, str, str]:
    return str(b.get("kind")), str((b.get("metric") or {}).get("name")), str(b.get("side"))


def _band_words(b: Mapping[str, Any]) -> str:
    v = finite_or_none((b.get("metric") or {}).get("value"))
    name = (b.get("metric") or {}).get("name")
    if name == "stroke_gap_pct":
        return f"{b['side']} strokes {v:.1f} % short"
    if name == "phase_gap_deg":
        return f"{b['side']} lags {v:.1f}°"
    units = {"mod_depth_pct": " % modulation", "thd_pct": " % THD", "gain_vs_command": "x the command"}
    unit = units.get(name, "") if isinstance(name, str) else ""
    return f"{b['side']}: {v:.3g}{unit}" if v is not None else f"{b['side']}"


def _was(base: Mapping[str, Any], b: Mapping[str, Any]) -> str:
    summ = base.get("band_summary") or {}
    name = (b.get("metric") or {}).get("name")
    if name == "stroke_gap_pct" and isinstance(summ.get("stroke_gap_pct"), Mapping):
        s = summ["stroke_gap_pct"]
        if s.get("max") is not None:
            return f"was {s['max']:.1f} %" + (f", {s['short_side']} short" if s.get("short_side") != b["side"] else "")
    if name == "phase_gap_deg" and isinstance(summ.get("phase_gap_deg"), Mapping):
        s = summ["phase_gap_deg"]
        if s.get("max") is not None:
            return f"was {s['max']:.1f}°"
    return "not flagged in the baseline"


def _band_flags(rep: Mapping[str, Any], base: Mapping[str, Any]) -> list[str]:
    def worst(r: Mapping[str, Any]) -> dict[tuple[str, str, str], Mapping[str, Any]]:
        out: dict[tuple[str, str, str], Mapping[str, Any]] = {}
        for b in r.get("bands") or []:
            if b.get("severity") in ("warning", "danger"):
                k = _band_key(b)
                v = finite_or_none((b.get("metric") or {}).get("value")) or 0.0
                if k not in out or v > (finite_or_none(out[k]["metric"].get("value")) or 0.0):
                    out[k] = b
        return out

    now, then = worst(rep), worst(base)
    flags = []
    for k, b in now.items():
        rng = f"{b['f_lo_hz']:.1f}-{b['f_hi_hz']:.1f} Hz"
        if k not in then:
            flags.append(f"new {b['kind']} ({b['severity']}, {rng}): {_band_words(b)} ({_was(base, b)})")
        else:
            v0 = finite_or_none(then[k]["metric"].get("value"))
            v1 = finite_or_none(b["metric"].get("value"))
            if v0 and v1 and v1 / v0 > 1.25:
                flags.append(f"{b['kind']} worse ({b['severity']}, {rng}): {_band_words(b)} "
                             f"(was {_band_words(then[k]).split(' ', 1)[1]})")
    for k, b in then.items():
        if k not in now:
            flags.append(f"{b['kind']} cleared: baseline had {_band_words(b)} "
                         f"({b['f_lo_hz']:.1f}-{b['f_hi_hz']:.1f} Hz), now below the warning level")
    return flags


def drift_action(name: str) -> str:
    """What to check when ``name`` (a parameter or mode name of the report) drifted: the
    registry's :attr:`~rigid.parameters.ParameterSpec.drift_action`; a mechanical mode's is the
    springs', an integrated mode's the oil's."""
    side = next((f" of the {x} cylinder" for x in ("left", "right") if f"_{x}" in name), "")
    spec = spec_of(name)
    if spec is not None and spec.drift_action:
        return spec.drift_action.format(side=side)
    family = name.split("_", 1)[0]
    if family in ("mechanical", "integrated"):
        return DRIFT_SPRINGS if family == "mechanical" else DRIFT_OIL
    return DRIFT_OTHER


def _band_action(text: str) -> str:
    side = next((s for s in ("left", "right") if f": {s} " in text or text.startswith(f"{s} ")), "")
    if " cleared" in text:
        return "nothing to do: better than the baseline (note what was repaired)"
    if "imbalance" in text:
        return (f"check the {side} servo valve (spool, gain) and its entrance flow" if side
                else "check both servo valves (spool, gain) and their entrance flows")
    if "beating" in text or "resonance" in text:
        return "a lightly damped mode rings near the excitation: keep out of this band"
    if "distortion" in text:
        return "friction at velocity reversal: check guides, seals and lubrication"
    if "window" in text:
        return "plan the casting frequencies inside the new window"
    return "compare with the rig's maintenance log"


def _geometry_diff(a: Mapping[str, Any], b: Mapping[str, Any]) -> str:
    a, b = _current_names(a), _current_names(b)
    for k in sorted(set(a) & set(b)):
        x, y = finite_or_none(a[k]), finite_or_none(b[k])
        if x is not None and y is not None and abs(x - y) > 1e-6 * max(abs(x), abs(y)):
            return f"{k} is {x:.6g} in the baseline and {y:.6g} now"
    return ""


def _current_names(geometry: Mapping[str, Any]) -> dict[str, Any]:
    """A report's ``source.rig.geometry`` with older names (rigid.parameters.OLDER_NAMES) read as
    the current ones; a report holding both names keeps the current one's value."""
    return {**{current_name(k): v for k, v in geometry.items()}, **{k: v for k, v in geometry.items()
                                                                     if k == current_name(k)}}


def _dof_of(rep: Mapping[str, Any]) -> int:
    rig = (rep.get("source") or {}).get("rig") or {}
    if rig.get("dof") in (1, 2):
        return int(rig["dof"])
    return 2 if any(c in ("z_left", "z_right") for c in (rep.get("source") or {}).get("channels") or []) else 1


def same_rig(report: Mapping[str, Any], baseline: Mapping[str, Any]) -> str:
    """Why ``baseline`` is not a report of the same rig as ``report`` ("" when it is).

    The same rig has the same name, the same degrees of freedom and the same geometry (piston
    areas, lever arms) wherever both reports give them.
    """
    now, then = (report.get("source") or {}).get("rig") or {}, (baseline.get("source") or {}).get("rig") or {}
    d0, d1 = _dof_of(baseline), _dof_of(report)
    if d0 != d1:
        return f"the baseline is a {d0}-DoF rig and this log a {d1}-DoF rig"
    if then.get("name") and now.get("name") and then["name"] != now["name"]:
        return f"the baseline is rig {then['name']!r} and this log rig {now['name']!r}"
    diff = _geometry_diff(then.get("geometry") or {}, now.get("geometry") or {})
    return f"another geometry: {diff}" if diff else ""


def refused_health(baseline: Mapping[str, Any], baseline_path: str, reason: str) -> dict[str, Any]:
    """The ``health`` object of a comparison that was not made, with why."""
    return {"baseline": str(baseline_path), "refused": reason, "changes": {}, "flags": [], "drifts": [],
            "not_compared": {}}


def _rank(c: Mapping[str, Any]) -> float:
    """How far a change is beyond its relevance threshold (ranks the drifts)."""
    r = c.get("ratio")
    return abs(r - 1.0) / c["threshold"] if r is not None and c.get("threshold") else float("inf")


def compare_health(report: Mapping[str, Any], baseline: Mapping[str, Any], *, baseline_path: str) -> dict[str, Any]:
    """The ``health`` object of ``report`` against an earlier ``baseline`` report.

    Parameters
    ----------
    report : mapping
        The current report (as from :func:`build_report`; ``health`` itself is ignored).
    baseline : mapping
        The earlier report (e.g. from :func:`load_report`).
    baseline_path : str
        Where the baseline came from; the ``health.baseline`` field and named in errors.

    Returns
    -------
    dict
        ``{"baseline": path, "changes": {name: change}, "flags": [str, ...], "not_compared": {name: why}}``;
        a change is ``{"from", "to", "ratio", "unit", "std_from", "std_to", "z", "significant",
        "threshold", "basis"}``.  Modes are matched and named by family and degree of freedom:
        ``mechanical_heave_hz``, ``mechanical_pitch_hz``, ``integrated_heave_hz``, ...  ``drifts``
        lists the significant changes (ranked by how far they pass their threshold), then the band
        and window changes, each ``{"name", "kind", "words", "action"}``; ``flags`` are their words.
        A baseline of another rig (name, degrees of freedom, geometry) is refused: ``refused``
        says why and nothing is compared.

    Raises
    ------
    ReportError
        When ``baseline`` is not a ``rigid.report/1`` document (the message names ``baseline_path``).

    Notes
    -----
    ``z = (to - from) / sqrt(std_from² + std_to²)``.  A change is significant when ``|z| > 3``
    and ``|ratio - 1|`` exceeds the quantity's relevance threshold (leakage 25 %, friction 20 %,
    damping 25 %, modes 2 %, mass/inertia/stiffness 5 %, bulk modulus 10 %, others 10 %).
    Without standard errors in both reports, size alone decides (``basis`` says so).
    """
    _check_is_report(baseline, baseline_path)
    why = same_rig(report, baseline)
    if why:
        return refused_health(baseline, baseline_path, f"not the same rig: {why}; pass a baseline of this rig")
    if baseline.get("status") == "data_problem":
        return refused_health(baseline, baseline_path, "the baseline has a data problem and holds no result; "
                              "pass a baseline analysed without one")
    q_now, q_then = _quantities(report), _quantities(baseline)
    changes: dict[str, dict[str, Any]] = {}
    not_compared: dict[str, str] = {}
    flags: list[str] = []
    for name in [*q_now, *(n for n in q_then if n not in q_now)]:
        a, sa, _ = q_then.get(name, (None, None, ""))
        b, sb, unit = q_now.get(name, (None, None, ""))
        if name not in q_then or name not in q_now:
            not_compared[name] = "only in the baseline" if name in q_then else "not in the baseline"
        elif a is None or b is None:
            not_compared[name] = ("not determined in the baseline" if a is None else "") + \
                                 (" and " if a is None and b is None else "") + \
                                 ("not determined now" if b is None else "")
        else:
            c = _change(name, a, sa, b, sb, unit)
            changes[name] = c
    drifts = [{"name": n, "kind": "parameter" if not n.endswith("_hz") else "mode", "words": _words(n, c),
               "action": drift_action(n)}
              for n, c in sorted(changes.items(), key=lambda kv: -_rank(kv[1])) if c["significant"]]
    flags += [d["words"] for d in drifts]
    for f in _band_flags(report, baseline):
        flags.append(f)
        drifts.append({"name": f.split(" ", 1)[0], "kind": "band", "words": f, "action": _band_action(f)})
    w0, w1 = baseline.get("operating_window_hz"), report.get("operating_window_hz")
    if (w0 is None) != (w1 is None) or (w0 is not None and w1 is not None and max(abs(w0[0] - w1[0]), abs(w0[1] - w1[1])) > 0.1):
        fmt = lambda w: "none" if w is None else f"{w[0]:.2f}-{w[1]:.2f} Hz"  # noqa: E731 - one expression, local to this text
        flags.append(f"operating window moved from {fmt(w0)} to {fmt(w1)}")
        drifts.append({"name": "operating_window", "kind": "window", "words": flags[-1],
                       "action": _band_action("window")})
    out = {"baseline": str(baseline_path), "changes": changes, "flags": flags, "drifts": drifts,
           "not_compared": not_compared}
    if not (baseline.get("source") or {}).get("rig"):
        out["rig_check"] = "the baseline names no rig: the same rig is assumed (degrees of freedom checked)"
    return out

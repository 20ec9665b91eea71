"""The report in plain words: status, what to look at, operating window (HTML and terminal)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from rigid.report._names import label_of

__all__ = ["verdict", "status_of", "FIT_POOR"]

#: NRMSE above which a channel is "not well explained by the model"
FIT_POOR = 0.10
_RANK = {"info": 0, "warning": 1, "danger": 2}


def status_of(report: Mapping[str, Any]) -> str:
    """``"danger"``, ``"warning"`` or ``"healthy"``: the worst band severity (and health drift)."""
    worst = max((_RANK.get(b.get("severity"), 0) for b in report.get("bands") or []), default=0)
    h = report.get("health") or {}
    if worst < 1 and any(c.get("significant") for c in (h.get("changes") or {}).values()):
        worst = 1
    return ("healthy", "warning", "danger")[worst]


def _where(b: Mapping[str, Any], report: Mapping[str, Any]) -> str:
    s = report.get("band_summary") or {}
    if s.get("f_lo_hz") is not None and abs(b["f_lo_hz"] - s["f_lo_hz"]) < 1e-6 and abs(b["f_hi_hz"] - s["f_hi_hz"]) < 1e-6:
        return "across the sweep"
    return f"between {b['f_lo_hz']:.1f} and {b['f_hi_hz']:.1f} Hz"


def _advice(b: Mapping[str, Any], report: Mapping[str, Any]) -> str:
    v = (b.get("metric") or {}).get("value")
    name = (b.get("metric") or {}).get("name")
    side, where = b.get("side"), _where(b, report)
    who = "both cylinders" if side == "both" else f"the {side} cylinder"
    sev = b.get("severity", "warning").upper()
    vs = "?" if v is None else None
    if name == "stroke_gap_pct":
        return (f"{sev}: {side} cylinder strokes {vs or f'{v:.1f}'} % short {where}: check the {side} servo valve "
                f"(spool, gain) and its entrance flow; a tilting mold wears the guides.")
    if name == "phase_gap_deg":
        return (f"{sev}: {side} cylinder lags the other by {vs or f'{v:.1f}'}° {where}: check the {side} servo "
                "valve response and look for air in its oil column.")
    if b.get("kind") == "beating":
        return (f"{sev}: the stroke beats ({vs or f'{v:.0f}'} % envelope modulation) {where}: a lightly damped "
                "mode rings close to the excitation; do not operate in this band.")
    if b.get("kind") == "distortion":
        return (f"{sev}: the stroke of {who} is distorted (THD {vs or f'{v:.1f}'} %) {where}: friction at "
                "velocity reversal; check guides, seals and lubrication.")
    if b.get("kind") == "resonance":
        return (f"{sev}: {who} overshoot the command ({vs or f'{v:.2f}'}×) {where}: a natural frequency is "
                "close; do not operate in this band.")
    return f"{sev}: {b.get('kind')} {where}: {b.get('note', '')}"


def verdict(report: Mapping[str, Any]) -> dict[str, Any]:
    """``{"status", "headline", "points": [str], "window": str, "window_reason": str}``."""
    status = status_of(report)
    bands = sorted((b for b in report.get("bands") or [] if b.get("severity") in ("warning", "danger")),
                   key=lambda b: (-_RANK[b["severity"]], b["f_lo_hz"]))
    points = [_advice(b, report) for b in bands]
    h = report.get("health")
    if h:
        points += [f"SINCE THE BASELINE: {f}." for f in h.get("flags") or []]
    poor = [(ch, e["nrmse"]) for ch, e in (report.get("fit") or {}).items()
            if e.get("nrmse") is not None and e["nrmse"] > FIT_POOR]
    if poor:
        points.append("The model does not explain " + ", ".join(f"{ch} (NRMSE {v:.2f})" for ch, v in poor)
                      + " well: read the parameters with care.")
    undetermined = [(n, p.get("reason", "")) for n, p in (report.get("parameters") or {}).items()
                    if p.get("value") is None]
    undetermined += [(f"{fam} mode {i}", m.get("reason", "")) for fam in ("mechanical", "integrated")
                     for i, m in enumerate((report.get("modes") or {}).get(fam) or [], 1) if m.get("freq_hz") is None]
    if undetermined:
        # one sentence per reason: "pitch inertia, pitch stiffness and 2nd mechanical mode (why)"
        by_reason: dict[str, list[str]] = {}
        for n, r in undetermined:
            by_reason.setdefault(r, []).append(label_of(n) if "_" in n else n)
        parts = []
        for r, names in by_reason.items():
            listed = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
            parts.append(f"{listed} ({r})" if r else listed)
        points.append("Not determined from this log: " + "; ".join(parts) + ".")
    s = report.get("band_summary") or {}
    swept = (f" in the swept range {s['f_lo_hz']:.1f}–{s['f_hi_hz']:.1f} Hz"
             if s.get("f_lo_hz") is not None else "")
    if status == "healthy":
        headline = f"Healthy: no warning or danger{swept}" + (", and no significant drift since the baseline."
                                                             if h else ".")
    elif status == "warning":
        headline = f"Look at: {len(bands)} warning(s){swept}" if bands else "Look at: significant drift since the baseline"
    else:
        headline = f"Action needed: {sum(b['severity'] == 'danger' for b in bands)} danger flag(s){swept}"
    w = report.get("operating_window_hz")
    window = (f"Recommended operating window: {w[0]:.1f}–{w[1]:.1f} Hz" if w
              else "No recommended operating window")
    return {"status": status, "headline": headline, "points": points, "window": window,
            "window_reason": str(report.get("operating_window_reason", ""))}

"""The report in plain words: status, what to look at, operating window (HTML and terminal)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from rigid.diagnose.window import window_text
from rigid.report._names import label_of

__all__ = ["verdict", "verdict_items", "status_of", "flag_counts", "inconclusive", "fits_by_log", "FIT_POOR"]

#: NRMSE above which a channel is "not well explained by the model"
FIT_POOR = 0.10
_RANK = {"info": 0, "warning": 1, "danger": 2}


def status_of(report: Mapping[str, Any]) -> str:
    """``"data_problem"``, ``"danger"``, ``"warning"`` or ``"healthy"``: a data problem first, else
    the worst band severity (and health drift).  An analysis that is not conclusive
    (:func:`inconclusive`) is at least ``"warning"``: never healthy."""
    if report.get("status") == "data_problem":
        return "data_problem"
    worst = max((_RANK.get(b.get("severity"), 0) for b in report.get("bands") or []), default=0)
    h = report.get("health") or {}
    if worst < 1 and any(c.get("significant") for c in (h.get("changes") or {}).values()):
        worst = 1
    if worst < 1 and inconclusive(report):
        worst = 1
    return ("healthy", "warning", "danger")[worst]


#: the inertias a report may hold: a negative value is not physical
_INERTIAS = ("mass_kg", "inertia_kgm2")


def inconclusive(report: Mapping[str, Any]) -> str | None:
    """Why the analysis cannot call the rig healthy, or None: it determined no natural frequency
    at all, or an inertia (mass, pitch inertia) came out negative.  Flags only say what the
    bands show; with no mode, or with a model whose inertia is not physical, nothing says the
    machine is sound."""
    params = report.get("parameters") or {}
    negative = [(n, params[n]) for n in _INERTIAS if (params.get(n) or {}).get("value") is not None
                and params[n]["value"] < 0]
    if negative:
        n, p = negative[0]
        std = p.get("std")
        return (f"the identified {label_of(n)} is negative ({p['value']:.3g}"
                + (f" ± {std:.2g}" if std is not None else "") + f" {p.get('unit', '')}): the model does not "
                "describe this log and its numbers cannot be trusted")
    modes = report.get("modes") or {}
    every = [m for fam in ("mechanical", "integrated") for m in modes.get(fam) or []]
    if every and all(m.get("freq_hz") is None for m in every):
        return ("no natural frequency was determined from this log (see what was not determined, below): the "
                "flags cover only what the bands show, not the machine")
    return None


def _where(b: Mapping[str, Any], report: Mapping[str, Any]) -> str:
    s = report.get("band_summary") or {}
    if s.get("f_lo_hz") is not None and abs(b["f_lo_hz"] - s["f_lo_hz"]) < 1e-6 and abs(b["f_hi_hz"] - s["f_hi_hz"]) < 1e-6:
        return "across the sweep"
    return f"between {b['f_lo_hz']:.1f} and {b['f_hi_hz']:.1f} Hz"


def _advice(b: Mapping[str, Any], report: Mapping[str, Any]) -> tuple[str, str]:
    """``(what the band says, what to do)`` for a warning/danger band."""
    v = (b.get("metric") or {}).get("value")
    name = (b.get("metric") or {}).get("name")
    side, where = b.get("side"), _where(b, report)
    who = "both cylinders" if side == "both" else f"the {side} cylinder"
    vs = "?" if v is None else None
    if name == "stroke_gap_pct":
        return (f"{side} cylinder strokes {vs or f'{v:.1f}'} % short {where}",
                f"check the {side} servo valve (spool, gain) and its entrance flow; a tilting mold wears the guides")
    if name == "phase_gap_deg":
        return (f"{side} cylinder lags the other by {vs or f'{v:.1f}'}° {where}",
                f"check the {side} servo valve response and look for air in its oil column")
    if b.get("kind") == "beating":
        return (f"the stroke beats ({vs or f'{v:.0f}'} % envelope modulation) {where}",
                "a lightly damped mode rings close to the excitation; do not operate in this band")
    if b.get("kind") == "distortion":
        return (f"the stroke of {who} is distorted (THD {vs or f'{v:.1f}'} %) {where}",
                "friction at velocity reversal; check guides, seals and lubrication")
    if b.get("kind") == "resonance":
        return (f"{who} overshoot the command ({vs or f'{v:.2f}'}×) {where}",
                "a natural frequency is close; do not operate in this band")
    return f"{b.get('kind')} {where}", str(b.get("note", ""))


def _flag_groups(report: Mapping[str, Any], severities: tuple[str, ...]
                 ) -> dict[tuple[str, ...], list[Mapping[str, Any]]]:
    """Bands of ``severities`` grouped into flags: one flag per (severity, kind, metric, side,
    range), whichever logs of a joint run raised it."""
    groups: dict[tuple[str, ...], list[Mapping[str, Any]]] = {}
    for b in report.get("bands") or []:
        if b.get("severity") in severities:
            k = (str(b["severity"]), str(b.get("kind")), str((b.get("metric") or {}).get("name")), str(b.get("side")),
                 _where(b, report))
            groups.setdefault(k, []).append(b)
    return groups


def flag_counts(report: Mapping[str, Any]) -> dict[str, int]:
    """Flags by severity (``danger``, ``warning``, ``info``): bands merged as the verdict lines
    are, so a band that several logs raised is one flag (the headline and the terminal's
    ``flags:`` line both print these counts)."""
    counts = dict.fromkeys(("danger", "warning", "info"), 0)
    for sev, *_ in _flag_groups(report, tuple(counts)):
        counts[sev] += 1
    return counts


def _merged_bands(report: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Warning/danger bands, one item per (severity, kind, metric, side, range), with the logs that raised it."""
    groups = _flag_groups(report, ("warning", "danger"))
    items: list[dict[str, Any]] = []
    for (sev, *_), bs in groups.items():
        worst = max(bs, key=lambda b: abs((b.get("metric") or {}).get("value") or 0.0))
        text, action = _advice(worst, report)
        logs = list(dict.fromkeys(str(b["log"]) for b in bs if b.get("log")))
        items.append({"severity": sev, "text": text, "action": action, "logs": logs,
                      "order": (-_RANK[sev], min(b["f_lo_hz"] for b in bs))})
    items.sort(key=lambda it: it.pop("order"))
    return items


def fits_by_log(report: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    """``{log name: {channel: {"nrmse", ...}}}``: every log of a joint run (``fit_by_log``), else
    the one log's ``fit`` under its name."""
    by_log = report.get("fit_by_log") or {}
    if len(by_log) > 1:
        return {str(k): v or {} for k, v in by_log.items()}
    fit = report.get("fit") or {}
    return {str((report.get("source") or {}).get("path", "")): fit} if fit else {}


def _undetermined(report: Mapping[str, Any]) -> str | None:
    undetermined = [(n, p.get("reason", "")) for n, p in (report.get("parameters") or {}).items()
                    if p.get("value") is None]
    undetermined += [(f"{fam} {m.get('dof', '')} mode", m.get("reason", "")) for fam in ("mechanical", "integrated")
                     for m in (report.get("modes") or {}).get(fam) or [] if m.get("freq_hz") is None]
    if not undetermined:
        return None
    # one sentence per reason: "pitch inertia, pitch stiffness and mechanical pitch mode (why)"
    by_reason: dict[str, list[str]] = {}
    for n, r in undetermined:
        by_reason.setdefault(r, []).append(label_of(n) if "_" in n else n)
    parts = []
    for r, names in by_reason.items():
        listed = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
        parts.append(f"{listed} ({r})" if r else listed)
    return "Not determined from this log: " + "; ".join(parts) + "."


def _problem_items(problems: list, line: Any) -> list[dict[str, Any]]:
    """One item per data problem; the same problem on several channels of a log is one item."""
    groups: dict[tuple[str, str, str], list[Mapping[str, Any]]] = {}
    for p in problems:
        ch = p.get("channel") or ""
        key = (str(p.get("log")), str(p.get("kind")), str(p.get("fix", "")).replace(ch, "{ch}") if ch else str(p))
        groups.setdefault(key, []).append(p)
    items = []
    for ps in groups.values():
        text = line({**ps[0], "fix": ""})
        if len(ps) > 1:
            chans = ", ".join(str(p["channel"]) for p in ps)
            text = text.replace(f"channel {ps[0]['channel']}:", f"channels {chans}:", 1)
        items.append({"severity": "data_problem", "text": text, "action": ps[0].get("fix", ""), "logs": []})
    return items


def verdict_items(report: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Everything the verdict says, ranked: data problems, danger and warning flags (merged over
    logs), drifts since the baseline, a refused baseline, poorly fitted channels, what was not
    determined.  Each item is ``{"severity", "text", "action", "logs"}``; ``severity`` is one of
    ``"data_problem"``, ``"danger"``, ``"warning"``, ``"inconclusive"`` (:func:`inconclusive`),
    ``"drift"``, ``"baseline"``, ``"note"``."""
    from rigid.report.problems import problem_line

    if report.get("status") == "data_problem":
        return _problem_items(report.get("data_problems") or [], problem_line)
    items = _merged_bands(report)
    why = inconclusive(report)
    if why:
        items.append({"severity": "inconclusive", "text": "Not conclusive: " + why,
                      "action": "do not read this as healthy; analyse a log that determines the modes", "logs": []})
    h = report.get("health") or {}
    if h.get("refused"):
        items.append({"severity": "baseline", "text": f"Not compared with the baseline {h['baseline']}: {h['refused']}",
                      "action": "", "logs": []})
    drifts = h.get("drifts")
    if drifts is None:  # a health object without drifts (older report): its flags, without actions
        drifts = [{"words": f, "action": ""} for f in h.get("flags") or []]
    items += [{"severity": "drift", "text": d["words"], "action": d.get("action", ""),
               "logs": []} for d in drifts]
    by_log = fits_by_log(report)
    poor = {lg: [(ch, e["nrmse"]) for ch, e in fit.items() if e.get("nrmse") is not None and e["nrmse"] > FIT_POOR]
            for lg, fit in by_log.items()}
    poor = {lg: chans for lg, chans in poor.items() if chans}
    if poor:
        named = len(by_log) > 1  # a joint run: say which log each channel belongs to
        items.append({"severity": "note", "text": "The model does not explain " + "; ".join(
            (f"{lg}: " if named else "") + ", ".join(f"{ch} (NRMSE {v:.2f})" for ch, v in chans)
            for lg, chans in poor.items()) + " well", "action": "read the parameters with care", "logs": []})
    und = _undetermined(report)
    if und:
        items.append({"severity": "note", "text": und, "action": "", "logs": []})
    return items


def _point(it: Mapping[str, Any]) -> str:
    tag = {"danger": "DANGER: ", "warning": "WARNING: ", "drift": "SINCE THE BASELINE: ",
           "data_problem": "DATA PROBLEM: ",
           "baseline": "BASELINE: "}.get(it["severity"], "")
    text = it["text"]
    logs = f" [{', '.join(it['logs'])}]" if it.get("logs") and it["severity"] in ("danger", "warning") else ""
    act = f": {it['action']}" if it.get("action") else ""
    return f"{tag}{text}{logs}{act}".rstrip(".") + "."


def verdict(report: Mapping[str, Any]) -> dict[str, Any]:
    """``{"status", "headline", "points": [str], "items": [item], "window", "window_reason",
    "flag_counts"}`` (items: :func:`verdict_items`; points: the same in one sentence each;
    flag_counts: :func:`flag_counts`, which the headline counts)."""
    status = status_of(report)
    items = verdict_items(report)
    caveat = str(report.get("operating_window_caveat") or "")
    points = [_point(it) for it in items]
    s = report.get("band_summary") or {}
    swept = (f" in the swept range {s['f_lo_hz']:.1f}–{s['f_hi_hz']:.1f} Hz"
             if s.get("f_lo_hz") is not None else "")
    h = report.get("health") or {}
    n_drift = sum(it["severity"] == "drift" for it in items)
    counts = flag_counts(report)
    n_warn, n_danger = counts["warning"], counts["danger"]
    drift = f"{n_drift} drift(s) since the baseline" if n_drift else ""
    if status == "data_problem":
        headline = f"Data problem: {items[0]['text']}" if items else "Data problem"
    elif status == "healthy":
        headline = f"Healthy: no warning or danger{swept}" + (
            "; the baseline was not compared." if h.get("refused") else
            ", and no significant drift since the baseline." if h else ".")
        if caveat:  # healthy within what was measured: not on what the log could not show
            headline = headline.rstrip(".") + f"; the operating window is incomplete ({caveat})."
    elif status == "warning":
        parts = [x for x in (f"{n_warn} warning(s){swept}" if n_warn else "", drift,
                             "the analysis is not conclusive" if inconclusive(report) else "") if x]
        headline = "Look at: " + " and ".join(parts)
    else:
        headline = f"Action needed: {n_danger} danger flag(s){swept}" + (f", {n_warn} warning(s)" if n_warn else "") \
            + (f" and {drift}" if drift else "")
    w = report.get("operating_window_hz")
    window = (f"Recommended operating window: {window_text(w)}" if w
              else "No recommended operating window") + (f" ({caveat})" if caveat else "")
    return {"status": status, "headline": headline, "points": points, "items": items, "window": window,
            "window_reason": str(report.get("operating_window_reason", "")), "flag_counts": counts}

"""Self-contained HTML pages of the history: one rig's trends, and the fleet on one page.

Inline SVG plots, inline CSS, no script and no external load (a Content-Security-Policy that
forbids them); every string from a log, a rig file or the database is escaped.
"""

from __future__ import annotations

import datetime as _dt
import html as _html
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rigid.history.trend import STATUS_RANK, RigTrend, SeriesTrend

__all__ = ["render_trend_html", "render_fleet_html", "svg_plot"]

_CSP = "default-src 'none'; style-src 'unsafe-inline'; img-src data:"
_COLORS = {"healthy": "#2e7d32", "not assessed": "#546e7a", "look at": "#ef6c00", "act": "#c62828"}
_CSS = """body{font-family:system-ui,sans-serif;margin:1.2em;color:#222;max-width:1400px}
h1{font-size:1.4em}h2{font-size:1.15em;margin-top:1.4em}
.badge{display:inline-block;padding:.1em .6em;border-radius:.8em;color:#fff;font-weight:600}
table{border-collapse:collapse}td,th{padding:.3em .6em;border-bottom:1px solid #ddd;vertical-align:top;text-align:left}
.plots{display:flex;flex-wrap:wrap;gap:.6em}.plot{border:1px solid #eee;padding:.2em}
.muted{color:#777}.msg{margin:.2em 0}svg text{font-size:10px;fill:#444}"""


def _e(x: Any) -> str:
    return _html.escape(str(x), quote=True)


def _epoch(iso: str) -> float:
    return _dt.datetime.fromisoformat(iso).timestamp()


def _fmt(v: float, span: float = 0.0) -> str:
    """``v`` with enough digits to tell the two ends of an axis of ``span`` apart."""
    if v is None or not math.isfinite(v):
        return "?"
    digits = 3
    if span > 0 and v != 0:
        digits = max(3, min(8, int(math.floor(math.log10(abs(v) / span))) + 3))
    if v != 0 and 1e-3 <= abs(v) < 1e6:
        return f"{v:.{max(0, digits - 1 - int(math.floor(math.log10(abs(v)))))}f}"
    return f"{v:.{digits}g}"


def svg_plot(s: SeriesTrend, *, width: int = 320, height: int = 150) -> str:
    """One series against time: values with +-1 std error bars, baseline level and control
    limits, the limit, the step date, and the forecast crossing."""
    if not s.values:
        return f'<svg width="{width}" height="{height}" role="img"><title>{_e(s.label)}</title>' \
               f'<text x="8" y="20">{_e(s.label)}: no values</text></svg>'
    ts = [_epoch(t) for t in s.times]
    lo = [v - sd for v, sd in zip(s.values, s.stds)]
    hi = [v + sd for v, sd in zip(s.values, s.stds)]
    ys = lo + hi
    b = s.baseline or {}
    for k in ("ucl", "lcl"):
        if b.get(k) is not None:
            ys.append(b[k])
    if s.limit and s.limit.get("value") is not None:
        ys.append(s.limit["value"])
    t_end = max(ts)
    if s.forecast and s.forecast.get("date") and not s.forecast.get("crossed"):
        t_end = max(t_end, _epoch(s.forecast["date"] + "T00:00:00+00:00"))
    t0, t1 = min(ts), t_end if t_end > min(ts) else min(ts) + 1
    y0, y1 = min(ys), max(ys)
    if y1 <= y0:
        y0, y1 = y0 - 1, y1 + 1
    pad = 0.06 * (y1 - y0)
    y0, y1 = y0 - pad, y1 + pad
    L, R, T, B = 46, 6, 16, 18

    def X(t: float) -> float:  # noqa: N802 - plot coordinates, as in the formulas
        return L + (width - L - R) * (t - t0) / (t1 - t0)

    def Y(v: float) -> float:  # noqa: N802 - plot coordinates, as in the formulas
        return T + (height - T - B) * (1 - (v - y0) / (y1 - y0))

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" '
           f'role="img"><title>{_e(s.label)} [{_e(s.unit)}]</title>',
           f'<text x="{L}" y="11">{_e(s.label)} [{_e(s.unit)}]</text>',
           f'<text x="2" y="{T + 8}">{_e(_fmt(y1, y1 - y0))}</text>'
           f'<text x="2" y="{height - B}">{_e(_fmt(y0, y1 - y0))}</text>',
           f'<text x="{L}" y="{height - 4}">{_e(s.times[0][:10])}</text>',
           f'<text x="{width - R}" y="{height - 4}" text-anchor="end">{_e(_dt.datetime.fromtimestamp(t1, _dt.timezone.utc).date())}</text>']
    if b.get("level") is not None:
        out.append(f'<line x1="{L}" x2="{width - R}" y1="{Y(b["level"]):.1f}" y2="{Y(b["level"]):.1f}" stroke="#999"/>')
        for k in ("ucl", "lcl"):
            out.append(f'<line x1="{L}" x2="{width - R}" y1="{Y(b[k]):.1f}" y2="{Y(b[k]):.1f}" stroke="#bbb" '
                       'stroke-dasharray="3,3"/>')
    if s.limit and s.limit.get("value") is not None:
        y = Y(s.limit["value"])
        out.append(f'<line x1="{L}" x2="{width - R}" y1="{y:.1f}" y2="{y:.1f}" stroke="#c62828"/>')
    if s.change:
        x = X(_epoch(s.change["date"] + "T00:00:00+00:00"))
        out.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{T}" y2="{height - B}" stroke="#ef6c00"/>')
    if s.forecast and s.forecast.get("lo") and s.forecast.get("hi"):
        xa = X(_epoch(s.forecast["lo"] + "T00:00:00+00:00"))
        xb = X(_epoch(s.forecast["hi"] + "T00:00:00+00:00"))
        out.append(f'<rect x="{min(xa, xb):.1f}" y="{T}" width="{abs(xb - xa):.1f}" height="{height - T - B}" '
                   'fill="#c62828" fill-opacity="0.12"/>')
    for t, v, a, c in zip(ts, s.values, lo, hi):
        x = X(t)
        out.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{Y(a):.1f}" y2="{Y(c):.1f}" stroke="#1565c0"/>'
                   f'<circle cx="{x:.1f}" cy="{Y(v):.1f}" r="2" fill="#1565c0"/>')
    out.append("</svg>")
    return "".join(out)


def _page(title: str, body: str) -> str:
    return ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta http-equiv=\"Content-Security-Policy\" content=\"{_CSP}\">"
            f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>{body}</body></html>\n")


def _badge(status: str) -> str:
    return f'<span class="badge" style="background:{_COLORS.get(status, "#555")}">{_e(status)}</span>'


def _write(path: str | os.PathLike, text: str) -> None:
    from rigid._atomic import write_text_atomic

    write_text_atomic(Path(path), text)


def render_trend_html(t: RigTrend, path: str | os.PathLike) -> None:
    """Write one rig's trend page: the flagged series first, then every other series."""
    flagged = t.flagged()
    rest = [s for s in t.series if s not in flagged]
    body = [f"<h1>{_e(t.rig)} {_badge(t.status)}</h1>",
            f'<p class="muted">{t.n_logs} logs, {_e(t.first[:10])} .. {_e(t.last[:10])}; error bars are +-1 '
            "standard error; grey: baseline level and control limits; red: limit and forecast interval; "
            "orange: the date of a step.</p>"]
    body += [f'<p class="msg">{_badge(s.status)} {_e(s.message)}</p>' for s in flagged]
    if t.reason:
        body.append(f'<p class="msg">{_badge("not assessed")} {_e(t.reason)}</p>')
    body.append('<div class="plots">' + "".join(f'<div class="plot">{svg_plot(s)}</div>' for s in flagged + rest)
                + "</div>")
    if t.failed:
        body.append("<h2>Logs that could not be analysed</h2><ul>"
                    + "".join(f"<li>{_e(p)}: {_e(e)}</li>" for p, e in t.failed) + "</ul>")
    _write(path, _page(f"rigid trend: {t.rig}", "".join(body)))


def _link(target: str, page: Path) -> str:
    if not target:
        return ""
    try:
        rel = os.path.relpath(target, page.parent.resolve())
    except ValueError:
        rel = target
    return f'<a href="{_e(Path(rel).as_posix())}">{_e(Path(target).name)}</a>'


def render_fleet_html(trends: Sequence[RigTrend], path: str | os.PathLike, *,
                      latest: Mapping[str, Any] | None = None, db: str = "", plots_per_rig: int = 3) -> None:
    """Write the fleet page: every rig with its status, what changed and since when, small
    trend plots (the flagged series, else the first few) and links to its latest reports."""
    page = Path(path).resolve()
    order = sorted(trends, key=lambda t: (-STATUS_RANK[t.status], t.rig))
    rows = []
    for t in order:
        flagged = t.flagged()
        what = "".join(f'<p class="msg">{_e(s.message)}</p>' for s in flagged) or '<p class="muted">nothing changed</p>'
        if t.problem:  # the rig could not be assessed: the rig file entry and what to do
            what = f'<p class="msg">look at: {_e(t.problem)}</p>'
        elif t.reason and not flagged:
            what = f'<p class="msg">not assessed: {_e(t.reason)}</p>'
        show = (flagged or [s for s in t.series if s.values])[:plots_per_rig]
        plots = '<div class="plots">' + "".join(svg_plot(s, width=260, height=120) for s in show) + "</div>"
        links = ""
        df = (latest or {}).get(t.rig)
        if df is not None and len(df):
            last = df.iloc[-1]
            links = " ".join(x for x in (_link(str(last.get("report_html") or ""), page),
                                         _link(str(last.get("report_json") or ""), page)) if x)
            links = links or f'<span class="muted">{_e(os.path.basename(str(last["path"])))} (no report written)</span>'
        failed = f'<p class="muted">{t.n_failed} log(s) could not be analysed</p>' if t.n_failed else ""
        rows.append(f"<tr><td><b>{_e(t.rig)}</b><br>{_badge(t.status)}<br><span class=\"muted\">{t.n_logs} logs<br>"
                    f"{_e(t.first[:10])} .. {_e(t.last[:10])}</span></td><td>{what}{failed}</td><td>{plots}</td>"
                    f"<td>{links}</td></tr>")
    counts = {s: sum(t.status == s for t in trends) for s in ("act", "look at", "not assessed", "healthy")}
    body = (f"<h1>Fleet health</h1><p>{len(trends)} rigs: " + ", ".join(f"{_badge(k)} {v}" for k, v in counts.items())
            + (f' <span class="muted">({_e(db)})</span>' if db else "") + "</p>"
            "<table><tr><th>rig</th><th>what changed, since when</th><th>trends</th><th>latest report</th></tr>"
            + "".join(rows) + "</table>")
    _write(path, _page("rigid fleet", body))

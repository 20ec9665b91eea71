"""Self-contained HTML pages of the history: one rig's trends, and the fleet on one page.

Inline SVG plots (matplotlib's SVG backend, :mod:`rigid.report._plot`), inline CSS, no script
and no external load (a Content-Security-Policy that forbids them); every string from a log, a
rig file or the database is escaped.
"""

from __future__ import annotations

import datetime as _dt
import html as _html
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
.muted{color:#777}.msg{margin:.2em 0}"""


def _e(x: Any) -> str:
    return _html.escape(str(x), quote=True)


def _day(date: str) -> _dt.datetime:
    return _dt.datetime.fromisoformat(date + "T00:00:00+00:00")


def svg_plot(s: SeriesTrend, *, width: int = 320, height: int = 150, fig_id: str = "trend") -> str:
    """One series against time: values with +-1 std error bars, baseline level and control
    limits, the limit, the step date, and the forecast interval (``fig_id``: unique on its page)."""
    from matplotlib import dates as mdates

    from rigid.report._plot import new_figure, style, svg

    fig, (ax,) = new_figure(1, height / 100, width_in=width / 100,
                            margins={"left": 44.0, "right": 8.0, "top": 18.0, "bottom": 20.0})
    ax.tick_params(labelsize=7, length=2, pad=1.5)
    style(ax, title=f"{s.label} [{s.unit}]", fontsize=7.5)
    if not s.values:
        ax.text(0.5, 0.5, "no values", transform=ax.transAxes, ha="center", va="center", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
        return svg(fig, fig_id, f"{s.label} [{s.unit}]: no values", sized=True)
    ts = [_dt.datetime.fromisoformat(t) for t in s.times]
    b = s.baseline or {}
    if b.get("level") is not None:
        ax.axhline(b["level"], color="#999999", lw=1)
        for k in ("ucl", "lcl"):
            if b.get(k) is not None:
                ax.axhline(b[k], color="#bbbbbb", lw=1, ls=(0, (3, 3)))
    if s.limit and s.limit.get("value") is not None:
        ax.axhline(s.limit["value"], color="#c62828", lw=1)
    # (matplotlib's stubs type the x of these calls as float; datetimes are converted by its
    # registered date units, the same days as mdates.date2num)
    if s.change:
        ax.axvline(_day(s.change["date"]), color="#ef6c00", lw=1)  # type: ignore[arg-type]
    fc = s.forecast or {}
    if fc.get("lo") and fc.get("hi"):
        ax.axvspan(_day(fc["lo"]), _day(fc["hi"]), color="#c62828", alpha=0.12, lw=0)  # type: ignore[arg-type]
    ax.errorbar(ts, s.values, yerr=[float("nan") if v is None else v for v in s.stds],  # type: ignore[arg-type]
                fmt="o", ms=3, color="#1565c0", elinewidth=1, capsize=0)
    if fc.get("date") and not fc.get("crossed"):          # the forecast crossing inside the plot
        lo, hi = ax.get_xlim()
        ax.set_xlim(lo, max(hi, float(mdates.date2num(_day(fc["date"])))))
    loc = mdates.AutoDateLocator(minticks=2, maxticks=4)
    ax.xaxis.set_major_locator(loc)
    ax.xaxis.set_major_formatter(mdates.ConciseDateFormatter(loc))
    return svg(fig, fig_id, f"{s.label} [{s.unit}]", sized=True)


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
    body.append('<div class="plots">' + "".join(f'<div class="plot">{svg_plot(s, fig_id=f"trend-{i + 1}")}</div>'
                                                for i, s in enumerate(flagged + rest))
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
    for j, t in enumerate(order):
        flagged = t.flagged()
        what = "".join(f'<p class="msg">{_e(s.message)}</p>' for s in flagged) or '<p class="muted">nothing changed</p>'
        if t.problem:  # the rig could not be assessed: the rig file entry and what to do
            what = f'<p class="msg">look at: {_e(t.problem)}</p>'
        elif t.reason and not flagged:
            what = f'<p class="msg">not assessed: {_e(t.reason)}</p>'
        show = (flagged or [s for s in t.series if s.values])[:plots_per_rig]
        plots = '<div class="plots">' + "".join(svg_plot(s, width=260, height=120, fig_id=f"rig{j + 1}-{k + 1}")
                                                for k, s in enumerate(show)) + "</div>"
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

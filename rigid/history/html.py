"""Self-contained HTML pages of the history: one rig's trends, and the fleet on one page.

Inline SVG plots (matplotlib's SVG backend, :mod:`rigid.report._plot`), inline CSS, no script
and no external load (a Content-Security-Policy that forbids them); every string from a log, a
rig file or the database is escaped.

Each plot is in the parameter's engineering unit (:mod:`rigid.parameters`: l/min/bar, kN, MPa,
Hz), with matplotlib's tick locators and formatters (no exponent notation) and date ticks on the
time axis; it draws what :mod:`rigid.history.trend` computed and nothing it did not: the values
with their errors, the baseline level and control limits, the limit, the date of a step, the
fitted growth line with its 95 % band (:func:`~rigid.history.trend.growth_curve`) carried on to
the forecast crossing, and the forecast interval.

Beside a rig's trend status stands the verdict of its latest per-log report (the two answer
different questions: has the rig changed over time, and what does its latest sweep show); the
rig's status on the fleet page is the worse of the two.  Links between the fleet page, the
rigs' trend pages and the per-log reports are relative, so a folder holding them can be moved.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import html as _html
import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rigid.history.trend import STATUS_RANK, RigTrend, SeriesTrend, growth_curve

__all__ = ["render_trend_html", "render_fleet_html", "svg_plot", "eng_unit_of", "verdict_status",
           "rig_status", "trend_page_name"]

_CSP = "default-src 'none'; style-src 'unsafe-inline'; img-src data:"
_COLORS = {"healthy": "#2e7d32", "not assessed": "#546e7a", "look at": "#ef6c00", "act": "#c62828"}
_CSS = """body{font-family:system-ui,sans-serif;margin:1.2em auto;color:#222;max-width:1340px;padding:0 1em}
h1{font-size:1.4em}h2{font-size:1.15em;margin-top:1.4em}
.badge{display:inline-block;padding:.1em .6em;border-radius:.8em;color:#fff;font-weight:600;white-space:nowrap}
table{border-collapse:collapse;max-width:100%}td,th{padding:.3em .6em;border-bottom:1px solid #ddd;vertical-align:top;
text-align:left;overflow-wrap:anywhere}
.plots{display:flex;flex-wrap:wrap;gap:.6em}.plot{border:1px solid #eee;padding:.2em}
.muted{color:#777}.msg{margin:.2em 0}.key{font-size:.9em}.status td:first-child{white-space:nowrap}
tr.rig td{border-bottom:0;padding-top:.8em}tr.rig td:first-child{white-space:nowrap}
nav a{margin-right:1em}
@media print{@page{size:A4 landscape;margin:10mm}body{max-width:none;margin:0;padding:0;font-size:9pt}
.badge,.plot{-webkit-print-color-adjust:exact;print-color-adjust:exact}tr,.plot{break-inside:avoid}
svg.figure{max-width:100%;height:auto}}"""

#: the colours of a plot's elements (the page's key names them)
POINTS, LEVEL, CONTROL, LIMIT, STEP, GROWTH = "#1565c0", "#999999", "#bbbbbb", "#c62828", "#ef6c00", "#6a1b9a"

#: the per-log report's verdict (``rigid.report._verdict.status_of``) in the report's words and as a
#: trend status (its weight beside the trend's)
_VERDICT_WORDS = {"healthy": "Healthy", "warning": "Look at", "danger": "Action needed", "data_problem": "Data problem"}
_VERDICT_STATUS = {"healthy": "healthy", "warning": "look at", "danger": "act", "data_problem": "look at"}


def _e(x: Any) -> str:
    return _html.escape(str(x), quote=True)


def _day(date: str) -> _dt.datetime:
    return _dt.datetime.fromisoformat(date + "T00:00:00+00:00")


def eng_unit_of(name: str, unit: str) -> tuple[str, float]:
    """``(unit, factor)`` a series is drawn in: the parameter's engineering unit of the registry
    (:data:`rigid.parameters.PARAMETERS`), Hz for a mode, else its SI unit (factor 1)."""
    from rigid.parameters import spec_of

    spec = spec_of(name)
    if spec is not None:
        return spec.eng_unit, spec.eng_factor
    return unit, 1.0


def _y_formatter(unit_known: bool, unit: str) -> Any:
    from matplotlib import ticker

    if not unit_known:                                   # SI with a prefix: 1.2 µ, 350 k
        return ticker.EngFormatter(unit="", sep="")
    f = ticker.ScalarFormatter(useOffset=False)
    f.set_scientific(False)                             # plain decimals, matched to the tick step
    return f


def _ahead(first: _dt.datetime, last: _dt.datetime) -> _dt.datetime:
    """How far ahead of the last log a plot looks (a forecast beyond it is told in words only):
    twice the logs' span, at least 90 days, within the calendar."""
    try:
        return min(last + max(2 * (last - first), _dt.timedelta(days=90)),
                   _dt.datetime(9999, 1, 1, tzinfo=_dt.timezone.utc))
    except OverflowError:
        return last


def svg_plot(s: SeriesTrend, *, width: int = 320, height: int = 150, fig_id: str = "trend") -> str:
    """One series against time in its engineering unit: values with +-1 std error bars, baseline
    level and control limits, the limit, the step date, the fitted growth line with its 95 % band
    carried on to the forecast crossing, and the forecast interval (``fig_id``: unique on its page)."""
    from matplotlib import dates as mdates
    from matplotlib import ticker

    from rigid.report._plot import new_figure, style, svg

    unit, f = eng_unit_of(s.name, s.unit)
    known = f != 1.0 or unit != s.unit or unit == "Hz"
    fig, (ax,) = new_figure(1, height / 100, width_in=width / 100,
                            margins={"left": 46.0, "right": 10.0, "top": 18.0, "bottom": 30.0})
    ax.tick_params(labelsize=7, length=2, pad=1.5)
    style(ax, title=f"{s.label} [{unit}]", fontsize=7.5)
    if not s.values:
        ax.text(0.5, 0.5, "no values", transform=ax.transAxes, ha="center", va="center", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
        return svg(fig, fig_id, f"{s.label} [{unit}]: no values", sized=True)
    ts = [_dt.datetime.fromisoformat(t) for t in s.times]
    ys = [v * f for v in s.values]
    es = [math.nan if v is None else v * f for v in s.stds]
    shown = [y + sg * e for y, e in zip(ys, es) if math.isfinite(e) for sg in (-1, 1)] + ys
    b = s.baseline or {}
    if b.get("level") is not None:
        ax.axhline(b["level"] * f, color=LEVEL, lw=1)
        shown.append(b["level"] * f)
        for k in ("ucl", "lcl"):
            if b.get(k) is not None:
                ax.axhline(b[k] * f, color=CONTROL, lw=1, ls=(0, (3, 3)))
    fc = s.forecast or {}
    g = s.growth or {}
    lim = (s.limit or {}).get("value")
    # (matplotlib's stubs type the x of these calls as float; datetimes are converted by its
    # registered date units, the same days as mdates.date2num)
    horizon = _ahead(ts[0], ts[-1])
    if s.change:
        ax.axvline(_day(s.change["date"]), color=STEP, lw=1)  # type: ignore[arg-type]
    if fc.get("lo") and fc.get("hi") and _day(fc["lo"][:10]) <= horizon:
        ax.axvspan(_day(fc["lo"]), min(_day(fc["hi"]), horizon), color=LIMIT, alpha=0.12, lw=0)  # type: ignore[arg-type]
    end = s.times[-1]
    if fc.get("date") and not fc.get("crossed"):        # the line carried on to the forecast crossing
        to = _day((fc.get("hi") or fc["date"])[:10])
        end = min(max(to, ts[-1]), horizon).isoformat()
    curve = growth_curve(s, until=end) if g.get("finding") else None
    if curve is not None:
        n_fit = sum(1 for t in curve["times"] if t <= ts[-1])
        mid = [v * f for v in curve["value"]]
        ax.fill_between(curve["times"], [v * f for v in curve["lo"]], [v * f for v in curve["hi"]],  # type: ignore[arg-type]
                        color=GROWTH, alpha=0.13, lw=0)
        ax.plot(curve["times"][:n_fit + 1], mid[:n_fit + 1], color=GROWTH, lw=1.3)
        if n_fit + 1 < len(mid):
            ax.plot(curve["times"][n_fit:], mid[n_fit:], color=GROWTH, lw=1.3, ls=(0, (4, 2)))
        shown += [v for v in mid if math.isfinite(v)]
    if lim is not None:
        ax.axhline(lim * f, color=LIMIT, lw=1.2)
        lo_s, hi_s = min(v for v in shown if math.isfinite(v)), max(v for v in shown if math.isfinite(v))
        if fc or lo_s - (hi_s - lo_s) <= lim * f <= hi_s + (hi_s - lo_s):  # near enough to show
            shown.append(lim * f)
        if fc.get("date") and _day(fc["date"][:10]) <= horizon:
            ax.plot([_day(fc["date"][:10])], [lim * f], marker="v", ms=5, color=LIMIT)  # type: ignore[arg-type]
    ax.errorbar(ts, ys, yerr=es, fmt="o", ms=3, color=POINTS, elinewidth=1, capsize=0)  # type: ignore[arg-type]
    shown = [v for v in shown if math.isfinite(v)] or ys
    lo_y, hi_y = min(shown), max(shown)
    pad = 0.08 * (hi_y - lo_y) if hi_y > lo_y else 0.05 * abs(hi_y) or 1.0
    ax.set_ylim(lo_y - pad, hi_y + pad)
    ax.yaxis.set_major_locator(ticker.MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10]))
    ax.yaxis.set_major_formatter(_y_formatter(known, unit))
    if fc.get("date") and not fc.get("crossed"):          # the forecast crossing inside the plot (within the horizon)
        x0, x1 = ax.get_xlim()
        to = min(_day((fc.get("hi") or fc["date"])[:10]) - _dt.timedelta(days=3), horizon) + _dt.timedelta(days=3)
        ax.set_xlim(x0, max(x1, float(mdates.date2num(to))))
    loc = mdates.AutoDateLocator(minticks=3, maxticks=5 if width < 300 else 6)
    ax.xaxis.set_major_locator(loc)
    ax.xaxis.set_major_formatter(mdates.ConciseDateFormatter(loc, show_offset=True))
    return svg(fig, fig_id, f"{s.label} [{unit}]", sized=True)


_KEY = (f'<p class="muted key">Each plot in the parameter\'s engineering unit. Points: the value of each log with '
        f'its ±1 standard error; <span style="color:{LEVEL}">grey</span>: baseline level, dashed its control limits; '
        f'<span style="color:{LIMIT}">red</span>: the limit, ▼ the forecast crossing, shaded the forecast interval; '
        f'<span style="color:{GROWTH}">purple</span>: the fitted growth line with its 95 % band (dashed: carried on '
        f'to the crossing); <span style="color:{STEP}">orange</span>: the date of a step.</p>')


def _page(title: str, body: str) -> str:
    return ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta http-equiv=\"Content-Security-Policy\" content=\"{_CSP}\">"
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>{body}</body></html>\n")


def _badge(status: str, text: str | None = None) -> str:
    return f'<span class="badge" style="background:{_COLORS.get(status, "#555")}">{_e(text or status)}</span>'


def _write(path: str | os.PathLike, text: str) -> None:
    from rigid._atomic import write_text_atomic

    write_text_atomic(Path(path), text)


def _link(target: str, page: Path, text: str | None = None) -> str:
    """A link from ``page`` to ``target``, relative (it survives moving a folder holding both)."""
    if not target:
        return ""
    try:
        rel = os.path.relpath(Path(target).resolve(), page.parent.resolve())
    except ValueError:                                   # another drive (Windows): absolute
        rel = Path(target).resolve().as_uri()
    href = "/".join(_url_part(p) for p in Path(rel).as_posix().split("/"))
    return f'<a href="{_e(href)}">{_e(text or Path(target).name)}</a>'


def _url_part(part: str) -> str:
    from urllib.parse import quote

    return part if part == ".." else quote(part)


def trend_page_name(rig: str) -> str:
    """The file name of ``rig``'s trend page beside a fleet page: its name made safe for a file
    system, with a hash of the exact name (two names that read alike get two pages)."""
    slug = re.sub(r"[^A-Za-z0-9._-]+", "-", rig).strip("-.")[:40] or "rig"
    return f"{slug}-{hashlib.sha256(rig.encode('utf-8', 'surrogatepass')).hexdigest()[:8]}.html"


def _rows(latest: Any) -> list[Mapping[str, Any]]:
    """The rows of a :meth:`History.logs` frame (or a list of mappings), oldest first."""
    if latest is None:
        return []
    if hasattr(latest, "to_dict"):
        return list(latest.to_dict("records"))
    return list(latest)


def verdict_status(verdict: str) -> str | None:
    """A per-log report's verdict as a trend status (``warning`` -> ``look at``, ``danger`` ->
    ``act``), None for no verdict."""
    return _VERDICT_STATUS.get(str(verdict or ""))


def _latest_ok(rows: Sequence[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    ok = [r for r in rows if r.get("status") == "ok"]
    return ok[-1] if ok else None


def rig_status(t: RigTrend, logs: Any = None) -> str:
    """The status a rig is shown with: the worse of its trend status and its latest report's
    verdict (a rig whose trend is healthy but whose latest sweep says "Look at" is ``look at``)."""
    last = _latest_ok(_rows(logs))
    v = verdict_status(str(last.get("verdict") or "")) if last is not None else None
    return t.status if v is None else max(t.status, v, key=STATUS_RANK.__getitem__)


def _verdict_html(last: Mapping[str, Any] | None, page: Path) -> str:
    """The latest report's verdict as a badge in the report's own words, with its links."""
    if last is None:
        return '<span class="muted">no analysed log</span>'
    v = str(last.get("verdict") or "")
    badge = _badge(_VERDICT_STATUS[v], _VERDICT_WORDS[v]) if v in _VERDICT_WORDS else '<span class="muted">—</span>'
    links = " ".join(x for x in (_link(str(last.get("report_html") or ""), page, "report"),
                                 _link(str(last.get("report_json") or ""), page, "json")) if x)
    name = os.path.basename(str(last.get("path") or ""))
    return f"{badge} {_e(name)} " + (links or '<span class="muted">(no report written)</span>')


def _failed_html(t: RigTrend) -> str:
    if not t.failed:
        return ""
    return ("<h2 id=\"failed\">Logs that could not be analysed</h2><ul>"
            + "".join(f"<li><b>{_e(os.path.basename(p))}</b> <span class=\"muted\">{_e(p)}</span>: {_e(e)}</li>"
                      for p, e in t.failed) + "</ul>")


def _logs_table(rows: Sequence[Mapping[str, Any]], page: Path) -> str:
    """Every log of the rig: its date, name, the verdict of its report with links, or its error."""
    if not rows:
        return ""
    out = []
    for r in rows:
        date = str(r.get("start_time") or "")[:16].replace("T", " ")
        if r.get("status") == "ok":
            v = str(r.get("verdict") or "")
            what = _badge(_VERDICT_STATUS[v], _VERDICT_WORDS[v]) if v in _VERDICT_WORDS else "—"
            links = " ".join(x for x in (_link(str(r.get("report_html") or ""), page, "report"),
                                         _link(str(r.get("report_json") or ""), page, "json")) if x)
        else:
            what, links = _badge("act", "not analysed"), _e(r.get("error") or "")
        out.append(f"<tr><td>{_e(date)}</td><td>{_e(os.path.basename(str(r.get('path') or '')))}</td><td>{what}</td>"
                   f"<td>{links or '<span class=muted>no report written</span>'}</td></tr>")
    return ('<h2 id="logs">Logs</h2><table><tr><th>start</th><th>log</th><th>report verdict</th>'
            "<th>report</th></tr>" + "".join(out) + "</table>")


def render_trend_html(t: RigTrend, path: str | os.PathLike, *, logs: Any = None,
                      fleet: str | os.PathLike | None = None) -> None:
    """Write one rig's trend page: its trend status beside the latest report's verdict, the
    flagged series first, then every other series, the logs that could not be analysed (named),
    and every log with a link to its report.

    Parameters
    ----------
    t : RigTrend
    path : path
    logs : DataFrame or sequence of mappings, optional
        The rig's :meth:`History.logs` rows (the verdicts and the reports' paths).
    fleet : path, optional
        The fleet page this page belongs to (a link back to it).
    """
    page = Path(path).resolve()
    rows = _rows(logs)
    flagged = t.flagged()
    rest = [s for s in t.series if s not in flagged]
    shown = rig_status(t, rows)
    nav = f'<nav>{_link(str(fleet), page, "← fleet")}</nav>' if fleet else ""
    body = [nav, f"<h1>{_e(t.rig)} {_badge(shown)}</h1>",
            '<table class="status"><tr><td>trend</td><td>' + _badge(t.status)
            + f' <span class="muted">{t.n_logs} logs, {_e(t.first[:10])} .. {_e(t.last[:10])}'
            + (f", {t.n_failed} could not be analysed" if t.n_failed else "") + "</span></td></tr>"
            + f"<tr><td>latest report</td><td>{_verdict_html(_latest_ok(rows), page)}</td></tr></table>"]
    body += [f'<p class="msg">{_badge(s.status)} {_e(s.message)}</p>' for s in flagged]
    if t.problem:
        body.append(f'<p class="msg">{_badge("look at")} {_e(t.problem)}</p>')
    if t.reason:
        body.append(f'<p class="msg">{_badge("not assessed")} {_e(t.reason)}</p>')
    body.append(_KEY)
    body.append('<div class="plots">' + "".join(f'<div class="plot">{svg_plot(s, width=420, height=190, fig_id=f"trend-{i + 1}")}</div>'
                                                for i, s in enumerate(flagged + rest)) + "</div>")
    body.append(_failed_html(t))
    body.append(_logs_table(rows, page))
    _write(path, _page(f"rigid trend: {t.rig}", "".join(body)))


def render_fleet_html(trends: Sequence[RigTrend], path: str | os.PathLike, *,
                      latest: Mapping[str, Any] | None = None, db: str = "", plots_per_rig: int = 3,
                      trend_pages: bool = True) -> list[Path]:
    """Write the fleet page: every rig, worst first, with its status (the worse of its trend and
    its latest report's verdict, both shown), what changed and since when, small trend plots
    (the flagged series, else the first few), the logs that could not be analysed (named) and a
    link to its latest report; with ``trend_pages``, each rig's trend page too, in a folder
    ``<page stem>_trends`` beside the page, linked both ways.

    Parameters
    ----------
    trends : sequence of RigTrend
    path : path
    latest : mapping, optional
        ``{rig: History.logs(rig)}``: each rig's logs (their verdicts, errors and reports).
    db : str
        The database's URL, shown on the page.
    plots_per_rig : int
    trend_pages : bool
        Write the rigs' trend pages (default True).

    Returns
    -------
    list of Path
        The trend pages written.
    """
    page = Path(path).resolve()
    folder = page.parent / f"{page.stem}_trends"
    logs_of = {t.rig: _rows((latest or {}).get(t.rig)) for t in trends}
    shown = {t.rig: rig_status(t, logs_of[t.rig]) for t in trends}
    order = sorted(trends, key=lambda t: (-STATUS_RANK[shown[t.rig]], t.rig))
    rows, written = [], []
    if trend_pages and trends:
        folder.mkdir(exist_ok=True)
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
        failed = ""
        if t.failed:
            failed = (f'<p class="muted">{t.n_failed} log(s) could not be analysed: '
                      + "; ".join(f"<b>{_e(os.path.basename(p))}</b> ({_e(e)})" for p, e in t.failed) + "</p>")
        elif t.n_failed:
            failed = f'<p class="muted">{t.n_failed} log(s) could not be analysed</p>'
        name = f"<b>{_e(t.rig)}</b>"
        if trend_pages:
            tp = folder / trend_page_name(t.rig)
            render_trend_html(t, tp, logs=logs_of[t.rig], fleet=page)
            written.append(tp)
            name = f"<b>{_link(str(tp), page, t.rig)}</b>"
        status = (f'{_badge(shown[t.rig])}<br><span class="muted">trend:</span> {_badge(t.status)}<br>'
                  f'<span class="muted">latest report:</span> {_verdict_html(_latest_ok(logs_of[t.rig]), page)}')
        rows.append(f'<tr class="rig"><td>{name}<br><span class="muted">{t.n_logs} logs<br>'
                    f'{_e(t.first[:10])}<br>.. {_e(t.last[:10])}</span></td><td>{status}</td><td>{what}{failed}</td></tr>'
                    f'<tr class="trends"><td></td><td colspan="2">{plots}</td></tr>')
    counts = {s: sum(shown[t.rig] == s for t in trends) for s in ("act", "look at", "not assessed", "healthy")}
    body = (f"<h1>Fleet health</h1><p>{len(trends)} rigs: " + ", ".join(f"{_badge(k)} {v}" for k, v in counts.items())
            + (f' <span class="muted">({_e(db)})</span>' if db else "") + "</p>"
            '<p class="muted key">A rig\'s status is the worse of its trend (has it changed over time?) and the '
            "verdict of its latest report (what does its latest sweep show?); both are shown.</p>" + _KEY
            + "<table><tr><th>rig</th><th>status</th><th>what changed, since when</th></tr>"
            + "".join(rows) + "</table>")
    _write(path, _page("rigid fleet", body))
    return written

"""``render_html``: one self-contained HTML file a maintenance engineer can read on their own.

Figures are inline SVG drawn by matplotlib's SVG backend (:func:`rigid.report._plot.svg`), text
searchable and zoomable, each with its accessible name; the spectrogram's raster is an embedded
PNG ``data:`` URI; the style sheet is inline; there is no script and no external resource.
Order: a table of contents, the verdict and operating window, then the tables (modes,
parameters with the change against the baseline, health, bands, fit) and the warnings, then the
figures, each in a collapsible ``<details>`` (closed on screen, opened by the print style), then
the provenance (rig file, thresholds).  The print style (``@media print``, A4) fits every table
and figure to the paper's width.
"""

from __future__ import annotations

import html as _html
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rigid._atomic import write_text_atomic
from rigid.exceptions import RigidError
from rigid.report import _figures
from rigid.report._names import label_of, mode_names
from rigid.report._plot import paused_gc
from rigid.report._format import std_text, value_std_text
from rigid.report._verdict import verdict

if TYPE_CHECKING:  # pragma: no cover
    from rigid.diagnose import Diagnosis
    from rigid.identify.response import Comparison, ModelFRF, Piece, SweptFRF
    from rigid.io.sweeplog import SweepLog

__all__ = ["render_html", "html_document", "eng_value", "ENG_UNITS", "states_by_log"]

#: the page loads nothing: no script, no request; only its inline style, inline SVG and ``data:`` images
CONTENT_SECURITY_POLICY = "default-src 'none'; img-src data:; style-src 'unsafe-inline'; base-uri 'none'; form-action 'none'"
CSP_META = f'<meta http-equiv="Content-Security-Policy" content="{CONTENT_SECURITY_POLICY}">'

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,Arial,sans-serif;max-width:1320px;margin:0 auto;
padding:1em 1.5em;color:#222;line-height:1.45;font-size:16px}
h1{font-size:1.6em;margin-bottom:.2em}h2{font-size:1.25em;margin-top:1.6em;border-bottom:1px solid #ddd}
.meta{color:#666;font-size:.9em;overflow-wrap:anywhere}.verdict{padding:.8em 1.1em;border-radius:6px;margin:1em 0;
border-left:8px solid}
.healthy{background:#eef8ee;border-color:#2ca02c}.warning{background:#fff6e6;border-color:#ff9f1c}
.danger,.data_problem{background:#fdecec;border-color:#d62728}.headline{font-size:1.2em;font-weight:600}
.window{font-size:1.15em;font-weight:600;margin-top:.6em}.reason{color:#555;font-size:.92em}
nav#contents{font-size:.92em;border:1px solid #ddd;border-radius:6px;padding:.3em 1em;margin:.8em 0}
nav#contents h2{font-size:1em;margin:.3em 0;border:0}nav#contents ol{margin:.2em 0;padding-left:1.4em}
nav#contents ol ol{display:flex;flex-wrap:wrap;gap:.1em 1.4em;list-style:none;padding-left:.4em}
table{border-collapse:collapse;margin:.6em 0;font-size:.93em;max-width:100%}th,td{border:1px solid #ccc;
padding:.25em .6em;text-align:left;vertical-align:top;overflow-wrap:break-word}th{background:#f3f3f3}
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
td code{font-size:.82em;color:#555;word-break:break-all}#parameters td:first-child{min-width:10em}#parameters td:nth-child(4){white-space:nowrap}.nw{white-space:nowrap}tr.sig td{background:#fff0d9}figure{margin:.6em 0}
figure img,svg.figure{width:100%;height:auto;border:1px solid #eee;box-sizing:border-box}
figcaption{color:#555;font-size:.92em}.sev-warning{color:#b36b00;font-weight:600}.sev-danger{color:#b00;font-weight:600}
.skipped{color:#777;font-style:italic}
details.fig{border:1px solid #ddd;border-radius:6px;margin:.5em 0;padding:.1em .9em}
details.fig>summary{cursor:pointer;font-weight:600;padding:.35em 0}details.fig[open]>summary{border-bottom:1px solid #eee}
h3.log-heading{font-size:1.1em;margin:1em 0 .3em}
@media print{
@page{size:A4;margin:12mm 10mm}
body{max-width:none;margin:0;padding:0;font-size:10pt}
details.fig{border:0;padding:0}details.fig>summary{list-style:none;font-size:1.1em}
details.fig>summary::-webkit-details-marker{display:none}
details::details-content{content-visibility:visible;display:block}
figure,tr,.verdict{break-inside:avoid}h2,summary{break-after:avoid}
table{font-size:8.5pt}th,td{padding:.15em .35em}#parameters table{font-size:7.5pt}#parameters td:first-child{min-width:0}
#parameters td.num,#parameters td:nth-child(4){white-space:normal}
.verdict,tr.sig td,th{-webkit-print-color-adjust:exact;print-color-adjust:exact}
}
"""


def _e(x: Any) -> str:
    return _html.escape(str(x), quote=True)


def _num(v: Any, fmt: str = ".4g") -> str:
    return "—" if v is None else format(v, fmt)


def _num_std(v: Any, s: Any) -> str:
    """A value with as many significant digits as its standard error supports (+1)."""
    import math

    if v is None:
        return "—"
    if s is None or not s or not math.isfinite(s) or v == 0:
        return format(v, ".4g")
    sig = int(math.floor(math.log10(abs(v))) - math.floor(math.log10(abs(s)))) + 2
    return format(v, f".{min(max(sig, 2), 10)}g")


class _Cell(str):
    """A table cell that is HTML already (its parts escaped by whoever made it)."""


def _cell(c: Any) -> str:
    return str(c) if isinstance(c, _Cell) else _e(c)


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]], *, num_cols: Sequence[int] = (),
           row_class: Sequence[str] | None = None) -> str:
    out = ["<table><thead><tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr></thead><tbody>"]
    for i, r in enumerate(rows):
        cls = f' class="{row_class[i]}"' if row_class and row_class[i] else ""
        out.append(f"<tr{cls}>" + "".join(f'<td class="num">{_cell(c)}</td>' if j in num_cols else
                                          f"<td>{_cell(c)}</td>" for j, c in enumerate(r)) + "</tr>")
    return "\n".join(out) + "</tbody></table>"


def _verdict_html(report: Mapping[str, Any]) -> str:
    v = verdict(report)
    pts = "".join(f"<li>{_e(p)}</li>" for p in v["points"])
    return (f'<section id="verdict" class="verdict {v["status"]}"><div class="headline">{_e(v["headline"])}</div>'
            + (f"<ul>{pts}</ul>" if pts else "")
            + f'<div class="window" id="operating-window">{_e(v["window"])}</div>'
            + f'<div class="reason">{_e(v["window_reason"])}</div></section>')


def _modes_html(report: Mapping[str, Any]) -> str:
    rows = []
    for fam in ("mechanical", "integrated"):
        ms = report["modes"].get(fam) or []
        for name, m in zip(mode_names(fam, ms), ms):
            f = m.get("freq_hz")
            rows.append([label_of(name), "—" if f is None else value_std_text(f, m.get("freq_std_hz")),
                         _num(m.get("damping_ratio"), ".3f"),
                         m.get("dof", ""), ", ".join(m.get("excited_by") or []) or "—", m.get("reason", "")])
    if not rows:
        return '<section id="modes"><h2>Natural frequencies</h2><p>No mode identified.</p></section>'
    return ('<section id="modes"><h2>Natural frequencies</h2>'
            + _table(["mode", "frequency [Hz]", "damping ratio [-]", "dominant", "excited by", "note"], rows,
                     num_cols=(1, 2)) + "</section>")


#: SI unit -> (engineering unit, factor): what the plant reads beside the SI value
ENG_UNITS: dict[str, tuple[str, float]] = {
    "m^5/(N s)": ("l/min/bar", 1e3 * 60.0 * 1e5),
    "Pa": ("bar", 1e-5),
    "N/m": ("kN/mm", 1e-6),
    "N": ("kN", 1e-3),
    "N s/m": ("kN s/m", 1e-3),
    "m^3": ("l", 1e3),
    "m^2": ("cm²", 1e4),
}


def eng_value(v: Any, s: Any, unit: str) -> str:
    """The value (± std) in the engineering unit of ``unit``; bulk moduli also in MPa; "" when
    the SI unit is the engineering one."""
    if v is None or unit not in ENG_UNITS:
        return ""
    eu, f = ENG_UNITS[unit]
    txt = f"{_num_std(v * f, None if s is None else s * f)}" + (f" ± {_num(s * f, '.2g')}" if s else "") + f" {eu}"
    if unit == "Pa":
        txt += f" ({_num_std(v * 1e-6, None if s is None else s * 1e-6)} MPa)"
    return txt


def rel_std_text(v: Any, s: Any) -> str:
    """The standard error relative to the value: two significant digits ("0.25 %", "1.2 %",
    "12 %"), "< 0.1 %" below a thousandth (never "0.0 %"), "0 %" for a fixed value, "—" when
    there is no value or no standard error."""
    import math

    if v is None or s is None or v == 0 or not (math.isfinite(v) and math.isfinite(s)):
        return "—"
    if s == 0:
        return "0 %"
    pct = 100.0 * abs(s) / abs(v)
    if pct < 0.1:
        return "< 0.1 %"
    return f"{pct:.0f} %" if pct >= 10 else f"{pct:.2g} %"


def _parameters_html(report: Mapping[str, Any]) -> str:
    """Seven columns at most (the value with its error and unit in one cell, the change with its
    z and significance in one), so that the table fits a laptop screen and an A4 page."""
    params = report.get("parameters") or {}
    h = report.get("health") or {}
    ch = h.get("changes") or {}
    head = ["parameter", "value ± std (SI)", "rel. std", "engineering units"]
    if h:
        head += ["baseline", "change (z)"]
    head.append("note")
    rows, cls = [], []
    for n, p in params.items():
        v, s = p.get("value"), p.get("std")
        unit = p.get("unit", "")
        val = "—" if v is None else _num_std(v, s) + ("" if s is None else f" ± {std_text(s)}") + (f" {unit}" if unit
                                                                                               else "")
        r: list[Any] = [_Cell(f"{_e(label_of(n))}<br><code>{_e(n)}</code>"), val, rel_std_text(v, s),
                        eng_value(v, s, unit)]
        c = ch.get(n)
        if h:
            r += ["—", "—"] if c is None else [
                _num_std(c["from"], s),
                _Cell(("—" if c["ratio"] is None else f'<span class="nw">{100 * (c["ratio"] - 1):+.1f} %</span>')
                      + ("" if c.get("z") is None else f' <span class="nw">(z {_num(c.get("z"), ".1f")})</span>')
                      + (", significant" if c.get("significant") else ""))]
        r.append(p.get("reason", ""))
        rows.append(r)
        cls.append("sig" if c is not None and c.get("significant") else "")
    body = _table(head, rows, num_cols=(1, 2, 4, 5) if h else (1, 2), row_class=cls) if rows else "<p>No parameter.</p>"
    return f'<section id="parameters"><h2>Parameters (± one standard error)</h2>{body}</section>'


def _health_html(report: Mapping[str, Any]) -> str:
    h = report.get("health")
    if not h:
        return ""
    if h.get("refused"):
        return (f'<section id="health"><h2>Health against the baseline</h2><p class="meta">baseline: {_e(h["baseline"])}'
                f"</p><p>Not compared: {_e(h['refused'])}.</p></section>")
    flags = "".join(f"<li>{_e(f)}</li>" for f in h.get("flags") or []) or "<li>No significant change.</li>"
    mode_rows = [[label_of(n), _num(c["from"], ".3f"), _num(c["to"], ".3f"),
                  "—" if c["ratio"] is None else f"{100 * (c['ratio'] - 1):+.2f} %", _num(c.get("z"), ".1f"),
                  "yes" if c.get("significant") else "no"]
                 for n, c in (h.get("changes") or {}).items() if n.endswith("_hz")]
    modes = _table(["mode", "baseline [Hz]", "now [Hz]", "change", "z", "significant"], mode_rows,
                   num_cols=(1, 2, 3, 4)) if mode_rows else ""
    return (f'<section id="health"><h2>Health against the baseline</h2><p class="meta">baseline: {_e(h["baseline"])}'
            f"</p><ul>{flags}</ul>{modes}</section>")


def _bands_html(report: Mapping[str, Any]) -> str:
    rows = [[b["kind"], f"{b['f_lo_hz']:.2f}–{b['f_hi_hz']:.2f}", b["severity"], b["side"],
             f"{b['metric']['name']} = {_num(b['metric']['value'], '.3g')}", b["note"]]
            for b in report.get("bands") or []]
    body = _table(["kind", "band [Hz]", "severity", "side", "metric", "note"], rows) if rows else \
        "<p>No flagged band.</p>"
    return f'<section id="bands"><h2>Flagged bands</h2>{body}</section>'


def _fit_html(report: Mapping[str, Any]) -> str:
    rows = [[ch, _num(e.get("nrmse"), ".3f"), e.get("reason", "")] for ch, e in (report.get("fit") or {}).items()]
    if not rows:
        return ""
    return ('<section id="fit"><h2>Model fit</h2>' + _table(["channel", "NRMSE [-]", "note"], rows, num_cols=(1,))
            + '<p class="meta">NRMSE: RMS of (measured − simulated) over the RMS of the measured variation; '
              "below 0.05 is a good fit, above 0.10 the model misses something.</p></section>")


def _figure_section(fid: str, title: str, alt: str, draw: Any) -> str:
    """A figure's collapsible section (``<details>``, closed on screen, open in print): the chart
    as inline SVG (``id`` the figure id, accessible name ``alt``) and its caption, or the
    sentence saying why the log cannot support it."""
    try:
        chart, caption = draw()
    except (_figures.FigureSkipped, RigidError) as exc:
        return f'<p class="skipped" id="{fid}-section"><b>{_e(title)}</b> — Not shown: {_e(exc)}.</p>'
    from rigid.report._plot import svg

    return (f'<details class="fig" id="{fid}-section"><summary>{_e(title)}</summary><figure>{svg(chart, fid, alt)}'
            f'<figcaption>{_e(caption)}</figcaption></figure></details>')


def _figures_html(log: "SweepLog", diagnosis: "Diagnosis | None", report: Mapping[str, Any], *,
                  suffix: str = "", label: str = "", states: Sequence[tuple[Any, str]] = (),
                  frf: "SweptFRF | None" = None) -> str:
    """The figures of one log; ``states``: ``(state, piece label)`` of the log's own clean pieces
    (one smoother-residual figure each, labelled with the piece when the log was cut); ``frf``:
    the log's frequency response from the analysis (computed for the figure when None)."""
    from rigid.diagnose.flags import mode_list

    modes = mode_list(report.get("modes"))
    tag = f" — {label}" if label else ""
    given = {"response": frf} if frf is not None else {}
    out = [_figure_section(f"{fid}{suffix}", title + tag, alt + tag,
                           lambda fn=fn, kw=(given if fid == "fig-frf" else {}): fn(log, diagnosis, modes, **kw))
           for fid, title, alt, fn in _figures.FIGURES]
    for k, (state, piece) in enumerate(states):
        ptag = ", ".join(x for x in (label, piece) if x)
        ptag = f" — {ptag}" if ptag else ""
        out.append(_figure_section(f"fig-residual-acf{suffix}" + (f"-piece{k + 1}" if k else ""),
                                   "Smoother residuals" + ptag,
                                   "autocorrelation of the smoother residuals with the white-noise band" + ptag,
                                   lambda state=state: _figures.fig_residual_acf(state)))
    return "\n".join(out)


def states_by_log(logs: Sequence["SweepLog"], states: Sequence[Any], pieces: Sequence["Piece"] | None
                  ) -> list[list[tuple[Any, str]]]:
    """Each log's own state estimates, as ``(state, piece label)`` pairs.

    ``states`` has one entry per clean piece (:attr:`rigid.pipeline.Analysis.states`), ``pieces``
    the pieces themselves (:attr:`~rigid.pipeline.Analysis.pieces`): each names the log it was
    cut from (:class:`rigid.identify.response.Piece`).  Without ``pieces`` the states must be one
    per log.  The label is empty for a piece that is the whole log, else its time span.
    """
    from rigid.exceptions import ParameterError

    out: list[list[tuple[Any, str]]] = [[] for _ in logs]
    if not states:
        return out
    if pieces is None:
        if len(states) != len(logs):
            raise ParameterError("states", f"{len(states)} state estimates for {len(logs)} logs",
                                 "one per log, or pass pieces= (Analysis.pieces) with the states of the "
                                 "clean pieces", "render_html")
        return [[(st, "")] for st in states]
    if len(pieces) != len(states):
        raise ParameterError("pieces", f"{len(pieces)} pieces for {len(states)} state estimates",
                             "one piece per state estimate (Analysis.pieces)", "render_html")
    for st, pc in zip(states, pieces):
        i = getattr(pc, "log_index", None)
        if i is None or not 0 <= i < len(logs) or logs[i].name != pc.log_name:
            raise ParameterError("pieces", getattr(pc, "log_name", None) or getattr(pc, "name", repr(pc)),
                                 "pieces cut from the given logs (Analysis.pieces with Analysis.logs)", "render_html")
        out[i].append((st, pc.label))
    return out


def _all_figures_html(report: Mapping[str, Any], logs: list, diagnoses: list, states: list,
                      figures_log: str | None, comparisons: Sequence["Comparison"] = (),
                      pieces: Sequence["Piece"] | None = None, frfs: Sequence["SweptFRF"] | None = None,
                      model_frfs: Sequence["ModelFRF"] | None = None) -> str:
    """Figures of every log (or of ``figures_log`` only), each section labelled with its log."""
    from rigid.exceptions import ParameterError
    from rigid.identify.response import by_log

    names = [lg.name for lg in logs]
    pick = list(range(len(logs)))
    if figures_log is not None:
        if figures_log not in names:
            raise ParameterError("figures_log", figures_log, f"one of the analysed logs: {', '.join(names)}",
                                 "render_html")
        pick = [names.index(figures_log)]
    if frfs is not None and len(frfs) != len(logs):
        raise ParameterError("frfs", f"{len(frfs)} frequency responses for {len(logs)} logs",
                             "one per log (Analysis.frfs)", "render_html")
    if model_frfs is not None and len(model_frfs) != len(logs):
        raise ParameterError("model_frfs", f"{len(model_frfs)} model responses for {len(logs)} logs",
                             "one per log (Analysis.model_frfs)", "render_html")
    several = len(logs) > 1
    own = states_by_log(logs, states, pieces)
    shown = by_log(comparisons, len(logs))
    out = []
    for i in pick:
        d = diagnoses[i] if i < len(diagnoses) else None
        if several:
            out.append(f'<h3 class="log-heading" id="figures-{i + 1}">Figures — {_e(names[i])}</h3>')
        sfx = "" if i == pick[0] else f"-{i + 1}"
        out.append(_figures_html(logs[i], d, report, suffix=sfx, label=names[i] if several else "", states=own[i],
                                 frf=None if frfs is None else frfs[i]))
        mf = None if model_frfs is None else model_frfs[i]
        if mf is not None:
            out.append(_figure_section(f"fig-model-frf{sfx}", "Model against measured FRF" + (f" — {names[i]}" if several
                                                                                              else ""),
                                       "magnitude, phase and coherence of the measured response to the entrance flow "
                                       "with the identified model's", lambda mf=mf: _figures.fig_model_frf(mf)))
        comp = shown[i]
        if comp is not None:
            from rigid.report._compare import fig_compare

            out.append(_figure_section(f"fig-compare{sfx}", "Measured against model" + (f" — {names[i]}" if several
                                                                                        else ""),
                                       "measured and model traces of replayed segments with the fit percentage",
                                       lambda comp=comp: fig_compare(comp)))
    return "\n".join(out)


def _rig_html(report: Mapping[str, Any]) -> str:
    rig = report.get("rig")
    if not rig:
        return ""
    rows = []
    for table, vals in (rig.get("values") or {}).items():
        items = vals.items() if isinstance(vals, Mapping) else [("", vals)]
        for k, v in items:
            if isinstance(v, Mapping):
                for k2, v2 in v.items():
                    rows.append([f"[{table}.{k}] {k2}", v2, _rig_eng(k2, v2)])
            else:
                rows.append([f"[{table}] {k}", v, _rig_eng(k, v)])
    return ('<section id="rig"><h2>Rig file used</h2>'
            f'<p class="meta">{_e(rig.get("path", ""))} · sha256 {_e(rig.get("sha256") or "—")} · values sha256 '
            f'{_e((rig.get("values_sha256") or "")[:12])}</p>'
            + _table(["entry", "value (SI)", "engineering units"], rows) + "</section>")


def _rig_eng(key: str, v: Any) -> str:
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return ""
    for sfx, unit in (("_m3", "m^3"), ("_m2", "m^2"), ("_Pa", "Pa"), ("_N_per_m", "N/m")):
        if key.endswith(sfx):
            return eng_value(float(v), None, unit)
    if key.endswith("_m") and not key.endswith("_kgm2"):
        return f"{v * 1e3:.6g} mm"
    return ""


def _problems_html(report: Mapping[str, Any]) -> str:
    """A data problem: what is wrong and what to do; no mode, parameter or figure is shown."""
    rows = [[p.get("log", ""), p.get("channel") or "—", p.get("message", ""), p.get("fix", "")]
            for p in report.get("data_problems") or []]
    return ('<section id="data-problems"><h2>Data problems</h2><p>The modes and parameters are withheld: '
            "they would be computed from implausible data. Fix the data, then analyse again.</p>"
            + _table(["log", "channel", "problem", "what to do"], rows) + "</section>")


def _thresholds_html(report: Mapping[str, Any]) -> str:
    th = report.get("thresholds") or {}
    if not th.get("values"):
        return ""
    mine = set(th.get("from_rig_file") or [])
    rows = [[k, _num(v, ".4g"), "rig file" if k in mine else "default"] for k, v in th["values"].items()]
    return ('<section id="thresholds"><h2>Flag thresholds</h2>'
            + _table(["threshold", "value", "from"], rows, num_cols=(1,)) + "</section>")


#: a heading of the page: a section's ``<h2>``, a log's figure heading, a figure's ``<summary>``
_HEADING = re.compile(r'<section id="([^"]+)"[^>]*><h2>([^<]*)</h2>|<details class="fig" id="([^"]+)"><summary>([^<]*)'
                      r'</summary>|<h3 class="log-heading" id="([^"]+)">([^<]*)</h3>')


def _contents(body: Sequence[str]) -> str:
    """The table of contents: a link to each section of ``body`` (the page's own markup, so the
    titles are escaped already), the figures nested under "Figures"."""
    top: list[str] = []
    figs: list[str] = []
    for part in body:
        for m in _HEADING.finditer(part):
            k = next(i for i in (1, 3, 5) if m.group(i) is not None)
            title = m.group(k + 1).removeprefix("Figures — ")        # a log's figures: its name
            (top if k == 1 else figs).append(f'<li><a href="#{m.group(k)}">{title}</a></li>')
    top = [t.replace("</a></li>", f"</a><ol>{''.join(figs)}</ol></li>") if figs and 'href="#figures"' in t else t
           for t in top]
    return f'<nav id="contents"><h2>Contents</h2><ol><li><a href="#verdict">Verdict</a></li>{"".join(top)}</ol></nav>'


def html_document(report: Mapping[str, Any], logs: "SweepLog | Sequence[SweepLog]",
                  diagnosis: "Diagnosis | Sequence[Diagnosis] | None", *, title: str | None = None,
                  states: Sequence[Any] | None = None, figures_log: str | None = None,
                  comparisons: Sequence["Comparison"] = (), pieces: Sequence["Piece"] | None = None,
                  frfs: Sequence["SweptFRF"] | None = None, model_frfs: Sequence["ModelFRF"] | None = None) -> str:
    """The HTML text of :func:`render_html` (nothing written)."""
    logs = [logs] if not isinstance(logs, Sequence) else list(logs)
    diagnoses = list(diagnosis) if isinstance(diagnosis, Sequence) else [diagnosis]
    src = report["source"]
    name = Path(src["path"]).name
    title = title or f"rigid report — {name}"
    n_logs = len(src.get("logs") or [src])
    meta = (f"{_e(src['path'])} · {src['samples']} samples at {_num(src['rate_hz'], '.0f')} Hz, "
            f"{_num(src['duration_s'], '.1f')} s · sha256 {_e(src['sha256'][:12]) or '—'}"
            + (f" · {n_logs} logs analysed jointly; figures for each log below" if n_logs > 1 else "")
            + (f" · generated {_e(report['generated'])}" if report.get("generated") else ""))
    warn = "".join(f"<li>{_e(w)}</li>" for w in report.get("warnings") or [])
    warnings = f'<section id="warnings"><h2>Warnings</h2>{f"<ul>{warn}</ul>" if warn else "<p>None.</p>"}</section>'
    if report.get("status") == "data_problem":
        body = [_verdict_html(report), _problems_html(report), warnings, _rig_html(report), _thresholds_html(report)]
    else:
        with paused_gc():
            figures = _all_figures_html(report, logs, diagnoses, list(states or []), figures_log, comparisons,
                                        None if pieces is None else list(pieces), None if frfs is None else list(frfs),
                                        None if model_frfs is None else list(model_frfs))
        body = [_verdict_html(report), _modes_html(report), _parameters_html(report), _health_html(report),
                _bands_html(report), _fit_html(report), warnings,
                '<section id="figures"><h2>Figures</h2><p class="meta">Open a figure by its title; a printout '
                f"shows them all.</p>{figures}</section>",
                _rig_html(report), _thresholds_html(report)]
    body = [b for b in body if b]
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">', CSP_META,
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{_e(title)}</h1><p class=\"meta\">{meta}</p>",
        _contents(body),
        *body,
        f'<footer class="meta"><p>{_e(report.get("schema"))} · {_e((report.get("generator") or {}).get("name", "rigid"))} '
        f'{_e((report.get("generator") or {}).get("version", ""))} · how to read this report: docs/report.md</p></footer>',
        "</body></html>",
    ]
    return "\n".join(parts) + "\n"


def render_html(report: Mapping[str, Any], logs: "SweepLog | Sequence[SweepLog]",
                diagnosis: "Diagnosis | Sequence[Diagnosis] | None", *, path: str | Path, title: str | None = None,
                states: Sequence[Any] | None = None, figures_log: str | None = None,
                comparisons: Sequence["Comparison"] = (), pieces: Sequence["Piece"] | None = None,
                frfs: Sequence["SweptFRF"] | None = None, model_frfs: Sequence["ModelFRF"] | None = None) -> Path:
    """Write the self-contained HTML report to ``path`` (atomically).

    Parameters
    ----------
    report : mapping
        From :func:`build_report`.
    logs : SweepLog or sequence of SweepLog
        The analysed log(s); figures are drawn for each, labelled with its name.
    diagnosis : Diagnosis, sequence of Diagnosis, or None
        The diagnoses of the logs, in order (band figures and shading); a log without one
        gets the time history, FRF and spectrogram only.
    states : sequence of StateEstimate, optional
        The state estimates: adds the smoother-residual autocorrelation figure of each, under
        the log it belongs to.  One per log, or one per clean piece with ``pieces``.
    pieces : sequence of Piece, optional
        ``Analysis.pieces``: the clean piece each entry of ``states`` was estimated on, each
        naming its log (a log cut by a sensor fault has several; each figure is labelled with
        its piece's span).
    figures_log : str, optional
        Draw the figures of this log only (its file name).
    comparisons : sequence of Comparison, optional
        ``Analysis.comparisons``: the measured-against-model figure (fit %) of each log.
    frfs : sequence of SweptFRF, optional
        ``Analysis.frfs``: each log's frequency response (the FRF figure); without them the
        figure computes each with the same function (:func:`rigid.identify.response.swept_frf`).
    model_frfs : sequence of ModelFRF, optional
        ``Analysis.model_frfs``: the "model against measured FRF" figure of each log (as
        MATLAB's ``bode(data, model)``); without them the figure is left out.
    path : str or Path
    title : str, optional

    Returns
    -------
    Path

    Notes
    -----
    The whole document is rendered in memory before anything is written: an error in a figure
    leaves no partial file and an existing file untouched.  A figure that the log cannot
    support (no command, no pressure) is replaced by a sentence saying why.
    """
    text = html_document(report, logs, diagnosis, title=title, states=states, figures_log=figures_log,
                         comparisons=comparisons, pieces=pieces, frfs=frfs, model_frfs=model_frfs)
    path = Path(path)
    write_text_atomic(path, text)
    return path

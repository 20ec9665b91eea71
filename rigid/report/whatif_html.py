"""A one-page HTML for ``rigid whatif``: the applied ``--set``, modes before/after (stand-in modes
marked), with ``--vary`` the table (current value marked) and a figure of the natural
frequencies against the varied parameter, and the provenance of the model's values
(self-contained: inline style, the figure as inline SVG, no script, no external resource)."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from rigid._atomic import write_text_atomic

__all__ = ["render_whatif_html"]

_KINDS = [("mechanical", 1), ("mechanical", 2), ("integrated", 1), ("integrated", 2)]
_CSS = ("body{font:15px/1.4 sans-serif;max-width:1100px;margin:2em auto}td,th{padding:3px 10px;"
        "border-bottom:1px solid #ddd;text-align:left}td.num{text-align:right}tr.current td{background:#fff0d9;"
        "font-weight:600}.standin{color:#b36b00;font-weight:600}.meta{color:#666}svg.figure{width:100%;height:auto}")


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _modes_table(res: Any) -> str:
    out = ["<table id='modes'><tr><th>mode</th><th>before [Hz]</th><th>after [Hz]</th><th>provenance</th></tr>"]
    for kind in ("mechanical", "integrated"):
        for i, (b, a) in enumerate(zip(getattr(res.before, kind), getattr(res.after, kind)), 1):
            mark = res.stand_in_after.get(f"{kind}_{i}")
            prov = (f"<span class='standin'>STAND-IN: rests on {_e(mark)}; not a measured number</span>" if mark
                    else "from the model's values")
            out.append(f"<tr><td>{kind} {i} ({a.dof})</td><td class='num'>{b.freq_hz:.3f}</td>"
                       f"<td class='num'>{a.freq_hz:.3f}</td><td>{prov}</td></tr>")
    return "\n".join(out) + "</table>"


def _vary_table(rows: list, varied: str) -> str:
    out = [f"<table id='vary'><tr><th>{_e(varied)}</th>"
           + "".join(f"<th>{k} {i} [Hz]</th>" for k, i in _KINDS) + "<th>window [Hz]</th><th></th></tr>"]
    for r in rows:
        v, fs, win = r[0], r[1], r[2]
        current = len(r) > 3 and r[3]
        marks = r[4] if len(r) > 4 else []
        cells = "".join(
            f"<td class='num'>{fs[j]:.3f}" + ("<span class='standin'>*</span>" if f"{k}_{i}" in marks else "")
            + "</td>" if j < len(fs) else "<td>—</td>" for j, (k, i) in enumerate(_KINDS))
        out.append(f"<tr{' class=current' if current else ''}><td class='num'>{v:.6g}</td>{cells}"
                   f"<td>{_e(win)}</td><td>{'current value' if current else ''}</td></tr>")
    note = ("<p class='meta'><span class='standin'>*</span> rests on a stand-in value: not a measured number.</p>"
            if any(len(r) > 4 and r[4] for r in rows) else "")
    return "\n".join(out) + "</table>" + note


def _figure(rows: list, varied: str | None, current: float | None) -> str:
    """The natural frequencies against the varied parameter (log frequency axis), as inline SVG."""
    import numpy as np

    from rigid.report._plot import CYCLE, log_axis, new_figure, style, svg

    fig, ax = new_figure(1, 5.0)
    xs = np.array([r[0] for r in rows], dtype=float)
    names = ["1st mechanical", "2nd mechanical", "1st integrated", "2nd integrated"]
    for j, name in enumerate(names):
        ys = np.array([r[1][j] if j < len(r[1]) else np.nan for r in rows], dtype=float)
        ax[0].plot(xs, ys, "o-", color=CYCLE[j], label=name)
    if current is not None:
        ax[0].axvline(current, color="#444444", ls="--", lw=1.2, label="current value")
    log_axis(ax[0], "y")
    style(ax[0], xlabel=f"{varied} [SI]", ylabel="natural frequency [Hz]", legend=True)
    return svg(fig, "fig-vary", f"natural frequencies against {varied or ''}")


def _provenance_table(source: dict, reason: dict) -> str:
    if not source:
        return ("<section id='provenance'><h2>Provenance</h2><p>The model file carries no provenance (a preset "
                "or a truth file): every value is taken as given.</p></section>")
    rows = "".join(f"<tr><td>{_e(k)}</td><td{' class=standin' if v == 'stand-in' else ''}>{_e(v)}</td>"
                   f"<td>{_e(reason.get(k, ''))}</td></tr>" for k, v in sorted(source.items()))
    return ("<section id='provenance'><h2>Provenance of the model's values</h2><table><tr><th>value</th>"
            f"<th>source</th><th>how / why</th></tr>{rows}</table></section>")


def render_whatif_html(res, rows, varied: str | None, *, path: Path, current: float | None = None,  # noqa: ANN001 - an Analysis and the what-if rows; their modules are imported lazily
                       source: dict | None = None, reason: dict | None = None, model_path: str = "") -> Path:
    """Write the what-if page.

    ``rows`` = [(value, [f_mech1, f_mech2, f_int1, f_int2], window, is_current, stand-in marks), ...]
    (the last two optional); ``current`` is the model's value of the varied parameter.
    """
    source, reason = source or {}, reason or {}
    applied = ", ".join(f"{k} = {v:g}" for k, v in res.changes.items())
    from rigid.report.html import CSP_META

    parts = ["<!doctype html><html lang='en'><head><meta charset='utf-8'>", CSP_META, "<title>rigid what-if</title>",
             f"<style>{_CSS}</style></head><body>",
             f"<h1>What if: {_e(applied or 'no change')}</h1>",
             f"<p class='meta'>model {_e(model_path)}</p>" if model_path else "",
             "<section id='applied'><h2>Applied changes (--set)</h2>"
             + ("<ul>" + "".join(f"<li>{_e(k)} = {v:g}" + (f" (was a stand-in: {_e(reason.get(k, ''))})"
                                                            if source.get(k) == "stand-in" else "") + "</li>"
                                 for k, v in res.changes.items()) + "</ul>" if res.changes else "<p>None.</p>")
             + "</section>",
             "<p>" + "<br>".join(_e(line.strip()) for line in res.window_lines()) + "</p>", _modes_table(res)]
    if rows:
        parts += [f"<section id='vary-section'><h2>Varying {_e(varied)}</h2>", _vary_table(rows, varied or ""),
                  _figure(rows, varied, current), "</section>"]
    parts += [_provenance_table(source, reason), "</body></html>"]
    write_text_atomic(Path(path), "\n".join(p for p in parts if p))
    return Path(path)

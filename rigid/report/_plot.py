"""The one plotter of rigid's figures: matplotlib drawn by its SVG backend, inline in HTML.

Every figure (the per-log report, the what-if page, the trend and fleet pages) is a
:class:`matplotlib.figure.Figure` on a :class:`~matplotlib.backends.backend_svg.FigureCanvasSVG`
(no pyplot; rc settings only inside :func:`svg`'s ``rc_context``).  :func:`svg` gives one
``<svg>`` element: text stays text (``svg.fonttype = "none"``: searchable), ids are fixed
(``svg.hashsalt`` the figure's id, no date, the group counters dropped), so the same input gives
the same bytes.  A line with more points than its axes is wide in pixels is first reduced to
the minimum and the maximum per pixel column (:func:`reduce_minmax`): a long log's figure stays
small and keeps its envelope.  The figures plot their long lines with :func:`plot_reduced`, which
reduces them the same way (on a grid finer than the pixels) before matplotlib sees them.
"""

from __future__ import annotations

import contextlib
import gc
import html
import io
import math
import re
import weakref
from collections.abc import Iterator
from typing import Any

import numpy as np
from matplotlib import rc_context, ticker
from matplotlib.axes import Axes
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.figure import Figure

__all__ = ["new_figure", "style", "log_axis", "reduce_minmax", "plot_reduced", "finish", "svg", "paused_gc", "text",
           "plain", "CYCLE", "DPI"]

#: colours of series without a meaning of their own (matplotlib's default cycle)
CYCLE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
         "#17becf")
DPI = 100  # px per inch: the report's figures are 1100 px wide (legible at laptop width)
#: fixed margins [px]: left (tick labels + axis label), right, top (title), bottom (x label), gap
_MARGIN = {"left": 100.0, "right": 25.0, "top": 42.0, "bottom": 62.0, "gap": 55.0}
_RC: dict[Any, Any] = {"svg.fonttype": "none", "text.parse_math": False,
                       "font.sans-serif": ["DejaVu Sans", "Arial", "Helvetica"]}
_NO_METADATA = {"Date": None, "Creator": None, "Format": None, "Type": None}
_GROUP_ID = re.compile(r' id="[A-Za-z][\w.]*_\d+"')  # matplotlib's per-renderer counters: never referenced
_BETWEEN_TAGS = re.compile(r">\s+<")
_NO_ROTATION = re.compile(r' transform="rotate\(-0 [^)]*\)"')
_G_TAG = re.compile(r"(<g>|<g [^>]*>|</g>)")
_BAD_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f\ud800-\udfff\ufffe\uffff]")
#: the axes :func:`style` was asked to give a legend: :func:`finish` makes it, once every line is drawn
_WANTS_LEGEND: "weakref.WeakSet[Axes]" = weakref.WeakSet()


@contextlib.contextmanager
def paused_gc() -> Iterator[None]:
    """Python's cycle collector paused while figures are made and drawn (reference counting
    still frees what it can; the figures' own cycles are collected after).

    A figure is thousands of small artists, transforms and dicts: their allocations set off the
    collector, and each of its full passes walks every object alive - after an analysis, mostly
    the analysis' own, none of them garbage.  A pass that is already paused stays paused.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def text(x: Any) -> str:
    """``x`` as text safe in HTML and XML: escaped, characters XML forbids replaced by U+FFFD."""
    return _BAD_XML.sub("\ufffd", html.escape(str(x), quote=True))


def plain(s: str) -> str:
    """A text for matplotlib: characters XML forbids replaced by U+FFFD (drawn with ``parse_math``
    off, so a ``$`` from a log's name stays a dollar sign)."""
    return _BAD_XML.sub("\ufffd", s)


def new_figure(n_rows: int, height_in: float, *, sharex: bool = True, right_px: float | None = None,
               width_in: float = 11.0, margins: dict[str, float] | None = None) -> tuple[Figure, list[Axes]]:
    """A figure ``width_in`` x 100 px wide with ``n_rows`` stacked axes, ``height_in`` x 100 px high,
    fixed margins (``right_px`` widens the right one, room for a colour bar)."""
    m = dict(_MARGIN, **(margins or {}))
    fig = Figure(figsize=(width_in, height_in), dpi=DPI)
    FigureCanvasSVG(fig)
    w, h = width_in * DPI, height_in * DPI
    ax_h = max((h - m["top"] - m["bottom"] - (n_rows - 1) * m["gap"]) / n_rows, 30.0)
    axes = fig.subplots(n_rows, 1, sharex=sharex, squeeze=False, gridspec_kw={
        "left": m["left"] / w, "right": 1.0 - (m["right"] if right_px is None else right_px) / w,
        "top": 1.0 - m["top"] / h, "bottom": m["bottom"] / h, "hspace": m["gap"] / ax_h})[:, 0]
    for ax in axes:
        ax.grid(True, color="#e1e1e1")
        ax.set_axisbelow(True)
        ax.tick_params(labelsize=11)
        ax.ticklabel_format(useOffset=False)
        ax.set_title("", y=1.0, pad=5.0)                 # a fixed place: no search for a free one
    return fig, list(axes)


def style(ax: Axes, *, xlabel: str | None = None, ylabel: str | None = None, title: str | None = None,
          legend: bool = False, fontsize: float = 12.0) -> None:
    """Labels with units, a left-aligned title, a legend (made by :func:`finish`, with every
    labelled line drawn by then, where it hides the least)."""
    if xlabel:
        ax.set_xlabel(plain(xlabel), fontsize=fontsize, parse_math=False)
    if ylabel:
        ax.set_ylabel(plain(ylabel), fontsize=fontsize, parse_math=False)
    if title:
        ax.set_title(plain(title), loc="left", fontsize=fontsize + 1, parse_math=False, y=1.0, pad=fontsize / 2.4)
    if legend:
        _WANTS_LEGEND.add(ax)


class _LogTicks(ticker.LogLocator):
    """Ticks at the decades, and at 2 and 5 times each when fewer than four decades are shown."""

    def tick_values(self, vmin: float, vmax: float) -> Any:
        few = vmin > 0 and vmax > 0 and abs(math.log10(vmax / vmin)) < 4
        self.set_params(subs=(1.0, 2.0, 5.0) if few else None)
        return super().tick_values(vmin, vmax)


def log_axis(ax: Axes, which: str = "x") -> None:
    """A logarithmic axis labelled in plain numbers (0.5, 1, 2, 5, 10, ...)."""
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis = ax.xaxis if which == "x" else ax.yaxis
    axis.set_major_locator(_LogTicks())
    axis.set_major_formatter(ticker.StrMethodFormatter("{x:g}"))
    axis.set_minor_locator(ticker.NullLocator())


def reduce_minmax(px: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The indices of the points to draw of a line at pixel columns ``floor(px)``.

    Consecutive points in one column and one unbroken run (a NaN breaks the line) are reduced to
    the run's minimum and maximum of ``y``, in the order they occur (one point when they
    coincide), so the drawn line still reaches every peak and trough; of a run of NaNs the first
    is kept (the break).
    """
    px, y = np.asarray(px, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(px) & np.isfinite(y)
    if y.size == 0:
        return np.arange(0)
    col = np.floor(np.where(ok, px, 0.0))
    new = np.r_[True, (col[1:] != col[:-1]) | ~ok[1:] | ~ok[:-1]]   # a bad point is a segment of its own
    seg = np.cumsum(new) - 1
    order = np.lexsort((np.arange(y.size), np.where(ok, y, 0.0), seg))  # by segment, value, position
    first = np.flatnonzero(np.r_[True, np.diff(seg[order]) != 0])
    last = np.r_[first[1:] - 1, y.size - 1]
    keep = np.unique(np.r_[order[first], order[last]])
    out: np.ndarray = keep[ok[keep] | np.r_[True, ok[:-1]][keep]]    # one NaN per gap
    return out


#: columns per pixel of the reduction before plotting: finer than the pixels, since the axes' final
#: limits (margins, other artists) are not known yet; :func:`svg` reduces to the pixels after
FINE = 8


def plot_reduced(ax: Axes, x: Any, y: Any, *args: Any, **kw: Any) -> list[Any]:
    """``ax.plot(x, y, ...)`` of a line reduced first (:func:`reduce_minmax`) to :data:`FINE`
    columns per pixel of the axes' width over the span of ``x`` (in the axes' x scale, linear
    or logarithmic): a long log's line is never handed to matplotlib whole.  A line no longer
    than twice the axes' width is plotted as it is, as :func:`svg` would leave it."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    width = ax.bbox.width
    if x.ndim == 1 and x.shape == y.shape and x.size > 2 * width + 2:
        u = np.log10(np.where(x > 0, x, np.nan)) if ax.get_xscale() == "log" else x
        fin = np.isfinite(u)
        if fin.any():
            lo, hi = float(np.min(u[fin])), float(np.max(u[fin]))
            px = (u - lo) / (hi - lo or 1.0) * width * FINE
            keep = reduce_minmax(px, y)
            x, y = x[keep], y[keep]
    lines: list[Any] = ax.plot(x, y, *args, **kw)
    return lines


def _decimate(fig: Figure) -> None:
    """Reduce every line longer than twice its axes' width in pixels (:func:`reduce_minmax`)."""
    for ax in fig.axes:
        ax.get_xlim()                                   # the limits from all the data, before reducing
        width = ax.bbox.width
        for line in ax.get_lines():
            x, y = np.asarray(line.get_xydata(), dtype=float).T  # in the axes' units (dates as numbers)
            if x.size > 2 * width + 2:
                px = ax.get_xaxis_transform().transform(np.column_stack([x, np.zeros_like(x)]))[:, 0]
                keep = reduce_minmax(px, y)
                line.set_data(x[keep], y[keep])


def _compact(body: str) -> str:
    """matplotlib's SVG body without its line breaks, indentation, counter ids, zero rotations and
    the groups left bare by dropping those ids (a bare ``<g>`` changes nothing)."""
    body = _BETWEEN_TAGS.sub("><", _GROUP_ID.sub("", body.replace(" \n", " ").replace("\n", "")))
    body = _NO_ROTATION.sub("", body)
    out, bare = [], []
    for part in _G_TAG.split(body):
        if part == "<g>" or part.startswith("<g "):
            bare.append(part == "<g>")
            if part == "<g>":
                continue
        elif part == "</g>" and bare.pop():
            continue
        out.append(part)
    return "".join(out)


def finish(fig: Figure) -> None:
    """The figure made ready to draw: its long lines reduced to its pixels (:func:`reduce_minmax`)
    and the legends :func:`style` asked for (or an axes already has) made from every labelled
    line, where they cover the least; an axes with nothing labelled gets none."""
    _decimate(fig)
    with rc_context(_RC):
        for ax in fig.axes:
            legend = ax.get_legend()
            if legend is None and ax not in _WANTS_LEGEND:
                continue
            if not ax.get_legend_handles_labels()[0]:    # nothing labelled (e.g. every line off the plot)
                if legend is not None:
                    legend.remove()
                continue
            for t in ax.legend(fontsize=10, loc="best", framealpha=0.85).get_texts():  # the least covered place
                t.set_text(plain(t.get_text()))
            _WANTS_LEGEND.discard(ax)


def svg(fig: Figure, fig_id: str, label: str, *, standalone: bool = False, sized: bool = False) -> str:
    """The figure (:func:`finish`-ed) as one ``<svg>`` element with id ``fig_id`` (unique on its
    page) and accessible name ``label`` (``<title>`` and ``aria-label``); ``standalone``: an SVG
    file (XML declaration, size in pt, namespaces); ``sized``: its size in CSS pixels (else it
    takes the width the page gives it).  Inline in HTML it needs no namespace: the HTML parser
    gives ``<svg>`` its own."""
    finish(fig)
    buf = io.StringIO()
    with rc_context({**_RC, "svg.hashsalt": fig_id}):
        fig.savefig(buf, format="svg", metadata=_NO_METADATA)
    body = _compact(buf.getvalue().split("<svg ", 1)[1].split(">", 1)[1])
    w, h = (round(v * 72) for v in fig.get_size_inches())
    px = [round(v * DPI) for v in fig.get_size_inches()]
    head = (f'<?xml version="1.0" encoding="utf-8"?>\n<svg width="{w}pt" height="{h}pt" ' if standalone else
            f'<svg width="{px[0]}" height="{px[1]}" ' if sized else "<svg ")
    ns = ' xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink"' if standalone else ""
    return (f'{head}id="{text(fig_id)}" class="figure" role="img" aria-label="{text(label)}" viewBox="0 0 {w} {h}"'
            f'{ns}>\n<title>{text(label)}</title>{body}')

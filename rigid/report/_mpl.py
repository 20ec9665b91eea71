"""A :class:`rigid.report._svg.Chart` replayed onto matplotlib, for PNG files only
(``rigid analyze --figures DIR``, the default ``--figure-format png``).

The HTML report and SVG files do not use matplotlib; this module imports it when called.
The same ranges and ticks as the SVG (:meth:`Chart.scales`, :func:`nice_ticks`,
:func:`log_ticks`) so both pictures agree.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from rigid.report._svg import FONT_PX, PT, Axes, Chart, log_ticks, nice_ticks, tick_label, viridis

__all__ = ["to_png"]


def _ls(ls: Any) -> Any:
    return "none" if ls == "none" else ls


def _replay(a: Any, kind: str, o: dict) -> None:
    if kind == "line":
        a.plot(o["x"], o["y"], color=o["color"], lw=o["lw"], ls=_ls(o["ls"]), marker=o["marker"], label=o["label"])
    elif kind == "fill":
        a.fill_between(o["x"], o["lo"], o["hi"], color=o["color"], alpha=o["alpha"], lw=0, label=o["label"])
    elif kind in ("vline", "hline"):
        (a.axvline if kind == "vline" else a.axhline)(o["v"], color=o["color"], lw=o["lw"], ls=_ls(o["ls"]),
                                                      label=o["label"])
    elif kind in ("vspan", "hspan"):
        (a.axvspan if kind == "vspan" else a.axhspan)(o["a"], o["b"], color=o["color"], alpha=o["alpha"], lw=0,
                                                      label=o["label"])
    elif kind == "bars":
        a.bar(o["x"], o["y"], width=o["width"], color=o["color"], label=o["label"])
    elif kind == "image":
        a.imshow(o["rgb"], origin="lower", aspect="auto", interpolation="nearest", extent=o["extent"])


def _axis(a: Any, which: str, lim: tuple[float, float], log: bool, n: int, labels: bool) -> None:
    (a.set_xscale if which == "x" else a.set_yscale)("log" if log else "linear")
    (a.set_xlim if which == "x" else a.set_ylim)(*lim)
    ticks = log_ticks(*lim) if log else nice_ticks(*lim, n)
    axis = a.xaxis if which == "x" else a.yaxis
    axis.set_ticks(ticks, [tick_label(v, ticks, log) for v in ticks] if labels else [""] * len(ticks))
    axis.set_ticks([], minor=True)


def _panel(fig: Any, chart: Chart, ax: Axes) -> None:
    x, y, w, h = ax.box
    W, H = chart.width, chart.height
    a = fig.add_axes((x / W, 1.0 - (y + h) / H, w / W, h / H))
    for kind, o in ax.ops:
        _replay(a, kind, o)
    sx, sy = chart.scales(ax)
    _axis(a, "x", (sx.lo, sx.hi), ax.xlog, max(4, int(w / 80)), ax.show_xticklabels)
    if ax.xticks is not None:  # a broken axis: its own ticks
        a.xaxis.set_ticks([v for v, _ in ax.xticks],
                          [lb for _, lb in ax.xticks] if ax.show_xticklabels else [""] * len(ax.xticks))
    _axis(a, "y", (sy.lo, sy.hi), ax.ylog, max(4, int(h / 30)), True)
    a.tick_params(labelsize=FONT_PX["tick"] / PT)
    if ax.grid:  # (a.grid(False, color=...) would switch the grid on)
        a.grid(True, color="#e1e1e1")
    a.set_axisbelow(True)
    if ax.title:
        a.set_title(ax.title, fontsize=FONT_PX["title"] / PT, loc="left", y=1.0, pad=5.0)
    if ax.xlabel:
        a.set_xlabel(ax.xlabel, fontsize=FONT_PX["label"] / PT)
    if ax.ylabel:
        a.set_ylabel(ax.ylabel, fontsize=FONT_PX["label"] / PT)
    if ax.note:
        a.text(0.995, 0.03, ax.note, transform=a.transAxes, ha="right", va="bottom", color="#555555",
               fontsize=FONT_PX["legend"] / PT, bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
    if ax.legend and a.get_legend_handles_labels()[0]:
        a.legend(fontsize=FONT_PX["legend"] / PT, loc="best", framealpha=0.85)
    if ax.colorbar:
        cb = ax.colorbar
        c = fig.add_axes(((x + w + 12) / W, 1.0 - (y + h) / H, 18 / W, h / H))
        c.imshow(viridis(np.linspace(0.0, 1.0, 256))[:, None, :], origin="lower", aspect="auto",
                 extent=(0, 1, cb["vmin"], cb["vmax"]))
        c.set_xticks([])
        c.yaxis.tick_right()
        c.yaxis.set_label_position("right")
        c.set_ylabel(cb["label"], fontsize=FONT_PX["label"] / PT)
        c.tick_params(labelsize=FONT_PX["tick"] / PT)


def to_png(chart: Chart) -> bytes:
    """The chart as PNG bytes, drawn by matplotlib (no pyplot, no global state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(chart.width / 100.0, chart.height / 100.0), dpi=100)
    FigureCanvasAgg(fig)
    for ax in chart.axes:
        _panel(fig, chart, ax)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    return buf.getvalue()

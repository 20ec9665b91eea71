"""Plot helpers: object-oriented matplotlib (``Figure`` + ``FigureCanvasAgg``, no pyplot and no
global rc changes, so rendering is thread-safe), PNG output, min/max decimation, styling."""

from __future__ import annotations

import io
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["new_figure", "to_png", "envelope", "style", "shade", "mode_lines", "SEVERITY_COLOR",
           "SIDE_COLOR", "FONT", "off_plot", "log_axis"]

FONT = {"label": 12, "tick": 11, "legend": 10, "title": 13}
SEVERITY_COLOR = {"info": "#2ca02c", "warning": "#ff9f1c", "danger": "#d62728"}
SIDE_COLOR = {"left": "#1f77b4", "right": "#d62728", "single": "#1f77b4", "both": "#444444"}
WIDTH_IN, DPI = 11.0, 100  # 1100 px: legible at laptop width


#: fixed margins [in]: left (tick labels + axis label), right, top (title), bottom (x label),
#: and the gap between stacked axes (room for a title or x tick labels)
MARGIN_IN = {"left": 1.0, "right": 0.25, "top": 0.42, "bottom": 0.62, "gap": 0.55}


_POOL = threading.local()  # per thread: {(n_rows, height, sharex): [figure, ...]} drawn and reusable


def new_figure(n_rows: int, height_in: float, *, sharex: bool = True) -> tuple[Figure, Any]:
    """A figure 1100 px wide with ``n_rows`` stacked axes (an array of axes).

    Fixed margins (:data:`MARGIN_IN`), not matplotlib's constrained layout: the layout solver
    measured every tick label of every axes twice per figure and took about half of the
    report's drawing time (profiled on a 60-s log); the labels here have known, short formats,
    so fixed margins in inches fit them at any figure height.

    A figure rendered by :func:`to_png` is kept (per thread) and handed out again, emptied, for
    the next figure of the same shape: building the axes and their tick artists was another
    third of the drawing time, and a batch draws the same figures for every log.  The emptied
    figure renders exactly as a new one (``tests/report/test_plot_reuse.py``).
    """
    key = (int(n_rows), float(height_in), bool(sharex))
    pool = getattr(_POOL, "figs", None)
    if pool and pool.get(key):
        fig = pool[key].pop()
        axes = np.array(fig.axes)
        for ax in axes:
            _empty(ax)
        return fig, axes
    fig = Figure(figsize=(WIDTH_IN, height_in), dpi=DPI)
    FigureCanvasAgg(fig)
    m = MARGIN_IN
    ax_h = max((height_in - m["top"] - m["bottom"] - (n_rows - 1) * m["gap"]) / n_rows, 0.3)
    fig.subplots_adjust(left=m["left"] / WIDTH_IN, right=1.0 - m["right"] / WIDTH_IN,
                        top=1.0 - m["top"] / height_in, bottom=m["bottom"] / height_in,
                        hspace=m["gap"] / ax_h)
    axes = fig.subplots(n_rows, 1, sharex=sharex, squeeze=False)[:, 0]
    fig._rigid_key = key  # type: ignore[attr-defined]
    return fig, axes


def _empty(ax: Any) -> None:
    """Remove what a figure function drew on ``ax`` and restore the axes' defaults."""
    for art in (*ax.lines, *ax.collections, *ax.patches, *ax.texts, *ax.images, *ax.artists, *ax.tables):
        art.remove()
    if ax.legend_ is not None:
        ax.legend_.remove()
    for loc in ("left", "center", "right"):
        ax.set_title("", loc=loc)
    ax.set_xlabel("")
    ax.set_ylabel("")
    ax.set_xscale("linear")
    ax.set_yscale("linear")
    ax.grid(False)
    ax.ignore_existing_data_limits = True
    ax.relim()
    ax.set_autoscalex_on(True)
    ax.set_autoscaley_on(True)
    ax.autoscale_view()


def _release(fig: Figure) -> None:
    """Keep a rendered figure for reuse (only as built: no colorbar or other extra axes)."""
    key = getattr(fig, "_rigid_key", None)
    if key is None or len(fig.axes) != key[0]:
        return
    pool = getattr(_POOL, "figs", None)
    if pool is None:
        pool = _POOL.figs = {}
    lst = pool.setdefault(key, [])
    if len(lst) < 2 and all(f is not fig for f in lst):
        lst.append(fig)


def to_png(fig: Figure) -> bytes:
    """Render ``fig`` as PNG bytes (the figure is then reused by :func:`new_figure`)."""
    buf = io.BytesIO()
    fig.canvas.print_png(buf)
    _release(fig)
    return buf.getvalue()


def envelope(t: npt.ArrayLike, y: npt.ArrayLike, n_bins: int = 1500) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Min/max envelope of ``y`` in ``n_bins`` time bins: ``(t_bin, y_min, y_max)``.

    Short signals (fewer than ``2 n_bins`` samples) come back unchanged (min = max = y).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.size < 2 * n_bins:
        return t, y, y
    k = y.size // n_bins
    m = k * n_bins
    yy = y[:m].reshape(n_bins, k)
    return t[:m].reshape(n_bins, k)[:, k // 2], np.nanmin(yy, axis=1), np.nanmax(yy, axis=1)


def style(ax: Any, *, xlabel: str | None = None, ylabel: str | None = None, title: str | None = None,
          legend: bool = False) -> None:
    """Readable fonts (>= 10 pt), grid, labels with units."""
    ax.tick_params(labelsize=FONT["tick"])
    ax.grid(True, alpha=0.3)
    if xlabel:
        ax.set_xlabel(xlabel, fontsize=FONT["label"])
    if ylabel:
        ax.set_ylabel(ylabel, fontsize=FONT["label"])
    if title:  # y given: matplotlib then skips measuring the axes to place the title
        ax.set_title(title, fontsize=FONT["title"], loc="left", y=1.0, pad=5.0)
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=FONT["legend"], loc="best", framealpha=0.85)


def shade(ax: Any, spans: Sequence[tuple[float, float, str]]) -> None:
    """Shade ``(x0, x1, severity)`` spans."""
    for x0, x1, sev in spans:
        ax.axvspan(x0, x1, color=SEVERITY_COLOR.get(sev, "#999999"), alpha=0.15, lw=0)


def mode_lines(ax: Any, modes: Sequence[tuple[str, float]], lo: float, hi: float, *, label: bool = True,
               horizontal: bool = False, color: str | None = None) -> list[str]:
    """Dashed lines at the modes inside ``[lo, hi]``; returns the names of those outside."""
    outside = []
    for name, f in modes:
        if not lo <= f <= hi:
            outside.append(f"{name} {f:.2f} Hz")
            continue
        c = color or ("#7b2cbf" if "mechanical" in name else "#008080")
        kw = dict(color=c, ls="--" if name.startswith("1st") else (0, (1, 1.5)), lw=1.5, label=f"{name} {f:.2f} Hz" if label else None)
        (ax.axhline if horizontal else ax.axvline)(f, **kw)
    return outside


def off_plot(ax: Any, names: Sequence[str]) -> None:
    """Note the modes outside the plotted range in the axes' lower right corner."""
    if names:
        ax.text(0.995, 0.03, "off the plot: " + ", ".join(names), transform=ax.transAxes, ha="right",
                va="bottom", fontsize=FONT["legend"], color="#555555",
                bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})


def log_axis(ax: Any, which: str = "x") -> None:
    """A logarithmic axis with labelled ticks at 1, 2 and 5 per decade and no minor ticks.

    matplotlib's default log axis draws eight unlabelled minor ticks per decade; each tick is
    a set of artists (two tick marks, a grid line, two labels) built anew for every figure,
    and on the three-panel FRF they took a third of its drawing time (profiled).
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0), numticks=12))
    axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    axis.set_minor_locator(NullLocator())

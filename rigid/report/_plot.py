"""Plot helpers of the report's figures: the figure frame (:class:`rigid.report._svg.Chart`,
hand-written SVG, no matplotlib), styling, flagged-band shading, mode lines, log axes."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rigid.report._svg import Axes, Chart

__all__ = ["new_figure", "style", "shade", "mode_lines", "SEVERITY_COLOR", "SIDE_COLOR", "off_plot", "log_axis",
           "DPI", "CYCLE"]

SEVERITY_COLOR = {"info": "#2ca02c", "warning": "#ff9f1c", "danger": "#d62728"}
SIDE_COLOR = {"left": "#1f77b4", "right": "#d62728", "single": "#1f77b4", "both": "#444444"}
#: colours of series without a meaning of their own (matplotlib's default cycle)
CYCLE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
         "#17becf")
DPI = 100  # px per inch of the figure heights below (1100 px wide: legible at laptop width)


def new_figure(n_rows: int, height_in: float, *, sharex: bool = True, right_px: float | None = None
               ) -> tuple[Chart, list[Axes]]:
    """A figure 1100 px wide with ``n_rows`` stacked axes, ``height_in`` x 100 px high."""
    fig = Chart(n_rows, height_in * DPI, sharex=sharex, right_px=right_px)
    return fig, fig.axes


def style(ax: Axes, *, xlabel: str | None = None, ylabel: str | None = None, title: str | None = None,
          legend: bool = False) -> None:
    """Labels with units, a left-aligned title, a legend (placed where it hides the fewest points)."""
    if xlabel:
        ax.xlabel = xlabel
    if ylabel:
        ax.ylabel = ylabel
    if title:
        ax.title = title
    ax.legend = ax.legend or legend


def shade(ax: Axes, spans: Sequence[tuple[float, float, str]]) -> None:
    """Shade ``(x0, x1, severity)`` spans."""
    for x0, x1, sev in spans:
        ax.vspan(x0, x1, color=SEVERITY_COLOR.get(sev, "#999999"), alpha=0.15)


def mode_lines(ax: Axes, modes: Sequence[tuple[str, float]], lo: float, hi: float, *, label: bool = True,
               horizontal: bool = False, color: str | None = None) -> list[str]:
    """Dashed lines at the modes inside ``[lo, hi]``; returns the names of those outside."""
    outside = []
    for name, f in modes:
        if not lo <= f <= hi:
            outside.append(f"{name} {f:.2f} Hz")
            continue
        c = color or ("#7b2cbf" if "mechanical" in name else "#008080")
        ls: Any = "--" if name.startswith("1st") else (0, (1, 1.5))
        (ax.hline if horizontal else ax.vline)(f, color=c, ls=ls, lw=1.5, label=f"{name} {f:.2f} Hz" if label else None)
    return outside


def off_plot(ax: Axes, names: Sequence[str]) -> None:
    """Note the modes outside the plotted range in the axes' lower right corner."""
    if names:
        ax.note = "off the plot: " + ", ".join(names)


def log_axis(ax: Axes, which: str = "x") -> None:
    """A logarithmic axis (ticks at the decades, and at 2 and 5 when few decades are shown)."""
    if which == "x":
        ax.xlog = True
    else:
        ax.ylog = True

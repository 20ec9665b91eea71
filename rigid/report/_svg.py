"""Line plots as hand-written SVG: the report's figures without matplotlib.

A :class:`Chart` is a stack of :class:`Axes` that record what is drawn on them (lines, bands,
spans, reference lines, bars, one raster image, an off-plot note) in data coordinates;
:meth:`Chart.svg` turns the record into one ``<svg>`` element: axes with "nice" ticks (1, 2 or
5 times a power of ten; decades, and 2 and 5 within them when few, on a logarithmic axis),
labels with units, title, legend, the data reduced to the pixel resolution first
(:func:`reduce_minmax`: per pixel column the minimum and the maximum, so no peak is lost).

The output is deterministic (fixed formats, no time stamp, no random id) and every text is
escaped.  An image (the spectrogram) is embedded as a PNG ``data:`` URI written here
(:func:`png_rgb`), so nothing is loaded from outside.  The same record can be replayed onto
matplotlib for PNG files (:mod:`rigid.report._mpl`).
"""

from __future__ import annotations

import base64
import html
import math
import re
import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Chart", "Axes", "reduce_minmax", "nice_ticks", "log_ticks", "png_rgb", "viridis", "WIDTH_PX",
           "PT", "FONT_PX", "text"]

WIDTH_PX = 1100
PT = 100.0 / 72.0  # px per point (the figures were drawn at 100 dpi)
#: font sizes [px] (11-13 pt at 100 dpi, as the matplotlib figures had)
FONT_PX = {"label": 16.7, "tick": 15.3, "legend": 13.9, "title": 18.1}
#: fixed margins [px]: left (tick labels + axis label), right, top (title), bottom (x label), gap
MARGIN_PX = {"left": 100.0, "right": 25.0, "top": 42.0, "bottom": 62.0, "gap": 55.0}
_CHAR_W = 0.56  # mean glyph width of a sans-serif font, in font sizes (for legend boxes)
_DASH = {"-": None, "none": None, "--": (3.7, 1.6), ":": (1.0, 1.65), "-.": (6.4, 1.6, 1.0, 1.6)}
_BAD_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f\ud800-\udfff\ufffe\uffff]")
_VIRIDIS = (0x440154, 0x48186A, 0x472D7B, 0x424086, 0x3B528B, 0x33638D, 0x2C728E, 0x26828E, 0x21918C,
            0x1FA088, 0x28AE80, 0x3FBC73, 0x5EC962, 0x84D44B, 0xADDC30, 0xD8E219, 0xFDE725)


def text(x: Any) -> str:
    """``x`` as text safe in HTML and XML: escaped, characters XML forbids replaced by U+FFFD."""
    return _BAD_XML.sub("\ufffd", html.escape(str(x), quote=True))


def _f(v: float) -> str:
    """A pixel coordinate: one decimal, no ``-0.0``."""
    s = f"{v:.1f}"
    return "0.0" if s == "-0.0" else s


# --------------------------------------------------------------------------- data reduction

def reduce_minmax(px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reduce a polyline in pixel coordinates to at most two points per pixel column.

    Consecutive points in the same column (``floor(px)``) and the same unbroken run (a NaN in
    ``py`` or ``px`` breaks the line) become the run's minimum and maximum of ``py``, in the
    order they occur (one point when they coincide); so the drawn line reaches every peak and
    trough the samples have.

    Returns
    -------
    (x, y, start)
        The kept points and a flag per point: True where a new run (a ``M`` move) begins.
    """
    px = np.asarray(px, dtype=float)
    py = np.asarray(py, dtype=float)
    ok = np.isfinite(px) & np.isfinite(py)
    if not ok.any():
        return np.empty(0), np.empty(0), np.empty(0, dtype=bool)
    idx = np.flatnonzero(ok)
    run = np.cumsum(np.r_[True, np.diff(idx) > 1])          # a gap (NaN) starts a new run
    x, y = px[idx], py[idx]
    col = np.floor(x)
    new = np.r_[True, (np.diff(col) != 0) | (np.diff(run) != 0)]
    seg = np.cumsum(new) - 1
    n_seg = int(seg[-1]) + 1
    if n_seg == x.size:                                      # already one point per column
        return x, y, np.r_[True, np.diff(run) != 0]
    order = np.lexsort((np.arange(x.size), y, seg))          # by segment, then value, then position
    first = np.flatnonzero(np.r_[True, np.diff(seg[order]) != 0])
    last = np.r_[first[1:] - 1, x.size - 1]
    i_min, i_max = order[first], order[last]
    a, b = np.minimum(i_min, i_max), np.maximum(i_min, i_max)
    keep = np.stack([a, b], axis=1).ravel()
    dup = np.r_[False, keep[1:] == keep[:-1]]
    keep = keep[~dup]
    seg_run = run[keep]
    start = np.r_[True, seg_run[1:] != seg_run[:-1]]
    return x[keep], y[keep], start


# --------------------------------------------------------------------------- ticks

def nice_ticks(lo: float, hi: float, n: int = 6) -> list[float]:
    """At most ``n`` (at least 2) ticks in ``[lo, hi]``, the most that fit, at the multiples of
    a step of 1, 2 or 5 times a power of ten."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return [lo] if math.isfinite(lo) else []
    n = max(int(n), 2)
    mag = 10.0 ** math.floor(math.log10((hi - lo) / n))
    step = next(m * mag for m in (1.0, 2.0, 5.0, 10.0, 20.0)
                if math.floor(hi / (m * mag) + 1e-9) - math.ceil(lo / (m * mag) - 1e-9) + 1 <= n)
    k0, k1 = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
    return [round(k * step, 12) for k in range(k0, k1 + 1)]


def log_ticks(lo: float, hi: float) -> list[float]:
    """Ticks of a logarithmic axis over ``[lo, hi]`` (``0 < lo < hi``): every decade inside,
    and 2 and 5 times each decade as well when the range spans fewer than four decades
    (or every integer multiple when even that leaves fewer than two ticks)."""
    if not (lo > 0 and hi > lo and math.isfinite(hi)):
        return []
    e0, e1 = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
    decades = [10.0 ** e for e in range(e0, e1 + 1)]

    def inside(subs: Sequence[float]) -> list[float]:
        return [float(f"{d * s:.12g}") for d in decades for s in subs if lo * (1 - 1e-9) <= d * s <= hi * (1 + 1e-9)]

    ticks = inside((1.0,))
    if len(ticks) < 4:
        ticks = inside((1.0, 2.0, 5.0))
    if len(ticks) < 2:
        ticks = inside(tuple(float(i) for i in range(1, 10)))
    return ticks


def tick_label(v: float, ticks: Sequence[float], log: bool) -> str:
    """A tick's label: ``g`` format on a log axis, else as many decimals as the step needs."""
    if log or abs(v) >= 1e6 or (len(ticks) > 1 and abs(ticks[1] - ticks[0]) < 1e-4):
        s = f"{v:g}"
    else:
        step = abs(ticks[1] - ticks[0]) if len(ticks) > 1 else abs(v) or 1.0
        dec = max(0, -math.floor(math.log10(step) + 1e-9))
        s = f"{v:.{dec}f}"
    if s.startswith("-"):
        s = "0" if float(s) == 0 else "\u2212" + s[1:]
    return s


# --------------------------------------------------------------------------- raster image

def viridis(u: np.ndarray) -> np.ndarray:
    """Colours of ``u`` in [0, 1] on the viridis map (17 anchors, linear between): uint8 (..., 3)."""
    lut = np.array([[(c >> 16) & 255, (c >> 8) & 255, c & 255] for c in _VIRIDIS], dtype=float)
    pos = np.clip(np.nan_to_num(np.asarray(u, dtype=float), nan=0.0), 0.0, 1.0) * (len(_VIRIDIS) - 1)
    i = np.minimum(pos.astype(int), len(_VIRIDIS) - 2)
    w = (pos - i)[..., None]
    return np.round(lut[i] * (1 - w) + lut[i + 1] * w).astype(np.uint8)


def png_rgb(rgb: np.ndarray) -> bytes:
    """An 8-bit RGB image (rows top to bottom) as PNG bytes (deterministic: fixed compression)."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    h, w, _ = rgb.shape
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rgb.reshape(h, w * 3)], axis=1).tobytes()

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


# --------------------------------------------------------------------------- axes

@dataclass
class _Scale:
    lo: float
    hi: float
    log: bool
    p0: float  # pixel of lo
    p1: float  # pixel of hi

    def __call__(self, v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        if self.log:
            with np.errstate(divide="ignore", invalid="ignore"):
                v = np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), np.nan)
            a, b = math.log10(self.lo), math.log10(self.hi)
        else:
            a, b = self.lo, self.hi
        return self.p0 + (v - a) / (b - a) * (self.p1 - self.p0)


@dataclass
class Axes:
    """One panel: what was drawn on it (in data units) and how its axes look."""

    box: tuple[float, float, float, float]  # x, y, width, height [px]
    ops: list[tuple[str, dict]] = field(default_factory=list)
    xlabel: str = ""
    ylabel: str = ""
    title: str = ""
    xlog: bool = False
    ylog: bool = False
    xlim: tuple[float, float] | None = None
    ylim: tuple[float, float] | None = None
    legend: bool = False
    note: str = ""
    grid: bool = True
    show_xticklabels: bool = True
    colorbar: dict | None = None
    #: fixed x ticks ``((position, label), ...)`` in place of the automatic ones (a broken axis)
    xticks: tuple[tuple[float, str], ...] | None = None

    # drawing ----------------------------------------------------------------
    def plot(self, x: Any, y: Any, fmt: str = "", *, color: str, lw: float = 1.5, ls: Any = None,
             marker: str | None = None, label: str | None = None) -> None:
        """A line (``ls`` "-", "--", ":", "-.", or ``(0, (on, off))`` in line widths), optional
        markers "o" or "s" at the points; ``fmt`` as matplotlib's ("o-", ":", "s-", "o")."""
        if fmt:
            marker = marker or next((m for m in "os" if m in fmt), None)
            rest = fmt.replace("o", "").replace("s", "")
            ls = ls or (rest if rest else "none")
        ls = ls or "-"
        self.ops.append(("line", dict(x=np.asarray(x, float), y=np.asarray(y, float), color=color, lw=lw, ls=ls,
                                      marker=marker, label=label)))

    def fill_between(self, x: Any, lo: Any, hi: Any, *, color: str, alpha: float, label: str | None = None) -> None:
        """A band between ``lo`` and ``hi`` (not drawn where either is NaN)."""
        self.ops.append(("fill", dict(x=np.asarray(x, float), lo=np.asarray(lo, float), hi=np.asarray(hi, float),
                                      color=color, alpha=alpha, label=label)))

    def vline(self, x: float, *, color: str, lw: float = 1.5, ls: Any = "-", label: str | None = None) -> None:
        self.ops.append(("vline", dict(v=float(x), color=color, lw=lw, ls=ls, label=label)))

    def hline(self, y: float, *, color: str, lw: float = 1.5, ls: Any = "-", label: str | None = None) -> None:
        self.ops.append(("hline", dict(v=float(y), color=color, lw=lw, ls=ls, label=label)))

    def vspan(self, x0: float, x1: float, *, color: str, alpha: float, label: str | None = None) -> None:
        self.ops.append(("vspan", dict(a=float(x0), b=float(x1), color=color, alpha=alpha, label=label)))

    def hspan(self, y0: float, y1: float, *, color: str, alpha: float, label: str | None = None) -> None:
        self.ops.append(("hspan", dict(a=float(y0), b=float(y1), color=color, alpha=alpha, label=label)))

    def bars(self, x: Any, y: Any, *, width: float, color: str, label: str | None = None) -> None:
        """Vertical bars from 0 to ``y`` centred at ``x``, ``width`` wide (data units)."""
        self.ops.append(("bars", dict(x=np.asarray(x, float), y=np.asarray(y, float), width=float(width),
                                      color=color, label=label)))

    def image(self, rgb: np.ndarray, extent: tuple[float, float, float, float]) -> None:
        """An RGB image (first row at the bottom, as matplotlib's ``origin="lower"``) over
        ``extent = (x0, x1, y0, y1)``, drawn with square pixels (nearest neighbour)."""
        self.ops.append(("image", dict(rgb=np.asarray(rgb, np.uint8), extent=tuple(map(float, extent)))))

    # limits -----------------------------------------------------------------
    def data_range(self, axis: str) -> tuple[float, float] | None:
        """The range of the data drawn along ``axis`` ("x" or "y"), positive values only on a log axis."""
        log = self.xlog if axis == "x" else self.ylog
        vals: list[np.ndarray] = []
        for kind, o in self.ops:
            if kind == "line":
                vals.append(o[axis])
            elif kind == "fill":
                vals += [o["x"]] if axis == "x" else [o["lo"], o["hi"]]
            elif kind == "bars":
                vals += [o["x"] - o["width"] / 2, o["x"] + o["width"] / 2] if axis == "x" else [o["y"], np.zeros(1)]
            elif kind == "image":
                e = o["extent"]
                vals.append(np.array(e[:2] if axis == "x" else e[2:]))
            elif kind in ("vline", "vspan") and axis == "x" or kind in ("hline", "hspan") and axis == "y":
                vals.append(np.array([o["v"]] if "v" in o else [o["a"], o["b"]]))
        if not vals:
            return None
        v = np.concatenate([np.ravel(a) for a in vals])
        v = v[np.isfinite(v) & (v > 0 if log else True)]
        if v.size == 0:
            return None
        return float(v.min()), float(v.max())

    def _limits(self, axis: str) -> tuple[float, float]:
        lim = self.xlim if axis == "x" else self.ylim
        log = self.xlog if axis == "x" else self.ylog
        if lim is not None:
            return lim
        r = self.data_range(axis)
        tight = any(k == "image" for k, _ in self.ops)
        if r is None:
            return (1.0, 10.0) if log else (0.0, 1.0)
        lo, hi = r
        if log:
            a, b = math.log10(lo), math.log10(hi)
            if b - a < 1e-12:
                a, b = a - 0.5, b + 0.5
            m = 0.0 if tight else 0.05 * (b - a)
            return 10.0 ** (a - m), 10.0 ** (b + m)
        if hi - lo <= 1e-12 * max(abs(lo), abs(hi), 1e-300):
            d = 0.05 * abs(lo) if lo else 1.0
            return lo - d, hi + d
        m = 0.0 if tight else 0.05 * (hi - lo)
        return lo - m, hi + m


class Chart:
    """A figure ``WIDTH_PX`` wide of ``n_rows`` stacked axes, ``height_px`` high.

    With ``sharex`` the axes share the x range (the union of their data) and only the bottom
    one labels its ticks.  ``right_px`` widens the right margin (room for a colour bar).
    """

    def __init__(self, n_rows: int, height_px: float, *, sharex: bool = True, right_px: float | None = None) -> None:
        m = MARGIN_PX
        self.width, self.height, self.sharex = float(WIDTH_PX), float(height_px), sharex
        right = m["right"] if right_px is None else right_px
        ax_h = max((height_px - m["top"] - m["bottom"] - (n_rows - 1) * m["gap"]) / n_rows, 30.0)
        w = self.width - m["left"] - right
        self.axes = [Axes(box=(m["left"], m["top"] + i * (ax_h + m["gap"]), w, ax_h)) for i in range(n_rows)]
        if sharex:
            for a in self.axes[:-1]:
                a.show_xticklabels = False

    def __getitem__(self, i: int) -> Axes:
        return self.axes[i]

    def x_limits(self, ax: Axes) -> tuple[float, float]:
        """The x range of ``ax`` (the shared one with ``sharex``)."""
        if not self.sharex:
            return ax._limits("x")
        for a in self.axes:
            if a.xlim is not None:
                return a.xlim
        rs = [r for a in self.axes if (r := a.data_range("x")) is not None]
        if not rs:
            return ax._limits("x")
        probe = Axes(box=ax.box, xlog=ax.xlog, ops=[("line", dict(x=np.array([min(r[0] for r in rs),
                                                                            max(r[1] for r in rs)]),
                                                                y=np.zeros(2)))])
        probe.ops += [o for a in self.axes for o in a.ops if o[0] == "image"]
        return probe._limits("x")

    def scales(self, ax: Axes) -> tuple[_Scale, _Scale]:
        """Data-to-pixel maps of ``ax``: ``(x, y)``."""
        x, y, w, h = ax.box
        xl, yl = self.x_limits(ax), ax._limits("y")
        return _Scale(*xl, ax.xlog, x, x + w), _Scale(*yl, ax.ylog, y + h, y)

    def svg(self, fig_id: str, label: str, *, standalone: bool = False) -> str:
        """The chart as one ``<svg>`` element (``standalone``: an SVG file, with its namespace).

        ``fig_id`` is the element's id (and the prefix of its clip paths); ``label`` its
        accessible name (``<title>`` and ``aria-label``).
        """
        from rigid.report._svgdraw import draw_axes

        fid = text(fig_id)
        head = (('<?xml version="1.0" encoding="utf-8"?>\n<svg xmlns="http://www.w3.org/2000/svg" '
                 f'width="{self.width:.0f}" height="{self.height:.0f}" ') if standalone else "<svg ")
        out = [f'{head}id="{fid}" class="figure" role="img" aria-label="{text(label)}" '
               f'viewBox="0 0 {self.width:.0f} {self.height:.0f}" font-family="DejaVu Sans, Arial, sans-serif" '
               f'font-size="{FONT_PX["tick"]}" fill="#222">', f"<title>{text(label)}</title>",
               f'<rect width="{self.width:.0f}" height="{self.height:.0f}" fill="#ffffff"/>']
        for i, ax in enumerate(self.axes):
            out.append(draw_axes(self, ax, f"{fid}-a{i}"))
        out.append("</svg>")
        return "\n".join(out)


def dash_px(ls: Any, lw_px: float) -> str | None:
    """The ``stroke-dasharray`` of a line style, scaled by the line width as matplotlib does."""
    pat = _DASH.get(ls) if isinstance(ls, str) else (ls[1] if isinstance(ls, tuple) and len(ls) == 2 else ls)
    if not pat:
        return None
    return ",".join(_f(v * lw_px) for v in pat)


def image_uri(rgb: np.ndarray) -> str:
    """A ``data:`` URI of an RGB image."""
    return "data:image/png;base64," + base64.b64encode(png_rgb(rgb)).decode("ascii")

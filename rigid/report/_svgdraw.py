"""Drawing one :class:`rigid.report._svg.Axes` as SVG text (grid, ticks, data, labels, legend)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from rigid.report._svg import (FONT_PX, PT, _CHAR_W, _f, dash_px, image_uri, log_ticks, nice_ticks, reduce_minmax,
                               text, tick_label, viridis)

if TYPE_CHECKING:  # pragma: no cover
    from rigid.report._svg import Axes, Chart, _Scale

__all__ = ["draw_axes", "line_points"]

_LIM = 1e5  # pixel coordinates are clipped here (far outside any figure; keeps the numbers short)
_Pts = tuple[np.ndarray, np.ndarray, np.ndarray]  # pixel x, y and "a new run starts here"
_LEGEND_LOCS = ("upper right", "upper left", "lower left", "lower right", "center right", "center left",
                "upper center", "lower center")


def _path(x: np.ndarray, y: np.ndarray, start: np.ndarray) -> str:
    x = np.clip(x, -_LIM, _LIM)
    y = np.clip(y, -_LIM, _LIM)
    return "".join(("M" if s else "L") + _f(a) + " " + _f(b) for a, b, s in zip(x.tolist(), y.tolist(), start.tolist()))


def line_points(sx: "_Scale", sy: "_Scale", o: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pixel points of a line op after the per-column min/max reduction."""
    return reduce_minmax(sx(o["x"]), sy(o["y"]))


def _stroke(color: str, lw: float, ls: Any) -> str:
    lw_px = lw * PT
    d = dash_px(ls, lw_px)
    return (f'fill="none" stroke="{text(color)}" stroke-width="{_f(lw_px)}" stroke-linejoin="round"'
            + (f' stroke-dasharray="{d}"' if d else ""))


def _markers(x: np.ndarray, y: np.ndarray, marker: str, color: str) -> str:
    r = 3.0 * PT
    if marker == "s":
        d = "".join(f"M{_f(a - r)} {_f(b - r)}h{_f(2 * r)}v{_f(2 * r)}h{_f(-2 * r)}z" for a, b in zip(x.tolist(), y.tolist()))
    else:
        d = "".join(f"M{_f(a - r)} {_f(b)}a{_f(r)} {_f(r)} 0 1 0 {_f(2 * r)} 0a{_f(r)} {_f(r)} 0 1 0 {_f(-2 * r)} 0"
                    for a, b in zip(x.tolist(), y.tolist()))
    return f'<path d="{d}" fill="{text(color)}" stroke="none"/>'


def _fill(sx: "_Scale", sy: "_Scale", o: dict) -> tuple[str, np.ndarray, np.ndarray, np.ndarray]:
    px, lo, hi = sx(o["x"]), sy(o["lo"]), sy(o["hi"])
    ok = np.isfinite(px) & np.isfinite(lo) & np.isfinite(hi)
    idx = np.flatnonzero(ok)
    parts, xs, ys, sts = [], [], [], []
    if idx.size:
        for run in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1):
            x, a, b = px[run], lo[run], hi[run]
            col = np.floor(x)
            if np.unique(col).size < x.size:                  # per pixel column: the widest extent
                first = np.flatnonzero(np.r_[True, np.diff(col) != 0])
                x = x[first]
                a, b = np.minimum.reduceat(a, first), np.maximum.reduceat(b, first)
                lo_px, hi_px = np.maximum(a, b), np.minimum(a, b)   # pixel y grows downwards
                a, b = lo_px, hi_px
            xx, yy = np.r_[x, x[::-1]], np.r_[b, a[::-1]]
            st = np.zeros(xx.size, dtype=bool)
            st[0] = True
            parts.append(_path(xx, yy, st) + "Z")
            xs.append(xx)
            ys.append(yy)
            sts.append(st)
    el = (f'<path d="{"".join(parts)}" fill="{text(o["color"])}" fill-opacity="{o["alpha"]:.3g}" stroke="none"/>'
          if parts else "")
    if not xs:
        return el, np.empty(0), np.empty(0), np.empty(0, dtype=bool)
    return el, np.concatenate(xs), np.concatenate(ys), np.concatenate(sts)


def _op(chart: "Chart", ax: "Axes", sx: "_Scale", sy: "_Scale", kind: str, o: dict,
        pts: list[_Pts]) -> str:
    x0, y0, w, h = ax.box
    if kind == "line":
        x, y, st = line_points(sx, sy, o)
        pts.append((x, y, st))
        el = (f'<path d="{_path(x, y, st)}" {_stroke(o["color"], o["lw"], o["ls"])}/>'
              if x.size and o["ls"] != "none" else "")
        if o["marker"] and x.size:
            el += _markers(x, y, o["marker"], o["color"])
        return el
    if kind == "fill":
        el, x, y, st = _fill(sx, sy, o)
        pts.append((x, y, st))
        return el
    if kind in ("vline", "hline"):
        v = float((sx if kind == "vline" else sy)(np.array([o["v"]]))[0])
        if not math.isfinite(v):
            return ""
        d = f"M{_f(v)} {_f(y0)}V{_f(y0 + h)}" if kind == "vline" else f"M{_f(x0)} {_f(v)}H{_f(x0 + w)}"
        return f'<path d="{d}" {_stroke(o["color"], o["lw"], o["ls"])}/>'
    if kind in ("vspan", "hspan"):
        s = sx if kind == "vspan" else sy
        a, b = (float(v) for v in np.clip(np.nan_to_num(s(np.array([o["a"], o["b"]])), nan=-_LIM), -_LIM, _LIM))
        a, b = min(a, b), max(a, b)
        r = (a, y0, b - a, h) if kind == "vspan" else (x0, a, w, b - a)
        return (f'<rect x="{_f(r[0])}" y="{_f(r[1])}" width="{_f(r[2])}" height="{_f(r[3])}" '
                f'fill="{text(o["color"])}" fill-opacity="{o["alpha"]:.3g}"/>')
    if kind == "bars":
        xa, xb = sx(o["x"] - o["width"] / 2), sx(o["x"] + o["width"] / 2)
        ya, yb = sy(np.zeros_like(o["y"])), sy(o["y"])
        ok = np.isfinite(xa) & np.isfinite(xb) & np.isfinite(ya) & np.isfinite(yb)
        d = "".join(f"M{_f(a)} {_f(min(c, e))}H{_f(b)}V{_f(max(c, e))}H{_f(a)}Z"
                    for a, b, c, e in zip(xa[ok].tolist(), xb[ok].tolist(), ya[ok].tolist(), yb[ok].tolist()))
        xc = np.repeat(0.5 * (xa[ok] + xb[ok]), 2)
        pts.append((xc, np.stack([ya[ok], yb[ok]], axis=1).ravel(), np.arange(xc.size) % 2 == 0))
        return f'<path d="{d}" fill="{text(o["color"])}"/>' if d else ""
    if kind == "image":
        e = o["extent"]
        ix0, ix1 = (float(v) for v in sx(np.array(e[:2])))
        iy0, iy1 = (float(v) for v in sy(np.array(e[2:])))
        return (f'<image x="{_f(min(ix0, ix1))}" y="{_f(min(iy0, iy1))}" width="{_f(abs(ix1 - ix0))}" '
                f'height="{_f(abs(iy1 - iy0))}" preserveAspectRatio="none" style="image-rendering:pixelated" '
                f'href="{image_uri(o["rgb"][::-1])}"/>')
    raise ValueError(kind)  # pragma: no cover


def _ticks(s: "_Scale", n: int) -> list[float]:
    return log_ticks(s.lo, s.hi) if s.log else nice_ticks(s.lo, s.hi, n)


def _axis_lines(ax: "Axes", sx: "_Scale", sy: "_Scale") -> list[str]:
    x0, y0, w, h = ax.box
    out, grid = [], []
    xt = [v for v, _ in ax.xticks] if ax.xticks is not None else _ticks(sx, max(4, int(w / 80)))
    xl = [lb for _, lb in ax.xticks] if ax.xticks is not None else [tick_label(v, xt, sx.log) for v in xt]
    yt = _ticks(sy, max(4, int(h / 30)))
    fs = FONT_PX["tick"]
    marks = []
    for lb, p in zip(xl, sx(np.array(xt, dtype=float)).tolist() if xt else []):
        grid.append(f"M{_f(p)} {_f(y0)}V{_f(y0 + h)}")
        marks.append(f"M{_f(p)} {_f(y0 + h)}v5")
        if ax.show_xticklabels:
            out.append(f'<text x="{_f(p)}" y="{_f(y0 + h + 7 + fs * 0.8)}" text-anchor="middle">'
                       f"{text(lb)}</text>")
    for v, p in zip(yt, sy(np.array(yt, dtype=float)).tolist() if yt else []):
        grid.append(f"M{_f(x0)} {_f(p)}H{_f(x0 + w)}")
        marks.append(f"M{_f(x0)} {_f(p)}h-5")
        out.append(f'<text x="{_f(x0 - 8)}" y="{_f(p + fs * 0.35)}" text-anchor="end">'
                   f"{text(tick_label(v, yt, sy.log))}</text>")
    head = []
    if ax.grid and grid:
        head.append(f'<path d="{"".join(grid)}" stroke="#e1e1e1" stroke-width="1" fill="none"/>')
    head.append(f'<path d="{"".join(marks)}" stroke="#333" stroke-width="1" fill="none"/>' if marks else "")
    return head + out


def _labels(ax: "Axes") -> list[str]:
    x0, y0, w, h = ax.box
    out = []
    if ax.title:
        out.append(f'<text x="{_f(x0)}" y="{_f(y0 - 8)}" font-size="{FONT_PX["title"]}">{text(ax.title)}</text>')
    if ax.xlabel:
        out.append(f'<text x="{_f(x0 + w / 2)}" y="{_f(y0 + h + 47)}" text-anchor="middle" '
                   f'font-size="{FONT_PX["label"]}">{text(ax.xlabel)}</text>')
    if ax.ylabel:
        cx, cy = 24.0, y0 + h / 2
        out.append(f'<text transform="translate({_f(cx)} {_f(cy)}) rotate(-90)" text-anchor="middle" '
                   f'font-size="{FONT_PX["label"]}">{text(ax.ylabel)}</text>')
    return out


def _text_w(s: str, size: float) -> float:
    return len(s) * size * _CHAR_W


def _note(ax: "Axes") -> tuple[str, tuple[float, float, float, float] | None]:
    if not ax.note:
        return "", None
    x0, y0, w, h = ax.box
    fs = FONT_PX["legend"]
    tw = _text_w(ax.note, fs)
    bx = (x0 + w - 6 - tw - 6, y0 + h - 6 - fs * 1.5, tw + 8, fs * 1.4)
    return (f'<rect x="{_f(bx[0])}" y="{_f(bx[1])}" width="{_f(bx[2])}" height="{_f(bx[3])}" fill="#fff" '
            f'fill-opacity="0.8"/><text x="{_f(x0 + w - 8)}" y="{_f(y0 + h - 6 - fs * 0.45)}" text-anchor="end" '
            f'font-size="{fs}" fill="#555">{text(ax.note)}</text>'), bx


def _legend_entries(ax: "Axes") -> list[tuple[str, str, dict]]:
    out = []
    for kind, o in ax.ops:
        if o.get("label"):
            out.append(("line" if kind in ("line", "vline", "hline") else "patch", o["label"], o))
    return out


def _hits(box: tuple[float, float, float, float], pts: list[_Pts]) -> int:
    """How many drawn points and line segments ``box`` (x, y, width, height) would cover."""
    bx0, by0, bx1, by1 = box[0], box[1], box[0] + box[2], box[1] + box[3]
    n = 0
    for x, y, st in pts:
        n += int(np.count_nonzero((x >= bx0) & (x <= bx1) & (y >= by0) & (y <= by1)))
        if x.size < 2:
            continue
        seg = ~st[1:]
        x1, y1, x2, y2 = x[:-1][seg], y[:-1][seg], x[1:][seg], y[1:][seg]
        near = ((np.minimum(x1, x2) <= bx1) & (np.maximum(x1, x2) >= bx0) & (np.minimum(y1, y2) <= by1)
                & (np.maximum(y1, y2) >= by0))
        x1, y1, x2, y2 = x1[near], y1[near], x2[near], y2[near]
        side = np.stack([(x2 - x1) * (cy - y1) - (y2 - y1) * (cx - x1)
                         for cx, cy in ((bx0, by0), (bx1, by0), (bx0, by1), (bx1, by1))])
        n += int(np.count_nonzero(~(np.all(side > 0, axis=0) | np.all(side < 0, axis=0))))
    return n


def _legend(ax: "Axes", pts: list[_Pts], avoid: tuple | None) -> str:
    entries = _legend_entries(ax)
    if not ax.legend or not entries:
        return ""
    x0, y0, w, h = ax.box
    fs = FONT_PX["legend"]
    row, pad, handle = fs * 1.3, 6.0, 2.2 * fs
    bw = pad * 2 + handle + 0.6 * fs + max(_text_w(lab, fs) for _, lab, _ in entries)
    bh = pad * 2 + row * len(entries)
    best: tuple[float, float] = (x0, y0)
    best_score: int | None = None
    for loc in _LEGEND_LOCS:
        vert, horiz = loc.split(" ") if " " in loc else ("center", loc)
        bx = {"left": x0 + 8, "right": x0 + w - 8 - bw, "center": x0 + (w - bw) / 2}[horiz]
        by = {"upper": y0 + 8, "lower": y0 + h - 8 - bh, "center": y0 + (h - bh) / 2}[vert]
        score = _hits((bx, by, bw, bh), pts)
        if avoid is not None and bx < avoid[0] + avoid[2] and avoid[0] < bx + bw and by < avoid[1] + avoid[3] \
                and avoid[1] < by + bh:
            score += 10 ** 6
        if best_score is None or score < best_score:
            best, best_score = (bx, by), score
    bx, by = best
    out = [f'<g class="legend"><rect x="{_f(bx)}" y="{_f(by)}" width="{_f(bw)}" height="{_f(bh)}" rx="3" '
           f'fill="#fff" fill-opacity="0.85" stroke="#ccc"/>']
    for i, (kind, lab, o) in enumerate(entries):
        cy = by + pad + row * (i + 0.5)
        hx = bx + pad
        if kind == "line" and o["ls"] != "none":
            out.append(f'<path d="M{_f(hx)} {_f(cy)}h{_f(handle)}" {_stroke(o["color"], o["lw"], o["ls"])}/>')
        if kind == "line":
            if o.get("marker"):
                out.append(_markers(np.array([hx + handle / 2]), np.array([cy]), o["marker"], o["color"]))
        else:
            out.append(f'<rect x="{_f(hx)}" y="{_f(cy - fs * 0.35)}" width="{_f(handle)}" height="{_f(fs * 0.7)}" '
                       f'fill="{text(o["color"])}" fill-opacity="{max(o.get("alpha", 1.0), 0.25):.3g}"/>')
        out.append(f'<text x="{_f(hx + handle + 0.6 * fs)}" y="{_f(cy + fs * 0.35)}" font-size="{fs}">'
                   f"{text(lab)}</text>")
    out.append("</g>")
    return "".join(out)


def _colorbar(ax: "Axes") -> str:
    cb = ax.colorbar
    if not cb:
        return ""
    x0, y0, w, h = ax.box
    bx, bw = x0 + w + 12, 18.0
    ramp = viridis(np.linspace(1.0, 0.0, 256))[:, None, :]        # top: the maximum
    out = [f'<image x="{_f(bx)}" y="{_f(y0)}" width="{_f(bw)}" height="{_f(h)}" preserveAspectRatio="none" '
           f'href="{image_uri(ramp)}"/>',
           f'<rect x="{_f(bx)}" y="{_f(y0)}" width="{_f(bw)}" height="{_f(h)}" fill="none" stroke="#333"/>']
    lo, hi = cb["vmin"], cb["vmax"]
    ticks = nice_ticks(lo, hi, max(4, int(h / 30)))
    fs = FONT_PX["tick"]
    for v in ticks:
        p = y0 + h - (v - lo) / (hi - lo) * h
        out.append(f'<path d="M{_f(bx + bw)} {_f(p)}h5" stroke="#333"/><text x="{_f(bx + bw + 8)}" '
                   f'y="{_f(p + fs * 0.35)}">{text(tick_label(v, ticks, False))}</text>')
    cx = bx + bw + 8 + 4.5 * fs * _CHAR_W + 14
    out.append(f'<text transform="translate({_f(cx)} {_f(y0 + h / 2)}) rotate(-90)" text-anchor="middle" '
               f'font-size="{FONT_PX["label"]}">{text(cb["label"])}</text>')
    return "".join(out)


def draw_axes(chart: "Chart", ax: "Axes", prefix: str) -> str:
    """One panel as an SVG group: grid, ticks, data (clipped to the panel), frame, labels, legend."""
    sx, sy = chart.scales(ax)
    x0, y0, w, h = ax.box
    pts: list[_Pts] = []
    data = [_op(chart, ax, sx, sy, kind, o, pts) for kind, o in ax.ops]
    note, note_box = _note(ax)
    # a nested <svg> clips its content to its viewport: no clip path, no id, no url() reference
    out = ['<g class="axes">', *_axis_lines(ax, sx, sy),
           f'<svg x="{_f(x0)}" y="{_f(y0)}" width="{_f(w)}" height="{_f(h)}" viewBox="{_f(x0)} {_f(y0)} {_f(w)} '
           f'{_f(h)}" overflow="hidden">', *[d for d in data if d], "</svg>",
           f'<rect x="{_f(x0)}" y="{_f(y0)}" width="{_f(w)}" height="{_f(h)}" fill="none" stroke="#333"/>',
           *_labels(ax), note, _legend(ax, pts, note_box), _colorbar(ax), "</g>"]
    return "\n".join(o for o in out if o)

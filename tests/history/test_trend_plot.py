"""The trend and fleet pages' small plots: each series against time with its error bars, the
baseline level and control limits, the limit, the step date and the forecast interval; dates on
the time axis; escaped, with ids unique on the page."""

from __future__ import annotations

import re

from rigid.history.html import svg_plot
from rigid.history.trend import SeriesTrend


def _series(**kw) -> SeriesTrend:
    times = tuple(f"2026-0{m}-01T00:00:00+00:00" for m in (1, 2, 3, 4, 5))
    base = dict(name="leakage", label="internal leakage left", unit="m^5/(N s)", times=times,
                values=(1.0, 1.1, 0.9, 2.0, 2.1), stds=(0.1, 0.1, 0.1, 0.2, 0.2), logs=("a",) * 5, status="act",
                message="")
    return SeriesTrend(**dict(base, **kw))


def test_a_trend_plot_shows_every_element_of_the_series():
    s = _series(baseline={"level": 1.0, "ucl": 1.3, "lcl": 0.7}, limit={"value": 2.5, "text": "2.5x"},
                change={"date": "2026-03-15"}, forecast={"date": "2026-07-01", "lo": "2026-06-01", "hi": "2026-08-01"})
    out = svg_plot(s, fig_id="trend-1")
    assert out.startswith('<svg width="320" height="150" id="trend-1" class="figure" role="img"')
    assert "internal leakage left [m^5/(N s)]" in out
    strokes = re.findall(r"stroke: (#[0-9a-f]{6})", out)
    assert strokes.count("#1565c0") >= 5                         # the error bars (and the points)
    assert {"#999999", "#bbbbbb", "#c62828", "#ef6c00"} <= set(strokes)  # level, limits, limit, step
    assert re.search(r'style="fill: #c62828; opacity: 0.12', out)   # the forecast interval
    labels = re.findall(r">([^<>]+)</text>", out)
    assert "Mar" in labels or "Apr" in labels                    # dates on the time axis
    assert svg_plot(s, fig_id="trend-1") == out                  # deterministic


def test_a_series_without_values_says_so_and_strings_are_escaped():
    out = svg_plot(_series(label="<b>x</b>", values=(), times=(), stds=(), logs=()), fig_id="t")
    assert "no values" in out and "<b>" not in out and "&lt;b&gt;x&lt;/b&gt;" in out
    a, b = svg_plot(_series(), fig_id="rig1-1"), svg_plot(_series(), fig_id="rig1-2")
    def ids(s: str) -> set[str]:
        return set(re.findall(r' id="([^"]+)"', s))

    assert not ids(a) & ids(b)

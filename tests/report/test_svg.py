"""The report's hand-written SVG figures: the min/max reduction keeps every peak, the drawn
series have the reduced number of points, the axes cover the data, ticks are nice numbers
(decades on a log axis), the output is deterministic, escaped and well-formed, the raster of
the spectrogram is a valid PNG, and drawing the report does not import matplotlib."""

from __future__ import annotations

import io
import math
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from rigid.report import _figures
from rigid.report._svg import Chart, log_ticks, nice_ticks, png_rgb, reduce_minmax, text, viridis
from tests.report.conftest import contract_modes

PATH = re.compile(r'<path d="([^"]+)" fill="none" stroke="([^"]+)"')


def _points(d: str) -> np.ndarray:
    """The vertices of an SVG path made of M/L commands."""
    return np.array([[float(a), float(b)] for a, b in re.findall(r"[ML](-?[\d.]+) (-?[\d.]+)", d)])


def _columns_brute(px: np.ndarray, py: np.ndarray) -> dict[int, tuple[float, float]]:
    cols: dict[int, list[float]] = {}
    for x, y in zip(px, py):
        cols.setdefault(int(math.floor(x)), []).append(y)
    return {c: (min(v), max(v)) for c, v in cols.items()}


def test_reduction_keeps_each_columns_min_and_max_and_a_single_sample_spike():
    rng = np.random.default_rng(3)
    n = 200_000
    px = np.linspace(0.0, 999.999, n)
    py = rng.normal(0.0, 1.0, n)
    py[123_457] = 40.0                       # one sample, far above the noise
    py[7] = -25.0
    x, y, start = reduce_minmax(px, py)
    assert start[0] and not start[1:].any()  # one unbroken line
    assert y.max() == 40.0 and y.min() == -25.0
    brute = _columns_brute(px, py)
    assert x.size == sum(1 if lo == hi else 2 for lo, hi in brute.values()) == 2000
    got: dict[int, list[float]] = {}
    for a, b in zip(x, y):
        got.setdefault(int(math.floor(a)), []).append(b)
    assert {c: (min(v), max(v)) for c, v in got.items()} == brute
    assert np.all(np.diff(x) >= 0)           # in the order the samples come


def test_reduction_breaks_the_line_at_nan_and_keeps_short_series():
    px = np.arange(10.0) * 10
    py = np.array([0, 1, 2, np.nan, 4, 5, 6, 7, np.nan, 9.0])
    x, y, start = reduce_minmax(px, py)
    assert x.tolist() == [0, 10, 20, 40, 50, 60, 70, 90]
    assert start.tolist() == [True, False, False, True, False, False, False, True]


def test_a_long_series_is_drawn_with_the_reduced_number_of_points_and_its_spike():
    fig = Chart(1, 400)
    t = np.linspace(0.0, 60.0, 60_001)
    y = np.sin(2 * np.pi * 3.0 * t)
    y[31_234] = 5.0
    fig[0].plot(t, y, color="#1f77b4", label="signal")
    fig[0].legend = True
    svg = fig.svg("fig-test", "a test")
    (d, colour), _handle = PATH.findall(svg)          # the series, then its legend handle
    pts = _points(d)
    sx, sy = fig.scales(fig[0])
    expect = _columns_brute(sx(t), sy(y))
    assert len(pts) == sum(1 if lo == hi else 2 for lo, hi in expect.values())
    assert len(pts) <= 2 * fig[0].box[2] + 2
    assert pts[:, 1].min() == pytest.approx(float(sy(np.array([5.0]))[0]), abs=0.06)  # the spike's pixel
    assert colour == "#1f77b4" and ">signal</text>" in svg


def test_nice_ticks_are_round_steps_inside_the_range():
    for lo, hi, n in [(0.7, 7.6, 5), (-15.0, 50.0, 5), (5.875, 6.005, 5), (-3.0, 63.0, 12), (1e-7, 3e-7, 6)]:
        t = nice_ticks(lo, hi, n)
        assert 2 <= len(t) <= n and lo <= t[0] and t[-1] <= hi
        step = t[1] - t[0]
        mant = step / 10 ** math.floor(math.log10(step))
        assert min(abs(mant - m) for m in (1, 2, 5, 10)) < 1e-6, (lo, hi, step)
        assert np.allclose(np.diff(t), step)


def test_log_ticks_at_decades():
    assert log_ticks(1e-3, 1e3) == [1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0, 1000.0]
    assert log_ticks(0.4, 22.0) == [0.5, 1.0, 2.0, 5.0, 10.0, 20.0]   # few decades: 2 and 5 as well
    fig = Chart(1, 300)
    fig[0].xlog = True
    fig[0].plot([0.5, 20.0], [1.0, 2.0], color="#000")
    sx, _ = fig.scales(fig[0])
    p = sx(np.array([0.1, 1.0, 10.0, 100.0]))
    assert np.allclose(np.diff(p), np.diff(p)[0])  # equal spacing per decade
    svg = fig.svg("f", "f")
    assert all(f">{lab}</text>" in svg for lab in ("0.5", "1", "2", "5", "10", "20"))


@pytest.fixture(scope="module")
def charts(plant_log, plant_diagnosis):
    from rigid.diagnose.flags import mode_list

    modes = mode_list(contract_modes())
    return {fid: fn(plant_log, plant_diagnosis, modes) for fid, _t, _a, fn in _figures.FIGURES}


def test_every_figure_has_its_content_and_axes_cover_the_data(charts):
    assert set(charts) == {"fig-time", "fig-stroke", "fig-pressure", "fig-frf", "fig-spectrogram"}
    expect_panels = {"fig-time": 3, "fig-stroke": 2, "fig-pressure": 2, "fig-frf": 3, "fig-spectrogram": 1}
    for fid, (chart, caption) in charts.items():
        assert len(chart.axes) == expect_panels[fid] and caption
        assert chart.axes[0].title and chart.axes[-1].xlabel and all(a.ylabel for a in chart.axes)
        assert all("[" in a.ylabel for a in chart.axes)  # units
        for ax in chart.axes:
            sx, sy = chart.scales(ax)
            for kind, o in ax.ops:
                if kind != "line":
                    continue
                ok = np.isfinite(o["x"]) & np.isfinite(o["y"])
                assert ok.any(), fid
                assert sx.lo <= o["x"][ok].min() and o["x"][ok].max() <= sx.hi, fid
                if ax.ylim is None:  # a set range (the FRF's coherent bins) may leave the rest out
                    assert sy.lo <= o["y"][ok].min() and o["y"][ok].max() <= sy.hi, fid
    frf = charts["fig-frf"][0]
    assert all(a.xlog for a in frf.axes) and frf[2].ylim == (0.0, 1.05)
    labels = [o["label"] for a in charts["fig-time"][0].axes for k, o in a.ops if k == "line" and o["label"]]
    assert labels == ["z_left (envelope)", "z_right (envelope)", "p_left_b − p_left_a (envelope)",
                      "p_right_b − p_right_a (envelope)"]


def test_the_spectrogram_raster_is_a_png_of_the_spectrum(charts):
    from PIL import Image
    import base64

    chart, _ = charts["fig-spectrogram"]
    svg = chart.svg("fig-spectrogram", "spectrogram")
    uris = re.findall(r'href="data:image/png;base64,([A-Za-z0-9+/=]+)"', svg)
    assert len(uris) == 2                                  # the spectrum and the colour bar
    img = next(o for k, o in chart[0].ops if k == "image")
    with Image.open(io.BytesIO(base64.b64decode(uris[0]))) as im:
        assert im.size == (img["rgb"].shape[1], img["rgb"].shape[0])
        assert np.array_equal(np.asarray(im.convert("RGB")), img["rgb"][::-1])  # lowest frequency at the bottom
    assert chart[0].colorbar["vmax"] - chart[0].colorbar["vmin"] == 70.0


def test_png_writer_round_trips():
    from PIL import Image

    rgb = viridis(np.linspace(0, 1, 60).reshape(6, 10))
    with Image.open(io.BytesIO(png_rgb(rgb))) as im:
        assert np.array_equal(np.asarray(im.convert("RGB")), rgb)
    assert tuple(viridis(np.array([0.0]))[0]) == (0x44, 0x01, 0x54)
    assert tuple(viridis(np.array([1.0]))[0]) == (0xFD, 0xE7, 0x25)


def test_svg_is_deterministic_escaped_and_well_formed(charts):
    hostile = '<script>alert(1)</script> & "q" \x1b $x^2$'
    fig = Chart(2, 500)
    fig[0].plot([0, 1, 2], [1, np.nan, 3], color="#d62728", label=hostile)
    fig[0].title = fig[1].ylabel = fig[1].xlabel = hostile
    fig[0].note = hostile
    fig[0].legend = True
    a, b = fig.svg(hostile, hostile), fig.svg(hostile, hostile)
    assert a == b and "<script" not in a and "&lt;script&gt;" in a and "\x1b" not in a
    ET.fromstring(fig.svg("x", hostile, standalone=True).split("\n", 1)[1])  # well-formed XML
    for fid, (chart, _) in charts.items():
        s = chart.svg(fid, fid, standalone=True)
        assert s == chart.svg(fid, fid, standalone=True)
        root = ET.fromstring(s.split("\n", 1)[1])
        assert root.get("role") == "img" and root.get("aria-label") == fid
    assert text("a\x00b<") == "a\ufffdb&lt;"


def test_rendering_the_report_does_not_import_matplotlib(tmp_path):
    code = (
        "import sys, warnings; warnings.simplefilter('ignore')\n"
        "from rigid import model\n"
        "from rigid.diagnose import diagnose\n"
        "from rigid.io.sweeplog import SweepLog\n"
        "from rigid.report import build_report, render_html\n"
        "from tests.report.conftest import contract_modes\n"
        "res = model.simulate(model.get_preset('plant'), model.LinearChirp(f0_hz=1, f1_hz=7, duration_s=10, "
        "stroke_m=0.006), rate_hz=500.0, seed=0)\n"
        "log = SweepLog(data=res.table)\n"
        "d = diagnose(log, modes=contract_modes())\n"
        "rep = build_report(log, modes=contract_modes(), parameters={}, fit={}, diagnosis=d)\n"
        f"render_html(rep, log, d, path={str(tmp_path / 'r.html')!r})\n"
        "print('matplotlib' in sys.modules)\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "False"
    assert (tmp_path / "r.html").read_text().count('class="figure"') >= 3


def test_the_legend_goes_where_it_covers_no_line():
    """Lines count by their segments, not only their vertices: a vertical line whose two
    vertices lie outside the panel still keeps the legend away."""
    fig = Chart(1, 400)
    ax = fig[0]
    ax.plot([0.0, 10.0], [0.0, 10.0], color="#000", label="rising")  # corner to corner: upper right and lower left
    ax.plot([1.0, 1.0], [-100.0, 100.0], color="#111", label="vertical")  # across upper and lower left
    ax.xlim, ax.ylim, ax.legend = (0.0, 10.0), (0.0, 10.0), True
    svg = fig.svg("f", "f")
    bx, by, bw, bh = map(float, re.search(r'<g class="legend"><rect x="([\d.]+)" y="([\d.]+)" width="([\d.]+)" '
                                          r'height="([\d.]+)"', svg).groups())
    sx, sy = fig.scales(ax)

    def inv(p: float, s) -> float:  # noqa: ANN001 - pixel back to data units
        return s.lo + (p - s.p0) / (s.p1 - s.p0) * (s.hi - s.lo)

    left, top = inv(bx, sx), inv(by, sy)
    assert left > 1.0 and top < left, (left, top)  # lower right: clear of both lines


@pytest.mark.parametrize("n, nper, cols", [(60_001, 1024, 1200), (30_000, 512, 20), (9_999, 255, 1200)])
def test_spectrogram_columns_are_scipys_spectrogram_at_the_drawn_columns(n, nper, cols):
    from scipy import signal

    rng = np.random.default_rng(1)
    t = np.arange(n) / 1000.0
    y = np.sin(2 * np.pi * (3 * t + 2 * t ** 2)) + 0.3 * rng.normal(size=n) + 0.5 * t
    f0, t0, s0 = signal.spectrogram(y, fs=1000.0, nperseg=nper, noverlap=nper // 2, detrend="linear",
                                    scaling="spectrum")
    f, tt, s = _figures.spectrogram_columns(y, 1000.0, nper, max_columns=cols)
    step = max(1, t0.size // cols)
    np.testing.assert_array_equal(f, f0)
    np.testing.assert_allclose(tt, t0[::step], rtol=0, atol=1e-12)
    np.testing.assert_allclose(s, s0[:, ::step], rtol=1e-9, atol=1e-12 * s0.max())


def test_replay_segments_side_by_side_on_a_broken_time_axis():
    """Segments far apart in the log are drawn next to each other, in their own time order, with a
    cut between them and ticks that read the log's time at each segment's ends."""
    from rigid.report._compare import segment_axis

    ts = [np.arange(500) * 1e-3 + 1.0, np.arange(500) * 1e-3 + 32.36, np.arange(500) * 1e-3 + 58.5]
    xs, ticks, cuts = segment_axis(ts)
    assert len(xs) == 3 and len(cuts) == 2 and len(ticks) == 6
    for x, t in zip(xs, ts):
        np.testing.assert_allclose(np.diff(x), np.diff(t))  # each segment keeps its own time scale
    for a, cut, b in zip(xs[:-1], cuts, xs[1:]):
        assert a[-1] < cut < b[0]  # in order, a visible gap with the cut inside it
    assert [lb for _, lb in ticks] == ["1.00", "1.50", "32.36", "32.86", "58.50", "59.00"]
    assert [v for v, _ in ticks] == [xs[0][0], xs[0][-1], xs[1][0], xs[1][-1], xs[2][0], xs[2][-1]]
    # the drawn axis uses exactly those ticks
    ch = Chart(1, 200.0)
    for x in xs:
        ch[0].plot(x, np.sin(x), color="#000")
    ch[0].xticks = ticks
    svg = ch.svg("f", "segments")
    for _, lb in ticks:
        assert f">{lb}</text>" in svg
    assert ">10</text>" not in svg and ">20</text>" not in svg  # no automatic ticks across the cuts

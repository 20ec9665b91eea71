"""The report's figures (matplotlib's SVG backend): the min/max reduction keeps every peak, a long
series is drawn with the reduced number of points, the axes cover the data, a log axis reads in
plain numbers, the output is deterministic, escaped and well-formed, the spectrogram's raster is a
PNG of the spectrum, and drawing the report draws nothing with a raster backend."""

from __future__ import annotations

import base64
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
from rigid.report._plot import new_figure, reduce_minmax, svg, text
from tests.report.conftest import contract_modes


def _columns_brute(px: np.ndarray, py: np.ndarray) -> dict[int, tuple[float, float]]:
    cols: dict[int, list[float]] = {}
    for x, y in zip(px, py):
        cols.setdefault(int(math.floor(x)), []).append(y)
    return {c: (min(v), max(v)) for c, v in cols.items()}


def _vertices(d: str) -> np.ndarray:
    """The vertices of an SVG path made of M/L commands (as matplotlib writes them)."""
    return np.array([[float(a), float(b)] for a, b in re.findall(r"[ML] (-?[\d.]+) (-?[\d.]+)", d)])


def _panels(fig):
    return [a for a in fig.axes if a.get_label() != "<colorbar>" and a.get_xticks().size]


def test_reduction_keeps_each_columns_min_and_max_and_a_single_sample_spike():
    rng = np.random.default_rng(3)
    n = 200_000
    px = np.linspace(0.0, 999.999, n)
    py = rng.normal(0.0, 1.0, n)
    py[123_457] = 40.0                       # one sample, far above the noise
    py[7] = -25.0
    keep = reduce_minmax(px, py)
    x, y = px[keep], py[keep]
    assert y.max() == 40.0 and y.min() == -25.0
    brute = _columns_brute(px, py)
    assert x.size == sum(1 if lo == hi else 2 for lo, hi in brute.values()) == 2000
    got: dict[int, list[float]] = {}
    for a, b in zip(x, y):
        got.setdefault(int(math.floor(a)), []).append(b)
    assert {c: (min(v), max(v)) for c, v in got.items()} == brute
    assert np.all(np.diff(keep) > 0)         # in the order the samples come


def test_reduction_breaks_the_line_at_nan_and_keeps_short_series():
    px = np.arange(12.0) * 10
    py = np.array([0, 1, 2, np.nan, 4, 5, 6, 7, np.nan, np.nan, np.nan, 9.0])
    assert reduce_minmax(px, py).tolist() == [0, 1, 2, 3, 4, 5, 6, 7, 8, 11]  # one NaN per gap: the break


def test_a_long_series_is_drawn_with_the_reduced_number_of_points_and_its_spike():
    fig, ax = new_figure(1, 4.0)
    t = np.linspace(0.0, 60.0, 60_001)
    y = np.sin(2 * np.pi * 3.0 * t)
    y[31_234] = 5.0
    line, = ax[0].plot(t, y, color="#1f77b4", label="signal")
    ax[0].legend()
    out = svg(fig, "fig-test", "a test")
    d = re.search(r'<path d="([^"]+)"[^>]*style="fill: none; stroke: #1f77b4; stroke-width: 1.5', out).group(1)
    width = ax[0].bbox.width
    px = ax[0].get_xaxis_transform().transform(np.column_stack([t, np.zeros_like(t)]))[:, 0]
    expect = _columns_brute(px, y)
    assert line.get_xdata().size == sum(1 if lo == hi else 2 for lo, hi in expect.values()) <= 2 * width + 2
    assert 100 < len(_vertices(d)) <= line.get_xdata().size
    assert line.get_ydata().max() == 5.0 and line.get_ydata().min() == pytest.approx(-1.0, abs=1e-3)
    assert ax[0].get_ylim()[1] > 5.0 and ax[0].get_xlim() == pytest.approx((-3.0, 63.0))  # the whole data
    assert ">signal</text>" in out and len(out) < 60_000


def test_a_log_axis_reads_in_plain_numbers():
    fig, ax = new_figure(1, 3.0)
    from rigid.report._plot import log_axis

    log_axis(ax[0], "x")
    ax[0].plot([0.5, 20.0], [1.0, 2.0], color="#000")
    out = svg(fig, "f", "f")
    assert all(f">{lab}</text>" in out for lab in ("0.5", "1", "2", "5", "10", "20"))  # few decades: 1, 2, 5
    fig, ax = new_figure(1, 3.0)
    log_axis(ax[0], "y")
    ax[0].plot([1.0, 2.0], [1e-3, 1e3], color="#000")
    out = svg(fig, "g", "g")
    assert all(f">{lab}</text>" in out for lab in ("0.001", "0.1", "10", "1000")) and ">2</text>" not in out  # decades


@pytest.fixture(scope="module")
def charts(plant_log, plant_diagnosis):
    from rigid.diagnose.flags import mode_list

    modes = mode_list(contract_modes())
    return {fid: fn(plant_log, plant_diagnosis, modes) for fid, _t, _a, fn in _figures.FIGURES}


def test_every_figure_has_its_content_and_axes_cover_the_data(charts):
    assert set(charts) == {"fig-time", "fig-stroke", "fig-pressure", "fig-frf", "fig-spectrogram"}
    expect_panels = {"fig-time": 3, "fig-stroke": 2, "fig-pressure": 2, "fig-frf": 3, "fig-spectrogram": 1}
    for fid, (chart, caption) in charts.items():
        panels = _panels(chart)
        assert len(panels) == expect_panels[fid] and caption
        assert panels[0].get_title(loc="left") and panels[-1].get_xlabel() and all(a.get_ylabel() for a in panels)
        assert all("[" in a.get_ylabel() for a in panels)  # units
        for ax in panels:
            (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
            for line in ax.get_lines():
                x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
                if x.size <= 2:                                     # a mode or a level line
                    continue
                ok = np.isfinite(x) & np.isfinite(y)
                assert ok.any(), fid
                assert x0 <= x[ok].min() and x[ok].max() <= x1, fid
                if fid != "fig-frf":  # a set range (the FRF's coherent bins) may leave the rest out
                    assert y0 <= y[ok].min() and y[ok].max() <= y1, fid
    frf = _panels(charts["fig-frf"][0])
    assert all(a.get_xscale() == "log" for a in frf) and frf[2].get_ylim() == (0.0, 1.05)
    labels = [ln.get_label() for a in _panels(charts["fig-time"][0]) for ln in a.get_lines()
              if not ln.get_label().startswith("_")]
    assert labels == ["z_left (envelope)", "z_right (envelope)", "p_left_b − p_left_a (envelope)",
                      "p_right_b − p_right_a (envelope)"]


def test_the_spectrogram_raster_is_a_png_of_the_spectrum(charts):
    from PIL import Image

    chart, _ = charts["fig-spectrogram"]
    out = svg(chart, "fig-spectrogram", "spectrogram")
    uris = re.findall(r'href="data:image/png;base64,\s*([A-Za-z0-9+/=\s]+)"', out)
    assert len(uris) == 2                                  # the spectrum and the colour bar
    img, bar = chart.axes[0].get_images()[0], chart.axes[1].get_images()[0]
    rgba = img.to_rgba(img.get_array(), bytes=True)
    scale_y = float(re.search(r'<image [^>]*transform="matrix\([-\d.]+ 0 0 (-?[\d.]+)', out).group(1))
    assert scale_y < 0                                     # the first row (lowest frequency) at the bottom
    with Image.open(io.BytesIO(base64.b64decode(re.sub(r"\s", "", uris[0])))) as im:
        assert im.size == (img.get_array().shape[1], img.get_array().shape[0])
        assert np.array_equal(np.asarray(im.convert("RGBA")), rgba)
    vmin, vmax = img.get_clim()
    assert vmax - vmin == 70.0 and bar.get_clim() == (vmin, vmax) and img.get_cmap().name == "viridis"
    assert "power [dB re 1 bar²]" in out


def test_svg_is_deterministic_escaped_and_well_formed(charts):
    from rigid.report._figures import off_plot
    from rigid.report._plot import style

    hostile = '<script>alert(1)</script> & "q" \x1b $x^2$'
    fig, ax = new_figure(2, 5.0)
    ax[0].plot([0, 1, 2], [1, np.nan, 3], color="#d62728", label=hostile)
    style(ax[0], title=hostile, legend=True)
    style(ax[1], ylabel=hostile, xlabel=hostile)
    off_plot(ax[0], [hostile])
    a, b = svg(fig, hostile, hostile), svg(fig, hostile, hostile)
    assert a == b and "<script" not in a and "&lt;script&gt;" in a and "\x1b" not in a
    assert a.count("$x^2$") == 8  # id, aria-label, <title>, axes title, labels, note, legend: plain text
    ET.fromstring(svg(fig, "x", hostile, standalone=True).split("\n", 1)[1])  # well-formed XML
    for fid, (chart, _) in charts.items():
        s = svg(chart, fid, fid, standalone=True)
        assert s == svg(chart, fid, fid, standalone=True)
        root = ET.fromstring(s.split("\n", 1)[1])
        assert root.get("role") == "img" and root.get("aria-label") == fid
        ids = re.findall(r' id="([^"]+)"', s)
        assert len(ids) == len(set(ids)) and not any(re.fullmatch(r"[A-Za-z.]+_\d+", i) for i in ids)
    assert text("a\x00b<") == "a\ufffdb&lt;"


def test_a_legend_asked_for_before_its_lines_lists_them_and_is_made_once():
    """style(legend=True) asks for the legend; :func:`svg` makes it, once, from every labelled
    line, also those drawn after the call; an axes with nothing labelled gets none."""
    from matplotlib.legend import Legend

    from rigid.report._plot import style

    fig, ax = new_figure(2, 5.0)
    style(ax[0], ylabel="y [m]", legend=True)
    style(ax[1], ylabel="y [m]", legend=True)
    ax[0].plot([0.0, 1.0], [0.0, 1.0], color="#1f77b4", label="drawn after style")
    ax[1].plot([0.0, 1.0], [0.0, 1.0], color="#1f77b4")
    made, init = [], Legend.__init__

    def counted(self, *a, **k):
        made.append(self)
        init(self, *a, **k)

    Legend.__init__ = counted
    try:
        out = svg(fig, "f", "f")
    finally:
        Legend.__init__ = init
    assert ">drawn after style</text>" in out and len(made) == 1
    assert ax[0].get_legend() is made[0] and ax[1].get_legend() is None


def test_the_cycle_collector_is_paused_while_drawing_and_restored():
    import gc

    from rigid.report._plot import paused_gc

    assert gc.isenabled()
    with paused_gc():
        assert not gc.isenabled()
        with paused_gc():
            pass
        assert not gc.isenabled()      # an inner pause leaves the outer one paused
    assert gc.isenabled()
    with pytest.raises(ValueError), paused_gc():
        raise ValueError
    assert gc.isenabled()


def test_two_figures_on_one_page_share_no_id(charts):
    """Clip paths and markers are named from the figure's id: one page's figures never refer to
    each other's definitions."""
    a = svg(*[new_figure(1, 3.0)[0]], "fig-a", "a")
    b = svg(*[new_figure(1, 3.0)[0]], "fig-b", "b")
    ids_a, ids_b = set(re.findall(r' id="([^"]+)"', a)), set(re.findall(r' id="([^"]+)"', b))
    assert ids_a and not ids_a & ids_b


def test_rendering_the_report_draws_nothing_with_agg_or_pyplot(tmp_path):
    code = (
        "import sys, warnings; warnings.simplefilter('ignore')\n"
        "from rigid import model\n"
        "from rigid.diagnose import diagnose\n"
        "from rigid.io.sweeplog import SweepLog\n"
        "from rigid.report import build_report, render_html\n"
        "from tests.report.conftest import contract_modes\n"
        "from matplotlib.backends.backend_agg import RendererAgg\n"
        "RendererAgg.made, _init = 0, RendererAgg.__init__\n"
        "def _count(self, *a, **k):\n"
        "    RendererAgg.made += 1\n"
        "    _init(self, *a, **k)\n"
        "RendererAgg.__init__ = _count\n"
        "res = model.simulate(model.get_preset('plant'), model.LinearChirp(f0_hz=1, f1_hz=7, duration_s=10, "
        "stroke_m=0.006), rate_hz=500.0, seed=0)\n"
        "log = SweepLog(data=res.table)\n"
        "d = diagnose(log, modes=contract_modes())\n"
        "rep = build_report(log, modes=contract_modes(), parameters={}, fit={}, diagnosis=d)\n"
        f"render_html(rep, log, d, path={str(tmp_path / 'r.html')!r})\n"
        "print('matplotlib.pyplot' in sys.modules, RendererAgg.made)\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "False 0"                 # no pyplot, nothing drawn by Agg
    assert (tmp_path / "r.html").read_text().count('class="figure"') >= 3


def test_the_legend_goes_where_it_covers_no_line():
    """Lines count by their segments, not only their vertices: a vertical line whose two
    vertices lie outside the panel still keeps the legend away."""
    fig, ax = new_figure(1, 4.0)
    ax[0].plot([0.0, 10.0], [0.0, 10.0], color="#000", label="rising")  # corner to corner
    ax[0].plot([1.0, 1.0], [-100.0, 100.0], color="#111", label="vertical")  # across upper and lower left
    ax[0].set_xlim(0.0, 10.0)
    ax[0].set_ylim(0.0, 10.0)
    ax[0].legend()
    svg(fig, "f", "f")
    box = ax[0].get_legend().get_window_extent().transformed(ax[0].transData.inverted())
    assert box.x0 > 1.0 and box.y1 < box.x0, box  # lower right: clear of both lines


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
    fig, ax = new_figure(1, 2.0)
    for x in xs:
        ax[0].plot(x, np.sin(x), color="#000")
    ax[0].set_xticks([v for v, _ in ticks], [lb for _, lb in ticks])
    out = svg(fig, "f", "segments")
    for _, lb in ticks:
        assert f">{lb}</text>" in out
    assert ">10</text>" not in out and ">20</text>" not in out  # no automatic ticks across the cuts


def _raster(xy: np.ndarray, xlim: tuple, ylim: tuple) -> np.ndarray:
    """The line ``xy`` drawn 1 px wide, unsmoothed, on an 1100 x 300 px canvas: which pixels it covers."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 3), dpi=100)
    FigureCanvasAgg(fig)
    a = fig.add_axes((0, 0, 1, 1))
    a.set_axis_off()
    a.plot(xy[:, 0], xy[:, 1], lw=1, color="k", antialiased=False)
    a.set_xlim(xlim)
    a.set_ylim(ylim)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[:, :, 0] < 128


def test_a_long_line_is_reduced_before_matplotlib_sees_it_and_looks_the_same():
    """A 10-min 1 kHz channel: :func:`plot_reduced` hands matplotlib at most FINE points pairs per
    pixel column, and the drawn line (after svg's own reduction) covers the same pixels as the
    line of all 600 000 samples reduced at write time only."""
    from rigid.report._plot import FINE, plot_reduced

    rng = np.random.default_rng(1)
    t = np.arange(600_000) / 1000.0
    y = np.sin(2 * np.pi * np.cumsum(1 + 6 * t / 600) / 1000.0) * (1 + 0.1 * np.sin(t / 30))
    y += 0.01 * rng.standard_normal(t.size)
    drawn = []
    for reduced in (False, True):
        fig, (ax,) = new_figure(1, 3.0)
        if reduced:
            plot_reduced(ax, t, y, lw=1)
        else:
            ax.plot(t, y, lw=1)
        (line,) = ax.get_lines()
        handed = len(line.get_xdata())
        svg(fig, "f", "f")
        drawn.append((handed, line.get_xydata(), ax.get_xlim(), ax.get_ylim()))
    (n_old, old, xlim, ylim), (n_new, new, xlim2, ylim2) = drawn
    width = fig.axes[0].bbox.width
    assert n_old == 600_000 and n_new <= 2 * FINE * width + 2     # 15 601 points, not 600 000
    assert (xlim, ylim) == (xlim2, ylim2)                          # the same axes
    assert abs(len(new) - len(old)) <= 0.01 * len(old)             # the same number of points drawn
    a, b = _raster(old, xlim, ylim), _raster(new, xlim, ylim)
    assert a.sum() > 100_000 and (a != b).sum() <= 1e-4 * a.sum()  # pixel for pixel (1 px of 250 000 differs)
    assert plot_reduced(new_figure(1, 3.0)[1][0], t[:500], y[:500])[0].get_xdata().size == 500  # short: as is

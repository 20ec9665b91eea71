"""The fleet and trend pages read at a glance, checked on a recorded history and in headless
Chromium (at 1400 px and in print emulation; screenshots and PDFs in the test artifacts).

The history is written directly (``History.record``), so every number is known:

- ``rig G``: internal leakage left grows 10 %/week (2 % errors), limit ``5x baseline``: a growth,
  a forecast crossing; its reports are healthy.
- ``rig H``: nothing changes (a healthy trend), but every report's verdict is a warning ("Look
  at"), and one of its logs could not be analysed.
"""

from __future__ import annotations

import datetime as dt
import html
import json
import math
import re
import shutil
from pathlib import Path

import pytest

from _fleet import rigid_cli
from rigid.history import LogOutcome, open_history
from rigid.history.html import GROWTH, LIMIT, svg_plot, trend_page_name
from rigid.history.trend import growth_curve, trend
from tests._browser import A4_LANDSCAPE_PX, CHROMIUM, OVERFLOW_JS, Browser, artifacts

LEAK = 2.0e-12          # m^5/(N s): 0.012 l/min/bar
RATE = 1.10             # per week
START = dt.datetime(2026, 1, 5, 8, 0, tzinfo=dt.timezone.utc)


def _report(leak: float, *, warning: bool) -> dict:
    return {"parameters": {"leakage_internal_left_m5_per_Ns": {"value": leak, "std": 0.02 * leak,
                                                               "unit": "m^5/(N s)"},
                           "friction_coulomb_left_N": {"value": 1600.0, "std": 40.0, "unit": "N"}},
            "modes": {"mechanical": [{"freq_hz": 2.5, "freq_std_hz": 0.005}]},
            "bands": [{"severity": "warning", "kind": "imbalance", "f_lo_hz": 2.5, "f_hi_hz": 7.0}] if warning else []}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> dict:
    """``root/history.db``, ``root/reports/<rig>/w<k>.report.html``; pages go to ``root/pages``."""
    root = tmp_path_factory.mktemp("pages") / "plant"
    (root / "pages").mkdir(parents=True)
    db = root / "history.db"
    rng = __import__("numpy").random.default_rng(3)
    with open_history(db) as h:
        for rig, n in (("rig G", 12), ("rig H", 10)):
            rep_dir = root / "reports" / rig
            rep_dir.mkdir(parents=True)
            for k in range(n):
                leak = LEAK * (RATE**k if rig == "rig G" else 1.0) * (1 + 0.02 * rng.standard_normal())
                page = rep_dir / f"w{k:02d}.report.html"
                page.write_text(f"<!DOCTYPE html><title>{rig} w{k}</title>", encoding="utf-8")
                h.record(LogOutcome(path=f"/logs/{rig[-1]}/w{k:02d}.parquet", sha256=f"{k + (0 if rig == 'rig G' else 100):064x}",
                                    format="parquet", rig=rig, start_time=(START + dt.timedelta(days=7 * k)).isoformat(),
                                    start_time_from="metadata", report=_report(leak, warning=rig == "rig H"),
                                    limits={"leakage_internal_left": "5x baseline"} if rig == "rig G" else {},
                                    report_html=str(page)))
        h.record(LogOutcome(path="/logs/H/broken_week.csv.gz", sha256="f" * 64, format="csv", rig="rig H",
                            start_time=(START + dt.timedelta(days=70)).isoformat(), start_time_from="mtime",
                            status="error", error="corrupt or truncated file; re-export the log"))
    fleet = root / "pages" / "fleet.html"
    r = rigid_cli("fleet", "--db", str(db), "--html", str(fleet))
    return {"root": root, "db": db, "fleet": fleet, "run": r}


def _hrefs(page: Path) -> list[str]:
    return [html.unescape(h) for h in re.findall(r'<a href="([^"]+)"', page.read_text(encoding="utf-8"))]


def test_the_fleet_shows_the_latest_reports_verdict_beside_the_trend(recorded):
    r = recorded["run"]
    assert r.returncode == 4, r.stdout + r.stderr           # rig H's reports say "Look at": not healthy
    lines = {ln.split(":")[0]: ln for ln in r.stdout.splitlines() if ln.startswith("rig ")}
    assert lines["rig H"] == "rig H: look at - latest report: look at (w09.parquet); trend: healthy"
    assert lines["rig G"].startswith("rig G: act - ") and "reaches the 5x baseline limit" in lines["rig G"]
    text = recorded["fleet"].read_text(encoding="utf-8")
    row = text[text.index(">rig H</a>"):]
    row = row[:row.index('<tr class="rig">') if '<tr class="rig">' in row else None]
    # shown: look at; beside it the trend (healthy) and the latest report's verdict in its words
    assert re.search(r'>look at</span><br><span class="muted">trend:</span> <span[^>]*>healthy</span>', row)
    assert re.search(r'latest report:</span> <span[^>]*>Look at</span> w09\.parquet', row)
    assert ">healthy</span> 0" in text                      # no rig counted healthy


def test_failed_logs_are_named_on_the_fleet_and_trend_pages(recorded):
    fleet = recorded["fleet"].read_text(encoding="utf-8")
    assert "<b>broken_week.csv.gz</b> (corrupt or truncated file; re-export the log)" in fleet
    page = recorded["fleet"].parent / "fleet_trends" / trend_page_name("rig H")
    text = page.read_text(encoding="utf-8")
    assert "<b>broken_week.csv.gz</b>" in text and "corrupt or truncated file" in text


def test_links_between_fleet_trend_and_reports_are_relative_and_survive_a_move(recorded, tmp_path):
    moved = tmp_path / "elsewhere" / "plant"
    shutil.copytree(recorded["root"], moved)
    fleet = moved / "pages" / "fleet.html"
    hrefs = _hrefs(fleet)
    trend_pages = [h for h in hrefs if h.startswith("fleet_trends/")]
    assert sorted(trend_pages) == sorted(f"fleet_trends/{trend_page_name(r)}" for r in ("rig G", "rig H"))
    reports = [h for h in hrefs if h.endswith(".report.html")]
    assert reports == ["../reports/rig%20G/w11.report.html", "../reports/rig%20H/w09.report.html"] or \
        sorted(reports) == ["../reports/rig%20G/w11.report.html", "../reports/rig%20H/w09.report.html"]
    from urllib.parse import unquote

    for h in hrefs:
        assert not h.startswith(("/", "file:", "http")), h
        assert (fleet.parent / unquote(h)).resolve().is_file(), h
    for tp in trend_pages:
        page = fleet.parent / tp
        links = _hrefs(page)
        assert "../fleet.html" in links                       # back to the fleet
        per_log = [x for x in links if x.endswith(".report.html")]
        assert len(set(per_log)) == (12 if "rig-G" in tp else 10)  # every analysed log's report
        for x in links:
            assert (page.parent / unquote(x)).resolve().is_file(), x


def _labels(svg: str) -> list[str]:
    return [html.unescape(t) for t in re.findall(r">([^<>]+)</text>", svg)]


def test_a_trend_plot_is_in_engineering_units_with_real_ticks_and_draws_the_growth_and_forecast(recorded):
    with open_history(recorded["db"]) as h:
        t = trend(h, "rig G")
    s = t.get("leakage_internal_left_m5_per_Ns")
    assert s.status == "act" and s.growth["finding"] and s.forecast and not s.forecast["crossed"]
    out = svg_plot(s, width=420, height=190, fig_id="g")
    labels = _labels(out)
    assert "internal leakage left [l/min/bar]" in labels
    ticks = [x for x in labels if re.fullmatch(r"[−\-]?[0-9.]+", x) and x != s.times[0][:4]]  # not the year
    assert len(ticks) >= 3, labels                             # more than a min and a max
    assert not any(re.search(r"[0-9]e[+\-−]?[0-9]|×10", x) for x in labels), labels   # no exponent notation
    values = sorted(float(x.replace("−", "-")) for x in ticks)
    assert 0.005 < values[-1] < 1.0                            # l/min/bar, not m^5/(N s)
    months = {x for x in labels if x in ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep")}
    assert len(months) >= 3, labels                            # date ticks, not the first and last date only
    strokes = re.findall(r"stroke: (#[0-9a-f]{6})", out)
    assert GROWTH in strokes and LIMIT in strokes              # the growth line and the limit
    assert re.search(rf'style="fill: {GROWTH}; (?:fill-)?opacity: 0.13', out)  # its 95 % band
    # the line drawn is the trend's own: it meets the limit on the forecast date
    curve = growth_curve(s, until=s.forecast["date"] + "T00:00:00+00:00")
    assert curve["value"][-1] == pytest.approx(s.limit["value"], rel=0.01)
    assert curve["times"][0].isoformat() == s.times[0]
    first = math.exp(s.growth["log_intercept"])
    assert first == pytest.approx(s.values[0], rel=0.06)     # the fit starts at the first values
    assert svg_plot(s, width=420, height=190, fig_id="g") == out  # deterministic


def test_no_growth_line_where_the_trend_found_none(recorded):
    with open_history(recorded["db"]) as h:
        t = trend(h, "rig H")
    s = t.get("leakage_internal_left_m5_per_Ns")
    assert s.status == "healthy" and not s.growth["finding"]
    out = svg_plot(s, fig_id="h")
    assert GROWTH not in out and "internal leakage left [l/min/bar]" in _labels(out)


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it)")
def test_fleet_and_trend_pages_in_chromium_at_1400_px_and_in_print(recorded, tmp_path):
    out = artifacts(tmp_path)
    pages = [recorded["fleet"], *sorted((recorded["fleet"].parent / "fleet_trends").glob("*.html"))]
    figures = {}
    with Browser(tmp_path / "profile") as b:
        for p in pages:
            b.open(p, width=1400)
            o = b.eval(OVERFLOW_JS)
            assert o["scrollWidth"] <= 1400 and o["wide"] == [], (p.name, o)
            n_svg = b.eval("document.querySelectorAll('svg.figure').length")
            assert n_svg >= 2
            w, h = b.screenshot(out / f"{p.stem}-1400.png")
            b.media("print", width=A4_LANDSCAPE_PX)
            o = b.eval(OVERFLOW_JS)
            assert o["wide"] == [], (p.name, o)
            n_pages = b.pdf(out / f"{p.stem}-print.pdf")
            pw, ph = b.screenshot(out / f"{p.stem}-print.png")
            assert n_pages >= 1
            figures[p.name] = {"height_px": h, "screenshot": [w, h], "print_screenshot": [pw, ph], "pdf_pages": n_pages}
    (out / "history-pages.json").write_text(json.dumps(figures, indent=1), encoding="utf-8")
    print(json.dumps(figures))


def test_a_forecast_beyond_the_calendar_keeps_the_plot_on_the_logs():
    """A crossing told as the calendar's last day (year 30000): the line goes as far as the plot
    looks ahead (twice the logs' span), the axis stays near the logs, nothing fails."""
    from rigid.history.trend import SeriesTrend

    times = tuple(f"2026-0{m}-01T00:00:00+00:00" for m in range(1, 10))
    vals = tuple(1e-12 * 1.001**k for k in range(9))
    g = {"rate_per_month": 0.001, "lo": 0.0, "hi": 0.002, "z": 5, "significant": True, "finding": True, "t0": times[0],
         "log_intercept": math.log(1e-12), "log_slope_per_day": 3e-5, "log_cov": [[1e-8, 0], [0, 1e-14]]}
    s = SeriesTrend(name="leakage_internal_left_m5_per_Ns", label="internal leakage left", unit="m^5/(N s)",
                    times=times, values=vals, stds=tuple(v * 0.01 for v in vals), logs=("a",) * 9, growth=g,
                    limit={"value": 1e-9, "text": "1000x baseline"}, status="look at",
                    forecast={"crossed": False, "date": "9999-12-30", "lo": "3000-01-01", "hi": None})
    out = svg_plot(s, fig_id="far")
    years = {x for x in _labels(out) if re.fullmatch(r"20[0-9]{2}", x)}
    assert years and all(2026 <= int(y) <= 2028 for y in years), years   # not an 8000-year axis
    assert GROWTH in out

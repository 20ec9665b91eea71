"""The HTML report read at a glance: a table of contents, the verdict and every table before the
figures, the figures in collapsible sections (``<details>``, no script) that a printout opens, and
tables that fit; checked in headless Chromium at 1400 px and in print emulation (A4), with the
screenshots and the PDF in the test artifacts (``$RIGID_ARTIFACTS`` or pytest's ``tmp_path``)."""

from __future__ import annotations

import json
import re

import pytest

from rigid.report import build_report, render_html
from rigid.report.html import rel_std_text
from tests._browser import A4_PORTRAIT_PX, CHROMIUM, OVERFLOW_JS, Browser, artifacts
from tests.report.conftest import contract_modes


@pytest.fixture(scope="module")
def page(tmp_path_factory, plant_log, plant_diagnosis):
    """A report with a baseline (the widest parameter table) and every figure."""
    from tests.report.conftest import FIT, PARAMETERS

    base = build_report(plant_log, modes=contract_modes(), parameters=PARAMETERS, fit=FIT, diagnosis=plant_diagnosis)
    params = dict(PARAMETERS, leakage_internal_left_m5_per_Ns={"value": 5e-12, "std": 2e-13, "unit": "m^5/(N s)"})
    rep = build_report(plant_log, modes=contract_modes(), parameters=params, fit=FIT, diagnosis=plant_diagnosis,
                       baseline=base, baseline_path="baseline.json")
    path = tmp_path_factory.mktemp("pages") / "report.html"
    render_html(rep, plant_log, plant_diagnosis, path=path)
    return path


def test_relative_std_is_never_zero_percent():
    assert rel_std_text(12010.0, 1.2) == "< 0.1 %"              # 0.01 %: not "0.0 %"
    assert rel_std_text(2.9765e6, 9.4e3) == "0.32 %"
    assert rel_std_text(1594.0, 43.0) == "2.7 %"
    assert rel_std_text(-2.1e5, 2.0e5) == "95 %"
    assert rel_std_text(5.0, 0.0) == "0 %" and rel_std_text(None, 1.0) == "—" and rel_std_text(0.0, 1.0) == "—"


def test_contents_verdict_and_tables_first_figures_collapsible(page):
    text = page.read_text(encoding="utf-8")
    assert "<script" not in text
    nav = re.search(r'<nav id="contents">(.*?)</nav>', text, flags=re.S)
    assert nav is not None and text.index('<nav id="contents">') < text.index('id="verdict"')
    targets = re.findall(r'href="#([^"]+)"', nav.group(1))
    for anchor in ("verdict", "modes", "parameters", "health", "bands", "fit", "warnings", "figures",
                   "fig-time-section", "fig-frf-section"):
        assert anchor in targets, anchor
    for anchor in targets:
        assert f'id="{anchor}"' in text, anchor                   # every entry leads somewhere
    first_figure = text.index("<details")
    for section in ("verdict", "modes", "parameters", "health", "bands", "fit"):
        assert text.index(f'id="{section}"') < first_figure, section
    assert text.rindex("</table>", 0, first_figure) > text.index('id="parameters"')
    # every figure sits in its own closed <details>, its title the summary
    figs = re.findall(r'<details class="fig" id="([^"]+)-section"><summary>([^<]+)</summary><figure><svg id="\1"', text)
    assert [f for f, _ in figs] == ["fig-time", "fig-stroke", "fig-pressure", "fig-frf", "fig-spectrogram"]
    assert text.count('<details class="fig"') == text.count('class="figure"') and "<details open" not in text
    assert re.search(r"@media print\{.*details::details-content\{content-visibility:visible", text, flags=re.S)
    assert "rel. std" in text and ">0.0 %<" not in text


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it)")
def test_report_in_chromium_at_1400_px_and_in_print(page, tmp_path):
    out = artifacts(tmp_path)
    with Browser(tmp_path / "profile") as b:
        b.open(page, width=1400)
        o = b.eval(OVERFLOW_JS)
        assert o["scrollWidth"] <= 1400 and o["wide"] == [], o
        shown = b.eval("Array.from(document.querySelectorAll('svg.figure')).map(s => s.checkVisibility())")
        assert shown and not any(shown)                           # closed on screen
        tables = b.eval("Array.from(document.querySelectorAll('table')).map(t => t.getBoundingClientRect().right)")
        body = b.eval("document.body.getBoundingClientRect().right")
        assert max(tables) <= body + 0.5                           # every table inside the page's column
        toc = b.eval("document.querySelectorAll('nav#contents a').length")
        assert toc >= 12
        w, h = b.screenshot(out / "report-1400.png")
        # a reader opens one figure: it shows, at full width
        b.eval("document.getElementById('fig-frf-section').open = true")
        assert b.eval("document.getElementById('fig-frf').checkVisibility()")
        assert b.eval("document.getElementById('fig-frf').getBoundingClientRect().width") > 1000
        b.eval("document.getElementById('fig-frf-section').open = false")
        b.media("print", width=A4_PORTRAIT_PX)
        o = b.eval(OVERFLOW_JS)
        assert o["wide"] == [], o
        sizes = b.eval("Array.from(document.querySelectorAll('svg.figure')).map(s => "
                       "[s.checkVisibility(), s.getBoundingClientRect().width, s.getBoundingClientRect().height])")
        assert all(v and wd <= A4_PORTRAIT_PX + 0.5 and ht > 150 for v, wd, ht in sizes), sizes  # open in print
        pw, ph = b.screenshot(out / "report-print.png")
        pages = b.pdf(out / "report-print.pdf")
    assert 2 <= pages <= 20
    figures = {"height_px": h, "screenshot": [w, h], "print_screenshot": [pw, ph], "pdf_pages": pages}
    (out / "report-page.json").write_text(json.dumps(figures, indent=1), encoding="utf-8")
    print(json.dumps(figures))

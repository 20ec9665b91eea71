"""The HTML report declares a Content-Security-Policy: the page loads nothing and runs nothing.

Checked statically (the meta tag comes first in <head>, before any style or image) and, where
Debian's chromium is installed, functionally: a script injected into a copy of the report does
not run, while the figures still render (tests/hardening/test_hard_browser.py checks the rest).
"""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from rigid.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture
def report_page(plant_log, tmp_path):
    out = tmp_path / "r.html"
    assert main(["analyze", str(plant_log), "--html", str(out)]) == 0
    return out


def test_csp_meta_is_first_in_head(report_page):
    from rigid.report.html import CONTENT_SECURITY_POLICY

    page = report_page.read_text()
    head = page[: page.index("</head>")]
    meta = f'<meta http-equiv="Content-Security-Policy" content="{CONTENT_SECURITY_POLICY}">'
    assert meta in head
    assert head.index(meta) < head.index("<style>") and "<img" not in head
    assert "default-src 'none'" in CONTENT_SECURITY_POLICY and "script-src" not in CONTENT_SECURITY_POLICY
    assert "<script" not in page


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed")
def test_an_injected_script_does_not_run(report_page, tmp_path):
    page = report_page.read_text()
    injected = tmp_path / "injected.html"
    injected.write_text(page.replace("<body>", "<body><script>document.title='script ran';"
                                     "document.body.setAttribute('data-ran','yes')</script>", 1))
    r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                        f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=5000", "--dump-dom",
                        injected.as_uri()], capture_output=True, text=True, timeout=180)
    assert "<body" in r.stdout, r.stderr[-800:]
    assert 'data-ran="yes"' not in r.stdout and "<title>script ran</title>" not in r.stdout
    assert len(re.findall(r'<svg id="fig-[^"]*" class="figure"', r.stdout)) >= 1  # the figures are still there

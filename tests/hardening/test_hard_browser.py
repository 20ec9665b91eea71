"""The HTML report in a real browser: headless Chromium.

``rigid analyze --html`` on a short simulated log; the report opens in headless Chromium with no
console errors and no network request, every figure (inline SVG) has a non-zero rendered size
and drawn content (paths with data, laid-out text), and the screenshot is not blank.  Chromium
is Debian's ``chromium`` (``.ci/run`` installs it); without it the tests skip and say so.

The report has no script of its own, so the checks run from a probe script inserted at the top
of a *copy* of the report (the file rigid wrote is untouched): it records errors (``error``
events in the capture phase catch broken images too, ``console.error`` is wrapped) and, on
``load``, the figures' sizes and drawn elements, the sizes of any ``<img>``, and every
resource the page fetched (Resource Timing), and writes them as JSON into the DOM, which
``--dump-dom`` prints.
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it: "
                                                          "apt-get install -y chromium)")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-default-apps", "--disable-extensions", "--mute-audio", "--hide-scrollbars"]
FIGURES = ("fig-time", "fig-stroke", "fig-pressure", "fig-frf", "fig-spectrogram")

PROBE = """<script>
window.__rigidErrors = [];
window.addEventListener('error', function (e) {
  var t = e.target || {};
  window.__rigidErrors.push('error: ' + (e.message || '') + ' ' + (t.id || '') + ' ' + String(t.src || e.filename || '').slice(0, 80));
}, true);
var __ce = console.error;
console.error = function () { window.__rigidErrors.push('console.error: ' + Array.prototype.join.call(arguments, ' ')); __ce.apply(console, arguments); };
window.addEventListener('load', function () {
  var imgs = Array.prototype.map.call(document.images, function (i) {
    var r = i.getBoundingClientRect();
    return {id: i.id, natural: [i.naturalWidth, i.naturalHeight], rendered: [r.width, r.height], complete: i.complete};
  });
  var figs = Array.prototype.map.call(document.querySelectorAll('svg.figure'), function (s) {
    var r = s.getBoundingClientRect();
    var paths = Array.prototype.filter.call(s.querySelectorAll('path'), function (p) {
      return (p.getAttribute('d') || '').length > 8; }).length;
    var texts = Array.prototype.filter.call(s.querySelectorAll('text'), function (t) {
      var b = t.getBBox(); return b.width > 0 && b.height > 0; }).length;
    return {id: s.id, rendered: [r.width, r.height], paths: paths, texts: texts, images: s.querySelectorAll('image').length};
  });
  var res = performance.getEntriesByType('resource').map(function (r) { return r.name.slice(0, 200); });
  var pre = document.createElement('pre');
  pre.id = 'rigid-probe';
  pre.textContent = JSON.stringify({images: imgs, figures: figs, resources: res, errors: window.__rigidErrors, url: location.href.slice(0, 200)});
  document.body.appendChild(pre);
});
</script>"""


def _chromium(args: list[str], profile: Path) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0",
                           *args], capture_output=True, text=True, timeout=180)


def _with_probe(page: str) -> str:
    m = re.search(r"<head[^>]*>", page, flags=re.IGNORECASE)
    if m is None:
        return PROBE + page
    return page[:m.end()] + PROBE + page[m.end():]


def browser_problems(report_html: Path, work: Path) -> list[str]:
    """What is wrong with the report in Chromium (empty list: nothing)."""
    probe_page = work / "probe.html"
    probe_page.write_text(_with_probe(report_html.read_text(encoding="utf-8")), encoding="utf-8")
    r = _chromium(["--virtual-time-budget=10000", "--window-size=1200,2400", "--dump-dom", probe_page.as_uri()],
                  work / "profile-dom")
    m = re.search(r'<pre id="rigid-probe">(.*?)</pre>', r.stdout, flags=re.DOTALL)
    if m is None:
        return [f"the probe did not run (chromium exit {r.returncode}): {r.stderr[-800:]}"]
    probe = json.loads(html.unescape(m.group(1)))
    problems = [e for e in probe["errors"]]
    problems += [f"console: {ln}" for ln in r.stderr.splitlines() if "CONSOLE" in ln and ("ERROR" in ln or "Uncaught" in ln)]
    problems += [f"network request: {u}" for u in probe["resources"] if not u.startswith(("file:", "data:"))]
    seen = {fg["id"] for fg in probe["figures"]}
    problems += [f"figure {f} missing" for f in FIGURES if f not in seen]
    for fg in probe["figures"]:
        if not (min(fg["rendered"]) > 50 and fg["paths"] >= 3 and fg["texts"] >= 4):
            problems.append(f"figure {fg['id']} blank or not rendered: rendered {fg['rendered']}, "
                            f"{fg['paths']} drawn paths, {fg['texts']} texts laid out")
    spec = next((fg for fg in probe["figures"] if fg["id"] == "fig-spectrogram"), None)
    if spec is not None and spec["images"] < 1:
        problems.append("figure fig-spectrogram has no raster")
    for im in probe["images"]:
        if not (im["complete"] and min(im["natural"]) > 0 and min(im["rendered"]) > 0):
            problems.append(f"image {im['id'] or '?'} not rendered: natural {im['natural']}, rendered {im['rendered']}")
    # a static look too: no http(s) or protocol-relative reference anywhere in the file
    text = report_html.read_text(encoding="utf-8")
    problems += [f"external reference: {u}" for u in re.findall(r"""(?:src|href)\s*=\s*["']?((?:https?:)?//[^"'\s>]+)""", text)]
    problems += [f"external url(): {u}" for u in re.findall(r"url\(\s*['\"]?((?:https?:)?//[^)'\"]+)", text)]
    return problems


@pytest.fixture(scope="module")
def report_html(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("browser")
    log = d / "heave.csv.gz"
    run = [sys.executable, "-m", "rigid.cli"]
    subprocess.run([*run, "simulate", "--preset", "plant", "--stroke", "6mm", "--duration", "12", "--noise",
                    "--seed", "5", "-o", str(log)], check=True, capture_output=True, timeout=300)
    out = d / "report.html"
    r = subprocess.run([*run, "analyze", str(log), "--html", str(out), "--json", str(d / "report.json")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return out


def test_report_renders_in_chromium_without_errors_or_requests(report_html, tmp_path):
    assert browser_problems(report_html, tmp_path) == []


def test_screenshot_is_not_blank(report_html, tmp_path):
    from PIL import Image

    shot = tmp_path / "report.png"
    r = _chromium([f"--screenshot={shot}", "--window-size=1200,2400", report_html.as_uri()], tmp_path / "profile-shot")
    assert shot.exists(), r.stderr[-1500:]
    with Image.open(shot) as im:
        assert im.size == (1200, 2400)
        colours = im.convert("RGB").getcolors(maxcolors=1 << 20)
    assert colours is None or len(colours) > 50, f"screenshot looks blank: {len(colours)} colours"


def test_the_probe_sees_a_broken_figure(report_html, tmp_path):
    """Negative control: the same report with one figure emptied must be caught."""
    broken = tmp_path / "broken.html"
    text = report_html.read_text(encoding="utf-8")
    text, n = re.subn(r'(<svg id="fig-frf"[^>]*>).*?(</svg>\s*<figcaption>)', r"\1\2", text, flags=re.S)
    assert n == 1
    broken.write_text(text, encoding="utf-8")
    problems = browser_problems(broken, tmp_path)
    assert any("fig-frf" in p for p in problems), problems

"""Headless Chromium driven over the DevTools protocol on a pipe (``--remote-debugging-pipe``).

No browser library is needed: Chromium reads NUL-terminated JSON commands on file descriptor 3
and writes its answers and events on descriptor 4.  :class:`Browser` opens a page at a given
width, evaluates JavaScript in it, switches the emulated media to ``print``, takes full-page
screenshots and prints to PDF, so that the tests see a page as a reader (and a printer) does.

Chromium is Debian's ``chromium`` (``.ci/run`` installs it); :data:`CHROMIUM` is None without it.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import time
from pathlib import Path
from typing import Any

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-default-apps", "--disable-extensions", "--mute-audio", "--hide-scrollbars"]


#: the printable width of A4 in CSS pixels (96 per inch) inside the 10 mm side margins of the pages'
#: print styles: portrait (the report), landscape (the trend and fleet pages)
A4_PORTRAIT_PX = round((210 - 20) / 25.4 * 96)
A4_LANDSCAPE_PX = round((297 - 20) / 25.4 * 96)


class BrowserError(RuntimeError):
    """Chromium answered a command with an error, or did not answer in time."""


class Browser:
    """One headless Chromium with one page (a context manager)."""

    def __init__(self, profile: Path, *, timeout_s: float = 120.0) -> None:
        assert CHROMIUM is not None
        self._to_chrome_r, self._to_chrome_w = os.pipe()
        self._from_chrome_r, self._from_chrome_w = os.pipe()
        # the child's fd 3 reads our commands, its fd 4 writes the answers
        self._proc = subprocess.Popen(
            [CHROMIUM, *FLAGS, "--remote-debugging-pipe", f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            pass_fds=(3, 4), preexec_fn=self._fds)
        os.close(self._to_chrome_r)
        os.close(self._from_chrome_w)
        self._buf = b""
        self._id = 0
        self._timeout = timeout_s
        self.events: list[dict[str, Any]] = []
        targets = self._call("Target.getTargets")["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self._session = self._call("Target.attachToTarget", targetId=page["targetId"], flatten=True)["sessionId"]
        for domain in ("Page", "Runtime"):
            self.call(f"{domain}.enable")

    def _fds(self) -> None:  # in the child, before exec: the pipe ends to 3 and 4 (by way of fds >= 10)
        import fcntl

        r = fcntl.fcntl(self._to_chrome_r, fcntl.F_DUPFD, 10)
        w = fcntl.fcntl(self._from_chrome_w, fcntl.F_DUPFD, 10)
        os.dup2(r, 3)
        os.dup2(w, 4)

    # -- protocol ------------------------------------------------------------------------------
    def _send(self, method: str, params: dict[str, Any], session: str | None) -> int:
        self._id += 1
        msg: dict[str, Any] = {"id": self._id, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        os.write(self._to_chrome_w, json.dumps(msg).encode() + b"\0")
        return self._id

    def _read(self) -> dict[str, Any]:
        import select

        end = time.monotonic() + self._timeout
        while b"\0" not in self._buf:
            left = end - time.monotonic()
            if left <= 0 or not select.select([self._from_chrome_r], [], [], left)[0]:
                raise BrowserError("chromium did not answer in time")
            chunk = os.read(self._from_chrome_r, 1 << 20)
            if not chunk:
                raise BrowserError("chromium closed the pipe")
            self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        out: dict[str, Any] = json.loads(raw)
        return out

    def _call(self, method: str, session: str | None = None, **params: Any) -> dict[str, Any]:
        i = self._send(method, params, session)
        while True:
            m = self._read()
            if m.get("id") == i:
                if "error" in m:
                    raise BrowserError(f"{method}: {m['error']}")
                res: dict[str, Any] = m.get("result", {})
                return res
            if "method" in m:
                self.events.append(m)

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """A command to the page's session."""
        return self._call(method, self._session, **params)

    def wait_for(self, event: str) -> dict[str, Any]:
        for k, m in enumerate(self.events):
            if m.get("method") == event:
                return self.events.pop(k)
        while True:
            m = self._read()
            if m.get("method") == event:
                return m
            self.events.append(m)

    # -- the page --------------------------------------------------------------------------------
    def open(self, path: Path, *, width: int, height: int = 900) -> None:
        """Load ``path`` in a viewport ``width`` CSS pixels wide (screen media)."""
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1,
                  mobile=False)
        self.call("Emulation.setEmulatedMedia", media="screen")
        self.events.clear()
        self.call("Page.navigate", url=path.resolve().as_uri())
        self.wait_for("Page.loadEventFired")

    def media(self, media: str, *, width: int | None = None, height: int = 900) -> None:
        """Emulate ``screen`` or ``print`` media, in a viewport ``width`` CSS pixels wide (for
        print: the paper's printable width, e.g. :data:`A4_PORTRAIT_PX`)."""
        if width is not None:
            self.call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1,
                      mobile=False)
        self.call("Emulation.setEmulatedMedia", media=media)

    def eval(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page (JSON-serialisable)."""
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise BrowserError(f"{expression[:60]}...: {r['exceptionDetails'].get('text')}")
        return r["result"].get("value")

    def screenshot(self, out: Path) -> tuple[int, int]:
        """A full-page PNG of what is shown; returns its size in pixels."""
        w, h = self.eval("[document.documentElement.scrollWidth, document.documentElement.scrollHeight]")
        data = self.call("Page.captureScreenshot", format="png", captureBeyondViewport=True,
                         clip={"x": 0, "y": 0, "width": w, "height": h, "scale": 1})["data"]
        out.write_bytes(base64.b64decode(data))
        return int(w), int(h)

    def pdf(self, out: Path) -> int:
        """Print the page to PDF (A4, the page's own print style); returns the number of pages."""
        import re

        data = base64.b64decode(self.call("Page.printToPDF", paperWidth=8.27, paperHeight=11.69,
                                          preferCSSPageSize=True)["data"])
        out.write_bytes(data)
        return len(re.findall(rb"/Type\s*/Page(?![s\w])", data))

    def close(self) -> None:
        try:
            self._send("Browser.close", {}, None)
            self._proc.wait(timeout=20)
        except (OSError, subprocess.TimeoutExpired):
            self._proc.kill()
            self._proc.wait()
        for fd in (self._to_chrome_w, self._from_chrome_r):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> "Browser":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def artifacts(tmp_path: Path) -> Path:
    """Where screenshots go: ``$RIGID_ARTIFACTS`` when set (created), else ``tmp_path``."""
    d = os.environ.get("RIGID_ARTIFACTS")
    if not d:
        return tmp_path
    p = Path(d)
    p.mkdir(parents=True, exist_ok=True)
    return p


#: the page overflows sideways: the document, or any element, wider than the viewport
OVERFLOW_JS = """(() => {
  const W = document.documentElement.clientWidth;
  const wide = [];
  for (const el of document.querySelectorAll('body *')) {
    const r = el.getBoundingClientRect();
    if (r.width > 0 && r.right > W + 0.5 && getComputedStyle(el).position !== 'fixed') {
      wide.push((el.id ? '#' + el.id : el.tagName.toLowerCase() + (el.className && el.className.baseVal === undefined
                 ? '.' + el.className : '')) + ' right=' + Math.round(r.right));
    }
  }
  return {viewport: W, scrollWidth: document.documentElement.scrollWidth, wide: wide.slice(0, 10)};
})()"""

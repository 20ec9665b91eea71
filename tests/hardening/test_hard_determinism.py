"""Determinism: the same logs analysed twice give byte-identical JSON (joint analysis
with ``--baseline``) and byte-identical HTML, apart from the ``generated`` timestamp."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

_STAMP = re.compile(rb"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(?:\.\d+)?Z")


def _rigid(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rigid.cli", *argv], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("determinism")
    heave, pitch = d / "heave.csv.gz", d / "pitch.mcap"
    for out, exc, seed in ((heave, "heave", "21"), (pitch, "pitch", "22")):
        r = _rigid("simulate", "--preset", "plant", "--excitation", exc, "--stroke", "4mm", "--duration", "10",
                   "--noise", "--seed", seed, "-o", str(out))
        assert r.returncode == 0, r.stderr
    return heave, pitch


def _without_stamp(b: bytes) -> bytes:
    return _STAMP.sub(b"<generated>", b)


def test_joint_analysis_with_baseline_is_byte_identical(logs, tmp_path):
    heave, pitch = logs
    base = tmp_path / "base.json"
    assert _rigid("analyze", str(heave), "--json", str(base)).returncode == 0  # an earlier report
    outs = []
    for i in range(2):
        js, page = tmp_path / f"r{i}.json", tmp_path / f"r{i}.html"
        r = _rigid("analyze", str(heave), str(pitch), "--baseline", str(base), "--json", str(js), "--html", str(page))
        assert r.returncode == 0, r.stderr
        outs.append((js.read_bytes(), page.read_bytes()))
    (j0, h0), (j1, h1) = outs
    assert b'"health": {' in j0  # the baseline was compared
    assert len(_STAMP.findall(j0)) == 1
    assert _without_stamp(j0) == _without_stamp(j1)
    assert _without_stamp(h0) == _without_stamp(h1)
    assert b'<svg id="fig-time" class="figure"' in h0

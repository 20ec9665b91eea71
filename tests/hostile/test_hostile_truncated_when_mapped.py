"""Another program truncates a log the moment rigid maps it into memory, through the command line.

A memory map of a file that shrinks under it faults on the first page beyond the new end: the
process dies of SIGBUS (exit 135, no message), and inside ``rigid batch`` the worker with it.
rigid reads its logs instead of mapping them; a map must never come back without a guard. The
child process gets a ``sitecustomize`` that truncates the log to half (plus a few bytes, so the
cut falls mid-row) right after any ``pyarrow.memory_map`` or ``mmap.mmap`` of it, and leaves a
marker file when it did: the run must end with exit 0 or 1 and one line, never a signal.
"""

from __future__ import annotations

import datetime as dt
import os
import signal
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.hostile.conftest import run_cli

_SITE = '''
import mmap, os
MARK = os.environ["RIGID_TEST_MAP_MARK"]
def _cut(path):
    path = os.fspath(path)
    if "trunc" in os.path.basename(path):
        os.truncate(path, os.path.getsize(path) // 2 + 7)
        open(MARK, "a").write(path + "\\n")
try:
    import pyarrow as pa
    _pa_map = pa.memory_map
    def _map(path, mode="r"):
        m = _pa_map(path, mode)
        _cut(path)
        return m
    pa.memory_map = _map
except ImportError:
    pass
_mmap = mmap.mmap
class _Map(_mmap):
    def __new__(cls, fileno, *a, **k):
        m = _mmap.__new__(cls, fileno, *a, **k)
        try:
            _cut(os.readlink(f"/proc/self/fd/{fileno}"))
        except OSError:
            pass
        return m
mmap.mmap = _Map
'''


def _frame(n: int = 60_000) -> pd.DataFrame:
    t = np.arange(n) / 1000.0
    return pd.DataFrame({"t": t, "z": 1e-3 * np.sin(7 * t), "p_a": 5e6 + 1e3 * np.cos(t), "p_b": 5e6 - t})


def _logs(folder: Path) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    df = _frame()
    start = dt.datetime(2026, 3, 2, 8, 0, tzinfo=dt.timezone.utc)
    stamps = [(start + dt.timedelta(milliseconds=i)).isoformat(timespec="milliseconds") for i in range(len(df))]
    csv = folder / "m_trunc.csv"
    df.assign(t=stamps).to_csv(csv, index=False)
    pq = folder / "p_trunc.parquet"
    df.to_parquet(pq, index=False)
    for p in (csv, pq):
        p.with_suffix(".rig.toml").write_text('[rig]\nname = "rig T"\ndof = 1\n')
    return {"csv": csv, "parquet": pq}


def _env(tmp_path: Path) -> tuple[dict[str, str], Path]:
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(_SITE)
    mark = tmp_path / "mapped.txt"
    env = dict(os.environ, RIGID_TEST_MAP_MARK=str(mark))
    env["PYTHONPATH"] = os.pathsep.join([str(site), *filter(None, [os.environ.get("PYTHONPATH")])])
    return env, mark


def _no_signal(r, what: str) -> None:
    assert r.returncode >= 0, f"{what}: killed by {signal.Signals(-r.returncode).name}; stderr {r.stderr[-300:]!r}"
    assert r.returncode not in (128 + signal.SIGBUS, 3), f"{what}: exit {r.returncode}: {r.stderr[-300:]!r}"
    assert "Traceback" not in r.stderr, r.stderr[-500:]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc/self/fd names a mapped file on Linux")
@pytest.mark.parametrize("kind", ["csv", "parquet"])
def test_analyze_of_a_log_truncated_when_mapped_ends_with_one_line(tmp_path: Path, kind: str) -> None:
    log = _logs(tmp_path / "logs")[kind]
    env, mark = _env(tmp_path)
    r = run_cli("analyze", str(log), "--json", str(tmp_path / "r.json"), "-q", env=env, timeout=600)
    _no_signal(r, f"rigid analyze {log.name}")
    assert r.returncode in (0, 1)
    if mark.exists():  # it was mapped and cut: the error names the file, on one line
        assert r.returncode == 1 and str(log) in r.stderr


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc/self/fd names a mapped file on Linux")
def test_batch_over_logs_truncated_when_mapped_analyses_or_reports_each(tmp_path: Path) -> None:
    """A worker that died of SIGBUS stopped the whole batch, with exit 0."""
    logs = _logs(tmp_path / "logs")
    env, mark = _env(tmp_path)
    r = run_cli("batch", str(tmp_path / "logs"), "--db", f"sqlite:///{tmp_path / 'h.db'}", "--workers", "1",
                env=env, timeout=900)
    _no_signal(r, "rigid batch")
    # every log is accounted for: analysed, or failed with its own line (these rig files give no
    # piston area), none left "not analysed" by a dead worker
    assert r.returncode in (0, 1) and f"{len(logs)} logs:" in r.stdout, r.stdout
    assert "not analysed" not in r.stdout and "died" not in r.stdout + r.stderr, r.stdout
    if mark.exists():  # mapped and cut: the cut log's line names it
        assert all(str(p) in r.stdout for p in logs.values()), r.stdout

"""The Python batch of docs/history.md from a script: with its ``__main__`` guard it works; without
it, one line saying so (never "re-run to complete"); small batches run in the calling process."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import _fleet
from rigid.history import batch as batch_mod
from rigid.history import run_batch
from rigid.history.store import LogOutcome

DOCS = Path(__file__).resolve().parents[2] / "docs" / "history.md"
ROOT = Path(__file__).resolve().parents[2]


def _docs_example() -> str:
    """The code block of docs/history.md's "Python" section."""
    text = DOCS.read_text(encoding="utf-8").split("\n## Python\n", 1)[1]
    return re.search(r"```python\n(.*?)```", text, re.S).group(1)


@pytest.fixture(scope="module")
def two_logs(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("logs")
    for week in (0, 1):
        _fleet.write_log(folder, "caster 2", week, seed=20 + week)
    return folder


def _run_script(code: str, folder: Path, cwd: Path) -> subprocess.CompletedProcess:
    script = cwd / "fleet_script.py"
    script.write_text(code.replace("/data/oscillators", str(folder)), encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, str(script)], cwd=cwd, capture_output=True, text=True, timeout=600,
                          env=env)


def test_the_docs_example_saved_as_a_script_works(two_logs, tmp_path):
    code = _docs_example()
    assert 'if __name__ == "__main__":' in code and "workers=2" in code  # the workers are used
    r = _run_script(code, two_logs, tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "2 logs: 2 analysed, 0 failed, 0 skipped" in r.stdout
    assert "caster 2" in r.stdout and "Traceback" not in r.stderr


def test_without_the_guard_one_line_says_so(two_logs, tmp_path):
    lines = _docs_example().splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("if __name__"))
    unguarded = "\n".join(lines[:i]) + "\n" + textwrap.dedent("\n".join(lines[i + 1:])) + "\n"
    r = _run_script(unguarded, two_logs, tmp_path)
    assert r.returncode == 1
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("rigid.history.batch.MainGuardMissing: run_batch with worker processes was called at "
                           f"the top level of {tmp_path / 'fleet_script.py'}")
    assert 'put the call under `if __name__ == "__main__":`' in last and "workers=0" in last
    # the workers exit quietly (no traceback of theirs), nothing says "re-run"
    assert "spawn_main" not in r.stderr and "bootstrapping phase" not in r.stderr
    assert "re-run" not in r.stdout + r.stderr
    assert r.stderr.count("Traceback") == 1  # the script's own, ending in the one line


def _fake_logs(folder: Path, n: int, size: int) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for i in range(n):
        p = folder / f"w{i}.csv"
        p.write_bytes(bytes([i]) * size)
        out.append(p)
    return out


def _fake_analyse(path: str, sha256: str = "", **kw: object) -> LogOutcome:
    return LogOutcome(path=path, sha256=sha256, format="csv", rig="rig S", status="ok", report={},
                      start_time="2026-03-02T08:00:00+00:00")


@pytest.mark.parametrize(("size", "pooled"), [(1000, False), (16 * 2**20 // 3 + 1, True)])
def test_small_batches_run_in_this_process_by_default(tmp_path, monkeypatch, size, pooled):
    """Default workers: 4 logs totalling 4 kB in this process; totalling over SMALL_BATCH_BYTES in
    worker processes.  An explicit workers=N always starts N workers."""
    assert batch_mod.SMALL_BATCH_BYTES == 16 * 2**20  # the documented rule
    calls = []

    def pool(workers, analyse=None):
        calls.append(workers)
        return (lambda tasks, kw: (_fake_analyse(p, s) for p, s in tasks)), (lambda: None)

    monkeypatch.setattr(batch_mod, "analyse_log", _fake_analyse)
    monkeypatch.setattr(batch_mod, "_pool_executor", pool)
    logs = _fake_logs(tmp_path / "logs", 4, size)
    s = run_batch(logs, tmp_path / "h.db", progress=False)
    assert s.analysed == 4
    assert calls == ([min(os.cpu_count() or 1, 4)] if pooled else [])
    calls.clear()
    s = run_batch(logs, tmp_path / "h2.db", workers=2, progress=False)
    assert s.analysed == 4 and calls == [2]


def test_a_worker_re_running_an_unguarded_script_exits_quietly(monkeypatch, tmp_path):
    """In the spawn bootstrap, run_batch writes the marker and ends the process before any work."""
    import multiprocessing

    mark = tmp_path / "mark"
    mark.write_text("", encoding="utf-8")
    monkeypatch.setenv(batch_mod._GUARD_MARK_ENV, str(mark))
    monkeypatch.setattr(multiprocessing.current_process(), "_inheriting", True, raising=False)
    with pytest.raises(SystemExit) as e:
        run_batch([tmp_path / "nothing-here"], tmp_path / "h.db")
    assert e.value.code == batch_mod._GUARD_EXIT and mark.read_text(encoding="utf-8") == "1"
    assert not (tmp_path / "h.db").exists()

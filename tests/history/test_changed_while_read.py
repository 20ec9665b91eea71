"""A log rewritten while rigid reads it is read again (or left to the next batch), and what is
recorded carries the hash of the bytes analysed, never the hash the file had before."""

from __future__ import annotations

import hashlib
import shutil
import types
from pathlib import Path

import pytest

import _fleet
import rigid.io
import rigid.pipeline
from rigid.history import open_history, run_batch
from rigid.history import worker as W


@pytest.fixture(scope="module")
def two_logs(tmp_path_factory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("two")
    return (_fleet.write_log(d / "a", "rig A", 1, seed=21), _fleet.write_log(d / "b", "rig A", 2, seed=22))


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _place(src: Path, folder: Path, stem: str = "w") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / f"{stem}.csv"
    shutil.copyfile(src, out)
    shutil.copyfile(src.with_name(src.name[:-4] + ".rig.toml"), folder / f"{stem}.rig.toml")
    return out


@pytest.fixture
def quick(monkeypatch):
    """No identification: the analysis returns the loaded log's source (what was read)."""
    def fake(logs, **kw):
        src = logs[0].source
        return types.SimpleNamespace(report={"source": {"sha256": src.sha256}}, timings={}, logs=logs,
                                     diagnoses=[None])
    monkeypatch.setattr(rigid.pipeline, "analyze", fake)
    monkeypatch.setattr(W, "_SETTLE_S", 0.01, raising=False)  # only quicker: not what is probed


def _rewriting_loader(monkeypatch, path: Path, new: Path, times: int) -> list[int]:
    """``load_sweep`` that, the first ``times`` calls, rewrites ``path`` with ``new``'s bytes after reading."""
    real = rigid.io.load_sweep
    calls = [0]

    def load(p, *a, **k):
        log = real(p, *a, **k)
        calls[0] += 1
        if calls[0] <= times:
            data = new.read_bytes() if calls[0] % 2 else path.read_bytes()[:-7] + b"\n"
            Path(p).write_bytes(data)
        return log

    monkeypatch.setattr(rigid.io, "load_sweep", load)
    return calls


def test_log_rewritten_during_the_read_is_read_again_under_its_new_hash(two_logs, tmp_path, monkeypatch, quick):
    a, b = two_logs
    p = _place(a, tmp_path)
    old = _sha(p)
    calls = _rewriting_loader(monkeypatch, p, b, times=1)
    out = W.analyse_log(str(p), old)
    assert calls[0] == 2 and out.status == "ok", out.error
    assert out.sha256 == _sha(p) == _sha(b) != old               # the hash of the bytes analysed
    assert out.report["source"]["sha256"] == out.sha256


def test_log_that_keeps_changing_is_left_to_the_next_batch(two_logs, tmp_path, monkeypatch, quick):
    a, b = two_logs
    p = _place(a, tmp_path)
    _rewriting_loader(monkeypatch, p, b, times=W.READ_TRIES)
    out = W.analyse_log(str(p), _sha(p))
    assert out.transient and out.status == "error" and "changed while it was read" in out.error


def test_log_changed_since_it_was_listed_is_recorded_under_the_hash_it_has(two_logs, tmp_path, monkeypatch, quick):
    a, b = two_logs
    p = _place(a, tmp_path)
    listed = _sha(p)
    shutil.copyfile(b, p)                                       # replaced between listing and reading
    out = W.analyse_log(str(p), listed)
    assert out.status == "ok" and out.sha256 == _sha(b) and out.report["source"]["sha256"] == _sha(b)
    # a failure is recorded under the hash of the bytes that failed, too
    p.write_text("t,z\n1,2\n")
    out = W.analyse_log(str(p), _sha(b))
    assert out.status == "error" and not out.transient and out.sha256 == _sha(p)


@pytest.mark.parametrize("backend", ["sqlite", "postgres"])
def test_batch_records_a_rewritten_log_once_under_its_own_hash(two_logs, tmp_path, monkeypatch, quick, backend,
                                                               request):
    a, b = two_logs
    p = _place(a, tmp_path / "logs")
    _rewriting_loader(monkeypatch, p, b, times=1)
    db = f"sqlite:///{tmp_path / 'h.db'}" if backend == "sqlite" else request.getfixturevalue("pg_url")
    s = run_batch([tmp_path / "logs"], db, workers=0)
    assert (s.analysed, s.failed, s.not_run) == (1, 0, 0), s.line()
    s2 = run_batch([tmp_path / "logs"], db, workers=0)          # the re-run finds it recorded
    assert (s2.analysed, s2.skipped) == (0, 1), s2.line()
    with open_history(db) as h:
        logs = h.logs()
    assert list(logs["sha256"]) == [_sha(b)]

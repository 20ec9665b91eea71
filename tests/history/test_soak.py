"""Soak: a batch over a few hundred small logs while the folder is mutated under it.

While ``run_batch`` runs (2 worker processes), a thread driven by the batch's progress
truncates logs, rewrites logs in place (one of them over and over while it is read), removes
logs, adds logs, kills one worker process with SIGKILL and fills the ``--reports`` disk (a tiny
tmpfs) once, then frees it.  A second batch completes the first.  Then every good log is analysed
exactly once, the database is consistent (no duplicates; every log present analysed or recorded
failed with its one line; no log under a hash its file never had; every report names the hash
it is stored under) - on SQLite and on the real PostgreSQL server.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import threading
import time
from collections import defaultdict
from pathlib import Path

import pytest
import sqlalchemy as sa

import _fleet
from rigid.history import open_history, run_batch

pytestmark = pytest.mark.soak

N_LOGS = 200            # written before the batch
N_ADDED = 10            # added while it runs
DURATION_S, RATE_HZ = 2.0, 200.0
BASES = 4               # simulated tables (each log: one of them with its own offset and stamp)
REPORT_BYTES = 64 << 10


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def bases(tmp_path_factory):
    """``BASES`` simulated 2-s tables of one plant rig (``soak``) and its rig description."""
    import dataclasses

    from rigid.cli import rig_for
    from rigid.io import rig_from_dict
    from rigid.model import LinearChirp, SensorNoise, get_preset, simulate

    osc = get_preset("plant")
    exc = LinearChirp(f0_hz=1.0, f1_hz=7.0, duration_s=DURATION_S, stroke_m=0.002)
    tables = [simulate(osc, exc, mode="heave", rate_hz=RATE_HZ, noise=SensorNoise(), seed=s, flows=True).table
              for s in range(BASES)]
    d = rig_for(dataclasses.replace(osc))
    d["rig"]["name"] = "soak"
    return tables, rig_from_dict(d)


class Folder:
    """The logs folder and every content each path has had (its hashes)."""

    def __init__(self, root: Path, bases) -> None:
        self.root, (self.tables, self.rig) = root, bases
        self.had: dict[str, set[str]] = defaultdict(set)
        self.serial = 0
        self.lock = threading.Lock()

    def content(self, fmt: str) -> bytes:
        """The bytes of a new log: a base table with its own offset (a distinct hash)."""
        from rigid.io import SweepLog, save_sweep

        with self.lock:
            self.serial += 1
            k = self.serial
        table = self.tables[k % BASES].copy()
        table[table.columns[-1]] = table[table.columns[-1]] + 1e-9 * k
        tmp = self.root.parent / f".make{k}.{fmt}"
        save_sweep(SweepLog(data=table, rig=self.rig), tmp)
        data = tmp.read_bytes()
        tmp.unlink()
        rig = tmp.with_name(f".make{k}.rig.toml")
        if rig.exists():
            self.rig_text = rig.read_text()
            rig.unlink()
        return data

    def write(self, path: Path, data: bytes, *, when: float | None = None) -> None:
        """``path`` (re)written in place (truncated, then written: a reader may see it half-way)."""
        with open(path, "wb") as f:
            f.write(data)
        if path.suffix == ".csv" and not path.with_name(path.stem + ".rig.toml").exists():
            path.with_name(path.stem + ".rig.toml").write_text(self.rig_text)
        if when is not None:
            os.utime(path, (when, when))
        self.had[str(path)].add(hashlib.sha256(data).hexdigest())

    def new_log(self, name: str) -> Path:
        fmt = "parquet" if name.endswith("3") else "csv"
        p = self.root / f"{name}.{fmt}"
        self.write(p, self.content(fmt), when=1.7e9 + 3600.0 * self.serial)
        return p


def _workers() -> list[int]:
    """The pids of this process's pool workers (``spawn_main`` children)."""
    out = []
    for task in Path(f"/proc/{os.getpid()}/task").iterdir():
        try:
            kids = (task / "children").read_text().split()
        except OSError:
            continue
        for pid in kids:
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
            except OSError:
                continue
            if b"spawn_main" in cmd:
                out.append(int(pid))
    return out


@pytest.fixture
def reports_disk(tmp_path):
    """A tiny tmpfs for ``--reports`` (the disk that fills), or a skip saying why there is none."""
    yield from _fleet.tmpfs(tmp_path / "reports", "48m", "the disk-full fault")


@pytest.fixture(params=["sqlite", "postgres"])
def soak_db(request, tmp_path) -> str:
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'soak.db'}"
    return request.getfixturevalue("pg_url")


def test_soak_batch_under_faults(bases, tmp_path, reports_disk, soak_db):
    t_start = time.perf_counter()
    root = tmp_path / "logs"
    root.mkdir()
    folder = Folder(root, bases)
    logs = [folder.new_log(f"log{i:03d}") for i in range(N_LOGS)]
    faults: dict[str, int] = defaultdict(int)
    done = [0]
    progressed = threading.Condition()

    def on_outcome(outcome) -> None:
        with progressed:
            done[0] += 1
            progressed.notify_all()

    def at(n: int) -> bool:
        with progressed:
            return progressed.wait_for(lambda: done[0] >= n or stop.is_set(), timeout=600) and not stop.is_set()

    stop = threading.Event()
    tail = logs[N_LOGS // 2:]           # the batch reaches these late (files are analysed in order)
    truncated, rewritten, removed = tail[0:30:6], tail[1:30:6], tail[2:30:6]
    added: list[Path] = []
    churn = tail[-1]                    # rewritten over and over around the time it is read
    filler = reports_disk / "filler"

    def mutate() -> None:
        if not at(10):
            return
        for p in truncated:             # cut by another program (before or while rigid reads it)
            data = p.read_bytes()
            with open(p, "r+b") as f:
                f.truncate(len(data) // 3)
            folder.had[str(p)].add(hashlib.sha256(data[: len(data) // 3]).hexdigest())
            faults["truncated"] += 1
        if not at(25):
            return
        for p in rewritten:             # re-exported with other values, in place
            folder.write(p, folder.content(p.suffix[1:]))
            faults["rewritten"] += 1
        if not at(40):
            return
        for p in removed:
            p.unlink()
            p.with_name(p.stem + ".rig.toml").unlink(missing_ok=True)
            faults["removed"] += 1
        for i in range(N_ADDED):        # new logs: not listed by this batch, found by the next
            added.append(folder.new_log(f"new{i:03d}"))
            faults["added"] += 1
        if not at(60):
            return
        pids: list[int] = []
        for _ in range(100):            # a pool being started again has no workers for a moment
            pids = _workers()
            if pids or stop.is_set():
                break
            time.sleep(0.1)
        if pids:
            os.kill(pids[0], signal.SIGKILL)
            faults["worker killed"] += 1
        if not at(90):
            return
        with open(filler, "wb") as f:   # the reports disk fills up
            try:
                while True:
                    f.write(b"\0" * (1 << 20))
            except OSError:
                pass
        faults["disk filled"] += 1
        at(110)
        filler.unlink()                 # ... and is freed again
        while not stop.is_set() and done[0] < N_LOGS - 5:
            folder.write(churn, folder.content(churn.suffix[1:]))
            faults["churn rewrites"] += 1
            time.sleep(0.05)

    thread = threading.Thread(target=mutate, name="soak-mutator", daemon=True)
    thread.start()
    try:
        first = run_batch([root], soak_db, workers=2, reports=reports_disk, html_reports=False, progress=False,
                          on_outcome=on_outcome)
    finally:
        stop.set()
        with progressed:
            progressed.notify_all()
        thread.join(60)
    filler.unlink(missing_ok=True)
    second = run_batch([root], soak_db, workers=2, reports=reports_disk, html_reports=False, progress=False)
    wall = time.perf_counter() - t_start
    # the worker killed costs its one log: the batch goes on to the disk-full fault after it
    assert faults["worker killed"] == 1 and faults["disk filled"] == 1, (dict(faults), first.line())
    print(f"\nsoak: {N_LOGS} logs (+{len(added)} added), faults {dict(faults)}; first batch: {first.line()}; "
          f"retries {len(first.retry)} ({sorted({why.split(';')[0][:60] for _, why in first.retry})}); "
          f"second batch: {second.line()}; wall {wall:.0f} s")

    assert first.not_run == len(first.retry) > 0 and first.exit_status == (4 if first.worse else 5)
    assert second.not_run == 0 and not second.retry and second.exit_status in (0, 4), second.retry

    final = sorted(p for p in root.iterdir() if p.suffix in (".csv", ".parquet"))
    assert len(final) == N_LOGS - len(removed) + len(added)
    current = {str(p): _sha(p) for p in final}
    with open_history(soak_db) as h, h.engine.connect() as c:
        rows = c.execute(sa.text(
            "select l.path, l.sha256, l.status, l.error, a.status as astatus, a.report_json "
            "from logs l left join analyses a on a.log_id = l.id")).mappings().all()
        per_log = c.execute(sa.text("select log_id, count(*) from analyses group by log_id having count(*) > 1")).all()
    assert not per_log, "a log analysed twice by one rigid version"
    by_sha = defaultdict(list)
    for r in rows:
        by_sha[r["sha256"]].append(r)
    assert all(len(v) == 1 for v in by_sha.values()), "duplicate log rows"
    for r in rows:  # no log under a hash its file never had
        assert r["sha256"] in folder.had[r["path"]], (r["path"], r["sha256"])
        assert r["astatus"] == r["status"], r
        if r["status"] == "error":
            assert r["error"] and "\n" not in r["error"], r
    for path, sha in current.items():  # every log present: analysed, or recorded failed with its line
        assert sha in by_sha, f"{path} is not in the database"
        if Path(path) not in truncated:  # (a truncated CSV may still be a shorter log that analyses)
            assert by_sha[sha][0]["status"] == "ok", by_sha[sha][0]
    good = {sha for p, sha in current.items() if Path(p) not in truncated}
    ok = [r for r in rows if r["status"] == "ok"]
    assert good <= {r["sha256"] for r in ok}            # every good log analysed ...
    assert len({r["sha256"] for r in ok}) == len(ok)    # ... exactly once
    for r in ok:  # the report analysed is the content stored under that hash
        report = json.loads(Path(r["report_json"]).read_text())
        assert report["source"]["sha256"] == r["sha256"], r["path"]

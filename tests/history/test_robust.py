"""Unattended fleet runs: names are data, the database is an input, failures are classified, a
log's identity includes its rig file, only regular files are read, times in UTC."""

from __future__ import annotations

import datetime as dt
import errno
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import sqlalchemy as sa

import _fleet
from _fleet import rigid_cli
from rigid.history import HistoryError, LogOutcome, open_history, run_batch


@pytest.fixture(scope="module")
def one_log(tmp_path_factory) -> Path:
    """One simulated CSV log of ``rig A`` with its rig file beside it."""
    return _fleet.write_log(tmp_path_factory.mktemp("one"), "rig A", 3, seed=11)


def _copy(log: Path, folder: Path, *, stem: str = "w", rig: str | None = None, head: str = "") -> Path:
    """The log (and its rig file) copied into ``folder`` as ``<stem>.csv``; ``rig`` renames the
    rig in the rig file ("" removes the name), ``head`` goes before the CSV header."""
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / f"{stem}.csv"
    if head:
        out.write_bytes(head.encode() + log.read_bytes())
    else:
        shutil.copy2(log, out)
    text = log.with_name(log.name[:-4] + ".rig.toml").read_text(encoding="utf-8")
    if rig is not None:
        text = text.replace('name = "rig A"\n', "" if rig == "" else f"name = {_toml(rig)}\n")
    (folder / f"{stem}.rig.toml").write_text(text, encoding="utf-8")
    return out


def _toml(s: str) -> str:
    return '"' + "".join(c if c.isprintable() and c not in '"\\' else f"\\u{ord(c):04x}" for c in s) + '"'


def _count(db: str, table: str) -> int:
    with open_history(db) as h, h.engine.connect() as c:
        return int(c.execute(sa.text(f"select count(*) from {table}")).scalar())


@pytest.fixture(params=["sqlite", "postgres"])
def db_url(request, tmp_path) -> str:
    """A fresh database: a SQLite file, and one on the PostgreSQL server."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'h.db'}"
    return request.getfixturevalue("pg_url")


# -- 1. names are data --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["..", ".", "/", "a/../../b", "../x", "rig\nA", "x" * 400, "\udcff", ""])
def test_a_safe_file_name_is_one_component_of_the_folder(name):
    from rigid.history._text import safe_filename

    s = safe_filename(name)
    assert s not in ("", ".", "..") and "/" not in s and "\\" not in s and s.isprintable()
    assert not s.startswith(".") and len(s.encode()) <= 120
    assert s.isascii() or name.isprintable()
    if name and s != name:  # changed: a hash of the name tells two names apart
        assert s != safe_filename(name + "x")


def test_printable_escapes_every_line_break_and_control():
    from rigid.history._text import printable

    assert printable("a\nb\rc\td\x1b[31m\u202ee\u2028f\x00") == "a\\nb\\rc\\td\\x1b[31m\\u202ee\\u2028f\\x00"
    assert printable("rig A (ok) é") == "rig A (ok) é"


def test_reports_of_a_rig_named_dotdot_stay_in_the_reports_folder(one_log, tmp_path):
    logs = tmp_path / "logs"
    _copy(one_log, logs, rig="..")
    _copy(one_log, logs, stem="w2", rig="/", head="# other content\n")
    reports = tmp_path / "out" / "reports"
    s = run_batch([logs], tmp_path / "h.db", workers=0, reports=reports, html_reports=False, progress=False)
    assert s.analysed == 2, s.errors
    written = sorted(p for p in (tmp_path / "out").rglob("*") if p.is_file())
    assert written and all(reports in p.parents for p in written)
    assert len({p.parent for p in written}) == 2  # two rigs, two folders
    with open_history(tmp_path / "h.db") as h:
        assert sorted(h.rigs()) == ["..", "/"]
        assert all(Path(p).is_absolute() and Path(p).is_file() for p in h.logs()["report_json"])


def test_names_with_newlines_forge_no_line_of_output(one_log, tmp_path):
    logs = tmp_path / "logs"
    _copy(one_log, logs, stem="a\nrig B: act - forged", rig="rig X\n  failed: forged")
    _copy(one_log, logs, stem="b\n1 logs: 1 analysed", rig="", head="# no rig name\n")
    db = tmp_path / "h.db"
    r = rigid_cli("batch", str(logs), "--db", str(db), "--workers", "0", "-q")
    assert r.returncode in (0, 4), r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 2, r.stdout  # one failed log, the summary
    assert lines[0].startswith("  failed: ") and "\\n1 logs: 1 analysed" in lines[0]
    assert lines[1].startswith("2 logs: 1 analysed, 1 failed")
    r = rigid_cli("trend", "rig X\\n  failed: forged", "--db", str(db))
    assert r.returncode == 4 and not any(x.startswith("  failed") for x in r.stdout.splitlines()), r.stdout
    r = rigid_cli("fleet", "--db", str(db), "--html", str(tmp_path / "f.html"))
    assert r.returncode == 4 and len(r.stdout.splitlines()) == 2, r.stdout  # one rig, "wrote"


# -- 2. names and texts sanitised before the database ----------------------------------------

def _evil(i: int, **kw) -> LogOutcome:
    base = dict(path=f"/logs/\udcffw{i}.csv", sha256=f"{i:064x}", format="csv", rig="rig\x00" + "r" * 300,
                start_time="2026-01-01T00:00:00+00:00", start_time_from="metadata", status="error",
                error="bad header 'z\x00 [mm]'")
    base.update(kw)
    return LogOutcome(**base)


def test_long_names_nul_and_undecodable_text_are_stored_the_same_everywhere(db_url):
    with open_history(db_url) as h:
        assert h.record(_evil(1)) is True
        assert h.record(_evil(2, rig="rig\x00" + "r" * 299 + "s")) is True  # same first 200: another rig
        rigs = h.rigs()
        logs = h.logs()
    assert len(rigs) == 2 and all(len(r) == 200 and r.startswith("rig\\x00rrr") for r in rigs)
    assert logs["error"].tolist() == ["bad header 'z\\x00 [mm]'"] * 2
    assert logs["path"].iloc[0] == "/logs/\\udcffw1.csv"
    assert rigs == sorted(rigs)


def test_a_nul_in_a_csv_header_is_a_recorded_failure(one_log, db_url, tmp_path):
    logs = tmp_path / "logs"
    text = one_log.read_text(encoding="utf-8").replace('"z_left"', '"z_\x00left"', 1)
    _copy(one_log, logs)
    (logs / "w.csv").write_text(text, encoding="utf-8")
    r = rigid_cli("batch", str(logs), "--db", db_url, "--workers", "0", "-q")
    assert r.returncode in (0, 4) and "internal error" not in r.stderr + r.stdout, r.stderr
    assert "1 logs: 0 analysed, 1 failed" in r.stdout, r.stdout


def test_a_rig_name_over_200_characters_is_recorded_on_every_backend(one_log, db_url, tmp_path):
    """A rig named with 300 characters (the column holds 200) analyses and is stored cut to 200
    characters on SQLite and on PostgreSQL alike (not an internal error of the server's length
    check, nor 300 characters on SQLite only)."""
    _copy(one_log, tmp_path / "logs", rig="r" * 300)
    r = rigid_cli("batch", str(tmp_path / "logs"), "--db", db_url, "--workers", "0", "-q")
    assert r.returncode in (0, 4) and "internal error" not in r.stderr + r.stdout, r.stderr
    assert "1 logs: 1 analysed" in r.stdout, r.stdout
    with open_history(db_url) as h:
        (rig,) = h.rigs()
    assert len(rig) == 200 and rig.startswith("r" * 150)  # cut, with a mark of the whole name


# -- 3. the database is an input like any other --------------------------------------------------

def test_a_read_only_database_is_one_line_and_exit_1(one_log, tmp_path):
    db = tmp_path / "h.db"
    open_history(db).close()
    ro = f"sqlite:///file:{db}?mode=ro&uri=true"
    with open_history(ro) as h, pytest.raises(HistoryError, match="read-only.*writable"):
        h.record(_evil(1))
    _copy(one_log, tmp_path / "logs")
    r = rigid_cli("batch", str(tmp_path / "logs"), "--db", ro, "--workers", "0", "-q")
    assert r.returncode == 1 and len(r.stderr.splitlines()) == 1, r.stderr
    assert "read-only" in r.stderr and "insert" not in r.stderr.lower() and "please report" not in r.stderr


@pytest.fixture
def small_disk(tmp_path):
    """A 2 MiB tmpfs (a disk that can fill up and be made read-only), or a skip saying why there is none."""
    yield from _fleet.tmpfs(tmp_path / "disk", "2m", "a disk that fills")


@pytest.mark.parametrize("fault", ["disk full", "folder read-only"])
def test_a_database_on_a_full_or_read_only_disk_is_one_line_and_exit_1(one_log, tmp_path, small_disk, fault):
    db = small_disk / "h.db"
    open_history(db).close()                           # the history exists; then its disk ...
    if fault == "disk full":
        with open(small_disk / "filler", "wb", buffering=0) as f, pytest.raises(OSError):
            while True:
                f.write(b"\0" * 4096)
    else:
        subprocess.run(["mount", "-o", "remount,ro", str(small_disk)], check=True)
    _copy(one_log, tmp_path / "logs")
    r = rigid_cli("batch", str(tmp_path / "logs"), "--db", str(db), "--workers", "0", "-q")
    assert r.returncode == 1 and len(r.stderr.splitlines()) == 1, r.stderr
    assert "internal error" not in r.stderr and str(db) in r.stderr
    assert ("disk is full" if fault == "disk full" else "read-only") in r.stderr, r.stderr


def test_driver_errors_are_named_and_say_what_to_do():
    from sqlalchemy.exc import DataError, OperationalError

    from rigid.history.store import database_error

    full = OperationalError("INSERT INTO logs ...", {}, Exception("database or disk is full"))
    e = database_error("sqlite:////x/h.db", full, "write to the history database")
    assert str(e).startswith("sqlite:////x/h.db: cannot write") and "free space" in str(e)
    assert "INSERT" not in str(e) and "\n" not in str(e)
    bad = DataError("INSERT ...", {}, Exception("value too long\nDETAIL: x"))
    assert "\n" not in str(database_error("u", bad, "write")) and "value too long" in str(database_error("u", bad, "write"))


def test_an_unreachable_server_is_one_line_without_the_password(tmp_path):
    url = "postgresql+psycopg://rigid:s3cret@127.0.0.1:1/fleet"
    pytest.importorskip("psycopg")
    with pytest.raises(HistoryError) as e:
        open_history(url)
    assert "s3cret" not in str(e.value) and "***" in str(e.value) and "\n" not in str(e.value)
    assert "cannot be reached" in str(e.value) and "check that the server is running" in str(e.value)


def test_a_restarted_server_is_reconnected(pg_url, pg_server_url):
    def plain(i: int) -> LogOutcome:  # nothing to sanitise in it: only the restart is probed
        return _evil(i, path=f"/logs/w{i}.csv", rig="rig K", status="ok", error="", report={})

    with open_history(pg_url) as h:
        h.record(plain(1))
        admin = sa.create_engine(pg_server_url, isolation_level="AUTOCOMMIT")
        with admin.connect() as c:  # what a server restart does to every open connection
            c.execute(sa.text("select pg_terminate_backend(pid) from pg_stat_activity "
                              "where datname = :d and pid <> pg_backend_pid()"), {"d": sa.engine.make_url(pg_url).database})
        admin.dispose()
        assert h.record(plain(2)) is True and len(h.logs()) == 2


def test_two_first_batches_at_once_both_succeed(one_log, tmp_path):
    for k in (1, 2):
        _copy(one_log, tmp_path / f"logs{k}", head=f"# batch {k}\n")
    db = tmp_path / "new.db"
    procs = [subprocess.Popen([*_fleet.RUN, "batch", str(tmp_path / f"logs{k}"), "--db", str(db), "--workers", "0",
                               "-q"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for k in (1, 2)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] in ([0, 0], [0, 4], [4, 0], [4, 4]), outs
    assert _count(str(db), "analyses") == 2


def test_first_opens_at_once_on_a_new_sqlite_file_all_succeed(tmp_path):
    """4 processes that open one new SQLite file at the same instant, on 5 new files at once: all
    succeed (without the write lock at once, 14 of 32 such opens failed with "table rigs already
    exists")."""
    code = ("import sys, time; from rigid.history import open_history; "
            "time.sleep(max(0.0, float(sys.argv[2]) - time.time())); open_history(sys.argv[1]).close()")
    at = time.time() + 8.0  # after every process has imported rigid.history
    procs = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path / f"new{k}.db"), str(at)],
                              stderr=subprocess.PIPE, text=True) for k in range(5) for _ in range(4)]
    errs = [p.communicate(timeout=120)[1] for p in procs]
    assert [p.returncode for p in procs] == [0] * 20, errs


def test_two_first_opens_at_once_on_postgres_both_succeed(pg_url):
    code = "import sys; from rigid.history import open_history; open_history(sys.argv[1]).close()"
    procs = [subprocess.Popen([sys.executable, "-c", code, pg_url], stderr=subprocess.PIPE, text=True) for _ in range(3)]
    errs = [p.communicate(timeout=120)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], errs


# -- 4. failures classified ------------------------------------------------------------------------

def test_disk_full_while_writing_reports_is_retried_not_recorded(one_log, tmp_path, monkeypatch):
    import rigid.report

    logs = tmp_path / "logs"
    _copy(one_log, logs)
    _copy(one_log, logs, stem="w2", head="# two\n")
    db, reports = tmp_path / "h.db", tmp_path / "reports"

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(rigid.report, "write_json", full)
    s = run_batch([logs], db, workers=0, reports=reports, progress=False)
    assert (s.analysed, s.failed, s.not_run, s.exit_status) == (0, 0, 2, 5)
    assert all("No space left on device" in why and "re-run" in why for _, why in s.retry)
    assert _count(str(db), "analyses") == 0
    monkeypatch.undo()
    s = run_batch([logs], db, workers=0, reports=reports, progress=False)  # space freed
    assert (s.analysed, s.failed, s.not_run) == (2, 0, 0) and s.exit_status in (0, 4)


def test_a_killed_worker_costs_its_one_log(tmp_path):
    import _robust
    from rigid.history.batch import _pool_executor

    tasks = [(str(tmp_path / f"{name}.csv"), f"{i:064x}") for i, name in enumerate("a b kill c d e".split())]
    run, close = _pool_executor(2, _robust.fake_analyse)
    try:
        outs = list(run(tasks, {}))
    finally:
        close()
    assert sorted(o.path for o in outs) == sorted(p for p, _ in tasks)
    bad = [o for o in outs if o.transient]
    assert [Path(o.path).name for o in bad] == ["kill.csv"] and "died" in bad[0].error
    assert all(o.status == "ok" for o in outs if not o.transient)


def test_the_exit_status_says_logs_were_not_analysed():
    from rigid.history.batch import EXIT_INCOMPLETE, EXIT_WORSE, BatchSummary

    assert BatchSummary(not_run=1).exit_status == EXIT_INCOMPLETE == 5
    assert BatchSummary(not_run=1, worse=["r"], after={"r": "act"}).exit_status == EXIT_WORSE
    assert BatchSummary().exit_status == 0


# -- 5. a log's identity includes its rig file ----------------------------------------------------

def test_a_corrected_rig_file_re_analyses_its_logs(one_log, tmp_path):
    logs, db = tmp_path / "logs", tmp_path / "h.db"
    log = _copy(one_log, logs, rig="")
    s = run_batch([logs], db, workers=0, progress=False)
    assert s.failed == 1 and "[rig] name" in s.errors[0][1]
    assert run_batch([logs], db, workers=0, progress=False).skipped == 1  # nothing changed
    rig = log.with_name("w.rig.toml")
    rig.write_text('[rig]\nname = "rig A"\n' + rig.read_text(encoding="utf-8")[len("[rig]\n"):], encoding="utf-8")
    s = run_batch([logs], db, workers=0, progress=False)
    assert (s.analysed, s.failed, s.skipped) == (1, 0, 0), s.errors
    text = rig.read_text(encoding="utf-8")
    rig.write_text(text.replace("piston_area_m2 = 0.0159", "piston_area_m2 = 0.0160", 1), encoding="utf-8")
    assert run_batch([logs], db, workers=0, progress=False).analysed == 1  # an area corrected
    assert _count(str(db), "analyses") == 1  # one analysis per log and version, replaced
    with open_history(db) as h:
        assert h.rigs() == ["rig A"] and h.logs()["status"].tolist() == ["ok"]


def test_an_old_database_is_upgraded(tmp_path):
    from alembic import command
    from alembic.config import Config

    db = tmp_path / "old.db"
    engine = sa.create_engine(f"sqlite:///{db}")
    cfg = Config()
    cfg.set_main_option("script_location", "rigid.history:migrations")
    with engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, "0001")
        for i, start in enumerate(("2026-06-01T08:30:00+02:00", "2026-06-01T06:30:00", "")):
            conn.execute(sa.text("insert into logs (sha256, path, format, start_time, start_epoch_s, "
                                 "start_time_from, status) values (:s, '/a.csv', 'csv', :t, 0, 'metadata', 'ok')"),
                         {"s": f"{i:064x}", "t": start})
        conn.execute(sa.text("insert into analyses (log_id, rigid_version, analysed_at, status) "
                             "values (1, 'x', '2026', 'ok')"))
    engine.dispose()
    with open_history(db) as h, h.engine.connect() as c:
        rows = c.execute(sa.text("select start_time, start_utc_offset, start_epoch_s from logs order by id")).all()
        rev = c.execute(sa.text("select version_num from alembic_version")).scalar()
        rig_sha = c.execute(sa.text("select rig_sha256 from analyses")).scalar()
    utc = dt.datetime(2026, 6, 1, 6, 30, tzinfo=dt.timezone.utc)
    assert rev == "0002" and rig_sha == ""
    assert rows[0] == (utc.isoformat(), "+02:00", utc.timestamp())
    assert rows[1] == (utc.isoformat(), "", utc.timestamp())
    assert rows[2][:2] == ("", "")


# -- 6. only regular files are read ---------------------------------------------------------------

def test_fifos_and_links_to_devices_are_skipped_not_opened(one_log, tmp_path):
    logs = tmp_path / "logs"
    _copy(one_log, logs)
    os.mkfifo(logs / "pipe.csv")
    os.symlink("/dev/zero", logs / "zero.csv")
    r = rigid_cli("batch", str(logs), "--db", str(tmp_path / "h.db"), "--workers", "0", "-q", timeout=300)
    assert r.returncode in (0, 4), r.stderr
    skipped = [x for x in r.stdout.splitlines() if x.startswith("  skipped: ")]
    assert len(skipped) == 2 and any("a FIFO" in x for x in skipped) and any("character device" in x for x in skipped)
    assert "1 logs: 1 analysed" in r.stdout and "2 not regular files skipped" in r.stdout
    r = rigid_cli("batch", str(logs / "pipe.csv"), "--db", str(tmp_path / "h.db"), timeout=60)
    assert r.returncode == 1 and "no log files found" in r.stderr


def test_hashing_never_blocks_on_a_fifo(tmp_path):
    from rigid.history.worker import NotRegularFile, sha256_of

    os.mkfifo(tmp_path / "p.csv")
    with pytest.raises(NotRegularFile, match="FIFO"):
        sha256_of(str(tmp_path / "p.csv"))


# -- 7. absolute paths, UTC start times, implausible dates ----------------------------------------

def test_paths_are_absolute_and_start_times_utc_with_their_offset(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TZ", "America/New_York")
    time.tzset()
    try:
        with open_history("h.db") as h:
            h.record(LogOutcome(path="logs/a.csv", sha256="1" * 64, format="csv", rig="r", report={},
                                start_time="2026-06-01T08:30:00+02:00", start_time_from="metadata"))
            h.record(LogOutcome(path="logs/b.csv", sha256="2" * 64, format="csv", rig="r", report={},
                                start_time="2026-06-01T06:30:00", start_time_from="metadata"))
            logs = h.logs().sort_values("path")
            assert logs["path"].tolist() == [str(tmp_path / "logs" / "a.csv"), str(tmp_path / "logs" / "b.csv")]
            utc = dt.datetime(2026, 6, 1, 6, 30, tzinfo=dt.timezone.utc)
            assert logs["start_time"].tolist() == [utc.isoformat()] * 2   # not the local time
            assert logs["start_epoch_s"].tolist() == [utc.timestamp()] * 2
            with h.engine.connect() as c:
                offsets = c.execute(sa.text("select start_utc_offset from logs order by id")).scalars().all()
    finally:
        monkeypatch.delenv("TZ")
        time.tzset()
    assert offsets == ["+02:00", ""]


def test_implausible_start_times_are_findings(one_log, tmp_path):
    logs = tmp_path / "logs"
    _copy(one_log, logs, stem="old", head="# start_time = 0001-01-01T00:00:00+02:00\n")
    _copy(one_log, logs, stem="late", head="# start_time = 2300-01-01T00:00:00Z\n")
    r = rigid_cli("batch", str(logs), "--db", str(tmp_path / "h.db"), "--workers", "0", "-q")
    assert r.returncode in (0, 4), r.stderr
    notes = [x for x in r.stdout.splitlines() if x.startswith("  note: ")]
    assert len(notes) == 2 and any("before 1990" in x for x in notes) and any("after " in x for x in notes)
    assert "2 logs: 2 analysed" in r.stdout

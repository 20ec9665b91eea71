"""The fleet acceptance test: 3 rigs x 26 weekly logs + 2 corrupt files through ``rigid batch``,
``rigid trend`` and ``rigid fleet``, on SQLite and on a real PostgreSQL server.

Truth (``_fleet.py``): rig A healthy; rig B left internal leakage x1.08 per week (limit
"10x baseline"); rig C left Coulomb friction x1.5 from week 14.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time

import numpy as np
import pytest
import sqlalchemy as sa

import _fleet
from _fleet import RUN, rigid_cli

from rigid.history import open_history, trend

LEAK = "leakage_internal_left_m5_per_Ns"
FRICTION = "friction_coulomb_left_N"


_CACHE: dict = {}


def _trends(db) -> dict:
    """Every rig's trend (computed once per database: the tests only read them)."""
    key = str(db)
    if key not in _CACHE:
        with open_history(db) as h:
            _CACHE[key] = {r: trend(h, r) for r in h.rigs()}
    return _CACHE[key]


def test_batch_records_every_log_and_lists_the_corrupt_ones(sqlite_batch, fleet):
    r = sqlite_batch["run"]
    assert r.returncode == 4, r.stderr  # rigs B and C turned worse: documented exit status 4
    assert "80 logs: 78 analysed, 2 failed, 0 skipped" in r.stdout
    for p in fleet["corrupt"]:
        line = next(ln for ln in r.stdout.splitlines() if str(p) in ln)
        assert line.startswith("  failed: ") and "re-export" in line
    with open_history(sqlite_batch["db"]) as h:
        logs = h.logs()
    assert len(logs) == 80 and logs["sha256"].is_unique
    bad = logs[logs["status"] == "error"]
    assert sorted(bad["path"]) == sorted(map(str, fleet["corrupt"]))
    assert all(e and "\n" not in e for e in bad["error"])
    assert set(logs[logs["status"] == "ok"]["rig"]) == {"rig A", "rig B", "rig C"}
    # where each log's time came from: Parquet metadata (B, C), the file's mtime (A's CSV)
    ok = logs[logs["status"] == "ok"]
    assert set(ok[ok["rig"] == "rig A"]["start_time_from"]) == {"mtime"}
    assert set(ok[ok["rig"] != "rig A"]["start_time_from"]) == {"metadata"}
    assert ok[ok["rig"] == "rig C"]["start_time"].iloc[3].startswith("2026-03-23T08:00:00")


def test_trend_flags_growth_and_step_and_nothing_on_the_healthy_rig(sqlite_batch):
    t = _trends(sqlite_batch["db"])
    assert t["rig A"].status == "healthy" and t["rig A"].flagged() == []
    b = t["rig B"].get(LEAK)
    assert b.status == "act" and b.growth["significant"] and b.change is None
    true_rate = _fleet.GROWTH ** (30.436875 / 7) - 1  # per month
    # the interval rests on the reported errors; the leakage estimate's small level-dependent
    # bias (a few 0.1 %) shifts the rate by more than that narrow interval: 2 % is the tolerance
    assert b.growth["rate_per_month"] == pytest.approx(true_rate, rel=0.02)
    c = t["rig C"].get(FRICTION)
    assert c.status == "look at" and c.change is not None
    step_week = c.logs.index(c.change["log"])
    assert abs(step_week - _fleet.STEP_WEEK) <= 2
    assert c.change["ratio_lo"] <= _fleet.STEP <= c.change["ratio_hi"]
    assert t["rig C"].get("friction_coulomb_right_N").status == "healthy"
    assert t["rig B"].get("leakage_internal_right_m5_per_Ns").status == "healthy"


def test_forecast_brackets_the_true_crossing_week(sqlite_batch):
    b = _trends(sqlite_batch["db"])["rig B"].get(LEAK)
    limit = b.limit["value"]
    # the first 8 weeks grow 1.08^7 = 1.7x: the baseline drifts, so the limit is 10x the as-new
    # level (the growth line at the first log), not 10x the drifting baseline mean
    l0 = _fleet.truth("rig B", 0)[LEAK]
    assert b.baseline["stable"] is False and "the baseline is not stable" in b.message
    assert limit == pytest.approx(10 * l0, rel=0.05)
    week = math.log(limit / l0) / math.log(_fleet.GROWTH)  # when the true leakage reaches it
    true_date = (_fleet.START + week * _fleet.WEEK).date().isoformat()
    f = b.forecast
    assert not f["crossed"] and f["lo"] <= true_date <= f["hi"], (f, true_date)
    assert "reaches the 10x baseline limit around" in b.message


def test_rerun_analyses_nothing(sqlite_batch, fleet):
    r = rigid_cli("batch", str(fleet["root"]), "--db", str(sqlite_batch["db"]), "--workers", "2")
    assert r.returncode == 0, r.stderr  # nothing new, nothing turned worse
    assert "80 logs: 0 analysed, 0 failed, 80 skipped" in r.stdout


def _count(url: str, table: str) -> int:
    e = sa.create_engine(url)
    try:
        with e.connect() as c:
            return int(c.execute(sa.text(f"select count(*) from {table}")).scalar())
    except sa.exc.SQLAlchemyError:
        return 0
    finally:
        e.dispose()


def test_killed_batch_on_postgres_resumes_without_duplicates_and_matches_sqlite(sqlite_batch, fleet, pg_url):
    proc = subprocess.Popen([*RUN, "batch", str(fleet["root"]), "--db", pg_url, "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 600
    while _count(pg_url, "analyses") < 12 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.3)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    done = _count(pg_url, "analyses")
    assert 12 <= done < 80
    r = rigid_cli("batch", str(fleet["root"]), "--db", pg_url, "--workers", "2")
    assert r.returncode in (0, 4), r.stderr
    import re

    m = re.search(r"80 logs: (\d+) analysed, (\d+) failed, (\d+) skipped", r.stdout)
    assert m is not None, r.stdout
    assert int(m.group(1)) + int(m.group(2)) == 80 - done and int(m.group(3)) == done
    e = sa.create_engine(pg_url)
    with e.connect() as c:
        n_logs, n_sha = c.execute(sa.text("select count(*), count(distinct sha256) from logs")).one()
        n_an = c.execute(sa.text("select count(*) from analyses")).scalar()
        empty = c.execute(sa.text("select count(*) from analyses a where a.status = 'ok' and not exists "
                                  "(select 1 from parameters p where p.analysis_id = a.id)")).scalar()
    e.dispose()
    assert (n_logs, n_sha, n_an, empty) == (80, 80, 80, 0)
    # the same trends on PostgreSQL as on SQLite
    lite, pg = _trends(str(sqlite_batch["db"])), _trends(pg_url)
    assert set(lite) == set(pg)
    for rig in lite:
        a, b = lite[rig], pg[rig]
        assert a.status == b.status and [s.name for s in a.series] == [s.name for s in b.series]
        for sa_, sb_ in zip(a.series, b.series):
            assert sa_.times == sb_.times and sa_.status == sb_.status and sa_.message == sb_.message
            np.testing.assert_allclose(sa_.values, sb_.values, rtol=1e-12)
            np.testing.assert_allclose(sa_.stds, sb_.stds, rtol=1e-12)


def test_interrupted_batch_keeps_what_finished_and_a_rerun_completes(fleet, tmp_path):
    logs = fleet["rig C"][12:16]
    db = tmp_path / "part.db"
    proc = subprocess.Popen([*RUN, "batch", *map(str, logs), "--db", str(db), "--workers", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    url = f"sqlite:///{db}"
    deadline = time.monotonic() + 600
    while _count(url, "analyses") < 1 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    done = _count(url, "analyses")
    if proc.returncode == 1:
        assert "interrupted" in err and len(err.strip().splitlines()) <= 2, err
    r = rigid_cli("batch", *map(str, logs), "--db", str(db), "--workers", "1")
    assert r.returncode in (0, 4), r.stderr
    assert f"4 logs: {4 - done} analysed, 0 failed, {done} skipped" in r.stdout
    assert _count(url, "analyses") == 4 and _count(url, "logs") == 4


def test_dask_local_cluster_gives_the_same_analyses_and_writes_reports(sqlite_batch, fleet, tmp_path):
    pytest.importorskip("distributed")
    from rigid.history import run_batch

    logs = fleet["rig B"][:2]
    db = tmp_path / "dask.db"
    s = run_batch(logs, db, dask="local", workers=1, reports=tmp_path / "reports", progress=False)
    assert (s.analysed, s.failed) == (2, 0)
    with open_history(db) as h, open_history(sqlite_batch["db"]) as ref:
        got, want = h.series("rig B", LEAK), ref.series("rig B", LEAK).iloc[:2]
        rows = h.logs("rig B")
    np.testing.assert_allclose(got["value"], want["value"], rtol=1e-12)
    for _, row in rows.iterrows():
        rep = json.loads(open(row["report_json"], encoding="utf-8").read())
        assert rep["source"]["sha256"] == row["sha256"]
        assert rep["source"]["start_time_from"] == "metadata"
        assert os.path.getsize(row["report_html"]) > 10_000


PROBE = """<script>
window.__e = [];
window.addEventListener('error', function (e) { window.__e.push('error: ' + (e.message || '')); }, true);
window.addEventListener('load', function () {
  var svgs = Array.prototype.map.call(document.querySelectorAll('svg'), function (s) {
    var r = s.getBoundingClientRect(); return [r.width, r.height]; });
  var res = performance.getEntriesByType('resource').map(function (r) { return r.name.slice(0, 200); });
  var pre = document.createElement('pre'); pre.id = 'probe';
  pre.textContent = JSON.stringify({svgs: svgs, resources: res, errors: window.__e, text: document.body.innerText});
  document.body.appendChild(pre);
});
</script>"""


def test_fleet_page_renders_in_chromium(sqlite_batch, tmp_path):
    import html
    import re
    import shutil

    out = tmp_path / "fleet.html"
    r = rigid_cli("fleet", "--db", str(sqlite_batch["db"]), "--html", str(out))
    assert r.returncode == 4, r.stderr  # rigs not healthy
    text = out.read_text(encoding="utf-8")
    assert not re.findall(r"""(?:src|href)\s*=\s*["']?(?:https?:)?//""", text)
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (.ci/run installs it)")
        pytest.skip("Debian's chromium is not installed")
    page = tmp_path / "probe.html"
    page.write_text(text.replace("<head>", "<head>" + PROBE, 1), encoding="utf-8")
    p = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                        "--disable-background-networking", f"--user-data-dir={tmp_path / 'profile'}",
                        "--virtual-time-budget=10000", "--window-size=1300,2000", "--dump-dom", page.as_uri()],
                       capture_output=True, text=True, timeout=180)
    m = re.search(r'<pre id="probe">(.*?)</pre>', p.stdout, flags=re.DOTALL)
    assert m is not None, p.stderr[-800:]
    probe = json.loads(html.unescape(m.group(1)))
    assert probe["errors"] == []
    assert [u for u in probe["resources"] if not u.startswith(("file:", "data:"))] == []
    assert len(probe["svgs"]) >= 3 and all(w > 50 and h > 50 for w, h in probe["svgs"])
    for words in ("rig A", "rig B", "rig C", "healthy", "act", "look at", "internal leakage left"):
        assert words in probe["text"]

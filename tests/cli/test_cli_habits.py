"""The command line as an engineer used to MATLAB, pandas, Excel and cron tries it (docs/cli.md):
``-`` for stdout, PostgreSQL URLs as written elsewhere, British spelling and typos, exit
statuses a cron job can alert on, and simulated fleets whose rigs have names and dates."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import rigid
from rigid._distribution import DISTRIBUTION
from rigid.cli import reached
from rigid.io import load_sweep


def _run(*argv, cwd=None):
    return subprocess.run([sys.executable, "-m", "rigid.cli", *map(str, argv)], capture_output=True, text=True,
                          timeout=900, cwd=cwd, env=dict(os.environ, COLUMNS="100"))


def _one_line(r) -> str:
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("rh")


@pytest.fixture(scope="module")
def heave(work) -> Path:
    """A short plant heave sweep: its verdict is "Look at" (one warning), no danger."""
    p = work / "heave.csv.gz"
    r = _run("simulate", "--preset", "plant", "--stroke", "6mm", "--duration", "12", "--rate", "500", "--noise",
             "--seed", "5", "-o", p)
    assert r.returncode == 0, r.stderr
    return p


@pytest.fixture(scope="module")
def piped(heave, work) -> dict:
    """``rigid analyze LOG --json - --fail-on warning``: the report on stdout."""
    r = _run("analyze", heave, "--json", "-", "--fail-on", "warning", cwd=work)
    return {"run": r, "report": json.loads(r.stdout)}


# -- install hints and the version -------------------------------------------------------------
def test_version_is_the_installed_distributions():
    r = _run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"rigid {rigid.__version__}"
    assert DISTRIBUTION != "rigid"


# -- '-' is stdout -------------------------------------------------------------------------------
def test_analyze_json_dash_puts_only_the_json_on_stdout(piped, work):
    r, rep = piped["run"], piped["report"]
    assert rep["schema"] == "rigid.report/1"  # stdout parsed as JSON: nothing else there
    assert "verdict: Look at" in r.stderr  # the summary went to stderr
    assert not (work / "-").exists() and not list(work.glob("*.report.*"))


@pytest.mark.parametrize("opt", ["--html", "--csv", "--xlsx", "--figures"])
def test_dash_where_stdout_is_not_an_output_is_refused(heave, work, opt):
    r = _run("analyze", heave, "--json", work / "x.json", opt, "-", cwd=work)
    assert r.returncode == 2 and f"{opt} -" in _one_line(r)
    assert not (work / "-").exists() and not (work / "x.json").exists()


def test_simulate_refuses_dash(work):
    r = _run("simulate", "--preset", "plant", "--duration", "2", "-o", "-", cwd=work)
    assert r.returncode == 2 and "-o -" in _one_line(r)
    assert not (work / "-").exists()


# -- the fleet: named and dated rigs, trend --json -, PostgreSQL spellings ------------------------
@pytest.fixture(scope="module")
def fleet(work) -> dict:
    """Two rigs simulated from one preset, told apart by --rig-name, dated by --start-time, in
    three formats; analysed by ``rigid batch`` into SQLite."""
    d = work / "fleet"
    d.mkdir()
    logs = {}
    for i, (rig, fmt, start) in enumerate((("caster 1 strand 1", "csv.gz", "2026-06-01T08:00:00+02:00"),
                                           ("caster 1 strand 2", "parquet", "2026-06-02T08:00:00Z"),
                                           ("caster 1 strand 2", "mcap", "2026-06-09T08:00:00"))):
        p = d / f"log{i}.{fmt}"
        r = _run("simulate", "--preset", "plant", "--duration", "10", "--rate", "500", "--noise", "--seed", i,
                 "--rig-name", rig, "--start-time", start, "-o", p)
        assert r.returncode == 0, r.stderr
        logs[p] = (rig, start)
    db = work / "fleet.db"
    r = _run("batch", d, "--db", db, "--workers", "0", "-q")
    assert r.returncode == 0, r.stderr + r.stdout
    return {"logs": logs, "db": db}


def test_simulate_names_and_dates_the_rig(fleet):
    want = {"2026-06-01T08:00:00+02:00": "2026-06-01T08:00:00+02:00",
            "2026-06-02T08:00:00Z": "2026-06-02T08:00:00+00:00",
            "2026-06-09T08:00:00": "2026-06-09T08:00:00+00:00"}  # no offset: UTC
    for p, (rig, start) in fleet["logs"].items():
        log = load_sweep(p)
        assert log.rig.name == rig, p
        assert (log.source.start_time, log.source.start_time_from) == (want[start], "metadata"), p


@pytest.mark.parametrize("ext", ["mf4", "tdms"])
def test_simulate_start_time_in_mdf_and_tdms(work, ext):
    pytest.importorskip({"mf4": "asammdf", "tdms": "nptdms"}[ext])
    p = work / f"dated.{ext}"
    r = _run("simulate", "--preset", "plant", "--duration", "2", "--rate", "200", "--rig-name", "R",
             "--start-time", "2026-06-01T08:00:00+02:00", "-o", p)
    assert r.returncode == 0, r.stderr
    log = load_sweep(p)
    assert log.rig.name == "R" and log.source.start_time_from == "metadata"
    import datetime as dt

    assert dt.datetime.fromisoformat(log.source.start_time) == dt.datetime.fromisoformat("2026-06-01T06:00:00+00:00")


def test_simulate_refuses_a_bad_start_time_and_an_empty_name(work):
    r = _run("simulate", "--preset", "plant", "--duration", "2", "--start-time", "yesterday", "-o", work / "b.csv")
    assert r.returncode == 2 and "--start-time 'yesterday'" in _one_line(r)
    r = _run("simulate", "--preset", "plant", "--duration", "2", "--rig-name", " ", "-o", work / "b.csv")
    assert r.returncode == 2 and "--rig-name" in _one_line(r)
    assert not (work / "b.csv").exists()


def test_trend_json_dash_is_one_rig_on_stdout(fleet, work):
    r = _run("trend", "caster 1 strand 2", "--db", fleet["db"], "--json", "-", cwd=work)
    assert r.returncode in (0, 4), r.stderr
    t = json.loads(r.stdout)  # stdout is the JSON only
    assert t["rig"] == "caster 1 strand 2" and t["n_logs"] == 2  # the other strand is not merged in
    assert (t["first"][:10], t["last"][:10]) == ("2026-06-02", "2026-06-09")
    assert "caster 1 strand 2" in r.stderr  # the summary went to stderr
    assert not (work / "-").exists()
    r = _run("trend", "caster 1 strand 1", "--db", fleet["db"], "--json", "-", cwd=work)
    assert json.loads(r.stdout)["n_logs"] == 1


@pytest.mark.parametrize("scheme", ["postgres", "postgresql"])
@pytest.mark.parametrize("command", ["trend", "batch"])
def test_postgres_urls_are_opened_with_psycopg(work, scheme, command):
    pytest.importorskip("psycopg")
    url = f"{scheme}://nobody@127.0.0.1:9/fleet"  # nothing listens on port 9 (discard)
    args = ["trend", "R"] if command == "trend" else ["batch", work]
    r = _run(*args, "--db", url, "--workers", "0") if command == "batch" else _run(*args, "--db", url)
    line = _one_line(r)
    assert r.returncode == 1 and "postgresql+psycopg://nobody@127.0.0.1:9/fleet" in line, line
    assert "plugin" not in line and "psycopg2" not in line


def test_postgres_url_spellings_on_a_server(fleet):
    url = os.environ.get("RIGID_TEST_POSTGRES_URL", "")
    if not url:
        pytest.skip("no PostgreSQL server: run `. .ci/postgres.sh` first (it exports RIGID_TEST_POSTGRES_URL)")
    plain = "postgres://" + url.split("://", 1)[1]
    r = _run("fleet", "--db", plain, "--html", fleet["db"].with_suffix(".html"))
    assert r.returncode in (0, 4) and "plugin" not in r.stderr, r.stderr


# -- spelling and typos --------------------------------------------------------------------------
def test_analyse_is_analyze(work):
    r = _run("analyse", work / "missing.csv")
    assert r.returncode == 1 and "missing.csv: no such file" in _one_line(r)


@pytest.mark.parametrize(("argv", "hint"), [
    (["analyz", "x.csv"], "did you mean analyze?"),
    (["simulat"], "did you mean simulate?"),
    (["analyze", "x.csv", "--basline", "old.json"], "unrecognized option --basline; did you mean --baseline?"),
    (["analyse", "x.csv", "--fail-on=warnings"], "did you mean warning?"),
    (["trend", "R", "--db", "x.db", "--jsn", "-"], "did you mean --json?"),
    (["analyze", "x.csv", "--zzzzzz"], "rigid analyze --help lists the options"),
])
def test_a_typo_gets_one_line_and_a_suggestion(argv, hint):
    r = _run(*argv)
    assert r.returncode == 2 and hint in _one_line(r)
    assert r.stdout == ""


# -- cron: --fail-on -----------------------------------------------------------------------------
def test_fail_on_warning_exits_4_on_look_at(piped):
    assert piped["run"].returncode == 4, piped["run"].stderr
    assert piped["report"]["status"] == "ok"


def test_without_fail_on_look_at_exits_0(heave, work):
    r = _run("analyze", heave, "--json", work / "plain.json", "-q")
    assert r.returncode == 0 and "Look at" in r.stdout


def test_fail_on_danger_and_drift_levels(piped):
    rep = piped["report"]
    assert reached(rep, "warning") and not reached(rep, "danger") and not reached(rep, "drift")
    band = dict(rep["bands"][0], severity="danger")
    assert reached(dict(rep, bands=[band]), "danger")
    healthy = dict(rep, bands=[])
    assert not reached(healthy, "warning")
    drifted = dict(healthy, health={"baseline": "old.json", "changes": {"mass_kg": {"significant": True}},
                                    "drifts": [{"words": "mass changed -16.7 %", "action": "check"}]})
    assert reached(drifted, "drift") and reached(drifted, "warning") and not reached(drifted, "danger")
    refused = dict(healthy, health={"baseline": "old.json", "refused": "another rig"})
    assert reached(refused, "drift")  # no drift can be ruled out


def test_fail_on_drift_against_a_baseline(heave, piped, work):
    old = json.loads(json.dumps(piped["report"]))
    for m in old["modes"]["mechanical"]:
        if m.get("freq_hz"):
            m["freq_hz"] *= 1.10  # the rig's heave mode was 10 % higher then
    (work / "old.json").write_text(json.dumps(old))
    (work / "same.json").write_text(json.dumps(piped["report"]))
    r = _run("analyze", heave, "--json", work / "new.json", "--baseline", work / "old.json", "--fail-on", "drift",
             "-q")
    assert r.returncode == 4 and "SINCE THE BASELINE" in r.stdout, r.stdout + r.stderr
    r = _run("analyze", heave, "--json", work / "new.json", "--baseline", work / "same.json", "--fail-on", "drift",
             "-q")
    assert r.returncode == 0, r.stdout + r.stderr


def test_fail_on_drift_needs_a_baseline(heave):
    r = _run("analyze", heave, "--json", "-", "--fail-on", "drift")
    assert r.returncode == 2 and "--fail-on drift needs --baseline" in _one_line(r)
    assert r.stdout == ""

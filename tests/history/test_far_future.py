"""A log whose start time is at the edge of the calendar (9999-12-31T23:59:59-12:00 is in year
10000 in UTC) is a finding of its batch, and every later ``rigid fleet`` and ``rigid trend
--html`` still works (the log has no place on the time axis); a forecast beyond year 9999 is
told as the last date, not an error."""

from __future__ import annotations

import datetime as dt

import pytest

from _fleet import rigid_cli
from rigid.history import LogOutcome, open_history
from rigid.history.trend import fleet_trends

EDGES = ["9999-12-31T23:59:59-12:00", "9999-12-31T23:59:59+00:00", "0001-01-01T00:00:00+01:00",
         "2300-01-01T00:00:00+00:00"]


@pytest.fixture(params=["sqlite", "postgres"])
def db(request, tmp_path) -> str:
    return f"sqlite:///{tmp_path / 'h.db'}" if request.param == "sqlite" else request.getfixturevalue("pg_url")


def _record(db: str, edge: str) -> None:
    with open_history(db) as h:
        for i in range(11):
            start = (dt.datetime(2026, 1, 5, tzinfo=dt.timezone.utc) + dt.timedelta(days=7 * i)).isoformat()
            report = {"parameters": {"friction_coulomb_left_N": {"value": 100.0 + 0.1 * i, "std": 1.0, "unit": "N"}},
                      "modes": {"mechanical": [{"freq_hz": 5.0, "freq_std_hz": 0.01}]}}
            h.record(LogOutcome(path=f"/logs/w{i}.parquet", sha256=f"{i:064x}", format="parquet", rig="rig F",
                                start_time=edge if i == 10 else start, start_time_from="metadata", report=report))


@pytest.mark.parametrize("edge", EDGES)
def test_fleet_and_trend_survive_a_start_time_at_the_calendar_edge(db, edge, tmp_path):
    _record(db, edge)
    with open_history(db) as h:
        (t,) = fleet_trends(h)
        assert t.n_logs == 11 and t.status in ("healthy", "look at", "act", "not assessed")
    r = rigid_cli("fleet", "--db", db, "--html", str(tmp_path / "fleet.html"))
    assert r.returncode == 0, r.stderr
    r = rigid_cli("trend", "rig F", "--db", db, "--html", str(tmp_path / "trend.html"))
    assert r.returncode in (0, 4), r.stderr
    assert "internal error" not in r.stderr and (tmp_path / "trend.html").stat().st_size > 0
    from rigid.history.batch import _implausible

    assert _implausible(edge)                          # and the batch says so


def test_a_date_beyond_the_calendar_is_its_last_day():
    from rigid.history.trend import _iso_date

    assert _iso_date(1e15) == "9999-12-30" and _iso_date(-1e15) == "0001-01-02"
    assert _iso_date(float("inf")) == "9999-12-30" and _iso_date(0.0) == "1970-01-01"

"""The history database: migrations, idempotent records, series, errors; the CLI's edges."""

from __future__ import annotations

import math

import pytest
import sqlalchemy as sa

from _fleet import rigid_cli
from rigid.history import HistoryError, LogOutcome, open_history
from rigid.history.schema import SCHEMA_REVISION, metadata


def report(value: float, std: float) -> dict:
    return {"parameters": {"mass_kg": {"value": value, "std": std, "unit": "kg"},
                           "inertia_kgm2": {"value": None, "std": None, "unit": "kg m^2", "reason": "run a pitch sweep"}},
            "modes": {"mechanical": [{"freq_hz": 2.5, "freq_std_hz": 0.01, "damping_ratio": 0.02, "dof": "heave"}],
                      "integrated": []},
            "bands": [{"kind": "imbalance", "f_lo_hz": 1.0, "f_hi_hz": 2.0, "severity": "warning", "side": "left",
                       "metric": {"name": "stroke_gap_pct", "value": 2.0}, "note": ""}],
            "warnings": ["a warning"], "health": None}


def outcome(i: int, **kw) -> LogOutcome:
    base = dict(path=f"/logs/w{i}.csv", sha256=f"{i:064x}", format="csv", rig="rig X",
                start_time=f"2026-01-{1 + i:02d}T00:00:00+00:00", start_time_from="metadata",
                report=report(12000.0 + i, 5.0), seconds=1.0, timings={"load": 0.1})
    base.update(kw)
    return LogOutcome(**base)


def test_migrations_create_exactly_the_tables(tmp_path):
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext

    h = open_history(tmp_path / "h.db")
    with h.engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), metadata)
        rev = conn.execute(sa.text("select version_num from alembic_version")).scalar()
    h.close()
    assert diff == [] and rev == SCHEMA_REVISION


def test_record_is_idempotent_and_force_replaces(tmp_path):
    with open_history(tmp_path / "h.db") as h:
        assert h.record(outcome(1)) is True
        assert h.record(outcome(1)) is False
        assert h.record(outcome(1, report=report(99.0, 1.0)), force=True) is True
        assert h.record(outcome(2)) is True
        assert h.record(outcome(3, status="error", error="bad file", report=None)) is True
        s = h.series("rig X", "mass_kg")
        assert list(s["value"]) == [99.0, 12002.0] and list(s["unit"]) == ["kg", "kg"]
        assert s["time"].is_monotonic_increasing
        assert h.series("rig X", "inertia_kgm2")["reason"].tolist() == ["run a pitch sweep"] * 2
        assert h.series("rig X", "mechanical_1_hz")["std"].tolist() == [0.01, 0.01]
        assert h.analysed() == {f"{i:064x}" for i in (1, 2, 3)}
        assert h.names("rig X") == ["mechanical_1_hz", "mass_kg"]
        with h.engine.connect() as c:
            counts = [c.execute(sa.text(f"select count(*) from {t}")).scalar()
                      for t in ("rigs", "logs", "analyses", "parameters", "modes", "bands", "flags")]
        assert counts == [1, 3, 3, 4, 2, 2, 2]
        logs = h.logs("rig X")
        assert logs["status"].tolist() == ["ok", "ok", "error"] and logs["error"].iloc[2] == "bad file"


def test_duplicate_rows_are_refused_by_the_database(tmp_path):
    with open_history(tmp_path / "h.db") as h:
        h.record(outcome(1))
        with pytest.raises(sa.exc.IntegrityError), h.engine.begin() as c:
            c.execute(sa.text("insert into logs (sha256, path, format, start_time, start_time_from, status, error) "
                              f"values ('{1:064x}', 'x', 'csv', '', '', 'ok', '')"))


def test_non_finite_numbers_are_stored_as_null(tmp_path):
    with open_history(tmp_path / "h.db") as h:
        h.record(outcome(1, report=report(math.nan, math.inf)))
        s = h.series("rig X", "mass_kg")
        assert s["value"].isna().all() and s["std"].isna().all()


def test_errors_name_the_database(tmp_path):
    with pytest.raises(HistoryError, match="no such history database"):
        open_history(tmp_path / "missing.db", create=False)
    with pytest.raises(HistoryError, match="cannot open"):
        open_history(f"sqlite:///{tmp_path}/no/such/folder/h.db")
    with pytest.raises(HistoryError, match="no rig named"), open_history(tmp_path / "h.db") as h:
        h.limits("nobody")


def test_cli_edges(tmp_path):
    r = rigid_cli("trend", "rig X", "--db", str(tmp_path / "missing.db"))
    assert r.returncode == 1 and "no such history database" in r.stderr and len(r.stderr.splitlines()) == 1
    r = rigid_cli("batch", str(tmp_path / "nothing"), "--db", str(tmp_path / "h.db"))
    assert r.returncode == 1 and "no such file or folder" in r.stderr
    (tmp_path / "empty").mkdir()
    r = rigid_cli("batch", str(tmp_path / "empty"), "--db", str(tmp_path / "h.db"))
    assert r.returncode == 1 and "no log files found" in r.stderr
    r = rigid_cli("batch", str(tmp_path / "empty"), "--db", str(tmp_path / "h.db"), "--workers", "-1")
    assert r.returncode == 2 and "--workers" in r.stderr
    with open_history(tmp_path / "h.db") as h:
        h.record(outcome(1))
    r = rigid_cli("trend", "rig X", "--db", str(tmp_path / "h.db"), "--json", str(tmp_path / "t.json"))
    # one log: no baseline yet, so not assessed (exit 4, as for any rig that is not healthy)
    assert r.returncode == 4 and "rig X: NOT ASSESSED" in r.stdout and (tmp_path / "t.json").exists()


def test_fleet_page_escapes_every_string(tmp_path):
    from rigid.history.html import render_fleet_html
    from rigid.history.trend import RigTrend, SeriesTrend

    evil = "<script>alert(1)</script>"
    s = SeriesTrend(name="mass_kg", label=evil, unit="kg", times=("2026-01-01T00:00:00+00:00",) * 2,
                    values=(1.0, 2.0), stds=(0.1, 0.1), logs=(evil, evil), status="look at", message=evil)
    out = tmp_path / "f.html"
    render_fleet_html([RigTrend(rig=evil, series=(s,), status="look at")], out)
    text = out.read_text(encoding="utf-8")
    assert evil not in text and "&lt;script&gt;" in text and "Content-Security-Policy" in text


def test_dask_missing_says_how_to_install(monkeypatch):
    import sys

    from rigid.exceptions import OptionalDependencyError
    from rigid.history.batch import _executor

    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(OptionalDependencyError, match=r"pip install '\.\[dask\]'"):
        _executor(1, "local")


def test_a_log_whose_rig_has_no_name_is_recorded_as_failed(tmp_path):
    import numpy as np
    import pandas as pd

    from rigid.history.worker import analyse_log
    from rigid.io import SweepLog, rig_from_dict, save_sweep

    t = np.arange(100) * 0.002
    log = SweepLog(data=pd.DataFrame({"t": t, "z": np.sin(t), "p_a": 7e6 + t, "p_b": 7e6 - t}),
                   rig=rig_from_dict({"rig": {"dof": 1}}))
    p = tmp_path / "a.parquet"
    save_sweep(log, p)
    o = analyse_log(str(p))
    assert o.status == "error" and "[rig] name" in o.error and o.sha256 and o.start_time_from == "mtime"

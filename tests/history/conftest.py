"""Fixtures of the history tests: the simulated fleet (written once per session, in two
processes), one reference batch into SQLite, and the PostgreSQL server of ``.ci/postgres.sh``."""

from __future__ import annotations

import os
import uuid

import pytest

import _fleet
from _fleet import rigid_cli


@pytest.fixture(scope="session")
def fleet(tmp_path_factory) -> dict:
    """The fleet of ``_fleet.make_fleet``: ``{"root": Path, "rig A": [paths], ..., "corrupt": [paths]}``."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    root = tmp_path_factory.mktemp("fleet")
    jobs = [(root / rig.replace(" ", "_").lower(), rig, w, 1000 * k + w)
            for k, rig in enumerate(("rig A", "rig B", "rig C")) for w in range(26)]
    with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
        paths = list(pool.map(_fleet.write_job, jobs))  # a uniquely named module: picklable
    out: dict = {"root": root}
    for (_, rig, _, _), p in zip(jobs, paths):
        out.setdefault(rig, []).append(p)
    out["corrupt"] = _fleet.write_corrupt(root / "rig_a")
    return out


@pytest.fixture(scope="session")
def sqlite_batch(fleet, tmp_path_factory) -> dict:
    """The fleet analysed once into a SQLite file by ``rigid batch`` (2 worker processes)."""
    db = tmp_path_factory.mktemp("db") / "fleet.db"
    r = rigid_cli("batch", str(fleet["root"]), "--db", str(db), "--workers", "2")
    return {"db": db, "run": r}


@pytest.fixture(scope="session")
def pg_server_url() -> str:
    """The URL of the PostgreSQL server that ``.ci/postgres.sh`` started.  In CI (``CI=true``)
    a missing server is a failure, not a skip."""
    url = os.environ.get("RIGID_TEST_POSTGRES_URL", "")
    if not url:
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail("RIGID_TEST_POSTGRES_URL is not set: .ci/run must source .ci/postgres.sh before the tests")
        pytest.skip("no PostgreSQL server: run `. .ci/postgres.sh` first (it exports RIGID_TEST_POSTGRES_URL)")
    return url


@pytest.fixture
def pg_url(pg_server_url) -> str:
    """A fresh, empty database on the PostgreSQL server (dropped afterwards); its name carries
    the pytest-xdist worker (``gw0``, ...) so that parallel workers never share one."""
    import sqlalchemy as sa

    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    name = f"rigid_test_{worker}_{uuid.uuid4().hex[:12]}"
    admin = sa.create_engine(pg_server_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(sa.text(f'CREATE DATABASE "{name}"'))
    url = sa.engine.make_url(pg_server_url).set(database=name).render_as_string(hide_password=False)
    yield url
    with admin.connect() as conn:
        conn.execute(sa.text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
    admin.dispose()

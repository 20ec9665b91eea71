"""The history database: open (and migrate) it, record analyses, read series back.

SQLite by default (``open_history("fleet.db")``), any SQLAlchemy URL otherwise
(``postgresql+psycopg://user@host/db``).  The schema is versioned with Alembic; opening a
database brings it to the newest revision this rigid knows (under a lock: two first runs at
once both succeed).  Every :meth:`History.record` is one transaction, and unique constraints
on the log's content hash and on ``(log, rigid version)`` make a record idempotent: a crash
loses at most the log being written, and re-recording the same analysis is a no-op.

The database is an input like any other: every error of the database or its driver (read-only,
disk full, server gone, locked) is a :class:`HistoryError`, one line naming the database
(without its password) and what to do.  Every text is stored the same way on every database:
NUL and undecodable characters escaped, names cut to their column's size
(:mod:`rigid.history._text`).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import pandas as pd
import sqlalchemy as sa
from sqlalchemy.exc import DBAPIError, IntegrityError, SQLAlchemyError

from rigid.exceptions import RigidError
from rigid.history import schema as S
from rigid.history._text import clip, db_text, printable

__all__ = ["History", "HistoryError", "LogOutcome", "open_history", "database_url", "rigid_version", "database_error",
           "rig_name", "start_in_utc"]


class HistoryError(RigidError):
    """The history database cannot be opened or written (exit status 1).

    Parameters
    ----------
    problem : str
        What went wrong, naming the database.
    remedy : str, optional
        What to do.
    """

    def __init__(self, problem: str, remedy: str = "") -> None:
        self.problem = printable(problem)
        self.remedy = printable(remedy)
        super().__init__(f"{self.problem}; {self.remedy}" if remedy else self.problem)


#: (words in the driver's message, what it means, what to do) - the first that matches
_DB_PROBLEMS: tuple[tuple[tuple[str, ...], str, str], ...] = (
    (("readonly", "read-only", "read only"), "the database is read-only",
     "make the database file and its folder writable, or give another --db"),
    (("disk is full", "no space left", "disk full", "could not extend file"), "its disk is full",
     "free space on the database's disk, then re-run (logs not recorded are analysed then)"),
    (("database is locked", "lock timeout", "deadlock"), "the database is locked by another process",
     "re-run when that process has finished"),
    (("unable to open database file",), "the database file cannot be opened",
     "check that its folder exists and is writable"),
    (("connection", "server closed", "terminating", "could not connect", "timeout expired", "ssl",
      "the database system is", "no route to host", "name or service"),
     "the database server cannot be reached",
     "check that the server is running and reachable, then re-run (logs not recorded are analysed then)"),
)


def database_error(url: str, e: BaseException, doing: str) -> HistoryError:
    """The one-line :class:`HistoryError` of a database or driver error ``e`` met while ``doing``."""
    orig = getattr(e, "orig", None) or e
    lines = str(orig).strip().splitlines()
    detail = clip(printable(lines[0] if lines else type(orig).__name__), 200)
    low = str(orig).lower()
    for words, problem, remedy in _DB_PROBLEMS:
        if any(w in low for w in words) or (problem.endswith("reached") and isinstance(e, DBAPIError)
                                            and e.connection_invalidated):
            return HistoryError(f"{url}: cannot {doing}: {problem} ({detail})", remedy)
    return HistoryError(f"{url}: cannot {doing} ({detail})", "check the database, then re-run")


def rigid_version() -> str:
    """The running rigid's version: the second half of the idempotency key."""
    import rigid

    return str(rigid.__version__)


@dataclass(frozen=True, slots=True, kw_only=True)
class LogOutcome:
    """What analysing one log produced (picklable: it travels back from worker processes).

    Attributes
    ----------
    path, sha256, format : str
        The file, the SHA-256 of its bytes and its format.
    rig : str
        The rig's ``[rig] name`` ("" when unknown).
    limits : Mapping
        The rig file's ``[limits]`` table (``{}`` when absent).
    start_time, start_time_from : str
        The log's start (ISO 8601) and where it came from (``metadata``, ``column``, ``mtime``).
    status : str
        ``"ok"`` or ``"error"``.
    error : str
        The one-line error of a log that could not be analysed.
    report : dict or None
        The ``rigid.report/1`` document of an analysed log.
    seconds : float
        Wall time of the analysis [s].
    timings : Mapping[str, float]
        Wall time per stage [s].
    report_json, report_html : str
        Paths of the per-log reports written (``--reports DIR``), "" when none.
    rig_sha256 : str
        SHA-256 of the rig file the analysis used ("" when the rig is embedded in the log): a
        corrected rig file re-analyses its logs.
    transient : bool
        The log could not be analysed for a reason outside it (disk full, a file still being
        written, a worker killed): nothing is recorded, the next batch tries it again.
    """

    path: str
    sha256: str
    format: str
    rig: str = ""
    limits: Mapping[str, Any] = field(default_factory=dict)
    start_time: str = ""
    start_time_from: str = ""
    status: str = "ok"
    error: str = ""
    report: dict | None = None
    seconds: float = float("nan")
    timings: Mapping[str, float] = field(default_factory=dict)
    report_json: str = ""
    report_html: str = ""
    rig_sha256: str = ""
    transient: bool = False


def database_url(db: str | os.PathLike) -> str:
    """A SQLAlchemy URL for ``db``: a URL as is, a file path as ``sqlite:///path``; the usual
    PostgreSQL spellings ``postgres://`` and ``postgresql://`` as ``postgresql+psycopg://`` (the
    driver of the extra ``postgres``; SQLAlchemy knows no ``postgres`` dialect and would take
    ``postgresql://`` for psycopg2)."""
    text = os.fspath(db)
    if "://" in text:
        scheme, rest = text.split("://", 1)
        return f"postgresql+psycopg://{rest}" if scheme.lower() in ("postgres", "postgresql") else text
    return "sqlite:///" + os.path.abspath(text)


def start_in_utc(iso: str) -> tuple[str, str, float | None]:
    """``(utc_iso, offset, epoch_s)`` of a start time: ISO 8601 in UTC, the offset the source gave
    (``"+02:00"``; "" when it gave none: the time is taken as UTC) and UTC seconds.  A text that
    is not a time: ``(text, "", None)``."""
    try:
        t = _dt.datetime.fromisoformat(iso) if iso else None
    except ValueError:
        t = None
    if t is None:
        return iso, "", None
    offset = ""
    if t.tzinfo is None:
        t = t.replace(tzinfo=_dt.timezone.utc)
    else:
        minutes = int((t.utcoffset() or _dt.timedelta(0)).total_seconds() // 60)
        offset = f"{'+' if minutes >= 0 else '-'}{abs(minutes) // 60:02d}:{abs(minutes) % 60:02d}"
    try:
        u = t.astimezone(_dt.timezone.utc)
    except OverflowError:  # year 1 with a positive offset (or 9999 with a negative one)
        return iso, offset, None
    return u.isoformat(), offset, u.timestamp()


def _fit(table: sa.Table, values: dict[str, Any]) -> dict[str, Any]:
    """``values`` with every text as every database stores it, cut to its column's size."""
    out = {}
    for k, v in values.items():
        if isinstance(v, str):
            length = getattr(table.c[k].type, "length", None)
            v = db_text(v, length)
        out[k] = v
    return out


def _num(x: Any) -> float | None:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return None
    return float(x) if math.isfinite(x) else None


#: the key of the PostgreSQL advisory lock taken while migrating (any constant 64-bit number)
_PG_MIGRATION_LOCK = 0x726967696468  # "rigidh"


def _sqlite_transactions(engine: sa.Engine) -> None:
    """SQLite transactions begun by SQLAlchemy, not by the driver: ``BEGIN`` (reads) or, when a
    connection asks (``rigid_begin="BEGIN IMMEDIATE"``: migrations and records), a transaction
    that takes the write lock at once, so that concurrent writers queue instead of failing."""

    @sa.event.listens_for(engine, "connect")
    def _connect(dbapi_conn: Any, record: Any) -> None:
        dbapi_conn.isolation_level = None

    @sa.event.listens_for(engine, "begin")
    def _begin(conn: sa.Connection) -> None:
        conn.exec_driver_sql(conn.get_execution_options().get("rigid_begin", "BEGIN"))


def _write(engine: sa.Engine) -> sa.Connection:
    """A connection whose transactions take the write lock at once (SQLite)."""
    return engine.connect().execution_options(rigid_begin="BEGIN IMMEDIATE")


def _upgrade(engine: sa.Engine, url: str) -> None:
    from alembic import command
    from alembic.config import Config
    from alembic.util.exc import CommandError

    cfg = Config()
    cfg.set_main_option("script_location", "rigid.history:migrations")
    try:
        with _write(engine) as conn, conn.begin():
            if engine.dialect.name == "postgresql":  # two first runs at once: one migrates, one waits
                conn.execute(sa.text("SELECT pg_advisory_xact_lock(:k)"), {"k": _PG_MIGRATION_LOCK})
            cfg.attributes["connection"] = conn
            command.upgrade(cfg, "head")
    except CommandError as e:
        raise HistoryError(f"{url}: cannot migrate the history database ({e})",
                           "it was probably written by a newer rigid: upgrade rigid") from None


class History:
    """An open history database (see :func:`open_history`)."""

    def __init__(self, engine: sa.Engine, url: str) -> None:
        self.engine = engine
        self.url = url
        self.version = rigid_version()

    # -- lifecycle -------------------------------------------------------------------------
    def close(self) -> None:
        """Release the connections."""
        self.engine.dispose()

    def __enter__(self) -> "History":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def _guard(self, doing: str) -> Iterator[None]:
        """Every database or driver error inside as one :class:`HistoryError` naming the database."""
        try:
            yield
        except (SQLAlchemyError, OSError) as e:
            raise database_error(self.url, e, doing) from None

    # -- writing ---------------------------------------------------------------------------
    def analysed(self, sha256s: Iterable[str] | None = None) -> set[str]:
        """Content hashes already recorded (ok or error) by this rigid version."""
        done = {sha for sha, _ in self.analysed_keys()}
        return done if sha256s is None else done & set(sha256s)

    def analysed_keys(self) -> set[tuple[str, str]]:
        """``(log hash, rig file hash)`` of every log recorded (ok or error) by this rigid version:
        the identity of an analysis, with the version."""
        q = (sa.select(S.logs.c.sha256, S.analyses.c.rig_sha256)
             .join(S.analyses, S.analyses.c.log_id == S.logs.c.id)
             .where(S.analyses.c.rigid_version == self.version))
        with self._guard("read the history database"), self.engine.connect() as conn:
            return {(r[0], r[1]) for r in conn.execute(q)}

    def record(self, outcome: LogOutcome, *, force: bool = False) -> bool:
        """Write one log's outcome in one transaction.

        Parameters
        ----------
        outcome : LogOutcome
            From :func:`rigid.history.analyse_log` (or built by hand).
        force : bool
            Replace an analysis of the same log by the same rigid version.

        Returns
        -------
        bool
            True when written; False when this log, rig file and version were already recorded,
            or the outcome is ``transient`` (nothing to record: the next batch tries again).

        Raises
        ------
        HistoryError
            The database cannot be written (read-only, disk full, server gone: one line).
        """
        if outcome.transient:
            return False
        with self._guard("write to the history database"):
            for attempt in range(3):  # a concurrent writer may insert the same rig or log first
                try:
                    with _write(self.engine) as conn, conn.begin():
                        return self._record(conn, outcome, force)
                except IntegrityError:
                    if attempt == 2:
                        raise
        return False  # pragma: no cover

    def _rig_id(self, conn: sa.Connection, name: str, limits: Mapping[str, Any]) -> int | None:
        if not name:
            return None
        name = rig_name(name)
        row = conn.execute(sa.select(S.rigs.c.id, S.rigs.c.limits).where(S.rigs.c.name == name)).first()
        text = json.dumps(dict(limits), sort_keys=True, default=str)
        if row is None:
            return int(conn.execute(sa.insert(S.rigs).values(name=name, limits=text))
                       .inserted_primary_key[0])  # type: ignore[index]  # typed Optional; a row was inserted
        if limits and row.limits != text:
            conn.execute(sa.update(S.rigs).where(S.rigs.c.id == row.id).values(limits=text))
        return int(row.id)

    def _log_id(self, conn: sa.Connection, o: LogOutcome, rig_id: int | None) -> int:
        start, offset, epoch = start_in_utc(o.start_time)
        values = _fit(S.logs, dict(rig_id=rig_id, path=_absolute(o.path), format=o.format, start_time=start,
                                   start_epoch_s=epoch, start_utc_offset=offset,
                                   start_time_from=o.start_time_from, status=o.status, error=o.error))
        row = conn.execute(sa.select(S.logs.c.id).where(S.logs.c.sha256 == o.sha256)).first()
        if row is None:
            return int(conn.execute(sa.insert(S.logs).values(sha256=o.sha256, **values))
                       .inserted_primary_key[0])  # type: ignore[index]  # typed Optional; a row was inserted
        conn.execute(sa.update(S.logs).where(S.logs.c.id == row.id).values(**values))
        return int(row.id)

    def _record(self, conn: sa.Connection, o: LogOutcome, force: bool) -> bool:
        old = conn.execute(sa.select(S.analyses.c.id, S.analyses.c.rig_sha256)
                           .join(S.logs, S.logs.c.id == S.analyses.c.log_id)
                           .where(S.logs.c.sha256 == o.sha256, S.analyses.c.rigid_version == self.version)).first()
        if old is not None and not force and old.rig_sha256 == o.rig_sha256:
            return False  # one analysis per (log, version): a corrected rig file replaces it
        rig_id = self._rig_id(conn, o.rig, o.limits)
        log_id = self._log_id(conn, o, rig_id)
        if old is not None:
            for t in (S.parameters, S.modes, S.bands, S.flags):
                conn.execute(sa.delete(t).where(t.c.analysis_id == old.id))
            conn.execute(sa.delete(S.analyses).where(S.analyses.c.id == old.id))
        # (inserted_primary_key: typed Optional; a row was inserted)
        aid = int(conn.execute(sa.insert(S.analyses).values(_fit(S.analyses, dict(  # type: ignore[index]
            log_id=log_id, rigid_version=self.version,
            analysed_at=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            status=o.status, error=o.error, verdict=_verdict(o.report), seconds=_num(o.seconds),
            timings=json.dumps({k: _num(v) for k, v in dict(o.timings).items()}),
            report_json=_absolute(o.report_json), report_html=_absolute(o.report_html),
            rig_sha256=o.rig_sha256)))).inserted_primary_key[0])
        if o.report is not None:
            _insert_children(conn, aid, o.report)
        return True

    # -- reading ---------------------------------------------------------------------------
    def rigs(self) -> list[str]:
        """Names of the rigs with at least one log, sorted."""
        q = (sa.select(S.rigs.c.name).where(sa.exists().where(S.logs.c.rig_id == S.rigs.c.id))
             .order_by(S.rigs.c.name))
        with self._guard("read the history database"), self.engine.connect() as conn:
            return [r[0] for r in conn.execute(q)]

    def limits(self, rig: str) -> dict[str, Any]:
        """The ``[limits]`` table of the rig's latest recorded rig file."""
        with self._guard("read the history database"), self.engine.connect() as conn:
            row = conn.execute(sa.select(S.rigs.c.limits).where(S.rigs.c.name == rig)).first()
        if row is None:
            raise HistoryError(f"{self.url}: no rig named {rig!r}", f"known rigs: {', '.join(self.rigs()) or 'none'}")
        return dict(json.loads(row[0] or "{}"))

    def logs(self, rig: str | None = None) -> pd.DataFrame:
        """One row per recorded log (and its latest analysis by this version), oldest first."""
        a = S.analyses
        q = (sa.select(S.logs.c.path, S.logs.c.sha256, S.logs.c.format, S.logs.c.start_time,
                       S.logs.c.start_epoch_s, S.logs.c.start_time_from, S.logs.c.status, S.logs.c.error,
                       S.rigs.c.name.label("rig"), a.c.verdict, a.c.seconds, a.c.report_json, a.c.report_html)
             .select_from(S.logs.outerjoin(S.rigs, S.rigs.c.id == S.logs.c.rig_id)
                          .outerjoin(a, (a.c.log_id == S.logs.c.id) & (a.c.rigid_version == self.version)))
             .order_by(S.logs.c.start_epoch_s.nulls_last(), S.logs.c.path))
        if rig is not None:
            q = q.where(S.rigs.c.name == rig)
        with self._guard("read the history database"), self.engine.connect() as conn:
            rows = conn.execute(q).mappings().all()
        return pd.DataFrame([dict(r) for r in rows], columns=list(q.selected_columns.keys()))

    def names(self, rig: str) -> list[str]:
        """Parameter and mode names with at least one value for ``rig`` (report names)."""
        base = self._ok_analyses(rig).subquery()
        with self._guard("read the history database"), self.engine.connect() as conn:
            ps = conn.execute(sa.select(S.parameters.c.name).distinct()
                              .where(S.parameters.c.analysis_id.in_(sa.select(base.c.aid)),
                                     S.parameters.c.value.is_not(None))).scalars().all()
            ms = conn.execute(sa.select(S.modes.c.kind, S.modes.c.idx).distinct()
                              .where(S.modes.c.analysis_id.in_(sa.select(base.c.aid)),
                                     S.modes.c.freq_hz.is_not(None))).all()
        modes = sorted(f"{k}_{i}_hz" for k, i in ms)
        from rigid.report._names import PARAMETER_ORDER

        order = {n: i for i, n in enumerate(PARAMETER_ORDER)}
        return modes + sorted(ps, key=lambda n: (order.get(n, len(order)), n))

    def _ok_analyses(self, rig: str) -> sa.Select:
        a = S.analyses
        return (sa.select(a.c.id.label("aid"), S.logs.c.start_time, S.logs.c.start_epoch_s, S.logs.c.path,
                          S.logs.c.sha256, S.logs.c.start_time_from)
                .select_from(a.join(S.logs, S.logs.c.id == a.c.log_id).join(S.rigs, S.rigs.c.id == S.logs.c.rig_id))
                .where(S.rigs.c.name == rig, a.c.rigid_version == self.version, a.c.status == "ok"))

    def series(self, rig: str, name: str) -> pd.DataFrame:
        """One parameter or mode of one rig against time.

        Parameters
        ----------
        rig : str
            The rig's name.
        name : str
            A report parameter name (``leakage_internal_left_m5_per_Ns``) or a mode
            (``mechanical_1_hz``, ``integrated_2_hz``).

        Returns
        -------
        pandas.DataFrame
            Columns ``time`` (UTC timestamps), ``value``, ``std``, ``unit``, ``reason``,
            ``path``, ``sha256``, ``start_time_from``; oldest first; a null value keeps its row
            with the reason; a log without a start time that can be placed on a time axis
            (none, or outside the years 1678-2261) is left out.
        """
        base = self._ok_analyses(rig).subquery()
        parts = name.split("_")
        if len(parts) == 3 and parts[0] in ("mechanical", "integrated") and parts[2] == "hz" and parts[1].isdigit():
            m = S.modes
            q = (sa.select(base, m.c.freq_hz.label("value"), m.c.freq_std_hz.label("std"),
                           sa.literal("Hz").label("unit"), m.c.reason)
                 .join(m, m.c.analysis_id == base.c.aid).where(m.c.kind == parts[0], m.c.idx == int(parts[1])))
        else:
            p = S.parameters
            q = (sa.select(base, p.c.value, p.c.std, p.c.unit, p.c.reason)
                 .join(p, p.c.analysis_id == base.c.aid).where(p.c.name == name))
        q = q.order_by(base.c.start_epoch_s.nulls_last(), base.c.path)
        with self._guard("read the history database"), self.engine.connect() as conn:
            rows = [dict(r) for r in conn.execute(q).mappings()]
        cols = ["time", "value", "std", "unit", "reason", "path", "sha256", "start_time_from"]
        df = pd.DataFrame(rows)
        if df.empty:
            return pd.DataFrame(columns=cols)
        # a log without a start time, or one pandas cannot hold (before 1677, after 2262: a
        # logger's clock not set - the batch says so), has no place on the time axis
        epoch = pd.to_numeric(df["start_epoch_s"], errors="coerce")
        epoch = epoch.where((epoch > _EPOCH_MIN) & (epoch < _EPOCH_MAX))
        df["time"] = pd.to_datetime(epoch, unit="s", utc=True)
        return df[cols][df["time"].notna()].reset_index(drop=True)


#: the UTC seconds pandas timestamps can hold (a little inside, for the conversion's rounding)
_EPOCH_MIN, _EPOCH_MAX = pd.Timestamp.min.timestamp() + 86400, pd.Timestamp.max.timestamp() - 86400


def _verdict(report: Mapping[str, Any] | None) -> str:
    if report is None:
        return ""
    try:
        from rigid.report._verdict import status_of

        return str(status_of(report))
    except Exception:  # noqa: BLE001 - the verdict is a convenience column
        return ""


def _insert_children(conn: sa.Connection, aid: int, report: Mapping[str, Any]) -> None:
    prows = [dict(analysis_id=aid, name=str(n), value=_num(p.get("value")), std=_num(p.get("std")),
                  unit=str(p.get("unit") or ""), reason=str(p.get("reason") or ""))
             for n, p in (report.get("parameters") or {}).items()]
    mrows = [dict(analysis_id=aid, kind=kind, idx=i, dof=str(m.get("dof") or ""), freq_hz=_num(m.get("freq_hz")),
                  freq_std_hz=_num(m.get("freq_std_hz")), damping_ratio=_num(m.get("damping_ratio")),
                  reason=str(m.get("reason") or ""))
             for kind in ("mechanical", "integrated")
             for i, m in enumerate((report.get("modes") or {}).get(kind) or [], 1)]
    brows = [dict(analysis_id=aid, seq=i, kind=str(b.get("kind")), severity=str(b.get("severity")),
                  f_lo_hz=_num(b.get("f_lo_hz")), f_hi_hz=_num(b.get("f_hi_hz")), side=str(b.get("side") or ""),
                  detail=json.dumps(b, default=str))
             for i, b in enumerate(report.get("bands") or [])]
    health = report.get("health") or {}
    messages = [("warning", str(w)) for w in report.get("warnings") or []]
    messages += [("health", str(f)) for f in health.get("flags") or []]
    frows = [dict(analysis_id=aid, seq=i, kind=k, message=m) for i, (k, m) in enumerate(messages)]
    for table, rows in ((S.parameters, prows), (S.modes, mrows), (S.bands, brows), (S.flags, frows)):
        if rows:
            conn.execute(sa.insert(table), [_fit(table, r) for r in rows])


def rig_name(name: str) -> str:
    """A rig's name as the database stores it: on one line (control characters escaped), NUL
    and undecodable characters escaped, cut to the column's 200 characters with a hash of the
    whole (:func:`rigid.history._text.clip`)."""
    return clip(db_text(printable(name)), getattr(S.rigs.c.name.type, "length", None))


def _absolute(path: str) -> str:
    return os.path.abspath(path) if path else ""


def open_history(db: str | os.PathLike, *, create: bool = True) -> History:
    """Open a history database, creating and migrating it as needed.

    Parameters
    ----------
    db : str or PathLike
        A SQLAlchemy URL (``sqlite:///fleet.db``, ``postgresql+psycopg://user@host/db``) or a
        file path (SQLite).
    create : bool
        False: a SQLite file that does not exist is an error (``rigid trend``/``fleet``).

    Returns
    -------
    History

    Raises
    ------
    HistoryError
        The database cannot be reached, created or migrated (one line naming it).
    """
    url = database_url(db)
    if url.startswith("sqlite:///") and not create:
        path = url[len("sqlite:///"):]
        if not os.path.isfile(path):
            raise HistoryError(f"{path}: no such history database", "run rigid batch ... --db first")
    try:
        kw: dict[str, Any] = {"pool_pre_ping": True}  # a server restarted between two uses: reconnect
        if url.startswith("sqlite"):
            kw["connect_args"] = {"timeout": 60}
        engine = sa.create_engine(url, **kw)
        if engine.dialect.name == "sqlite":
            _sqlite_transactions(engine)
        _upgrade(engine, _safe(url))
    except HistoryError:
        raise
    except ModuleNotFoundError as e:
        raise HistoryError(f"{_safe(url)}: the database driver {e.name!r} is not installed",
                           "for PostgreSQL: pip install 'psycopg[binary]' (or, in rigid's source folder, "
                           "pip install '.[postgres]')") from None
    except (SQLAlchemyError, OSError, ValueError) as e:
        raise database_error(_safe(url), e, "open the history database") from None
    return History(engine, _safe(url))


def _safe(url: str) -> str:
    """The URL without its password (for messages)."""
    try:
        return sa.engine.make_url(url).render_as_string(hide_password=True)
    except (SQLAlchemyError, ValueError):
        return url


"""The history database's tables (SQLAlchemy Core), revision ``0002`` of the migrations.

One row per rig, per log file (by content hash), per analysis of a log by a rigid version
(with the hash of the rig file it used), and per parameter, mode, band and flag of an
analysis.  Start times are stored in UTC, as ISO 8601 text *and* as seconds
(``start_epoch_s``) so that ordering is the same on every database, with the UTC offset the
source gave (``start_utc_offset``).
The migrations in :mod:`rigid.history.migrations` create exactly these tables
(``tests/history/test_store.py`` compares them).
"""

from __future__ import annotations

import sqlalchemy as sa

__all__ = ["metadata", "rigs", "logs", "analyses", "parameters", "modes", "bands", "flags", "SCHEMA_REVISION"]

#: the Alembic revision these tables correspond to
SCHEMA_REVISION = "0002"

metadata = sa.MetaData()

rigs = sa.Table(
    "rigs", metadata,
    sa.Column("id", sa.Integer, primary_key=True),
    sa.Column("name", sa.String(200), nullable=False, unique=True),
    sa.Column("limits", sa.Text, nullable=False, server_default="{}"),  # JSON: the rig file's [limits]
)

logs = sa.Table(
    "logs", metadata,
    sa.Column("id", sa.Integer, primary_key=True),
    sa.Column("sha256", sa.String(64), nullable=False, unique=True),
    sa.Column("rig_id", sa.Integer, sa.ForeignKey("rigs.id"), nullable=True),
    sa.Column("path", sa.Text, nullable=False),
    sa.Column("format", sa.String(16), nullable=False),
    sa.Column("start_time", sa.String(40), nullable=False),  # ISO 8601 in UTC ("" when unknown)
    sa.Column("start_epoch_s", sa.Double, nullable=True),
    sa.Column("start_time_from", sa.String(16), nullable=False),
    sa.Column("status", sa.String(16), nullable=False),  # "ok" | "error" (of the latest analysis)
    sa.Column("error", sa.Text, nullable=False, server_default=""),
    # the offset from UTC the source gave its start time in ("+02:00"; "" when it gave none)
    sa.Column("start_utc_offset", sa.String(6), nullable=False, server_default=""),
)

analyses = sa.Table(
    "analyses", metadata,
    sa.Column("id", sa.Integer, primary_key=True),
    sa.Column("log_id", sa.Integer, sa.ForeignKey("logs.id", ondelete="CASCADE"), nullable=False),
    sa.Column("rigid_version", sa.String(40), nullable=False),
    sa.Column("analysed_at", sa.String(40), nullable=False),
    sa.Column("status", sa.String(16), nullable=False),
    sa.Column("error", sa.Text, nullable=False, server_default=""),
    sa.Column("verdict", sa.Text, nullable=False, server_default=""),
    sa.Column("seconds", sa.Double, nullable=True),
    sa.Column("timings", sa.Text, nullable=False, server_default="{}"),  # JSON: stage -> s
    sa.Column("report_json", sa.Text, nullable=False, server_default=""),
    sa.Column("report_html", sa.Text, nullable=False, server_default=""),
    # SHA-256 of the rig file the analysis used ("" when the rig is embedded in the log)
    sa.Column("rig_sha256", sa.String(64), nullable=False, server_default=""),
    sa.UniqueConstraint("log_id", "rigid_version", name="uq_analyses_log_version"),
)

parameters = sa.Table(
    "parameters", metadata,
    sa.Column("id", sa.Integer, primary_key=True),
    sa.Column("analysis_id", sa.Integer, sa.ForeignKey("analyses.id", ondelete="CASCADE"), nullable=False),
    sa.Column("name", sa.String(80), nullable=False),
    sa.Column("value", sa.Double, nullable=True),
    sa.Column("std", sa.Double, nullable=True),
    sa.Column("unit", sa.String(32), nullable=False),
    sa.Column("reason", sa.Text, nullable=False, server_default=""),
    sa.UniqueConstraint("analysis_id", "name", name="uq_parameters_analysis_name"),
)

modes = sa.Table(
    "modes", metadata,
    sa.Column("id", sa.Integer, primary_key=True),
    sa.Column("analysis_id", sa.Integer, sa.ForeignKey("analyses.id", ondelete="CASCADE"), nullable=False),
    sa.Column("kind", sa.String(16), nullable=False),  # mechanical | integrated
    sa.Column("idx", sa.Integer, nullable=False),  # 1, 2, ...
    sa.Column("dof", sa.String(16), nullable=False),
    sa.Column("freq_hz", sa.Double, nullable=True),
    sa.Column("freq_std_hz", sa.Double, nullable=True),
    sa.Column("damping_ratio", sa.Double, nullable=True),
    sa.Column("reason", sa.Text, nullable=False, server_default=""),
    sa.UniqueConstraint("analysis_id", "kind", "idx", name="uq_modes_analysis_kind_idx"),
)

bands = sa.Table(
    "bands", metadata,
    sa.Column("id", sa.Integer, primary_key=True),
    sa.Column("analysis_id", sa.Integer, sa.ForeignKey("analyses.id", ondelete="CASCADE"), nullable=False),
    sa.Column("seq", sa.Integer, nullable=False),
    sa.Column("kind", sa.String(32), nullable=False),
    sa.Column("severity", sa.String(16), nullable=False),
    sa.Column("f_lo_hz", sa.Double, nullable=True),
    sa.Column("f_hi_hz", sa.Double, nullable=True),
    sa.Column("side", sa.String(16), nullable=False, server_default=""),
    sa.Column("detail", sa.Text, nullable=False, server_default="{}"),  # JSON: the report's band
    sa.UniqueConstraint("analysis_id", "seq", name="uq_bands_analysis_seq"),
)

flags = sa.Table(
    "flags", metadata,
    sa.Column("id", sa.Integer, primary_key=True),
    sa.Column("analysis_id", sa.Integer, sa.ForeignKey("analyses.id", ondelete="CASCADE"), nullable=False),
    sa.Column("seq", sa.Integer, nullable=False),
    sa.Column("kind", sa.String(32), nullable=False),  # warning | health
    sa.Column("message", sa.Text, nullable=False),
    sa.UniqueConstraint("analysis_id", "seq", name="uq_flags_analysis_seq"),
)

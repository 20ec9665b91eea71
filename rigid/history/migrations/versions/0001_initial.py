"""initial schema: rigs, logs, analyses, parameters, modes, bands, flags

Revision ID: 0001
Revises:
"""

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "rigs",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("name", sa.String(200), nullable=False, unique=True),
        sa.Column("limits", sa.Text, nullable=False, server_default="{}"),
    )
    op.create_table(
        "logs",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("sha256", sa.String(64), nullable=False, unique=True),
        sa.Column("rig_id", sa.Integer, sa.ForeignKey("rigs.id"), nullable=True),
        sa.Column("path", sa.Text, nullable=False),
        sa.Column("format", sa.String(16), nullable=False),
        sa.Column("start_time", sa.String(40), nullable=False),
        sa.Column("start_epoch_s", sa.Double, nullable=True),
        sa.Column("start_time_from", sa.String(16), nullable=False),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("error", sa.Text, nullable=False, server_default=""),
    )
    op.create_table(
        "analyses",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("log_id", sa.Integer, sa.ForeignKey("logs.id", ondelete="CASCADE"), nullable=False),
        sa.Column("rigid_version", sa.String(40), nullable=False),
        sa.Column("analysed_at", sa.String(40), nullable=False),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("error", sa.Text, nullable=False, server_default=""),
        sa.Column("verdict", sa.Text, nullable=False, server_default=""),
        sa.Column("seconds", sa.Double, nullable=True),
        sa.Column("timings", sa.Text, nullable=False, server_default="{}"),
        sa.Column("report_json", sa.Text, nullable=False, server_default=""),
        sa.Column("report_html", sa.Text, nullable=False, server_default=""),
        sa.UniqueConstraint("log_id", "rigid_version", name="uq_analyses_log_version"),
    )
    op.create_table(
        "parameters",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("analysis_id", sa.Integer, sa.ForeignKey("analyses.id", ondelete="CASCADE"), nullable=False),
        sa.Column("name", sa.String(80), nullable=False),
        sa.Column("value", sa.Double, nullable=True),
        sa.Column("std", sa.Double, nullable=True),
        sa.Column("unit", sa.String(32), nullable=False),
        sa.Column("reason", sa.Text, nullable=False, server_default=""),
        sa.UniqueConstraint("analysis_id", "name", name="uq_parameters_analysis_name"),
    )
    op.create_table(
        "modes",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("analysis_id", sa.Integer, sa.ForeignKey("analyses.id", ondelete="CASCADE"), nullable=False),
        sa.Column("kind", sa.String(16), nullable=False),
        sa.Column("idx", sa.Integer, nullable=False),
        sa.Column("dof", sa.String(16), nullable=False),
        sa.Column("freq_hz", sa.Double, nullable=True),
        sa.Column("freq_std_hz", sa.Double, nullable=True),
        sa.Column("damping_ratio", sa.Double, nullable=True),
        sa.Column("reason", sa.Text, nullable=False, server_default=""),
        sa.UniqueConstraint("analysis_id", "kind", "idx", name="uq_modes_analysis_kind_idx"),
    )
    op.create_table(
        "bands",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("analysis_id", sa.Integer, sa.ForeignKey("analyses.id", ondelete="CASCADE"), nullable=False),
        sa.Column("seq", sa.Integer, nullable=False),
        sa.Column("kind", sa.String(32), nullable=False),
        sa.Column("severity", sa.String(16), nullable=False),
        sa.Column("f_lo_hz", sa.Double, nullable=True),
        sa.Column("f_hi_hz", sa.Double, nullable=True),
        sa.Column("side", sa.String(16), nullable=False, server_default=""),
        sa.Column("detail", sa.Text, nullable=False, server_default="{}"),
        sa.UniqueConstraint("analysis_id", "seq", name="uq_bands_analysis_seq"),
    )
    op.create_table(
        "flags",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("analysis_id", sa.Integer, sa.ForeignKey("analyses.id", ondelete="CASCADE"), nullable=False),
        sa.Column("seq", sa.Integer, nullable=False),
        sa.Column("kind", sa.String(32), nullable=False),
        sa.Column("message", sa.Text, nullable=False),
        sa.UniqueConstraint("analysis_id", "seq", name="uq_flags_analysis_seq"),
    )


def downgrade() -> None:
    for name in ("flags", "bands", "modes", "parameters", "analyses", "logs", "rigs"):
        op.drop_table(name)

"""a log's identity includes its rig file; start times in UTC with the source's offset

- ``analyses.rig_sha256``: the SHA-256 of the rig file an analysis used ("" for the analyses
  recorded before: a batch re-analyses those logs once, since their rig file is not known).
- ``logs.start_utc_offset``: the UTC offset the source gave; ``logs.start_time`` is rewritten in
  UTC, and ``start_epoch_s`` of a time stored without an offset (read in the machine's local
  time before) recomputed as UTC.

Revision ID: 0002
Revises: 0001
"""

import datetime as dt

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def _utc(iso: str) -> tuple[str, str, float | None] | None:
    """``(utc_iso, offset, epoch_s)`` of a stored start time, None when it is not a time."""
    try:
        t = dt.datetime.fromisoformat(iso)
    except ValueError:
        return None
    offset = ""
    if t.tzinfo is None:
        t = t.replace(tzinfo=dt.timezone.utc)
    else:
        off = t.utcoffset() or dt.timedelta(0)
        minutes = int(off.total_seconds() // 60)
        offset = f"{'+' if minutes >= 0 else '-'}{abs(minutes) // 60:02d}:{abs(minutes) % 60:02d}"
    try:
        u = t.astimezone(dt.timezone.utc)
    except OverflowError:  # year 1 with a positive offset: keep the text as it was
        return iso, offset, None
    return u.isoformat(), offset, u.timestamp()


def upgrade() -> None:
    with op.batch_alter_table("analyses") as b:
        b.add_column(sa.Column("rig_sha256", sa.String(64), nullable=False, server_default=""))
    with op.batch_alter_table("logs") as b:
        b.add_column(sa.Column("start_utc_offset", sa.String(6), nullable=False, server_default=""))
    logs = sa.table("logs", sa.column("id", sa.Integer), sa.column("start_time", sa.String),
                    sa.column("start_epoch_s", sa.Double), sa.column("start_utc_offset", sa.String))
    conn = op.get_bind()
    for row in conn.execute(sa.select(logs.c.id, logs.c.start_time)).all():
        got = _utc(row.start_time or "")
        if got is not None:
            conn.execute(sa.update(logs).where(logs.c.id == row.id)
                         .values(start_time=got[0], start_utc_offset=got[1], start_epoch_s=got[2]))


def downgrade() -> None:
    with op.batch_alter_table("logs") as b:
        b.drop_column("start_utc_offset")
    with op.batch_alter_table("analyses") as b:
        b.drop_column("rig_sha256")

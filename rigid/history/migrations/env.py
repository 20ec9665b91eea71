"""Alembic environment of the history database (run in code by :mod:`rigid.history.store`)."""

from __future__ import annotations

from alembic import context

from rigid.history.schema import metadata


def _run() -> None:
    connection = context.config.attributes.get("connection")
    if connection is None:  # `alembic` command line with sqlalchemy.url set in the config
        import sqlalchemy as sa
        from alembic.util.exc import CommandError

        url = context.config.get_main_option("sqlalchemy.url")
        if url is None:
            raise CommandError("no database to migrate: set sqlalchemy.url in the alembic config")
        engine = sa.create_engine(url)
        with engine.begin() as conn:
            context.configure(connection=conn, target_metadata=metadata, render_as_batch=True)
            with context.begin_transaction():
                context.run_migrations()
        engine.dispose()
        return
    context.configure(connection=connection, target_metadata=metadata, render_as_batch=True)
    with context.begin_transaction():
        context.run_migrations()


_run()

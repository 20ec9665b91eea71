#!/usr/bin/env bash
# A throwaway PostgreSQL server for tests/history (source it: it exports RIGID_TEST_POSTGRES_URL).
# Idempotent: installs postgresql with apt-get when absent, reuses a server already running on
# the port, else initialises a cluster in a temporary folder (trust auth, 127.0.0.1 only).
PGPORT="${RIGID_PG_PORT:-55432}"
PGROOT="${RIGID_PG_DIR:-/tmp/rigid-ci-postgres}"
if ! ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; then
    apt-get update -q && apt-get install -y -q postgresql
fi
PGBIN="$(ls -d /usr/lib/postgresql/*/bin | sort -V | tail -n 1)"
as_pg() {
    if [ "$(id -u)" = "0" ]; then su postgres -s /bin/sh -c "$*"; else sh -c "$*"; fi
}
if ! "$PGBIN/pg_isready" -q -h 127.0.0.1 -p "$PGPORT"; then
    mkdir -p "$PGROOT"
    if [ "$(id -u)" = "0" ]; then chown postgres "$PGROOT"; fi
    if [ ! -f "$PGROOT/data/PG_VERSION" ]; then
        as_pg "'$PGBIN/initdb' -D '$PGROOT/data' -A trust -U postgres >'$PGROOT/initdb.log' 2>&1"
    fi
    as_pg "'$PGBIN/pg_ctl' -D '$PGROOT/data' -l '$PGROOT/server.log' -w -o \"-p $PGPORT -k $PGROOT -c listen_addresses=127.0.0.1\" start >/dev/null"
fi
export RIGID_TEST_POSTGRES_URL="postgresql+psycopg://postgres@127.0.0.1:$PGPORT/postgres"

#!/bin/sh
# Initialize PGDATA at the first start (the user meshd owns the cluster; the database meshd;
# connections from the compose network are trusted: the database publishes no port), then
# run the server in the foreground. SIGINT (the image's STOPSIGNAL) is a fast shutdown.
set -eu
BIN=/usr/lib/postgresql/15/bin
if [ ! -s "$PGDATA/PG_VERSION" ]; then
    "$BIN/initdb" -D "$PGDATA" -U meshd -A trust
    printf 'host all all 0.0.0.0/0 trust\nhost all all ::/0 trust\n' >> "$PGDATA/pg_hba.conf"
    echo "CREATE DATABASE meshd;" | "$BIN/postgres" --single -D "$PGDATA" postgres >/dev/null
fi
exec "$BIN/postgres" -D "$PGDATA" -c listen_addresses='*' -c unix_socket_directories=/tmp

# The cluster profile's database (docker/compose.yaml --profile cluster): Debian's
# PostgreSQL 15, its data in the volume at PGDATA, initialized at the first start by
# db-entrypoint.sh (the user meshd and its database meshd, trusted from the compose network).
FROM debian:bookworm-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends postgresql-15 \
 && rm -rf /var/lib/apt/lists/* \
 && mkdir -p /var/lib/postgresql/data \
 && chown postgres:postgres /var/lib/postgresql/data \
 && chmod 700 /var/lib/postgresql/data
COPY db-entrypoint.sh /usr/local/bin/db-entrypoint.sh
USER postgres
ENV PGDATA=/var/lib/postgresql/data
EXPOSE 5432
HEALTHCHECK --interval=2s --timeout=3s --retries=30 \
  CMD /usr/lib/postgresql/15/bin/pg_isready -h 127.0.0.1 -U meshd -d meshd || exit 1
STOPSIGNAL SIGINT
ENTRYPOINT ["/bin/sh", "/usr/local/bin/db-entrypoint.sh"]

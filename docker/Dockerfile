# meshd in a container: `docker compose -f docker/compose.yaml up` (or podman, see
# docs/container.md). Build context: the repository root (.dockerignore keeps it to the
# sources). Three stages:
#   web      Debian's Node.js bundles the web viewer (clients/web, `npm ci` from its lock file)
#   build    the C build, with exactly the packages `tools/deps.sh build` lists
#   runtime  bookworm-slim with only the shared libraries meshd links (`tools/deps.sh --list
#            runtime`, checked against ldd by tests/container/ldd_check.sh) and curl for the
#            health check; a non-root user; the viewer in /usr/local/share/meshd/web
#
# A proxy that re-signs TLS: pass its CA certificates (PEM) as the optional build secret
# `npm_ca` (docker build --secret id=npm_ca,src=FILE); npm ci trusts them too.

FROM debian:bookworm-slim AS web
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends nodejs npm ca-certificates \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src/clients/web
COPY clients/web/package.json clients/web/package-lock.json ./
RUN --mount=type=secret,id=npm_ca \
    if [ -s /run/secrets/npm_ca ]; then export NODE_EXTRA_CA_CERTS=/run/secrets/npm_ca; fi; \
    npm ci --no-audit --no-fund --loglevel=error \
 && npm ls esbuild three >/dev/null
COPY clients/web/build.mjs ./
COPY clients/web/src ./src
RUN node build.mjs /out/web

FROM debian:bookworm-slim AS build
WORKDIR /src
COPY tools/deps.sh tools/deps.sh
RUN apt-get update && MESHD_DEPS=build sh tools/deps.sh && rm -rf /var/lib/apt/lists/*
COPY Makefile ./
COPY proto proto
COPY engine engine
COPY server server
RUN MESHD_DEPS=build make -j"$(nproc)" build/meshd && strip build/meshd && build/meshd version

FROM debian:bookworm-slim AS runtime
COPY tools/deps.sh /tmp/deps.sh
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      $(sh /tmp/deps.sh --list runtime) curl \
 && rm -rf /var/lib/apt/lists/* /tmp/deps.sh \
 && useradd --system --uid 10001 --user-group --home-dir /var/lib/meshd --shell /usr/sbin/nologin meshd \
 && mkdir -p /var/lib/meshd/data \
 && chown -R meshd:meshd /var/lib/meshd
COPY --from=build /src/build/meshd /usr/local/bin/meshd
COPY --from=web /out/web /usr/local/share/meshd/web
USER meshd
WORKDIR /var/lib/meshd
ENV MESHD_LISTEN=0.0.0.0:8080
EXPOSE 8080
# ready = accepting work (503 while draining or with the queue full); the port follows
# MESHD_LISTEN when it is changed at run time
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
  CMD curl -fsS -o /dev/null "http://127.0.0.1:${MESHD_LISTEN##*:}/v1/ready" || exit 1
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/meshd"]
CMD ["serve"]

#!/bin/sh
# The container test (`make container-test`, run by CI): build docker/Dockerfile with
# Debian's podman, start the image, and run the curl workflow against it.
#
#  1. the ldd check (ldd_check.sh): the runtime stage has every library build/meshd needs;
#  2. the base image `debian:bookworm-slim`, made locally when podman does not have it:
#     `debootstrap --variant=minbase bookworm` from this machine's Debian mirror, imported
#     with `podman import` (cached in $MESHD_CONTAINER_CACHE, default
#     /var/cache/meshd-container, so the Dockerfile keeps its ordinary FROM);
#  3. `podman build --format docker --pull=never --network host` (docker format keeps the
#     HEALTHCHECK, which OCI images drop; the apt and npm steps need the network);
#  4. the container on a free loopback port (host network, MESHD_LISTEN), with a named
#     volume for the data directory: health check, non-root user, no library missing, the
#     viewer at /, the curl workflow (clients/curl: upload, job with polling, one-shot
#     process, every output format), the data surviving a restart, SIGTERM exiting 0.
#
# podman runs with docker/containers.conf (runc, cgroupfs, no default ulimits).
# Closes with "container: N passed, N failed". The image (meshd:test) and the build stages
# (meshd-cache:web, meshd-cache:build) stay tagged as the next run's layer cache, older
# layers are pruned; MESHD_CONTAINER_CLEAN=1 removes them all at the end.
set -u
cd "$(dirname "$0")/../.."
ROOT=$(pwd)
MESHD=${MESHD:-build/meshd}
CACHE=${MESHD_CONTAINER_CACHE:-/var/cache/meshd-container}
IMAGE=meshd:test
NAME=meshd-test-$$
VOLUME=meshd-test-data-$$
# a real mesh where ../shared is beside the checkout, else the project's own octahedron (a
# user's machine has no ../shared: the workflow must still run there)
MESH=${MESH:-$ROOT/../shared/meshes/spot.obj}
[ -f "$MESH" ] || MESH=$ROOT/tests/data/octahedron.obj
export CONTAINERS_CONF="$ROOT/docker/containers.conf"
passed=0
failed=0
ok() { passed=$((passed + 1)); echo "ok   $1"; }
bad() { failed=$((failed + 1)); echo "FAIL $1"; }
check() { # check NAME COMMAND...: ok when the command succeeds
    name=$1
    shift
    if "$@" >/dev/null 2>&1; then ok "$name"; else bad "$name"; fi
}
finish() {
    echo "container: $passed passed, $failed failed"
    [ "$failed" -eq 0 ]
    exit $?
}
now() { date +%s; }
t_start=$(now)

podman() { command podman --runtime runc --cgroup-manager cgroupfs "$@"; }

cleanup() {
    podman rm -f -t 5 "$NAME" >/dev/null 2>&1
    podman volume rm -f "$VOLUME" >/dev/null 2>&1
    if [ "${MESHD_CONTAINER_CLEAN:-0}" = 1 ]; then
        podman rmi -f "$IMAGE" meshd-cache:web meshd-cache:build >/dev/null 2>&1
        podman image prune -f >/dev/null 2>&1
    fi
    rm -rf "$tmp"
}
tmp=$(mktemp -d /tmp/meshd-container.XXXXXX)
mkdir -p "$CACHE"
trap cleanup EXIT
trap 'exit 130' INT TERM

sh tools/deps.sh container || { bad "install podman, runc, debootstrap"; finish; }

echo "== ldd check"
if sh tests/container/ldd_check.sh "$MESHD"; then ok "ldd check"; else bad "ldd check"; fi

# -- the base image ----------------------------------------------------------------------
mirror() { # this machine's Debian mirror (deb822 or one-line sources), else deb.debian.org
    m=$(cat /etc/apt/sources.list.d/*.sources /etc/apt/sources.list.d/*.list /etc/apt/sources.list 2>/dev/null |
        sed -n 's/^URIs: *\(http[^ ]*\/debian\/\{0,1\}\) *$/\1/p; s/^deb  *\(http[^ ]*\/debian\/\{0,1\}\)  *bookworm .*/\1/p' |
        head -n 1)
    echo "${m:-http://deb.debian.org/debian}"
}
echo "== base image"
t0=$(now)
if podman image exists debian:bookworm-slim; then
    ok "base image debian:bookworm-slim present"
else
    tarball=$CACHE/bookworm-minbase.tar
    if [ ! -s "$tarball" ]; then
        rm -rf "$CACHE/rootfs"
        echo "debootstrap --variant=minbase bookworm from $(mirror)"
        if debootstrap --variant=minbase bookworm "$CACHE/rootfs" "$(mirror)" >"$CACHE/debootstrap.log" 2>&1 &&
            rm -rf "$CACHE/rootfs/var/cache/apt/archives/"*.deb "$CACHE/rootfs/var/lib/apt/lists/"* &&
            tar -C "$CACHE/rootfs" -c . >"$tarball.tmp" && mv "$tarball.tmp" "$tarball"; then
            rm -rf "$CACHE/rootfs"
        else
            tail -20 "$CACHE/debootstrap.log"
            bad "debootstrap bookworm"
            finish
        fi
    fi
    if podman import --change 'CMD ["bash"]' "$tarball" debian:bookworm-slim >"$tmp/import.log" 2>&1; then
        ok "base image imported ($(($(now) - t0)) s)"
    else
        cat "$tmp/import.log"
        bad "podman import"
        finish
    fi
fi

# -- build -----------------------------------------------------------------------------------
echo "== podman build"
t0=$(now)
secret=""
# a proxy that re-signs TLS for npm: the machine's extra CA certificates, as the build secret
if ls /usr/local/share/ca-certificates/*.crt >/dev/null 2>&1; then
    cat /usr/local/share/ca-certificates/*.crt >"$tmp/npm_ca.pem"
    secret="--secret id=npm_ca,src=$tmp/npm_ca.pem"
fi
build() {
    # shellcheck disable=SC2086
    podman build --format docker --pull=never --network host --jobs 2 $secret -f docker/Dockerfile "$@" .
}
if build -t "$IMAGE" >"$CACHE/build.log" 2>&1; then
    ok "podman build ($(($(now) - t0)) s)"
    # keep the build stages tagged (all cached: a second or two), drop older layers
    build --target web -t meshd-cache:web >/dev/null 2>&1
    build --target build -t meshd-cache:build >/dev/null 2>&1
    podman image prune -f >/dev/null 2>&1
else
    tail -40 "$CACHE/build.log"
    bad "podman build"
    finish
fi
size=$(podman image inspect --format '{{.Size}}' "$IMAGE" 2>/dev/null || echo 0)
echo "     image size: $((size / 1000000)) MB"
inspect() { podman image inspect --format "$1" "$IMAGE" 2>/dev/null; }
expect() { # expect NAME TEXT PATTERN: ok when TEXT matches the grep pattern
    if printf '%s' "$2" | grep -q -- "$3"; then ok "$1"; else bad "$1 (got: $2)"; fi
}
expect "image: runs as the user meshd" "$(inspect '{{.Config.User}}')" '^meshd$'
expect "image: EXPOSE 8080" "$(inspect '{{json .Config.ExposedPorts}}')" '8080/tcp'
expect "image: MESHD_LISTEN=0.0.0.0:8080" "$(inspect '{{json .Config.Env}}')" 'MESHD_LISTEN=0.0.0.0:8080'
expect "image: HEALTHCHECK on /v1/ready" "$(inspect '{{json .Config.Healthcheck}}')" '/v1/ready'

# -- run --------------------------------------------------------------------------------------
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
URL=http://127.0.0.1:$port
start() {
    podman run -d --name "$NAME" --network host -e MESHD_LISTEN="127.0.0.1:$port" \
        -e MESHD_DATA_DIR=/var/lib/meshd/data -e MESHD_WORKERS=2 \
        -v "$VOLUME:/var/lib/meshd/data" "$IMAGE" >/dev/null 2>"$tmp/run.err" ||
        { cat "$tmp/run.err"; return 1; }
    # (without systemd, podman logs that it cannot set a timer for the health check: the
    # check itself still runs, with `podman healthcheck run`)
}
wait_ready() {
    i=0
    while ! curl -fsS -o /dev/null "$URL/v1/ready" 2>/dev/null; do
        i=$((i + 1))
        [ $i -gt 100 ] && return 1
        sleep 0.1
    done
}
echo "== run"
podman volume create "$VOLUME" >/dev/null
if start && wait_ready; then ok "the container starts and is ready"; else
    podman logs "$NAME" 2>&1 | tail -20
    bad "the container starts"
    finish
fi
check "the health check passes (podman healthcheck run)" podman healthcheck run "$NAME"
expect "podman reports the container healthy" "$(podman inspect --format '{{.State.Health.Status}}' "$NAME" 2>/dev/null)" '^healthy$'
expect "runs as uid 10001, not root" "$(podman exec "$NAME" id -u)" '^10001$'
libs=$(podman exec "$NAME" ldd /usr/local/bin/meshd 2>&1)
if [ -n "$libs" ] && ! printf '%s' "$libs" | grep -q 'not found'; then ok "no shared library missing in the image (ldd)"
else bad "libraries missing in the image: $(printf '%s' "$libs" | grep 'not found' | tr '\n' ' ')"; fi
curl -fsS -o "$tmp/index.html" -D "$tmp/index.h" "$URL/"
check "the web viewer is served at /" sh -c "grep -qi 'content-type: text/html' '$tmp/index.h' && grep -q 'app.js' '$tmp/index.html'"
check "the viewer's bundle is served" sh -c "curl -fsS '$URL/app.js' | head -c 100000 | grep -q WebGL"

echo "== curl workflow"
export MESHD_URL=$URL MESHD_POLL=0.2
mesh=$(clients/curl/upload.sh "$MESH" 2>"$tmp/err") && [ -n "$mesh" ] && ok "upload.sh: mesh $mesh" ||
    { cat "$tmp/err"; bad "upload.sh"; }
for fmt in ply obj json; do
    if clients/curl/job.sh "$MESH" curvature "$tmp/spot-curvature.$fmt" method=cotan 2>"$tmp/err" &&
        [ -s "$tmp/spot-curvature.$fmt" ]; then ok "job.sh curvature -> .$fmt"; else cat "$tmp/err"; bad "job.sh .$fmt"; fi
done
check "the .ply result has the curvature fields" grep -aq "property float mean_curvature" "$tmp/spot-curvature.ply"
if clients/curl/process.sh "$MESH" smooth "$tmp/spot-smooth.obj" method=taubin iterations=5 2>"$tmp/err" &&
    grep -q '^v ' "$tmp/spot-smooth.obj"; then ok "process.sh smooth -> .obj"; else cat "$tmp/err"; bad "process.sh smooth"; fi
code=$(curl -s -o "$tmp/problem" -w '%{http_code}' -H 'Content-Type: application/json' \
    -d "{\"mesh\": \"$mesh\", \"operation\": \"curvature\", \"params\": {\"fit_rings\": 9}}" "$URL/v1/jobs")
check "a bad parameter is a 400 problem" sh -c "[ $code = 400 ] && grep -q invalid-parameter '$tmp/problem'"

echo "== restart keeps the data (volume for --data-dir)"
t0=$(now)
podman stop -t 35 "$NAME" >/dev/null 2>&1
status=$(podman inspect --format '{{.State.ExitCode}}' "$NAME" 2>/dev/null)
check "SIGTERM: the daemon drains and exits 0 ($(($(now) - t0)) s)" sh -c "[ '$status' = 0 ]"
podman rm "$NAME" >/dev/null 2>&1
if start && wait_ready; then
    check "the uploaded mesh is still there after a restart" curl -fsS -o /dev/null "$URL/v1/meshes/$mesh"
else
    bad "the container restarts"
fi
echo "     container test: $(($(now) - t_start)) s"
finish

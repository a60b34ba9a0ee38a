#!/bin/sh
# Install the Debian packages meshd needs to build and test, when they are missing.
# Runs apt-get through sudo when not root. Quiet and fast when everything is there.
#
#   tools/deps.sh             build + test packages, Node.js/npm, and `npm ci` in clients/web,
#                             clients/js and proto when their node_modules is missing (what
#                             `make deps` runs)
#   tools/deps.sh build       only what compiles meshd (the Dockerfile's build stage)
#   tools/deps.sh container   podman, runc, debootstrap (tests/container/run.sh)
#   tools/deps.sh bench       the anchors of `make bench` (CGAL over Eigen: header-only)
#   tools/deps.sh --list SET  print a set (build, test, container, bench, runtime) and install nothing
# Without an argument, MESHD_DEPS names the set (the Dockerfile runs `MESHD_DEPS=build make`).
#
# RUNTIME is what the built binary needs at run time: the Dockerfile's runtime stage
# installs it, and tests/container/ldd_check.sh checks it against `ldd build/meshd`.
set -eu

BUILD="gcc g++ make pkg-config libsuitesparse-dev libopenblas-dev libcjson-dev
libmicrohttpd-dev libdraco-dev"
TEST="clang libclang-rt-14-dev python3 curl wrk libcmocka-dev chromium draco"
CONTAINER="podman runc debootstrap"
BENCH="libcgal-dev libeigen3-dev libgmp-dev libmpfr-dev"
RUNTIME="libc6 libgcc-s1 libstdc++6 libcholmod3 libspqr2 libumfpack5 libsuitesparseconfig5
libopenblas0-pthread libmicrohttpd12 libcjson1 libdraco7"

set_of() {
    case "$1" in
        build) echo "$BUILD" ;;
        test) echo "$TEST" ;;
        container) echo "$CONTAINER" ;;
        bench) echo "$BENCH" ;;
        runtime) echo "$RUNTIME" ;;
        *) echo "deps: unknown set '$1' (build, test, container, bench, runtime)" >&2; exit 2 ;;
    esac
}

[ $# -eq 0 ] && [ -n "${MESHD_DEPS:-}" ] && set -- "$MESHD_DEPS"
if [ "${1:-}" = "--list" ]; then
    set_of "${2:?deps: --list needs a set}" | tr '\n' ' ' | sed 's/ *$/\n/'
    exit 0
fi

case "${1:-all}" in
    all) PACKAGES="$BUILD $TEST" ;;
    *) PACKAGES=$(set_of "$1") ;;
esac
# Node.js and npm for the web viewer: Debian's, unless a node is already there (e.g. from
# NodeSource, whose nodejs package carries its own npm and conflicts with Debian's)
if [ "${1:-all}" = all ] && ! command -v npm >/dev/null 2>&1; then
    PACKAGES="$PACKAGES nodejs npm"
fi

SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
missing=""
for p in $PACKAGES; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done
if [ -n "$missing" ]; then
    echo "deps: installing$missing" >&2
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    # shellcheck disable=SC2086
    $SUDO apt-get install -y -qq --no-install-recommends $missing
fi

# the web viewer's npm packages (three, esbuild, playwright-core), from its lock file
web="$(dirname "$0")/../clients/web"
if [ "${1:-all}" = all ] && [ -f "$web/package-lock.json" ] && [ ! -d "$web/node_modules" ]; then
    echo "deps: npm ci in clients/web" >&2
    (cd "$web" && npm ci --no-audit --no-fund --loglevel=error)
fi
# the contract's linter (@redocly/cli, for make test), from its lock file
proto="$(dirname "$0")/../proto"
if [ "${1:-all}" = all ] && [ -f "$proto/package-lock.json" ] && [ ! -d "$proto/node_modules" ]; then
    echo "deps: npm ci in proto" >&2
    (cd "$proto" && npm ci --no-audit --no-fund --loglevel=error)
fi
# the JS client's npm packages (draco3d, for its Draco interop test), from its lock file
js="$(dirname "$0")/../clients/js"
if [ "${1:-all}" = all ] && [ -f "$js/package-lock.json" ] && [ ! -d "$js/node_modules" ]; then
    echo "deps: npm ci in clients/js" >&2
    (cd "$js" && npm ci --no-audit --no-fund --loglevel=error)
fi

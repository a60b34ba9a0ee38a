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
libmicrohttpd-dev libdraco-dev libpq-dev"
TEST="clang libclang-rt-14-dev python3 python3-venv curl wrk libcmocka-dev chromium draco postgresql-15"
CONTAINER="podman runc debootstrap"
BENCH="libcgal-dev libeigen3-dev libgmp-dev libmpfr-dev libopenmesh-dev"
RUNTIME="libc6 libgcc-s1 libstdc++6 libcholmod3 libspqr2 libumfpack5 libsuitesparseconfig5
libopenblas0-pthread libmicrohttpd12 libcjson1 libdraco7 libpq5"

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

# npm packages from their lock files, installed when node_modules is missing or older than
# the lock (a pull that changed the lock): the web viewer's (three, esbuild, playwright-core,
# gltf-validator), the contract's linter (@redocly/cli), the JS client's (draco3d)
deps_set=${1:-all}
npm_ci() { # DIR
    [ "$deps_set" = all ] && [ -f "$1/package-lock.json" ] || return 0
    if [ ! -f "$1/node_modules/.package-lock.json" ] || [ "$1/package-lock.json" -nt "$1/node_modules/.package-lock.json" ]; then
        echo "deps: npm ci in $1" >&2
        (cd "$1" && npm ci --no-audit --no-fund --loglevel=error)
    fi
}
here="$(dirname "$0")/.."
npm_ci "$here/clients/web"
npm_ci "$here/proto"
npm_ci "$here/clients/js"

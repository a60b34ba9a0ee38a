#!/bin/sh
# Install the Debian packages meshd needs to build and test, when they are missing.
# Runs apt-get through sudo when not root. Quiet and fast when everything is there.
set -eu

PACKAGES="gcc g++ make pkg-config clang libclang-rt-14-dev python3 curl wrk
libsuitesparse-dev libopenblas-dev libcjson-dev libmicrohttpd-dev libdraco-dev
libcmocka-dev"

missing=""
for p in $PACKAGES; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done
[ -z "$missing" ] && exit 0

echo "deps: installing$missing" >&2
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends $missing

#!/bin/sh
# make bench: the engine benchmark on ../shared/meshes (skips what is missing), then the
# many-components benchmark (generated meshes).
set -eu
BUILD=${1:-build}
MESHES=${MESHD_SHARED_MESHES:-../shared/meshes}
if [ ! -d "$MESHES" ]; then
    echo "bench: $MESHES not found (../shared/meshes is absent); nothing to measure"
    exit 0
fi
"$BUILD/bench/bench_engine" "$MESHES" "$BUILD"
echo
"$BUILD/bench/bench_param" "$MESHES"
echo
"$BUILD/bench/bench_draco" "$MESHES" "$BUILD"
echo
"$BUILD/bench/bench_remesh" "$MESHES"
echo
"$BUILD/bench/bench_geodesic" "$MESHES"
echo
"$BUILD/bench/cgal_heat" "$MESHES"
echo
"$BUILD/bench/bench_pieces" 10000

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
# the speed table: meshd beside CGAL and OpenMesh, operation by operation
"$BUILD/bench/bench_speed" "$MESHES" "$BUILD/bench"
echo
"$BUILD/bench/bench_engine" "$MESHES" "$BUILD"
echo
"$BUILD/bench/bench_param" "$MESHES"
echo
"$BUILD/bench/bench_draco" "$MESHES" "$BUILD"
echo
"$BUILD/bench/bench_remesh" "$MESHES"
echo
# isotropic remeshing beside CGAL's, same settings (the anchor writes its results there)
"$BUILD/bench/bench_isotropic" "$MESHES" "$BUILD/bench/cgal_remesh" "$BUILD/bench"
echo
# simplify, beside OpenMesh's decimater at the same face counts
compare=""
if [ -x "$BUILD/bench/openmesh_decimate" ]; then
    for m in stanford-bunny face fertility armadillo; do
        [ -f "$MESHES/$m.obj" ] || continue
        faces=$(grep -c '^f ' "$MESHES/$m.obj")
        "$BUILD/bench/openmesh_decimate" "$MESHES/$m.obj" $(( (faces + 5) / 10 )) "$BUILD/bench/openmesh-$m.obj"
        compare="$compare --compare $m.obj $BUILD/bench/openmesh-$m.obj"
    done
fi
# shellcheck disable=SC2086
"$BUILD/bench/bench_simplify" "$MESHES" $compare
echo
"$BUILD/bench/bench_geodesic" "$MESHES"
echo
"$BUILD/bench/cgal_heat" "$MESHES"
echo
"$BUILD/bench/bench_pieces" 10000

#!/bin/sh
# Run every unit test binary given as arguments, the include-cycle check of server/, then
# the CLI, openapi, API and static-file suites against $MESHD, then the web viewer's
# end-to-end test and the JS client's suite.
# Prints each suite's output and one closing line "tests: N passed, N failed".
# --unit-only (first argument): the unit test binaries alone (`make test-unit`).
# Run from the project root: the unit tests read tests/data/ by that relative path.
set -u
unit_only=0
if [ "${1:-}" = "--unit-only" ]; then
    unit_only=1
    shift
fi
passed=0
failed=0
log=$(mktemp)
trap 'rm -f "$log"' EXIT

count() { # add the counts of the summary in $log: cmocka's, node:test's, or "N passed, N failed"
    p=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -1)
    f=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -1)
    if [ -z "$p" ]; then
        p=$(sed -n 's/^# pass \([0-9]*\)$/\1/p' "$log" | tail -1)
        f=$(sed -n 's/^# fail \([0-9]*\)$/\1/p' "$log" | tail -1)
    fi
    if [ -z "$p" ]; then
        p=$(sed -n 's/^.*[^0-9]\([0-9][0-9]*\) passed, \([0-9][0-9]*\) failed.*$/\1/p' "$log" | tail -1)
        f=$(sed -n 's/^.*[^0-9]\([0-9][0-9]*\) passed, \([0-9][0-9]*\) failed.*$/\2/p' "$log" | tail -1)
    fi
    passed=$((passed + ${p:-0}))
    failed=$((failed + ${f:-0}))
}

suite() { # LABEL COMMAND...: run a suite into $log, print it and count its summary; a suite
          # that exits non-zero without reporting a failure counts as one
    label=$1
    shift
    echo "== $label"
    "$@" >"$log" 2>&1
    rc=$?
    cat "$log"
    count
    if [ $rc -ne 0 ] && [ "${f:-0}" -eq 0 ]; then
        echo "$label exited with status $rc"
        failed=$((failed + 1))
    fi
}

for t in "$@"; do
    suite "$t" "$t"
done

# no include cycle between the modules of engine/ and server/ (the layers stay layers)
echo "== tools/include_cycles.py engine server"
if python3 tools/include_cycles.py engine server; then
    echo "include cycles: none"
    passed=$((passed + 1))
else
    failed=$((failed + 1))
fi

if [ "$unit_only" -eq 1 ]; then
    echo "tests: $passed passed, $failed failed"
    [ "$failed" -eq 0 ]
    exit
fi

# the suites that talk to build/meshd: CLI, the generated messy meshes, the openapi document,
# the API against a daemon, the cluster (replicas on a throwaway PostgreSQL)
for suite in "tests/cli/test_cli.py $MESHD" "tests/cli/test_draco.py $MESHD" "tests/messy/test_messy.py $MESHD" \
             "tests/geodesic/test_geodesic_exact.py $MESHD" \
             "tests/api/schema.py" \
             "tests/api/openapi_check.py $MESHD" "tests/api/test_api.py $MESHD" \
             "tests/cluster/test_cluster.py $MESHD" \
             "tests/api/test_static.py $MESHD"; do
    # shellcheck disable=SC2086
    suite "$suite" python3 $suite
done

# the Python client as its users install it: pip install ./clients/python into a throwaway
# venv (offline: the build backend is in the tree and needs nothing), then its suite against
# that install and its meshd-client console script
venv=$(mktemp -d "${TMPDIR:-/tmp}/meshd-venv.XXXXXX")
if python3 -m venv "$venv" >"$log" 2>&1 &&
   "$venv/bin/pip" install --no-index --disable-pip-version-check --quiet ./clients/python >>"$log" 2>&1; then
    suite "clients/python: pip install, tests/test_client.py" \
        env MESHD_CLIENT_INSTALLED=1 "$venv/bin/python" clients/python/tests/test_client.py "$MESHD"
else
    echo "== clients/python: pip install"
    cat "$log"
    echo "pip install ./clients/python failed (python3-venv: tools/deps.sh installs it)"
    failed=$((failed + 1))
fi
rm -rf "$venv"

# the web viewer in headless Chromium (skips, counted as such, without chromium or the
# bundle); its screenshot goes beside the binary (`make screenshot` updates the README's)
suite clients/web/test/viewer.test.mjs env MESHD="$MESHD" \
    SCREENSHOT="${SCREENSHOT:-$(dirname "$MESHD")/viewer.png}" node clients/web/test/viewer.test.mjs

# node:test suites, run in their npm directory: the glTF output through the Khronos validator
# and three.js's GLTFLoader; the JS client's suite (npm draco3d for its Draco interop test)
case "$MESHD" in /*) abs_meshd=$MESHD ;; *) abs_meshd=$(pwd)/$MESHD ;; esac
if command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1; then
    suite clients/web/test/gltf.test.mjs env -C clients/web MESHD="$abs_meshd" node --test test/gltf.test.mjs
    suite "clients/js: npm test" env -C clients/js MESHD="$abs_meshd" npm test
else
    echo "== node suites: node/npm not installed (tools/deps.sh installs them)"
    failed=$((failed + 1))
fi

# the contract through a linter (Redocly's recommended rules, npm @redocly/cli from
# proto/package-lock.json): zero errors; its warnings are printed, not counted
echo "== redocly lint proto/openapi.yaml"
if [ -x proto/node_modules/.bin/redocly ]; then
    if REDOCLY_TELEMETRY=off REDOCLY_SUPPRESS_UPDATE_NOTICE=true \
        proto/node_modules/.bin/redocly lint proto/openapi.yaml --format=summary >"$log" 2>&1; then
        grep -E '^(warning|error) |valid|warnings' "$log"
        echo "  ok   redocly lint: no errors"
        passed=$((passed + 1))
    else
        cat "$log"
        echo "  FAIL redocly lint: errors in proto/openapi.yaml"
        failed=$((failed + 1))
    fi
else
    echo "  FAIL proto/node_modules is missing (make deps runs npm ci in proto/)"
    failed=$((failed + 1))
fi

echo "tests: $passed passed, $failed failed"
[ "$failed" -eq 0 ]

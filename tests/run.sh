#!/bin/sh
# Run every unit test binary given as arguments, then the CLI, openapi and API suites
# against $MESHD.
# Prints each suite's output and one closing line "tests: N passed, N failed".
set -u
passed=0
failed=0
log=$(mktemp)
trap 'rm -f "$log"' EXIT

count() { # add the counts of the cmocka-style or plain summary in $log
    p=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -1)
    f=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -1)
    if [ -z "$p" ]; then
        p=$(sed -n 's/^.*[^0-9]\([0-9][0-9]*\) passed, \([0-9][0-9]*\) failed.*$/\1/p' "$log" | tail -1)
        f=$(sed -n 's/^.*[^0-9]\([0-9][0-9]*\) passed, \([0-9][0-9]*\) failed.*$/\2/p' "$log" | tail -1)
    fi
    passed=$((passed + ${p:-0}))
    failed=$((failed + ${f:-0}))
}

for t in "$@"; do
    echo "== $t"
    "$t" >"$log" 2>&1
    rc=$?
    cat "$log"
    count
    if [ $rc -ne 0 ] && ! grep -q 'FAILED' "$log"; then
        echo "$t exited with status $rc"
        failed=$((failed + 1))
    fi
done

# the suites that talk to build/meshd: CLI, the openapi document, the API against a daemon
for suite in "tests/cli/test_cli.py $MESHD" "tests/api/schema.py" \
             "tests/api/openapi_check.py $MESHD" "tests/api/test_api.py $MESHD"; do
    echo "== $suite"
    # shellcheck disable=SC2086
    python3 $suite >"$log" 2>&1
    rc=$?
    cat "$log"
    count
    if [ $rc -ne 0 ] && ! grep -q ' [1-9][0-9]* failed' "$log"; then
        echo "$suite exited with status $rc"
        failed=$((failed + 1))
    fi
done

echo "tests: $passed passed, $failed failed"
[ "$failed" -eq 0 ]

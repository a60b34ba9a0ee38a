#!/usr/bin/env bash
# make bench, after the engine benchmark: HTTP throughput and latency of `meshd serve`.
#
#   bench/http.sh [BUILD_DIR]        (default build; uses BUILD_DIR/meshd)
#
# Starts its own daemon on a free 127.0.0.1 port (--workers 2, a queue no 16 connections can
# fill), measures with wrk at 1, 4 and 16 connections:
#   GET  /v1/jobs/{id}                        a finished job
#   POST /v1/process?operation=curvature      spot.obj, stanford-bunny.obj
# then times `meshd process curvature stanford-bunny.obj out.obj` against one curl POST of
# the same file and prints the ratio HTTP/CLI. See bench/README.md for how to read it.
#
# Environment: MESHD_SHARED_MESHES (default ../shared/meshes), MESHD_BENCH_DURATION (seconds
# per wrk row, 5), MESHD_BENCH_CONNS ("1 4 16"), MESHD_BENCH_RUNS (CLI/curl runs, 9),
# MESHD_BENCH_WORKERS (2), MESHD_BENCH_QUEUE (128); MESHD_BENCH_RAW=FILE appends each row's
# raw wrk figures and the CLI/HTTP times to FILE. Load goes to 127.0.0.1 only.
set -euo pipefail
export LC_ALL=C

BUILD=${1:-build}
MESHES=${MESHD_SHARED_MESHES:-../shared/meshes}
MESHD=${MESHD:-$BUILD/meshd}
DURATION=${MESHD_BENCH_DURATION:-5}
CONNS=${MESHD_BENCH_CONNS:-1 4 16}
RUNS=${MESHD_BENCH_RUNS:-9}
WORKERS=${MESHD_BENCH_WORKERS:-2}
QUEUE=${MESHD_BENCH_QUEUE:-128}
# Results are kept in memory; a short TTL keeps the store bounded under load (each bunny
# request stores ~7.5 MB). It only has to outlive one row: the GET row's job is made anew.
TTL=$((DURATION * 2 + 5))
HERE=$(cd "$(dirname "$0")" && pwd)
SPOT=$MESHES/spot.obj
BUNNY=$MESHES/stanford-bunny.obj

say() { printf '%s\n' "$*"; }
if [ ! -d "$MESHES" ]; then
    say "bench-http: $MESHES not found (set MESHD_SHARED_MESHES); nothing to measure"
    exit 0
fi
if [ ! -x "$MESHD" ]; then
    say "bench-http: $MESHD not built (run make); skipped"
    exit 0
fi
if ! command -v curl >/dev/null; then
    say "bench-http: curl not found (tools/deps.sh installs it); skipped"
    exit 0
fi
HAVE_WRK=1
if ! command -v wrk >/dev/null; then
    say "bench-http: wrk not found (apt-get install wrk); the wrk table is skipped"
    HAVE_WRK=0
fi

TMP=$(mktemp -d "${TMPDIR:-/tmp}/meshd-bench-http.XXXXXX")
PID=""
cleanup() {
    if [ -n "$PID" ] && kill -0 "$PID" 2>/dev/null; then kill -TERM "$PID" 2>/dev/null || true; wait "$PID" 2>/dev/null || true; fi
    rm -rf "$TMP"
}
trap cleanup EXIT

median() { sort -g | awk '{ v[NR] = $1 } END { if (NR) print v[int((NR + 1) / 2)] }'; }
now() { printf '%s\n' "$EPOCHREALTIME"; }

# ---- the daemon ----
BASE=""
start_daemon() { # [EXTRA_FLAGS...]
    local port
    for _ in 1 2 3 4 5; do
        port=$((20000 + RANDOM % 40000))
        # something answers there already: pick another
        if (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then continue; fi
        "$MESHD" serve --listen "127.0.0.1:$port" --workers "$WORKERS" --queue "$QUEUE" \
            --result-ttl "$TTL" "$@" >"$TMP/meshd.log" 2>&1 &
        PID=$!
        for _ in $(seq 50); do
            if curl -sf -o /dev/null "http://127.0.0.1:$port/v1/ready"; then
                BASE="http://127.0.0.1:$port"
                return 0
            fi
            kill -0 "$PID" 2>/dev/null || break
            sleep 0.1
        done
        kill -TERM "$PID" 2>/dev/null || true
        wait "$PID" 2>/dev/null || true
        PID=""
    done
    say "bench-http: the daemon did not start; its log:"
    tail -n 20 "$TMP/meshd.log" || true
    exit 1
}

stop_daemon() {
    local rc=0 hwm
    hwm=$(awk '/^VmHWM/ { printf "%.0f MiB", $2 / 1024 }' "/proc/$PID/status" 2>/dev/null || true)
    kill -TERM "$PID"
    wait "$PID" || rc=$?
    PID=""
    # warnings and errors the daemon logged, by message and detail (a client that went away
    # mid-upload when wrk stopped is logged as a warning too)
    local warns
    warns=$(grep -E 'level=(warn|error)' "$TMP/meshd.log" |
        sed -E 's/^ts=[^ ]+ //; s/ (id|job|mesh|dur_ms)=[^ ]+//g' | sort | uniq -c |
        awk '{ $1 = $1 "x"; print }' | paste -sd';' - || true)
    DAEMON_NOTES="$DAEMON_NOTES
  $(printf '%-34s exit %s%s' "$1" "$rc" "${hwm:+, peak RSS $hwm}")${warns:+; log: $warns}"
    [ "$rc" -eq 0 ] || say "bench-http: the daemon exited $rc after $1 (expected 0 on SIGTERM)"
}
DAEMON_NOTES=""

# Wait until no job is queued or running, so one row's leftovers (requests wrk abandoned when
# its time ran out) do not load the next.
wait_idle() {
    local h=""
    for _ in $(seq 600); do
        h=$(curl -s "$BASE/v1/health" || true)
        case $h in *'"queue_depth":0,'*'"jobs_running":0,'*) return 0 ;; esac
        sleep 0.1
    done
    say "bench-http: the daemon did not go idle in 60 s: $h"
}

# Non-2xx responses the daemon counted, by status: "429=3 500=1", or "".
server_non2xx() {
    curl -s "$BASE/metrics" | awk '
        /^meshd_http_requests_total\{/ && !/status="2/ {
            match($0, /status="[0-9]+"/); s = substr($0, RSTART + 8, RLENGTH - 9); n[s] += $NF }
        END { for (s in n) printf "%s=%d\n", s, n[s] }' | sort
}

# The difference of two server_non2xx snapshots, as "429:3,500:1" or "0". The daemon counts a
# request whose client went away before it was answered as status 0: shown as "abort" (wrk
# drops its connections mid-request when its time is up, so a few of these are expected).
non2xx_delta() {
    awk -F= 'NR == FNR { a[$1] = $2; next }
             { d = $2 - a[$1]; if (d > 0) out = out (out ? "," : "") ($1 == "0" ? "abort" : $1) ":" d }
             END { print out ? out : "0" }' "$1" "$2"
}

post_once() { # URL FILE OUTPUT -> "CODE TIME_S"
    curl -s -o "$3" -w '%{http_code} %{time_total}\n' -H 'Content-Type: model/obj' \
        --data-binary "@$2" "$1"
}

# ---- wrk rows ----
printf_row() { printf '%-38s %5s %9s %9s %9s %7s %7s %8s\n' "$@"; }
FAILED_ROWS=0
wrk_row() { # LABEL CONNS URL [FILE]
    local label=$1 c=$2 url=$3 file=${4:-} t=$(($2 < 2 ? $2 : 2)) out line
    wait_idle
    server_non2xx >"$TMP/before"
    if [ -n "$file" ]; then
        out=$(wrk -t"$t" -c"$c" -d"${DURATION}s" --timeout 30s --latency -s "$HERE/wrk/post.lua" "$url" -- "$file" 2>&1) || true
    else
        out=$(wrk -t"$t" -c"$c" -d"${DURATION}s" --timeout 30s --latency -s "$HERE/wrk/get.lua" "$url" 2>&1) || true
    fi
    server_non2xx >"$TMP/after"
    line=$(printf '%s\n' "$out" | grep '^MESHD_WRK ' || true)
    if [ -z "$line" ]; then
        printf_row "$label" "$c" "(wrk failed)" - - - - -
        printf '%s\n' "$out" | tail -n 5 | sed 's/^/    /'
        FAILED_ROWS=$((FAILED_ROWS + 1))
        return
    fi
    printf '%s\n' "$line" | awk -v label="$label" -v c="$c" -v srv="$(non2xx_delta "$TMP/before" "$TMP/after")" '{
        for (i = 2; i <= NF; i++) { split($i, kv, "="); w[kv[1]] = kv[2] }
        printf "%-38s %5s %9s %9.2f %9.2f %7d %7d %8s\n", label, c, w["rps"], w["p50_us"] / 1000,
               w["p99_us"] / 1000, w["non2xx"], w["connect"] + w["read"] + w["write"] + w["timeout"], srv }'
    if [ -n "${MESHD_BENCH_RAW:-}" ]; then printf '%s|%s|%s\n' "$label" "$c" "$line" >>"$MESHD_BENCH_RAW"; fi
}

# A finished job to GET: the X-Meshd-Job of one /v1/process on spot.obj.
finished_job() {
    curl -s -D "$TMP/hdr" -o /dev/null -H 'Content-Type: model/obj' --data-binary "@$SPOT" \
        "$BASE/v1/process?operation=curvature"
    local id
    id=$(awk 'tolower($1) == "x-meshd-job:" { gsub(/\r/, "", $2); print $2 }' "$TMP/hdr")
    case $(curl -s "$BASE/v1/jobs/$id") in
        *'"status":"succeeded"'*) printf '%s\n' "$id" ;;
        *) say "bench-http: job $id is not succeeded" >&2; return 1 ;;
    esac
}

say "HTTP benchmark: meshd serve --workers $WORKERS --queue $QUEUE, 127.0.0.1, $(nproc) CPUs, load$(uptime | sed 's/.*load average//')"
if [ "$HAVE_WRK" = 1 ]; then
    say "wrk $DURATION s per row, -t min(c,2), latency in ms; non2xx/errors as wrk counts them, srv!2xx from the daemon's /metrics"
    printf_row "request" "conns" "req/s" "p50 ms" "p99 ms" "non2xx" "errors" "srv!2xx"
    for spec in "GET /v1/jobs/{id} (finished)|" "POST /v1/process curvature spot|$SPOT" \
                "POST /v1/process curvature bunny|$BUNNY"; do
        label=${spec%%|*}
        file=${spec#*|}
        if [ -n "$file" ] && [ ! -f "$file" ]; then
            printf_row "$label" "-" "(missing $(basename "$file"))" - - - - -
            continue
        fi
        if [ ! -f "$SPOT" ]; then
            printf_row "$label" "-" "(missing spot.obj)" - - - - -
            continue
        fi
        start_daemon
        # warm up: the first requests pay for page faults and allocator growth
        if [ -n "$file" ]; then post_once "$BASE/v1/process?operation=curvature" "$file" /dev/null >/dev/null; fi
        for c in $CONNS; do
            if [ -n "$file" ]; then
                wrk_row "$label" "$c" "$BASE/v1/process?operation=curvature" "$file"
            else
                # a fresh job each row: the TTL is short
                id=$(finished_job) || { printf_row "$label" "$c" "(no job)" - - - - -; continue; }
                wrk_row "$label" "$c" "$BASE/v1/jobs/$id"
            fi
        done
        wait_idle
        stop_daemon "${label%% (*}"
    done
fi

# ---- CLI against one HTTP round trip, stanford-bunny curvature, OBJ out for both ----
if [ -f "$BUNNY" ]; then
    start_daemon
    # warm both (page cache, allocator), then alternate CLI and HTTP runs so that a change
    # in the machine's load during the runs touches both sides alike
    "$MESHD" process curvature "$BUNNY" "$TMP/cli.obj" >/dev/null
    post_once "$BASE/v1/process?operation=curvature" "$BUNNY" /dev/null >/dev/null
    bad=0
    : >"$TMP/cli_times"
    : >"$TMP/http_times"
    for _ in $(seq "$RUNS"); do
        t0=$(now)
        "$MESHD" process curvature "$BUNNY" "$TMP/cli.obj" >/dev/null
        t1=$(now)
        awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.6f\n", b - a }' >>"$TMP/cli_times"
        read -r code secs < <(post_once "$BASE/v1/process?operation=curvature" "$BUNNY" "$TMP/http.obj")
        [ "$code" = 200 ] || bad=$((bad + 1))
        printf '%s\n' "$secs" >>"$TMP/http_times"
    done
    wait_idle
    stop_daemon "CLI/HTTP"
    if [ -n "${MESHD_BENCH_RAW:-}" ]; then
        printf 'cli|%s\nhttp|%s\n' "$(paste -sd' ' "$TMP/cli_times")" "$(paste -sd' ' "$TMP/http_times")" >>"$MESHD_BENCH_RAW"
    fi
    cli=$(median <"$TMP/cli_times")
    http=$(median <"$TMP/http_times")
    same=$(cmp -s "$TMP/cli.obj" "$TMP/http.obj" && echo "byte-identical" || echo "DIFFERENT")
    say ""
    say "stanford-bunny curvature, median of $RUNS (OBJ out for both; outputs $same):"
    awk -v c="$cli" -v h="$http" -v cmin="$(sort -g "$TMP/cli_times" | head -n1)" \
        -v cmax="$(sort -g "$TMP/cli_times" | tail -n1)" -v hmin="$(sort -g "$TMP/http_times" | head -n1)" \
        -v hmax="$(sort -g "$TMP/http_times" | tail -n1)" 'BEGIN {
        printf "  CLI  meshd process           %8.1f ms  (min %.1f, max %.1f)\n", c * 1000, cmin * 1000, cmax * 1000
        printf "  HTTP POST /v1/process (curl) %8.1f ms  (min %.1f, max %.1f)\n", h * 1000, hmin * 1000, hmax * 1000
        printf "  ratio HTTP/CLI               %8.2f     (target <= 1.3)\n", h / c }'
    [ "$bad" -eq 0 ] || say "  $bad of $RUNS HTTP runs were not 200"
else
    say "bench-http: $BUNNY missing; CLI/HTTP comparison skipped"
fi
# ---- what durability costs: an upload answered after its files and directory are fsync'ed ----
upload_times() { # OUT_FILE
    local code secs
    : >"$1"
    for _ in $(seq "$RUNS"); do
        read -r code secs < <(curl -s -o /dev/null -w '%{http_code} %{time_total}\n' \
            -H 'Content-Type: model/obj' --data-binary "@$BUNNY" "$BASE/v1/meshes")
        [ "$code" = 201 ] || say "bench-http: an upload answered $code"
        printf '%s\n' "$secs" >>"$1"
    done
}
if [ -f "$BUNNY" ]; then
    start_daemon
    upload_times "$TMP/mem_times" && upload_times "$TMP/mem_times"
    stop_daemon "uploads, memory only"
    mkdir -p "$TMP/data"
    start_daemon --data-dir "$TMP/data"
    upload_times "$TMP/dir_times" && upload_times "$TMP/dir_times"
    stop_daemon "uploads, --data-dir (fsync)"
    say ""
    say "POST /v1/meshes stanford-bunny.obj (2.8 MB OBJ, 1.6 MB stored), median of $RUNS (after $RUNS warm-up),"
    say "data dir on $(df -P "$TMP" | awk 'NR == 2 { print $1 }'):"
    awk -v m="$(median <"$TMP/mem_times")" -v d="$(median <"$TMP/dir_times")" 'BEGIN {
        printf "  memory only                  %8.1f ms\n", m * 1000
        printf "  --data-dir, written + fsync  %8.1f ms  (ratio %.2f)\n", d * 1000, d / m }'
fi

say ""
say "daemons (SIGTERM; exit 0 expected):$DAEMON_NOTES"
say "load at end$(uptime | sed 's/.*load average//')"
[ "$FAILED_ROWS" -eq 0 ]

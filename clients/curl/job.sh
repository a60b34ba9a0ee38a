#!/bin/sh
# Run one operation as a job: upload INPUT, POST /v1/jobs, poll the job until it is final,
# download the result mesh in OUTPUT's format.
#   job.sh INPUT OPERATION OUTPUT [NAME=VALUE]...
# INPUT is a mesh file, or the id of a mesh already stored (e.g. an earlier job's result).
# OUTPUT's extension picks the format (.obj .ply .json .drc); "-" writes to stdout in
# $MESHD_FORMAT (default obj). VALUEs that look like numbers, true, false or null are sent as
# JSON numbers/booleans/null, anything else as a string (meshd wants typed parameters).
# Prints "job ID succeeded, result mesh ID" on stderr.
# Environment: MESHD_URL (default http://127.0.0.1:8080), MESHD_TOKEN (optional bearer),
# MESHD_POLL (seconds between polls, default 1).
# Exit: 0 done, 1 HTTP error or unreachable, 2 usage, 3 the job failed or was canceled.
set -u
. "$(dirname "$0")/lib.sh"

[ $# -ge 3 ] || usage "job.sh INPUT OPERATION OUTPUT [NAME=VALUE]..."
input=$1 operation=$2 output=$3
shift 3
format=$(out_format "$output") || exit 1
[ -n "$format" ] || format=obj

params=""
for p in "$@"; do
    case $p in
    *=*) ;;
    *) usage "parameter '$p' is not NAME=VALUE" ;;
    esac
    name=${p%%=*}
    params="$params${params:+, }\"$name\": $(json_value "${p#*=}")"
done

if printf '%s' "$input" | grep -Eq '^[0-9a-f]{32}$' && [ ! -e "$input" ]; then
    mesh=$input
else
    upload "$input"
fi

api POST /v1/jobs -H "Content-Type: application/json" \
    --data-binary "{\"mesh\": \"$mesh\", \"operation\": \"$operation\", \"params\": {$params}}"
job=$(json_str id "$tmp/body")
[ -n "$job" ] || die "POST /v1/jobs answered without a job id: $(head -c 300 "$tmp/body")"

while :; do
    api GET "/v1/jobs/$job"
    status=$(json_str status "$tmp/body")
    case $status in
    succeeded) break ;;
    failed | canceled)
        printf 'meshd: job %s %s: %s\n' "$job" "$status" "$(problem_text "$tmp/body")" >&2
        exit 3
        ;;
    queued | running) sleep "${MESHD_POLL:-1}" ;;
    *) die "job $job: unexpected status '$status'" ;;
    esac
done

# the result's mesh id is the job's one "mesh" that is not the input
result=$(json_all mesh "$tmp/body" | grep -v "^$mesh\$" | head -n 1)
[ -n "$result" ] || die "job $job succeeded without a result mesh"
api GET "/v1/meshes/$result/data?format=$format"
save "$output"
echo "job $job succeeded, result mesh $result" >&2

#!/bin/sh
# One round trip: POST the mesh to /v1/process, which runs OPERATION and answers the result.
#   process.sh INPUT OPERATION OUTPUT [NAME=VALUE]...
# OUTPUT's extension picks the format (.obj .ply .json .drc); "-" writes to stdout in
# $MESHD_FORMAT, or in the upload's format when that is unset. Parameters go in the query
# string as text (meshd types them from the operation table). The job id (X-Meshd-Job) is
# printed on stderr as "job ID".
# Environment: MESHD_URL (default http://127.0.0.1:8080), MESHD_TOKEN (optional bearer).
# Exit: 0 done, 1 HTTP error (including a failed job: its problem's detail) or
# unreachable, 2 usage.
set -u
. "$(dirname "$0")/lib.sh"

[ $# -ge 3 ] || usage "process.sh INPUT OPERATION OUTPUT [NAME=VALUE]..."
input=$1 operation=$2 output=$3
shift 3
format=$(out_format "$output") || exit 1
[ -r "$input" ] || die "$input: cannot read"

query="operation=$(urlencode "$operation")"
[ -n "$format" ] && query="$query&format=$format"
for p in "$@"; do
    case $p in
    *=*) ;;
    *) usage "parameter '$p' is not NAME=VALUE" ;;
    esac
    query="$query&$(urlencode "${p%%=*}")=$(urlencode "${p#*=}")"
done

api POST "/v1/process?$query" -H "Content-Type: ${MESHD_CONTENT_TYPE:-$(media_type "$input")}" \
    -T "$input"
save "$output"
echo "job $(header X-Meshd-Job)" >&2

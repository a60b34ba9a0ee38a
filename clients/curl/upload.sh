#!/bin/sh
# Upload a mesh file to meshd and print its id.
#   upload.sh FILE
# The Content-Type follows the extension (.obj model/obj, .ply application/x-ply,
# .drc application/x-draco, else application/octet-stream, which meshd sniffs);
# MESHD_CONTENT_TYPE overrides it. The mesh facts (JSON) go to stderr with MESHD_VERBOSE=1.
# Environment: MESHD_URL (default http://127.0.0.1:8080), MESHD_TOKEN (optional bearer).
# Exit: 0 done, 1 HTTP error (the problem's detail on stderr) or server unreachable, 2 usage.
set -u
. "$(dirname "$0")/lib.sh"

[ $# -eq 1 ] || usage "upload.sh FILE"
upload "$1"
[ -n "${MESHD_VERBOSE:-}" ] && cat "$tmp/body" >&2
echo "$mesh"

# Shared by upload.sh, job.sh and process.sh (sourced, not run): settings, one curl wrapper
# that turns an HTTP error into a message and exit 1, and tiny JSON field extraction with
# sed (no jq). The extraction reads meshd's own replies only: it finds "key": "value" pairs
# of strings without quotes in them (ids, statuses, slugs) and the problem's detail.
#
# Environment: MESHD_URL (default http://127.0.0.1:8080), MESHD_TOKEN (bearer token, optional).

MESHD_URL=${MESHD_URL:-http://127.0.0.1:8080}
MESHD_URL=${MESHD_URL%/}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/meshd-curl.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT
trap 'exit 130' INT TERM

die() {
    printf 'meshd: %s\n' "$*" >&2
    exit 1
}

usage() {
    printf 'usage: %s\n' "$*" >&2
    exit 2
}

# json_str KEY FILE: the first string value of KEY anywhere in FILE (ids, status, slugs).
json_str() {
    tr ',{}[]' '\n\n\n\n\n' <"$2" |
        sed -n "s/^[[:space:]]*\"$1\"[[:space:]]*:[[:space:]]*\"\([^\"]*\)\".*/\1/p" | head -n 1
}

# json_all KEY FILE: every string value of KEY, one per line.
json_all() {
    tr ',{}[]' '\n\n\n\n\n' <"$2" |
        sed -n "s/^[[:space:]]*\"$1\"[[:space:]]*:[[:space:]]*\"\([^\"]*\)\".*/\1/p"
}

# json_num KEY FILE: the first number value of KEY.
json_num() {
    tr ',{}[]' '\n\n\n\n\n' <"$2" |
        sed -n "s/^[[:space:]]*\"$1\"[[:space:]]*:[[:space:]]*\(-\{0,1\}[0-9][0-9.eE+-]*\).*/\1/p" |
        head -n 1
}

# json_detail FILE: the "detail" of the (last) problem in FILE, commas and all.
json_detail() {
    tr -d '\n\r' <"$1" | sed -n 's/.*"detail"[[:space:]]*:[[:space:]]*"\([^"]*\)".*/\1/p'
}

# problem_text FILE [CODE]: the problem in FILE as one line: "[HTTP CODE ]slug (line N): detail".
problem_text() {
    slug=$(json_str type "$1" | sed 's/^urn:meshd:problem://')
    line=$(json_num line "$1")
    param=$(json_str param "$1")
    detail=$(json_detail "$1")
    [ -n "$detail" ] || detail=$(head -c 300 "$1")
    where=""
    [ -n "$line" ] && where=" (line $line)"
    [ -n "$param" ] && where="$where (param $param)"
    printf '%s\n' "${2:+HTTP $2 }${slug:-error}$where: $detail"
}

# problem FILE [CODE]: print the problem in FILE on stderr and exit 1.
problem() {
    die "$(problem_text "$@")"
}

# api METHOD PATH [CURL ARGS...]: body in $tmp/body, headers in $tmp/headers, status in $code;
# returns on 2xx, exits 1 with the problem's detail otherwise.
api() {
    method=$1
    path=$2
    shift 2
    if [ -n "${MESHD_TOKEN:-}" ]; then
        set -- -H "Authorization: Bearer $MESHD_TOKEN" "$@"
    fi
    code=$(curl -sS -X "$method" -o "$tmp/body" -D "$tmp/headers" -w '%{http_code}' "$@" \
        "$MESHD_URL$path") || die "cannot reach $MESHD_URL (curl exit status $?)"
    case $code in
    2??) return 0 ;;
    esac
    problem "$tmp/body" "$code"
}

# header NAME: the value of response header NAME (case-insensitive) from the last api call.
header() {
    grep -i "^$1:" "$tmp/headers" | head -n 1 | sed 's/^[^:]*:[[:space:]]*//' | tr -d '\r'
}

# media_type FILE: the upload Content-Type for FILE's extension.
media_type() {
    case $1 in
    *.obj | *.OBJ) echo model/obj ;;
    *.ply | *.PLY) echo application/x-ply ;;
    *.drc | *.DRC) echo application/x-draco ;;
    *) echo application/octet-stream ;;
    esac
}

# out_format OUTPUT: obj, ply, json or drc from OUTPUT's extension; $MESHD_FORMAT for "-".
out_format() {
    case $1 in
    *.obj | *.OBJ) echo obj ;;
    *.ply | *.PLY) echo ply ;;
    *.json | *.JSON) echo json ;;
    *.drc | *.DRC) echo drc ;;
    -) echo "${MESHD_FORMAT:-}" ;;
    *) die "$1: cannot tell the output format (use .obj, .ply, .json or .drc)" ;;
    esac
}

# upload FILE: POST it to /v1/meshes (streamed from the file); sets $mesh to the new id.
upload() {
    [ -r "$1" ] || die "$1: cannot read"
    api POST /v1/meshes -H "Content-Type: ${MESHD_CONTENT_TYPE:-$(media_type "$1")}" -T "$1"
    mesh=$(json_str id "$tmp/body")
    [ -n "$mesh" ] || die "upload answered without an id: $(head -c 300 "$tmp/body")"
}

# json_value VALUE: VALUE as JSON: numbers, true, false and null bare, anything else a string.
json_value() {
    if printf '%s' "$1" | grep -Eq '^-?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][-+]?[0-9]+)?$'; then
        printf '%s' "$1"
    else
        case $1 in
        true | false | null) printf '%s' "$1" ;;
        *) printf '"%s"' "$(printf '%s' "$1" | sed 's/\\/\\\\/g; s/"/\\"/g')" ;;
        esac
    fi
}

# urlencode VALUE: VALUE with the characters that matter in a query string escaped.
urlencode() {
    printf '%s' "$1" | sed -e 's/%/%25/g' -e 's/ /%20/g' -e 's/&/%26/g' -e 's/+/%2B/g' \
        -e 's/#/%23/g' -e 's/=/%3D/g' -e 's/?/%3F/g' -e 's/;/%3B/g' -e 's/"/%22/g'
}

# save OUTPUT: the last response body to OUTPUT ("-": stdout).
save() {
    if [ "$1" = - ]; then
        cat "$tmp/body"
    else
        cp "$tmp/body" "$1" || die "$1: cannot write"
    fi
}

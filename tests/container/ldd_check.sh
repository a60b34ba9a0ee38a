#!/bin/sh
# Unit-level check of the container's runtime stage, without a container: every shared
# library MESHD (default build/meshd) needs comes from a package the runtime stage installs.
#  - each library the binary links directly (NEEDED) belongs to a package that
#    `tools/deps.sh --list runtime` names;
#  - each library ldd resolves (the transitive ones too) belongs to a package in that list
#    or in what apt installs with it (its Depends/Pre-Depends, recursively), or to the
#    required base of a minbase Debian (libc6 and the like);
#  - nothing is "not found".
# Package ownership is read with dpkg -S on this machine, so the binary must be built
# against Debian's packages (as `make` does). Closes with "ldd: N passed, N failed".
set -u
cd "$(dirname "$0")/../.."
MESHD=${1:-${MESHD:-build/meshd}}
passed=0
failed=0
ok() { passed=$((passed + 1)); echo "ok   $1"; }
bad() { failed=$((failed + 1)); echo "FAIL $1"; }

[ -x "$MESHD" ] || { echo "FAIL $MESHD is not built"; echo "ldd: 0 passed, 1 failed"; exit 1; }
runtime=${MESHD_RUNTIME_PACKAGES:-$(sh tools/deps.sh --list runtime)}   # (the override is for testing this check)

# package ownership of every library ldd resolves, from one dpkg -S call (it is slow):
# each path is asked as it is, resolved (symlinks, alternatives such as libblas.so.3 ->
# openblas), and with /usr added or removed (merged /usr)
libs=$(ldd "$MESHD" | awk '$2 == "=>" && $3 ~ /^\// {print $3}')
owners=$(for l in $libs; do r=$(readlink -f "$l"); echo "$l $r /usr$l ${r#/usr}"; done |
         tr ' ' '\n' | sort -u | xargs dpkg -S 2>/dev/null)
owner() {
    r=$(readlink -f "$1")
    for p in "$1" "$r" "/usr$1" "${r#/usr}"; do
        o=$(echo "$owners" | awk -v p="$p" '{sub(/:$/, "", $1)} $2 == p {print $1; exit}' | cut -d: -f1)
        [ -n "$o" ] && { echo "$o"; return; }
    done
    echo "?"
}

# the closure of the runtime list under Depends/Pre-Depends, plus the minbase essentials
closure=$( { apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts \
               --no-breaks --no-replaces --no-enhances $runtime 2>/dev/null |
             sed -n 's/^ *\(Pre\)\{0,1\}Depends: <\{0,1\}\([^ >:]*\).*/\2/p; s/^\([a-z0-9][^ :]*\)$/\1/p';
             dpkg-query -W -f='${Package} ${Priority} ${Essential}\n' 2>/dev/null |
             awk '$2 == "required" || $3 == "yes" {print $1}'; } | sort -u)

in_list() { echo " $2 " | tr '\n' ' ' | grep -q " $1 "; }

missing=""
for lib in $(readelf -d "$MESHD" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'); do
    path=$(ldd "$MESHD" | awk -v l="$lib" '$1 == l {print $3}')
    pkg=$(owner "$path")
    in_list "$pkg" "$runtime" || missing="$missing $lib($pkg)"
done
if [ -z "$missing" ]; then ok "every NEEDED library's package is in the runtime list"
else bad "NEEDED libraries whose package the runtime stage does not install:$missing"; fi

missing=""
notfound=$(ldd "$MESHD" | grep -c "not found")
for path in $libs; do
    pkg=$(owner "$path")
    in_list "$pkg" "$runtime" || in_list "$pkg" "$closure" || missing="$missing $(basename "$path")($pkg)"
done
if [ -z "$missing" ]; then ok "every library ldd resolves comes with the runtime packages"
else bad "libraries no runtime package brings:$missing"; fi
if [ "$notfound" -eq 0 ]; then ok "ldd finds every library"; else bad "ldd: $notfound not found"; fi

# the Dockerfile installs the list from tools/deps.sh (one list)
if grep -q 'deps.sh --list runtime' docker/Dockerfile; then ok "the Dockerfile's runtime stage installs tools/deps.sh's list"
else bad "docker/Dockerfile does not install \$(tools/deps.sh --list runtime)"; fi
echo "ldd: $passed passed, $failed failed"
[ "$failed" -eq 0 ]

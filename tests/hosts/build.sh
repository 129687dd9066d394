#!/usr/bin/env bash
# Build the C test host tests/hosts/fmi2host.c into build/hosts/fmi2host (make c-host); its
# system mode (--system PLAN) runs several FMUs connected (verification/export_chost.py).
#
#   tests/hosts/build.sh [OUT]       (OUT defaults to build/hosts/fmi2host)
#
# Idempotent: does nothing if OUT is newer than the source and this script. Needs a C compiler
# and the headers of libxml2 and minizip (Debian: gcc libxml2-dev libminizip-dev). Run as root
# with apt-get available (CI, a fresh Debian machine), it installs the missing packages itself;
# otherwise it stops with one line naming what is missing (exit 3: make test then goes on without
# it; any other failure, a compile error, exits 1 and fails make test). FMI_HOST_NO_APT=1
# disables the install.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
src="$here/fmi2host.c"
out="${1:-$root/build/hosts/fmi2host}"
CC="${CC:-cc}"

if [[ -x "$out" && "$out" -nt "$src" && "$out" -nt "$0" ]]; then
    exit 0
fi

missing=()
command -v "$CC" >/dev/null 2>&1 || missing+=(gcc)
[[ -f /usr/include/libxml2/libxml/parser.h ]] || missing+=(libxml2-dev)
[[ -f /usr/include/minizip/unzip.h ]] || missing+=(libminizip-dev)
if ((${#missing[@]})); then
    if [[ "$(id -u)" == 0 && -z "${FMI_HOST_NO_APT:-}" ]] && command -v apt-get >/dev/null; then
        echo "tests/hosts/build.sh: installing ${missing[*]} (apt-get)" >&2
        export DEBIAN_FRONTEND=noninteractive
        apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null 2>&1 \
            || { apt-get update -qq >/dev/null 2>&1 \
                 && apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null; } \
            || { echo "tests/hosts/build.sh: apt-get install ${missing[*]} failed" >&2; exit 1; }
    else
        echo "tests/hosts/build.sh: missing ${missing[*]} (Debian: apt-get install ${missing[*]})" >&2
        exit 3  # a tool is absent (make test goes on, the C host tests skip); 1: a failed build
    fi
fi

mkdir -p "$(dirname "$out")"
tmp="$out.tmp.$$"
"$CC" -std=c11 -O2 -g -Wall -Wextra -o "$tmp" "$src" -I/usr/include/libxml2 -I/usr/include/minizip \
    -lxml2 -lminizip -ldl -lm
mv -f "$tmp" "$out"
echo "built $out"

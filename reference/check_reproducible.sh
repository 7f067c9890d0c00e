#!/usr/bin/env bash
# Regenerates the named scenes' references into a temporary folder from the committed scene
# files and compares every image with the committed one (tolerances: compare_images.py).
#   reference/check_reproducible.sh SCENE...      e.g. teapot sphere_plane (what CI runs)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
[ $# -gt 0 ] || { echo "usage: check_reproducible.sh SCENE..." >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
start=$(date +%s)
"$here/regenerate.sh" --keep-scenes --output "$tmp" "$@"
/usr/bin/python3 "$here/compare_images.py" "$here/images" "$tmp" "$@"
echo "check_reproducible.sh: $* checked in $(( $(date +%s) - start )) s"

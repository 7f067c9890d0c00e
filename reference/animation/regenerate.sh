#!/usr/bin/env bash
# Regenerates the animation fixtures and their reference frames in one command: build each
# fixture in Blender and export it (make_fixtures.py), check the export against the Blender
# scene frame by frame (check_export.py), then render its frames, one Blender run per pass
# (render_frames.py: fill, lines, vector).
#   reference/animation/regenerate.sh [--keep-scenes] [--passes LIST] [--frames LIST] [--output DIR] [FIXTURE ...]
#     FIXTURE ...    only these (default: every folder of reference/animation with settings.json)
#     --keep-scenes  do not export the glTF again (render only)
#     --passes LIST  comma-separated, of fill, lines, vector (default: all)
#     --frames LIST  frames to render, e.g. 1-48 or 1,13,24 (default: settings.json frames.render,
#                    frames.vector for the vector pass)
#     --output DIR   write DIR/<fixture>/ instead of reference/animation/<fixture>/frames/
# Needs blender (3.4) and oiiotool (scripts/setup.sh --references).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
keep=0
all_passes="fill lines vector"
passes=$all_passes
frames=()
output=
fixtures=()
while [ $# -gt 0 ]; do
  case "$1" in
    --keep-scenes) keep=1; shift ;;
    --passes) passes=${2//,/ }; shift 2 ;;
    --frames) frames=(--frames "$2"); shift 2 ;;
    --output) output=$2; shift 2 ;;
    -*) echo "regenerate.sh: unknown option '$1'" >&2; exit 2 ;;
    *) fixtures+=("$1"); shift ;;
  esac
done
if [ ${#fixtures[@]} = 0 ]; then
  for d in "$here"/*/; do [ -f "$d/settings.json" ] && fixtures+=("$(basename "$d")"); done
fi
for f in "${fixtures[@]}"; do
  [ -f "$here/$f/settings.json" ] || { echo "regenerate.sh: no fixture '$f' in $here" >&2; exit 2; }
done
for p in $passes; do
  [[ " $all_passes " == *" $p "* ]] || { echo "regenerate.sh: unknown pass '$p' (one of: $all_passes)" >&2; exit 2; }
done
for tool in blender oiiotool; do
  command -v $tool >/dev/null || { echo "regenerate.sh: '$tool' not found (scripts/setup.sh --references)" >&2; exit 1; }
done
blender=(blender -b --factory-startup -noaudio --python)
logs=$(mktemp -d); trap 'rm -rf "$logs"' EXIT
start=$(date +%s)

# run LOG COMMAND...: runs the command quietly, shows the log's end when it fails
run() {
  local log=$1; shift
  if ! "$@" >"$logs/$log" 2>&1; then
    tail -n 30 "$logs/$log" >&2
    echo "regenerate.sh: failed: $*" >&2; exit 1
  fi
}

blender --version | head -1
if [ $keep = 0 ]; then
  echo "regenerate.sh: making fixtures ${fixtures[*]}"
  run make_fixtures.log "${blender[@]}" "$here/make_fixtures.py" -- "${fixtures[@]}"
fi
# the exported glTF, evaluated at t = N/fps, against the Blender scene at frame N
run check_export.log "${blender[@]}" "$here/check_export.py" -- "${fixtures[@]}"
grep '^check_export.py' "$logs/check_export.log" | sed 's/^/  /'

for f in "${fixtures[@]}"; do
  for p in $passes; do
    t0=$(date +%s)
    out=()
    [ -n "$output" ] && out=(--out "$output/$f")
    run "$f.$p.log" "${blender[@]}" "$here/render_frames.py" -- "$f" "$p" "${frames[@]}" "${out[@]}"
    echo "  $f/$p: $(( $(date +%s) - t0 )) s ($(grep -c "^render_frames.py: $p frame" "$logs/$f.$p.log") frames)"
  done
done
echo "regenerate.sh: ${#fixtures[@]} fixture(s) in $(( $(date +%s) - start )) s"

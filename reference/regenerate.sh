#!/usr/bin/env bash
# Regenerates the reference images in one command: fetch the npm meshes, build the scenes in
# Blender, render every pass with Blender 3.4 and POV-Ray 3.7, measure the normal agreement,
# write the manifest.
#   reference/regenerate.sh [--output DIR] [--keep-scenes] [--passes LIST] [--ssaa LIST] [SCENE ...]
#     SCENE ...      only these scenes (default: every folder of reference/scenes with settings.json)
#     --passes LIST  only these passes, comma-separated, of fill, fill_ssaa, channels, lines,
#                    line_styles, toon, povray (default: all of them), or fill_cycles (never by
#                    default: see below); the manifest keeps the other images' records.
#                    line_styles: Freestyle with each style of scenes/<scene>/line_styles.json,
#                    lines_<style>.png, for the scenes that have one
#     --ssaa LIST    the supersampling levels N of fill_ssaa and fill_cycles (default 2,3,4):
#                    fill_ssaaN.png, toonkit's --ssaa N filter (N x N sub-pixel centres, a one-pixel
#                    box); fill_cyclesN.png, Cycles' N*N samples over a one-pixel box, kept only to
#                    measure how far that is from the former (bench/figures/issue23/fill_ssaa.md)
#     --output DIR   write the images to DIR/<scene>/ (default reference/images), DIR/manifest.json
#     --keep-scenes  render the committed scene.gltf files as they are (no mesh fetch, no Blender
#                    scene export): what check_reproducible.sh does
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=$here/images
keep=0
all_passes="fill fill_ssaa channels lines line_styles toon povray"
passes=$all_passes
known_passes="$all_passes fill_cycles"
ssaa_levels="2 3 4"
scenes=()
while [ $# -gt 0 ]; do
  case "$1" in
    --output) out=$2; shift 2 ;;
    --keep-scenes) keep=1; shift ;;
    --passes) passes=${2//,/ }; shift 2 ;;
    --ssaa) ssaa_levels=${2//,/ }; shift 2 ;;
    -*) echo "regenerate.sh: unknown option '$1'" >&2; exit 2 ;;
    *) scenes+=("$1"); shift ;;
  esac
done
if [ ${#scenes[@]} = 0 ]; then
  for d in "$here"/scenes/*/; do [ -f "$d/settings.json" ] && scenes+=("$(basename "$d")"); done
fi
for s in "${scenes[@]}"; do
  [ -f "$here/scenes/$s/settings.json" ] || { echo "regenerate.sh: no scene '$s' in $here/scenes" >&2; exit 2; }
done
for p in $passes; do
  [[ " $known_passes " == *" $p "* ]] || { echo "regenerate.sh: unknown pass '$p' (one of: $known_passes)" >&2; exit 2; }
done
for n in $ssaa_levels; do
  [[ "$n" =~ ^[2-8]$ ]] || { echo "regenerate.sh: --ssaa: '$n' is not a level in 2..8 (1 is fill.png)" >&2; exit 2; }
done
wanted() { [[ " $passes " == *" $1 "* ]]; }
for tool in blender povray xvfb-run; do
  command -v $tool >/dev/null || { echo "regenerate.sh: '$tool' not found (scripts/setup.sh --references)" >&2; exit 1; }
done
mkdir -p "$out"; out=$(cd "$out" && pwd)
records=$(mktemp); logs=$(mktemp -d); trap 'rm -rf "$records" "$logs"' EXIT
blender=(blender -b --factory-startup -noaudio --python)
start=$(date +%s)

# run SCENE IMAGE PROGRAM COMMAND...: runs the command, logs it, records it for the manifest
run() {
  local scene=$1 image=$2 program=$3; shift 3
  local t0; t0=$(date +%s)
  if ! "$@" >"$logs/$scene.$image.log" 2>&1; then
    tail -n 30 "$logs/$scene.$image.log" >&2
    echo "regenerate.sh: failed: $*" >&2; exit 1
  fi
  printf '%s\t%s\t%s\t%s\t%s\n' "$scene" "$image" "$program" "$(date -u +%Y-%m-%dT%H:%M:%SZ)" \
    "$(echo "$*" | sed "s|$here/|reference/|g; s|$out|OUT|g")" >>"$records"
  echo "  $scene/$image: $(( $(date +%s) - t0 )) s"
}

if [ $keep = 0 ]; then
  "$here/fetch_meshes.sh"
  echo "regenerate.sh: making scenes ${scenes[*]}"
  "${blender[@]}" "$here/scenes/make_scenes.py" -- "${scenes[@]}" >"$logs/make_scenes.log" 2>&1 \
    || { tail -n 30 "$logs/make_scenes.log" >&2; exit 1; }
fi
script=$here/blender/render_references.py
for s in "${scenes[@]}"; do
  echo "regenerate.sh: rendering $s"
  sd=$here/scenes/$s; od=$out/$s
  mkdir -p "$od"
  wanted fill && run "$s" fill.png blender "${blender[@]}" "$script" -- "$sd" "$od" fill
  for n in $ssaa_levels; do
    wanted fill_ssaa && run "$s" "fill_ssaa$n.png" blender "${blender[@]}" "$script" -- "$sd" "$od" "fill_ssaa$n"
    wanted fill_cycles && run "$s" "fill_cycles$n.png" blender "${blender[@]}" "$script" -- "$sd" "$od" "fill_cycles$n"
  done
  wanted channels && run "$s" channels.exr blender "${blender[@]}" "$script" -- "$sd" "$od" channels
  wanted lines && run "$s" lines.png blender "${blender[@]}" "$script" -- "$sd" "$od" lines
  if wanted line_styles && [ -f "$sd/line_styles.json" ]; then
    # one Blender run renders every style of the scene: one manifest record per image
    styled=$(/usr/bin/python3 "$here/line_style_images.py" "$sd/line_styles.json")
    run "$s" "$styled" blender "${blender[@]}" "$script" -- "$sd" "$od" line_styles
  fi
  wanted toon && run "$s" toon_eevee.png blender xvfb-run -a "${blender[@]}" "$script" -- "$sd" "$od" toon
  wanted povray && run "$s" "pov_I1.png pov_I2.png pov_one_pass.png pov_negative_lights.exr" povray \
      "$here/povray/render_normal_maps.sh" "$sd" "$od"
  if wanted channels || wanted povray; then
    /usr/bin/python3 "$here/compare_normals.py" "$sd" "$od" --json "$od/normals_agreement.json" >/dev/null
  fi
done
# the POV-Ray and line_styles records cover several images: one manifest line each
awk -F'\t' 'BEGIN{OFS="\t"} { n = split($2, f, " "); for (i = 1; i <= n; i++) { $2 = f[i]; print } }' \
  "$records" >"$records.split" && mv "$records.split" "$records"
/usr/bin/python3 "$here/write_manifest.py" "$out" "$records"
echo "regenerate.sh: ${#scenes[@]} scene(s) in $(( $(date +%s) - start )) s, images in $out"

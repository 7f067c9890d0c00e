#!/usr/bin/env bash
# `toonkit render --aovs` writes an EXR that Blender 3.4 opens as a multilayer
# image with toonkit's channels as passes.
#   test_exr_in_blender.sh TOONKIT BLENDER
set -euo pipefail
toonkit=$1; blender=$2
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
"$toonkit" render -o "$work/out.png" --aovs "$work/aovs.exr" --width 96 --height 72
out=$("$blender" -b --factory-startup -noaudio --python "$(dirname "$0")/exr_in_blender.py" -- \
      "$work/aovs.exr" 2>&1) || { echo "$out"; exit 1; }
echo "$out" | grep "EXR-IN-BLENDER" 
echo "$out" | grep -q "EXR-IN-BLENDER OK"

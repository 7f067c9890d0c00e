#!/usr/bin/env bash
# Renders the paper's normal maps of one scene with POV-Ray 3.7 (headless, -D):
#   povray/render_normal_maps.sh SCENE_DIR OUT_DIR
# writes OUT_DIR/pov_I1.png, pov_I2.png (lights on +axes, -axes; N = I1 - I2),
# pov_one_pass.png (all six lights, = |N|): 16-bit linear PNG with alpha (coverage);
# pov_negative_lights.exr (negative lights on the -axes, = N signed): POV-Ray writes half floats.
# Linear: Display_Gamma=1.0, File_Gamma=1.0 and assumed_gamma 1.0 in the scene.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
[ $# = 2 ] || { echo "usage: render_normal_maps.sh SCENE_DIR OUT_DIR" >&2; exit 2; }
scene=$1; mkdir -p "$2"; out=$(cd "$2" && pwd)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
/usr/bin/python3 "$here/gltf_to_pov.py" "$scene" "$work" >/dev/null
cd "$work"
render() {  # render POV_NAME OUTPUT FORMAT_FLAG
  povray render.ini "+I$1.pov" "+O$work/$2" "$3" >"$work/$1.log" 2>&1 \
    || { tail -n 20 "$work/$1.log" >&2; echo "render_normal_maps.sh: povray failed on $1" >&2; exit 1; }
  mv "$work/$2" "$out/$2"
}
render normal_I1 pov_I1.png +FN16
render normal_I2 pov_I2.png +FN16
render normal_one_pass pov_one_pass.png +FN16
render normal_negative_lights pov_negative_lights.exr +FE

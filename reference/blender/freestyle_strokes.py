"""Freestyle's strokes for a line style of a reference scene: how many, how long, of what.

  blender -b --factory-startup -noaudio --python reference/blender/freestyle_strokes.py -- \
          SCENE_DIR STYLE [OUT.json] [--smoothness]

Sets up Freestyle exactly as render_references.py's line_styles pass does for STYLE (one of
SCENE_DIR/line_styles.json's styles), renders once, and after each line set (Freestyle's
parameter_editor.callbacks_lineset_post) records every stroke it made: its 2D length in px,
its vertex count, its first and last 2D points (px, y up), and at its vertices the thickness
(right + left, px), the fraction of its length and Freestyle's 3D curvature (the surface's
radial curvature Kr, what its Curvature 3D modifier reads; null where none was computed).
--smoothness turns Freestyle's face smoothness on (the references have it off): only then do
its silhouettes carry curvatures. Prints a summary and writes the list as JSON.
bench/figures/issue26/README.md ("Against Freestyle") compares them with toonkit's strokes
(`toonkit render --stats`, frame.strokes); nothing here is a reference image.
"""
import json
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import render_references as rr  # noqa: E402  (the same scene and Freestyle set-up)

sys.path.insert(0, os.path.join(bpy.utils.system_resource("SCRIPTS"), "freestyle", "modules"))
import parameter_editor  # noqa: E402
from freestyle.types import Operators  # noqa: E402
from freestyle.utils import curvature_from_stroke_vertex  # noqa: E402


def main():
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    smoothness = "--smoothness" in args
    args = [a for a in args if a != "--smoothness"]
    if len(args) not in (2, 3):
        raise rr.RenderError("usage: freestyle_strokes.py -- SCENE_DIR STYLE [OUT.json] [--smoothness]")
    scene_dir, style_name = args[0], args[1]
    settings = rr.load_json(os.path.join(scene_dir, "settings.json"))
    style = rr.load_json(os.path.join(scene_dir, "style.json"))
    path = os.path.join(scene_dir, "line_styles.json")
    styles = rr.line_style_sets(path)
    if style_name not in styles:
        raise rr.RenderError(f"{path}: no style '{style_name}' (one of {sorted(styles)})")
    scene, _, toward_light = rr.import_scene(scene_dir, settings)
    rr.setup_cycles(scene, settings)
    rr.fill_materials(rr.ramp_steps(style, "style.json"), None, toward_light)
    rr.setup_styled_freestyle(scene, settings, styles[style_name], f"{path}: styles.{style_name}")
    scene.view_layers[0].freestyle_settings.use_smoothness = smoothness
    strokes = []

    def record(scene_, layer, lineset):
        for i in range(Operators.get_strokes_size()):
            s = Operators.get_stroke_from_index(i)
            verts = list(s)
            strokes.append({
                "line_set": lineset.name,
                "length_px": s.length_2d,
                "vertices": len(verts),
                "first": list(verts[0].point), "last": list(verts[-1].point),
                "thickness_px": [sum(v.attribute.thickness) for v in verts],
                "along": [v.curvilinear_abscissa / s.length_2d if s.length_2d > 0 else 0.0 for v in verts],
                # Freestyle's 3D curvature (what its Curvature 3D modifier reads): the radial
                # curvature Kr of the surface under the vertex, None where it has none
                "curvature": [curvature_from_stroke_vertex(v) for v in verts],
            })

    parameter_editor.callbacks_lineset_post.append(record)
    try:
        rr.render_via_compositor(scene, os.path.join(bpy.app.tempdir or "/tmp", "freestyle_strokes.png"),
                                 {"lines": "Freestyle"}, "PNG", "8")
    finally:
        parameter_editor.callbacks_lineset_post.remove(record)
    lengths = sorted(s["length_px"] for s in strokes)
    print(f"freestyle_strokes.py: {style_name}: {len(strokes)} strokes, total {sum(lengths):.1f} px, "
          f"median {lengths[len(lengths) // 2] if lengths else 0:.1f} px, longest {lengths[-1] if lengths else 0:.1f} px")
    if len(args) == 3:
        with open(args[2], "w") as f:
            json.dump(strokes, f)


if __name__ == "__main__":
    try:
        main()
    except rr.RenderError as e:
        print(f"freestyle_strokes.py: error: {e}", file=sys.stderr)
        sys.exit(1)

"""Builds the Blender add-on tests' .blend files from the reference scenes (Blender side).

  blender -b --factory-startup -noaudio --addons toonkit_blender --python-exit-code 1 \
      --python tests/blender/make_blends.py -- OUT

Everything is made with the reference suite's own code: render_references.import_scene (the
reference scene as the references import it), setup_freestyle, setup_cycles, fill_materials and
compositor_output; make_scenes.export and make_fixtures.build/export. Writes to OUT:
  still.blend, still.gltf   occluders (textured sphere, flat cube, torus, ground), toonkit engine,
                            the scene's style.json, multilayer EXR with Depth, Normal and Lines;
                            still.gltf is the same scene exported as the references are
  panel.blend, panel_style.json   occluders with the render panel's style (a ColorRamp, sobel,
                            contour and crease, highlight, lines in a colour and a height
                            fraction, a background), that style written as a style file, and
                            panel_style_read.json, the style the engine reads from the panel
  lines.blend               bunny, toonkit engine, the render panel's style with the view layer's
                            Freestyle line set (the references' own), Lines pass, multilayer EXR
  lines_mapping.json        the line set as the engine maps it, and with a second line set
                            asking for what toonkit does not draw (and the warnings)
  freestyle.blend           the same file rendered by Cycles + Freestyle (the references' lines
                            pass): the compositor writes the Freestyle pass to freestyle_####.png
  styled.blend, styled_mapping.json   bunny with the references' "taper" line style as Freestyle
                            line sets (render_references.setup_styled_freestyle), and the
                            engine's mapping of them
  anim.blend, anim.gltf     camera_orbit (animated camera), toonkit engine, frames 1-3 to
                            anim/f_####.exr (RGBA float EXR); anim.gltf its export
  errors.blend              occluders with a style file that does not validate
  missing.blend             occluders whose checker image file is missing
"""
import json
import os
import shutil
import sys

import addon_utils
import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path[:0] = [os.path.join(ROOT, "reference", "blender"), os.path.join(ROOT, "reference", "scenes"),
                os.path.join(ROOT, "reference", "animation")]
import make_fixtures  # noqa: E402
import make_scenes  # noqa: E402
import render_references as rr  # noqa: E402

SCENES = os.path.join(ROOT, "reference", "scenes")


def load(name):
    scene_dir = os.path.join(SCENES, name)
    settings = rr.load_json(os.path.join(scene_dir, "settings.json"))
    style = rr.load_json(os.path.join(scene_dir, "style.json"))
    scene, sun, toward_light = rr.import_scene(scene_dir, settings)
    # import_scene reads the factory settings, which disables add-ons: enable toonkit again
    addon_utils.enable("toonkit_blender", default_set=True)
    return scene_dir, settings, style, bpy.context.scene, toward_light


def toonkit_output(scene, passes=True):
    scene.render.engine = "TOONKIT"
    fmt = scene.render.image_settings
    fmt.file_format, fmt.color_depth, fmt.exr_codec = "OPEN_EXR_MULTILAYER", "32", "ZIP"
    vl = scene.view_layers[0]
    vl.use_pass_z = vl.use_pass_normal = passes
    scene.toonkit.pass_lines = passes


def save(out, name):
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(out, name), compress=False, relative_remap=False)


def still(out):
    scene_dir, _settings, _style, scene, _ = load("occluders")
    toonkit_output(scene)
    scene.toonkit.style_source = "FILE"
    scene.toonkit.style_file = os.path.join(scene_dir, "style.json")
    scene.render.filepath = os.path.join(out, "still_")
    make_scenes.export(os.path.join(out, "still.gltf"))
    save(out, "still.blend")


# panel.blend's settings, and the style file they stand for (the test renders both)
PANEL_RAMP = [[0.0, 0.2], [0.3, 0.55], [0.62, 0.8], [0.9, 1.0]]
PANEL_STYLE = {
    "shader": {"plugin": "toon", "ramp": PANEL_RAMP, "interpolation": "constant",
               "specular": {"power": 25.0, "threshold": 0.85}, "shadows": False},
    "edges": [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4, "luma": False, "thin": True},
              {"plugin": "contour", "source": "Z", "kp": 0.2, "thin": False},
              {"plugin": "crease", "angle": 120.0}],
    "lines": {"color": [0.1, 0.05, 0.3], "width": 0.004, "width_unit": "height", "antialias": True},
    "background": [0.9, 0.95, 1.0, 1.0],
}


def panel(out):
    """occluders with the render panel's own style: a ColorRamp, three detectors, the lines."""
    _scene_dir, _settings, _style, scene, _ = load("occluders")
    toonkit_output(scene, passes=False)
    scene.render.film_transparent = False
    tk = scene.toonkit
    tk.style_source = "PANEL"
    bpy.ops.toonkit.ramp_new()
    els = tk.ramp.color_ramp.elements
    while len(els) < len(PANEL_RAMP):
        els.new(0.5)
    for e, (index, shade) in zip(sorted(els, key=lambda e: e.position), PANEL_RAMP):
        e.position, e.color = index, (shade, shade, shade, 1.0)
    spec = PANEL_STYLE["shader"]["specular"]
    tk.specular, tk.specular_power, tk.specular_threshold = True, spec["power"], spec["threshold"]
    for edge in PANEL_STYLE["edges"]:
        bpy.ops.toonkit.edge_add()
        item = tk.edges[-1]
        item.plugin = edge["plugin"]
        if edge["plugin"] == "sobel":
            item.source, item.size, item.auto_threshold, item.threshold = edge["source"], str(edge["size"]), False, \
                edge["threshold"]
        elif edge["plugin"] == "contour":
            item.source, item.auto_kp, item.kp, item.thin = edge["source"], False, edge["kp"], edge["thin"]
        else:
            item.crease_angle = edge["angle"]
    lines = PANEL_STYLE["lines"]
    tk.line_color, tk.line_width, tk.width_unit, tk.antialias = lines["color"], lines["width"], lines["width_unit"], \
        lines["antialias"]
    tk.background = PANEL_STYLE["background"]
    scene.render.filepath = os.path.join(out, "panel_")
    with open(os.path.join(out, "panel_style.json"), "w") as f:
        json.dump(PANEL_STYLE, f, indent=1)
    # the style the engine reads from the panel, as toonkit parses it
    import toonkit
    from toonkit_blender import style
    warnings = []
    spec, source = style.scene_style(scene, scene.view_layers[0], warnings)
    with open(os.path.join(out, "panel_style_read.json"), "w") as f:
        json.dump({"style": toonkit.Style(spec, source).to_dict(), "warnings": warnings}, f, indent=1)
    save(out, "panel.blend")


def lines(out):
    _scene_dir, settings, style, scene, toward_light = load("bunny")
    rr.setup_freestyle(scene, style, settings)
    toonkit_output(scene)
    tk = scene.toonkit
    tk.style_source, tk.use_freestyle = "PANEL", True
    tk.background = style["background"]
    scene.render.filepath = os.path.join(out, "lines_")
    save(out, "lines.blend")
    # the mapping as the engine reads it, then with a line set asking for what toonkit lacks
    from toonkit_blender import style as tk_style
    vl = scene.view_layers[0]
    mapping = {}

    def mapped(name):
        warnings = []
        edges, line_settings = tk_style.freestyle_lines(scene, vl, warnings)
        mapping[name] = {"edges": edges, "lines": line_settings, "warnings": warnings}
    mapped("reference")
    extra = vl.freestyle_settings.linesets.new("extra")
    extra.linestyle = bpy.data.linestyles.new("extra")  # not the reference's, which freestyle.blend uses
    extra.select_by_visibility, extra.visibility = True, "HIDDEN"
    extra.select_suggestive_contour = extra.select_edge_mark = True
    extra.linestyle.thickness = 3.0
    extra.linestyle.thickness_modifiers.new("along", "ALONG_STROKE")
    mapped("extra")
    vl.freestyle_settings.linesets.remove(extra)
    with open(os.path.join(out, "lines_mapping.json"), "w") as f:
        json.dump(mapping, f, indent=1)
    # the same file, rendered as the references render Freestyle's lines
    rr.setup_cycles(scene, settings)
    rr.fill_materials(rr.ramp_steps(style, "style.json"), None, toward_light)
    rr.compositor_output(scene, {"freestyle_": "Freestyle"}, "PNG", "8", out + os.sep)
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = os.path.join(out, "cycles_")
    save(out, "freestyle.blend")


def styled(out):
    """bunny with reference/scenes/bunny/line_styles.json's "taper" drawn by Freestyle as the
    references draw it (render_references.setup_styled_freestyle: toonkit's line sets translated
    into Freestyle's), rendered by the engine from those Freestyle line sets."""
    scene_dir, settings, style, scene, _ = load("bunny")
    line_sets = rr.line_style_sets(os.path.join(scene_dir, "line_styles.json"))["taper"]
    rr.setup_styled_freestyle(scene, settings, line_sets, "line_styles.json: styles.taper")
    toonkit_output(scene)
    scene.render.film_transparent = False
    tk = scene.toonkit
    tk.style_source, tk.use_freestyle, tk.background = "PANEL", True, style["background"]
    scene.render.filepath = os.path.join(out, "styled_")
    from toonkit_blender import style as tk_style
    warnings = []
    edges, mapped = tk_style.freestyle_lines(scene, scene.view_layers[0], warnings)
    with open(os.path.join(out, "styled_mapping.json"), "w") as f:
        json.dump({"edges": edges, "lines": mapped, "original": line_sets, "warnings": warnings}, f, indent=1)
    save(out, "styled.blend")


def anim(out):
    _scene, settings = make_fixtures.build("camera_orbit")
    addon_utils.enable("toonkit_blender", default_set=True)
    scene = bpy.context.scene
    make_fixtures.export(settings, os.path.join(out, "anim.gltf"))
    toonkit_output(scene, passes=False)
    fmt = scene.render.image_settings
    fmt.file_format, fmt.color_mode, fmt.color_depth = "OPEN_EXR", "RGBA", "32"
    scene.frame_start, scene.frame_end = 1, 3
    scene.toonkit.style_source = "FILE"
    scene.toonkit.style_file = os.path.join(ROOT, "reference", "animation", "camera_orbit", "style.json")
    scene.render.filepath = os.path.join(out, "anim", "f_####")
    save(out, "anim.blend")


def errors(out):
    scene_dir, _settings, _style, scene, _ = load("occluders")
    toonkit_output(scene, passes=False)
    bad = os.path.join(out, "bad_style.json")
    with open(bad, "w") as f:
        json.dump({"shader": {"plugin": "toon"}, "edges": [{"plugin": "contour", "kp": 0}]}, f)
    scene.toonkit.style_source, scene.toonkit.style_file = "FILE", bad
    scene.render.filepath = os.path.join(out, "errors_")
    save(out, "errors.blend")
    # a texture whose file is gone: the render goes on without it, saying so
    moved = os.path.join(out, "missing_checker.png")
    shutil.copyfile(os.path.join(scene_dir, "checker.png"), moved)
    # the importer packs its images into the .blend: the test's is a file, as users' images are
    image = bpy.data.images.load(moved, check_existing=False)
    for mat in bpy.data.materials:
        for node in (mat.node_tree.nodes if mat.node_tree else []):
            if node.type == "TEX_IMAGE":
                node.image = image
    scene.toonkit.style_file = os.path.join(scene_dir, "style.json")
    scene.render.filepath = os.path.join(out, "missing_")
    save(out, "missing.blend")
    os.remove(moved)


def main():
    out = os.path.abspath(sys.argv[sys.argv.index("--") + 1])
    os.makedirs(out, exist_ok=True)
    for make in (still, panel, lines, styled, anim, errors):
        make(out)
    print(f"make_blends.py: wrote {out}")


main()

"""Builds the Blender add-on tests' .blend files from the reference scenes (Blender side).

  blender -b --factory-startup -noaudio --addons toonkit_blender --python-exit-code 1 \
      --python tests/blender/make_blends.py -- OUT

Everything is made with the reference suite's own code: render_references.import_scene (the
reference scene as the references import it), setup_freestyle, setup_cycles, fill_materials and
compositor_output; make_scenes.export and make_fixtures.build/export. Writes to OUT:
  still.blend, still.gltf   occluders (textured sphere, flat cube, torus, ground), toonkit engine,
                            the scene's style.json, multilayer EXR with Depth, Normal and Lines;
                            still.gltf is the same scene exported as the references are
  lines.blend               bunny, toonkit engine, the render panel's style with the view layer's
                            Freestyle line set (the references' own), Lines pass, multilayer EXR
  freestyle.blend           the same file rendered by Cycles + Freestyle (the references' lines
                            pass): the compositor writes the Freestyle pass to freestyle_####.png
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


def lines(out):
    _scene_dir, settings, style, scene, toward_light = load("bunny")
    rr.setup_freestyle(scene, style, settings)
    toonkit_output(scene)
    tk = scene.toonkit
    tk.style_source, tk.use_freestyle = "PANEL", True
    tk.background = style["background"]
    scene.render.filepath = os.path.join(out, "lines_")
    save(out, "lines.blend")
    # the same file, rendered as the references render Freestyle's lines
    rr.setup_cycles(scene, settings)
    rr.fill_materials(rr.ramp_steps(style, "style.json"), None, toward_light)
    rr.compositor_output(scene, {"freestyle_": "Freestyle"}, "PNG", "8", out + os.sep)
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = os.path.join(out, "cycles_")
    save(out, "freestyle.blend")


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
    for make in (still, lines, anim, errors):
        make(out)
    print(f"make_blends.py: wrote {out}")


main()

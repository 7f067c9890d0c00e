"""The Blender add-on against Cycles + Freestyle: F12 on one file, both engines, one run.

  blender -b --factory-startup -noaudio --addons toonkit_blender --python-exit-code 1 \
      --python bench/blender_addon.py -- \
      [--mesh dragon_201k.ply] [--width 1920] [--height 1080] [--runs 5] [--cycles-runs 3] [--json OUT.json]

(BLENDER_USER_SCRIPTS=blender and PYTHONPATH=build/python, as README.md's "Blender add-on" says.)
The scene is reference/scenes/dragon_48k's settings.json with the mesh replaced (the 201k
dragon from reference/fetch_meshes.sh by default), built by make_scenes.build as the references
are, at the size given. Then, in the same Blender process and the same file:

  toonkit    the toonkit engine, dragon_48k's style.json (toon ramp, silhouette, crease and border
             lines 1 px): F12 (bpy.ops.render.render) timed whole, and apart from it the two
             halves of the engine's frame, the depsgraph-to-toonkit conversion and toonkit.render;
             the conversion again with the mesh's custom normals off (auto smooth off)
  nothing    F12 with an engine that only hands back an empty result: Blender's own share
  cycles     Cycles, the reference suite's toon look (render_references.fill_materials: an emission
             of the ramp of N.L times the base colour, 1 sample, box filter 0.01 px, settings.json's
             threads) with Freestyle lines drawn over it (setup_freestyle: silhouette, border, crease,
             1 px), F12 timed whole

Prints the medians side by side and one JSON line `blender_addon.py: {...}`.
"""
import argparse
import json
import os
import statistics
import sys
import time

import addon_utils
import bpy

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [os.path.join(ROOT, "reference", "blender"), os.path.join(ROOT, "reference", "scenes")]
import make_scenes  # noqa: E402
import render_references as rr  # noqa: E402


def parse():
    p = argparse.ArgumentParser(prog="blender_addon.py")
    p.add_argument("--mesh", default="dragon_201k.ply")
    p.add_argument("--width", type=int, default=1920)
    p.add_argument("--height", type=int, default=1080)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--cycles-runs", type=int, default=3)
    p.add_argument("--json")
    return p.parse_args(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])


class NothingEngine(bpy.types.RenderEngine):
    bl_idname = "BENCH_NOTHING"
    bl_label = "nothing"

    def render(self, depsgraph):
        r = depsgraph.scene.render
        self.end_result(self.begin_result(0, 0, r.resolution_x, r.resolution_y))


def timed(fn, runs):
    out = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def main():
    args = parse()
    scene_dir = os.path.join(ROOT, "reference", "scenes", "dragon_48k")
    settings = rr.load_json(os.path.join(scene_dir, "settings.json"))
    style_path = os.path.join(scene_dir, "style.json")
    style = rr.load_json(style_path)
    settings["objects"][0]["mesh"] = args.mesh
    settings["image"] = {"width": args.width, "height": args.height}
    make_scenes.build(settings, os.path.join(ROOT, "reference", "meshes"), scene_dir)
    addon_utils.enable("toonkit_blender", default_set=True)  # build() read the factory settings
    from toonkit_blender import convert, engine

    scene = bpy.context.scene
    rr.setup_film(scene)
    scene.render.engine = "TOONKIT"
    scene.toonkit.style_source, scene.toonkit.style_file = "FILE", style_path
    sun = next(o for o in scene.objects if o.type == "LIGHT")
    toward_light = (sun.matrix_world.to_3x3() @ __import__("mathutils").Vector((0, 0, 1))).normalized()

    f12 = lambda: bpy.ops.render.render(write_still=False)  # noqa: E731
    f12()  # the first render loads the module and plugins
    toonkit_f12 = timed(f12, args.runs)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    conversions, renders, triangles = [], [], 0
    for _ in range(args.runs):
        frame, conv, _s, _w, times = engine.render_frame(depsgraph)
        conversions.append(times["convert"])
        renders.append(times["render"])
        triangles = conv.counts["triangles_converted"]
    only_convert = timed(lambda: convert.convert(depsgraph), args.runs)
    # the mesh's custom normals (make_scenes' angle-weighted ones) make the conversion split
    # normals (calc_normals_split, then MeshLoop.normal item by item: Blender 3.4 has no raw
    # array of them); without auto smooth a corner takes its vertex's normal, a raw array
    mesh = next(o for o in scene.objects if o.type == "MESH").data
    mesh.use_auto_smooth = False
    depsgraph = bpy.context.evaluated_depsgraph_get()
    plain_convert = timed(lambda: convert.convert(depsgraph), args.runs)
    mesh.use_auto_smooth = True

    # Blender's own share of any engine's F12 (the render copy of the scene, the result): an
    # engine that draws nothing
    bpy.utils.register_class(NothingEngine)
    scene.render.engine = NothingEngine.bl_idname
    nothing_f12 = timed(f12, args.runs)

    rr.setup_cycles(scene, settings)
    rr.fill_materials(rr.ramp_steps(style, style_path), None, toward_light)
    rr.setup_freestyle(scene, style, settings)
    scene.view_layers[0].freestyle_settings.as_render_pass = False  # lines over the image, as F12 shows them
    cycles_f12 = timed(f12, args.cycles_runs)

    med = lambda xs: statistics.median(xs)  # noqa: E731
    result = {
        "mesh": args.mesh, "triangles": triangles, "width": args.width, "height": args.height,
        "threads": settings["cycles"]["threads"], "runs": args.runs, "cycles_runs": args.cycles_runs,
        "toonkit_f12_s": med(toonkit_f12), "toonkit_convert_s": med(conversions),
        "toonkit_convert_alone_s": med(only_convert), "toonkit_convert_vertex_normals_s": med(plain_convert),
        "toonkit_render_s": med(renders),
        "cycles_freestyle_f12_s": med(cycles_f12), "empty_engine_f12_s": med(nothing_f12),
        "all": {"toonkit_f12": toonkit_f12, "convert": conversions, "render": renders,
                "convert_vertex_normals": plain_convert, "empty_engine_f12": nothing_f12, "cycles_f12": cycles_f12},
    }
    result["speedup"] = result["cycles_freestyle_f12_s"] / result["toonkit_f12_s"]
    print(f"\n{args.mesh} ({triangles} triangles), {args.width}x{args.height}, medians:")
    print(f"  {'F12, toonkit engine':38s} {result['toonkit_f12_s'] * 1e3:9.0f} ms   ({args.runs} runs)")
    print(f"  {'F12, Cycles toon emission + Freestyle':38s} {result['cycles_freestyle_f12_s'] * 1e3:9.0f} ms   "
          f"({args.cycles_runs} runs)   {result['speedup']:.0f} x")
    print(f"  {'  toonkit: depsgraph -> toonkit.Scene':38s} {result['toonkit_convert_s'] * 1e3:9.1f} ms")
    print(f"  {'  toonkit: toonkit.render':38s} {result['toonkit_render_s'] * 1e3:9.1f} ms")
    print(f"  {'  conversion, custom normals off':38s} {result['toonkit_convert_vertex_normals_s'] * 1e3:9.1f} ms")
    print(f"  {'F12, an engine that draws nothing':38s} {result['empty_engine_f12_s'] * 1e3:9.0f} ms")
    print("blender_addon.py: " + json.dumps(result))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)


main()

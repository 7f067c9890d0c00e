"""Blender 3.4's side of the benchmarks: one frame of a mesh or a glTF scene, or a few frames
of a glTF scene's animation, timed from inside.

  blender -b --factory-startup -noaudio --python bench/blender_frame.py -- \
      (--ply MESH.ply --view VIEW.json | --gltf SCENE.gltf [--frames N,N,...]) [--width W]
      [--height H] [--samples N] [--freestyle] [--crease-degrees A] [--out IMAGE.png]
      [--json OUT.json]

--view is a JSON object {"camera": {...}, "light": {...}} as bench_gbuffer prints them for
each row: the camera `toonkit render` uses for the mesh (a row-major camera-to-world matrix,
yfov, znear, zfar) and the direction toward its light. Blender 3.4's PLY importer keeps the
file's coordinates as they are, so the camera goes in as it is: both programs then see the same
numbers through the same camera, Blender's axis names notwithstanding. A glTF brings its own
camera and sun (the importer turns Y-up into Z-up, both alike).

The frame is Cycles on the CPU at N samples (1 by default), every material an emission of the
seed's toon ramp of dot(N, L) times its base colour factor (the reference suite's fill
material, textures left out: no light sampling), a box
pixel filter, a black transparent world; --freestyle adds Freestyle lines (silhouette, border,
crease; 1 px, black) to the same render.

Times (time.perf_counter, seconds) are printed as one JSON line `blender_frame.py: {...}` and
written to --json: import (the importer call alone), smooth (shade smooth, as toonkit
interpolates vertex normals: a PLY's faces, and a glTF's meshes that came without normals),
setup, render (bpy.ops.render.render alone: scene sync, BVH, sampling, Freestyle, compositing)
and write (saving the image, when --out is given).

--frames (glTF only) renders those frames of the imported animation instead of the scene as it
is after import: for each, scene.frame_set(N) and then bpy.ops.render.render(), each render timed
alone. The importer puts glTF time t at frame t * 24 (the scene's 24 fps), so frame N is the one
`toonkit render --frame N` draws. The result then has "frames": {"N": render seconds, ...} in
place of times_s' render and write, and "camera_to_world": {"N": the scene camera's world
matrix, row-major}, to check which view each frame had; with --out, a # run in it stands for the
frame number (f_####.png), and each frame's write is timed in "frames_write".
"""
import argparse
import json
import math
import re
import sys
import time

import bpy
import mathutils

# Blender 3.4's glTF importer uses np.bool, which numpy 1.24 (Debian 12) removed
import numpy
numpy.bool = bool

RAMP = [(0.0, 0.3), (0.35, 0.6), (0.75, 1.0)]  # toonkit's default style ramp


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="blender_frame.py")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--ply")
    src.add_argument("--gltf")
    p.add_argument("--view", help="camera and light JSON (with --ply)")
    p.add_argument("--frames", help="glTF only: render these frames of the animation (comma list)")
    p.add_argument("--width", type=int, default=1920)
    p.add_argument("--height", type=int, default=1080)
    p.add_argument("--samples", type=int, default=1)
    p.add_argument("--freestyle", action="store_true")
    p.add_argument("--crease-degrees", type=float, default=134.43)
    p.add_argument("--threads", type=int, default=0, help="0: all cores")
    p.add_argument("--out")
    p.add_argument("--json")
    a = p.parse_args(argv)
    if a.ply and not a.view:
        p.error("--ply needs --view")
    if a.frames is not None:
        if a.ply:
            p.error("--frames is for a glTF scene's animation (--gltf)")
        try:
            a.frames = [int(n) for n in a.frames.split(",")]
        except ValueError:
            p.error(f"--frames {a.frames}: expected a comma list of frame numbers")
    return a


def numbered(path, number):
    """path with its (last) run of # replaced by the zero-padded frame number, as toonkit's -o."""
    run = max(re.findall("#+", path), key=len, default="")
    if not run:
        return path
    at = path.rfind(run)
    return path[:at] + str(number).zfill(len(run)) + path[at + len(run):]


def save_image(scene, path):
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    bpy.data.images["Render Result"].save_render(path)


def toon_emission_material(toward_light, base=(1.0, 1.0, 1.0)):
    """Emission of ColorRamp(CONSTANT)(dot(N, L)) times the base colour (folded into the ramp)."""
    mat = bpy.data.materials.new("toon")
    mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    geo = tree.nodes.new("ShaderNodeNewGeometry")
    dot = tree.nodes.new("ShaderNodeVectorMath")
    dot.operation = "DOT_PRODUCT"
    tree.links.new(geo.outputs["Normal"], dot.inputs[0])
    dot.inputs[1].default_value = toward_light
    ramp = tree.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.interpolation = "CONSTANT"
    els = ramp.color_ramp.elements
    while len(els) > 1:
        els.remove(els[-1])
    els[0].position, els[0].color = RAMP[0][0], tuple(RAMP[0][1] * c for c in base) + (1,)
    for index, shade in RAMP[1:]:
        els.new(index).color = tuple(shade * c for c in base) + (1,)
    tree.links.new(dot.outputs["Value"], ramp.inputs["Fac"])
    em = tree.nodes.new("ShaderNodeEmission")
    tree.links.new(ramp.outputs["Color"], em.inputs["Color"])
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(em.outputs["Emission"], out.inputs["Surface"])
    return mat


def setup_render(scene, a):
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = a.samples
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.pixel_filter_type = "BOX"
    scene.cycles.filter_width = 0.01
    scene.render.threads_mode = "FIXED" if a.threads > 0 else "AUTO"
    if a.threads > 0:
        scene.render.threads = a.threads
    scene.render.resolution_x, scene.render.resolution_y = a.width, a.height
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = True
    world = bpy.data.worlds.new("black")
    world.use_nodes = False
    world.color = (0, 0, 0)
    scene.world = world
    scene.view_settings.view_transform = "Standard"
    if a.freestyle:
        scene.render.use_freestyle = True
        scene.render.line_thickness_mode = "ABSOLUTE"
        scene.render.line_thickness = 1.0
        fs = scene.view_layers[0].freestyle_settings
        fs.mode = "EDITOR"
        fs.crease_angle = math.radians(a.crease_degrees)
        for ls in list(fs.linesets):
            fs.linesets.remove(ls)
        ls = fs.linesets.new("bench")
        ls.select_by_visibility = True
        ls.visibility = "VISIBLE"
        ls.select_by_edge_types = True
        for kind in ("silhouette", "border", "crease"):
            setattr(ls, "select_" + kind, True)
        ls.linestyle.color = (0, 0, 0)
        ls.linestyle.thickness = 1.0


def main():
    a = parse_args()
    times, mesh_info = {}, None
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    if a.ply:
        with open(a.view) as f:
            view = json.load(f)
        t0 = time.perf_counter()
        bpy.ops.import_mesh.ply(filepath=a.ply)
        times["import"] = time.perf_counter() - t0
        obj = bpy.context.selected_objects[0]
        t0 = time.perf_counter()
        for poly in obj.data.polygons:
            poly.use_smooth = True
        times["smooth"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        cam = view["camera"]
        data = bpy.data.cameras.new("toonkit")
        if cam["type"] == "perspective":
            data.type = "PERSP"
            data.sensor_fit = "VERTICAL"
            data.angle_y = cam["yfov"]
        else:
            data.type = "ORTHO"
            data.sensor_fit = "VERTICAL"
            data.ortho_scale = 2.0 * cam["ymag"]
        data.clip_start = cam["znear"]
        data.clip_end = cam["zfar"] if cam["zfar"] > 0 else 1e6
        cam_obj = bpy.data.objects.new("toonkit", data)
        cam_obj.matrix_world = mathutils.Matrix(cam["camera_to_world"])
        scene.collection.objects.link(cam_obj)
        scene.camera = cam_obj
        toward_light = tuple(view["light"]["toward_light"])
        obj.data.materials.clear()
        obj.data.materials.append(toon_emission_material(toward_light))
        co = numpy.empty(len(obj.data.vertices) * 3, dtype=numpy.float32)
        obj.data.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3)
        mesh_info = {"lo": co.min(axis=0).tolist(), "hi": co.max(axis=0).tolist(),
                     "faces": len(obj.data.polygons)}
    else:
        t0 = time.perf_counter()
        bpy.ops.import_scene.gltf(filepath=a.gltf, import_shading="NORMALS")
        times["import"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        # A primitive without NORMAL comes in flat shaded; toonkit gives it smooth (angle-weighted)
        # vertex normals, so shade it smooth as the PLY path does.
        for o in scene.objects:
            if o.type == "MESH" and not o.data.has_custom_normals:
                o.data.polygons.foreach_set("use_smooth", [True] * len(o.data.polygons))
                o.data.update()
        times["smooth"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        cams = [o for o in scene.objects if o.type == "CAMERA"]
        suns = [o for o in scene.objects if o.type == "LIGHT" and o.data.type == "SUN"]
        if not cams or not suns:
            raise SystemExit(f"blender_frame.py: {a.gltf}: needs a camera and a sun")
        scene.camera = cams[0]
        toward_light = tuple((suns[0].matrix_world.to_3x3() @ mathutils.Vector((0, 0, 1))).normalized())
        for mat in list(bpy.data.materials):
            bsdf = next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None) if mat.use_nodes else None
            base = tuple(bsdf.inputs["Base Color"].default_value)[:3] if bsdf else (1.0, 1.0, 1.0)
            toon = toon_emission_material(toward_light, base)
            for o in scene.objects:
                if o.type == "MESH":
                    for slot in o.material_slots:
                        if slot.material == mat:
                            slot.material = toon
    setup_render(scene, a)
    times["setup"] = time.perf_counter() - t0

    frames = {}
    if a.frames is None:
        t0 = time.perf_counter()
        bpy.ops.render.render()
        times["render"] = time.perf_counter() - t0
        if a.out:
            t0 = time.perf_counter()
            save_image(scene, a.out)
            times["write"] = time.perf_counter() - t0
    else:
        cameras, writes = {}, {}
        for number in a.frames:
            # frame_set evaluates the animation (a depsgraph update) outside the timed render: a
            # single frame's render also starts from a scene already evaluated.
            scene.frame_set(number)
            cameras[str(number)] = [list(row) for row in scene.camera.matrix_world]
            t0 = time.perf_counter()
            bpy.ops.render.render()
            frames[str(number)] = time.perf_counter() - t0
            if a.out:
                t0 = time.perf_counter()
                save_image(scene, numbered(a.out, number))
                writes[str(number)] = time.perf_counter() - t0
    result = {"times_s": times, "width": a.width, "height": a.height, "samples": a.samples,
              "freestyle": a.freestyle, "source": a.ply or a.gltf, "mesh": mesh_info, "threads": scene.render.threads,
              "blender": bpy.app.version_string}
    if a.frames is not None:
        result.update(frames=frames, camera_to_world=cameras, fps=scene.render.fps / scene.render.fps_base)
        if a.out:
            result["frames_write"] = writes
    print("blender_frame.py: " + json.dumps(result), flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=2)


main()

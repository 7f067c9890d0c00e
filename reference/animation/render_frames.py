"""Renders frames of an animation fixture with Blender 3.4 as references: one pass per run.

  blender -b --factory-startup -noaudio --python reference/animation/render_frames.py -- \
          FIXTURE PASS [--frames LIST] [--out DIR]

FIXTURE is a folder of reference/animation/ (bending_tube, camera_orbit, moving_light). The
scene is not imported from its scene.gltf: make_fixtures.build() makes it again in Blender,
exactly as it was exported, so these are renders of the scene the glTF came from. The passes
are those of reference/blender/render_references.py for stills (its functions are used):
  fill    Cycles, 1 sample, box filter 0.01 px, Standard view transform, transparent film;
          every material an emission of ramp(max_k N.L_k) * base colour (the style's exact
          constant ramp; white where max(N.E, 0)^power > threshold), L_k toward each light:
          the sun's +Z, or normalize(light position - P) for a point light (toonkit's toon
          takes the largest shade over its lights, which for white lights and a monotone ramp
          is the ramp of the largest N.L); the light directions are set again at every frame
                                                                     -> fill_####.png
  lines   Freestyle (silhouette, border, crease; settings.json crease angle) as a render pass
          over a transparent film, RGBA 8-bit                        -> lines_####.png
  vector  Cycles' Vector pass (motion blur off), with Depth and Alpha, into a 32-bit float
          EXR (PIZ, lossless): Vector.X/Y/Z/W, Depth.V, Alpha.V      -> vector_####.exr
          (--position adds the world Position pass, used to check the convention; not
          committed). Needs oiiotool. Convention: reference/animation/README.md
#### is Blender's frame number, 4 digits. LIST is "1,7,13", "1-48" or "1-48:4"; by default
settings.json frames.render (frames.vector for the vector pass). DIR is <FIXTURE>/frames by default. Each run also writes
DIR/timing_<PASS>.json: the seconds bpy.ops.render.render took for each frame (the scene
change to that frame, Cycles' sync and render, Freestyle, the compositor), Blender's version
and the thread count.
"""
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "blender"))

import bpy  # noqa: E402
import mathutils  # noqa: E402

import make_fixtures  # noqa: E402
import render_references as rr  # noqa: E402

PASSES = ("fill", "lines", "vector")


def parse_frames(text):
    frames = []
    for part in text.split(","):
        step = 1
        if ":" in part:
            part, s = part.split(":")
            step = int(s)
        if "-" in part:
            a, b = (int(x) for x in part.split("-"))
            frames += list(range(a, b + 1, step))
        else:
            frames.append(int(part))
    return frames


def parse_args(argv):
    args = argv[argv.index("--") + 1:] if "--" in argv else []
    opts = {"frames": None, "out": None, "position": False}
    rest = []
    i = 0
    while i < len(args):
        if args[i] in ("--frames", "--out"):
            opts[args[i][2:]] = args[i + 1]
            i += 2
        elif args[i] == "--position":
            opts["position"] = True
            i += 1
        elif args[i].startswith("--"):
            raise rr.RenderError(f"unknown option '{args[i]}'")
        else:
            rest.append(args[i])
            i += 1
    if len(rest) != 2 or rest[1] not in PASSES:
        raise rr.RenderError("usage: render_frames.py -- FIXTURE " + "|".join(PASSES) +
                             " [--frames LIST] [--out DIR]")
    return rest[0], rest[1], opts


def setup_film(scene):
    """What render_references.import_scene sets after its import: transparent film, no dither,
    the Standard view transform, a black world. And no stamp metadata in the files (date,
    render time): a frame rendered again is then the same bytes, not only the same pixels."""
    for attr in dir(scene.render):
        if attr.startswith("use_stamp"):
            setattr(scene.render, attr, False)
    rr.setup_film(scene)


def fill_materials(steps, specular, lights):
    """render_references.fill_materials for several, moving lights. Returns update(): sets every
    material's light inputs from the lights' current world matrices (call after frame_set)."""
    slots = []  # (light object, vector input to set, "sun" | "point")
    for mat in bpy.data.materials:
        if not mat.use_nodes:
            continue
        tree = mat.node_tree
        base_link, base_value = rr.base_colour_socket(tree, mat)
        geo = tree.nodes.new("ShaderNodeNewGeometry")
        fac = None
        for ob in lights:
            ndotl = tree.nodes.new("ShaderNodeVectorMath")
            ndotl.operation = "DOT_PRODUCT"
            tree.links.new(geo.outputs["Normal"], ndotl.inputs[0])
            if ob.data.type == "SUN":
                slots.append((ob, ndotl.inputs[1], "sun"))
            else:  # point (and spot, drawn as a point, as toonkit does): toward the light from P
                sub = tree.nodes.new("ShaderNodeVectorMath")
                sub.operation = "SUBTRACT"
                tree.links.new(geo.outputs["Position"], sub.inputs[1])
                slots.append((ob, sub.inputs[0], "point"))
                norm = tree.nodes.new("ShaderNodeVectorMath")
                norm.operation = "NORMALIZE"
                tree.links.new(sub.outputs["Vector"], norm.inputs[0])
                tree.links.new(norm.outputs["Vector"], ndotl.inputs[1])
            if fac is None:
                fac = ndotl.outputs["Value"]
            else:
                mx = tree.nodes.new("ShaderNodeMath")
                mx.operation = "MAXIMUM"
                tree.links.new(fac, mx.inputs[0])
                tree.links.new(ndotl.outputs["Value"], mx.inputs[1])
                fac = mx.outputs["Value"]
        shade = rr.add_exact_ramp(tree, steps, fac)
        colour = rr.multiply_by_base(tree, shade, base_link, base_value).outputs["Color"]
        if specular is not None:
            colour = rr.add_highlight(tree, geo, colour, specular)
        rr.emit(tree, colour)

    def update():
        for ob, socket, kind in slots:
            m = ob.matrix_world
            if kind == "sun":  # a sun shines along its local -Z; L points toward it
                socket.default_value = (m.to_3x3() @ mathutils.Vector((0, 0, 1))).normalized()
            else:
                socket.default_value = m.translation
    return update


def timed_render(scene, frame, update, write_still):
    t0 = time.perf_counter()
    scene.frame_set(frame)
    update()
    bpy.ops.render.render(write_still=write_still)
    return time.perf_counter() - t0


def render_compositor_frames(scene, frames, update, out_dir, prefix, ext, slots, fmt, depth):
    """Renders each frame through a File Output node and moves what it wrote to
    out_dir/<prefix>_####.<ext>; returns {frame: seconds}."""
    times = {}
    tmp = tempfile.mkdtemp(prefix="toonkit_anim_")
    try:
        base = os.path.join(tmp, "out_") if fmt == "OPEN_EXR_MULTILAYER" else tmp + os.sep
        rr.compositor_output(scene, slots, fmt, depth, base)
        for f in frames:
            times[f] = timed_render(scene, f, update, False)
            written = [os.path.join(tmp, x) for x in os.listdir(tmp)]
            if len(written) != 1:
                raise rr.RenderError(f"frame {f}: compositor wrote {len(written)} files, expected one: {written}")
            shutil.move(written[0], os.path.join(out_dir, f"{prefix}_{f:04d}.{ext}"))
            print(f"render_frames.py: {prefix} frame {f}: {times[f]:.2f} s")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return times


def keep_channels(full, out, position):
    """The render result's multilayer EXR (Combined RGBA, Depth, Vector, ...; ViewLayer.*)
    reduced to Vector.X/Y/Z/W, Depth.V and Alpha.V (Combined.A), 32-bit float, PIZ (lossless;
    smaller than ZIP on these floats), by oiiotool; with position, Position.X/Y/Z too."""
    src = ["ViewLayer.Vector.X", "ViewLayer.Vector.Y", "ViewLayer.Vector.Z", "ViewLayer.Vector.W",
           "ViewLayer.Depth.Z", "ViewLayer.Combined.A"]
    dst = ["Vector.X", "Vector.Y", "Vector.Z", "Vector.W", "Depth.V", "Alpha.V"]
    if position:
        src += ["ViewLayer.Position.X", "ViewLayer.Position.Y", "ViewLayer.Position.Z"]
        dst += ["Position.X", "Position.Y", "Position.Z"]
    # no attributes that change from run to run (Blender's render times, oiiotool's history)
    cmd = ["oiiotool", "--nosoftwareattrib", full, "--ch", ",".join(src), "--chnames", ",".join(dst),
           "--eraseattrib", "cycles.*", "--eraseattrib", "RenderTime", "--eraseattrib", "Date",
           "-d", "float", "--compression", "piz", "-o", out]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise rr.RenderError(f"{' '.join(cmd)}: {r.stderr.strip()}")


def main():
    name, which, opts = parse_args(sys.argv)
    t_start = time.perf_counter()
    scene, settings = make_fixtures.build(name)
    fixture_dir = os.path.join(HERE, name)
    style_path = os.path.join(fixture_dir, "style.json")
    style = rr.load_json(style_path)
    steps = rr.ramp_steps(style, style_path)
    default = settings["frames"]["vector" if which == "vector" else "render"]
    spec = opts["frames"] or default
    frames = parse_frames(spec) if isinstance(spec, str) else list(spec)
    out_dir = os.path.abspath(opts["out"] or os.path.join(fixture_dir, "frames"))
    os.makedirs(out_dir, exist_ok=True)
    setup_film(scene)
    rr.setup_cycles(scene, settings)
    scene.render.use_motion_blur = settings["cycles"]["motion_blur"]
    lights = sorted((o for o in scene.objects if o.type == "LIGHT"), key=lambda o: o.name)
    cams = [o for o in scene.objects if o.type == "CAMERA"]
    if len(cams) != 1 or not lights:
        raise rr.RenderError(f"{name}: expected one camera and at least one light")
    scene.camera = cams[0]
    t_setup = time.perf_counter() - t_start

    times = {}
    if which == "fill":
        update = fill_materials(steps, rr.specular_settings(style, style_path), lights)
        scene.render.image_settings.file_format = "PNG"
        scene.render.image_settings.color_mode = "RGBA"
        scene.render.image_settings.color_depth = "8"
        scene.render.image_settings.compression = 90
        for f in frames:
            scene.render.filepath = os.path.join(out_dir, f"fill_{f:04d}.png")
            times[f] = timed_render(scene, f, update, True)
            print(f"render_frames.py: fill frame {f}: {times[f]:.2f} s")
    elif which == "lines":
        update = fill_materials(steps, None, lights)  # cheap surfaces: only the lines are kept
        rr.setup_freestyle(scene, style, settings)
        times = render_compositor_frames(scene, frames, update, out_dir, "lines", "png",
                                         {"lines": "Freestyle"}, "PNG", "8")
    elif which == "vector":
        # not through a compositor File Output node: its Vector input keeps only X, Y, Z (the
        # motion to the next frame loses its second component); the render result written as
        # a multilayer EXR keeps all four
        vl = scene.view_layers[0]
        vl.use_pass_combined = False
        vl.use_pass_vector = True
        vl.use_pass_z = True
        vl.use_pass_position = opts["position"]
        update = fill_materials(steps, None, lights)
        im = scene.render.image_settings
        im.file_format = "OPEN_EXR_MULTILAYER"
        im.color_depth = "32"
        im.exr_codec = "ZIP"
        if shutil.which("oiiotool") is None:
            raise rr.RenderError("oiiotool not found (scripts/setup.sh --references): it keeps the vector EXR's passes")
        tmp = tempfile.mkdtemp(prefix="toonkit_anim_")
        try:
            for f in frames:
                full = os.path.join(tmp, f"full_{f:04d}.exr")
                scene.render.filepath = full
                times[f] = timed_render(scene, f, update, True)
                keep_channels(full, os.path.join(out_dir, f"vector_{f:04d}.exr"), opts["position"])
                print(f"render_frames.py: vector frame {f}: {times[f]:.2f} s")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    record = {
        "fixture": name, "pass": which, "blender": bpy.app.version_string,
        "threads": scene.render.threads, "image": [scene.render.resolution_x, scene.render.resolution_y],
        "setup_seconds": round(t_setup, 3),
        "frame_seconds": {str(f): round(t, 3) for f, t in times.items()},
    }
    with open(os.path.join(out_dir, f"timing_{which}.json"), "w") as fh:
        json.dump(record, fh, indent=1)
        fh.write("\n")
    print(f"render_frames.py: {which}: {len(frames)} frame(s) in {out_dir}")


try:
    main()
except (rr.RenderError, make_fixtures.FixtureError) as e:
    print(f"render_frames.py: error: {e}", file=sys.stderr)
    sys.exit(1)

"""Coverage of the toonkit engine's conversion against Cycles' own, in Blender (Blender side).

  blender -b --factory-startup -noaudio --addons toonkit_blender --python-exit-code 1 \
      --python tests/blender/camera_cases.py -- OUT.json

One scene holds what the reference scenes do not: a cube with a Subdivision and an Array
modifier (evaluated geometry, quads), a cylinder with n-gon caps, a collection instanced twice
by empties (depsgraph instances), a mesh with two materials, a text object (to_mesh) and four
cones instanced by geometry nodes. For each camera case (sensor
fit, lens shift, orthographic, portrait and landscape, a resolution percentage) it renders the
coverage twice: Cycles' Alpha (1 sample at the pixel centre, box filter 0.01 px, transparent
film: the reference suite's sampling, render_references.setup_cycles) and toonkit's A through
the engine's own conversion (engine.render_frame, cropped as the engine crops). Writes
{case: {"pixels", "covered", "differ", "ids"}} to OUT.json.
"""
import json
import math
import os
import sys

import addon_utils
import bpy
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "reference", "blender"))
import render_references as rr  # noqa: E402

CASES = {
    # name: (resolution x, y, percentage, camera type, sensor fit, shift x, shift y, ortho scale)
    "auto_landscape_shift": (200, 120, 100, "PERSP", "AUTO", 0.1, 0.0, None),
    "vertical_portrait_shift": (120, 200, 100, "PERSP", "VERTICAL", 0.0, -0.05, None),
    "horizontal_half_size": (320, 200, 50, "PERSP", "HORIZONTAL", 0.0, 0.0, None),
    "ortho_auto_portrait": (120, 180, 100, "ORTHO", "AUTO", 0.0, 0.0, 7.0),
    "ortho_horizontal_shift": (200, 120, 100, "ORTHO", "HORIZONTAL", -0.1, 0.05, 9.0),
}


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("toonkit_blender", default_set=True)
    scene = bpy.context.scene
    red, blue = bpy.data.materials.new("red"), bpy.data.materials.new("blue")
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(-2.0, 0.0, 0.5))
    cube = bpy.context.object
    subsurf = cube.modifiers.new("subdivide", "SUBSURF")
    subsurf.levels = subsurf.render_levels = 1  # the viewport depsgraph here, the render one in Cycles
    array = cube.modifiers.new("array", "ARRAY")
    array.count, array.relative_offset_displace = 3, (0.0, 1.5, 0.0)
    bpy.ops.mesh.primitive_cylinder_add(vertices=9, radius=0.6, depth=1.4, location=(1.0, -1.0, 0.7),
                                        end_fill_type="NGON")
    cyl = bpy.context.object
    cyl.data.materials.append(red)
    cyl.data.materials.append(blue)
    for k, poly in enumerate(cyl.data.polygons):
        poly.material_index = k % 2
    coll = bpy.data.collections.new("instanced")
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=2, radius=0.5)
    ball = bpy.context.object
    for c in ball.users_collection:
        c.objects.unlink(ball)
    coll.objects.link(ball)
    for k, (x, y) in enumerate(((1.5, 1.5), (0.0, 2.5))):
        empty = bpy.data.objects.new(f"instance{k}", None)
        empty.instance_type, empty.instance_collection = "COLLECTION", coll
        empty.location = (x, y, 0.5 + 0.3 * k)
        scene.collection.objects.link(empty)
    # a text object (converted through to_mesh, as curves, surfaces and metaballs are)
    bpy.ops.object.text_add(location=(-1.0, -2.5, 0.0), rotation=(math.radians(90), 0.0, math.radians(40)))
    text = bpy.context.object
    text.data.body, text.data.extrude = "tk", 0.1
    # geometry-nodes instances: a cone on each corner of a plane
    tree = bpy.data.node_groups.new("cones", "GeometryNodeTree")
    tree.inputs.new("NodeSocketGeometry", "Geometry")
    tree.outputs.new("NodeSocketGeometry", "Geometry")
    group_in, group_out = tree.nodes.new("NodeGroupInput"), tree.nodes.new("NodeGroupOutput")
    to_points, on_points = tree.nodes.new("GeometryNodeMeshToPoints"), tree.nodes.new("GeometryNodeInstanceOnPoints")
    cone = tree.nodes.new("GeometryNodeMeshCone")
    cone.inputs["Vertices"].default_value, cone.inputs["Depth"].default_value = 12, 0.6
    cone.inputs["Radius Bottom"].default_value = 0.25
    tree.links.new(group_in.outputs[0], to_points.inputs["Mesh"])
    tree.links.new(to_points.outputs["Points"], on_points.inputs["Points"])
    tree.links.new(cone.outputs["Mesh"], on_points.inputs["Instance"])
    tree.links.new(on_points.outputs["Instances"], group_out.inputs[0])
    bpy.ops.mesh.primitive_plane_add(size=1.6, location=(3.0, 1.0, 0.3))
    bpy.context.object.modifiers.new("cones", "NODES").node_group = tree
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(cam)
    cam.location = (7.0, -8.0, 5.0)
    cam.rotation_euler = (math.radians(65), 0.0, math.radians(42))
    scene.camera = cam
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    scene.collection.objects.link(sun)
    settings = {"cycles": {"device": "CPU", "samples": 1, "seed": 0, "filter_width_px": 0.01, "threads": 2}}
    rr.setup_cycles(scene, settings)
    rr.setup_film(scene)
    return scene, cam


def cycles_alpha(scene, path):
    fmt = scene.render.image_settings
    fmt.file_format, fmt.color_mode, fmt.color_depth = "OPEN_EXR", "RGBA", "32"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path, check_existing=False)
    w, h = img.size
    px = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return px.reshape(h, w, 4)[::-1, :, 3]  # rows top to bottom, as toonkit's


def main():
    out = sys.argv[sys.argv.index("--") + 1]
    from toonkit_blender import engine
    scene, cam = build()
    results = {}
    for name, (w, h, pct, kind, fit, sx, sy, ortho) in CASES.items():
        r = scene.render
        r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, pct
        cam.data.type, cam.data.sensor_fit = kind, fit
        cam.data.shift_x, cam.data.shift_y = sx, sy
        if ortho:
            cam.data.ortho_scale = ortho
        ours_frame, conv, _style, warnings, _t = engine.render_frame(bpy.context.evaluated_depsgraph_get())
        x, y, cw, ch = conv.crop
        ours = ours_frame.aov("A")[y:y + ch, x:x + cw]
        theirs = cycles_alpha(scene, os.path.join(os.path.dirname(out), f"{name}.exr"))
        results[name] = {"size": [cw, ch], "cycles_size": list(theirs.shape[::-1]),
                         "pixels": int(ours.size), "covered": int((theirs > 0.5).sum()),
                         "differ": int(((ours > 0.5) != (theirs > 0.5)).sum()) if ours.shape == theirs.shape else -1,
                         "warnings": warnings, "counts": conv.counts}
        print(f"camera_cases.py: {name}: {results[name]}")
    with open(out, "w") as f:
        json.dump(results, f, indent=1)


main()

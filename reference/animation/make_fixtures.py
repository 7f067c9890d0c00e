"""Builds each animation fixture in Blender from code and its settings.json, exports it as glTF.

  blender -b --factory-startup -noaudio --python reference/animation/make_fixtures.py -- \
          [--out DIR] [FIXTURE ...]

FIXTURE names a folder of reference/animation/ holding settings.json (all of them when none
is given): bending_tube, camera_orbit, moving_light. The scene is written to
<out>/<FIXTURE>/scene.gltf + scene.bin (<out> is reference/animation by default) by Blender's
own exporter with the options in settings.json "export" (GLTF_SEPARATE, +Y up, animations
sampled every frame, skins with all influences, shape keys as morph targets), and, for each
entry of "export_variants", <FIXTURE>/<variant>.gltf + .bin with those options changed.

Positions in settings.json are in glTF axes (Y up); Blender (x, y, z) = glTF (x, -z, y).
Unlike reference/scenes, node transforms are not baked: the fixtures test the node hierarchy,
so objects keep their location and rotation as node TRS.

render_frames.py imports this file and calls build() to make the same scene again (no .blend
is stored, nothing is imported from the glTF): the references are renders of the Blender scene
the glTF was exported from.
"""
import json
import math
import os
import sys

import bmesh
import bpy
import mathutils
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = ("bending_tube", "camera_orbit", "moving_light")

# glTF (Y up) to Blender (Z up): Blender (x, y, z) = glTF (x, -z, y)
GLTF_TO_BLENDER = mathutils.Matrix(((1, 0, 0), (0, 0, -1), (0, 1, 0)))


class FixtureError(Exception):
    pass


def to_blender(v):
    return GLTF_TO_BLENDER @ mathutils.Vector(v)


def load_settings(name):
    path = os.path.join(HERE, name, "settings.json")
    if not os.path.isfile(path):
        raise FixtureError(f"{path}: not found")
    with open(path) as f:
        return json.load(f)


def new_scene(settings):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.resolution_x = settings["image"]["width"]
    scene.render.resolution_y = settings["image"]["height"]
    scene.render.resolution_percentage = 100
    fr = settings["frames"]
    scene.frame_start, scene.frame_end = fr["start"], fr["end"]
    scene.render.fps, scene.render.fps_base = fr["fps"], 1.0
    return scene


def link(ob):
    bpy.context.scene.collection.objects.link(ob)
    return ob


def material(name, color):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Specular"].default_value = 0.0
    bsdf.inputs["Roughness"].default_value = 1.0
    return mat


def set_interpolation(id_data, kind):
    """Every key of the datablock's action gets this interpolation (LINEAR, CONSTANT, BEZIER)."""
    action = id_data.animation_data.action
    for fc in action.fcurves:
        for kp in fc.keyframe_points:
            kp.interpolation = kind


def look_at_matrix(position, target):
    pos, tgt = to_blender(position), to_blender(target)
    # a camera looks down its -Z with its +Y up (Blender's +Z projected)
    rot = (tgt - pos).to_track_quat("-Z", "Y").to_matrix().to_4x4()
    return mathutils.Matrix.Translation(pos) @ rot


def add_camera(settings, parent=None):
    c = settings["camera"]
    cam = bpy.data.cameras.new(c["name"])
    cam.type = "PERSP"
    cam.sensor_fit = "VERTICAL"
    cam.sensor_height = 24.0
    cam.lens = 12.0 / math.tan(math.radians(c["yfov_degrees"]) / 2)
    cam.clip_start, cam.clip_end = c["znear"], c["zfar"]
    ob = link(bpy.data.objects.new(c["name"], cam))
    ob.matrix_world = look_at_matrix(c["position"], c["target"])
    if parent is not None:
        ob.parent = parent  # parent at identity when this runs: the local matrix is the world one
    bpy.context.scene.camera = ob
    return ob


def add_static_sun(light):
    sun = bpy.data.lights.new(light["name"], "SUN")
    sun.energy = light["strength"]
    ob = link(bpy.data.objects.new(light["name"], sun))
    # a sun shines along its local -Z: its +Z points toward the light
    toward = to_blender(light["toward_light"]).normalized()
    ob.matrix_world = toward.to_track_quat("Z", "Y").to_matrix().to_4x4()
    return ob


def smooth_all(mesh):
    for p in mesh.polygons:
        p.use_smooth = True


def set_angle_weighted_normals(mesh):
    """Smooth vertex normals (unit face normals weighted by corner angle, summed in numpy) set
    as custom normals, as reference/scenes/make_scenes.py does: Blender's own vertex normals
    are summed in threads and change in the last bit from run to run (seen on the UV sphere),
    which made the exported scene.bin differ between runs."""
    mesh.calc_loop_triangles()
    tri = np.empty(3 * len(mesh.loop_triangles), dtype=np.int64)
    mesh.loop_triangles.foreach_get("vertices", tri)
    tri = tri.reshape(-1, 3)
    co = np.empty(3 * len(mesh.vertices))
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    p = co[tri]
    face_n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    face_n /= np.maximum(np.linalg.norm(face_n, axis=1, keepdims=True), 1e-300)
    normals = np.zeros_like(co)
    for k in range(3):
        e1 = p[:, (k + 1) % 3] - p[:, k]
        e2 = p[:, (k + 2) % 3] - p[:, k]
        cos = (e1 * e2).sum(1) / np.maximum(np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300)
        np.add.at(normals, tri[:, k], face_n * np.arccos(np.clip(cos, -1, 1))[:, None])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 0, normals / np.maximum(length, 1e-300), [0, 0, 1])
    mesh.use_auto_smooth = True
    mesh.auto_smooth_angle = math.pi
    mesh.normals_split_custom_set_from_vertices([tuple(n) for n in normals])


# ---------------------------------------------------------------------------------------------
# bending_tube

def tube_mesh(t):
    """Capped cylinder along Blender +Z (glTF +Y) from 0 to length; ring k at z = length k / rings."""
    r, length, nseg, nring = t["radius"], t["length"], t["segments"], t["rings"]
    verts, faces = [], []
    for k in range(nring + 1):
        z = length * k / nring
        for j in range(nseg):
            a = 2 * math.pi * j / nseg
            verts.append((r * math.cos(a), r * math.sin(a), z))
    for k in range(nring):
        for j in range(nseg):
            a, b = k * nseg + j, k * nseg + (j + 1) % nseg
            faces.append((a, b, b + nseg, a + nseg))  # (tangent x up) points outward
    faces.append(tuple(reversed(range(nseg))))                       # bottom cap, facing -Z
    faces.append(tuple(nring * nseg + j for j in range(nseg)))       # top cap, facing +Z
    mesh = bpy.data.meshes.new("tube")
    mesh.from_pydata(verts, [], faces)
    smooth_all(mesh)
    # smooth sides, flat caps: the exporter writes split normals along the cap edge
    mesh.use_auto_smooth = True
    mesh.auto_smooth_angle = math.radians(t["auto_smooth_degrees"])
    mesh.validate()
    mesh.update()
    return mesh


def build_bending_tube(settings):
    scene = new_scene(settings)
    t = settings["tube"]
    nb, length = t["bones"], t["length"]
    bone_len = length / nb

    arm = bpy.data.armatures.new("rig")
    arm_ob = link(bpy.data.objects.new("rig", arm))
    bpy.context.view_layer.objects.active = arm_ob
    bpy.ops.object.mode_set(mode="EDIT")
    prev = None
    names = []
    for i in range(nb):
        eb = arm.edit_bones.new(f"bone{i + 1}")
        eb.head = (0, 0, i * bone_len)
        eb.tail = (0, 0, (i + 1) * bone_len)
        eb.roll = 0.0
        if prev is not None:
            eb.parent = prev
            eb.use_connect = True
        prev = eb
        names.append(eb.name)
    bpy.ops.object.mode_set(mode="OBJECT")

    mesh = tube_mesh(t)
    ob = link(bpy.data.objects.new("tube", mesh))
    ob.parent = arm_ob
    mod = ob.modifiers.new("rig", "ARMATURE")
    mod.object = arm_ob
    mesh.materials.append(material("tube", t["color"]))

    # smooth weights: w_i = (1 - d_i / R)^2 for the distance d_i along the axis from bone i's
    # middle, R = weight_radius_bones bone lengths, normalised; R = 2.5 gives most vertices
    # 4 or 5 influences (exported as JOINTS_0/WEIGHTS_0 + JOINTS_1/WEIGHTS_1)
    radius = t["weight_radius_bones"] * bone_len
    groups = [ob.vertex_groups.new(name=n) for n in names]
    for v in mesh.vertices:
        z = v.co.z
        w = [max(0.0, 1.0 - abs(z - (i + 0.5) * bone_len) / radius) ** 2 for i in range(nb)]
        s = sum(w)
        for i, wi in enumerate(w):
            if wi > 0:
                groups[i].add([v.index], wi / s, "REPLACE")

    # the bend: every bone but the root turns bend/(nb-1) about its X (Blender X: the tube
    # bends toward Blender -Y, glTF +Z), identity at the first and last key
    k0, k1, k2 = t["bend_keys"]
    per_bone = math.radians(t["bend_degrees"]) / (nb - 1)
    for i, n in enumerate(names):
        pb = arm_ob.pose.bones[n]
        pb.rotation_mode = "QUATERNION"
        for frame, angle in ((k0, 0.0), (k1, per_bone if i > 0 else 0.0), (k2, 0.0)):
            pb.rotation_quaternion = mathutils.Quaternion((1, 0, 0), angle)
            pb.keyframe_insert("rotation_quaternion", frame=frame)

    # the shape key: side vertices pushed out radially by amount * exp(-((z - c) / width)^2)
    b = t["bulge"]
    ob.shape_key_add(name="Basis", from_mix=False)
    key = ob.shape_key_add(name="Bulge", from_mix=False)
    for v in mesh.vertices:
        radial = mathutils.Vector((v.co.x, v.co.y, 0))
        if radial.length < 0.5 * t["radius"]:
            continue
        # caps move with their rim: the rim vertices are the cap polygon's own vertices
        f = b["amount"] * math.exp(-((v.co.z - b["center"]) / b["width"]) ** 2)
        key.data[v.index].co = v.co + radial.normalized() * f
    for frame, value in b["keys"]:
        key.value = value
        key.keyframe_insert("value", frame=frame)

    add_camera(settings)
    for light in settings["lights"]:
        add_static_sun(light)
    scene.frame_set(settings["frames"]["start"])
    return scene


# ---------------------------------------------------------------------------------------------
# camera_orbit

def primitive(obj):
    kind = obj["type"]
    loc = tuple(to_blender(obj["location"]))
    if kind == "plane":
        bpy.ops.mesh.primitive_plane_add(size=obj["size"], location=loc)
    elif kind == "torus":
        bpy.ops.mesh.primitive_torus_add(major_radius=obj["major_radius"], minor_radius=obj["minor_radius"],
                                         major_segments=obj["major_segments"],
                                         minor_segments=obj["minor_segments"], location=loc)
    elif kind == "cube":
        bpy.ops.mesh.primitive_cube_add(size=obj["size"], location=loc)
    elif kind == "uv_sphere":
        return sphere(obj)
    elif kind == "monkey":
        bpy.ops.mesh.primitive_monkey_add(size=obj["size"], location=loc)
    else:
        raise FixtureError(f"objects[{obj['name']}].type: unknown '{kind}'")
    ob = bpy.context.active_object
    ob.name = ob.data.name = obj["name"]
    if "rotation_degrees" in obj:  # glTF axes, applied X then Y then Z about the world axes
        rx, ry, rz = (math.radians(a) for a in obj["rotation_degrees"])
        rot = (mathutils.Matrix.Rotation(rz, 3, "Z") @ mathutils.Matrix.Rotation(ry, 3, "Y")
               @ mathutils.Matrix.Rotation(rx, 3, "X"))
        ob.rotation_euler = (GLTF_TO_BLENDER @ rot @ GLTF_TO_BLENDER.transposed()).to_euler("XYZ")
    if obj.get("subdivision_levels", 0) > 0:
        sub = ob.modifiers.new("subdivision", "SUBSURF")
        sub.levels = sub.render_levels = obj["subdivision_levels"]
        bpy.ops.object.modifier_apply(modifier=sub.name)
    if kind in ("torus", "uv_sphere", "monkey"):
        smooth_all(ob.data)
        set_angle_weighted_normals(ob.data)
    ob.data.materials.clear()
    ob.data.materials.append(material(obj["name"], obj["color"]))
    return ob


def sphere(obj):
    """A UV sphere from its own vertices (poles single, triangle fans) with analytic normals:
    Blender's primitive_uv_sphere_add gave normals (and so the exporter's vertex order) that
    changed in the last bit from run to run, even with custom normals set."""
    r, nu, nv = obj["radius"], obj["segments"], obj["rings"]
    verts = [(0.0, 0.0, r)]
    for j in range(1, nv):
        theta = math.pi * j / nv
        for i in range(nu):
            phi = 2 * math.pi * i / nu
            verts.append((r * math.sin(theta) * math.cos(phi), r * math.sin(theta) * math.sin(phi), r * math.cos(theta)))
    verts.append((0.0, 0.0, -r))
    ring = lambda j, i: 1 + (j - 1) * nu + i % nu
    faces = [(0, ring(1, i), ring(1, i + 1)) for i in range(nu)]
    for j in range(1, nv - 1):
        faces += [(ring(j, i), ring(j + 1, i), ring(j + 1, i + 1), ring(j, i + 1)) for i in range(nu)]
    south = len(verts) - 1
    faces += [(ring(nv - 1, i), south, ring(nv - 1, i + 1)) for i in range(nu)]
    mesh = bpy.data.meshes.new(obj["name"])
    mesh.from_pydata(verts, [], faces)
    smooth_all(mesh)
    mesh.use_auto_smooth = True
    mesh.auto_smooth_angle = math.pi
    mesh.normals_split_custom_set_from_vertices([tuple(mathutils.Vector(v).normalized()) for v in verts])
    mesh.validate(clean_customdata=False)
    mesh.update()
    mesh.materials.append(material(obj["name"], obj["color"]))
    ob = link(bpy.data.objects.new(obj["name"], mesh))
    ob.location = to_blender(obj["location"])
    return ob


def build_camera_orbit(settings):
    scene = new_scene(settings)
    for obj in settings["objects"]:
        primitive(obj)
    orbit = settings["camera"]["orbit"]
    if list(orbit["axis"]) != [0, 1, 0]:
        raise FixtureError("camera.orbit.axis: only [0, 1, 0] (glTF up) is built")
    pivot = link(bpy.data.objects.new(orbit["parent"], None))  # an empty at the origin
    pivot.empty_display_type = "PLAIN_AXES"
    add_camera(settings, parent=pivot)
    for frame, degrees in orbit["keys"]:
        pivot.rotation_euler = (0, 0, math.radians(degrees))  # about Blender Z = glTF Y
        pivot.keyframe_insert("rotation_euler", frame=frame)
    set_interpolation(pivot, orbit["interpolation"])
    for light in settings["lights"]:
        add_static_sun(light)
    scene.frame_set(settings["frames"]["start"])
    return scene


# ---------------------------------------------------------------------------------------------
# moving_light

def build_moving_light(settings):
    scene = new_scene(settings)
    for obj in settings["objects"]:
        primitive(obj)
    add_camera(settings)
    for light in settings["lights"]:
        if light["type"] == "sun":
            sun = bpy.data.lights.new(light["name"], "SUN")
            sun.energy = light["strength"]
            ob = link(bpy.data.objects.new(light["name"], sun))
            # +Z toward the light: tilted from the zenith toward Blender -Y (glTF +Z, the
            # camera's side) by 90 - elevation, then turned about the up axis by the azimuth
            tilt = math.radians(90.0 - light["elevation_degrees"])
            for frame, azimuth in light["azimuth_keys"]:
                ob.rotation_euler = (tilt, 0.0, math.radians(azimuth))
                ob.keyframe_insert("rotation_euler", frame=frame)
            set_interpolation(ob, light["interpolation"])
        elif light["type"] == "point":
            pt = bpy.data.lights.new(light["name"], "POINT")
            pt.energy = light["power_w"]
            pt.shadow_soft_size = 0.0
            ob = link(bpy.data.objects.new(light["name"], pt))
            for frame, pos in light["keys"]:
                ob.location = to_blender(pos)
                ob.keyframe_insert("location", frame=frame)
            set_interpolation(ob, light["interpolation"])
        else:
            raise FixtureError(f"lights[{light['name']}].type: unknown '{light['type']}'")
    scene.frame_set(settings["frames"]["start"])
    return scene


BUILDERS = {"bending_tube": build_bending_tube, "camera_orbit": build_camera_orbit,
            "moving_light": build_moving_light}


def build(name):
    """Builds fixture NAME in a fresh Blender scene; returns (scene, settings)."""
    if name not in BUILDERS:
        raise FixtureError(f"unknown fixture '{name}' (one of: {', '.join(FIXTURES)})")
    settings = load_settings(name)
    return BUILDERS[name](settings), settings


def export(settings, path):
    options = dict(settings["export"])
    bpy.ops.export_scene.gltf(
        filepath=path, export_cameras=True, export_lights=True, export_normals=True,
        export_texcoords=True, export_materials="EXPORT", export_extras=False,
        export_tangents=False, export_colors=False, use_selection=False, **options)


def parse_args(argv):
    args = argv[argv.index("--") + 1:] if "--" in argv else []
    out, names = HERE, []
    i = 0
    while i < len(args):
        if args[i] == "--out":
            out = args[i + 1]
            i += 2
        elif args[i].startswith("--"):
            raise FixtureError(f"unknown option '{args[i]}'")
        else:
            names.append(args[i])
            i += 1
    return out, names or list(FIXTURES)


def main():
    out, names = parse_args(sys.argv)
    for name in names:
        scene, settings = build(name)
        d = os.path.join(out, name)
        os.makedirs(d, exist_ok=True)
        export(settings, os.path.join(d, "scene.gltf"))
        print(f"make_fixtures.py: wrote {os.path.join(d, 'scene.gltf')}")
        # the same scene with other export options (e.g. keys as they are, not sampled:
        # CUBICSPLINE from Bezier keys, STEP from constant ones) for the loader's other paths
        for variant, overrides in settings.get("export_variants", {}).items():
            export(dict(settings, export=dict(settings["export"], **overrides)),
                   os.path.join(d, variant + ".gltf"))
            print(f"make_fixtures.py: wrote {os.path.join(d, variant + '.gltf')}")


if __name__ == "__main__":
    try:
        main()
    except (FixtureError, KeyError) as e:
        print(f"make_fixtures.py: error: {e}", file=sys.stderr)
        sys.exit(1)

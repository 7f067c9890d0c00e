"""Builds each reference scene in Blender from its settings.json and exports it as glTF.

  blender -b --factory-startup -noaudio --python reference/scenes/make_scenes.py -- \
          [--meshes DIR] [--out DIR] [SCENE ...]

SCENE names a folder of reference/scenes/ holding settings.json (all of them when none is
given). The scene is written to <out>/<SCENE>/scene.gltf (+ scene.bin, textures); <out> is
reference/scenes by default. --meshes is where reference/fetch_meshes.sh put the PLY files
(reference/meshes by default).

settings.json is the one place the scene is described, in glTF's axes (right-handed, Y up):
the camera (position, target, vertical field of view), the direction toward the sun, and the
objects. Geometry is built in glTF axes and converted to Blender's Z-up world with
  Blender (x, y, z) = glTF (x, -z, y),
the inverse of what the exporter's export_yup does, so the exported positions are the ones in
settings.json. Object transforms are baked into the vertices (every node is at identity), so
a reader needs no node hierarchy to place the meshes.
"""
import json
import math
import os
import struct
import sys

import bmesh
import bpy
import mathutils
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REFERENCE = os.path.dirname(HERE)

# glTF (Y up) to Blender (Z up): Blender (x, y, z) = glTF (x, -z, y)
GLTF_TO_BLENDER = mathutils.Matrix(((1, 0, 0), (0, 0, -1), (0, 1, 0)))


class SceneError(Exception):
    pass


def to_blender(v):
    return GLTF_TO_BLENDER @ mathutils.Vector(v)


def parse_args(argv):
    args = argv[argv.index("--") + 1:] if "--" in argv else []
    meshes = os.path.join(REFERENCE, "meshes")
    out = HERE
    names = []
    i = 0
    while i < len(args):
        if args[i] == "--meshes":
            meshes = args[i + 1]
            i += 2
        elif args[i] == "--out":
            out = args[i + 1]
            i += 2
        elif args[i].startswith("--"):
            raise SceneError(f"make_scenes.py: unknown option '{args[i]}'")
        else:
            names.append(args[i])
            i += 1
    if not names:
        names = sorted(d for d in os.listdir(HERE) if os.path.isfile(os.path.join(HERE, d, "settings.json")))
    return meshes, out, names


def read_ply(path):
    """Binary little-endian PLY as written by reference/convert_mesh.py: float x y z, uchar/int faces."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.find(b"end_header\n")
    if end < 0:
        raise SceneError(f"{path}: no end_header")
    header = data[:end].decode("ascii").split("\n")
    if "format binary_little_endian 1.0" not in header:
        raise SceneError(f"{path}: header: expected binary_little_endian (run reference/fetch_meshes.sh)")
    n_vert = int(next(l for l in header if l.startswith("element vertex")).split()[2])
    n_face = int(next(l for l in header if l.startswith("element face")).split()[2])
    body = data[end + len("end_header\n"):]
    positions = np.frombuffer(body, dtype="<f4", count=3 * n_vert).reshape(-1, 3).astype(np.float64)
    faces = np.frombuffer(body, dtype=[("n", "u1"), ("v", "<i4", 3)], count=n_face, offset=12 * n_vert)
    if (faces["n"] != 3).any():
        raise SceneError(f"{path}: faces: only triangles are read here")
    return positions, faces["v"].astype(np.int64)


def rotation_gltf(obj):
    """The object's rotation in glTF axes: about X, then about Y (degrees)."""
    rx = math.radians(obj.get("rotation_x_degrees", 0.0))
    ry = math.radians(obj.get("rotation_y_degrees", 0.0))
    return mathutils.Matrix.Rotation(ry, 3, "Y") @ mathutils.Matrix.Rotation(rx, 3, "X")


def new_mesh_object(name, verts_gltf, faces, uvs=None, smooth=False, normal_fn=None):
    """A mesh object from glTF-axis vertices and polygons.

    uvs are per vertex of the input and are stored per face corner, then coincident vertices
    are welded: the mesh is closed where the surface is (a UV seam or a flat-shaded cube edge
    is not a border for Freestyle), and the exporter splits vertices again where the UVs or
    normals differ. normal_fn(p) -> n, both in glTF axes, gives exact custom normals."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(to_blender(v)) for v in verts_gltf], [], [tuple(int(i) for i in f) for f in faces])
    if uvs is not None:
        layer = mesh.uv_layers.new(name="UVMap")
        for loop in mesh.loops:
            layer.data[loop.index].uv = uvs[loop.vertex_index]
    bm = bmesh.new()
    bm.from_mesh(mesh)
    bmesh.ops.remove_doubles(bm, verts=bm.verts, dist=1e-7)
    bm.to_mesh(mesh)
    bm.free()
    for p in mesh.polygons:
        p.use_smooth = smooth
    if normal_fn is not None:
        mesh.use_auto_smooth = True
        mesh.auto_smooth_angle = math.pi
        back = GLTF_TO_BLENDER.transposed()
        mesh.normals_split_custom_set_from_vertices(
            [tuple(to_blender(normal_fn(back @ v.co)).normalized()) for v in mesh.vertices])
    mesh.validate(clean_customdata=False)
    mesh.update()
    ob = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def make_uv_sphere(obj):
    r, c = obj["radius"], mathutils.Vector(obj["center"])
    nu, nv = obj["segments"], obj["rings"]
    verts, uvs, faces = [], [], []
    # a (rings + 1) x (segments + 1) grid: the seam column and the poles repeat vertices so
    # each corner gets its own UV; the weld in new_mesh_object joins them again
    for j in range(nv + 1):
        theta = math.pi * j / nv  # 0 at the top pole (+Y)
        for i in range(nu + 1):
            phi = 2 * math.pi * i / nu
            n = mathutils.Vector((math.sin(theta) * math.cos(phi), math.cos(theta), -math.sin(theta) * math.sin(phi)))
            verts.append(c + r * n)
            uvs.append((i / nu, 1 - j / nv))
    w = nu + 1
    for j in range(nv):
        for i in range(nu):
            a, b, cc, d = j * w + i, j * w + i + 1, (j + 1) * w + i + 1, (j + 1) * w + i
            if j == 0:
                faces.append((a, d, cc))          # top cap: triangles, no zero-area quads
            elif j == nv - 1:
                faces.append((a, d, b))           # bottom cap
            else:
                faces.append((a, d, cc, b))
    normal_fn = (lambda p: (p - c) / r) if obj.get("normals") == "analytic" else None
    ob = new_mesh_object(obj["name"], verts, faces, uvs=uvs, smooth=True, normal_fn=normal_fn)
    if "lower_material" in obj:
        # the lower hemisphere (faces below the centre's height) in a second material: the
        # equator is a material boundary on a smooth surface, neither a crease nor a border
        for poly in ob.data.polygons:
            below = sum(ob.data.vertices[v].co.z for v in poly.vertices) / len(poly.vertices) < to_blender(c).z
            poly.material_index = 1 if below else 0
    return ob


def make_torus(obj):
    big, small = obj["major_radius"], obj["minor_radius"]
    nu, nv = obj["major_segments"], obj["minor_segments"]
    rot, c = rotation_gltf(obj), mathutils.Vector(obj["center"])
    verts, uvs, faces = [], [], []
    for i in range(nu + 1):
        u = 2 * math.pi * i / nu
        ring = mathutils.Vector((math.cos(u), 0, -math.sin(u)))  # the axis is +Y before rotation
        for j in range(nv + 1):
            v = 2 * math.pi * j / nv
            tube = math.cos(v) * ring + mathutils.Vector((0, math.sin(v), 0))
            verts.append(c + rot @ (big * ring + small * tube))
            uvs.append((i / nu, j / nv))
    w = nv + 1
    for i in range(nu):
        for j in range(nv):
            a, b = i * w + j, (i + 1) * w + j
            faces.append((a, b, b + 1, a + 1))
    inv = rot.inverted()

    def normal_fn(p):
        q = inv @ (p - c)
        ring = mathutils.Vector((q.x, 0, q.z)).normalized()
        return rot @ (q - big * ring).normalized()
    return new_mesh_object(obj["name"], verts, faces, uvs=uvs, smooth=True,
                           normal_fn=normal_fn if obj.get("normals") == "analytic" else None)


def make_cube(obj):
    s, c, rot = obj["size"] / 2, mathutils.Vector(obj["center"]), rotation_gltf(obj)
    verts, uvs, faces = [], [], []
    # six faces, each a full 0..1 UV square; flat shading gives the exporter face normals
    axes = [((1, 0, 0), (0, 0, -1), (0, 1, 0)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
            ((0, 1, 0), (1, 0, 0), (0, 0, -1)), ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
            ((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (-1, 0, 0), (0, 1, 0))]
    for n, t, b in axes:
        n, t, b = map(mathutils.Vector, (n, t, b))
        k = len(verts)
        for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            verts.append(c + rot @ (s * (n + du * t + dv * b)))
            uvs.append(((du + 1) / 2, (dv + 1) / 2))
        faces.append((k, k + 1, k + 2, k + 3))
    return new_mesh_object(obj["name"], verts, faces, uvs=uvs, smooth=False)


def make_plane(obj):
    s, c = obj["size"] / 2, mathutils.Vector(obj["center"])
    verts = [c + mathutils.Vector(p) for p in ((-s, 0, s), (s, 0, s), (s, 0, -s), (-s, 0, -s))]
    uvs = [(0, 0), (1, 0), (1, 1), (0, 1)]
    return new_mesh_object(obj["name"], verts, [(0, 1, 2, 3)], uvs=uvs, smooth=False)


def make_ply(obj, meshes):
    path = os.path.join(meshes, obj["mesh"])
    if not os.path.isfile(path):
        raise SceneError(f"{path}: not found (run reference/fetch_meshes.sh)")
    positions, tris = read_ply(path)
    # fit: scale to the stated height, rotate about Y, bottom centre at "base"
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    scale = obj["height"] / (hi[1] - lo[1])
    centre = np.array([(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2])
    rot = np.array(rotation_gltf(obj))
    verts = ((positions - centre) * scale) @ rot.T + np.array(obj["base"])
    ob = new_mesh_object(obj["name"], verts, tris, smooth=obj.get("shading", "smooth") == "smooth")
    bm = bmesh.new()
    bm.from_mesh(ob.data)
    if obj.get("merge_distance", 0.0) > 0:
        bmesh.ops.remove_doubles(bm, verts=bm.verts, dist=obj["merge_distance"])
    # zero-area triangles have no normal: they would only add NaNs or noise downstream
    bmesh.ops.dissolve_degenerate(bm, edges=bm.edges, dist=1e-9)
    bm.to_mesh(ob.data)
    bm.free()
    if obj.get("shading", "smooth") == "smooth":
        set_angle_weighted_normals(ob.data)
    ob.data.update()
    return ob


def set_angle_weighted_normals(mesh):
    """Vertex normals as the sum of the adjacent triangles' unit normals weighted by their corner
    angles, set as custom normals. Blender computes the same weighting itself, but in parallel
    threads whose summation order changes the last bit from run to run; this is deterministic,
    so the exported scene.bin is the same on every run."""
    mesh.calc_loop_triangles()
    n_tri = len(mesh.loop_triangles)
    tri = np.empty(3 * n_tri, dtype=np.int64)
    mesh.loop_triangles.foreach_get("vertices", tri)
    tri = tri.reshape(-1, 3)
    co = np.empty(3 * len(mesh.vertices))
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    p = co[tri]                                      # (T, 3 corners, xyz)
    face_n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    face_n /= np.maximum(np.linalg.norm(face_n, axis=1, keepdims=True), 1e-300)
    normals = np.zeros_like(co)
    for k in range(3):
        e1 = p[:, (k + 1) % 3] - p[:, k]
        e2 = p[:, (k + 2) % 3] - p[:, k]
        cos = (e1 * e2).sum(1) / np.maximum(np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300)
        angle = np.arccos(np.clip(cos, -1, 1))
        np.add.at(normals, tri[:, k], face_n * angle[:, None])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 0, normals / np.maximum(length, 1e-300), [0, 0, 1])
    mesh.use_auto_smooth = True
    mesh.auto_smooth_angle = math.pi
    mesh.normals_split_custom_set_from_vertices([tuple(n) for n in normals])


def make_material(obj, scene_dir):
    mat = bpy.data.materials.new(obj["name"])
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*obj["color"], 1.0)
    bsdf.inputs["Specular"].default_value = 0.0
    bsdf.inputs["Roughness"].default_value = 1.0
    if "texture" in obj:
        path = os.path.join(HERE, "textures", obj["texture"])
        if not os.path.isfile(path):
            raise SceneError(f"{path}: texture not found (objects[{obj['name']}].texture)")
        tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
        tex.image = bpy.data.images.load(path)
        tex.interpolation = "Closest"  # exported as NEAREST: no filtering difference between renderers
        tex.extension = "REPEAT"
        mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def look_at_matrix(position, target):
    pos, tgt = to_blender(position), to_blender(target)
    # camera looks down its -Z, its +Y is up (Blender's +Z projected)
    rot = (tgt - pos).to_track_quat("-Z", "Y").to_matrix().to_4x4()
    return mathutils.Matrix.Translation(pos) @ rot


def build(settings, meshes, scene_dir):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.resolution_x = settings["image"]["width"]
    scene.render.resolution_y = settings["image"]["height"]
    scene.render.resolution_percentage = 100
    makers = {"uv_sphere": make_uv_sphere, "torus": make_torus, "cube": make_cube, "plane": make_plane}
    for k, obj in enumerate(settings["objects"]):
        kind = obj.get("type")
        if kind == "ply":
            ob = make_ply(obj, meshes)
        elif kind in makers:
            ob = makers[kind](obj)
        else:
            raise SceneError(f"objects[{k}].type: unknown '{kind}'")
        ob.data.materials.append(make_material(obj, scene_dir))
        if "lower_material" in obj:  # uv_sphere only (make_uv_sphere set the faces' indices)
            if kind != "uv_sphere":
                raise SceneError(f"objects[{k}].lower_material: only a uv_sphere has one")
            ob.data.materials.append(make_material(obj["lower_material"], scene_dir))

    cam_s = settings["camera"]
    cam = bpy.data.cameras.new("camera")
    cam.type = "PERSP"
    cam.sensor_fit = "VERTICAL"
    cam.sensor_height = 24.0
    cam.lens = 12.0 / math.tan(math.radians(cam_s["yfov_degrees"]) / 2)
    cam.clip_start, cam.clip_end = cam_s["znear"], cam_s["zfar"]
    cam_ob = bpy.data.objects.new("camera", cam)
    cam_ob.matrix_world = look_at_matrix(cam_s["position"], cam_s["target"])
    scene.collection.objects.link(cam_ob)
    scene.camera = cam_ob

    sun_s = settings["sun"]
    sun = bpy.data.lights.new("sun", "SUN")
    sun.energy = sun_s["strength"]
    sun_ob = bpy.data.objects.new("sun", sun)
    # a sun shines along its local -Z: its +Z points toward the light
    toward = to_blender(sun_s["toward_light"]).normalized()
    sun_ob.matrix_world = toward.to_track_quat("Z", "Y").to_matrix().to_4x4()
    scene.collection.objects.link(sun_ob)


def export(path):
    bpy.ops.export_scene.gltf(
        filepath=path, export_format="GLTF_SEPARATE", export_cameras=True, export_lights=True,
        export_normals=True, export_texcoords=True, export_yup=True, export_materials="EXPORT",
        export_apply=False, export_extras=False, export_tangents=False, export_colors=False,
        export_animations=False)


def main():
    try:
        meshes, out, names = parse_args(sys.argv)
        for name in names:
            path = os.path.join(HERE, name, "settings.json")
            if not os.path.isfile(path):
                raise SceneError(f"{path}: not found")
            with open(path) as f:
                settings = json.load(f)
            scene_dir = os.path.join(out, name)
            os.makedirs(scene_dir, exist_ok=True)
            build(settings, meshes, scene_dir)
            export(os.path.join(scene_dir, "scene.gltf"))
            print(f"make_scenes.py: wrote {os.path.join(scene_dir, 'scene.gltf')}")
    except (SceneError, KeyError) as e:
        print(f"make_scenes.py: error: {e}", file=sys.stderr)
        sys.exit(1)


# run as a script (blender --python); imported (the Blender add-on's tests and bench,
# bench/cli_vs_blender.py) it only lends its builders and its exporter settings
if __name__ == "__main__":
    main()

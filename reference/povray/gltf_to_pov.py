#!/usr/bin/python3
"""Exports a glTF scene to POV-Ray 3.7 scenes that render the paper's light-based normal maps.

  gltf_to_pov.py SCENE_DIR OUT_DIR

reads SCENE_DIR/scene.gltf (+ .bin) and SCENE_DIR/settings.json and writes to OUT_DIR:
  scene.inc                   camera and meshes (mesh2 with normal_vectors), white, finish
                              { ambient 0 diffuse 1 specular 0 phong 0 }
  normal_I1.pov               red, green, blue parallel shadowless lights on +X, +Y, +Z
  normal_I2.pov               the same colours on -X, -Y, -Z        (I1 - I2 = N)
  normal_one_pass.pov         all six, positive colours              (= |N| per channel)
  normal_negative_lights.pov  positive colours on +X, +Y, +Z, negative ones on -X, -Y, -Z
                              (Hertzmann's alternative: = N, signed, needs a float image)
  render.ini                  image size, no anti-aliasing, linear output (gamma 1)

Axes. X, Y, Z of the lights are glTF's world axes (right-handed, Y up). POV-Ray is
left-handed, so every position and normal is written as POV (x, y, z) = glTF (x, y, -z): the
mirror keeps the image the same (a mirrored scene seen by a mirrored camera), and the blue
light of "+Z" is placed at POV's -Z. Channel k of I1 - I2 is glTF world N_k.

Nothing but the standard library and numpy: the glTF JSON and its buffers are read here.
"""
import json
import math
import os
import sys

import numpy as np

COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
POV_FROM_GLTF = np.diag([1.0, 1.0, -1.0])


class GltfError(Exception):
    pass


class Gltf:
    """The parts of a glTF 2.0 file the references need: triangle meshes placed in the world,
    the perspective camera and the directional light."""

    def __init__(self, path):
        self.path = path
        try:
            with open(path) as f:
                self.doc = json.load(f)
        except json.JSONDecodeError as e:
            raise GltfError(f"{path}: line {e.lineno}: {e.msg}")
        self.base = os.path.dirname(os.path.abspath(path))
        self.buffers = []
        for k, b in enumerate(self.doc.get("buffers", [])):
            uri = b.get("uri")
            if uri is None or uri.startswith("data:"):
                raise GltfError(f"{path}: buffers[{k}]: only external .bin buffers are read here")
            with open(os.path.join(self.base, uri), "rb") as f:
                self.buffers.append(f.read())
        self.world = {}
        for root in self.doc["scenes"][self.doc.get("scene", 0)]["nodes"]:
            self._walk(root, np.eye(4))

    def _walk(self, index, parent):
        node = self.doc["nodes"][index]
        self.world[index] = parent @ local_matrix(node)
        for child in node.get("children", []):
            self._walk(child, self.world[index])

    def accessor(self, index):
        acc = self.doc["accessors"][index]
        where = f"{self.path}: accessors[{index}]"
        if "sparse" in acc or "bufferView" not in acc:
            raise GltfError(f"{where}: sparse or bufferless accessors are not read here")
        view = self.doc["bufferViews"][acc["bufferView"]]
        dtype = np.dtype(COMPONENT[acc["componentType"]]).newbyteorder("<")
        width = WIDTH[acc["type"]]
        stride = view.get("byteStride", dtype.itemsize * width)
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        data = self.buffers[view["buffer"]]
        count = acc["count"]
        if start + stride * (count - 1) + dtype.itemsize * width > len(data):
            raise GltfError(f"{where}: runs past the end of its buffer")
        raw = np.ndarray((count, width), dtype=dtype, buffer=data, offset=start, strides=(stride, dtype.itemsize))
        return raw.astype(np.float64 if dtype.kind == "f" else np.int64).reshape(count, width)

    def meshes(self):
        """(name, world positions (V, 3), world unit normals (V, 3), triangles (T, 3)) per primitive."""
        out = []
        for node_index, m in self.world.items():
            node = self.doc["nodes"][node_index]
            if "mesh" not in node:
                continue
            normal_matrix = np.linalg.inv(m[:3, :3]).T
            mesh = self.doc["meshes"][node["mesh"]]
            for k, prim in enumerate(mesh["primitives"]):
                where = f"{self.path}: meshes[{node['mesh']}].primitives[{k}]"
                if prim.get("mode", 4) != 4:
                    raise GltfError(f"{where}: mode {prim['mode']}: only triangles are exported")
                attrs = prim["attributes"]
                if "NORMAL" not in attrs:
                    raise GltfError(f"{where}: no NORMAL: the references need explicit normals")
                p = self.accessor(attrs["POSITION"])
                n = self.accessor(attrs["NORMAL"])
                idx = self.accessor(prim["indices"]).reshape(-1, 3) if "indices" in prim \
                    else np.arange(len(p)).reshape(-1, 3)
                wp = p @ m[:3, :3].T + m[:3, 3]
                wn = n @ normal_matrix.T
                wn /= np.linalg.norm(wn, axis=1, keepdims=True)
                out.append((node.get("name", f"node{node_index}"), wp, wn, idx))
        return out

    def camera(self):
        """(world matrix 4x4, yfov radians, aspect ratio or None, znear) of the one camera node."""
        cams = [(i, self.doc["nodes"][i]) for i in self.world if "camera" in self.doc["nodes"][i]]
        if len(cams) != 1:
            raise GltfError(f"{self.path}: expected one camera node, found {len(cams)}")
        i, node = cams[0]
        cam = self.doc["cameras"][node["camera"]]
        if cam["type"] != "perspective":
            raise GltfError(f"{self.path}: cameras[{node['camera']}]: only perspective cameras")
        p = cam["perspective"]
        return self.world[i], p["yfov"], p.get("aspectRatio"), p["znear"]

    def toward_sun(self):
        """Unit vector toward the one directional light (it shines along its node's -Z)."""
        lights = self.doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
        found = [i for i in self.world
                 if "KHR_lights_punctual" in self.doc["nodes"][i].get("extensions", {})
                 and lights[self.doc["nodes"][i]["extensions"]["KHR_lights_punctual"]["light"]]["type"] == "directional"]
        if len(found) != 1:
            raise GltfError(f"{self.path}: expected one directional light, found {len(found)}")
        z = self.world[found[0]][:3, 2]
        return z / np.linalg.norm(z)


def local_matrix(node):
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T  # column-major
    t = np.eye(4)
    t[:3, 3] = node.get("translation", [0, 0, 0])
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    r = np.eye(4)
    r[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    s = np.diag(node.get("scale", [1, 1, 1]) + [1])
    return t @ r @ s


def camera_basis(world):
    """Orthonormal (right, up, forward) and the eye of a glTF camera's world matrix; the
    quaternion stored as float32 is a few 1e-8 off orthonormal, which POV-Ray warns about."""
    forward = -world[:3, 2] / np.linalg.norm(world[:3, 2])
    up = world[:3, 1] - (world[:3, 1] @ forward) * forward
    up /= np.linalg.norm(up)
    right = np.cross(forward, up)  # glTF: X = Y x Z, and Z = -forward
    return right, up, forward, world[:3, 3].copy()


def vec(v):
    return "<%.9g, %.9g, %.9g>" % tuple(v)


def write_mesh2(f, name, positions, normals, triangles):
    p = positions @ POV_FROM_GLTF.T
    n = normals @ POV_FROM_GLTF.T
    f.write(f"// {name}: {len(p)} vertices, {len(triangles)} triangles\nmesh2 {{\n")
    f.write(f"  vertex_vectors {{ {len(p)},\n")
    f.write(",\n".join("    " + vec(v) for v in p))
    f.write("\n  }\n")
    f.write(f"  normal_vectors {{ {len(n)},\n")
    f.write(",\n".join("    " + vec(v) for v in n))
    f.write("\n  }\n")
    f.write(f"  face_indices {{ {len(triangles)},\n")
    f.write(",\n".join("    <%d, %d, %d>" % tuple(t) for t in triangles))
    f.write("\n  }\n  texture { normal_map_surface }\n}\n")


LIGHT_SETS = {
    # name: [(axis index, sign of the position, colour sign)]
    "normal_I1": [(0, 1, 1), (1, 1, 1), (2, 1, 1)],
    "normal_I2": [(0, -1, 1), (1, -1, 1), (2, -1, 1)],
    "normal_one_pass": [(k, s, 1) for k in range(3) for s in (1, -1)],
    "normal_negative_lights": [(k, s, s) for k in range(3) for s in (1, -1)],
}


def light(axis, sign, colour_sign):
    pos = np.zeros(3)
    pos[axis] = sign * 1e6                 # glTF axes; parallel: only the direction matters
    colour = np.zeros(3)
    colour[axis] = colour_sign             # red for X, green for Y, blue for Z
    return (f"light_source {{ {vec(POV_FROM_GLTF @ pos)} color rgb {vec(colour)}\n"
            f"  parallel point_at <0, 0, 0> shadowless }}\n")


def export(scene_dir, out_dir):
    settings_path = os.path.join(scene_dir, "settings.json")
    with open(settings_path) as f:
        settings = json.load(f)
    width, height = settings["image"]["width"], settings["image"]["height"]
    g = Gltf(os.path.join(scene_dir, "scene.gltf"))
    world, yfov, aspect, _ = g.camera()
    if aspect is not None and abs(aspect - width / height) > 1e-6:
        raise GltfError(f"{g.path}: camera aspectRatio {aspect} is not {settings_path}'s {width}/{height}")
    aspect = width / height
    right, up, forward, eye = camera_basis(world)
    # the up vector spans the image height (1 unit), direction's length sets the field of view
    d = 0.5 / math.tan(yfov / 2)
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "scene.inc"), "w") as f:
        f.write(f"// exported from {g.path} by reference/povray/gltf_to_pov.py; POV (x, y, z) = glTF (x, y, -z)\n")
        f.write("global_settings { assumed_gamma 1.0 max_trace_level 1 }\n")
        f.write("background { color rgbt <0, 0, 0, 1> }  // transparent with Output_Alpha: coverage in A\n")
        f.write("camera { perspective\n"
                f"  location {vec(POV_FROM_GLTF @ eye)}\n"
                f"  direction {vec(POV_FROM_GLTF @ forward * d)}\n"
                f"  right {vec(POV_FROM_GLTF @ right * aspect)}\n"
                f"  up {vec(POV_FROM_GLTF @ up)}\n}}\n")
        f.write("#declare normal_map_surface = texture {\n  pigment { color rgb 1 }\n"
                "  finish { ambient 0 emission 0 diffuse 1 brilliance 1 specular 0 phong 0 reflection 0 }\n}\n")
        for name, p, n, t in g.meshes():
            write_mesh2(f, name, p, n, t)
    for name, lights in LIGHT_SETS.items():
        with open(os.path.join(out_dir, name + ".pov"), "w") as f:
            f.write(f"// {name}: the paper's light-based normal map, lights on glTF world axes\n")
            f.write('#version 3.7;\n#include "scene.inc"\n')
            for axis, sign, colour_sign in lights:
                f.write(light(axis, sign, colour_sign))
    pov = settings["povray"]
    with open(os.path.join(out_dir, "render.ini"), "w") as f:
        f.write(f"Width={width}\nHeight={height}\n")
        f.write(f"Antialias={'on' if pov['antialias'] else 'off'}\n")
        f.write(f"Display_Gamma={pov['display_gamma']}\nFile_Gamma={pov['file_gamma']}\n")
        f.write("Output_Alpha=on\nDisplay=off\nVerbose=off\n")


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    try:
        export(sys.argv[1], sys.argv[2])
    except (GltfError, OSError, KeyError) as e:
        sys.exit(f"gltf_to_pov.py: error: {e}")
    print(f"gltf_to_pov.py: wrote {sys.argv[2]}")


if __name__ == "__main__":
    main()

# make_fixtures.py: writes the small loader fixtures of tests/cpp/io/test_loaders.cpp
# (the binary PLY and STL files and the glTF scene with its buffer and texture)
# and animated.gltf, a self-contained animated scene (skin, morph target with a
# sparse accessor, every interpolation), which the glTF fuzzer starts from too.
# The ascii fixtures (quad_ascii.ply, cube.obj, tetra_ascii.stl) are written by
# hand. Run from anywhere: /usr/bin/python3 tests/data/make_fixtures.py
import base64
import json
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))

# A tetrahedron, wound counter-clockwise seen from outside.
TETRA_V = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
TETRA_F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def write(name, data):
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data)


def ply_binary(endian):
    # An extra per-vertex property and an extra element check that what is
    # not read is skipped by the right number of bytes.
    fmt = "<" if endian == "little" else ">"
    list_types = ("uchar", "uint") if endian == "little" else ("int", "short")
    header = ("ply\nformat binary_%s_endian 1.0\ncomment toonkit fixture\n"
              "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
              "property uchar red\n"
              "element face 4\nproperty list %s %s vertex_indices\n"
              "element extra 2\nproperty double weight\nend_header\n" % ((endian,) + list_types))
    body = b""
    for i, v in enumerate(TETRA_V):
        body += struct.pack(fmt + "fffB", v[0], v[1], v[2], 10 * i)
    count_code = "B" if endian == "little" else "i"
    index_code = "I" if endian == "little" else "h"
    for f in TETRA_F:
        body += struct.pack(fmt + count_code, 3) + struct.pack(fmt + index_code * 3, *f)
    body += struct.pack(fmt + "dd", 0.5, 0.25)
    return header.encode() + body


def stl_binary():
    data = b"toonkit fixture: a tetrahedron".ljust(80, b" ") + struct.pack("<I", len(TETRA_F))
    for f in TETRA_F:
        data += struct.pack("<3f", 0.0, 0.0, 0.0)  # facet normal left zero, as many writers do
        for i in f:
            data += struct.pack("<3f", *TETRA_V[i])
        data += struct.pack("<H", 0)
    return data


def png_rgba(width, height, pixels):
    def chunk(kind, payload):
        return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))
    raw = b"".join(b"\x00" + bytes(sum(pixels[y * width:(y + 1) * width], ())) for y in range(height))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def gltf_scene():
    # Buffer: quad positions, normals, uvs; ushort indices; ubyte indices;
    # then an index block with 812 (out of range for 4 vertices), used only by
    # the malformed variants the test writes.
    positions = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]
    uvs = [(0, 1), (1, 1), (1, 0), (0, 0)]
    buf = b"".join(struct.pack("<3f", *p) for p in positions)                   # 0, 48
    buf += b"".join(struct.pack("<3f", 0, 0, 1) for _ in positions)             # 48, 48
    buf += b"".join(struct.pack("<2f", *t) for t in uvs)                        # 96, 32
    buf += struct.pack("<6H", 0, 1, 2, 0, 2, 3)                                  # 128, 12
    buf += struct.pack("<6B", 0, 2, 1, 0, 3, 2) + b"\x00\x00"                    # 140, 6 (+2 pad)
    buf += struct.pack("<3I", 0, 1, 812)                                         # 148, 12
    write("scene.bin", buf)
    write("checker.png", png_rgba(2, 2, [(255, 0, 0, 255), (0, 255, 0, 255),
                                         (0, 0, 255, 255), (128, 128, 128, 128)]))
    views = [(0, 48), (48, 48), (96, 32), (128, 12), (140, 6), (148, 12)]
    s = math_sqrt_half = 0.7071067811865476
    gltf = {
        "asset": {"version": "2.0", "generator": "toonkit make_fixtures.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "sun", "type": "directional", "color": [1.0, 0.9, 0.8], "intensity": 3.0},
            {"name": "bulb", "type": "point", "color": [0.5, 0.5, 1.0], "intensity": 20.0}]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 2, 3, 4, 5]}],
        "nodes": [
            {"name": "root", "translation": [0, 1, 0], "children": [1]},
            # 90 degrees about +Y, scale 2: local +X goes to world -Z.
            {"name": "quad", "mesh": 0, "rotation": [0, s, 0, s], "scale": [2, 2, 2]},
            {"name": "persp", "camera": 0, "translation": [0, 0, 5]},
            # Column-major: identity axes, position (1, 2, 3).
            {"name": "ortho", "camera": 1, "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 2, 3, 1]},
            # -90 degrees about X: local -Z goes to world -Y (the sun shines down).
            {"name": "sun_node", "rotation": [-s, 0, 0, s], "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"name": "bulb_node", "translation": [1, 2, 3], "extensions": {"KHR_lights_punctual": {"light": 1}}},
        ],
        "cameras": [
            {"name": "persp", "type": "perspective",
             "perspective": {"yfov": 0.8, "aspectRatio": 1.5, "znear": 0.1, "zfar": 100}},
            {"name": "ortho", "type": "orthographic",
             "orthographic": {"xmag": 3, "ymag": 2, "znear": 0.5, "zfar": 50}},
        ],
        "meshes": [{"name": "quad", "primitives": [
            {"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3, "material": 0},
            {"attributes": {"POSITION": 0}, "indices": 4}]}],
        "materials": [{"name": "checker", "doubleSided": True,
                       "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.5, 0.25, 1.0],
                                                "baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9728, "minFilter": 9728, "wrapS": 33071, "wrapT": 33648}],
        "images": [{"uri": "checker.png"}],
        "buffers": [{"uri": "scene.bin", "byteLength": len(buf)}],
        "bufferViews": [{"buffer": 0, "byteOffset": o, "byteLength": n} for o, n in views],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-1, -1, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"},
            {"bufferView": 4, "componentType": 5121, "count": 6, "type": "SCALAR"},
            {"bufferView": 5, "componentType": 5125, "count": 3, "type": "SCALAR"},
        ],
    }
    write("scene.gltf", (json.dumps(gltf, indent=1) + "\n").encode())


write("tetra_le.ply", ply_binary("little"))
write("tetra_be.ply", ply_binary("big"))
write("tetra_binary.stl", stl_binary())
gltf_scene()


def gltf_animated():
    """A strip of two quads skinned to two joints, with a morph target whose
    displacements are a sparse accessor, and channels of every path and
    interpolation; one buffer, as a data URI, so the file stands alone."""
    chunks, views, accessors = [], [], []

    def add(data, fmt, count, type_, component, **extra):
        raw = struct.pack("<" + fmt, *data)
        offset = sum(len(c) for c in chunks)
        chunks.append(raw + b"\0" * ((4 - len(raw) % 4) % 4))
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(raw)})
        accessors.append(dict({"bufferView": len(views) - 1, "componentType": component, "count": count,
                               "type": type_}, **extra))
        return len(accessors) - 1

    positions = [0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 2, 0, 1, 2, 0]
    pos = add(positions, "18f", 6, "VEC3", 5126, min=[0, 0, 0], max=[1, 2, 0])
    nrm = add([0, 0, 1] * 6, "18f", 6, "VEC3", 5126)
    idx = add([0, 1, 2, 2, 1, 3, 2, 3, 4, 4, 3, 5], "12H", 12, "SCALAR", 5123)
    joints = add([0, 0, 0, 0] * 2 + [0, 1, 0, 0] * 2 + [1, 0, 0, 0] * 2, "24B", 6, "VEC4", 5121)
    weights = add([1, 0, 0, 0] * 2 + [0.5, 0.5, 0, 0] * 2 + [1, 0, 0, 0] * 2, "24f", 6, "VEC4", 5126)
    ibm = add([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1] + [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1],
              "32f", 2, "MAT4", 5126)
    # The morph target: zeros but for vertices 4 and 5, pushed along +Z (sparse).
    sparse_indices = add([4, 5], "2H", 2, "SCALAR", 5123)
    sparse_values = add([0, 0, 0.5, 0, 0, 0.5], "6f", 2, "VEC3", 5126)
    target = len(accessors)
    accessors.append({"componentType": 5126, "count": 6, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0.5],
                      "sparse": {"count": 2, "indices": {"bufferView": accessors[sparse_indices]["bufferView"],
                                                         "componentType": 5123},
                                 "values": {"bufferView": accessors[sparse_values]["bufferView"]}}})
    times = add([0.0, 0.5, 1.0], "3f", 3, "SCALAR", 5126, min=[0.0], max=[1.0])
    h = 0.7071067811865476
    rot = add([0, 0, 0, 1, 0, 0, 0.3826834, 0.9238795, 0, 0, h, h], "12f", 3, "VEC4", 5126)
    move = add([0, 0, 0, 0.5, 0, 0, 1, 0, 0], "9f", 3, "VEC3", 5126)
    # CUBICSPLINE: per key an in tangent, the value and an out tangent.
    grow = add([0, 0, 0, 1, 1, 1, 1, 1, 1] + [0, 0, 0, 1.5, 1.5, 1.5, 0, 0, 0] + [0, 0, 0, 1, 1, 1, 0, 0, 0],
               "27f", 9, "VEC3", 5126)
    bulge = add([0.0, 1.0, 0.0], "3f", 3, "SCALAR", 5126)
    buffer = b"".join(chunks)
    gltf = {
        "asset": {"version": "2.0", "generator": "tests/data/make_fixtures.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 3, 4]}],
        "nodes": [
            {"name": "Root", "children": [1]},
            {"name": "Tip", "translation": [0, 1, 0]},
            {"name": "unused"},
            {"name": "Strip", "mesh": 0, "skin": 0},
            {"name": "Camera", "camera": 0, "translation": [0.5, 1, 5]},
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1, "zfar": 100}}],
        "skins": [{"name": "Rig", "joints": [0, 1], "inverseBindMatrices": ibm}],
        "meshes": [{"name": "Strip", "weights": [0.0],
                    "primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm, "JOINTS_0": joints,
                                                   "WEIGHTS_0": weights},
                                    "indices": idx, "targets": [{"POSITION": target}]}]}],
        "animations": [
            {"name": "Bend", "samplers": [{"input": times, "output": rot, "interpolation": "LINEAR"},
                                          {"input": times, "output": move, "interpolation": "STEP"},
                                          {"input": times, "output": grow, "interpolation": "CUBICSPLINE"}],
             "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}},
                          {"sampler": 1, "target": {"node": 0, "path": "translation"}},
                          {"sampler": 2, "target": {"node": 0, "path": "scale"}}]},
            {"name": "Bulge", "samplers": [{"input": times, "output": bulge}],
             "channels": [{"sampler": 0, "target": {"node": 3, "path": "weights"}}]},
        ],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(buffer),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(buffer).decode()}],
    }
    write("animated.gltf", (json.dumps(gltf, indent=1) + "\n").encode())


gltf_animated()


# make_fixtures.py: writes the small loader fixtures of tests/cpp/io/test_loaders.cpp
# (the binary PLY and STL files and the glTF scene with its buffer and texture).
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

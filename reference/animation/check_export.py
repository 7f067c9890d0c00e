"""Checks that each exported fixture, evaluated as glTF says, is the Blender scene it came from.

  blender -b --factory-startup -noaudio --python reference/animation/check_export.py -- [FIXTURE ...]

For every frame N of the fixture, the glTF file (scene.gltf and each export variant) is
evaluated at t = N / fps by its own small reader here (numpy): node TRS channels with LINEAR
(slerp for rotations), STEP and CUBICSPLINE, the node hierarchy, morph weights, and linear
blend skinning of POSITION and NORMAL (morph deltas first). It is compared with the Blender
scene make_fixtures.build() makes, at frame N:
  - cameras and lights: world matrix (glTF = C * Blender, C the Y-up axis change; their local
    axes agree: both look or shine down local -Z); empties: C * Blender * C^T;
  - skinned meshes: every vertex position, and the normal against the normal Blender shades
    with (recomputed from the deformed mesh), both for the glTF's skinned NORMAL (+ morph
    NORMAL deltas) and for angle-weighted normals recomputed from the skinned positions.
Prints the largest differences; exits 1 if a position or matrix differs by more than 1e-4
in a sampled export (the unsampled variants are reported, not enforced: see the README).
"""
import json
import math
import os
import sys

import bpy
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import make_fixtures  # noqa: E402

C = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)  # glTF = C @ Blender
COMPONENT = {5126: "<f4", 5125: "<u4", 5123: "<u2", 5121: "<u1"}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


class Gltf:
    def __init__(self, path):
        with open(path) as f:
            self.j = json.load(f)
        with open(os.path.join(os.path.dirname(path), self.j["buffers"][0]["uri"]), "rb") as f:
            self.bin = f.read()
        self.parent = {c: i for i, n in enumerate(self.j["nodes"]) for c in n.get("children", [])}

    def acc(self, i):
        a = self.j["accessors"][i]
        bv = self.j["bufferViews"][a["bufferView"]]
        n = WIDTH[a["type"]]
        dt = np.dtype(COMPONENT[a["componentType"]])
        if bv.get("byteStride", dt.itemsize * n) != dt.itemsize * n:
            raise ValueError("strided accessors are not read here")
        off = bv.get("byteOffset", 0) + a.get("byteOffset", 0)
        return np.frombuffer(self.bin, dt, a["count"] * n, off).reshape(a["count"], n).astype(float)

    def sample(self, sampler, t):
        ts = self.acc(sampler["input"])[:, 0]
        vs = self.acc(sampler["output"])
        kind = sampler["interpolation"]
        if kind == "CUBICSPLINE":
            vs = vs.reshape(len(ts), 3, -1)
        if t <= ts[0] or len(ts) == 1:
            return vs[0, 1] if kind == "CUBICSPLINE" else vs[0]
        if t >= ts[-1]:
            return vs[-1, 1] if kind == "CUBICSPLINE" else vs[-1]
        k = int(np.searchsorted(ts, t, side="right")) - 1
        td = ts[k + 1] - ts[k]
        u = (t - ts[k]) / td
        if kind == "STEP":
            return vs[k]
        if kind == "CUBICSPLINE":
            p0, m0, p1, m1 = vs[k, 1], vs[k, 2] * td, vs[k + 1, 1], vs[k + 1, 0] * td
            return ((2 * u**3 - 3 * u**2 + 1) * p0 + (u**3 - 2 * u**2 + u) * m0
                    + (-2 * u**3 + 3 * u**2) * p1 + (u**3 - u**2) * m1)
        return (1 - u) * vs[k] + u * vs[k + 1], (vs[k], vs[k + 1], u)

    def animated(self, t):
        """{(node, path): value} over every animation (Blender writes one per action)."""
        out = {}
        for an in self.j.get("animations", []):
            for c in an["channels"]:
                s = an["samplers"][c["sampler"]]
                v = self.sample(s, t)
                path = c["target"]["path"]
                if isinstance(v, tuple):  # LINEAR: slerp for rotations
                    lin, (a, b, u) = v
                    v = slerp(a, b, u) if path == "rotation" else lin
                out[(c["target"]["node"], path)] = v
        return out

    def local(self, i, anim):
        n = self.j["nodes"][i]
        if "matrix" in n:
            return np.array(n["matrix"], float).reshape(4, 4).T
        t = anim.get((i, "translation"), np.array(n.get("translation", [0, 0, 0]), float))
        r = anim.get((i, "rotation"), np.array(n.get("rotation", [0, 0, 0, 1]), float))
        s = anim.get((i, "scale"), np.array(n.get("scale", [1, 1, 1]), float))
        m = np.eye(4)
        m[:3, :3] = quat_matrix(r) * s
        m[:3, 3] = t
        return m

    def world(self, i, anim):
        m = self.local(i, anim)
        while i in self.parent:
            i = self.parent[i]
            m = self.local(i, anim) @ m
        return m


def slerp(a, b, u):
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    d = float(np.dot(a, b))
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        q = a + u * (b - a)
    else:
        th = math.acos(d)
        q = (math.sin((1 - u) * th) * a + math.sin(u * th) * b) / math.sin(th)
    return q / np.linalg.norm(q)


def quat_matrix(q):
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def blender_matrix(ob, kind):
    m = np.array(ob.matrix_world, float)
    c4 = np.eye(4)
    c4[:3, :3] = C
    return c4 @ m if kind in ("CAMERA", "LIGHT") else c4 @ m @ c4.T


def angle_weighted(pos, tris, weld):
    """Angle-weighted vertex normals of the triangles, vertices with the same weld id summed."""
    p = pos[tris]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    acc = np.zeros((weld.max() + 1, 3))
    for k in range(3):
        e1, e2 = p[:, (k + 1) % 3] - p[:, k], p[:, (k + 2) % 3] - p[:, k]
        cos = (e1 * e2).sum(1) / (np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1))
        np.add.at(acc, weld[tris[:, k]], fn * np.arccos(np.clip(cos, -1, 1))[:, None])
    n = acc[weld]
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def degrees_between(a, b):
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    return np.degrees(np.arccos(np.clip((a * b).sum(1), -1, 1)))


def check_skin(g, node_index, anim, ob, depsgraph):
    node = g.j["nodes"][node_index]
    prim = g.j["meshes"][node["mesh"]]["primitives"][0]
    at = prim["attributes"]
    pos, nrm = g.acc(at["POSITION"]), g.acc(at["NORMAL"])
    joints = np.hstack([g.acc(at[k]) for k in sorted(at) if k.startswith("JOINTS_")]).astype(int)
    weights = np.hstack([g.acc(at[k]) for k in sorted(at) if k.startswith("WEIGHTS_")])
    w = anim.get((node_index, "weights"), np.array(g.j["meshes"][node["mesh"]].get("weights", []), float))
    for k, target in enumerate(prim.get("targets", [])):
        pos = pos + w[k] * g.acc(target["POSITION"])
        if "NORMAL" in target:
            nrm = nrm + w[k] * g.acc(target["NORMAL"])
    skin = g.j["skins"][node["skin"]]
    ibm = g.acc(skin["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1)
    mats = np.array([g.world(j, anim) @ ibm[k] for k, j in enumerate(skin["joints"])])
    s = (weights[:, :, None, None] * mats[joints]).sum(1)
    p = (s[:, :3, :3] @ pos[:, :, None])[:, :, 0] + s[:, :3, 3]
    n = (s[:, :3, :3] @ nrm[:, :, None])[:, :, 0]  # rotations only here: no inverse transpose
    me = ob.evaluated_get(depsgraph).to_mesh()
    bco = np.array([tuple(ob.matrix_world @ v.co) for v in me.vertices]) @ C.T
    bn = np.array([tuple(v.normal) for v in me.vertices]) @ C.T
    rest = np.array([tuple(v.co) for v in ob.data.vertices]) @ C.T
    gl_rest = g.acc(at["POSITION"])
    d2 = ((gl_rest[:, None, :] - rest[None, :, :]) ** 2).sum(-1)
    match = d2.argmin(1)  # glTF vertex -> Blender vertex, by rest position
    ob.evaluated_get(depsgraph).to_mesh_clear()
    tris = g.acc(prim["indices"])[:, 0].astype(int).reshape(-1, 3)
    # smooth side vertices only: Blender's vertex normal on a rim mixes in the flat cap, which
    # the glTF (split normals) does not
    cap = np.abs(g.acc(at["NORMAL"])[:, 1]) > 0.99
    rim = np.isin(match, match[cap])  # the side's copies of the cap's vertices
    side = ~cap & ~rim
    rec = angle_weighted(p, tris, match)
    return (np.linalg.norm(p - bco[match], axis=1).max(),
            degrees_between(n[side], bn[match][side]), degrees_between(rec[side], bn[match][side]))


def check(name, gltf_name, scene, settings, enforce):
    g = Gltf(os.path.join(HERE, name, gltf_name))
    fr = settings["frames"]
    fps = scene.render.fps / scene.render.fps_base
    names = {n.get("name"): i for i, n in enumerate(g.j["nodes"])}
    worst_m, worst_p, skin_n, skin_rec = 0.0, 0.0, [], []
    for f in range(fr["start"], fr["end"] + 1):
        scene.frame_set(f)
        dg = bpy.context.evaluated_depsgraph_get()
        anim = g.animated(f / fps)
        for ob in scene.objects:
            if ob.name not in names:
                continue
            i = names[ob.name]
            if ob.type in ("CAMERA", "LIGHT", "EMPTY"):
                worst_m = max(worst_m, np.abs(g.world(i, anim) - blender_matrix(ob, ob.type)).max())
            elif ob.type == "MESH" and "skin" in g.j["nodes"][i]:
                dp, an, rec = check_skin(g, i, anim, ob, dg)
                worst_p = max(worst_p, dp)
                skin_n.append(an)
                skin_rec.append(rec)
    line = f"{name}/{gltf_name}: frames {fr['start']}-{fr['end']} at t = N/{fps:g}: camera/light/empty world matrices max |diff| {worst_m:.2e}"
    if skin_n:
        a, r = np.concatenate(skin_n), np.concatenate(skin_rec)
        line += (f"; skinned positions max |diff| {worst_p:.2e}; normals vs Blender's (degrees): skinned NORMAL"
                 f" + morph deltas mean {a.mean():.3f} p99 {np.percentile(a, 99):.3f} max {a.max():.3f},"
                 f" recomputed from skinned positions mean {r.mean():.3f} p99 {np.percentile(r, 99):.3f} max {r.max():.3f}")
    print("check_export.py: " + line)
    return not enforce or (worst_m <= 1e-4 and worst_p <= 1e-4)


def main():
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    ok = True
    for name in args or make_fixtures.FIXTURES:
        scene, settings = make_fixtures.build(name)
        ok &= check(name, "scene.gltf", scene, settings, True)
        for variant in settings.get("export_variants", {}):
            ok &= check(name, variant + ".gltf", scene, settings, False)
    if not ok:
        print("check_export.py: FAILED: a sampled export differs from the Blender scene", file=sys.stderr)
        sys.exit(1)


main()

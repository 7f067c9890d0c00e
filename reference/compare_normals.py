#!/usr/bin/python3
"""Measures how well the references agree on normals (and, on sphere_plane, on depth).

  compare_normals.py SCENE_DIR IMAGE_DIR [--json OUT.json]

For the scene's images in IMAGE_DIR (reference/images/<scene>/) it compares, on interior
pixels (covered in every image, and not within 1 px of the coverage edge or of a depth jump
of more than 1 % between neighbours):
  - POV-Ray's two-pass normal map N = I1 - I2 against Blender's Normal pass (converted from
    Blender's Z-up world to glTF's: glTF (x, y, z) = Blender (x, z, -y));
    (also on the pixels where Blender's normal faces the camera: POV-Ray turns every normal
    toward the viewer, Blender does not);
  - POV-Ray's one-pass map against |N| and the negative-lights map against N, per channel;
  - when settings.json describes the scene analytically (sphere_plane: a uv_sphere and a
    plane), both normal references and Blender's Depth pass against the exact values of the
    sphere and the plane hit by the ray through each pixel centre.
Angles in degrees; depth as relative error.
"""
import json
import math
import os
import sys

import numpy as np
import OpenImageIO as oiio

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "povray"))
from gltf_to_pov import Gltf, camera_basis  # noqa: E402


def read(path, channels=None):
    buf = oiio.ImageBuf(path)
    if buf.has_error:
        sys.exit(f"compare_normals.py: {path}: {buf.geterror()}")
    names = list(buf.spec().channelnames)
    pixels = buf.get_pixels(oiio.FLOAT)
    if channels is None:
        return pixels
    missing = [c for c in channels if c not in names]
    if missing:
        sys.exit(f"compare_normals.py: {path}: no channel {missing[0]} (has {names})")
    return np.stack([pixels[..., names.index(c)] for c in channels], axis=-1)


def angles(a, b):
    np.seterr(invalid="ignore", divide="ignore")  # background pixels are masked out afterwards
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip((a * b).sum(-1), -1, 1)))


def stats(values):
    return {"mean": float(values.mean()), "p99": float(np.percentile(values, 99)),
            "max": float(values.max()), "pixels": int(values.size)}


def erode(mask):
    out = mask.copy()
    out[1:, :] &= mask[:-1, :]
    out[:-1, :] &= mask[1:, :]
    out[:, 1:] &= mask[:, :-1]
    out[:, :-1] &= mask[:, 1:]
    out[1:, 1:] &= mask[:-1, :-1]
    out[:-1, :-1] &= mask[1:, 1:]
    out[1:, :-1] &= mask[:-1, 1:]
    out[:-1, 1:] &= mask[1:, :-1]
    return out


def pixel_rays(gltf, width, height):
    world, yfov, _, _ = gltf.camera()
    right, up, forward, eye = camera_basis(world)
    t = math.tan(yfov / 2)
    x = ((np.arange(width) + 0.5) / width * 2 - 1) * t * width / height
    y = (1 - (np.arange(height) + 0.5) / height * 2) * t
    d = forward + x[None, :, None] * right + y[:, None, None] * up  # (H, W, 3), forward part 1
    return eye, d, forward


def analytic(settings, gltf, width, height):
    """Exact world normal (glTF axes), planar depth and object index of sphere_plane's pixels."""
    eye, d, forward = pixel_rays(gltf, width, height)
    best = np.full((height, width), np.inf)
    normal = np.zeros((height, width, 3))
    obj = np.zeros((height, width), dtype=int)
    for k, o in enumerate(settings["objects"], start=1):
        if o["type"] == "uv_sphere":
            c, r = np.array(o["center"]), o["radius"]
            oc = eye - c
            a = (d * d).sum(-1)
            b = 2 * (d * oc).sum(-1)
            disc = b * b - 4 * a * ((oc * oc).sum() - r * r)
            t = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
            t = np.where(t > 0, t, np.inf)
            n = (eye + t[..., None] * d - c) / r
        elif o["type"] == "plane":
            c, s = np.array(o["center"]), o["size"] / 2
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (c[1] - eye[1]) / d[..., 1]
            p = eye + t[..., None] * d
            inside = (t > 0) & (np.abs(p[..., 0] - c[0]) <= s) & (np.abs(p[..., 2] - c[2]) <= s)
            t = np.where(inside, t, np.inf)
            n = np.broadcast_to([0.0, 1.0, 0.0], (height, width, 3))
        else:
            return None
        nearer = t < best
        best = np.where(nearer, t, best)
        normal = np.where(nearer[..., None], n, normal)
        obj = np.where(nearer, k, obj)
    # d has a unit forward component, so the ray parameter t is the planar depth itself
    return normal, best, obj


def main():
    args = sys.argv[1:]
    out_json = None
    if "--json" in args:
        i = args.index("--json")
        out_json = args[i + 1]
        del args[i:i + 2]
    if len(args) != 2:
        sys.exit(__doc__)
    scene_dir, image_dir = args
    with open(os.path.join(scene_dir, "settings.json")) as f:
        settings = json.load(f)
    gltf = Gltf(os.path.join(scene_dir, "scene.gltf"))
    width, height = settings["image"]["width"], settings["image"]["height"]

    ch = read(os.path.join(image_dir, "channels.exr"), ["Normal.X", "Normal.Y", "Normal.Z", "Depth.V", "Alpha.V"])
    blender_n = np.stack([ch[..., 0], ch[..., 2], -ch[..., 1]], axis=-1)  # Blender Z-up -> glTF Y-up
    depth, alpha = ch[..., 3], ch[..., 4]
    i1 = read(os.path.join(image_dir, "pov_I1.png"))
    i2 = read(os.path.join(image_dir, "pov_I2.png"))
    one = read(os.path.join(image_dir, "pov_one_pass.png"))
    neg = read(os.path.join(image_dir, "pov_negative_lights.exr"), ["R", "G", "B"])
    pov_n = i1[..., :3] - i2[..., :3]
    covered = (alpha > 0.5) & (i1[..., 3] > 0.5) & (i2[..., 3] > 0.5)

    # interior: away from the coverage edge and from occlusion boundaries (depth jumps)
    smooth = np.ones_like(covered)
    z = np.where(covered, depth, np.inf)
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = z[max(dy, 0):, max(dx, 0):z.shape[1] + min(dx, 0)]
        b = z[:z.shape[0] - dy, max(-dx, 0):z.shape[1] - max(dx, 0)]
        with np.errstate(invalid="ignore"):
            jump = ~(np.abs(a - b) <= 0.01 * np.minimum(a, b))
        smooth[max(dy, 0):, max(dx, 0):z.shape[1] + min(dx, 0)] &= ~jump
        smooth[:z.shape[0] - dy, max(-dx, 0):z.shape[1] - max(dx, 0)] &= ~jump
    interior = erode(covered & smooth)

    result = {"scene": settings["scene"], "interior_pixels": int(interior.sum()),
              "pov_two_pass_vs_blender_normal_deg": stats(angles(pov_n, blender_n)[interior]),
              "pov_two_pass_vs_blender_normal_abs": float(np.abs(pov_n - blender_n)[interior].mean()),
              "pov_one_pass_vs_abs_blender_normal_abs": float(np.abs(one[..., :3] - np.abs(blender_n))[interior].mean()),
              "pov_negative_lights_vs_blender_normal_abs": float(np.abs(neg - blender_n)[interior].mean()),
              "pov_two_pass_unit_length_error": float(np.abs(np.linalg.norm(pov_n, axis=-1) - 1)[interior].mean())}
    # POV-Ray turns every normal toward the viewer; Blender keeps an interpolated normal that
    # faces away (N.V < 0, on bumpy meshes near silhouettes): there the two are opposite
    _, d, _ = pixel_rays(gltf, width, height)
    facing_away = (blender_n * d).sum(-1) > 0
    front = interior & ~facing_away
    result["blender_normal_facing_away_interior_pixels"] = int((interior & facing_away).sum())
    result["pov_two_pass_vs_blender_normal_deg_facing_camera"] = stats(angles(pov_n, blender_n)[front])
    exact = analytic(settings, gltf, width, height)
    if exact is not None:
        normal, zexact, obj = exact
        hit = np.isfinite(zexact)
        result["coverage_mismatch_pixels_blender_vs_analytic"] = int(((alpha > 0.5) != hit).sum())
        result["coverage_mismatch_pixels_pov_vs_analytic"] = int(((i1[..., 3] > 0.5) != hit).sum())
        same_obj = np.ones_like(interior)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                same_obj &= obj == np.roll(np.roll(obj, dy, 0), dx, 1)
        inner = interior & hit & same_obj
        result["analytic_interior_pixels"] = int(inner.sum())
        result["pov_two_pass_vs_analytic_deg"] = stats(angles(pov_n, normal)[inner])
        result["blender_normal_vs_analytic_deg"] = stats(angles(blender_n, normal)[inner])
        rel = np.abs(depth - zexact) / zexact
        result["blender_depth_vs_analytic_rel"] = {"mean": float(rel[inner].mean()), "max": float(rel[inner].max())}
        for k, o in enumerate(settings["objects"], start=1):
            m = inner & (obj == k)
            result[f"per_object_{o['name']}_deg"] = {
                "pov_vs_analytic_mean": float(angles(pov_n, normal)[m].mean()),
                "blender_vs_analytic_mean": float(angles(blender_n, normal)[m].mean()),
                "pov_vs_blender_mean": float(angles(pov_n, blender_n)[m].mean())}
    text = json.dumps(result, indent=2)
    print(text)
    if out_json:
        with open(out_json, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()

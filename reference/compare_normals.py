#!/usr/bin/python3
"""Measures how well the references agree on normals (and, on sphere_plane, on depth).

  compare_normals.py SCENE_DIR IMAGE_DIR [--json OUT.json]

For the scene's images in IMAGE_DIR (reference/images/<scene>/) it compares, on interior
pixels as `toonkit compare --mode normals` defines them (docs/design.md, "Metrics"): pixels
covered in every image whose normals, in both images compared, have a length in [0.5, 1.5],
and farther than 1 px from every pixel that is not such a pixel (an invalid left, right, upper
or lower neighbour excludes a pixel, a diagonal one, sqrt(2) px away, does not):
  - POV-Ray's two-pass normal map N = I1 - I2 against Blender's Normal pass (converted from
    Blender's Z-up world to glTF's: glTF (x, y, z) = Blender (x, z, -y));
    (also on the pixels where Blender's normal faces the camera: POV-Ray turns every normal
    toward the viewer, Blender does not);
  - POV-Ray's one-pass map against |N| and the negative-lights map against N, per channel;
  - when settings.json describes the scene analytically (sphere_plane: a uv_sphere and a
    plane), both normal references and Blender's Depth pass against the exact values of the
    sphere and the plane hit by the ray through each pixel centre.
Angles in degrees, as toonkit's: atan2(|a x b|, a . b) of the unit normals in double, the
99th percentile by nearest rank; depth as relative error. normals_metrics() gives exactly
toonkit.compare(..., mode="normals")'s numbers (tests/python/test_09_reference_normals.py).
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


def f64(x):
    return np.asarray(x, dtype=np.float64)


def angles(a, b):
    """Degrees between the normals a and b (..., 3), as toonkit's normals mode measures them:
    atan2(|a x b|, a . b) of the unit vectors, in double (an arccos of the dot product in
    float32 cannot tell an angle below about 0.02 degrees from 0)."""
    np.seterr(invalid="ignore", divide="ignore")  # background pixels are masked out afterwards
    a, b = f64(a), f64(b)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), (a * b).sum(-1)))


def stats(values):
    """Mean, 99th percentile (nearest rank, as toonkit's), max and count."""
    ranked = np.sort(values)
    k = min(max(math.ceil(0.99 * values.size), 1), values.size) - 1
    return {"mean": float(values.mean()), "p99": float(ranked[k]),
            "max": float(values.max()), "pixels": int(values.size)}


def has_normal(n, covered):
    """Where a normal field holds a normal, as toonkit's normals mode reads one: covered, and
    a vector whose length is finite and in [0.5, 1.5]."""
    length = np.linalg.norm(f64(n), axis=-1)
    with np.errstate(invalid="ignore"):
        return covered & np.isfinite(length) & (length >= 0.5) & (length <= 1.5)


def interior_of(valid):
    """toonkit's interior: valid pixels farther than 1 px from every invalid one, so a pixel
    with an invalid left, right, upper or lower neighbour is out and one with only an invalid
    diagonal neighbour (sqrt(2) px away) is in. Outside the image is not an invalid pixel."""
    out = valid.copy()
    out[1:, :] &= valid[:-1, :]
    out[:-1, :] &= valid[1:, :]
    out[:, 1:] &= valid[:, :-1]
    out[:, :-1] &= valid[:, 1:]
    return out


def normals_metrics(a, b, covered_a, covered_b):
    """toonkit.compare(a, b, mode="normals") on normal fields (H, W, 3) with their coverage
    masks: ({"angle_mean_deg", "angle_p99_deg", "angle_max_deg", "component_mae", "pixels"},
    the interior mask)."""
    interior = interior_of(has_normal(a, covered_a) & has_normal(b, covered_b))
    deg = stats(angles(a, b)[interior])
    diff = np.abs(f64(a) - f64(b))[interior]
    return ({"angle_mean_deg": deg["mean"], "angle_p99_deg": deg["p99"], "angle_max_deg": deg["max"],
             "component_mae": float(diff.mean()), "pixels": float(deg["pixels"])}, interior)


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
    pov_covered = (i1[..., 3] > 0.5) & (i2[..., 3] > 0.5)
    blender_covered = alpha > 0.5

    metrics, interior = normals_metrics(pov_n, blender_n, pov_covered, blender_covered)
    result = {"scene": settings["scene"], "interior_pixels": int(interior.sum()),
              "pov_two_pass_vs_blender_normal_deg": {
                  "mean": metrics["angle_mean_deg"], "p99": metrics["angle_p99_deg"],
                  "max": metrics["angle_max_deg"], "pixels": int(metrics["pixels"])},
              "pov_two_pass_vs_blender_normal_abs": metrics["component_mae"],
              "pov_one_pass_vs_abs_blender_normal_abs":
                  float(np.abs(f64(one[..., :3]) - np.abs(f64(blender_n)))[interior].mean()),
              "pov_negative_lights_vs_blender_normal_abs": float(np.abs(f64(neg) - f64(blender_n))[interior].mean()),
              "pov_two_pass_unit_length_error": float(np.abs(np.linalg.norm(f64(pov_n), axis=-1) - 1)[interior].mean())}
    # POV-Ray turns every normal toward the viewer; Blender keeps an interpolated normal that
    # faces away (N.V < 0, on bumpy meshes near silhouettes): there the two are opposite. The
    # facing-camera figure leaves those pixels out of Blender's coverage, as the render tests
    # do (tests/render/run_render_tests.py), so its interior keeps 1 px away from them too.
    _, d, _ = pixel_rays(gltf, width, height)
    facing_away = (blender_n * d).sum(-1) > 0
    _, front = normals_metrics(pov_n, blender_n, pov_covered, blender_covered & ~facing_away)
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

#!/usr/bin/python3
"""Compares regenerated reference images with the committed ones, image by image.

  compare_images.py COMMITTED_DIR NEW_DIR SCENE...

Prints, for each image, the max absolute difference (in the image's 0..1 units, all
channels), the share of pixels differing beyond the tolerance, and PASS/FAIL; exits 1 when
any image fails or is missing. Tolerances, by what made the image (why: see README.md,
"Reproducibility"):
  Cycles PNG (fill, fill_ssaaN, lines, lines_<style>)  differences beyond 0.5/255 on at most
                             0.01 % of pixels (lines_<style>.png: each style of the scene's
                             line_styles.json, Freestyle as lines.png)
  Cycles EXR (channels)      Depth relative 1e-6, Normal absolute 1e-5, Alpha exact, on
                             pixels covered in both; coverage may differ on 0.01 % of pixels
  POV-Ray 16-bit PNG         1/65535 (one code), everywhere
  POV-Ray half EXR           1e-3 (one half-float step near 1), everywhere
  Eevee PNG (toon_eevee)     beyond 2/255 on at most 1 % of pixels
"""
import os
import sys

import numpy as np
import OpenImageIO as oiio

from line_style_images import line_style_images

IMAGES = ["fill.png", "fill_ssaa2.png", "fill_ssaa3.png", "fill_ssaa4.png", "lines.png", "channels.exr",
          "toon_eevee.png", "pov_I1.png", "pov_I2.png", "pov_one_pass.png", "pov_negative_lights.exr"]


def read(path):
    buf = oiio.ImageBuf(path)
    pixels = buf.get_pixels(oiio.FLOAT)
    if buf.has_error or pixels is None:
        return None, None
    return list(buf.spec().channelnames), pixels


def check(name, a_names, a, b_names, b):
    """(max abs difference, share of pixels beyond tolerance, pass)"""
    if a_names != b_names or a.shape != b.shape:
        return float("nan"), 1.0, False
    diff = np.abs(a - b)
    worst = float(diff.max())
    if name == "channels.exr":
        alpha = a_names.index("Alpha.V")
        both = (a[..., alpha] > 0.5) & (b[..., alpha] > 0.5)
        depth = a_names.index("Depth.V")
        normal = [a_names.index(c) for c in ("Normal.X", "Normal.Y", "Normal.Z")]
        bad = (diff[..., depth] > 1e-6 * np.abs(a[..., depth])) | (diff[..., normal] > 1e-5).any(-1)
        bad = (bad & both) | (diff[..., alpha] > 0)
        worst = float(max(diff[..., depth][both].max(initial=0) / 1.0, diff[..., normal][both].max(initial=0)))
        share = float(bad.mean())
        return worst, share, share <= 1e-4
    if name.startswith("pov_"):
        tol = 1e-3 if name.endswith(".exr") else 1.0 / 65535 + 1e-9
        share = float((diff > tol).any(-1).mean())
        return worst, share, share == 0
    if name == "toon_eevee.png":
        share = float((diff > 2 / 255 + 1e-6).any(-1).mean())
        return worst, share, share <= 0.01
    share = float((diff > 0.5 / 255).any(-1).mean())
    return worst, share, share <= 1e-4


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    old_dir, new_dir, scenes = sys.argv[1], sys.argv[2], sys.argv[3:]
    failed = 0
    print(f"{'image':40s} {'max |diff|':>12s} {'pixels over tol':>16s}  result")
    scenes_dir = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scenes")
    for scene in scenes:
        for name in IMAGES + line_style_images(os.path.join(scenes_dir, scene, "line_styles.json")):
            label = f"{scene}/{name}"
            a_names, a = read(f"{old_dir}/{scene}/{name}")
            b_names, b = read(f"{new_dir}/{scene}/{name}")
            if a is None or b is None:
                print(f"{label:40s} {'':>12s} {'':>16s}  FAIL (missing: {'committed' if a is None else 'regenerated'})")
                failed += 1
                continue
            worst, share, ok = check(name, a_names, a, b_names, b)
            failed += not ok
            print(f"{label:40s} {worst:12.3g} {100 * share:15.4f}%  {'PASS' if ok else 'FAIL'}")
    print(f"compare_images.py: {failed} image(s) failed" if failed else "compare_images.py: all images reproduce")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()

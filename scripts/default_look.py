#!/usr/bin/python3
"""The default style on reference scenes at 320x240, 640x480 and 1920x1080: docs/default_look.png.

One row a scene: the 320x240 and 640x480 renders at 1:1, and the middle 640x480 of the
1920x1080 render, also at 1:1 (a 1080p frame shown whole would be scaled down, and lines
thinner than a pixel are what it has to show). Every render is `toonkit render SCENE` with
no style (the built-in default) and the scene's camera.

    /usr/bin/python3 scripts/default_look.py [--toonkit build/bin/toonkit] [--out docs/default_look.png]
"""

import argparse
import os
import subprocess
import tempfile

import numpy as np
from PIL import Image

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENES = ["teapot", "dragon_48k", "occluders"]
SIZES = [(320, 240), (640, 480), (1920, 1080)]


def render(toonkit, scene, w, h, folder, style=None):
    """`toonkit render` of a reference scene (with its camera), as an (h, w, 3) uint8 array;
    `style` a style file, or None for the default style."""
    name = os.path.splitext(os.path.basename(style))[0] if style else "default"
    out = os.path.join(folder, f"{scene}_{name}_{w}x{h}.png")
    subprocess.run([toonkit, "render", os.path.join(ROOT, "reference", "scenes", scene, "scene.gltf"),
                    *(["--style", style] if style else []),
                    "--width", str(w), "--height", str(h), "-o", out], check=True, capture_output=True)
    return np.asarray(Image.open(out).convert("RGB"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--toonkit", default=os.path.join(ROOT, "build", "bin", "toonkit"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "default_look.png"))
    o = ap.parse_args()
    gap = 8
    width = 320 + 640 + 640 + 2 * gap
    sheet = np.full((len(SCENES) * (480 + gap) - gap, width, 3), 255, np.uint8)
    with tempfile.TemporaryDirectory() as folder:
        for row, scene in enumerate(SCENES):
            y = row * (480 + gap)
            small = render(o.toonkit, scene, 320, 240, folder)
            sheet[y + 120:y + 360, 0:320] = small
            sheet[y:y + 480, 320 + gap:960 + gap] = render(o.toonkit, scene, 640, 480, folder)
            big = render(o.toonkit, scene, 1920, 1080, folder)
            cy, cx = (1080 - 480) // 2, (1920 - 640) // 2
            sheet[y:y + 480, 960 + 2 * gap:] = big[cy:cy + 480, cx:cx + 640]
    Image.fromarray(sheet).save(o.out, optimize=True)
    print(f"wrote {o.out}")


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""The line-style presets of examples/styles/ on reference scenes: docs/style_presets.png.

One column a preset (technical drawing with hidden lines, ink with taper, distance-faded),
one row a scene, each `toonkit render SCENE --style examples/styles/<preset>.json` at 480x360
with the scene's camera.

    /usr/bin/python3 scripts/style_presets.py [--toonkit build/bin/toonkit] [--out docs/style_presets.png]
"""

import argparse
import os
import subprocess
import tempfile

import numpy as np
from PIL import Image

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PRESETS = ["technical_drawing", "ink_taper", "distance_faded"]
SCENES = ["occluders", "teapot"]
W, H = 480, 360


def render(toonkit, scene, preset, folder):
    out = os.path.join(folder, f"{scene}_{preset}.png")
    subprocess.run([toonkit, "render", os.path.join(ROOT, "reference", "scenes", scene, "scene.gltf"),
                    "--style", os.path.join(ROOT, "examples", "styles", f"{preset}.json"),
                    "--width", str(W), "--height", str(H), "-o", out], check=True, capture_output=True)
    return np.asarray(Image.open(out).convert("RGB"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--toonkit", default=os.path.join(ROOT, "build", "bin", "toonkit"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "style_presets.png"))
    o = ap.parse_args()
    gap = 8
    sheet = np.full((len(SCENES) * (H + gap) - gap, len(PRESETS) * (W + gap) - gap, 3), 255, np.uint8)
    with tempfile.TemporaryDirectory() as folder:
        for row, scene in enumerate(SCENES):
            for col, preset in enumerate(PRESETS):
                y, x = row * (H + gap), col * (W + gap)
                sheet[y:y + H, x:x + W] = render(o.toonkit, scene, preset, folder)
    Image.fromarray(sheet).save(o.out, optimize=True)
    print(f"wrote {o.out}")


if __name__ == "__main__":
    main()

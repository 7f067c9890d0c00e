#!/usr/bin/python3
"""The line-style presets of examples/styles/ on reference scenes: docs/style_presets.png.

One column a preset (technical drawing with hidden lines, ink with taper, distance-faded),
one row a scene, each `toonkit render SCENE --style examples/styles/<preset>.json` at 480x360
with the scene's camera.

    /usr/bin/python3 scripts/style_presets.py [--toonkit build/bin/toonkit] [--out docs/style_presets.png]
"""

import argparse
import os
import sys
import tempfile

import numpy as np
from PIL import Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from default_look import ROOT, render  # noqa: E402  (one way to render a reference scene)

PRESETS = ["technical_drawing", "ink_taper", "distance_faded"]
SCENES = ["occluders", "teapot"]
W, H = 480, 360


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
                style = os.path.join(ROOT, "examples", "styles", f"{preset}.json")
                sheet[y:y + H, x:x + W] = render(o.toonkit, scene, W, H, folder, style)
    Image.fromarray(sheet).save(o.out, optimize=True)
    print(f"wrote {o.out}")


if __name__ == "__main__":
    main()

"""The Python API in a few lines (the README's Python section; docs/design.md's too).

    /usr/bin/python3 examples/quickstart.py [--size 640x480] [--out DIR]
"""

import argparse
import pathlib

import toonkit

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--size", default="640x480")
parser.add_argument("--out", default=".")
args = parser.parse_args()
width, height = map(int, args.size.split("x"))
out = pathlib.Path(args.out)

scene = toonkit.Scene.teapot()                    # or toonkit.Scene.load("scene.gltf")
style = toonkit.Style({                           # or toonkit.Style.load("style.json")
    "shader": {"plugin": "toon", "ramp": [[0.0, 0.3], [0.35, 0.6], [0.75, 1.0]]},
    "edges": [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
              {"plugin": "contour", "source": "Z", "kp": 0.2}],
})
frame = toonkit.render(scene, style, width=width, height=height, ssaa=2)
print(frame)
print(frame.image.shape, frame.image.dtype)       # (H, W, 4) float32, linear, no copy
print(frame.aov("Z").min())                       # numpy view of one channel
print(frame.stats["stage_ms"])                    # stage times; counters, skips, graph too
frame.write(out / "teapot.png")
frame.write_aovs(out / "teapot.exr")

scene.materials[0].base_color = (0.9, 0.4, 0.1)   # edit the scene, render again
scene.cameras[0].position = (6.0, 4.0, 10.0)
orange = toonkit.render(scene, style, width=width, height=height)
orange.write(out / "teapot_orange.png"); orange.write_aovs(out / "teapot_orange.exr")

print([p.name for p in toonkit.plugins()])
# How far the lines moved with the camera: from the AOVs' edge masks (a
# render with its fill is refused in lines mode: its dark bands are not lines).
print(toonkit.compare(out / "teapot.exr", out / "teapot_orange.exr", mode="lines"))

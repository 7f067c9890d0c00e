#!/usr/bin/python3
"""Digests of what toonkit writes, for changes that must not change a byte.

  scripts/render_digests.py [--toonkit BUILD/bin/toonkit] [--out DIR] > digests.txt

Renders every reference scene (reference/scenes/*) with its own style, and the
built-in teapot with a set of styles that between them run every built-in
shader and edge plugin (each mode of normal_map, both Sobel sizes, every Sobel
source, contour, id_boundary, the object-space lines, supersampling), to PNG,
to the AOV EXR and to SVG, and prints one line per file: its SHA-256 and its
name. Run it before and after a refactoring and diff the two outputs: the
same lines mean the same bytes.
"""
import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

RAMP = [[0.0, 0.3], [0.35, 0.6], [0.75, 1.0]]
OBJECT_LINES = [{"plugin": "silhouette"}, {"plugin": "crease"}, {"plugin": "border"}]
TEAPOT_STYLES = {
    "default": None,
    "toon_sobel_contour": {
        "shader": {"plugin": "toon", "ramp": RAMP, "specular": {"power": 40, "threshold": 0.9}},
        "edges": [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
                  {"plugin": "contour", "source": "Z", "kp": 0.2}],
        "lines": {"color": [0, 0, 0], "width": 1.5}},
    "sobel_sources": {
        "shader": {"plugin": "flat"},
        "edges": [{"plugin": "sobel", "source": "Z", "size": 3, "threshold": 0.1},
                  {"plugin": "sobel", "source": "N", "size": 3, "threshold": 0.4},
                  {"plugin": "sobel", "source": "albedo", "luma": True, "size": 3, "threshold": 0.2},
                  {"plugin": "id_boundary"}],
        "lines": {"color": [0.1, 0.2, 0.3], "width": 2}},
    "phong_object_lines": {"shader": {"plugin": "phong"}, "edges": OBJECT_LINES},
    "depth_map": {"shader": {"plugin": "depth_map"},
                  "edges": [{"plugin": "contour", "source": "Nv", "kp": 0.5}]},
    "normal_map_two_pass": {"shader": {"plugin": "normal_map", "mode": "two_pass"}, "edges": []},
    "normal_map_one_pass": {"shader": {"plugin": "normal_map", "mode": "one_pass"}, "edges": []},
    "normal_map_negative": {"shader": {"plugin": "normal_map", "mode": "negative_lights",
                                       "space": "world"}, "edges": []},
}


def digest(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def render(toonkit, out, name, scene, style, extra):
    cmd = [toonkit, "render"] + ([scene] if scene else [])
    if style:
        cmd += ["--style", style]
    files = [os.path.join(out, f"{name}.png"), os.path.join(out, f"{name}.exr"),
             os.path.join(out, f"{name}.svg")]
    cmd += ["-o", files[0], "--aovs", files[1], "--svg", files[2]] + extra
    subprocess.run(cmd, check=True)
    for f in files:
        print(digest(f), os.path.basename(f))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--toonkit", default=os.path.join(ROOT, "build", "bin", "toonkit"))
    parser.add_argument("--out", default=None, help="where the images go (default: a temporary folder)")
    args = parser.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="toonkit_digests_")
    os.makedirs(out, exist_ok=True)

    scenes = os.path.join(ROOT, "reference", "scenes")
    for name in sorted(os.listdir(scenes)):
        folder = os.path.join(scenes, name)
        if not os.path.isfile(os.path.join(folder, "scene.gltf")):
            continue
        render(args.toonkit, out, name, os.path.join(folder, "scene.gltf"),
               os.path.join(folder, "style.json"), [])
    for name, style in TEAPOT_STYLES.items():
        path = None
        if style is not None:
            path = os.path.join(out, f"teapot_{name}.json")
            with open(path, "w") as f:
                json.dump(style, f)
        render(args.toonkit, out, f"teapot_{name}", None, path, [])
        render(args.toonkit, out, f"teapot_{name}_ssaa2", None, path,
               ["--ssaa", "2", "--width", "320", "--height", "240"])
    print(f"render_digests: images in {out}", file=sys.stderr)


if __name__ == "__main__":
    main()

"""A turntable: the camera orbits the scene, one numbered PNG per step.

    /usr/bin/python3 examples/turntable.py [--scene FILE] [--frames 36] [--size 640x480] [--out turntable/]
"""

import argparse
import math
import pathlib
import sys

import toonkit


def progress(done, total, width=30):
    filled = width * done // total
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", help="scene file (default: the built-in teapot)")
    parser.add_argument("--style", help="style file (default: the built-in cel style)")
    parser.add_argument("--frames", type=int, default=36)
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--out", default="turntable")
    args = parser.parse_args()

    width, height = map(int, args.size.split("x"))
    scene = toonkit.Scene.load(args.scene) if args.scene else toonkit.Scene.teapot()
    style = toonkit.Style.load(args.style) if args.style else toonkit.Style()
    camera = scene.cameras[0] if scene.cameras else scene.add_camera("orbit", eye=(0, 0, 5), target=(0, 0, 0))

    # Orbit about the vertical axis through the centre of the bounds, at the
    # camera's own distance and height.
    lo, hi = scene.bounds()  # vectors are numpy arrays
    centre = (lo + hi) / 2
    offset = camera.position - centre
    radius, lift = math.hypot(offset[0], offset[2]), offset[1]
    start = math.atan2(offset[2], offset[0])

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for i in range(args.frames):
        angle = start + 2 * math.pi * i / args.frames
        eye = centre + (radius * math.cos(angle), lift, radius * math.sin(angle))
        camera.look_at(eye, centre)
        toonkit.render(scene, style, width=width, height=height, camera=camera).write(out / f"frame_{i:04d}.png")
        progress(i + 1, args.frames)


if __name__ == "__main__":
    main()

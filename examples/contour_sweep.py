"""The contour filter's threshold kp against the number of edge pixels it
finds, plotted with matplotlib.

    /usr/bin/python3 examples/contour_sweep.py [--scene FILE] [--source Z] [--size 640x480] [--out sweep.png]
"""

import argparse

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import toonkit  # noqa: E402


def edge_pixels(scene, source, kp, width, height):
    style = toonkit.Style({"shader": {"plugin": "flat"},
                           # The paper's p as the mask ("thin": false): its pixels over one
                           # half, which a larger kp can only make fewer.
                           "edges": [{"plugin": "contour", "source": source, "kp": float(kp), "thin": False}]})
    frame = toonkit.render(scene, style, width=width, height=height)
    return int(np.count_nonzero(frame.aov("edges.0_contour") > 0.5))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", help="scene file (default: the built-in teapot)")
    parser.add_argument("--source", default="normal_map", help="contour source: Z, Nv, N, normal_map, ...")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--out", default="contour_sweep.png")
    args = parser.parse_args()

    width, height = map(int, args.size.split("x"))
    scene = toonkit.Scene.load(args.scene) if args.scene else toonkit.Scene.teapot()
    kps = np.geomspace(0.01, 1.0, args.steps)
    counts = [edge_pixels(scene, args.source, kp, width, height) for kp in kps]
    for kp, n in zip(kps, counts):
        print(f"kp {kp:.4f}: {n} edge pixels")

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(kps, counts, marker="o")
    ax.set_xlabel("kp (contour threshold)")
    ax.set_ylabel("edge pixels (p > 0.5)")
    ax.set_title(f"contour on {args.source}, {scene.source}, {width}x{height}")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)


if __name__ == "__main__":
    main()

"""An edge detector's threshold swept against Freestyle's lines of a reference
scene (toonkit.sweep): precision, recall and F1 per value, printed as a table
and plotted with matplotlib as a precision-recall curve and F1 against the value.

    /usr/bin/python3 examples/sweep_pr_curve.py [--scene dragon_48k] [--detector sobel]
        [--values 0.1,0.2,0.4 | --steps 8] [--ssaa 1] [--tolerance 1.5] [--out PR.png]

The scene is one of reference/scenes (its glTF and style.json) with Freestyle's
line pass in reference/images/<scene>/lines.png, rendered at that image's size.
The style is the scene's with the image-space detectors of its `_lines_image`
reference case in place of its object-space lines: Sobel 5x5 on camera normals
and contour on depth. The detector swept is `--detector` (its threshold: sobel's
`threshold`, contour's `kp`); the other stays as it is, and the lines measured
are both detectors' masks together. `--values` may hold words as well as
numbers (each is handed to the style as it is).
"""

import argparse
import pathlib
import tempfile

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import toonkit  # noqa: E402

REFERENCE = pathlib.Path(__file__).resolve().parents[1] / "reference"
EDGES = [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
         {"plugin": "contour", "source": "Z", "kp": 0.2}]
# Default values per detector: geometric steps over where its lines go from
# everything to little (sobel's threshold is a step in the normal's units,
# contour's kp a fraction of the local gradient range).
DEFAULT_RANGE = {"sobel": (0.05, 1.6), "contour": (0.02, 1.0)}


def label(value):
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def parse_value(text):
    try:
        return float(text)
    except ValueError:
        return text.strip()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="dragon_48k", help="a scene of reference/scenes with a lines.png")
    parser.add_argument("--detector", default="sobel", choices=sorted(DEFAULT_RANGE))
    parser.add_argument("--values", help="comma-separated values (default: --steps geometric steps)")
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--ssaa", type=int, default=1)
    parser.add_argument("--tolerance", type=float, default=1.5, help="match distance in pixels")
    parser.add_argument("--out", default=str(pathlib.Path(tempfile.gettempdir()) / "toonkit_sweep_pr_curve.png"))
    args = parser.parse_args()

    scene_dir = REFERENCE / "scenes" / args.scene
    lines = REFERENCE / "images" / args.scene / "lines.png"
    scene = toonkit.Scene.load(scene_dir / "scene.gltf")
    style = toonkit.Style.load(scene_dir / "style.json").to_dict()
    style["edges"] = EDGES
    if args.values:
        values = [parse_value(v) for v in args.values.split(",")]
    else:
        values = list(np.geomspace(*DEFAULT_RANGE[args.detector], args.steps))

    points = toonkit.sweep(scene, style, args.detector, values, lines, ssaa=args.ssaa, tolerance=args.tolerance)

    param = "threshold" if args.detector == "sobel" else "kp"
    print(f"{args.detector} {param} against {lines.relative_to(REFERENCE.parent)}, tolerance {args.tolerance} px")
    print(f"{param:>10} {'precision':>9} {'recall':>7} {'F1':>6} {'chamfer':>8} {'lines px':>9}")
    best = max(points, key=lambda p: p.f1)
    for p in points:
        mark = "  <- best F1" if p is best else ""
        print(f"{label(p.value):>10} {p.precision:9.4f} {p.recall:7.4f} {p.f1:6.4f} {p.chamfer_px:8.3f} "
              f"{p.line_pixels:9d}{mark}")

    fig, (pr, f1) = plt.subplots(1, 2, figsize=(10, 4))
    pr.plot([p.recall for p in points], [p.precision for p in points], marker="o")
    for p in points:
        pr.annotate(label(p.value), (p.recall, p.precision), textcoords="offset points", xytext=(4, 4), fontsize=8)
    pr.set_xlabel("recall")
    pr.set_ylabel("precision")
    pr.set_xlim(0, 1.02)
    pr.set_ylim(0, 1.02)
    pr.set_title(f"{args.detector} {param} on {args.scene}: precision-recall")
    pr.grid(True, alpha=0.3)
    numeric = [p for p in points if isinstance(p.value, float)]
    f1.semilogx([p.value for p in numeric], [p.f1 for p in numeric], marker="o")
    f1.set_xlabel(param)
    f1.set_ylabel(f"F1 at {args.tolerance} px")
    f1.set_ylim(0, 1.02)
    f1.set_title(f"best F1 {best.f1:.3f} at {param} {label(best.value)}")
    f1.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

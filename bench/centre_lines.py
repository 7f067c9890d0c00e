#!/usr/bin/python3
"""Image-space lines against Freestyle: F1 of the paper's masks and of centre lines (issue 23).

For each reference scene (reference/scenes/<scene>), the image-space detectors the reference
cases use (tests/render/<scene>_lines_image: Sobel 5x5 on Nv and contour on Z) are rendered
at the scene's reference size and line width, and their lines are measured against
Freestyle's line pass (reference/images/<scene>/lines.png) with the lines metric
(docs/design.md, "Metrics": a pixel is a line pixel where its line coverage is over one half,
matches within 1.5 px). The variants:

  mask        "thin": false with the cases' thresholds: the paper's look, as before issue 23
  thin        centre lines with the cases' thresholds
  thin auto   centre lines, "threshold": "auto" and "kp": "auto"
  default     centre lines, Sobel's "threshold": "auto" and contour's kp 0.2 (the default style's)

and, with --cost, the cost of the lines stage against the Sobel pass that feeds it at
1920x1080 on the 871k dragon, medians of --runs renders in one process (steady state: the
pixel pool warm), a one-Sobel style, thin and mask side by side.

    bench/centre_lines.py [--build build] [--json out.json] [--md out.md] [--cost] [--runs 15]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENES = ["teapot", "bunny", "dragon_48k", "sphere_plane", "occluders"]


def case_edges(scene):
    with open(os.path.join(ROOT, "tests", "render", f"{scene}_lines_image", "case.json")) as f:
        case = json.load(f)
    return case["render"]["style_overrides"]["edges"]


def variant_edges(edges, variant):
    out = []
    for e in edges:
        e = dict(e)
        if variant == "mask":
            e["thin"] = False
        elif variant == "thin auto":
            e["threshold" if e["plugin"] == "sobel" else "kp"] = "auto"
        elif variant == "default" and e["plugin"] == "sobel":
            e["threshold"] = "auto"  # the built-in default style's pair: Sobel auto, contour 0.2
        out.append(e)
    return out


def measure(toonkit, scene, variant):
    folder = os.path.join(ROOT, "reference", "scenes", scene)
    with open(os.path.join(folder, "settings.json")) as f:
        settings = json.load(f)
    with open(os.path.join(folder, "style.json")) as f:
        style = json.load(f)
    style["edges"] = variant_edges(case_edges(scene), variant)
    style.setdefault("shader", {})["specular"] = False
    sc = toonkit.Scene.load(os.path.join(folder, "scene.gltf"))
    w, h = settings["image"]["width"], settings["image"]["height"]
    frame = toonkit.render(sc, style, width=w, height=h, aovs=True)
    # The style's detectors' masks, combined by max: their drawn line coverage for centre
    # lines, the mask for the paper's look (at width 1 the compositor draws it as it is).
    masks = {name: a for name, a in frame.aovs.items() if name.startswith("edges.")}
    ref = os.path.join(ROOT, "reference", "images", scene, "lines.png")
    m = toonkit.compare(masks, ref, mode="lines")
    values = frame.stats.get("values", {})
    return dict(scene=scene, variant=variant, precision=m["precision"], recall=m["recall"], f1=m["f1"],
                chamfer_px=m["chamfer_px"], line_pixels=int(m["our_line_pixels"]),
                thresholds={k: v for k, v in values.items()}, lines_ms=frame.stats["stage_ms"].get("lines", 0.0),
                edges_ms=frame.stats["stage_ms"]["edges"])


def cost(toonkit, runs):
    mesh = os.path.join(ROOT, "reference", "meshes", "dragon_871k.ply")
    sc = toonkit.Scene.load(mesh)
    rows = []
    for thin in (False, True):
        style = {"shader": {"plugin": "toon"},
                 "edges": [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4, "thin": thin}],
                 "lines": {"width": 1.5}}
        stages = {}
        for i in range(runs + 1):
            frame = toonkit.render(sc, style, width=1920, height=1080)
            if i == 0:
                continue  # the first frame faults the pool's pages in
            for k, v in frame.stats["stage_ms"].items():
                stages.setdefault(k, []).append(v)
            del frame
        med = {k: statistics.median(v) for k, v in stages.items()}
        rows.append(dict(thin=thin, runs=runs, **{f"{k}_ms": v for k, v in med.items()},
                         stages_total_ms=sum(med.values())))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--json")
    ap.add_argument("--md")
    ap.add_argument("--cost", action="store_true")
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--scenes", default=",".join(SCENES))
    o = ap.parse_args()
    sys.path.insert(0, os.path.join(o.build, "python"))
    import toonkit
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    rows = []
    for scene in o.scenes.split(","):
        for variant in ("mask", "thin", "thin auto", "default"):
            r = measure(toonkit, scene, variant)
            rows.append(r)
            print(f"{scene:13s} {variant:10s} P {r['precision']:.3f} R {r['recall']:.3f} F1 {r['f1']:.3f} "
                  f"chamfer {r['chamfer_px']:.2f} px  line px {r['line_pixels']}  "
                  + " ".join(f"{k}={v:.4g}" for k, v in r["thresholds"].items()), flush=True)
    costs = cost(toonkit, o.runs) if o.cost else []
    for c in costs:
        print(f"871k dragon 1920x1080 thin={c['thin']}: edges {c['edges_ms']:.2f} ms, lines {c['lines_ms']:.2f} ms, "
              f"composite {c['composite_ms']:.2f} ms, stages total {c['stages_total_ms']:.2f} ms "
              f"(medians of {c['runs']})", flush=True)
    doc = dict(commit=commit, command="bench/centre_lines.py " + " ".join(sys.argv[1:]), scenes=rows, cost=costs,
               date=time.strftime("%Y-%m-%d"))
    if o.json:
        with open(o.json, "w") as f:
            json.dump(doc, f, indent=1)
    if o.md:
        L = [f"Measured by `{doc['command']}` at commit {commit}, {doc['date']}.", "",
             "| scene | lines | precision | recall | F1 | chamfer (px) | line pixels | thresholds set |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for r in rows:
            L.append(f"| {r['scene']} | {r['variant']} | {r['precision']:.3f} | {r['recall']:.3f} | {r['f1']:.3f} | "
                     f"{r['chamfer_px']:.2f} | {r['line_pixels']} | "
                     + ", ".join(f"{k} = {v:.4g}" for k, v in r["thresholds"].items()) + " |")
        if costs:
            L += ["", "| 871k dragon, 1920x1080, one Sobel 5x5 | edges (ms) | lines (ms) | composite (ms) | "
                  "stages total (ms) |", "| --- | --- | --- | --- | --- |"]
            for c in costs:
                L.append(f"| {'centre lines' if c['thin'] else 'mask (thin false)'} | {c['edges_ms']:.2f} | "
                         f"{c['lines_ms']:.2f} | {c['composite_ms']:.2f} | {c['stages_total_ms']:.2f} |")
        with open(o.md, "w") as f:
            f.write("\n".join(L) + "\n")


if __name__ == "__main__":
    main()

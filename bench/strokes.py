#!/usr/bin/python3
"""Building strokes (issue 26): what line sets and line styles cost on the 871k dragon at
1920x1080, against the frame they are part of.

Four styles, each silhouette + crease + border with the toon shader, rendered --runs times in
one process (steady state: the topology cache and pixel pool warm, as in a shot), interleaved
so that the machine's load falls on all alike:

  plain       the first contract's single line set (its strokes are the polylines)
  taper       one set, chained, split at 70 degrees, thickness along the stroke and by the
              crease angle (examples/styles/ink_taper.json's set)
  dashed      one set, chained, thickness by distance, colour and alpha by distance, dashes
  two sets    a visible set and a hidden set (dashed) selecting the same types: the hidden
              lines' quantitative invisibility counted (when the generators make them)

Printed: the median of each stage and of the whole frame, and the strokes stage's share of
the frame (goal: under 10%).

    bench/strokes.py [--build build] [--runs 9] [--mesh reference/meshes/dragon_871k.ply]
"""

import argparse
import json
import os
import statistics
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EDGES = [{"plugin": "silhouette"}, {"plugin": "crease"}, {"plugin": "border"}]


def styles():
    with open(os.path.join(ROOT, "examples", "styles", "ink_taper.json")) as f:
        taper = json.load(f)["lines"]
    dashed = {"width": 2.5, "dashes": [8, 4], "caps": "butt", "modifiers": [
        {"type": "thickness", "by": "distance", "range": [3, 9], "curve": [[0, 1], [1, 0.35]]},
        {"type": "color", "by": "distance", "range": [3, 9], "colors": [[0, [0, 0, 0]], [1, [0.6, 0.6, 0.6]]]},
        {"type": "alpha", "by": "distance", "range": [3, 9], "curve": [[0, 1], [1, 0.5]]}]}
    two = [{"name": "visible", "width": 2},
           {"name": "hidden", "select": {"visibility": "hidden"}, "color": [0.5, 0.5, 0.5], "dashes": [5, 3],
            "caps": "butt"}]
    base = {"shader": {"plugin": "toon"}, "edges": EDGES}
    return {"plain": {**base, "lines": {"width": 2}}, "taper": {**base, "lines": taper},
            "dashed": {**base, "lines": dashed}, "two sets": {**base, "lines": two}}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--mesh", default=os.path.join(ROOT, "reference", "meshes", "dragon_871k.ply"))
    args = ap.parse_args()
    sys.path.insert(0, os.path.join(args.build, "python"))
    import toonkit

    scene = toonkit.Scene.load(args.mesh)
    named = {name: toonkit.Style(spec) for name, spec in styles().items()}
    stages = {name: {} for name in named}
    totals = {name: [] for name in named}
    strokes = {}
    for name, style in named.items():  # warm-up: topology, pools
        toonkit.render(scene, style, width=1920, height=1080)
    for _ in range(args.runs):
        for name, style in named.items():
            frame = toonkit.render(scene, style, width=1920, height=1080)
            for stage, ms in frame.stats["stage_ms"].items():
                stages[name].setdefault(stage, []).append(ms)
            totals[name].append(sum(frame.stats["stage_ms"].values()))
            strokes[name] = sum(len(s["strokes"]) for s in frame.strokes)
    load = os.getloadavg()[0]
    print(f"871k dragon, 1920x1080, medians of {args.runs} frames each (load {load:.1f}, {os.cpu_count()} cores)")
    order = ["edges", "lines", "strokes", "composite"]
    print("| style | strokes | " + " | ".join(f"{s} ms" for s in order) + " | frame ms | strokes share |")
    print("|---|---:|" + "---:|" * (len(order) + 2))
    for name in named:
        med = {s: statistics.median(v) for s, v in stages[name].items()}
        total = statistics.median(totals[name])
        share = 100.0 * med.get("strokes", 0.0) / total
        cells = " | ".join(f"{med.get(s, 0.0):.2f}" for s in order)
        print(f"| {name} | {strokes[name]} | {cells} | {total:.1f} | {share:.1f}% |")


if __name__ == "__main__":
    main()

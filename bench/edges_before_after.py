#!/usr/bin/python3
"""bench/edges_before_after.py: the edges stage of two builds of `toonkit render`, side by side.

  bench/edges_before_after.py --before DIR --after DIR --scene PATH [--size WxH] [--runs N]
                              [--edges silhouette,crease,border] [--max-qi-style]

DIR is a build (or install) tree with bin/toonkit and lib/. The two builds run alternately
(before, after, after, before, ...) so load from elsewhere hits both alike; each run's
`--stats-json` gives the stage times, and the medians of the edges stage and of the whole
frame's stages are printed. The runs' SVGs (every object-space line) are compared byte for
byte: the same lines, point for point, print "identical".
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def run(build, scene, style, size, svg):
    env = dict(os.environ, LD_LIBRARY_PATH=os.path.join(build, "lib"))
    w, h = size.split("x")
    out = subprocess.run([os.path.join(build, "bin", "toonkit"), "render", scene, "--style", style, "--width", w,
                          "--height", h, "--svg", svg, "--stats-json"], env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out)["stage_ms"]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--before", required=True)
    p.add_argument("--after", required=True)
    p.add_argument("--scene", required=True)
    p.add_argument("--size", default="640x480")
    p.add_argument("--runs", type=int, default=9)
    p.add_argument("--edges", default="silhouette,crease,border")
    o = p.parse_args()
    tmp = tempfile.mkdtemp(prefix="edges_before_after_")
    style = os.path.join(tmp, "style.json")
    with open(style, "w") as f:
        json.dump({"shader": {"plugin": "toon"}, "edges": [{"plugin": e} for e in o.edges.split(",")],
                   "lines": {"color": [0, 0, 0], "width": 1.5}}, f)
    times = {"before": [], "after": []}
    svgs = {k: os.path.join(tmp, k + ".svg") for k in times}
    builds = {"before": o.before, "after": o.after}
    for i in range(o.runs):
        order = ["before", "after"] if i % 2 == 0 else ["after", "before"]
        for k in order:
            times[k].append(run(builds[k], o.scene, style, o.size, svgs[k]))
    with open(svgs["before"], "rb") as a, open(svgs["after"], "rb") as b:
        same = a.read() == b.read()
    for k in ("before", "after"):
        edges = statistics.median(t["edges"] for t in times[k])
        total = statistics.median(sum(t.values()) for t in times[k])
        print(f"{k:6}  edges {edges:8.2f} ms  stages {total:8.2f} ms  (median of {o.runs}; {builds[k]})")
    print("SVG lines:", "identical" if same else "DIFFERENT")
    print("load average:", os.getloadavg()[0])
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())

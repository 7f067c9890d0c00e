#!/usr/bin/python3
"""bench/shots.py: issue 24's figures. Shots of the Blender-made fixtures of
reference/animation/, measured against Blender's frames of the same animation.

  bench/shots.py [--build DIR] [--out DIR] [--only temporal,skinning] [--fixtures a,b]

Sections:
  temporal  each fixture's whole shot rendered by toonkit (Python, render_sequence) with its
            object-space style (silhouette, crease, border: Freestyle's edge types) and an
            image-space one (Sobel 5x5 on Nv, contour on Z, as tests/render/*_lines_image), lines
            alone (the style rendered with black and with white lines; white - black is the line
            coverage, tests/render/run_render_tests.py); then `toonkit compare --mode temporal`
            on ours and on Freestyle's lines_####.png with the same motion vectors (toonkit's
            motion AOV, which matches Blender's Vector pass: test_10_shots.py), band flicker of
            toonkit's fill and of Cycles' fill_####.png (--bands), and per-frame line F1 against
            Freestyle's frame (`compare --mode lines`, tolerance 1.5 px as for stills)
  skinning  the bending tube's shot from the command line with --stats-json: posing (skinning,
            morph, normals) against the rest of each frame

Writes OUT/shots.json and OUT/shots.md (default bench/results/shots); the work files
(frames, AOVs, report pages) go to OUT/work/.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np
import OpenImageIO as oiio

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIXTURES = os.path.join(ROOT, "reference", "animation")
IMAGE_SPACE_EDGES = [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
                     {"plugin": "contour", "source": "Z", "kp": 0.2}]
# (name, edges (None: the fixture's object-space ones), antialiased lines, ssaa): the
# fixture's style as it is, its lines aliased as Freestyle's are, supersampled, and the
# image-space detectors.
VARIANTS = [("object", None, True, 1), ("object_aliased", None, False, 1), ("object_ssaa2", None, True, 2),
            ("image", IMAGE_SPACE_EDGES, True, 1)]


def fixture_settings(name):
    with open(os.path.join(FIXTURES, name, "settings.json")) as f:
        return json.load(f)


def fixture_style(name):
    with open(os.path.join(FIXTURES, name, "style.json")) as f:
        return json.load(f)


def write_rgba(path, pixels):
    """pixels: (H, W, 4) linear float."""
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], 4, oiio.FLOAT if path.endswith(".exr") else oiio.UINT8)
    out = oiio.ImageOutput.create(path)
    if not out or not out.open(path, spec):
        raise RuntimeError(f"cannot write {path}: {oiio.geterror()}")
    data = pixels if path.endswith(".exr") else np.clip(linear_to_srgb(pixels), 0, 1)
    out.write_image(np.ascontiguousarray(data, dtype=np.float32))
    out.close()


def linear_to_srgb(x):
    x = np.asarray(x, dtype=np.float64)
    rgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(np.maximum(x, 0), 1 / 2.4) - 0.055)
    rgb[..., 3] = x[..., 3]
    return rgb


def render_shot(toonkit, scene, style_dict, frames, size, fps, ssaa, out_dir):
    """Lines alone (lines_####.png, black on white), the fill without lines
    (fill_####.png, transparent background) and the AOVs (aov_####.exr) of
    every frame. Returns the per-frame seconds of one render."""
    os.makedirs(out_dir, exist_ok=True)
    black = dict(style_dict, lines=dict(style_dict.get("lines", {}), color=[0, 0, 0]))
    white = dict(style_dict, lines=dict(style_dict.get("lines", {}), color=[1, 1, 1]))
    fill = dict(style_dict, edges=[], background=[1, 1, 1, 0])
    styles = [toonkit.Style(s) for s in (black, white, fill)]
    w, h = size
    shots = [toonkit.render_sequence(scene, s, frames, fps=fps, width=w, height=h, ssaa=ssaa, aovs=(k == 0))
             for k, s in enumerate(styles)]
    seconds = []
    for number in frames:
        t0 = time.perf_counter()
        on_black = next(shots[0])
        seconds.append(time.perf_counter() - t0)
        on_white = next(shots[1])
        filled = next(shots[2])
        coverage = np.clip(on_white.image[..., 0] - on_black.image[..., 0], 0.0, 1.0)
        art = np.ones((h, w, 4), np.float32)
        art[..., :3] = (1.0 - coverage)[..., None]
        write_rgba(os.path.join(out_dir, f"lines_{number:04d}.png"), art)
        write_rgba(os.path.join(out_dir, f"fill_{number:04d}.png"), filled.image)
        on_black.write_aovs(os.path.join(out_dir, f"aov_{number:04d}.exr"))
    return seconds


def run_json(cmd):
    done = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))}: exit {done.returncode}: {done.stderr.strip()}")
    return json.loads(done.stdout)


def temporal_section(args, toonkit, cli, work):
    results = {}
    for name in args.fixtures:
        settings = fixture_settings(name)
        first, last = settings["frames"]["start"], settings["frames"]["end"]
        fps = settings["frames"].get("fps", 24)
        frames = list(range(first, last + 1))
        size = (settings["image"]["width"], settings["image"]["height"])
        scene = toonkit.Scene.load(os.path.join(FIXTURES, name, "scene.gltf"))
        reference = os.path.join(FIXTURES, name, "frames")
        style_path = os.path.join(FIXTURES, name, "style.json")
        entry = {"frames": f"{first}-{last}", "size": list(size)}
        for kind, edges, antialias, ssaa in VARIANTS:
            style = fixture_style(name)
            if edges is not None:
                style["edges"] = edges
                style["shader"]["specular"] = False
            style["lines"]["antialias"] = antialias
            out = os.path.join(work, name, kind)
            seconds = render_shot(toonkit, scene, style, frames, size, fps, ssaa, out)
            lines = run_json([cli, "compare", "--mode", "temporal", os.path.join(out, "lines_####.png"),
                              os.path.join(reference, "lines_####.png"), "--aovs", os.path.join(out, "aov_####.exr"),
                              "--frames", f"{first}-{last}", "--json", "--report", os.path.join(out, "report_lines")])
            f1 = []
            for n in frames:
                m = toonkit.compare(os.path.join(out, f"lines_{n:04d}.png"), os.path.join(reference, f"lines_{n:04d}.png"),
                                    mode="lines", tolerance=1.5)
                f1.append(m["f1"])
            entry[kind] = {
                "line_flicker": lines["ours"]["summary"]["line_flicker"],
                "vanished": lines["ours"]["summary"]["vanished"], "appeared": lines["ours"]["summary"]["appeared"],
                "line_flicker_freestyle": lines["reference"]["summary"]["line_flicker"],
                "worst_pair": lines["ours"]["summary"]["line_flicker_worst_pair"],
                "worst_pair_freestyle": lines["reference"]["summary"]["line_flicker_worst_pair"],
                "f1_min": min(f1), "f1_median": statistics.median(f1),
                "render_ms_median": 1000 * statistics.median(seconds[1:] or seconds),
                "pairs": {"ours": lines["ours"]["pairs"], "freestyle": lines["reference"]["pairs"]},
                "f1": f1,
            }
            if kind == "object":
                bands = run_json([cli, "compare", "--mode", "temporal", os.path.join(out, "fill_####.png"),
                                  os.path.join(reference, "fill_####.png"), "--aovs", os.path.join(out, "aov_####.exr"),
                                  "--frames", f"{first}-{last}", "--bands", style_path, "--json",
                                  "--report", os.path.join(out, "report_bands")])
                entry["bands"] = {"band_flicker": bands["ours"]["summary"]["band_flicker"],
                                  "band_flicker_cycles": bands["reference"]["summary"]["band_flicker"],
                                  "band_points": bands["ours"]["summary"]["band_points"],
                                  "band_points_cycles": bands["reference"]["summary"]["band_points"]}
            print(f"temporal {name} {kind}: line flicker {entry[kind]['line_flicker']:.4f} "
                  f"(Freestyle {entry[kind]['line_flicker_freestyle']:.4f}), F1 min {min(f1):.3f} "
                  f"median {statistics.median(f1):.3f}", flush=True)
        print(f"temporal {name} bands: {entry['bands']}", flush=True)
        results[name] = entry
    return results


def skinning_section(args, cli, work):
    out = os.path.join(work, "skinning")
    os.makedirs(out, exist_ok=True)
    cmd = [cli, "render", os.path.join(FIXTURES, "bending_tube", "scene.gltf"), "--style",
           os.path.join(FIXTURES, "bending_tube", "style.json"), "--frames", "1-48", "--width", 320, "--height", 240,
           "-o", os.path.join(out, "f_####.png"), "--stats-json", "--quiet"]
    done = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(done.stderr)
    pose, rest = [], []
    for line in done.stdout.splitlines():
        stats = json.loads(line)
        stages = stats["stage_ms"]
        pose.append(stages.get("pose", 0.0))
        rest.append(sum(v for k, v in stages.items() if k != "pose"))
    return {"frames": len(pose), "pose_ms_median": statistics.median(pose), "rest_ms_median": statistics.median(rest),
            "pose_share": statistics.median(pose) / (statistics.median(pose) + statistics.median(rest)),
            "summary": done.stderr.strip().splitlines()[-1]}


def markdown(results):
    lines = ["# Shots (issue 24): temporal coherence against Blender", ""]
    if "temporal" in results:
        lines += ["Line flicker: the share of tracked line pixels, frame t to t + 1 and back, with no line pixel "
                  "of the other frame within 1 px of where the motion vectors carried them (`toonkit compare --mode "
                  "temporal`); the same measure on Freestyle's frames with the same vectors. F1: per frame against "
                  "Freestyle's frame, 1.5 px.", "",
                  "| fixture | lines | toonkit flicker | Freestyle flicker | worst pair (toonkit / Freestyle) | "
                  "F1 min | F1 median |", "| --- | --- | --- | --- | --- | --- | --- |"]
        for name, e in results["temporal"].items():
            for kind, *_ in VARIANTS:
                k = e[kind]
                lines.append(f"| {name} | {kind} | {k['line_flicker']:.5f} | {k['line_flicker_freestyle']:.5f} | "
                             f"{k['worst_pair']:.4f} / {k['worst_pair_freestyle']:.4f} | {k['f1_min']:.3f} | "
                             f"{k['f1_median']:.3f} |")
        lines += ["", "Band flicker: of the tracked interior points whose N.L stayed within one ramp step, the "
                  "share whose shown band changed (`--bands`); Cycles' fill measured the same way.", "",
                  "| fixture | toonkit | Cycles toon emission | points (toonkit / Cycles) |", "| --- | --- | --- | --- |"]
        for name, e in results["temporal"].items():
            b = e["bands"]
            lines.append(f"| {name} | {b['band_flicker']:.5f} | {b['band_flicker_cycles']:.5f} | "
                         f"{int(b['band_points'])} / {int(b['band_points_cycles'])} |")
    if "skinning" in results:
        s = results["skinning"]
        lines += ["", "## Skinning", "",
                  f"bending_tube, {s['frames']} frames at 320x240 from the command line: posing (morph, skinning, "
                  f"normals) {s['pose_ms_median']:.3f} ms a frame (median), the rest of the frame "
                  f"{s['rest_ms_median']:.3f} ms: {100 * s['pose_share']:.1f}% of the frame.", "",
                  f"`{s['summary']}`"]
    return "\n".join(lines) + "\n"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default=os.path.join(ROOT, "build"))
    p.add_argument("--out", default=os.path.join(ROOT, "bench", "results", "shots"))
    p.add_argument("--only", default="temporal,skinning")
    p.add_argument("--fixtures", default="bending_tube,camera_orbit,moving_light")
    args = p.parse_args()
    args.fixtures = args.fixtures.split(",")
    sys.path.insert(0, os.path.join(args.build, "python"))
    import toonkit
    cli = os.path.join(args.build, "bin", "toonkit")
    work = os.path.join(args.out, "work")
    os.makedirs(work, exist_ok=True)
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    results = {"machine": {"cores": os.cpu_count()}, "toonkit": commit.stdout.strip()}
    for section in args.only.split(","):
        if section == "temporal":
            results["temporal"] = temporal_section(args, toonkit, cli, work)
        elif section == "skinning":
            results["skinning"] = skinning_section(args, cli, work)
        else:
            p.error(f"unknown section '{section}'")
    with open(os.path.join(args.out, "shots.json"), "w") as f:
        json.dump(results, f, indent=1)
    with open(os.path.join(args.out, "shots.md"), "w") as f:
        f.write(markdown(results))
    print(markdown(results))


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Issue 26: a still frame from the command line, toonkit against Blender, both whole processes.

  bench/cli_vs_blender.py [--build DIR] [--baseline DIR] [--out DIR] [--runs N] [--blender-runs N]
                          [--no-blender]

Scene: the reference scene dragon_48k (reference/scenes/dragon_48k: its camera, sun, 640x480,
ramp, and silhouette + crease + border lines) with the 201k dragon in place of the 48k one, built
once by reference/scenes/make_scenes.py's own functions in Blender (OUT/dragon_201k/scene.gltf,
with settings.json and style.json beside it; needs reference/fetch_meshes.sh's meshes).

- toonkit: `toonkit render OUT/dragon_201k/scene.gltf --style OUT/dragon_201k/style.json
  --width 640 --height 480 -o OUT/toonkit.png`, the whole process (start, dynamic linking, the
  plugins the style names, glTF load, lines, PNG write): wall time, and its CPU time (user +
  system, from wait4), which the machine's load moves less. Beside it `toonkit --version`, the
  process start alone, and one run with --stats-json a round for the stages.
- Blender 3.4: `blender -b --factory-startup -noaudio --python bench/cli_vs_blender.py -- ...`,
  which renders with reference/blender/render_references.py's functions (import_scene,
  setup_cycles, fill_materials: the exact toon emission; setup_freestyle), Freestyle drawn
  into the image rather than as a pass, written to PNG: the whole process's wall time, the
  import and render+write that the script times inside, and the render time Blender prints.

The two sides alternate: each round is --runs toonkit runs and one Blender run, --blender-runs
rounds; --baseline times another build's toonkit (the one before a change) the same way in
the same rounds. Medians, the ratio Blender / toonkit, the 1-minute load average at the start and end:
OUT/cli_vs_blender.json, and a Markdown section printed (bench/figures/issue26/README.md,
"Still frame from the command line"). OUT is bench/results/cli_vs_blender unless --out says.
Not a test: nothing here runs in CI.
"""
import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
REFERENCE = os.path.join(ROOT, "reference")
SOURCE_SCENE = "dragon_48k"  # the reference scene whose framing, style and settings are used
MESH = "dragon_201k.ply"
RESULT_PREFIX = "cli_vs_blender.py: "


# ---- Blender's side (this file run by blender --python) ------------------------------------

def blender_make(scene_dir, meshes):
    """Builds the scene with make_scenes.py's functions and exports it as scene.gltf."""
    sys.path.insert(0, os.path.join(REFERENCE, "scenes"))
    import make_scenes
    with open(os.path.join(scene_dir, "settings.json")) as f:
        settings = json.load(f)
    make_scenes.build(settings, meshes, scene_dir)
    make_scenes.export(os.path.join(scene_dir, "scene.gltf"))


def blender_render(scene_dir, out_png):
    """Import, the reference suite's Cycles toon emission and Freestyle, render, write; timed."""
    sys.path.insert(0, os.path.join(REFERENCE, "blender"))
    import render_references as rr
    times = {}
    style_path = os.path.join(scene_dir, "style.json")
    style = rr.load_json(style_path)
    settings = rr.load_json(os.path.join(scene_dir, "settings.json"))
    t0 = time.perf_counter()
    scene, _, toward_light = rr.import_scene(scene_dir, settings)
    times["import"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rr.setup_cycles(scene, settings)
    rr.fill_materials(rr.ramp_steps(style, style_path), rr.specular_settings(style, style_path), toward_light)
    rr.setup_freestyle(scene, style, settings)
    # toonkit draws its lines into the image: so does Freestyle here (the reference makes a pass)
    scene.view_layers[0].freestyle_settings.as_render_pass = False
    times["setup"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rr.render_still(scene, out_png)
    times["render_write"] = time.perf_counter() - t0
    import bpy
    print(RESULT_PREFIX + json.dumps({"times_s": times, "blender": bpy.app.version_string,
                                      "threads": scene.render.threads}), flush=True)


def blender_main():
    args = sys.argv[sys.argv.index("--") + 1:]
    if args[0] == "--make":
        blender_make(args[1], args[2])
    elif args[0] == "--render":
        blender_render(args[1], args[2])
    else:
        raise SystemExit(f"cli_vs_blender.py (in Blender): unknown mode {args[0]}")


# ---- the driver (this file run by python3) -----------------------------------------------------

class BenchError(Exception):
    pass


def timed(cmd, env=None):
    """Runs cmd: (stdout, wall seconds, CPU seconds user + system, peak RSS bytes)."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    out = p.stdout.read()
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    text = out.decode(errors="replace")
    if p.returncode != 0:
        raise BenchError(f"{' '.join(cmd)}: exit {p.returncode}\n{text[-3000:]}")
    return text, wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss * 1024


def blender_cmd(*args):
    return ["blender", "-b", "--factory-startup", "-noaudio", "--python", os.path.abspath(__file__), "--"] + list(args)


def make_scene(out, meshes):
    """OUT/dragon_201k: settings.json (the source scene's, the 201k mesh), style.json, scene.gltf."""
    scene_dir = os.path.join(out, "dragon_201k")
    gltf = os.path.join(scene_dir, "scene.gltf")
    src = os.path.join(REFERENCE, "scenes", SOURCE_SCENE)
    with open(os.path.join(src, "settings.json")) as f:
        settings = json.load(f)
    (obj,) = settings["objects"]
    obj["mesh"] = MESH
    settings["scene"] = "dragon_201k"
    settings["description"] = f"{SOURCE_SCENE}'s scene with {MESH} (bench/cli_vs_blender.py)"
    os.makedirs(scene_dir, exist_ok=True)
    text = json.dumps(settings, indent=2)
    settings_path = os.path.join(scene_dir, "settings.json")
    same = os.path.isfile(gltf) and os.path.isfile(settings_path) and open(settings_path).read() == text
    shutil.copy(os.path.join(src, "style.json"), os.path.join(scene_dir, "style.json"))
    if not same:
        if not os.path.isfile(os.path.join(meshes, MESH)):
            subprocess.run([os.path.join(REFERENCE, "fetch_meshes.sh"), "--dir", meshes], check=True)
        with open(settings_path, "w") as f:
            f.write(text)
        timed(blender_cmd("--make", scene_dir, meshes))
    return scene_dir, settings


def median(xs):
    return statistics.median(xs) if xs else None


def summary(xs):
    return {"median": median(xs), "min": min(xs), "max": max(xs), "samples": xs} if xs else None


def toonkit_round(toonkit, gltf, style, png, runs, res):
    cmd = [toonkit, "render", gltf, "--style", style, "--width", "640", "--height", "480", "-o", png]
    for _ in range(runs):
        _, wall, cpu, rss = timed(cmd)
        res["wall_s"].append(wall)
        res["cpu_s"].append(cpu)
        res["peak_rss_bytes"] = max(res.get("peak_rss_bytes", 0), rss)
        _, wall, cpu, _ = timed([toonkit, "--version"])
        res["start_wall_s"].append(wall)
        res["start_cpu_s"].append(cpu)
    text, wall, _, _ = timed(cmd + ["--stats-json"])
    stats = json.loads(text[text.index("{"):])
    res["stages"].append(stats)
    # what the stages leave out of the process: start, linking, plugins, style, exit
    res["outside_stages_s"].append(wall - sum(stats["stage_ms"].values()) / 1e3)
    res["command"] = " ".join(cmd)


def stage_medians(stats_runs):
    """Median milliseconds of each stage over the --stats-json runs."""
    names = list(stats_runs[0]["stage_ms"])
    return {n: median([s["stage_ms"][n] for s in stats_runs]) for n in names}


def blender_round(scene_dir, png, res):
    text, wall, cpu, rss = timed(blender_cmd("--render", scene_dir, png))
    line = next((l for l in text.splitlines() if l.startswith(RESULT_PREFIX)), None)
    if line is None:
        raise BenchError("Blender printed no result:\n" + text[-3000:])
    inside = json.loads(line[len(RESULT_PREFIX):])
    # what Blender itself reports after a still: " Time: 00:03.37 (Saving: 00:00.01)"
    m = re.findall(r"Time: (\d+):(\d+\.\d+) \(Saving: (\d+):(\d+\.\d+)\)", text)
    reported = int(m[-1][0]) * 60 + float(m[-1][1]) if m else None
    saving = int(m[-1][2]) * 60 + float(m[-1][3]) if m else None
    res["wall_s"].append(wall)
    res["cpu_s"].append(cpu)
    res["reported_render_s"].append(reported)
    res["reported_saving_s"].append(saving)
    for k, v in inside["times_s"].items():
        res.setdefault(k + "_s", []).append(v)
    res["peak_rss_bytes"] = max(res.get("peak_rss_bytes", 0), rss)
    res["version"], res["threads"] = inside["blender"], inside["threads"]


def markdown(r):
    tk, bl = r["toonkit"], r.get("blender")
    st = r["toonkit_stages_ms"]
    ms = lambda s: f"{s * 1e3:.0f} ms"
    L = ["## Still frame from the command line", "",
         f"The 201k dragon glTF (the `{SOURCE_SCENE}` reference scene with `{MESH}`), 640x480, toon + "
         "silhouette, crease and border, to PNG; both programs as whole processes, alternating "
         f"({r['runs']} toonkit runs and one Blender run a round, {r['blender_runs']} rounds; medians; CPU "
         "time from wait4). "
         f"{r['machine']}, 1-minute load average {r['load_start']:.1f} at the start, {r['load_end']:.1f} at the end; "
         f"toonkit {r['commit']}, {r['date']}.", "",
         "```", tk["command"], " ".join(r["blender_command"]) if bl else "(no Blender run)",
         "bench/cli_vs_blender.py " + " ".join(r["argv"]), "```", "",
         "| | wall | CPU (user + system) |", "| --- | --- | --- |",
         f"| toonkit render, whole process | {ms(tk['wall_s']['median'])} | {ms(tk['cpu_s']['median'])} |",
         f"| toonkit --version (process start) | {ms(tk['start_wall_s']['median'])} | "
         f"{ms(tk['start_cpu_s']['median'])} |",
         f"| toonkit render outside its stages (a --stats-json run's wall - its stages) | "
         f"{ms(tk['outside_stages_s']['median'])} | |"]
    if bl:
        L.append(f"| Blender {bl['version']}, whole process | {bl['wall_s']['median']:.2f} s | "
                 f"{bl['cpu_s']['median']:.2f} s |")
    if "baseline" in r:
        b = r["baseline"]
        L.insert(L.index("```") + 2, b["command"] + "   # before")
        L += [f"| toonkit before ({b['build']}), whole process | {ms(b['wall_s']['median'])} | "
              f"{ms(b['cpu_s']['median'])} |",
              f"| toonkit before, --version | {ms(b['start_wall_s']['median'])} | {ms(b['start_cpu_s']['median'])} |",
              f"| toonkit before, outside its stages | {ms(b['outside_stages_s']['median'])} | |"]
    L.append("")
    if "baseline" in r:
        L.append("Before, stages (median ms): " +
                 ", ".join(f"{k} {v:.1f}" for k, v in r["baseline"]["stages_ms"].items()) + ".")
        L.append("")
    L.append("toonkit's stages (`--stats-json`, median ms): " +
             ", ".join(f"{k} {v:.1f}" for k, v in st.items()) + ".")
    if bl:
        rep = bl["reported_render_s"]["median"] if bl["reported_render_s"] else None
        L += ["", f"Blender inside (median): import {bl['import_s']['median']:.2f} s, setup "
              f"{bl['setup_s']['median']:.2f} s, render + write {bl['render_write_s']['median']:.2f} s"
              + (f"; its own report: Time {rep:.2f} s" if rep is not None else "") + ".", "",
              f"**Ratio, Blender's whole process / toonkit's: {r['ratio_wall']:.1f}x** (goal >= 100x); "
              f"Blender's render alone / toonkit's whole process: {r['ratio_render']:.1f}x; CPU time: "
              f"{r['ratio_cpu']:.1f}x." + (f" Before: {r['ratio_wall_baseline']:.1f}x." if "ratio_wall_baseline" in r
                                            else "")]
    return "\n".join(L)


def main():
    p = argparse.ArgumentParser(prog="cli_vs_blender.py", description=__doc__.split("\n")[0])
    p.add_argument("--build", default=os.environ.get("TOONKIT_BUILD", os.path.join(ROOT, "build")))
    p.add_argument("--baseline", help="another build folder whose toonkit is timed alongside (before a change)")
    p.add_argument("--out", default=os.path.join(ROOT, "bench", "results", "cli_vs_blender"))
    p.add_argument("--meshes", default=os.environ.get("TOONKIT_MESH_DIR", os.path.join(REFERENCE, "meshes")))
    p.add_argument("--runs", type=int, default=7, help="toonkit runs a round (default 7)")
    p.add_argument("--blender-runs", type=int, default=3, help="rounds, one Blender run each (default 3)")
    p.add_argument("--no-blender", action="store_true")
    a = p.parse_args()
    builds = [a.build] + ([a.baseline] if a.baseline else [])
    toonkits = [os.path.join(os.path.abspath(b), "bin", "toonkit") for b in builds]
    for toonkit, build in zip(toonkits, builds):
        if not os.access(toonkit, os.X_OK):
            raise BenchError(f"{toonkit}: not built (cmake --build {build} --target toonkit_cli and the plugins)")
    os.makedirs(a.out, exist_ok=True)
    scene_dir, _ = make_scene(os.path.abspath(a.out), os.path.abspath(a.meshes))
    gltf, style = os.path.join(scene_dir, "scene.gltf"), os.path.join(scene_dir, "style.json")
    load_start = os.getloadavg()[0]
    tks = [{"wall_s": [], "cpu_s": [], "start_wall_s": [], "start_cpu_s": [], "outside_stages_s": [], "stages": []}
           for _ in toonkits]
    tk = tks[0]
    bl = {"wall_s": [], "cpu_s": [], "reported_render_s": [], "reported_saving_s": []}
    rounds = 1 if a.no_blender else a.blender_runs
    for k in range(rounds):
        for toonkit, res in zip(toonkits, tks):
            toonkit_round(toonkit, gltf, style, os.path.join(a.out, "toonkit.png"), a.runs, res)
        if not a.no_blender:
            blender_round(scene_dir, os.path.join(a.out, "blender.png"), bl)
        print(f"cli_vs_blender.py: round {k + 1}/{rounds}: toonkit {median(tk['wall_s']) * 1e3:.0f} ms"
              + (f", Blender {median(bl['wall_s']):.2f} s" if bl["wall_s"] else ""), file=sys.stderr)
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    r = {"argv": sys.argv[1:], "runs": a.runs, "blender_runs": rounds, "commit": commit,
         "date": time.strftime("%Y-%m-%d"), "load_start": load_start, "load_end": os.getloadavg()[0],
         "machine": f"{os.cpu_count()} cores",
         "toonkit": {k: summary(v) if isinstance(v, list) and k != "stages" else v for k, v in tk.items()},
         "toonkit_stages_ms": stage_medians(tk["stages"])}
    if a.baseline:
        b = tks[1]
        r["baseline"] = {k: summary(v) if isinstance(v, list) and k != "stages" else v for k, v in b.items()}
        r["baseline"].update(build=os.path.abspath(a.baseline), stages_ms=stage_medians(b["stages"]))
    if not a.no_blender:
        r["blender"] = {k: summary([x for x in v if x is not None]) if isinstance(v, list) else v
                        for k, v in bl.items()}
        r["blender_command"] = blender_cmd("--render", scene_dir, os.path.join(a.out, "blender.png"))
        b, t = r["blender"], r["toonkit"]
        render = b["reported_render_s"]["median"] if b["reported_render_s"] else b["render_write_s"]["median"]
        r.update(ratio_wall=b["wall_s"]["median"] / t["wall_s"]["median"],
                 ratio_render=render / t["wall_s"]["median"],
                 ratio_cpu=b["cpu_s"]["median"] / t["cpu_s"]["median"])
        if a.baseline:
            r["ratio_wall_baseline"] = b["wall_s"]["median"] / r["baseline"]["wall_s"]["median"]
    with open(os.path.join(a.out, "cli_vs_blender.json"), "w") as f:
        json.dump(r, f, indent=2)
    print(markdown(r))


if __name__ == "__main__":
    try:
        import bpy  # noqa: F401  (present only inside Blender)
    except ImportError:
        try:
            main()
        except BenchError as e:
            print(f"cli_vs_blender.py: error: {e}", file=sys.stderr)
            sys.exit(1)
    else:
        blender_main()

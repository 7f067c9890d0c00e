#!/usr/bin/python3
"""Reference tests: toonkit's renders held against Blender's and POV-Ray's.

  run_render_tests.py --toonkit BUILD/bin/toonkit --out DIR [--case NAME ...] [--update] [--json OUT]

Each folder tests/render/<case>/ holds a case.json:

  scene        the folder under reference/scenes/ (scene.gltf, style.json, settings.json)
  render       how toonkit renders it: "style_overrides" (top-level keys of the scene's
               style.json replaced, "a.b" keys replaced inside an object), "output" (the
               -o file name), "aovs" (also write --aovs), "lines_only" (see below),
               "line_style" (a style of reference/scenes/<scene>/line_styles.json: its line
               sets replace the style's "lines", as Freestyle drew them; applied before the
               overrides)
  comparisons  each: "mode" (toonkit compare --mode), "ours" ("image", "aovs" or "lines"),
               "reference" (a path from the repository root, or {"subtract": [A, B]}: A - B
               in R G B with A's alpha, made with oiiotool), "bounds" (each a metric, "min"
               or "max", and the "reason" for the number; "aim_min"/"aim_max" are reported,
               not enforced), "report" (further metrics to print) and "only_facing_camera"
               (see below)

Facing the camera only: with "only_facing_camera": {"reason": ...} (the case renders "aovs"),
a comparison measures only the pixels whose shading normal faces the camera, Nv . E > 0 with
E the direction from the surface toward the eye through the pixel centre (the scene's
perspective camera). POV-Ray turns a normal that faces away from the ray toward it before
shading, so there its normal map is -N by its own convention (reference/README.md). The other
pixels get alpha 0 in a copy of ours (DIR/<case>/facing_<n>.exr), which the compare leaves
out with their 1 px neighbourhood, like any coverage edge; the metric
"excluded_facing_away" reports how many covered pixels the rule removed.

Lines alone: a toonkit PNG has the lines over the fill, and a dark fill is not a line. With
"lines_only", the style is rendered twice to EXR, with black and with white lines; the
composite is linear, out = c line + (1 - c) under, so white - black is the line coverage c
exactly, whatever the fill. The runner writes it as black lines on white (lines.exr), which
`toonkit compare --mode lines` binarizes at 0.5 like Freestyle's alpha. With line sets (a list
as "lines"), every set is drawn black, then white; a set with a colour modifier is refused (it
would paint its own colour over both).

Everything a case makes goes to DIR/<case>/; when a bound fails, DIR/<case>/report_<n>/ gets
the compare page (ours, the reference, the amplified difference). References are never
rewritten except with --update (or TOONKIT_UPDATE_REFERENCES=1), and then only toonkit's own
(tests/render/<case>/ref/); Blender's and POV-Ray's come from reference/regenerate.sh alone.
Exit code 0 when every bound holds, 1 otherwise, 2 on a broken case.
"""
import argparse
import copy
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import OpenImageIO as oiio

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CASES = os.path.join(ROOT, "tests", "render")


class CaseError(Exception):
    """A case that cannot run (bad case.json, a failing command): not a bound failure."""


def run(cmd, log):
    log.write("$ " + " ".join(cmd) + "\n")
    done = subprocess.run(cmd, capture_output=True, text=True)
    log.write(done.stdout + done.stderr)
    if done.returncode != 0:
        raise CaseError(f"{' '.join(cmd)}: exit {done.returncode}: {done.stderr.strip()}")
    return done.stdout


def styled(scene_style, overrides, where):
    style = copy.deepcopy(scene_style)
    for key, value in overrides.items():
        node = style
        parts = key.split(".")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise CaseError(f"{where}: render.style_overrides.{key}: '{part}' is not an object of the style")
            node = node[part]
        node[parts[-1]] = value
    return style


def write_json(path, value):
    with open(path, "w") as f:
        json.dump(value, f, indent=2)


def read_rgba(path):
    buf = oiio.ImageBuf(path)
    if buf.has_error:
        raise CaseError(f"{path}: {buf.geterror()}")
    return buf.get_pixels(oiio.FLOAT)


def lines_only(render_style, out_dir, render_cmd, log):
    """Line coverage alone, from two renders that differ only in the line colour."""
    images = {}
    for colour in ("black", "white"):
        style = copy.deepcopy(render_style)
        sets = style.setdefault("lines", {})
        for line_set in sets if isinstance(sets, list) else [sets]:
            if any(m.get("type") == "color" for m in line_set.get("modifiers", [])):
                raise CaseError(f"lines_only: line set '{line_set.get('name')}' has a colour modifier, which "
                                "would paint over the black and white that measure coverage")
            line_set["color"] = [0, 0, 0] if colour == "black" else [1, 1, 1]
        style["background"] = [1, 1, 1, 1]
        style_path = os.path.join(out_dir, f"style_lines_{colour}.json")
        write_json(style_path, style)
        out = os.path.join(out_dir, f"lines_{colour}.exr")
        run(render_cmd(style_path, out), log)
        images[colour] = read_rgba(out)
    coverage = np.clip((images["white"][..., :3] - images["black"][..., :3]).mean(axis=-1), 0.0, 1.0)
    picture = np.ones(coverage.shape + (4,), np.float32)
    picture[..., :3] = (1.0 - coverage)[..., None]
    path = os.path.join(out_dir, "lines.exr")
    spec = oiio.ImageSpec(coverage.shape[1], coverage.shape[0], 4, oiio.FLOAT)
    out = oiio.ImageOutput.create(path)
    if not out or not out.open(path, spec) or not out.write_image(picture) or not out.close():
        raise CaseError(f"{path}: cannot write: {oiio.geterror()}")
    return path


def reference_path(spec, out_dir, index, where, log):
    if isinstance(spec, str):
        path = os.path.join(ROOT, spec)
        if not os.path.exists(path):
            raise CaseError(f"{where}: reference {spec} does not exist")
        return path
    if isinstance(spec, dict) and list(spec) == ["subtract"] and len(spec["subtract"]) == 2:
        a, b = (os.path.join(ROOT, p) for p in spec["subtract"])
        path = os.path.join(out_dir, f"reference_{index}.exr")
        run(["oiiotool", a, "--ch", "R,G,B", b, "--ch", "R,G,B", "--sub", a, "--ch", "A", "--chappend",
             "-d", "float", "-o", path], log)
        return path
    raise CaseError(f"{where}: reference: a path or {{\"subtract\": [A, B]}}")


def perspective_camera(scene_gltf, where):
    """tan(yfov / 2) of the glTF's first camera, the one toonkit renders with."""
    with open(scene_gltf) as f:
        cameras = json.load(f).get("cameras", [])
    if not cameras or cameras[0].get("type") != "perspective":
        raise CaseError(f"{where}: only_facing_camera needs a perspective camera first in {scene_gltf}")
    return float(np.tan(0.5 * cameras[0]["perspective"]["yfov"]))


def facing_camera_only(mine, aovs, tan_half_fov, out_dir, index):
    """A copy of `mine` with alpha 0 where toonkit's Nv faces away from the eye; the count removed."""
    planes = {}
    buf = oiio.ImageBuf(aovs)
    pixels = buf.get_pixels(oiio.FLOAT)
    names = list(buf.spec().channelnames)
    for c in ("Nv.X", "Nv.Y", "Nv.Z", "A"):
        if c not in names:
            raise CaseError(f"{aovs}: no channel {c} (only_facing_camera reads Nv and A)")
        planes[c] = pixels[..., names.index(c)]
    h, w = planes["A"].shape
    aspect = w / h
    # camera space: the ray through a pixel centre is d = (sx t a, sy t, -1), E = -d
    sx = (2.0 * (np.arange(w) + 0.5) / w - 1.0)[None, :] * tan_half_fov * aspect
    sy = (1.0 - 2.0 * (np.arange(h) + 0.5) / h)[:, None] * tan_half_fov
    facing = planes["Nv.Z"] - planes["Nv.X"] * sx - planes["Nv.Y"] * sy > 0.0
    image = read_rgba(mine)
    covered = image[..., 3] > 0.5
    image[..., 3] = np.where(facing, image[..., 3], 0.0)
    path = os.path.join(out_dir, f"facing_{index}.exr")
    spec = oiio.ImageSpec(w, h, 4, oiio.FLOAT)
    out = oiio.ImageOutput.create(path)
    if not out or not out.open(path, spec) or not out.write_image(image) or not out.close():
        raise CaseError(f"{path}: cannot write: {oiio.geterror()}")
    return path, int((covered & ~facing).sum())


def line_style_sets(scene_dir, name, where):
    """The line sets of style `name` in the scene's line_styles.json (what Freestyle drew)."""
    path = os.path.join(scene_dir, "line_styles.json")
    try:
        with open(path) as f:
            styles = json.load(f)["styles"]
    except (OSError, KeyError, ValueError) as e:
        raise CaseError(f"{where}: render.line_style: {path}: {e}")
    if name not in styles:
        raise CaseError(f"{where}: render.line_style: '{name}' is not one of {sorted(styles)} in {path}")
    return copy.deepcopy(styles[name]["lines"])


def is_toonkit_reference(case_dir, path):
    return os.path.realpath(path).startswith(os.path.realpath(os.path.join(case_dir, "ref")) + os.sep)


def check_bound(metrics, bound, where):
    name = bound.get("metric")
    if name not in metrics:
        raise CaseError(f"{where}: metric '{name}' is not one of {sorted(metrics)}")
    if not bound.get("reason"):
        raise CaseError(f"{where}: bound on {name} gives no reason")
    value = metrics[name]
    for key, ok in (("min", lambda v, b: v >= b), ("max", lambda v, b: v < b),
                    ("aim_min", lambda v, b: v >= b), ("aim_max", lambda v, b: v < b)):
        if key in bound:
            return {"metric": name, "value": value, "bound": ("<" if "max" in key else ">=") + f" {bound[key]}",
                    "held": bool(ok(value, bound[key])), "enforced": not key.startswith("aim")}
    raise CaseError(f"{where}: bound on {name} has no min, max, aim_min or aim_max")


def run_case(name, args, update):
    case_dir = os.path.join(CASES, name)
    where = os.path.join("tests", "render", name, "case.json")
    with open(os.path.join(case_dir, "case.json")) as f:
        case = json.load(f)
    out_dir = os.path.join(args.out, name)
    os.makedirs(out_dir, exist_ok=True)
    log = open(os.path.join(out_dir, "log.txt"), "w")
    started = time.monotonic()

    scene = case.get("scene")
    render = case.get("render", {})
    if scene:
        scene_dir = os.path.join(ROOT, "reference", "scenes", scene)
        with open(os.path.join(scene_dir, "style.json")) as f:
            scene_style = json.load(f)
        with open(os.path.join(scene_dir, "settings.json")) as f:
            size = json.load(f)["image"]
        scene_args = [os.path.join(scene_dir, "scene.gltf")]
    else:  # the built-in teapot and the default style
        scene_style, scene_args = None, []
        size = {"width": 640, "height": 480}
    style_path, style = None, None
    if scene_style is not None:
        if "line_style" in render:
            scene_style = dict(scene_style, lines=line_style_sets(scene_dir, render["line_style"], where))
        style = styled(scene_style, render.get("style_overrides", {}), where)
        style_path = os.path.join(out_dir, "style.json")
        write_json(style_path, style)

    def render_cmd(style_file, output, aovs=None):
        cmd = [args.toonkit, "render", *scene_args, "-o", output, "--width", str(size["width"]),
               "--height", str(size["height"]), "--ssaa", str(render.get("ssaa", 1))]
        if style_file:
            cmd += ["--style", style_file]
        if aovs:
            cmd += ["--aovs", aovs]
        return cmd

    ours = {"image": os.path.join(out_dir, render.get("output", "image.png"))}
    if render.get("aovs"):
        ours["aovs"] = os.path.join(out_dir, "aovs.exr")
    run(render_cmd(style_path, ours["image"], ours.get("aovs")), log)
    if render.get("lines_only"):
        if style_path is None:
            raise CaseError(f"{where}: render.lines_only needs a scene and its style")
        ours["lines"] = lines_only(style, out_dir, render_cmd, log)

    results = []
    failed = False
    for index, comparison in enumerate(case.get("comparisons", [])):
        cwhere = f"{where}: comparisons[{index}]"
        if comparison.get("ours") not in ours:
            raise CaseError(f"{cwhere}: ours: '{comparison.get('ours')}' is not rendered by this case ({sorted(ours)})")
        mine = ours[comparison["ours"]]
        reference = reference_path(comparison.get("reference"), out_dir, index, cwhere, log)
        if update and is_toonkit_reference(case_dir, reference):
            shutil.copyfile(mine, reference)
            log.write(f"updated {reference}\n")
        elif update:
            log.write(f"not updated: {reference} is made by the reference scripts (reference/regenerate.sh)\n")
        excluded = None
        if "only_facing_camera" in comparison:
            if not comparison["only_facing_camera"].get("reason"):
                raise CaseError(f"{cwhere}: only_facing_camera gives no reason")
            if "aovs" not in ours or not scene:
                raise CaseError(f"{cwhere}: only_facing_camera needs a scene and render.aovs")
            tan_half_fov = perspective_camera(scene_args[0], cwhere)
            mine, excluded = facing_camera_only(mine, ours["aovs"], tan_half_fov, out_dir, index)
        cmd = [args.toonkit, "compare", mine, reference, "--mode", comparison["mode"], "--json"]
        if "tolerance" in comparison:
            cmd += ["--tolerance", str(comparison["tolerance"])]
        metrics = json.loads(run(cmd, log))["metrics"]
        checks = [check_bound(metrics, b, f"{cwhere}: bounds[{k}]") for k, b in enumerate(comparison.get("bounds", []))]
        for extra in comparison.get("report", []):
            if extra not in metrics:
                raise CaseError(f"{cwhere}: report: metric '{extra}' is not one of {sorted(metrics)}")
            checks.append({"metric": extra, "value": metrics[extra], "bound": "", "held": True, "enforced": False})
        if excluded is not None:
            checks.append({"metric": "excluded_facing_away", "value": excluded, "bound": "", "held": True,
                           "enforced": False})
        this_failed = any(c["enforced"] and not c["held"] for c in checks)
        if this_failed or args.reports:
            report_dir = os.path.join(out_dir, f"report_{index}")
            run([c for c in cmd if c != "--json"] + ["--report", report_dir], log)
        failed = failed or this_failed
        results.append({"mode": comparison["mode"], "ours": os.path.relpath(mine, args.out),
                        "reference": comparison["reference"], "checks": checks, "pixels": metrics.get("pixels")})
    return {"case": name, "failed": failed, "seconds": time.monotonic() - started, "comparisons": results}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--toonkit", required=True, help="the built toonkit command")
    parser.add_argument("--out", required=True, help="folder for the renders, logs and failure pages")
    parser.add_argument("--case", action="append", help="run only this case (repeatable)")
    parser.add_argument("--update", action="store_true",
                        help="rewrite toonkit's own references (never Blender's or POV-Ray's)")
    parser.add_argument("--reports", action="store_true", help="write the compare page for every comparison")
    parser.add_argument("--json", help="also write the results here")
    args = parser.parse_args()
    args.toonkit = os.path.abspath(args.toonkit)
    args.out = os.path.abspath(args.out)
    update = args.update or os.environ.get("TOONKIT_UPDATE_REFERENCES") == "1"

    names = args.case or sorted(d for d in os.listdir(CASES) if os.path.isfile(os.path.join(CASES, d, "case.json")))
    started = time.monotonic()
    results, broken = [], False
    for name in names:
        try:
            results.append(run_case(name, args, update))
        except (CaseError, OSError, KeyError, ValueError) as e:
            print(f"{name}: cannot run: {e}", file=sys.stderr)
            broken = True
            continue
        r = results[-1]
        for c in r["comparisons"]:
            for check in c["checks"]:
                verdict = ("ok" if check["held"] else "FAIL") if check["enforced"] else \
                          ("report" if not check["bound"] else ("aim met" if check["held"] else "aim missed"))
                print(f"{name:28} {c['mode']:8} {check['metric']:18} {check['value']:<12.6g} "
                      f"{check['bound']:12} {verdict}")
        print(f"{name:28} {'FAILED' if r['failed'] else 'passed'} in {r['seconds']:.1f} s"
              + (f": see {os.path.join(args.out, name)}" if r["failed"] else ""))
    total = time.monotonic() - started
    print(f"{len(results)} cases in {total:.1f} s, {sum(r['failed'] for r in results)} failed"
          + (", some could not run" if broken else ""))
    if args.json:
        write_json(args.json, {"seconds": total, "cases": results})
    sys.exit(2 if broken else (1 if any(r["failed"] for r in results) else 0))


if __name__ == "__main__":
    main()

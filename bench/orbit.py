#!/usr/bin/python3
"""bench/orbit.py: issue 24's orbit benchmark. A 240-frame camera orbit of the 201k dragon
at 1920x1080, default style, PNG sequence, the whole run from the command line, against
Blender's per-frame time for the same frames (Cycles toon emission + Freestyle).

  bench/orbit.py [--build DIR] [--out DIR] [--frames A-B] [--width W] [--height H]
                 [--runs N] [--blender-runs N] [--blender-frames 1,80,160] [--no-blender]

Steps:
  scene    reference/meshes/dragon_201k.ply to OUT/work/orbit.gltf (+ .bin): the mesh, a light
           grey material, a sun from above-front, a perspective camera (yfov 40 degrees, 16:9)
           on a child of the empty node "orbit" at the mesh's bounding-box centre, a little
           above it and looking at it, 2.2 bounding-sphere radii away or as much farther as
           keeps the whole dragon in frame at every angle; and the animation "orbitAction":
           orbit's rotation about +Y sampled once a frame as Blender's exporter writes it
           (frame N at N/24 s, frames 1..241, 360 degrees from 1 to 241). Frame 1 is rendered
           small to check the camera sees the dragon.
  toonkit  `toonkit render OUT/work/orbit.gltf --frames 1-240 --width 1920 --height 1080
           -o OUT/work/frames/f_####.png --quiet`: the whole process's wall time (frames/s =
           frames / wall time) and the per-frame render and write medians of its summary line
  blender  `blender -b ... --python bench/blender_frame.py -- --gltf OUT/work/orbit.gltf
           --width W --height H --samples 1 --freestyle --frames 1,80,160`: each frame's
           bpy.ops.render.render() alone; the median is Blender's per-frame time, and
           the ratio is that over toonkit's per-frame time (wall time / frames)

With --runs N toonkit runs N times and the medians are reported (every sample is kept in the
JSON); Blender's runs (--blender-runs, default 1) alternate with toonkit's, so a change of load
hits both. Writes OUT/orbit.json and OUT/orbit.md (default OUT: bench/results/orbit) and prints
the table; the frames and the scene go to OUT/work/. Needs numpy and OpenImageIO (Debian's
python3; scripts/setup.sh) and Blender 3.4 (scripts/setup.sh --references; or --no-blender).
Most of a full run's time is Blender's; a small check:

  bench/orbit.py --frames 1-12 --width 640 --height 360 --blender-frames 1,7
"""
import argparse
import datetime
import json
import math
import os
import re
import statistics
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH = os.path.join(ROOT, "bench")
MESHES = os.environ.get("TOONKIT_MESH_DIR", os.path.join(ROOT, "reference", "meshes"))
MESH = os.path.join(MESHES, "dragon_201k.ply")

FPS = 24               # the timeline of Blender's exporter and of toonkit's --fps default
ORBIT_FRAMES = 240     # one turn: frame 241 is frame 1 turned 360 degrees
YFOV_DEGREES = 40.0
ASPECT = 16.0 / 9.0
# The camera's distance from the centre, in bounding-sphere radii: at least this, farther when
# the mesh would leave the frame at some angle of the orbit (framing_distance).
MIN_CAMERA_DISTANCE = 2.2
FRAME_MARGIN = 0.95    # the mesh's projection stays within this share of the half-frame
CAMERA_ELEVATION_DEGREES = 10.0
TOWARD_LIGHT = (0.3, 1.0, 0.8)  # from above-front (the camera's side at frame 1), a little to the right
BASE_COLOR = [0.8, 0.8, 0.8, 1.0]
GOAL_FPS = 30.0
GOAL_RATIO = 100.0

# toonkit's summary line on stderr after a shot, e.g. "toonkit: 240 frames (1-240) in 7.12 s,
# 33.7 frames/s; per frame (medians) render 25.1 ms, write 17.0 ms, written while ..."
SUMMARY = re.compile(r"toonkit: (?P<frames>\d+) frames? \((?P<range>[^)]*)\) in (?P<seconds>[\d.]+) s, "
                     r"(?P<fps>[\d.]+) frames/s; per frame \(medians\) render (?P<render_ms>[\d.]+) ms, "
                     r"write (?P<write_ms>[\d.]+) ms(?P<rest>.*)")

PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "<i2", "int16": "<i2",
             "ushort": "<u2", "uint16": "<u2", "int": "<i4", "int32": "<i4", "uint": "<u4", "uint32": "<u4",
             "float": "<f4", "float32": "<f4", "double": "<f8", "float64": "<f8"}


class BenchError(Exception):
    pass


def median(xs):
    return statistics.median(xs) if xs else float("nan")


# ---- scene -----------------------------------------------------------------------------------

def read_ply(path):
    """Binary little-endian PLY as reference/convert_mesh.py writes it: a vertex element of
    scalar properties (x, y, z, and nx, ny, nz when present) and a face element of one
    'list uchar int' property holding triangles. Returns (positions, normals or None, triangles)."""
    if not os.path.exists(path):
        raise BenchError(f"{path} is missing: reference/fetch_meshes.sh fetches and converts the meshes")
    with open(path, "rb") as f:
        if f.readline().strip() != b"ply":
            raise BenchError(f"{path}: not a PLY file")
        elements = []  # [name, count, [(property, dtype or ('list', count dtype, item dtype))]]
        while True:
            line = f.readline()
            if not line:
                raise BenchError(f"{path}: end of file before end_header")
            words = line.decode("ascii").split()
            if not words or words[0] in ("comment", "obj_info"):
                continue
            if words[0] == "format":
                if words[1] != "binary_little_endian":
                    raise BenchError(f"{path}: format {words[1]}; reference/convert_mesh.py writes "
                                     "binary_little_endian")
            elif words[0] == "element":
                elements.append([words[1], int(words[2]), []])
            elif words[0] == "property":
                if words[1] == "list":
                    elements[-1][2].append((words[4], ("list", PLY_TYPES[words[2]], PLY_TYPES[words[3]])))
                else:
                    elements[-1][2].append((words[2], PLY_TYPES[words[1]]))
            elif words[0] == "end_header":
                break
        data = {}
        for name, count, props in elements:
            lists = [p for p in props if isinstance(p[1], tuple)]
            if not lists:
                dtype = np.dtype([(p, t) for p, t in props])
            elif len(props) == 1:
                # Every face a triangle (convert_mesh.py fans polygons), so a face record has a
                # fixed size and the whole element reads as one array.
                _, count_type, item_type = lists[0][1]
                dtype = np.dtype([("n", count_type), ("v", item_type, 3)])
            else:
                raise BenchError(f"{path}: element {name}: a list among other properties is not read here")
            raw = f.read(count * dtype.itemsize)
            if len(raw) != count * dtype.itemsize:
                raise BenchError(f"{path}: element {name}: file ends early")
            data[name] = np.frombuffer(raw, dtype=dtype)
    if "vertex" not in data or "face" not in data:
        raise BenchError(f"{path}: needs a vertex and a face element")
    vertex, face = data["vertex"], data["face"]
    if not (face["n"] == 3).all():
        raise BenchError(f"{path}: faces that are not triangles (reference/convert_mesh.py writes triangles)")
    positions = np.stack([vertex[c] for c in "xyz"], axis=1).astype("<f4")
    names = vertex.dtype.names
    normals = np.stack([vertex[c] for c in ("nx", "ny", "nz")], axis=1).astype("<f4") \
        if all(c in names for c in ("nx", "ny", "nz")) else None
    triangles = face["v"].astype("<u4")
    if triangles.size and triangles.max() >= len(positions):
        raise BenchError(f"{path}: a face index is outside 0..{len(positions) - 1}")
    return positions, normals, triangles


def normalized(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def quaternion_of_axes(x, y, z):
    """The unit quaternion (x, y, z, w) of the rotation whose matrix has columns x, y, z."""
    m = np.stack([x, y, z], axis=1)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    return (np.asarray(q) / np.linalg.norm(q)).tolist()


def look_along(z_axis, up=(0.0, 1.0, 0.0)):
    """Rotation of a node whose local +Z points along z_axis, its +Y as near `up` as it can be.
    A glTF camera looks down its local -Z and a directional light shines down it, so a camera
    gets z_axis = eye - target and a light the direction toward it."""
    z = normalized(z_axis)
    up = np.asarray(up, dtype=np.float64)
    if abs(np.dot(z, up)) > 0.99:
        up = np.array([0.0, 0.0, 1.0])
    x = normalized(np.cross(up, z))
    y = np.cross(z, x)
    return quaternion_of_axes(x, y, z)


def orbit_keys(frames=ORBIT_FRAMES, fps=FPS):
    """Key times and rotations of "orbitAction", once a frame as Blender's exporter samples
    it: frame N (1..frames + 1) at N/fps seconds, turned 360 * (N - 1) / frames degrees about +Y."""
    numbers = np.arange(1, frames + 2)
    times = (numbers / fps).astype("<f4")
    half = np.radians(360.0 * (numbers - 1) / frames) / 2.0
    # The half angle runs continuously (no sign flip of the quaternion, even past 180 degrees),
    # so consecutive keys are close and the interpolation between them takes the short way.
    rotations = np.stack([np.zeros_like(half), np.sin(half), np.zeros_like(half), np.cos(half)], axis=1)
    return times, rotations.astype("<f4")


def orbit_axes(degrees, elevation):
    """The camera's axes (x, y, z: right, up, back) at `degrees` round the orbit, looking at the centre."""
    turn, e = math.radians(degrees), math.radians(elevation)
    z = np.array([math.sin(turn) * math.cos(e), math.sin(e), math.cos(turn) * math.cos(e)])
    x = normalized(np.cross([0.0, 1.0, 0.0], z))
    return x, np.cross(z, x), z


def framing_distance(positions, centre, radius):
    """The camera distance, in bounding-sphere radii, that keeps every vertex inside the frame
    (FRAME_MARGIN) at every frame of the orbit, MIN_CAMERA_DISTANCE at the least. The camera
    sits at d * radius along its +Z and looks at the centre, so a vertex v (from the centre)
    is at depth d * radius - v.z and stays in frame while |v.y| <= m * tan(yfov / 2) * depth,
    and likewise for x: d >= (|v.y| / (m * tan(yfov / 2)) + v.z) / radius."""
    v = positions.astype(np.float64) - centre
    tan_y = FRAME_MARGIN * math.tan(math.radians(YFOV_DEGREES) / 2.0)
    tan_x = tan_y * ASPECT
    needed = MIN_CAMERA_DISTANCE
    for k in range(ORBIT_FRAMES):
        x, y, z = orbit_axes(360.0 * k / ORBIT_FRAMES, CAMERA_ELEVATION_DEGREES)
        depth_offset = v @ z
        needed = max(needed, float((np.abs(v @ y) / tan_y + depth_offset).max()) / radius,
                     float((np.abs(v @ x) / tan_x + depth_offset).max()) / radius)
    return needed


def write_scene(gltf_path, ply_path):
    """The orbit scene as glTF 2.0 (JSON + .bin beside it). Returns a summary of what it holds."""
    positions, normals, triangles = read_ply(ply_path)
    lo, hi = positions.min(axis=0).astype(np.float64), positions.max(axis=0).astype(np.float64)
    centre = (lo + hi) / 2.0
    radius = float(np.linalg.norm(positions.astype(np.float64) - centre, axis=1).max())
    distance = framing_distance(positions, centre, radius)
    # The camera in the orbit node's frame (the node sits at the centre): in front (+Z), a little
    # above, looking at the centre.
    eye = distance * radius * orbit_axes(0.0, CAMERA_ELEVATION_DEGREES)[2]
    times, rotations = orbit_keys()

    chunks, views = [], []

    def add_view(array, target=None):
        offset = sum(len(c) for c in chunks)
        blob = np.ascontiguousarray(array).tobytes()
        chunks.append(blob)  # every component is 4 bytes, so every view stays 4-byte aligned
        view = {"buffer": 0, "byteOffset": offset, "byteLength": len(blob)}
        if target:
            view["target"] = target
        views.append(view)
        return len(views) - 1

    accessors = []

    def add_accessor(array, kind, component, target=None, bounds=False):
        acc = {"bufferView": add_view(array, target), "componentType": component, "count": len(array), "type": kind}
        if bounds:
            acc["min"] = np.atleast_1d(array.min(axis=0)).tolist()
            acc["max"] = np.atleast_1d(array.max(axis=0)).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    FLOAT, UNSIGNED_INT, ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 5126, 5125, 34962, 34963
    attributes = {"POSITION": add_accessor(positions, "VEC3", FLOAT, ARRAY_BUFFER, bounds=True)}
    if normals is not None:
        attributes["NORMAL"] = add_accessor(normals, "VEC3", FLOAT, ARRAY_BUFFER)
    # (Without NORMAL toonkit computes angle-weighted normals, as for the PLY itself.)
    indices = add_accessor(triangles.reshape(-1), "SCALAR", UNSIGNED_INT, ELEMENT_ARRAY_BUFFER)
    key_times = add_accessor(times, "SCALAR", FLOAT, bounds=True)  # glTF requires an input's min/max
    key_rotations = add_accessor(rotations, "VEC4", FLOAT)

    bin_path = os.path.splitext(gltf_path)[0] + ".bin"
    blob = b"".join(chunks)
    size = 2.0 * radius
    gltf = {
        "asset": {"version": "2.0", "generator": "toonkit bench/orbit.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "directional", "name": "sun", "intensity": 1.0}]}},
        "scene": 0,
        "scenes": [{"name": "orbit", "nodes": [0, 1, 2]}],
        "nodes": [
            {"name": "dragon", "mesh": 0},
            {"name": "orbit", "translation": centre.tolist(), "children": [3]},
            {"name": "sun", "rotation": look_along(TOWARD_LIGHT), "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"name": "camera", "camera": 0, "translation": eye.tolist(), "rotation": look_along(eye)},
        ],
        "cameras": [{"name": "camera", "type": "perspective", "perspective": {
            "yfov": math.radians(YFOV_DEGREES), "aspectRatio": ASPECT, "znear": 0.01 * size, "zfar": 100.0 * size}}],
        "materials": [{"name": "grey", "pbrMetallicRoughness": {"baseColorFactor": BASE_COLOR,
                                                               "metallicFactor": 0.0, "roughnessFactor": 1.0}}],
        "meshes": [{"name": "dragon", "primitives": [{"attributes": attributes, "indices": indices, "material": 0}]}],
        "animations": [{"name": "orbitAction",
                        "samplers": [{"input": key_times, "output": key_rotations, "interpolation": "LINEAR"}],
                        "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}}]}],
        "buffers": [{"uri": os.path.basename(bin_path), "byteLength": len(blob)}],
        "bufferViews": views,
        "accessors": accessors,
    }
    with open(bin_path, "wb") as f:
        f.write(blob)
    with open(gltf_path, "w") as f:
        json.dump(gltf, f, indent=1)
        f.write("\n")
    return {"path": gltf_path, "mesh": ply_path, "vertices": len(positions), "triangles": len(triangles),
            "normals": "from the PLY" if normals is not None else "toonkit's angle-weighted",
            "centre": centre.tolist(), "radius": radius, "camera_distance": float(np.linalg.norm(eye)),
            "camera_distance_radii": distance}


def check_scene(toonkit, gltf, work):
    """Renders frame 1 at a small size and checks the dragon covers a fair part of it: the
    scene loads, the camera frames the mesh. Returns the covered fraction."""
    import OpenImageIO as oiio
    png = os.path.join(work, "check_frame_1.png")
    run([toonkit, "render", gltf, "--frame", "1", "--width", "320", "--height", "180", "-o", png])
    image = oiio.ImageBuf(png)
    if image.has_error:
        raise BenchError(f"{png}: {image.geterror()}")
    pixels = image.get_pixels(oiio.FLOAT)
    # The default style's background is white: a pixel is the dragon's (or a line's) when it is not.
    covered = float((pixels[..., :3] < 0.98).any(axis=2).mean())
    if not 0.05 < covered < 0.9:
        raise BenchError(f"{png}: the dragon covers {100 * covered:.1f}% of frame 1; the camera misses it")
    return covered


# ---- runs ------------------------------------------------------------------------------------

def run(cmd, timeout=7200):
    """Runs cmd: (stdout, stderr, wall seconds around the whole process)."""
    cmd = [str(c) for c in cmd]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise BenchError(f"{' '.join(cmd)}: exit {done.returncode}\n{done.stderr[-3000:]}")
    return done.stdout, done.stderr, wall


def frame_count(frames):
    m = re.fullmatch(r"(\d+)-(\d+)(?::(\d+))?", frames)
    if not m:
        raise BenchError(f"--frames {frames}: expected A-B or A-B:STEP")
    first, last, step = int(m.group(1)), int(m.group(2)), int(m.group(3) or 1)
    return len(range(first, last + 1, step))


def toonkit_run(cmd, frames):
    """One whole `toonkit render --frames` run: its wall time and its summary line's figures."""
    _, stderr, wall = run(cmd)
    summary = next((m for m in map(SUMMARY.search, stderr.splitlines()) if m), None)
    if summary is None:
        raise BenchError(f"toonkit printed no summary line:\n{stderr[-3000:]}")
    if int(summary["frames"]) != frames:
        raise BenchError(f"toonkit rendered {summary['frames']} frames, expected {frames}")
    return {"wall_s": wall, "fps": frames / wall, "render_ms": float(summary["render_ms"]),
            "write_ms": float(summary["write_ms"]), "toonkit_seconds": float(summary["seconds"]),
            "toonkit_fps": float(summary["fps"]), "summary": summary.group(0)}


def blender_command(gltf, a):
    return ["blender", "-b", "--factory-startup", "-noaudio", "--python", os.path.join(BENCH, "blender_frame.py"),
            "--", "--gltf", gltf, "--width", a.width, "--height", a.height, "--samples", "1", "--freestyle",
            "--frames", a.blender_frames]


def blender_run(cmd):
    """One Blender run of bench/blender_frame.py --frames: its result line, and the whole run's wall time."""
    stdout, _, wall = run(cmd)
    for line in stdout.splitlines():
        if line.startswith("blender_frame.py: "):
            result = json.loads(line[len("blender_frame.py: "):])
            result["wall_s"] = wall
            return result
    raise BenchError("blender_frame.py printed no result:\n" + stdout[-3000:])


def blender_orbit_degrees(result, centre):
    """The orbit angle of Blender's camera at each frame it rendered, from its world matrix:
    the importer turns glTF's Y-up into Z-up ((x, y, z) -> (x, -z, y)), so the orbit is about
    Blender's +Z and frame 1's camera lies toward glTF +Z, Blender's -Y."""
    c = np.array([centre[0], -centre[2], centre[1]])
    out = {}
    for frame, matrix in result["camera_to_world"].items():
        d = np.array(matrix)[:3, 3] - c
        # glTF's rotation about +Y by t takes +Z toward +X, which is Blender's +X from -Y:
        # counterclockwise about Blender's +Z.
        out[frame] = math.degrees(math.atan2(d[0], -d[1])) % 360.0
    return out


def blender_version():
    try:
        done = subprocess.run(["blender", "--version"], capture_output=True, text=True, timeout=120)
        return done.stdout.splitlines()[0] if done.stdout else "?"
    except OSError:
        return None


def cpu_model():
    """The processor's name for the report's machine line (Linux's /proc/cpuinfo)."""
    try:
        with open("/proc/cpuinfo") as f:
            return next((l.split(":", 1)[1].strip() for l in f if l.startswith("model name")), "?")
    except OSError:
        return "?"


def git_commit():
    done = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return done.stdout.strip() or "?"


# ---- report ----------------------------------------------------------------------------------

def shown(path):
    """A path as the report shows it: from the repository's root when it lies inside, so the
    commands run as they are written from there."""
    path = str(path)
    return os.path.relpath(path, ROOT) if path.startswith(ROOT + os.sep) else path


def quote(cmd):
    return " ".join(shown(c) for c in cmd)


def markdown(res):
    tk, bl = res["toonkit"], res.get("blender")
    a = res["settings"]
    lines = [f"# Orbit (issue 24): {a['frames_count']} frames of the 201k dragon at {a['width']}x{a['height']}", "",
             f"{res['date']}, toonkit {res['commit']}, {res['machine']['cores']} cores ({res['machine']['cpu']}), "
             f"1-minute load average {res['load']['start']:.2f} at the start, {res['load']['end']:.2f} at the end; "
             f"{res['blender_version'] or 'Blender not run'}.", "",
             f"Scene: `{shown(res['scene']['path'])}` from `{shown(res['scene']['mesh'])}` "
             f"({res['scene']['vertices']} vertices, {res['scene']['triangles']} triangles, normals "
             f"{res['scene']['normals']}); the camera {res['scene']['camera_distance']:.4g} from the centre "
             f"({res['scene']['camera_distance_radii']:.2f} bounding-sphere radii, the whole dragon in frame at "
             f"every angle), {CAMERA_ELEVATION_DEGREES:g} degrees above it, yfov {YFOV_DEGREES:g} degrees, "
             f"orbiting once in {ORBIT_FRAMES} frames.", "",
             "Commands:", "", "```", quote(tk["command"])]
    if bl:
        lines.append(quote(bl["command"]))
    lines += ["```", "",
              "| figure | value | goal | met |", "| --- | --- | --- | --- |",
              f"| toonkit frames/s, whole run from the command line | {tk['fps_median']:.1f} | >= {GOAL_FPS:g} | "
              f"{'yes' if tk['fps_median'] >= GOAL_FPS else 'no'} |",
              f"| toonkit wall time ({tk['runs']} run{'s' if tk['runs'] > 1 else ''}, median) | "
              f"{tk['wall_median_s']:.2f} s | | |",
              f"| toonkit per frame (wall time / frames) | {1e3 * tk['per_frame_s']:.1f} ms | | |",
              f"| toonkit render, per frame (median) | {tk['render_ms_median']:.1f} ms | | |",
              f"| toonkit write, per frame (median) | {tk['write_ms_median']:.1f} ms | | |"]
    if bl:
        for frame, seconds in bl["frames_median_s"].items():
            lines.append(f"| Blender render, frame {frame} | {seconds:.2f} s | | |")
        lines += [f"| Blender per frame (median) | {bl['per_frame_s']:.2f} s | | |",
                  f"| Blender / toonkit per frame | {res['ratio']:.0f}x | >= {GOAL_RATIO:g}x | "
                  f"{'yes' if res['ratio'] >= GOAL_RATIO else 'no'} |"]
    lines += ["", "toonkit's summary line" + (" (first run)" if tk["runs"] > 1 else "") + ":", "",
              f"`{tk['samples'][0]['summary']}`"]
    if bl:
        lines += ["", "Blender's camera, orbit angle about the centre at each rendered frame (expected "
                  "360 x (N - 1) / 240): " + ", ".join(f"frame {f}: {d:.2f} degrees"
                                                        for f, d in bl["orbit_degrees"].items()) + "."]
    lines += ["", "Blender's time is `bpy.ops.render.render()` alone for each frame (Cycles on the CPU, 1 sample, "
              "toon emission, Freestyle silhouette/border/crease), after `scene.frame_set(N)`; its import and setup "
              "are left out. toonkit's is the whole process: start, load, every frame rendered and written."]
    return "\n".join(lines) + "\n"


# ---- main ------------------------------------------------------------------------------------

def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default=os.environ.get("TOONKIT_BUILD", os.path.join(ROOT, "build")))
    p.add_argument("--out", default=os.path.join(ROOT, "bench", "results", "orbit"))
    p.add_argument("--frames", default=f"1-{ORBIT_FRAMES}", help="toonkit's frames, A-B[:STEP] (default 1-240)")
    p.add_argument("--width", type=int, default=1920)
    p.add_argument("--height", type=int, default=1080)
    p.add_argument("--runs", type=int, default=1, help="toonkit runs; the medians are reported")
    p.add_argument("--blender-runs", type=int, default=1, help="Blender runs, alternating with toonkit's")
    p.add_argument("--blender-frames", default="1,80,160", help="the frames Blender renders, a comma list")
    p.add_argument("--no-blender", action="store_true")
    a = p.parse_args()
    if a.runs < 1 or a.blender_runs < 1:
        p.error("--runs and --blender-runs need at least 1")
    try:
        frames = frame_count(a.frames)
        toonkit = os.path.join(a.build, "bin", "toonkit")
        if not os.path.exists(toonkit):
            raise BenchError(f"{toonkit} is missing: build toonkit first (or give --build DIR)")
        version = None
        if not a.no_blender:
            version = blender_version()
            if version is None:
                raise BenchError("blender is not on PATH: scripts/setup.sh --references installs it "
                                 "(or --no-blender runs toonkit alone)")
        work = os.path.join(a.out, "work")
        frames_dir = os.path.join(work, "frames")
        os.makedirs(frames_dir, exist_ok=True)
        for name in os.listdir(frames_dir):  # a longer earlier run's frames would look like this run's
            if re.fullmatch(r"f_\d+\.png", name):
                os.remove(os.path.join(frames_dir, name))
        load_start = os.getloadavg()[0]

        gltf = os.path.join(work, "orbit.gltf")
        scene = write_scene(gltf, MESH)
        scene["check_coverage"] = check_scene(toonkit, gltf, work)
        print(f"scene: {gltf}: {scene['triangles']} triangles; frame 1 at 320x180 covers "
              f"{100 * scene['check_coverage']:.1f}% of the image", flush=True)

        tk_cmd = [toonkit, "render", gltf, "--frames", a.frames, "--width", a.width, "--height", a.height,
                  "-o", os.path.join(frames_dir, "f_####.png"), "--quiet"]
        bl_cmd = blender_command(gltf, a)
        tk_runs, bl_runs = [], []
        for k in range(max(a.runs, 0 if a.no_blender else a.blender_runs)):
            if k < a.runs:
                tk_runs.append(toonkit_run(tk_cmd, frames))
                print(f"toonkit run {k + 1}: {tk_runs[-1]['wall_s']:.2f} s, {tk_runs[-1]['fps']:.1f} frames/s",
                      flush=True)
            if not a.no_blender and k < a.blender_runs:
                bl_runs.append(blender_run(bl_cmd))
                renders = ", ".join(f"frame {f} {s:.2f} s" for f, s in bl_runs[-1]["frames"].items())
                print(f"blender run {k + 1}: {renders}", flush=True)

        wall = median([r["wall_s"] for r in tk_runs])
        res = {
            "date": datetime.datetime.now().isoformat(timespec="seconds"),
            "commit": git_commit(),
            "machine": {"cores": os.cpu_count(), "cpu": cpu_model()},
            "blender_version": version,
            "settings": {"frames": a.frames, "frames_count": frames, "width": a.width, "height": a.height,
                         "runs": a.runs, "blender_runs": 0 if a.no_blender else a.blender_runs,
                         "blender_frames": None if a.no_blender else a.blender_frames},
            "scene": scene,
            "toonkit": {"command": tk_cmd, "runs": len(tk_runs), "wall_median_s": wall, "fps_median": frames / wall,
                        "per_frame_s": wall / frames,
                        "render_ms_median": median([r["render_ms"] for r in tk_runs]),
                        "write_ms_median": median([r["write_ms"] for r in tk_runs]),
                        "goal_fps": GOAL_FPS, "samples": tk_runs},
        }
        if bl_runs:
            per_frame = {f: median([r["frames"][f] for r in bl_runs]) for f in bl_runs[0]["frames"]}
            every = [s for r in bl_runs for s in r["frames"].values()]
            res["blender"] = {"command": bl_cmd, "runs": len(bl_runs), "frames_median_s": per_frame,
                              "per_frame_s": median(every),
                              "orbit_degrees": blender_orbit_degrees(bl_runs[0], scene["centre"]),
                              "samples": bl_runs}
            res["ratio"] = res["blender"]["per_frame_s"] / res["toonkit"]["per_frame_s"]
            res["goal_ratio"] = GOAL_RATIO
            for frame, degrees in res["blender"]["orbit_degrees"].items():
                expected = 360.0 * (int(frame) - 1) / ORBIT_FRAMES % 360.0
                off = (degrees - expected + 180.0) % 360.0 - 180.0
                if abs(off) > 0.5:
                    print(f"warning: Blender's camera at frame {frame} is {degrees:.2f} degrees round the orbit, "
                          f"expected {expected:.2f}: its frames are not toonkit's", file=sys.stderr)
        res["load"] = {"start": load_start, "end": os.getloadavg()[0]}
    except BenchError as e:
        sys.exit(f"bench/orbit.py: {e}")

    def stringify(x):  # the commands as text in the JSON, paths as shown() gives them
        return [shown(c) for c in x]
    res["toonkit"]["command"] = stringify(res["toonkit"]["command"])
    if "blender" in res:
        res["blender"]["command"] = stringify(res["blender"]["command"])
    for key in ("path", "mesh"):  # the scene's files, not this machine's paths
        if key in res.get("scene", {}):
            res["scene"][key] = shown(res["scene"][key])
    with open(os.path.join(a.out, "orbit.json"), "w") as f:
        json.dump(res, f, indent=1)
        f.write("\n")
    md = markdown(res)
    with open(os.path.join(a.out, "orbit.md"), "w") as f:
        f.write(md)
    print(md)


if __name__ == "__main__":
    main()

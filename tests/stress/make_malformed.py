#!/usr/bin/python3
"""Malformed inputs for `toonkit render`, made from the fixtures in tests/data,
and the check that each gives a clean error.

  make_malformed.py generate OUT_DIR      writes the corpus and OUT_DIR/manifest.json
  make_malformed.py check OUT_DIR TOONKIT  writes it again, then runs `TOONKIT render` on every case

Kinds of damage: truncations at many lengths, seeded bit flips, wrong glTF
accessor counts, strides, offsets and component types, indices out of range,
negative and huge counts (PLY headers, STL triangle counts, OBJ indices),
broken JSON (glTF and style files), images that are not images (a texture and a
ramp_texture), and style values of the wrong type or range.

Each case says what is expected: "error" (the input is broken, so exit 1
with one line on stderr naming the file), "warning" (the render goes on
without what is broken, exit 0 with the whole image written and a warning
line naming the file), or "either" (a bit flip in a value may leave a valid
file: then exit 0 with the whole image written, or a clean error). In every case: no signal, no hang (timeout), no sanitizer report, and
after an error no output file (nor a temporary one) left in the output folder.
Deterministic: the same seed files give the same corpus.
"""
import json
import os
import random
import re
import shutil
import struct
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "data")
TIMEOUT_S = 30


class Corpus:
    def __init__(self, out):
        self.out = out
        self.cases = []
        os.makedirs(out, exist_ok=True)

    def add(self, name, data, expect, scene=None, style=None, extra=None):
        """Writes `data` as `name`; the case renders it as the scene (or with it
        as the style, on the built-in teapot)."""
        path = os.path.join(self.out, name)
        with open(path, "wb") as f:
            f.write(data if isinstance(data, bytes) else data.encode())
        for extra_name, extra_data in (extra or {}).items():
            with open(os.path.join(self.out, extra_name), "wb") as f:
                f.write(extra_data if isinstance(extra_data, bytes) else extra_data.encode())
        case = {"name": name, "expect": expect}
        if style:
            case["style"] = name
            if scene:
                case["scene"] = scene
        else:
            case["scene"] = name
        self.cases.append(case)


def read(name):
    with open(os.path.join(DATA, name), "rb") as f:
        return f.read()


def truncations(corpus, stem, ext, data, count, expect="error"):
    """Cuts at `count` lengths spread over the file (and at 0)."""
    lengths = sorted({0} | {len(data) * k // count for k in range(1, count)})
    for n in lengths:
        if n < len(data):
            corpus.add(f"{stem}_trunc{n:05d}.{ext}", data[:n], expect)


def bit_flips(corpus, stem, ext, data, count, rng, expect="either", header_only=None):
    """Flips one bit at `count` seeded places (within the first `header_only`
    bytes when given: structural bytes, where a flip must be an error or a
    harmless value change)."""
    limit = header_only or len(data)
    for k in range(count):
        i = rng.randrange(limit)
        b = rng.randrange(8)
        flipped = bytearray(data)
        flipped[i] ^= 1 << b
        corpus.add(f"{stem}_flip{k:03d}_{i}_{b}.{ext}", bytes(flipped), expect)


def gltf_cases(corpus, rng):
    text = read("scene.gltf").decode()
    doc = json.loads(text)
    binary = read("scene.bin")
    png = read("checker.png")
    # The .bin and texture the glTF names sit next to every case.
    with open(os.path.join(corpus.out, "scene.bin"), "wb") as f:
        f.write(binary)
    with open(os.path.join(corpus.out, "checker.png"), "wb") as f:
        f.write(png)

    def variant(name, mutate, expect="error", extra=None):
        d = json.loads(text)
        mutate(d)
        corpus.add(name, json.dumps(d, indent=1), expect, extra=extra)

    truncations(corpus, "gltf", "gltf", text.encode(), 80)
    # Bit flips in the JSON text: mostly broken JSON, sometimes a changed
    # number or name that still loads.
    bit_flips(corpus, "gltf", "gltf", text.encode(), 60, rng)
    # Accessors no primitive reads may hold anything: a loader never looks.
    used = {v for mesh in doc["meshes"] for p in mesh["primitives"]
            for v in list(p["attributes"].values()) + [p.get("indices")] if v is not None}
    for a in range(len(doc["accessors"])):
        # 2**62 + 1 and 2**64 - 1: stride * (count - 1) wraps around in 64 bits.
        for count in (0, 1, 5, 7, 1000, 2**31 - 1, 2**32 + 3, 2**62 + 1, 2**64 - 1, -1, -2**31):
            def m(d, a=a, count=count):
                d["accessors"][a]["count"] = count
            # A smaller count can still be valid (fewer vertices or indices
            # that stay in range); any other must be refused.
            small_ok = count in (1, 5) and a != 0
            variant(f"gltf_acc{a}_count{count}.gltf", m,
                    "either" if small_ok or count == 0 or a not in used else "error")
        for stride in (1, 3, 7, 255, 256, 1 << 20, -4):
            def m(d, a=a, stride=stride):
                d["bufferViews"][d["accessors"][a]["bufferView"]]["byteStride"] = stride
            # tinygltf reads a negative value of an unsigned property as
            # absent (0, the default), so toonkit never sees it: the file
            # then loads as if the key were not there.
            variant(f"gltf_acc{a}_stride{stride}.gltf", m, "either" if stride < 0 or a not in used else "error")
        for offset in (1, 3, 160, 10**9, 2**64 - 4, -8):
            def m(d, a=a, offset=offset):
                d["accessors"][a]["byteOffset"] = offset
            variant(f"gltf_acc{a}_offset{offset}.gltf", m, "either" if (offset == 1 and a == 4) or offset < 0 or a not in used else "error")
        for ctype in (5120, 5122, 5124, 5130, 0, 9999):
            def m(d, a=a, ctype=ctype):
                d["accessors"][a]["componentType"] = ctype
            variant(f"gltf_acc{a}_ctype{ctype}.gltf", m, "either")
        for typ in ("VEC4", "MAT4", "SCALAR", "VEC9", 3):
            def m(d, a=a, typ=typ):
                d["accessors"][a]["type"] = typ
            variant(f"gltf_acc{a}_type{typ}.gltf", m, "either")
        # No view: zeros (glTF 2.0, 3.6.2.3), which cost no bytes: a count
        # that matches the other attributes may load; a huge one is refused.
        for count in (4, 2**40):
            def m(d, a=a, count=count):
                del d["accessors"][a]["bufferView"]
                d["accessors"][a]["count"] = count
            variant(f"gltf_acc{a}_noview{count}.gltf", m, "error" if a in used and count > 4 else "either")
    used_views = {doc["accessors"][a]["bufferView"] for a in used}
    for bv in range(len(doc["bufferViews"])):
        expect = "error" if bv in used_views else "either"
        for length in (0, 1, 10**9, -1):
            def m(d, bv=bv, length=length):
                d["bufferViews"][bv]["byteLength"] = length
            variant(f"gltf_bv{bv}_length{length}.gltf", m, expect)
        for buf in (1, -1, 99):
            def m(d, bv=bv, buf=buf):
                d["bufferViews"][bv]["buffer"] = buf
            variant(f"gltf_bv{bv}_buffer{buf}.gltf", m, expect)
        # 2**64 - 16: the offset plus the length wraps around in 64 bits.
        for offset in (161, 2**64 - 16):
            def m(d, bv=bv, offset=offset):
                d["bufferViews"][bv]["byteOffset"] = offset
            variant(f"gltf_bv{bv}_offset{offset}.gltf", m, expect)
    # Known leniency (tinygltf): an optional index of -1 reads as "absent",
    # so NORMAL or TEXCOORD_0 = -1, a texture index -1, a matrix that is not
    # 16 numbers and a "scenes" that is not an array load as if the key were
    # missing. Marked "either" here; toonkit would have to check the raw JSON.
    for ref in ("POSITION", "NORMAL", "TEXCOORD_0"):
        for acc in (99, -1, 3):
            def m(d, ref=ref, acc=acc):
                d["meshes"][0]["primitives"][0]["attributes"][ref] = acc
            variant(f"gltf_attr_{ref}_{acc}.gltf", m, "either" if acc == -1 and ref != "POSITION" else "error")
    for idx in (99, -1, 0, 2):
        def m(d, idx=idx):
            d["meshes"][0]["primitives"][0]["indices"] = idx
        variant(f"gltf_indices_acc{idx}.gltf", m)

    # Indices out of range: the u16 index buffer (bufferView 3, offset 128)
    # pointing past the 4 vertices, in a copy of the .bin.
    for k, value in enumerate((4, 5, 65535)):
        bad = bytearray(binary)
        struct.pack_into("<H", bad, 128 + 2 * (k % 6), value)
        def m(d, k=k):
            d["buffers"][0]["uri"] = f"gltf_badidx{k}.bin"
        variant(f"gltf_badidx{k}.gltf", m, extra={f"gltf_badidx{k}.bin": bytes(bad)})
    # The buffer shorter than it says, missing, or not base64.
    for k, (uri, blob) in enumerate([("short.bin", binary[:100]), ("missing.bin", None),
                                      ("data:application/octet-stream;base64,@@@@", None)]):
        def m(d, uri=uri):
            d["buffers"][0]["uri"] = uri
        variant(f"gltf_buffer{k}.gltf", m, extra={uri: blob} if blob is not None else None)
    for length in (0, 161, 10**12, -5):
        def m(d, length=length):
            d["buffers"][0]["byteLength"] = length
        variant(f"gltf_buflen{length}.gltf", m, "either" if length == 0 else "error")
    # Images that are not images: text, a truncated PNG, an empty file.
    for k, blob in enumerate([b"this is not a png\n", png[:40], b"", b"\x89PNG\r\n\x1a\n" + b"\0" * 64]):
        def m(d, k=k):
            d["images"][0]["uri"] = f"not_image{k}.png"
        variant(f"gltf_notimage{k}.gltf", m, "warning", extra={f"not_image{k}.png": blob})
    for tex in (5, -1):
        def m(d, tex=tex):
            d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = tex
        variant(f"gltf_texindex{tex}.gltf", m, "either" if tex == -1 else "error")
    for node_ref in (99, -1):
        def m(d, node_ref=node_ref):
            d["scenes"][0]["nodes"].append(node_ref)
        variant(f"gltf_node{node_ref}.gltf", m)
    def cycle(d):
        d["nodes"][0].setdefault("children", []).append(0)
    variant("gltf_node_cycle.gltf", cycle)
    for matrix in ([1, 0, 0], [float("nan")] * 16, [0] * 16):
        def m(d, matrix=matrix):
            d["nodes"][0]["matrix"] = matrix
        variant(f"gltf_matrix{len(matrix)}_{'nan' if matrix[0] != matrix[0] else matrix[0]}.gltf", m,
                "either" if matrix in ([0] * 16, [1, 0, 0]) else "error")
    for key, value in (("asset", None), ("scenes", 5), ("meshes", {}), ("accessors", "x")):
        def m(d, key=key, value=value):
            if value is None:
                del d[key]
            else:
                d[key] = value
        variant(f"gltf_top_{key}.gltf", m, "either" if key == "scenes" else "error")
    # Broken JSON.
    for k, broken in enumerate(["", "{", "[]", "null", text.replace("}", "", 1), text + "}", text.replace('"', "'"),
                                "\ufeff" + text[:-3]]):
        corpus.add(f"gltf_broken{k}.gltf", broken, "error")
    # Valid glTF with nothing to draw: the background, with a warning (a shot
    # can have empty frames).
    corpus.add("gltf_empty.gltf", "{\"asset\": {\"version\": \"2.0\"}}", "warning")


def ply_cases(corpus, rng):
    for seed in ("tetra_le.ply", "tetra_be.ply", "quad_ascii.ply"):
        data = read(seed)
        stem = seed.replace(".ply", "")
        truncations(corpus, stem, "ply", data, 25)
        header_end = data.index(b"end_header") + len(b"end_header\n")
        bit_flips(corpus, stem, "ply", data, 20, rng, "either", header_only=header_end)
        bit_flips(corpus, stem + "_body", "ply", data[header_end:] and data, 10, rng, "either")
        text = data[:header_end].decode("latin-1")
        body = data[header_end:]
        for element in ("vertex", "face"):
            for count in ("-1", "0", "2147483648", "99999999999", "1e3", "x", "5"):
                new = re.sub(rf"element {element} \d+", f"element {element} {count}", text)
                # The same count as the seed's is the seed itself: valid.
                unchanged = new == text
                corpus.add(f"{stem}_{element}count_{count}.ply", new.encode("latin-1") + body,
                           "either" if (count == "0" and element == "face") or unchanged else "error")
        for old, new in (("property float x", "property int128 x"), ("format", "fromat"),
                         ("property list uchar uint", "property list float uint"),
                         ("property list uchar uint", "property list uchar"), ("ply\n", "plx\n")):
            if old in text:
                corpus.add(f"{stem}_hdr_{re.sub('[^a-z0-9]', '', new)[:20]}.ply",
                           text.replace(old, new, 1).encode("latin-1") + body, "error")
    # Indices out of range and negative list counts, in the ASCII one.
    text = read("quad_ascii.ply").decode()
    lines = text.split("\n")
    face_lines = [i for i, l in enumerate(lines) if re.match(r"^\d+( -?\d+)+\s*$", l) and l.startswith(("3 ", "4 "))]
    for k, (i, replacement) in enumerate([(j, r) for j in face_lines[:1] for r in
                                          ("3 0 1 99", "3 0 1 -1", "3 0 1 4294967295", "255 0 1 2", "-3 0 1 2",
                                           "3 0 1", "3 0 1 2 7 7 7", "3 a b c")]):
        new = list(lines)
        new[i] = replacement
        corpus.add(f"quad_ascii_face{k}.ply", "\n".join(new), "error")


def obj_cases(corpus, rng):
    data = read("cube.obj")
    truncations(corpus, "cube", "obj", data, 20, expect="either")  # a cut between lines is a smaller valid OBJ
    bit_flips(corpus, "cube", "obj", data, 20, rng)
    text = data.decode()
    for k, face in enumerate(["f 1 2 99", "f 1 2 -99", "f 0 1 2", "f 1 2", "f 1/1/1 2/99/2 3/3/3", "f a b c",
                              "f 1 2 3 4 5 6 7 8 9 10 11 12 13 99", "f 1//99 2//1 3//1", "f 2147483648 1 2",
                              "f -2147483649 1 2", "f 1e5 2 3"]):
        corpus.add(f"cube_face{k}.obj", text + face + "\n", "error")
    for k, vertex in enumerate(["v 1 2", "v x y z", "v 1e999 0 0", "v nan 0 0", "vn 0 0", "vt", "v 1 2 3 4 5 6 7 8"]):
        # A NaN position is a hard value, not a malformed file: finalize_mesh
        # drops the triangles that use it (issue 9's hard values), and the rest renders.
        expect = "either" if vertex in ("v 1 2 3 4 5 6 7 8", "v nan 0 0") else "error"
        corpus.add(f"cube_vertex{k}.obj", text.replace("v 1 -1 -1", vertex, 1), expect)
    corpus.add("empty.obj", "", "error")
    corpus.add("only_vertices.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "error")


def stl_cases(corpus, rng):
    binary = read("tetra_binary.stl")
    truncations(corpus, "tetra_binary", "stl", binary, 20)
    bit_flips(corpus, "tetra_binary", "stl", binary, 15, rng)
    for count in (0, 5, 2**31, 2**32 - 1, 1000000):
        bad = bytearray(binary)
        struct.pack_into("<I", bad, 80, count)
        corpus.add(f"tetra_binary_count{count}.stl", bytes(bad), "error")
    ascii_ = read("tetra_ascii.stl")
    truncations(corpus, "tetra_ascii", "stl", ascii_, 15)
    text = ascii_.decode()
    for k, (old, new) in enumerate([("vertex", "vertx"), ("endloop", ""), ("facet normal", "facet"),
                                    ("solid", "sold"), ("outer loop", "inner loop")]):
        corpus.add(f"tetra_ascii_edit{k}.stl", text.replace(old, new, 1), "either" if old == "facet normal" else "error")
    corpus.add("empty.stl", b"", "error")


def style_cases(corpus, rng):
    good = {"shader": {"plugin": "toon", "ramp": [[0.0, 0.3], [0.35, 0.6], [0.75, 1.0]],
                       "specular": {"power": 40, "threshold": 0.9}},
            "edges": [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
                      {"plugin": "contour", "source": "Z", "kp": 0.2}],
            "lines": {"color": [0, 0, 0], "width": 1.0}, "background": [1, 1, 1, 1]}
    text = json.dumps(good, indent=1)
    truncations(corpus, "style", "json", text.encode(), 40)
    bit_flips(corpus, "style", "json", text.encode(), 30, rng)

    def variant(name, mutate, expect="error", extra=None):
        d = json.loads(text)
        mutate(d)
        corpus.add(name, json.dumps(d), expect, style=True, extra=extra)

    bad_values = [("shader.ramp", "x"), ("shader.ramp", []), ("shader.ramp", [[0.5, 0.3], [0.2, 0.6]]),
                  ("shader.ramp", [[0.0]]), ("shader.ramp", [[0.0, 2.0]]), ("shader.ramp", [[-1, 0.3]]),
                  ("shader.specular.power", -1), ("shader.specular.power", "40"), ("shader.specular.power", 1e300),
                  ("shader.specular.threshold", 2), ("shader.plugin", "nope"), ("shader.plugin", 5),
                  ("shader.colour", 1), ("edges.0.size", 4), ("edges.0.size", 3.5), ("edges.0.source", "Q"),
                  ("edges.1.kp", 0), ("edges.1.kp", -1e-9), ("edges.1.kp", 1.5), ("edges.1.kp", None),
                  ("edges.0.plugin", None), ("lines.color", [0, 0]), ("lines.color", "black"),
                  ("lines.width", -1), ("lines.width", "1"), ("lines.width_unit", "inch"),
                  ("background", [1, 1]), ("background", [2, 1, 1, 1]), ("edges", {}), ("edges", [5]),
                  ("shader", []), ("typo_key", 1), ("shader.ramp_texture", "missing.png")]
    for k, (path, value) in enumerate(bad_values):
        def m(d, path=path, value=value):
            keys = path.split(".")
            node = d
            for key in keys[:-1]:
                node = node[int(key)] if key.isdigit() else node[key]
            last = keys[-1]
            node[int(last) if last.isdigit() else last] = value
        variant(f"style_bad{k:02d}.json", m)
    # A ramp texture that is not an image.
    for k, blob in enumerate([b"GIF89a not really", b"", b"\x89PNG\r\n\x1a\n\x00\x00"]):
        def m(d, k=k):
            d["shader"]["ramp_texture"] = f"ramp_not_image{k}.png"
        variant(f"style_ramp_notimage{k}.json", m, extra={f"ramp_not_image{k}.png": blob})
    for k, broken in enumerate(["", "{", "[]", "null", "1", text[:-1], text + ",", text.replace(":", "=", 1),
                                "{\"shader\": {\"plugin\": \"toon\"}, \"shader\": 1}"]):
        corpus.add(f"style_broken{k}.json", broken, "error", style=True)


def generate(out):
    if os.path.isdir(out):
        shutil.rmtree(out)
    corpus = Corpus(out)
    rng = random.Random(9)
    gltf_cases(corpus, rng)
    ply_cases(corpus, rng)
    obj_cases(corpus, rng)
    stl_cases(corpus, rng)
    style_cases(corpus, rng)
    with open(os.path.join(out, "manifest.json"), "w") as f:
        json.dump(corpus.cases, f, indent=1)
    return corpus.cases


def check(out, toonkit):
    with open(os.path.join(out, "manifest.json")) as f:
        cases = json.load(f)
    failures, counts = [], {"error": 0, "rendered": 0}
    env = dict(os.environ)
    for case in cases:
        work = tempfile.mkdtemp(prefix="malformed_")
        image = os.path.join(work, "out.png")
        cmd = [toonkit, "render"]
        if "scene" in case:
            cmd.append(os.path.join(out, case["scene"]))
        if "style" in case:
            cmd += ["--style", os.path.join(out, case["style"])]
        cmd += ["-o", image, "--width", "48", "--height", "36"]
        problem = None
        try:
            r = subprocess.run(cmd, capture_output=True, timeout=TIMEOUT_S, env=env)
            stderr = r.stderr.decode(errors="replace")
            left = sorted(os.listdir(work))
            if r.returncode < 0:
                problem = f"killed by signal {-r.returncode}"
            elif "Sanitizer" in stderr or "runtime error:" in stderr:
                problem = "sanitizer report: " + stderr.strip().splitlines()[0]
            elif r.returncode == 1:
                counts["error"] += 1
                if case["expect"] == "warning":
                    problem = f"refused instead of rendering with a warning: {stderr.strip()[:300]!r}"
                lines = stderr.strip().splitlines()
                named = case.get("style") or case["scene"]
                if len(lines) != 1:
                    problem = f"{len(lines)} lines on stderr: {stderr.strip()[:300]!r}"
                elif named not in lines[0]:
                    problem = f"error does not name the file: {lines[0]!r}"
                elif left:
                    problem = f"left behind after the error: {left}"
            elif r.returncode == 0:
                counts["rendered"] += 1
                warnings = [l for l in stderr.strip().splitlines() if l.startswith("toonkit: warning: ")]
                if case["expect"] == "error":
                    problem = "rendered a broken input without an error"
                elif case["expect"] == "warning" and not any(case["scene"] in w for w in warnings):
                    problem = f"rendered without a warning naming the file: {stderr.strip()[:300]!r}"
                elif left != ["out.png"]:
                    problem = f"output folder holds {left}"
            else:
                problem = f"exit code {r.returncode}: {stderr.strip()[:300]!r}"
        except subprocess.TimeoutExpired:
            problem = f"no answer within {TIMEOUT_S} s"
        shutil.rmtree(work, ignore_errors=True)
        if problem:
            failures.append(f"{case['name']}: {problem}")
            print("  FAIL " + failures[-1], flush=True)
    print(f"make_malformed: {len(cases)} inputs, {counts['error']} refused with a clean error, "
          f"{counts['rendered']} still valid and rendered, {len(failures)} failures")
    return 1 if failures else 0


def main(argv):
    if len(argv) >= 3 and argv[1] == "generate":
        cases = generate(argv[2])
        print(f"make_malformed: wrote {len(cases)} inputs to {argv[2]}")
        return 0
    if len(argv) >= 4 and argv[1] == "check":
        generate(argv[2])
        return check(argv[2], argv[3])
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))

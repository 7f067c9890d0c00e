#!/usr/bin/python3
"""Writes OUT/manifest.json from the records regenerate.sh kept while rendering.

  write_manifest.py OUT_DIR RECORDS_FILE

RECORDS_FILE has one tab-separated line per image: scene, image file, program (blender or
povray), ISO date, command. The manifest gives, per scene, the settings and style used (their
content, so the numbers are in the manifest itself), the glTF's SHA-256, and per image the
program and its exact version, the command, the date and the image's SHA-256. Scenes already
in an existing manifest and not regenerated now are kept as they were; so are the records of a
regenerated scene's images that were not made again (regenerate.sh --passes), provided its
scene.gltf and scene.bin are the ones they were made from.
"""
import hashlib
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def sha256(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def version(program):
    cmd = {"blender": ["blender", "--version"], "povray": ["povray", "--version"]}[program]
    text = subprocess.run(cmd, capture_output=True, text=True)
    # povray prints a warning about its user configuration file before the version line
    lines = [l for l in (text.stdout + text.stderr).splitlines() if l.startswith(("Blender", "POV-Ray"))]
    return lines[0].strip() if lines else "unknown"


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    out, records = sys.argv[1:]
    path = os.path.join(out, "manifest.json")
    manifest = {"scenes": {}}
    if os.path.isfile(path):
        with open(path) as f:
            manifest = json.load(f)
    versions = {p: version(p) for p in ("blender", "povray")}
    manifest["programs"] = versions
    manifest["note"] = ("Regenerate with reference/regenerate.sh; check with reference/check_reproducible.sh. "
                        "Scene inputs: reference/scenes/<scene>/ (scene.gltf, style.json, settings.json).")
    fresh = {}
    with open(records) as f:
        for line in f:
            scene, image, program, date, command = line.rstrip("\n").split("\t")
            fresh.setdefault(scene, []).append((image, program, date, command))
    for scene, images in fresh.items():
        sdir = os.path.join(HERE, "scenes", scene)
        with open(os.path.join(sdir, "settings.json")) as f:
            settings = json.load(f)
        with open(os.path.join(sdir, "style.json")) as f:
            style = json.load(f)
        entry = {"scene_gltf_sha256": sha256(os.path.join(sdir, "scene.gltf")),
                 "scene_bin_sha256": sha256(os.path.join(sdir, "scene.bin")),
                 "style": style, "settings": settings, "images": {}}
        old = manifest["scenes"].get(scene, {})
        kept = {k: v for k, v in old.get("images", {}).items() if k not in {i[0] for i in images}}
        if kept:
            if any(old.get(k) != entry[k] for k in ("scene_gltf_sha256", "scene_bin_sha256")):
                sys.exit(f"write_manifest.py: {scene}: the scene changed since {', '.join(sorted(kept))} "
                         "were made: regenerate every pass of it")
            entry["images"].update(kept)
        for image, program, date, command in images:
            entry["images"][image] = {"program": program, "version": versions[program], "command": command,
                                      "date": date, "sha256": sha256(os.path.join(out, scene, image))}
        manifest["scenes"][scene] = entry
    with open(path, "w") as f:
        json.dump(manifest, f, indent=1, sort_keys=True)
        f.write("\n")
    print(f"write_manifest.py: wrote {path}")


if __name__ == "__main__":
    main()

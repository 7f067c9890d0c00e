#!/usr/bin/python3
"""The Freestyle images a scene's line_styles.json makes: lines_<style>.png for each style.

  line_style_images.py SCENE_DIR/line_styles.json     prints them, space-separated

regenerate.sh records them (one Blender run renders them all), compare_images.py checks them;
a scene without line_styles.json has none.
"""
import json
import os
import sys


def line_style_images(path):
    if not os.path.isfile(path):
        return []
    with open(path) as f:
        return [f"lines_{name}.png" for name in json.load(f)["styles"]]


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    print(" ".join(line_style_images(sys.argv[1])))

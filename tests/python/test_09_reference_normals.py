"""reference/compare_normals.py measures the references with toonkit's normals metric: its
normals_metrics() gives toonkit.compare(..., mode="normals")'s numbers on the same images."""
import os
import sys

import numpy as np
import pytest

import toonkit

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "reference"))
import compare_normals  # noqa: E402


def planes(normals, covered):
    out = {name: np.ascontiguousarray(normals[..., k], dtype=np.float32)
           for k, name in enumerate(("N.X", "N.Y", "N.Z"))}
    out["A"] = covered.astype(np.float32)
    return out


def expect_same(ours, theirs):
    assert ours.keys() == theirs.keys()
    assert ours["pixels"] == theirs["pixels"]
    for name in ours:
        assert ours[name] == pytest.approx(theirs[name], rel=1e-9, abs=1e-15), name


@pytest.mark.parametrize("scene", ["teapot", "dragon_48k"])
def test01_the_reference_metric_is_toonkits(scene):
    images = os.path.join(ROOT, "reference", "images", scene)
    ch = compare_normals.read(os.path.join(images, "channels.exr"), ["Normal.X", "Normal.Y", "Normal.Z", "Alpha.V"])
    blender_n = np.stack([ch[..., 0], ch[..., 2], -ch[..., 1]], axis=-1)
    i1 = compare_normals.read(os.path.join(images, "pov_I1.png"))
    i2 = compare_normals.read(os.path.join(images, "pov_I2.png"))
    pov_n = i1[..., :3] - i2[..., :3]
    pov_covered = (i1[..., 3] > 0.5) & (i2[..., 3] > 0.5)
    blender_covered = ch[..., 3] > 0.5
    ours, interior = compare_normals.normals_metrics(pov_n, blender_n, pov_covered, blender_covered)
    theirs = toonkit.compare(planes(pov_n, pov_covered), planes(blender_n, blender_covered), mode="normals")
    expect_same(ours, theirs)
    assert interior.sum() == theirs["pixels"]


def test02_interior_keeps_one_pixel_from_every_invalid_one_but_not_diagonally():
    h, w = 9, 11
    n = np.zeros((h, w, 3), dtype=np.float32)
    n[..., 2] = 1.0
    covered = np.ones((h, w), dtype=bool)
    covered[4, 5] = False       # an uncovered pixel
    n[1, 2] = (0.0, 0.0, 2.0)   # a normal too long to count
    rng = np.random.default_rng(7)
    m = n + rng.normal(0.0, 0.05, n.shape).astype(np.float32)
    ours, interior = compare_normals.normals_metrics(n, m, covered, np.ones((h, w), dtype=bool))
    theirs = toonkit.compare(planes(n, covered), planes(m, np.ones((h, w), dtype=bool)), mode="normals")
    expect_same(ours, theirs)
    assert not interior[3, 5] and not interior[4, 4] and not interior[4, 5]
    assert interior[3, 4] and interior[5, 6]   # diagonal neighbours, sqrt(2) px away
    assert not interior[0, 2] and interior[0, 0]  # the image's edge is not an invalid pixel
    assert interior.sum() == h * w - 2 - 8

"""Image-space centre lines (issue 23): the asked width from every detector, the SVG drawn from
the same polylines as the image, the polylines in Python, thresholds set from the frame."""

import json
import shutil
import subprocess

import numpy as np
import pytest

import toonkit
from conftest import DATA_DIR, SOURCE_DIR

SIZES = [(320, 240), (640, 480), (960, 720), (1280, 960)]


def style(edges, width=1.0, **extra):
    return {"shader": {"plugin": "flat"}, "edges": edges, "lines": {"width": width}, **extra}


def length_of(lines):
    return float(sum(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in lines))


@pytest.mark.parametrize("detector", [
    {"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
    {"plugin": "sobel", "source": "Z", "size": 3, "threshold": 0.1},
    {"plugin": "contour", "source": "Z", "kp": 0.2},
    {"plugin": "id_boundary"},
])
def test01_a_1px_style_gives_1px_lines_at_four_resolutions(detector):
    # Width measured as line coverage over line length: a capsule of width w integrates to w
    # across at any angle and offset, so an isolated line measures exactly w; where lines meet
    # or run within a pixel of each other coverages combine by max (less), and each end adds
    # half a round cap (more): both stay within a tenth of a pixel on the teapot's lines.
    scene = toonkit.Scene.teapot()
    for w, h in SIZES:
        frame = toonkit.render(scene, style([detector]), width=w, height=h, aovs=True)
        lines = frame.lines_by_detector[0]
        assert len(lines) > 0
        width = float(frame.aov(f"edges.0_{detector['plugin']}").sum()) / length_of(lines)
        assert abs(width - 1.0) <= 0.1, f"{detector['plugin']} at {w}x{h}: {width:.3f} px"


def test02_the_papers_mask_is_wider_than_the_line_it_holds():
    # The same Sobel, thin and as the paper draws it: the mask holds about two pixels across
    # the centre line at ssaa 1 (a step's two sides), which is what the centre lines remove.
    scene = toonkit.Scene.teapot()
    sobel = {"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4}
    frame = toonkit.render(scene, style([dict(sobel, thin=False), sobel]), width=640, height=480, aovs=True)
    assert 0 not in frame.lines_by_detector  # the mask draws no polyline
    mask = frame.aov("edges.0_sobel")
    assert set(np.unique(mask)) <= {0.0, 1.0}
    assert float(mask.sum()) / length_of(frame.lines_by_detector[1]) > 1.5


@pytest.mark.skipif(shutil.which("rsvg-convert") is None, reason="rsvg-convert (librsvg2-bin) is not installed")
@pytest.mark.parametrize("ssaa", [1, 2])
def test03_the_svg_rasterized_matches_the_images_lines_within_a_pixel(tmp_path, cli, ssaa):
    st = style([{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
                {"plugin": "contour", "source": "Z", "kp": 0.2},
                {"plugin": "silhouette"}], width=1.5, background=[1, 1, 1, 0])
    (tmp_path / "style.json").write_text(json.dumps(st))
    svg, exr, png = tmp_path / "lines.svg", tmp_path / "aovs.exr", tmp_path / "svg.png"
    cli("render", "--style", tmp_path / "style.json", "--width", 400, "--height", 300, "--ssaa", ssaa,
        "--svg", svg, "--aovs", exr, check=True)
    subprocess.run(["rsvg-convert", "-w", "400", "-h", "300", "-o", str(png), str(svg)], check=True)
    text = svg.read_text()
    for source, index in [("sobel:Nv", 0), ("contour:Z", 1), ("silhouette", 2)]:
        assert f'data-source="{source}" data-detector="{index}"' in text
    # The SVG's alpha is its line coverage; the AOVs' edges.* masks are the image's.
    from PIL import Image
    alpha = np.asarray(Image.open(png))[..., 3].astype(np.float32) / 255.0
    m = toonkit.compare({"A": alpha}, str(exr), mode="lines", tolerance=1.0)
    assert m["our_line_pixels"] > 1000
    assert m["precision"] == 1.0 and m["recall"] == 1.0, m


def test04_polylines_per_detector_are_numpy_arrays_tagged_with_their_source():
    frame = toonkit.render(toonkit.Scene.teapot(),
                           style([{"plugin": "sobel", "source": "Nv"}, {"plugin": "silhouette"},
                                  {"plugin": "contour", "source": "Z", "thin": False}]), width=320, height=240)
    by = frame.lines_by_detector
    assert set(by) == {0, 1}
    for arrays in by.values():
        for a in arrays:
            assert a.dtype == np.float32 and a.ndim == 2 and a.shape[1] == 2
            assert (a >= 0).all() and (a[:, 0] <= 320).all() and (a[:, 1] <= 240).all()
    kinds = {(line["detector"], line["kind"]) for line in frame.lines}
    assert (0, "sobel:Nv") in kinds and (1, "silhouette") in kinds
    assert all(line["detector"] != 2 for line in frame.lines)
    assert frame.stats["counters"]["edge[0]:sobel.polylines"] == len(by[0])


def test05_an_automatic_threshold_is_reported_and_is_the_threshold_used():
    scene = toonkit.Scene.teapot()
    auto = toonkit.render(scene, style([{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": "auto"}]),
                          width=320, height=240, aovs=True)
    t = auto.stats["values"]["edge[0]:sobel.threshold"]
    assert 0.0 < t < 100.0
    fixed = toonkit.render(scene, style([{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": t}]),
                           width=320, height=240, aovs=True)
    assert "values" in fixed.stats and not fixed.stats["values"]
    np.testing.assert_array_equal(auto.aov("edges.0_sobel"), fixed.aov("edges.0_sobel"))
    # And for the paper's look: the host makes the mask at the threshold it found.
    auto_mask = toonkit.render(scene, style([{"plugin": "contour", "source": "Nv", "kp": "auto", "thin": False}]),
                               width=320, height=240, aovs=True)
    kp = auto_mask.stats["values"]["edge[0]:contour.threshold"]
    if kp <= 1.0:
        fixed_mask = toonkit.render(scene, style([{"plugin": "contour", "source": "Nv", "kp": kp, "thin": False}]),
                                    width=320, height=240, aovs=True)
        np.testing.assert_allclose(auto_mask.aov("edges.0_contour"), fixed_mask.aov("edges.0_contour"), atol=1e-6)
    # The tables say which parameters take "auto".
    assert toonkit.plugin("sobel").parameter("threshold").allows_auto
    assert toonkit.plugin("contour").parameter("kp").allows_auto
    assert not toonkit.plugin("sobel").parameter("low").allows_auto
    with pytest.raises(toonkit.Error, match=r'edges\[0\]\.threshold: expected a number or "auto"'):
        toonkit.Style(style([{"plugin": "sobel", "threshold": "Auto"}]))


@pytest.mark.parametrize("size", [(320, 240), (640, 480), (1920, 1080)])
def test06_contour_on_the_normal_map_draws_a_cubes_edges_whole_not_dotted(size):
    # Issue 28: the paper's p on the light normal map dotted a cube's edges (the strength
    # 0.74 along an edge, 1.0 at its staircase steps). Along each of the cube's visible edges
    # (the object-space silhouette and crease lines of the same frame, 6 px at each end left
    # out: three lines meet at a corner, and thinning rounds their last pixels into a knot)
    # the points with contour's line within 1.5 px form at most two runs: a whole edge, or
    # pieces grown from its two ends (hysteresis from a corner along an edge whose faces
    # differ little in the normal map's grey), never the many runs of a dotted line.
    scene = toonkit.Scene.load(DATA_DIR / "cube.obj")
    w, h = size
    frame = toonkit.render(scene, style([{"plugin": "contour", "source": "normal_map"}, {"plugin": "silhouette"},
                                         {"plugin": "crease"}]), width=w, height=h, aovs=True)
    # A 1-px line along a pixel boundary (a flat face's edge on a row's border) covers the
    # pixels on either side by one half each: at least one half is a line pixel here.
    line = np.pad(frame.aov("edges.0_contour") >= 0.5 - 1e-6, 1)
    near = np.zeros((h, w), bool)  # a line pixel within one pixel (the 3x3 around)
    for dy in range(3):
        for dx in range(3):
            near |= line[dy:dy + h, dx:dx + w]
    runs_per_edge, whole = [], 0
    for edge in frame.lines_by_detector[1] + frame.lines_by_detector[2]:
        for a, b in zip(edge[:-1], edge[1:]):
            n = int(np.linalg.norm(b - a))
            if n < 20:
                continue
            t = np.linspace(0, 1, n)[6:-6, None]
            pts = np.floor(a + t * (b - a)).astype(int)
            pts = pts[(pts[:, 0] >= 0) & (pts[:, 0] < w) & (pts[:, 1] >= 0) & (pts[:, 1] < h)]
            found = near[pts[:, 1], pts[:, 0]]
            runs_per_edge.append(int(found[0]) + int(np.count_nonzero(found[1:] & ~found[:-1])))
            whole += bool(found.all())
    assert whole >= 1, runs_per_edge
    assert max(runs_per_edge) <= 2, runs_per_edge


@pytest.mark.parametrize("scene_name", ["teapot", "bunny", "dragon_48k", "sphere_plane", "occluders"])
def test07_the_default_style_draws_no_ink_blobs_at_any_size(scene_name):
    # Issue 28: the default style drew black blobs (thresholded bands widened, double rings
    # merged) and at 320x240 filled a torus with black. Its lines are 1.5 px wide: where two
    # cross or run side by side the ink is at most a few pixels across, so no 5x5 square of
    # line pixels (coverage over one half) is left; the paper's masks at the same thresholds
    # leave hundreds on these scenes.
    scene = toonkit.Scene.load(SOURCE_DIR / "reference" / "scenes" / scene_name / "scene.gltf")
    for w, h in [(320, 240), (640, 480), (1920, 1080)]:
        frame = toonkit.render(scene, toonkit.Style(), width=w, height=h, aovs=True)
        ink = np.maximum.reduce([a for n, a in frame.aovs.items() if n.startswith("edges.")]) > 0.5
        assert ink.sum() > 500
        padded = np.pad(ink, 2)
        square = np.ones_like(ink)
        for dy in range(5):
            for dx in range(5):
                square &= padded[dy:dy + h, dx:dx + w]
        assert not square.any(), f"{scene_name} at {w}x{h}: {int(square.sum())} pixels in 5x5 squares of ink"


def test08_two_detectors_of_one_source_get_their_own_svg_groups(tmp_path, cli):
    st = style([{"plugin": "sobel", "source": "Nv", "size": 3}, {"plugin": "sobel", "source": "Nv", "size": 5},
                {"plugin": "contour", "source": "Z", "thin": False}])
    (tmp_path / "style.json").write_text(json.dumps(st))
    cli("render", "--style", tmp_path / "style.json", "--width", 160, "--height", 120, "--svg", tmp_path / "l.svg",
        check=True)
    text = (tmp_path / "l.svg").read_text()
    assert '<g id="sobel_Nv-0" data-source="sobel:Nv" data-detector="0"' in text
    assert '<g id="sobel_Nv-1" data-source="sobel:Nv" data-detector="1"' in text
    assert 'data-detector="2"' not in text  # a mask is no vector

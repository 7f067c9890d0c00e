"""toonkit.sweep: a parameter sweep of one edge detector measured against a
reference lines image (Freestyle's line pass of the reference scenes). Each
point is the render and the lines metric of that value; what must hold as a
threshold rises holds; bad detectors, parameters, values and references are
refused before anything renders; the caller's style is left as it was."""

import copy
import itertools
import json

import numpy as np
import pytest

import toonkit
from conftest import SOURCE_DIR

REFERENCE = SOURCE_DIR / "reference"
IMAGE_SPACE = [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
               {"plugin": "contour", "source": "Z", "kp": 0.2}]
_names = itertools.count()


def reference_scene(name):
    """The scene, its style with the image-space detectors of its _lines_image
    reference case, and the path of Freestyle's lines."""
    scene = toonkit.Scene.load(REFERENCE / "scenes" / name / "scene.gltf")
    style = toonkit.Style.load(REFERENCE / "scenes" / name / "style.json").to_dict()
    style["edges"] = copy.deepcopy(IMAGE_SPACE)
    return scene, style, REFERENCE / "images" / name / "lines.png"


@pytest.fixture(scope="module")
def teapot_case():
    return reference_scene("teapot")


def with_edge(style, index, **params):
    out = copy.deepcopy(style)
    out["edges"][index].update(params)
    return out


def line_metrics(point):
    return {"precision": point.precision, "recall": point.recall, "f1": point.f1, "chamfer_px": point.chamfer_px,
            "our_line_pixels": point.line_pixels}


def counting_edge(params):
    """A Python edge detector of the given parameter table that records the parameters
    of every call (a line where Z jumps, so it draws something)."""
    name = f"sweep_probe_{next(_names)}"
    calls = []

    def fn(channels, p):
        calls.append(dict(p))
        z = np.where(np.isfinite(channels["Z"]), channels["Z"], 1e3)
        return (np.abs(np.diff(np.log(z), axis=1, append=np.log(z[:, -1:]))) > 0.05).astype(np.float32)

    toonkit.register_edge(name, reads=["Z"], fn=fn, params=params)
    return name, calls


# -- a point is a render and a compare ---------------------------------------

@pytest.mark.parametrize("ssaa", [1, 2])
def test01_a_point_is_the_render_and_the_lines_metric_of_its_value(teapot_case, ssaa):
    scene, style, lines = teapot_case
    points = toonkit.sweep(scene, style, "sobel", [0.3, 0.7], lines, ssaa=ssaa)
    assert [p.value for p in points] == [0.3, 0.7]
    for point in points:
        # The same value set by hand, rendered at the reference's size, measured from the
        # Frame (its edges.* masks) against the file.
        frame = toonkit.render(scene, with_edge(style, 0, threshold=point.value), width=640, height=480, ssaa=ssaa)
        m = toonkit.compare(frame, lines, mode="lines")
        assert line_metrics(point) == {k: m[k] for k in line_metrics(point)}
        masks = [frame.aov(c) for c in frame.channels if c.startswith("edges.")]
        assert len(masks) == 2
        assert point.line_pixels == np.count_nonzero(np.maximum(*masks) > 0.5)
    assert points[0].line_pixels != points[1].line_pixels  # the value reached the detector


def test02_a_point_is_what_the_command_line_measures(teapot_case, cli, tmp_path):
    scene, style, lines = teapot_case
    (point,) = toonkit.sweep(scene, style, "contour", [0.1], lines)
    style_file = tmp_path / "style.json"
    style_file.write_text(json.dumps(with_edge(style, 1, kp=0.1)))
    cli("render", REFERENCE / "scenes" / "teapot" / "scene.gltf", "--style", style_file, "--width", 640,
        "--height", 480, "--aovs", tmp_path / "aovs.exr", check=True)
    done = cli("compare", tmp_path / "aovs.exr", lines, "--mode", "lines", "--json", check=True)
    m = json.loads(done.stdout)["metrics"]
    assert line_metrics(point) == pytest.approx({k: m[k] for k in line_metrics(point)}, rel=1e-12)


def test03_an_array_reference_is_line_strength(teapot_case):
    scene, style, lines = teapot_case
    plt_image = pytest.importorskip("matplotlib.image")
    alpha = plt_image.imread(str(lines))[..., 3]  # Freestyle's lines are its pass's alpha
    from_file = toonkit.sweep(scene, style, "sobel", [0.2, 0.8], lines)
    assert toonkit.sweep(scene, style, "sobel", [0.2, 0.8], alpha) == from_file
    # Against toonkit's own lines at one value: that value matches them exactly, another not.
    frame = toonkit.render(scene, with_edge(style, 0, threshold=0.5), width=320, height=240)
    ours = np.maximum(frame.aov("edges.0_sobel"), frame.aov("edges.1_contour"))
    same, other = toonkit.sweep(scene, style, "sobel", [0.5, 0.1], ours)
    assert (same.precision, same.recall, same.f1, same.chamfer_px) == (1.0, 1.0, 1.0, 0.0)
    assert same.line_pixels == np.count_nonzero(ours > 0.5)
    assert other.precision < 1.0 and other.line_pixels > same.line_pixels


# -- what must hold along a threshold ----------------------------------------

@pytest.mark.parametrize("scene_name", ["teapot", "dragon_48k"])
@pytest.mark.parametrize("detector, values", [("sobel", np.geomspace(0.02, 4.0, 9)),
                                              ("contour", np.geomspace(0.01, 1.0, 7))])
@pytest.mark.parametrize("ssaa", [1, 2])
def test04_a_higher_threshold_never_adds_line_pixels(scene_name, detector, values, ssaa):
    # A Sobel mask is strength >= threshold, a contour's strength ((gmax - gmin) / kp)^2
    # falls as kp rises: each detector's lines at a higher threshold are a subset of its
    # lines at a lower one, per sample and so after the box filter too, and the style's
    # other detector does not change. So the style's line pixels never grow, nor can any
    # reference pixel gain a line near it (recall). That is the paper's masks ("thin":
    # false); centre lines keep a subset of the ridge pixels too, but thinning that subset
    # can draw a branch a pixel longer, so their pixel count is not monotonic.
    scene, style, lines = reference_scene(scene_name)
    for e in style["edges"]:
        e["thin"] = False
    points = toonkit.sweep(scene, style, detector, values, lines, ssaa=ssaa)
    assert [p.value for p in points] == list(values)
    pixels = [p.line_pixels for p in points]
    recall = [p.recall for p in points]
    assert all(a >= b for a, b in zip(pixels, pixels[1:])), pixels
    assert all(a >= b for a, b in zip(recall, recall[1:])), recall
    assert pixels[0] > pixels[-1]  # the range does change the lines


# -- values, parameters, the default parameter --------------------------------

def test05_values_go_to_the_style_as_they_are_in_their_order(teapot_case):
    scene, style, lines = teapot_case
    value = np.float32(0.4)
    points = toonkit.sweep(scene, style, 0, ["l2", "l1", "l2"], lines, param="magnitude")
    assert [p.value for p in points] == ["l2", "l1", "l2"]
    assert points[0] == points[2] and points[0] != points[1]
    (default,) = toonkit.sweep(scene, style, 0, [value], lines)
    assert default.value is value
    assert line_metrics(default) == line_metrics(points[1])  # l1 at 0.4: the style as it is


def test06_the_default_parameter_is_the_plugins_threshold_else_kp():
    scene = toonkit.Scene.teapot(4)
    reference = np.zeros((48, 64), np.float32)
    with_threshold, calls = counting_edge({"kp": 0.5, "threshold": {"default": 0.5, "min": 0.0, "max": 1.0}})
    style = {"shader": {"plugin": "flat"}, "edges": [{"plugin": with_threshold}]}
    toonkit.sweep(scene, style, with_threshold, [0.25, 0.75], reference)
    assert [(c["threshold"], c["kp"]) for c in calls] == [(0.25, 0.5), (0.75, 0.5)]

    with_kp, calls = counting_edge({"kp": 0.5, "level": 0.5})
    toonkit.sweep(scene, {"edges": [{"plugin": with_kp}]}, 0, [0.125], reference)
    assert [(c["kp"], c["level"]) for c in calls] == [(0.125, 0.5)]

    with_neither, calls = counting_edge({"level": 0.5, "gap": 2})
    style = {"edges": [{"plugin": "sobel"}, {"plugin": with_neither}]}
    with pytest.raises(toonkit.Error, match=rf"edges\[1\] \('{with_neither}'\) has no 'threshold' or 'kp' "
                                            r"parameter to sweep by default; give param=, one of: level, gap"):
        toonkit.sweep(scene, style, with_neither, [0.1], reference)
    toonkit.sweep(scene, style, 1, [1, 3], reference, param="gap")
    toonkit.sweep(scene, style, 1, [0.9], reference, param="level")
    assert [(c["level"], c["gap"]) for c in calls] == [(0.5, 1), (0.5, 3), (0.9, 2)]


# -- errors ---------------------------------------------------------------------

def test07_a_detector_the_style_does_not_have_is_named_with_the_choices(teapot_case):
    scene, style, lines = teapot_case
    listed = "its edges: 0 'sobel', 1 'contour'"
    for detector in (2, -1):
        with pytest.raises(toonkit.Error, match=rf"sweep: detector {detector}: no such index in the style's edges "
                                                r"\(2 detectors: 0 'sobel', 1 'contour'\)"):
            toonkit.sweep(scene, style, detector, [0.4], lines)
    with pytest.raises(toonkit.Error, match=f"detector 'silhouette': the style has no edge detector of that "
                                            f"plugin; {listed}"):
        toonkit.sweep(scene, style, "silhouette", [0.4], lines)
    two = dict(style, edges=style["edges"] + [{"plugin": "sobel", "source": "Z"}])
    with pytest.raises(toonkit.Error, match=r"detector 'sobel': the style has 2 edge detectors of that plugin "
                                            r"\(edges 0, 2\); give the index of one"):
        toonkit.sweep(scene, two, "sobel", [0.4], lines)
    assert toonkit.sweep(scene, two, 2, [0.4], lines)[0].line_pixels > 0
    with pytest.raises(TypeError, match="detector: expected an index into the style's edges or a plugin name"):
        toonkit.sweep(scene, style, 1.0, [0.4], lines)
    with pytest.raises(toonkit.Error, match=r"detector 0: no such index in the style's edges \(0 detectors: none"):
        toonkit.sweep(scene, {"edges": []}, 0, [0.4], lines)


def test08_a_parameter_the_detector_does_not_have_lists_its_parameters(teapot_case):
    scene, style, lines = teapot_case
    with pytest.raises(toonkit.Error, match=r"sweep: edges\[1\] \('contour'\) has no parameter 'threshold'; "
                                            r"its parameters: kp, source, normal_map_mode"):
        toonkit.sweep(scene, style, "contour", [0.4], lines, param="threshold")
    object_space = dict(style, edges=[{"plugin": "silhouette"}])
    with pytest.raises(toonkit.Error, match=r"edges\[0\] \('silhouette'\) has no 'threshold' or 'kp' parameter "
                                            r"to sweep by default; give param=, one of: depth_tolerance"):
        toonkit.sweep(scene, object_space, 0, [0.4], lines)


def test09_a_value_the_parameter_refuses_stops_the_sweep_before_any_render(teapot_case):
    scene, style, lines = teapot_case
    for value, what in ((0, "0 is out of range"), (100.5, "100.5 is out of range (0, 100]"),
                        ("high", 'expected a number or "auto", got "high"')):
        with pytest.raises(toonkit.Error) as refused:
            toonkit.sweep(scene, style, "sobel", [0.4, value], lines)
        message = str(refused.value)
        assert f"swept: edges[0] ('sobel') threshold = {value!r}: edges[0].threshold: " in message, message
        assert what in message, message
    with pytest.raises(toonkit.Error, match=r"edges\[1\]\.kp: 2 is out of range \(0, 1\]"):
        toonkit.sweep(scene, style, "contour", [2], lines)  # contour's default parameter is kp
    with pytest.raises(toonkit.Error, match=r"edges\[0\]\.size: 4 is not one of 3, 5"):
        toonkit.sweep(scene, style, 0, [3, 4], lines, param="size")
    probe, calls = counting_edge({"threshold": {"default": 0.5, "min": 0.0, "max": 1.0}})
    with pytest.raises(toonkit.Error, match=rf"swept: edges\[0\] \('{probe}'\) threshold = 1.5: "):
        toonkit.sweep(scene, {"edges": [{"plugin": probe}]}, 0, [0.2, 0.4, 1.5], lines)
    assert calls == []


def test10_a_reference_of_another_size_or_kind_is_refused(teapot_case, tmp_path):
    scene, style, lines = teapot_case
    with pytest.raises(toonkit.Error, match=rf"sweep: '{lines}' is 640x480 but the render would be 320x480: lines "
                                            r"of different sizes cannot be compared"):
        toonkit.sweep(scene, style, "sobel", [0.4], lines, width=320)
    assert toonkit.sweep(scene, style, "sobel", [0.4], lines, width=640, height=480)[0].line_pixels > 0
    with pytest.raises(toonkit.Error, match=r"the reference array is 64x48 but the render would be 32x48"):
        toonkit.sweep(scene, style, "sobel", [0.4], np.zeros((48, 64)), width=32)
    with pytest.raises(ValueError, match=r"reference: expected a lines image's path or an \(H, W\) array of line "
                                         r"strength, got an array of shape \(48, 64, 4\)"):
        toonkit.sweep(scene, style, "sobel", [0.4], np.zeros((48, 64, 4)))
    with pytest.raises(TypeError, match="reference: expected a lines image's path"):
        toonkit.sweep(scene, style, "sobel", [0.4], {"A": np.zeros((48, 64))})
    with pytest.raises(toonkit.MissingFileError):
        toonkit.sweep(scene, style, "sobel", [0.4], tmp_path / "missing.png")


def test11_bad_values_and_tolerance(teapot_case):
    scene, style, lines = teapot_case
    with pytest.raises(TypeError, match=r"values: expected an iterable of values, got the string 'auto' "
                                        r"\(for one value, give a list: \['auto'\]\)"):
        toonkit.sweep(scene, style, "sobel", "auto", lines)
    with pytest.raises(TypeError):
        toonkit.sweep(scene, style, "sobel", 0.4, lines)
    with pytest.raises(ValueError, match="tolerance: expected a distance > 0 in pixels, got 0"):
        toonkit.sweep(scene, style, "sobel", [0.4], lines, tolerance=0)
    with pytest.raises(TypeError, match="style: expected a toonkit.Style, a dict or None"):
        toonkit.sweep(scene, "style.json", "sobel", [0.4], lines)
    assert toonkit.sweep(scene, style, "sobel", [], lines) == []


def test12_a_wider_tolerance_matches_at_least_as_much(teapot_case):
    scene, style, lines = teapot_case
    (near,) = toonkit.sweep(scene, style, "sobel", [0.4], lines, tolerance=1.0)
    (far,) = toonkit.sweep(scene, style, "sobel", [0.4], lines, tolerance=3.0)
    assert far.line_pixels == near.line_pixels and far.chamfer_px == near.chamfer_px
    assert far.precision >= near.precision and far.recall >= near.recall
    assert far.f1 > near.f1


# -- the caller's style ---------------------------------------------------------

def test13_the_callers_style_is_left_as_it_was(teapot_case):
    scene, style, lines = teapot_case
    as_dict = copy.deepcopy(style)
    before_dict = copy.deepcopy(as_dict)
    toonkit.sweep(scene, as_dict, "sobel", [0.1, 2.0], lines)
    assert as_dict == before_dict

    as_style = toonkit.Style(style, source="caller.json")
    before = as_style.to_json()
    mask = toonkit.render(scene, as_style, width=640, height=480).aov("edges.0_sobel").copy()
    toonkit.sweep(scene, as_style, "sobel", [0.1, 2.0], lines)
    toonkit.sweep(scene, as_style, 0, ["l2"], lines, param="magnitude")
    assert as_style.to_json() == before and as_style.source == "caller.json"
    assert as_style.edges[0]["threshold"] == 0.4
    np.testing.assert_array_equal(toonkit.render(scene, as_style, width=640, height=480).aov("edges.0_sobel"), mask)

    (default_style,) = toonkit.sweep(toonkit.Scene.teapot(4), None, "sobel", [0.4], np.zeros((48, 64)))
    assert default_style.line_pixels > 0 and toonkit.Style().edges[0]["threshold"] == "auto"

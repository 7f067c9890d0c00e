"""Line sets and line styles (issue 26): selection, modifiers and dashes end to end, the
strokes in Python, stroke modifiers written in Python."""

import numpy as np
import pytest

import toonkit
from conftest import SOURCE_DIR

OCCLUDERS = SOURCE_DIR / "reference" / "scenes" / "occluders" / "scene.gltf"
OBJECT_LINES = [{"plugin": "silhouette"}, {"plugin": "crease"}, {"plugin": "border"}]


def arc_fraction(points):
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    return arc / arc[-1] if arc[-1] > 0 else arc


def test01_the_default_style_draws_its_lines_as_they_are():
    frame = toonkit.render(toonkit.Scene.teapot(), width=320, height=240)
    assert [s["name"] for s in frame.strokes] == ["lines"]
    strokes = frame.strokes[0]["strokes"]
    assert len(strokes) == len(frame.lines) > 0
    for stroke, line in zip(strokes, frame.lines):
        np.testing.assert_array_equal(stroke["points"], line["points"])
        assert stroke["detector"] == line["detector"]
        np.testing.assert_array_equal(stroke["width"], np.full(len(line["points"]), 1.5, np.float32))
        np.testing.assert_array_equal(stroke["color"], np.zeros((len(line["points"]), 3), np.float32))
        assert stroke["cap"] == "round" and stroke["join"] == "round"


def test02_sets_select_by_object_and_draw_in_their_colour():
    scene = toonkit.Scene.load(OCCLUDERS)
    style = {"shader": {"plugin": "flat"}, "edges": OBJECT_LINES, "lines": [
        {"name": "cube", "select": {"objects": ["cube"]}, "color": [1, 0, 0], "width": 2},
        {"name": "torus", "select": {"objects": ["torus"], "edge_types": ["silhouette"]}, "color": [0, 0, 1]},
    ]}
    frame = toonkit.render(scene, style, width=320, height=240, aovs=["id"])
    ids = frame.aov("id.object")
    object_id = {i.name: i.object_id for i in scene.instances}
    by_name = {s["name"]: s["strokes"] for s in frame.strokes}
    assert by_name["cube"] and by_name["torus"]
    assert all(s["kind"] == "silhouette" for s in by_name["torus"])
    # Every point of a set's strokes lies on its object's outline: within 2 px of one of its
    # pixels in the id channel (a point of an outline is within a pixel's diagonal of a
    # covered pixel centre where the object is wider than a pixel, a little more where it
    # grazes; the other object's lines are tens of pixels away).
    for name, strokes in by_name.items():
        mine = np.argwhere(ids == object_id[name])[:, ::-1] + 0.5  # (x, y) pixel centres
        for s in strokes:
            for p in s["points"]:
                assert np.min(np.linalg.norm(mine - p, axis=1)) <= 2.0, (name, p)
            np.testing.assert_array_equal(s["color"][0], [1, 0, 0] if name == "cube" else [0, 0, 1])
    # Each colour is in the image where its set drew.
    srgb = frame.to_srgb8(alpha=False).astype(int)
    # (The torus's 1-px lines blend with its yellow fill: a pixel is blue where blue leads.)
    red = (srgb[..., 0] > 200) & (srgb[..., 1] < 60) & (srgb[..., 2] < 60)
    blue = srgb[..., 2] - np.maximum(srgb[..., 0], srgb[..., 1]) > 30
    assert red.sum() > 200 and blue.sum() > 200


def test03_a_taper_along_the_stroke_in_the_strokes_and_the_image():
    scene = toonkit.Scene.load(OCCLUDERS)
    curve = [[0, 0.2], [0.5, 1], [1, 0.2]]
    taper = {"shader": {"plugin": "flat"}, "edges": [{"plugin": "silhouette"}], "lines": {
        "width": 4, "modifiers": [{"type": "thickness", "by": "along", "curve": curve}]}}
    frame = toonkit.render(scene, taper, width=320, height=240)
    strokes = frame.strokes[0]["strokes"]
    assert strokes
    for s in strokes:
        t = arc_fraction(s["points"].astype(np.float64))
        expected = 4 * np.interp(t, [0, 0.5, 1], [0.2, 1, 0.2])
        np.testing.assert_allclose(s["width"], expected, atol=1e-4)
        # Resampled: no segment longer than 2 output pixels.
        assert np.all(np.linalg.norm(np.diff(s["points"], axis=0), axis=1) <= 2.0 + 1e-4)
    # Drawn so: the detector's mask (its strokes' coverage, as the compositor drew them)
    # against the same lines at full width: the curve averages 0.6 along a stroke (0.604
    # measured: where lines overlap, coverages combine by max either way).
    plain = toonkit.render(scene, {**taper, "lines": {"width": 4}}, width=320, height=240)
    ink = lambda f: float(f.aov("edges.0_silhouette").sum())  # noqa: E731
    assert 0.57 * ink(plain) < ink(frame) < 0.64 * ink(plain)


def test04_dashes_cut_the_strokes_by_length():
    scene = toonkit.Scene.load(OCCLUDERS)
    style = {"shader": {"plugin": "flat"}, "edges": [{"plugin": "silhouette"}],
             "lines": {"dashes": [6, 4], "caps": "butt", "chain": True}}
    frame = toonkit.render(scene, style, width=320, height=240)
    dashes = frame.strokes[0]["strokes"]
    lengths = np.array([np.linalg.norm(np.diff(s["points"], axis=0), axis=1).sum() for s in dashes])
    # Every dash is 6 px but a stroke's last, which may be shorter.
    assert np.sum(np.abs(lengths - 6) < 1e-3) > 0.7 * len(lengths)
    assert np.all(lengths <= 6 + 1e-3)
    assert all(s["cap"] == "butt" for s in dashes)


def test05_a_python_stroke_modifier_edits_the_strokes_before_they_are_drawn():
    scene = toonkit.Scene.load(OCCLUDERS)
    calls = []

    def shift(strokes):
        calls.append(len(strokes))
        for s in strokes:
            s["points"][:, 0] += 5.0
            s["color"][:] = [0, 1, 0]

    toonkit.register_stroke_modifier("shift_right", shift)
    edges = [{"plugin": "silhouette"}]
    # The same resampling without the function: a thickness curve of 1 (modifiers resample).
    unit = {"type": "thickness", "by": "along", "curve": [[0, 1]]}
    base = toonkit.render(scene, {"shader": {"plugin": "flat"}, "edges": edges,
                                  "lines": {"split_length": 1000, "modifiers": [unit]}}, width=320, height=240)
    moved = toonkit.render(scene, {"shader": {"plugin": "flat"}, "edges": edges, "lines": {
        "split_length": 1000, "modifiers": [unit, {"type": "function", "name": "shift_right"}]}}, width=320,
        height=240)
    assert len(calls) == 1
    a, b = base.strokes[0]["strokes"], moved.strokes[0]["strokes"]
    assert len(a) == len(b) == calls[0]
    for s, t in zip(a, b):
        np.testing.assert_allclose(t["points"][:, 0], s["points"][:, 0] + 5.0, atol=1e-4)
        np.testing.assert_array_equal(t["color"][0], [0, 1, 0])

    # Returning a list replaces the strokes.
    toonkit.register_stroke_modifier("keep_first", lambda strokes: strokes[:1])
    one = toonkit.render(scene, {"shader": {"plugin": "flat"}, "edges": edges, "lines": {
        "modifiers": [{"type": "function", "name": "keep_first"}]}}, width=320, height=240)
    assert len(one.strokes[0]["strokes"]) == 1

    # What it raises reaches the caller as a PluginError; a wrong stroke as a ValueError.
    def broken(strokes):
        raise KeyError("boom")

    toonkit.register_stroke_modifier("broken", broken)
    with pytest.raises(toonkit.PluginError, match="broken") as info:
        toonkit.render(scene, {"edges": edges, "lines": {"modifiers": [{"type": "function", "name": "broken"}]}},
                       width=64, height=48)
    assert isinstance(info.value.__cause__, KeyError)
    toonkit.register_stroke_modifier("bad_shape", lambda strokes: [{**strokes[0], "width": np.ones(3)}])
    with pytest.raises(ValueError, match="stroke 0: 'width': expected an array"):
        toonkit.render(scene, {"edges": edges, "lines": {"modifiers": [{"type": "function", "name": "bad_shape"}]}},
                       width=64, height=48)

    # A style naming an unregistered one is refused when it is made.
    toonkit.register_stroke_modifier("broken", None)
    with pytest.raises(toonkit.Error, match=r"lines.modifiers\[0\].name: no stroke function named 'broken'"):
        toonkit.Style({"lines": {"modifiers": [{"type": "function", "name": "broken"}]}})


def test06_errors_name_the_set_and_key():
    with pytest.raises(toonkit.Error) as info:
        toonkit.Style({"lines": [{"caps": "flat"}, {"select": {"visibility": -1}}]})
    text = str(info.value)
    assert "lines[0].caps: 'flat' is not one of 'butt', 'round', 'square'" in text
    assert "lines[1].select.visibility: expected 'visible', 'hidden', 'all' or [min, max]" in text


def test07_no_line_sets_draw_no_lines():
    frame = toonkit.render(toonkit.Scene.teapot(), {"lines": []}, width=160, height=120)
    assert frame.strokes == []
    fill_only = toonkit.render(toonkit.Scene.teapot(), {"edges": [], "lines": []}, width=160, height=120)
    np.testing.assert_array_equal(frame.image, fill_only.image)


def test08_hidden_lines_in_their_own_set():
    scene = toonkit.Scene.load(OCCLUDERS)
    drawing = toonkit.Style.load(SOURCE_DIR / "examples" / "styles" / "technical_drawing.json")
    frame = toonkit.render(scene, drawing, width=320, height=240)
    sets = {s["name"]: s["strokes"] for s in frame.strokes}
    assert sets["hidden"], "the cube hides part of the sphere and the torus"
    lengths = [np.linalg.norm(np.diff(s["points"], axis=0), axis=1).sum() for s in sets["hidden"]]
    assert max(lengths) <= 5 + 1e-3  # dashes of 5 px
    # The visible set draws what a style without hidden lines draws: asking for hidden
    # lines adds them to their set and nowhere else.
    visible_only = {"shader": {"plugin": "flat"}, "edges": OBJECT_LINES,
                    "lines": [{"name": "visible", "color": [0, 0, 0], "width": 1.75}]}
    alone = toonkit.render(scene, visible_only, width=320, height=240).strokes[0]["strokes"]
    assert len(alone) == len(sets["visible"])
    for a, b in zip(alone, sets["visible"]):
        np.testing.assert_array_equal(a["points"], b["points"])

"""The GIL during rendering, concurrent renders, the plugin registry as the
command line sees it, and compare()."""

import json
import threading

import numpy as np
import pytest

import toonkit
from conftest import cli_error, write_json

STYLE = {"shader": {"plugin": "toon"},
         "edges": [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
                   {"plugin": "contour", "source": "Z", "kp": 0.2}]}


def test01_the_gil_is_released_while_rendering(teapot):
    """While one thread renders, another keeps running Python. The other
    thread counts as fast as it can; the renderer reads the count just before
    and just after each render. With the GIL held through a render the count
    cannot move between the two reads (the counting thread needs the GIL for
    every step); with it released it moves while the render runs. No clock:
    the worker renders until one render saw the count move by a thousand
    steps, or gives up after fifty renders, which only a held GIL explains."""
    style = toonkit.Style(STYLE)
    count = [0]
    stop = threading.Event()
    moved = []

    def render():
        for _ in range(50):
            before = count[0]
            toonkit.render(teapot, style, width=640, height=480)
            moved.append(count[0] - before)
            if moved[-1] >= 1000:
                break
        stop.set()

    worker = threading.Thread(target=render)
    worker.start()
    while not stop.is_set():
        count[0] += 1
    worker.join()
    assert max(moved) >= 1000, moved


def test02_two_threads_render_at_once_and_agree_with_one(teapot):
    style = toonkit.Style(STYLE)
    other = teapot.copy()
    other.cameras[0].position = np.array(other.cameras[0].position) * 1.3
    expected = [toonkit.render(s, style, width=160, height=120).image.copy() for s in (teapot, other)]
    results = [None, None]
    errors = []

    def work(i, scene):
        try:
            for _ in range(3):
                results[i] = toonkit.render(scene, style, width=160, height=120).image.copy()
        except Exception as e:  # reported below: a thread's exception would be lost
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i, s)) for i, s in enumerate((teapot, other))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert np.array_equal(results[0], expected[0]) and np.array_equal(results[1], expected[1])


def test03_two_threads_with_a_python_plugin(teapot):
    calls = []

    def fn(channels, params):
        calls.append(threading.get_ident())
        return np.zeros(channels["Z"].shape, np.float32)

    toonkit.register_edge("threads_probe", reads=["Z"], fn=fn)
    style = toonkit.Style({"shader": {"plugin": "toon"}, "edges": [{"plugin": "threads_probe"}]})
    threads = [threading.Thread(target=toonkit.render, args=(teapot, style), kwargs=dict(width=64, height=48))
               for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(calls) == 4


def test04_plugins_are_the_command_lines(cli):
    listed = {p.name: p for p in toonkit.plugins()}
    from_cli = json.loads(cli("plugins", "--json", check=True).stdout)
    for entry in from_cli:
        ours = listed[entry["name"]]
        assert ours.kind == entry["kind"] and ours.path == entry["path"] and ours.doc == entry["doc"]
        assert [p.name for p in ours.parameters] == [p["name"] for p in entry["parameters"]]
        assert [p.type for p in ours.parameters] == [p["type"] for p in entry["parameters"]]
    assert {"toon", "sobel", "contour"} <= set(listed)
    assert set(e["name"] for e in from_cli) == {n for n, p in listed.items() if p.path != "<python>"}


def test05_load_plugin(cli, tmp_path):
    sobel = toonkit.plugin("sobel")
    assert toonkit.load_plugin(sobel.path) == sobel  # already known: the same plugin
    fake = tmp_path / "toonkit_fake.so"
    fake.write_text("not a library")
    with pytest.raises(toonkit.Error) as info:
        toonkit.load_plugin(fake)
    assert str(info.value) == cli_error(cli("plugins", "--plugin", fake))
    assert str(fake) in str(info.value)


def test06_compare_frames_and_arrays(teapot):
    frame = toonkit.render(teapot, toonkit.Style(STYLE), width=96, height=72, aovs=["N"])
    same = toonkit.compare(frame, frame, mode="fill")
    assert same["mae_8bit"] == 0.0 and same["coverage_iou"] == 1.0 and same["pixels"] > 0
    # A frame brings its edges.* masks (as an AOV EXR does), and compare()
    # takes line pixels from them; a bare image, from its darkness.
    lines = toonkit.compare(frame, frame, mode="lines")
    assert lines["f1"] == 1.0 and lines["chamfer_px"] == 0.0
    assert lines["our_line_pixels"] == np.count_nonzero(np.maximum(frame.aov("edges.0_sobel"),
                                                                   frame.aov("edges.1_contour")) > 0.5)
    # A bare image's lines are its darkness: lines on a plain background...
    mask = np.maximum(frame.aov("edges.0_sobel"), frame.aov("edges.1_contour"))
    picture = np.ones(frame.image.shape, np.float32)
    picture[..., :3] -= mask[..., None]
    assert toonkit.compare(picture, picture, mode="lines")["f1"] == 1.0
    # ... and a render with its fill, whose dark bands are not lines, is refused.
    image = frame.image.copy()
    with pytest.raises(toonkit.Error, match="ours: looks like a render with its fill, not lines"):
        toonkit.compare(image, image, mode="lines")
    normals = np.ascontiguousarray(np.stack([frame.aov(f"N.{c}") for c in "XYZ"], axis=-1))
    assert toonkit.compare(frame, normals, mode="normals")["angle_max_deg"] == 0.0
    # Any array of numbers is converted (a float64 copy, a strided view).
    assert toonkit.compare(frame.image.astype(np.float64), np.asfortranarray(frame.image))["mae_8bit"] == 0.0
    with pytest.raises(ValueError, match=r"compare: b: expected an array of numbers of shape \(H, W\) or "
                                         r"\(H, W, 3\) or \(H, W, 4\), got a float64 array of shape \(4, 4, 2\)"):
        toonkit.compare(frame, np.zeros((4, 4, 2)))
    with pytest.raises(toonkit.Error, match="unknown"):
        toonkit.compare(frame, frame, mode="colour")


def test07_compare_files_is_the_command_lines(cli, teapot, tmp_path):
    a = toonkit.render(teapot, toonkit.Style(STYLE), width=96, height=72)
    teapot.cameras[0].position = np.array(teapot.cameras[0].position) * 1.05
    b = toonkit.render(teapot, toonkit.Style(STYLE), width=96, height=72)
    a.write(tmp_path / "a.png")
    b.write(tmp_path / "b.png")
    a.write_aovs(tmp_path / "a.exr")
    b.write_aovs(tmp_path / "b.exr")
    # Lines from the AOVs' masks: a render with its fill is refused in lines mode.
    for mode, ext in (("fill", "png"), ("lines", "exr")):
        ours = toonkit.compare(tmp_path / f"a.{ext}", str(tmp_path / f"b.{ext}"), mode=mode)
        theirs = json.loads(cli("compare", tmp_path / f"a.{ext}", tmp_path / f"b.{ext}", "--mode", mode, "--json",
                                check=True).stdout)["metrics"]
        assert ours == pytest.approx(theirs, rel=1e-12)
    assert toonkit.compare(tmp_path / "a.exr", tmp_path / "b.exr", mode="lines")["f1"] < 1.0

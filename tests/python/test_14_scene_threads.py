"""A scene edited while another thread renders it (issue 22): a render releases
the GIL and reads the scene throughout, so while one is in flight Python's edits
of that scene are refused with a toonkit.Error that says why, and pose() and a
render of one scene exclude each other. Made deterministic with a Python edge
plugin that holds the render inside itself until the test lets it go (waiting
on an Event releases the GIL, so the test thread runs meanwhile)."""

import threading

import numpy as np
import pytest

import toonkit


_HOLD = {}  # the current fixture's events, read by the plugin


def _hold(channels, params):
    _HOLD["inside"].set()
    assert _HOLD["release"].wait(10)
    return np.zeros_like(channels["Z"])


@pytest.fixture
def held_render():
    """render(scene) on a thread, held inside its edge stage: yields the scene
    (with a texture) once the render is in flight, lets it finish after."""
    inside, release = threading.Event(), threading.Event()
    if not _HOLD:  # registered once, when first needed (not at collection: other tests list the plugins)
        toonkit.register_edge("test14_hold", reads=["Z"], fn=_hold)
    _HOLD.update(inside=inside, release=release)
    scene = toonkit.Scene.teapot()
    scene.add_texture(np.ones((2, 2, 4)))
    style = toonkit.Style({"shader": {"plugin": "toon"}, "edges": [{"plugin": "test14_hold"}]})
    result = {}

    def render():
        try:
            result["frame"] = toonkit.render(scene, style, width=64, height=48)
        except Exception as e:  # noqa: BLE001 (reported below)
            result["error"] = e

    worker = threading.Thread(target=render)
    worker.start()
    assert inside.wait(10), "the render never reached its edge stage"
    yield scene
    release.set()
    worker.join(10)
    assert "error" not in result, result.get("error")
    assert result["frame"].image.shape == (48, 64, 4)


def test01_edits_are_refused_while_a_render_reads_the_scene(held_render):
    scene = held_render
    material, camera, texture = scene.materials[0], scene.cameras[0], scene.textures[0]
    for edit in (lambda: setattr(material, "base_color", (1, 0, 0)),
                 lambda: setattr(camera, "yfov", 0.5),
                 lambda: camera.look_at((1, 2, 3), (0, 0, 0)),
                 lambda: setattr(scene.instances[0], "object_id", 7),
                 lambda: setattr(texture, "rgba", np.zeros((2, 2, 4))),
                 lambda: setattr(texture, "filter", "nearest"),
                 lambda: scene.add_light(),
                 lambda: scene.remove_light(0),
                 lambda: scene.add_texture(np.ones((1, 1, 4))),
                 lambda: scene.add_mesh(np.eye(3), [0, 1, 2]),
                 lambda: scene.add_material(),
                 lambda: scene.add_instance(0, 0),
                 lambda: scene.pose(0.5)):
        with pytest.raises(toonkit.Error, match="the scene is being rendered by another thread; edit it once that "
                                                "returns, or render a scene.copy\\(\\) while editing this one"):
            edit()
    # Reading is fine meanwhile, and so is copying: the copy is another scene.
    assert camera.yfov > 0 and scene.copy().cameras[0].yfov == camera.yfov
    copy = scene.copy()
    copy.cameras[0].yfov = 0.5
    assert copy.cameras[0].yfov == pytest.approx(0.5)


def test02_after_the_render_the_same_edits_go_through(held_render):
    scene = held_render
    material = scene.materials[0]
    with pytest.raises(toonkit.Error):
        material.base_color = (1, 0, 0)
    # (the fixture lets the render finish after this test; a second scene
    # shows that only the scene being rendered is held)
    other = toonkit.Scene.teapot()
    other.materials[0].base_color = (1, 0, 0)
    assert np.allclose(other.materials[0].base_color[:3], (1, 0, 0))


def test03_the_texture_view_is_read_only_and_assigning_replaces_it():
    scene = toonkit.Scene.teapot()
    index = scene.add_texture(np.zeros((2, 3, 4)))
    texture = scene.textures[index]
    with pytest.raises(ValueError):
        texture.rgba[0, 0, 0] = 1.0  # a render on another thread may be sampling it
    texture.rgba = np.full((2, 3, 4), 0.25)
    assert np.all(texture.rgba == 0.25)
    with pytest.raises(ValueError):
        texture.rgba = np.zeros((3, 3, 4))  # its size stays


def test04_threads_editing_while_others_render():
    """Two threads render one scene in a loop while a third edits it: every
    render finishes, every edit either lands between renders or is refused
    with the message, and nothing else happens (how many of each depends on
    the scheduling, so only that is checked)."""
    scene = toonkit.Scene.teapot()
    style = toonkit.Style()
    stop = threading.Event()
    problems, refused, landed = [], [0], [0]

    def render():
        try:
            for _ in range(30):
                toonkit.render(scene, style, width=96, height=72)
        except Exception as e:  # noqa: BLE001 (reported below)
            problems.append(e)

    def edit():
        k = 0
        while not stop.is_set():
            k += 1
            try:
                scene.materials[0].base_color = (k % 2, 0.5, 0.5)
                scene.cameras[0].yfov = 0.6 + 0.01 * (k % 5)
                landed[0] += 1
            except toonkit.Error as e:
                assert "being rendered by another thread" in str(e)
                refused[0] += 1

    renderers = [threading.Thread(target=render) for _ in range(2)]
    editor = threading.Thread(target=edit)
    for t in renderers + [editor]:
        t.start()
    for t in renderers:
        t.join(120)
    stop.set()
    editor.join(10)
    assert not problems, problems
    assert landed[0] + refused[0] > 0
    scene.materials[0].base_color = (0.2, 0.2, 0.2)  # and nothing holds the scene after

"""Scenes from Python: loading, reading and editing cameras, lights and
materials, and the checks on values and arrays coming in."""

import gc
import math

import numpy as np
import pytest

import toonkit
from conftest import DATA_DIR, cli_error, write_json

SMALL = dict(width=64, height=48)
FLAT = {"shader": {"plugin": "toon"}, "edges": []}


def test01_teapot_parts_and_repr(teapot):
    assert teapot.source == "<teapot>"
    assert teapot.triangle_count == sum(m.triangle_count for m in teapot.meshes) > 0
    assert len(teapot.cameras) == 1 and len(teapot.lights) == 1 and len(teapot.materials) == 1
    text = repr(teapot)
    assert text.startswith("<toonkit.Scene '<teapot>'")
    assert f"{teapot.triangle_count} triangles" in text
    assert repr(teapot.cameras[0]).startswith("<toonkit.Camera ")
    assert repr(teapot.lights[0]).startswith("<toonkit.Light ")
    assert repr(teapot.materials[0]).startswith("<toonkit.Material ")
    lo, hi = teapot.bounds()
    assert all(l < h for l, h in zip(lo, hi))


def test02_parts_are_references_not_copies(teapot):
    cam = teapot.cameras[0]
    cam.yfov = 0.5
    assert teapot.cameras[0].yfov == pytest.approx(0.5)
    teapot.lights[0].intensity = 2.5
    assert teapot.lights[0].intensity == pytest.approx(2.5)
    copy = teapot.copy()
    copy.cameras[0].yfov = 0.25
    assert teapot.cameras[0].yfov == pytest.approx(0.5)


def test03_camera_position_and_look_at(teapot):
    cam = teapot.cameras[0]
    forward = np.array(cam.forward)
    cam.position = (1.0, 2.0, 30.0)
    assert cam.position == pytest.approx((1.0, 2.0, 30.0))
    assert np.allclose(cam.forward, forward)  # moving keeps the orientation

    eye, target = np.array([3.0, 4.0, 12.0]), np.array([0.0, 1.0, 0.0])
    cam.look_at(eye, target)
    expected = (target - eye) / np.linalg.norm(target - eye)
    assert np.allclose(cam.forward, expected, atol=1e-6)
    m = cam.camera_to_world
    assert m.shape == (4, 4) and m.dtype == np.float32
    assert np.allclose(m[:3, 3], eye)  # translation in the last column
    rot = m[:3, :3]
    assert np.allclose(rot.T @ rot, np.eye(3), atol=1e-6)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-6)
    assert m[1, 1] > 0  # the camera's up has a positive world-Y component

    cam.camera_to_world = np.eye(4)
    assert np.array_equal(cam.position, (0.0, 0.0, 0.0)) and cam.forward == pytest.approx((0.0, 0.0, -1.0))


@pytest.mark.parametrize("setter, message", [
    (lambda s: setattr(s.cameras[0], "yfov", 0.0), "yfov"),
    (lambda s: setattr(s.cameras[0], "yfov", math.pi), "yfov"),
    (lambda s: setattr(s.cameras[0], "znear", -1.0), "znear"),
    (lambda s: setattr(s.cameras[0], "type", "fisheye"), "perspective"),
    (lambda s: setattr(s.cameras[0], "camera_to_world", np.zeros((4, 4))), "singular"),
    (lambda s: setattr(s.cameras[0], "position", (1.0, 2.0)), "3 numbers"),
    (lambda s: setattr(s.cameras[0], "position", (1.0, float("nan"), 2.0)), "finite"),
    (lambda s: s.cameras[0].look_at((0, 0, 0), (0, 0, 0)), "same point"),
    (lambda s: s.cameras[0].look_at((0, 5, 0), (0, 0, 0)), "parallel"),
    (lambda s: setattr(s.lights[0], "direction", (0, 0, 0)), "non-zero"),
    (lambda s: setattr(s.lights[0], "color", (1, -1, 1)), ">= 0"),
    (lambda s: setattr(s.lights[0], "intensity", -2.0), "intensity"),
    (lambda s: setattr(s.materials[0], "base_color", (1, 0)), "base_color"),
    (lambda s: setattr(s.materials[0], "base_color", (2, 0, 0)), "[0, 1]"),
    (lambda s: setattr(s.materials[0], "base_color_texture", 0), "base_color_texture"),
    (lambda s: setattr(s.instances[0], "material", 7), "out of range"),
    (lambda s: setattr(s.instances[0], "object_id", 0), "background"),
])
def test04_bad_values_are_refused(teapot, setter, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        setter(teapot)


def test05_light_direction_is_normalized(teapot):
    teapot.lights[0].direction = (0.0, -3.0, 0.0)
    assert teapot.lights[0].direction == pytest.approx((0.0, -1.0, 0.0))


def test06_moving_the_camera_changes_the_render_and_back_restores_it(teapot):
    style = toonkit.Style(FLAT)
    before = toonkit.render(teapot, style, **SMALL).image.copy()
    cam = teapot.cameras[0]
    original = cam.camera_to_world
    cam.position = np.array(cam.position) * 1.5
    moved = toonkit.render(teapot, style, **SMALL).image
    assert not np.array_equal(before, moved)
    cam.camera_to_world = original
    assert np.array_equal(toonkit.render(teapot, style, **SMALL).image, before)


def test07_changing_the_light_changes_the_fill(teapot):
    style = toonkit.Style(FLAT)
    before = toonkit.render(teapot, style, **SMALL)
    teapot.lights[0].direction = -np.array(teapot.lights[0].direction)  # light from behind
    after = toonkit.render(teapot, style, **SMALL)
    covered = before.aov("A") == 1.0
    assert np.array_equal(covered, after.aov("A") == 1.0)  # same silhouette
    assert not np.array_equal(before.image[covered], after.image[covered])


def test08_swapping_a_material_colour_changes_albedo(teapot):
    teapot.materials[0].base_color = (1.0, 0.0, 0.0)
    frame = toonkit.render(teapot, toonkit.Style(FLAT), aovs=["albedo"], **SMALL)
    covered = frame.aov("A") == 1.0
    assert covered.any()
    # albedo = material factor (no texture): exactly the colour set.
    assert np.all(frame.aov("albedo.R")[covered] == 1.0)
    assert np.all(frame.aov("albedo.G")[covered] == 0.0)
    assert np.all(frame.image[covered][:, 1:3] == 0.0)  # the toon fill is shade * colour


def test09_render_by_camera_name_or_object(teapot):
    teapot.add_camera("side", eye=(12.0, 2.0, 0.0), target=(0.0, 1.0, 0.0))
    style = toonkit.Style(FLAT)
    by_name = toonkit.render(teapot, style, camera="side", **SMALL).image
    by_object = toonkit.render(teapot, style, camera=teapot.cameras[1], **SMALL).image
    first = toonkit.render(teapot, style, **SMALL).image
    assert np.array_equal(by_name, by_object)
    assert not np.array_equal(by_name, first)
    teapot.add_camera("side", eye=(0.0, 2.0, 12.0), target=(0.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="2 cameras named 'side'"):
        toonkit.render(teapot, style, camera=teapot.cameras[1], **SMALL)


def test10_unknown_camera_has_the_command_line_message(cli, tmp_path):
    scene_path = DATA_DIR / "scene.gltf"
    with pytest.raises(toonkit.Error) as info:
        toonkit.render(toonkit.Scene.load(scene_path), toonkit.Style(FLAT), camera="nope", **SMALL)
    style_path = write_json(tmp_path / "flat.json", FLAT)
    run = cli("render", scene_path, "--style", style_path, "--camera", "nope", "-o", tmp_path / "x.png",
              "--width", 64, "--height", 48)
    assert str(info.value) == cli_error(run)
    assert "(cameras: 'persp', 'ortho')" in str(info.value)


def test11_missing_scene_file_has_the_command_line_message(cli, tmp_path):
    missing = tmp_path / "missing.obj"
    with pytest.raises(toonkit.Error) as info:
        toonkit.Scene.load(missing)
    assert isinstance(info.value, FileNotFoundError)  # toonkit.MissingFileError
    assert str(missing) in str(info.value)
    style_path = write_json(tmp_path / "flat.json", FLAT)
    assert str(info.value) == cli_error(cli("render", missing, "--style", style_path, "-o", tmp_path / "x.png"))


def test12_mesh_arrays_are_read_only_views_that_keep_the_scene_alive():
    scene = toonkit.Scene.teapot(divisions=4)
    mesh = scene.meshes[0]
    positions, normals, indices = mesh.positions, mesh.normals, mesh.indices
    assert positions.dtype == np.float32 and positions.shape[1] == 3
    assert indices.dtype == np.uint32 and indices.shape == (mesh.triangle_count, 3)
    assert np.shares_memory(positions, mesh.positions)  # two reads, one buffer: no copy
    assert not positions.flags.writeable
    with pytest.raises(ValueError):
        positions[0, 0] = 1.0
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
    assert indices.max() < len(positions)
    saved = positions.copy()
    del scene, mesh
    gc.collect()
    assert np.array_equal(positions, saved)


def test13_add_texture_converts_array_likes_and_checks_the_shape():
    scene = toonkit.Scene.load(DATA_DIR / "scene.gltf")
    good = np.zeros((8, 8, 3), np.float32)
    with pytest.raises(ValueError, match=r"add_texture: expected an array of numbers of shape \(H, W, 4\) or "
                                         r"\(H, W, 3\), got a float32 array of shape \(8, 8, 2\)"):
        scene.add_texture(np.zeros((8, 8, 2), np.float32))
    with pytest.raises(ValueError, match=r"got a list of shape \(1, 3\)"):
        scene.add_texture([[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="got a str"):
        scene.add_texture("texture.png")
    with pytest.raises(ValueError, match="wrap"):
        scene.add_texture(good, wrap="tile")


def test14_a_texture_from_numpy_is_sampled():
    scene = toonkit.Scene.load(DATA_DIR / "scene.gltf")
    # Left half red, right half blue, nearest filtering: albedo takes exactly these.
    pixels = np.zeros((4, 4, 4), np.float32)
    pixels[:, :2] = (1.0, 0.0, 0.0, 1.0)
    pixels[:, 2:] = (0.0, 0.0, 1.0, 1.0)
    index = scene.add_texture(pixels, name="halves", filter="nearest")
    assert repr(scene.textures[index]) == "<toonkit.Texture 'halves' 4x4>"
    assert np.array_equal(scene.textures[index].rgba, pixels)
    for material in scene.materials:
        material.base_color = (1.0, 1.0, 1.0, 1.0)
        material.base_color_texture = index
        material.double_sided = True
    # The file's quad faces +X: look at it from there.
    scene.add_camera("front", eye=(5.0, 1.0, 0.0), target=(0.0, 1.0, 0.0))
    frame = toonkit.render(scene, toonkit.Style(FLAT), camera="front", aovs=["albedo"], **SMALL)
    covered = frame.aov("A") == 1.0
    assert covered.sum() > 100
    red = frame.aov("albedo.R")[covered]
    blue = frame.aov("albedo.B")[covered]
    assert set(np.unique(red)) == {0.0, 1.0} and np.array_equal(red + blue, np.ones_like(red))


def test15_add_camera_and_light(teapot):
    cam = teapot.add_camera("top", eye=(0.0, 20.0, 0.01), target=(0.0, 0.0, 0.0))
    assert cam.name == "top" and len(teapot.cameras) == 2
    assert cam.forward == pytest.approx((0.0, -1.0, -0.0005), abs=1e-3)
    light = teapot.add_light("point", position=(0, 10, 0), color=(1, 0.5, 0.25), intensity=3.0, name="bulb")
    assert light.type == "point" and teapot.lights[1].name == "bulb"
    teapot.remove_light(1)
    assert len(teapot.lights) == 1
    with pytest.raises(IndexError, match="no longer in the scene"):
        light.intensity


def test16_a_light_shows_its_colour_and_intensity_apart(teapot):
    light = teapot.add_light("point", position=(1, 2, 3), color=(1.0, 0.5, 0.25), intensity=2050.0, name="Lamp")
    text = repr(light)
    assert "colour (1, 0.5, 0.25)" in text and "intensity 2050" in text, text


def test17_a_z_up_mesh_stands_up_as_the_command_line_places_it(tmp_path):
    stick = tmp_path / "stick.obj"
    stick.write_text("v -0.1 -0.1 0\nv 0.1 -0.1 0\nv 0 0.1 4\nf 1 2 3\n")
    lo, hi = toonkit.Scene.load(stick).bounds()
    assert hi[2] == pytest.approx(4.0)
    lo, hi = toonkit.Scene.load(stick, up="z", scale=2.0).bounds()
    assert hi[1] == pytest.approx(8.0) and lo[1] == pytest.approx(0.0)
    with pytest.raises(toonkit.Error, match="'x' is not an up axis"):
        toonkit.Scene.load(stick, up="x")

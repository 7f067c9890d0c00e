"""The Python package as Python code expects it (issue 22, and issue 28's
Python items): exceptions ordinary `except` clauses catch, vectors that are
numpy arrays, array-likes accepted and converted, a Python plugin registered
again replacing the one before, the statistics parsed once, PluginInfo a
class, render() taking a style dict, and display-ready pixels."""

import dataclasses
import errno
import itertools
import warnings

import numpy as np
import pytest

import toonkit
from conftest import DATA_DIR, cli_error, write_json

W, H = 64, 48
FLAT = {"shader": {"plugin": "flat"}, "edges": []}
_names = itertools.count()


def fresh(prefix):
    return f"{prefix}_pkg_{next(_names)}"


# -- exceptions ---------------------------------------------------------------

def test01_a_library_error_is_a_value_error(cli, tmp_path):
    assert issubclass(toonkit.Error, ValueError) and issubclass(toonkit.PluginError, ValueError)
    bad = {"edges": [{"plugin": "contour", "kp": 0}]}
    path = write_json(tmp_path / "bad.json", bad)
    with pytest.raises(ValueError) as info:  # an ordinary except clause
        toonkit.Style(bad, source=str(path))
    assert type(info.value) is toonkit.Error
    expected = cli_error(cli("render", "--style", path, "-o", tmp_path / "out.png", "--width", 8, "--height", 8))
    assert str(info.value) == expected  # the message is unchanged
    with pytest.raises(ValueError, match="render options: "):
        toonkit.render(toonkit.Scene.teapot(4), width=0)


@pytest.mark.parametrize("load, name", [
    (toonkit.Scene.load, "missing.gltf"),
    (toonkit.Style.load, "missing.json"),
    (toonkit.load_plugin, "toonkit_missing.so"),
    (lambda path: toonkit.compare(path, DATA_DIR / "checker.png"), "missing.png"),
    (lambda path: toonkit.compare(DATA_DIR / "checker.png", path), "missing.png"),
])
def test02_a_missing_file_is_a_file_not_found_error(tmp_path, load, name):
    missing = tmp_path / name
    with pytest.raises(FileNotFoundError) as info:
        load(missing)
    e = info.value
    assert isinstance(e, toonkit.MissingFileError) and isinstance(e, toonkit.Error)
    assert e.errno == errno.ENOENT and e.filename == str(missing)
    assert str(e).startswith(f"{missing}: "), str(e)  # the library's message, not "[Errno 2] ..."


def test03_a_missing_file_keeps_the_command_lines_message(cli, tmp_path):
    missing = tmp_path / "missing.obj"
    with pytest.raises(FileNotFoundError) as scene:
        toonkit.Scene.load(missing)
    style_path = write_json(tmp_path / "flat.json", FLAT)
    assert str(scene.value) == cli_error(cli("render", missing, "--style", style_path, "-o", tmp_path / "x.png"))
    with pytest.raises(FileNotFoundError) as style:
        toonkit.Style.load(tmp_path / "missing.json")
    run = cli("render", "--style", tmp_path / "missing.json", "-o", tmp_path / "x.png")
    assert str(style.value) == cli_error(run)


def test04_a_file_that_is_there_but_wrong_is_not_a_file_not_found_error(tmp_path):
    broken = tmp_path / "broken.gltf"
    broken.write_text("not json")
    with pytest.raises(toonkit.Error) as info:
        toonkit.Scene.load(broken)
    assert not isinstance(info.value, FileNotFoundError) and str(broken) in str(info.value)
    with pytest.raises(toonkit.Error) as info:
        toonkit.Style.load(tmp_path)  # a folder
    assert not isinstance(info.value, FileNotFoundError)


# -- vectors ------------------------------------------------------------------

VECTORS = [("cameras", "position", 3), ("cameras", "forward", 3), ("lights", "color", 3), ("lights", "position", 3),
           ("lights", "direction", 3), ("materials", "base_color", 4), ("materials", "specular_color", 3)]


@pytest.mark.parametrize("part, name, size", VECTORS, ids=[f"{p}.{n}" for p, n, _ in VECTORS])
def test05_vectors_are_read_only_float32_arrays(teapot, part, name, size):
    v = getattr(getattr(teapot, part)[0], name)
    assert isinstance(v, np.ndarray) and v.dtype == np.float32 and v.shape == (size,)
    assert not v.flags.writeable  # an edit that would go nowhere is an error instead
    with pytest.raises(ValueError, match="read-only"):
        v[0] = 0.5
    assert np.allclose(v * 1.5, [x * 1.5 for x in v.tolist()])  # arithmetic works
    assert getattr(getattr(teapot, part)[0], name) is not v  # a new array at each read


def test06_vector_arithmetic_moves_the_camera(teapot):
    cam = teapot.cameras[0]
    start = cam.position
    cam.position = cam.position * 1.3  # the example
    assert np.allclose(cam.position, start * 1.3)
    cam.position = cam.position + np.array([0.0, 1.0, 0.0])
    assert np.allclose(cam.position, start * 1.3 + [0.0, 1.0, 0.0])
    lo, hi = teapot.bounds()
    assert isinstance(lo, np.ndarray) and np.all(lo < hi)
    assert isinstance(toonkit.Style().background, np.ndarray)


@pytest.mark.parametrize("value", [
    [1, 2, 30], (1.0, 2.0, 30.0), np.array([1, 2, 30], np.int64), np.array([1.0, 2.0, 30.0], np.float64),
    np.array([1.0, 9.0, 2.0, 9.0, 30.0, 9.0])[::2],  # non-contiguous
])
def test07_vectors_are_set_from_any_array_like(teapot, value):
    teapot.cameras[0].position = value
    assert np.array_equal(teapot.cameras[0].position, [1.0, 2.0, 30.0])
    teapot.lights[0].color = value
    assert np.array_equal(teapot.lights[0].color, [1.0, 2.0, 30.0])
    teapot.lights[0].direction = value
    assert np.allclose(teapot.lights[0].direction, np.array([1.0, 2.0, 30.0]) / np.linalg.norm([1.0, 2.0, 30.0]))


@pytest.mark.parametrize("value", [[0.5, 0.25, 1], np.array([0.5, 0.25, 1.0, 1.0]), np.array([128, 64, 255]) / 255])
def test08_base_color_is_set_from_3_or_4_numbers(teapot, value):
    teapot.materials[0].base_color = value
    assert np.allclose(teapot.materials[0].base_color, list(np.asarray(value, np.float32)[:3]) + [1.0])


@pytest.mark.parametrize("value, message", [
    (np.zeros((1, 3)), r"expected 3 numbers, got a float64 array of shape \(1, 3\)"),
    (["a", "b", "c"], "expected 3 numbers, got a list"),
    ([1.0, 2.0], r"expected 3 numbers, got a list of shape \(2,\)"),
    ([1.0, float("inf"), 2.0], "finite"),
])
def test09_a_wrong_vector_is_a_value_error(teapot, value, message):
    with pytest.raises(ValueError, match=message):
        teapot.cameras[0].position = value


# -- arrays coming in ---------------------------------------------------------

def test10_add_texture_converts_any_array_like():
    scene = toonkit.Scene.load(DATA_DIR / "scene.gltf")
    pixels = np.random.default_rng(1).random((4, 6, 3)).astype(np.float32)

    def added(pixels):
        index = scene.add_texture(pixels)
        return scene.textures[index].rgba

    reference = added(pixels)
    assert np.array_equal(reference[..., :3], pixels) and np.all(reference[..., 3] == 1.0)
    for other in (pixels.astype(np.float64), np.asfortranarray(pixels), pixels.tolist(),
                  np.repeat(pixels, 2, axis=1)[:, ::2]):  # a strided view
        assert np.array_equal(added(other), reference)
    ones = added(np.ones((2, 2, 4), np.uint8))
    assert ones.dtype == np.float32 and np.all(ones == 1.0)


def test11_matrices_and_vectors_convert_alike(teapot):
    cam = teapot.cameras[0]
    m = cam.camera_to_world
    cam.camera_to_world = m.astype(np.float64).tolist()  # a list of lists, as before
    assert np.array_equal(cam.camera_to_world, m)
    cam.camera_to_world = np.asfortranarray(m)
    assert np.array_equal(cam.camera_to_world, m)


@pytest.mark.parametrize("convert", [
    lambda a: a.astype(np.float64), np.asfortranarray, lambda a: a.tolist(), lambda a: a > 0.5,
], ids=["float64", "fortran", "list", "bool"])
def test12_a_plugin_may_return_any_array_of_numbers(teapot, convert):
    name = fresh("converted")
    pattern = (np.arange(W * H, dtype=np.float32).reshape(H, W) % 7 == 0).astype(np.float32)
    toonkit.register_edge(name, reads=["Z"], fn=lambda ch, p: convert(pattern))
    frame = toonkit.render(teapot, {"shader": {"plugin": "flat"}, "edges": [{"plugin": name}]}, width=W, height=H)
    assert np.array_equal(frame.aov(f"edges.0_{name}"), pattern)


# -- registering again --------------------------------------------------------

def test13_registering_a_python_name_again_replaces_it_with_a_warning(teapot):
    name = fresh("cell")
    toonkit.register_edge(name, reads=["Z"], fn=lambda ch, p: np.zeros_like(ch["Z"]), doc="first")
    style = toonkit.Style({"shader": {"plugin": "flat"}, "edges": [{"plugin": name}]})  # made before
    with pytest.warns(RuntimeWarning, match=f"plugin '{name}': replaces the edge plugin registered before") as record:
        info = toonkit.register_edge(name, reads=["Z"], fn=lambda ch, p: np.ones_like(ch["Z"]), doc="second")
    assert record[0].filename == __file__  # points at the caller's line
    assert info.doc == "second" and toonkit.plugin(name).doc == "second"
    assert [p.name for p in toonkit.plugins()].count(name) == 1
    frame = toonkit.render(teapot, style, width=W, height=H)
    covered = frame.aov("A") == 1.0
    assert np.all(frame.aov(f"edges.0_{name}")[covered] == 1.0)  # the new function ran
    # A shader may take the name over too: it is the same Python name.
    with pytest.warns(RuntimeWarning):
        assert toonkit.register_shader(name, reads=["A"], fn=lambda ch, p: None).kind == "shader"


def test14_a_cpp_plugins_name_stays_protected():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "replaces" warning either
        for name in ("sobel", "toon"):
            with pytest.raises(toonkit.Error, match=f"two plugins named '{name}': .*toonkit_{name}.so and <python>"):
                toonkit.register_edge(name, reads=["Z"], fn=lambda ch, p: None)
    assert toonkit.plugin("sobel").path.endswith("toonkit_sobel.so")


# -- stats, PluginInfo --------------------------------------------------------

def test15_stats_are_parsed_once(teapot):
    frame = toonkit.render(teapot, FLAT, width=W, height=H)
    first = frame.stats
    assert frame.stats is first  # not parsed again at each read
    assert set(first) == {"stage_ms", "counters", "values", "skips", "graph"}
    assert toonkit.render(teapot, FLAT, width=W, height=H).stats is not first  # one per frame


def test16_plugin_info_is_a_class_with_attributes():
    info = toonkit.plugin("sobel")
    assert type(info) is toonkit.PluginInfo and not isinstance(info, dict)
    assert dataclasses.is_dataclass(info)
    assert info.name == "sobel" and info.kind == "edge" and info.output == "image" and info.tiled is True
    assert isinstance(info.parameters, tuple) and all(isinstance(p, toonkit.ParamInfo) for p in info.parameters)
    size = info.parameter("size")
    assert (size.type, size.default, size.choices, size.required) == ("int choice", 3, (3, 5), False)
    with pytest.raises(KeyError, match="parameters: size, source"):
        info.parameter("nope")
    with pytest.raises(dataclasses.FrozenInstanceError):
        info.name = "other"
    with pytest.raises(TypeError):
        info["name"]
    assert toonkit.plugin("toon").output is None and "output" not in toonkit.plugin("toon").to_dict()
    d = info.to_dict()
    assert d["name"] == "sobel" and d["parameters"][0]["choices"] == [3, 5]
    assert toonkit.PluginInfo._from_dict(d) == info


# -- render with a dict, display pixels (issue 28) ----------------------------

def test17_render_takes_a_style_dict(teapot):
    spec = {"shader": {"plugin": "toon", "ramp": [[0.0, 0.3], [0.5, 1.0]]},
            "edges": [{"plugin": "sobel", "source": "Nv"}]}
    by_dict = toonkit.render(teapot, spec, width=W, height=H).image
    assert np.array_equal(by_dict, toonkit.render(teapot, toonkit.Style(spec), width=W, height=H).image)
    with pytest.raises(toonkit.Error) as from_render:
        toonkit.render(teapot, {"edges": [{"plugin": "contuor"}]}, width=W, height=H)
    with pytest.raises(toonkit.Error) as from_style:
        toonkit.Style({"edges": [{"plugin": "contuor"}]})
    assert str(from_render.value) == str(from_style.value)
    with pytest.raises(TypeError, match="render: style: expected a toonkit.Style, a dict .*, got a str"):
        toonkit.render(teapot, "style.json")
    frames = list(toonkit.render_sequence(teapot, spec, [1, 2], width=W, height=H))
    assert np.array_equal(frames[0].image, by_dict)


def test18_to_srgb8_gives_the_pngs_codes(teapot, tmp_path):
    import OpenImageIO as oiio
    frame = toonkit.render(teapot, width=W, height=H, ssaa=2)  # the default style: soft edges, all codes
    pixels = frame.to_srgb8()
    assert pixels.dtype == np.uint8 and pixels.shape == (H, W, 4) and pixels.flags.writeable
    frame.write(tmp_path / "f.png")
    written = oiio.ImageBuf(str(tmp_path / "f.png")).get_pixels(oiio.UINT8)
    assert np.array_equal(pixels, written)
    assert len(np.unique(pixels[..., :3])) > 20  # more than black and white to agree on
    assert np.array_equal(frame.to_srgb8(alpha=False), written[..., :3])
    # Linear 0.5 is sRGB code 188, not 128: the image is linear, these are not.
    frame.image[...] = 0.5
    assert np.all(frame.to_srgb8()[..., :3] == 188) and np.all(frame.to_srgb8()[..., 3] == 128)  # alpha is linear


def test19_to_srgb8_of_a_signed_fill_is_the_pngs_too(teapot, tmp_path):
    import OpenImageIO as oiio
    frame = toonkit.render(teapot, {"shader": {"plugin": "normal_map"}, "edges": []}, width=W, height=H)
    assert frame.signed_fill and frame.image.min() < 0.0
    frame.write(tmp_path / "n.png")
    assert np.array_equal(frame.to_srgb8(), oiio.ImageBuf(str(tmp_path / "n.png")).get_pixels(oiio.UINT8))

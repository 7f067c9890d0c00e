"""render() and Frame: numpy views without copies, channels, statistics,
writing, and errors with the command line's text."""

import gc
import json

import numpy as np
import pytest

import toonkit
from conftest import cli_error, write_json

W, H = 80, 60
STYLE = {
    "shader": {"plugin": "toon", "ramp": [[0.0, 0.3], [0.35, 0.6], [0.75, 1.0]]},
    "edges": [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
              {"plugin": "contour", "source": "Z", "kp": 0.2}],
    "lines": {"color": [0, 0, 0], "width": 1.0},
}


@pytest.fixture
def frame(teapot):
    return toonkit.render(teapot, toonkit.Style(STYLE), width=W, height=H)


def test01_image_is_a_view_of_the_frame(frame):
    image = frame.image
    assert image.shape == (H, W, 4) and image.dtype == np.float32
    assert image.flags.c_contiguous and image.flags.writeable
    assert np.shares_memory(image, frame.image)  # two reads, one buffer
    image[0, 0] = (0.25, 0.5, 0.75, 1.0)
    assert np.array_equal(frame.image[0, 0], [0.25, 0.5, 0.75, 1.0])


def test02_views_outlive_the_frame(teapot, frame):
    image, depth = frame.image, frame.aov("Z")
    saved_image, saved_depth = image.copy(), depth.copy()
    del frame
    gc.collect()
    # A frame of the same size, another view: buffers given back to the pool
    # too early (while a view still holds them) would be reused, and written
    # over, by this render.
    teapot.cameras[0].position = teapot.cameras[0].position * 1.5
    other = toonkit.render(teapot, toonkit.Style(STYLE), width=W, height=H)
    assert not np.array_equal(other.image, saved_image)
    assert np.array_equal(image, saved_image) and np.array_equal(depth, saved_depth)


def test03_aovs_are_views(frame):
    z = frame.aov("Z")
    assert z.shape == (H, W) and z.dtype == np.float32
    assert np.shares_memory(z, frame.aov("Z")) and np.shares_memory(z, frame.aovs["Z"])
    covered = frame.aov("A") == 1.0
    assert np.all(np.isinf(z[frame.aov("A") == 0.0])) and np.all(np.isfinite(z[covered]))
    z[0, 0] = 42.0
    assert frame.aov("Z")[0, 0] == 42.0


def test04_channels_follow_what_the_style_reads(teapot, frame):
    # sobel on Nv reads Nv and Z, contour on Z reads Z, toon reads N and
    # albedo; A always comes. Nothing reads uv: it is not rasterized.
    assert {"A", "Z", "Nv.X", "Nv.Y", "Nv.Z", "N.X", "edges.0_sobel", "edges.1_contour"} <= set(frame.channels)
    assert "uv.U" not in frame.channels
    assert {"what": "raster: uv", "why": "no active plugin or output reads it"} in frame.stats["skips"]
    some = toonkit.render(teapot, toonkit.Style(STYLE), width=W, height=H, aovs=["uv"])
    assert {"uv.U", "uv.V"} <= set(some.channels)
    # Every group a still has: motion comes with a shot (render_sequence).
    every = toonkit.render(teapot, toonkit.Style(STYLE), width=W, height=H, aovs=True)
    for group in toonkit.channel_groups():
        assert (set(toonkit.channels_of(group)) <= set(every.channels)) == (group != "motion"), group


def test05_unknown_channel_is_a_key_error(frame):
    with pytest.raises(KeyError, match="no channel 'nope'.*channels: A, "):
        frame.aov("nope")
    with pytest.raises(KeyError, match="'Nv' is a group; its channels are Nv.X Nv.Y Nv.Z"):
        frame.aov("Nv")


def test06_repr_and_size(frame):
    assert frame.width == W and frame.height == H
    text = repr(frame)
    assert text.startswith(f"<toonkit.Frame {W}x{H}, channels: A, ") and text.endswith(" ms>")


def test07_stats_are_the_command_lines(cli, teapot, tmp_path):
    frame = toonkit.render(teapot, toonkit.Style(STYLE), width=W, height=H)
    stats = frame.stats
    assert set(stats) == {"stage_ms", "counters", "values", "skips", "graph"}
    assert {"raster", "shade", "edges", "composite"} <= set(stats["stage_ms"])
    style_path = write_json(tmp_path / "style.json", STYLE)
    run = cli("render", "--style", style_path, "--width", W, "--height", H, "-o", tmp_path / "cli.png",
              "--stats-json", check=True)
    from_cli = json.loads(run.stdout)
    assert stats["counters"] == from_cli["counters"]
    # The command line, without --aovs, also skips filtering the G-buffer down.
    assert stats["skips"] + [{"what": "resolve", "why": "no AOV output asked for"}] == from_cli["skips"]
    assert stats["graph"] == from_cli["graph"]
    assert stats["counters"]["pixels_covered"] == int(np.count_nonzero(frame.aov("A")))


def test08_written_image_is_the_command_lines(cli, teapot, tmp_path):
    import OpenImageIO as oiio
    frame = toonkit.render(teapot, toonkit.Style(STYLE), width=W, height=H)
    frame.write(tmp_path / "py.png")
    style_path = write_json(tmp_path / "style.json", STYLE)
    cli("render", "--style", style_path, "--width", W, "--height", H, "-o", tmp_path / "cli.png", check=True)
    ours = oiio.ImageBuf(str(tmp_path / "py.png")).get_pixels(oiio.UINT8)
    theirs = oiio.ImageBuf(str(tmp_path / "cli.png")).get_pixels(oiio.UINT8)
    assert ours.shape == (H, W, 4) and np.array_equal(ours, theirs)


def test09_writing_through_the_view_reaches_the_file(frame, tmp_path):
    import OpenImageIO as oiio
    frame.image[...] = 0.5
    frame.write(tmp_path / "half.exr")
    pixels = oiio.ImageBuf(str(tmp_path / "half.exr")).get_pixels(oiio.FLOAT)
    assert np.all(pixels == 0.5)


def test10_write_aovs(teapot, tmp_path):
    import OpenImageIO as oiio
    frame = toonkit.render(teapot, toonkit.Style(STYLE), width=W, height=H, aovs=True)
    frame.write_aovs(tmp_path / "all.exr")
    spec = oiio.ImageInput.open(str(tmp_path / "all.exr")).spec()
    # (OpenEXR stores channels sorted by name, whatever order they are given in;
    # a multi-letter last token such as id.object is stored as id.object.V,
    # which Blender's reader needs, and read back without it.)
    stored = [n[:-2] if n.count(".") == 2 and n.endswith(".V") else n for n in spec.channelnames]
    assert sorted(stored) == sorted(frame.channels)
    assert "id.object.V" in spec.channelnames
    frame.write_aovs(tmp_path / "two.exr", channels=["Z", "A"])
    buf = oiio.ImageBuf(str(tmp_path / "two.exr"))
    names = list(buf.spec().channelnames)
    assert sorted(names) == ["A", "Z"]
    pixels = buf.get_pixels(oiio.FLOAT)
    assert np.array_equal(pixels[:, :, names.index("A")], frame.aov("A"))
    assert np.array_equal(pixels[:, :, names.index("Z")], frame.aov("Z"))
    with pytest.raises(KeyError, match="no channel 'nope'"):
        frame.write_aovs(tmp_path / "bad.exr", channels=["nope"])
    with pytest.raises(ValueError, match="bits"):
        frame.write(tmp_path / "x.png", bits=12)


@pytest.mark.parametrize("options", [dict(width=0), dict(ssaa=9), dict(threads=-1), dict(width=40000, height=10)])
def test11_bad_options_have_the_command_lines_message(cli, teapot, tmp_path, options):
    args = dict(width=W, height=H)
    args.update(options)
    with pytest.raises(toonkit.Error) as info:
        toonkit.render(teapot, toonkit.Style(STYLE), **args)
    style_path = write_json(tmp_path / "style.json", STYLE)
    cli_args = [item for key, value in args.items() for item in (f"--{key}", value)]
    run = cli("render", "--style", style_path, "-o", tmp_path / "x.png", *cli_args)
    assert str(info.value) == cli_error(run)
    assert str(info.value).startswith("render options: ")


def test12_bad_aovs_argument(teapot):
    with pytest.raises(toonkit.Error, match="unknown channel group 'normals'"):
        toonkit.render(teapot, toonkit.Style(STYLE), width=W, height=H, aovs=["normals"])
    with pytest.raises(ValueError, match="aovs"):
        toonkit.render(teapot, toonkit.Style(STYLE), width=W, height=H, aovs="N")


def test13_supersampling_keeps_the_output_size(teapot):
    frame = toonkit.render(teapot, toonkit.Style(STYLE), width=W, height=H, ssaa=2)
    assert frame.image.shape == (H, W, 4) and frame.aov("Z").shape == (H, W)
    a = frame.aov("A")
    assert np.any((a > 0.0) & (a < 1.0))  # fractional coverage on the silhouette


def test14_help_is_useful():
    doc = toonkit.render.__doc__
    assert "render(scene, style=None, width=640, height=480, ssaa=1, camera=None, threads=0" in doc
    for word in ("ssaa", "camera", "threads", "GIL", "toonkit.Error", "PluginError"):
        assert word in doc
    for obj in (toonkit.Scene, toonkit.Scene.load, toonkit.Scene.teapot, toonkit.Style, toonkit.Style.load,
                toonkit.Frame, toonkit.Frame.aov, toonkit.Frame.write, toonkit.Frame.write_aovs, toonkit.Camera,
                toonkit.Camera.look_at, toonkit.Light, toonkit.Material, toonkit.Mesh, toonkit.Texture,
                toonkit.plugins, toonkit.load_plugin, toonkit.register_edge, toonkit.register_shader,
                toonkit.compare, toonkit.Error, toonkit.PluginError, toonkit.channel_groups, toonkit.PluginInfo):
        assert obj.__doc__ and len(obj.__doc__.strip()) > 20, obj
    for prop in ("image", "stats", "channels", "lines"):
        assert getattr(toonkit.Frame, prop).__doc__


@pytest.mark.parametrize("options, message", [(dict(bits=12), "bits: 12 must be 8 or 16"),
                                              (dict(png_compression=10), "png_compression: 10 must be in 0..9"),
                                              (dict(jpeg_quality=0), "jpeg_quality: 0 must be in 1..100")])
def test15_bad_write_options_are_value_errors_with_the_librarys_message(frame, tmp_path, options, message):
    with pytest.raises(ValueError, match=message):
        frame.write(tmp_path / "x.png", **options)
    assert list(tmp_path.iterdir()) == []

"""The `toonkit` command: its default output, its bad-input messages and exit
codes, and that a failed run leaves no file behind."""

import json
import os
import pathlib
import re
import subprocess

import numpy as np
import OpenImageIO as oiio
import pytest

from conftest import DATA_DIR


def read_rgba(path):
    buf = oiio.ImageBuf(str(path))
    assert not buf.has_error, buf.geterror()
    return buf.get_pixels(oiio.FLOAT)


def test01_no_arguments_renders_the_cel_shaded_teapot(cli, tmp_path):
    out = tmp_path / "toonkit.png"
    result = cli("render", "-o", out, "--width", 320, "--height", 240)
    assert result.returncode == 0, result.stderr
    px = read_rgba(out)
    assert px.shape == (240, 320, 4)
    covered = px[..., 3] > 0.99
    background = np.all(px[..., :3] > 0.99, axis=2)
    dark = np.max(px[..., :3], axis=2) < 0.1
    assert covered.mean() > 0.1                     # the teapot fills a good part of the frame
    assert background.mean() > 0.3                  # on the style's white background
    assert dark.sum() > 300                         # with outlines
    # The fill is banded: on covered, non-line pixels only a few distinct
    # colours (the ramp's steps times one glaze, plus the white highlight).
    fill = px[covered & ~dark][:, :3]
    levels = np.unique(np.round(fill * 255).astype(int), axis=0)
    counts = [(np.all(np.round(fill * 255).astype(int) == lv, axis=1)).sum() for lv in levels]
    major = sum(1 for c in counts if c > 0.02 * len(fill))
    assert 3 <= major <= 5, levels


@pytest.mark.parametrize(
    "args, message",
    [
        (["render", "/no/such/scene.gltf"], "/no/such/scene.gltf"),
        (["render", "--width", "0"], "render options: image size 0x480 must be positive"),
        (["render", "--width", "40000"], "exceeds the largest side"),
        (["render", "--ssaa", "9"], "render options: ssaa 9 must be in [1, 8]"),
        (["render", "--camera", "nope"], "<teapot>: no camera named 'nope'"),
        (["render", "--style", "/no/such/style.json"], "/no/such/style.json: cannot open style file"),
        (["render", str(DATA_DIR / "scene.unknown")], "scene.unknown"),
        (["render", "--png-compression", "10"], "--png-compression: 10 must be in 0..9"),
        (["render", "--png-bits", "12"], "--png-bits: 12 must be 8 or 16"),
    ],
)
def test02_bad_input_is_one_line_naming_the_file_and_exit_1(cli, tmp_path, args, message):
    out = tmp_path / "out.png"
    result = cli(*args, "-o", out)
    assert result.returncode == 1, (result.returncode, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("toonkit: ")
    assert message in lines[0], lines[0]
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []           # no temporary file left either


def test03_a_style_error_names_the_json_path(cli, tmp_path):
    style = tmp_path / "style.json"
    style.write_text(json.dumps({"edges": [{"plugin": "contour", "kp": 0}]}))
    result = cli("render", "--style", style, "-o", tmp_path / "out.png")
    assert result.returncode == 1
    assert result.stderr.strip() == f"toonkit: {style}: edges[0].kp: 0 is out of range (0, 1]"


def test04_a_gltf_scene_with_nothing_to_draw_renders_its_background_with_a_warning(cli, tmp_path):
    # A shot can have empty frames (issue 24); a bare mesh without a triangle
    # stays an error (Ply and Scene tests).
    scene = tmp_path / "empty.gltf"
    scene.write_text(json.dumps({"asset": {"version": "2.0"}, "scenes": [{"nodes": []}], "scene": 0}))
    result = cli("render", scene, "-o", tmp_path / "out.png", "--width", 64, "--height", 48)
    assert result.returncode == 0, result.stderr
    assert result.stderr == (f"toonkit: warning: {scene}: nothing to draw: the scene has no meshes; "
                             "rendering the background\n")
    px = read_rgba(tmp_path / "out.png")
    assert np.all(px == 1.0)  # the default style's white background, opaque


def test05_an_output_naming_an_input_is_refused_and_the_input_kept(cli, tmp_path):
    style = tmp_path / "style.json"
    text = json.dumps({"shader": {"plugin": "flat"}})
    style.write_text(text)
    result = cli("render", "--style", style, "-o", style)
    assert result.returncode == 1
    assert "style.json" in result.stderr
    assert style.read_text() == text


def test06_usage_errors_exit_2(cli):
    assert cli("render", "--no-such-flag").returncode == 2
    assert cli().returncode == 2


def test07_aovs_and_stats(cli, tmp_path):
    exr = tmp_path / "aovs.exr"
    result = cli("render", "-o", tmp_path / "out.png", "--aovs", exr, "--width", 64, "--height", 48,
                 "--stats-json")
    assert result.returncode == 0, result.stderr
    stats = json.loads(result.stdout)
    assert set(stats["stage_ms"]) >= {"load", "raster", "shade", "edges", "composite", "write"}
    spec = oiio.ImageInput.open(str(exr)).spec()
    names = set(spec.channelnames)
    # Multi-letter last tokens carry Blender's ".V" channel token in the file.
    assert {"Z", "N.X", "N.Y", "N.Z", "Nv.X", "albedo.R", "uv.U", "id.object.V", "id.material.V", "A"} <= names
    assert any(n.startswith("edges.") and n.endswith(".V") for n in names)


def loaded_libraries(*args):
    """The shared libraries a run of the command loads (glibc's LD_DEBUG=files)."""
    from conftest import _cli_path
    env = dict(os.environ, LD_DEBUG="files")
    result = subprocess.run([str(_cli_path()), *map(str, args)], capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stderr
    return set(re.findall(r"file=(\S+)\s+\[\d+\];\s+(?:needed|dynamically loaded)", result.stderr))


def test08_openimageio_is_loaded_only_by_what_needs_it(cli, tmp_path):
    # Debian's OpenImageIO brings some 250 libraries, about 0.5 s of CPU to
    # load (core/src/io/oiio_module.h): listing plugins or writing EXR or PNG
    # (OpenEXR and libpng) must not pay for it; a JPEG is written through it.
    def oiio_loaded(libraries):
        return any("libOpenImageIO.so" in name for name in libraries)
    assert not oiio_loaded(loaded_libraries("plugins"))
    exr_only = loaded_libraries("render", "-o", tmp_path / "out.exr", "--aovs", tmp_path / "aovs.exr",
                                "--width", 32, "--height", 24)
    assert not oiio_loaded(exr_only)
    assert any("libOpenEXR" in name for name in exr_only)
    png = loaded_libraries("render", "-o", tmp_path / "out.png", "--width", 32, "--height", 24)
    assert not oiio_loaded(png)
    assert any("libpng" in name for name in png)
    assert oiio_loaded(loaded_libraries("render", "-o", tmp_path / "out.jpg", "--width", 32, "--height", 24))
    assert read_rgba(tmp_path / "out.exr").shape == (24, 32, 4)
    assert read_rgba(tmp_path / "out.png").shape == (24, 32, 4)


def test10_png_compression_trades_size_for_time_and_keeps_the_pixels(cli, tmp_path):
    sizes = {}
    for level in (0, 2, 9):
        out = tmp_path / f"level{level}.png"
        cli("render", "--width", 160, "--height", 120, "--png-compression", level, "-o", out, check=True)
        sizes[level] = out.stat().st_size
    assert sizes[0] > sizes[2] > sizes[9], sizes
    pixels = [read_rgba(tmp_path / f"level{level}.png") for level in (0, 2, 9)]
    assert all(np.array_equal(pixels[0], p) for p in pixels[1:])


def test09_a_relative_ramp_texture_is_read_from_the_style_files_folder(cli, tmp_path):
    # The command runs in the test's working directory, not the style's
    # folder: the texture is found only if it is resolved against the style.
    look = tmp_path / "look"
    look.mkdir()
    ramp = oiio.ImageBuf(oiio.ImageSpec(2, 1, 1, oiio.UINT8))
    oiio.ImageBufAlgo.fill(ramp, [1.0])
    assert ramp.write(str(look / "ramp.png")), ramp.geterror()
    (look / "style.json").write_text(json.dumps({"shader": {"plugin": "toon", "ramp_texture": "ramp.png"}}))
    out = tmp_path / "out.png"
    result = cli("render", "--style", look / "style.json", "-o", out, "--width", 64, "--height", 48)
    assert result.returncode == 0, result.stderr
    assert out.exists()
    # A missing one is named where it was looked for.
    (look / "missing.json").write_text(json.dumps({"shader": {"plugin": "toon", "ramp_texture": "nope.png"}}))
    result = cli("render", "--style", look / "missing.json", "-o", out, "--width", 64, "--height", 48)
    assert result.returncode == 1
    assert str(look / "nope.png") in result.stderr, result.stderr

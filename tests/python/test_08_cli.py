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

from conftest import DATA_DIR, cli_error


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
    # colours (the ramp's steps times one glaze; the default style has no highlight).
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
    # ... under its JSON path, as the parser names what it refuses (issue 28).
    assert result.stderr.startswith(f"toonkit: {look / 'missing.json'}: shader.ramp_texture: {look / 'nope.png'}: "), \
        result.stderr


def run_in(folder, *args):
    """The command run in `folder` (its default output lands there)."""
    from conftest import _cli_path
    return subprocess.run([str(_cli_path()), *map(str, args)], capture_output=True, text=True, cwd=folder)


def test11_aovs_or_svg_alone_write_only_those(cli, tmp_path):
    # Issue 28: -o is optional when --aovs or --svg is given, instead of
    # -o /dev/null being refused (after the render).
    result = run_in(tmp_path, "render", "--aovs", "only.exr", "--width", 32, "--height", 24)
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["only.exr"]
    style = tmp_path / "lines.json"
    style.write_text(json.dumps({"edges": [{"plugin": "silhouette"}]}))
    result = run_in(tmp_path, "render", "--style", style, "--svg", "only.svg", "--width", 32, "--height", 24)
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lines.json", "only.exr", "only.svg"]
    # Without any, the image is toonkit.png as before.
    assert run_in(tmp_path, "render", "--width", 32, "--height", 24).returncode == 0
    assert (tmp_path / "toonkit.png").exists()
    # A device is still no image, and says what to do, before any work.
    result = cli("render", "-o", "/dev/null", "--aovs", tmp_path / "x.exr", "--stats")
    assert result.returncode == 1
    assert result.stderr == ("toonkit: -o /dev/null: not a regular file (each output is written beside its target "
                             "and renamed into place); to write only --aovs or --svg, leave -o out\n")
    assert result.stdout == "" and not (tmp_path / "x.exr").exists()


def test12_aovs_carry_a_mask_for_every_detector_numbered_as_the_style_numbers_them(cli, tmp_path):
    # Issue 28: edges[2] in an error is edges.2_<plugin> in the file, and the
    # object-space detector has its lines' coverage as its mask.
    style = tmp_path / "style.json"
    style.write_text(json.dumps({"edges": [{"plugin": "silhouette"}, {"plugin": "sobel", "source": "uv"},
                                           {"plugin": "contour", "source": "Z"}]}))
    exr = tmp_path / "aovs.exr"
    result = cli("render", "--style", style, "--aovs", exr, "-o", tmp_path / "image.png", "--width", 96, "--height", 72)
    assert result.returncode == 0, result.stderr
    spec = oiio.ImageInput.open(str(exr)).spec()
    masks = sorted(n for n in spec.channelnames if n.startswith("edges."))
    assert masks == ["edges.0_silhouette.V", "edges.1_sobel.V", "edges.2_contour.V"]
    planes = oiio.ImageBuf(str(exr)).get_pixels(oiio.FLOAT)
    mask = {n: planes[..., spec.channelnames.index(n)] for n in masks}
    assert not mask["edges.1_sobel.V"].any()                        # the teapot has no UVs: skipped, zeros
    silhouette = mask["edges.0_silhouette.V"]
    assert 0 < np.count_nonzero(silhouette > 0.5) < silhouette.size // 10
    # The silhouette's coverage is where the image's outline is dark.
    image = read_rgba(tmp_path / "image.png")
    assert np.all(image[silhouette > 0.99][:, :3].max(axis=1) < 0.1)
    # compare reads every mask as line pixels: the image's own lines match.
    lines = json.loads(cli("compare", exr, exr, "--mode", "lines", "--json", check=True).stdout)["metrics"]
    assert lines["our_line_pixels"] == np.count_nonzero(np.maximum(silhouette, mask["edges.2_contour.V"]) > 0.5)


def test13_style_prints_the_default_style_nested_as_documented(cli, tmp_path):
    # Issue 28: `toonkit style --default`, every parameter filled in, with
    # groups as a style file writes them ({"specular": ...}, not "specular.power").
    result = cli("style", "--default")
    assert result.returncode == 0, result.stderr
    style = json.loads(result.stdout)
    assert list(style) == ["shader", "edges", "lines", "background"]
    assert style["shader"]["plugin"] == "toon" and style["shader"]["specular"] is False
    assert [e["plugin"] for e in style["edges"]] == ["sobel", "contour"]
    assert not [k for k in style["shader"] if "." in k]
    assert cli("style").stdout == result.stdout
    # It is a style file: rendering it is rendering the default.
    path = tmp_path / "default.json"
    path.write_text(result.stdout)
    assert cli("style", path).stdout == result.stdout
    for args, name in (([], "a.png"), (["--style", path], "b.png")):
        assert cli("render", *args, "-o", tmp_path / name, "--width", 64, "--height", 48).returncode == 0
    assert np.array_equal(read_rgba(tmp_path / "a.png"), read_rgba(tmp_path / "b.png"))
    # A group turned on is an object of its values.
    path.write_text(json.dumps({"shader": {"plugin": "toon", "specular": {"power": 12}}}))
    assert json.loads(cli("style", path).stdout)["shader"]["specular"] == {"power": 12.0, "threshold": 0.9, "toward": "eye"}


def test14_one_style_default_for_the_highlight(cli, tmp_path):
    # Issue 28: the default style had the highlight and {"plugin": "toon"}
    # had not; both are toon's table now: off.
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps({"shader": {"plugin": "toon"},
                                "edges": [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": "auto"},
                                          {"plugin": "contour", "source": "Z", "kp": 0.2}],
                                "lines": {"width": 1.5}}))
    for args, name in (([], "default"), (["--style", bare], "bare")):
        result = cli("render", *args, "-o", tmp_path / f"{name}.png", "--width", 96, "--height", 72, "--stats-json")
        assert result.returncode == 0, result.stderr
        assert "toon.highlight_pixels" not in json.loads(result.stdout)["counters"]
    assert np.array_equal(read_rgba(tmp_path / "default.png"), read_rgba(tmp_path / "bare.png"))


def test15_every_problem_of_a_style_at_once_with_sobels_size(cli, tmp_path):
    # Issue 28: sobel size 4 passed validation and failed in create(), so it
    # was missing from the list of all problems.
    style = tmp_path / "style.json"
    style.write_text(json.dumps({"shader": {"plugin": "flat", "specular": True},
                                 "edges": [{"plugin": "sobel", "size": 4}, {"plugin": "contuor"},
                                           {"plugin": "toon"}]}))
    result = cli("render", "--style", style, "-o", tmp_path / "out.png")
    assert result.returncode == 1
    assert cli_error(result).splitlines() == [
        f"{style}: shader: unknown key 'specular'; 'flat' takes no parameters",
        f"{style}: edges[0].size: 4 is not one of 3, 5",
        f"{style}: edges[1].plugin: unknown plugin 'contuor' (did you mean 'contour'?); known edge plugins: "
        "border, contour, crease, id_boundary, intersection, silhouette, sobel",
        f"{style}: edges[2].plugin: 'toon' is a shader plugin, expected an edge plugin",
    ]


def render_pair(cli, folder, camera_scale=1.0):
    """The default look of the sphere on a plane, with lines and without (its twin)."""
    scene = pathlib.Path(__file__).resolve().parents[2] / "reference" / "scenes" / "sphere_plane" / "scene.gltf"
    with_lines = folder / "with.png"
    twin = folder / "twin.png"
    no_lines = folder / "no_lines.json"
    no_lines.write_text(json.dumps({"edges": []}))
    for args, out in (([], with_lines), (["--style", no_lines], twin)):
        result = cli("render", scene, *args, "-o", out, "--width", 160, "--height", 120)
        assert result.returncode == 0, result.stderr
    return with_lines, twin


def test16_lines_mode_refuses_a_filled_render_and_measures_it_against_its_twin(cli, tmp_path):
    # Issue 28: two filled renders gave F1 0.28, the whole ground taken for
    # lines. Now they are refused, naming what lines mode expects, and the
    # render against its no-lines twin is measured by its lines alone.
    with_lines, twin = render_pair(cli, tmp_path)
    refused = cli("compare", with_lines, with_lines, "--mode", "lines")
    assert refused.returncode == 1
    assert refused.stderr.startswith(f"toonkit: {with_lines}: looks like a render with its fill, not lines: ")
    assert "--twin" in refused.stderr and len(refused.stderr.splitlines()) == 1
    same = json.loads(cli("compare", with_lines, with_lines, "--mode", "lines", "--twin", twin, "--reference-twin",
                          twin, "--json", check=True).stdout)
    assert same["twin"] == str(twin) and same["metrics"]["f1"] == 1.0
    # The twin's coverage is the lines alone: against the AOVs' masks of the
    # same render it matches.
    aovs = tmp_path / "aovs.exr"
    scene = pathlib.Path(__file__).resolve().parents[2] / "reference" / "scenes" / "sphere_plane" / "scene.gltf"
    assert cli("render", scene, "--aovs", aovs, "--width", 160, "--height", 120).returncode == 0
    measured = json.loads(cli("compare", with_lines, aovs, "--mode", "lines", "--twin", twin, "--json",
                              check=True).stdout)["metrics"]
    assert measured["f1"] > 0.95, measured
    assert 0 < measured["our_line_pixels"] < 0.1 * 160 * 120
    assert cli("compare", with_lines, twin, "--mode", "fill", "--twin", twin).returncode == 1


def test17_fill_reports_legend_what_was_measured(cli, tmp_path):
    # Issue 28: the legend promised "dark blue: not measured (near a line)"
    # on display images where every pixel was measured and none was blue.
    with_lines, twin = render_pair(cli, tmp_path)
    report = tmp_path / "report"
    assert cli("compare", with_lines, twin, "--mode", "fill", "--report", report).returncode == 0
    page = (report / "index.html").read_text()
    assert "every pixel was measured" in page and "dark blue" not in page
    difference = read_rgba(report / "difference.png")
    blue = (difference[..., 2] > difference[..., 0] + 0.05) & (difference[..., 2] > difference[..., 1] + 0.05)
    assert not blue.any()


def test18_the_report_shows_its_three_pictures_side_by_side_at_1200_px(cli, tmp_path):
    # Issue 28: at 1200 px the page stacked its pictures and the difference
    # was off screen. Three images of distinct colours, a headless Chromium
    # screenshot, and each picture found by its colour in its own third.
    import shutil
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium:
        pytest.skip("no chromium on PATH (Debian's chromium: scripts/setup.sh --references installs it)")
    colours = {"ours": (0.0, 0.0, 1.0), "reference": (0.0, 1.0, 0.0)}
    for name, rgb in colours.items():
        spec = oiio.ImageSpec(640, 480, 4, oiio.UINT8)
        buf = oiio.ImageBuf(spec)
        oiio.ImageBufAlgo.fill(buf, list(rgb) + [1.0])
        assert buf.write(str(tmp_path / f"{name}.png")), buf.geterror()
    report = tmp_path / "report"
    assert cli("compare", tmp_path / "ours.png", tmp_path / "reference.png", "--mode", "fill",
               "--report", report).returncode == 0
    shot = tmp_path / "shot.png"
    result = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                             f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}",
                             "--window-size=1200,900", (report / "index.html").as_uri()],
                            capture_output=True, text=True, timeout=120)
    assert shot.exists(), result.stderr
    pixels = read_rgba(shot)[..., :3]
    assert pixels.shape[:2] == (900, 1200)
    # Every pixel of the fill differs by far more than 16 levels: the
    # difference picture is its "band disagreement" red, (1, 0.3, 0.3).
    targets = {"ours": (0, 0, 1), "reference": (0, 1, 0), "difference": (1, 0.3, 0.3)}
    thirds = []
    for name, rgb in targets.items():
        found = np.all(np.abs(pixels - np.array(rgb, np.float32)) < 0.08, axis=-1)
        ys, xs = np.nonzero(found)
        assert xs.size > 100 * 100, f"{name}: hardly on screen ({xs.size} px)"
        thirds.append((name, xs.min(), xs.max(), ys.min(), ys.max()))
    for k, (name, x0, x1, y0, y1) in enumerate(thirds):
        assert 400 * k <= x0 and x1 < 400 * (k + 1), thirds
        assert y1 < 900, thirds

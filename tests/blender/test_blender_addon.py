"""The Blender add-on (blender/addons/toonkit_blender) in Blender 3.4, headless.

Run by ctest (label "blender"): /usr/bin/python3 -m pytest tests/blender with PYTHONPATH
=<build>/python and TOONKIT_CLI. make_blends.py builds the .blend files from the reference
scenes once per session; each test renders one with `blender -b FILE -f N` or `-a`, as a user
would, and reads what Blender wrote.
"""
import os
import pathlib
import shutil
import subprocess
import tempfile

import numpy as np
import pytest

import toonkit
from toonkit._toonkit import _read_image as read_image  # the planes compare() reads, by channel name

ROOT = pathlib.Path(__file__).resolve().parents[2]
ADDON_SCRIPTS = ROOT / "blender"              # holds addons/toonkit_blender: Blender's script layout
SCENES = ROOT / "reference" / "scenes"
BLENDER = shutil.which(os.environ.get("BLENDER", "blender"))
CLI = os.environ.get("TOONKIT_CLI") or str(pathlib.Path(toonkit.__file__).resolve().parents[2] / "bin" / "toonkit")

pytestmark = pytest.mark.skipif(BLENDER is None, reason="no blender on PATH (scripts/setup.sh --references)")


def blender(*args, check=True):
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(ADDON_SCRIPTS),
               PYTHONPATH=os.pathsep.join([str(pathlib.Path(toonkit.__file__).parents[1]),
                                           os.environ.get("PYTHONPATH", "")]))
    # --python-exit-code: a script's exception fails the run (Blender exits 0 otherwise)
    cmd = [BLENDER, "-b", "--factory-startup", "-noaudio", "--addons", "toonkit_blender", "--python-exit-code", "1",
           *map(str, args)]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    if check and done.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")
    return done


def toonkit_cli(*args):
    done = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done


@pytest.fixture(scope="session")
def blends():
    # in the build tree under ctest (pytest's own temporary folders are shared with every
    # other pytest run of the user, which may delete them meanwhile)
    build = os.environ.get("TOONKIT_BUILD_DIR")
    out = pathlib.Path(build) / "tests" / "blender" if build else pathlib.Path(tempfile.mkdtemp(prefix="toonkit_blender_"))
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    blender("--python", ROOT / "tests" / "blender" / "make_blends.py", "--", out)
    return out


@pytest.fixture(scope="session")
def still_frame(blends):
    """still.blend rendered once with the add-on from the repository's folder: its EXR."""
    blender(blends / "still.blend", "-f", 1)
    return blends / "still_0001.exr"


# The engine hands toonkit the scene in Blender's axes, from Blender's own matrices; `toonkit
# render` of the export reads the exporter's node quaternions in glTF's axes. The camera and
# light matrices then differ in the last bits (1e-8 in their entries, measured on occluders),
# which moves every anti-aliased line edge by some 1e-5 px: measured, the colour of 16793 of
# 307200 pixels (all along lines) differs by at most 7.4e-5 and depth by at most 8.9e-5
# relative (on the ground toward the horizon, where depth changes fastest across a pixel).
# The bounds are ten times those, far below one 8-bit code (1/255); a pixel in another band
# than toonkit's own render (a difference of 0.1 or more) is not allowed anywhere.
# Normals: 1070 pixels differ by more than 1e-6, 21 by more than 1e-4, at most 1.8e-3, all on
# the torus and the sphere, whose custom normals Blender stores per face corner (the export
# makes one glTF vertex of the corners it finds equal, the engine keeps every corner): the
# bound is 1e-2, the count beyond 1e-4 at most 0.01 % of the pixels.
COLOUR_TOLERANCE = 1e-3
DEPTH_TOLERANCE = 1e-3  # relative
NORMAL_TOLERANCE = 1e-2
NORMAL_CLOSE, NORMAL_FAR_SHARE = 1e-4, 1e-4


def assert_close(ours, theirs, tolerance, what):
    diff = np.abs(ours - theirs)
    assert diff.max() <= tolerance, f"{what}: {(diff > tolerance).sum()} pixels beyond {tolerance}, max {diff.max()}"


def image_size(settings_json):
    import json
    image = json.loads(settings_json.read_text())["image"]
    return image["width"], image["height"]


def layer(planes, pass_name, channels):
    """A render result pass from Blender's multilayer EXR (ViewLayer.<pass>.<channel>)."""
    return np.stack([planes[f"ViewLayer.{pass_name}.{c}"] for c in channels], axis=-1)


def test01_still_is_toonkit_render_of_the_gltf_export(blends, still_frame):
    ours = read_image(still_frame)
    settings = SCENES / "occluders"
    width, height = image_size(settings / "settings.json")
    toonkit_cli("render", blends / "still.gltf", "--style", settings / "style.json", "--width", width, "--height", height,
                "-o", blends / "gltf.exr", "--aovs", blends / "gltf_aovs.exr")
    ref = read_image(blends / "gltf.exr")
    rgba = layer(ours, "Combined", "RGBA")
    expected = np.stack([ref[c] for c in "RGBA"], axis=-1)
    assert rgba.shape == expected.shape == (height, width, 4)
    # the background is opaque white in the style: premultiplied and straight alpha are the same
    assert_close(rgba, expected, COLOUR_TOLERANCE, "colour")
    aovs = read_image(blends / "gltf_aovs.exr")
    depth = layer(ours, "Depth", "Z")[..., 0]
    background = ~np.isfinite(aovs["Z"])
    assert np.array_equal(depth == 1e10, background)
    assert_close(depth[~background] / aovs["Z"][~background], 1.0, DEPTH_TOLERANCE, "depth")
    # Normal: Blender's axes in the engine, glTF's in the export: Blender (x, y, z) = glTF (x, -z, y)
    normal = layer(ours, "Normal", "XYZ")
    exported = np.stack([aovs["N.X"], -aovs["N.Z"], aovs["N.Y"]], axis=-1)
    assert_close(normal, exported, NORMAL_TOLERANCE, "normal")
    assert (np.abs(normal - exported).max(axis=-1) > NORMAL_CLOSE).mean() <= NORMAL_FAR_SHARE
    lines = layer(ours, "Lines", "X")[..., 0]
    masks = [aovs[c] for c in aovs if c.startswith("edges.")]
    assert len(masks) == 3
    assert_close(lines, np.clip(np.maximum.reduce(masks), 0, 1), COLOUR_TOLERANCE, "lines")
    assert lines.max() > 0.99  # lines are drawn (1 px anti-aliased lines reach nearly full coverage)


def test08_the_render_panel_is_the_style_file_it_stands_for(blends):
    """The panel's ColorRamp read as steps (float32 positions back to the values typed), its
    detectors and line settings: the style the engine reads is, parsed by toonkit, the style
    file written by hand for the same settings (make_blends.py), and the file renders."""
    import json
    read = json.loads((blends / "panel_style_read.json").read_text())
    assert read["warnings"] == []
    assert read["style"] == toonkit.Style.load(blends / "panel_style.json").to_dict()
    blender(blends / "panel.blend", "-f", 1)
    ours = read_image(blends / "panel_0001.exr")
    background = [ours[f"ViewLayer.Combined.{c}"][0, 0] for c in "RGBA"]
    assert background == pytest.approx([0.9, 0.95, 1.0, 1.0], abs=1e-6)


def test11_freestyle_line_sets_map_to_toonkits_line_sets_and_say_what_they_leave_out(blends):
    import json
    mapping = json.loads((blends / "lines_mapping.json").read_text())
    ref = mapping["reference"]
    # settings.json's Freestyle: silhouette, border, crease at 134.43 degrees, visible, 1 px,
    # black, butt caps, chained (render_references.setup_freestyle)
    assert ref["edges"] == [{"plugin": "silhouette"}, {"plugin": "border", "materials": False},
                            {"plugin": "crease", "angle": 134.43}]
    assert ref["lines"] == [{"name": "reference",
                             "select": {"edge_types": ["silhouette", "border", "crease"], "visibility": "visible"},
                             "color": [0.0, 0.0, 0.0], "alpha": 1.0, "width": 1.0, "width_unit": "px",
                             "caps": "butt", "chain": True, "sampling": 10.0}]  # Blender's default Sampling
    assert ref["warnings"] == []
    extra = mapping["extra"]
    assert extra["edges"] == ref["edges"]  # the extra set's silhouette, border and crease are the same detectors
    assert extra["lines"][0] == ref["lines"][0]
    hidden = extra["lines"][1]
    assert hidden["name"] == "extra" and hidden["select"]["visibility"] == "hidden"
    assert hidden["width"] == 3.0
    # the Along Stroke thickness modifier, Freestyle's defaults (Mix, linear, 1 to 0... as set)
    (modifier,) = hidden["modifiers"]
    assert modifier["type"] == "thickness" and modifier["by"] == "along" and modifier["blend"] == "replace"
    assert extra["warnings"] == ["view layer 'ViewLayer': Freestyle: line set 'extra': edge types "
                                 "suggestive_contour, edge_mark are not drawn (toonkit has silhouette, border, "
                                 "crease and material boundary)"], extra["warnings"]
    # toonkit takes the mapped style as it is, and draws it: the hidden set adds lines
    style = {"edges": extra["edges"], "lines": extra["lines"]}
    teapot = toonkit.Scene.teapot()
    both = toonkit.render(teapot, style, width=160, height=120)
    visible = toonkit.render(teapot, dict(style, lines=extra["lines"][:1]), width=160, height=120)
    assert (both.image[..., :3] != visible.image[..., :3]).any()


def test13_a_styled_line_set_goes_round_through_freestyle_and_draws_as_freestyle_does(blends):
    """The references' "taper" style (an along-stroke thickness curve, 5 px, butt caps):
    render_references.py translates toonkit's line set into Freestyle's, the engine maps that
    back, and draws it against Freestyle's own render of it (reference/images/bunny/
    lines_taper.png) with the bounds of tests/render/bunny_lines_taper."""
    import json
    mapping = json.loads((blends / "styled_mapping.json").read_text())
    assert mapping["warnings"] == []
    # round trip: as toonkit reads them, the mapped line sets are the ones translated
    def as_read(line_sets):
        read = toonkit.Style({"edges": mapping["edges"], "lines": line_sets}).to_dict()["lines"]
        for s in read:
            s["select"]["edge_types"].sort()  # a selection, in no order
        return read
    assert as_read(mapping["lines"]) == as_read(mapping["original"])
    blender(blends / "styled.blend", "-f", 1)
    coverage = layer(read_image(blends / "styled_0001.exr"), "Lines", "X")[..., 0]
    case = json.loads((ROOT / "tests" / "render" / "bunny_lines_taper" / "case.json").read_text())
    (comparison,) = case["comparisons"]
    result = toonkit.compare({"edges.0_freestyle": coverage}, str(ROOT / comparison["reference"]), mode="lines",
                             tolerance=comparison["tolerance"])
    print(f"taper line set vs Freestyle: {result}")
    for bound in comparison["bounds"]:
        value = result[bound["metric"]]
        assert value >= bound["min"] if "min" in bound else value <= bound["max"], (bound, result)


def test02_freestyle_line_set_against_freestyle(blends):
    blender(blends / "lines.blend", "-f", 1)
    blender(blends / "freestyle.blend", "-f", 1)
    ours = read_image(blends / "lines_0001.exr")
    coverage = layer(ours, "Lines", "X")[..., 0]
    result = toonkit.compare({"edges.0_freestyle": coverage}, str(blends / "freestyle_0001.png"), mode="lines",
                             tolerance=1.5)
    # tests/render/bunny_lines_object's bound, with its reason: Freestyle's silhouette, border
    # and crease lines against toonkit's object-space lines at 1.5 px
    print(f"Freestyle line set vs Freestyle: {result}")
    assert result["f1"] >= 0.9, result


def test03_animation_frames_with_dash_a(blends):
    done = blender(blends / "anim.blend", "-a")
    frames = sorted((blends / "anim").glob("f_*.exr"))
    assert [f.name for f in frames] == ["f_0001.exr", "f_0002.exr", "f_0003.exr"], done.stdout[-2000:]
    fixture = ROOT / "reference" / "animation" / "camera_orbit"
    style = fixture / "style.json"
    width, height = image_size(fixture / "settings.json")
    images = []
    for n, path in enumerate(frames, start=1):
        ours = read_image(path)
        toonkit_cli("render", blends / "anim.gltf", "--style", style, "--frame", n, "--width", width, "--height", height,
                    "-o", blends / f"anim_gltf_{n}.exr")
        ref = read_image(blends / f"anim_gltf_{n}.exr")
        rgba = np.stack([ours[c] for c in "RGBA"], axis=-1)
        expected = np.stack([ref[c] for c in "RGBA"], axis=-1)
        assert rgba.shape == expected.shape
        assert_close(rgba, expected, COLOUR_TOLERANCE, f"frame {n}")
        images.append(rgba)
    assert not np.array_equal(images[0], images[1]) and not np.array_equal(images[1], images[2])


def test04_invalid_style_is_reported_and_blender_goes_on(blends):
    done = blender(blends / "errors.blend", "-f", 1, check=False)
    log = done.stdout + done.stderr
    assert "toonkit: error: " in log and "edges[0].kp: 0 is out of range (0, 1]" in log, log[-3000:]
    # Blender's report of the engine's error_set: the frame failed (exit code 1), cleanly
    assert "Error: toonkit: " in log and done.returncode == 1, log[-3000:]
    assert "Traceback" not in log and "Segmentation fault" not in log
    assert not (blends / "errors_0001.exr").exists()


def test10_without_the_module_the_render_says_how_to_get_it(blends, tmp_path):
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(ADDON_SCRIPTS), PYTHONPATH=str(tmp_path))
    done = subprocess.run([BLENDER, "-b", "--factory-startup", "-noaudio", "--addons", "toonkit_blender",
                           str(blends / "still.blend"), "-o", str(tmp_path / "f_"), "-f", "1"],
                          capture_output=True, text=True, env=env, timeout=300)
    log = done.stdout + done.stderr
    if "toonkit: error" not in log and (tmp_path / "f_0001.exr").is_file():
        pytest.skip("a toonkit module is installed where Blender finds it without PYTHONPATH")
    assert "toonkit: error: cannot import the toonkit module" in log and "PYTHONPATH" in log, log[-3000:]
    # the frame fails as Blender's own failures do: exit code 1, no image, no traceback
    assert done.returncode == 1 and "Traceback" not in log and not (tmp_path / "f_0001.exr").exists()


def test05_missing_texture_is_a_warning_and_the_frame_renders(blends):
    done = blender(blends / "missing.blend", "-f", 1)
    log = done.stdout + done.stderr
    assert "toonkit: warning: material" in log and "could not be read; rendering without it" in log, log[-3000:]
    assert (blends / "missing_0001.exr").is_file()


def test06_coverage_matches_cycles_for_each_camera_case(blends):
    """Sensor fit, lens shift, orthographic, portrait/landscape and resolution percentage, with
    modifiers, n-gons, collection and geometry-nodes instances, text and two materials on one
    mesh (camera_cases.py)."""
    import json
    out = blends / "camera_cases.json"
    blender("--python", ROOT / "tests" / "blender" / "camera_cases.py", "--", out)
    cases = json.loads(out.read_text())
    assert len(cases) == 5
    for name, case in cases.items():
        assert case["size"] == case["cycles_size"], name
        # drawn: the arrayed cube, the cylinder, two spheres, the text, four cones, each mesh
        # converted once: 538 triangles as Blender triangulates them (toonkit's mesh cleanup
        # then drops 4 slivers, 534 left)
        assert case["counts"]["instances"] == 9 and case["counts"]["triangles_converted"] == 538, (name, case)
        assert case["covered"] > 0.05 * case["pixels"], name
        # measured: 0 to 2 pixels a case, centres within float rounding of a silhouette edge,
        # where Cycles' ray test and toonkit's edge functions may disagree; a camera off by a
        # tenth of a pixel, or another subdivision level, changes tens of pixels
        assert case["differ"] <= 5, (name, case)


def test07_installs_from_a_zip_and_renders_as_from_the_folder(blends, still_frame, tmp_path):
    """The add-on zipped as a user installs it (Preferences > Add-ons > Install), into an empty
    user scripts folder, and a frame rendered with it against the repository's folder."""
    archive = shutil.make_archive(str(tmp_path / "toonkit_blender"), "zip", ADDON_SCRIPTS / "addons",
                                  "toonkit_blender")
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(tmp_path / "scripts"), BLENDER_USER_CONFIG=str(tmp_path / "config"),
               PYTHONPATH=str(pathlib.Path(toonkit.__file__).parents[1]))
    base = [BLENDER, "-b", "--factory-startup", "-noaudio", "--python-exit-code", "1"]
    install = ("import bpy; bpy.ops.preferences.addon_install(filepath=%r)" % archive)
    done = subprocess.run([*base, "--python-expr", install], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert (tmp_path / "scripts" / "addons" / "toonkit_blender" / "__init__.py").is_file()
    out = tmp_path / "zip_"
    done = subprocess.run([*base, "--addons", "toonkit_blender", blends / "still.blend", "-E", "TOONKIT", "-o", out,
                           "-f", "1"], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0 and "toonkit: error" not in done.stderr, done.stdout[-2000:] + done.stderr[-2000:]
    ours, folder = read_image(f"{out}0001.exr"), read_image(still_frame)
    assert sorted(ours) == sorted(folder)
    for name in ours:
        assert np.array_equal(ours[name], folder[name]), name


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="no xvfb-run (scripts/setup.sh --references)")
def test09_the_viewport_projects_as_blender_and_draws(blends):
    """Rendered shading in a window (Xvfb): the toonkit camera the viewport places projects
    every vertex where Blender's own view projection puts it (free perspective views, a free
    orthographic one, the camera view zoomed and panned), and the engine draws the region."""
    import json
    out = blends / "viewport.json"
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(ADDON_SCRIPTS),
               PYTHONPATH=os.pathsep.join([str(pathlib.Path(toonkit.__file__).parents[1]),
                                           os.environ.get("PYTHONPATH", "")]))
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", BLENDER, "--factory-startup", "-noaudio", "--addons",
           "toonkit_blender", "--python-exit-code", "1", blends / "still.blend", "--python",
           ROOT / "tests" / "blender" / "viewport_cases.py", "--", out]
    done = subprocess.run(list(map(str, cmd)), capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0 and out.is_file(), done.stdout[-3000:] + done.stderr[-3000:]
    assert "toonkit: error" not in done.stderr, done.stderr[-3000:]
    cases = json.loads(out.read_text())
    drawn = cases.pop("drawn")
    assert len(cases) == 4
    for name, case in cases.items():
        # measured: 4e-5 to 8.3e-4 px (float32 matrices); the whole-pixel rounding of a
        # camera view's shift (up to half a pixel) is taken out, as View.place states it
        assert case["points"] > 1000 and case["max_px"] < 1e-2, (name, case)
    assert any(abs(r) > 0.01 for r in cases["camera_zoomed_panned"]["rounding_px"])
    # the camera frame filled with the style's white background (Solid shading draws none)
    assert drawn["white"] > 0.02 * drawn["pixels"], drawn


def test12_a_render_region_is_that_region_of_the_whole_frame(blends, still_frame):
    # 0.7 and 0.9 are not exact in float32: the region's edges are where Blender rounds them
    region = "r = bpy.context.scene.render; r.use_border = True; r.use_crop_to_border = False; " \
             "r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = 0.2, 0.7, 0.3, 0.9"
    blender(blends / "still.blend", "--python-expr", f"import bpy; {region}", "-o", blends / "region_", "-f", 1)
    whole, part = read_image(still_frame), read_image(blends / "region_0001.exr")
    width, height = image_size(SCENES / "occluders" / "settings.json")
    x0, x1 = 128, 448                                   # 0.2 and 0.7 of 640
    top, bottom = height - 432, height - 144            # 0.9 and 0.3 of 480, rows from the top
    for c in ("R", "G", "B", "A", "Z"):
        name = f"ViewLayer.{'Depth' if c == 'Z' else 'Combined'}.{c}"
        assert np.array_equal(part[name][top:bottom, x0:x1], whole[name][top:bottom, x0:x1]), name
        outside = np.ones((height, width), bool)
        outside[top:bottom, x0:x1] = False
        if c != "Z":
            assert not part[name][outside].any(), name  # nothing drawn outside the region

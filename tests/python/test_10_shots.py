"""Shots: animated glTF scenes rendered frame by frame from the command line and
from Python, on the Blender-made fixtures of reference/animation/ (a skinned,
morphed bending tube; a camera orbiting on a parent empty; a turning sun)."""

import json
import os
import pathlib
import shutil
import subprocess

import numpy as np
import OpenImageIO as oiio
import pytest

import toonkit
from conftest import SOURCE_DIR, cli_error

FIXTURES = SOURCE_DIR / "reference" / "animation"
TUBE = FIXTURES / "bending_tube" / "scene.gltf"
ORBIT = FIXTURES / "camera_orbit" / "scene.gltf"


def read_rgba(path):
    buf = oiio.ImageBuf(str(path))
    assert not buf.has_error, buf.geterror()
    return buf.get_pixels(oiio.FLOAT)


def fill_style(fixture, tmp_path):
    """The fixture's style without lines over a transparent background: what
    reference/animation/render_frames.py's fill pass draws."""
    style = json.loads((FIXTURES / fixture / "style.json").read_text())
    style["edges"] = []
    style["background"] = [1, 1, 1, 0]
    path = tmp_path / f"{fixture}_fill.json"
    path.write_text(json.dumps(style))
    return path


def test01_a_shot_writes_one_numbered_file_a_frame_and_a_summary(cli, tmp_path):
    result = cli("render", ORBIT, "--frames", "1-7:3", "--width", 160, "--height", 120,
                 "-o", tmp_path / "f_####.png", "--svg", tmp_path / "f_##.svg")
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "f_0001.png", "f_0004.png", "f_0007.png", "f_01.svg", "f_04.svg", "f_07.svg"]
    assert "toonkit: 3 frames (1-7:3) in " in result.stderr
    assert " frames/s; per frame (medians) render " in result.stderr
    # The camera orbits: every frame is another picture.
    images = [read_rgba(tmp_path / f"f_{n:04d}.png") for n in (1, 4, 7)]
    assert not np.array_equal(images[0], images[1]) and not np.array_equal(images[1], images[2])


def test02_a_frame_of_a_shot_is_the_same_picture_as_the_frame_alone(cli, tmp_path):
    assert cli("render", ORBIT, "--frames", "12-13", "--width", 96, "--height", 72,
               "-o", tmp_path / "shot_##.png").returncode == 0
    alone = cli("render", ORBIT, "--frame", 13, "--width", 96, "--height", 72, "-o", tmp_path / "alone.png")
    assert alone.returncode == 0, alone.stderr
    assert np.array_equal(read_rgba(tmp_path / "shot_13.png"), read_rgba(tmp_path / "alone.png"))


@pytest.mark.parametrize("args, message", [
    (["--frames", "1-3", "-o", "plain.png"],
     "-o: 'plain.png' has no # for the frame number (a shot of 3 frames writes one file a frame, e.g. out_####.png)"),
    (["--frames", "5-1", "-o", "f_#.png"],
     "--frames: '5-1' ends before it starts (expected N, A-B or A-B:STEP, e.g. 1-240:2)"),
    (["--frame", "x"], "--frame: 'x' is not a frame number from 0 up (expected N, A-B or A-B:STEP, e.g. 1-240:2)"),
    (["--frames", "1-2", "-o", "f_#.png", "--fps", "0"], "--fps: must be a positive number of frames a second"),
    (["--video", "v.mp4"], "--video: needs --frames (a shot to encode)"),
])
def test03_bad_shot_options_are_one_line_and_write_nothing(cli, tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)  # (the relative outputs would land here)
    assert cli_error(cli("render", ORBIT, *args)) == message
    assert list(tmp_path.iterdir()) == []
    # Nor the folder a shot's files would go to, which a good command makes.
    assert cli_error(cli("render", ORBIT, *[a.replace("f_#", "out/f_#") for a in args])) == message
    assert list(tmp_path.iterdir()) == []


def test04_an_unknown_animation_lists_the_ones_there_are(cli, tmp_path):
    message = cli_error(cli("render", TUBE, "--frame", 1, "--animation", "Walk", "-o", tmp_path / "a.png"))
    assert message == f"{TUBE}: animation: no animation 'Walk' (animations: 0 'rigAction', 1 'KeyAction')"


def test05_the_bending_tube_matches_blenders_frames(cli, tmp_path):
    """Skinning (six bones, up to five influences) and the morph target, against
    Cycles' fill of the same frames, within the still frames' bounds
    (tests/render/*_fill: coverage IoU >= 0.995, band disagreement <= 0.005)."""
    style = fill_style("bending_tube", tmp_path)
    assert cli("render", TUBE, "--style", style, "--frames", "1-48:12", "--width", 320, "--height", 240,
               "-o", tmp_path / "fill_####.png", "--quiet").returncode == 0
    for n in (1, 13, 25, 37):
        reference = FIXTURES / "bending_tube" / "frames" / f"fill_{n:04d}.png"
        result = cli("compare", tmp_path / f"fill_{n:04d}.png", reference, "--mode", "fill", "--json")
        assert result.returncode == 0, result.stderr
        metrics = json.loads(result.stdout)["metrics"]
        assert metrics["coverage_iou"] >= 0.995, (n, metrics)
        assert metrics["band_disagreement"] <= 0.005, (n, metrics)


def test06_python_plays_the_same_shot(tmp_path, cli):
    scene = toonkit.Scene.load(str(ORBIT))
    assert [a["name"] for a in scene.animations] == [a["name"] for a in scene.animations if a["channels"] > 0]
    assert scene.animations and scene.animations[0]["end"] > scene.animations[0]["start"]
    style = toonkit.Style()
    frames = list(toonkit.render_sequence(scene, style, "12-13", width=96, height=72))
    assert len(frames) == 2
    frames[1].write(str(tmp_path / "py_13.png"))
    assert cli("render", ORBIT, "--frame", 13, "--width", 96, "--height", 72,
               "-o", tmp_path / "cli_13.png").returncode == 0
    assert np.array_equal(read_rgba(tmp_path / "py_13.png"), read_rgba(tmp_path / "cli_13.png"))
    # at_frame gives a posed copy; the scene itself stays at rest.
    rest_camera = scene.cameras[0].position
    moved = scene.at_frame(13)
    assert not np.allclose(moved.cameras[0].position, rest_camera)
    assert np.allclose(scene.cameras[0].position, rest_camera)
    assert np.allclose(scene.at_time(13 / 24).cameras[0].position, moved.cameras[0].position)
    assert toonkit.frame_numbers("1-10:4") == [1, 5, 9]
    with pytest.raises(ValueError):
        next(toonkit.render_sequence(scene, style, [1], fps=0))


def test07_a_missing_texture_is_a_warning_and_the_render_goes_on(cli, tmp_path):
    scene = json.loads((SOURCE_DIR / "tests" / "data" / "scene.gltf").read_text())
    for image in scene.get("images", []):
        image["uri"] = "nowhere.png"
    shutil.copy(SOURCE_DIR / "tests" / "data" / "scene.bin", tmp_path / "scene.bin")
    path = tmp_path / "missing.gltf"
    path.write_text(json.dumps(scene))
    if not scene.get("images"):
        pytest.skip("tests/data/scene.gltf has no image")
    result = cli("render", path, "-o", tmp_path / "out.png")
    assert result.returncode == 0, result.stderr
    assert f"toonkit: warning: {path}: images[0]: 'nowhere.png' not found (looked for {tmp_path / 'nowhere.png'}); " \
           "rendering without it" in result.stderr
    with pytest.warns(UserWarning, match="'nowhere.png' not found"):
        loaded = toonkit.Scene.load(str(path))
    assert loaded.warnings and "rendering without it" in loaded.warnings[0]


def test08_video_through_ffmpeg_or_a_clear_message(cli, tmp_path):
    args = ["render", ORBIT, "--frames", "1-4", "--width", 64, "--height", 48, "-o", tmp_path / "v_####.png",
            "--video", tmp_path / "shot.mp4", "--quiet"]
    # Without ffmpeg on PATH: the frames are written and the message says what is missing.
    toonkit_cli = os.environ.get("TOONKIT_CLI") or str(pathlib.Path(toonkit.__file__).resolve().parents[2] / "bin" / "toonkit")
    bare = subprocess.run([toonkit_cli, *map(str, args)], capture_output=True, text=True, env={"PATH": "/nonexistent"})
    assert bare.returncode == 1
    assert bare.stderr.splitlines()[-1] == "toonkit: " + ("--video: ffmpeg not found on PATH (Debian: apt-get install ffmpeg); the frames are "
                               "written, the video is not")
    assert (tmp_path / "v_0004.png").exists() and not (tmp_path / "shot.mp4").exists()
    if shutil.which("ffmpeg") is None:
        pytest.skip("ffmpeg is not installed (scripts/setup.sh --references installs it)")
    result = cli(*args)
    assert result.returncode == 0, result.stderr
    probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-show_entries", "stream=nb_read_frames,width",
                            "-of", "json", tmp_path / "shot.mp4"], capture_output=True, text=True, check=True)
    stream = json.loads(probe.stdout)["streams"][0]
    assert int(stream["nb_read_frames"]) == 4 and int(stream["width"]) == 64
    assert not list(tmp_path.glob("*.partial.*")) and not list(tmp_path.glob("*.frames"))


MOTION_FRAMES = [("bending_tube", 1), ("bending_tube", 13), ("bending_tube", 24), ("camera_orbit", 1),
                 ("camera_orbit", 13), ("camera_orbit", 24), ("moving_light", 13)]


@pytest.mark.parametrize("fixture, frame", MOTION_FRAMES)
def test09_the_motion_aov_is_blenders_vector_pass(cli, tmp_path, fixture, frame):
    """Camera, skinned and morphed motion against Cycles' Vector pass of the same
    frame (reference/animation/README.md: its convention, measured). Bound: a
    hundredth of a pixel at the 99th percentile and on average. Both are the
    projections of the same points through the same cameras a frame apart;
    what is left is float rounding (about 1e-4 px) and the few pixels whose
    centre sees another surface in one renderer than in the other (interior
    occlusion edges), far under 1% of the pixels."""
    scene = FIXTURES / fixture / "scene.gltf"
    result = cli("render", scene, "--frame", frame, "--width", 320, "--height", 240,
                 "-o", tmp_path / "f.png", "--aovs", tmp_path / "aovs.exr")
    assert result.returncode == 0, result.stderr
    result = cli("compare", tmp_path / "aovs.exr", FIXTURES / fixture / "frames" / f"vector_{frame:04d}.exr",
                 "--mode", "motion", "--json")
    assert result.returncode == 0, result.stderr
    m = json.loads(result.stdout)["metrics"]
    assert m["endpoint_error_p99_px"] <= 0.01, m
    assert m["endpoint_error_mean_px"] <= 0.01, m
    assert m["pixels"] > 5000, m
    if fixture == "moving_light":  # only the lights move: no motion at all
        assert m["reference_motion_mean_px"] == 0.0 and m["endpoint_error_max_px"] == 0.0, m


def lines_alone(scene, style_dict, frames, size, aovs=False):
    """Each frame's line coverage (white lines minus black lines: the composite is
    linear, tests/render/run_render_tests.py) and, with `aovs`, its Frame."""
    black = dict(style_dict, lines=dict(style_dict["lines"], color=[0, 0, 0]))
    white = dict(style_dict, lines=dict(style_dict["lines"], color=[1, 1, 1]))
    shots = [toonkit.render_sequence(scene, toonkit.Style(s), frames, width=size[0], height=size[1], aovs=aovs)
             for s in (black, white)]
    for on_black, on_white in zip(*shots):
        yield np.clip(on_white.image[..., 0] - on_black.image[..., 0], 0, 1), on_black


def write_line_art(path, coverage):
    art = np.ones(coverage.shape + (4,), np.float32)
    art[..., :3] = (1.0 - coverage)[..., None]
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(coverage.shape[1], coverage.shape[0], 4, oiio.FLOAT))
    out.write_image(art)
    out.close()


@pytest.mark.parametrize("fixture, frames", [("camera_orbit", [1, 17, 33]), ("moving_light", [1, 9, 17])])
def test10_the_orbit_and_the_moving_light_match_blenders_frames(cli, tmp_path, fixture, frames):
    """Fill against Cycles' at the still frames' bounds (coverage IoU >= 0.995,
    band disagreement <= 0.005: tests/render/*_fill), and the object-space lines
    against Freestyle's at theirs (F1 >= 0.9 at 1.5 px: tests/render/*_lines_object)."""
    scene_path = FIXTURES / fixture / "scene.gltf"
    style = fill_style(fixture, tmp_path)
    for n in frames:
        assert cli("render", scene_path, "--style", style, "--frame", n, "--width", 320, "--height", 240,
                   "-o", tmp_path / f"fill_{n:04d}.png").returncode == 0
        result = cli("compare", tmp_path / f"fill_{n:04d}.png", FIXTURES / fixture / "frames" / f"fill_{n:04d}.png",
                     "--mode", "fill", "--json")
        m = json.loads(result.stdout)["metrics"]
        assert m["coverage_iou"] >= 0.995 and m["band_disagreement"] <= 0.005, (n, m)
    scene = toonkit.Scene.load(str(scene_path))
    style_dict = json.loads((FIXTURES / fixture / "style.json").read_text())
    for n, (coverage, _) in zip(frames, lines_alone(scene, style_dict, frames, (320, 240))):
        write_line_art(tmp_path / f"lines_{n:04d}.exr", coverage)
        m = toonkit.compare(str(tmp_path / f"lines_{n:04d}.exr"),
                            str(FIXTURES / fixture / "frames" / f"lines_{n:04d}.png"), mode="lines", tolerance=1.5)
        assert m["f1"] >= 0.9, (n, m)


def test11_line_flicker_of_a_short_shot_beside_freestyles(cli, tmp_path):
    """`compare --mode temporal` on eight frames: the moving light moves no line
    (Freestyle's frames are all one picture, and so are toonkit's); on the
    orbit both sequences are measured with toonkit's motion vectors, pair by
    pair, and a sequence against itself flickers as much as itself."""
    for fixture, frames in (("moving_light", "1-8"), ("camera_orbit", "1-8")):
        scene = toonkit.Scene.load(str(FIXTURES / fixture / "scene.gltf"))
        style_dict = json.loads((FIXTURES / fixture / "style.json").read_text())
        numbers = toonkit.frame_numbers(frames)
        for n, (coverage, frame) in zip(numbers, lines_alone(scene, style_dict, numbers, (320, 240), aovs=True)):
            write_line_art(tmp_path / f"{fixture}_lines_{n:04d}.exr", coverage)
            frame.write_aovs(str(tmp_path / f"{fixture}_aov_{n:04d}.exr"))
        result = cli("compare", "--mode", "temporal", tmp_path / f"{fixture}_lines_####.exr",
                     FIXTURES / fixture / "frames" / "lines_####.png", "--aovs", tmp_path / f"{fixture}_aov_####.exr",
                     "--frames", frames, "--json", "--report", tmp_path / f"{fixture}_report")
        assert result.returncode == 0, result.stderr
        j = json.loads(result.stdout)
        assert len(j["ours"]["pairs"]) == len(j["reference"]["pairs"]) == 7
        assert (tmp_path / f"{fixture}_report" / "index.html").exists()
        ours, freestyle = j["ours"]["summary"], j["reference"]["summary"]
        if fixture == "moving_light":
            assert ours["line_flicker"] == 0.0 and freestyle["line_flicker"] == 0.0, (ours, freestyle)
        else:
            assert ours["line_pixels_tracked"] > 1000 and freestyle["line_pixels_tracked"] > 1000
            assert 0.0 < freestyle["line_flicker"] < 1.0
    same = cli("compare", "--mode", "temporal", tmp_path / "camera_orbit_lines_####.exr",
               tmp_path / "camera_orbit_lines_####.exr", "--aovs", tmp_path / "camera_orbit_aov_####.exr",
               "--frames", "1-8", "--json")
    j = json.loads(same.stdout)
    assert j["ours"]["summary"] == j["reference"]["summary"]
    assert cli_error(cli("compare", "--mode", "temporal", tmp_path / "x_####.png", "--frames", "1-2")) == \
        "--mode temporal: needs --aovs, the frames' AOVs with motion vectors"


def test12_render_sequence_gives_the_motion_group_and_a_still_does_not(tmp_path):
    scene = toonkit.Scene.load(str(TUBE))
    frame = next(toonkit.render_sequence(scene, None, [13], width=80, height=60, aovs=True))
    assert {"motion.X", "motion.Y", "motion.Z", "motion.W", "NdotL"} <= set(frame.channels)
    assert np.abs(frame.aov("motion.Z")).max() > 0.1
    still = toonkit.render(scene.at_frame(13), None, width=80, height=60, aovs=True)
    assert "motion.X" not in still.channels and "NdotL" in still.channels

def test13_a_shot_makes_the_folder_its_files_go_to(cli, tmp_path):
    result = cli("render", ORBIT, "--frames", "1-2", "--width", 32, "--height", 24,
                 "-o", tmp_path / "new" / "deeper" / "f_#.png", "--quiet")
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (tmp_path / "new" / "deeper").iterdir()) == ["f_1.png", "f_2.png"]


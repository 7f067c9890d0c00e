"""Every script in examples/ runs (at a small size), so none can rot."""

import os
import subprocess
import sys

import pytest

from conftest import EXAMPLES_DIR


def run(script, *args, cwd, env=None):
    done = subprocess.run([sys.executable, str(EXAMPLES_DIR / script), *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, env=dict(os.environ, **(env or {})), timeout=600)
    assert done.returncode == 0, done.stderr
    return done


def test01_every_example_has_a_test():
    assert sorted(p.name for p in EXAMPLES_DIR.glob("*.py")) == sorted(
        ["contour_sweep.py", "python_edge_detector.py", "quickstart.py", "sweep_pr_curve.py", "turntable.py"])


def test02_turntable(tmp_path):
    done = run("turntable.py", "--frames", 4, "--size", "64x48", "--out", tmp_path / "tt", cwd=tmp_path)
    frames = sorted((tmp_path / "tt").glob("frame_*.png"))
    assert [f.name for f in frames] == [f"frame_{i:04d}.png" for i in range(4)]
    assert "4/4" in done.stderr  # the progress bar
    assert len({f.read_bytes() for f in frames}) == 4  # the camera moved


def test03_contour_sweep(tmp_path):
    done = run("contour_sweep.py", "--steps", 4, "--size", "64x48", "--out", tmp_path / "sweep.png", cwd=tmp_path)
    counts = [int(line.split(":")[1].split()[0]) for line in done.stdout.splitlines() if line.startswith("kp ")]
    assert len(counts) == 4
    assert counts == sorted(counts, reverse=True) and counts[0] > counts[-1]  # a larger kp finds fewer edges
    assert (tmp_path / "sweep.png").stat().st_size > 1000


def test04_python_edge_detector(tmp_path):
    done = run("python_edge_detector.py", "--size", "64x48", "--out", tmp_path / "edges.png", cwd=tmp_path)
    assert "<toonkit plugin 'depth_steps' (edge, image) from <python>" in done.stdout
    assert int(done.stdout.splitlines()[1].split()[0]) > 0
    assert (tmp_path / "edges.png").exists()


def test05_quickstart(tmp_path):
    run("quickstart.py", "--size", "64x48", "--out", tmp_path, cwd=tmp_path)
    for name in ("teapot.png", "teapot.exr", "teapot_orange.png"):
        assert (tmp_path / name).exists()


def test06_sweep_pr_curve(tmp_path):
    # At the reference's size (the lines are measured against it), so few values; the
    # default output is in the temporary folder (TMPDIR here).
    done = run("sweep_pr_curve.py", "--steps", 4, cwd=tmp_path, env={"TMPDIR": str(tmp_path)})
    lines = done.stdout.splitlines()
    assert lines[0].startswith("sobel threshold against reference/images/dragon_48k/lines.png")
    rows = [line.split() for line in lines[2:-1]]
    assert len(rows) == 4 and lines[-1] == f"wrote {tmp_path / 'toonkit_sweep_pr_curve.png'}"
    values, recall, f1, pixels = ([float(r[k]) for r in rows] for k in (0, 2, 3, 5))
    assert values == sorted(values) and values[0] < values[-1]
    # A higher Sobel threshold keeps a subset of its lines (the contour's stay): fewer line
    # pixels, so no more reference pixels near one.
    assert pixels == sorted(pixels, reverse=True) and pixels[0] > pixels[-1]
    assert recall == sorted(recall, reverse=True)
    best = [r for r in rows if r[-1] == "F1"]  # the row marked "<- best F1"
    assert len(best) == 1 and float(best[0][3]) == max(f1)
    assert (tmp_path / "toonkit_sweep_pr_curve.png").stat().st_size > 1000

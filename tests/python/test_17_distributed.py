"""toonkit.distributed.render_shot (issue 25): a shot's frames as Dask tasks on a real
LocalCluster of worker processes (started and stopped here, on 127.0.0.1 only). Every
frame written is byte-identical to the same frame rendered in this process; a rerun
skips what the manifest says is done and redoes what changed or went missing; a worker
killed with SIGKILL mid-frame loses nothing and leaves no partial file; a frame that
fails is reported with its number and message while the others are written."""

import json
import os
import signal
import sys
import time
import warnings

import numpy as np
import pytest

import toonkit
from conftest import SOURCE_DIR

distributed = pytest.importorskip(
    "distributed", reason="Dask is not installed (Debian's python3-distributed and python3-dask; "
                          "scripts/setup.sh installs them)")
import cloudpickle  # noqa: E402  (Dask's dependency)

from toonkit import distributed as tkd  # noqa: E402

# The worker-side setup functions below go to the workers by value: the workers
# cannot import this test module.
cloudpickle.register_pickle_by_value(sys.modules[__name__])

ORBIT = SOURCE_DIR / "reference" / "animation" / "camera_orbit" / "scene.gltf"
SIZE = {"width": 64, "height": 48}


@pytest.fixture(scope="module")
def client():
    """Two worker processes of one Dask thread each."""
    cluster = tkd.local_cluster(2)
    c = distributed.Client(cluster)
    c.wait_for_workers(2)
    yield c
    c.close()
    cluster.close()


def reference_frames(tmp_path, frames, style=None, scene=ORBIT, **options):
    """{frame: bytes} of each frame rendered in this process, written as render_shot writes it."""
    folder = tmp_path / "reference"
    folder.mkdir(exist_ok=True)
    out = {}
    loaded = toonkit.Scene.load(scene)
    for n, frame in zip(frames, toonkit.render_sequence(loaded, style, frames, **dict(SIZE, **options))):
        path = folder / f"r_{n:04d}.png"
        frame.write(path)
        out[n] = path.read_bytes()
    return out


def outputs(folder):
    return sorted(p.name for p in folder.iterdir())


def manifest(folder):
    return json.loads((folder / tkd.MANIFEST_NAME).read_text())


# Python plugins the tests' styles use, registered in this process (the style is parsed
# here) and, by `setup`, in each worker. They draw nothing (an edge mask of zeros), so a
# frame is the same picture with or without them.

def _register(name, fn):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # registered again in one process
        toonkit.register_edge(name, ["Z"], fn)


def _fails_at_frame_3(channels, params):
    frame = tkd.current_frame()
    if frame == 3:
        raise RuntimeError(f"bad data at frame {frame}")
    return np.zeros_like(channels["Z"])


def setup_failing():
    _register("t17_fails", _fails_at_frame_3)


def _kill_once(marker):
    def fn(channels, params):
        # The first worker to render frame 4 dies in the middle of it, once.
        if tkd.current_frame() == 4:
            try:
                fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                pass
            else:
                os.write(fd, str(os.getpid()).encode())
                os.close(fd)
                os.kill(os.getpid(), signal.SIGKILL)
        return np.zeros_like(channels["Z"])
    return fn


def setup_killer(marker):
    return lambda: _register("t17_killer", _kill_once(marker))


def test01_two_workers_write_every_frame_as_this_process_renders_it(client, tmp_path):
    frames = [1, 2, 3, 4, 5, 6]
    out = tmp_path / "out"
    summary = tkd.render_shot(ORBIT, None, "1-6", out / "f_####.png", client=client, chunk=2, **SIZE)
    assert summary.ok and summary.rendered == frames and summary.skipped == [] and summary.failed == {}
    # Both workers took tasks (three of two frames), and the counts add up.
    assert sum(summary.per_worker.values()) == 6 and summary.workers == 2
    assert set(summary.per_worker) <= set(client.scheduler_info()["workers"])
    reference = reference_frames(tmp_path, frames)
    assert outputs(out) == [f"f_{n:04d}.png" for n in frames] + [tkd.MANIFEST_NAME]
    for n in frames:
        assert (out / f"f_{n:04d}.png").read_bytes() == reference[n], f"frame {n}"
    # The camera orbits: the frames are different pictures.
    assert reference[1] != reference[6]
    # The manifest: each frame's output digest, worker and time.
    doc = manifest(out)
    assert doc["format"] == "toonkit shot manifest 1"
    import hashlib
    for n in frames:
        entry = doc["frames"][f"f_{n:04d}.png"]
        assert entry["frame"] == n
        assert entry["output_sha256"] == hashlib.sha256(reference[n]).hexdigest()
        assert entry["worker"] in summary.per_worker and entry["seconds"] > 0
    (shot,) = doc["shots"].values()
    assert shot["width"] == 64 and shot["height"] == 48 and shot["toonkit"] == toonkit.__version__
    assert shot["scene"] == str(ORBIT)


def test02_without_a_client_an_embedded_cluster_renders_the_shot(tmp_path):
    out = tmp_path / "out"
    summary = tkd.render_shot(ORBIT, None, [7, 9], out / "e_##.png", **SIZE)
    assert summary.rendered == [7, 9] and summary.workers == tkd.DEFAULT_LOCAL_WORKERS == os.cpu_count()
    assert 1 <= len(summary.per_worker) <= summary.workers
    reference = reference_frames(tmp_path, [7, 9])
    assert (out / "e_07.png").read_bytes() == reference[7]
    assert (out / "e_09.png").read_bytes() == reference[9]
    assert "2 frames: 2 rendered, 0 skipped (done before), 0 failed in " in str(summary)
    assert f" frames/s on {os.cpu_count()} workers)" in str(summary)


def test03_a_rerun_skips_what_is_done_and_redoes_what_changed_or_went_missing(client, tmp_path):
    scene = tmp_path / "scene.gltf"
    scene.write_text(ORBIT.read_text())
    (tmp_path / "scene.bin").write_bytes((ORBIT.parent / "scene.bin").read_bytes())
    out = tmp_path / "out"
    pattern = out / "f_####.png"
    first = tkd.render_shot(scene, None, "1-4", pattern, client=client, **SIZE)
    assert first.rendered == [1, 2, 3, 4]
    written = {n: (out / f"f_{n:04d}.png").read_bytes() for n in first.rendered}
    stamps = {n: (out / f"f_{n:04d}.png").stat().st_mtime_ns for n in first.rendered}

    again = tkd.render_shot(scene, None, "1-4", pattern, client=client, **SIZE)
    assert again.skipped == [1, 2, 3, 4] and again.rendered == [] and again.per_worker == {}
    assert {n: (out / f"f_{n:04d}.png").stat().st_mtime_ns for n in first.rendered} == stamps

    # A half-written frame (cut short), a deleted one, and a frame of another range.
    (out / "f_0002.png").write_bytes(written[2][:len(written[2]) // 2])
    (out / "f_0003.png").unlink()
    third = tkd.render_shot(scene, None, "1-5", pattern, client=client, **SIZE)
    assert third.rendered == [2, 3, 5] and third.skipped == [1, 4]
    assert (out / "f_0002.png").read_bytes() == written[2]
    assert (out / "f_0003.png").read_bytes() == written[3]
    assert len(manifest(out)["frames"]) == 5

    # Changed inputs render everything again: the style, the size, the scene file.
    assert tkd.render_shot(scene, {"background": [0, 0, 0, 1]}, "1-2", pattern, client=client,
                           **SIZE).rendered == [1, 2]
    assert (out / "f_0001.png").read_bytes() != written[1]
    assert tkd.render_shot(scene, None, "1-2", pattern, client=client, **SIZE).rendered == [1, 2]
    assert (out / "f_0001.png").read_bytes() == written[1]
    assert tkd.render_shot(scene, None, "1-2", pattern, client=client, width=32, height=24).rendered == [1, 2]
    assert tkd.render_shot(scene, None, "1-2", pattern, client=client, **SIZE).rendered == [1, 2]
    scene.write_text(ORBIT.read_text() + "\n")  # the same scene, other bytes
    assert tkd.render_shot(scene, None, "1-2", pattern, client=client, **SIZE).rendered == [1, 2]
    buffer = bytearray((ORBIT.parent / "scene.bin").read_bytes())
    buffer[-4] ^= 1  # its buffer: the lowest bit of the last float (a key of the animation)
    (tmp_path / "scene.bin").write_bytes(bytes(buffer))
    assert tkd.render_shot(scene, None, "1-2", pattern, client=client, **SIZE).rendered == [1, 2]
    # resume=False renders what is done too.
    assert tkd.render_shot(scene, None, "1-2", pattern, client=client, resume=False, **SIZE).rendered == [1, 2]
    assert not [n for n in outputs(out) if tkd._TMP_MARK in n]


def test04_a_worker_killed_mid_frame_loses_no_frame_and_leaves_no_partial_file(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    # What a worker killed while writing a frame left behind in an earlier run.
    stale = out / f".f_0002.png{tkd._TMP_MARK}0123456789abcdef.png"
    stale.write_bytes(b"\x89PNG\r\n\x1a\n half a frame")
    marker = tmp_path / "killed"
    _register("t17_killer", _kill_once(str(marker)))
    style = {"edges": [{"plugin": "t17_killer"}]}
    cluster = tkd.local_cluster(2)
    try:
        with distributed.Client(cluster) as c:
            c.wait_for_workers(2)
            pids = set(c.run(os.getpid).values())
            summary = tkd.render_shot(ORBIT, style, "1-8", out / "f_####.png", client=c, chunk=2,
                                      setup=setup_killer(str(marker)), **SIZE)
            # The killed worker was one of the two; its nanny started another in its place.
            killed = int(marker.read_text())
            assert killed in pids
            assert killed not in set(c.run(os.getpid).values())
    finally:
        cluster.close()
    assert summary.ok and summary.rendered == list(range(1, 9)), summary
    assert 4 in summary.retried and 3 in summary.retried  # frame 4's task (frames 3-4) ran again
    assert outputs(out) == [f"f_{n:04d}.png" for n in range(1, 9)] + [tkd.MANIFEST_NAME]
    reference = reference_frames(tmp_path, list(range(1, 9)), style=style)
    for n in range(1, 9):
        assert (out / f"f_{n:04d}.png").read_bytes() == reference[n], f"frame {n}"


def test05_a_failing_frame_is_reported_and_the_others_are_written(client, tmp_path):
    setup_failing()
    style = {"edges": [{"plugin": "t17_fails"}]}
    out = tmp_path / "out"
    with pytest.raises(tkd.ShotError) as caught:
        tkd.render_shot(ORBIT, style, "1-5", out / "f_####.png", client=client, chunk=5, setup=setup_failing,
                        **SIZE)
    summary = caught.value.summary
    assert summary.rendered == [1, 2, 4, 5] and list(summary.failed) == [3]
    assert "t17_fails" in summary.failed[3] and "bad data at frame 3" in summary.failed[3]
    message = str(caught.value)
    assert message.startswith("1 of 5 frames failed (3):") and "frame 3: " in message
    assert isinstance(caught.value, toonkit.Error)
    assert outputs(out) == ["f_0001.png", "f_0002.png", "f_0004.png", "f_0005.png", tkd.MANIFEST_NAME]
    assert "f_0003.png" not in manifest(out)["frames"]
    # raise_on_failure=False returns the summary; the frames done are skipped.
    again = tkd.render_shot(ORBIT, style, "1-5", out / "f_####.png", client=client, setup=setup_failing,
                            raise_on_failure=False, **SIZE)
    assert again.skipped == [1, 2, 4, 5] and list(again.failed) == [3]
    assert "frame 3: " in str(again)


def test06_a_scene_the_workers_cannot_load_fails_every_frame_naming_the_file(client, tmp_path):
    bad = tmp_path / "broken.gltf"
    bad.write_text('{"asset": {"version": "2.0"}, "buffers": [{"uri": "gone.bin", "byteLength": 8}]}')
    with pytest.raises(tkd.ShotError) as caught:
        tkd.render_shot(bad, None, "1-3", tmp_path / "out" / "f_#.png", client=client, **SIZE)
    failed = caught.value.summary.failed
    assert list(failed) == [1, 2, 3]
    assert all("broken.gltf" in m for m in failed.values()), failed
    assert outputs(tmp_path / "out") == [tkd.MANIFEST_NAME]


def setup_raising():
    raise OSError("no plugin folder on this worker")


def test06b_a_worker_setup_that_raises_fails_every_frame_saying_so(client, tmp_path):
    with pytest.raises(tkd.ShotError) as caught:
        tkd.render_shot(ORBIT, None, "1-2", tmp_path / "out" / "f_#.png", client=client, setup=setup_raising,
                        **SIZE)
    failed = caught.value.summary.failed
    assert list(failed) == [1, 2]
    assert all(m == "the worker's setup setup_raising raised OSError: no plugin folder on this worker"
               for m in failed.values()), failed


def test07_bad_arguments_are_refused_before_any_cluster_starts(tmp_path):
    with pytest.raises(toonkit.MissingFileError, match="nothing.gltf: no such scene file"):
        tkd.render_shot(tmp_path / "nothing.gltf", None, "1-2", tmp_path / "f_#.png")
    with pytest.raises(toonkit.Error, match="has no # for the frame number"):
        tkd.render_shot(ORBIT, None, "1-2", tmp_path / "plain.png")
    with pytest.raises(toonkit.Error, match="ends before it starts"):
        tkd.render_shot(ORBIT, None, "5-1", tmp_path / "f_#.png")
    with pytest.raises(ValueError, match="verify: expected 'decode', 'pixels' or 'none'"):
        tkd.render_shot(ORBIT, None, "1-2", tmp_path / "f_#.png", verify="maybe")
    with pytest.raises(ValueError, match="chunk: expected a whole number from 1 up, got 0"):
        tkd.render_shot(ORBIT, None, "1-2", tmp_path / "f_#.png", chunk=0)
    with pytest.raises(ValueError, match="given twice"):
        tkd.render_shot(ORBIT, None, [1, 1], tmp_path / "f_#.png")
    assert list(tmp_path.iterdir()) == []


def test08_frame_paths_are_the_command_line_s(cli, tmp_path):
    assert tkd.frame_path("out/f_####.png", 7) == "out/f_0007.png"
    assert tkd.frame_path("a#b/f_##.png", 12345) == "a#b/f_12345.png"
    assert cli("render", ORBIT, "--frames", "7-8", "-o", tmp_path / "c_##_x.png", "--width", 32, "--height", 24,
               "--quiet").returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [os.path.basename(tkd.frame_path("c_##_x.png", n))
                                                          for n in (7, 8)]


def test09_verify_pixels_reads_every_frame_back_against_its_codes(client, tmp_path):
    out = tmp_path / "out"
    summary = tkd.render_shot(ORBIT, None, "1-2", out / "f_#.png", client=client, verify="pixels", **SIZE)
    assert summary.rendered == [1, 2]
    # What the check refuses: a file whose pixels are not the frame's, one cut short, a wrong size.
    frame = toonkit.render(toonkit.Scene.load(ORBIT), None, **SIZE)
    frame.write(tmp_path / "a.png")
    codes = frame.to_srgb8()
    tkd._verify(str(tmp_path / "a.png"), "a.png", 64, 48, codes)
    changed = codes.copy()
    changed[5, 5, 0] ^= 1
    with pytest.raises(toonkit.Error, match="a.png: written but its pixels read back are not the frame's"):
        tkd._verify(str(tmp_path / "a.png"), "a.png", 64, 48, changed)
    with pytest.raises(toonkit.Error, match="a.png: written but decodes as 64x48, expected 32x48"):
        tkd._verify(str(tmp_path / "a.png"), "a.png", 32, 48)
    data = (tmp_path / "a.png").read_bytes()
    (tmp_path / "b.png").write_bytes(data[:len(data) // 2])
    with pytest.raises(toonkit.Error, match="b.png: written but does not decode"):
        tkd._verify(str(tmp_path / "b.png"), "b.png", 64, 48)


def test10_the_command_line_sends_a_shot_to_a_scheduler(cli, client, tmp_path):
    address = client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    out = tmp_path / "out"
    done = cli("render", ORBIT, "--frames", "2-4", "-o", out / "f_####.png", "--scheduler", address,
               "--width", 64, "--height", 48)
    assert done.returncode == 0, done.stderr
    assert "toonkit: 3 frames: 3 rendered, 0 skipped (done before), 0 failed in " in done.stderr
    assert " on 2 workers)" in done.stderr
    reference = reference_frames(tmp_path, [2, 3, 4])
    for n in (2, 3, 4):
        assert (out / f"f_{n:04d}.png").read_bytes() == reference[n], f"frame {n}"
    # A rerun resumes: nothing is left to render.
    again = cli("render", ORBIT, "--frames", "2-4", "-o", out / "f_####.png", "--scheduler", address,
                "--width", 64, "--height", 48)
    assert again.returncode == 0 and "3 frames: 0 rendered, 3 skipped (done before)" in again.stderr, again.stderr


def test11_the_command_line_s_cluster_errors_are_one_message_and_exit_1(cli, client, tmp_path):
    bad = tmp_path / "broken.gltf"
    bad.write_text('{"asset": {"version": "2.0"}, "buffers": [{"uri": "gone.bin", "byteLength": 8}]}')
    done = cli("render", bad, "--frames", "1-2", "-o", tmp_path / "f_#.png", "--scheduler", client.scheduler.address,
               "--width", 64, "--height", 48)
    assert done.returncode == 1
    assert done.stderr.startswith("toonkit: 2 frames: 0 rendered, 0 skipped (done before), 2 failed in ")
    assert "\n  frame 1: " in done.stderr and "\n  frame 2: " in done.stderr and "broken.gltf" in done.stderr
    # No scheduler there (a port nothing listens on).
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    done = cli("render", ORBIT, "--frames", "1-2", "-o", tmp_path / "f_#.png", "--scheduler", f"tcp://127.0.0.1:{port}",
               "--scheduler-timeout", 1)
    assert done.returncode == 1
    assert done.stderr.startswith(f"toonkit: --scheduler tcp://127.0.0.1:{port}: cannot connect: "), done.stderr
    # What the command refuses before starting Python.
    for args, message in [
        (["--frames", "1-2", "-o", "plain.png"], "-o: 'plain.png' has no # for the frame number"),
        (["-o", "f_#.png"], "needs --frames (a shot to send to the cluster, e.g. --frames 1-240)"),
        (["--frames", "1-2", "-o", "f_#.png", "--svg", "f_#.svg"], "--svg is not supported on a cluster yet"),
    ]:
        done = cli("render", ORBIT, *args, "--scheduler", "tcp://127.0.0.1:1")
        assert done.returncode == 1 and done.stderr.startswith(
            "toonkit: --scheduler tcp://127.0.0.1:1: " + message), done.stderr


def test12_the_chunk_size_comes_from_a_probe_unless_chunk_is_given(client, tmp_path):
    # The rule (chunk_size): tasks of CHUNK_TARGET_SECONDS, but MIN_TASKS_PER_WORKER tasks a worker.
    assert (tkd.CHUNK_TARGET_SECONDS, tkd.MIN_TASKS_PER_WORKER) == (0.2, 4)
    assert tkd.chunk_size(0.02, 1000, 2) == 10      # 10 frames of 20 ms: 200 ms a task
    assert tkd.chunk_size(0.001, 10000, 1) == 200
    assert tkd.chunk_size(0.02, 40, 2) == 5         # 8 tasks for 2 workers
    assert tkd.chunk_size(1.5, 1000, 2) == 1        # a slow frame is a task of its own
    assert tkd.chunk_size(0.02, 3, 2) == 1
    assert tkd.chunk_size(None, 1000, 2) == 1       # no probe frame rendered
    out = tmp_path / "out"
    summary = tkd.render_shot(ORBIT, None, "1-40", out / "f_####.png", client=client, **SIZE)
    assert summary.ok and summary.rendered == list(range(1, 41))
    # A 64x48 frame takes a few ms: the 36 frames after the probe (two tasks of two frames,
    # one on each worker) go in chunks.
    assert summary.frame_seconds is not None and 0 < summary.frame_seconds < 0.1, summary
    assert summary.chunk == tkd.chunk_size(summary.frame_seconds, 36, 2) > 1, summary
    assert summary.tasks == 2 + -(-36 // summary.chunk)
    assert sorted(summary.per_worker) == sorted(client.scheduler_info()["workers"])  # a probe on each
    assert f"{summary.tasks} tasks, {summary.chunk} frames a task (probe: " in str(summary)
    reference = reference_frames(tmp_path, [1, 2, 40])
    for n in (1, 2, 40):
        assert (out / f"f_{n:04d}.png").read_bytes() == reference[n], f"frame {n}"
    # chunk= overrides: no probe, one task a frame.
    again = tkd.render_shot(ORBIT, None, "1-6", out / "g_####.png", client=client, chunk=1, **SIZE)
    assert again.rendered == list(range(1, 7)) and again.chunk == 1 and again.tasks == 6
    assert again.frame_seconds is None


def _fails_on_worker(address):
    def fn(channels, params):
        try:
            here = distributed.get_worker().address
        except ValueError:  # this process (the reference frames), not a worker
            here = None
        if here == address:
            raise RuntimeError(f"no GPU driver on {address}")
        return np.zeros_like(channels["Z"])
    return fn


def setup_fails_on_worker(address):
    return lambda: _register("t17_bad_worker", _fails_on_worker(address))


def test13_a_frame_that_fails_on_one_worker_is_retried_on_another(client, tmp_path):
    bad, good = sorted(client.scheduler_info()["workers"])
    _register("t17_bad_worker", _fails_on_worker(bad))
    style = {"edges": [{"plugin": "t17_bad_worker"}]}
    out = tmp_path / "out"
    summary = tkd.render_shot(ORBIT, style, "1-8", out / "f_####.png", client=client,
                              setup=setup_fails_on_worker(bad), **SIZE)
    assert summary.ok and summary.rendered == list(range(1, 9)), summary
    # The probe sends the first frame to each worker (in the order of their addresses), so
    # the bad worker failed frame 1 at least; every frame it failed was rendered by the other.
    assert list(summary.worker_failures) == [bad] and 1 in summary.worker_failures[bad], summary
    assert summary.attempts == {f: 2 for f in summary.worker_failures[bad]}
    assert summary.per_worker == {good: 8}
    assert {e["worker"] for e in manifest(out)["frames"].values()} == {good}
    assert f"\n  {bad} failed frames " in str(summary)
    reference = reference_frames(tmp_path, list(range(1, 9)), style=style)
    for n in range(1, 9):
        assert (out / f"f_{n:04d}.png").read_bytes() == reference[n], f"frame {n}"


def test14_a_frame_fails_for_good_after_max_tries_or_on_every_worker(client, tmp_path):
    setup_failing()
    style = {"edges": [{"plugin": "t17_fails"}]}
    workers = sorted(client.scheduler_info()["workers"])
    # max_tries=3 on two workers: the second attempt goes to the other worker, and then no
    # worker is left that has not failed it.
    summary = tkd.render_shot(ORBIT, style, "1-4", tmp_path / "a" / "f_#.png", client=client, chunk=2,
                              setup=setup_failing, raise_on_failure=False, **SIZE)
    assert summary.rendered == [1, 2, 4] and list(summary.failed) == [3]
    assert summary.attempts == {3: 2}
    assert summary.worker_failures == {w: [3] for w in workers}
    assert "bad data at frame 3" in summary.failed[3] and "(2 attempts)" in str(summary)
    # max_tries=1: no retry.
    once = tkd.render_shot(ORBIT, style, "1-4", tmp_path / "b" / "f_#.png", client=client, chunk=2,
                           setup=setup_failing, max_tries=1, raise_on_failure=False, **SIZE)
    assert once.rendered == [1, 2, 4] and list(once.failed) == [3] and once.attempts == {}
    assert len(once.worker_failures) == 1 and list(once.worker_failures.values()) == [[3]]
    with pytest.raises(ValueError, match="max_tries: expected a whole number from 1 up, got 0"):
        tkd.render_shot(ORBIT, style, "1-4", tmp_path / "c" / "f_#.png", max_tries=0)


def _sleeps_once(marker, seconds):
    def fn(channels, params):
        # The first worker to render frame 3 takes `seconds` over it, once.
        if tkd.current_frame() == 3:
            try:
                fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                pass
            else:
                os.write(fd, distributed.get_worker().address.encode())
                os.close(fd)
                time.sleep(seconds)
        return np.zeros_like(channels["Z"])
    return fn


def setup_sleeper(marker, seconds):
    return lambda: _register("t17_sleeper", _sleeps_once(marker, seconds))


def test15_a_frame_over_frame_timeout_is_abandoned_and_retried_elsewhere(client, tmp_path):
    marker = tmp_path / "slept"
    _register("t17_sleeper", _sleeps_once(str(tmp_path / "unused"), 0))
    style = {"edges": [{"plugin": "t17_sleeper"}]}
    out = tmp_path / "out"
    t0 = time.monotonic()
    summary = tkd.render_shot(ORBIT, style, "1-6", out / "f_####.png", client=client, chunk=2, frame_timeout=1.0,
                              setup=setup_sleeper(str(marker), 4.0), **SIZE)
    took = time.monotonic() - t0
    slow = marker.read_text()
    assert summary.ok and summary.rendered == list(range(1, 7)), summary
    assert summary.timed_out == {3: [slow]} and summary.worker_failures == {slow: [3]}
    assert summary.attempts == {3: 2}
    (entry,) = [e for e in manifest(out)["frames"].values() if e["frame"] == 3]
    assert entry["worker"] != slow  # written by the other worker
    assert took < 4.0, took  # the shot did not wait for the sleeping frame
    assert "; over frame_timeout: 3" in str(summary)
    # The abandoned task renames nothing once its sleep ends: no file changes, no temporary left.
    reference = reference_frames(tmp_path, list(range(1, 7)), style=style)
    written = {n: (out / f"f_{n:04d}.png").read_bytes() for n in range(1, 7)}
    assert written == reference
    stamp = (out / "f_0003.png").stat().st_mtime_ns
    # A task on the slow worker (one thread) runs once the abandoned one has ended.
    assert client.submit(os.getpid, workers=[slow], pure=False).result() in client.run(os.getpid).values()
    assert time.monotonic() - t0 >= 4.0
    assert (out / "f_0003.png").stat().st_mtime_ns == stamp
    assert outputs(out) == [f"f_{n:04d}.png" for n in range(1, 7)] + [tkd.MANIFEST_NAME]
    with pytest.raises(ValueError, match="frame_timeout: expected a number of seconds above 0 or None, got 0"):
        tkd.render_shot(ORBIT, None, "1-2", tmp_path / "c" / "f_#.png", frame_timeout=0)


def test16_a_progress_bar_and_frames_per_second_per_worker(client, tmp_path, capsys):
    pytest.importorskip("tqdm", reason="tqdm is not installed (Debian's python3-tqdm; scripts/setup.sh installs it)")
    summary = tkd.render_shot(ORBIT, None, "1-6", tmp_path / "a" / "f_#.png", client=client, chunk=2, progress=True,
                              **SIZE)
    err = capsys.readouterr().err
    assert "toonkit shot: 100%" in err and "6/6" in err, err
    fps = summary.per_worker_frames_per_second
    assert set(fps) == set(summary.per_worker)
    assert fps == {w: n / summary.seconds for w, n in summary.per_worker.items()}
    assert sum(fps.values()) == pytest.approx(summary.frames_per_second)
    for w, n in summary.per_worker.items():
        assert f"{w} {n} ({fps[w]:.2f} frames/s)" in str(summary)
    # The command line's side (toonkit.distributed.main): a bar with --progress, none by
    # default when stderr is not a terminal; the summary with each worker's frames/s.
    args = [str(ORBIT), "--frames", "1-3", "-o", str(tmp_path / "b" / "f_#.png"), "--scheduler",
            client.scheduler.address, "--width", "64", "--height", "48"]
    assert tkd.main(args + ["--progress"]) == 0
    err = capsys.readouterr().err
    assert "toonkit shot: 100%" in err and "3/3" in err, err
    assert "toonkit: 3 frames: 3 rendered" in err and " frames/s)" in err.split("per worker: ")[1], err
    assert tkd.main(args + ["--no-resume"]) == 0
    err = capsys.readouterr().err
    assert "toonkit shot" not in err and err.startswith("toonkit: 3 frames: 3 rendered"), err
    assert "per worker: tcp://127.0.0.1:" in err and " frames/s)" in err.split("per worker: ")[1], err


def write_shot_file(folder, doc):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scene.gltf").write_text(ORBIT.read_text())
    (folder / "scene.bin").write_bytes((ORBIT.parent / "scene.bin").read_bytes())
    (folder / "dark.json").write_text(json.dumps({"background": [0, 0, 0, 1]}))
    path = folder / "shot.json"
    path.write_text(json.dumps(doc))
    return path


def test17_a_shot_file_renders_its_shots_with_overrides_per_frame_range(client, tmp_path):
    doc = {"output_folder": "out", "shots": [
        {"name": "a", "scene": "scene.gltf", "frames": "1-4", "output": "a/f_####.png", "width": 64, "height": 48,
         "overrides": [{"frames": "3-4", "style": "dark.json"}]},
        {"name": "b", "scene": "scene.gltf", "frames": "2", "output": "b/g_##.png", "width": 32, "height": 24}]}
    path = write_shot_file(tmp_path / "job", doc)
    results = tkd.render_shot_file(path, client=client)
    assert [(name, s.rendered) for name, s in results] == [("a", [1, 2]), ("a", [3, 4]), ("b", [2])]
    out = tmp_path / "job" / "out"
    plain = reference_frames(tmp_path, [1, 2])
    (tmp_path / "dark").mkdir()
    dark = reference_frames(tmp_path / "dark", [3, 4], style={"background": [0, 0, 0, 1]})
    assert (out / "a" / "f_0001.png").read_bytes() == plain[1]
    assert (out / "a" / "f_0003.png").read_bytes() == dark[3]
    assert (out / "a" / "f_0004.png").read_bytes() == dark[4]
    assert outputs(out / "b") == ["g_02.png", tkd.MANIFEST_NAME]
    # The command's side: exit 0, one summary per segment; a rerun skips everything.
    assert tkd.shot_main([str(path), "--scheduler", client.scheduler.address]) == 0
    assert all(s.skipped and not s.rendered for _, s in tkd.render_shot_file(path, client=client))


@pytest.mark.parametrize("change, message", [
    ({"shots": [{"scene": "scene.gltf", "frames": "1-2", "output": "../f_#.png"}]},
     "$.shots[0].output: '../f_#.png' is outside the output folder"),
    ({"shots": [{"scene": "scene.gltf", "frames": "1-2", "output": "/tmp/f_#.png"}]},
     "$.shots[0].output: '/tmp/f_#.png' is outside the output folder"),
    ({"shots": [{"scene": "scene.gltf", "frames": "1-2", "output": "f.png"}]},
     "$.shots[0].output: expected a pattern with # for the frame number"),
    ({"shots": [{"scene": "scene.gltf", "frames": "1-2", "output": "f_#.png", "plugin": "/x/evil.so"}]},
     "$.shots[0].plugin: unknown key"),
    ({"shots": [{"scene": "nothing.gltf", "frames": "1-2", "output": "f_#.png"}]},
     "$.shots[0].scene: "),
    ({"shots": [{"scene": "scene.gltf", "frames": "2-1", "output": "f_#.png"}]}, "$.shots[0].frames: "),
    ({"shots": [{"scene": "scene.gltf", "frames": "1-4", "output": "f_#.png", "width": "64"}]},
     "$.shots[0].width: expected int, got '64'"),
    ({"shots": [{"scene": "scene.gltf", "frames": "1-4", "output": "f_#.png",
                 "overrides": [{"frames": "1-2", "ssaa": 2}, {"frames": "2-3", "ssaa": 3}]}]},
     "$.shots[0].overrides[1].frames: frame 2 is also in overrides[0]"),
    # link_1.gltf is a symbolic link to the scene.
    ({"output_folder": ".", "shots": [{"scene": "scene.gltf", "frames": "1-2", "output": "link_#.gltf"}]},
     "$.shots[0].output: frame 1's output"),
    ({"shots": []}, "$.shots: expected a list of one shot or more"),
])
def test18_a_shot_file_s_errors_name_the_file_and_the_json_path(tmp_path, change, message):
    path = write_shot_file(tmp_path / "job", dict({"output_folder": "out"}, **change))
    (tmp_path / "job" / "link_1.gltf").symlink_to("scene.gltf")
    with pytest.raises(tkd.ShotFileError) as caught:
        tkd.load_shot_file(path)
    assert str(caught.value).startswith(f"{path}: {message}"), str(caught.value)
    assert not (tmp_path / "job" / "out").exists() and not (tmp_path / "f_1.png").exists()
    assert (tmp_path / "job" / "scene.gltf").read_text() == ORBIT.read_text()


def test19_toonkit_shot_on_a_scheduler_and_on_an_embedded_cluster(cli, client, tmp_path):
    doc = {"output_folder": "out", "shots": [
        {"name": "a", "scene": "scene.gltf", "frames": "1-3", "output": "f_####.png", "width": 64, "height": 48}]}
    path = write_shot_file(tmp_path / "job", doc)
    done = cli("shot", path, "--scheduler", client.scheduler.address)
    assert done.returncode == 0, done.stderr
    assert done.stderr.startswith("toonkit: a: 3 frames: 3 rendered, 0 skipped"), done.stderr
    reference = reference_frames(tmp_path, [1, 2, 3])
    for n in (1, 2, 3):
        assert (tmp_path / "job" / "out" / f"f_{n:04d}.png").read_bytes() == reference[n]
    # The embedded cluster (no --scheduler), resuming: nothing left to render.
    done = cli("shot", path)
    assert done.returncode == 0 and "toonkit: a: 3 frames: 0 rendered, 3 skipped" in done.stderr, done.stderr
    # A refused file: one line naming it and the JSON path, exit 1, before any cluster.
    bad = write_shot_file(tmp_path / "bad", {"shots": [{"scene": "scene.gltf", "frames": "1", "output": "../x_#.png"}]})
    done = cli("shot", bad, "--scheduler", "tcp://127.0.0.1:1")
    assert done.returncode == 1
    assert done.stderr == f"toonkit: {bad}: $.shots[0].output: '../x_#.png' is outside the output folder " \
                          f"{tmp_path / 'bad'}\n", done.stderr


def self_signed(folder, name="cluster"):
    """A self-signed certificate for 127.0.0.1 and its key (PEM), made with the openssl
    command (Debian's openssl, which scripts/setup.sh installs): the cluster's CA and every
    member's certificate at once."""
    import shutil
    import subprocess
    if shutil.which("openssl") is None:
        pytest.skip("no openssl command (Debian's openssl; scripts/setup.sh installs it)")
    cert, key = folder / f"{name}.pem", folder / f"{name}.key"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
                    "-nodes", "-days", "1", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1",
                    "-keyout", str(key), "-out", str(cert)], check=True, capture_output=True)
    return cert, key


def test20_a_tls_scheduler_with_certificates_from_the_command_line_or_the_shot_file(cli, tmp_path, capsys):
    from distributed.security import Security
    cert, key = self_signed(tmp_path)
    files = {"tls_ca_file": str(cert), "tls_scheduler_cert": str(cert), "tls_scheduler_key": str(key),
             "tls_worker_cert": str(cert), "tls_worker_key": str(key), "tls_client_cert": str(cert),
             "tls_client_key": str(key)}
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       protocol="tls://", security=Security(require_encryption=True, **files),
                                       dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False})
    try:
        address = cluster.scheduler_address
        assert address.startswith("tls://127.0.0.1:")
        tls = ["--tls-ca-file", cert, "--tls-cert", cert, "--tls-key", key]
        out = tmp_path / "out"
        done = cli("render", ORBIT, "--frames", "1-4", "-o", out / "f_####.png", "--scheduler", address, *tls,
                   "--width", 64, "--height", 48)
        assert done.returncode == 0, done.stderr
        assert "4 frames: 4 rendered" in done.stderr and " on 2 workers)" in done.stderr
        assert "per worker: tls://127.0.0.1:" in done.stderr and "warning" not in done.stderr, done.stderr
        reference = reference_frames(tmp_path, [1, 2, 3, 4])
        for n in (1, 2, 3, 4):
            assert (out / f"f_{n:04d}.png").read_bytes() == reference[n], f"frame {n}"
        # From Python: connect() with the same files.
        with tkd.connect(address, tls_ca_file=cert, tls_cert=cert, tls_key=key, timeout=5) as c:
            assert tkd.render_shot(ORBIT, None, "1-4", out / "f_####.png", client=c, **SIZE).skipped == [1, 2, 3, 4]
        # The shot file names the files (relative to itself); the command line needs only the address.
        doc = {"output_folder": "out", "security": {"tls_ca_file": "tls/cluster.pem", "tls_cert": "tls/cluster.pem",
                                                    "tls_key": "tls/cluster.key"},
               "shots": [{"name": "a", "scene": "scene.gltf", "frames": "2-3", "output": "f_####.png", **SIZE}]}
        job = tmp_path / "job"
        (job / "tls").mkdir(parents=True)
        for p in (cert, key):
            (job / "tls" / p.name).write_bytes(p.read_bytes())
        path = write_shot_file(job, doc)
        done = cli("shot", path, "--scheduler", address)
        assert done.returncode == 0 and done.stderr.startswith("toonkit: a: 2 frames: 2 rendered"), done.stderr
        assert (job / "out" / "f_0002.png").read_bytes() == reference[2]

        # What is refused, one line each and exit 1 (toonkit.distributed.main, which the command
        # runs): no certificate; a certificate the cluster's CA did not sign; TLS files for a
        # tcp:// address; a file that is not there.
        def command(*args):
            code = tkd.main([str(ORBIT), "--frames", "1-2", "-o", str(tmp_path / "x" / "f_#.png"),
                             "--scheduler-timeout", "2", *map(str, args)])
            return code, capsys.readouterr().err
        assert command("--scheduler", address) == (1, (
            "toonkit: --scheduler a tls:// scheduler needs a CA certificate and a client certificate (tls_ca_file, "
            "tls_cert; tls_key unless the certificate file holds the key)\n"))
        other, other_key = self_signed(tmp_path, "stranger")
        code, err = command("--scheduler", address, "--tls-ca-file", cert, "--tls-cert", other, "--tls-key", other_key)
        assert code == 1 and err.startswith(f"toonkit: --scheduler {address}: cannot connect: "), err
        assert command("--scheduler", "tcp://127.0.0.1:1", *tls) == (1, (
            "toonkit: --scheduler tcp://127.0.0.1:1: --tls-ca-file, --tls-cert, --tls-key given but the address is "
            "not tls:// (a tcp:// connection would not use them)\n"))
        code, err = command("--scheduler", address, "--tls-ca-file", tmp_path / "none.pem", "--tls-cert", cert)
        assert code == 1 and f"{tmp_path / 'none.pem'}: no such file (tls_ca_file)" in err, err
        assert command(*tls) == (1, "toonkit: --tls-ca-file, --tls-cert, --tls-key: needs --scheduler "
                                    "tls://HOST:PORT (the embedded cluster stays on 127.0.0.1)\n")
        assert not (tmp_path / "x").exists()
        bad = write_shot_file(tmp_path / "bad", dict(doc, security={"tls_cert": "gone.pem"}))
        with pytest.raises(tkd.ShotFileError, match=r"\$\.security\.tls_cert: .*gone\.pem: no such file"):
            tkd.load_shot_file(bad)
    finally:
        cluster.close()


def test21_a_plain_tcp_address_to_another_machine_warns(cli, tmp_path):
    assert tkd._loopback("127.0.0.1") and tkd._loopback("127.3.0.1") and tkd._loopback("[::1]")
    assert tkd._loopback("localhost") and not tkd._loopback("192.0.2.1") and not tkd._loopback("10.1.2.3")
    # 192.0.2.1 (TEST-NET-1) answers nothing: the warning, then the connection's failure.
    done = cli("render", ORBIT, "--frames", "1-2", "-o", tmp_path / "f_#.png", "--scheduler", "tcp://192.0.2.1:8786",
               "--scheduler-timeout", 0.5)
    assert done.returncode == 1
    warning, failure = done.stderr.splitlines()
    assert warning == ("toonkit: warning: --scheduler tcp://192.0.2.1:8786: a plain tcp:// connection to another "
                       "machine is neither encrypted nor authenticated (anyone on the network can read the frames "
                       "and run code on the workers); use tls:// with --tls-ca-file, --tls-cert and --tls-key")
    assert failure.startswith("toonkit: --scheduler tcp://192.0.2.1:8786: cannot connect: "), failure
    with pytest.warns(tkd.InsecureSchedulerWarning, match="192.0.2.1:8786: a plain tcp:// connection"):
        with pytest.raises(toonkit.Error, match="cannot connect"):
            tkd.connect("tcp://192.0.2.1:8786", timeout=0.5)


def _gate(name):
    distributed.Event(name).wait()
    return name


def test22_a_higher_priority_shot_s_frames_render_first(tmp_path):
    import dask
    doc = {"output_folder": "out", "shots": [
        {"name": "low", "scene": "scene.gltf", "frames": "1-5", "output": "low/f_####.png", **SIZE},
        {"name": "high", "scene": "scene.gltf", "frames": "1-5", "output": "high/f_####.png", "priority": 10, **SIZE}]}
    path = write_shot_file(tmp_path / "job", doc)
    # One worker thread, and no queue on the scheduler (worker-saturation inf): every task
    # goes to the worker at once, which runs its ready tasks highest priority first.
    with dask.config.set({"distributed.scheduler.worker-saturation": float("inf")}):
        cluster = tkd.local_cluster(1)
    try:
        with distributed.Client(cluster) as c:
            c.wait_for_workers(1)
            # The worker is kept busy until both shots' tasks are on it.
            gate = c.submit(_gate, "t22-gate", pure=False)
            import threading
            results = []
            t = threading.Thread(target=lambda: results.append(tkd.render_shot_file(path, client=c, chunk=1)))
            t.start()

            def ready(dask_worker):
                return sorted(ts.key for ts in dask_worker.state.tasks.values() if ts.state == "ready")
            deadline = time.monotonic() + 30
            while len(next(iter(c.run(ready).values()))) < 10 and time.monotonic() < deadline:
                time.sleep(0.05)
            assert len(next(iter(c.run(ready).values()))) == 10, c.run(ready)
            distributed.Event("t22-gate", client=c).set()
            assert gate.result() == "t22-gate"
            t.join(60)
    finally:
        cluster.close()
    (result,) = results
    assert [(name, s.rendered) for name, s in result] == [("low", [1, 2, 3, 4, 5]), ("high", [1, 2, 3, 4, 5])]
    out = tmp_path / "job" / "out"
    stamps = sorted((p.stat().st_mtime_ns, p.parent.name, p.name) for p in out.glob("*/f_*.png"))
    assert [shot for _, shot, _ in stamps] == ["high"] * 5 + ["low"] * 5, stamps
    with pytest.raises(tkd.ShotFileError, match=r"\$\.shots\[0\]\.priority: expected a whole number"):
        tkd.load_shot_file(write_shot_file(tmp_path / "bad", {"shots": [dict(doc["shots"][0], priority="high")]}))


def test23_write_on_client_the_workers_send_the_bytes_and_this_process_writes_them(client, tmp_path):
    out = tmp_path / "out"
    summary = tkd.render_shot(ORBIT, None, "1-6", out / "f_####.png", client=client, chunk=2, write_on="client", **SIZE)
    assert summary.ok and summary.rendered == list(range(1, 7))
    reference = reference_frames(tmp_path, list(range(1, 7)))
    for n in range(1, 7):
        assert (out / f"f_{n:04d}.png").read_bytes() == reference[n], f"frame {n}"
    assert summary.received_bytes == sum(len(b) for b in reference.values())
    assert " KiB a frame sent to the client" in str(summary)
    assert outputs(out) == [f"f_{n:04d}.png" for n in range(1, 7)] + [tkd.MANIFEST_NAME]
    # The manifest is the same as when the workers write: a rerun either way resumes.
    assert tkd.render_shot(ORBIT, None, "1-6", out / "f_####.png", client=client, **SIZE).skipped == list(range(1, 7))
    # By default the workers write (nothing comes back), and the command line chooses with --write-on.
    assert tkd.render_shot(ORBIT, None, "1-2", tmp_path / "w" / "f_#.png", client=client, **SIZE).received_bytes == 0
    with pytest.raises(ValueError, match="write_on: expected 'workers' or 'client', got 'nfs'"):
        tkd.render_shot(ORBIT, None, "1-2", tmp_path / "f_#.png", write_on="nfs")


def start_scheduler(folder):
    """A dask scheduler process of its own on 127.0.0.1 and one worker process (no nanny):
    (scheduler, worker, address)."""
    import subprocess
    info = folder / "scheduler.json"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file", str(info)],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                address = json.loads(info.read_text())["address"]
                break
            except (OSError, ValueError, KeyError):
                assert time.monotonic() < deadline, "the scheduler did not start"
                time.sleep(0.05)
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                   "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
        with distributed.Client(address, timeout=60) as c:
            c.wait_for_workers(1, timeout=60)
    except BaseException:
        for p in (worker, scheduler):
            if p is not None:
                p.kill()
                p.wait()
        raise
    return scheduler, worker, address


def written(folder):
    return sorted(p.name for p in folder.glob("f_*.png"))


def wait_for_frames(folder, n, process):
    """Until the manifest the shot writes as frames finish (at most once a second) has n frames."""
    def recorded():
        try:
            return len(manifest(folder)["frames"])
        except (OSError, ValueError):
            return 0
    deadline = time.monotonic() + 60
    while recorded() < n and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert process.poll() is None, "the shot ended before it could be interrupted"


def test24_the_scheduler_killed_mid_shot_fails_the_command_and_a_rerun_resumes(client, tmp_path):
    import subprocess
    from conftest import _cli_path
    out = tmp_path / "out"
    shot = ["render", ORBIT, "--frames", "1-300", "-o", out / "f_####.png", "--width", 96, "--height", 72,
            "--chunk", 1]
    scheduler, worker, address = start_scheduler(tmp_path)
    command = None
    try:
        command = subprocess.Popen([str(_cli_path()), *map(str, shot), "--scheduler", address, "--scheduler-timeout",
                                    "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        wait_for_frames(out, 1, command)
        scheduler.kill()
        _, err = command.communicate(timeout=60)
    finally:
        if command is not None and command.poll() is None:
            command.kill()
        scheduler.kill()
        scheduler.wait()
        worker.kill()  # its frames are this test's files: it must not outlive it
        worker.wait()
    assert command.returncode == 1
    lines = err.splitlines()
    assert len(lines) == 1, err
    (line,) = lines
    assert line.startswith(f"toonkit: the connection to the scheduler {address} was lost mid-shot: "), err
    assert line.endswith(f" frames to render were written and are in {out / tkd.MANIFEST_NAME}; no file is "
                         f"half-written; run the same command again to render the rest"), err
    recorded = sorted(manifest(out)["frames"])
    assert 1 <= len(recorded) < 300
    assert f": {len(recorded)} of the 300 frames" in line
    # Every output there is whole (the worker's last frame, written after the scheduler went, too).
    for name in written(out):
        tkd._verify(str(out / name), name, 96, 72)
    # The rerun (on another cluster) renders only what the manifest does not have.
    done = subprocess.run([str(_cli_path()), *map(str, shot), "--scheduler", client.scheduler.address],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"300 frames: {300 - len(recorded)} rendered, {len(recorded)} skipped" in done.stderr, done.stderr
    assert outputs(out) == [f"f_{n:04d}.png" for n in range(1, 301)] + [tkd.MANIFEST_NAME]
    reference = reference_frames(tmp_path, [1, 300], width=96, height=72)
    assert (out / "f_0001.png").read_bytes() == reference[1] and (out / "f_0300.png").read_bytes() == reference[300]


def test25_the_client_stopped_mid_shot_says_so_and_a_rerun_resumes(client, tmp_path):
    import subprocess
    from conftest import _cli_path
    out = tmp_path / "out"
    shot = [str(_cli_path()), "render", str(ORBIT), "--frames", "1-300", "-o", str(out / "f_####.png"), "--width",
            "96", "--height", "72", "--chunk", "1", "--scheduler", client.scheduler.address]
    command = subprocess.Popen(shot, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_frames(out, 1, command)
        command.terminate()
        _, err = command.communicate(timeout=60)
    finally:
        if command.poll() is None:
            command.kill()
    assert command.returncode == 143
    assert err == ("toonkit: interrupted (SIGTERM): the frames finished are in the manifest beside the outputs and "
                   "no file is half-written; run the same command again to render the rest\n"), err
    recorded = sorted(manifest(out)["frames"])
    assert 1 <= len(recorded) < 300 and set(recorded) <= set(written(out))
    # The workers stop the shot's tasks (the scheduler releases them once the client goes);
    # one may still finish its frame: a whole file, its temporary renamed.
    def busy(dask_scheduler):
        return sum(len(ws.processing) for ws in dask_scheduler.workers.values())
    deadline = time.monotonic() + 30
    while client.run_on_scheduler(busy) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [n for n in outputs(out) if tkd._TMP_MARK in n]
    done = subprocess.run(shot, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"300 frames: {300 - len(recorded)} rendered, {len(recorded)} skipped" in done.stderr, done.stderr


def test26_the_command_line_passes_the_cluster_options_through(cli, client, tmp_path):
    address = client.scheduler.address
    out = tmp_path / "out"
    done = cli("render", ORBIT, "--frames", "1-4", "-o", out / "f_####.png", "--scheduler", address, "--width", 64,
               "--height", 48, "--chunk", 2, "--max-tries", 1, "--frame-timeout", 60, "--priority", 3,
               "--write-on", "client", "--no-progress")
    assert done.returncode == 0, done.stderr
    assert "4 frames: 4 rendered" in done.stderr and "; 2 tasks, 2 frames a task" in done.stderr, done.stderr
    assert " KiB a frame sent to the client" in done.stderr
    done = cli("render", ORBIT, "--frames", "5-6", "-o", out / "f_####.png", "--scheduler", address, "--width", 64,
               "--height", 48, "--progress")
    assert done.returncode == 0 and "toonkit shot: 100%" in done.stderr, done.stderr
    # Without --scheduler they mean nothing: refused.
    for option in (["--chunk", 2], ["--priority", 1], ["--write-on", "client"], ["--tls-cert", "c.pem"],
                   ["--frame-timeout", 5], ["--max-tries", 2], ["--progress"]):
        done = cli("render", ORBIT, "--frames", "1-2", "-o", tmp_path / "l_#.png", *option)
        assert done.returncode == 1 and done.stderr == (
            f"toonkit: {option[0]}: needs --scheduler (a shot on a Dask cluster)\n"), done.stderr
    # Each option of toonkit.distributed's commands is one of the C++ command's, and the other way round.
    import argparse
    p = argparse.ArgumentParser()
    tkd._cluster_arguments(p)
    shared = {o for a in p._actions for o in a.option_strings if o.startswith("--") and o != "--help"}
    for command, extra in (("render", {"--chunk", "--priority"}), ("shot", set())):
        text = cli(command, "--help").stdout
        flags = {w.rstrip(",=:") for w in text.split() if w.startswith("--")}
        assert shared | extra <= flags, (command, sorted(shared | extra - flags))
        assert not {f for f in flags - shared - extra if "tls" in f or "scheduler" in f}
    assert all(f"`{o}`" in (SOURCE_DIR / "docs" / "design.md").read_text() for o in shared | {"--chunk", "--priority"})

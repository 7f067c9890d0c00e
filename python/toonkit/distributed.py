"""Shots rendered on a Dask cluster (issue 25): frames split into tasks, the
scene and style loaded once per worker, outputs written atomically to a shared
folder (or, write_on="client", sent back for this process to write), a manifest beside
them so that a rerun resumes; tls:// schedulers through Dask's Security (connect).

    from toonkit.distributed import render_shot
    summary = render_shot("shot.gltf", "style.json", "1-240", "out/f_####.png",
                          width=1280, height=720)          # an embedded LocalCluster
    summary = render_shot(..., client=Client("tcp://farm:8786"))  # an existing cluster

Needs dask.distributed (Debian: python3-distributed, python3-dask);
`import toonkit` does not import this module. docs/design.md, "Distributed
shots", says what is kept where and why.
"""

import asyncio as _asyncio
import hashlib as _hashlib
import json as _json
import math as _math
import os as _os
import sys as _sys
import threading as _threading
import time as _time
import uuid as _uuid

import numpy as _np
from distributed import Client, LocalCluster, WorkerPlugin, as_completed, get_worker

from . import Error, Scene, Style, __version__, frame_numbers
from . import _toonkit

__all__ = ["CHUNK_TARGET_SECONDS", "DEFAULT_LOCAL_WORKERS", "InsecureSchedulerWarning", "MANIFEST_NAME",
           "MIN_TASKS_PER_WORKER", "SchedulerLostError", "ShotError", "ShotFileError", "ShotSummary", "chunk_size",
           "connect", "current_frame", "frame_path", "load_shot_file", "local_cluster", "main", "render_shot",
           "render_shot_file", "security", "shot_main"]

MANIFEST_NAME = "toonkit_manifest.json"
_TMP_MARK = ".toonkit-tmp-"
_PLUGIN_PREFIX = "toonkit-shot-"
# Embedded cluster: one single-thread worker process per core (each rendering with one
# thread of toonkit's pool), which bench/figures/issue25/README.md measured faster on a
# 2-core machine than one worker process rendering with every core: one worker's PNG
# encoding and reading back overlap another's render.
DEFAULT_LOCAL_WORKERS = _os.cpu_count() or 1
# The chunk size when not given (chunk_size): tasks of at least this many seconds of
# rendering (Dask costs about 1-2 ms a task here, under 1% of that), but at least this many
# tasks per worker (so that the workers stay balanced and a lost task costs little).
CHUNK_TARGET_SECONDS = 0.2
MIN_TASKS_PER_WORKER = 4

_current = _threading.local()


def current_frame():
    """The frame number being rendered by render_shot on this thread, or None:
    for a Python plugin whose work depends on the frame (a worker's `setup`
    registers it)."""
    return getattr(_current, "frame", None)


def frame_path(pattern, frame):
    """`pattern` with its last run of '#' replaced by `frame`, zero-padded to the
    run's length (a longer number written whole): toonkit::frame_path, as
    `toonkit render --frames -o` names its files."""
    pattern = _os.fspath(pattern)
    end = pattern.rfind("#")
    if end < 0:
        raise Error(f"output pattern '{pattern}' has no # for the frame number (e.g. out/f_####.png)")
    start = end
    while start > 0 and pattern[start - 1] == "#":
        start -= 1
    width = end - start + 1
    return f"{pattern[:start]}{frame:0{width}d}{pattern[end + 1:]}"


class ShotSummary:
    """What render_shot did: `rendered` and `skipped` (frames already done, from the
    manifest) as sorted lists of frame numbers, `failed` ({frame: message}, the last
    attempt's), `per_worker` ({worker: frames rendered}), `seconds`, `frames_per_second`
    (rendered frames over the wall time), `manifest` (its path), `retried` (frames whose
    task Dask ran again after a worker was lost), `workers` (how many the cluster had when
    the shot started; 0 when nothing was left to render), `chunk` (frames per task after
    the probe; 0 when nothing was rendered), `frame_seconds` (the probe's median time of a
    frame, rendered, written, read back and renamed; None when no probe ran or none of its
    frames was written), `tasks` (Dask
    tasks submitted), `worker_failures` ({worker: frames that failed there}), `attempts`
    ({frame: attempts} for the frames tried more than once after failing) and `timed_out`
    ({frame: workers on which it went over frame_timeout}) and `received_bytes` (the frames' bytes
    the workers sent this process with write_on="client"; 0 when they wrote them)."""

    def __init__(self, rendered, skipped, failed, per_worker, seconds, manifest, retried, workers=0, *, chunk=0,
                 frame_seconds=None, tasks=0, worker_failures=None, attempts=None, timed_out=None, received_bytes=0):
        self.rendered = sorted(rendered)
        self.skipped = sorted(skipped)
        self.failed = dict(sorted(failed.items()))
        self.per_worker = dict(sorted(per_worker.items()))
        self.seconds = seconds
        self.manifest = manifest
        self.retried = sorted(retried)
        self.workers = workers
        self.chunk = chunk
        self.frame_seconds = frame_seconds
        self.tasks = tasks
        self.worker_failures = {w: sorted(f) for w, f in sorted((worker_failures or {}).items())}
        self.attempts = dict(sorted((attempts or {}).items()))
        self.timed_out = {f: list(w) for f, w in sorted((timed_out or {}).items())}
        self.received_bytes = received_bytes

    @property
    def frames_per_second(self):
        return len(self.rendered) / self.seconds if self.seconds > 0 else 0.0

    @property
    def per_worker_frames_per_second(self):
        """{worker: frames it rendered over the shot's wall time} (they add up to
        frames_per_second)."""
        return {w: (n / self.seconds if self.seconds > 0 else 0.0) for w, n in self.per_worker.items()}

    @property
    def ok(self):
        return not self.failed

    def __str__(self):
        total = len(self.rendered) + len(self.skipped) + len(self.failed)
        text = (f"{total} frames: {len(self.rendered)} rendered, {len(self.skipped)} skipped (done before), "
                f"{len(self.failed)} failed in {self.seconds:.2f} s ({self.frames_per_second:.2f} frames/s"
                f"{f' on {self.workers} workers' if self.workers else ''})")
        if self.tasks:
            text += f"; {self.tasks} tasks, {self.chunk} frames a task"
            if self.frame_seconds is not None:
                text += f" (probe: {1000 * self.frame_seconds:.1f} ms a frame)"
        if self.per_worker:
            fps = self.per_worker_frames_per_second
            text += "; per worker: " + ", ".join(f"{w} {n} ({fps[w]:.2f} frames/s)" for w, n in self.per_worker.items())
        if self.retried:
            text += f"; retried after a lost worker: {_ranges(self.retried)}"
        if self.timed_out:
            text += f"; over frame_timeout: {_ranges(self.timed_out)}"
        if self.received_bytes:
            text += f"; {self.received_bytes / max(1, len(self.rendered)) / 1024:.1f} KiB a frame sent to the client"
        for worker, frames in self.worker_failures.items():
            text += f"\n  {worker} failed frames {_ranges(frames)}"
        for frame, message in self.failed.items():
            text += f"\n  frame {frame}: {message}"
            if frame in self.attempts:
                text += f" ({self.attempts[frame]} attempts)"
        return text

    __repr__ = __str__


class _SchedulerLost(Exception):
    """The client lost its scheduler mid-shot (render_shot turns it into SchedulerLostError)."""


class ShotError(Error):
    """render_shot's frames that failed; `summary` is the ShotSummary (the frames
    that did render are written and in the manifest)."""

    def __init__(self, summary):
        failed = list(summary.failed)
        super().__init__(f"{len(failed)} of {len(failed) + len(summary.rendered) + len(summary.skipped)} frames "
                         f"failed ({_ranges(failed)}):\n" + "\n".join(
                             f"  frame {f}: {m}" for f, m in summary.failed.items()))
        self.summary = summary


class SchedulerLostError(Error):
    """The scheduler was lost mid-shot: `summary` is the ShotSummary of what was written
    before (those frames are in the manifest; a rerun renders the rest)."""

    def __init__(self, summary, reason, to_render):
        super().__init__(f"{reason} mid-shot: {len(summary.rendered)} of the {to_render} frames to render were "
                         f"written and are in {summary.manifest}; no file is half-written; run the same "
                         f"command again to render the rest")
        self.summary = summary


def _ranges(frames):
    out, frames = [], sorted(frames)
    i = 0
    while i < len(frames):
        j = i
        while j + 1 < len(frames) and frames[j + 1] == frames[j] + 1:
            j += 1
        out.append(str(frames[i]) if i == j else f"{frames[i]}-{frames[j]}")
        i = j + 1
    return ", ".join(out)


def _sha256_file(path):
    h = _hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _scene_digest(scene_path):
    """The scene file's bytes, and for a .gltf the files its buffers and images
    name by relative uri (a changed scene.bin changes the digest too)."""
    h = _hashlib.sha256()
    h.update(_sha256_file(scene_path).encode())
    if _os.fspath(scene_path).lower().endswith(".gltf"):
        try:
            with open(scene_path, "rb") as f:
                doc = _json.load(f)
        except (ValueError, OSError):
            return h.hexdigest()  # the loader will say what is wrong
        folder = _os.path.dirname(_os.path.abspath(scene_path))
        for kind in ("buffers", "images"):
            for item in doc.get(kind, []) if isinstance(doc, dict) else []:
                uri = item.get("uri") if isinstance(item, dict) else None
                if isinstance(uri, str) and not uri.startswith("data:"):
                    path = _os.path.join(folder, uri)
                    h.update(uri.encode())
                    h.update(_sha256_file(path).encode() if _os.path.isfile(path) else b"missing")
    return h.hexdigest()


def _frame_inputs_digest(shot_digest, frame):
    return _hashlib.sha256(f"{shot_digest}\nframe {frame}".encode()).hexdigest()


def _temp_glob_prefix(final):
    folder, name = _os.path.split(final)
    return folder, "." + name + _TMP_MARK


def _verify(path, name, width, height, expected=None):
    """The file at `path` decodes and is width x height; with `expected` (the frame's
    8-bit codes, to_srgb8()), its pixels are those codes. Raises Error naming the
    output `name` otherwise. Reads with OpenImageIO's Python module (the codes as they
    are, a few ms a frame), else with toonkit's reader."""
    try:
        import OpenImageIO as oiio
    except ImportError:
        oiio = None
    if oiio is not None:
        # ImageInput, not ImageBuf: no image cache that would hand back an older file's
        # pixels under the same name.
        inp = oiio.ImageInput.open(path)
        if inp is None:
            raise Error(f"{name}: written but does not decode: {oiio.geterror()}")
        try:
            # The file's own type: converting to float would cost twice the decoding.
            pixels = inp.read_image(oiio.UINT8 if expected is not None else inp.spec().format)
            problem = inp.geterror() if pixels is None else ""
        finally:
            inp.close()
        if pixels is None:
            raise Error(f"{name}: written but does not decode: {problem}")
        if pixels.ndim == 2:
            pixels = pixels[:, :, None]
        size = pixels.shape[:2]
    else:
        try:
            planes = _toonkit._read_image(path)
        except Error as e:
            raise Error(f"{name}: written but does not decode: {e}") from None
        pixels = None
        size = next(iter(planes.values())).shape
    if tuple(size) != (height, width):
        raise Error(f"{name}: written but decodes as {size[1]}x{size[0]}, expected {width}x{height}")
    if expected is not None and pixels is not None and not _np.array_equal(pixels, expected):
        raise Error(f"{name}: written but its pixels read back are not the frame's")


class _ShotWorker(WorkerPlugin):
    """Per-worker state of one shot, kept by Dask (Worker.plugins[name]): the scene
    and style, loaded at the worker's first task of the shot and kept for its
    later tasks; a toonkit shot (posed working copy) per worker thread."""

    def __init__(self, name, scene_path, style_json, style_source, fps, animation, options, setup):
        self.name = name
        self.scene_path = scene_path
        self.style_json = style_json
        self.style_source = style_source
        self.fps = fps
        self.animation = animation
        self.options = options
        self.user_setup = setup
        self._lock = None
        self._loaded = None
        self._failed = None
        self._shots = None

    def __getstate__(self):
        state = dict(self.__dict__)
        state.update(_lock=None, _loaded=None, _failed=None, _shots=None)
        return state

    def setup(self, worker):
        self._lock = _threading.Lock()
        self._shots = {}
        self.worker_name = worker.address

    def teardown(self, worker):
        self._shots = {}
        self._loaded = None

    def shot(self):
        """(scene, style) loaded once; a _Shot for this thread."""
        with self._lock:
            if self._failed is not None:  # a scene that does not load fails every frame at once
                raise Error(self._failed)
            if self._loaded is None:
                try:
                    if self.user_setup is not None:
                        try:
                            self.user_setup()
                        except Exception as e:
                            raise Error(f"the worker's setup {getattr(self.user_setup, '__name__', '')} "
                                        f"raised {type(e).__name__}: {e}") from e
                    scene = Scene.load(self.scene_path)
                    style = Style.parse(self.style_json, source=self.style_source)
                except Error as e:
                    self._failed = str(e)
                    raise
                self._loaded = (scene, style)
            ident = _threading.get_ident()
            if ident not in self._shots:
                self._shots[ident] = _toonkit._Shot(self._loaded[0], self.fps, self.animation, **self.options)
            return self._shots[ident], self._loaded[1]


def _abandoned(worker, key):
    """Whether the client gave up on task `key` (frame_timeout: the scheduler released it)."""
    try:
        ts = worker.state.tasks.get(key)
    except AttributeError:  # a Dask without Worker.state
        return False
    return ts is None or ts.state in ("cancelled", "released", "forgotten")


def _render_chunk(plugin_name, frames, pattern, write_options, inputs, verify, watch=False, to_client=False):
    """One task: renders `frames` on this worker, each written to a temporary file
    beside its output, read back, then renamed over it. Returns one record a
    frame: {'frame', 'ok', 'message' | 'output_sha256', 'worker', 'seconds'} and, when it is
    written, 'frame_seconds' (render, write, read back, rename: without loading the scene).
    With `watch` (frame_timeout) it logs an event (topic: the plugin's name) as each frame
    starts, and stops without renaming once the client has abandoned the task. With
    `to_client` (write_on="client") the temporary file is in this worker's own temporary
    folder, and its bytes go back in the record ('data') instead of being renamed."""
    worker = get_worker()
    plugin = worker.plugins[plugin_name]
    key = worker.get_current_task() if watch else None
    out = []
    try:
        _render_frames(worker, plugin, plugin_name, frames, pattern, write_options, inputs, verify, watch, key, out,
                       to_client)
    finally:
        if watch:  # the worker is free again (for an abandoned task too)
            worker.log_event(plugin_name, {"key": key, "end": True, "worker": plugin.worker_name})
    return out


def _render_frames(worker, plugin, plugin_name, frames, pattern, write_options, inputs, verify, watch, key, out,
                   to_client):
    for frame in frames:
        if watch:  # frame_timeout: the client times each frame from this event
            if _abandoned(worker, key):
                break
            worker.log_event(plugin_name, {"key": key, "frame": frame, "worker": plugin.worker_name})
        t0 = _time.perf_counter()
        record = {"frame": frame, "worker": plugin.worker_name, "inputs_sha256": inputs[str(frame)]}
        final = frame_path(pattern, frame)
        folder, prefix = _temp_glob_prefix(final)
        if to_client:  # no folder shared with the client: this worker's own
            import tempfile
            folder = tempfile.gettempdir()
        temp = _os.path.join(folder, f"{prefix}{_uuid.uuid4().hex}{_os.path.splitext(final)[1]}")
        try:
            shot, style = plugin.shot()
            t_frame = _time.perf_counter()
            _current.frame = frame
            try:
                image = shot.render(frame, style)
            finally:
                _current.frame = None
            image.write(temp, **write_options)
            if verify != "none":
                pixels = verify == "pixels" and write_options.get("bits", 8) == 8 and final.lower().endswith(".png")
                _verify(temp, final, image.width, image.height, image.to_srgb8() if pixels else None)
            digest = _sha256_file(temp)
            if watch and _abandoned(worker, key):  # over frame_timeout: retried elsewhere, not renamed
                raise Error(f"{final}: abandoned (over frame_timeout)")
            if to_client:
                with open(temp, "rb") as f:
                    record["data"] = f.read()
                _os.unlink(temp)
            else:
                _os.replace(temp, final)
            record.update(ok=True, output_sha256=digest, frame_seconds=_time.perf_counter() - t_frame)
        except Exception as e:  # noqa: BLE001 -- reported per frame, the shot goes on
            try:
                _os.unlink(temp)
            except OSError:
                pass
            record.update(ok=False, message=f"{type(e).__name__}: {e}" if not isinstance(e, Error) else str(e))
        record["seconds"] = _time.perf_counter() - t0
        out.append(record)


def _load_manifest(path):
    try:
        with open(path, encoding="utf-8") as f:
            doc = _json.load(f)
    except FileNotFoundError:
        return {}, {}
    except ValueError as e:
        raise Error(f"{path}: not a toonkit manifest ({e}); delete it to render every frame again") from None
    if not isinstance(doc, dict) or doc.get("format") != "toonkit shot manifest 1":
        raise Error(f"{path}: not a toonkit manifest (no 'format': 'toonkit shot manifest 1')")
    frames, shots = doc.get("frames", {}), doc.get("shots", {})
    return (frames if isinstance(frames, dict) else {}), (shots if isinstance(shots, dict) else {})


_manifest_lock = _threading.Lock()


def _write_manifest(path, updates, shots):
    """The manifest with `updates` (an output's file name -> its record: the frames this call
    of render_shot finished) merged into the one on disk (several shots may share a folder,
    and render_shot_file runs its shots at once), written to a temporary file and renamed over
    the old one. `shots` maps a shot's digest to its inputs."""
    with _manifest_lock:
        frames, known = _load_manifest(path)
        frames.update(updates)
        known.update(shots)
        used = {r.get("shot") for r in frames.values()}
        doc = {"format": "toonkit shot manifest 1", "frames": {k: frames[k] for k in sorted(frames)},
               "shots": {k: v for k, v in known.items() if k in used}}
        temp = f"{path}{_TMP_MARK}{_uuid.uuid4().hex}"
        with open(temp, "w", encoding="utf-8") as f:
            _json.dump(doc, f, indent=1)
            f.flush()
            _os.fsync(f.fileno())
        _os.replace(temp, path)


def _is_done(entry, final, inputs_digest):
    """A manifest entry stands when its inputs are these and its file is there,
    with the bytes recorded (read whole: a truncated or rewritten file fails)."""
    if not entry or entry.get("inputs_sha256") != inputs_digest:
        return False
    try:
        return _sha256_file(final) == entry.get("output_sha256")
    except OSError:
        return False


def _remove_temps(frames, pattern):
    """Temporary files a lost worker left beside this shot's outputs."""
    removed = []
    by_folder = {}
    for frame in frames:
        folder, prefix = _temp_glob_prefix(frame_path(pattern, frame))
        by_folder.setdefault(folder or ".", set()).add(prefix)
    for folder, prefixes in by_folder.items():
        try:
            names = _os.listdir(folder)
        except OSError:
            continue
        for name in names:
            if _TMP_MARK in name and any(name.startswith(p) for p in prefixes):
                try:
                    _os.unlink(_os.path.join(folder, name))
                    removed.append(name)
                except OSError:
                    pass
    return removed


def _style_json(style):
    """The style's JSON (what the workers parse and the digest covers) and its source."""
    if style is None:
        style = Style()
    elif isinstance(style, dict):
        style = Style(style)
    elif isinstance(style, (str, _os.PathLike)):
        style = Style.load(style)
    if isinstance(style, Style):
        return style.to_json(), style.source
    raise TypeError(f"render_shot: style: expected a path, a toonkit.Style, a dict or None, "
                    f"got {type(style).__name__}")


def _local_client(workers, threads):
    """An embedded LocalCluster of worker processes, one Dask thread each (toonkit's
    pool renders in parallel inside a frame)."""
    cores = _os.cpu_count() or 1
    n = workers or DEFAULT_LOCAL_WORKERS
    cluster = local_cluster(n)
    client = Client(cluster)
    client.wait_for_workers(n)
    return client, cluster, threads or max(1, cores // n)


def local_cluster(workers):
    """The embedded cluster: a LocalCluster of `workers` worker processes with one Dask
    thread each, scheduler and workers on 127.0.0.1 only, without the dashboard (its
    HTTP server on a free port of 127.0.0.1). The worker processes start without the
    MALLOC_TRIM_THRESHOLD_ Dask's nannies set by default (distributed.nanny.pre-spawn-environ):
    any value of it turns off glibc's growing of its mmap threshold, so that every large
    buffer of every frame (a decoded read-back, the PNG encoder's) is a fresh mapping whose
    pages fault in again; docs/design.md, "Distributed shots", has the measure. (A
    MALLOC_TRIM_THRESHOLD_ in this process's environment is inherited: set by the caller, or
    by a Dask nanny started in this process before, which puts its environment there.)"""
    import dask
    environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()
               if k != "MALLOC_TRIM_THRESHOLD_"}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False})


def chunk_size(frame_seconds, frames, workers):
    """Frames per task for `frames` frames still to render on `workers` workers when a frame
    takes `frame_seconds` to render (the probe's measure): enough frames that a task renders
    for CHUNK_TARGET_SECONDS (ceil(CHUNK_TARGET_SECONDS / frame_seconds)), but no more than
    leaves MIN_TASKS_PER_WORKER tasks per worker (frames // (MIN_TASKS_PER_WORKER x workers));
    at least 1. With no measure (None: no probe frame rendered) 1."""
    if frame_seconds is None:
        return 1
    by_time = _math.ceil(CHUNK_TARGET_SECONDS / max(frame_seconds, 1e-6))
    by_balance = frames // (MIN_TASKS_PER_WORKER * max(1, workers))
    return max(1, min(by_time, by_balance))


def render_shot(scene_path, style, frames, output_pattern, client=None, chunk=None, *, width=640, height=480,
                ssaa=1, camera=None, fps=24.0, animation="", threads=None, bits=8, png_compression=2,
                jpeg_quality=95, verify="decode", resume=True, setup=None, workers=None, max_tries=3,
                frame_timeout=None, progress=False, raise_on_failure=True, priority=0, write_on="workers"):
    """Renders the frames of a shot on a Dask cluster; returns a ShotSummary.

    scene_path      the scene file, read by every worker (a path they all see)
    style           a style file's path, a toonkit.Style, a dict or None (the default style)
    frames          'A-B', 'A-B:STEP', 'N' or an iterable of frame numbers (frame N at N / fps s)
    output_pattern  e.g. 'out/f_####.png': the last run of # is the frame number; its folder
                    must be one the workers share with the caller (made when missing)
    client          a distributed.Client; None starts an embedded LocalCluster of worker
                    processes (`workers` of them, DEFAULT_LOCAL_WORKERS by default), stopped
                    before returning
    chunk           frames per task; by default chosen from a probe (a task of the first two
                    frames on each worker): chunk_size(the second frame's time, median over the
                    workers; the frames left; the workers): tasks of CHUNK_TARGET_SECONDS but
                    at least MIN_TASKS_PER_WORKER tasks a worker
    width, height, ssaa, camera, fps, animation  as for render_sequence
    threads         toonkit's threads per render (0: all cores); by default all cores for the
                    embedded cluster divided among its workers, 0 on a given client
    bits, png_compression, jpeg_quality  Frame.write's
    verify          'decode' (each file read back whole: it must decode, at the frame's size),
                    'pixels' (and, for an 8-bit PNG, hold exactly the frame's to_srgb8() codes)
                    or 'none' (only the written bytes' digest)
    resume          skip frames the manifest (toonkit_manifest.json beside the outputs) records
                    with these inputs and whose file still has the recorded bytes
    setup           a callable run once on each worker before it loads the scene (e.g. to
                    register Python plugins the style uses); pickled to the workers
    max_tries       attempts of a frame that fails (an error on a worker) before it fails for
                    good; each retry goes to a worker it has not failed on, and a frame that
                    failed on every worker alive fails for good sooner
    frame_timeout   seconds a frame may take on a worker (from the moment the client hears it
                    started); a task over it is abandoned (cancelled; the worker renames
                    nothing of it), the frame counts as an attempt failed on that worker and
                    is retried elsewhere, the task's other frames are submitted again.
                    None: no limit. A render cannot be interrupted: the worker stays busy
                    until the abandoned frame's render returns
    progress        a tqdm progress bar on stderr (Debian: python3-tqdm) of the frames to render,
                    done or failed for good
    raise_on_failure  raise ShotError (with .summary) when a frame failed, else return
    priority        Dask's priority of the shot's tasks (a whole number; higher runs first): with
                    several shots on one cluster (render_shot_file, or several clients), a worker
                    that is free takes the highest-priority shot's frames first
    write_on        "workers" (the default): each worker writes its frames to the output folder,
                    which it shares with the caller; "client": for workers that share no disk
                    with the caller, a worker sends each frame's file back as bytes (verified on
                    the worker, its SHA-256 checked again here) and this process writes it

    The scheduler lost mid-shot (killed, its machine gone, the network cut) raises
    SchedulerLostError (with .summary): the frames finished before it are in the manifest,
    and a rerun renders the rest.

    Each frame is written to a temporary file in the output's folder, read back (it must
    decode at the frame's size, and for an 8-bit PNG hold the frame's codes), then renamed
    over the output (os.replace), so an output is never half-written and a lost worker
    leaves at most a temporary file, which render_shot removes. A frame that fails is
    reported with its number and message; the others go on.
    """
    t_start = _time.perf_counter()
    scene_path = _os.path.abspath(_os.fspath(scene_path))
    if not _os.path.isfile(scene_path):
        raise _toonkit.MissingFileError(f"{scene_path}: no such scene file")
    pattern = _os.path.abspath(_os.fspath(output_pattern))
    frame_path(pattern, 0)  # has a #
    numbers = frame_numbers(frames) if isinstance(frames, str) else [int(f) for f in frames]
    if not numbers:
        raise ValueError("render_shot: no frames")
    if len(set(numbers)) != len(numbers):
        raise ValueError("render_shot: frames: a frame number is given twice")
    if not fps > 0:
        raise ValueError(f"fps: expected a positive number, got {fps}")
    for what, value in (("chunk", chunk), ("workers", workers), ("max_tries", max_tries)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise ValueError(f"render_shot: {what}: expected a whole number from 1 up, got {value!r}")
    if frame_timeout is not None and (isinstance(frame_timeout, bool) or not isinstance(frame_timeout, (int, float))
                                      or not frame_timeout > 0):
        raise ValueError(f"render_shot: frame_timeout: expected a number of seconds above 0 or None, "
                         f"got {frame_timeout!r}")
    if isinstance(priority, bool) or not isinstance(priority, int):
        raise ValueError(f"render_shot: priority: expected a whole number, got {priority!r}")
    if write_on not in ("workers", "client"):
        raise ValueError(f"render_shot: write_on: expected 'workers' or 'client', got {write_on!r}")
    if verify not in ("decode", "pixels", "none"):
        raise ValueError(f"render_shot: verify: expected 'decode', 'pixels' or 'none', got {verify!r}")
    bar_class = None
    if progress:
        try:
            from tqdm import tqdm as bar_class
        except ImportError:
            raise Error("render_shot: progress=True needs tqdm (Debian: python3-tqdm; scripts/setup.sh "
                        "installs it)") from None
    style_json, style_source = _style_json(style)
    cam = camera.name if hasattr(camera, "name") else camera
    folder = _os.path.dirname(pattern)
    _os.makedirs(folder, exist_ok=True)
    manifest_path = _os.path.join(folder, MANIFEST_NAME)

    shot_inputs = {"scene": scene_path, "scene_sha256": _scene_digest(scene_path),
                   "style_sha256": _hashlib.sha256(style_json.encode()).hexdigest(), "width": width,
                   "height": height, "ssaa": ssaa, "camera": cam, "fps": fps, "animation": animation,
                   "bits": bits, "png_compression": png_compression, "jpeg_quality": jpeg_quality,
                   "pattern": pattern, "toonkit": __version__}
    shot_digest = _hashlib.sha256(_json.dumps(shot_inputs, sort_keys=True).encode()).hexdigest()
    inputs = {str(f): _frame_inputs_digest(shot_digest, f) for f in numbers}

    recorded, _ = _load_manifest(manifest_path)
    shots = {shot_digest: shot_inputs}
    skipped = [f for f in numbers if resume and _is_done(recorded.get(_os.path.basename(frame_path(pattern, f))),
                                                          frame_path(pattern, f), inputs[str(f)])]
    todo = [f for f in numbers if f not in set(skipped)]
    _remove_temps(numbers, pattern)

    rendered, failed, per_worker, retried, n_workers = [], {}, {}, [], 0
    size, frame_seconds, run, bar = 0, None, None, None
    own, lost, finished, received = None, None, {}, [0]
    try:
        if todo:
            if client is None:
                client, own, default_threads = _local_client(workers, threads)
            else:
                default_threads = 0
            options = {"width": width, "height": height, "ssaa": ssaa, "camera": cam,
                       "threads": default_threads if threads is None else threads}
            name = _PLUGIN_PREFIX + shot_digest[:16] + "-" + _uuid.uuid4().hex[:8]
            state = _ShotWorker(name, scene_path, style_json, style_source, fps, animation, options, setup)
            client.register_worker_plugin(state, name=name)
            _watch_retried(client)
            try:
                write_options = {"bits": bits, "png_compression": png_compression, "jpeg_quality": jpeg_quality}
                last_write = [0.0]

                def done(r):
                    """Records a frame written (with write_on="client", writes it first); returns
                    why it could not be, or None."""
                    f = r["frame"]
                    if "data" in r:
                        received[0] += len(r["data"])
                        problem = _write_returned(frame_path(pattern, f), r["data"], r["output_sha256"], r["worker"])
                        if problem:
                            return problem
                    rendered.append(f)
                    per_worker[r["worker"]] = per_worker.get(r["worker"], 0) + 1
                    finished[_os.path.basename(frame_path(pattern, f))] = {
                        "frame": f, "shot": shot_digest, "inputs_sha256": r["inputs_sha256"],
                        "output_sha256": r["output_sha256"], "worker": r["worker"],
                        "seconds": round(r["seconds"], 6),
                        "finished": _time.strftime("%Y-%m-%dT%H:%M:%SZ", _time.gmtime())}
                    if _time.monotonic() - last_write[0] > 1.0:
                        _write_manifest(manifest_path, finished, shots)
                        last_write[0] = _time.monotonic()
                    return None

                run = _Run(client, name, pattern, write_options, inputs, verify, max_tries, done, frame_timeout,
                           priority, write_on == "client")
                n_workers = len(run.alive())
                if bar_class is not None:
                    import sys
                    bar = bar_class(total=len(todo), unit="frame", desc="toonkit shot", file=sys.stderr,
                                    dynamic_ncols=True)

                    def advance(failed_count):
                        bar.update(len(rendered) + failed_count - bar.n)
                    run.progress = advance
                if chunk is None:
                    # The probe: a task of two frames on each worker (each loads the scene
                    # meanwhile); the second frame's time (the first pays for first-use costs)
                    # sizes the chunks of the rest (the median over the workers).
                    per = 2 if len(todo) >= 2 * n_workers else 1
                    probe = todo[:per * n_workers]
                    for i, worker in zip(range(0, len(probe), per), sorted(run.alive())):
                        run.submit(probe[i:i + per], {worker}, strict=False)
                    run.drain(probe_only=True)
                    times = sorted(run.probe_seconds)
                    frame_seconds = times[len(times) // 2] if times else None
                    rest = todo[len(probe):]
                    size = chunk_size(frame_seconds, len(rest), n_workers)
                else:
                    rest, size = todo, chunk
                for i in range(0, len(rest), size):
                    run.submit(rest[i:i + size])
                run.drain()
                if run.progress is not None:
                    run.progress(len(run.failed))
                failed.update(run.failed)
                try:
                    again = _tasks_retried(client, run.keys)
                    retried = sorted(f for key, part in run.keys.items() if key in again for f in part)
                except Exception:  # noqa: BLE001 -- a diagnostic only
                    retried = []
            except _SchedulerLost as e:
                lost = str(e)
            finally:
                if bar is not None:
                    bar.close()
                if client.status == "running":  # else there is no scheduler to tell
                    if run is not None:
                        run.close()
                    try:
                        client.unregister_worker_plugin(name)
                    except Exception:  # noqa: BLE001 -- a worker gone meanwhile
                        pass
    finally:
        if todo:
            _write_manifest(manifest_path, finished, shots)
        _remove_temps(numbers, pattern)
        if own is not None:
            client.close()
            own.close()
    summary = ShotSummary(rendered, skipped, failed, per_worker, _time.perf_counter() - t_start, manifest_path,
                          retried, n_workers, chunk=size if rendered or failed else 0, frame_seconds=frame_seconds,
                          tasks=len(run.keys) if run is not None else 0,
                          worker_failures=run.worker_failures if run is not None else None,
                          attempts={f: n for f, n in run.tries.items() if n > 1} if run is not None else None,
                          timed_out=run.timed_out if run is not None else None, received_bytes=received[0])
    if lost is not None:
        raise SchedulerLostError(summary, lost, len(todo))
    if failed and raise_on_failure:
        raise ShotError(summary)
    return summary


def _write_returned(final, data, digest, worker):
    """write_on="client": a frame's bytes from `worker` written to a temporary file beside
    its output and renamed over it; returns why not, or None."""
    if _hashlib.sha256(data).hexdigest() != digest:
        return f"{final}: the bytes {worker} sent are not those it wrote (SHA-256 differs)"
    folder, prefix = _temp_glob_prefix(final)
    temp = _os.path.join(folder, f"{prefix}{_uuid.uuid4().hex}{_os.path.splitext(final)[1]}")
    try:
        with open(temp, "wb") as f:
            f.write(data)
        _os.replace(temp, final)
    except OSError as e:
        try:
            _os.unlink(temp)
        except OSError:
            pass
        return f"{final}: cannot write the frame {worker} sent: {e.strerror or e}"
    return None


class _Run:
    """The client's side of one shot's tasks: submits them, collects their records, and
    retries a frame that failed on a worker elsewhere (that worker avoided for it: the retry
    is restricted to the other workers alive) until it has had `max_tries` attempts or no
    worker is left that has not failed it."""

    def __init__(self, client, name, pattern, write_options, inputs, verify, max_tries, done, frame_timeout=None,
                 priority=0, to_client=False):
        self.client, self.name, self.pattern = client, name, pattern
        self.priority, self.to_client = priority, to_client
        self.stop = getattr(_current, "stop", None)  # render_shot_file's: set when the caller is interrupted
        self.frame_timeout = frame_timeout
        self.progress = None       # called with the count of frames failed for good as tasks end
        self.started = {}          # task key -> (frame, worker, when the client heard it started)
        self.ended = set()         # task keys whose worker said they ended
        self.busy = {}             # worker -> the abandoned task it is still running
        self.timed_out = {}        # frame -> workers it went over frame_timeout on
        self._events = _threading.Lock()
        if frame_timeout is not None:
            client.subscribe_topic(name, self._on_event)
        self.write_options, self.inputs, self.verify = write_options, inputs, verify
        self.max_tries, self.done = max_tries, done
        self.futures = {}          # pending future -> (frames, workers it is restricted to or None, probe)
        self.keys = {}             # every task's key -> its frames
        self.ac = as_completed()
        self.failed = {}           # frame -> message, for good
        self.tries = {}            # frame -> attempts that came back
        self.failed_on = {}        # frame -> workers it failed on
        self.worker_failures = {}  # worker -> frames that failed there
        self.last_message = {}
        self.probe_seconds = []    # a frame's time in each probe task
        self._alive, self._alive_at = set(), -1.0

    def _on_event(self, event):
        msg = event[1]
        with self._events:
            if msg.get("end"):
                self.ended.add(msg["key"])
            else:
                self.started[msg["key"]] = (msg["frame"], msg["worker"], _time.monotonic())

    def close(self):
        if self.frame_timeout is not None:
            try:
                self.client.unsubscribe_topic(self.name)
            except Exception:  # noqa: BLE001 -- the scheduler gone meanwhile
                pass

    def _check_timeouts(self):
        """A task whose current frame has run for more than frame_timeout is abandoned
        (cancelled: the worker stops it before it renames anything); that frame counts as
        failed on that worker and is retried elsewhere, the chunk's other frames (whose
        records went with the task) are submitted again."""
        with self._events:
            ended = set(self.ended)
        for worker, key in list(self.busy.items()):
            if key in ended:
                del self.busy[worker]
        now = _time.monotonic()
        for fut, (frames, _, probe) in list(self.futures.items()):
            with self._events:
                started = self.started.get(fut.key)
            if started is None or now - started[2] <= self.frame_timeout or fut.status != "pending":
                continue
            frame, worker, _ = started
            del self.futures[fut]
            fut.cancel()
            self.busy[worker] = fut.key
            # The scheduler counts that worker free now, but its thread is still in the
            # frame: the tasks not started yet go to the other workers (loosely: any worker
            # when none other is left).
            with self._events:
                begun = set(self.started)
            for other, (part, strict, was_probe) in list(self.futures.items()):
                if strict is None and other.key not in begun and other.status == "pending":
                    del self.futures[other]
                    other.cancel()
                    self.submit(part, probe=was_probe)
            others = [f for f in frames if f != frame]
            if others:
                self.submit(others, probe=False)
            self.tries[frame] = self.tries.get(frame, 0) + 1
            self.timed_out.setdefault(frame, []).append(worker)
            self._frame_failed(frame, worker, f"took more than {self.frame_timeout:g} s (frame_timeout) on {worker}")

    def alive(self, fresh=False):
        """The addresses of the cluster's workers (asked again at most every 0.2 s)."""
        if fresh or _time.monotonic() - self._alive_at > 0.2:
            self._alive = set(self.client.scheduler_info().get("workers", {}))
            self._alive_at = _time.monotonic()
        return self._alive

    def submit(self, frames, workers=None, strict=True, probe=None):
        if workers is None and self.busy:
            free = self.alive() - set(self.busy)
            if free:
                workers, strict, probe = free, False, bool(probe)
        kwargs = {}
        if workers is not None:
            kwargs = {"workers": sorted(workers), "allow_other_workers": not strict}
        key = f"toonkit-frames-{frames[0]}-{frames[-1]}-{_uuid.uuid4().hex[:8]}"
        fut = self.client.submit(_render_chunk, self.name, frames, self.pattern, self.write_options,
                                 {str(f): self.inputs[str(f)] for f in frames}, self.verify,
                                 self.frame_timeout is not None, self.to_client, pure=False, key=key,
                                 # a retry (restricted to the workers that have not failed it) goes
                                 # before its shot's other frames, not before a higher shot's
                                 priority=self.priority + (0.5 if strict and workers is not None else 0), **kwargs)
        self.futures[fut] = (frames, set(workers) if strict and workers is not None else None,
                             workers is not None and not strict if probe is None else probe)
        self.keys[key] = frames
        self.ac.add(fut)

    def _frame_failed(self, frame, worker, message):
        self.last_message[frame] = message
        if worker is not None:
            self.failed_on.setdefault(frame, set()).add(worker)
            self.worker_failures.setdefault(worker, []).append(frame)
        if self.tries.get(frame, 0) >= self.max_tries:
            self.failed[frame] = message
            return
        self._retry(frame)

    def _retry(self, frame):
        others = self.alive(fresh=True) - self.failed_on.get(frame, set())
        if others - set(self.busy):
            others -= set(self.busy)
        if not others:  # it failed on every worker there is
            self.failed[frame] = self.last_message[frame]
        else:
            self.submit([frame], others, strict=True, probe=False)

    def _collect(self, fut):
        frames, _, probe = self.futures.pop(fut)
        try:
            records = fut.result()
        except (Exception, _asyncio.CancelledError) as e:  # KilledWorker after its allowed failures, cancelled
            self._check_connected()  # the client cancels every future when it loses the scheduler
            for f in frames:
                self.tries[f] = self.tries.get(f, 0) + 1
                self.failed[f] = f"the task was lost: {type(e).__name__}: {e}"
            return
        if probe:  # the last frame of a probe task that rendered (warm when there are two)
            ok = [r for r in records if r["ok"]]
            if ok:
                self.probe_seconds.append(ok[-1]["frame_seconds"])
        for r in records:
            f = r["frame"]
            self.tries[f] = self.tries.get(f, 0) + 1
            problem = self.done(r) if r["ok"] else None
            if problem:  # the client could not write what the worker sent: not the worker's fault
                self.failed[f] = problem
            elif not r["ok"]:
                self._frame_failed(f, r["worker"], r["message"])

    def _check_restricted(self):
        """A retry restricted to workers that are all gone would wait for ever: it is
        cancelled and submitted again to the workers alive that have not failed it."""
        alive = self.alive()
        for fut, (frames, workers, _) in list(self.futures.items()):
            if workers is not None and not (workers & alive) and fut.status == "pending":
                del self.futures[fut]
                fut.cancel()
                for f in frames:
                    self._retry(f)

    def _check_connected(self):
        """_SchedulerLost when the client no longer reaches the scheduler (the shot's
        futures are gone with it)."""
        if self.client.status != "running":
            address = self.client.scheduler.address if self.client.scheduler is not None else "of the shot"
            raise _SchedulerLost(f"the connection to the scheduler {address} was lost")

    def drain(self, probe_only=False):
        """Collects finished tasks until none is pending (with `probe_only`, until no probe
        task is), retrying what failed."""
        while any(p for _, _, p in self.futures.values()) if probe_only else self.futures:
            self._check_connected()
            if self.stop is not None and self.stop.is_set():
                raise KeyboardInterrupt("render_shot_file interrupted")
            batch = self.ac.next_batch(block=False)
            for fut in batch:
                if fut in self.futures:
                    self._collect(fut)
            if batch and self.progress is not None:
                self.progress(len(self.failed))
            if self.frame_timeout is not None:
                self._check_timeouts()
            if not batch:
                self._check_restricted()
                _time.sleep(0.01)


_RETRIED_PLUGIN = "toonkit-retried-tasks"


def _watch_retried(client):
    """Registers (once per scheduler) a SchedulerPlugin that notes, as each worker leaves, the
    keys of toonkit's tasks the scheduler will run again (those it counts suspicious): a task
    whose future the shot has already collected and released is forgotten by the scheduler,
    so asking only at the end would miss it. Defined here, not in the module, so that it is
    pickled by value: the scheduler need not have toonkit installed. Returns whether it is
    registered (a scheduler that refuses it leaves the end-of-shot question alone)."""
    from distributed.diagnostics.plugin import SchedulerPlugin

    class RetriedTasks(SchedulerPlugin):
        name = _RETRIED_PLUGIN

        def __init__(self):
            self.keys = set()

        def remove_worker(self, scheduler, worker):
            self.keys.update(k for k, ts in scheduler.tasks.items()
                             if isinstance(k, str) and k.startswith("toonkit-frames-") and ts.suspicious > 0)

    try:
        client.register_scheduler_plugin(RetriedTasks(), name=_RETRIED_PLUGIN, idempotent=True)
        return True
    except Exception:  # noqa: BLE001 -- a diagnostic only
        return False


def _tasks_retried(client, keys):
    """The keys the scheduler ran more than once (a worker lost while one ran), forgotten by
    the scheduler's plugin (_watch_retried) once asked."""
    def suspicious(dask_scheduler, keys=tuple(keys)):
        noted = getattr(dask_scheduler.plugins.get(_RETRIED_PLUGIN), "keys", set())
        found = [k for k in keys if k in noted or (k in dask_scheduler.tasks and dask_scheduler.tasks[k].suspicious > 0)]
        noted.difference_update(keys)
        return found
    return set(client.run_on_scheduler(suspicious))


class _CannotConnect(Exception):
    """--scheduler names a scheduler that does not answer, or TLS files that do not fit it."""


class InsecureSchedulerWarning(UserWarning):
    """connect: a plain tcp:// scheduler address on another machine (frames, scene paths and
    pickled code cross the network unencrypted and unauthenticated)."""


def _loopback(host):
    """Whether `host` (an IP address or a name) is this machine's loopback: a name counts when
    every address it resolves to is a loopback one (a name that does not resolve does not)."""
    import ipaddress
    import socket
    host = host.strip("[]")
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        pass
    if host == "localhost":
        return True
    try:
        infos = socket.getaddrinfo(host, None)
    except OSError:
        return False
    return bool(infos) and all(ipaddress.ip_address(i[4][0].split("%")[0]).is_loopback for i in infos)


def security(tls_ca_file=None, tls_cert=None, tls_key=None):
    """Dask's distributed.security.Security for a tls:// scheduler: the CA certificate that
    signed the scheduler's and workers' certificates, this client's certificate and its key
    (None when the certificate file holds the key too). Each file must exist (MissingFileError
    naming it); encryption is required."""
    from distributed.security import Security
    for what, path in (("tls_ca_file", tls_ca_file), ("tls_cert", tls_cert), ("tls_key", tls_key)):
        if path is not None and not _os.path.isfile(path):
            raise _toonkit.MissingFileError(f"{path}: no such file ({what})")
    if tls_ca_file is None or tls_cert is None:
        raise Error("a tls:// scheduler needs a CA certificate and a client certificate (tls_ca_file, "
                    "tls_cert; tls_key unless the certificate file holds the key)")
    return Security(tls_ca_file=_os.fspath(tls_ca_file), tls_client_cert=_os.fspath(tls_cert),
                    tls_client_key=_os.fspath(tls_key) if tls_key is not None else None, require_encryption=True)


def connect(address, *, tls_ca_file=None, tls_cert=None, tls_key=None, timeout=10.0):
    """A distributed.Client of the scheduler at `address`: tcp://HOST:PORT, or tls://HOST:PORT
    with the certificate files (security()). A tcp:// address whose host is not this machine's
    loopback warns (InsecureSchedulerWarning); TLS files with a tcp:// address are refused.
    Raises Error naming the address when it cannot connect in `timeout` seconds."""
    address = _os.fspath(address)
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address  # Dask's default protocol
    tls_files = {k: v for k, v in (("--tls-ca-file", tls_ca_file), ("--tls-cert", tls_cert),
                                   ("--tls-key", tls_key)) if v is not None}
    if scheme == "tls":
        sec = security(tls_ca_file, tls_cert, tls_key)
    elif scheme == "tcp":
        if tls_files:
            raise Error(f"{address}: {', '.join(tls_files)} given but the address is not tls:// (a tcp:// "
                        f"connection would not use them)")
        host = rest.rsplit(":", 1)[0] if rest.count(":") == 1 or rest.startswith("[") else rest
        if not _loopback(host):
            import warnings
            warnings.warn(f"{address}: a plain tcp:// connection to another machine is neither encrypted nor "
                          f"authenticated (anyone on the network can read the frames and run code on the "
                          f"workers); use tls:// with --tls-ca-file, --tls-cert and --tls-key",
                          InsecureSchedulerWarning, stacklevel=2)
        sec = None
    else:
        raise Error(f"{address}: expected a tcp:// or tls:// scheduler address")
    try:
        return Client(address, timeout=timeout, security=sec)
    except (OSError, TimeoutError, ValueError) as e:
        raise Error(f"{address}: cannot connect: {e}") from None


def _cluster_arguments(p):
    """The options `toonkit render --scheduler` and `toonkit shot` share (cli/render_command.cpp
    passes them through)."""
    p.add_argument("--scheduler", default="", help="a Dask scheduler's address (tcp:// or tls://); empty: an "
                                                   "embedded cluster")
    p.add_argument("--scheduler-timeout", type=float, default=10.0)
    p.add_argument("--tls-ca-file", default="", help="tls://: the CA certificate (PEM)")
    p.add_argument("--tls-cert", default="", help="tls://: this client's certificate (PEM)")
    p.add_argument("--tls-key", default="", help="tls://: its private key (PEM), unless --tls-cert holds it")
    p.add_argument("--max-tries", type=int, default=3)
    p.add_argument("--frame-timeout", type=float, default=None)
    p.add_argument("--write-on", choices=["workers", "client"], default=None)
    p.add_argument("--quiet", action="store_true")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None,
                     help="a progress bar on stderr (by default when stderr is a terminal and not --quiet)")
    bar.add_argument("--no-progress", dest="progress", action="store_false")


def _parse_command(parser, argv):
    """The command's arguments, the progress bar on by default on a terminal unless --quiet."""
    a = parser.parse_args(argv)
    if a.progress is None:
        a.progress = not a.quiet and _sys.stderr.isatty()
    return a


class _Terminated(BaseException):
    """SIGTERM: raised in the main thread as KeyboardInterrupt is for SIGINT, so that the
    manifest is written and the temporary files removed on the way out."""


def _run_command(a, render, security_files=None):
    """A command's run: the client of --scheduler (or None: an embedded cluster) for
    `render(client)`, which returns the exit code; the client closed after. Every failure is
    one `toonkit:` line and exit 1 (a frame that failed: the summary); SIGINT and SIGTERM
    (turned into _Terminated) stop the shot with its manifest written, exit 130 and 143."""
    import logging
    import signal

    def terminated(signum, frame):
        raise _Terminated()
    previous = signal.signal(signal.SIGTERM, terminated)
    try:
        try:
            client = _connect(a, security_files)
        except _CannotConnect as e:
            return _fail(str(e))
        try:
            return render(client)
        except ShotError as e:
            return _fail(str(e.summary))
        except (Error, ValueError, OSError) as e:  # SchedulerLostError among them
            return _fail(str(e))
        finally:
            if client is not None:
                if client.status != "running":
                    # The scheduler lost: SchedulerLostError's message has said it; Dask's own
                    # log records (its reconnection given up, the traceback of the reconnection
                    # that closing cancels, logged under the name of whichever module ran it)
                    # would follow it. This process only exits after this.
                    logging.disable(logging.ERROR)
                client.close()
    except (KeyboardInterrupt, _Terminated) as e:
        what = "SIGTERM" if isinstance(e, _Terminated) else "SIGINT"
        print(f"toonkit: interrupted ({what}): the frames finished are in the manifest beside the outputs and "
              f"no file is half-written; run the same command again to render the rest", file=_sys.stderr)
        return 143 if isinstance(e, _Terminated) else 130
    finally:
        signal.signal(signal.SIGTERM, previous)


def _fail(message):
    print(f"toonkit: {message}", file=_sys.stderr)
    return 1


def _connect(a, security_files=None):
    """A Client of --scheduler, or None (an embedded cluster); _CannotConnect with the address.
    The TLS files: the command line's, else `security_files` (a shot file's). A warning
    (InsecureSchedulerWarning) is printed as one `toonkit: warning:` line."""
    import warnings
    if not a.scheduler:
        given = [f for f, v in (("--tls-ca-file", a.tls_ca_file), ("--tls-cert", a.tls_cert),
                                ("--tls-key", a.tls_key)) if v]
        if given:
            raise _CannotConnect(f"{', '.join(given)}: needs --scheduler tls://HOST:PORT (the embedded "
                                 f"cluster stays on 127.0.0.1)")
        return None
    files = dict(security_files or {})
    files.update({k: getattr(a, k) for k in ("tls_ca_file", "tls_cert", "tls_key") if getattr(a, k)})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", InsecureSchedulerWarning)
        try:
            client = connect(a.scheduler, timeout=a.scheduler_timeout, **files)
        except Error as e:
            raise _CannotConnect(f"--scheduler {e}") from None
        finally:
            for w in caught:
                print(f"toonkit: warning: --scheduler {w.message}", file=_sys.stderr)
    return client


def main(argv=None):
    """`toonkit render SCENE --frames A-B -o out/f_####.png --scheduler tcp://HOST:PORT`: the
    command line hands such a shot to this (cli/render_command.cpp runs
    `python3 -c '...toonkit.distributed.main(...)' ARGS`). Returns the exit code: 0 when every
    frame is written, 1 when something failed (each failed frame is named on stderr) or the
    scheduler was lost, 130 or 143 when interrupted by SIGINT or SIGTERM."""
    import argparse

    p = argparse.ArgumentParser(prog="toonkit render --scheduler",
                                description="Render a shot's frames on a Dask cluster.")
    p.add_argument("scene")
    p.add_argument("--frames", required=True)
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--style", default="")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--ssaa", type=int, default=1)
    p.add_argument("--camera", default="")
    p.add_argument("--fps", type=float, default=24.0)
    p.add_argument("--animation", default="")
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--png-bits", type=int, default=8)
    p.add_argument("--png-compression", type=int, default=2)
    p.add_argument("--chunk", type=int, default=None)
    p.add_argument("--priority", type=int, default=0)
    p.add_argument("--no-resume", action="store_true")
    _cluster_arguments(p)
    a = _parse_command(p, argv)

    def render(client):
        summary = render_shot(a.scene, a.style or None, a.frames, a.output, client=client, chunk=a.chunk,
                              width=a.width, height=a.height, ssaa=a.ssaa, camera=a.camera or None, fps=a.fps,
                              animation=a.animation, threads=a.threads, bits=a.png_bits,
                              png_compression=a.png_compression, resume=not a.no_resume, max_tries=a.max_tries,
                              frame_timeout=a.frame_timeout, progress=a.progress, priority=a.priority,
                              write_on=a.write_on or "workers")
        if not a.quiet:
            print(f"toonkit: {summary}", file=_sys.stderr)
        return 0
    return _run_command(a, render)


# The shot file (`toonkit shot shot.json`): several shots, each a scene, a style, frames,
# an output pattern and options, with overrides per frame range.
_SHOT_OPTIONS = {"width": int, "height": int, "ssaa": int, "camera": str, "fps": (int, float), "animation": str,
                 "bits": int, "png_compression": int, "jpeg_quality": int, "style": str}
_SHOT_KEYS = set(_SHOT_OPTIONS) | {"name", "scene", "frames", "output", "overrides", "priority"}
_SECURITY_KEYS = ("tls_ca_file", "tls_cert", "tls_key")


class ShotFileError(Error):
    """A shot file that cannot be used: the message names the file and the JSON path."""


def load_shot_file(path):
    """The shots of a shot file as a list of dicts {'name', 'scene', 'frames' (numbers),
    'output' (an absolute pattern), 'segments': [(frames, options)], 'priority' (0 unless
    given), 'security' (the file's {tls_ca_file, tls_cert, tls_key}: absolute paths, those
    given)}: paths made absolute (inputs from the file's folder, outputs from its output
    folder), every output confined to the output folder and none of them an input. Raises
    ShotFileError naming the file and the JSON path of the problem."""
    path = _os.path.abspath(_os.fspath(path))
    try:
        with open(path, encoding="utf-8") as f:
            doc = _json.load(f)
    except FileNotFoundError:
        raise _toonkit.MissingFileError(f"{path}: no such shot file") from None
    except (ValueError, OSError) as e:
        raise ShotFileError(f"{path}: not a shot file: {e}") from None

    def fail(where, message):
        raise ShotFileError(f"{path}: {where}: {message}")

    if not isinstance(doc, dict):
        fail("$", "expected an object with \"shots\"")
    unknown = sorted(set(doc) - {"output_folder", "shots", "security"})
    if unknown:
        fail(f"$.{unknown[0]}", "unknown key (expected output_folder, security, shots)")
    base = _os.path.dirname(path)
    tls = doc.get("security", {})
    if not isinstance(tls, dict):
        fail("$.security", f"expected an object with {', '.join(_SECURITY_KEYS)}, got {tls!r}")
    for key in sorted(tls):
        if key not in _SECURITY_KEYS:
            fail(f"$.security.{key}", f"unknown key (expected {', '.join(_SECURITY_KEYS)})")
        if not isinstance(tls[key], str) or not tls[key]:
            fail(f"$.security.{key}", f"expected a file name, got {tls[key]!r}")
        if not _os.path.isfile(_os.path.join(base, tls[key])):
            fail(f"$.security.{key}", f"{_os.path.join(base, tls[key])}: no such file")
    tls = {k: _os.path.join(base, v) for k, v in tls.items()}
    folder = doc.get("output_folder", ".")
    if not isinstance(folder, str) or not folder:
        fail("$.output_folder", f"expected a folder name, got {folder!r}")
    out_root = _os.path.realpath(_os.path.join(base, folder))
    shots = doc.get("shots")
    if not isinstance(shots, list) or not shots:
        fail("$.shots", "expected a list of one shot or more")

    def check_options(where, entry, keys):
        for key in sorted(entry):
            if key not in keys:
                fail(f"{where}.{key}", f"unknown key (expected one of {', '.join(sorted(keys))}; a plugin "
                                       f"cannot be loaded from a shot file: the plugin path is configured "
                                       f"on the workers)")
            kind = _SHOT_OPTIONS.get(key)
            value = entry[key]
            if kind is not None and (isinstance(value, bool) or not isinstance(value, kind)):
                fail(f"{where}.{key}", f"expected {'a number' if kind == (int, float) else kind.__name__}, "
                                       f"got {value!r}")

    def frames_of(where, value):
        if isinstance(value, int) and not isinstance(value, bool):
            return [value]
        if not isinstance(value, str):
            fail(where, f"expected 'A-B', 'A-B:STEP' or a frame number, got {value!r}")
        try:
            return list(frame_numbers(value))
        except Error as e:
            fail(where, str(e))

    out, names, outputs = [], set(), {}
    for i, shot in enumerate(shots):
        where = f"$.shots[{i}]"
        if not isinstance(shot, dict):
            fail(where, "expected an object")
        check_options(where, shot, _SHOT_KEYS)
        for key in ("scene", "frames", "output"):
            if key not in shot:
                fail(where, f"needs \"{key}\"")
        name = shot.get("name", f"shot {i}")
        if not isinstance(name, str) or name in names:
            fail(f"{where}.name", f"expected a name no other shot has, got {name!r}")
        names.add(name)
        if not isinstance(shot["scene"], str):
            fail(f"{where}.scene", f"expected a path, got {shot['scene']!r}")
        scene = _os.path.join(base, shot["scene"])
        if not _os.path.isfile(scene):
            fail(f"{where}.scene", f"{scene}: no such scene file")
        numbers = frames_of(f"{where}.frames", shot["frames"])
        priority = shot.get("priority", 0)
        if isinstance(priority, bool) or not isinstance(priority, int):
            fail(f"{where}.priority", f"expected a whole number (higher renders first), got {priority!r}")
        pattern = shot["output"]
        if not isinstance(pattern, str) or "#" not in pattern:
            fail(f"{where}.output", f"expected a pattern with # for the frame number (e.g. f_####.png), "
                                    f"got {pattern!r}")
        full = _os.path.realpath(_os.path.join(out_root, pattern))
        if _os.path.commonpath([full, out_root]) != out_root:
            fail(f"{where}.output", f"'{pattern}' is outside the output folder {out_root}")
        if full in outputs:
            fail(f"{where}.output", f"'{pattern}' is also shot {outputs[full]!r}'s output")
        outputs[full] = name
        base_options = {k: shot[k] for k in _SHOT_OPTIONS if k in shot}
        inputs = [path, scene] + ([_os.path.join(base, shot["style"])] if "style" in shot else [])
        segments, claimed = [], {}
        overrides = shot.get("overrides", [])
        if not isinstance(overrides, list):
            fail(f"{where}.overrides", "expected a list of {\"frames\": ..., options}")
        for j, override in enumerate(overrides):
            owhere = f"{where}.overrides[{j}]"
            if not isinstance(override, dict) or "frames" not in override:
                fail(owhere, "expected an object with \"frames\" and options")
            check_options(owhere, override, set(_SHOT_OPTIONS) | {"frames"})
            these = [f for f in frames_of(f"{owhere}.frames", override["frames"]) if f in set(numbers)]
            for f in these:
                if f in claimed:
                    fail(f"{owhere}.frames", f"frame {f} is also in overrides[{claimed[f]}]")
                claimed[f] = j
            options = dict(base_options, **{k: v for k, v in override.items() if k != "frames"})
            if "style" in override:
                inputs.append(_os.path.join(base, override["style"]))
            if these:
                segments.append((these, options))
        rest = [f for f in numbers if f not in claimed]
        if rest:
            segments.insert(0, (rest, base_options))
        for frames, options in segments:
            if "style" in options:
                options["style"] = _os.path.join(base, options["style"])
        # No output may be one of the inputs (symbolic and hard links included).
        real_inputs = {_os.path.realpath(p) for p in inputs}
        ids = set()
        for p in inputs:
            try:
                st = _os.stat(p)
                ids.add((st.st_dev, st.st_ino))
            except OSError:
                pass
        for f in numbers:
            target = frame_path(full, f)
            same = _os.path.realpath(target) in real_inputs
            if not same:
                try:
                    st = _os.stat(target)
                    same = (st.st_dev, st.st_ino) in ids
                except OSError:
                    pass
            if same:
                fail(f"{where}.output", f"frame {f}'s output {target} is one of the shot's inputs")
        out.append({"name": name, "scene": scene, "frames": numbers, "output": full, "segments": segments,
                    "priority": priority, "security": dict(tls)})
    return out


def render_shot_file(path, client=None, **options):
    """Renders every shot of a shot file (load_shot_file) on `client` (or one embedded cluster
    for them all), each segment (the frames of an override, the rest) a render_shot call with
    `options` (e.g. progress, max_tries) under the file's own, all at once (a thread each), so
    that Dask's priorities order their frames: a free worker takes the frames of the shot of
    the highest `priority` first (equal priorities share the workers). Returns
    [(name, ShotSummary)] in the file's order; a shot whose frames failed does not stop the
    others. A tls:// client comes from the caller (connect(..., **shot["security"]))."""
    shots = load_shot_file(path)
    own = None
    if client is None:
        client, own, _ = _local_client(options.pop("workers", None), None)
    calls = []
    for shot in shots:
        for frames, shot_options in shot["segments"]:
            kwargs = dict(options, priority=shot["priority"])
            kwargs.update({k: v for k, v in shot_options.items() if k != "style"})
            calls.append((shot["name"], (shot["scene"], shot_options.get("style"), frames, shot["output"]), kwargs))
    results = [None] * len(calls)
    stop = _threading.Event()  # set when this thread is interrupted: the others stop too

    def one(i, args, kwargs):
        _current.stop = stop
        try:
            results[i] = render_shot(*args, client=client, raise_on_failure=False, **kwargs)
        except BaseException as e:  # noqa: BLE001 -- raised in the caller's thread below
            results[i] = e
    threads = [_threading.Thread(target=one, args=(i, args, kwargs), name=f"toonkit shot {name}", daemon=True)
               for i, (name, args, kwargs) in enumerate(calls)]
    try:
        for t in threads:
            t.start()
        try:
            for t in threads:
                while t.is_alive():
                    t.join(0.1)
        except BaseException:
            # SIGINT or SIGTERM here: each shot stops and writes its manifest before this returns.
            stop.set()
            for t in threads:
                t.join()
            raise
    finally:
        if own is not None:
            client.close()
            own.close()
    for r in results:
        if isinstance(r, BaseException):
            raise r
    return [(name, r) for (name, _, _), r in zip(calls, results)]


def shot_main(argv=None):
    """`toonkit shot SHOT.json [--scheduler tcp://HOST:PORT]` (cli/main.cpp runs this): every
    shot of the file; exit code 0 when every frame is written, 1 otherwise (as main)."""
    import argparse

    p = argparse.ArgumentParser(prog="toonkit shot", description="Render the shots of a shot file on Dask.")
    p.add_argument("shot_file")
    _cluster_arguments(p)
    a = _parse_command(p, argv)
    try:
        security_files = load_shot_file(a.shot_file)[0]["security"]  # checked before a cluster is reached
    except (Error, OSError) as e:
        return _fail(str(e))

    def render(client):
        options = {"max_tries": a.max_tries, "progress": a.progress, "frame_timeout": a.frame_timeout}
        if a.write_on:
            options["write_on"] = a.write_on
        code = 0
        for name, summary in render_shot_file(a.shot_file, client=client, **options):
            if not summary.ok:
                code = 1
            if not a.quiet or not summary.ok:
                print(f"toonkit: {name}: {summary}", file=_sys.stderr)
        return code
    return _run_command(a, render, security_files)

#!/usr/bin/python3
"""bench/distributed_shot.py: issue 25's measurement of toonkit.distributed.render_shot on this
machine. The dragon orbit of bench/orbit.py (reference/meshes/dragon_201k.ply, default style,
PNG frames) rendered three ways, runs alternating so a change of load hits all of them:

  plain     one process, no Dask: toonkit.render_sequence and Frame.write, frame after frame
  plain + read back  the same, each file then read back as render_shot's `verify` does
  1 worker  render_shot on a LocalCluster of 1 worker process (1 Dask thread) whose renders use
            every core (threads = cores)
  2 workers render_shot on a LocalCluster of 2 worker processes (1 Dask thread each), renders
            of 1 thread each (threads = cores / 2)
  2 workers, write_on=client  the same, the workers sending each file's bytes back for this
            process to write (workers that share no disk)

Then, apart (--tasks N, default 2000; 0 skips it), Dask's cost of a task on its own: N
tasks that do nothing, on a scheduler process of their own (dask-scheduler) and one worker
process (one thread): the wall time a task, and the scheduler's CPU time a task (from
/proc/PID/stat), the figure that bounds how many tasks a second one scheduler can hand out.
And the bytes a frame moves: the pickled size of a task's arguments and of its result per
frame (what crosses Dask's connections), and the PNG's size (what crosses to the shared disk,
or, with write_on=client, to the client).

The cluster is started before the timing and its start-up reported apart; render_shot's wall
time includes registering the worker plugin, loading the scene once per worker, reading every
frame back and the manifest.

  bench/distributed_shot.py [--out DIR] [--frames 1-48] [--width 1280] [--height 720] [--runs 3]
                            [--chunk N] [--verify decode|pixels|none] [--tasks 2000]

Writes OUT/distributed_shot.json (every sample) and prints a Markdown table (default OUT:
bench/results/distributed_shot). Run with PYTHONPATH=build/python.
"""
import argparse
import datetime
import importlib.util
import json
import os
import pickle
import shutil
import statistics
import subprocess
import sys
import time

import toonkit
from toonkit import distributed

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def orbit_scene(work):
    gltf = os.path.join(work, "orbit.gltf")
    if not os.path.exists(gltf):
        spec = importlib.util.spec_from_file_location("orbit", os.path.join(ROOT, "bench", "orbit.py"))
        orbit = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(orbit)
        os.makedirs(work, exist_ok=True)
        orbit.write_scene(gltf, orbit.MESH)
    return gltf


def plain(scene_path, frames, width, height, out, verify="none"):
    t0 = time.perf_counter()
    scene = toonkit.Scene.load(scene_path)
    for n, frame in zip(frames, toonkit.render_sequence(scene, None, frames, width=width, height=height)):
        path = distributed.frame_path(out, n)
        frame.write(path)
        if verify != "none":  # what render_shot's workers do after writing
            distributed._verify(path, path, width, height, frame.to_srgb8() if verify == "pixels" else None)
    return time.perf_counter() - t0


def _noop(i):
    return i


def _cpu_seconds(pid):
    """A process's user + system CPU time (/proc/PID/stat, fields 14 and 15)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def task_cost(n, work):
    """Dask's cost of one task: n tasks that do nothing on a dask-scheduler process and one
    dask-worker process of one thread, all on 127.0.0.1. Returns {wall_ms, scheduler_cpu_ms}
    a task (the medians of three batches)."""
    from distributed import Client, wait
    info = os.path.join(work, "scheduler.json")
    if os.path.exists(info):
        os.unlink(info)
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file", info], **quiet)
    worker = None
    try:
        while not os.path.exists(info):
            time.sleep(0.05)
        time.sleep(0.2)
        with open(info) as f:
            address = json.load(f)["address"]
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                   "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"], **quiet)
        with Client(address, timeout=60) as c:
            c.wait_for_workers(1)
            wait(c.map(_noop, range(100), pure=False))  # warm-up
            walls, cpus = [], []
            for _ in range(3):
                cpu0, t0 = _cpu_seconds(scheduler.pid), time.perf_counter()
                wait(c.map(_noop, range(n), pure=False))
                walls.append((time.perf_counter() - t0) / n)
                cpus.append((_cpu_seconds(scheduler.pid) - cpu0) / n)
        return {"wall_ms": 1000 * statistics.median(walls), "scheduler_cpu_ms": 1000 * statistics.median(cpus),
                "wall_ms_samples": [1000 * w for w in walls], "scheduler_cpu_ms_samples": [1000 * c for c in cpus]}
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                try:
                    proc.wait(10)
                except subprocess.TimeoutExpired:  # a loaded machine: it is only a measure's helper
                    proc.kill()
                    proc.wait()


def bytes_a_frame(out_pattern, frames, width, height):
    """What a frame moves: the PNG's size (the mean over `frames`, written by a run above), the
    pickled arguments of a one-frame task and the pickled record it returns (without the
    PNG: write_on="workers"), as render_shot sends them."""
    sizes = [os.path.getsize(distributed.frame_path(out_pattern, f)) for f in frames]
    f = frames[0]
    digest = "0" * 64
    task = (distributed._render_chunk, "toonkit-shot-" + "0" * 25, [f], os.path.abspath(out_pattern),
            {"bits": 8, "png_compression": 2, "jpeg_quality": 95}, {str(f): digest}, "decode", False, False)
    record = [{"frame": f, "worker": "tcp://192.168.100.100:40000", "inputs_sha256": digest, "ok": True,
               "output_sha256": digest, "frame_seconds": 0.0123456789, "seconds": 0.0123456789}]
    return {"png_bytes_mean": statistics.mean(sizes), "task_args_bytes": len(pickle.dumps(task[1:])),
            "result_bytes": len(pickle.dumps(record))}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default=os.path.join(ROOT, "bench", "results", "distributed_shot"))
    p.add_argument("--frames", default="1-48")
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--height", type=int, default=720)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--chunk", type=int, default=None)
    p.add_argument("--verify", default="decode", choices=["decode", "pixels", "none"])
    p.add_argument("--tasks", type=int, default=2000)
    a = p.parse_args()
    from distributed import Client

    work = os.path.join(a.out, "work")
    scene = orbit_scene(work)
    frames = toonkit.frame_numbers(a.frames)
    cores = os.cpu_count()
    samples = {"plain": [], "plain + read back": [], "1 worker": [], "2 workers": [], "2 workers, write_on=client": []}
    startup = {"1 worker": [], "2 workers": []}
    tasks = {}
    per_task = {}
    load0 = os.getloadavg()[0]
    # Dask's cost of a task first: a failure there costs no render run.
    cost = task_cost(a.tasks, work) if a.tasks else None
    clusters = {}
    for name, n in (("1 worker", 1), ("2 workers", 2)):
        t0 = time.perf_counter()
        cluster = distributed.local_cluster(n)
        client = Client(cluster)
        startup[name].append(time.perf_counter() - t0)
        clusters[name] = (cluster, client, max(1, cores // n))
    try:
        for run in range(a.runs):
            for name in samples:
                out = os.path.join(work, name.replace(" ", "_"), "f_####.png")
                shutil.rmtree(os.path.dirname(out), ignore_errors=True)
                os.makedirs(os.path.dirname(out))
                if name.startswith("plain"):
                    samples[name].append(plain(scene, frames, a.width, a.height, out,
                                               a.verify if name == "plain + read back" else "none"))
                    print(f"run {run + 1} {name}: {samples[name][-1]:.2f} s", file=sys.stderr)
                    continue
                cluster, client, threads = clusters[name.split(",")[0]]
                t0 = time.perf_counter()
                s = distributed.render_shot(scene, None, frames, out, client=client, chunk=a.chunk,
                                            width=a.width, height=a.height, threads=threads, resume=False,
                                            verify=a.verify, write_on="client" if "client" in name else "workers")
                samples[name].append(time.perf_counter() - t0)
                per_task[name] = {w: n for w, n in s.per_worker.items()}
                tasks[name] = {"tasks": s.tasks, "chunk": s.chunk, "probe_frame_ms": 1000 * (s.frame_seconds or 0),
                               "received_bytes": s.received_bytes}
                print(f"run {run + 1} {name}: {samples[name][-1]:.2f} s ({s})", file=sys.stderr)
    finally:
        for cluster, client, _ in clusters.values():
            client.close()
            cluster.close()
    moved = bytes_a_frame(os.path.join(work, "2_workers", "f_####.png"), frames, a.width, a.height)
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    doc = {"date": datetime.datetime.now().isoformat(timespec="seconds"), "commit": commit, "cores": cores,
           "load_average_start": load0, "load_average_end": os.getloadavg()[0], "frames": a.frames,
           "width": a.width, "height": a.height, "chunk": a.chunk, "verify": a.verify, "samples_s": samples,
           "cluster_startup_s": startup, "frames_per_worker": per_task, "tasks": tasks, "bytes_a_frame": moved,
           "task_cost": cost}
    with open(os.path.join(a.out, "distributed_shot.json"), "w") as f:
        json.dump(doc, f, indent=1)
    n = len(frames)
    plain_median = statistics.median(samples["plain"])
    print(f"{n} frames of the 201k dragon orbit at {a.width}x{a.height}, {a.runs} runs (medians), {cores} cores, "
          f"verify={a.verify}, chunk={a.chunk or 'auto'}, toonkit {commit}, "
          f"load {load0:.2f} -> {os.getloadavg()[0]:.2f}\n")
    read_back = statistics.median(samples["plain + read back"])
    print("| how | samples (s) | median (s) | frames/s | per frame (ms) | against plain | against plain + read back "
          "| tasks x frames | cluster start-up (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, values in samples.items():
        m = statistics.median(values)
        up = f"{statistics.median(startup[name]):.2f}" if name in startup else ""
        t = f"{tasks[name]['tasks']} x {tasks[name]['chunk']}" if name in tasks else ""
        print(f"| {name} | {' '.join(f'{v:.2f}' for v in values)} | {m:.2f} | {n / m:.2f} | {1000 * m / n:.1f} | "
              f"{100 * (m / plain_median - 1):+.1f}% | {100 * (m / read_back - 1):+.1f}% | {t} | {up} |")
    one = statistics.median(samples["1 worker"])
    print(f"\n1 worker against plain + read back (the same work, one frame at a time): "
          f"{1000 * (one - read_back) / n:+.2f} ms a frame, {100 * (one - read_back) / read_back:+.1f}% of a frame's "
          f"time ({1000 * read_back / n:.1f} ms)")
    print(f"bytes a frame: PNG {moved['png_bytes_mean'] / 1024:.1f} KiB; task arguments {moved['task_args_bytes']} B, "
          f"result {moved['result_bytes']} B (a one-frame task)")
    if cost:
        print(f"a task that does nothing ({a.tasks} x 3): {cost['wall_ms']:.3f} ms wall, "
              f"{cost['scheduler_cpu_ms']:.3f} ms of the scheduler's CPU")


if __name__ == "__main__":
    main()

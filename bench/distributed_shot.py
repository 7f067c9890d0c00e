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

The cluster is started before the timing and its start-up reported apart; render_shot's wall
time includes registering the worker plugin, loading the scene once per worker, reading every
frame back and the manifest.

  bench/distributed_shot.py [--out DIR] [--frames 1-48] [--width 1280] [--height 720] [--runs 3]
                            [--chunk N] [--verify decode|pixels|none]

Writes OUT/distributed_shot.json (every sample) and prints a Markdown table (default OUT:
bench/results/distributed_shot). Run with PYTHONPATH=build/python.
"""
import argparse
import datetime
import importlib.util
import json
import os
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


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default=os.path.join(ROOT, "bench", "results", "distributed_shot"))
    p.add_argument("--frames", default="1-48")
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--height", type=int, default=720)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--chunk", type=int, default=None)
    p.add_argument("--verify", default="decode", choices=["decode", "pixels", "none"])
    a = p.parse_args()
    from distributed import Client

    work = os.path.join(a.out, "work")
    scene = orbit_scene(work)
    frames = toonkit.frame_numbers(a.frames)
    cores = os.cpu_count()
    samples = {"plain": [], "plain + read back": [], "1 worker": [], "2 workers": []}
    startup = {"1 worker": [], "2 workers": []}
    per_task = {}
    load0 = os.getloadavg()[0]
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
                cluster, client, threads = clusters[name]
                t0 = time.perf_counter()
                s = distributed.render_shot(scene, None, frames, out, client=client, chunk=a.chunk,
                                            width=a.width, height=a.height, threads=threads, resume=False,
                                            verify=a.verify)
                samples[name].append(time.perf_counter() - t0)
                per_task[name] = {w: n for w, n in s.per_worker.items()}
                print(f"run {run + 1} {name}: {samples[name][-1]:.2f} s ({s})", file=sys.stderr)
    finally:
        for cluster, client, _ in clusters.values():
            client.close()
            cluster.close()
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    doc = {"date": datetime.datetime.now().isoformat(timespec="seconds"), "commit": commit, "cores": cores,
           "load_average_start": load0, "load_average_end": os.getloadavg()[0], "frames": a.frames,
           "width": a.width, "height": a.height, "chunk": a.chunk, "verify": a.verify, "samples_s": samples,
           "cluster_startup_s": startup, "frames_per_worker": per_task}
    with open(os.path.join(a.out, "distributed_shot.json"), "w") as f:
        json.dump(doc, f, indent=1)
    n = len(frames)
    plain_median = statistics.median(samples["plain"])
    print(f"{n} frames of the 201k dragon orbit at {a.width}x{a.height}, {a.runs} runs (medians), {cores} cores, "
          f"verify={a.verify}, chunk={a.chunk or 'auto'}, toonkit {commit}, "
          f"load {load0:.2f} -> {os.getloadavg()[0]:.2f}\n")
    print("| how | wall time (s) | frames/s | per frame (ms) | against plain | cluster start-up (s) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, values in samples.items():
        m = statistics.median(values)
        up = f"{statistics.median(startup[name]):.2f}" if name in startup else ""
        print(f"| {name} | {m:.2f} | {n / m:.2f} | {1000 * m / n:.1f} | {100 * (m / plain_median - 1):+.1f}% | {up} |")


if __name__ == "__main__":
    main()

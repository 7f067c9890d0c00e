#!/usr/bin/python3
"""bench/distributed_worker_malloc.py: the same loop of frames (render, write the PNG, read it
back as render_shot's verify="decode" does) run three ways, to see what a Dask worker process
costs a frame apart from Dask's scheduling: in this process; as one task on a LocalCluster of
one worker whose nanny sets Dask's default environment (distributed.nanny.pre-spawn-environ:
MALLOC_TRIM_THRESHOLD_=65536 among it); and as one task on toonkit.distributed.local_cluster(1),
whose worker starts without MALLOC_TRIM_THRESHOLD_. Prints the wall time, the minor page
faults and the CPU time of each (getrusage of the process around the loop), --runs times,
alternating.

  bench/distributed_worker_malloc.py SCENE.gltf [--frames 16] [--width 1280] [--height 720] [--runs 2]

SCENE: e.g. the dragon orbit bench/distributed_shot.py writes (OUT/work/orbit.gltf).
Run with PYTHONPATH=build/python.
"""
import argparse
import os
import resource
import tempfile
import time


def frames_loop(scene_path, count, width, height):
    """The loop; returns (wall s, minor faults, user s, system s, MALLOC_TRIM_THRESHOLD_)."""
    import toonkit
    from toonkit import distributed
    scene = toonkit.Scene.load(scene_path)
    frames = list(range(1, count + 1))
    with tempfile.TemporaryDirectory() as folder:
        r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
        for n, frame in zip(frames, toonkit.render_sequence(scene, None, frames, width=width, height=height)):
            path = os.path.join(folder, f"f_{n:04d}.png")
            frame.write(path)
            distributed._verify(path, path, width, height, None)
        r, wall = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter() - t0
    return (wall, r.ru_minflt - r0.ru_minflt, r.ru_utime - r0.ru_utime, r.ru_stime - r0.ru_stime,
            os.environ.get("MALLOC_TRIM_THRESHOLD_"))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene")
    p.add_argument("--frames", type=int, default=16)
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--height", type=int, default=720)
    p.add_argument("--runs", type=int, default=2)
    a = p.parse_args()
    from distributed import Client, LocalCluster
    from toonkit import distributed
    args = (os.path.abspath(a.scene), a.frames, a.width, a.height)
    # toonkit's first: a Dask nanny in this process puts its environment into os.environ,
    # which every worker process started after it inherits.
    clusters = {"worker, toonkit's local_cluster": distributed.local_cluster(1)}
    clusters["worker, Dask's default environment"] = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                                                  host="127.0.0.1", dashboard_address="127.0.0.1:0")
    clients = {name: Client(c) for name, c in clusters.items()}
    try:
        print("| run | where | wall (s) | minor faults | user (s) | system (s) | MALLOC_TRIM_THRESHOLD_ |")
        print("| --- | --- | --- | --- | --- | --- | --- |")
        for run in range(1, a.runs + 1):
            rows = [("this process", frames_loop(*args))]
            for name, c in clients.items():
                rows.append((name, c.submit(frames_loop, *args, pure=False).result()))
            for where, (wall, faults, user, system, trim) in rows:
                print(f"| {run} | {where} | {wall:.2f} | {faults} | {user:.2f} | {system:.2f} | {trim or 'unset'} |")
    finally:
        for name in clusters:
            clients[name].close()
            clusters[name].close()


if __name__ == "__main__":
    main()

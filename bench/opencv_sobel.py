#!/usr/bin/python3
"""OpenCV's Sobel on the very buffer bench_kernels filtered, for the side-by-side of issue 8.

  /usr/bin/python3 bench/opencv_sobel.py BUFFER.f32 WIDTH HEIGHT [--runs N] [--json OUT]

BUFFER.f32 is what `bench_kernels --dump` wrote (raw float32, row-major). The work is
toonkit::sobel's with GradientMagnitude::L1: Gx and Gy (cv2.Sobel, float32 out, border
replicated like toonkit's clamped reads) and |Gx| + |Gy| -- sobel_vs_opencv.py's cv_sobel,
which also checks the outputs agree --, for ksize 3 and 5, with OpenCV's own threads (all
cores) and on one thread. Times are medians over the runs, in ms, measured
with time.perf_counter around the calls alone (the arrays are allocated once, outside).
"""
import argparse
import json
import statistics
import sys
import time

import cv2
import numpy as np

from sobel_vs_opencv import cv_sobel


def time_runs(fn, runs, warmup=2):
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def summary(ms):
    return {"median_ms": statistics.median(ms), "min_ms": min(ms), "max_ms": max(ms), "runs": len(ms),
            "samples_ms": ms}


def main():
    p = argparse.ArgumentParser(prog="opencv_sobel.py")
    p.add_argument("buffer")
    p.add_argument("width", type=int)
    p.add_argument("height", type=int)
    p.add_argument("--runs", type=int, default=15)
    p.add_argument("--json")
    a = p.parse_args()
    src = np.fromfile(a.buffer, dtype=np.float32)
    if src.size != a.width * a.height:
        sys.exit(f"opencv_sobel.py: {a.buffer}: {src.size} floats, expected {a.width}x{a.height}")
    src = src.reshape(a.height, a.width)
    result = {"opencv": cv2.__version__, "width": a.width, "height": a.height, "sobel": {}}
    default_threads = cv2.getNumThreads()
    for k in (3, 5):
        def l1():
            cv_sobel(src, k)
        sides = {}
        for name, threads in (("all_threads", default_threads), ("one_thread", 1)):
            cv2.setNumThreads(threads)
            sides[name] = summary(time_runs(l1, a.runs))
        cv2.setNumThreads(default_threads)
        result["sobel"][f"{k}x{k}"] = sides
        print(f"opencv sobel {k}x{k} on {a.width}x{a.height}: all threads ({default_threads}) "
              f"{sides['all_threads']['median_ms']:.3f} ms, one thread {sides['one_thread']['median_ms']:.3f} ms",
              file=sys.stderr)
    text = json.dumps(result, indent=2)
    if a.json:
        with open(a.json, "w") as f:
            f.write(text + "\n")
    else:
        print(text)


main()

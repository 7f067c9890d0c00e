#!/usr/bin/python3
"""toonkit's Sobel kernels against OpenCV's cv2.Sobel on the same buffer, in
the same run: |Gx| + |Gy| on a 1920x1080 float32 image, single-threaded both
(cv2.setNumThreads(1)) and OpenCV with its default threads.

    /usr/bin/python3 bench/sobel_vs_opencv.py BUILD_DIR [--repeats N]

OpenCV's ksize=5 kernel is the same binomial one toonkit uses, unnormalized:
toonkit's 5x5 result is OpenCV's divided by 12 (filters.h). OpenCV's border
BORDER_REPLICATE is toonkit's clamped read. The outputs are compared too.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

import cv2
import numpy as np


# Output buffers allocated once, as toonkit's are: the timing is the
# filtering, not page faults on fresh arrays.
_buffers = {}


def _buffer(name, shape):
    if name not in _buffers or _buffers[name].shape != shape:
        _buffers[name] = np.empty(shape, np.float32)
    return _buffers[name]


def cv_gradients(img, ksize):
    gx, gy = _buffer("gx", img.shape), _buffer("gy", img.shape)
    cv2.Sobel(img, cv2.CV_32F, 1, 0, dst=gx, ksize=ksize, borderType=cv2.BORDER_REPLICATE)
    cv2.Sobel(img, cv2.CV_32F, 0, 1, dst=gy, ksize=ksize, borderType=cv2.BORDER_REPLICATE)
    return gx, gy


def cv_sobel(img, ksize):
    gx, gy = cv_gradients(img, ksize)
    np.abs(gx, out=gx)
    np.abs(gy, out=gy)
    return cv2.add(gx, gy, dst=_buffer("g", img.shape))


def timing_ms(fn, repeats):
    """(median, min) in ms."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    times.sort()
    return times[len(times) // 2], times[0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build_dir")
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1080)
    args = ap.parse_args()
    exe = os.path.join(args.build_dir, "bin", "bench_filter_timing")
    rng = np.random.default_rng(1)
    img = rng.random((args.height, args.width), dtype=np.float32)
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "in.f32")
        img.tofile(src)
        prefix = os.path.join(tmp, "out_")
        run = subprocess.run([exe, src, str(args.width), str(args.height), str(args.repeats), prefix],
                             check=True, capture_output=True, text=True)
        ours = {line.split()[0]: (float(line.split()[1]), float(line.split()[2]))
                for line in run.stdout.splitlines()}
        results = {k: np.fromfile(prefix + k + ".f32", dtype=np.float32).reshape(img.shape)
                   for k in ("sobel3", "sobel5")}
    threads = cv2.getNumThreads()
    fmt = lambda t: f"{t[0]:.3f} ms (min {t[1]:.3f})"
    print("median over", args.repeats, "runs; 1920x1080 float32 unless told")
    for n in sorted({1, threads}):
        cv2.setNumThreads(n)
        for label, fn in (("two cv2.Sobel calls (Gx, Gy) only", cv_gradients),
                          ("cv2 |Gx|+|Gy| (Sobel, abs, add)", cv_sobel)):
            t3 = timing_ms(lambda: fn(img, 3), args.repeats)
            t5 = timing_ms(lambda: fn(img, 5), args.repeats)
            print(f"{label}, {n} thread(s): 3x3 {fmt(t3)}, 5x5 {fmt(t5)}")
    print(f"toonkit sobel |Gx|+|Gy|, 1 thread: 3x3 {fmt(ours['sobel3_l1'])}, 5x5 {fmt(ours['sobel5_l1'])}")
    print(f"toonkit sobel l2 3x3 {fmt(ours['sobel3_l2'])}, contour {fmt(ours['contour'])}")
    d3 = np.max(np.abs(results["sobel3"] - cv_sobel(img, 3)))
    d5 = np.max(np.abs(results["sobel5"] * 12.0 - cv_sobel(img, 5).copy()))
    print(f"largest difference to OpenCV: 3x3 {d3:.3g}, 5x5 {d5:.3g} (of values up to "
          f"{cv_sobel(img, 5).max():.3g})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Two figures for the Python module:

1. the overhead of a render called from Python against the same render from
   C++ (toonkit_python_timing, run here in the same session): the teapot at
   1920x1080 with a style, median of N renders each;
2. the cost of a Python edge detector against its C++ twin, from the frames'
   "edges" stage time: the paper's contour filter and its Sobel operator in
   numpy (tests/python/test_04_python_plugins.py, which holds each to the
   same output as the C++ plugin) against the `contour` and `sobel` plugins.
   A Python plugin runs once on the whole frame holding the GIL; the C++ ones
   run per tile on every core.

    PYTHONPATH=<build>/python /usr/bin/python3 python/bench/measure_overhead.py <build> [--repeats 10]
        [--plugins-only]   (part 2 alone: needs no toonkit_python_timing)
"""

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import toonkit

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "tests" / "python"))
from test_04_python_plugins import (  # noqa: E402  (the numpy twins)
    SOBEL_PARAMS, contour_plugin_fn, sobel_plugin_fn, sobel_reads)

STYLE = {"shader": {"plugin": "toon", "ramp": [[0.0, 0.3], [0.35, 0.6], [0.75, 1.0]]},
         "edges": [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
                   {"plugin": "contour", "source": "Z", "kp": 0.2}],
         "lines": {"color": [0, 0, 0], "width": 1.5}}


def python_timing(fn, repeats):
    """Median and mean wall ms of fn(), and the median part of it outside
    the frame's stage timers (what the C++ harness also reports)."""
    fn()  # warm-up, as the C++ harness does
    times, gaps = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        frame = fn()
        times.append((time.perf_counter() - t0) * 1000.0)
        gaps.append(times[-1] - sum(frame.stats["stage_ms"].values()))
        del frame  # freed after the clock stops, as the C++ harness's frame is
    return statistics.median(times), statistics.mean(times), statistics.median(gaps)


def cpp_median_ms(harness, width, height, repeats, style_path):
    out = subprocess.run([str(harness), str(width), str(height), str(repeats), str(style_path)],
                         capture_output=True, text=True, check=True).stdout.strip()
    print(out)
    return float(out.split("median ")[1].split(" ms")[0]), float(out.split("stages: median ")[1].split(" ms")[0])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("build", help="build tree holding bin/toonkit_python_timing")
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--size", default="1920x1080")
    parser.add_argument("--plugins-only", action="store_true", help="only the Python plugins against the C++ ones")
    args = parser.parse_args()
    width, height = map(int, args.size.split("x"))
    scene = toonkit.Scene.teapot()
    if not args.plugins_only:
        render_overhead(args, scene, width, height)
    plugin_costs(args, scene, width, height)


def render_overhead(args, scene, width, height):
    # The machine is shared: C++ before and after Python, and their mean.
    style = toonkit.Style(STYLE)
    harness = pathlib.Path(args.build) / "bin" / "toonkit_python_timing"
    with tempfile.TemporaryDirectory() as tmp:
        style_path = pathlib.Path(tmp) / "style.json"
        style_path.write_text(json.dumps(STYLE))
        before, gap_before = cpp_median_ms(harness, width, height, args.repeats, style_path)
        py_median, py_mean, py_gap = python_timing(
            lambda: toonkit.render(scene, style, width=width, height=height), args.repeats)
        print(f"python render {width}x{height}: median {py_median:.2f} ms, mean {py_mean:.2f} ms over "
              f"{args.repeats}; outside the stages: median {py_gap:.3f} ms")
        after, gap_after = cpp_median_ms(harness, width, height, args.repeats, style_path)
    cpp_median, cpp_gap = (before + after) / 2, (gap_before + gap_after) / 2
    print(f"wall time, Python against C++: {py_median - cpp_median:+.2f} ms ({(py_median / cpp_median - 1) * 100:+.2f}%)"
          " (machine load moves this)")
    print(f"time outside the stages, Python against C++: {py_gap - cpp_gap:+.3f} ms "
          f"({(py_gap - cpp_gap) / cpp_median * 100:+.3f}% of a render)")


def edges_ms(scene, name, params, width, height, repeats):
    """Median "edges" stage time of a render with the one edge detector."""
    style = toonkit.Style({"shader": {"plugin": "flat"}, "edges": [dict(plugin=name, **params)]})
    toonkit.render(scene, style, width=width, height=height)  # warm-up
    return statistics.median(toonkit.render(scene, style, width=width, height=height).stats["stage_ms"]["edges"]
                             for _ in range(repeats))


def plugin_costs(args, scene, width, height):
    toonkit.register_edge("contour_numpy", reads=lambda p: ["Z"] if p["source"] == "Z" else ["Z", p["source"]],
                          fn=contour_plugin_fn,
                          params={"kp": {"default": 0.2, "min": 0.0, "max": 1.0, "min_exclusive": True},
                                  "source": {"default": "Z", "choices": ["Z", "Nv", "N"]}})
    toonkit.register_edge("sobel_numpy", reads=sobel_reads, fn=sobel_plugin_fn, params=SOBEL_PARAMS)
    cases = [("contour", {"source": "Z", "kp": 0.2}), ("contour", {"source": "Nv", "kp": 0.2}),
             ("sobel", {"source": "Nv", "size": 3}), ("sobel", {"source": "Nv", "size": 5})]
    print(f"threads: {os.cpu_count()} cores; edges stage at {width}x{height}, median of {args.repeats}")
    for plugin, params in cases:
        # The C++ plugin as the paper draws it ("thin": false): the mask the twin computes.
        cpp = edges_ms(scene, plugin, {**params, "thin": False}, width, height, args.repeats)
        py = edges_ms(scene, plugin + "_numpy", params, width, height, args.repeats)
        text = " ".join(f"{k}={v}" for k, v in params.items())
        print(f"{plugin} {text}: C++ plugin {cpp:.2f} ms, numpy plugin {py:.2f} ms ({py / cpp:.1f}x)")


if __name__ == "__main__":
    main()

"""A custom edge detector written in Python: a depth-gradient detector on
numpy arrays, registered next to the C++ plugins and used from a style like
them.

    /usr/bin/python3 examples/python_edge_detector.py [--size 640x480] [--out python_edges.png]
"""

import argparse

import numpy as np

import toonkit


def depth_steps(channels, params):
    """Edge where the relative depth jumps by more than `jump` between
    neighbours (ln Z, so the scene's scale does not matter); 0 on the
    background, as the C++ detectors do."""
    z = channels["Z"]
    covered = np.isfinite(z)
    log_z = np.log(np.where(covered, z, np.nanmax(np.where(covered, z, np.nan)) * 4.0))
    dx = np.abs(np.diff(log_z, axis=1, append=log_z[:, -1:]))
    dy = np.abs(np.diff(log_z, axis=0, append=log_z[-1:, :]))
    edges = (np.maximum(dx, dy) > params["jump"]).astype(np.float32)
    edges[~covered] = 0.0
    return edges


toonkit.register_edge("depth_steps", reads=["Z"], fn=depth_steps,
                      params={"jump": {"default": 0.02, "min": 0.0, "max": 10.0, "min_exclusive": True,
                                       "doc": "smallest relative depth jump drawn"}},
                      doc="relative depth jumps, in numpy (examples/python_edge_detector.py)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--out", default="python_edges.png")
    args = parser.parse_args()
    width, height = map(int, args.size.split("x"))

    print(toonkit.plugin("depth_steps"))
    style = toonkit.Style({"shader": {"plugin": "toon"},
                           "edges": [{"plugin": "depth_steps", "jump": 0.05},
                                     {"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4}]})
    frame = toonkit.render(toonkit.Scene.teapot(), style, width=width, height=height)
    mask = frame.aov("edges.0_depth_steps")
    print(f"{int(mask.sum())} depth-step pixels; edges stage {frame.stats['stage_ms']['edges']:.1f} ms")
    frame.write(args.out)


if __name__ == "__main__":
    main()

"""Where Cycles puts a pixel's samples, measured: is N*N-sample Cycles toonkit's --ssaa N grid?

  blender -b --factory-startup -noaudio --python reference/blender/sample_positions.py -- \
          [--size PX] [--samples K] [--filter-width W] [--json OUT]

A plane fills the view of an orthographic camera with an emission of the Window texture
coordinate, so each sample returns its own film position. Rendering one sample at a time
(`cycles.sample_offset` = k, `samples` = 1; float EXR, read back by Blender) gives the position
of sample k in every pixel; a K-sample render is checked to be the mean of samples 0..K-1. For
each sampling pattern of Blender 3.4 (Progressive Multi-Jitter, Sobol-Burley), box filter of
width W (default 1 px), seed 0, no adaptive sampling, it prints how far sample 0 is from the
pixel centre and in what share of pixels the first N*N samples fall one in each of the N x N
sub-pixels (what toonkit's --ssaa N, one sample at each sub-pixel centre, has by construction).
reference/README.md ("Supersampled fills") gives the figures.
"""
import argparse
import json
import os
import shutil
import sys
import tempfile

import numpy
import bpy

PATTERNS = ("PROGRESSIVE_MULTI_JITTER", "SOBOL")


def scene_of(size, filter_width):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.mesh.primitive_plane_add(size=100)
    plane = bpy.context.object
    cam_data = bpy.data.cameras.new("camera")
    cam_data.type = "ORTHO"
    cam_data.ortho_scale = 2.0
    cam = bpy.data.objects.new("camera", cam_data)
    sc.collection.objects.link(cam)
    cam.location = (0, 0, 10)
    sc.camera = cam
    mat = bpy.data.materials.new("window")
    mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    coords = tree.nodes.new("ShaderNodeTexCoord")
    emission = tree.nodes.new("ShaderNodeEmission")
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(coords.outputs["Window"], emission.inputs["Color"])
    tree.links.new(emission.outputs["Emission"], out.inputs["Surface"])
    plane.data.materials.append(mat)
    sc.render.engine = "CYCLES"
    sc.cycles.device = "CPU"
    sc.cycles.use_adaptive_sampling = False
    sc.cycles.use_denoising = False
    sc.cycles.seed = 0
    sc.cycles.use_animated_seed = False
    sc.cycles.pixel_filter_type = "BOX"
    sc.cycles.filter_width = filter_width
    sc.render.resolution_x = sc.render.resolution_y = size
    sc.render.resolution_percentage = 100
    sc.view_settings.view_transform = "Standard"
    fmt = sc.render.image_settings
    fmt.file_format, fmt.color_mode, fmt.color_depth = "OPEN_EXR", "RGBA", "32"
    return sc


def render_offsets(sc, tmp, samples, offset):
    """Per pixel, the mean film position of samples offset..offset+samples-1, in pixels from its
    centre: (size, size, 2), rows bottom to top."""
    sc.cycles.samples = samples
    sc.cycles.sample_offset = offset
    sc.render.filepath = os.path.join(tmp, f"s{samples}_o{offset}.exr")
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(sc.render.filepath)
    n = sc.render.resolution_x
    px = numpy.empty(n * n * 4, numpy.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    px = px.reshape(n, n, 4).astype(numpy.float64)
    centre = numpy.arange(n) + 0.5
    return numpy.stack([px[..., 0] * n - centre[None, :], px[..., 1] * n - centre[:, None]], axis=-1)


def one_per_cell(points, n):
    """Share of pixels whose points (size, size, n*n, 2) fall one in each of the n x n sub-pixels."""
    cell = numpy.clip(numpy.floor((points + 0.5) * n), 0, n - 1).astype(int)
    index = numpy.sort(cell[..., 0] * n + cell[..., 1], axis=-1)
    return float((index == numpy.arange(n * n)).all(axis=-1).mean())


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="sample_positions.py")
    p.add_argument("--size", type=int, default=32, help="image width and height in pixels (default 32)")
    p.add_argument("--samples", type=int, default=16, help="samples to place, one render each (default 16)")
    p.add_argument("--filter-width", type=float, default=1.0)
    p.add_argument("--json")
    o = p.parse_args(argv)
    report = {"blender": bpy.app.version_string, "size": o.size, "filter_width_px": o.filter_width,
              "patterns": {}}
    tmp = tempfile.mkdtemp(prefix="toonkit_samples_")
    try:
        for pattern in PATTERNS:
            sc = scene_of(o.size, o.filter_width)
            sc.cycles.sampling_pattern = pattern
            pts = numpy.stack([render_offsets(sc, tmp, 1, k) for k in range(o.samples)], axis=2)
            r = {"sample0_max_offset_px": float(numpy.abs(pts[:, :, 0]).max()),
                 "max_offset_px": float(numpy.abs(pts).max())}
            for n in (2, 3, 4):
                if n * n > o.samples:
                    continue
                mean = render_offsets(sc, tmp, n * n, 0)
                r[f"samples_{n * n}_render_minus_mean_of_singles_px"] = float(
                    numpy.abs(mean - pts[:, :, :n * n].mean(axis=2)).max())
                r[f"first_{n * n}_one_per_{n}x{n}_cell"] = one_per_cell(pts[:, :, :n * n], n)
                r[f"samples_1_to_{n * n}_one_per_{n}x{n}_cell"] = (
                    one_per_cell(pts[:, :, 1:n * n + 1], n) if n * n + 1 <= o.samples else None)
            report["patterns"][pattern] = r
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    text = json.dumps(report, indent=1)
    print("sample_positions.py: " + text)
    if o.json:
        with open(o.json, "w") as f:
            f.write(text + "\n")


main()

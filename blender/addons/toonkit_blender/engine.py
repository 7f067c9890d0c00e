"""The toonkit render engine: F12 and Render Animation (and `blender -b file.blend -a`)
render each frame with toonkit from the evaluated depsgraph."""
import math
import sys
import time

import numpy as np

import bpy

from . import convert, style

ENGINE = "TOONKIT"
# Cycles writes 1e10 as the Depth of the background; toonkit's Z is inf there
BACKGROUND_DEPTH = 1e10


def import_toonkit():
    try:
        import toonkit
    except ImportError as e:
        raise RuntimeError(
            f"cannot import the toonkit module ({e}): put its folder (a build's build/python, or the "
            "installed package) on PYTHONPATH, or set it in the add-on's preferences") from None
    return toonkit


def wanted_passes(scene, view_layer):
    """{pass name: (channels, chan id, type)} the view layer asks for, besides Combined."""
    out = {}
    if view_layer.use_pass_z:
        out["Depth"] = (1, "Z", "VALUE")
    if view_layer.use_pass_normal:
        out["Normal"] = (3, "XYZ", "VECTOR")
    if view_layer.use_pass_object_index:
        out["IndexOB"] = (1, "X", "VALUE")
    if view_layer.use_pass_material_index:
        out["IndexMA"] = (1, "X", "VALUE")
    if scene.toonkit.pass_lines:
        out["Lines"] = (1, "X", "VALUE")
    return out


def aov_groups(passes):
    groups = []
    for name, group in (("Depth", "Z"), ("Normal", "N"), ("IndexOB", "id"), ("IndexMA", "id")):
        if name in passes and group not in groups:
            groups.append(group)
    return groups


def scene_style(toonkit, depsgraph, warnings):
    """The toonkit.Style the scene asks for (style.scene_style), validated by toonkit."""
    spec, source = style.scene_style(depsgraph.scene, depsgraph.view_layer, warnings)
    return toonkit.Style.load(spec) if isinstance(spec, str) else toonkit.Style(spec, source)


def render_frame(depsgraph, camera=None, threads=0):
    """Converts and renders one frame; returns (frame, conversion, style, warnings,
    {stage: seconds}). Raises toonkit.Error (bad style, ...), convert.ConvertError or
    RuntimeError with a message for the user."""
    toonkit = import_toonkit()
    scene = depsgraph.scene
    view_layer = depsgraph.view_layer
    times = {}
    t0 = time.perf_counter()
    conv = convert.convert(depsgraph, camera)
    times["convert"] = time.perf_counter() - t0
    warnings = list(conv.warnings)
    tk_style = scene_style(toonkit, depsgraph, warnings)
    passes = wanted_passes(scene, view_layer)
    aovs = aov_groups(passes)
    t1 = time.perf_counter()
    frame = toonkit.render(conv.scene, tk_style, width=conv.width, height=conv.height, ssaa=scene.toonkit.ssaa,
                           camera=conv.camera_name, threads=threads, aovs=aovs or None)
    times["render"] = time.perf_counter() - t1
    return frame, conv, tk_style, warnings, times


def render_region(render):
    """(x, y, w, h) of the pixels Blender renders, y from the bottom: the whole image, or the
    render region (Render Region / border) as Blender places it, each edge at the nearest pixel
    (the region's float32 0.7 x 640 is 447.99999, and Blender's last column there is 447)."""
    w, h = convert.render_size(render)
    if not render.use_border:
        return 0, 0, w, h
    def nearest(v):  # C's roundf, halves away from 0 (Python's round takes them to even)
        return math.floor(v + 0.5)
    x0, x1 = nearest(render.border_min_x * w), nearest(render.border_max_x * w)
    y0, y1 = nearest(render.border_min_y * h), nearest(render.border_max_y * h)
    return x0, y0, max(1, x1 - x0), max(1, y1 - y0)


def _rows(plane, crop):
    """A top-to-bottom (H, W[, C]) array cropped and flipped to Blender's bottom-to-top rows, as
    the (pixels, channels) float32 array RenderPass.rect.foreach_set takes whole."""
    x, y, w, h = crop
    rows = np.ascontiguousarray(plane[y:y + h, x:x + w][::-1], dtype=np.float32)
    return rows.reshape(w * h, -1)


def pass_pixels(frame, name, crop):
    if name == "Depth":
        z = frame.aov("Z")
        return _rows(np.where(np.isfinite(z), z, BACKGROUND_DEPTH), crop)
    if name == "Normal":
        n = np.stack([frame.aov("N.X"), frame.aov("N.Y"), frame.aov("N.Z")], axis=-1)
        return _rows(n, crop)
    if name == "IndexOB":
        return _rows(frame.aov("id.object"), crop)
    if name == "IndexMA":
        return _rows(frame.aov("id.material"), crop)
    if name == "Lines":
        masks = [frame.aov(c) for c in frame.channels if c.startswith("edges.")]
        lines = np.maximum.reduce(masks) if masks else np.zeros((frame.height, frame.width), np.float32)
        return _rows(np.clip(lines, 0.0, 1.0), crop)
    raise KeyError(name)


def combined_pixels(frame, crop):
    img = frame.image
    # toonkit's alpha is straight, a render result's premultiplied
    premultiplied = np.concatenate([img[..., :3] * img[..., 3:4], img[..., 3:4]], axis=-1)
    return _rows(premultiplied, crop)


class ToonkitRenderEngine(bpy.types.RenderEngine):
    bl_idname = ENGINE
    bl_label = "toonkit"
    bl_use_preview = False
    bl_use_postprocess = True
    # toonkit draws the Freestyle line sets itself (style.freestyle_lines): Blender must not
    # run Freestyle over the result
    bl_use_custom_freestyle = True

    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", "COLOR")
        for name, (channels, chan_id, kind) in wanted_passes(scene, renderlayer).items():
            self.register_pass(scene, renderlayer, name, channels, chan_id, kind)

    def render(self, depsgraph):
        scene = depsgraph.scene
        r = scene.render
        threads = r.threads if r.threads_mode == "FIXED" else 0
        self.update_stats("", "toonkit: converting the scene")
        try:
            self._render(depsgraph, threads)
        except Exception as e:  # every failure is reported, none reaches Blender's render loop
            self._fail(e)

    def _render(self, depsgraph, threads):
        scene = depsgraph.scene
        r = scene.render
        frame, conv, _style, warnings, times = render_frame(depsgraph, self.camera_override, threads)
        for w in warnings:
            self.report({"WARNING"}, f"toonkit: {w}")
            print(f"toonkit: warning: {w}", file=sys.stderr)
        if self.test_break():
            return
        x, y, w, h = render_region(r)
        # the region's pixels of toonkit's frame (rows from the top there, from the bottom here)
        cx, cy, _cw, ch = conv.crop
        crop = (cx + x, cy + ch - (y + h), w, h)
        # a render region's result starts at the region (begin_result's origin is the region's)
        result = self.begin_result(0, 0, w, h)
        try:
            layer = result.layers[0]
            layer.passes["Combined"].rect.foreach_set(combined_pixels(frame, crop))
            for name in wanted_passes(scene, depsgraph.view_layer):
                p = layer.passes.get(name)
                if p is not None:
                    p.rect.foreach_set(pass_pixels(frame, name, crop))
        finally:
            self.end_result(result)
        c = conv.counts
        self.update_stats("", f"toonkit: {c['triangles_converted']} triangles converted in "
                              f"{times['convert'] * 1e3:.0f} ms, rendered in {times['render'] * 1e3:.0f} ms")

    # The 3D viewport's Rendered shading: the scene is converted when the depsgraph changes
    # (view_update), and each redraw only moves the toonkit camera to the view and renders.
    def view_update(self, context, depsgraph):
        self._viewport = None
        try:
            view = convert.viewport_view(context.region, context.region_data)
            self._viewport = convert.convert(depsgraph, view=view)
        except Exception as e:  # as in render(): reported, never raised into Blender
            self._fail(e)

    def view_draw(self, context, depsgraph):
        import gpu
        from gpu_extras.presets import draw_texture_2d
        if getattr(self, "_viewport", None) is None:
            self.view_update(context, depsgraph)
            if self._viewport is None:
                return
        conv = self._viewport
        try:
            toonkit = import_toonkit()
            warnings = []
            view = convert.viewport_view(context.region, context.region_data)
            width, height, crop = view.place(conv.scene, warnings, camera=conv.scene.cameras[0])
            tk_style = scene_style(toonkit, depsgraph, warnings)
            frame = toonkit.render(conv.scene, tk_style, width=width, height=height, camera=view.name)
        except Exception as e:
            self._fail(e)
            return
        pixels = combined_pixels(frame, crop)  # bottom-up rows, as a GPU texture's
        buffer = gpu.types.Buffer("FLOAT", pixels.size, pixels.ravel())
        texture = gpu.types.GPUTexture((view.width, view.height), format="RGBA16F", data=buffer)
        gpu.state.blend_set("ALPHA_PREMULT")
        self.bind_display_space_shader(depsgraph.scene)
        draw_texture_2d(texture, (0, 0), view.width, view.height)
        self.unbind_display_space_shader()
        gpu.state.blend_set("NONE")

    def _fail(self, e):
        # toonkit.Error is a ValueError, toonkit.MissingFileError an OSError: their messages name
        # the file and the place; anything else is a bug, named by its type
        expected = isinstance(e, (convert.ConvertError, RuntimeError, ValueError, OSError))
        msg = str(e) if expected else f"{type(e).__name__}: {e}"
        # the viewport redraws often: say each error once, until another one comes
        if msg == getattr(self, "_last_error", None):
            return
        self._last_error = msg
        self.report({"ERROR"}, f"toonkit: {msg}")
        print(f"toonkit: error: {msg}", file=sys.stderr)
        if hasattr(self, "error_set"):
            self.error_set(f"toonkit: {msg}")


# Blender's own panels (output, dimensions, passes, Freestyle line sets, camera and light data,
# ...) are shown for the engines in their COMPAT_ENGINES; toonkit joins those every built-in
# engine shares (they name BLENDER_RENDER), not Eevee's or Cycles' own
def _compat_panels():
    for name in dir(bpy.types):
        cls = getattr(bpy.types, name, None)
        engines = getattr(cls, "COMPAT_ENGINES", None)
        if isinstance(engines, set) and "BLENDER_RENDER" in engines:
            yield cls


def register():
    bpy.utils.register_class(ToonkitRenderEngine)
    for panel in _compat_panels():
        panel.COMPAT_ENGINES.add(ENGINE)


def unregister():
    for panel in _compat_panels():
        panel.COMPAT_ENGINES.discard(ENGINE)
    bpy.utils.unregister_class(ToonkitRenderEngine)

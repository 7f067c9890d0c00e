"""The viewport's View against Blender's own projection (Blender side, needs a window: Xvfb).

  xvfb-run -a blender --factory-startup -noaudio --addons toonkit_blender --python-exit-code 1 \\
      FILE.blend --python tests/blender/viewport_cases.py -- OUT.json

For several states of the 3D viewport (a free perspective view, another lens, a free
orthographic view, the camera view zoomed and panned), the points of every mesh vertex are
projected to pixels twice: by Blender (rv3d.perspective_matrix, OpenGL's NDC to the region's
pixels) and by the toonkit camera convert.viewport_view places (its camera-to-world matrix,
field of view or half height, the larger image and the crop that stand for a shift, as toonkit's
projection maps camera space to pixels), less the whole-pixel rounding of the shift View.place
states. Then the viewport is switched to Rendered shading and drawn once by the engine
(view_draw) and the area saved beside OUT (OUT.png), counting its white pixels (the style's
background, which Solid shading never draws). Writes {case: {"points", "max_px",
"rounding_px"}, "drawn": {"pixels", "white"}} to OUT.json.
"""
import json
import math
import sys

import bpy
import numpy as np

OUT = sys.argv[sys.argv.index("--") + 1]


def view3d():
    win = bpy.context.window_manager.windows[0]
    area = next(a for a in win.screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    return win, area, region


def world_points():
    dg = bpy.context.evaluated_depsgraph_get()
    pts = []
    for ob in bpy.context.scene.objects:
        if ob.type == "MESH":
            me = ob.evaluated_get(dg).data
            co = np.empty(3 * len(me.vertices), np.float32)
            me.vertices.foreach_get("co", co)
            m = np.array(ob.matrix_world)
            pts.append(co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3])
    return np.concatenate(pts).astype(np.float64)


def blender_pixels(rv3d, region, pts):
    p = np.array(rv3d.perspective_matrix, dtype=np.float64)
    h = np.c_[pts, np.ones(len(pts))] @ p.T
    ndc = h[:, :2] / h[:, 3:4]
    return np.c_[(ndc[:, 0] + 1) / 2 * region.width, (1 - ndc[:, 1]) / 2 * region.height], h[:, 3]


def toonkit_pixels(view, pts):
    """toonkit's projection of the View as placed: camera space, the larger image, the crop."""
    rx, ry = round(view.shift[0]), round(view.shift[1])
    big_w, big_h = view.width + 2 * abs(rx), view.height + 2 * abs(ry)
    crop_x, crop_y = abs(rx) + rx, abs(ry) - ry
    c = (np.c_[pts, np.ones(len(pts))] @ np.linalg.inv(view.matrix).T)[:, :3]
    half = view.half_height * big_h / view.height
    sy, sx = 1.0 / half, 1.0 / (half * big_w / big_h)
    w = -c[:, 2] if view.perspective else np.ones(len(c))
    px = (0.5 + 0.5 * c[:, 0] * sx / w) * big_w - crop_x
    py = (0.5 - 0.5 * c[:, 1] * sy / w) * big_h - crop_y
    # a shift drawn rx px where Blender has dx moves the image by dx - rx (x right), ry - dy (y down)
    return np.c_[px, py], (view.shift[0] - rx, ry - view.shift[1])


def run():
    from toonkit_blender import convert
    win, area, region = view3d()
    space = area.spaces.active
    rv3d = space.region_3d
    pts = world_points()
    cases = {}
    states = {
        "free_perspective": dict(view_perspective="PERSP", lens=50.0, rotation=(60, 0, 30), distance=12.0),
        "free_perspective_wide": dict(view_perspective="PERSP", lens=18.0, rotation=(75, 0, -40), distance=9.0),
        "free_orthographic": dict(view_perspective="ORTHO", lens=50.0, rotation=(55, 0, 120), distance=10.0),
        "camera_zoomed_panned": dict(view_perspective="CAMERA", zoom=12.0, offset=(0.07, -0.05)),
    }
    for name, st in states.items():
        rv3d.view_perspective = st["view_perspective"]
        if "lens" in st:
            space.lens = st["lens"]
            rv3d.view_rotation = __import__("mathutils").Euler([math.radians(a) for a in st["rotation"]]).to_quaternion()
            rv3d.view_distance = st["distance"]
            rv3d.view_location = (0.0, 0.0, 0.5)
        else:
            rv3d.view_camera_zoom, rv3d.view_camera_offset = st["zoom"], st["offset"]
        with bpy.context.temp_override(window=win, screen=win.screen, area=area, region=region):
            bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)  # the matrices follow the view
        view = convert.viewport_view(region, rv3d)
        theirs, wclip = blender_pixels(rv3d, region, pts)
        ours, rounding = toonkit_pixels(view, pts)
        seen = wclip > 0
        err = np.abs(ours[seen] - theirs[seen] - np.array(rounding))
        cases[name] = {"points": int(seen.sum()), "max_px": float(err.max()), "rounding_px": list(map(float, rounding)),
                       "perspective": view.perspective, "size": [view.width, view.height]}
        print(f"viewport_cases.py: {name}: {cases[name]}")
    # one real draw in Rendered shading, the camera view filling most of the region: the style's
    # background is white, which Solid shading never draws
    space.shading.type = "RENDERED"
    space.overlay.show_overlays = False
    rv3d.view_camera_zoom, rv3d.view_camera_offset = 0.0, (0.0, 0.0)
    bpy.app.timers.register(lambda: shoot(cases), first_interval=2.0)


def shoot(cases):
    """After the Rendered redraw (a timer later, as the window draws between)."""
    win, area, region = view3d()
    shot = OUT[:-len(".json")] + ".png"
    with bpy.context.temp_override(window=win, screen=win.screen, area=area, region=region):
        bpy.ops.screen.screenshot_area(filepath=shot)
    img = bpy.data.images.load(shot)
    px = np.empty(img.size[0] * img.size[1] * 4, np.float32)
    img.pixels.foreach_get(px)
    rgb = px.reshape(-1, 4)[:, :3]
    cases["drawn"] = {"pixels": int(len(rgb)), "white": int((rgb.min(axis=1) >= 0.99).sum())}
    with open(OUT, "w") as f:
        json.dump(cases, f, indent=1)
    bpy.ops.wm.quit_blender()


bpy.app.timers.register(run, first_interval=1.0)

"""The README's screenshot: Blender's window (under Xvfb) with a toonkit render in the Image
Editor and the toonkit panels in the render properties.

  xvfb-run -a -s "-screen 0 1600x900x24" blender --factory-startup -noaudio --addons toonkit_blender \
      SCENE.blend --python blender/screenshot.py -- OUT.png

SCENE.blend is tests/blender/make_blends.py's still.blend (the occluders reference scene); the
script switches it to the render panel's style (a ColorRamp, silhouette, crease and border,
a highlight), renders it (F12), shows the result and saves the window.
"""
import sys

import bpy

OUT = sys.argv[sys.argv.index("--") + 1]


def window_context(area_type):
    win = bpy.context.window_manager.windows[0]
    area = max((a for a in win.screen.areas if a.type == area_type), key=lambda a: a.width * a.height)
    return {"window": win, "screen": win.screen, "area": area, "region": area.regions[-1]}


def setup():
    scene = bpy.context.scene
    tk = scene.toonkit
    tk.style_source = "PANEL"
    bpy.ops.toonkit.ramp_new()
    for plugin in ("silhouette", "crease", "border"):
        bpy.ops.toonkit.edge_add()
        tk.edges[-1].plugin = plugin
    tk.specular, tk.line_width = True, 1.5
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False  # the style's white background, not Blender's checkerboard
    bpy.ops.render.render()
    win = bpy.context.window_manager.windows[0]
    areas = sorted(win.screen.areas, key=lambda a: a.width * a.height, reverse=True)
    view = areas[0]
    view.type = "IMAGE_EDITOR"
    view.spaces.active.image = bpy.data.images["Render Result"]
    for area in win.screen.areas:
        if area.type == "PROPERTIES":
            area.spaces.active.context = "RENDER"
    bpy.app.timers.register(fit, first_interval=1.0)


def fit():
    with bpy.context.temp_override(**window_context("IMAGE_EDITOR")):
        bpy.ops.image.view_all(fit_view=True)
    bpy.app.timers.register(shoot, first_interval=1.5)


def shoot():
    with bpy.context.temp_override(**window_context("IMAGE_EDITOR")):
        bpy.ops.screen.screenshot(filepath=OUT)
    print(f"screenshot.py: wrote {OUT}")
    bpy.ops.wm.quit_blender()


bpy.app.timers.register(setup, first_interval=2.0)

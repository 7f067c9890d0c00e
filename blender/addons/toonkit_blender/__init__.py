"""toonkit as a Blender render engine: F12 and Render Animation draw the scene with toonkit's
cel shading and lines, straight from Blender's evaluated depsgraph (no export).

Needs the toonkit Python module (a build's build/python, or the installed package) on
Blender's Python path: PYTHONPATH, or the add-on's preferences. README.md, "Blender add-on".
"""

bl_info = {
    "name": "toonkit",
    "author": "toonkit",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Render Properties > Render Engine > toonkit",
    "description": "Cel-shaded (toon) rendering with toonkit, lines from Freestyle line sets or toonkit's detectors",
    "category": "Render",
}

from . import engine, props, ui  # noqa: E402  (bl_info first, as Blender reads it)


def register():
    props.register()
    engine.register()
    ui.register()


def unregister():
    ui.unregister()
    engine.unregister()
    props.unregister()

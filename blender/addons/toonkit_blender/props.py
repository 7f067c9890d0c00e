"""The add-on's settings, on the scene (scene.toonkit) and in its preferences."""
import os
import sys

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty, StringProperty)

SOURCES = [(s, s, f"the G-buffer's {s}") for s in ("Nv", "N", "Z", "albedo", "uv", "normal_map")]
DETECTORS = [
    ("silhouette", "Silhouette", "object-space: edges between a front and a back face"),
    ("crease", "Crease", "object-space: edges whose dihedral angle is below the crease angle"),
    ("border", "Border", "object-space: edges with one face, and between materials"),
    ("sobel", "Sobel", "image-space: Sobel filter on a G-buffer channel"),
    ("contour", "Contour", "image-space: Decaudin/Saito contour filter"),
    ("id_boundary", "Id boundary", "image-space: where the object or material id changes"),
]


class ToonkitEdge(bpy.types.PropertyGroup):
    plugin: EnumProperty(name="Detector", items=DETECTORS, default="silhouette")
    source: EnumProperty(name="Source", items=SOURCES, default="Nv")
    size: EnumProperty(name="Size", items=[("3", "3x3", ""), ("5", "5x5", "")], default="3")
    auto_threshold: BoolProperty(name="Automatic threshold", default=True,
                                 description="Otsu's threshold over the covered pixels of each frame")
    threshold: FloatProperty(name="Threshold", default=0.25, min=0.0, max=100.0)
    auto_kp: BoolProperty(name="Automatic kp", default=False)
    kp: FloatProperty(name="kp", default=0.2, min=0.0, max=1.0)
    luma: BoolProperty(name="Luma", default=False, description="greyscale a colour source first")
    thin: BoolProperty(name="Centre lines", default=True,
                       description="one line per edge (off: the thresholded mask, the paper's look)")
    crease_angle: FloatProperty(name="Crease angle", default=134.43, min=0.0, max=180.0,
                                description="degrees; edges whose dihedral angle is below are creases")


class ToonkitSettings(bpy.types.PropertyGroup):
    style_source: EnumProperty(name="Style", items=[
        ("PANEL", "Panel", "the settings below"),
        ("FILE", "File", "a toonkit style JSON file")], default="PANEL")
    style_file: StringProperty(name="Style file", subtype="FILE_PATH")
    shader: EnumProperty(name="Shader", items=[(s, s, "") for s in ("toon", "flat", "phong")], default="toon")
    ramp: PointerProperty(name="Ramp", type=bpy.types.Texture,
                          description="a Blend texture whose ColorRamp is read as the toon ramp's steps")
    specular: BoolProperty(name="Highlight", default=False)
    specular_power: FloatProperty(name="Power", default=40.0, min=0.0)
    specular_threshold: FloatProperty(name="Threshold", default=0.9, min=0.0, max=1.0)
    shadows: BoolProperty(name="Shadows", default=False)
    edges: CollectionProperty(type=ToonkitEdge)
    edge_index: IntProperty()
    use_freestyle: BoolProperty(
        name="Freestyle line sets", default=True,
        description="when Freestyle is on, draw the view layer's line sets (silhouette, border, crease) "
                    "with toonkit in place of the edges above")
    line_color: FloatVectorProperty(name="Line colour", subtype="COLOR", size=3, default=(0, 0, 0), min=0, max=1)
    line_width: FloatProperty(name="Width", default=1.5, min=0.0)
    width_unit: EnumProperty(name="Unit", items=[("px", "Pixels", ""), ("height", "Image height", "")],
                             default="px")
    antialias: BoolProperty(name="Anti-aliased lines", default=True)
    background: FloatVectorProperty(name="Background", subtype="COLOR", size=4, default=(1, 1, 1, 1), min=0, max=1)
    ssaa: IntProperty(name="Supersampling", default=1, min=1, max=8, description="N x N samples a pixel")
    pass_lines: BoolProperty(name="Lines pass", default=False,
                             description="a render pass with the lines' coverage (every detector)")


def _module_path_changed(prefs, _context):
    add_module_path(prefs.module_path)


class ToonkitPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__
    module_path: StringProperty(
        name="toonkit module folder", subtype="DIR_PATH", update=_module_path_changed,
        description="the folder holding the toonkit package (a build's build/python), when it is not on "
                    "Blender's Python path already")

    def draw(self, _context):
        self.layout.prop(self, "module_path")


def add_module_path(path):
    path = bpy.path.abspath(path) if path else ""
    if path and os.path.isdir(path) and path not in sys.path:
        sys.path.insert(0, path)


CLASSES = (ToonkitEdge, ToonkitSettings, ToonkitPreferences)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.toonkit = PointerProperty(type=ToonkitSettings)
    prefs = bpy.context.preferences.addons.get(__package__)
    if prefs is not None:
        add_module_path(prefs.preferences.module_path)


def unregister():
    del bpy.types.Scene.toonkit
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)

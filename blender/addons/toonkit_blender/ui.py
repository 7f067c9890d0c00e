"""The render-properties panels of the toonkit engine."""
import bpy

from . import style

ENGINE = "TOONKIT"


class TOONKIT_OT_ramp_new(bpy.types.Operator):
    """Make a ramp texture for the toon shader (its ColorRamp is read as the ramp's steps)"""
    bl_idname = "toonkit.ramp_new"
    bl_label = "New ramp"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        tex = bpy.data.textures.new("toonkit ramp", "BLEND")
        tex.use_color_ramp = True
        ramp = tex.color_ramp
        ramp.interpolation = "CONSTANT"
        els = ramp.elements
        while len(els) > 1:
            els.remove(els[-1])
        (index, shade), rest = style.DEFAULT_RAMP[0], style.DEFAULT_RAMP[1:]
        els[0].position, els[0].color = index, (shade, shade, shade, 1)
        for index, shade in rest:
            els.new(index).color = (shade, shade, shade, 1)
        context.scene.toonkit.ramp = tex
        return {"FINISHED"}


class TOONKIT_OT_edge_add(bpy.types.Operator):
    """Add an edge detector"""
    bl_idname = "toonkit.edge_add"
    bl_label = "Add detector"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        tk = context.scene.toonkit
        tk.edges.add()
        tk.edge_index = len(tk.edges) - 1
        return {"FINISHED"}


class TOONKIT_OT_edge_remove(bpy.types.Operator):
    """Remove the selected edge detector"""
    bl_idname = "toonkit.edge_remove"
    bl_label = "Remove detector"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return len(context.scene.toonkit.edges) > 0

    def execute(self, context):
        tk = context.scene.toonkit
        tk.edges.remove(tk.edge_index)
        tk.edge_index = max(0, min(tk.edge_index, len(tk.edges) - 1))
        return {"FINISHED"}


class TOONKIT_UL_edges(bpy.types.UIList):
    def draw_item(self, _context, layout, _data, item, _icon, _active_data, _active_prop, _index=0):
        layout.prop(item, "plugin", text="", emboss=False)


class ToonkitPanel:
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES

    def settings_layout(self, context):
        """(scene.toonkit, the panel's layout with property labels split off)"""
        self.layout.use_property_split = True
        return context.scene.toonkit, self.layout


class RENDER_PT_toonkit(ToonkitPanel, bpy.types.Panel):
    bl_label = "toonkit"

    def draw(self, context):
        tk, layout = self.settings_layout(context)
        layout.prop(tk, "style_source", expand=True)
        if tk.style_source == "FILE":
            layout.prop(tk, "style_file")
        layout.prop(tk, "ssaa")
        layout.prop(tk, "pass_lines")


class PanelStyle(ToonkitPanel):
    """A sub-panel of the render panel's own style (hidden when a style file is used)."""
    bl_parent_id = "RENDER_PT_toonkit"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.scene.toonkit.style_source == "PANEL"


class RENDER_PT_toonkit_shader(PanelStyle, bpy.types.Panel):
    bl_label = "Shader"

    def draw(self, context):
        tk, layout = self.settings_layout(context)
        layout.prop(tk, "shader")
        if tk.shader == "toon":
            row = layout.row(align=True)
            row.prop(tk, "ramp")
            row.operator("toonkit.ramp_new", text="", icon="ADD")
            if tk.ramp is not None and tk.ramp.color_ramp is not None:
                layout.template_color_ramp(tk.ramp, "color_ramp", expand=True)
            else:
                layout.label(text="No ramp: toonkit's default steps 0.3, 0.6, 1.0")
            layout.prop(tk, "specular")
            if tk.specular:
                layout.prop(tk, "specular_power")
                layout.prop(tk, "specular_threshold")
            layout.prop(tk, "shadows")
        layout.prop(tk, "background")


class RENDER_PT_toonkit_edges(PanelStyle, bpy.types.Panel):
    bl_label = "Edges"

    def draw(self, context):
        scene = context.scene
        tk = scene.toonkit
        layout = self.layout
        layout.prop(tk, "use_freestyle")
        if tk.use_freestyle and scene.render.use_freestyle:
            layout.label(text="Drawing the view layer's Freestyle line sets", icon="INFO")
        row = layout.row()
        row.template_list("TOONKIT_UL_edges", "", tk, "edges", tk, "edge_index", rows=3)
        col = row.column(align=True)
        col.operator("toonkit.edge_add", text="", icon="ADD")
        col.operator("toonkit.edge_remove", text="", icon="REMOVE")
        if 0 <= tk.edge_index < len(tk.edges):
            item = tk.edges[tk.edge_index]
            col = layout.column()
            col.use_property_split = True
            col.prop(item, "plugin")
            if item.plugin in ("sobel", "contour"):
                col.prop(item, "source")
            if item.plugin == "sobel":
                col.prop(item, "size")
                col.prop(item, "auto_threshold")
                if not item.auto_threshold:
                    col.prop(item, "threshold")
                col.prop(item, "luma")
            if item.plugin == "contour":
                col.prop(item, "auto_kp")
                if not item.auto_kp:
                    col.prop(item, "kp")
            if item.plugin in ("sobel", "contour", "id_boundary"):
                col.prop(item, "thin")
            if item.plugin == "crease":
                col.prop(item, "crease_angle")


class RENDER_PT_toonkit_lines(PanelStyle, bpy.types.Panel):
    bl_label = "Lines"

    def draw(self, context):
        tk, layout = self.settings_layout(context)
        for name in ("line_color", "line_width", "width_unit", "antialias"):
            layout.prop(tk, name)


CLASSES = (TOONKIT_OT_ramp_new, TOONKIT_OT_edge_add, TOONKIT_OT_edge_remove, TOONKIT_UL_edges,
           RENDER_PT_toonkit, RENDER_PT_toonkit_shader, RENDER_PT_toonkit_edges, RENDER_PT_toonkit_lines)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)

"""The toonkit style of a Blender scene: from the add-on's render panel, from a style JSON
file, and (optionally) the view layer's Freestyle line sets as toonkit's object-space lines.

Returns plain dicts, which toonkit.Style validates: a bad value is reported with toonkit's own
message naming the JSON path ("<toonkit panel>: edges[1].kp: ...").
"""
import math

import numpy as np

import bpy

DEFAULT_RAMP = [[0.0, 0.3], [0.35, 0.6], [0.75, 1.0]]
# Freestyle edge types toonkit draws, by the line set flag that selects them
FREESTYLE_TYPES = {"silhouette": "silhouette", "border": "border", "crease": "crease"}
FREESTYLE_OTHERS = ("ridge_valley", "suggestive_contour", "material_boundary", "contour",
                    "external_contour", "edge_mark")


def typed(value):
    """A float property's value as the number typed: Blender keeps float32 (0.35 is
    0.3499999940), and the shortest decimal that gives back that float32 is what was typed."""
    return float(str(np.float32(value)))


def typed_list(values):
    return [typed(v) for v in values]


def ramp_steps(ramp, warnings, where="ramp"):
    """A ColorRamp read as toonkit's [index, shade] steps: each element's position and the mean
    of its RGB (toonkit's ramp is a shade that multiplies the surface colour), plus the
    interpolation toonkit has for it."""
    steps = [[typed(e.position), typed(sum(e.color[:3]) / 3.0)] for e in ramp.elements]
    if any(abs(e.color[0] - e.color[1]) > 1e-4 or abs(e.color[1] - e.color[2]) > 1e-4 for e in ramp.elements):
        warnings.append(f"{where}: coloured ramp elements are read as grey (the mean of R, G, B)")
    interp = {"CONSTANT": "constant", "LINEAR": "linear"}.get(ramp.interpolation)
    if interp is None:
        warnings.append(f"{where}: interpolation {ramp.interpolation} is drawn as LINEAR")
        interp = "linear"
    return steps, interp


def _edge(item):
    e = {"plugin": item.plugin}
    if item.plugin in ("sobel", "contour"):
        e["source"] = item.source
    if item.plugin == "sobel":
        e["size"] = int(item.size)
        e["threshold"] = "auto" if item.auto_threshold else typed(item.threshold)
        e["luma"] = item.luma
    if item.plugin == "contour":
        e["kp"] = "auto" if item.auto_kp else typed(item.kp)
    if item.plugin in ("sobel", "contour", "id_boundary"):
        e["thin"] = item.thin
    if item.plugin == "crease":
        e["angle"] = typed(item.crease_angle)
    return e


def panel_style(scene, warnings):
    """The style the render panel describes."""
    tk = scene.toonkit
    shader = {"plugin": tk.shader}
    if tk.shader == "toon":
        if tk.ramp is not None and tk.ramp.color_ramp is not None:
            shader["ramp"], shader["interpolation"] = ramp_steps(tk.ramp.color_ramp, warnings,
                                                                 f"ramp '{tk.ramp.name}'")
        else:
            shader["ramp"] = DEFAULT_RAMP
        shader["specular"] = ({"power": typed(tk.specular_power), "threshold": typed(tk.specular_threshold)}
                              if tk.specular else False)
        shader["shadows"] = tk.shadows
    return {
        "shader": shader,
        "edges": [_edge(item) for item in tk.edges],
        "lines": {"color": typed_list(tk.line_color), "width": typed(tk.line_width), "width_unit": tk.width_unit,
                  "antialias": tk.antialias},
        "background": typed_list(tk.background),
    }


def freestyle_lines(scene, view_layer, warnings):
    """(edges, lines) from the view layer's Freestyle line sets, or None when Freestyle is off.

    toonkit draws silhouettes, borders and creases, visible ones, in one colour and width;
    whatever else a line set asks for is named in a warning and left out.
    """
    if not (scene.render.use_freestyle and view_layer.use_freestyle):
        return None
    fs = view_layer.freestyle_settings
    where = f"view layer '{view_layer.name}': Freestyle"
    if fs.mode != "EDITOR":
        warnings.append(f"{where}: control mode {fs.mode} (style modules) is not read; "
                        "the render panel's edges are drawn")
        return None
    sets = [ls for ls in fs.linesets if ls.show_render]
    kinds = []
    for ls in sets:
        at = f"{where}: line set '{ls.name}'"
        if ls.select_by_visibility and ls.visibility != "VISIBLE":
            warnings.append(f"{at}: visibility {ls.visibility} is drawn as VISIBLE")
        for flag in ("face_marks", "collection", "image_border"):
            if getattr(ls, "select_by_" + flag):
                warnings.append(f"{at}: selection by {flag.replace('_', ' ')} is not applied")
        if not ls.select_by_edge_types:
            chosen = list(FREESTYLE_TYPES)  # every edge type: toonkit draws the three it has
        else:
            chosen = [k for k in FREESTYLE_TYPES if getattr(ls, "select_" + k)]
            for k in chosen:
                if getattr(ls, "exclude_" + k):
                    warnings.append(f"{at}: 'exclude {k}' is not applied")
            others = [k for k in FREESTYLE_OTHERS if getattr(ls, "select_" + k)]
            if others:
                warnings.append(f"{at}: edge types {', '.join(others)} are not drawn (toonkit has "
                                "silhouette, border and crease)")
        kinds += [k for k in chosen if k not in kinds]
    if not sets:
        warnings.append(f"{where}: no line set is rendered")
    angle = math.degrees(fs.crease_angle)
    edges = []
    for k in kinds:
        e = {"plugin": FREESTYLE_TYPES[k]}
        if k == "crease":
            e["angle"] = typed(angle)
        edges.append(e)
    lines = None
    styles = [ls.linestyle for ls in sets if ls.linestyle is not None]
    if styles:
        st = styles[0]
        if any(tuple(s.color) != tuple(st.color) or s.thickness != st.thickness for s in styles[1:]):
            warnings.append(f"{where}: line sets with different colours or thicknesses are drawn with "
                            f"line style '{st.name}''s")
        for s in styles:
            # Sampling (every line style has it) only spaces a stroke's vertices
            mods = len(s.color_modifiers) + len(s.alpha_modifiers) + len(s.thickness_modifiers) + \
                sum(m.type != "SAMPLING" for m in s.geometry_modifiers)
            if mods:
                warnings.append(f"line style '{s.name}': its {mods} modifiers are not applied")
            if s.thickness_position != "CENTER":
                warnings.append(f"line style '{s.name}': thickness position {s.thickness_position} is drawn as CENTER")
        # Freestyle's unit thickness: render.line_thickness px (ABSOLUTE), or the image height / 480
        r = scene.render
        if r.line_thickness_mode == "ABSOLUTE":
            lines = {"width": typed(st.thickness) * typed(r.line_thickness), "width_unit": "px"}
        else:
            lines = {"width": typed(st.thickness) / 480.0, "width_unit": "height"}
        lines["color"] = typed_list(st.color)
    return edges, lines


def scene_style(scene, view_layer, warnings):
    """(style dict or path, source name): what the engine renders with."""
    tk = scene.toonkit
    if tk.style_source == "FILE":
        path = bpy.path.abspath(tk.style_file)
        if not tk.style_file:
            raise ValueError("toonkit: the style file is not set (Render Properties > toonkit > Style)")
        return path, path
    spec = panel_style(scene, warnings)
    if tk.use_freestyle:
        mapped = freestyle_lines(scene, view_layer, warnings)
        if mapped is not None:
            edges, lines = mapped
            spec["edges"] = edges
            if lines:
                spec["lines"].update(lines)
    if scene.render.film_transparent:
        spec["background"] = [0.0, 0.0, 0.0, 0.0]
    return spec, "<toonkit panel>"

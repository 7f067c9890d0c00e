"""The toonkit style of a Blender scene: from the add-on's render panel, from a style JSON
file, and (optionally) the view layer's Freestyle line sets as toonkit's object-space lines.

Returns plain dicts, which toonkit.Style validates: a bad value is reported with toonkit's own
message naming the JSON path ("<toonkit panel>: edges[1].kp: ...").
"""
import math

import numpy as np

import bpy

DEFAULT_RAMP = [[0.0, 0.3], [0.35, 0.6], [0.75, 1.0]]
# Freestyle's edge types toonkit draws, each with the line kind toonkit gives it
FREESTYLE_TYPES = ("silhouette", "border", "crease", "material_boundary")
FREESTYLE_OTHERS = ("ridge_valley", "suggestive_contour", "contour", "external_contour", "edge_mark")
CAPS = {"BUTT": "butt", "ROUND": "round", "SQUARE": "square"}
BLENDS = {"MIX": "replace", "MULTIPLY": "multiply"}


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
    """(edges, line sets) from the view layer's Freestyle line sets, or None when Freestyle is
    off: the object-space detectors the sets need, and one toonkit line set per rendered
    Freestyle line set (docs/design.md, "Line sets"), in order, each with its selection (edge
    types, visibility or a quantitative invisibility range, a collection's objects) and its
    line style (colour, alpha, thickness, caps, chaining, splitting, minimum length, dashes, and
    the thickness, alpha and colour modifiers toonkit has). Whatever else a set asks for is
    named in a warning and left out."""
    if not (scene.render.use_freestyle and view_layer.use_freestyle):
        return None
    fs = view_layer.freestyle_settings
    where = f"view layer '{view_layer.name}': Freestyle"
    if fs.mode != "EDITOR":
        warnings.append(f"{where}: control mode {fs.mode} (style modules) is not read; "
                        "the render panel's edges are drawn")
        return None
    sets, kinds = [], set()
    for ls in fs.linesets:
        if not ls.show_render:
            continue
        line_set, chosen = _line_set(scene, ls, f"{where}: line set '{ls.name}'", warnings)
        if line_set is not None:
            sets.append(line_set)
            kinds |= chosen
    if not sets:
        warnings.append(f"{where}: no line set is rendered")
    edges = []
    if "silhouette" in kinds:
        edges.append({"plugin": "silhouette"})
    if kinds & {"border", "material_boundary"}:
        # the border plugin makes both kinds; each set selects the ones it draws
        edges.append({"plugin": "border", "materials": "material_boundary" in kinds})
    if "crease" in kinds:
        edges.append({"plugin": "crease", "angle": typed(math.degrees(fs.crease_angle))})
    return edges, sets


def _line_set(scene, ls, at, warnings):
    """One Freestyle line set as a toonkit line set, and the edge types it draws."""
    select = {}
    if ls.select_by_edge_types:
        chosen = {k for k in FREESTYLE_TYPES if getattr(ls, "select_" + k)}
        for k in sorted(chosen):
            if getattr(ls, "exclude_" + k):
                warnings.append(f"{at}: 'exclude {k}' is not applied")
        others = [k for k in FREESTYLE_OTHERS if getattr(ls, "select_" + k)]
        if others:
            warnings.append(f"{at}: edge types {', '.join(others)} are not drawn (toonkit has "
                            "silhouette, border, crease and material boundary)")
        if not chosen:
            return None, set()
        select["edge_types"] = [k for k in FREESTYLE_TYPES if k in chosen]
    else:
        chosen = set(FREESTYLE_TYPES)  # every edge type: toonkit draws the ones it has
    if not ls.select_by_visibility:
        select["visibility"] = "all"
    elif ls.visibility == "RANGE":
        select["visibility"] = [ls.qi_start, ls.qi_end]
    else:
        select["visibility"] = ls.visibility.lower()
    if ls.select_by_collection and ls.collection is not None:
        if ls.collection_negation == "EXCLUSIVE":
            warnings.append(f"{at}: 'exclusive' collection selection is not applied")
        else:
            select["objects"] = sorted(o.name for o in ls.collection.all_objects)
    # selection by image border (Freestyle's default) is what toonkit does anyway: its lines are
    # the image's
    if ls.select_by_face_marks:
        warnings.append(f"{at}: selection by face marks is not applied")
    out = {"name": ls.name, "select": select}
    st = ls.linestyle
    if st is not None:
        out.update(_line_style(scene, st, warnings))
    return out, chosen


def _line_style(scene, st, warnings):
    at = f"line style '{st.name}'"
    r = scene.render
    # Freestyle's unit thickness: render.line_thickness px (ABSOLUTE), or the image height / 480
    if r.line_thickness_mode == "ABSOLUTE":
        width, unit = typed(st.thickness) * typed(r.line_thickness), "px"
    else:
        width, unit = typed(st.thickness) / 480.0, "height"
    out = {"color": typed_list(st.color), "alpha": typed(st.alpha), "width": width, "width_unit": unit,
           "caps": CAPS.get(st.caps, "butt"), "chain": bool(st.use_chaining)}
    if st.thickness_position != "CENTER":
        warnings.append(f"{at}: thickness position {st.thickness_position} is drawn as CENTER")
    if st.use_split_length:
        out["split_length"] = typed(st.split_length)
    if st.use_length_min:
        out["min_length"] = typed(st.length_min)
    for flag in ("use_angle_min", "use_angle_max", "use_split_pattern", "use_length_max", "use_chain_count",
                 "use_sorting"):
        if getattr(st, flag, False):
            warnings.append(f"{at}: '{flag[4:].replace('_', ' ')}' is not applied")
    if st.use_dashed_line:
        dashes = []
        for k in (1, 2, 3):
            dash, gap = getattr(st, f"dash{k}"), getattr(st, f"gap{k}")
            if dash > 0 or gap > 0:
                dashes += [float(dash), float(gap)]
        if dashes:
            out["dashes"] = dashes
    modifiers = []
    for m in st.thickness_modifiers:
        modifiers.append(_modifier(m, "thickness", width, at, warnings))
    for m in st.alpha_modifiers:
        modifiers.append(_modifier(m, "alpha", 1.0, at, warnings))
    for m in st.color_modifiers:
        modifiers.append(_modifier(m, "color", 1.0, at, warnings))
    for m in st.geometry_modifiers:
        if m.type == "SAMPLING":
            # every line style has one: the longest segment of a resampled stroke, as toonkit's
            # sampling (which resamples only strokes with modifiers or dashes)
            out["sampling"] = typed(m.sampling)
        else:
            warnings.append(f"{at}: geometry modifier '{m.name}' ({m.type}) is not applied")
    modifiers = [m for m in modifiers if m is not None]
    if modifiers:
        out["modifiers"] = modifiers
    return out


# Freestyle modifier type -> toonkit's `by`, and the Freestyle properties holding its range
MODIFIER_INPUTS = {"ALONG_STROKE": ("along", None), "DISTANCE_FROM_CAMERA": ("distance", ("range_min", "range_max")),
                   "CREASE_ANGLE": ("crease_angle", ("angle_min", "angle_max")),
                   "CURVATURE_3D": ("curvature", ("curvature_min", "curvature_max"))}


def _modifier(m, kind, width, at, warnings):
    """A Freestyle thickness, alpha or colour modifier as toonkit's, or None (with a warning)."""
    name = f"{at}: {kind} modifier '{m.name}' ({m.type})"
    if not m.use or m.type not in MODIFIER_INPUTS or m.blend not in BLENDS:
        if m.use:
            warnings.append(f"{name}{' with blend ' + m.blend if m.type in MODIFIER_INPUTS else ''} is not applied")
        return None
    by, range_props = MODIFIER_INPUTS[m.type]
    out = {"type": kind, "by": by, "blend": BLENDS[m.blend], "influence": typed(m.influence)}
    if range_props:
        lo, hi = (getattr(m, p) for p in range_props)
        if by == "crease_angle":
            lo, hi = math.degrees(lo), math.degrees(hi)
        out["range"] = [typed(lo), typed(hi)]
    if kind == "color":
        out["colors"] = [[typed(e.position), typed_list(e.color[:3])] for e in m.color_ramp.elements]
        return out
    # a curve from 0..1 to 0..1: the mapping, straight or its curve's points, inverted if asked
    if m.mapping == "CURVE":
        curve = m.curve.curves[0].points
        points = [(p.location[0], p.location[1]) for p in curve]
        if any(p.handle_type != "VECTOR" for p in curve):  # vector handles are straight already
            warnings.append(f"{name}: its curve is read as straight segments between its points")
    else:
        points = [(0.0, 0.0), (1.0, 1.0)]
    if m.invert:
        points = [(x, 1.0 - y) for x, y in points]
    if kind == "thickness":
        # Freestyle's value runs from value_min to value_max; toonkit's thickness curve is a factor
        # of the set's width (replace) or of the thickness so far (multiply)
        # (value_min + f |value_max - value_min|: Freestyle's BoundedProperty)
        lo, span = m.value_min, abs(m.value_max - m.value_min)
        scale = width if out["blend"] == "replace" else 1.0
        points = [(x, (lo + y * span) / scale) for x, y in points]
    out["curve"] = [[typed(x), typed(y)] for x, y in points]
    return out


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
            spec["edges"], spec["lines"] = mapped
    if scene.render.film_transparent:
        spec["background"] = [0.0, 0.0, 0.0, 0.0]
    return spec, "<toonkit panel>"

"""Renders one reference scene with Blender 3.4: one pass per run.

  blender -b --factory-startup -noaudio --python reference/blender/render_references.py -- \
          SCENE_DIR OUT_DIR PASS
  (the `toon` pass uses Eevee, which needs a display: run it under `xvfb-run -a`)

SCENE_DIR holds scene.gltf, style.json and settings.json (reference/scenes/<name>/); the
camera and the sun come from the glTF, the ramp, the specular and the lines from style.json,
the image size, the crease angle and the sampling from settings.json: the numbers toonkit
and POV-Ray use too. PASS is one of
  fill      Cycles, 1 sample, box filter 0.01 px (no anti-aliasing), Standard view transform,
            transparent film; every material becomes an emission of
            ramp(max(dot(Geometry.Normal, L), 0)) * base colour (or texture), the constant
            ramp built exactly from Math LESS_THAN and Mix nodes (not a ColorRamp, whose
            256-entry table shifts the band edges by up to 1/255),
            white where max(dot(N, E), 0)^power > threshold if the style has a specular
            (E = Geometry.Incoming, toward the camera; L toward the sun)         -> fill.png
  fill_ssaaN  (N = 2..8) the same fill with toonkit's --ssaa N pixel filter: each pixel the mean
            of N x N samples on the regular grid of its sub-pixel centres (a one-pixel box).
            Cycles renders the image at N times the size with its one sample a pixel (Cycles
            3.4 puts a pixel's first sample at its centre whatever the filter), and the script
            averages each N x N block of premultiplied linear RGBA, alpha the mean, before the
            Standard view transform writes the 8-bit PNG as for fill.png         -> fill_ssaaN.png
  fill_cyclesN  (N = 1..8) the same fill as Cycles anti-aliases it: N*N samples a pixel over
            a one-pixel box filter (filter_width 1.0), Progressive Multi-Jitter, seed 0, no
            adaptive sampling, no denoising. Not a grid: sample 0 is the pixel centre and the
            rest are scrambled per pixel, so it is not stratified into N x N cells
            (sample_positions.py); kept to measure that (bench/figures/issue23/fill_ssaa.md),
            not committed; fill_cycles1 is fill.png with a 1 px box       -> fill_cyclesN.png
  toon      Eevee: Diffuse BSDF (white) -> Shader to RGB -> ColorRamp (CONSTANT, style ramp)
            * base colour, as users build a toon look; sun shadows as settings.json says
                                                                                 -> toon_eevee.png
  lines     Freestyle alone (silhouette, border, crease; style line width and colour) as a
            separate render pass over a transparent film, RGBA                   -> lines.png
  line_styles  Freestyle with the line styles of SCENE_DIR/line_styles.json, toonkit line sets
            (docs/design.md, "Line sets") translated into Freestyle's (freestyle_line_set says
            what is translated and refuses the rest), one render per style in this one run,
            each as the lines pass (a render pass over a transparent film, RGBA)
                                                              -> lines_<style>.png for each style
  channels  Cycles Depth and Normal passes and the coverage alpha, through a compositor File
            Output node into a 32-bit float multilayer EXR: Depth.V (planar depth, the distance
            from the camera plane; 1e10 on background), Normal.X/Y/Z (world space, Blender's
            Z-up axes: Blender (x, y, z) = glTF (x, -z, y)), Alpha.V              -> channels.exr
"""
import json
import math
import os
import shutil
import sys
import tempfile

# Blender 3.4's glTF importer uses np.bool, which numpy 1.24 (Debian 12) removed
import numpy
numpy.bool = bool

import bpy
import mathutils

PASSES = ("fill", "toon", "lines", "line_styles", "channels")
# the supersampled fills: PREFIX + N, N x N samples a pixel (toonkit's --ssaa takes 1..8)
SUPERSAMPLED = ("fill_ssaa", "fill_cycles")
MAX_SSAA = 8


def parse_pass(name):
    """(pass, N): ("fill", 1) for fill; ("fill_ssaa", N) for fill_ssaaN and so on."""
    if name in PASSES:
        return name, 1
    for prefix in SUPERSAMPLED:
        digits = name[len(prefix):]
        # fill_cycles1 (one sample, a one-pixel box) is allowed: it checks that it is fill.png
        lowest = 1 if prefix == "fill_cycles" else 2
        if name.startswith(prefix) and digits.isdigit() and lowest <= int(digits) <= MAX_SSAA:
            return prefix, int(digits)
    raise RenderError(f"unknown pass '{name}': one of {'|'.join(PASSES)}, or "
                      f"{'|'.join(p + 'N' for p in SUPERSAMPLED)} with N in 2..{MAX_SSAA} (fill_cycles from 1)")


class RenderError(Exception):
    pass


def load_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as e:
        raise RenderError(f"{path}: {e.strerror}")
    except json.JSONDecodeError as e:
        raise RenderError(f"{path}: line {e.lineno}: {e.msg}")


def ramp_steps(style, path):
    try:
        steps = style["shader"]["ramp"]
    except KeyError:
        raise RenderError(f"{path}: shader.ramp: missing (the reference needs a toon ramp)")
    for k, step in enumerate(steps):
        if len(step) != 2 or not 0 <= step[0] <= 1 or not 0 <= step[1] <= 1:
            raise RenderError(f"{path}: shader.ramp[{k}]: expected [index, shade] in 0..1")
    if [s[0] for s in steps] != sorted(s[0] for s in steps):
        raise RenderError(f"{path}: shader.ramp: indices must increase")
    return steps


def specular_settings(style, path):
    """The style's highlight as {"power", "threshold"}, or None when it has none.

    toon takes `"specular": false`, or the object form with both numbers; the reference
    needs the numbers written, so `true` (toon's defaults) is refused rather than copied here.
    """
    spec = style["shader"].get("specular", False)
    if spec is False:
        return None
    if not isinstance(spec, dict) or set(spec) != {"power", "threshold"}:
        raise RenderError(f"{path}: shader.specular: the reference needs {{\"power\": P, \"threshold\": T}} or false")
    return spec


def setup_film(scene):
    """Transparent film, no dither (no noise added to 8-bit outputs), the Standard view
    transform, a black world: what every reference pass renders with."""
    scene.render.film_transparent = True
    scene.render.dither_intensity = 0.0
    vs = scene.view_settings
    vs.view_transform, vs.look, vs.exposure, vs.gamma = "Standard", "None", 0.0, 1.0
    scene.display_settings.display_device = "sRGB"
    world = bpy.data.worlds.new("black")
    world.use_nodes = False
    world.color = (0, 0, 0)
    scene.world = world


def import_scene(scene_dir, settings):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    path = os.path.join(scene_dir, "scene.gltf")
    if not os.path.isfile(path):
        raise RenderError(f"{path}: not found (run reference/scenes/make_scenes.py)")
    # import_shading NORMALS keeps the file's normals as custom split normals, which Cycles and
    # Eevee interpolate as the shading normal (Geometry.Normal)
    # settings "import": {"merge_vertices": true} welds the vertices the exporter split (at
    # material boundaries, seams, flat edges): two_materials, whose boundary Freestyle must see
    # between faces of one mesh
    merge = bool(settings.get("import", {}).get("merge_vertices", False))
    bpy.ops.import_scene.gltf(filepath=path, import_shading="NORMALS", merge_vertices=merge)
    scene = bpy.context.scene
    cams = [o for o in scene.objects if o.type == "CAMERA"]
    suns = [o for o in scene.objects if o.type == "LIGHT" and o.data.type == "SUN"]
    if len(cams) != 1 or len(suns) != 1:
        raise RenderError(f"{path}: expected one camera and one directional light, found {len(cams)} and {len(suns)}")
    scene.camera = cams[0]
    scene.render.resolution_x = settings["image"]["width"]
    scene.render.resolution_y = settings["image"]["height"]
    scene.render.resolution_percentage = 100
    setup_film(scene)
    # a sun shines along its local -Z; L points toward it
    toward_light = (suns[0].matrix_world.to_3x3() @ mathutils.Vector((0, 0, 1))).normalized()
    return scene, suns[0], toward_light


def base_colour_socket(tree, mat):
    """The socket or value feeding the Principled BSDF's Base Color (the glTF importer's layout)."""
    bsdf = next((n for n in tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    if bsdf is None:
        raise RenderError(f"material '{mat.name}': no Principled BSDF (not a glTF material)")
    sock = bsdf.inputs["Base Color"]
    if sock.is_linked:
        return sock.links[0].from_socket, None
    return None, tuple(sock.default_value)


def add_ramp(tree, steps, fac_socket):
    ramp = tree.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.interpolation = "CONSTANT"
    els = ramp.color_ramp.elements
    while len(els) > 1:
        els.remove(els[-1])
    els[0].position = steps[0][0]
    els[0].color = (steps[0][1],) * 3 + (1,)
    for index, shade in steps[1:]:
        e = els.new(index)
        e.color = (shade, shade, shade, 1)
    tree.links.new(fac_socket, ramp.inputs["Fac"])
    return ramp


def add_exact_ramp(tree, steps, fac_socket):
    """The constant ramp of max(fac, 0) built from comparisons, exact at every step.

    Cycles evaluates a ColorRamp node through a 256-entry table (a CONSTANT ramp reads entry
    floor(255 f)), which puts a factor up to 1/255 above a step into the band below it. Here
    each step k > 0 is a Mix between the shade so far and s_k, its factor [f >= i_k] =
    1 - [f < i_k] (Math LESS_THAN, exact in float): the shade of the last step whose index is
    at most f, the first shade below the first step, as the style (and toonkit's Ramp) define
    it. A factor of exactly 0 or 1 makes each Mix return one of its colours unchanged.
    """
    clamp = tree.nodes.new("ShaderNodeMath")
    clamp.operation = "MAXIMUM"
    tree.links.new(fac_socket, clamp.inputs[0])
    clamp.inputs[1].default_value = 0.0
    colour = None
    first = steps[0][1]
    for index, shade in steps[1:]:
        below = tree.nodes.new("ShaderNodeMath")
        below.operation = "LESS_THAN"
        tree.links.new(clamp.outputs["Value"], below.inputs[0])
        below.inputs[1].default_value = index
        at_or_above = tree.nodes.new("ShaderNodeMath")
        at_or_above.operation = "SUBTRACT"
        at_or_above.inputs[0].default_value = 1.0
        tree.links.new(below.outputs["Value"], at_or_above.inputs[1])
        mix = tree.nodes.new("ShaderNodeMixRGB")
        mix.blend_type = "MIX"
        mix.use_clamp = False
        tree.links.new(at_or_above.outputs["Value"], mix.inputs["Fac"])
        if colour is None:
            mix.inputs[1].default_value = (first, first, first, 1)
        else:
            tree.links.new(colour, mix.inputs[1])
        mix.inputs[2].default_value = (shade, shade, shade, 1)
        colour = mix.outputs["Color"]
    if colour is None:  # a single step: one shade everywhere
        rgb = tree.nodes.new("ShaderNodeRGB")
        rgb.outputs["Color"].default_value = (first, first, first, 1)
        colour = rgb.outputs["Color"]
    return colour


def multiply_by_base(tree, colour_socket, base_link, base_value):
    mul = tree.nodes.new("ShaderNodeMixRGB")
    mul.blend_type = "MULTIPLY"
    mul.inputs["Fac"].default_value = 1.0
    tree.links.new(colour_socket, mul.inputs[1])
    if base_link is not None:
        tree.links.new(base_link, mul.inputs[2])
    else:
        mul.inputs[2].default_value = base_value
    return mul


def emit(tree, colour_socket):
    em = tree.nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = 1.0
    tree.links.new(colour_socket, em.inputs["Color"])
    out = next(n for n in tree.nodes if n.type == "OUTPUT_MATERIAL" and n.is_active_output)
    tree.links.new(em.outputs["Emission"], out.inputs["Surface"])


def add_highlight(tree, geo, colour, specular):
    """White where max(N.E, 0)^power > threshold (E = Geometry.Incoming, toward the camera),
    `colour` elsewhere: the seed's all-or-nothing highlight as nodes."""
    ndote = tree.nodes.new("ShaderNodeVectorMath")
    ndote.operation = "DOT_PRODUCT"
    tree.links.new(geo.outputs["Normal"], ndote.inputs[0])
    tree.links.new(geo.outputs["Incoming"], ndote.inputs[1])
    clamp = tree.nodes.new("ShaderNodeMath")
    clamp.operation = "MAXIMUM"
    tree.links.new(ndote.outputs["Value"], clamp.inputs[0])
    clamp.inputs[1].default_value = 0.0
    power = tree.nodes.new("ShaderNodeMath")
    power.operation = "POWER"
    tree.links.new(clamp.outputs["Value"], power.inputs[0])
    power.inputs[1].default_value = specular["power"]
    above = tree.nodes.new("ShaderNodeMath")
    above.operation = "GREATER_THAN"
    tree.links.new(power.outputs["Value"], above.inputs[0])
    above.inputs[1].default_value = specular["threshold"]
    mix = tree.nodes.new("ShaderNodeMixRGB")
    mix.blend_type = "MIX"
    tree.links.new(above.outputs["Value"], mix.inputs["Fac"])
    tree.links.new(colour, mix.inputs[1])
    mix.inputs[2].default_value = (1, 1, 1, 1)
    return mix.outputs["Color"]


def fill_materials(steps, specular, toward_light):
    for mat in bpy.data.materials:
        if not mat.use_nodes:
            continue
        tree = mat.node_tree
        base_link, base_value = base_colour_socket(tree, mat)
        geo = tree.nodes.new("ShaderNodeNewGeometry")
        ndotl = tree.nodes.new("ShaderNodeVectorMath")
        ndotl.operation = "DOT_PRODUCT"
        tree.links.new(geo.outputs["Normal"], ndotl.inputs[0])
        ndotl.inputs[1].default_value = toward_light
        # not a ColorRamp: its 256-entry table moves the band edges by up to 1/255 in N.L
        shade = add_exact_ramp(tree, steps, ndotl.outputs["Value"])
        colour = multiply_by_base(tree, shade, base_link, base_value).outputs["Color"]
        if specular is not None:
            colour = add_highlight(tree, geo, colour, specular)
        emit(tree, colour)


def toon_materials(steps):
    for mat in bpy.data.materials:
        if not mat.use_nodes:
            continue
        tree = mat.node_tree
        base_link, base_value = base_colour_socket(tree, mat)
        diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
        diffuse.inputs["Color"].default_value = (1, 1, 1, 1)
        diffuse.inputs["Roughness"].default_value = 0.0
        to_rgb = tree.nodes.new("ShaderNodeShaderToRGB")
        tree.links.new(diffuse.outputs["BSDF"], to_rgb.inputs["Shader"])
        ramp = add_ramp(tree, steps, to_rgb.outputs["Color"])
        emit(tree, multiply_by_base(tree, ramp.outputs["Color"], base_link, base_value).outputs["Color"])


def setup_cycles(scene, settings, samples=None, filter_width_px=None):
    """settings.json's Cycles sampling; samples and filter_width_px, when given, in its place."""
    c = settings["cycles"]
    scene.render.engine = "CYCLES"
    scene.cycles.device = c["device"]
    scene.cycles.samples = c["samples"] if samples is None else samples
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.seed = c["seed"]
    scene.cycles.use_animated_seed = False
    scene.cycles.pixel_filter_type = "BOX"
    scene.cycles.filter_width = c["filter_width_px"] if filter_width_px is None else filter_width_px
    scene.render.threads_mode = "FIXED"
    scene.render.threads = c["threads"]


def freestyle_without_line_sets(scene, settings):
    """Freestyle as every reference draws it, with no line set yet: absolute thickness, the
    settings' crease angle, no culling, no face smoothness, a render pass."""
    scene.render.use_freestyle = True
    scene.render.line_thickness_mode = "ABSOLUTE"
    scene.render.line_thickness = 1.0
    vl = scene.view_layers[0]
    vl.use_freestyle = True
    fs = vl.freestyle_settings
    fs.mode = "EDITOR"
    fs.as_render_pass = True
    fs.crease_angle = math.radians(settings["freestyle"]["crease_angle_degrees"])
    fs.use_culling = False
    fs.use_smoothness = False
    for ls in list(fs.linesets):
        fs.linesets.remove(ls)
    return fs


def select_edge_types(ls, wanted):
    """A Freestyle line set selecting exactly these edge types (by Freestyle's names)."""
    ls.select_by_edge_types = True
    ls.select_by_face_marks = ls.select_by_collection = ls.select_by_image_border = False
    for kind in ("silhouette", "border", "crease", "ridge_valley", "suggestive_contour",
                 "material_boundary", "contour", "external_contour", "edge_mark"):
        setattr(ls, "select_" + kind, kind in wanted)


def setup_freestyle(scene, style, settings):
    fs_s = settings["freestyle"]
    lines = style.get("lines", {})
    fs = freestyle_without_line_sets(scene, settings)
    ls = fs.linesets.new("reference")
    ls.select_by_visibility = True
    ls.visibility = fs_s["visibility"].upper()
    select_edge_types(ls, set(fs_s["edge_types"]))
    style_ = ls.linestyle
    style_.color = tuple(lines.get("color", (0, 0, 0)))
    style_.thickness = lines.get("width", 1.0)
    style_.thickness_position = fs_s["thickness_position"].upper()
    style_.chaining = "PLAIN"
    style_.caps = "BUTT"


# ---- line styles (issue 26): toonkit line sets as Freestyle line sets -------------------------

# toonkit's edge types that Freestyle has, by the same names (its select_<type>)
FREESTYLE_EDGE_TYPES = ("silhouette", "crease", "border", "material_boundary")
# the keys of a toonkit line set the translation knows (what line_styles.json may use)
LINE_SET_KEYS = {"name", "select", "color", "alpha", "width", "width_unit", "caps", "join", "chain", "min_length",
                 "dashes", "sampling", "modifiers"}


def line_style_sets(path):
    """{style name: [line set, ...]} of a scene's line_styles.json (toonkit's "lines" of each style)."""
    doc = load_json(path)
    styles = doc.get("styles")
    if not isinstance(styles, dict) or not styles:
        raise RenderError(f"{path}: styles: expected an object of named styles, each with \"lines\"")
    out = {}
    for name, style in styles.items():
        if not name.replace("_", "").isalnum():
            raise RenderError(f"{path}: styles.{name}: a style's name is a file name: letters, digits and _")
        sets = style.get("lines")
        if not isinstance(sets, list) or not sets:
            raise RenderError(f"{path}: styles.{name}.lines: expected an array of line sets")
        out[name] = sets
    return out


def freestyle_curve(curve_map, points, where):
    """A CurveMapping through (t, v) points, piecewise linear (vector handles)."""
    curve = curve_map.curves[0]
    while len(curve.points) > 2:
        curve.points.remove(curve.points[-1])
    for k, (t, v) in enumerate(points):
        if k < 2:
            curve.points[k].location = (t, v)
        else:
            curve.points.new(t, v)
    for p in curve.points:
        p.handle_type = "VECTOR"
    curve_map.update()
    got = [(round(p.location[0], 6), round(p.location[1], 6)) for p in curve.points]
    if got != [(round(t, 6), round(v, 6)) for t, v in points]:
        raise RenderError(f"{where}: the curve mapping holds {got}, not {points}")


def freestyle_thickness(linestyle, mod, where):
    """A toonkit thickness modifier (by along or distance, blend multiply) as Freestyle's.

    Freestyle's thickness is blend(base, value_min + f(t) |value_max - value_min|), f the
    identity (LINEAR; 1 - t inverted) or a curve over [0, 1]; MULTIPLY at influence 1 is base x
    value, toonkit's multiply of the width by curve(t). t is Freestyle's along-stroke t2d (2D arc length over the
    stroke's) or (distance - range_min) / (range_max - range_min) clamped, the distance from the
    camera in scene units, as toonkit's "along" and "distance"."""
    by = mod.get("by")
    kind = {"along": "ALONG_STROKE", "distance": "DISTANCE_FROM_CAMERA"}.get(by)
    if kind is None or mod.get("blend", "multiply") != "multiply":
        raise RenderError(f"{where}: only thickness by along or distance, blend multiply, has a Freestyle twin here")
    curve = [tuple(map(float, p)) for p in mod["curve"]]
    m = linestyle.thickness_modifiers.new(f"{by}", type=kind)
    m.blend = "MULTIPLY"
    m.influence = float(mod.get("influence", 1.0))
    if kind == "DISTANCE_FROM_CAMERA":
        m.range_min, m.range_max = (float(x) for x in mod["range"])
        if not m.range_min < m.range_max:  # Freestyle's range is |max - min| wide too
            raise RenderError(f"{where}: range: Freestyle needs min < max")
    elif "range" in mod and list(mod["range"]) != [0, 1]:
        raise RenderError(f"{where}: range: along strokes Freestyle maps [0, 1]")
    values = [v for _, v in curve]
    lo, hi = min(values), max(values)
    if len(curve) == 2 and curve[0][0] == 0.0 and curve[1][0] == 1.0:
        # Freestyle's BoundedProperty takes delta = |value_max - value_min|, so a falling
        # line is the rising one inverted (value_min + (1 - t) delta), not value_min > value_max
        m.mapping = "LINEAR"
        m.invert = curve[0][1] > curve[1][1]
        m.value_min, m.value_max = lo, hi
    else:
        if curve[0][0] != 0.0 or curve[-1][0] != 1.0 or hi == lo:
            raise RenderError(f"{where}: curve: a Freestyle curve spans t from 0 to 1 and varies")
        m.mapping = "CURVE"
        m.value_min, m.value_max = lo, hi
        freestyle_curve(m.curve, [(t, (v - lo) / (hi - lo)) for t, v in curve], where)
    if max(abs(m.value_min - lo), abs(m.value_max - hi)) > 1e-6:  # RNA floats are 32-bit
        raise RenderError(f"{where}: Freestyle clamped the values ({lo}, {hi}) to {m.value_min}, {m.value_max}")


def freestyle_line_set(fs, line_set, where, settings):
    """One toonkit line set (docs/design.md, "Line sets") as a Freestyle line set and line style.

    Translated: select.edge_types (silhouette, crease, border, material_boundary),
    select.visibility ("visible", "hidden", [min, max] as Freestyle's QI range), color, alpha,
    width (px), caps, chain (Freestyle's plain chaining, same object), min_length, dashes (up to
    three dash/gap pairs, px), sampling (Freestyle's Sampling geometry modifier) and thickness
    modifiers by along or distance. Anything else is refused: the reference must draw what
    toonkit is asked to."""
    unknown = set(line_set) - LINE_SET_KEYS
    if unknown:
        raise RenderError(f"{where}: no Freestyle translation for {sorted(unknown)}")
    if line_set.get("width_unit", "px") != "px":
        raise RenderError(f"{where}: width_unit: the references give lengths in px")
    select = line_set.get("select", {})
    if set(select) - {"edge_types", "visibility"}:
        raise RenderError(f"{where}: select: only edge_types and visibility have a Freestyle twin here")
    # toonkit's default takes every type it has (intersections too), Freestyle's no such thing:
    # the types are written out
    types = select.get("edge_types")
    if not isinstance(types, list) or not types or not set(types) <= set(FREESTYLE_EDGE_TYPES):
        raise RenderError(f"{where}: select.edge_types: a list of {sorted(FREESTYLE_EDGE_TYPES)} (Freestyle's types)")
    if line_set.get("join", "round") != "round":
        raise RenderError(f"{where}: join: Freestyle has no join style")
    ls = fs.linesets.new(line_set.get("name", "lines"))
    ls.select_by_visibility = True
    visibility = select.get("visibility", "visible")
    if visibility in ("visible", "hidden"):
        ls.visibility = visibility.upper()
    elif isinstance(visibility, list) and len(visibility) == 2:
        ls.visibility = "RANGE"
        ls.qi_start, ls.qi_end = int(visibility[0]), int(visibility[1])
    else:
        raise RenderError(f"{where}: select.visibility: 'visible', 'hidden' or [min, max]")
    select_edge_types(ls, set(types))
    st = ls.linestyle
    st.color = tuple(line_set.get("color", (0, 0, 0)))
    st.alpha = float(line_set.get("alpha", 1.0))
    st.thickness = float(line_set.get("width", 1.0))
    st.thickness_position = settings["freestyle"]["thickness_position"].upper()
    st.use_chaining = bool(line_set.get("chain", True))
    st.chaining = "PLAIN"
    st.use_same_object = True
    st.caps = line_set.get("caps", "round").upper()
    if line_set.get("min_length", 0) > 0:
        st.use_length_min, st.length_min = True, float(line_set["min_length"])
    dashes = [float(x) for x in line_set.get("dashes", [])]
    if dashes:
        if len(dashes) % 2 or len(dashes) > 6:
            raise RenderError(f"{where}: dashes: Freestyle takes one to three dash, gap pairs")
        st.use_dashed_line = True
        if any(d != int(d) or d < 1 for d in dashes):
            raise RenderError(f"{where}: dashes: Freestyle's dash and gap lengths are whole pixels")
        for k in range(0, len(dashes), 2):
            setattr(st, f"dash{k // 2 + 1}", int(dashes[k]))
            setattr(st, f"gap{k // 2 + 1}", int(dashes[k + 1]))
    sampling = [g for g in st.geometry_modifiers if g.type == "SAMPLING"]
    if len(sampling) != 1:
        raise RenderError(f"{where}: expected the line style's one Sampling modifier, found {len(sampling)}")
    sampling[0].sampling = float(line_set.get("sampling", 2.0))
    for k, mod in enumerate(line_set.get("modifiers", [])):
        if mod.get("type") != "thickness":
            raise RenderError(f"{where}.modifiers[{k}]: only thickness modifiers are translated")
        freestyle_thickness(st, mod, f"{where}.modifiers[{k}]")
    return ls


def setup_styled_freestyle(scene, settings, line_sets, where):
    """Freestyle with the given toonkit line sets (and none other), set up as for the plain
    lines."""
    fs = freestyle_without_line_sets(scene, settings)
    for k, line_set in enumerate(line_sets):
        freestyle_line_set(fs, line_set, f"{where}.lines[{k}]", settings)


def compositor_output(scene, slots, fmt, depth, base):
    """A File Output node writing the Render Layers sockets in slots {name: socket name}."""
    scene.use_nodes = True
    tree = scene.node_tree
    tree.nodes.clear()
    rl = tree.nodes.new("CompositorNodeRLayers")
    comp = tree.nodes.new("CompositorNodeComposite")
    tree.links.new(rl.outputs["Image"], comp.inputs["Image"])
    out = tree.nodes.new("CompositorNodeOutputFile")
    out.base_path = base
    out.format.file_format = fmt
    out.format.color_depth = depth
    if fmt == "OPEN_EXR_MULTILAYER":
        out.format.exr_codec = "ZIP"
        out.layer_slots.clear()
        for name, socket in slots.items():
            out.layer_slots.new(name)
            tree.links.new(rl.outputs[socket], out.inputs[name])
    else:
        out.format.color_mode = "RGBA"
        out.file_slots.clear()
        for name, socket in slots.items():
            out.file_slots.new(name)
            tree.links.new(rl.outputs[socket], out.inputs[name])
    return out


def render_still(scene, path):
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.image_settings.color_depth = "8"
    scene.render.image_settings.compression = 90
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def render_supersampled(scene, path, n):
    """toonkit's --ssaa N box filter on Cycles' samples: render at N x the size (one sample a
    pixel, at its centre: Cycles 3.4 puts a pixel's sample 0 there whatever the filter width),
    average each N x N block of premultiplied linear RGBA (alpha the mean, as toonkit's
    resolve), and write the result as render_still writes a render (Standard view, 8-bit RGBA
    PNG, straight alpha).

    The samples go through a 32-bit float EXR (premultiplied, linear: no view transform) that
    Blender writes and reads back; Image.save_render applies the scene's view transform and
    output format to the averaged image as a render's own save does.
    """
    w, h = scene.render.resolution_x, scene.render.resolution_y
    if scene.cycles.samples != 1:
        raise RenderError(f"fill_ssaa{n}: settings.json's cycles.samples is {scene.cycles.samples}, expected 1 "
                          "(one sample a sub-pixel, at its centre)")
    tmp = tempfile.mkdtemp(prefix="toonkit_ref_")
    try:
        scene.render.resolution_x, scene.render.resolution_y = w * n, h * n
        fmt = scene.render.image_settings
        fmt.file_format, fmt.color_mode, fmt.color_depth, fmt.exr_codec = "OPEN_EXR", "RGBA", "32", "ZIP"
        scene.render.filepath = os.path.join(tmp, "samples.exr")
        bpy.ops.render.render(write_still=True)
        samples = bpy.data.images.load(scene.render.filepath)
        if tuple(samples.size) != (w * n, h * n) or samples.channels != 4 or not samples.is_float:
            raise RenderError(f"fill_ssaa{n}: read back {tuple(samples.size)} x {samples.channels}, "
                              f"expected {(w * n, h * n)} x 4 floats")
        px = numpy.empty(w * n * h * n * 4, dtype=numpy.float32)
        samples.pixels.foreach_get(px)
        # rows bottom to top, as Blender keeps them, in and out: the blocks are the same
        mean = px.astype(numpy.float64).reshape(h, n, w, n, 4).mean(axis=(1, 3))
        scene.render.resolution_x, scene.render.resolution_y = w, h
        out = bpy.data.images.new(f"fill_ssaa{n}", w, h, alpha=True, float_buffer=True)
        out.pixels.foreach_set(mean.astype(numpy.float32).ravel())
        fmt.file_format, fmt.color_mode, fmt.color_depth, fmt.compression = "PNG", "RGBA", "8", 90
        out.save_render(path, scene=scene)
    finally:
        scene.render.resolution_x, scene.render.resolution_y = w, h
        shutil.rmtree(tmp, ignore_errors=True)


def render_via_compositor(scene, out_path, slots, fmt, depth):
    tmp = tempfile.mkdtemp(prefix="toonkit_ref_")
    try:
        # a multilayer node writes base_path + frame number; a plain one base_path/slot + frame
        base = os.path.join(tmp, "out_") if fmt == "OPEN_EXR_MULTILAYER" else tmp + os.sep
        compositor_output(scene, slots, fmt, depth, base)
        scene.frame_set(1)
        bpy.ops.render.render(write_still=False)
        written = [os.path.join(tmp, f) for f in os.listdir(tmp)]
        if len(written) != 1:
            raise RenderError(f"compositor wrote {len(written)} files, expected one: {written}")
        shutil.move(written[0], out_path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main():
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(args) != 3:
        raise RenderError("usage: render_references.py -- SCENE_DIR OUT_DIR " + "|".join(PASSES) + "|" +
                          "|".join(p + "N" for p in SUPERSAMPLED))
    scene_dir, out_dir, name = args
    which, n = parse_pass(name)
    style_path = os.path.join(scene_dir, "style.json")
    style = load_json(style_path)
    settings = load_json(os.path.join(scene_dir, "settings.json"))
    steps = ramp_steps(style, style_path)
    os.makedirs(out_dir, exist_ok=True)
    out_dir = os.path.abspath(out_dir)
    scene, sun, toward_light = import_scene(scene_dir, settings)
    print(f"render_references.py: {name}: L (Blender axes) = {tuple(round(x, 6) for x in toward_light)}")

    if which == "fill":
        setup_cycles(scene, settings)
        fill_materials(steps, specular_settings(style, style_path), toward_light)
        render_still(scene, os.path.join(out_dir, "fill.png"))
    elif which == "fill_ssaa":
        setup_cycles(scene, settings)
        fill_materials(steps, specular_settings(style, style_path), toward_light)
        render_supersampled(scene, os.path.join(out_dir, f"fill_ssaa{n}.png"), n)
    elif which == "fill_cycles":
        # the issue's wording taken literally: N*N Cycles samples over a one-pixel box
        setup_cycles(scene, settings, samples=n * n, filter_width_px=1.0)
        scene.cycles.sampling_pattern = "PROGRESSIVE_MULTI_JITTER"
        fill_materials(steps, specular_settings(style, style_path), toward_light)
        render_still(scene, os.path.join(out_dir, f"fill_cycles{n}.png"))
    elif which == "toon":
        scene.render.engine = "BLENDER_EEVEE"
        ev = settings["eevee"]
        scene.eevee.taa_render_samples = ev["taa_render_samples"]
        # Blender's Diffuse BSDF reflects albedo * E * cos / pi: a sun of strength pi makes
        # Shader to RGB of a white surface equal to N.L, the ramp's input in the style
        sun.data.energy = math.pi * settings["sun"]["strength"]
        sun.data.use_shadow = ev["sun_shadows"]
        sun.data.specular_factor = 0.0
        toon_materials(steps)
        render_still(scene, os.path.join(out_dir, "toon_eevee.png"))
    elif which == "lines":
        setup_cycles(scene, settings)
        fill_materials(steps, None, toward_light)  # cheap surfaces: only the lines are kept
        setup_freestyle(scene, style, settings)
        render_via_compositor(scene, os.path.join(out_dir, "lines.png"), {"lines": "Freestyle"}, "PNG", "8")
    elif which == "line_styles":
        setup_cycles(scene, settings)
        fill_materials(steps, None, toward_light)
        path = os.path.join(scene_dir, "line_styles.json")
        for style_name, line_sets in line_style_sets(path).items():
            setup_styled_freestyle(scene, settings, line_sets, f"{path}: styles.{style_name}")
            render_via_compositor(scene, os.path.join(out_dir, f"lines_{style_name}.png"), {"lines": "Freestyle"},
                                  "PNG", "8")
    elif which == "channels":
        setup_cycles(scene, settings)
        vl = scene.view_layers[0]
        vl.use_pass_z = True
        vl.use_pass_normal = True
        fill_materials(steps, None, toward_light)
        render_via_compositor(scene, os.path.join(out_dir, "channels.exr"),
                              {"Depth": "Depth", "Normal": "Normal", "Alpha": "Alpha"},
                              "OPEN_EXR_MULTILAYER", "32")
    print(f"render_references.py: {name}: wrote {out_dir}")


# run as a script (blender --python); imported (reference/animation/render_frames.py) it only
# lends its functions
if __name__ == "__main__":
    try:
        main()
    except RenderError as e:
        print(f"render_references.py: error: {e}", file=sys.stderr)
        sys.exit(1)

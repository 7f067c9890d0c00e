"""Blender's evaluated depsgraph as a toonkit.Scene, read through foreach_get into numpy.

No file is written: every mesh after its modifiers, every instance, the active camera and the
lights go straight into a toonkit.Scene. The scene keeps Blender's world axes (Z up): toonkit
only needs a camera looking down its local -Z with +Y up, which Blender's cameras are, so the
N channel (and the Normal pass) is in Blender's axes, as Cycles' Normal pass is.

Speed (Blender 3.4, docs/design.md "Blender add-on"): foreach_get copies a raw array only
when the numpy dtype is the property's own (uint32 for loop vertex indices and loop
triangles, float32 for coordinates); with any other dtype it falls back to reading item by
item, 50 to 100 times slower. Split normals have no raw array in 3.4 (MeshLoop.normal is a
getter), so they are read only when the mesh has auto smooth on (custom normals need it); otherwise a
corner's normal is its vertex's normal (smooth face) or its face's (flat), both raw arrays.
"""
import math

import numpy as np

MESH_LIKE = {"MESH", "CURVE", "SURFACE", "FONT", "META"}


class ConvertError(Exception):
    """A scene the add-on cannot hand to toonkit; the message names the object."""


class Conversion:
    """The toonkit.Scene of one frame, and what was left out or approximated (warnings)."""

    def __init__(self, scene, camera_name, width, height, crop, warnings, counts):
        self.scene = scene
        self.camera_name = camera_name
        self.width, self.height = width, height   # the size toonkit renders
        self.crop = crop                          # (x, y, w, h) of the Blender image in it
        self.warnings = warnings
        self.counts = counts


def render_size(render):
    """Blender's output size: resolution times percentage, as Blender rounds it."""
    pct = render.resolution_percentage
    return max(1, int(render.resolution_x * pct / 100)), max(1, int(render.resolution_y * pct / 100))


def _matrix(m):
    return np.array(m, dtype=np.float64)


def _srgb8_to_linear(codes):
    """8-bit sRGB codes to linear, as toonkit decodes a PNG (toonkit::srgb_to_linear on v / 255 in
    float32), so a texture read here is the same floats as the same file loaded by toonkit."""
    x = np.arange(256, dtype=np.float32) / np.float32(255.0)
    lut = np.where(x <= np.float32(0.04045), x / np.float32(12.92),
                   np.power((x + np.float32(0.055)) / np.float32(1.055), np.float32(2.4))).astype(np.float32)
    lut[0], lut[255] = 0.0, 1.0
    return lut[codes]


class _Meshes:
    """Meshes converted once each, shared by the instances that draw them."""

    def __init__(self, tk_scene, materials, warnings):
        self.tk = tk_scene
        self.materials = materials
        self.warnings = warnings
        self.by_key = {}
        self.triangles = 0

    def get(self, obj, depsgraph):
        """(mesh index, material index) of evaluated object `obj`, or None when it draws nothing."""
        # the evaluated data block is shared by the instances of one object; its materials
        # can be the object's own (material slots linked to the object), so they are in the key
        slots = tuple(s.material.name if s.material else "" for s in obj.material_slots)
        key = (obj.data, slots) if obj.type == "MESH" else (obj.name, slots)
        if key in self.by_key:
            return self.by_key[key]
        if obj.type == "MESH":
            me, owned = obj.data, False
        else:
            me, owned = obj.to_mesh(preserve_all_data_layers=False, depsgraph=depsgraph), True
        try:
            result = self._convert(obj, me) if me is not None and len(me.polygons) else None
        finally:
            if owned:
                obj.to_mesh_clear()
        self.by_key[key] = result
        return result

    def _convert(self, obj, me):
        n_loops, n_polys = len(me.loops), len(me.polygons)
        co = np.empty(3 * len(me.vertices), np.float32)
        me.vertices.foreach_get("co", co)
        vi = np.empty(n_loops, np.uint32)  # uint32: the raw MLoop.v array (int32 reads item by item)
        me.loops.foreach_get("vertex_index", vi)
        loop_total = np.empty(n_polys, np.uint32)
        me.polygons.foreach_get("loop_total", loop_total)
        all_triangles = bool((loop_total == 3).all())
        if all_triangles:
            # loops 3k, 3k + 1, 3k + 2 are triangle k: Blender's own triangulation of a triangle
            tri_loops = np.arange(n_loops, dtype=np.uint32)
            tri_poly = None
        else:
            # Blender's triangulation (quads split 0-2, n-gons by its polyfill), as Cycles and
            # the glTF exporter take it
            me.calc_loop_triangles()
            tri_loops = np.empty(3 * len(me.loop_triangles), np.uint32)
            me.loop_triangles.foreach_get("loops", tri_loops)
            tri_poly = np.empty(len(me.loop_triangles), np.uint32)
            me.loop_triangles.foreach_get("polygon_index", tri_poly)

        # one toonkit vertex per face corner (loop): split normals and UVs are per corner
        positions = co.reshape(-1, 3)[vi]
        normals = self._corner_normals(me, vi, loop_total)
        uvs = None
        if me.uv_layers.active is not None:
            uv = np.empty(2 * n_loops, np.float32)
            me.uv_layers.active.data.foreach_get("uv", uv)
            uvs = uv.reshape(-1, 2)
            uvs[:, 1] = 1.0 - uvs[:, 1]  # toonkit's (0, 0) is the image's top left, Blender's its bottom left

        slot_materials = [self.materials.index_of(s.material) for s in obj.material_slots] or [self.materials.default()]
        triangle_materials = None
        if len(slot_materials) > 1:
            mat_index = _polygon_material_indices(me, n_polys)
            per_tri = mat_index if tri_poly is None else mat_index[tri_poly]
            lookup = np.array(slot_materials, dtype=np.int64)
            triangle_materials = lookup[np.clip(per_tri, 0, len(lookup) - 1)]
        index = self.tk.add_mesh(positions, tri_loops, normals=normals, uvs=uvs,
                                 triangle_materials=triangle_materials, name=obj.name)
        self.triangles += len(tri_loops) // 3
        return index, slot_materials[0]

    @staticmethod
    def _corner_normals(me, vi, loop_total):
        n_loops = len(vi)
        if me.use_auto_smooth:
            # split normals (auto smooth's sharp edges, custom normals, which Blender 3.4 applies
            # only with auto smooth on); the only way to them in 3.4: MeshLoop.normal, read item by item
            me.calc_normals_split()
            ln = np.empty(3 * n_loops, np.float32)
            me.loops.foreach_get("normal", ln)
            return ln.reshape(-1, 3)
        vn = np.empty(3 * len(me.vertices), np.float32)
        me.vertex_normals.foreach_get("vector", vn)
        corner = vn.reshape(-1, 3)[vi]
        smooth = np.empty(len(me.polygons), bool)
        me.polygons.foreach_get("use_smooth", smooth)
        if not smooth.all():
            pn = np.empty(3 * len(me.polygons), np.float32)
            me.polygon_normals.foreach_get("vector", pn)
            poly_of_loop = np.repeat(np.arange(len(loop_total)), loop_total)
            flat = ~smooth[poly_of_loop]
            corner[flat] = pn.reshape(-1, 3)[poly_of_loop[flat]]
        return corner


def _polygon_material_indices(me, n_polys):
    attr = me.attributes.get("material_index")
    out = np.zeros(n_polys, np.int32)
    if attr is not None and attr.domain == "FACE" and attr.data_type == "INT":
        attr.data.foreach_get("value", out)  # 3.4 keeps it as an attribute: a raw int32 array
    else:
        me.polygons.foreach_get("material_index", out)
    return out


class _Materials:
    """Blender materials as toonkit materials: the Principled BSDF's base colour, or the
    image texture that feeds it."""

    def __init__(self, tk_scene, warnings):
        self.tk = tk_scene
        self.warnings = warnings
        self.by_name = {}
        self.textures = {}
        self._default = None

    def default(self):
        if self._default is None:
            self._default = self.tk.add_material("<no material>", (0.8, 0.8, 0.8, 1.0))
        return self._default

    def index_of(self, mat):
        if mat is None:
            return self.default()
        if mat.name not in self.by_name:
            colour, texture = self._base_colour(mat)
            self.by_name[mat.name] = self.tk.add_material(
                mat.name, colour, texture, double_sided=not mat.use_backface_culling)
        return self.by_name[mat.name]

    def _base_colour(self, mat):
        if not mat.use_nodes or mat.node_tree is None:
            return tuple(mat.diffuse_color), -1
        bsdf = next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
        if bsdf is None:
            self.warnings.append(f"material '{mat.name}': no Principled BSDF; its viewport colour is used")
            return tuple(mat.diffuse_color), -1
        sock = bsdf.inputs["Base Color"]
        colour = tuple(min(max(c, 0.0), 1.0) for c in sock.default_value)
        if not sock.is_linked:
            return colour, -1
        node = sock.links[0].from_node
        factor = (1.0, 1.0, 1.0, 1.0)
        if node.type == "MIX_RGB" and node.blend_type == "MULTIPLY":
            # the glTF importer's base colour factor times texture
            linked = [i for i in node.inputs[1:3] if i.is_linked]
            fixed = [i for i in node.inputs[1:3] if not i.is_linked]
            if len(linked) == 1 and fixed and not node.inputs[0].is_linked and node.inputs[0].default_value == 1.0:
                factor = tuple(fixed[0].default_value)
                node = linked[0].links[0].from_node
        if node.type != "TEX_IMAGE" or node.image is None:
            self.warnings.append(f"material '{mat.name}': Base Color is fed by a '{node.bl_idname}' node, which "
                                 "toonkit does not evaluate; its default colour is used")
            return colour, -1
        texture = self._texture(mat, node)
        return (factor if texture >= 0 else colour), texture

    def _texture(self, mat, node):
        img = node.image
        key = (img.name, node.interpolation, node.extension)
        if key in self.textures:
            return self.textures[key]
        w, h = img.size
        if w == 0 or h == 0 or not img.has_data and not _load(img):
            where = img.filepath_from_user() or img.name
            self.warnings.append(f"material '{mat.name}': image '{img.name}' ({where}) could not be read; "
                                 "rendering without it")
            self.textures[key] = -1
            return -1
        w, h = img.size
        px = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
        rgba = px.reshape(h, w, 4)[::-1]  # Blender's rows go bottom to top, toonkit's top to bottom
        # a byte image's pixels are its stored codes / 255; linear when the image is float or tagged so
        if not img.is_float and img.colorspace_settings.name == "sRGB":
            codes = np.rint(rgba[..., :3] * 255.0).astype(np.uint8)
            rgba = np.concatenate([_srgb8_to_linear(codes), rgba[..., 3:]], axis=-1)
        wrap = {"REPEAT": "repeat", "EXTEND": "clamp", "CLIP": "clamp", "MIRROR": "mirror"}.get(node.extension, "repeat")
        if node.extension == "CLIP":
            self.warnings.append(f"image '{img.name}': extension CLIP is drawn as EXTEND (toonkit has no clip)")
        filt = "nearest" if node.interpolation == "Closest" else "linear"
        index = self.tk.add_texture(np.ascontiguousarray(rgba), name=img.name, wrap=wrap, filter=filt)
        self.textures[key] = index
        return index


def _load(img):
    try:
        img.reload()
        return img.has_data and img.size[0] > 0
    except RuntimeError:
        return False


class View:
    """A view toonkit can draw: a camera-to-world matrix (looking down -Z, +Y up), the image
    size in pixels, tan of half the vertical field of view (perspective) or the half height
    (orthographic, `ymag`), the clipping distances, and a lens shift in pixels."""

    def __init__(self, name, matrix, width, height, perspective, half_height, znear, zfar, shift=(0.0, 0.0)):
        self.name, self.matrix = name, matrix
        self.width, self.height = width, height
        self.perspective, self.half_height = perspective, half_height
        self.znear, self.zfar, self.shift = znear, zfar, shift

    def place(self, tk, warnings, camera=None):
        """Sets `camera` (a toonkit.Camera), or adds one, to this view; returns (render width,
        height, crop). toonkit's projection has no lens shift: a shift is a crop of a larger
        centred image with the same pixel scale, exact for whole pixels, else rounded to the
        nearest with a warning."""
        dx, dy = self.shift
        rx, ry = round(dx), round(dy)
        if abs(dx - rx) > 1e-3 or abs(dy - ry) > 1e-3:
            warnings.append(f"camera '{self.name}': shift ({dx:.3f}, {dy:.3f}) px is drawn as ({rx}, {ry}) px "
                            "(whole pixels only)")
        w, h = self.width, self.height
        big_w, big_h = w + 2 * abs(rx), h + 2 * abs(ry)
        # a shift right moves the view right: the image is the right part of the big one
        crop = (abs(rx) + rx, abs(ry) - ry, w, h)
        if camera is None:
            camera = tk.add_camera(self.name, (0, 0, 1), (0, 0, 0))
        camera.camera_to_world = self.matrix
        camera.znear, camera.zfar = self.znear, self.zfar
        if self.perspective:
            camera.type = "perspective"
            camera.yfov = 2.0 * math.atan(self.half_height * big_h / h)
        else:
            camera.type = "orthographic"
            camera.ymag = self.half_height * big_h / h
        return big_w, big_h, crop


def camera_view(cam_ob, render, warnings):
    """The View of a camera object at the render's size, with Blender's sensor fit."""
    cam = cam_ob.data
    w, h = render_size(render)
    if render.pixel_aspect_x != render.pixel_aspect_y:
        warnings.append("render pixel aspect is not 1: drawn with square pixels")
    fit = cam.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if w >= h else "VERTICAL"
    fitted = w if fit == "HORIZONTAL" else h   # the image dimension the sensor (or ortho scale) spans
    to_height = h / w if fit == "HORIZONTAL" else 1.0
    if cam.type == "ORTHO":
        half_height = cam.ortho_scale / 2 * to_height  # ortho_scale spans the fitted dimension
    else:
        if cam.type == "PANO":
            warnings.append(f"camera '{cam_ob.name}': panoramic cameras are drawn as perspective ones")
        sensor = cam.sensor_width if cam.sensor_fit in ("AUTO", "HORIZONTAL") else cam.sensor_height
        half_height = sensor / (2.0 * cam.lens) * to_height  # tan of half the vertical field of view
    loc, rot, _scale = cam_ob.matrix_world.decompose()
    m = np.eye(4)
    m[:3, :3] = np.array(rot.to_matrix())
    m[:3, 3] = tuple(loc)
    # Blender shifts by shift times the fitted dimension, in pixels
    return View(cam_ob.name, m, w, h, cam.type != "ORTHO", half_height, cam.clip_start, cam.clip_end,
                (cam.shift_x * fitted, cam.shift_y * fitted))


def viewport_view(region, rv3d):
    """The View of a 3D viewport region from its view matrix and its projection (window_matrix,
    OpenGL's): the clipping planes are the projection's, its off-centre terms (a camera view
    panned or shifted) a lens shift."""
    w, h = region.width, region.height
    p = np.array(rv3d.window_matrix, dtype=np.float64)
    m = np.array(rv3d.view_matrix.inverted(), dtype=np.float64)
    if rv3d.is_perspective:
        near, far = p[2, 3] / (p[2, 2] - 1.0), p[2, 3] / (p[2, 2] + 1.0)
        shift = (p[0, 2] * w / 2, p[1, 2] * h / 2)
        return View("<viewport>", m, w, h, True, 1.0 / p[1, 1], near, far, shift)
    near, far = (p[2, 3] + 1.0) / p[2, 2], (p[2, 3] - 1.0) / p[2, 2]
    if near < 0.0:
        # toonkit's orthographic znear is not negative: step back along the view's +Z instead
        m[:3, 3] += m[:3, 2] * -near
        near, far = 0.0, far - near
    shift = (-p[0, 3] * w / 2, -p[1, 3] * h / 2)
    return View("<viewport>", m, w, h, False, 1.0 / p[1, 1], near, far, shift)


def _light(tk, ob, warnings):
    light = ob.data
    m = ob.matrix_world
    colour = tuple(max(c, 0.0) for c in light.color)
    if light.type == "SUN":
        d = -np.array(m.col[2][:3])  # a sun shines along its local -Z
        tk.add_light("directional", direction=d, color=colour, intensity=light.energy, name=ob.name)
        return
    if light.type == "SPOT":
        # as toonkit's glTF loader says of a KHR_lights_punctual spot
        warnings.append(f"light '{ob.name}': a spot light is lit as a point light: its cone (angle "
                        f"{round(math.degrees(light.spot_size))} degrees) is not drawn")
    elif light.type == "AREA":
        warnings.append(f"light '{ob.name}': an area light is lit as a point light at its centre")
    tk.add_light("point", position=tuple(m.translation), color=colour, intensity=light.energy, name=ob.name)


def convert(depsgraph, camera=None, view=None):
    """The toonkit.Scene of `depsgraph` (evaluated, render or viewport) seen from `view` (a
    View), else from `camera` (the scene's active camera when None)."""
    import toonkit

    scene = depsgraph.scene
    cam_ob = camera or scene.camera
    if view is None:
        if cam_ob is None:
            raise ConvertError(f"scene '{scene.name}': no active camera")
        cam_ob = cam_ob.evaluated_get(depsgraph)
    warnings = []
    tk = toonkit.Scene()
    materials = _Materials(tk, warnings)
    meshes = _Meshes(tk, materials, warnings)
    instances = lights = 0
    # Blender 3.x hands a curve, text or surface object's evaluated mesh out as an instance of
    # the object besides the object itself: those are drawn once, from the instance
    has_mesh_instances = {inst.parent.name for inst in depsgraph.object_instances
                          if inst.is_instance and inst.parent is not None and inst.object.type == "MESH"}
    for inst in depsgraph.object_instances:
        ob = inst.object
        if not inst.is_instance and (not inst.show_self or (ob.type != "MESH" and ob.name in has_mesh_instances)):
            continue
        if ob.type == "LIGHT":
            _light(tk, ob if not inst.is_instance else _placed(ob, inst), warnings)
            lights += 1
            continue
        if ob.type not in MESH_LIKE:
            continue
        drawn = meshes.get(ob, depsgraph)
        if drawn is None:
            continue
        mesh_index, material_index = drawn
        # ids by instance (0: the instance's index + 1), so id_boundary sees every object
        tk.add_instance(mesh_index, material_index, _matrix(inst.matrix_world), name=ob.name)
        instances += 1
    if instances == 0:
        raise ConvertError(f"scene '{scene.name}': nothing to draw (no visible mesh)")
    counts = {"instances": instances, "meshes": len(meshes.by_key), "triangles_converted": meshes.triangles,
              "lights": lights, "materials": len(tk.materials), "textures": len(tk.textures)}
    if view is None:
        view = camera_view(cam_ob, scene.render, warnings)
    width, height, crop = view.place(tk, warnings)
    return Conversion(tk, view.name, width, height, crop, warnings, counts)


class _placed:
    """A light instanced by another object: its data with the instance's matrix."""

    def __init__(self, ob, inst):
        self.data, self.name, self.matrix_world = ob.data, ob.name, inst.matrix_world.copy()

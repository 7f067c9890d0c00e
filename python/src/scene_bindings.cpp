// toonkit.Scene and the views of its parts (Camera, Light, Material,
// Instance, Mesh, Texture).
//
// A Scene lives in a shared_ptr; a part is a reference (the scene and an
// index), not a copy, so `scene.cameras[0].yfov = 0.5` changes the scene the
// next render sees. Every setter checks its value and refuses a bad one with
// a ValueError, so a scene edited from Python is as sound as a loaded one.
#include "bindings.h"

#include "toonkit/animation.h"
#include "toonkit/sequence.h"

#include "toonkit/loaders.h"
#include "toonkit/scene.h"

#include <cstdio>
#include <cstring>
#include <unordered_map>
#include <unordered_set>
#include <numbers>

namespace toonkit::python {

namespace {

// Renders in flight and poses under way, per scene (bindings.h, SceneInUse).
// Touched only with the GIL held.
std::unordered_map<const Scene*, int>& renders_in_flight() {
    static auto* renders = new std::unordered_map<const Scene*, int>;
    return *renders;
}
std::unordered_set<const Scene*>& poses_under_way() {
    static auto* poses = new std::unordered_set<const Scene*>;
    return *poses;
}

}  // namespace

SceneInUse::SceneInUse(const Scene& scene) : m_scene(&scene) {
    if (poses_under_way().count(m_scene))
        throw Error(located(scene.source, "render",
                            "the scene is being posed by another thread (Scene.pose); render it once pose() "
                            "returns, or render a scene.copy()"));
    ++renders_in_flight()[m_scene];
}

SceneInUse::~SceneInUse() {
    auto it = renders_in_flight().find(m_scene);
    if (it != renders_in_flight().end() && --it->second == 0) renders_in_flight().erase(it);
}

void check_editable(const Scene& scene, const std::string& what) {
    if (renders_in_flight().count(&scene) || poses_under_way().count(&scene))
        throw Error(located(scene.source, what,
                            std::string("the scene is being ") +
                                (renders_in_flight().count(&scene) ? "rendered" : "posed") +
                                " by another thread; edit it once that returns, or render a scene.copy() "
                                "while editing this one"));
}

SceneBeingPosed::SceneBeingPosed(const Scene& scene) : m_scene(&scene) {
    check_editable(scene, "pose");
    poses_under_way().insert(m_scene);
}

SceneBeingPosed::~SceneBeingPosed() { poses_under_way().erase(m_scene); }

namespace {

using ScenePtr = std::shared_ptr<Scene>;

// A part of a scene, by index.
template <typename T, std::vector<T> Scene::*Member>
struct PartRef {
    ScenePtr scene;
    size_t index = 0;

    T& get() const {
        auto& parts = (*scene).*Member;
        if (index >= parts.size())
            throw py::index_error("this part (index " + std::to_string(index) + ") is no longer in the scene");
        return parts[index];
    }
    // For a setter: refused while a render reads the scene (SceneInUse).
    T& edit() const {
        check_editable(*scene, "edit");
        return get();
    }
};

using CameraRef = PartRef<Camera, &Scene::cameras>;
using LightRef = PartRef<Light, &Scene::lights>;
using MaterialRef = PartRef<Material, &Scene::materials>;
using InstanceRef = PartRef<Instance, &Scene::instances>;
using MeshRef = PartRef<Mesh, &Scene::meshes>;
using TextureRef = PartRef<Texture, &Scene::textures>;

template <typename Ref, typename T, std::vector<T> Scene::*Member>
py::list part_list(const ScenePtr& scene) {
    py::list out;
    for (size_t i = 0; i < ((*scene).*Member).size(); ++i) out.append(Ref{scene, i});
    return out;
}

// A plain read-write field.
template <typename Ref, typename T, typename F>
void field(py::class_<Ref>& cls, const char* name, F T::*member, const char* doc) {
    cls.def_property(
        name, [member](const Ref& r) { return r.get().*member; },
        [member](const Ref& r, F value) { r.edit().*member = std::move(value); }, doc);
}

std::string vec_text(const Vec3& v) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "(%.3g, %.3g, %.3g)", v.x, v.y, v.z);
    return buf;
}

std::string number_text(float v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

Vec3 checked_direction(const Vec3& v, const char* what) {
    const float len = glm::length(v);
    if (!(len > 0.0f)) throw py::value_error(std::string(what) + ": expected a non-zero direction");
    return v / len;
}

Vec3 checked_color(const Vec3& c, const char* what) {
    if (c.x < 0.0f || c.y < 0.0f || c.z < 0.0f)
        throw py::value_error(std::string(what) + ": expected components >= 0, got " + vec_text(c));
    return c;
}

// A camera-to-world matrix looking from `eye` at `target` (columns: right,
// up, back, position; the camera looks down its -Z).
Mat4 look_at_matrix(const Vec3& eye, const Vec3& target, const Vec3& up) {
    const Vec3 to_eye = eye - target;
    if (!(glm::length(to_eye) > 0.0f)) throw py::value_error("look_at: eye and target are the same point");
    const Vec3 back = glm::normalize(to_eye);
    const Vec3 side = glm::cross(up, back);
    if (!(glm::length(side) > 1e-6f * glm::length(up)))
        throw py::value_error("look_at: up " + vec_text(up) + " is parallel to the viewing direction");
    const Vec3 right = glm::normalize(side);
    const Vec3 true_up = glm::cross(back, right);
    Mat4 m(1.0f);
    m[0] = Vec4(right, 0.0f);
    m[1] = Vec4(true_up, 0.0f);
    m[2] = Vec4(back, 0.0f);
    m[3] = Vec4(eye, 1.0f);
    return m;
}

Mat4 checked_rigid(const Mat4& m, const char* what) {
    // Rendering inverts the matrix; a singular one would give NaNs everywhere.
    if (!(std::abs(glm::determinant(m)) > 1e-12f))
        throw py::value_error(std::string(what) + ": the matrix is singular");
    return m;
}

const char* camera_type_name(Camera::Type t) { return t == Camera::Type::Perspective ? "perspective" : "orthographic"; }
const char* light_type_name(Light::Type t) { return t == Light::Type::Directional ? "directional" : "point"; }

Wrap parse_wrap(const std::string& s) {
    if (s == "repeat") return Wrap::Repeat;
    if (s == "clamp") return Wrap::ClampToEdge;
    if (s == "mirror") return Wrap::MirroredRepeat;
    throw py::value_error("wrap: expected 'repeat', 'clamp' or 'mirror', got '" + s + "'");
}
const char* wrap_name(Wrap w) {
    return w == Wrap::Repeat ? "repeat" : w == Wrap::ClampToEdge ? "clamp" : "mirror";
}
Filter parse_filter(const std::string& s) {
    if (s == "linear") return Filter::Linear;
    if (s == "nearest") return Filter::Nearest;
    throw py::value_error("filter: expected 'linear' or 'nearest', got '" + s + "'");
}

// A read-only view of a mesh array; its base keeps the scene alive. Meshes
// are not edited from Python (normals and cleanup would go stale).
template <typename Elem>
py::array mesh_view(const ScenePtr& scene, const MeshVector<Elem>& data, py::ssize_t columns, py::dtype dtype) {
    auto* holder = new ScenePtr(scene);
    py::capsule base(holder, [](void* p) { delete static_cast<ScenePtr*>(p); });
    const py::ssize_t item = py::ssize_t(sizeof(Elem)) / columns;
    py::array out(dtype, {py::ssize_t(data.size()), columns}, {py::ssize_t(sizeof(Elem)), item},
                  const_cast<Elem*>(data.data()), base);
    py::detail::array_proxy(out.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
    return out;
}

// A base colour from 3 numbers (alpha 1) or 4, each in [0, 1].
Vec4 base_color_from(const py::object& rgba, const std::string& what) {
    const py::array a = number_array(rgba, what + ": expected (r, g, b) or (r, g, b, a)");
    const size_t n = a.ndim() == 1 ? size_t(a.shape(0)) : 0;
    if (n != 3 && n != 4)
        throw py::value_error(what + ": expected (r, g, b) or (r, g, b, a), got " + describe_object(rgba));
    const std::vector<double> values = numbers_from(a, n, what + ": ");
    Vec4 c(1.0f);
    for (size_t i = 0; i < n; ++i) {
        const double v = values[i];
        if (!(v >= 0.0 && v <= 1.0))
            throw py::value_error(what + ": expected components in [0, 1], got " + std::to_string(v));
        c[int(i)] = float(v);
    }
    return c;
}

void bind_camera(py::module_& m) {
    py::class_<CameraRef> c(m, "Camera",
                            "A camera of a Scene (a reference: changing it changes the scene).\n\n"
                            "Cameras look down their local -Z with +Y up (glTF's convention). Vectors read\n"
                            "as new read-only float32 numpy arrays and are set from any array-like.");
    field(c, "name", &Camera::name, "Name, as used by render(camera=...).");
    c.def_property(
        "type", [](const CameraRef& r) { return camera_type_name(r.get().type); },
        [](const CameraRef& r, const std::string& t) {
            if (t == "perspective") r.edit().type = Camera::Type::Perspective;
            else if (t == "orthographic") r.edit().type = Camera::Type::Orthographic;
            else throw py::value_error("type: expected 'perspective' or 'orthographic', got '" + t + "'");
        },
        "'perspective' or 'orthographic'.");
    c.def_property(
        "camera_to_world", [](const CameraRef& r) { return r.get().camera_to_world; },
        [](const CameraRef& r, const Mat4& mat) { r.edit().camera_to_world = checked_rigid(mat, "camera_to_world"); },
        "4x4 camera-to-world matrix (columns: right, up, back, position).");
    c.def_property(
        "position", [](const CameraRef& r) { return r.get().position(); },
        [](const CameraRef& r, const Vec3& p) { r.edit().camera_to_world[3] = Vec4(p, 1.0f); },
        "World position, a (3,) array (setting it moves the camera, keeping its orientation).");
    c.def_property_readonly(
        "forward", [](const CameraRef& r) { return r.get().forward(); }, "Unit viewing direction in world space, a (3,) array.");
    c.def(
        "look_at",
        [](const CameraRef& r, const Vec3& eye, const Vec3& target, const Vec3& up) {
            r.edit().camera_to_world = look_at_matrix(eye, target, up);
        },
        py::arg("eye"), py::arg("target"), py::arg("up") = Vec3(0.0f, 1.0f, 0.0f),
        "Places the camera at `eye` looking at `target`, with `up` pointing up in the image.");
    c.def_property(
        "yfov", [](const CameraRef& r) { return r.get().yfov; },
        [](const CameraRef& r, float v) {
            if (!(v > 0.0f && v < float(std::numbers::pi)))
                throw py::value_error("yfov: expected radians in (0, pi), got " + std::to_string(v));
            r.edit().yfov = v;
        },
        "Vertical field of view in radians (perspective).");
    c.def_property(
        "ymag", [](const CameraRef& r) { return r.get().ymag; },
        [](const CameraRef& r, float v) {
            if (!(v > 0.0f)) throw py::value_error("ymag: expected a positive half height, got " + std::to_string(v));
            r.edit().ymag = v;
        },
        "Half height of the view (orthographic).");
    c.def_property(
        "znear", [](const CameraRef& r) { return r.get().znear; },
        [](const CameraRef& r, float v) {
            if (!(v > 0.0f)) throw py::value_error("znear: expected a positive distance, got " + std::to_string(v));
            r.edit().znear = v;
        },
        "Near clipping distance.");
    c.def_property(
        "zfar", [](const CameraRef& r) { return r.get().zfar; },
        [](const CameraRef& r, float v) {
            if (!(v >= 0.0f)) throw py::value_error("zfar: expected a distance >= 0 (0: infinite), got " + std::to_string(v));
            r.edit().zfar = v;
        },
        "Far clipping distance (0: infinite).");
    field(c, "aspect", &Camera::aspect, "Aspect ratio from the file, or None (the image size wins when they differ).");
    c.def("__repr__", [](const CameraRef& r) {
        const Camera& cam = r.get();
        return "<toonkit.Camera '" + cam.name + "' " + camera_type_name(cam.type) + " at " + vec_text(cam.position()) +
               " looking " + vec_text(cam.forward()) + ">";
    });
}

void bind_light(py::module_& m) {
    py::class_<LightRef> c(m, "Light",
                           "A light of a Scene (a reference: changing it changes the scene).\n\n"
                           "A directional light shines along `direction`; a point light sits at `position`.");
    field(c, "name", &Light::name, "Name.");
    c.def_property(
        "type", [](const LightRef& r) { return light_type_name(r.get().type); },
        [](const LightRef& r, const std::string& t) {
            if (t == "directional") r.edit().type = Light::Type::Directional;
            else if (t == "point") r.edit().type = Light::Type::Point;
            else throw py::value_error("type: expected 'directional' or 'point', got '" + t + "'");
        },
        "'directional' or 'point'.");
    c.def_property(
        "color", [](const LightRef& r) { return r.get().color; },
        [](const LightRef& r, const Vec3& v) { r.edit().color = checked_color(v, "color"); }, "Linear RGB colour, a (3,) array.");
    c.def_property(
        "intensity", [](const LightRef& r) { return r.get().intensity; },
        [](const LightRef& r, float v) {
            if (!(v >= 0.0f)) throw py::value_error("intensity: expected a value >= 0, got " + std::to_string(v));
            r.edit().intensity = v;
        },
        "Intensity (multiplies the colour).");
    field(c, "position", &Light::position, "World position (point lights), a (3,) array.");
    c.def_property(
        "direction", [](const LightRef& r) { return r.get().direction; },
        [](const LightRef& r, const Vec3& v) { r.edit().direction = checked_direction(v, "direction"); },
        "Unit world direction the light travels (directional lights), a (3,) array; normalized\n"
        "when set.");
    c.def("__repr__", [](const LightRef& r) {
        const Light& l = r.get();
        return "<toonkit.Light '" + l.name + "' " + light_type_name(l.type) + " " +
               (l.type == Light::Type::Directional ? "along " + vec_text(l.direction) : "at " + vec_text(l.position)) +
               " colour " + vec_text(l.color) + " intensity " + number_text(l.intensity) + ">";
    });
}

void bind_material(py::module_& m) {
    py::class_<MaterialRef> c(m, "Material", "A material of a Scene (a reference: changing it changes the scene).");
    field(c, "name", &Material::name, "Name.");
    c.def_property(
        "base_color", [](const MaterialRef& r) { return r.get().base_color; },
        [](const MaterialRef& r, const py::object& rgba) { r.edit().base_color = base_color_from(rgba, "base_color"); },
        "Linear RGBA base colour factor (multiplies the texture), a (4,) array; set it from 3\n"
        "numbers (alpha 1) or 4.");
    c.def_property(
        "base_color_texture", [](const MaterialRef& r) { return r.get().base_color_texture; },
        [](const MaterialRef& r, int index) {
            if (index < -1 || index >= int(r.scene->textures.size()))
                throw py::value_error("base_color_texture: expected -1 (none) or an index below " +
                                      std::to_string(r.scene->textures.size()) + ", got " + std::to_string(index));
            r.edit().base_color_texture = index;
        },
        "Index into Scene.textures, or -1 for none.");
    field(c, "double_sided", &Material::double_sided, "False: back faces are culled.");
    c.def_property(
        "specular_color", [](const MaterialRef& r) { return r.get().specular_color; },
        [](const MaterialRef& r, const Vec3& v) { r.edit().specular_color = checked_color(v, "specular_color"); },
        "Linear RGB colour of the specular highlight, a (3,) array.");
    c.def("__repr__", [](const MaterialRef& r) {
        const Material& mat = r.get();
        return "<toonkit.Material '" + mat.name + "' base colour " + vec_text(Vec3(mat.base_color)) +
               (mat.base_color_texture >= 0 ? " textured" : "") + ">";
    });
}

void bind_instance(py::module_& m) {
    py::class_<InstanceRef> c(m, "Instance", "A placed mesh of a Scene (a reference: changing it changes the scene).");
    field(c, "name", &Instance::name, "Name.");
    c.def_property(
        "mesh", [](const InstanceRef& r) { return r.get().mesh; },
        [](const InstanceRef& r, uint32_t i) {
            if (i >= r.scene->meshes.size()) throw py::value_error("mesh: index " + std::to_string(i) + " out of range");
            r.edit().mesh = i;
        },
        "Index into Scene.meshes.");
    c.def_property(
        "material", [](const InstanceRef& r) { return r.get().material; },
        [](const InstanceRef& r, uint32_t i) {
            if (i >= r.scene->materials.size())
                throw py::value_error("material: index " + std::to_string(i) + " out of range");
            r.edit().material = i;
        },
        "Index into Scene.materials.");
    c.def_property(
        "object_to_world", [](const InstanceRef& r) { return r.get().object_to_world; },
        [](const InstanceRef& r, const Mat4& mat) { r.edit().object_to_world = checked_rigid(mat, "object_to_world"); },
        "4x4 object-to-world matrix.");
    c.def_property(
        "object_id", [](const InstanceRef& r) { return r.get().object_id; },
        [](const InstanceRef& r, uint32_t id) {
            if (id == 0 || id > (1u << 24)) throw py::value_error("object_id: expected an id in [1, 2^24] (0 is background)");
            r.edit().object_id = id;
        },
        "Id written to the id.object channel (0 is the background).");
    c.def("__repr__", [](const InstanceRef& r) {
        const Instance& i = r.get();
        return "<toonkit.Instance '" + i.name + "' mesh " + std::to_string(i.mesh) + " material " +
               std::to_string(i.material) + ">";
    });
}

void bind_mesh(py::module_& m) {
    py::class_<MeshRef> c(m, "Mesh", "A triangle mesh of a Scene; its arrays are read-only views (no copy).");
    c.def_property_readonly("name", [](const MeshRef& r) { return r.get().name; }, "Name.");
    c.def_property_readonly(
        "positions", [](const MeshRef& r) { return mesh_view(r.scene, r.get().positions, 3, py::dtype::of<float>()); },
        "(N, 3) float32 vertex positions.");
    c.def_property_readonly(
        "normals", [](const MeshRef& r) { return mesh_view(r.scene, r.get().normals, 3, py::dtype::of<float>()); },
        "(N, 3) float32 unit vertex normals.");
    c.def_property_readonly(
        "uvs", [](const MeshRef& r) { return mesh_view(r.scene, r.get().uvs, 2, py::dtype::of<float>()); },
        "(N, 2) float32 texture coordinates (N = 0 when the mesh has none).");
    c.def_property_readonly(
        "indices",
        [](const MeshRef& r) {
            // Three indices per triangle, viewed as (T, 3).
            const auto& idx = r.get().indices;
            auto* holder = new ScenePtr(r.scene);
            py::capsule base(holder, [](void* p) { delete static_cast<ScenePtr*>(p); });
            py::array out(py::dtype::of<uint32_t>(), {py::ssize_t(idx.size() / 3), py::ssize_t(3)},
                          const_cast<uint32_t*>(idx.data()), base);
            py::detail::array_proxy(out.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
            return out;
        },
        "(T, 3) uint32 vertex indices.");
    c.def_property_readonly("triangle_count", [](const MeshRef& r) { return r.get().triangle_count(); },
                            "Number of triangles.");
    c.def("__repr__", [](const MeshRef& r) {
        const Mesh& mesh = r.get();
        return "<toonkit.Mesh '" + mesh.name + "' " + std::to_string(mesh.positions.size()) + " vertices, " +
               std::to_string(mesh.triangle_count()) + " triangles>";
    });
}

void bind_texture(py::module_& m) {
    py::class_<TextureRef> c(m, "Texture", "A texture of a Scene.");
    c.def_property_readonly("name", [](const TextureRef& r) { return r.get().name; }, "Name (file or <gltf image N>).");
    c.def_property_readonly("width", [](const TextureRef& r) { return r.get().width; }, "Width in pixels.");
    c.def_property_readonly("height", [](const TextureRef& r) { return r.get().height; }, "Height in pixels.");
    c.def_property(
        "rgba",
        [](const TextureRef& r) {
            Texture& t = r.get();
            auto* holder = new ScenePtr(r.scene);
            py::capsule base(holder, [](void* p) { delete static_cast<ScenePtr*>(p); });
            py::array view(py::dtype::of<float>(), {py::ssize_t(t.height), py::ssize_t(t.width), py::ssize_t(4)},
                           t.rgba.data(), base);
            // Read-only: a render on another thread may be sampling it (SceneInUse).
            py::detail::array_proxy(view.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
            return view;
        },
        [](const TextureRef& r, const py::object& pixels) {
            Texture& t = r.edit();
            py::array a = float_array(pixels, {{t.height, t.width, 4}}, "rgba");
            const float* src = static_cast<const float*>(a.data());
            std::copy(src, src + t.rgba.size(), t.rgba.begin());
        },
        "(H, W, 4) float32 linear RGBA: a read-only view of the texture (no copy); assign an array of\n"
        "the same shape to change it (refused while a render reads the scene).");
    c.def_property(
        "wrap", [](const TextureRef& r) { return py::make_tuple(wrap_name(r.get().wrap_s), wrap_name(r.get().wrap_t)); },
        [](const TextureRef& r, const std::pair<std::string, std::string>& w) {
            r.edit().wrap_s = parse_wrap(w.first);
            r.edit().wrap_t = parse_wrap(w.second);
        },
        "(wrap_s, wrap_t), each 'repeat', 'clamp' or 'mirror'.");
    c.def_property(
        "filter", [](const TextureRef& r) { return r.get().filter == Filter::Linear ? "linear" : "nearest"; },
        [](const TextureRef& r, const std::string& f) { r.edit().filter = parse_filter(f); },
        "'linear' or 'nearest'.");
    c.def("__repr__", [](const TextureRef& r) {
        const Texture& t = r.get();
        return "<toonkit.Texture '" + t.name + "' " + std::to_string(t.width) + "x" + std::to_string(t.height) + ">";
    });
}

std::string scene_repr(const Scene& s) {
    auto count = [](size_t n, const char* one, const char* many) {
        return std::to_string(n) + " " + (n == 1 ? one : many);
    };
    return "<toonkit.Scene '" + s.source + "': " + count(s.meshes.size(), "mesh", "meshes") + ", " +
           count(s.instances.size(), "instance", "instances") + ", " +
           count(s.triangle_count(), "triangle", "triangles") + ", " + count(s.cameras.size(), "camera", "cameras") +
           ", " + count(s.lights.size(), "light", "lights") + ", " +
           count(s.materials.size(), "material", "materials") + ">";
}

}  // namespace

void bind_scene(py::module_& m) {
    bind_camera(m);
    bind_light(m);
    bind_material(m);
    bind_instance(m);
    bind_mesh(m);
    bind_texture(m);

    py::class_<Scene, ScenePtr> s(m, "Scene",
                                  "A scene: meshes, their instances, materials, textures, cameras and lights.\n\n"
                                  "Make one with Scene.load(path) or Scene.teapot(). Its parts (cameras, lights,\n"
                                  "materials, ...) are references: edit them and render again.");
    s.def(py::init([] {
              auto scene = std::make_shared<Scene>();
              scene->source = "<python>";
              return scene;
          }),
          "An empty scene, to fill with add_mesh, add_material, add_instance, add_camera and\n"
          "add_light (a render needs at least one instance with a triangle).");
    s.def_static(
        "load",
        [](const std::filesystem::path& path, const std::string& up, double scale) {
            MeshPlacement placement;
            placement.up = parse_up_axis(up, "up");
            placement.scale = float(scale);
            std::shared_ptr<Scene> scene;
            {
                py::gil_scoped_release release;
                scene = reading({path.string()},
                                [&] { return std::make_shared<Scene>(load_scene(path.string(), placement)); });
            }
            for (const std::string& warning : scene->warnings)
                if (PyErr_WarnEx(PyExc_UserWarning, warning.c_str(), 1) != 0) throw py::error_already_set();
            return scene;
        },
        py::arg("path"), py::arg("up") = "y", py::arg("scale") = 1.0,
        "Loads a scene file: .gltf .glb .ply .obj .stl. Bare meshes get a framing camera\n"
        "and a default light; `up` ('y', or 'z' for Blender's PLY and STL exports) and `scale`\n"
        "place a bare mesh (the command line's --up and --scale; a glTF refuses them). Raises\n"
        "toonkit.Error naming the file and the place in it (toonkit.MissingFileError, also a\n"
        "FileNotFoundError, when there is no such file).");
    s.def_static(
        "teapot", [](int divisions) {
            if (divisions < 1 || divisions > 256)
                throw py::value_error("divisions: expected 1..256 segments per patch side, got " + std::to_string(divisions));
            return std::make_shared<Scene>(make_teapot_scene(divisions));
        },
        py::arg("divisions") = 16,
        "The built-in scene: the Utah teapot (Newell's Bezier patches, `divisions` segments\n"
        "per patch side), a camera and a key light.");
    s.def("copy", [](const Scene& scene) {
              const SceneInUse reading(scene);  // not copied while pose() rewrites it
              return std::make_shared<Scene>(scene);
          },
          "A deep copy (edit it without changing this scene).");
    s.def_readonly("source", &Scene::source, "The file the scene came from, or '<teapot>'.");
    m.def(
        "frame_numbers", [](const std::string& text) { return parse_frame_range(text, "frames").frames(); },
        py::arg("text"), "The frames of a range as the command line takes it: 'N', 'A-B' or 'A-B:STEP'.");
    s.def_readonly("warnings", &Scene::warnings,
                   "What the loader left out and why (a missing texture, ...), one line each; Scene.load\n"
                   "also issues each as a Python warning.");
    s.def_property_readonly(
        "animations",
        [](const Scene& scene) {
            py::list out;
            if (scene.rig)
                for (const Animation& a : scene.rig->animations)
                    out.append(py::dict(py::arg("name") = a.name, py::arg("start") = a.start, py::arg("end") = a.end,
                                        py::arg("channels") = a.channels.size()));
            return out;
        },
        "The file's animations, in order: dicts of name, start and end (seconds: the first and\n"
        "last key) and the number of animated channels. Blender writes one per action.");
    s.def(
        "pose",
        [](Scene& scene, double seconds, const std::string& animation) {
            const std::vector<const Animation*> animations = shot_animations(scene, animation);
            const SceneBeingPosed posing(scene);  // no render reads it meanwhile
            py::gil_scoped_release release;
            pose_scene(scene, animations, seconds);
        },
        py::arg("seconds"), py::arg("animation") = "",
        "Poses this scene in place at `seconds` on the file's timeline: every animation together,\n"
        "or the one `animation` names (its name or index). Instances, cameras, lights and the\n"
        "meshes skins and morph targets deform move; the rest is untouched.");
    s.def(
        "at_time",
        [](const Scene& scene, double seconds, const std::string& animation) {
            const SceneInUse reading(scene);  // not copied while pose() rewrites it
            auto posed = std::make_shared<Scene>(scene);
            const std::vector<const Animation*> animations = shot_animations(*posed, animation);
            py::gil_scoped_release release;
            pose_scene(*posed, animations, seconds);
            return posed;
        },
        py::arg("seconds"), py::arg("animation") = "",
        "A copy of this scene posed at `seconds` (see pose()).");
    s.def(
        "at_frame",
        [](const Scene& scene, double frame, double fps, const std::string& animation) {
            if (!(fps > 0.0)) throw py::value_error("fps: expected a positive number, got " + std::to_string(fps));
            const SceneInUse reading(scene);  // not copied while pose() rewrites it
            auto posed = std::make_shared<Scene>(scene);
            const std::vector<const Animation*> animations = shot_animations(*posed, animation);
            py::gil_scoped_release release;
            pose_scene(*posed, animations, frame_seconds(frame, fps));
            return posed;
        },
        py::arg("frame"), py::arg("fps") = 24.0, py::arg("animation") = "",
        "A copy of this scene posed at frame `frame` (Blender's numbers: at frame / fps seconds).");
    s.def_property_readonly("cameras", &part_list<CameraRef, Camera, &Scene::cameras>, "The cameras (list of Camera).");
    s.def_property_readonly("lights", &part_list<LightRef, Light, &Scene::lights>, "The lights (list of Light).");
    s.def_property_readonly("materials", &part_list<MaterialRef, Material, &Scene::materials>,
                            "The materials (list of Material).");
    s.def_property_readonly("instances", &part_list<InstanceRef, Instance, &Scene::instances>,
                            "The placed meshes (list of Instance).");
    s.def_property_readonly("meshes", &part_list<MeshRef, Mesh, &Scene::meshes>, "The meshes (list of Mesh).");
    s.def_property_readonly("textures", &part_list<TextureRef, Texture, &Scene::textures>,
                            "The textures (list of Texture).");
    s.def_property_readonly("triangle_count", &Scene::triangle_count, "Triangles over all instances.");
    s.def_property_readonly("has_textures", &Scene::has_textures, "True when some material drawn on a mesh with texture coordinates has a texture.");
    s.def(
        "bounds",
        [](const Scene& scene) {
            Vec3 lo, hi;
            scene.bounds(lo, hi);
            return py::make_tuple(lo, hi);
        },
        "World-space bounding box of every instance, as (lo, hi), two (3,) arrays.");
    s.def(
        "add_camera",
        [](const ScenePtr& scene, const std::string& name, const Vec3& eye, const Vec3& target, const Vec3& up,
           float yfov) {
            if (!(yfov > 0.0f && yfov < float(std::numbers::pi)))
                throw py::value_error("yfov: expected radians in (0, pi), got " + std::to_string(yfov));
            Camera cam;
            cam.name = name;
            cam.camera_to_world = look_at_matrix(eye, target, up);
            cam.yfov = yfov;
            check_editable(*scene, "add_camera");
            scene->cameras.push_back(cam);
            return CameraRef{scene, scene->cameras.size() - 1};
        },
        py::arg("name"), py::arg("eye"), py::arg("target"), py::arg("up") = Vec3(0.0f, 1.0f, 0.0f),
        py::arg("yfov") = 0.6911f, "Adds a perspective camera at `eye` looking at `target`; returns it.");
    s.def(
        "add_light",
        [](const ScenePtr& scene, const std::string& type, const Vec3& direction, const Vec3& position,
           const Vec3& color, float intensity, const std::string& name) {
            Light l;
            l.name = name;
            if (type == "directional") l.type = Light::Type::Directional;
            else if (type == "point") l.type = Light::Type::Point;
            else throw py::value_error("type: expected 'directional' or 'point', got '" + type + "'");
            l.direction = checked_direction(direction, "direction");
            l.position = position;
            l.color = checked_color(color, "color");
            if (!(intensity >= 0.0f)) throw py::value_error("intensity: expected a value >= 0");
            l.intensity = intensity;
            check_editable(*scene, "add_light");
            scene->lights.push_back(l);
            return LightRef{scene, scene->lights.size() - 1};
        },
        py::arg("type") = "directional", py::arg("direction") = Vec3(0.0f, 0.0f, -1.0f),
        py::arg("position") = Vec3(0.0f), py::arg("color") = Vec3(1.0f), py::arg("intensity") = 1.0f,
        py::arg("name") = "", "Adds a light; returns it.");
    s.def(
        "remove_light",
        [](Scene& scene, size_t index) {
            if (index >= scene.lights.size()) throw py::index_error("no light " + std::to_string(index));
            check_editable(scene, "remove_light");
            scene.lights.erase(scene.lights.begin() + std::ptrdiff_t(index));
        },
        py::arg("index"), "Removes a light (with none, a render uses the default light).");
    s.def(
        "add_texture",
        [](Scene& scene, const py::object& pixels, const std::string& name, const std::string& wrap,
           const std::string& filter) {
            py::array a = float_array(pixels, {{-1, -1, 4}, {-1, -1, 3}}, "add_texture");
            if (a.shape(0) < 1 || a.shape(1) < 1) throw py::value_error("add_texture: the image is empty");
            Texture t;
            t.name = name;
            t.height = int(a.shape(0));
            t.width = int(a.shape(1));
            const int channels = int(a.shape(2));
            const float* src = static_cast<const float*>(a.data());
            t.rgba.resize(size_t(t.width) * size_t(t.height) * 4);
            for (size_t p = 0; p < size_t(t.width) * size_t(t.height); ++p)
                for (int k = 0; k < 4; ++k) t.rgba[p * 4 + k] = k < channels ? src[p * channels + k] : 1.0f;
            t.wrap_s = t.wrap_t = parse_wrap(wrap);
            t.filter = parse_filter(filter);
            check_editable(scene, "add_texture");
            scene.textures.push_back(std::move(t));
            return int(scene.textures.size() - 1);
        },
        py::arg("pixels"), py::arg("name") = "<python texture>", py::arg("wrap") = "repeat",
        py::arg("filter") = "linear",
        "Adds a texture from an (H, W, 4) or (H, W, 3) array of linear colour (any\n"
        "array-like of numbers, converted to float32; row 0 is the top of the image);\n"
        "returns its index, for Material.base_color_texture.");
    s.def(
        "add_mesh",
        [](Scene& scene, const py::object& positions, const py::object& indices, const py::object& normals,
           const py::object& uvs, const py::object& triangle_materials, const std::string& name) {
            const std::string expected = "add_mesh: positions: expected an array of numbers of shape (N, 3)";
            const py::array raw = number_array(positions, expected);
            if (raw.ndim() != 2 || raw.shape(1) != 3) throw py::value_error(expected + ", got " + describe_object(positions));
            const py::array p = float_array(raw, {{-1, 3}}, "add_mesh: positions");
            const size_t n = size_t(p.shape(0));
            // Indices are taken as given: uint32 as they are, any other integer dtype checked
            // and converted (Blender's foreach_get fills int32 arrays).
            py::array idx = number_array(indices, "add_mesh: indices: expected an integer array of shape (T, 3)");
            if (!(idx.ndim() == 2 && idx.shape(1) == 3) && !(idx.ndim() == 1 && idx.shape(0) % 3 == 0))
                throw py::value_error("add_mesh: indices: expected an integer array of shape (T, 3) or (3T,), got " +
                                      describe_object(indices));
            const char kind = idx.dtype().kind();
            if (kind != 'i' && kind != 'u')
                throw py::value_error("add_mesh: indices: expected integers, got " + describe_object(indices));
            const auto i64 = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(idx);
            Mesh mesh;
            mesh.name = name;
            const size_t count = size_t(i64.size());
            mesh.indices.resize(count);
            const int64_t* src = i64.data();
            for (size_t k = 0; k < count; ++k) {
                if (src[k] < 0 || uint64_t(src[k]) >= n)
                    throw py::value_error("add_mesh: indices[" + std::to_string(k / 3) + "]: vertex " +
                                          std::to_string(src[k]) + " is not in 0.." + std::to_string(n) + " - 1");
                mesh.indices[k] = uint32_t(src[k]);
            }
            mesh.positions.resize(n);
            std::memcpy(mesh.positions.data(), p.data(), n * sizeof(Vec3));
            if (!normals.is_none()) {
                const py::array a = float_array(normals, {{py::ssize_t(n), 3}}, "add_mesh: normals (one per position)");
                mesh.normals.resize(n);
                std::memcpy(mesh.normals.data(), a.data(), n * sizeof(Vec3));
            }
            if (!uvs.is_none()) {
                const py::array a = float_array(uvs, {{py::ssize_t(n), 2}}, "add_mesh: uvs (one per position)");
                mesh.uvs.resize(n);
                std::memcpy(mesh.uvs.data(), a.data(), n * sizeof(Vec2));
            }
            if (!triangle_materials.is_none()) {
                const auto m = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(
                    number_array(triangle_materials, "add_mesh: triangle_materials: expected integers"));
                if (!m || m.ndim() != 1 || size_t(m.shape(0)) != count / 3)
                    throw py::value_error("add_mesh: triangle_materials: expected one material index a triangle (" +
                                          std::to_string(count / 3) + "), got " + describe_object(triangle_materials));
                mesh.triangle_materials.resize(count / 3);
                for (size_t t = 0; t < count / 3; ++t) {
                    if (m.data()[t] < 0 || uint64_t(m.data()[t]) >= scene.materials.size())
                        throw py::value_error("add_mesh: triangle_materials[" + std::to_string(t) + "]: material " +
                                              std::to_string(m.data()[t]) + " is not in the scene (" +
                                              std::to_string(scene.materials.size()) + " materials)");
                    mesh.triangle_materials[t] = uint32_t(m.data()[t]);
                }
            }
            MeshCleanup cleanup;
            {
                // on the new mesh alone: the scene is not touched until the GIL is back
                py::gil_scoped_release release;
                cleanup = finalize_mesh(mesh);
            }
            // checked with the GIL held right before the edit, so no render starts in between
            check_editable(scene, "add_mesh");
            scene.cleanup += cleanup;
            scene.meshes.push_back(std::move(mesh));
            return int(scene.meshes.size() - 1);
        },
        py::arg("positions"), py::arg("indices"), py::arg("normals") = py::none(), py::arg("uvs") = py::none(),
        py::arg("triangle_materials") = py::none(), py::arg("name") = "",
        "Adds a triangle mesh; returns its index, for add_instance. positions (N, 3) and\n"
        "normals (N, 3) are float arrays, uvs (N, 2) with (0, 0) at the top left of the\n"
        "texture (glTF's), indices (T, 3) or (3T,) integers below N. Each array is copied once\n"
        "into the scene (no copy is made to convert a C-contiguous float32 one). The mesh is\n"
        "cleaned as a loaded one (Scene.load): slivers dropped, normals computed when None,\n"
        "others renormalized. triangle_materials (T,), indices into Scene.materials, gives each\n"
        "triangle its own material in place of its instance's.");
    s.def(
        "add_material",
        [](Scene& scene, const std::string& name, const py::object& base_color, int base_color_texture,
           bool double_sided, const Vec3& specular_color) {
            if (base_color_texture < -1 || base_color_texture >= int(scene.textures.size()))
                throw py::value_error("add_material: base_color_texture: expected -1 (none) or an index below " +
                                      std::to_string(scene.textures.size()) + ", got " +
                                      std::to_string(base_color_texture));
            Material mat;
            mat.name = name;
            mat.base_color = base_color_from(base_color, "add_material: base_color");
            mat.base_color_texture = base_color_texture;
            mat.double_sided = double_sided;
            mat.specular_color = checked_color(specular_color, "add_material: specular_color");
            check_editable(scene, "add_material");
            scene.materials.push_back(std::move(mat));
            return int(scene.materials.size() - 1);
        },
        py::arg("name") = "", py::arg("base_color") = py::make_tuple(1.0, 1.0, 1.0, 1.0), py::arg("base_color_texture") = -1,
        py::arg("double_sided") = false, py::arg("specular_color") = Vec3(1.0f),
        "Adds a material (linear RGBA base colour, a texture index from add_texture or -1);\n"
        "returns its index.");
    s.def(
        "add_instance",
        [](Scene& scene, uint32_t mesh, uint32_t material, const py::object& object_to_world,
           const std::string& name, uint32_t object_id) {
            if (mesh >= scene.meshes.size())
                throw py::value_error("add_instance: mesh: index " + std::to_string(mesh) + " out of range (" +
                                      std::to_string(scene.meshes.size()) + " meshes)");
            if (material >= scene.materials.size())
                throw py::value_error("add_instance: material: index " + std::to_string(material) + " out of range (" +
                                      std::to_string(scene.materials.size()) + " materials)");
            if (object_id > (1u << 24))
                throw py::value_error("add_instance: object_id: expected an id in [1, 2^24], or 0 for the next one");
            Instance inst;
            inst.name = name;
            inst.mesh = mesh;
            inst.material = material;
            if (!object_to_world.is_none())
                inst.object_to_world = checked_rigid(object_to_world.cast<Mat4>(), "add_instance: object_to_world");
            inst.object_id = object_id ? object_id : uint32_t(scene.instances.size() + 1);
            check_editable(scene, "add_instance");
            scene.instances.push_back(std::move(inst));
            return int(scene.instances.size() - 1);
        },
        py::arg("mesh"), py::arg("material") = 0, py::arg("object_to_world") = py::none(), py::arg("name") = "",
        py::arg("object_id") = 0,
        "Places mesh `mesh` with material `material` (indices from add_mesh and add_material)\n"
        "at `object_to_world` (4x4, m[row, col]; None: the identity); returns its index. object_id 0 gives the\n"
        "instance's index + 1.");
    s.def("__repr__", [](const Scene& scene) { return scene_repr(scene); });
}

}  // namespace toonkit::python

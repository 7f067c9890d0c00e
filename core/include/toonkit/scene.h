// toonkit/scene.h: the scene model every loader fills and the rasterizer and
// plugins read.
//
// Conventions (glTF's): right-handed, Y up, a camera looks down its local -Z,
// a directional light shines along its node's local -Z. Units are whatever the
// file uses; nothing in toonkit depends on the scene's scale.
#pragma once

#include "toonkit/image.h"
#include "toonkit/math.h"

#include <cstdint>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

namespace toonkit {

struct SceneRig;  // toonkit/animation.h

// An array of a mesh's size: a std::vector whose storage, when large, is on
// huge pages (PixelAllocator, image.h): in 4 KiB pages, the first touches of
// a large mesh's arrays cost more than filling them.
template <typename T>
using MeshVector = std::vector<T, PixelAllocator<T>>;

struct Mesh {
    std::string name;
    MeshVector<Vec3> positions;
    MeshVector<Vec3> normals;    // one per position; filled by finalize() when absent
    MeshVector<Vec2> uvs;        // one per position, or empty
    MeshVector<uint32_t> indices;  // three per triangle
    // Per-triangle material slot (index into Scene::materials); empty means
    // every triangle uses Instance::material.
    MeshVector<uint32_t> triangle_materials;

    size_t triangle_count() const { return indices.size() / 3; }
};

// Cleans a mesh as the rest of toonkit expects it, and says what it did:
// drops triangles with an index out of range, a non-finite corner, or a
// height on their longest edge of at most 1e-6 of that edge's length (zero
// area, and the slivers whose face normal is float noise: docs/design.md,
// "Scenes"); computes angle-weighted normals when there are none;
// renormalizes non-unit normals and replaces zero or non-finite ones by the
// computed ones.
struct MeshCleanup {
    size_t dropped_out_of_range = 0;
    size_t dropped_degenerate = 0;  // a non-finite corner, or a sliver as above
    size_t normals_computed = 0;    // vertices whose normal was computed
    size_t normals_repaired = 0;    // zero, non-finite or non-unit normals fixed

    MeshCleanup& operator+=(const MeshCleanup& o) {
        dropped_out_of_range += o.dropped_out_of_range;
        dropped_degenerate += o.dropped_degenerate;
        normals_computed += o.normals_computed;
        normals_repaired += o.normals_repaired;
        return *this;
    }
};
MeshCleanup finalize_mesh(Mesh& mesh);
// Angle-weighted vertex normals of the mesh's triangles.
MeshVector<Vec3> angle_weighted_normals(const MeshVector<Vec3>& positions, const MeshVector<uint32_t>& indices);

enum class Wrap { Repeat, ClampToEdge, MirroredRepeat };
enum class Filter { Linear, Nearest };

struct Texture {
    std::string name;  // file name or "<gltf image N>", for messages
    int width = 0, height = 0;
    std::vector<float> rgba;  // linear, interleaved RGBA
    Wrap wrap_s = Wrap::Repeat, wrap_t = Wrap::Repeat;
    Filter filter = Filter::Linear;
    // Bilinear (or nearest) lookup with the texture's wrap modes; (0, 0) is the
    // top-left of the image, as in glTF.
    Vec4 sample(Vec2 uv) const;
};

struct Material {
    std::string name;
    Vec4 base_color{1.0f, 1.0f, 1.0f, 1.0f};  // linear
    int base_color_texture = -1;             // index into Scene::textures
    bool double_sided = false;               // false: back faces are culled
    Vec3 specular_color{1.0f, 1.0f, 1.0f};
};

struct Camera {
    enum class Type { Perspective, Orthographic };
    std::string name;
    std::string node_name;  // the glTF node that holds it (Blender's camera object), or empty
    Type type = Type::Perspective;
    Mat4 camera_to_world{1.0f};  // columns: right, up, back (+Z), position
    float yfov = 0.6911f;        // radians, perspective
    float ymag = 1.0f;           // half height of the view, orthographic
    std::optional<float> aspect;  // from the file; the image size wins when it differs
    float znear = 0.01f;
    float zfar = 0.0f;  // 0: infinite

    Vec3 position() const { return Vec3(camera_to_world[3]); }
    Vec3 forward() const { return -glm::normalize(Vec3(camera_to_world[2])); }
    Mat4 world_to_camera() const { return glm::inverse(camera_to_world); }
};

struct Light {
    enum class Type { Directional, Point };
    std::string name;
    Type type = Type::Directional;
    Vec3 color{1.0f, 1.0f, 1.0f};
    float intensity = 1.0f;
    Vec3 position{0.0f};                    // world, point lights
    Vec3 direction{0.0f, 0.0f, -1.0f};      // world, the way the light travels
    // Unit vector from a surface point towards the light.
    Vec3 to_light(const Vec3& p) const {
        return type == Type::Directional ? -direction : glm::normalize(position - p);
    }
};

struct Instance {
    std::string name;
    uint32_t mesh = 0;            // index into Scene::meshes
    uint32_t material = 0;        // index into Scene::materials
    Mat4 object_to_world{1.0f};
    uint32_t object_id = 1;       // 0 is the background
};

struct Scene {
    std::string source;  // file it came from, or "<teapot>"
    std::vector<Mesh> meshes;
    std::vector<Instance> instances;
    std::vector<Material> materials;
    std::vector<Texture> textures;
    std::vector<Camera> cameras;
    std::vector<Light> lights;
    // What poses the scene at another time (nodes, animations, skins, morph
    // targets: toonkit/animation.h); null for a scene with no node hierarchy
    // (a bare mesh, the teapot, one built in code). Shared by copies.
    std::shared_ptr<const SceneRig> rig;
    // What the loader left out and why, one line each, naming the file and
    // the place in it ("scene.gltf: images[0]: 'wood.png' not found (looked
    // for /shots/wood.png); rendering without it"): the command line prints
    // them, Python issues them as warnings.
    std::vector<std::string> warnings;
    // What the loader's mesh cleanup did (finalize_mesh), summed over the
    // meshes; `--stats` counts it.
    MeshCleanup cleanup;

    size_t triangle_count() const;
    // World-space bounds of every instance; (inf, -inf) when empty.
    void bounds(Vec3& lo, Vec3& hi) const;
    // The materials `instance` draws (indices into `materials`, unchecked; see
    // check_renderable): its own, or its mesh's per-triangle ones, one per
    // triangle. Empty when its mesh index is out of range.
    std::span<const uint32_t> materials_drawn_by(const Instance& instance) const;
    // Every material some instance draws, each once.
    std::set<uint32_t> drawn_materials() const;
    // Whether some material drawn on a mesh with texture coordinates has a texture.
    bool has_textures() const;
    // A camera that frames the bounding box (used for bare meshes), looking
    // from the front and a little above, with the given aspect.
    Camera framing_camera(float aspect = 4.0f / 3.0f) const;
    // The light used when a file brings none: a directional key light from the
    // upper left front of the framing camera.
    Light default_light() const;
    // Throws toonkit::Error naming `source` when an instance names a mesh or
    // material that is not there, or when a scene without a rig (a bare mesh,
    // one built in code) has no triangle. A glTF scene with nothing to draw
    // renders its background (its loader warns).
    void check_renderable() const;
};

// Material ids are Scene::materials index + 1 (0 is background).
inline uint32_t material_id(uint32_t material_index) { return material_index + 1; }

}  // namespace toonkit

// scene.cpp: what every consumer asks of a Scene (size, bounds, a default
// view and light), and the framing helpers the built-in scenes share.
#include "toonkit/error.h"
#include "toonkit/scene.h"

#include "scene/framing.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

namespace toonkit {

Camera frame_bounds(const Vec3& lo, const Vec3& hi, const Vec3& from, float aspect) {
    const bool finite = std::isfinite(lo.x) && std::isfinite(hi.x) && glm::all(glm::lessThanEqual(lo, hi));
    const Vec3 centre = finite ? 0.5f * (lo + hi) : Vec3(0.0f);
    float radius = finite ? 0.5f * glm::length(hi - lo) : 0.0f;
    if (!(radius > 0.0f) || !std::isfinite(radius)) radius = 1.0f;  // a point or nothing
    Camera camera;
    camera.name = "framing";
    camera.aspect = aspect;
    const Vec3 back = glm::normalize(from);
    // Any up that is not parallel to the view; world Y unless looking straight down.
    const Vec3 world_up = std::abs(back.y) > 0.999f ? Vec3(0.0f, 0.0f, -1.0f) : Vec3(0.0f, 1.0f, 0.0f);
    const Vec3 right = glm::normalize(glm::cross(world_up, back));
    const Vec3 up = glm::cross(back, right);
    // The nearest distance at which all eight corners of the box project
    // inside the image with kFramingMargin of each half-extent to spare: a
    // corner at (x, y, z) in the camera's basis (z towards the camera) sits at
    // depth d - z and fits when |x| <= (d - z) tan(half_x) m, likewise for y.
    const float tan_y = std::tan(0.5f * camera.yfov) * kFramingMargin;
    const float tan_x = aspect * std::tan(0.5f * camera.yfov) * kFramingMargin;
    float distance = 0.0f;
    const Vec3 half = finite ? 0.5f * (hi - lo) : Vec3(radius);
    for (int corner = 0; corner < 8; ++corner) {
        const Vec3 offset((corner & 1) ? half.x : -half.x, (corner & 2) ? half.y : -half.y,
                          (corner & 4) ? half.z : -half.z);
        const float x = glm::dot(offset, right), y = glm::dot(offset, up), z = glm::dot(offset, back);
        distance = std::max({distance, z + std::abs(x) / tan_x, z + std::abs(y) / tan_y});
    }
    distance = std::max(distance, 1.01f * radius);  // never inside the bounding sphere
    const Vec3 eye = centre + distance * back;
    camera.camera_to_world = Mat4(Vec4(right, 0.0f), Vec4(up, 0.0f), Vec4(back, 0.0f), Vec4(eye, 1.0f));
    camera.znear = std::max(0.5f * (distance - radius), 1e-3f * radius);
    camera.zfar = distance + 2.0f * radius;
    return camera;
}

Light key_light_for(const Camera& camera) {
    Light light;
    light.name = "key";
    light.type = Light::Type::Directional;
    // Upper left front in camera space: -X left, +Y up, +Z towards the viewer.
    const Vec3 to_light_camera = glm::normalize(Vec3(-1.0f, 1.0f, 1.0f));
    const Vec3 to_light = glm::normalize(Vec3(camera.camera_to_world * Vec4(to_light_camera, 0.0f)));
    light.direction = -to_light;
    return light;
}

size_t Scene::triangle_count() const {
    size_t total = 0;
    for (const Instance& instance : instances)
        if (instance.mesh < meshes.size()) total += meshes[instance.mesh].triangle_count();
    return total;
}

void Scene::bounds(Vec3& lo, Vec3& hi) const {
    constexpr float inf = std::numeric_limits<float>::infinity();
    struct Box {
        Vec3 lo{inf}, hi{-inf};
        void add(const Box& b) {
            lo = glm::min(lo, b.lo);
            hi = glm::max(hi, b.hi);
        }
    };
    Box box;
    std::vector<uint8_t> used;
    for (const Instance& instance : instances) {
        if (instance.mesh >= meshes.size()) continue;
        const Mesh& mesh = meshes[instance.mesh];
        const Mat4& m = instance.object_to_world;
        const size_t n = mesh.positions.size();
        // Only vertices that a triangle uses count: stray points are not
        // drawn. Each is marked, then transformed once, both in parallel
        // (a large mesh has several indices per vertex); min and max are
        // exact, so the result does not depend on how the work is split.
        used.assign(n, 0);
        tbb::parallel_for(tbb::blocked_range<size_t>(0, mesh.indices.size(), size_t(1) << 16),
                          [&](const tbb::blocked_range<size_t>& r) {
                              for (size_t i = r.begin(); i != r.end(); ++i) {
                                  const uint32_t index = mesh.indices[i];
                                  // Threads may mark the same vertex: the same value, relaxed.
                                  if (index < n) std::atomic_ref<uint8_t>(used[index]).store(1, std::memory_order_relaxed);
                              }
                          });
        box.add(tbb::parallel_reduce(
            tbb::blocked_range<size_t>(0, n, size_t(1) << 14), Box{},
            [&](const tbb::blocked_range<size_t>& r, Box b) {
                for (size_t v = r.begin(); v != r.end(); ++v) {
                    if (!used[v]) continue;
                    const Vec3 p = Vec3(m * Vec4(mesh.positions[v], 1.0f));
                    b.lo = glm::min(b.lo, p);
                    b.hi = glm::max(b.hi, p);
                }
                return b;
            },
            [](Box a, const Box& b) {
                a.add(b);
                return a;
            }));
    }
    lo = box.lo;
    hi = box.hi;
}

std::span<const uint32_t> Scene::materials_drawn_by(const Instance& instance) const {
    if (instance.mesh >= meshes.size()) return {};
    const Mesh& mesh = meshes[instance.mesh];
    if (mesh.triangle_materials.empty()) return {&instance.material, 1};
    return {mesh.triangle_materials.data(), mesh.triangle_materials.size()};
}

std::set<uint32_t> Scene::drawn_materials() const {
    std::set<uint32_t> drawn;
    for (const Instance& instance : instances) {
        const std::span<const uint32_t> used = materials_drawn_by(instance);
        drawn.insert(used.begin(), used.end());
    }
    return drawn;
}

bool Scene::has_textures() const {
    auto textured = [&](uint32_t material) {
        return material < materials.size() && materials[material].base_color_texture >= 0 &&
               size_t(materials[material].base_color_texture) < textures.size();
    };
    for (const Instance& instance : instances) {
        if (instance.mesh >= meshes.size()) continue;
        if (meshes[instance.mesh].uvs.empty()) continue;  // nothing to look the texture up with
        const std::span<const uint32_t> used = materials_drawn_by(instance);
        if (std::any_of(used.begin(), used.end(), textured)) return true;
    }
    return false;
}

Camera Scene::framing_camera(float aspect) const {
    Vec3 lo, hi;
    bounds(lo, hi);
    // From the front (+Z) and a little above, so the top of the object shows.
    return frame_bounds(lo, hi, Vec3(0.0f, 0.35f, 1.0f), aspect);
}

Light Scene::default_light() const { return key_light_for(framing_camera()); }

void Scene::check_renderable() const {
    for (size_t i = 0; i < instances.size(); ++i) {
        if (instances[i].mesh >= meshes.size())
            throw Error(located(source, "instance " + std::to_string(i),
                                "mesh " + std::to_string(instances[i].mesh) + " out of range (" +
                                    std::to_string(meshes.size()) + " meshes)"));
        if (instances[i].material >= materials.size())
            throw Error(located(source, "instance " + std::to_string(i),
                                "material " + std::to_string(instances[i].material) + " out of range (" +
                                    std::to_string(materials.size()) + " materials)"));
    }
    // A glTF scene (one with a rig) with nothing to draw renders its
    // background: a shot can have empty frames, and the loader warns. A bare
    // mesh or a scene built in code without a triangle is a mistake.
    if (triangle_count() == 0 && !rig)
        throw Error(located(source, "", instances.empty() ? "nothing to draw: the scene has no meshes"
                                                          : "nothing to draw: the scene has no triangles"));
}

}  // namespace toonkit

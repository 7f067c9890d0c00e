// raytrace.cpp: libtoonkit's side of the ray queries (toonkit/raytrace.h):
// loading the Embree module, the scene's fingerprint, the kept structure.
#include "toonkit/raytrace.h"

#include "raytrace/raytrace_module.h"
#include "support/modules.h"
#include "toonkit/error.h"

#include <dlfcn.h>

#include <optional>

namespace toonkit {

namespace {

// The Embree module (modules.h).
const raytrace_module::Functions& module() {
    return load_module<raytrace_module::Functions>("toonkit_raytrace.so", "toonkit_raytrace_module", "Embree",
                                                   RTLD_NOW, raytrace_module::kVersion);
}

}  // namespace

std::unique_ptr<RayScene> build_ray_scene(const Scene& scene) { return std::unique_ptr<RayScene>(module().build(scene)); }

Fingerprint ray_scene_fingerprint(const Scene& scene) {
    std::vector<std::optional<Fingerprint>> mesh_fingerprints(scene.meshes.size());
    Fingerprint h = fingerprint_combine(Fingerprint{}, scene.instances.size());
    for (const Instance& instance : scene.instances) {
        if (instance.mesh >= scene.meshes.size()) continue;
        std::optional<Fingerprint>& mesh = mesh_fingerprints[instance.mesh];
        if (!mesh) mesh = mesh_fingerprint(scene.meshes[instance.mesh]);
        h = fingerprint_combine(h, *mesh);
        h = fingerprint_combine(h, fingerprint_bytes(&instance.object_to_world, sizeof(instance.object_to_world)));
    }
    return h;
}

RaySceneCache& RaySceneCache::global() {
    static RaySceneCache* const cache = new RaySceneCache;
    return *cache;
}

std::shared_ptr<const RayScene> RaySceneCache::get(const Scene& scene, Outcome& outcome, RayPartCounts& counts) {
    const Fingerprint key = ray_scene_fingerprint(scene);
    std::shared_ptr<RayScene> mine;
    {
        std::lock_guard<std::mutex> lock(m_mutex);
        if (m_scene && m_key == key) {
            outcome = Outcome::Reused;
            return m_scene;
        }
        // Only the cache holds it: no render is querying it, and none can
        // start to while it is taken out.
        if (m_scene && m_scene->two_level() && m_scene.use_count() == 1) mine = std::move(m_scene);
    }
    if (mine && mine->update(scene, counts)) {
        outcome = Outcome::Updated;
    } else {
        counts = RayPartCounts{};
        mine = build_ray_scene(scene);
        outcome = Outcome::Built;
    }
    std::lock_guard<std::mutex> lock(m_mutex);
    m_key = key;
    m_scene = mine;
    return mine;
}

void RaySceneCache::clear() {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_scene.reset();
}

}  // namespace toonkit

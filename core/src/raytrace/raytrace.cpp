// raytrace.cpp: libtoonkit's side of the ray queries (toonkit/raytrace.h):
// loading the Embree module, the scene's fingerprint, the kept structure.
#include "toonkit/raytrace.h"

#include "raytrace/raytrace_module.h"
#include "toonkit/error.h"

#include <dlfcn.h>

#include <filesystem>
#include <optional>

namespace fs = std::filesystem;

namespace toonkit {

namespace {

// The module, loaded once, on first use, by whichever thread gets here first
// (the others wait). A failed load is not cached: the next call tries again
// and throws again.
const raytrace_module::Functions& module() {
    static std::mutex mutex;
    static const raytrace_module::Functions* functions = nullptr;
    std::lock_guard<std::mutex> lock(mutex);
    if (functions) return *functions;
    // Installed and built alike at <libdir>/toonkit/toonkit_raytrace.so,
    // beside the plugin folder (as toonkit_oiio.so).
    Dl_info info{};
    if (!dladdr(reinterpret_cast<void*>(&build_ray_scene), &info) || !info.dli_fname)
        throw Error("cannot find libtoonkit's folder, where toonkit/toonkit_raytrace.so (Embree) is");
    const std::string path = (fs::path(info.dli_fname).parent_path() / "toonkit" / "toonkit_raytrace.so").string();
    void* library = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!library) throw Error(path + ": cannot load the ray-query module: " + dlerror());
    using ModuleFn = const raytrace_module::Functions* (*)();
    auto entry = reinterpret_cast<ModuleFn>(dlsym(library, "toonkit_raytrace_module"));
    const raytrace_module::Functions* found = entry ? entry() : nullptr;
    if (!found || found->version != raytrace_module::kVersion)
        throw Error(path + ": not the ray-query module of this libtoonkit (version " +
                    std::to_string(found ? found->version : 0) + ", expected " +
                    std::to_string(raytrace_module::kVersion) + ")");
    functions = found;  // the library stays loaded for the life of the process
    return *functions;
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

// toonkit/raytrace.h: ray queries against the scene's triangles in world
// space (Embree), shared by the toon shader's shadows and the object lines'
// hidden parts and intersections (object_lines.h).
//
// Every triangle counts, whichever way it faces. A structure is built once
// and then queried (queries on a built structure are safe from any number of
// threads). A scene that a rig animates (a shot) gets Embree's two-level
// structure, one part per instance, so that the next frame redoes only what
// moved: a part whose mesh and transform are unchanged is kept, one whose
// vertices moved over the same triangles (a skinned mesh, a moved instance)
// is refitted, any other is rebuilt. A still gets the one-level structure,
// which traces faster.
//
// Embree itself lives in a module, <libdir>/toonkit/toonkit_raytrace.so,
// that libtoonkit loads the first time a structure is built: loading Embree's
// library costs about 20 ms of a process's start, which a frame with no
// shadows, hidden lines or intersections should not pay.
#pragma once

#include "toonkit/fingerprint.h"
#include "toonkit/scene.h"

#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

namespace toonkit {

// What an update did, per instance part.
struct RayPartCounts {
    size_t kept = 0, refit = 0, rebuilt = 0;
};

// A triangle a ray crosses: at origin + t * dir, triangle `triangle` of
// Scene::instances[instance]'s mesh.
struct RayHit {
    float t = 0.0f;
    uint32_t instance = 0, triangle = 0;
};

class RayScene {
public:
    virtual ~RayScene() = default;

    // Brings a two-level structure to `scene`, redoing only what changed;
    // false (nothing done) for a one-level one or another set of instances.
    // Not while another thread queries it.
    virtual bool update(const Scene& scene, RayPartCounts& counts) = 0;

    // True when something lies on the segment from `origin` along unit `dir`
    // between t = 0 and t = t_far.
    virtual bool occluded(const Vec3& origin, const Vec3& dir, float t_far) const = 0;
    // Every triangle crossed by origin + t * dir (dir need not be unit) for
    // t_near <= t <= t_far, each once, ascending by (t, instance, triangle),
    // into `out` (cleared first).
    virtual void hits(const Vec3& origin, const Vec3& dir, float t_near, float t_far,
                      std::vector<RayHit>& out) const = 0;
    // Of the scene's bounding box (inf or NaN when it has no triangles).
    virtual float diagonal() const = 0;
    virtual bool two_level() const = 0;
};

// A structure of `scene`'s triangles (loads the module on first use; throws
// toonkit::Error when it cannot).
std::unique_ptr<RayScene> build_ray_scene(const Scene& scene);

// What a scene's triangles for ray queries are made of: every instance's mesh
// content and transform, in order.
Fingerprint ray_scene_fingerprint(const Scene& scene);

// The structure of the scene last asked for, kept for the frames after it:
// building it costs several times a frame's shadow rays on a large mesh, so a
// turntable or a moving light would otherwise spend most of every frame
// rebuilding the same structure (docs/performance.md, "Plugin SDK"), and the
// shader and the line generators of one frame share it. Keyed on
// ray_scene_fingerprint: the same triangles are reused as they are; other
// ones update the kept structure in place when it is two-level and no render
// holds it, else a new one is built. One scene is kept: its BVH and
// world-space copy of the triangles cost memory of the order of the mesh's
// own. Builds and updates run outside the lock, so no render waits on
// another's.
class RaySceneCache {
public:
    // Never destroyed: Embree's threads must not be torn down during exit,
    // after the libraries they use may be gone.
    static RaySceneCache& global();

    enum class Outcome { Reused, Updated, Built };
    std::shared_ptr<const RayScene> get(const Scene& scene, Outcome& outcome, RayPartCounts& counts);

    // Drops the kept scene (bench_shaders times the build with it).
    void clear();

private:
    std::mutex m_mutex;
    Fingerprint m_key;
    std::shared_ptr<RayScene> m_scene;
};

}  // namespace toonkit

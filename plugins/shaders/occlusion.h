// occlusion.h: the toon shader's shadow rays (toon.cpp): the scene's
// triangles in world space in an Embree structure, kept from frame to frame.
//
// Every triangle occludes, whichever way it faces. A structure is built once
// and then queried (rtcOccluded1 on a committed scene is safe from any number
// of threads). A scene that a rig animates (a shot) gets Embree's two-level
// structure, one part per instance, so that the next frame redoes only what
// moved: a part whose mesh and transform are unchanged is kept, one whose
// vertices moved over the same triangles (a skinned mesh, a moved instance)
// is refitted, any other is rebuilt. A still gets the one-level structure,
// which traces faster.
#pragma once

#include "toonkit/fingerprint.h"
#include "toonkit/scene.h"

#include <embree3/rtcore.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

namespace toonkit::occlusion {

// What an update did, per instance part.
struct PartCounts {
    size_t kept = 0, refit = 0, rebuilt = 0;
};

class OcclusionScene {
public:
    explicit OcclusionScene(const Scene& scene);
    OcclusionScene(const OcclusionScene&) = delete;
    OcclusionScene& operator=(const OcclusionScene&) = delete;
    ~OcclusionScene();

    // Brings a two-level structure to `scene`, redoing only what changed;
    // false (nothing done) for a one-level one or another set of instances.
    // Not while another thread queries it.
    bool update(const Scene& scene, PartCounts& counts);

    // True when something lies on the segment from `origin` along unit `dir`
    // between t = 0 and t = t_far.
    bool occluded(const Vec3& origin, const Vec3& dir, float t_far) const;
    // Of the scene's bounding box (inf or NaN when it has no triangles).
    float diagonal() const { return m_diagonal; }
    bool two_level() const { return m_two_level; }

private:
    // One instance's geometry: its Embree id (RTC_INVALID_GEOMETRY_ID for an
    // instance with no triangles), what it was made from, and its shape
    // (vertex count and triangles: what a refit must keep).
    struct Part {
        unsigned id = RTC_INVALID_GEOMETRY_ID;
        Fingerprint content, shape;
    };
    unsigned add_part(const Mesh& mesh, const Instance& instance);
    void commit(const Scene& scene);
    void release();

    RTCDevice m_device = nullptr;
    RTCScene m_scene = nullptr;
    bool m_two_level = false;
    std::vector<Part> m_parts;  // per Scene::instances entry
    float m_diagonal = 0.0f;
};

// What a scene's occluders are made of: every instance's mesh content and
// transform, in order.
Fingerprint occluder_fingerprint(const Scene& scene);

// The occluders of the scene last shaded with shadows (with its bounding
// box's diagonal, for the bias), kept for the frames after it: building them
// costs several times a frame's shadow rays on a large mesh, so a turntable
// or a moving light would otherwise spend most of every frame rebuilding the
// same structure (docs/performance.md, "Plugin SDK"). Keyed on
// occluder_fingerprint: the same occluders are reused as they are; other
// ones update the kept structure in place when it is two-level and no render
// holds it, else a new one is built. One scene is kept: its BVH and
// world-space copy of the triangles cost memory of the order of the mesh's
// own. Builds and updates run outside the lock, so no render waits on
// another's.
class OcclusionCache {
public:
    // Never destroyed: Embree's threads must not be torn down during exit,
    // after the libraries they use may be gone.
    static OcclusionCache& global();

    enum class Outcome { Reused, Updated, Built };
    std::shared_ptr<const OcclusionScene> get(const Scene& scene, Outcome& outcome, PartCounts& counts);

    // Drops the kept scene (bench_shaders times the build with it).
    void clear();

private:
    std::mutex m_mutex;
    Fingerprint m_key;
    std::shared_ptr<OcclusionScene> m_scene;
};

}  // namespace toonkit::occlusion

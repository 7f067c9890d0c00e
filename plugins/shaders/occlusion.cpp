// occlusion.cpp: the toon shader's shadow-ray structure (occlusion.h).
#include "occlusion.h"

#include "toonkit/animation.h"
#include "toonkit/error.h"
#include "toonkit/fingerprint.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <optional>

namespace toonkit::occlusion {

namespace {

// The mesh's vertices through the instance's transform. In parallel: the
// copies are mostly first touches of Embree's fresh buffers, which fault in
// faster from several threads.
void write_world_vertices(const Mesh& mesh, const Instance& instance, float* vertices) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, mesh.positions.size(), 1 << 14),
                      [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t i = r.begin(); i != r.end(); ++i) {
                              const Vec3 p = Vec3(instance.object_to_world * Vec4(mesh.positions[i], 1.0f));
                              vertices[3 * i + 0] = p.x;
                              vertices[3 * i + 1] = p.y;
                              vertices[3 * i + 2] = p.z;
                          }
                      });
}

Fingerprint part_content(const Fingerprint& mesh, const Instance& instance) {
    return fingerprint_combine(mesh, fingerprint_bytes(&instance.object_to_world, sizeof(instance.object_to_world)));
}

Fingerprint part_shape(const Mesh& mesh) {
    const Fingerprint h = fingerprint_combine(Fingerprint{mesh.positions.size(), 0}, mesh.indices.size());
    return fingerprint_combine(h, fingerprint_bytes(mesh.indices.data(), mesh.indices.size() * sizeof(uint32_t)));
}

// A scene a rig animates is a shot's: its next frame will be another pose.
bool animated(const Scene& scene) { return scene.rig && !scene.rig->animations.empty(); }

}  // namespace

OcclusionScene::OcclusionScene(const Scene& scene) : m_two_level(animated(scene)) {
    m_device = rtcNewDevice(nullptr);
    if (!m_device) throw Error("toon: shadows: Embree device could not be created");
    m_scene = rtcNewScene(m_device);
    // Two-level: each part has a structure of its own, refitted or rebuilt
    // alone, and the top level over them is rebuilt at each commit.
    if (m_two_level) rtcSetSceneBuildQuality(m_scene, RTC_BUILD_QUALITY_LOW);
    std::vector<std::optional<Fingerprint>> mesh_fingerprints(scene.meshes.size());
    m_parts.resize(scene.instances.size());
    for (size_t i = 0; i < scene.instances.size(); ++i) {
        const Instance& instance = scene.instances[i];
        if (instance.mesh >= scene.meshes.size()) continue;
        const Mesh& mesh = scene.meshes[instance.mesh];
        if (m_two_level) {
            std::optional<Fingerprint>& fp = mesh_fingerprints[instance.mesh];
            if (!fp) fp = mesh_fingerprint(mesh);
            m_parts[i].content = part_content(*fp, instance);
            m_parts[i].shape = part_shape(mesh);
        }
        m_parts[i].id = add_part(mesh, instance);
    }
    commit(scene);
}

OcclusionScene::~OcclusionScene() { release(); }

unsigned OcclusionScene::add_part(const Mesh& mesh, const Instance& instance) {
    if (mesh.triangle_count() == 0) return RTC_INVALID_GEOMETRY_ID;
    RTCGeometry geometry = rtcNewGeometry(m_device, RTC_GEOMETRY_TYPE_TRIANGLE);
    // A part that moves by its vertices is refitted, so its tree is built for that.
    if (m_two_level) rtcSetGeometryBuildQuality(geometry, RTC_BUILD_QUALITY_REFIT);
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.positions.size()));
    auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.triangle_count()));
    write_world_vertices(mesh, instance, vertices);
    const uint32_t last = uint32_t(mesh.positions.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, mesh.indices.size(), 1 << 15),
                      [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t i = r.begin(); i != r.end(); ++i)
                              // An index out of range (a mesh not through finalize_mesh)
                              // collapses its triangle onto vertex 0 rather than reading
                              // past the buffer; Embree skips degenerate triangles.
                              indices[i] = mesh.indices[i] < last ? mesh.indices[i] : 0u;
                      });
    rtcCommitGeometry(geometry);
    const unsigned id = rtcAttachGeometry(m_scene, geometry);
    rtcReleaseGeometry(geometry);
    return id;
}

void OcclusionScene::commit(const Scene& scene) {
    rtcCommitScene(m_scene);
    if (rtcGetDeviceError(m_device) != RTC_ERROR_NONE) {
        release();
        throw Error("toon: shadows: Embree could not build the scene's ray-query structure");
    }
    Vec3 lo, hi;
    scene.bounds(lo, hi);
    m_diagonal = glm::length(hi - lo);
}

bool OcclusionScene::update(const Scene& scene, PartCounts& counts) {
    if (!m_two_level || scene.instances.size() != m_parts.size()) return false;
    std::vector<std::optional<Fingerprint>> mesh_fingerprints(scene.meshes.size());
    for (size_t i = 0; i < scene.instances.size(); ++i) {
        const Instance& instance = scene.instances[i];
        Part& part = m_parts[i];
        if (instance.mesh >= scene.meshes.size()) {
            if (part.id != RTC_INVALID_GEOMETRY_ID) rtcDetachGeometry(m_scene, part.id);
            part = Part{};
            ++counts.rebuilt;
            continue;
        }
        const Mesh& mesh = scene.meshes[instance.mesh];
        std::optional<Fingerprint>& fp = mesh_fingerprints[instance.mesh];
        if (!fp) fp = mesh_fingerprint(mesh);
        const Fingerprint content = part_content(*fp, instance);
        if (content == part.content) {
            ++counts.kept;
            continue;
        }
        const Fingerprint shape = part_shape(mesh);
        if (shape == part.shape && part.id != RTC_INVALID_GEOMETRY_ID) {
            RTCGeometry geometry = rtcGetGeometry(m_scene, part.id);
            write_world_vertices(mesh, instance,
                                 static_cast<float*>(rtcGetGeometryBufferData(geometry, RTC_BUFFER_TYPE_VERTEX, 0)));
            rtcUpdateGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0);
            rtcCommitGeometry(geometry);
            ++counts.refit;
        } else {
            if (part.id != RTC_INVALID_GEOMETRY_ID) rtcDetachGeometry(m_scene, part.id);
            part.id = add_part(mesh, instance);
            ++counts.rebuilt;
        }
        part.content = content;
        part.shape = shape;
    }
    commit(scene);
    return true;
}

bool OcclusionScene::occluded(const Vec3& origin, const Vec3& dir, float t_far) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRay ray{};
    ray.org_x = origin.x;
    ray.org_y = origin.y;
    ray.org_z = origin.z;
    ray.dir_x = dir.x;
    ray.dir_y = dir.y;
    ray.dir_z = dir.z;
    ray.tnear = 0.0f;
    ray.tfar = t_far;
    ray.mask = 0xFFFFFFFFu;
    rtcOccluded1(m_scene, &context, &ray);
    return ray.tfar < 0.0f;  // Embree sets it to -inf on a hit
}

void OcclusionScene::release() {
    if (m_scene) rtcReleaseScene(m_scene);
    if (m_device) rtcReleaseDevice(m_device);
    m_scene = nullptr;
    m_device = nullptr;
}

Fingerprint occluder_fingerprint(const Scene& scene) {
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

OcclusionCache& OcclusionCache::global() {
    static OcclusionCache* const cache = new OcclusionCache;
    return *cache;
}

std::shared_ptr<const OcclusionScene> OcclusionCache::get(const Scene& scene, Outcome& outcome, PartCounts& counts) {
    const Fingerprint key = occluder_fingerprint(scene);
    std::shared_ptr<OcclusionScene> mine;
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
        counts = PartCounts{};
        mine = std::make_shared<OcclusionScene>(scene);
        outcome = Outcome::Built;
    }
    std::lock_guard<std::mutex> lock(m_mutex);
    m_key = key;
    m_scene = mine;
    return mine;
}

void OcclusionCache::clear() {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_scene.reset();
}

}  // namespace toonkit::occlusion

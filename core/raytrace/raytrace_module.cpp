// raytrace_module.cpp: toonkit_raytrace.so, the scene's triangles in an
// Embree structure (toonkit/raytrace.h), behind raytrace_module.h's table.
#include "raytrace/raytrace_module.h"

#include "toonkit/animation.h"
#include "toonkit/error.h"
#include "toonkit/fingerprint.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <optional>

namespace toonkit {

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


class EmbreeScene final : public RayScene {
public:
    explicit EmbreeScene(const Scene& scene);
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;
    ~EmbreeScene() override;

    bool update(const Scene& scene, RayPartCounts& counts) override;
    bool occluded(const Vec3& origin, const Vec3& dir, float t_far) const override;
    void hits(const Vec3& origin, const Vec3& dir, float t_near, float t_far, std::vector<RayHit>& out) const override;
    float diagonal() const override { return m_diagonal; }
    bool two_level() const override { return m_two_level; }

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
    std::vector<Part> m_parts;              // per Scene::instances entry
    std::vector<uint32_t> m_instance_of;    // Embree geometry id -> instance
    float m_diagonal = 0.0f;
};

// hits(): the intersect context handed to the filter, which records every
// candidate and rejects it, so that traversal goes on to the next one.
struct HitContext {
    RTCIntersectContext context;  // first: Embree passes a pointer to it
    const std::vector<uint32_t>* instance_of;
    std::vector<RayHit>* out;
};

void record_hit(const RTCFilterFunctionNArguments* args) {
    auto* c = reinterpret_cast<HitContext*>(args->context);
    for (unsigned i = 0; i < args->N; ++i) {
        if (args->valid[i] != -1) continue;
        const unsigned geometry = RTCHitN_geomID(args->hit, args->N, i);
        c->out->push_back({RTCRayN_tfar(args->ray, args->N, i), (*c->instance_of)[geometry],
                           RTCHitN_primID(args->hit, args->N, i)});
        args->valid[i] = 0;
    }
}

}  // namespace

EmbreeScene::EmbreeScene(const Scene& scene) : m_two_level(animated(scene)) {
    m_device = rtcNewDevice(nullptr);
    if (!m_device) throw Error("ray queries: Embree device could not be created");
    m_scene = rtcNewScene(m_device);
    // hits() collects every triangle on a ray through a filter in its context.
    rtcSetSceneFlags(m_scene, RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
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

EmbreeScene::~EmbreeScene() { release(); }

unsigned EmbreeScene::add_part(const Mesh& mesh, const Instance& instance) {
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

void EmbreeScene::commit(const Scene& scene) {
    rtcCommitScene(m_scene);
    if (rtcGetDeviceError(m_device) != RTC_ERROR_NONE) {
        release();
        throw Error("ray queries: Embree could not build the scene's ray-query structure");
    }
    m_instance_of.clear();
    for (size_t i = 0; i < m_parts.size(); ++i) {
        if (m_parts[i].id == RTC_INVALID_GEOMETRY_ID) continue;
        if (m_instance_of.size() <= m_parts[i].id) m_instance_of.resize(m_parts[i].id + 1, 0);
        m_instance_of[m_parts[i].id] = uint32_t(i);
    }
    Vec3 lo, hi;
    scene.bounds(lo, hi);
    m_diagonal = glm::length(hi - lo);
}

bool EmbreeScene::update(const Scene& scene, RayPartCounts& counts) {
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

bool EmbreeScene::occluded(const Vec3& origin, const Vec3& dir, float t_far) const {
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

void EmbreeScene::hits(const Vec3& origin, const Vec3& dir, float t_near, float t_far,
                       std::vector<RayHit>& out) const {
    out.clear();
    HitContext c;
    rtcInitIntersectContext(&c.context);
    c.context.filter = record_hit;
    c.instance_of = &m_instance_of;
    c.out = &out;
    RTCRayHit rh{};
    rh.ray.org_x = origin.x;
    rh.ray.org_y = origin.y;
    rh.ray.org_z = origin.z;
    rh.ray.dir_x = dir.x;
    rh.ray.dir_y = dir.y;
    rh.ray.dir_z = dir.z;
    rh.ray.tnear = t_near;
    rh.ray.tfar = t_far;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(m_scene, &c.context, &rh);
    // A triangle referenced from two leaves (a spatial split) is reported twice.
    std::sort(out.begin(), out.end(), [](const RayHit& a, const RayHit& b) {
        return a.t != b.t ? a.t < b.t : a.instance != b.instance ? a.instance < b.instance : a.triangle < b.triangle;
    });
    out.erase(std::unique(out.begin(), out.end(),
                          [](const RayHit& a, const RayHit& b) {
                              return a.instance == b.instance && a.triangle == b.triangle;
                          }),
              out.end());
}

void EmbreeScene::release() {
    if (m_scene) rtcReleaseScene(m_scene);
    if (m_device) rtcReleaseDevice(m_device);
    m_scene = nullptr;
    m_device = nullptr;
}

const raytrace_module::Functions kFunctions = {
    raytrace_module::kVersion,
    [](const Scene& scene) -> RayScene* { return new EmbreeScene(scene); },
};

}  // namespace toonkit

extern "C" __attribute__((visibility("default"))) const toonkit::raytrace_module::Functions* toonkit_raytrace_module() {
    return &toonkit::kFunctions;
}

// raster.cpp: rasterize_gbuffer and the frame around the passes: the
// instances' checks and setup, the working memory kept between frames, the
// passes in order, the statistics (raster/rasterizer.h describes the passes).
#include "raster/rasterizer.h"

#include "toonkit/error.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <memory>
#include <mutex>

namespace toonkit::raster_internal {

#if defined(TOONKIT_HAVE_AVX512)
bool has_avx512() {
    static const bool yes = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                            __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
                            __builtin_cpu_supports("bmi2");
    return yes;
}
#endif

namespace {

Outputs outputs_of(GBuffer& g) {
    Outputs o;
    auto get = [&](const char* name) { return g.has(name) ? g.plane(name).data() : nullptr; };
    o.z = get("Z");
    o.a = get("A");
    const char* n[] = {"N.X", "N.Y", "N.Z"};
    const char* nv[] = {"Nv.X", "Nv.Y", "Nv.Z"};
    const char* al[] = {"albedo.R", "albedo.G", "albedo.B"};
    for (int k = 0; k < 3; ++k) {
        o.n[k] = get(n[k]);
        o.nv[k] = get(nv[k]);
        o.albedo[k] = get(al[k]);
    }
    o.uv[0] = get("uv.U");
    o.uv[1] = get("uv.V");
    o.id[0] = get("id.object");
    o.id[1] = get("id.material");
    const char* motion[] = {"motion.X", "motion.Y", "motion.Z", "motion.W"};
    for (int k = 0; k < 4; ++k) o.motion[k] = get(motion[k]);
    return o;
}

// One Scratch per rasterization running at once, reused by later ones.
class ScratchPool {
public:
    std::unique_ptr<Scratch> take() {
        std::lock_guard<std::mutex> lock(m_mutex);
        if (m_free.empty()) return std::make_unique<Scratch>();
        std::unique_ptr<Scratch> s = std::move(m_free.back());
        m_free.pop_back();
        return s;
    }
    void give_back(std::unique_ptr<Scratch> s) {
        std::lock_guard<std::mutex> lock(m_mutex);
        m_free.push_back(std::move(s));
    }

private:
    std::mutex m_mutex;
    std::vector<std::unique_ptr<Scratch>> m_free;
};

ScratchPool& scratch_pool() {
    static ScratchPool pool;
    return pool;
}

}  // namespace

void Rasterizer::prepare_instances() {
    const std::string& src = m_scene.source;
    size_t vertices = 0;
    for (size_t i = 0; i < m_scene.instances.size(); ++i) {
        const Instance& instance = m_scene.instances[i];
        const std::string place = "instance '" + instance.name + "'";
        if (instance.mesh >= m_scene.meshes.size())
            throw Error(located(src, place, "mesh index " + std::to_string(instance.mesh) + " out of range (" +
                                                std::to_string(m_scene.meshes.size()) + " meshes)"));
        const Mesh& mesh = m_scene.meshes[instance.mesh];
        auto check_material = [&](uint32_t m) {
            if (m >= m_scene.materials.size())
                throw Error(located(src, place, "material index " + std::to_string(m) + " out of range (" +
                                                    std::to_string(m_scene.materials.size()) + " materials)"));
            const int texture = m_scene.materials[m].base_color_texture;
            if (texture >= int(m_scene.textures.size()))
                throw Error(located(src, "material '" + m_scene.materials[m].name + "'",
                                    "texture index " + std::to_string(texture) + " out of range"));
        };
        if (mesh.triangle_materials.empty()) {
            check_material(instance.material);
        } else {
            if (mesh.triangle_materials.size() != mesh.triangle_count())
                throw Error(located(src, "mesh '" + mesh.name + "'", "triangle_materials has " +
                                                                         std::to_string(mesh.triangle_materials.size()) +
                                                                         " entries for " +
                                                                         std::to_string(mesh.triangle_count()) +
                                                                         " triangles"));
            for (uint32_t m : mesh.triangle_materials) check_material(m);
        }
        InstanceSetup setup;
        setup.instance = &instance;
        setup.mesh = &mesh;
        setup.first_triangle = m_triangle_count;
        setup.first_vertex = vertices;
        setup.object_to_camera = m_camera.world_to_camera() * DMat4(instance.object_to_world);
        const glm::mat3 linear(instance.object_to_world);
        setup.mirrored = glm::determinant(linear) < 0.0f;
        setup.normal_to_world = glm::transpose(glm::inverse(linear));
        setup.normals = mesh.normals.size() == mesh.positions.size() ? mesh.normals.data() : nullptr;
        m_instances.push_back(setup);
        m_triangle_count += mesh.triangle_count();
        vertices += mesh.positions.size();
    }
    m_vertices.resize(vertices);
    if (m_options.motion && m_out.motion[0]) prepare_motion();
}

void Rasterizer::prepare_motion() {
    const FrameMotion& motion = *m_options.motion;
    check_pose(m_scene, motion.previous, "previous");
    check_pose(m_scene, motion.next, "next");
    check_camera(motion.previous.camera, m_scene.source);
    check_camera(motion.next.camera, m_scene.source);
    m_camera_before.emplace(motion.previous.camera, m_options.width, m_options.height);
    m_camera_after.emplace(motion.next.camera, m_options.width, m_options.height);
    m_motion.resize(m_instances.size());
    for (size_t i = 0; i < m_instances.size(); ++i) {
        const uint32_t mesh = m_scene.instances[i].mesh;
        const Vec3* own = m_scene.meshes[mesh].positions.data();
        InstanceMotion& m = m_motion[i];
        m.positions_before = motion.previous.positions[mesh].empty() ? own : motion.previous.positions[mesh].data();
        m.positions_after = motion.next.positions[mesh].empty() ? own : motion.next.positions[mesh].data();
        m.to_camera_before = m_camera_before->world_to_camera() * DMat4(motion.previous.object_to_world[i]);
        m.to_camera_after = m_camera_after->world_to_camera() * DMat4(motion.next.object_to_world[i]);
    }
}

GBuffer Rasterizer::run(RasterStats* stats) {
    for (const std::string& group : m_options.groups) channels_of(group);  // unknown names throw
    GBuffer gbuffer(m_options.width, m_options.height);
    for (const std::string& group : channel_groups()) {
        if (group == "A" || group == "Z" || (m_options.groups.count(group) && is_rasterized(group)))
            gbuffer.add_group_for_overwrite(group);
    }
    m_out = outputs_of(gbuffer);
    using Clock = std::chrono::steady_clock;
    const Clock::time_point t0 = Clock::now();
    prepare_instances();
    transform_vertices();
    const Clock::time_point t1 = Clock::now();
    m_corners.clear();
    m_chunks.resize((m_triangle_count + kChunkTriangles - 1) / kChunkTriangles);
    const size_t tiles_total = size_t(m_tiles_x) * size_t(m_tiles_y);
    m_tile_ends.assign(m_chunks.size() * tiles_total, 0);
    for (size_t c = 0; c < m_chunks.size(); ++c) {
        ChunkResult& chunk = m_chunks[c];
        chunk.tile_ends = m_tile_ends.data() + c * tiles_total;
        chunk.culled = chunk.clipped = chunk.outside = 0;
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, m_chunks.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t c = r.begin(); c != r.end(); ++c) setup_chunk(c, m_chunks[c]);
    });
    const Clock::time_point t2 = Clock::now();
    bin();
    const Clock::time_point t3 = Clock::now();

    const int tiles = m_tiles_x * m_tiles_y;
    std::vector<TileResult>& results = m_tile_results;
    results.assign(size_t(tiles), TileResult{});
    // One pass of work items: first the rows of empty tiles, then the tiles
    // with triangles, so that the memory-bound fills run beside the tiles.
    std::vector<int>& busy = m_busy_tiles;
    busy.clear();
    for (int tile = 0; tile < tiles; ++tile)
        if (!tile_is_empty(size_t(tile))) busy.push_back(tile);
    const int items = m_tiles_y + int(busy.size());
    tbb::parallel_for(tbb::blocked_range<int>(0, items, 1), [&](const tbb::blocked_range<int>& r) {
        for (int item = r.begin(); item != r.end(); ++item) {
            if (item < m_tiles_y) {
                fill_empty_tiles(item);
                continue;
            }
            const int tile = busy[size_t(item - m_tiles_y)];
            if (m_camera.perspective())
                rasterize_tile<true>(tile, results[size_t(tile)]);
            else
                rasterize_tile<false>(tile, results[size_t(tile)]);
        }
    });
    const Clock::time_point t4 = Clock::now();
    if (stats) {
        *stats = RasterStats{};
        auto ms = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
        stats->vertices_ms = ms(t0, t1);
        stats->setup_ms = ms(t1, t2);
        stats->binning_ms = ms(t2, t3);
        stats->tiles_ms = ms(t3, t4);
        stats->triangles_in = m_triangle_count;
        stats->avx512 = m_avx512;
        for (const ChunkResult& c : m_chunks) {
            stats->triangles_culled += c.culled;
            stats->triangles_clipped += c.clipped;
            stats->triangles_outside += c.outside;
        }
        stats->tiles_x = m_tiles_x;
        stats->tiles_y = m_tiles_y;
        stats->tiles_total = size_t(tiles);
        stats->tile_has_geometry.resize(size_t(tiles));
        stats->tile_z_min.resize(size_t(tiles));
        stats->tile_z_max.resize(size_t(tiles));
        for (int tile = 0; tile < tiles; ++tile) {
            const TileResult& r = results[size_t(tile)];
            stats->pixels_covered += r.covered;
            stats->tile_has_geometry[size_t(tile)] = r.covered > 0 ? 1 : 0;
            stats->tile_z_min[size_t(tile)] = r.z_min;
            stats->tile_z_max[size_t(tile)] = r.z_max;
            if (r.covered == 0) ++stats->tiles_empty;
        }
    }
    return gbuffer;
}

}  // namespace toonkit::raster_internal

namespace toonkit {

GBuffer rasterize_gbuffer(const Scene& scene, const Camera& camera, const RasterOptions& options,
                          RasterStats* stats) {
    if (options.width <= 0 || options.height <= 0)
        throw Error(located(scene.source, "raster", "image size must be positive, got " +
                                                        std::to_string(options.width) + "x" +
                                                        std::to_string(options.height)));
    if (options.width > (1 << 16) || options.height > (1 << 16))
        throw Error(located(scene.source, "raster", "image size above 65536 pixels a side"));
    check_camera(camera, scene.source);
    // Given back on success only: after an exception the pool simply makes
    // another one next time.
    std::unique_ptr<raster_internal::Scratch> scratch = raster_internal::scratch_pool().take();
    raster_internal::Rasterizer rasterizer(scene, camera, options, *scratch);
    GBuffer gbuffer;
    if (options.threads > 0) {
        tbb::task_arena arena(options.threads);
        gbuffer = arena.execute([&] { return rasterizer.run(stats); });
    } else {
        gbuffer = rasterizer.run(stats);
    }
    raster_internal::scratch_pool().give_back(std::move(scratch));
    return gbuffer;
}

}  // namespace toonkit

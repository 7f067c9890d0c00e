// setup.cpp: the vertex pass (every instance's vertices to clip space and
// snapped pixels) and the setup pass (triangles, chunk by chunk, clipped,
// culled and snapped into screen triangles, counted per tile and sorted by
// tile into the chunk's bins).
#include "raster/rasterizer.h"

#include "toonkit/error.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cstring>

namespace toonkit::raster_internal {

void Rasterizer::transform_vertices() {
    for (const InstanceSetup& inst : m_instances) {
        const size_t count = inst.mesh->positions.size();
        ClipVertex* out = m_vertices.data() + inst.first_vertex;
#if defined(TOONKIT_HAVE_AVX512)
        const VertexTransform vt{inst.object_to_camera, m_camera.scale_x(), m_camera.scale_y(), m_camera.znear(),
                                 m_camera.zfar(),       m_guard,            m_camera.width(),   m_camera.height(),
                                 m_camera.perspective()};
#endif
        const Vec3* positions = inst.mesh->positions.data();
        tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 4096), [&](const tbb::blocked_range<size_t>& r) {
            size_t i = r.begin();
#if defined(TOONKIT_HAVE_AVX512)
            if (m_avx512)
                for (; r.end() - i >= 8; i += 8) transform_8(vt, positions + i, out + i);
#endif
            for (; i != r.end(); ++i) out[i] = clip_vertex(clip_position(inst, i));
        });
    }
}

// Keeps a snapped triangle that covers some pixel centre: decides facing,
// culls, orients it counter-clockwise. `v` are its corners (only fx, fy and
// zw are read), `bary` their barycentrics in the mesh triangle when it was
// clipped. Returns false when it was culled.
// The tests that can drop the triangle come first and read the corners alone:
// about half of a closed mesh's triangles are back faces and, on a dense one,
// many of the rest fall between pixel centres; neither should cost more than
// these few integer operations. Inlined into setup_triangles' loop, which
// calls it for nearly every triangle.
[[gnu::always_inline]] inline bool Rasterizer::add_triangle(const SetupRun& run, uint32_t triangle,
                                                            const ClipVertex* const v[3],
                                                            const std::array<Vec3, 3>* bary, ChunkResult& out) {
    const int64_t area = int64_t(v[1]->fx - v[0]->fx) * (v[2]->fy - v[0]->fy) -
                         int64_t(v[1]->fy - v[0]->fy) * (v[2]->fx - v[0]->fx);
    if (area == 0) return true;
    // glTF front faces are counter-clockwise in NDC (y up), which is a
    // negative area in pixel space (y down); a mirroring transform reverses it.
    const bool front = (area < 0) != run.mirrored;
    if (!front && !run.double_sided(triangle)) return false;
    const PixelBox box = pixel_box(v);
    if (box.x0 > box.x1 || box.y0 > box.y1) return true;  // between pixel centres
    if (box.x1 < 0 || box.y1 < 0 || box.x0 >= run.width || box.y0 >= run.height) return true;
    const int bx0 = std::max(box.x0, 0), by0 = std::max(box.y0, 0);
    const int bx1 = std::min(box.x1, run.width - 1), by1 = std::min(box.y1, run.height - 1);

    // Counter-clockwise: a negative area swaps corners 1 and 2.
    const int order[3] = {0, area < 0 ? 2 : 1, area < 0 ? 1 : 2};
    ScreenTriangle& t = out.triangles->emplace_back();
    for (int k = 0; k < 3; ++k) {
        t.x[k] = v[order[k]]->fx;
        t.y[k] = v[order[k]]->fy;
        t.zw[k] = v[order[k]]->zw;
    }
    t.instance = run.instance_index;
    t.triangle = triangle;
    std::copy_n(run.indices + size_t(triangle) * 3, 3, t.vertex);
    t.swapped = area < 0 ? 1 : 0;
    t.flip = front ? 0 : 1;
    t.small = box.x1 - box.x0 < kSmallSpan && box.y1 - box.y0 < kSmallSpan;
    t.box[0] = uint16_t(bx0);
    t.box[1] = uint16_t(by0);
    t.box[2] = uint16_t(bx1);
    t.box[3] = uint16_t(by1);
    t.corners = -1;
    if (bary) {
        const std::array<Vec3, 3> corners = {(*bary)[order[0]], (*bary)[order[1]], (*bary)[order[2]]};
        t.corners = int32_t(m_corners.push_back(corners) - m_corners.begin());
    }
    uint32_t* const tile_counts = out.tile_ends;
    for_each_tile(t, run.tiles_x, [&](size_t tile) { ++tile_counts[tile]; });
    return true;
}

SetupRun Rasterizer::setup_run(uint32_t instance_index) const {
    const InstanceSetup& inst = m_instances[instance_index];
    const Mesh& mesh = *inst.mesh;
    SetupRun run;
    run.inst = &inst;
    run.instance_index = instance_index;
    run.indices = mesh.indices.data();
    run.vertices = m_vertices.data() + inst.first_vertex;
    run.vertex_count = mesh.positions.size();
    run.materials = m_scene.materials.data();
    if (mesh.triangle_materials.empty())
        run.instance_double_sided = m_scene.materials[inst.instance->material].double_sided;
    else
        run.triangle_materials = mesh.triangle_materials.data();
    run.mirrored = inst.mirrored;
    run.width = m_options.width;
    run.height = m_options.height;
    run.tiles_x = m_tiles_x;
    return run;
}

// Triangles [first, last) of one instance. Inlined by force into
// setup_chunk, its one caller, where `run` is a local: its fields then stay
// in registers instead of being loaded again after every triangle's stores.
[[gnu::always_inline]] inline void Rasterizer::setup_triangles(const SetupRun& run, uint32_t first, uint32_t last,
                                                               ChunkResult& out) {
    const uint32_t* const indices = run.indices;
    const ClipVertex* const vertices = run.vertices;
    const size_t n = run.vertex_count;
    size_t culled = 0, clipped = 0, outside = 0;
    auto set_up = [&](uint32_t triangle) __attribute__((always_inline)) {
        const uint32_t* idx = indices + size_t(triangle) * 3;
        // finalize_mesh drops these; a mesh that skipped it must still not crash.
        if (idx[0] >= n || idx[1] >= n || idx[2] >= n) return;
        const ClipVertex* v[3] = {&vertices[idx[0]], &vertices[idx[1]], &vertices[idx[2]]};
        const uint32_t any = v[0]->code | v[1]->code | v[2]->code;
        if (any & kOutInvalid) return;
        if (v[0]->code & v[1]->code & v[2]->code & kRejectMask) {
            ++outside;
            return;
        }
        bool is_culled = false;
        if ((any & kClipMask) == 0) {
            is_culled = !add_triangle(run, triangle, v, nullptr, out);
        } else {
            if (any & kOutNear) ++clipped;
            clip_and_emit(run, triangle, out, is_culled);
        }
        if (is_culled) ++culled;
    };
#if defined(__SSE2__)
    // A scanned mesh's triangles reach far apart in its vertex array (the
    // 871k dragon: half of them more than a thousand vertices from the one
    // before), so the corners are asked for a few triangles ahead.
    // Prefetches of stray indices are harmless.
    auto prefetch = [&](uint32_t triangle) {
        const uint32_t* ahead = indices + size_t(triangle) * 3;
        for (int c = 0; c < 3; ++c)
            if (ahead[c] < n) _mm_prefetch(reinterpret_cast<const char*>(vertices + ahead[c]), _MM_HINT_T0);
    };
#endif
    uint32_t triangle = first;
#if defined(TOONKIT_HAVE_AVX512)
    // Sixteen at a time where filter_16 applies (a run without triangle materials).
    if (m_avx512 && !run.triangle_materials) {
        for (; last - triangle >= 16; triangle += 16) {
            if (last - triangle >= 16 + kSetupPrefetch)
                for (uint32_t k = 0; k < 16; ++k) prefetch(triangle + kSetupPrefetch + k);
            const uint32_t lanes = filter_16(run, triangle, culled, outside);
            const uint32_t kept = lanes & 0xFFFF;
            for (uint32_t rest = kept | lanes >> 16; rest != 0; rest &= rest - 1) {
                const uint32_t lane = uint32_t(__builtin_ctz(rest)), t = triangle + lane;
                if (kept >> lane & 1) {
                    // Past the tests before add_triangle's, which it passes again.
                    const uint32_t* idx = indices + size_t(t) * 3;
                    const ClipVertex* v[3] = {&vertices[idx[0]], &vertices[idx[1]], &vertices[idx[2]]};
                    if (!add_triangle(run, t, v, nullptr, out)) ++culled;
                } else {
                    set_up(t);
                }
            }
        }
    }
#endif
    for (; triangle != last; ++triangle) {
#if defined(__SSE2__)
        if (last - triangle > kSetupPrefetch) prefetch(triangle + kSetupPrefetch);
#endif
        set_up(triangle);
    }
    out.culled += culled;
    out.clipped += clipped;
    out.outside += outside;
}

// Sutherland-Hodgman against near, far and the guard band in clip space
// (every plane is linear in the homogeneous vertex, so clipping there is
// exact). Intersections are always computed from the inside end of an edge,
// so two triangles sharing the edge get bit-identical new vertices.
void Rasterizer::clip_and_emit(const SetupRun& run, uint32_t triangle, ChunkResult& out, bool& culled) {
    constexpr int kMax = 12;
    glm::dvec4 clip[2][kMax];
    DVec3 bary[2][kMax];
    int count = 3;
    const uint32_t* idx = run.indices + size_t(triangle) * 3;
    for (int k = 0; k < 3; ++k) {
        clip[0][k] = clip_position(*run.inst, idx[k]);
        bary[0][k] = DVec3(k == 0, k == 1, k == 2);
    }
    const double g = m_guard, n = m_camera.znear(), f = m_camera.zfar();
    auto plane = [&](int which, const glm::dvec4& p) {
        switch (which) {
            case 0: return p.z - n;
            case 1: return f - p.z;
            case 2: return g * p.w - p.x;
            case 3: return g * p.w + p.x;
            case 4: return g * p.w - p.y;
            default: return g * p.w + p.y;
        }
    };
    int src = 0;
    for (int which = 0; which < 6 && count > 0; ++which) {
        if (which == 1 && !(f > 0)) continue;
        const int dst = 1 - src;
        int written = 0;
        for (int i = 0; i < count; ++i) {
            const int j = (i + 1) % count;
            const double di = plane(which, clip[src][i]), dj = plane(which, clip[src][j]);
            const bool in_i = di >= 0, in_j = dj >= 0;
            if (in_i) {
                clip[dst][written] = clip[src][i];
                bary[dst][written++] = bary[src][i];
            }
            if (in_i != in_j) {
                const int a = in_i ? i : j, b = in_i ? j : i;  // a inside
                const double da = in_i ? di : dj, db = in_i ? dj : di;
                const double t = da / (da - db);
                clip[dst][written] = clip[src][a] + t * (clip[src][b] - clip[src][a]);
                bary[dst][written++] = bary[src][a] + t * (bary[src][b] - bary[src][a]);
            }
        }
        count = written;
        src = dst;
    }
    if (count >= 3) emit_polygon(run, triangle, count, clip[src], bary[src], out, culled);
}

void Rasterizer::emit_polygon(const SetupRun& run, uint32_t triangle, int count, const glm::dvec4* clip,
                              const DVec3* bary, ChunkResult& out, bool& culled) {
    ClipVertex snapped[12];
    for (int k = 0; k < count; ++k) {
        const glm::dvec4& p = clip[k];
        const glm::dvec2 pixel = m_camera.pixel(p);
        snapped[k].fx = snap(pixel.x);
        snapped[k].fy = snap(pixel.y);
        snapped[k].zw = m_camera.perspective() ? float(1.0 / p.z) : float(p.z);
        snapped[k].code = 0;
    }
    for (int k = 1; k + 1 < count; ++k) {
        const ClipVertex* const fan[3] = {&snapped[0], &snapped[k], &snapped[k + 1]};
        const std::array<Vec3, 3> corners = {Vec3(bary[0]), Vec3(bary[k]), Vec3(bary[k + 1])};
        if (!add_triangle(run, triangle, fan, &corners, out)) culled = true;
    }
}

namespace {

// Copies a triangle with streaming stores: the bins are read by the tile pass
// only once setup is done with every chunk, from memory, so reading their
// lines in before overwriting them (as ordinary stores do) is wasted traffic.
// Successive triangles of a chunk mostly go to the same tile, one after the
// other, so the write-combining buffers fill whole lines.
inline void stream_copy(ScreenTriangle* dst, const ScreenTriangle& src) {
#if defined(__SSE2__) && defined(__x86_64__)  // _mm_stream_si64 is x86-64 only
    static_assert(sizeof(ScreenTriangle) % 8 == 0, "copied in 8-byte words");
    long long words[sizeof(ScreenTriangle) / 8];
    std::memcpy(words, &src, sizeof(words));
    long long* const out = reinterpret_cast<long long*>(dst);
    for (size_t k = 0; k < sizeof(words) / 8; ++k) _mm_stream_si64(out + k, words[k]);
#else
    *dst = src;
#endif
}

}  // namespace

// Copies a chunk's staged triangles into its bins, sorted by tile: the counts
// become where each tile's triangles end. Inlined by force into setup_chunk,
// its one caller, as setup_triangles is.
[[gnu::always_inline]] inline void Rasterizer::sort_by_tile(const StagedTriangles& staged, ChunkResult& out) {
    const size_t tiles = size_t(m_tiles_x) * size_t(m_tiles_y);
    uint32_t* const ends = out.tile_ends;
    size_t running = 0;
    for (size_t tile = 0; tile < tiles; ++tile) {
        const uint32_t n = ends[tile];
        ends[tile] = uint32_t(running);  // the tile's start, its end once the copy is done
        running += n;
    }
    if (running > UINT32_MAX)
        throw Error(located(m_scene.source, "raster", "more than 2^32 triangle-tile pairs in a chunk of triangles"));
    out.bins.resize(running);
    ScreenTriangle* const bins = out.bins.data();
    for (const ScreenTriangle& t : staged)
        for_each_tile(t, m_tiles_x, [&](size_t tile) { stream_copy(bins + ends[tile]++, t); });
    end_streaming();
}

void Rasterizer::setup_chunk(size_t chunk, ChunkResult& out) {
    // No nesting: setup_chunk waits on nothing, so a thread runs one at a time.
    static thread_local StagedTriangles staging;
    staging.clear();
    out.triangles = &staging;
    const size_t begin = chunk * kChunkTriangles, end = std::min(begin + kChunkTriangles, m_triangle_count);
    // No reserve for every triangle: the staging and the bins are kept
    // between frames and grow to what survives culling (about a third of a
    // closed mesh).
    // The instance holding `begin`: the last one starting at or before it.
    size_t i = size_t(std::upper_bound(m_instances.begin(), m_instances.end(), begin,
                                       [](size_t g, const InstanceSetup& s) { return g < s.first_triangle; }) -
                      m_instances.begin()) - 1;
    // One run per instance the chunk reaches (an instance without triangles
    // gives an empty one).
    for (size_t g = begin; g < end; ++i) {
        const InstanceSetup& inst = m_instances[i];
        const size_t run_end = std::min(end, inst.first_triangle + inst.mesh->triangle_count());
        setup_triangles(setup_run(uint32_t(i)), uint32_t(g - inst.first_triangle),
                        uint32_t(run_end - inst.first_triangle), out);
        g = run_end;
    }
    out.triangles = nullptr;
    sort_by_tile(staging, out);
}

}  // namespace toonkit::raster_internal

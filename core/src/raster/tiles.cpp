// tiles.cpp: the tile pass: coverage and visibility of a tile's triangles,
// the channels at its covered pixels, the write-out to the planes; and the
// background of the tiles no triangle reaches.
#include "raster/coverage.h"
#include "raster/tile.h"

#include <bit>
#include <cstring>

namespace toonkit::raster_internal {

namespace {

// The three edge functions of a counter-clockwise snapped triangle at pixel
// centres, stepped a pixel at a time. Edge i runs from corner i+1 to corner
// i+2 and is positive inside. Top-left rule: a centre exactly on an edge
// belongs to the triangle only for top edges (horizontal, interior below)
// and left edges (going up in y-down space); the others need a strictly
// positive value, so `value` holds the edge function minus that bias and a
// centre is covered when all three are >= 0.
struct EdgeFunctions {
    int64_t step_x[3], step_y[3];  // change of `value` one pixel right, one pixel down
    int64_t bias[3];
    int64_t value[3];              // at the centre of pixel (px, py), minus bias

    [[gnu::always_inline]] EdgeFunctions(const int32_t x[3], const int32_t y[3], int px, int py) {
        const int64_t cx = int64_t(px) * kSubpixel + kHalfSubpixel, cy = int64_t(py) * kSubpixel + kHalfSubpixel;
        for (int e = 0; e < 3; ++e) {
            const int a = (e + 1) % 3, c = (e + 2) % 3;
            const int64_t dx = int64_t(x[c]) - x[a], dy = int64_t(y[c]) - y[a];
            // Bitwise, not short-circuit: whether an edge is top or left is a
            // coin toss the branch predictor loses.
            const bool top_left = (dy < 0) | ((dy == 0) & (dx > 0));
            bias[e] = int64_t(!top_left);
            value[e] = dx * (cy - y[a]) - dy * (cx - x[a]) - bias[e];
            step_x[e] = -dy * kSubpixel;
            step_y[e] = dx * kSubpixel;
        }
    }
};

// Coverage and depth of triangle `t` (`index` in the tile's list) over the
// pixels [bx0, bx1] x [by0, by1] of the tile whose first pixel is (x0, y0), a
// pixel at a time in 64-bit edge functions: any triangle the guard band admits.
template <bool kPerspective>
void cover(const ScreenTriangle& t, uint32_t index, int bx0, int by0, int bx1, int by1, int x0, int y0,
           TileVisibility& vis) {
    const EdgeFunctions edges(t.x, t.y, bx0, by0);
    const int64_t* const bias = edges.bias;
    int64_t row[3] = {edges.value[0], edges.value[1], edges.value[2]};
    const PixelInterpolation<kPerspective> interpolate(t);
    for (int y = by0; y <= by1; ++y) {
        int64_t e0 = row[0], e1 = row[1], e2 = row[2];
        const int base = (y - y0) * kTileSize - x0;
        for (int x = bx0; x <= bx1; ++x) {
            if ((e0 | e1 | e2) >= 0) {
                double z, b1, b2;
                interpolate.at(double(e0 + bias[0]), double(e1 + bias[1]), double(e2 + bias[2]), z, b1, b2);
                const float zf = float(z);
                const int p = base + x;
                if (zf < vis.depth[p]) {  // strict: the first triangle submitted wins a tie
                    vis.depth[p] = zf;
                    vis.visible[p] = index;
                    vis.u1[p] = float(b1);
                    vis.u2[p] = float(b2);
                }
            }
            e0 += edges.step_x[0];
            e1 += edges.step_x[1];
            e2 += edges.step_x[2];
        }
        row[0] += edges.step_y[0];
        row[1] += edges.step_y[1];
        row[2] += edges.step_y[2];
    }
}

#if defined(__SSE2__)
// cover_small's walk: a small triangle's edge functions in the four lanes of
// a quad of two by two pixels, (x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1),
// starting at the quad whose first pixel is (bx0, by0), with their steps to
// the next quad right and down, and which lanes lie in the box; and a quad's
// values in the tile's buffers, two of a row and two of the row below.
struct QuadWalk {
    __m128i row[3], step2_x[3], step2_y[3], bias[3];
    const __m128i lane_x = _mm_setr_epi32(0, 1, 0, 1), lane_y = _mm_setr_epi32(0, 0, 1, 1);

    [[gnu::always_inline]] QuadWalk(const ScreenTriangle& t, int bx0, int by0) {
        const EdgeFunctions edges(t.x, t.y, bx0, by0);
        for (int e = 0; e < 3; ++e) {
            const int32_t sx = int32_t(edges.step_x[e]), sy = int32_t(edges.step_y[e]);
            row[e] = _mm_add_epi32(_mm_set1_epi32(int32_t(edges.value[e])), _mm_setr_epi32(0, sx, sy, sx + sy));
            step2_x[e] = _mm_set1_epi32(2 * sx);
            step2_y[e] = _mm_set1_epi32(2 * sy);
            bias[e] = _mm_set1_epi32(int32_t(edges.bias[e]));
        }
    }
    // Lanes below by1 are outside the box: 0 > by1 - y - lane_y for them.
    [[gnu::always_inline]] __m128i rows_in_box(int y, int by1) const {
        return _mm_cmpgt_epi32(_mm_set1_epi32(by1 - y + 1), lane_y);
    }
    // The lanes of the quad at x whose centre is covered (all bits set).
    [[gnu::always_inline]] __m128i inside(const __m128i e[3], __m128i rows_in_box, int x, int bx1) const {
        const __m128i in_box = _mm_and_si128(rows_in_box, _mm_cmpgt_epi32(_mm_set1_epi32(bx1 - x + 1), lane_x));
        return _mm_andnot_si128(_mm_srai_epi32(_mm_or_si128(_mm_or_si128(e[0], e[1]), e[2]), 31), in_box);
    }
    [[gnu::always_inline]] static __m128 load(const float* at) {
        return _mm_castpd_ps(_mm_loadh_pd(_mm_load_sd(reinterpret_cast<const double*>(at)),
                                          reinterpret_cast<const double*>(at + kTileSize)));
    }
    [[gnu::always_inline]] static void store(float* at, __m128 v) {
        _mm_storel_pd(reinterpret_cast<double*>(at), _mm_castps_pd(v));
        _mm_storeh_pd(reinterpret_cast<double*>(at + kTileSize), _mm_castps_pd(v));
    }
};

// cover for a small triangle (ScreenTriangle::small), in quads of two by two
// pixels, the four lanes of an SSE register, and without a branch inside a
// quad: a dense mesh's triangles cover a pixel or two of a box of at most two
// by two (two thirds of the 871k dragon's at 1080p), and whether a given
// centre is inside is a coin toss the branch predictor loses. The edge
// functions fit in 32-bit lanes (see kSmallSpan); depth and barycentrics are
// computed in double as cover does, so both give the same bits.
template <bool kPerspective>
[[gnu::always_inline]] inline void cover_small(const ScreenTriangle& t, uint32_t index, int bx0, int by0, int bx1,
                                               int by1, int x0, int y0, TileVisibility& vis) {
    const PixelInterpolation<kPerspective> interpolate(t);
    QuadWalk walk(t, bx0, by0);
    const __m128i index4 = _mm_set1_epi32(int32_t(index));
    for (int y = by0; y <= by1; y += 2) {
        __m128i e[3] = {walk.row[0], walk.row[1], walk.row[2]};
        const int base = (y - y0) * kTileSize - x0;
        const __m128i rows_in_box = walk.rows_in_box(y, by1);
        for (int x = bx0; x <= bx1; x += 2) {
            const __m128i inside = walk.inside(e, rows_in_box, x, bx1);
            const __m128i l0 = _mm_add_epi32(e[0], walk.bias[0]), l1 = _mm_add_epi32(e[1], walk.bias[1]),
                          l2 = _mm_add_epi32(e[2], walk.bias[2]);
            auto high = [](__m128i v) { return _mm_cvtepi32_pd(_mm_shuffle_epi32(v, 0xEE)); };
            __m128d z_lo, b1_lo, b2_lo, z_hi, b1_hi, b2_hi;
            interpolate.at(_mm_cvtepi32_pd(l0), _mm_cvtepi32_pd(l1), _mm_cvtepi32_pd(l2), z_lo, b1_lo, b2_lo);
            interpolate.at(high(l0), high(l1), high(l2), z_hi, b1_hi, b2_hi);
            auto to_float = [](__m128d lo, __m128d hi) { return _mm_movelh_ps(_mm_cvtpd_ps(lo), _mm_cvtpd_ps(hi)); };
            const __m128 zf = to_float(z_lo, z_hi);
            const int p = base + x;
            const __m128 depth = QuadWalk::load(vis.depth + p);
            // Strict: the first triangle submitted wins a tie. The lanes
            // that do not take this triangle are written back as read.
            const __m128 nearer = _mm_and_ps(_mm_cmplt_ps(zf, depth), _mm_castsi128_ps(inside));
            auto select = [&](__m128 a, __m128 b) { return _mm_or_ps(_mm_and_ps(nearer, a), _mm_andnot_ps(nearer, b)); };
            QuadWalk::store(vis.depth + p, select(zf, depth));
            QuadWalk::store(vis.u1 + p, select(to_float(b1_lo, b1_hi), QuadWalk::load(vis.u1 + p)));
            QuadWalk::store(vis.u2 + p, select(to_float(b2_lo, b2_hi), QuadWalk::load(vis.u2 + p)));
            float* const visible = reinterpret_cast<float*>(vis.visible + p);
            QuadWalk::store(visible, select(_mm_castsi128_ps(index4), QuadWalk::load(visible)));
            for (int k = 0; k < 3; ++k) e[k] = _mm_add_epi32(e[k], walk.step2_x[k]);
        }
        for (int k = 0; k < 3; ++k) walk.row[k] = _mm_add_epi32(walk.row[k], walk.step2_y[k]);
    }
}
#endif

// Copies n floats to a plane. Streaming stores for the 16-byte aligned part:
// the G-buffer is far larger than the caches, so reading its lines before
// overwriting them (as ordinary stores do) would double the memory traffic.
inline void store_row_portable(float* dst, const float* src, int n) {
#if defined(__SSE2__)
    int i = 0;
    for (; i < n && (reinterpret_cast<uintptr_t>(dst + i) & 15) != 0; ++i) dst[i] = src[i];
    for (; i + 4 <= n; i += 4) _mm_stream_ps(dst + i, _mm_loadu_ps(src + i));
    for (; i < n; ++i) dst[i] = src[i];
#else
    std::memcpy(dst, src, size_t(n) * sizeof(float));
#endif
}

// Sets n floats of a plane to `value`, with streaming stores like store_row_portable.
inline void fill_row_portable(float* dst, float value, int n) {
#if defined(__SSE2__)
    int i = 0;
    for (; i < n && (reinterpret_cast<uintptr_t>(dst + i) & 15) != 0; ++i) dst[i] = value;
    const __m128 v = _mm_set1_ps(value);
    for (; i + 4 <= n; i += 4) _mm_stream_ps(dst + i, v);
    for (; i < n; ++i) dst[i] = value;
#else
    std::fill_n(dst, n, value);
#endif
}

// The two above, in AVX-512 where the rasterizer uses it (`avx512`).
inline void store_row(float* dst, const float* src, int n, bool avx512) {
#if defined(TOONKIT_HAVE_AVX512)
    if (avx512) return store_row_avx512(dst, src, n);
#endif
    (void)avx512;
    store_row_portable(dst, src, n);
}
inline void fill_row(float* dst, float value, int n, bool avx512) {
#if defined(TOONKIT_HAVE_AVX512)
    if (avx512) return fill_row_avx512(dst, value, n);
#endif
    (void)avx512;
    fill_row_portable(dst, value, n);
}

CoveragePlanes coverage_planes(const Outputs& o, const TileConstants& k) {
    CoveragePlanes c;
    auto add = [&](float* plane, bool constant, float value) {
        if (!plane) return;
        c.plane[c.count] = plane;
        c.constant[c.count] = constant;
        c.value[c.count++] = value;
    };
    for (float* p : o.n) add(p, false, 0.0f);
    for (float* p : o.nv) add(p, false, 0.0f);
    for (int i = 0; i < 3; ++i) add(o.albedo[i], k.albedo, k.albedo_value[i]);
    for (float* p : o.uv) add(p, k.uv, 0.0f);
    for (int i = 0; i < 2; ++i) add(o.id[i], k.id, k.id_value[i]);
    for (float* p : o.motion) add(p, k.motion, 0.0f);
    return c;
}

// The part of a tile's channels that does not need its triangles, for `rows`
// rows: Z is the visibility buffer's depth (+inf, Z's background, where
// nothing is), A is coverage, every other plane gets its background (0) where
// nothing is and, where it is constant over the tile, its value where
// something is (background_of). The pixel loop does the rest, at covered
// pixels only.
TileCoverage write_coverage_portable(const TileVisibility& vis, const Outputs& o, const CoveragePlanes& c, int rows) {
    TileCoverage cov;
    for (int y = 0; y < rows; ++y) {
        uint32_t covered = 0;
        for (int x = 0; x < kTileSize; ++x) {
            const int p = y * kTileSize + x;
            const bool is_covered = vis.visible[p] != TileVisibility::kNone;
            const float depth = vis.depth[p];
            o.z[p] = depth;
            o.a[p] = is_covered ? 1.0f : kPlaneBackground;
            if (is_covered) {
                covered |= uint32_t(1) << x;
                cov.z_min = std::min(cov.z_min, depth);
                cov.z_max = std::max(cov.z_max, depth);
            }
            for (int k = 0; k < c.count; ++k)
                if (!is_covered || c.constant[k]) c.plane[k][p] = is_covered ? c.value[k] : kPlaneBackground;
        }
        cov.row_covered[y] = covered;
        cov.covered += size_t(__builtin_popcount(covered));
    }
    return cov;
}

}  // namespace

// The motion channels at one pixel of triangle t (toonkit/motion.h). The
// surface point is the same barycentric mix of the triangle's corners in
// every frame, so it is found in the frames before and after from their
// vertex positions, and projected through their cameras; the point here is
// projected too, rather than taken as the pixel centre, so that a surface
// nothing moves gets exactly 0.
void Rasterizer::write_motion(const ScreenTriangle& t, const Vec3& bary, const Outputs& o, size_t out) const {
    const InstanceSetup& inst = m_instances[t.instance];
    const InstanceMotion& motion = m_motion[t.instance];
    const uint32_t* idx = t.vertex;
    // Pixel position of the point, or none behind that frame's camera.
    auto project = [&](const Vec3* positions, const DMat4& to_camera, const CameraProjection& camera,
                       glm::dvec2& pixel) {
        const DVec3 p = double(bary.x) * DVec3(positions[idx[0]]) + double(bary.y) * DVec3(positions[idx[1]]) +
                        double(bary.z) * DVec3(positions[idx[2]]);
        const glm::dvec4 clip = camera.clip(DVec3(to_camera * glm::dvec4(p, 1.0)));
        if (!(clip.w > 0.0)) return false;
        pixel = camera.pixel(clip);
        return std::isfinite(pixel.x) && std::isfinite(pixel.y);
    };
    glm::dvec2 now, before, after;
    float v[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    if (project(inst.mesh->positions.data(), inst.object_to_camera, m_camera, now)) {
        // Blender's convention: y up, so a row further down is a smaller y.
        if (project(motion.positions_before, motion.to_camera_before, *m_camera_before, before)) {
            v[0] = float(before.x - now.x);
            v[1] = float(now.y - before.y);
        }
        if (project(motion.positions_after, motion.to_camera_after, *m_camera_after, after)) {
            v[2] = float(now.x - after.x);
            v[3] = float(after.y - now.y);
        }
    }
    for (int k = 0; k < 4; ++k) o.motion[k][out] = v[k];
}

// N and Nv at one pixel of triangle t from its interpolated object-space
// normal (null: the mesh has none).
void Rasterizer::write_normal(const InstanceSetup& inst, const ScreenTriangle& t, const Vec3* interpolated,
                              const Outputs& o, size_t out) const {
    Vec3 n(0.0f);
    if (interpolated) n = inst.normal_to_world * *interpolated;
    float len = glm::length(n);
    if (!(len > 1e-20f) || !std::isfinite(len)) {
        // Opposite corner normals cancelled (or none given): the face normal
        // is the only honest answer.
        const Mesh& mesh = *inst.mesh;
        const Vec3& p0 = mesh.positions[t.vertex[0]];
        n = inst.normal_to_world * glm::cross(mesh.positions[t.vertex[1]] - p0, mesh.positions[t.vertex[2]] - p0);
        len = glm::length(n);
    }
    n = len > 0.0f ? n * (1.0f / len) : Vec3(0.0f, 0.0f, 1.0f);
    if (t.flip) n = -n;
    if (o.n[0]) {
        o.n[0][out] = n.x;
        o.n[1][out] = n.y;
        o.n[2][out] = n.z;
    }
    if (o.nv[0]) {
        const Vec3 nv = glm::normalize(m_camera.camera_normal() * n);
        o.nv[0][out] = nv.x;
        o.nv[1][out] = nv.y;
        o.nv[2][out] = nv.z;
    }
}

// write_normal for every pending pixel of a tile (`rows` rows of it), four
// pixels of a row at a time where they belong to one instance, square roots
// and divisions included. The operations are write_normal's (glm's, spelled
// out), in its order, so both give the same bits; a lane that needs the face
// normal goes to write_normal.
void Rasterizer::finish_normals(const PendingNormals& pending, const TileVisibility& vis,
                                const ScreenTriangle* const* triangles, const Outputs& o, int rows) const {
    auto scalar = [&](int p) {
        const ScreenTriangle& t = *triangles[vis.visible[p]];
        const Vec3 m(pending.x[p], pending.y[p], pending.z[p]);
        write_normal(m_instances[t.instance], t, &m, o, size_t(p));
    };
#if defined(__SSE2__)
    const __m128i none = _mm_set1_epi32(int32_t(PendingNormals::kNone));
    const glm::mat3& c = m_camera.camera_normal();
    for (int p = 0; p < rows * kTileSize; p += 4) {
        const __m128i instance = _mm_load_si128(reinterpret_cast<const __m128i*>(pending.instance + p));
        const int idle = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(instance, none)));
        if (idle == 0xF) continue;
        const int first = __builtin_ctz(~idle & 0xF);
        const uint32_t which = pending.instance[p + first];
        const __m128i same_or_idle = _mm_or_si128(_mm_cmpeq_epi32(instance, _mm_set1_epi32(int32_t(which))),
                                                  _mm_cmpeq_epi32(instance, none));
        if (_mm_movemask_ps(_mm_castsi128_ps(same_or_idle)) != 0xF) {
            for (int l = 0; l < 4; ++l)
                if (!(idle >> l & 1)) scalar(p + l);
            continue;
        }
        const glm::mat3& m = m_instances[which].normal_to_world;
        const __m128 vx = _mm_load_ps(pending.x + p), vy = _mm_load_ps(pending.y + p), vz = _mm_load_ps(pending.z + p);
        // glm's mat3 * vec3: row r is m[0][r] * x + m[1][r] * y + m[2][r] * z.
        auto times = [](const glm::mat3& a, int r, __m128 x, __m128 y, __m128 z) {
            return _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(a[0][r]), x), _mm_mul_ps(_mm_set1_ps(a[1][r]), y)),
                              _mm_mul_ps(_mm_set1_ps(a[2][r]), z));
        };
        // glm's dot: (x * x + y * y) + z * z.
        auto dot = [](__m128 x, __m128 y, __m128 z) {
            return _mm_add_ps(_mm_add_ps(_mm_mul_ps(x, x), _mm_mul_ps(y, y)), _mm_mul_ps(z, z));
        };
        __m128 nx = times(m, 0, vx, vy, vz), ny = times(m, 1, vx, vy, vz), nz = times(m, 2, vx, vy, vz);
        const __m128 len = _mm_sqrt_ps(dot(nx, ny, nz));
        // !(len > 1e-20) || !isfinite(len): the face normal, in write_normal.
        const __m128 usable = _mm_and_ps(_mm_cmpgt_ps(len, _mm_set1_ps(1e-20f)),
                                         _mm_cmplt_ps(len, _mm_set1_ps(std::numeric_limits<float>::infinity())));
        const __m128 inv_len = _mm_div_ps(_mm_set1_ps(1.0f), len);
        // Idle lanes' signs are stale, and their results unused.
        const __m128 sign = _mm_load_ps(reinterpret_cast<const float*>(pending.sign + p));
        nx = _mm_xor_ps(_mm_mul_ps(nx, inv_len), sign);
        ny = _mm_xor_ps(_mm_mul_ps(ny, inv_len), sign);
        nz = _mm_xor_ps(_mm_mul_ps(nz, inv_len), sign);
        // Lanes with nothing pending keep what the channel loop wrote.
        const __m128 lanes = _mm_castsi128_ps(_mm_andnot_si128(_mm_cmpeq_epi32(instance, none), _mm_set1_epi32(-1)));
        auto put = [&](float* plane, __m128 v) {
            const __m128 old = _mm_load_ps(plane + p);
            _mm_store_ps(plane + p, _mm_or_ps(_mm_and_ps(lanes, v), _mm_andnot_ps(lanes, old)));
        };
        if (o.n[0]) {
            put(o.n[0], nx);
            put(o.n[1], ny);
            put(o.n[2], nz);
        }
        if (o.nv[0]) {
            const __m128 cx = times(c, 0, nx, ny, nz), cy = times(c, 1, nx, ny, nz), cz = times(c, 2, nx, ny, nz);
            // glm's normalize: v * (1 / sqrt(dot(v, v))).
            const __m128 inv = _mm_div_ps(_mm_set1_ps(1.0f), _mm_sqrt_ps(dot(cx, cy, cz)));
            put(o.nv[0], _mm_mul_ps(cx, inv));
            put(o.nv[1], _mm_mul_ps(cy, inv));
            put(o.nv[2], _mm_mul_ps(cz, inv));
        }
        const int unusable = ~_mm_movemask_ps(usable) & ~idle & 0xF;
        for (int l = 0; l < 4; ++l)
            if (unusable >> l & 1) scalar(p + l);
    }
#else
    for (int p = 0; p < rows * kTileSize; ++p)
        if (pending.instance[p] != PendingNormals::kNone) scalar(p);
#endif
}

// The background of the tiles in row `tile_row` that no triangle reaches
// (most tiles of a frame showing one object), straight to the planes: a run
// of such tiles side by side is one span per pixel row and plane, which the
// memory system takes faster than a tile's 128-byte pieces.
void Rasterizer::fill_empty_tiles(int tile_row) {
    const size_t stride = size_t(m_options.width);
    const int y0 = tile_row * kTileSize, y1 = std::min(y0 + kTileSize, m_options.height) - 1;
    auto empty = [&](int tx) { return tile_is_empty(size_t(tile_row) * size_t(m_tiles_x) + size_t(tx)); };
    for (int tx = 0; tx < m_tiles_x;) {
        if (!empty(tx)) {
            ++tx;
            continue;
        }
        int end = tx + 1;
        while (end < m_tiles_x && empty(end)) ++end;
        const int x0 = tx * kTileSize, x1 = std::min(end * kTileSize, m_options.width);
        int k = 0;
        for_each_plane(m_out, [&](float* plane) {
            if (plane) {
                for (int y = y0; y <= y1; ++y)
                    fill_row(plane + size_t(y) * stride + size_t(x0), background_of(k), x1 - x0, m_avx512);
            }
            ++k;
        });
        tx = end;
    }
    end_streaming();
}

// A tile that some triangle reaches (fill_empty_tiles does the others).
template <bool kPerspective>
void Rasterizer::rasterize_tile(int tile, TileResult& result) {
    const int tx = tile % m_tiles_x, ty = tile / m_tiles_x;
    const int x0 = tx * kTileSize, y0 = ty * kTileSize;
    const int x1 = std::min(x0 + kTileSize, m_options.width) - 1, y1 = std::min(y0 + kTileSize, m_options.height) - 1;
    const size_t stride = size_t(m_options.width);
    TileVisibility vis;
    vis.clear();
    const bool want_normal = m_out.n[0] || m_out.nv[0];

    // The tile's triangles that reach a pixel of it, by the index the
    // visibility buffer holds. No nesting: a thread runs one tile at a time.
    static thread_local std::vector<const ScreenTriangle*> triangles;
    triangles.clear();
    // The one instance all of them are, if they are (TileConstants).
    uint32_t tile_instance = UINT32_MAX;
    bool mixed_instances = false;
    for (size_t r = m_range_start[tile]; r < m_range_start[tile + 1]; ++r) {
        const TileRange range = m_ranges[r];
        for (const ScreenTriangle* t = range.first; t != range.first + range.count; ++t) {
            const int bx0 = std::max(int(t->box[0]), x0), bx1 = std::min(int(t->box[2]), x1);
            const int by0 = std::max(int(t->box[1]), y0), by1 = std::min(int(t->box[3]), y1);
            if (bx0 > bx1 || by0 > by1) continue;
            const uint32_t index = uint32_t(triangles.size());
            triangles.push_back(t);
            if (t->instance != tile_instance) {
                mixed_instances = tile_instance != UINT32_MAX;
                tile_instance = t->instance;
            }
#if defined(__SSE2__)
            // The channels below read the corner normals of the visible
            // triangles in screen order, scattered over the mesh's array:
            // asked for now, they are in cache by then.
            if (want_normal) {
                if (const Vec3* normals = m_instances[t->instance].normals)
                    for (int c = 0; c < 3; ++c)
                        _mm_prefetch(reinterpret_cast<const char*>(normals + t->vertex[c]), _MM_HINT_T0);
            }
            if (t->small) {
#if defined(TOONKIT_HAVE_AVX512)
                if (m_avx512) {
                    cover_small_avx512<kPerspective>(*t, index, bx0, by0, bx1, by1, x0, y0, vis);
                    continue;
                }
#endif
                cover_small<kPerspective>(*t, index, bx0, by0, bx1, by1, x0, y0, vis);
                continue;
            }
#endif
            cover<kPerspective>(*t, index, bx0, by0, bx1, by1, x0, y0, vis);
        }
    }

    // The planes come with stale contents (see add_group_for_overwrite):
    // write_coverage writes Z, A, every background and the constant channels,
    // the loop below the rest at each covered pixel.
    TileChannels local;
    const Outputs o = local.view_of(m_out);
    const int rows = y1 - y0 + 1;
    TileConstants constant;
    constant.motion = !m_options.motion;
    if (tile_instance != UINT32_MAX && !mixed_instances) {
        const InstanceSetup& inst = m_instances[tile_instance];
        const Mesh& mesh = *inst.mesh;
        if (mesh.triangle_materials.empty()) {
            const uint32_t material = inst.instance->material;
            const Material& m = m_scene.materials[material];
            if (m.base_color_texture < 0) {
                const Vec3 color(m.base_color);
                constant.albedo = true;
                constant.albedo_value[0] = color.x;
                constant.albedo_value[1] = color.y;
                constant.albedo_value[2] = color.z;
            }
            constant.id = true;
            constant.id_value[0] = float(inst.instance->object_id);
            constant.id_value[1] = float(material_id(material));
        }
        constant.uv = mesh.uvs.size() != mesh.positions.size();
    }
    const CoveragePlanes coverage_planes_of_tile = coverage_planes(o, constant);
#if defined(TOONKIT_HAVE_AVX512)
    const TileCoverage coverage = m_avx512 ? write_coverage_avx512(vis, o, coverage_planes_of_tile, rows)
                                           : write_coverage_portable(vis, o, coverage_planes_of_tile, rows);
#else
    const TileCoverage coverage = write_coverage_portable(vis, o, coverage_planes_of_tile, rows);
#endif
    const bool write_uv = o.uv[0] && !constant.uv, write_albedo = o.albedo[0] && !constant.albedo;
    const bool write_id = o.id[0] && !constant.id;
    const bool want_motion = o.motion[0] && !constant.motion;
    PendingNormals pending;
    if (want_normal) pending.clear();
    for (int y = 0; y < rows; ++y) {
        for (uint32_t row = coverage.row_covered[y]; row != 0; row &= row - 1) {
            const int p = y * kTileSize + __builtin_ctz(row);
            const size_t out = size_t(p);
            const ScreenTriangle* t = triangles[vis.visible[p]];
            // Barycentrics with respect to the mesh triangle's own corners.
            const float s1 = vis.u1[p], s2 = vis.u2[p], s0 = 1.0f - s1 - s2;
            Vec3 bary;
            if (t->corners >= 0) {
                const std::array<Vec3, 3>& c = m_corners[size_t(t->corners)];
                bary = s0 * c[0] + s1 * c[1] + s2 * c[2];
            } else {
                // Selected in integer registers: GCC makes the ternary a
                // branch, and whether a triangle's corners are swapped is a
                // coin toss the predictor loses.
                const uint32_t swap = 0u - uint32_t(t->swapped);
                const uint32_t u1 = std::bit_cast<uint32_t>(s1), u2 = std::bit_cast<uint32_t>(s2);
                bary = Vec3(s0, std::bit_cast<float>((u1 & ~swap) | (u2 & swap)),
                            std::bit_cast<float>((u2 & ~swap) | (u1 & swap)));
            }
            const InstanceSetup& inst = m_instances[t->instance];
            const Mesh& mesh = *inst.mesh;
            const uint32_t* idx = t->vertex;
            if (want_normal) {
                if (const Vec3* normals = inst.normals) {
                    // Interpolated here, where the triangle is at hand; the
                    // rest, several pixels at a time in finish_normals.
                    const Vec3 m = bary.x * normals[idx[0]] + bary.y * normals[idx[1]] + bary.z * normals[idx[2]];
                    pending.x[p] = m.x;
                    pending.y[p] = m.y;
                    pending.z[p] = m.z;
                    pending.instance[p] = t->instance;
                    pending.sign[p] = t->flip ? 0x80000000u : 0u;
                } else {
                    write_normal(inst, *t, nullptr, o, out);
                }
            }
            if (want_motion) write_motion(*t, bary, o, out);
            if (!write_uv && !write_albedo && !write_id) continue;
            const uint32_t material = material_of(inst, t->triangle);
            Vec2 uv(0.0f);
            const bool has_uv = mesh.uvs.size() == mesh.positions.size();
            if (has_uv && (write_uv || write_albedo))
                uv = bary.x * mesh.uvs[idx[0]] + bary.y * mesh.uvs[idx[1]] + bary.z * mesh.uvs[idx[2]];
            // A NaN or infinite UV in the mesh must not reach the G-buffer
            // (or the EXR); the texture lookup reads it as 0 too.
            if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) uv = Vec2(0.0f);
            if (write_uv) {
                o.uv[0][out] = uv.x;
                o.uv[1][out] = uv.y;
            }
            if (write_albedo) {
                const Material& m = m_scene.materials[material];
                Vec3 color(m.base_color);
                if (m.base_color_texture >= 0) color *= Vec3(m_scene.textures[size_t(m.base_color_texture)].sample(uv));
                o.albedo[0][out] = color.x;
                o.albedo[1][out] = color.y;
                o.albedo[2][out] = color.z;
            }
            if (write_id) {
                o.id[0][out] = float(inst.instance->object_id);
                o.id[1][out] = float(material_id(material));
            }
        }
    }
    if (want_normal) {
#if defined(TOONKIT_HAVE_AVX512)
        if (m_avx512)
            finish_normals_avx512(pending, vis, triangles.data(), o, y1 - y0 + 1);
        else
#endif
            finish_normals(pending, vis, triangles.data(), o, y1 - y0 + 1);
    }
    int k = 0;
    for_each_plane(m_out, [&](float* plane) {
        if (plane) {
            for (int y = y0; y <= y1; ++y)
                store_row(plane + size_t(y) * stride + size_t(x0), local.values[k] + (y - y0) * kTileSize, x1 - x0 + 1,
                          m_avx512);
        }
        ++k;
    });
    end_streaming();
    result.covered = coverage.covered;
    result.z_min = coverage.z_min;
    result.z_max = coverage.z_max;
}

template void Rasterizer::rasterize_tile<true>(int tile, TileResult& result);
template void Rasterizer::rasterize_tile<false>(int tile, TileResult& result);

}  // namespace toonkit::raster_internal

// tiles_avx512.cpp: the tile pass's AVX-512 kernels (the planes' stores,
// write_coverage, cover_small, finish_normals), compiled for it function by
// function and used where the processor has it; the same bits as the
// portable code (tiles.cpp, raster/coverage.h).
#include "raster/coverage.h"
#include "raster/tile.h"

#if defined(TOONKIT_HAVE_AVX512)

namespace toonkit::raster_internal {

TOONKIT_AVX512_WARNINGS_BEGIN

// store_row and fill_row a cache line per store where the row is 64-byte
// aligned (every tile's row is: tiles are 128 bytes wide, planes and their
// rows 64-byte aligned), so a streaming store never leaves a line half written.
TOONKIT_AVX512 void store_row_avx512(float* dst, const float* src, int n) {
    int i = 0;
    for (; i < n && (reinterpret_cast<uintptr_t>(dst + i) & 63) != 0; ++i) dst[i] = src[i];
    for (; i + 16 <= n; i += 16) _mm512_stream_ps(dst + i, _mm512_loadu_ps(src + i));
    for (; i < n; ++i) dst[i] = src[i];
}
TOONKIT_AVX512 void fill_row_avx512(float* dst, float value, int n) {
    int i = 0;
    for (; i < n && (reinterpret_cast<uintptr_t>(dst + i) & 63) != 0; ++i) dst[i] = value;
    const __m512 v = _mm512_set1_ps(value);
    for (; i + 16 <= n; i += 16) _mm512_stream_ps(dst + i, v);
    for (; i < n; ++i) dst[i] = value;
}

// write_coverage_portable sixteen pixels at a time (minimum and maximum are
// exact, so the same results).
TOONKIT_AVX512 TileCoverage write_coverage_avx512(const TileVisibility& vis, const Outputs& o, const CoveragePlanes& c,
                                                   int rows) {
    static_assert(kTileSize % 16 == 0, "a row of a tile is whole registers");
    TileCoverage cov;
    const __m512i none = _mm512_set1_epi32(int32_t(TileVisibility::kNone));
    const __m512 one = _mm512_set1_ps(1.0f), background = _mm512_set1_ps(kPlaneBackground);
    __m512 z_min = _mm512_set1_ps(cov.z_min), z_max = _mm512_set1_ps(cov.z_max);
    for (int y = 0; y < rows; ++y) {
        uint32_t covered = 0;
        for (int x = 0; x < kTileSize; x += 16) {
            const int p = y * kTileSize + x;
            const __mmask16 is_covered =
                _mm512_cmpneq_epi32_mask(_mm512_loadu_si512(vis.visible + p), none);
            const __m512 depth = _mm512_loadu_ps(vis.depth + p);
            _mm512_storeu_ps(o.z + p, depth);
            _mm512_storeu_ps(o.a + p, _mm512_mask_mov_ps(background, is_covered, one));
            z_min = _mm512_mask_min_ps(z_min, is_covered, z_min, depth);
            z_max = _mm512_mask_max_ps(z_max, is_covered, z_max, depth);
            for (int k = 0; k < c.count; ++k) {
                if (c.constant[k])
                    _mm512_storeu_ps(c.plane[k] + p,
                                     _mm512_mask_mov_ps(background, is_covered, _mm512_set1_ps(c.value[k])));
                else
                    _mm512_mask_storeu_ps(c.plane[k] + p, __mmask16(~is_covered), background);
            }
            covered |= uint32_t(is_covered) << x;
        }
        cov.row_covered[y] = covered;
        cov.covered += size_t(__builtin_popcount(covered));
    }
    cov.z_min = _mm512_reduce_min_ps(z_min);
    cov.z_max = _mm512_reduce_max_ps(z_max);
    return cov;
}

// cover_small in blocks of four by four pixels, the sixteen lanes of an
// AVX-512 register (lane 4 r + c: pixel (x + c, y + r) of the block at x, y),
// without a branch inside a block: lanes outside the box or the triangle are
// masked, and the masked loads and stores do not touch them. Most triangles
// of a dense mesh have a box of at most four by four, one block, which
// AVX-512 quads of two by two (cover_small's walk) and SSE's quads take
// longer over. PixelInterpolation's operations in its order, so the same
// bits as cover and cover_small.
template <bool kPerspective>
TOONKIT_AVX512 void cover_small_avx512(const ScreenTriangle& t, uint32_t index, int bx0, int by0, int bx1, int by1,
                                       int x0, int y0, TileVisibility& vis) {
    const PixelInterpolation<kPerspective> interpolate(t);
    // EdgeFunctions' values, steps and biases, the three edges in lanes 0-2
    // of one register (lane 3 is unused): in 32 bits, as they fit (kSmallSpan),
    // they are the same numbers.
    const __m128i xs = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t.x));  // x0 x1 x2 (y0)
    const __m128i ys = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t.y));  // y0 y1 y2 (zw0)
    // Edge e runs from corner a = e + 1 to corner c = e + 2 (mod 3).
    const __m128i xa = _mm_shuffle_epi32(xs, _MM_SHUFFLE(3, 0, 2, 1));
    const __m128i ya = _mm_shuffle_epi32(ys, _MM_SHUFFLE(3, 0, 2, 1));
    const __m128i xc = _mm_shuffle_epi32(xs, _MM_SHUFFLE(3, 1, 0, 2));
    const __m128i yc = _mm_shuffle_epi32(ys, _MM_SHUFFLE(3, 1, 0, 2));
    const __m128i dx = _mm_sub_epi32(xc, xa), dy = _mm_sub_epi32(yc, ya);
    const __m128i zero4 = _mm_setzero_si128();
    const __m128i top_left =
        _mm_or_si128(_mm_cmplt_epi32(dy, zero4), _mm_and_si128(_mm_cmpeq_epi32(dy, zero4), _mm_cmpgt_epi32(dx, zero4)));
    const __m128i bias3 = _mm_andnot_si128(top_left, _mm_set1_epi32(1));
    const __m128i cx = _mm_set1_epi32(int32_t(bx0 * kSubpixel + kHalfSubpixel));
    const __m128i cy = _mm_set1_epi32(int32_t(by0 * kSubpixel + kHalfSubpixel));
    const __m128i value3 = _mm_sub_epi32(
        _mm_sub_epi32(_mm_mullo_epi32(dx, _mm_sub_epi32(cy, ya)), _mm_mullo_epi32(dy, _mm_sub_epi32(cx, xa))), bias3);
    const __m128i step_x3 = _mm_slli_epi32(_mm_sub_epi32(zero4, dy), kSubpixelBits);
    const __m128i step_y3 = _mm_slli_epi32(dx, kSubpixelBits);
    const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    const __m512i column = _mm512_and_si512(lane, _mm512_set1_epi32(3)), row = _mm512_srli_epi32(lane, 2);
    __m512i block_row[3], step4_x[3], step4_y[3], bias[3];
    for (int e = 0; e < 3; ++e) {
        auto broadcast = [e](__m128i v) TOONKIT_AVX512 {
            return _mm512_permutexvar_epi32(_mm512_set1_epi32(e), _mm512_castsi128_si512(v));
        };
        const __m512i sx = broadcast(step_x3), sy = broadcast(step_y3);
        block_row[e] = _mm512_add_epi32(broadcast(value3),
                                        _mm512_add_epi32(_mm512_mullo_epi32(column, sx), _mm512_mullo_epi32(row, sy)));
        step4_x[e] = _mm512_slli_epi32(sx, 2);
        step4_y[e] = _mm512_slli_epi32(sy, 2);
        bias[e] = broadcast(bias3);
    }
    const __m512d w0 = _mm512_set1_pd(interpolate.zw0), w1 = _mm512_set1_pd(interpolate.zw1),
                  w2 = _mm512_set1_pd(interpolate.zw2);
    const __m512d area = _mm512_set1_pd(interpolate.area), inv_area = _mm512_set1_pd(interpolate.inv_area);
    const __m128 index4 = _mm_castsi128_ps(_mm_set1_epi32(int32_t(index)));
    // The block at (x, y), `rows` rows of the box from y, its edge functions e.
    auto block = [&](int x, int y, const __m512i* e, int rows) TOONKIT_AVX512 __attribute__((always_inline)) {
        const __mmask16 in_box = _mm512_cmplt_epi32_mask(row, _mm512_set1_epi32(rows)) &
                                 _mm512_cmple_epi32_mask(column, _mm512_set1_epi32(bx1 - x));
        const __mmask16 inside =
            in_box & _mm512_cmpge_epi32_mask(_mm512_or_si512(_mm512_or_si512(e[0], e[1]), e[2]), _mm512_setzero_si512());
        // Lanes 8-15 are rows 2 and 3: a block of one or two rows needs half the divisions.
        const int halves = rows <= 2 ? 1 : 2;
        __m256 zf[2], b1f[2], b2f[2];
        for (int half = 0; half < halves; ++half) {
            auto to_double = [&](__m512i v) TOONKIT_AVX512 {
                return _mm512_cvtepi32_pd(half == 0 ? _mm512_castsi512_si256(v) : _mm512_extracti64x4_epi64(v, 1));
            };
            const __m512d l0 = to_double(_mm512_add_epi32(e[0], bias[0]));
            const __m512d l1 = to_double(_mm512_add_epi32(e[1], bias[1]));
            const __m512d l2 = to_double(_mm512_add_epi32(e[2], bias[2]));
            __m512d z, b1, b2;
            if constexpr (kPerspective) {
                const __m512d q0 = _mm512_mul_pd(l0, w0), q1 = _mm512_mul_pd(l1, w1), q2 = _mm512_mul_pd(l2, w2);
                const __m512d s = _mm512_div_pd(_mm512_set1_pd(1.0), _mm512_add_pd(_mm512_add_pd(q0, q1), q2));
                z = _mm512_mul_pd(area, s);
                b1 = _mm512_mul_pd(q1, s);
                b2 = _mm512_mul_pd(q2, s);
            } else {
                z = _mm512_mul_pd(
                    _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(l0, w0), _mm512_mul_pd(l1, w1)), _mm512_mul_pd(l2, w2)),
                    inv_area);
                b1 = _mm512_mul_pd(l1, inv_area);
                b2 = _mm512_mul_pd(l2, inv_area);
            }
            zf[half] = _mm512_cvtpd_ps(z);
            b1f[half] = _mm512_cvtpd_ps(b1);
            b2f[half] = _mm512_cvtpd_ps(b2);
        }
        const int first = (y - y0) * kTileSize + (x - x0);
        for (int r = 0; r < 2 * halves; ++r) {
            const __mmask8 covered = __mmask8((inside >> (4 * r)) & 0xF);
            const int p = first + r * kTileSize;
            auto row_of = [&](const __m256* v) TOONKIT_AVX512 {
                return r % 2 == 0 ? _mm256_castps256_ps128(v[r / 2]) : _mm256_extractf128_ps(v[r / 2], 1);
            };
            const __m128 z = row_of(zf);
            // Strict: the first triangle submitted wins a tie.
            const __mmask8 nearer =
                _mm_mask_cmp_ps_mask(covered, z, _mm_maskz_loadu_ps(covered, vis.depth + p), _CMP_LT_OQ);
            _mm_mask_storeu_ps(vis.depth + p, nearer, z);
            _mm_mask_storeu_ps(vis.u1 + p, nearer, row_of(b1f));
            _mm_mask_storeu_ps(vis.u2 + p, nearer, row_of(b2f));
            _mm_mask_storeu_ps(reinterpret_cast<float*>(vis.visible + p), nearer, index4);
        }
    };
    // One block, the common case, without the loops' branches.
    if (bx1 - bx0 < 4 && by1 - by0 < 4) {
        block(bx0, by0, block_row, by1 - by0 + 1);
        return;
    }
    for (int y = by0; y <= by1; y += 4) {
        __m512i e[3] = {block_row[0], block_row[1], block_row[2]};
        for (int x = bx0; x <= bx1; x += 4) {
            block(x, y, e, std::min(by1 - y, 3) + 1);
            for (int k = 0; k < 3; ++k) e[k] = _mm512_add_epi32(e[k], step4_x[k]);
        }
        for (int k = 0; k < 3; ++k) block_row[k] = _mm512_add_epi32(block_row[k], step4_y[k]);
    }
}

template void cover_small_avx512<true>(const ScreenTriangle& t, uint32_t index, int bx0, int by0, int bx1, int by1,
                                       int x0, int y0, TileVisibility& vis);
template void cover_small_avx512<false>(const ScreenTriangle& t, uint32_t index, int bx0, int by0, int bx1, int by1,
                                        int x0, int y0, TileVisibility& vis);

// finish_normals sixteen pixels at a time where they belong to one instance,
// with its operations in its order, so the same bits.
TOONKIT_AVX512 void Rasterizer::finish_normals_avx512(const PendingNormals& pending, const TileVisibility& vis,
                                                      const ScreenTriangle* const* triangles, const Outputs& o,
                                                      int rows) const {
    auto scalar = [&](int p) {
        const ScreenTriangle& t = *triangles[vis.visible[p]];
        const Vec3 m(pending.x[p], pending.y[p], pending.z[p]);
        write_normal(m_instances[t.instance], t, &m, o, size_t(p));
    };
    auto times = [&](const glm::mat3& a, int r, __m512 x, __m512 y, __m512 z) TOONKIT_AVX512 {
        return _mm512_add_ps(
            _mm512_add_ps(_mm512_mul_ps(_mm512_set1_ps(a[0][r]), x), _mm512_mul_ps(_mm512_set1_ps(a[1][r]), y)),
            _mm512_mul_ps(_mm512_set1_ps(a[2][r]), z));
    };
    auto dot = [&](__m512 x, __m512 y, __m512 z) TOONKIT_AVX512 {
        return _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(x, x), _mm512_mul_ps(y, y)), _mm512_mul_ps(z, z));
    };
    const __m512i none = _mm512_set1_epi32(int32_t(PendingNormals::kNone));
    const __m512 one = _mm512_set1_ps(1.0f);
    const glm::mat3& c = m_camera.camera_normal();
    static_assert(kTileSize % 16 == 0, "a tile's row is whole groups of sixteen");
    for (int p = 0; p < rows * kTileSize; p += 16) {
        const __m512i instance = _mm512_loadu_si512(pending.instance + p);
        const __mmask16 lanes = __mmask16(~_mm512_cmpeq_epi32_mask(instance, none));  // something pending
        if (lanes == 0) continue;
        const uint32_t which = pending.instance[p + __builtin_ctz(lanes)];
        if ((_mm512_cmpeq_epi32_mask(instance, _mm512_set1_epi32(int32_t(which))) & lanes) != lanes) {
            for (unsigned rest = lanes; rest != 0; rest &= rest - 1) scalar(p + __builtin_ctz(rest));
            continue;
        }
        const glm::mat3& m = m_instances[which].normal_to_world;
        const __m512 vx = _mm512_loadu_ps(pending.x + p), vy = _mm512_loadu_ps(pending.y + p),
                     vz = _mm512_loadu_ps(pending.z + p);
        __m512 nx = times(m, 0, vx, vy, vz), ny = times(m, 1, vx, vy, vz), nz = times(m, 2, vx, vy, vz);
        const __m512 len = _mm512_sqrt_ps(dot(nx, ny, nz));
        const __mmask16 usable =
            _mm512_cmp_ps_mask(len, _mm512_set1_ps(1e-20f), _CMP_GT_OQ) &
            _mm512_cmp_ps_mask(len, _mm512_set1_ps(std::numeric_limits<float>::infinity()), _CMP_LT_OQ);
        const __m512 inv_len = _mm512_div_ps(one, len);
        const __m512 sign = _mm512_loadu_ps(reinterpret_cast<const float*>(pending.sign + p));
        nx = _mm512_xor_ps(_mm512_mul_ps(nx, inv_len), sign);
        ny = _mm512_xor_ps(_mm512_mul_ps(ny, inv_len), sign);
        nz = _mm512_xor_ps(_mm512_mul_ps(nz, inv_len), sign);
        if (o.n[0]) {
            _mm512_mask_storeu_ps(o.n[0] + p, lanes, nx);
            _mm512_mask_storeu_ps(o.n[1] + p, lanes, ny);
            _mm512_mask_storeu_ps(o.n[2] + p, lanes, nz);
        }
        if (o.nv[0]) {
            const __m512 cx = times(c, 0, nx, ny, nz), cy = times(c, 1, nx, ny, nz), cz = times(c, 2, nx, ny, nz);
            const __m512 inv = _mm512_div_ps(one, _mm512_sqrt_ps(dot(cx, cy, cz)));
            _mm512_mask_storeu_ps(o.nv[0] + p, lanes, _mm512_mul_ps(cx, inv));
            _mm512_mask_storeu_ps(o.nv[1] + p, lanes, _mm512_mul_ps(cy, inv));
            _mm512_mask_storeu_ps(o.nv[2] + p, lanes, _mm512_mul_ps(cz, inv));
        }
        for (unsigned rest = lanes & ~usable; rest != 0; rest &= rest - 1) scalar(p + __builtin_ctz(rest));
    }
}

TOONKIT_AVX512_WARNINGS_END
}  // namespace toonkit::raster_internal

#endif

// raster/coverage.h: a triangle's coverage and depth in a tile's visibility
// buffer: edge functions, the perspective-correct interpolation, and the
// walks over a triangle's pixels (one by one, in SSE quads, in AVX-512
// blocks), which give the same bits. Inline: the tile pass calls them for
// every triangle.
#pragma once

#include "raster/tile.h"

#pragma GCC visibility push(hidden)

namespace toonkit::raster_internal {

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

// Depth and barycentrics at a covered pixel centre from its edge functions
// l_i (bias added back); kept in one place so that cover and cover_small
// (which does the same operations, in the same order, two pixels a lane
// pair) give the same bits.
template <bool kPerspective>
struct PixelInterpolation {
    double area, inv_area, zw0, zw1, zw2;

    explicit PixelInterpolation(const ScreenTriangle& t)
        : area(double(int64_t(t.x[1] - t.x[0]) * (t.y[2] - t.y[0]) - int64_t(t.y[1] - t.y[0]) * (t.x[2] - t.x[0]))),
          inv_area(1.0 / area), zw0(t.zw[0]), zw1(t.zw[1]), zw2(t.zw[2]) {}

    void at(double l0, double l1, double l2, double& z, double& b1, double& b2) const {
        if constexpr (kPerspective) {
            // 1/Z is affine in screen space; the corner weights l_i / w_i
            // give the perspective-correct barycentrics.
            const double q0 = l0 * zw0, q1 = l1 * zw1, q2 = l2 * zw2;
            const double s = 1.0 / (q0 + q1 + q2);
            z = area * s;
            b1 = q1 * s;
            b2 = q2 * s;
        } else {
            z = (l0 * zw0 + l1 * zw1 + l2 * zw2) * inv_area;
            b1 = l1 * inv_area;
            b2 = l2 * inv_area;
        }
    }
#if defined(__SSE2__)
    void at(__m128d l0, __m128d l1, __m128d l2, __m128d& z, __m128d& b1, __m128d& b2) const {
        const __m128d w0 = _mm_set1_pd(zw0), w1 = _mm_set1_pd(zw1), w2 = _mm_set1_pd(zw2);
        if constexpr (kPerspective) {
            const __m128d q0 = _mm_mul_pd(l0, w0), q1 = _mm_mul_pd(l1, w1), q2 = _mm_mul_pd(l2, w2);
            const __m128d s = _mm_div_pd(_mm_set1_pd(1.0), _mm_add_pd(_mm_add_pd(q0, q1), q2));
            z = _mm_mul_pd(_mm_set1_pd(area), s);
            b1 = _mm_mul_pd(q1, s);
            b2 = _mm_mul_pd(q2, s);
        } else {
            const __m128d ia = _mm_set1_pd(inv_area);
            z = _mm_mul_pd(_mm_add_pd(_mm_add_pd(_mm_mul_pd(l0, w0), _mm_mul_pd(l1, w1)), _mm_mul_pd(l2, w2)), ia);
            b1 = _mm_mul_pd(l1, ia);
            b2 = _mm_mul_pd(l2, ia);
        }
    }
#endif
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

#if defined(TOONKIT_HAVE_AVX512)
// cover_small in AVX-512 blocks of four by four pixels (tiles_avx512.cpp).
template <bool kPerspective>
TOONKIT_AVX512 void cover_small_avx512(const ScreenTriangle& t, uint32_t index, int bx0, int by0, int bx1, int by1,
                                       int x0, int y0, TileVisibility& vis);
#endif

}  // namespace toonkit::raster_internal

#pragma GCC visibility pop

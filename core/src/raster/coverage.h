// raster/coverage.h: the depth and perspective-correct barycentrics at a
// covered pixel, which every walk over a triangle's pixels computes alike
// (cover and cover_small in tiles.cpp, cover_small_avx512 in
// tiles_avx512.cpp), so that all give the same bits.
#pragma once

#include "raster/tile.h"

#pragma GCC visibility push(hidden)

namespace toonkit::raster_internal {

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

#if defined(TOONKIT_HAVE_AVX512)
// cover_small in AVX-512 blocks of four by four pixels (tiles_avx512.cpp).
template <bool kPerspective>
TOONKIT_AVX512 void cover_small_avx512(const ScreenTriangle& t, uint32_t index, int bx0, int by0, int bx1, int by1,
                                       int x0, int y0, TileVisibility& vis);
#endif

}  // namespace toonkit::raster_internal

#pragma GCC visibility pop

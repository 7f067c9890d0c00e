// setup_avx512.cpp: the vertex and setup passes' AVX-512 kernels
// (transform_8, filter_16), compiled for it function by function and used
// where the processor has it; the same results as the portable code
// (setup.cpp).
#include "raster/rasterizer.h"

#include <cstddef>
#include <utility>

#if defined(TOONKIT_HAVE_AVX512)

namespace toonkit::raster_internal {

TOONKIT_AVX512_WARNINGS_BEGIN

// Setup's first tests for 16 triangles at once, triangles [first, first + 16)
// of a run whose double-sidedness is the instance's. The triangles these
// tests drop, and those they count as culled (back faces) or outside (the
// frustum's reject bits), are those setup_triangles' own tests drop and
// count. Returns the others (bit k: triangle first + k), which
// setup_triangles then sets up one by one in order: in the low 16 bits those
// that pass (about half of a closed mesh's), which go to add_triangle and its
// tests; in the high 16 those that need clipping, or the whole block when an
// index is out of range, which go through every test again. So a test here
// that let a triangle through would cost time, never change the output.
// Whether a small triangle faces the camera, and whether its box holds a
// pixel centre, are coin tosses the branch predictor loses; here they are
// lanes of a mask.
TOONKIT_AVX512 uint32_t filter_16(const SetupRun& run, uint32_t first, size_t& culled, size_t& outside) {
    const __m512i* in = reinterpret_cast<const __m512i*>(run.indices + size_t(first) * 3);
    const __m512i a = _mm512_loadu_si512(in), b = _mm512_loadu_si512(in + 1), c = _mm512_loadu_si512(in + 2);
    // Corner k of lane i is index 3i + k of the 48 in a, b, c.
    // Lanes whose element is in a or b come from permutex2var (0-15: a,
    // 16-31: b), the others (3i + k >= 32) from c.
    __m512i idx[3];
    for (int k = 0; k < 3; ++k) {
        const __m512i at =
            _mm512_add_epi32(_mm512_mullo_epi32(_mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                                _mm512_set1_epi32(3)),
                             _mm512_set1_epi32(k));
        const __m512i ab = _mm512_permutex2var_epi32(a, at, b);
        const __mmask16 from_c = _mm512_cmpge_epi32_mask(at, _mm512_set1_epi32(32));
        idx[k] = _mm512_mask_permutexvar_epi32(ab, from_c, _mm512_sub_epi32(at, _mm512_set1_epi32(32)), c);
    }
    // A block with an index out of range (never, after finalize_mesh) goes
    // to the scalar code whole.
    const __m512i n = _mm512_set1_epi32(int32_t(uint32_t(std::min<size_t>(run.vertex_count, UINT32_MAX))));
    if ((_mm512_cmplt_epu32_mask(idx[0], n) & _mm512_cmplt_epu32_mask(idx[1], n) &
         _mm512_cmplt_epu32_mask(idx[2], n)) != 0xFFFF)
        return 0xFFFFu << 16;
    // The corners' (fx, fy, zw, code), four vertices to a register (one per
    // 128-bit lane), then transposed: lane i of fx[k] is triangle first + i's
    // corner k. Loads and shuffles rather than gathers, which were slower
    // than the scalar code (docs/performance.md, "Rasterizer").
    static_assert(sizeof(ClipVertex) == 16 && offsetof(ClipVertex, fy) == 4 && offsetof(ClipVertex, code) == 12);
    const uint32_t* tri = run.indices + size_t(first) * 3;
    const __m128i* vertices = reinterpret_cast<const __m128i*>(run.vertices);
    __m512i fx[3], fy[3], code[3];
    for (int k = 0; k < 3; ++k) {
        __m512i q[4];  // q[r]: the corners of lanes r, r + 4, r + 8, r + 12
        for (int r = 0; r < 4; ++r) {
            const __m512i v = _mm512_castsi128_si512(_mm_loadu_si128(vertices + tri[3 * r + k]));
            const __m512i v1 = _mm512_inserti32x4(v, _mm_loadu_si128(vertices + tri[3 * (r + 4) + k]), 1);
            const __m512i v2 = _mm512_inserti32x4(v1, _mm_loadu_si128(vertices + tri[3 * (r + 8) + k]), 2);
            q[r] = _mm512_inserti32x4(v2, _mm_loadu_si128(vertices + tri[3 * (r + 12) + k]), 3);
        }
        // 4x4 transposes within each 128-bit lane.
        const __m512i t0 = _mm512_unpacklo_epi32(q[0], q[1]), t1 = _mm512_unpacklo_epi32(q[2], q[3]);
        const __m512i t2 = _mm512_unpackhi_epi32(q[0], q[1]), t3 = _mm512_unpackhi_epi32(q[2], q[3]);
        fx[k] = _mm512_unpacklo_epi64(t0, t1);
        fy[k] = _mm512_unpackhi_epi64(t0, t1);
        code[k] = _mm512_unpackhi_epi64(t2, t3);
    }
    const __m512i any = _mm512_or_si512(_mm512_or_si512(code[0], code[1]), code[2]);
    const __m512i all = _mm512_and_si512(_mm512_and_si512(code[0], code[1]), code[2]);
    const __mmask16 invalid = _mm512_test_epi32_mask(any, _mm512_set1_epi32(int32_t(kOutInvalid)));
    const __mmask16 rejected = _mm512_test_epi32_mask(all, _mm512_set1_epi32(int32_t(kRejectMask)));
    const __mmask16 clip = _mm512_test_epi32_mask(any, _mm512_set1_epi32(int32_t(kClipMask)));
    const __mmask16 is_outside = ~invalid & rejected;
    const __mmask16 unclipped = ~invalid & ~rejected & ~clip;  // add_triangle's cases

    // Twice the signed area in 64 bits, as add_triangle computes it, eight lanes at a time.
    const __m512i dx1 = _mm512_sub_epi32(fx[1], fx[0]), dy2 = _mm512_sub_epi32(fy[2], fy[0]);
    const __m512i dy1 = _mm512_sub_epi32(fy[1], fy[0]), dx2 = _mm512_sub_epi32(fx[2], fx[0]);
    const __m512i zero = _mm512_setzero_si512();
    const __m512i dx1_lo = _mm512_cvtepi32_epi64(_mm512_castsi512_si256(dx1)),
                  dx1_hi = _mm512_cvtepi32_epi64(_mm512_extracti64x4_epi64(dx1, 1));
    const __m512i dy2_lo = _mm512_cvtepi32_epi64(_mm512_castsi512_si256(dy2)),
                  dy2_hi = _mm512_cvtepi32_epi64(_mm512_extracti64x4_epi64(dy2, 1));
    const __m512i dy1_lo = _mm512_cvtepi32_epi64(_mm512_castsi512_si256(dy1)),
                  dy1_hi = _mm512_cvtepi32_epi64(_mm512_extracti64x4_epi64(dy1, 1));
    const __m512i dx2_lo = _mm512_cvtepi32_epi64(_mm512_castsi512_si256(dx2)),
                  dx2_hi = _mm512_cvtepi32_epi64(_mm512_extracti64x4_epi64(dx2, 1));
    const __m512i area_lo = _mm512_sub_epi64(_mm512_mul_epi32(dx1_lo, dy2_lo), _mm512_mul_epi32(dy1_lo, dx2_lo));
    const __m512i area_hi = _mm512_sub_epi64(_mm512_mul_epi32(dx1_hi, dy2_hi), _mm512_mul_epi32(dy1_hi, dx2_hi));
    const __mmask16 zero_area =
        _mm512_kunpackb(_mm512_cmpeq_epi64_mask(area_hi, zero), _mm512_cmpeq_epi64_mask(area_lo, zero));
    const __mmask16 negative =
        _mm512_kunpackb(_mm512_cmplt_epi64_mask(area_hi, zero), _mm512_cmplt_epi64_mask(area_lo, zero));
    const __mmask16 front = run.mirrored ? __mmask16(~negative) : negative;
    const __mmask16 back_culled = run.instance_double_sided ? __mmask16(0) : __mmask16(unclipped & ~zero_area & ~front);

    // pixel_box, and its two tests.
    const __m512i min_x = _mm512_min_epi32(_mm512_min_epi32(fx[0], fx[1]), fx[2]);
    const __m512i max_x = _mm512_max_epi32(_mm512_max_epi32(fx[0], fx[1]), fx[2]);
    const __m512i min_y = _mm512_min_epi32(_mm512_min_epi32(fy[0], fy[1]), fy[2]);
    const __m512i max_y = _mm512_max_epi32(_mm512_max_epi32(fy[0], fy[1]), fy[2]);
    const __m512i up = _mm512_set1_epi32(int32_t(kSubpixel - 1 - kHalfSubpixel)),
                  down = _mm512_set1_epi32(int32_t(kHalfSubpixel));
    const __m512i x0 = _mm512_srai_epi32(_mm512_add_epi32(min_x, up), kSubpixelBits);
    const __m512i y0 = _mm512_srai_epi32(_mm512_add_epi32(min_y, up), kSubpixelBits);
    const __m512i x1 = _mm512_srai_epi32(_mm512_sub_epi32(max_x, down), kSubpixelBits);
    const __m512i y1 = _mm512_srai_epi32(_mm512_sub_epi32(max_y, down), kSubpixelBits);
    const __mmask16 empty = _mm512_cmpgt_epi32_mask(x0, x1) | _mm512_cmpgt_epi32_mask(y0, y1);
    const __mmask16 off_image = _mm512_cmplt_epi32_mask(x1, zero) | _mm512_cmplt_epi32_mask(y1, zero) |
                                _mm512_cmpge_epi32_mask(x0, _mm512_set1_epi32(run.width)) |
                                _mm512_cmpge_epi32_mask(y0, _mm512_set1_epi32(run.height));
    const __mmask16 kept = unclipped & ~zero_area & ~back_culled & ~empty & ~off_image;

    culled += size_t(_mm_popcnt_u32(back_culled));
    outside += size_t(_mm_popcnt_u32(is_outside));
    return uint32_t(kept) | uint32_t(__mmask16(~invalid & ~rejected & clip)) << 16;
}

// The vertex pass for 8 vertices (positions[0..8) to out[0..8)), with the
// operations of clip_position and Rasterizer::clip_vertex in their order, so
// the same bits: glm's mat4 * vec4 is (m[0] x + m[1] y) + (m[2] z + m[3] 1),
// and m[3] * 1 is m[3].
TOONKIT_AVX512 void transform_8(const VertexTransform& t, const Vec3* positions, ClipVertex* out) {
    static_assert(sizeof(Vec3) == 12 && sizeof(ClipVertex) == 16 && offsetof(ClipVertex, zw) == 8);
    const float* f = reinterpret_cast<const float*>(positions);
    const __m512 lo = _mm512_loadu_ps(f), hi = _mm512_castps256_ps512(_mm256_loadu_ps(f + 16));
    const __m512i every_third = _mm512_setr_epi32(0, 3, 6, 9, 12, 15, 18, 21, 0, 0, 0, 0, 0, 0, 0, 0);
    auto coordinate = [&](int k) TOONKIT_AVX512 {
        const __m512 v = _mm512_permutex2var_ps(lo, _mm512_add_epi32(every_third, _mm512_set1_epi32(k)), hi);
        return _mm512_cvtps_pd(_mm512_castps512_ps256(v));
    };
    const __m512d x = coordinate(0), y = coordinate(1), z = coordinate(2);
    const DMat4& m = t.object_to_camera;
    auto row = [&](int r) TOONKIT_AVX512 {
        const __m512d a =
            _mm512_add_pd(_mm512_mul_pd(_mm512_set1_pd(m[0][r]), x), _mm512_mul_pd(_mm512_set1_pd(m[1][r]), y));
        const __m512d b = _mm512_add_pd(_mm512_mul_pd(_mm512_set1_pd(m[2][r]), z), _mm512_set1_pd(m[3][r]));
        return _mm512_add_pd(a, b);
    };
    // CameraProjection::clip.
    const __m512d px = _mm512_mul_pd(_mm512_set1_pd(t.sx), row(0)), py = _mm512_mul_pd(_mm512_set1_pd(t.sy), row(1));
    const __m512d pz = _mm512_sub_pd(_mm512_setzero_pd(), row(2));  // -c.z: the sign flipped, exactly
    const __m512d pw = t.perspective ? pz : _mm512_set1_pd(1.0);

    const __m512d inf = _mm512_set1_pd(std::numeric_limits<double>::infinity());
    const __m512d ax = _mm512_abs_pd(px), ay = _mm512_abs_pd(py), az = _mm512_abs_pd(pz);
    const __mmask8 finite = _mm512_cmp_pd_mask(ax, inf, _CMP_LT_OQ) & _mm512_cmp_pd_mask(ay, inf, _CMP_LT_OQ) &
                            _mm512_cmp_pd_mask(az, inf, _CMP_LT_OQ);
    const __m512d neg_w = _mm512_sub_pd(_mm512_setzero_pd(), pw), guard_w = _mm512_mul_pd(_mm512_set1_pd(t.guard), pw);
    const __mmask8 out_far = t.zfar > 0 ? _mm512_cmp_pd_mask(pz, _mm512_set1_pd(t.zfar), _CMP_GT_OQ) : __mmask8(0);
    const std::pair<__mmask8, uint32_t> bits[] = {
        {__mmask8(~finite), kOutInvalid},
        {_mm512_cmp_pd_mask(pz, _mm512_set1_pd(t.znear), _CMP_NGE_UQ), kOutNear},
        {out_far, kOutFar},
        {_mm512_cmp_pd_mask(px, pw, _CMP_GT_OQ), kOutRight},
        {_mm512_cmp_pd_mask(px, neg_w, _CMP_LT_OQ), kOutLeft},
        {_mm512_cmp_pd_mask(py, pw, _CMP_GT_OQ), kOutTop},
        {_mm512_cmp_pd_mask(py, neg_w, _CMP_LT_OQ), kOutBottom},
        {__mmask8(_mm512_cmp_pd_mask(ax, guard_w, _CMP_GT_OQ) | _mm512_cmp_pd_mask(ay, guard_w, _CMP_GT_OQ)),
         kOutGuard},
    };
    __m256i code = _mm256_setzero_si256();
    for (const auto& [mask, bit] : bits)
        code = _mm256_mask_mov_epi32(code, mask, _mm256_or_si256(code, _mm256_set1_epi32(int32_t(bit))));
    const __mmask8 snapped = _mm256_testn_epi32_mask(code, _mm256_set1_epi32(int32_t(kClipMask | kOutInvalid)));

    // CameraProjection::pixel and snap.
    const __m512d half = _mm512_set1_pd(0.5), inv_w = _mm512_div_pd(_mm512_set1_pd(1.0), pw);
    const __m512d pixel_x =
        _mm512_mul_pd(_mm512_add_pd(half, _mm512_mul_pd(_mm512_mul_pd(half, px), inv_w)), _mm512_set1_pd(t.width));
    const __m512d pixel_y =
        _mm512_mul_pd(_mm512_sub_pd(half, _mm512_mul_pd(_mm512_mul_pd(half, py), inv_w)), _mm512_set1_pd(t.height));
    auto snap_8 = [&](__m512d pixel) TOONKIT_AVX512 {
        const __m512d s = _mm512_mul_pd(pixel, _mm512_set1_pd(double(kSubpixel)));
        const __mmask8 non_negative = _mm512_cmp_pd_mask(s, _mm512_setzero_pd(), _CMP_GE_OQ);
        const __m512d rounded = _mm512_mask_add_pd(_mm512_sub_pd(s, half), non_negative, s, half);
        return _mm256_maskz_mov_epi32(snapped, _mm512_cvttpd_epi32(rounded));
    };
    const __m256i fx = snap_8(pixel_x), fy = snap_8(pixel_y);
    const __m256i zw =
        _mm256_maskz_mov_epi32(snapped, _mm256_castps_si256(_mm512_cvtpd_ps(t.perspective ? inv_w : pz)));

    // To ClipVertex order: fx, fy, zw, code of vertex 0, then of vertex 1...
    const __m512i a = _mm512_inserti64x4(_mm512_castsi256_si512(fx), fy, 1);    // fx 0-7, fy 0-7
    const __m512i b = _mm512_inserti64x4(_mm512_castsi256_si512(zw), code, 1);  // zw 0-7, code 0-7
    const __m512i first = _mm512_setr_epi32(0, 8, 16, 24, 1, 9, 17, 25, 2, 10, 18, 26, 3, 11, 19, 27);
    __m512i* dst = reinterpret_cast<__m512i*>(out);
    _mm512_storeu_si512(dst, _mm512_permutex2var_epi32(a, first, b));
    _mm512_storeu_si512(dst + 1, _mm512_permutex2var_epi32(a, _mm512_add_epi32(first, _mm512_set1_epi32(4)), b));
}

TOONKIT_AVX512_WARNINGS_END
}  // namespace toonkit::raster_internal

#endif

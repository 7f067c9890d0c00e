// The edge kernels of filters.h.
//
// Speed: every kernel is written as passes over whole rows through row
// pointers into small padded row buffers, with the clamped border done once
// per row (the pad entries), so the inner loops have no branch and GCC
// vectorizes them. The row functions are built twice (target_clones), for
// AVX2 and for the baseline, and the loader picks one for the CPU it runs on.
#include "toonkit/filters.h"

#include "toonkit/error.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace toonkit {

namespace {

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define TOONKIT_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define TOONKIT_VECTOR_CLONES
#endif

void check_rect(const Plane& src, const Rect& rect, const char* what) {
    if (rect.x0 < 0 || rect.y0 < 0 || rect.x1 > src.width() || rect.y1 > src.height())
        throw Error(located("filters", what,
                            "rect [" + std::to_string(rect.x0) + ", " + std::to_string(rect.x1) + ") x [" +
                                std::to_string(rect.y0) + ", " + std::to_string(rect.y1) +
                                ") is outside the " + std::to_string(src.width()) + "x" +
                                std::to_string(src.height()) + " image"));
}

void check_same_size(const Plane& src, const Plane& out, const char* what) {
    if (out.width() != src.width() || out.height() != src.height())
        throw Error(located("filters", what, "the output plane is not the size of the source"));
}

int clamp_index(int i, int n) { return i < 0 ? 0 : (i >= n ? n - 1 : i); }

// Scratch rows, reused by each thread (tiles run concurrently).
std::vector<float>& scratch(int which, size_t size) {
    thread_local std::vector<float> rows[6];
    if (rows[which].size() < size) rows[which].resize(size);
    return rows[which];
}

// Columns [x0 - pad, x1 + pad) of row `src` (width w) into `dst`, with the
// columns outside the image clamped.
void padded_row(const float* src, int w, int x0, int x1, int pad, float* dst) {
    const int lo = std::max(x0 - pad, 0), hi = std::min(x1 + pad, w);
    std::copy(src + lo, src + hi, dst + (lo - (x0 - pad)));
    for (int i = 0; i < lo - (x0 - pad); ++i) dst[i] = src[0];
    for (int i = hi - (x0 - pad); i < x1 - x0 + 2 * pad; ++i) dst[i] = src[w - 1];
}

// After a vertical pass filled entries for columns inside the image, copy the
// nearest inside entry to the pad entries of columns outside it.
void clamp_pads(float* row, int w, int x0, int x1, int pad) {
    const int first = std::max(x0 - pad, 0) - (x0 - pad);      // index of column max(x0-pad, 0)
    const int last = std::min(x1 + pad, w) - 1 - (x0 - pad);   // index of column min(x1+pad, w)-1
    for (int i = 0; i < first; ++i) row[i] = row[first];
    for (int i = last + 1; i < x1 - x0 + 2 * pad; ++i) row[i] = row[last];
}

TOONKIT_VECTOR_CLONES
void sobel3_vertical(const float* __restrict r0, const float* __restrict r1, const float* __restrict r2, int n,
                     float* __restrict s, float* __restrict d) {
    for (int i = 0; i < n; ++i) {
        s[i] = r0[i] + 2.0f * r1[i] + r2[i];
        d[i] = r0[i] - r2[i];
    }
}

TOONKIT_VECTOR_CLONES
void sobel3_horizontal(const float* __restrict s, const float* __restrict d, int n, bool l2, float* __restrict out) {
    if (l2) {
        for (int i = 0; i < n; ++i) {
            const float gx = s[i] - s[i + 2];
            const float gy = d[i] + 2.0f * d[i + 1] + d[i + 2];
            out[i] = std::sqrt(gx * gx + gy * gy);
        }
    } else {
        for (int i = 0; i < n; ++i) {
            const float gx = s[i] - s[i + 2];
            const float gy = d[i] + 2.0f * d[i + 1] + d[i + 2];
            out[i] = std::fabs(gx) + std::fabs(gy);
        }
    }
}

TOONKIT_VECTOR_CLONES
void sobel5_vertical(const float* __restrict r0, const float* __restrict r1, const float* __restrict r2,
                     const float* __restrict r3, const float* __restrict r4, int n, float* __restrict s,
                     float* __restrict d) {
    for (int i = 0; i < n; ++i) {
        s[i] = r0[i] + 4.0f * (r1[i] + r3[i]) + 6.0f * r2[i] + r4[i];
        d[i] = (r0[i] - r4[i]) + 2.0f * (r1[i] - r3[i]);
    }
}

TOONKIT_VECTOR_CLONES
void sobel5_horizontal(const float* __restrict s, const float* __restrict d, int n, bool l2, float* __restrict out) {
    constexpr float k = 1.0f / 12.0f;  // unit step: 16 * 3 = 48 -> 4, as the 3x3 kernel
    if (l2) {
        for (int i = 0; i < n; ++i) {
            const float gx = (s[i] - s[i + 4]) + 2.0f * (s[i + 1] - s[i + 3]);
            const float gy = d[i] + 4.0f * (d[i + 1] + d[i + 3]) + 6.0f * d[i + 2] + d[i + 4];
            out[i] = k * std::sqrt(gx * gx + gy * gy);
        }
    } else {
        for (int i = 0; i < n; ++i) {
            const float gx = (s[i] - s[i + 4]) + 2.0f * (s[i + 1] - s[i + 3]);
            const float gy = d[i] + 4.0f * (d[i + 1] + d[i + 3]) + 6.0f * d[i + 2] + d[i + 4];
            out[i] = k * (std::fabs(gx) + std::fabs(gy));
        }
    }
}

// g for one row: `up`, `mid`, `down` are padded rows (one entry each side).
TOONKIT_VECTOR_CLONES
void contour_gradient_row(const float* __restrict up, const float* __restrict mid, const float* __restrict down,
                          int n, float* __restrict out) {
    for (int i = 0; i < n; ++i) {
        const float x = mid[i + 1];
        const float diagonal = std::fabs(up[i] - x) + std::fabs(up[i + 2] - x) + std::fabs(down[i] - x) +
                               std::fabs(down[i + 2] - x);
        const float side = std::fabs(up[i + 1] - x) + std::fabs(mid[i] - x) + std::fabs(mid[i + 2] - x) +
                           std::fabs(down[i + 1] - x);
        out[i] = 0.125f * (diagonal + 2.0f * side);
    }
}

TOONKIT_VECTOR_CLONES
void min_max_vertical(const float* __restrict a, const float* __restrict b, const float* __restrict c, int n,
                      float* __restrict lo, float* __restrict hi) {
    for (int i = 0; i < n; ++i) {
        lo[i] = std::min(std::min(a[i], b[i]), c[i]);
        hi[i] = std::max(std::max(a[i], b[i]), c[i]);
    }
}

TOONKIT_VECTOR_CLONES
void contour_response_row(const float* __restrict lo, const float* __restrict hi, int n, float inv_kp,
                          float* __restrict out) {
    for (int i = 0; i < n; ++i) {
        const float gmin = std::min(std::min(lo[i], lo[i + 1]), lo[i + 2]);
        const float gmax = std::max(std::max(hi[i], hi[i + 1]), hi[i + 2]);
        const float q = (gmax - gmin) * inv_kp;
        out[i] = std::min(q * q, 1.0f);
    }
}

float* out_row(float* out, ptrdiff_t stride, int y, const Rect& rect) { return out + (y - rect.y0) * stride; }

}  // namespace

void sobel(const Plane& src, const Rect& rect, int size, GradientMagnitude magnitude, float* out,
           ptrdiff_t out_stride) {
    if (size != 3 && size != 5)
        throw Error(located("filters", "sobel", "size must be 3 or 5, got " + std::to_string(size)));
    check_rect(src, rect, "sobel");
    if (rect.empty()) return;
    const int w = src.width(), h = src.height(), n = rect.width();
    const int pad = size / 2;
    const bool l2 = magnitude == GradientMagnitude::L2;
    float* s = scratch(0, size_t(n + 2 * pad)).data();
    float* d = scratch(1, size_t(n + 2 * pad)).data();
    // The vertical pass covers the columns inside the image only; it starts
    // at column lo, index lo - (x0 - pad) of the padded rows.
    const int lo = std::max(rect.x0 - pad, 0), hi = std::min(rect.x1 + pad, w);
    const int offset = lo - (rect.x0 - pad);
    for (int y = rect.y0; y < rect.y1; ++y) {
        if (size == 3) {
            sobel3_vertical(src.row(clamp_index(y - 1, h)) + lo, src.row(y) + lo, src.row(clamp_index(y + 1, h)) + lo,
                            hi - lo, s + offset, d + offset);
        } else {
            sobel5_vertical(src.row(clamp_index(y - 2, h)) + lo, src.row(clamp_index(y - 1, h)) + lo,
                            src.row(y) + lo, src.row(clamp_index(y + 1, h)) + lo,
                            src.row(clamp_index(y + 2, h)) + lo, hi - lo, s + offset, d + offset);
        }
        clamp_pads(s, w, rect.x0, rect.x1, pad);
        clamp_pads(d, w, rect.x0, rect.x1, pad);
        if (size == 3)
            sobel3_horizontal(s, d, n, l2, out_row(out, out_stride, y, rect));
        else
            sobel5_horizontal(s, d, n, l2, out_row(out, out_stride, y, rect));
    }
}

void sobel(const Plane& src, const Rect& rect, int size, GradientMagnitude magnitude, Plane& out) {
    check_same_size(src, out, "sobel");
    check_rect(src, rect, "sobel");
    if (rect.empty()) return;
    sobel(src, rect, size, magnitude, out.row(rect.y0) + rect.x0, out.width());
}

void contour_gradient(const Plane& src, const Rect& rect, float* out, ptrdiff_t out_stride) {
    check_rect(src, rect, "contour_gradient");
    if (rect.empty()) return;
    const int w = src.width(), h = src.height(), n = rect.width();
    // Three padded rows, rolled down the rect.
    float* rows[3] = {scratch(0, size_t(n + 2)).data(), scratch(1, size_t(n + 2)).data(),
                      scratch(2, size_t(n + 2)).data()};
    padded_row(src.row(clamp_index(rect.y0 - 1, h)), w, rect.x0, rect.x1, 1, rows[0]);
    padded_row(src.row(rect.y0), w, rect.x0, rect.x1, 1, rows[1]);
    for (int y = rect.y0; y < rect.y1; ++y) {
        padded_row(src.row(clamp_index(y + 1, h)), w, rect.x0, rect.x1, 1, rows[2]);
        contour_gradient_row(rows[0], rows[1], rows[2], n, out_row(out, out_stride, y, rect));
        std::rotate(rows, rows + 1, rows + 3);
    }
}

void contour_gradient(const Plane& src, const Rect& rect, Plane& out) {
    check_same_size(src, out, "contour_gradient");
    check_rect(src, rect, "contour_gradient");
    if (rect.empty()) return;
    contour_gradient(src, rect, out.row(rect.y0) + rect.x0, out.width());
}

namespace {

// p over `rect` of a w x h plane of g at `g` (rows of w values).
void contour_response_of(const float* g, int w, int h, const Rect& rect, float kp, float* out, ptrdiff_t out_stride) {
    const int n = rect.width();
    float* rows[3] = {scratch(0, size_t(n + 2)).data(), scratch(1, size_t(n + 2)).data(),
                      scratch(2, size_t(n + 2)).data()};
    float* lo = scratch(3, size_t(n + 2)).data();
    float* hi = scratch(4, size_t(n + 2)).data();
    auto g_row = [&](int y) { return g + size_t(clamp_index(y, h)) * size_t(w); };
    padded_row(g_row(rect.y0 - 1), w, rect.x0, rect.x1, 1, rows[0]);
    padded_row(g_row(rect.y0), w, rect.x0, rect.x1, 1, rows[1]);
    const float inv_kp = 1.0f / kp;
    for (int y = rect.y0; y < rect.y1; ++y) {
        padded_row(g_row(y + 1), w, rect.x0, rect.x1, 1, rows[2]);
        min_max_vertical(rows[0], rows[1], rows[2], n + 2, lo, hi);
        contour_response_row(lo, hi, n, inv_kp, out_row(out, out_stride, y, rect));
        std::rotate(rows, rows + 1, rows + 3);
    }
}

void check_kp(float kp) {
    if (!(kp > 0.0f && kp <= 1.0f))
        throw Error(located("filters", "contour_response", "kp must be in (0, 1], got " + std::to_string(kp)));
}

}  // namespace

void contour_response(const Plane& g, const Rect& rect, float kp, float* out, ptrdiff_t out_stride) {
    check_kp(kp);
    check_rect(g, rect, "contour_response");
    if (rect.empty()) return;
    contour_response_of(g.data(), g.width(), g.height(), rect, kp, out, out_stride);
}

void contour_response(const Plane& g, const Rect& rect, float kp, Plane& out) {
    check_same_size(g, out, "contour_response");
    check_rect(g, rect, "contour_response");
    if (rect.empty()) return;
    contour_response(g, rect, kp, out.row(rect.y0) + rect.x0, out.width());
}

void contour(const Plane& src, const Rect& rect, float kp, float* out, ptrdiff_t out_stride) {
    check_rect(src, rect, "contour");
    if (rect.empty()) return;
    // g one pixel around the rect (clipped to the image: beyond it the
    // response clamps, as the source does).
    const Rect around{std::max(rect.x0 - 1, 0), std::max(rect.y0 - 1, 0), std::min(rect.x1 + 1, src.width()),
                      std::min(rect.y1 + 1, src.height())};
    check_kp(kp);
    // g in a scratch buffer of this thread's (scratch rows 0-4 are the
    // stages' own), not a new plane per call.
    float* g = scratch(5, size_t(around.width()) * size_t(around.height())).data();
    contour_gradient(src, around, g, around.width());
    const Rect inner{rect.x0 - around.x0, rect.y0 - around.y0, rect.x1 - around.x0, rect.y1 - around.y0};
    contour_response_of(g, around.width(), around.height(), inner, kp, out, out_stride);
}

void contour(const Plane& src, const Rect& rect, float kp, Plane& out) {
    check_same_size(src, out, "contour");
    check_rect(src, rect, "contour");
    if (rect.empty()) return;
    contour(src, rect, kp, out.row(rect.y0) + rect.x0, out.width());
}

}  // namespace toonkit

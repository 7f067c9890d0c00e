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
#include <functional>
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
    thread_local std::vector<float> rows[6];  // the most any kernel uses: sobel on 3 channels, contour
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
void sobel5_vertical(const float* __restrict r0, const float* __restrict r1, const float* __restrict r2,
                     const float* __restrict r3, const float* __restrict r4, int n, float* __restrict s,
                     float* __restrict d) {
    for (int i = 0; i < n; ++i) {
        s[i] = r0[i] + 4.0f * (r1[i] + r3[i]) + 6.0f * r2[i] + r4[i];
        d[i] = (r0[i] - r4[i]) + 2.0f * (r1[i] - r3[i]);
    }
}

// The horizontal pass over the vertical pass's rows of every channel (s:
// smoothed across, d: differenced along, padded by size/2 each side): the
// magnitude of each channel's gradient, and the largest over the channels, in
// one loop (for a constant Channels, so the channel loop unrolls and the
// pixel loop vectorizes). Inlined into the target clones below, so each is
// compiled for its clone's instruction set.
template <int Size, bool L2, int Channels>
[[gnu::always_inline]] inline void sobel_horizontal_max(const float* const* s, const float* const* d, int n,
                                                        float* __restrict out) {
    // 5x5: unit step 16 * 3 = 48 -> 4, as the 3x3 kernel. k * max(a, b) is
    // max(k a, k b) exactly (rounding is monotonic), so scaling once is the
    // per-channel form bit for bit.
    constexpr float k = Size == 5 ? 1.0f / 12.0f : 1.0f;
    for (int i = 0; i < n; ++i) {
        float strength = 0.0f;
        for (int c = 0; c < Channels; ++c) {
            const float* sc = s[c];
            const float* dc = d[c];
            float gx, gy;
            if constexpr (Size == 3) {
                gx = sc[i] - sc[i + 2];
                gy = dc[i] + 2.0f * dc[i + 1] + dc[i + 2];
            } else {
                gx = (sc[i] - sc[i + 4]) + 2.0f * (sc[i + 1] - sc[i + 3]);
                gy = dc[i] + 4.0f * (dc[i + 1] + dc[i + 3]) + 6.0f * dc[i + 2] + dc[i + 4];
            }
            const float g = L2 ? std::sqrt(gx * gx + gy * gy) : std::fabs(gx) + std::fabs(gy);
            strength = c == 0 ? g : std::max(strength, g);
        }
        out[i] = Size == 5 ? k * strength : strength;
    }
}

template <int Size>
[[gnu::always_inline]] inline void sobel_horizontal_dispatch(const float* const* s, const float* const* d,
                                                             int channels, int n, bool l2, float* out) {
    switch (channels * 2 + int(l2)) {
        case 2: sobel_horizontal_max<Size, false, 1>(s, d, n, out); break;
        case 3: sobel_horizontal_max<Size, true, 1>(s, d, n, out); break;
        case 4: sobel_horizontal_max<Size, false, 2>(s, d, n, out); break;
        case 5: sobel_horizontal_max<Size, true, 2>(s, d, n, out); break;
        case 6: sobel_horizontal_max<Size, false, 3>(s, d, n, out); break;
        default: sobel_horizontal_max<Size, true, 3>(s, d, n, out); break;
    }
}

TOONKIT_VECTOR_CLONES
void sobel3_horizontal(const float* const* s, const float* const* d, int channels, int n, bool l2, float* out) {
    sobel_horizontal_dispatch<3>(s, d, channels, n, l2, out);
}

TOONKIT_VECTOR_CLONES
void sobel5_horizontal(const float* const* s, const float* const* d, int channels, int n, bool l2, float* out) {
    sobel_horizontal_dispatch<5>(s, d, channels, n, l2, out);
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

TOONKIT_VECTOR_CLONES
void contour_range_row(const float* __restrict lo, const float* __restrict hi, int n, float* __restrict out) {
    for (int i = 0; i < n; ++i) {
        const float gmin = std::min(std::min(lo[i], lo[i + 1]), lo[i + 2]);
        const float gmax = std::max(std::max(hi[i], hi[i + 1]), hi[i + 2]);
        out[i] = gmax - gmin;
    }
}

float* out_row(float* out, ptrdiff_t stride, int y, const Rect& rect) { return out + (y - rect.y0) * stride; }

}  // namespace

void sobel(std::span<const Plane* const> sources, const Rect& rect, int size, GradientMagnitude magnitude,
           float* out, ptrdiff_t out_stride, const std::function<void(int y, float* row)>& finish_row) {
    if (size != 3 && size != 5)
        throw Error(located("filters", "sobel", "size must be 3 or 5, got " + std::to_string(size)));
    if (sources.empty() || sources.size() > kSobelMaxChannels)
        throw Error(located("filters", "sobel",
                            "takes 1 to " + std::to_string(kSobelMaxChannels) + " source planes, got " +
                                std::to_string(sources.size())));
    for (const Plane* src : sources) {
        if (src->width() != sources[0]->width() || src->height() != sources[0]->height())
            throw Error(located("filters", "sobel", "the source planes differ in size"));
        check_rect(*src, rect, "sobel");
    }
    if (rect.empty()) return;
    const int w = sources[0]->width(), h = sources[0]->height(), n = rect.width();
    const int channels = int(sources.size());
    const int pad = size / 2;
    const bool l2 = magnitude == GradientMagnitude::L2;
    // Each channel's vertical pass rows, s and d.
    float* s[kSobelMaxChannels];
    float* d[kSobelMaxChannels];
    for (int c = 0; c < channels; ++c) {
        s[c] = scratch(2 * c, size_t(n + 2 * pad)).data();
        d[c] = scratch(2 * c + 1, size_t(n + 2 * pad)).data();
    }
    // The vertical pass covers the columns inside the image only; it starts
    // at column lo, index lo - (x0 - pad) of the padded rows.
    const int lo = std::max(rect.x0 - pad, 0), hi = std::min(rect.x1 + pad, w);
    const int offset = lo - (rect.x0 - pad);
    // Row by row: the vertical pass of every channel, then one horizontal
    // pass for all of them, so an output row is written once, finished, and
    // handed to finish_row while it and the scratch rows are in the L1 cache.
    for (int y = rect.y0; y < rect.y1; ++y) {
        for (int c = 0; c < channels; ++c) {
            const Plane& src = *sources[size_t(c)];
            prefetch_values(src.row(clamp_index(y + pad + 1, h)) + lo, hi - lo);
            if (size == 3) {
                sobel3_vertical(src.row(clamp_index(y - 1, h)) + lo, src.row(y) + lo,
                                src.row(clamp_index(y + 1, h)) + lo, hi - lo, s[c] + offset, d[c] + offset);
            } else {
                sobel5_vertical(src.row(clamp_index(y - 2, h)) + lo, src.row(clamp_index(y - 1, h)) + lo,
                                src.row(y) + lo, src.row(clamp_index(y + 1, h)) + lo,
                                src.row(clamp_index(y + 2, h)) + lo, hi - lo, s[c] + offset, d[c] + offset);
            }
            clamp_pads(s[c], w, rect.x0, rect.x1, pad);
            clamp_pads(d[c], w, rect.x0, rect.x1, pad);
        }
        float* row = out_row(out, out_stride, y, rect);
        if (size == 3)
            sobel3_horizontal(s, d, channels, n, l2, row);
        else
            sobel5_horizontal(s, d, channels, n, l2, row);
        if (finish_row) finish_row(y, row);
    }
}

void sobel(const Plane& src, const Rect& rect, int size, GradientMagnitude magnitude, float* out,
           ptrdiff_t out_stride) {
    const Plane* one[] = {&src};
    sobel(one, rect, size, magnitude, out, out_stride, {});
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

// p over `rect` of a w x h plane of g at `g` (rows of w values); kp 0: gmax - gmin.
void contour_response_of(const float* g, int w, int h, const Rect& rect, float kp, float* out, ptrdiff_t out_stride) {
    const int n = rect.width();
    float* rows[3] = {scratch(0, size_t(n + 2)).data(), scratch(1, size_t(n + 2)).data(),
                      scratch(2, size_t(n + 2)).data()};
    float* lo = scratch(3, size_t(n + 2)).data();
    float* hi = scratch(4, size_t(n + 2)).data();
    auto g_row = [&](int y) { return g + size_t(clamp_index(y, h)) * size_t(w); };
    padded_row(g_row(rect.y0 - 1), w, rect.x0, rect.x1, 1, rows[0]);
    padded_row(g_row(rect.y0), w, rect.x0, rect.x1, 1, rows[1]);
    const float inv_kp = kp > 0.0f ? 1.0f / kp : 0.0f;
    for (int y = rect.y0; y < rect.y1; ++y) {
        padded_row(g_row(y + 1), w, rect.x0, rect.x1, 1, rows[2]);
        min_max_vertical(rows[0], rows[1], rows[2], n + 2, lo, hi);
        if (kp > 0.0f)
            contour_response_row(lo, hi, n, inv_kp, out_row(out, out_stride, y, rect));
        else
            contour_range_row(lo, hi, n, out_row(out, out_stride, y, rect));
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

namespace {

// Both stages over `rect`, kp 0 giving gmax - gmin (contour_response_of).
void contour_stages(const Plane& src, const Rect& rect, float kp, float* out, ptrdiff_t out_stride) {
    // g one pixel around the rect (clipped to the image: beyond it the
    // response clamps, as the source does).
    const Rect around{std::max(rect.x0 - 1, 0), std::max(rect.y0 - 1, 0), std::min(rect.x1 + 1, src.width()),
                      std::min(rect.y1 + 1, src.height())};
    // g in a scratch buffer of this thread's (scratch rows 0-4 are the
    // stages' own), not a new plane per call.
    float* g = scratch(5, size_t(around.width()) * size_t(around.height())).data();
    contour_gradient(src, around, g, around.width());
    const Rect inner{rect.x0 - around.x0, rect.y0 - around.y0, rect.x1 - around.x0, rect.y1 - around.y0};
    contour_response_of(g, around.width(), around.height(), inner, kp, out, out_stride);
}

}  // namespace

void contour(const Plane& src, const Rect& rect, float kp, float* out, ptrdiff_t out_stride) {
    check_rect(src, rect, "contour");
    if (rect.empty()) return;
    check_kp(kp);
    contour_stages(src, rect, kp, out, out_stride);
}

void contour_range(const Plane& src, const Rect& rect, float* out, ptrdiff_t out_stride) {
    check_rect(src, rect, "contour_range");
    if (rect.empty()) return;
    contour_stages(src, rect, 0.0f, out, out_stride);
}

void contour(const Plane& src, const Rect& rect, float kp, Plane& out) {
    check_same_size(src, out, "contour");
    check_rect(src, rect, "contour");
    if (rect.empty()) return;
    contour(src, rect, kp, out.row(rect.y0) + rect.x0, out.width());
}

}  // namespace toonkit

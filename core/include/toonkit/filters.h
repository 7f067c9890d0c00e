// toonkit/filters.h: the image-space edge kernels, kept here once: the edge
// plugins (sobel, contour) and the benchmarks call them.
//
// Every kernel reads a Plane over a Rect and writes one value per pixel of
// the Rect. Reads outside the image are clamped (the border is extended), so
// a constant image gives 0 along the frame too. Kernels never look at what
// the values mean: a caller that has background pixels (Z = +inf) replaces
// them by finite values first.
//
// Output addressing: `out` points at the result for pixel (rect.x0, rect.y0);
// the result for (x, y) is out[(y - rect.y0) * out_stride + (x - rect.x0)].
// The Plane& overloads write into a plane of the source's size, at the same
// pixels.
//
// Sobel (the paper's operator), sign convention as printed there:
//   3x3: Gx = [+1 0 -1; +2 0 -2; +1 0 -1] * A, Gy = [+1 +2 +1; 0 0 0; -1 -2 -1] * A.
//   5x5: the separable binomial extension of the 3x3 one (also OpenCV's
//        ksize=5): smoothing [1 4 6 4 1] across, derivative [1 2 0 -2 -1]
//        along, divided by 12 so that a unit step gives the same peak
//        response as the 3x3 kernel (4 = kSobelUnitStep); the paper used 5x5
//        for its lower noise, and with this normalization a threshold means
//        the same for both sizes.
//   magnitude: |Gx| + |Gy| (the paper's) or sqrt(Gx^2 + Gy^2).
//
// Contour (Decaudin/Saito, as in the paper):
//   g = 0.125 (|A-x| + 2|B-x| + |C-x| + 2|D-x| + 2|E-x| + |F-x| + 2|G-x| + |H-x|)
//   with  A B C / D x E / F G H  the 8 neighbours of x; then
//   p = ((gmax - gmin) / kp)^2 over the 3x3 neighbourhood of g, clamped to [0, 1].
#pragma once

#include "toonkit/image.h"

#include <cstddef>
#include <functional>
#include <span>

namespace toonkit {

enum class GradientMagnitude {
    L1,  // |Gx| + |Gy|, the paper's
    L2,  // sqrt(Gx^2 + Gy^2)
};

// Peak Sobel response (either size, either magnitude) to an axis-aligned step
// of height 1.
constexpr float kSobelUnitStep = 4.0f;

// Asks for the n floats at `p` to be brought into the cache, one 64-byte line
// at a time. Kernels that walk planes row by row call it one row ahead: a
// G-buffer plane is in no cache when read (the rasterizer writes the planes
// with streaming stores), and the hardware prefetcher does not cross the 4
// KiB pages a 1920-pixel row spans, so the loads of each new row stall.
inline void prefetch_values(const float* p, int n) {
    for (int i = 0; i < n; i += 16) __builtin_prefetch(p + i, 0, 3);
}

// size is 3 or 5; throws toonkit::Error otherwise.
void sobel(const Plane& src, const Rect& rect, int size, GradientMagnitude magnitude, float* out,
           ptrdiff_t out_stride);
void sobel(const Plane& src, const Rect& rect, int size, GradientMagnitude magnitude, Plane& out);
// The largest strength over 1 to kSobelMaxChannels planes of one size, per
// pixel (a multi-channel source: a step in one channel counts fully, whatever
// the others do); bit for bit the per-plane maximum of the above, in one
// pass. `finish_row`, when given, is called with each output row (y in the
// rows of the sources, the row's first value that of column rect.x0) as soon
// as it is complete, while it is in the cache: for a caller's own per-pixel
// step, such as a threshold.
constexpr size_t kSobelMaxChannels = 3;
void sobel(std::span<const Plane* const> sources, const Rect& rect, int size, GradientMagnitude magnitude,
           float* out, ptrdiff_t out_stride, const std::function<void(int y, float* row)>& finish_row = {});

// The contour filter's first stage, g.
void contour_gradient(const Plane& src, const Rect& rect, float* out, ptrdiff_t out_stride);
void contour_gradient(const Plane& src, const Rect& rect, Plane& out);

// The second stage, p, from a plane of g (reads g around `rect`, clamped to
// g's border). kp in (0, 1]; throws toonkit::Error otherwise.
void contour_response(const Plane& g, const Rect& rect, float kp, float* out, ptrdiff_t out_stride);
void contour_response(const Plane& g, const Rect& rect, float kp, Plane& out);

// Both stages over `rect` (g is computed one pixel around it).
void contour(const Plane& src, const Rect& rect, float kp, float* out, ptrdiff_t out_stride);
// Both stages without kp: gmax - gmin, the strength that p = min((. / kp)^2, 1)
// maps (centre lines and "kp": "auto" threshold it after the fact).
void contour_range(const Plane& src, const Rect& rect, float* out, ptrdiff_t out_stride);
void contour(const Plane& src, const Rect& rect, float kp, Plane& out);

}  // namespace toonkit

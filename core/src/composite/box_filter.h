// composite/box_filter.h: the one box filter that takes a supersampled buffer
// down to the output size (docs/design.md, "Supersampling"). The composited
// image (compositor.h's downsample), the edge masks (the pipeline) and the
// G-buffer channels without a rule of their own (resolve_gbuffer) all go
// through box_sum.
//
// Output pixel (x, y) stands for the factor x factor block of working pixels
// whose top-left one is (x * factor, y * factor). box_sum adds the block row
// by row, left to right: float addition is not associative, so one order for
// every caller is what keeps an output the same bits whichever path made it.
#pragma once

#include "toonkit/image.h"

namespace toonkit {

// The sum over output pixel (x, y)'s block of sample(sx, sy), added as `Sum`
// (float, double, or Vec4 for four channels at once, each added in the same
// order as a float would be).
template <class Sum, class Sample>
Sum box_sum(int x, int y, int factor, const Sample& sample) {
    Sum sum = Sum(0);
    for (int j = 0; j < factor; ++j)
        for (int i = 0; i < factor; ++i) sum += sample(x * factor + i, y * factor + j);
    return sum;
}

// `big` filtered down by `factor` per axis: each output pixel is the mean of
// its block (the float sum times 1 / factor^2). Factor 1 gives a copy.
Plane box_downsample(const Plane& big, int factor);

}  // namespace toonkit

// box_filter.cpp: a plane filtered down by box_sum (composite/box_filter.h).
#include "composite/box_filter.h"

namespace toonkit {

Plane box_downsample(const Plane& big, int factor) {
    if (factor == 1) return big;
    Plane out(big.width() / factor, big.height() / factor);
    const float norm = 1.0f / float(factor * factor);
    for (int y = 0; y < out.height(); ++y)
        for (int x = 0; x < out.width(); ++x)
            out.at(x, y) = box_sum<float>(x, y, factor, [&](int sx, int sy) { return big.at(sx, sy); }) * norm;
    return out;
}

}  // namespace toonkit

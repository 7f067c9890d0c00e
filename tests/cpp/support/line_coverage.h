// The compositor's line coverage L on its own, for the tests that check it
// apart from the colour. The library has no call for it: it is read back
// from composite(), which over no fill, no surface coverage (A = 0) and a
// transparent background (bg.a = 0) gives alpha = L + (A + bg.a (1 - A)) (1 - L)
// = L + 0, which is L to the bit.
#pragma once

#include "toonkit/compositor.h"

namespace toonkit::test_support {

inline Plane line_coverage(const CompositeInput& input) {
    CompositeInput lines_only = input;
    lines_only.fill = nullptr;
    lines_only.fill_tiles = nullptr;
    lines_only.background = Vec4(0.0f);
    // No surface anywhere, of the size the fill or the coverage gave the image
    // (without either, the first edge mask gives it, as before).
    Plane no_surface;
    if (input.fill)
        no_surface = Plane(input.fill->width(), input.fill->height(), 0.0f);
    else if (input.coverage)
        no_surface = Plane(input.coverage->width(), input.coverage->height(), 0.0f);
    lines_only.coverage = no_surface.empty() ? nullptr : &no_surface;
    const ImageRGBA image = composite(lines_only);
    Plane out(image.width(), image.height());
    for (int y = 0; y < image.height(); ++y)
        for (int x = 0; x < image.width(); ++x) out.at(x, y) = image.pixel(x, y)[3];
    return out;
}

}  // namespace toonkit::test_support

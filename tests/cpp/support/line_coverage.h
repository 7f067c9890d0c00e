// The compositor's line coverage on its own, for the tests that check it
// apart from the colour, and strokes made by hand. The coverage is read back
// from composite(), which over no fill, no surface coverage (A = 0) and a
// transparent background (bg.a = 0) gives alpha = l + (A + bg.a (1 - A)) (1 - l)
// = l + 0, the ink's alpha l to the bit: for one set at alpha 1, its
// coverage L.
#pragma once

#include "toonkit/compositor.h"
#include "toonkit/stroke_builder.h"

#include <vector>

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

// A stroke through `points` of one width, colour and alpha.
inline Stroke make_stroke(std::vector<Vec2> points, float width, StrokeCap cap = StrokeCap::Round,
                          StrokeJoin join = StrokeJoin::Round, Vec3 color = Vec3(0.0f), float alpha = 1.0f) {
    Stroke s;
    s.width.assign(points.size(), width);
    s.color.assign(points.size(), color);
    s.alpha.assign(points.size(), alpha);
    s.points = std::move(points);
    s.cap = cap;
    s.join = join;
    return s;
}

// Polylines as the plain line style draws them (the stroke builder's
// plain_line_set): one set, each polyline a stroke of one width and colour,
// alpha 1, round caps and joins; the masks, if any, drawn at the same width
// and colour.
inline LineSetStrokes plain_set(const std::vector<Polyline>& lines, float width, Vec3 color = Vec3(0.0f),
                                bool antialias = true) {
    LineStyle style;
    style.color = color;
    style.antialias = antialias;
    return plain_line_set(lines, width, style);
}

}  // namespace toonkit::test_support

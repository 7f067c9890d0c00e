// toonkit/strokes.h: styled strokes, what line sets draw (docs/design.md,
// "Line sets").
//
// The stroke builder (core/src/strokes/) turns the frame's polylines into
// strokes, line set by line set: it selects the lines of a set, chains them,
// splits and drops, resamples, applies the line style's modifiers and cuts
// the dashes. What comes out is final geometry: the compositor draws it and
// the SVG writer writes it, both from these same numbers, so the raster image
// and the vector drawing agree.
//
// Geometry of a stroke. Points p_i (working pixels: x right, y down, pixel
// centres at +0.5) with full widths w_i. Segment i, from p_i to p_{i+1}, is
// the trapezoid between the offsets +-w_i/2 at p_i and +-w_{i+1}/2 at p_{i+1}
// along the segment's normal, plus, where the join or cap says so, discs of
// radius w/2 at its ends:
//   join  Round: a disc at every interior point (the union of the segments
//         is then round-joined); Bevel: the triangle between the two
//         segments' outer corners; Miter: the quad out to where the outer
//         edges meet, or the bevel where that is farther than
//         kMiterLimit * w / 2 from the point;
//   cap   Round: a disc at the first and last points; Butt: none (the
//         stroke ends flat at its end points); Square: the end segments
//         lengthened by w/2, flat.
// A stroke of one point is a dot: a disc (Round), a square (Square) or
// nothing (Butt).
// Paint. Segment i has the colour (c_i + c_{i+1}) / 2 and the alpha
// (a_i + a_{i+1}) / 2 (the builder resamples strokes finely enough that
// this piecewise-constant paint follows the modifiers; a dot has c_0, a_0).
// Within a line set strokes combine as one shape: a pixel's coverage is the
// largest any piece of the set gives it, painted with that piece's colour and
// alpha; line sets are composited over each other in the style's order, the
// first lowest.
#pragma once

#include "toonkit/image.h"
#include "toonkit/math.h"

#include <string>
#include <vector>

namespace toonkit {

enum class StrokeCap { Butt, Round, Square };
enum class StrokeJoin { Round, Bevel, Miter };
const char* to_string(StrokeCap cap);    // "butt", "round", "square"
const char* to_string(StrokeJoin join);  // "round", "bevel", "miter"
constexpr float kMiterLimit = 4.0f;      // SVG's default stroke-miterlimit

struct Stroke {
    std::vector<Vec2> points;  // working pixels
    std::vector<float> width;  // per point, full width in working pixels, >= 0
    std::vector<Vec3> color;   // per point, linear RGB
    std::vector<float> alpha;  // per point, in [0, 1]
    StrokeCap cap = StrokeCap::Round;
    StrokeJoin join = StrokeJoin::Round;
    // What it was made from: the kind and detector of its first polyline
    // (Polyline::kind, Polyline::detector).
    std::string kind;
    int detector = -1;
};

// What one line set draws.
struct LineSetStrokes {
    std::string name;              // the line set's name (its SVG group id)
    std::vector<Stroke> strokes;
    // Image-space edge masks the set draws as they are (detectors with
    // "thin": false have no lines to stroke), widened to mask_width working
    // pixels and painted mask_color / mask_alpha, as the compositor always
    // drew masks.
    std::vector<const Plane*> masks;
    float mask_width = 1.0f;
    Vec3 mask_color{0.0f, 0.0f, 0.0f};
    float mask_alpha = 1.0f;
    bool antialias = true;  // false: coverages thresholded at 0.5
};

}  // namespace toonkit

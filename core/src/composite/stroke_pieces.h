// The pieces a stroke is drawn from (toonkit/strokes.h's geometry), listed
// once here for the compositor, which takes their coverage, and for the SVG
// writer, which writes their outlines: the raster and the vector drawing
// are the same shapes because both read these numbers.
//
// A piece is a segment from a to b with a width at each end and a paint.
// Its ends say what the stroke does there:
//   Round  a disc of the end's width is part of the stroke there. A piece
//          of equal widths with two round ends is a capsule (the Minkowski
//          sum of the segment and the disc, which holds both discs); a
//          zero-length capsule is a disc. A tapered piece does not hold its
//          end discs, so they are pieces of their own.
//   Flat   the stroke ends flat `extension` past the point (a butt cap: 0, a
//          square cap: w/2), the width constant past the point.
//   Join   a bevel or miter join with the neighbouring segment. The corner
//          piece of the contract is split by the corner's bisector, and each
//          half belongs to the segment on its side (it takes that segment's
//          paint): beyond its end a segment covers only its half of the
//          corner, bounded by the corner's outer edge (the bevel's, or the
//          neighbour's outer side for a miter). That edge bounds the whole
//          segment, which it leaves alone unless the segment narrows
//          towards the join faster than the corner turns (at a right angle,
//          a taper steeper than 45 degrees a side is cut near the join; the
//          builder's resampled tapers are far gentler).
// Pieces come in drawing order (start cap, segment 0, the join at point 1,
// segment 1, ..., end cap); where two pieces of a set cover a pixel alike the
// later one's paint is the pixel's, as a later shape painted over an earlier
// one (the SVG writer writes them in this order).
//
// Paint: a segment's is its two points' mean (strokes.h); a round join's
// disc and a cap take the paint of the segment that arrives at them (the
// first segment for the start cap); a dot its point's.
#pragma once

#include "toonkit/strokes.h"

#include <vector>

namespace toonkit {

struct StrokeEnd {
    enum class Kind : uint8_t { Round, Flat, Join };
    Kind kind = Kind::Round;
    float extension = 0.0f;  // Flat: how far past the point the flat end is
    // Join (kind == Join, and not `straight`): the corner at this end.
    //   out     unit, out of this segment through the end point;
    //   next    unit, along the neighbouring segment away from the point;
    //   cosine  dot(out, next): 1 where the stroke goes on straight;
    //   half    out + next: a point q past the end is in this segment's half
    //           of the corner where dot(q - p, half) <= 0;
    //   cut     the unit outward normal of the corner's outer edge and its
    //           distance from the point per half-width (bevel: the edge
    //           between the outer corners; miter: the neighbour's outer side).
    bool miter = false;     // within kMiterLimit; otherwise the bevel
    bool straight = false;  // the segments go on in one direction: no corner
    Vec2 out{0.0f}, next{0.0f}, half{0.0f}, cut{0.0f};
    float cosine = 1.0f;
    float cut_offset = 0.0f;
};

struct StrokePiece {
    Vec2 a{0.0f}, b{0.0f};
    Vec2 dir{1.0f, 0.0f};  // unit, a to b (for a zero-length square dot: +x)
    float length = 0.0f;   // |b - a|
    float wa = 0.0f, wb = 0.0f;  // full widths at a and b
    StrokeEnd start, end;
    Vec3 color{0.0f};
    float alpha = 1.0f;

    bool capsule() const {
        return start.kind == StrokeEnd::Kind::Round && end.kind == StrokeEnd::Kind::Round && wa == wb;
    }
};

// Appends the pieces of `stroke` to `out`. Runs of finite points are drawn
// apart (a non-finite point breaks the stroke; a single finite point left
// between two non-finite ones draws nothing, as a segment with a non-finite
// end draws nothing). Repeated points are dropped, except in a stroke that
// is round throughout, where a repeat of equal width is a zero-length
// capsule as any other segment. Throws toonkit::Error if the per-point
// arrays are not all as long as `points`.
void stroke_pieces(const Stroke& stroke, std::vector<StrokePiece>& out);

// The outline of a piece that is not a capsule, as convex polygons that
// together are its shape (the trapezoid with its flat extensions, and the
// half corner of each Join end), each of positive shoelace area in pixel
// coordinates (clockwise on screen, y down: the turn of an SVG arc with
// sweep-flag 1), so that a nonzero fill unions them. A piece's round ends
// are not in them: a tapered piece's are disc pieces of their own, and a
// capsule is written whole.
std::vector<std::vector<Vec2>> piece_polygons(const StrokePiece& piece);

}  // namespace toonkit

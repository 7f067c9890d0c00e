// toonkit/svg.h: a frame's strokes as an SVG drawing (`--svg OUT.svg`): what
// the line sets draw, from the same pieces the compositor draws
// (composite/stroke_pieces.h), in the image's pixel coordinates (x right, y
// down: SVG's own).
//
// One <g> per line set, in order (the first lowest), id its name made an XML
// id (letters, digits, '-' and '_'; made unique with "-2", "-3"...) and
// data-line-set its name; inside it one <g> per detector and kind
// (<g id="silhouette" data-source="silhouette" data-detector="0">,
// <g id="sobel_Nv" data-source="sobel:Nv" data-detector="1">; an id two
// groups of a set would share gets "-<detector>", one another set took the
// set's id before it). A stroke of constant width, colour and alpha with
// round caps and joins is a <polyline> stroked with its colour and width and
// round caps and joins (the group carries its first such stroke's colour and
// width); any other stroke is filled <path>s of its pieces: trapezoids and
// corner halves as polygons, discs and capsules with arcs, all of one
// orientation under the nonzero rule, so that they union; one <path> per run
// of pieces of one colour, in the pieces' order (where a stroke has several,
// each run widened by a pixel so that no seam shows between two, and the
// stroke masked by its outline, so that its edge stays). Colours are sRGB-encoded,
// 8 bits, as a display image. A set's alpha: group opacity where it is one
// value over the set (so overlapping strokes of the set union, as in the
// raster); where it varies, a luminance <mask> of the same pieces in greys
// (the grey of the piece painted last at each point), each widened by one
// pixel so that the mask does not take the pieces' anti-aliasing a second
// time.
//
// What matches the raster exactly: the shapes (the same numbers), the
// union within a set, the order of the sets, and the colour and alpha of a
// point inside one piece. What does not: a renderer's anti-aliasing is the
// area of the shape in the pixel where the compositor's is the edge
// box-filtered across the stroke's axis (the same sums across a straight
// stroke, differing within a pixel at corners and ends); a stroke under a
// pixel wide is drawn at its width, where the compositor spreads it over a
// pixel at lower coverage (the same ink); where pieces of different paint
// overlap, the SVG shows the one painted later (the groups in detector and
// kind order, the pieces in order within one) and the raster, at each
// pixel, the piece of the larger coverage (the later one on a tie); where
// alpha or colour varies along a stroke, the boundary between two pieces
// moves by up to the one-pixel widening; where a set with alpha < 1 lies
// over another, renderers blend the two colours in sRGB values (librsvg, the
// browsers) and the compositor in linear light. Image-space masks ("thin":
// false) are no vectors and are left out. tests/cpp/composite/
// test_svg_raster.cpp measures all this against rsvg-convert.
#pragma once

#include "toonkit/strokes.h"

#include <string>
#include <vector>

namespace toonkit {

// `text` with XML's specials (& < > ") escaped: for attribute values and
// content, of the SVG and of HTML pages (compare's report).
std::string xml_escaped(const std::string& text);

// The SVG text of the line sets' strokes (in output pixels) on a
// width x height canvas.
std::string svg_text(const std::vector<LineSetStrokes>& sets, int width, int height);
// Writes svg_text() atomically (write_file_atomic); errors name the path.
void write_svg(const std::string& path, const std::vector<LineSetStrokes>& sets, int width, int height);

}  // namespace toonkit

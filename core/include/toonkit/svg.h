// toonkit/svg.h: a frame's lines as an SVG drawing (`--svg OUT.svg`): the
// object-space lines and the image-space detectors' centre lines.
//
// One <polyline> per Polyline, in the image's pixel coordinates (x right, y
// down: SVG's own), grouped by detector and kind (<g id="silhouette"
// data-source="silhouette" data-detector="0">, <g id="sobel_Nv"
// data-source="sobel:Nv" data-detector="1">; an id two groups would share
// gets "-<detector>"), stroked with the style's colour (sRGB-encoded, as a
// display image) and width, with round caps and joins: the same capsules the
// compositor draws.
#pragma once

#include "toonkit/lines.h"
#include "toonkit/style.h"

#include <string>
#include <vector>

namespace toonkit {

// `text` with XML's specials (& < > ") escaped: for attribute values and
// content, of the SVG and of HTML pages (compare's report).
std::string xml_escaped(const std::string& text);

// The SVG text of `lines` on a width x height canvas.
std::string svg_text(const std::vector<Polyline>& lines, int width, int height, const LineStyle& style);
// Writes svg_text() atomically (write_file_atomic); errors name the path.
void write_svg(const std::string& path, const std::vector<Polyline>& lines, int width, int height,
               const LineStyle& style);

}  // namespace toonkit

// toonkit/stroke_builder.h: from a frame's polylines to each line set's
// strokes (docs/design.md, "Line sets"; strokes.h says what a stroke is).
//
// For one line set, in order:
//   select   the lines whose type, visibility, object and material the
//            set's selection takes;
//   chain    lines end to end where exactly two ends meet (within 1e-3
//            working pixels) and their visibility agrees, across the set's
//            types, so a silhouette that runs on as a crease is one stroke;
//   split    where the 2D direction turns by more than split_angle, and into
//            pieces of at most split_length; then strokes shorter than
//            min_length are dropped;
//   resample segments longer than `sampling` output pixels are cut evenly
//            (only when the set has modifiers or dashes), the points' 3D
//            positions, angles and curvatures interpolated along;
//   modify   each modifier in the set's order, on every point;
//   dash     the stroke cut into dashes by arc length from its start, each a
//            stroke of its own, with the set's caps.
// A plain set (LineStyle::plain: one width and colour, round, solid,
// unsplit) skips all but selection: its strokes are the polylines as they
// are, which the union of round pieces draws as chaining would.
#pragma once

#include "toonkit/lines.h"
#include "toonkit/strokes.h"
#include "toonkit/style.h"

#include <functional>
#include <string>
#include <vector>

namespace toonkit {

struct Scene;

// What the builder needs of the frame besides its lines.
struct StrokeFrame {
    const Scene* scene = nullptr;               // instance and material names, material colours
    std::vector<std::string> detector_plugins;  // the plugin name of each of the style's edges
    int output_height = 0;                      // for lengths in "height" units
    int ssaa = 1;                               // working pixels per output pixel
};

// True when `select` takes lines of this kind from a detector of this plugin
// (its edge types name either; an empty list takes every type).
bool selects_type(const LineSelection& select, const std::string& kind, const std::string& plugin);
// True when `select` takes the line: its type, qi, object and material.
bool selects_line(const LineSelection& select, const Polyline& line, const StrokeFrame& frame);

// The strokes of `set` (in working pixels), masks left empty for the caller.
LineSetStrokes build_line_set(const LineSet& set, const std::vector<Polyline>& lines, const StrokeFrame& frame);

// A stroke modifier written by the user ({"type": "function", "name": ...}
// in a line set's modifiers): called once per line set and frame with the
// set's strokes at that point of its modifiers, in output pixels (points and
// widths), to edit in place (points may be added or removed; the 3D
// positions and angles of the points are then gone for the modifiers after
// it). Called from the rendering thread; may throw toonkit::Error.
using StrokeFunction = std::function<void(std::vector<Stroke>& strokes)>;
// Registers (or replaces) `fn` under `name`; an empty fn removes it.
void register_stroke_function(const std::string& name, StrokeFunction fn);
// The names registered, sorted.
std::vector<std::string> stroke_function_names();

// What a plain set draws (LineStyle::plain: the first contract's single `lines`
// block): one line set named `name`, each
// polyline a stroke of constant `width_px`, the style's colour, alpha 1,
// round caps and joins (kind and detector kept), anti-aliased as the style
// says. Points and width in the caller's pixels.
LineSetStrokes plain_line_set(const std::vector<Polyline>& lines, float width_px, const LineStyle& style,
                              const std::string& name = "lines");

// The value of a piecewise-linear curve at t (constant beyond its ends).
float curve_value(const std::vector<std::pair<float, float>>& curve, float t);
Vec3 curve_value(const std::vector<std::pair<float, Vec3>>& curve, float t);

}  // namespace toonkit

// toonkit/style.h: the style file (docs/design.md, "Style file").
//
//   {"shader": {"plugin": "toon", ...its parameters},
//    "edges":  [{"plugin": "sobel", ...its parameters}, ...],
//    "lines":  {"color": [r, g, b], "width": 1.0, "width_unit": "px"|"height",
//               "antialias": true, ...a line style}
//              or [{"name": ..., "select": {...}, ...a line style}, ...],
//    "background": [r, g, b, a]}
//
// Every key is checked against the plugins' parameter tables. All problems
// are reported together, each naming the file and the JSON path
// ("style.json: edges[1].kp: 0 is out of range (0, 1]").
#pragma once

#include "toonkit/math.h"
#include "toonkit/params.h"
#include "toonkit/strokes.h"

#include <string>
#include <vector>

namespace toonkit {

class Registry;

struct PluginUse {
    std::string plugin;
    Params params;     // validated, defaults filled in
    std::string path;  // JSON path, "shader" or "edges[2]", for messages
};

// A mapping of a stroke's property (thickness, colour, alpha) by something
// measured at each of its points (docs/design.md, "Line sets"): the input is
// mapped linearly from [range_min, range_max] to t in [0, 1] (clamped), and
// the curve, piecewise linear through its points, gives the value at t.
struct StrokeModifier {
    // Function: a stroke function registered under `function`
    // (register_stroke_function; Python's toonkit.register_stroke_modifier),
    // given the set's strokes as they are at that point to edit.
    enum class Channel { Thickness, Color, Alpha, Function };
    // Along: the fraction of the stroke's length from its start (range
    // [0, 1] by default); Distance: the point's distance from the camera, in
    // scene units; CreaseAngle: the dihedral angle of the edge under it, in
    // degrees (180 flat); Curvature: the line's 3D curvature there, in
    // 1/scene units; Material: the material's base colour (Color only, no
    // curve). The last four need object-space lines: a point without a 3D
    // position, an angle or a material keeps its value.
    enum class Input { Along, Distance, CreaseAngle, Curvature, Material };
    // Multiply: value * curve(t); Replace: curve(t) (thickness: times the
    // set's width, so curves are factors either way); Add: value + curve(t)
    // (thickness: curve(t) times the set's width added). The result is then
    // mixed with the value before by `influence`.
    enum class Blend { Multiply, Replace, Add };
    Channel channel = Channel::Thickness;
    Input input = Input::Along;
    Blend blend = Blend::Multiply;
    float range_min = 0.0f, range_max = 1.0f;
    float influence = 1.0f;
    std::vector<std::pair<float, float>> curve;  // (t, value), t strictly increasing in [0, 1]
    std::vector<std::pair<float, Vec3>> colors;  // (t, linear RGB), for Color
    std::string function;                        // for Function
};

// Which of a frame's lines a line set draws. Empty lists select everything.
struct LineSelection {
    // Polyline kinds ("silhouette", "crease", "border", "material_boundary",
    // "intersection"), image-space detectors' plugin names ("sobel") or
    // sources ("sobel:Nv").
    std::vector<std::string> edge_types;
    // Quantitative invisibility: [0, 0] visible lines, [1, max] hidden ones.
    int qi_min = 0, qi_max = 0;
    std::vector<std::string> objects;    // Instance::name
    std::vector<std::string> materials;  // Material::name
};

struct LineStyle {
    enum class Unit { Pixels, HeightFraction };
    Vec3 color{0.0f, 0.0f, 0.0f};  // linear
    float alpha = 1.0f;
    float width = 1.0f;            // in `unit`
    Unit unit = Unit::Pixels;
    bool antialias = true;
    StrokeCap cap = StrokeCap::Round;
    StrokeJoin join = StrokeJoin::Round;
    // Chaining and splitting (lengths in `unit`; 0 turns each off): chain
    // lines end to end across the set's types, then split where the
    // direction turns by more than split_angle degrees and into pieces of at
    // most split_length, then drop strokes shorter than min_length.
    bool chain = true;
    float split_angle = 0.0f;
    float split_length = 0.0f;
    float min_length = 0.0f;
    // Dash and gap lengths in `unit`, alternating, starting with a dash
    // (empty: solid).
    std::vector<float> dashes;
    std::vector<StrokeModifier> modifiers;
    // Longest segment, in output pixels, after resampling, so that the
    // modifiers' values (held per point, painted per segment) follow their
    // curves; only strokes of a set with modifiers or dashes are resampled.
    float sampling = 2.0f;
    // Length in pixels of an output image of the given height.
    float pixels(float length, int image_height) const {
        return unit == Unit::Pixels ? length : length * float(image_height);
    }
    float width_pixels(int image_height) const { return pixels(width, image_height); }
    // True when its strokes are the polylines as they are: one width and
    // colour, round, solid, unsplit (the look of the first contract).
    bool plain() const {
        return alpha == 1.0f && cap == StrokeCap::Round && join == StrokeJoin::Round && split_angle == 0.0f &&
               split_length == 0.0f && min_length == 0.0f && dashes.empty() && modifiers.empty();
    }
};

struct LineSet {
    std::string name = "lines";  // unique in the style; the SVG group's id
    LineSelection select;
    LineStyle style;
};

struct Style {
    std::string source = "<default style>";  // file name, for messages
    PluginUse shader;
    std::vector<PluginUse> edges;
    // Drawn in this order, each over the ones before. An object "lines" in
    // the file is one set that selects every line.
    std::vector<LineSet> line_sets{LineSet{}};
    // Douglas-Peucker tolerance of image-space centre lines, output pixels
    // (traced once per frame, whichever sets draw them).
    float simplify = 0.2f;
    Vec4 background{1.0f, 1.0f, 1.0f, 1.0f};  // linear RGBA

    // Throws toonkit::Error listing every problem, each with file and path.
    // Relative file names in the style (parameters of type path, such as the
    // toon shader's ramp_texture) are resolved against `base_dir`: load()
    // passes the style file's folder; an empty one means the working directory.
    static Style load(const std::string& path, Registry& registry);
    static Style parse(const std::string& json_text, const std::string& source, Registry& registry,
                       const std::string& base_dir = {});
    // The default cel style: toon's ramp (toon's defaults: no highlight),
    // Sobel on normals and the contour filter on depth.
    static Style default_style(Registry& registry);
    // Every parameter written out, nested as a style file has them
    // ("specular": {"power": 40, ...}), so it parses back to the same style.
    std::string to_json() const;
};

}  // namespace toonkit

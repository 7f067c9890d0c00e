// toonkit/style.h: the style file (docs/design.md, "Style file").
//
//   {"shader": {"plugin": "toon", ...its parameters},
//    "edges":  [{"plugin": "sobel", ...its parameters}, ...],
//    "lines":  {"color": [r, g, b], "width": 1.0, "width_unit": "px"|"height",
//               "antialias": true},
//    "background": [r, g, b, a]}
//
// Every key is checked against the plugins' parameter tables. All problems
// are reported together, each naming the file and the JSON path
// ("style.json: edges[1].kp: 0 is out of range (0, 1]").
#pragma once

#include "toonkit/math.h"
#include "toonkit/params.h"

#include <string>
#include <vector>

namespace toonkit {

class Registry;

struct PluginUse {
    std::string plugin;
    Params params;     // validated, defaults filled in
    std::string path;  // JSON path, "shader" or "edges[2]", for messages
};

struct LineStyle {
    enum class Unit { Pixels, HeightFraction };
    Vec3 color{0.0f, 0.0f, 0.0f};  // linear
    float width = 1.0f;            // in `unit`
    Unit unit = Unit::Pixels;
    bool antialias = true;
    // Douglas-Peucker tolerance of image-space centre lines, output pixels.
    float simplify = 0.2f;
    // Width in pixels of an output image of the given height.
    float width_pixels(int image_height) const {
        return unit == Unit::Pixels ? width : width * float(image_height);
    }
};

struct Style {
    std::string source = "<default style>";  // file name, for messages
    PluginUse shader;
    std::vector<PluginUse> edges;
    LineStyle lines;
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

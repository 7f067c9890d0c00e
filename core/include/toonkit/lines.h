// toonkit/lines.h: object-space line segments, as plugins emit them.
#pragma once

#include "toonkit/math.h"

#include <string>
#include <vector>

namespace toonkit {

// A chain of segments in pixel coordinates of the working (supersampled)
// G-buffer: x right, y down, pixel centres at +0.5. `kind` says what made it:
// an object-space generator's kind ("silhouette", "crease", "border", ...)
// or an image-space detector's source ("sobel:Nv"). `detector` is the index
// in the style's edges of the detector that made it, set by the host (-1
// until then).
struct Polyline {
    std::vector<Vec2> points;
    std::string kind;
    int detector = -1;
};

}  // namespace toonkit

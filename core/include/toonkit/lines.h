// toonkit/lines.h: object-space line segments, as plugins emit them.
#pragma once

#include "toonkit/math.h"

#include <string>
#include <vector>

namespace toonkit {

// A chain of segments in pixel coordinates of the working (supersampled)
// G-buffer: x right, y down, pixel centres at +0.5. `kind` says which
// generator made it ("silhouette", "crease", "border", ...).
struct Polyline {
    std::vector<Vec2> points;
    std::string kind;
};

}  // namespace toonkit

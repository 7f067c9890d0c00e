// toonkit/lines.h: line segments as plugins emit them, with what the stroke
// styles select and modulate them by (docs/design.md, "Line sets").
#pragma once

#include "toonkit/math.h"

#include <string>
#include <vector>

namespace toonkit {

// A chain of segments in pixel coordinates of the working (supersampled)
// G-buffer: x right, y down, pixel centres at +0.5. `kind` says what made it:
// an object-space generator's kind ("silhouette", "crease", "border",
// "material_boundary", "intersection") or an image-space detector's source
// ("sobel:Nv"). `detector` is the index in the style's edges of the detector
// that made it, set by the host (-1 until then).
//
// Object-space lines also carry what line styles select and modulate by;
// image-space lines leave these empty, -1 and 0:
//   view      per point, its position in camera space (Camera::view: the
//             camera looks down -z), so -view.z is its depth and the 3D
//             curvature of the line is that of these points;
//   angle     per point, the dihedral angle in degrees of the mesh edge it
//             lies on (180 flat, smaller sharper), NaN where there is none
//             (a border, an intersection);
//   instance  the Scene::instances index of its surface, and instance_b that
//             of the second surface of an intersection line (-1 otherwise);
//   material  the Scene::materials index of its face nearest the camera, and
//             material_b that of the face on the other side of a material
//             boundary (-1 otherwise, and where unknown);
//   qi        its quantitative invisibility: how many surfaces lie between
//             the camera and it (0: visible). Hidden parts are made only when
//             the host asks for them (RenderContext::max_qi); a chain has one
//             qi, so a line that passes behind a surface is several chains.
struct Polyline {
    std::vector<Vec2> points;
    std::string kind;
    int detector = -1;

    std::vector<Vec3> view;
    std::vector<float> angle;
    int instance = -1, instance_b = -1;
    int material = -1, material_b = -1;
    int qi = 0;
};

}  // namespace toonkit

// projection.h: a world point projected to its pixel through a
// CameraProjection, the way the rasterizer maps it, for tests that place
// points in an image or check a round trip.
#pragma once

#include "toonkit/camera.h"

namespace toonkit::test_support {

// Pixel-space position (x right, y down, pixel centres at +0.5) of a world
// point in x, y; z is its NDC depth under the glTF matrix, w its view depth
// (w <= 0 means behind the camera).
inline Vec4 project_to_pixel(const CameraProjection& projection, const Vec3& world) {
    const DVec3 c = projection.to_camera(DVec3(world));
    const glm::dvec4 p = projection.clip(c);
    const Vec4 ndc = projection.matrix() * Vec4(Vec3(c), 1.0f);
    const glm::dvec2 pixel = projection.pixel(p);
    return Vec4(float(pixel.x), float(pixel.y), ndc.z / ndc.w, float(p.z));
}

}  // namespace toonkit::test_support

// Cameras for the rasterizer's and the projection's tests, set field by
// field (no framing, no file).
#pragma once

#include "toonkit/scene.h"

namespace toonkit::test_support {

inline Camera perspective(float yfov, Mat4 camera_to_world = Mat4(1.0f), float znear = 0.1f) {
    Camera c;
    c.name = "test";
    c.type = Camera::Type::Perspective;
    c.yfov = yfov;
    c.znear = znear;
    c.camera_to_world = camera_to_world;
    return c;
}

inline Camera orthographic(float ymag, float znear = 0.0f) {
    Camera c;
    c.name = "test";
    c.type = Camera::Type::Orthographic;
    c.ymag = ymag;
    c.znear = znear;
    c.zfar = 100.0f;
    return c;
}

}  // namespace toonkit::test_support

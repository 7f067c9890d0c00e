// framing.h (internal): cameras and key lights placed from a bounding box,
// shared by Scene::framing_camera, Scene::default_light and the teapot scene.
#pragma once

#include "toonkit/scene.h"

namespace toonkit {

// Share of each half field of view the framed box may fill.
constexpr float kFramingMargin = 0.9f;

// A perspective camera looking at the centre of [lo, hi] from direction
// `from` (towards the camera, need not be unit), at the nearest distance where
// every corner of the box projects inside kFramingMargin of the image.
Camera frame_bounds(const Vec3& lo, const Vec3& hi, const Vec3& from, float aspect);

// A white directional light coming from the upper left front of `camera`.
Light key_light_for(const Camera& camera);

}  // namespace toonkit

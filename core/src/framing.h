// framing.h (internal): cameras and key lights placed from a bounding box,
// shared by Scene::framing_camera, Scene::default_light and the teapot scene.
#pragma once

#include "toonkit/scene.h"

namespace toonkit {

// A perspective camera looking at the centre of [lo, hi] from direction
// `from` (towards the camera, need not be unit), at the distance where the
// bounding sphere just fits the narrower of the two fields of view.
Camera frame_bounds(const Vec3& lo, const Vec3& hi, const Vec3& from, float aspect);

// A white directional light coming from the upper left front of `camera`.
Light key_light_for(const Camera& camera);

}  // namespace toonkit

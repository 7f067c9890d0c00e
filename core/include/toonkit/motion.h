// toonkit/motion.h: where a frame's surfaces are one frame before and one
// frame after, for the `motion` channel group.
//
// The `motion` group holds Blender's Vector pass, in its convention
// (reference/animation/README.md measures it): in output pixels, x to the
// right and y *up*,
//   motion.X, motion.Y = p(N - 1) - p(N)  (to where the surface point was),
//   motion.Z, motion.W = p(N) - p(N + 1)  (minus the motion to the next frame),
// where p(t) is the point's projection through the camera at frame t. A
// point moves with its instance's transform and, on a skinned or morphed
// mesh, with its vertices; the camera's own motion is in it too. Background
// pixels are 0, and so is every pixel of a render given no FrameMotion (a
// still: nothing moves), or where the point is behind the other frame's
// camera.
#pragma once

#include "toonkit/math.h"
#include "toonkit/scene.h"

#include <vector>

namespace toonkit {

// A posed scene's state at one time, as far as motion needs it.
struct ScenePose {
    Camera camera;                         // the camera the render uses, there
    std::vector<Mat4> object_to_world;     // per Scene::instances entry
    // Per Scene::meshes entry: its vertex positions there when posing moves
    // them (a skin or morph targets: SceneRig::deformers), else empty (the
    // mesh's positions are the same at every time).
    std::vector<std::vector<Vec3>> positions;
};

// `posed` (a scene already posed at some time) seen through `camera` (the
// render's camera there: choose_camera).
ScenePose capture_pose(const Scene& posed, const Camera& camera);

// The poses one frame before and one frame after the rendered one.
struct FrameMotion {
    ScenePose previous, next;
};

// Throws toonkit::Error, naming the scene, unless `pose` fits `scene`: one
// transform per instance, one entry per mesh, each non-empty entry with the
// mesh's vertex count (a pose of another scene, or of one whose meshes were
// edited since, does not).
void check_pose(const Scene& scene, const ScenePose& pose, const char* which);

}  // namespace toonkit

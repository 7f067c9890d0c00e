// test_motion.cpp: the motion channel group (toonkit/motion.h): Blender's
// Vector pass convention from instance, vertex and camera motion, hand
// computed through an orthographic camera; no motion without poses; the
// supersampling resolve in output pixels; poses that do not fit the scene.
#include "toonkit/error.h"
#include "toonkit/motion.h"
#include "toonkit/pipeline.h"
#include "toonkit/raster.h"
#include "toonkit/registry.h"
#include "toonkit/sequence.h"
#include "toonkit/style.h"

#include "tests/cpp/support/test_util.h"

#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

using namespace toonkit;
using toonkit::test_support::error_of;

namespace {

constexpr int kSize = 64;

// A square of side 1 in the z = 0 plane, centred on the origin, seen by an
// orthographic camera on +z with ymag 1 at 64 x 64: 32 pixels a world unit,
// the origin at pixel position (32, 32).
Scene square_scene() {
    Scene scene;
    scene.source = "<square>";
    Mesh mesh;
    mesh.name = "square";
    mesh.positions = {{-0.5f, -0.5f, 0.0f}, {0.5f, -0.5f, 0.0f}, {0.5f, 0.5f, 0.0f}, {-0.5f, 0.5f, 0.0f}};
    mesh.indices = {0, 1, 2, 0, 2, 3};
    finalize_mesh(mesh);
    scene.meshes.push_back(mesh);
    scene.materials.push_back(Material{});
    Instance instance;
    instance.name = "square";
    scene.instances.push_back(instance);
    Camera camera;
    camera.name = "ortho";
    camera.type = Camera::Type::Orthographic;
    camera.ymag = 1.0f;
    camera.camera_to_world = glm::translate(Mat4(1.0f), Vec3(0.0f, 0.0f, 5.0f));
    scene.cameras.push_back(camera);
    scene.lights.push_back(Light{});
    return scene;
}

GBuffer motion_of(const Scene& scene, const FrameMotion* motion) {
    RasterOptions options;
    options.width = options.height = kSize;
    options.groups = {"motion"};
    options.motion = motion;
    return rasterize_gbuffer(scene, scene.cameras[0], options);
}

ScenePose moved(const Scene& scene, Vec3 instance_offset, Vec3 camera_offset) {
    ScenePose pose = capture_pose(scene, scene.cameras[0]);
    pose.object_to_world[0] = glm::translate(Mat4(1.0f), instance_offset);
    pose.camera.camera_to_world = glm::translate(Mat4(1.0f), Vec3(0.0f, 0.0f, 5.0f) + camera_offset);
    return pose;
}

// motion.X..W at a pixel.
std::array<float, 4> at(const GBuffer& g, int x, int y) {
    return {g.plane("motion.X").at(x, y), g.plane("motion.Y").at(x, y), g.plane("motion.Z").at(x, y),
            g.plane("motion.W").at(x, y)};
}

}  // namespace

TEST(Motion, test01_instance_motion_in_blenders_convention) {
    const Scene scene = square_scene();
    // A frame ago the square was 0.25 to the left and 0.125 up; a frame on it
    // will be 0.25 to the right: steady motion of +8 px in x, and 4 px down
    // (y up: -4) coming in.
    FrameMotion motion{moved(scene, {-0.25f, 0.125f, 0.0f}, {}), moved(scene, {0.25f, 0.0f, 0.0f}, {})};
    const GBuffer g = motion_of(scene, &motion);
    for (auto [x, y] : {std::pair{32, 32}, {20, 20}, {45, 40}}) {
        const std::array<float, 4> v = at(g, x, y);
        // X, Y = p(N - 1) - p(N): 8 px to the left, 4 px up (y up: +4).
        EXPECT_NEAR(v[0], -8.0f, 1e-4f) << x << "," << y;
        EXPECT_NEAR(v[1], 4.0f, 1e-4f);
        // Z, W = p(N) - p(N + 1): minus 8 px to the right, no vertical motion.
        EXPECT_NEAR(v[2], -8.0f, 1e-4f);
        EXPECT_NEAR(v[3], 0.0f, 1e-4f);
    }
    EXPECT_EQ(at(g, 2, 2), (std::array<float, 4>{0, 0, 0, 0}));  // background
}

TEST(Motion, test02_camera_motion_moves_the_image_the_other_way) {
    const Scene scene = square_scene();
    // The camera was 0.5 to the right a frame ago: the square was 16 px left.
    FrameMotion motion{moved(scene, {}, {0.5f, 0.0f, 0.0f}), moved(scene, {}, {})};
    const GBuffer g = motion_of(scene, &motion);
    const std::array<float, 4> v = at(g, 32, 32);
    EXPECT_NEAR(v[0], -16.0f, 1e-4f);
    EXPECT_NEAR(v[1], 0.0f, 1e-4f);
    EXPECT_EQ(v[2], 0.0f);  // nothing moves to the next frame: exactly 0
    EXPECT_EQ(v[3], 0.0f);
}

TEST(Motion, test03_deformed_vertices_come_from_the_pose) {
    const Scene scene = square_scene();
    FrameMotion motion{moved(scene, {}, {}), moved(scene, {}, {})};
    // The next frame's vertices 0.5 up: 16 px up, so W = p(N) - p(N + 1) = -16 (y up).
    auto& next = motion.next.positions[0];
    for (const Vec3& p : scene.meshes[0].positions) next.push_back(p + Vec3(0.0f, 0.5f, 0.0f));
    const GBuffer g = motion_of(scene, &motion);
    const std::array<float, 4> v = at(g, 30, 36);
    EXPECT_EQ(v[0], 0.0f);
    EXPECT_EQ(v[1], 0.0f);
    EXPECT_NEAR(v[2], 0.0f, 1e-4f);
    EXPECT_NEAR(v[3], -16.0f, 1e-4f);
}

TEST(Motion, test04_no_poses_no_motion) {
    const Scene scene = square_scene();
    const GBuffer g = motion_of(scene, nullptr);
    for (const char* c : {"motion.X", "motion.Y", "motion.Z", "motion.W"})
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) ASSERT_EQ(g.plane(c).at(x, y), 0.0f) << c;
}

TEST(Motion, test05_supersampled_motion_is_in_output_pixels) {
    const Scene scene = square_scene();
    FrameMotion motion{moved(scene, {-0.25f, 0.125f, 0.0f}, {}), moved(scene, {0.25f, 0.0f, 0.0f}, {})};
    Registry& registry = Registry::global();
    const Style style = Style::default_style(registry);
    for (int ssaa : {1, 2, 3}) {
        RenderOptions options;
        options.width = options.height = kSize;
        options.ssaa = ssaa;
        options.extra_groups = {"motion"};
        options.motion = &motion;
        const Frame frame = render(scene, style, options, registry);
        const std::array<float, 4> v = at(frame.aovs, 32, 32);
        EXPECT_NEAR(v[0], -8.0f, 1e-4f) << "ssaa " << ssaa;
        EXPECT_NEAR(v[1], 4.0f, 1e-4f);
        EXPECT_NEAR(v[2], -8.0f, 1e-4f);
        EXPECT_NEAR(v[3], 0.0f, 1e-4f);
    }
}

TEST(Motion, test06_a_pose_of_another_scene_is_refused) {
    const Scene scene = square_scene();
    FrameMotion motion{moved(scene, {}, {}), moved(scene, {}, {})};
    motion.previous.object_to_world.push_back(Mat4(1.0f));
    EXPECT_EQ(error_of([&] { motion_of(scene, &motion); }),
              "<square>: motion: the previous frame's pose: has 2 instance transforms for the scene's 1 instances");
    motion.previous.object_to_world.pop_back();
    motion.next.positions[0] = {Vec3(0.0f)};
    EXPECT_EQ(error_of([&] { motion_of(scene, &motion); }),
              "<square>: motion: the next frame's pose: has 1 positions for mesh 'square', which has 4 vertices");
}

TEST(Motion, test07_a_shot_hands_each_frame_the_poses_beside_it) {
    // A shot of a scene without a rig: nothing moves, motion is 0; the shot
    // computes motion only when the group is asked for.
    const Scene scene = square_scene();
    Registry& registry = Registry::global();
    const Style style = Style::default_style(registry);
    RenderOptions options;
    options.width = options.height = kSize;
    options.extra_groups = {"motion"};
    Shot shot(scene, {}, 24.0, options);
    EXPECT_TRUE(shot.computes_motion());
    const Frame frame = shot.render(5, style, registry);
    EXPECT_EQ(at(frame.aovs, 32, 32), (std::array<float, 4>{0, 0, 0, 0}));
    options.extra_groups.clear();
    Shot without(scene, {}, 24.0, options);
    EXPECT_FALSE(without.computes_motion());
    EXPECT_FALSE(without.render(5, style, registry).aovs.has("motion.X"));
    EXPECT_EQ(error_of([&] { Shot bad(scene, {}, 0.0, options); }),
              "<square>: shot: fps must be a positive number of frames a second");
}

// test_camera.cpp: the one camera model (toonkit/camera.h): glTF's
// projection matrices, and world -> pixel -> world round trips for
// perspective and orthographic cameras.
#include "tests/cpp/support/projection.h"
#include "tests/cpp/support/test_cameras.h"
#include "toonkit/camera.h"

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <cmath>

using namespace toonkit;
using toonkit::test_support::orthographic;
using toonkit::test_support::perspective;
using toonkit::test_support::project_to_pixel;

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

TEST(Projection, test01_matrices_follow_gltf) {
    // The images' aspects: 2 (200x100) and 1.5 (300x200).
    Camera cam = perspective(float(kPi / 2), Mat4(1.0f), 0.5f);
    Mat4 m = CameraProjection(cam, 200, 100).matrix();
    EXPECT_FLOAT_EQ(m[0][0], 0.5f);
    EXPECT_FLOAT_EQ(m[1][1], 1.0f);
    EXPECT_FLOAT_EQ(m[2][2], -1.0f);   // infinite far plane
    EXPECT_FLOAT_EQ(m[3][2], -1.0f);   // -2 znear
    EXPECT_FLOAT_EQ(m[2][3], -1.0f);
    cam.zfar = 10.0f;
    m = CameraProjection(cam, 200, 100).matrix();
    const Vec4 at_near = m * Vec4(0, 0, -0.5f, 1), at_far = m * Vec4(0, 0, -10, 1);
    EXPECT_FLOAT_EQ(at_near.z / at_near.w, -1.0f);
    EXPECT_FLOAT_EQ(at_far.z / at_far.w, 1.0f);
    Camera ortho = orthographic(2.0f, 1.0f);
    m = CameraProjection(ortho, 300, 200).matrix();
    EXPECT_FLOAT_EQ(m[0][0], 1.0f / 3.0f);
    EXPECT_FLOAT_EQ(m[1][1], 0.5f);
    EXPECT_FLOAT_EQ((m * Vec4(0, 0, -1, 1)).z, -1.0f);
    EXPECT_FLOAT_EQ((m * Vec4(0, 0, -100, 1)).z, 1.0f);
}

TEST(Projection, test02_pixel_round_trip) {
    // 90 degree camera, 200x100: (1, 0.5, -2) is at x = (0.5 + 0.5 * 0.25) * 200.
    const Mat4 c2w = glm::translate(Mat4(1.0f), Vec3(3, 0, 0));
    const Camera cam = perspective(float(kPi / 2), c2w);
    const CameraProjection projection(cam, 200, 100);
    const Vec4 p = project_to_pixel(projection, Vec3(4, 0.5f, -2));
    EXPECT_FLOAT_EQ(p.x, 125.0f);
    EXPECT_FLOAT_EQ(p.y, 37.5f);
    EXPECT_FLOAT_EQ(p.w, 2.0f);
    EXPECT_LE(project_to_pixel(projection, Vec3(3, 0, 1)).w, 0.0f);  // behind
    const Vec3 back = projection.unproject(125.0f, 37.5f, 2.0f);
    EXPECT_NEAR(back.x, 4.0f, 1e-6f);
    EXPECT_NEAR(back.y, 0.5f, 1e-6f);
    EXPECT_NEAR(back.z, -2.0f, 1e-6f);
    const Vec3 eye = projection.eye_direction(back);
    EXPECT_NEAR(glm::length(eye - glm::normalize(Vec3(-1, -0.5f, 2))), 0.0f, 1e-6f);

    const Camera ortho = orthographic(2.0f);
    const CameraProjection ortho_projection(ortho, 100, 50);
    const Vec4 q = project_to_pixel(ortho_projection, Vec3(2, -1, -7));  // xmag 4: x = 2 -> 3/4 of the width
    EXPECT_FLOAT_EQ(q.x, 75.0f);
    EXPECT_FLOAT_EQ(q.y, 37.5f);
    EXPECT_FLOAT_EQ(q.w, 7.0f);
    const Vec3 r = ortho_projection.unproject(75.0f, 37.5f, 7.0f);
    EXPECT_NEAR(glm::length(r - Vec3(2, -1, -7)), 0.0f, 1e-6f);
    EXPECT_EQ(ortho_projection.eye_direction(r), Vec3(0, 0, 1));
}

TEST(Projection, test03_one_unprojector_for_many_pixels_round_trips) {
    // What a shader does per tile: one CameraProjection, many pixels. Every
    // point projected to its pixel comes back to itself, and the eye
    // direction points at the eye (perspective) or along the view axis
    // (orthographic), for a camera turned and moved off the origin.
    Mat4 c2w = glm::translate(Mat4(1.0f), Vec3(1, -2, 5));
    c2w = glm::rotate(c2w, 0.4f, glm::normalize(Vec3(1, 2, 0.5f)));
    const Camera persp = perspective(0.9f, c2w);
    Camera ortho = orthographic(3.0f);
    ortho.camera_to_world = c2w;
    uint32_t state = 12345;
    auto uniform = [&] {
        state = state * 1664525u + 1013904223u;
        return float(state >> 8) / float(1 << 24);
    };
    for (const Camera* cam : {&persp, static_cast<const Camera*>(&ortho)}) {
        const CameraProjection projection(*cam, 320, 200);
        for (int i = 0; i < 200; ++i) {
            const Vec3 camera_point(uniform() * 2 - 1, uniform() * 1.2f - 0.6f, -(1.0f + 9.0f * uniform()));
            const Vec3 world(cam->camera_to_world * Vec4(camera_point, 1.0f));
            const Vec4 p = project_to_pixel(projection, world);
            const Vec3 back = projection.unproject(p.x, p.y, p.w);
            EXPECT_NEAR(glm::length(back - world), 0.0f, 2e-5f * glm::length(world - cam->position()));
            const Vec3 eye = projection.eye_direction(back);
            const Vec3 expected = cam->type == Camera::Type::Perspective
                                      ? glm::normalize(cam->position() - back)
                                      : glm::normalize(Vec3(cam->camera_to_world[2]));
            EXPECT_NEAR(glm::length(eye - expected), 0.0f, 1e-6f);
            // One made for this pixel alone (surface_at of a camera) gives the same bits.
            EXPECT_EQ(CameraProjection(*cam, 320, 200).unproject(p.x, p.y, p.w), back);
        }
    }
}

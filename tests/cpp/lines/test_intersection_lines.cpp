// Intersection lines (object_lines.h, ObjectEdgeKind::Intersection, and the
// intersection plugin): two crossing boxes, whose surfaces cross along six
// edges of their overlap box, and a sphere sunk in a plane, which cross on a
// circle.
#define TOONKIT_PLUGIN_STATIC
#include "plugins/edges/intersection.cpp"

#include "tests/cpp/support/depth_frame.h"
#include "toonkit/camera.h"
#include "toonkit/loaders.h"
#include "toonkit/object_lines.h"
#include "toonkit/plugin_host.h"
#include "toonkit/raster.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <glm/gtc/matrix_transform.hpp>

#include <cmath>

using namespace toonkit;

namespace {

constexpr int W = 320, H = 240;

Camera looking_at(Vec3 eye, Vec3 target) {
    Camera camera;
    camera.yfov = 0.7f;
    camera.znear = 0.1f;
    camera.camera_to_world = glm::inverse(glm::lookAt(eye, target, Vec3(0, 0, 1)));
    return camera;
}

Instance instance_of(uint32_t mesh, uint32_t id, const Mat4& m) {
    Instance i;
    i.mesh = mesh;
    i.object_id = id;
    i.object_to_world = m;
    return i;
}

// A = [-1, 1]^3; B the same box moved by kOffset, so the overlap is
// [-0.3, 1] x [-0.45, 1] x [-0.6, 1]. The offsets are not round, so no
// crossing falls on a triangle's edge.
const Vec3 kOffset(0.7f, 0.55f, 0.4f);

Scene crossing_boxes() {
    Scene scene;
    scene.source = "<crossing boxes>";
    scene.meshes.push_back(make_cube_mesh(2.0f));
    scene.materials.push_back(Material{});
    scene.instances = {instance_of(0, 1, Mat4(1.0f)), instance_of(0, 2, glm::translate(Mat4(1.0f), kOffset))};
    scene.cameras.push_back(looking_at(Vec3(6.0f, -7.0f, 5.0f), Vec3(0.3f, 0.2f, 0.2f)));
    return scene;
}

GBuffer render_depth(const Scene& scene) { return test_support::depth_and_ids(scene, W, H); }

std::vector<Vec3> world_points(const Scene& scene, const Polyline& line) {
    const DMat4 to_world = glm::inverse(CameraProjection(scene.cameras[0], W, H).world_to_camera());
    std::vector<Vec3> out;
    for (const Vec3& v : line.view) out.push_back(Vec3(to_world * glm::dvec4(DVec3(v), 1.0)));
    return out;
}

double length3(const std::vector<Vec3>& p) {
    double sum = 0;
    for (size_t i = 1; i < p.size(); ++i) sum += glm::length(p[i] - p[i - 1]);
    return sum;
}

double distance_to_segment(Vec3 p, Vec3 a, Vec3 b) {
    const Vec3 d = b - a;
    const float t = std::clamp(glm::dot(p - a, d) / glm::dot(d, d), 0.0f, 1.0f);
    return glm::length(p - (a + t * d));
}

}  // namespace

TEST(IntersectionLines, test01_two_crossing_boxes_meet_on_six_edges_of_their_overlap) {
    const Scene scene = crossing_boxes();
    const GBuffer g = render_depth(scene);
    ObjectLineOptions options;
    options.max_qi = 8;  // the back of the loop too
    ObjectLineStats stats;
    const auto lines = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Intersection, options, &stats);
    ASSERT_FALSE(lines.empty());
    // By hand: the points on both surfaces are those of the overlap box
    // [lo, hi] with one coordinate on A's face (hi = 1) and another on B's
    // (lo = -1 + offset): the six edges of the overlap box between such
    // faces, a closed skew hexagon of length 2 (1.3 + 1.45 + 1.6) = 8.7.
    const Vec3 lo = Vec3(-1.0f) + kOffset, hi(1.0f);
    std::vector<std::pair<Vec3, Vec3>> edges;
    for (int i = 0; i < 3; ++i)        // coordinate on A's face
        for (int j = 0; j < 3; ++j) {  // coordinate on B's face
            if (i == j) continue;
            const int k = 3 - i - j;  // the one that runs
            Vec3 a, b;
            a[i] = b[i] = hi[i];
            a[j] = b[j] = lo[j];
            a[k] = lo[k];
            b[k] = hi[k];
            edges.emplace_back(a, b);
        }
    double drawn = 0;
    for (const Polyline& l : lines) {
        EXPECT_EQ(l.kind, "intersection");
        EXPECT_EQ(l.instance, 0);
        EXPECT_EQ(l.instance_b, 1);
        EXPECT_EQ(l.material, 0);
        for (float angle : l.angle) EXPECT_TRUE(std::isnan(angle));
        const auto p = world_points(scene, l);
        for (const Vec3& q : p) {
            double nearest = INFINITY;
            for (const auto& [a, b] : edges) nearest = std::min(nearest, distance_to_segment(q, a, b));
            EXPECT_LT(nearest, 1e-4) << q.x << "," << q.y << "," << q.z;
        }
        drawn += length3(p);
    }
    // Every sample of the loop drawn once, visible or hidden (float view
    // positions: 1e-4 of a unit).
    EXPECT_NEAR(drawn, 8.7, 1e-3);
    // Both sides of the loop are seen from this camera: some of it visible,
    // some behind a box.
    bool visible = false, hidden = false;
    for (const Polyline& l : lines) (l.qi == 0 ? visible : hidden) = true;
    EXPECT_TRUE(visible);
    EXPECT_TRUE(hidden);
    // Visible parts only, when hidden lines are not asked for.
    for (const Polyline& l : object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Intersection, {}))
        EXPECT_EQ(l.qi, 0);
}

TEST(IntersectionLines, test02_a_sphere_sunk_in_a_plane_meets_it_on_a_circle) {
    // Unit sphere with its centre 0.6 below the plane z = 0: a circle of
    // radius sqrt(1 - 0.6^2) = 0.8. The sphere's triangles lie inside the
    // sphere, down to the plane nearest its centre at distance d_min, so a
    // point of the line has |p - centre| in [d_min, 1] and its distance from
    // the axis is in [sqrt(d_min^2 - 0.36), 0.8].
    Scene scene;
    scene.source = "<sphere in a plane>";
    scene.meshes.push_back(make_plane_mesh(4.0f, 1));
    scene.meshes.push_back(make_sphere_mesh(1.0f, 32, 64));
    scene.materials.push_back(Material{});
    const Vec3 centre(0.0f, 0.0f, -0.6f);
    // Turned a little about the axis, so that no meridian lies on the
    // plane's diagonal (a crossing on an edge of both).
    scene.instances = {instance_of(0, 1, Mat4(1.0f)),
                       instance_of(1, 2, glm::rotate(glm::translate(Mat4(1.0f), centre), 0.1f, Vec3(0, 0, 1)))};
    scene.cameras.push_back(looking_at(Vec3(0.5f, -4.0f, 3.0f), Vec3(0.0f)));
    const Mesh& sphere = scene.meshes[1];
    double d_min = 1.0;
    for (size_t t = 0; t < sphere.triangle_count(); ++t) {
        const Vec3 a = sphere.positions[sphere.indices[3 * t]], b = sphere.positions[sphere.indices[3 * t + 1]],
                   c = sphere.positions[sphere.indices[3 * t + 2]];
        const Vec3 n = glm::cross(b - a, c - a);
        if (glm::length(n) > 0.0f) d_min = std::min(d_min, double(std::abs(glm::dot(glm::normalize(n), a))));
    }
    const double r_min = std::sqrt(d_min * d_min - 0.36);
    const GBuffer g = render_depth(scene);
    ObjectLineOptions options;
    options.max_qi = 4;
    const auto lines = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Intersection, options);
    ASSERT_FALSE(lines.empty());
    double drawn = 0;
    for (const Polyline& l : lines) {
        EXPECT_EQ(l.instance, 0);  // the plane
        EXPECT_EQ(l.instance_b, 1);
        const auto p = world_points(scene, l);
        for (const Vec3& q : p) {
            EXPECT_NEAR(q.z, 0.0f, 1e-4f);
            const double r = std::hypot(double(q.x), double(q.y));
            EXPECT_GE(r, r_min - 1e-4);
            EXPECT_LE(r, 0.8 + 1e-4);
        }
        drawn += length3(p);
    }
    // A closed polygon between the two circles: longer than the inner one's
    // inscribed 64-gon, shorter than the outer circle.
    EXPECT_GT(drawn, 2 * 64 * r_min * std::sin(M_PI / 64));
    EXPECT_LT(drawn, 2 * M_PI * 0.8);
    // The front half visible, the back half behind the sphere (qi 1).
    for (const Polyline& l : lines) EXPECT_LE(l.qi, 1);
}

TEST(IntersectionLines, test03_self_intersection_and_the_plugin) {
    // One mesh: the two boxes as one mesh of 24 triangles crosses itself on
    // the same loop; triangles sharing a vertex (a box's own) do not count.
    const Scene boxes = crossing_boxes();
    Scene scene = boxes;
    Mesh joined = boxes.meshes[0];
    const Mesh& cube = boxes.meshes[0];
    const uint32_t base = uint32_t(joined.positions.size());
    for (const Vec3& p : cube.positions) joined.positions.push_back(p + kOffset);
    for (const Vec3& n : cube.normals) joined.normals.push_back(n);
    for (const Vec2& uv : cube.uvs) joined.uvs.push_back(uv);
    for (uint32_t i : cube.indices) joined.indices.push_back(base + i);
    scene.meshes = {joined};
    scene.instances.resize(1);
    const GBuffer g = render_depth(scene);
    RasterStats raster;
    PassReport report;
    RenderContext ctx{scene, scene.cameras[0], make_frame_view(g, raster), W, H, 1, &report};
    ctx.max_qi = 8;
    std::vector<Polyline> out;
    IntersectionLines::create(default_params(IntersectionLines::info().params))->lines(ctx, out);
    ASSERT_FALSE(out.empty());
    double drawn = 0;
    for (const Polyline& l : out) {
        EXPECT_EQ(l.kind, "intersection");
        EXPECT_EQ(l.instance, 0);
        EXPECT_EQ(l.instance_b, 0);
        drawn += length3(world_points(scene, l));
    }
    EXPECT_NEAR(drawn, 8.7, 1e-3);
    // The same lines for one thread as for many.
    ObjectLineOptions options;
    options.max_qi = 8;
    const auto parallel = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Intersection, options);
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    const auto serial = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Intersection, options);
    ASSERT_EQ(parallel.size(), serial.size());
    for (size_t i = 0; i < serial.size(); ++i) {
        EXPECT_EQ(parallel[i].points, serial[i].points);
        EXPECT_EQ(parallel[i].qi, serial[i].qi);
    }
}

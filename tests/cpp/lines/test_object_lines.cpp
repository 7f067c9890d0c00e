// Object-space lines (object_lines.h, and the silhouette, crease and border
// plugins) on a cube in front of a plane whose top border runs behind the
// cube: hidden parts are not drawn, visible ones are not dashed.
#define TOONKIT_PLUGIN_STATIC
#include "plugins/edges/border.cpp"
#include "plugins/edges/crease.cpp"
#include "plugins/edges/silhouette.cpp"

#include "tests/cpp/support/depth_frame.h"
#include "tests/cpp/support/projection.h"
#include "toonkit/camera.h"
#include "toonkit/loaders.h"
#include "toonkit/object_lines.h"
#include "toonkit/plugin_host.h"
#include "toonkit/raster.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <glm/gtc/matrix_transform.hpp>

#include <cmath>
#include <map>
#include <thread>

using namespace toonkit;
using toonkit::test_support::project_to_pixel;

namespace {

constexpr int W = 320, H = 240;

// Cube (size 2, turned 30 degrees about Y and 20 about X so three faces show)
// at the origin; plane 6 x 6 at z = -3 whose top border is at y = 0.5,
// behind the cube. Camera on +Z looking at the origin; everything multiplied
// by `scale` and moved by `offset` (the lines must not change).
Scene cube_and_plane(double scale = 1.0, Vec3 offset = Vec3(0.0f)) {
    Scene scene;
    scene.source = "<cube and plane>";
    scene.meshes.push_back(make_cube_mesh(2.0f));
    scene.meshes.push_back(make_plane_mesh(6.0f, 1));
    scene.materials.push_back(Material{});
    const Mat4 s = glm::scale(Mat4(1.0f), Vec3(float(scale)));
    const Mat4 t = glm::translate(Mat4(1.0f), offset);
    Instance cube;
    cube.mesh = 0;
    cube.object_id = 1;
    cube.object_to_world = t * s * glm::rotate(Mat4(1.0f), glm::radians(20.0f), Vec3(1, 0, 0)) *
                           glm::rotate(Mat4(1.0f), glm::radians(30.0f), Vec3(0, 1, 0));
    Instance plane;
    plane.mesh = 1;
    plane.object_id = 2;
    plane.object_to_world = t * s * glm::translate(Mat4(1.0f), Vec3(0.0f, -2.5f, -3.0f));
    scene.instances = {cube, plane};
    Camera camera;
    camera.yfov = 0.9f;
    camera.znear = 0.1f * float(scale);
    camera.camera_to_world = t * s * glm::translate(Mat4(1.0f), Vec3(0.0f, 0.0f, 10.0f));
    camera.camera_to_world[0] = Vec4(1, 0, 0, 0);  // no scale in the camera's axes
    camera.camera_to_world[1] = Vec4(0, 1, 0, 0);
    camera.camera_to_world[2] = Vec4(0, 0, 1, 0);
    scene.cameras.push_back(camera);
    return scene;
}

GBuffer render_depth(const Scene& scene) { return test_support::depth_and_ids(scene, W, H); }

double length(const Polyline& line) {
    double sum = 0;
    for (size_t i = 1; i < line.points.size(); ++i) sum += glm::length(line.points[i] - line.points[i - 1]);
    return sum;
}

double total_length(const std::vector<Polyline>& lines) {
    double sum = 0;
    for (const Polyline& l : lines) sum += length(l);
    return sum;
}

// True when every pixel within `margin` of (x, y) shows object `id`.
bool deep_inside(const GBuffer& g, Vec2 p, float id, int margin) {
    const int x = int(std::floor(p.x)), y = int(std::floor(p.y));
    for (int dy = -margin; dy <= margin; ++dy)
        for (int dx = -margin; dx <= margin; ++dx)
            if (g.plane("id.object").clamped(x + dx, y + dy) != id) return false;
    return true;
}

// The projected length of the cube's edges that touch a front-facing face
// (front = true: the visible ones of a convex solid) or do not (the three at
// the back).
double cube_edge_length(const Scene& scene, bool front) {
    const Camera& camera = scene.cameras[0];
    const CameraProjection projection(camera, W, H);
    const Mat4& m = scene.instances[0].object_to_world;
    double sum = 0;
    for (int axis = 0; axis < 3; ++axis)
        for (int a = -1; a <= 1; a += 2)
            for (int b = -1; b <= 1; b += 2) {
                Vec3 p0(0.0f), p1(0.0f), n1(0.0f), n2(0.0f);
                const int u = (axis + 1) % 3, v = (axis + 2) % 3;
                p0[axis] = -1;
                p1[axis] = 1;
                p0[u] = p1[u] = float(a);
                p0[v] = p1[v] = float(b);
                n1[u] = float(a);
                n2[v] = float(b);
                const Vec3 w0 = Vec3(m * Vec4(p0, 1)), w1 = Vec3(m * Vec4(p1, 1));
                const Vec3 mid = 0.5f * (w0 + w1);
                // Towards the eye point, or along the view axis when orthographic.
                const Vec3 to_eye = camera.type == Camera::Type::Orthographic ? Vec3(camera.camera_to_world[2])
                                                                              : camera.position() - mid;
                auto faces_eye = [&](Vec3 n) { return glm::dot(Vec3(m * Vec4(n, 0)), to_eye) > 0.0f; };
                if ((faces_eye(n1) || faces_eye(n2)) != front) continue;
                const Vec4 q0 = project_to_pixel(projection, w0), q1 = project_to_pixel(projection, w1);
                sum += glm::length(Vec2(q1) - Vec2(q0));
            }
    return sum;
}

}  // namespace

TEST(ObjectLines, test01_cube_silhouette_is_one_closed_visible_loop) {
    const Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    ObjectLineStats stats;
    const auto lines = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Silhouette, {}, &stats);
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_EQ(lines[0].kind, "silhouette");
    // Six silhouette edges of a cube seen with three faces, chained closed.
    EXPECT_EQ(stats.selected, 6u);
    ASSERT_GE(lines[0].points.size(), 7u);
    EXPECT_LT(glm::length(lines[0].points.front() - lines[0].points.back()), 1e-3f);
}

TEST(ObjectLines, test02_cube_creases_visible_edges_only) {
    const Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    ObjectLineStats stats;
    const auto lines = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Crease, {}, &stats);
    EXPECT_EQ(stats.selected, 12u);  // every cube edge is 90 degrees; the plane has none
    // The nine visible edges, whole: the half-pixel sampling may shorten each
    // end by up to half a pixel.
    const double expected = cube_edge_length(scene, true);
    EXPECT_NEAR(total_length(lines), expected, 9.0) << expected;
    EXPECT_LT(total_length(lines), expected + 1e-3);
    // Chains break at the four corners where three visible edges meet: the
    // three inner edges alone, the outline in three two-edge pieces.
    EXPECT_EQ(lines.size(), 6u);
}

TEST(ObjectLines, test03_plane_border_hidden_behind_the_cube_not_dashed) {
    const Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    const auto lines = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Border, {}, nullptr);
    // The rim is one loop broken once by the cube: one open chain.
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_GT(glm::length(lines[0].points.front() - lines[0].points.back()), 10.0f);
    for (const Polyline& l : lines)
        for (size_t i = 1; i < l.points.size(); ++i)
            for (int k = 0; k <= 8; ++k) {
                const Vec2 p = glm::mix(l.points[i - 1], l.points[i], float(k) / 8.0f);
                EXPECT_FALSE(deep_inside(g, p, 1.0f, 2)) << "border drawn over the cube at " << p.x << "," << p.y;
            }
}

TEST(ObjectLines, test04_lines_do_not_depend_on_scale_or_position) {
    const Scene base = cube_and_plane();
    const auto reference = object_lines(base, base.cameras[0], render_depth(base), ObjectEdgeKind::Border, {});
    for (auto [scale, offset] : {std::pair{1e-3, Vec3(0.0f)}, std::pair{1e4, Vec3(0.0f)},
                                 std::pair{1.0, Vec3(1e5f, 0.0f, 0.0f)}}) {
        const Scene scene = cube_and_plane(scale, offset);
        const auto lines = object_lines(scene, scene.cameras[0], render_depth(scene), ObjectEdgeKind::Border, {});
        ASSERT_EQ(lines.size(), reference.size()) << scale;
        EXPECT_NEAR(total_length(lines), total_length(reference), 1.0) << scale;
    }
}

TEST(ObjectLines, test05_plugins_emit_their_kind) {
    const Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    RasterStats raster;
    PassReport report;
    RenderContext ctx{scene, scene.cameras[0], make_frame_view(g, raster), W, H, 1, &report};
    std::vector<Polyline> out;
    SilhouetteLines::create(default_params(SilhouetteLines::info().params))->lines(ctx, out);
    ASSERT_FALSE(out.empty());
    EXPECT_EQ(out[0].kind, "silhouette");
    CreaseLines::create(default_params(CreaseLines::info().params))->lines(ctx, out);
    EXPECT_EQ(out[0].kind, "crease");
    // angle 80: the cube's 90-degree edges are no longer creases.
    Params sharp = default_params(CreaseLines::info().params);
    sharp.set("angle", 80.0);
    CreaseLines::create(sharp)->lines(ctx, out);
    EXPECT_TRUE(out.empty());
    BorderLines::create(default_params(BorderLines::info().params))->lines(ctx, out);
    EXPECT_EQ(out.size(), 1u);
    EXPECT_EQ(plugin_info<BorderLines>().output, EdgeOutput::Lines);
}

namespace {

bool same_lines(const std::vector<Polyline>& a, const std::vector<Polyline>& b) {
    if (a.size() != b.size()) return false;
    for (size_t i = 0; i < a.size(); ++i)
        if (a[i].kind != b[i].kind || a[i].points != b[i].points) return false;
    return true;
}

}  // namespace

TEST(ObjectLines, test06_topology_built_once_for_every_kind_and_frame) {
    const Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    clear_object_line_cache();
    for (int frame = 0; frame < 2; ++frame)
        for (ObjectEdgeKind kind : {ObjectEdgeKind::Silhouette, ObjectEdgeKind::Crease, ObjectEdgeKind::Border})
            object_lines(scene, scene.cameras[0], g, kind, {});
    const ObjectLineCacheStats s = object_line_cache_stats();
    EXPECT_EQ(s.builds, 2u);     // the cube and the plane
    EXPECT_EQ(s.hits, 2u * 5u);  // then each again for the five other calls
    EXPECT_EQ(s.meshes, 2u);
    EXPECT_GT(s.bytes, 0u);
    // A copy of the scene has the same meshes: nothing to build.
    const Scene copy = scene;
    object_lines(copy, copy.cameras[0], g, ObjectEdgeKind::Crease, {});
    EXPECT_EQ(object_line_cache_stats().builds, 2u);
}

TEST(ObjectLines, test07_an_edited_mesh_is_not_served_stale_topology) {
    Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    clear_object_line_cache();
    const auto before = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Crease, {});
    // Move one cube corner (all three split copies of it) well outward: the
    // edges there stop being 90-degree creases, others change length.
    Mesh& cube = scene.meshes[0];
    const Vec3 corner = cube.positions[cube.indices[0]];
    for (Vec3& p : cube.positions)
        if (p == corner) p *= 1.6f;
    const auto edited = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Crease, {});
    EXPECT_EQ(object_line_cache_stats().builds, 3u);  // cube, plane, edited cube
    EXPECT_FALSE(same_lines(edited, before));
    // What a fresh process would draw.
    clear_object_line_cache();
    EXPECT_TRUE(same_lines(edited, object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Crease, {})));

    // An edit of the indices alone: split the cube's first corner off its
    // neighbours (a new vertex at the same place would weld back, so move it
    // a little): the faces there open, so the cube gets border edges.
    const auto border_before = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Border, {});
    cube.positions.push_back(cube.positions[cube.indices[0]] + Vec3(1e-3f));
    cube.normals.push_back(cube.normals[cube.indices[0]]);
    cube.indices[0] = uint32_t(cube.positions.size() - 1);
    ObjectLineStats stats;
    const auto border_after = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Border, {}, &stats);
    EXPECT_FALSE(same_lines(border_after, border_before));
    EXPECT_GT(stats.selected, 4u);  // the plane's rim and the opened faces' edges
    clear_object_line_cache();
    EXPECT_TRUE(same_lines(border_after, object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Border, {})));
}

TEST(ObjectLines, test08_concurrent_calls_agree_with_serial_ones) {
    const Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    const ObjectEdgeKind kinds[3] = {ObjectEdgeKind::Silhouette, ObjectEdgeKind::Crease, ObjectEdgeKind::Border};
    std::vector<Polyline> serial[3];
    clear_object_line_cache();
    for (int k = 0; k < 3; ++k) serial[k] = object_lines(scene, scene.cameras[0], g, kinds[k], {});
    for (int round = 0; round < 20; ++round) {
        if (round % 2 == 0) clear_object_line_cache();  // builds racing, then views shared
        std::vector<Polyline> got[6];
        std::vector<std::thread> threads;
        for (int i = 0; i < 6; ++i)
            threads.emplace_back([&, i] { got[i] = object_lines(scene, scene.cameras[0], g, kinds[i % 3], {}); });
        for (auto& t : threads) t.join();
        for (int i = 0; i < 6; ++i) EXPECT_TRUE(same_lines(got[i], serial[i % 3])) << "round " << round << " call " << i;
    }
}

TEST(ObjectLines, test09_an_edge_projecting_billions_of_pixels_long_is_sampled_on_the_image_only) {
    // One triangle whose corner A sits just in front of the near plane, far to
    // the side: the edges from A project about 4e9 px long (2 samples per
    // pixel would pass INT_MAX and take minutes); only their part on the
    // image may be sampled, and that part is drawn.
    Scene scene;
    scene.source = "<sliver at the near plane>";
    Mesh mesh;
    mesh.positions = {Vec3(1e5f, 0.0f, -0.0100001f), Vec3(-0.5f, -0.5f, -5.0f), Vec3(0.5f, 0.8f, -5.0f)};
    mesh.indices = {0, 1, 2};
    finalize_mesh(mesh);
    scene.meshes.push_back(mesh);
    scene.materials.push_back(Material{});
    Material& m = scene.materials.back();
    m.double_sided = true;
    Instance instance;
    instance.mesh = 0;
    instance.object_id = 1;
    scene.instances.push_back(instance);
    Camera camera;
    camera.yfov = 0.9f;
    camera.znear = 0.01f;
    scene.cameras.push_back(camera);
    const GBuffer g = render_depth(scene);

    ObjectLineStats stats;
    const auto lines = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Border, {}, &stats);
    EXPECT_EQ(stats.selected, 3u);
    ASSERT_FALSE(lines.empty());
    double drawn = 0.0;
    for (const Polyline& l : lines)
        for (const Vec2& p : l.points) {
            EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y));
            // Pieces end at the last visible sample: on the image (+- 1 px).
            EXPECT_GE(p.x, -1.0f);
            EXPECT_LE(p.x, float(W) + 1.0f);
            EXPECT_GE(p.y, -1.0f);
            EXPECT_LE(p.y, float(H) + 1.0f);
        }
    drawn = total_length(lines);
    // B-C (about 1.4 units at distance 5, on the image) and the two long edges
    // across it: more than the short edge alone.
    EXPECT_GT(drawn, 100.0);
}

// ---------------------------------------------------------------------------
// What lines carry (lines.h), material boundaries, hidden lines (issue 26).

namespace {

// The cube of cube_and_plane with its +Y face (the top, turned towards the
// camera) of material 1 and the rest of material 0.
Scene two_material_cube() {
    Scene scene = cube_and_plane();
    scene.materials.push_back(Material{});
    Mesh& cube = scene.meshes[0];
    cube.triangle_materials.assign(cube.triangle_count(), 0);
    for (size_t t = 0; t < cube.triangle_count(); ++t) {
        bool top = true;
        for (int k = 0; k < 3; ++k) top = top && cube.positions[cube.indices[3 * t + k]].y > 0.5f;
        if (top) cube.triangle_materials[t] = 1;
    }
    return scene;
}

// The cube of cube_and_plane at z = -3 behind `planes` planes (6 x 6, at
// z = 0, -1, ...) that cover it whole from the camera.
Scene cube_behind_planes(int planes) {
    Scene scene = cube_and_plane();
    scene.instances[0].object_to_world =
        glm::translate(Mat4(1.0f), Vec3(0.0f, 0.0f, -3.0f)) * scene.instances[0].object_to_world;
    scene.instances.resize(1);
    for (int k = 0; k < planes; ++k) {
        Instance plane;
        plane.mesh = 1;
        plane.object_id = uint32_t(2 + k);
        plane.object_to_world = glm::translate(Mat4(1.0f), Vec3(0.0f, 0.0f, -float(k)));
        scene.instances.push_back(plane);
    }
    return scene;
}

double length_with_qi(const std::vector<Polyline>& lines, int qi) {
    double sum = 0;
    for (const Polyline& l : lines)
        if (l.qi == qi) sum += length(l);
    return sum;
}

std::vector<Polyline> with_qi(const std::vector<Polyline>& lines, int qi) {
    std::vector<Polyline> out;
    for (const Polyline& l : lines)
        if (l.qi == qi) out.push_back(l);
    return out;
}

}  // namespace

TEST(ObjectLines, test10_points_carry_their_camera_space_position) {
    const Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    const CameraProjection projection(scene.cameras[0], W, H);
    for (ObjectEdgeKind kind : {ObjectEdgeKind::Silhouette, ObjectEdgeKind::Crease, ObjectEdgeKind::Border}) {
        const auto lines = object_lines(scene, scene.cameras[0], g, kind, {});
        ASSERT_FALSE(lines.empty());
        for (const Polyline& l : lines) {
            ASSERT_EQ(l.view.size(), l.points.size());
            ASSERT_EQ(l.angle.size(), l.points.size());
            for (size_t i = 0; i < l.points.size(); ++i) {
                // In front of the camera (looking down -z), and where the point is drawn.
                EXPECT_LT(l.view[i].z, 0.0f);
                const Vec2 p = projection.pixel_through_matrix(DVec3(l.view[i]));
                EXPECT_NEAR(p.x, l.points[i].x, 1e-2f);
                EXPECT_NEAR(p.y, l.points[i].y, 1e-2f);
            }
        }
    }
}

TEST(ObjectLines, test11_a_cubes_creases_are_90_degrees_a_border_has_no_angle) {
    const Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    for (ObjectEdgeKind kind : {ObjectEdgeKind::Silhouette, ObjectEdgeKind::Crease})
        for (const Polyline& l : object_lines(scene, scene.cameras[0], g, kind, {}))
            for (float angle : l.angle) EXPECT_NEAR(angle, 90.0f, 1e-3f) << to_string(kind);
    for (const Polyline& l : object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Border, {}))
        for (float angle : l.angle) EXPECT_TRUE(std::isnan(angle));
}

TEST(ObjectLines, test12_lines_carry_their_instance_and_material) {
    const Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    // The silhouette is the cube's (instance 0), the border the plane's (1).
    for (const Polyline& l : object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Silhouette, {})) {
        EXPECT_EQ(l.instance, 0);
        EXPECT_EQ(l.instance_b, -1);
        EXPECT_EQ(l.material, 0);
        EXPECT_EQ(l.material_b, -1);
        EXPECT_EQ(l.qi, 0);
    }
    for (const Polyline& l : object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Border, {}))
        EXPECT_EQ(l.instance, 1);
    // Two cubes side by side: each silhouette its own.
    Scene two = cube_and_plane();
    two.instances[1] = two.instances[0];
    two.instances[0].object_to_world = glm::translate(Mat4(1.0f), Vec3(-2.2f, 0, 0)) * two.instances[0].object_to_world;
    two.instances[1].object_to_world = glm::translate(Mat4(1.0f), Vec3(2.2f, 0, 0)) * two.instances[1].object_to_world;
    two.instances[1].object_id = 2;
    const auto lines = object_lines(two, two.cameras[0], render_depth(two), ObjectEdgeKind::Silhouette, {});
    ASSERT_EQ(lines.size(), 2u);
    EXPECT_EQ(lines[0].instance, 0);
    EXPECT_EQ(lines[1].instance, 1);
    // The left cube's points are left of the right one's.
    EXPECT_LT(lines[0].view[0].x, 0.0f);
    EXPECT_GT(lines[1].view[0].x, 0.0f);
}

TEST(ObjectLines, test13_material_boundaries_are_their_own_kind_with_both_materials) {
    const Scene scene = two_material_cube();
    const GBuffer g = render_depth(scene);
    ObjectLineStats stats;
    const auto lines = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Border, {}, &stats);
    // The plane's rim (a border) and the top face's four edges (boundaries).
    EXPECT_EQ(stats.selected, 4u + 4u);
    size_t borders = 0;
    double boundary_length = 0;
    for (const Polyline& l : lines) {
        if (l.kind == "border") {
            ++borders;
            EXPECT_EQ(l.instance, 1);
            EXPECT_EQ(l.material_b, -1);
            continue;
        }
        ASSERT_EQ(l.kind, "material_boundary");
        EXPECT_EQ(l.instance, 0);
        EXPECT_EQ(std::min(l.material, l.material_b), 0);
        EXPECT_EQ(std::max(l.material, l.material_b), 1);
        boundary_length += length(l);
    }
    EXPECT_EQ(borders, 1u);
    // The top faces the camera: its four edges are all visible, one loop,
    // and the face nearest the camera on the two back ones (silhouettes,
    // whose other face looks away) is the top's.
    EXPECT_EQ(lines.size(), 2u);
    for (const Polyline& l : lines)
        if (l.kind == "material_boundary") EXPECT_LT(glm::length(l.points.front() - l.points.back()), 1e-3f);
    EXPECT_GT(boundary_length, 0.0);
    // Asked for alone, the same boundaries; without `material_boundaries`, none.
    const auto alone = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::MaterialBoundary, {});
    ASSERT_EQ(alone.size(), 1u);
    EXPECT_EQ(alone[0].kind, "material_boundary");
    EXPECT_NEAR(length(alone[0]), boundary_length, 1e-3);
    ObjectLineOptions no_materials;
    no_materials.material_boundaries = false;
    EXPECT_EQ(object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Border, no_materials).size(), 1u);
}

TEST(ObjectLines, test14_a_cube_behind_a_plane_has_hidden_lines_of_qi_1_and_2) {
    for (int planes : {1, 2}) {
        const Scene scene = cube_behind_planes(planes);
        const GBuffer g = render_depth(scene);
        // Visible parts only: nothing of the cube.
        EXPECT_TRUE(object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Crease, {}).empty());
        ObjectLineOptions options;
        options.max_qi = 8;
        ObjectLineStats stats;
        const auto creases = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Crease, options, &stats);
        EXPECT_GT(stats.rays, 0u);
        // The nine edges of the faces towards the camera behind the planes,
        // the three at the back behind the cube's front faces too. Where a
        // back edge meets the outline, a ray grazes the front faces' rim: up
        // to one half-pixel sample there may count one surface less (1 px
        // for each of the 6 ends).
        const double front = cube_edge_length(scene, true), back = cube_edge_length(scene, false);
        EXPECT_NEAR(length_with_qi(creases, planes), front, 6.0) << planes;
        EXPECT_NEAR(length_with_qi(creases, planes + 1), back, 6.0) << planes;
        EXPECT_NEAR(total_length(creases), front + back, 1e-2) << planes;  // every sample drawn once
        for (const Polyline& l : creases) {
            EXPECT_GE(l.qi, planes);
            EXPECT_LE(l.qi, planes + 1);
        }
        // The silhouette, all of it behind the planes alone.
        const auto silhouette = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Silhouette, options);
        ASSERT_FALSE(silhouette.empty());
        for (const Polyline& l : silhouette) EXPECT_EQ(l.qi, planes);
        // max_qi below a line's QI leaves it out; a piece that met one of a
        // higher QI reached its first sample, half a pixel, which it no
        // longer does (at most at the back edges' 6 ends).
        options.max_qi = planes;
        const auto some = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Crease, options);
        for (const Polyline& l : some) EXPECT_EQ(l.qi, planes);
        EXPECT_LE(total_length(some), length_with_qi(creases, planes) + 1e-3);
        EXPECT_GE(total_length(some), length_with_qi(creases, planes) - 6 * 0.5 - 1e-3);
    }
}

TEST(ObjectLines, test15_hidden_lines_change_no_visible_line_and_touch_them) {
    const Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    ObjectLineOptions hidden;
    hidden.max_qi = 3;
    for (ObjectEdgeKind kind : {ObjectEdgeKind::Silhouette, ObjectEdgeKind::Crease, ObjectEdgeKind::Border}) {
        const auto visible = object_lines(scene, scene.cameras[0], g, kind, {});
        const auto all = object_lines(scene, scene.cameras[0], g, kind, hidden);
        EXPECT_TRUE(same_lines(with_qi(all, 0), visible)) << to_string(kind);
    }
    // The plane's rim behind the cube: its hidden part (qi 2, the cube's
    // front and back faces in front of it) joins the visible chain's two ends.
    const auto border = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Border, hidden);
    EXPECT_TRUE(with_qi(border, 1).empty());
    const auto behind = with_qi(border, 2);
    ASSERT_EQ(behind.size(), 1u);
    const auto visible = with_qi(border, 0);
    ASSERT_EQ(visible.size(), 1u);
    const Polyline& open = visible[0];
    const Vec2 a = behind[0].points.front(), b = behind[0].points.back();
    const Vec2 c = open.points.front(), d = open.points.back();
    EXPECT_LT(std::min(glm::length(a - c) + glm::length(b - d), glm::length(a - d) + glm::length(b - c)), 1e-3f);
}

TEST(ObjectLines, test16_ray_qi_0_agrees_with_the_gbuffer_away_from_occluders_rims) {
    // Every sample traced: where the ray and the G-buffer test disagree is
    // where the 3x3 test sees past an occluder's rim, within 1.5 px of it
    // (3 samples) on each side: the plane's rim passes behind the cube's
    // outline twice; the cube's three back edges leave its outline at their 6
    // ends; the silhouette has no occluder.
    const Scene scene = cube_and_plane();
    const GBuffer g = render_depth(scene);
    ObjectLineOptions measure;
    measure.measure_qi = true;
    for (auto [kind, rims] : {std::pair{ObjectEdgeKind::Silhouette, 0}, std::pair{ObjectEdgeKind::Border, 2},
                              std::pair{ObjectEdgeKind::Crease, 6}}) {
        ObjectLineStats s;
        object_lines(scene, scene.cameras[0], g, kind, measure, &s);
        EXPECT_GT(s.qi_both_visible, 100u) << to_string(kind);
        EXPECT_LE(s.qi_only_gbuffer_visible + s.qi_only_ray_visible, size_t(6 * rims)) << to_string(kind);
        std::printf("%s: both visible %zu, both hidden %zu, only G-buffer visible %zu, only ray visible %zu\n",
                    to_string(kind), s.qi_both_visible, s.qi_both_hidden, s.qi_only_gbuffer_visible,
                    s.qi_only_ray_visible);
    }
}

TEST(ObjectLines, test17_hidden_lines_are_the_same_for_any_thread_count) {
    const Scene scene = cube_behind_planes(2);
    const GBuffer g = render_depth(scene);
    ObjectLineOptions options;
    options.max_qi = 4;
    const auto parallel = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Crease, options);
    std::vector<Polyline> serial;
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        serial = object_lines(scene, scene.cameras[0], g, ObjectEdgeKind::Crease, options);
    }
    ASSERT_TRUE(same_lines(parallel, serial));
    for (size_t i = 0; i < serial.size(); ++i) {
        EXPECT_EQ(parallel[i].qi, serial[i].qi);
        EXPECT_EQ(parallel[i].view, serial[i].view);
    }
}

TEST(ObjectLines, test18_plugins_draw_hidden_lines_when_the_host_asks) {
    const Scene scene = cube_behind_planes(1);
    const GBuffer g = render_depth(scene);
    RasterStats raster;
    std::vector<Polyline> out;
    for (int max_qi : {0, 2}) {
        PassReport report;
        RenderContext ctx{scene, scene.cameras[0], make_frame_view(g, raster), W, H, 1, &report};
        ctx.max_qi = max_qi;
        CreaseLines::create(default_params(CreaseLines::info().params))->lines(ctx, out);
        std::map<std::string, int64_t> counters;
        for (const auto& [name, value] : report.counters()) counters[name] = value;
        if (max_qi == 0) {
            EXPECT_TRUE(out.empty());  // the cube is behind the plane
            EXPECT_EQ(counters.count("crease qi rays"), 0u);
            continue;
        }
        // The nine front edges at qi 1, the three at the back at qi 2.
        ASSERT_FALSE(out.empty());
        for (const Polyline& l : out) {
            EXPECT_EQ(l.kind, "crease");
            EXPECT_GE(l.qi, 1);
            EXPECT_LE(l.qi, 2);
        }
        EXPECT_GT(counters["crease hidden pieces"], 0);
        EXPECT_GT(counters["crease qi rays"], 0);
    }
}

TEST(ObjectLines, test19_orthographic_hidden_lines_trace_along_the_view_axis) {
    // The cube behind one plane seen orthographically (half height 3, the
    // camera 10 in front of the plane): the plane alone covers the outline
    // (qi 1), the cube's front faces the three back edges too (qi 2).
    Scene scene = cube_behind_planes(1);
    Camera& camera = scene.cameras[0];
    camera.type = Camera::Type::Orthographic;
    camera.ymag = 3.0f;
    const GBuffer g = render_depth(scene);
    ObjectLineOptions options;
    options.max_qi = 4;
    const auto silhouette = object_lines(scene, camera, g, ObjectEdgeKind::Silhouette, options);
    ASSERT_FALSE(silhouette.empty());
    for (const Polyline& l : silhouette) EXPECT_EQ(l.qi, 1);
    const auto creases = object_lines(scene, camera, g, ObjectEdgeKind::Crease, options);
    for (const Polyline& l : creases) {
        EXPECT_GE(l.qi, 1);
        EXPECT_LE(l.qi, 2);
    }
    // As test14: up to one half-pixel sample at each of the back edges' 6 ends.
    EXPECT_NEAR(length_with_qi(creases, 1), cube_edge_length(scene, true), 6.0);
    EXPECT_NEAR(length_with_qi(creases, 2), cube_edge_length(scene, false), 6.0);
    EXPECT_NEAR(total_length(creases), cube_edge_length(scene, true) + cube_edge_length(scene, false), 1e-2);
}

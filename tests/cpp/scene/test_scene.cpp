// test_scene.cpp: the scene model: mesh cleanup and normals, texture sampling,
// Scene queries, the analytic primitives and the Utah teapot.
#include "toonkit/error.h"
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/registry.h"
#include "toonkit/scene.h"
#include "toonkit/style.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>

using namespace toonkit;

namespace {

constexpr float kPi = 3.14159265358979f;

void expect_vec3_near(const Vec3& a, const Vec3& b, float tol) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
}

void expect_vec4_near(const Vec4& a, const Vec4& b, float tol) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
    EXPECT_NEAR(a.w, b.w, tol);
}

// How many triangles use each undirected edge.
std::map<std::pair<uint32_t, uint32_t>, int> edge_uses(const Mesh& mesh) {
    std::map<std::pair<uint32_t, uint32_t>, int> uses;
    for (size_t t = 0; t < mesh.triangle_count(); ++t)
        for (int k = 0; k < 3; ++k) {
            uint32_t a = mesh.indices[3 * t + k], b = mesh.indices[3 * t + (k + 1) % 3];
            ++uses[{std::min(a, b), std::max(a, b)}];
        }
    return uses;
}

Vec3 face_normal(const Mesh& mesh, size_t t) {
    const Vec3 a = mesh.positions[mesh.indices[3 * t]], b = mesh.positions[mesh.indices[3 * t + 1]],
               c = mesh.positions[mesh.indices[3 * t + 2]];
    return glm::normalize(glm::cross(b - a, c - a));
}

// A 2x2 texture: texel (x, y) has red x, green y (so each corner is known).
Texture two_by_two(Wrap wrap, Filter filter = Filter::Linear) {
    Texture t;
    t.width = 2;
    t.height = 2;
    t.rgba = {0, 0, 0, 1, 1, 0, 0, 1,   // row 0 (top): (0,0) (1,0)
              0, 1, 0, 1, 1, 1, 0, 1};  // row 1: (0,1) (1,1)
    t.wrap_s = t.wrap_t = wrap;
    t.filter = filter;
    return t;
}

}  // namespace

TEST(Error, test01_located_joins_non_empty_parts) {
    EXPECT_EQ(located("a.ply", "line 3", "bad"), "a.ply: line 3: bad");
    EXPECT_EQ(located("a.ply", "", "bad"), "a.ply: bad");
    EXPECT_EQ(located("", "", "bad"), "bad");
}

TEST(Normals, test01_angle_weighted_fan_hand_computed) {
    // Two triangles at the origin: (O, X, Y) in the XY plane, corner angle
    // 90 deg, normal +Z; (O, Z, X+Z) in the XZ plane, corner angle 45 deg,
    // normal +Y. Both have area 1/2, so area weighting would give (0, 1, 1);
    // angle weighting gives (0, pi/4, pi/2) ~ (0, 1, 2) / sqrt(5).
    const MeshVector<Vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}};
    const MeshVector<uint32_t> idx = {0, 1, 2, 0, 3, 4};
    const auto n = angle_weighted_normals(p, idx);
    expect_vec3_near(n[0], Vec3(0.0f, 1.0f, 2.0f) / std::sqrt(5.0f), 1e-6f);
    expect_vec3_near(n[2], Vec3(0, 0, 1), 1e-6f);  // only in the first triangle
    expect_vec3_near(n[3], Vec3(0, 1, 0), 1e-6f);
    // X is in the first triangle only.
    expect_vec3_near(n[1], Vec3(0, 0, 1), 1e-6f);
}

TEST(Normals, test02_ignores_out_of_range_and_degenerate_triangles) {
    const MeshVector<Vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}};
    // (0, 1, 3) is collinear: its face normal is noise and must not vote.
    const MeshVector<uint32_t> idx = {0, 1, 2, 0, 1, 3, 0, 1, 9};
    const auto n = angle_weighted_normals(p, idx);
    expect_vec3_near(n[0], Vec3(0, 0, 1), 1e-6f);
    expect_vec3_near(n[1], Vec3(0, 0, 1), 1e-6f);
    EXPECT_EQ(n[3], Vec3(0.0f));  // used by no real triangle
}

// The sums run in parallel over blocks of triangles and are added in
// triangle order: the same bits for any thread count as the plain serial
// loop, on a mesh of several blocks.
TEST(Normals, test03_same_bits_as_the_serial_sum_for_any_thread_count) {
    const Mesh sphere = make_sphere_mesh(1.0f, 200, 400);  // 160k triangles
    ASSERT_GT(sphere.triangle_count(), size_t(100000));
    const MeshVector<Vec3>& p = sphere.positions;
    // The serial definition: corner angle times unit face normal, summed in
    // triangle order, skipping the triangles the cleanup calls degenerate.
    MeshVector<Vec3> serial(p.size(), Vec3(0.0f));
    for (size_t t = 0; t < sphere.triangle_count(); ++t) {
        const uint32_t* i = &sphere.indices[3 * t];
        const Vec3 a = p[i[0]], b = p[i[1]], c = p[i[2]];
        const Vec3 ab = b - a, ac = c - a, bc = c - b;
        const float longest2 = std::max({glm::dot(ab, ab), glm::dot(ac, ac), glm::dot(bc, bc)});
        if (!(glm::length(glm::cross(ab, ac)) > 1e-6f * longest2)) continue;
        const Vec3 face = glm::normalize(glm::cross(b - a, c - a));
        const Vec3 q[3] = {a, b, c};
        for (int k = 0; k < 3; ++k) {
            const Vec3 e1 = q[(k + 1) % 3] - q[k], e2 = q[(k + 2) % 3] - q[k];
            serial[i[k]] += std::atan2(glm::length(glm::cross(e1, e2)), glm::dot(e1, e2)) * face;
        }
    }
    for (Vec3& n : serial) {
        const float len = glm::length(n);
        n = len > 0.0f && std::isfinite(len) ? n / len : Vec3(0.0f);
    }
    for (int threads : {1, 2}) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
        const MeshVector<Vec3> got = angle_weighted_normals(p, sphere.indices);
        ASSERT_EQ(got.size(), serial.size());
        size_t differ = 0;
        for (size_t v = 0; v < got.size(); ++v) differ += got[v] != serial[v];
        EXPECT_EQ(differ, 0u) << threads << " thread(s)";
    }
}

TEST(FinalizeMesh, test01_drops_bad_triangles_and_counts_them) {
    Mesh m;
    m.name = "m";
    const float nan = std::numeric_limits<float>::quiet_NaN();
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}, {nan, 0, 0}};
    m.indices = {0, 1, 2,   // good
                 0, 1, 3,   // zero area (collinear)
                 0, 1, 1,   // zero area (repeated corner)
                 0, 1, 4,   // NaN corner
                 0, 1, 7};  // out of range
    m.triangle_materials = {5, 6, 7, 8, 9};
    const MeshCleanup r = finalize_mesh(m);
    EXPECT_EQ(r.dropped_out_of_range, 1u);
    EXPECT_EQ(r.dropped_degenerate, 3u);
    ASSERT_EQ(m.triangle_count(), 1u);
    EXPECT_EQ(m.indices, (MeshVector<uint32_t>{0, 1, 2}));
    EXPECT_EQ(m.triangle_materials, (MeshVector<uint32_t>{5}));
    EXPECT_EQ(r.normals_computed, 5u);
    for (const Vec3& n : m.normals) {
        EXPECT_TRUE(is_finite(n));
        EXPECT_NEAR(glm::length(n), 1.0f, 1e-6f);
    }
    expect_vec3_near(m.normals[0], Vec3(0, 0, 1), 1e-6f);
}

TEST(FinalizeMesh, test02_repairs_zero_na_n_and_non_unit_normals) {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
    m.indices = {0, 1, 2, 1, 3, 2};
    const float nan = std::numeric_limits<float>::quiet_NaN();
    m.normals = {{0, 0, 0}, {nan, 0, 0}, {0, 0, 3}, {0, 0, 1}};
    const MeshCleanup r = finalize_mesh(m);
    EXPECT_EQ(r.normals_computed, 0u);
    EXPECT_EQ(r.normals_repaired, 3u);
    for (const Vec3& n : m.normals) expect_vec3_near(n, Vec3(0, 0, 1), 1e-6f);
}

TEST(FinalizeMesh, test03_mismatched_attribute_counts_are_errors) {
    Mesh m;
    m.name = "bad.obj";
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.indices = {0, 1, 2};
    m.normals = {{0, 0, 1}};
    try {
        finalize_mesh(m);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("bad.obj: 1 normals for 3 positions"), std::string::npos) << e.what();
    }
}

TEST(FinalizeMesh, test04_a_sliver_goes_at_its_documented_height_and_the_render_counts_it) {
    // Kept only if its height on the longest edge exceeds 1e-6 of that
    // edge's length (scene.h, docs/design.md): a 1e-7 sliver goes, a 1e-5
    // one stays, though neither has zero area.
    Mesh m;
    m.name = "slivers";
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0.5f, 1e-7f, 0}, {0.5f, 1e-5f, 0}, {0, 1, 0}};
    m.indices = {0, 1, 2, 0, 1, 3, 0, 1, 4};
    const MeshCleanup r = finalize_mesh(m);
    EXPECT_EQ(r.dropped_degenerate, 1u);
    EXPECT_EQ(m.indices, (MeshVector<uint32_t>{0, 1, 3, 0, 1, 4}));
    // A loaded file's cleanup is the scene's, and --stats counts it.
    const std::string path = ::testing::TempDir() + "/slivers.obj";
    {
        std::FILE* f = std::fopen(path.c_str(), "w");
        ASSERT_TRUE(f);
        std::fputs("v 0 0 0\nv 1 0 0\nv 0.5 1e-7 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n", f);
        std::fclose(f);
    }
    const Scene scene = load_scene(path);
    EXPECT_EQ(scene.cleanup.dropped_degenerate, 1u);
    Registry& registry = Registry::global();
    RenderOptions options;
    options.width = 32;
    options.height = 24;
    const Frame frame = render(scene, Style::default_style(registry), options, registry);
    EXPECT_EQ(frame.stats.counter("mesh_triangles_dropped_degenerate"), 1);
    EXPECT_EQ(frame.stats.counter("mesh_triangles_dropped_out_of_range"), 0);  // not there: nothing was
}

TEST(Texture, test01_bilinear_at_texel_centres_and_between) {
    const Texture t = two_by_two(Wrap::Repeat);
    // (0, 0) is the top-left: uv (0.25, 0.25) is texel (0, 0)'s centre.
    expect_vec4_near(t.sample({0.25f, 0.25f}), Vec4(0, 0, 0, 1), 1e-6f);
    expect_vec4_near(t.sample({0.75f, 0.25f}), Vec4(1, 0, 0, 1), 1e-6f);
    expect_vec4_near(t.sample({0.25f, 0.75f}), Vec4(0, 1, 0, 1), 1e-6f);
    // The middle is the mean of the four texels.
    expect_vec4_near(t.sample({0.5f, 0.5f}), Vec4(0.5f, 0.5f, 0, 1), 1e-6f);
    // A quarter of the way from centre (0,0) to centre (1,0): x = 0.375 * 2 - 0.5 = 0.25.
    expect_vec4_near(t.sample({0.375f, 0.25f}), Vec4(0.25f, 0, 0, 1), 1e-6f);
}

TEST(Texture, test02_wrap_modes_at_the_edge_hand_computed) {
    // u = 0: x = -0.5, halfway between texel -1 and texel 0.
    // Repeat: texel -1 is texel 1 -> red 0.5. Clamp: texel 0 twice -> 0.
    // Mirrored: texel -1 mirrors to texel 0 -> 0.
    EXPECT_NEAR(two_by_two(Wrap::Repeat).sample({0.0f, 0.25f}).x, 0.5f, 1e-6f);
    EXPECT_NEAR(two_by_two(Wrap::ClampToEdge).sample({0.0f, 0.25f}).x, 0.0f, 1e-6f);
    EXPECT_NEAR(two_by_two(Wrap::MirroredRepeat).sample({0.0f, 0.25f}).x, 0.0f, 1e-6f);
    // u = 1.25: repeat is u = 0.25 (texel 0); clamp holds texel 1; mirrored is
    // u = 0.75 mirrored into [0, 1] -> texel 1.
    EXPECT_NEAR(two_by_two(Wrap::Repeat).sample({1.25f, 0.25f}).x, 0.0f, 1e-6f);
    EXPECT_NEAR(two_by_two(Wrap::ClampToEdge).sample({1.25f, 0.25f}).x, 1.0f, 1e-6f);
    EXPECT_NEAR(two_by_two(Wrap::MirroredRepeat).sample({1.25f, 0.25f}).x, 1.0f, 1e-6f);
    // Negative: repeat u = -0.25 is 0.75 (texel 1); mirrored u = -0.25 is 0.25 (texel 0).
    EXPECT_NEAR(two_by_two(Wrap::Repeat).sample({-0.25f, 0.25f}).x, 1.0f, 1e-6f);
    EXPECT_NEAR(two_by_two(Wrap::MirroredRepeat).sample({-0.25f, 0.25f}).x, 0.0f, 1e-6f);
    EXPECT_NEAR(two_by_two(Wrap::ClampToEdge).sample({-7.0f, 0.25f}).x, 0.0f, 1e-6f);
    // The t direction wraps the same way (green is y).
    EXPECT_NEAR(two_by_two(Wrap::Repeat).sample({0.25f, 1.75f}).y, 1.0f, 1e-6f);
}

TEST(Texture, test03_nearest_filter_picks_the_texel_under_uv) {
    const Texture t = two_by_two(Wrap::Repeat, Filter::Nearest);
    EXPECT_EQ(t.sample({0.49f, 0.2f}).x, 0.0f);
    EXPECT_EQ(t.sample({0.51f, 0.2f}).x, 1.0f);
    EXPECT_EQ(t.sample({0.2f, 0.51f}).y, 1.0f);
    EXPECT_EQ(t.sample({-0.2f, 0.2f}).x, 1.0f);  // repeat: u = 0.8
}

TEST(Texture, test04_one_by_one_non_power_of_two_and_far_uvs_stay_finite) {
    Texture one;
    one.width = one.height = 1;
    one.rgba = {0.2f, 0.4f, 0.6f, 0.8f};
    Texture three;
    three.width = 3;
    three.height = 1;
    three.rgba = {0, 0, 0, 1, 0.5f, 0, 0, 1, 1, 0, 0, 1};
    // Texel 1's centre is u = 0.5 in a 3-wide texture.
    EXPECT_NEAR(three.sample({0.5f, 0.5f}).x, 0.5f, 1e-6f);
    const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
    const Vec2 uvs[] = {{1e9f, -1e9f}, {-3.7f, 12.3f}, {inf, -inf}, {nan, nan}, {-1e-30f, 1.0f}, {0.99999994f, 1.0f}};
    for (Wrap wrap : {Wrap::Repeat, Wrap::ClampToEdge, Wrap::MirroredRepeat})
        for (Filter filter : {Filter::Linear, Filter::Nearest})
            for (const Vec2& uv : uvs) {
                one.wrap_s = one.wrap_t = three.wrap_s = three.wrap_t = wrap;
                one.filter = three.filter = filter;
                expect_vec4_near(one.sample(uv), Vec4(0.2f, 0.4f, 0.6f, 0.8f), 1e-6f);
                const Vec4 s = three.sample(uv);
                EXPECT_TRUE(std::isfinite(s.x) && s.x >= 0.0f && s.x <= 1.0f) << uv.x << " " << uv.y;
            }
}

TEST(SceneQueries, test01_counts_bounds_textures_and_renderability) {
    Scene scene;
    scene.source = "two.gltf";
    scene.meshes.push_back(make_cube_mesh(2.0f));
    scene.materials.push_back(Material{});
    Instance a, b;
    b.object_to_world = glm::translate(Mat4(1.0f), Vec3(10, 0, 0));
    scene.instances = {a, b};
    EXPECT_EQ(scene.triangle_count(), 24u);
    Vec3 lo, hi;
    scene.bounds(lo, hi);
    expect_vec3_near(lo, Vec3(-1, -1, -1), 1e-6f);
    expect_vec3_near(hi, Vec3(11, 1, 1), 1e-6f);
    // A point no triangle uses, and an index past the positions, do not count.
    Scene stray = scene;
    stray.meshes[0].positions.push_back(Vec3(1000.0f));
    stray.meshes[0].indices.insert(stray.meshes[0].indices.end(), {0u, 1u, 99u});
    stray.bounds(lo, hi);
    expect_vec3_near(lo, Vec3(-1, -1, -1), 1e-6f);
    expect_vec3_near(hi, Vec3(11, 1, 1), 1e-6f);
    EXPECT_FALSE(scene.has_textures());
    scene.textures.push_back(Texture{});
    scene.materials[0].base_color_texture = 0;
    EXPECT_TRUE(scene.has_textures());  // the cube has uvs
    EXPECT_NO_THROW(scene.check_renderable());

    Scene empty;
    empty.source = "empty.gltf";
    empty.bounds(lo, hi);
    EXPECT_TRUE(std::isinf(lo.x) && lo.x > 0 && std::isinf(hi.x) && hi.x < 0);
    try {
        empty.check_renderable();
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()), "empty.gltf: nothing to draw: the scene has no meshes");
    }
}

TEST(SceneQueries, test02_framing_camera_fits_the_box_tightly) {
    const Scene scene = make_single_mesh_scene(make_cube_mesh(2.0f), "cube");
    for (float aspect : {1.0f, 2.0f, 0.5f}) {
        const Camera c = scene.framing_camera(aspect);
        expect_vec3_near(c.forward(), -glm::normalize(c.position()), 1e-5f);  // looks at the centre
        EXPECT_GT(c.position().z, 0.0f);                                         // from the front
        EXPECT_GT(c.position().y, 0.0f);                                         // and above
        EXPECT_NEAR(c.position().x, 0.0f, 1e-5f);
        // Every corner of the cube projects within 90% of each half-extent,
        // and the tightest one sits exactly at 90% (the camera is no farther
        // than it needs to be).
        const Mat4 view = c.world_to_camera();
        const float tan_y = std::tan(0.5f * c.yfov), tan_x = aspect * tan_y;
        float largest = 0.0f;
        for (int corner = 0; corner < 8; ++corner) {
            const Vec3 p((corner & 1) ? 1.0f : -1.0f, (corner & 2) ? 1.0f : -1.0f, (corner & 4) ? 1.0f : -1.0f);
            const Vec3 v = Vec3(view * Vec4(p, 1.0f));
            ASSERT_LT(v.z, 0.0f);
            const float sx = std::abs(v.x) / (-v.z * tan_x), sy = std::abs(v.y) / (-v.z * tan_y);
            EXPECT_LE(sx, 0.9f + 1e-5f);
            EXPECT_LE(sy, 0.9f + 1e-5f);
            largest = std::max({largest, sx, sy});
        }
        EXPECT_NEAR(largest, 0.9f, 1e-4f) << "aspect " << aspect;
        // The camera frame is orthonormal.
        const Mat4& m = c.camera_to_world;
        EXPECT_NEAR(glm::dot(Vec3(m[0]), Vec3(m[1])), 0.0f, 1e-6f);
        EXPECT_NEAR(glm::length(Vec3(m[2])), 1.0f, 1e-6f);
    }
}

TEST(SceneQueries, test03_default_light_comes_from_upper_left_front) {
    const Scene scene = make_single_mesh_scene(make_cube_mesh(2.0f), "cube");
    const Camera c = scene.framing_camera();
    const Light l = scene.default_light();
    EXPECT_EQ(l.type, Light::Type::Directional);
    const Vec3 to_light = l.to_light(Vec3(0.0f));
    EXPECT_NEAR(glm::length(to_light), 1.0f, 1e-6f);
    // In camera space the light direction is (-1, 1, 1) / sqrt(3).
    const Vec3 in_camera = Vec3(c.world_to_camera() * Vec4(to_light, 0.0f));
    expect_vec3_near(in_camera, glm::normalize(Vec3(-1, 1, 1)), 1e-5f);
    ASSERT_EQ(scene.lights.size(), 1u);
    ASSERT_EQ(scene.cameras.size(), 1u);
}

TEST(SceneQueries, test04_materials_drawn_are_the_instances_or_their_triangles) {
    Scene scene;
    scene.meshes.push_back(make_cube_mesh(1.0f));  // 12 triangles, with uvs
    scene.meshes.push_back(make_cube_mesh(1.0f));
    scene.meshes[1].uvs.clear();
    scene.materials.resize(4);
    Instance own, per_triangle, stray;
    own.material = 2;
    per_triangle.mesh = 1;
    per_triangle.material = 3;  // not drawn: its mesh gives each triangle's
    scene.meshes[1].triangle_materials.assign(12, 0);
    scene.meshes[1].triangle_materials[5] = 1;
    stray.mesh = 7;  // no such mesh: draws nothing
    stray.material = 3;
    scene.instances = {own, per_triangle, stray};
    const std::span<const uint32_t> a = scene.materials_drawn_by(scene.instances[0]);
    EXPECT_EQ(std::vector<uint32_t>(a.begin(), a.end()), std::vector<uint32_t>{2});
    EXPECT_EQ(scene.materials_drawn_by(scene.instances[1]).size(), 12u);
    EXPECT_TRUE(scene.materials_drawn_by(scene.instances[2]).empty());
    EXPECT_EQ(scene.drawn_materials(), (std::set<uint32_t>{0, 1, 2}));
    // A texture counts where it is drawn on a mesh with uvs only.
    scene.textures.push_back(Texture{});
    scene.materials[1].base_color_texture = 0;
    EXPECT_FALSE(scene.has_textures());
    scene.materials[2].base_color_texture = 0;
    EXPECT_TRUE(scene.has_textures());
}

TEST(Primitives, test01_sphere_normals_are_positions_over_radius_and_the_mesh_is_closed) {
    const Mesh s = make_sphere_mesh(2.0f, 8, 12);
    EXPECT_EQ(s.positions.size(), 2u + 7u * 12u);
    EXPECT_EQ(s.triangle_count(), 2u * 12u * 7u);
    for (size_t i = 0; i < s.positions.size(); ++i) {
        EXPECT_NEAR(glm::length(s.positions[i]), 2.0f, 1e-5f);
        expect_vec3_near(s.normals[i], s.positions[i] / 2.0f, 1e-6f);
    }
    for (size_t t = 0; t < s.triangle_count(); ++t) {
        const Vec3 centre = (s.positions[s.indices[3 * t]] + s.positions[s.indices[3 * t + 1]] +
                             s.positions[s.indices[3 * t + 2]]) / 3.0f;
        EXPECT_GT(glm::dot(face_normal(s, t), centre), 0.0f) << "triangle " << t << " faces inwards";
    }
    for (const auto& [edge, uses] : edge_uses(s)) EXPECT_EQ(uses, 2);
}

TEST(Primitives, test02_cube_has24_vertices_flat_outward_faces) {
    const Mesh c = make_cube_mesh(2.0f);
    EXPECT_EQ(c.positions.size(), 24u);
    EXPECT_EQ(c.triangle_count(), 12u);
    EXPECT_EQ(c.uvs.size(), 24u);
    for (size_t t = 0; t < 12; ++t) {
        const Vec3 n = face_normal(c, t);
        for (int k = 0; k < 3; ++k) {
            const uint32_t v = c.indices[3 * t + k];
            expect_vec3_near(c.normals[v], n, 1e-6f);
            // On a face of the cube of half size 1, the coordinate along the normal is 1.
            EXPECT_NEAR(glm::dot(c.positions[v], n), 1.0f, 1e-6f);
        }
    }
    // Each face's uvs cover the unit square.
    for (int f = 0; f < 6; ++f) {
        Vec2 lo(1.0f), hi(0.0f);
        for (int k = 0; k < 4; ++k) {
            lo = glm::min(lo, c.uvs[4 * f + k]);
            hi = glm::max(hi, c.uvs[4 * f + k]);
        }
        EXPECT_EQ(lo, Vec2(0.0f));
        EXPECT_EQ(hi, Vec2(1.0f));
    }
}

TEST(Primitives, test03_plane_faces_plus_z_with_uv_origin_top_left) {
    const Mesh p = make_plane_mesh(2.0f, 2);
    EXPECT_EQ(p.positions.size(), 9u);
    EXPECT_EQ(p.triangle_count(), 8u);
    for (size_t t = 0; t < p.triangle_count(); ++t) expect_vec3_near(face_normal(p, t), Vec3(0, 0, 1), 1e-6f);
    // uv (0, 0) is at the top-left corner (-1, +1).
    for (size_t i = 0; i < p.positions.size(); ++i)
        if (p.uvs[i] == Vec2(0.0f)) expect_vec3_near(p.positions[i], Vec3(-1, 1, 0), 1e-6f);
}

TEST(Teapot, test01_triangle_count_is_two_per_cell_less_the_collapsed_ones) {
    // 32 patches of n x n cells, two triangles each; the 8 patches with a
    // collapsed edge (4 lid knob, 4 bottom) lose one triangle in each of the
    // n cells along it.
    for (int n : {4, 16}) {
        const Mesh m = make_teapot_mesh(n);
        EXPECT_EQ(m.triangle_count(), size_t(2 * 32 * n * n - 8 * n)) << n;
    }
}

TEST(Teapot, test02_normals_are_unit_and_poles_point_straight_up_and_down) {
    const Mesh m = make_teapot_mesh(8);
    bool found_top = false, found_bottom = false;
    for (size_t i = 0; i < m.positions.size(); ++i) {
        ASSERT_TRUE(is_finite(m.normals[i])) << i;
        EXPECT_NEAR(glm::length(m.normals[i]), 1.0f, 1e-5f);
        // The knob's top is (0, 3.15, 0) in Y-up; the bottom's centre is the origin.
        if (glm::length(m.positions[i] - Vec3(0.0f, 3.15f, 0.0f)) < 1e-6f) {
            expect_vec3_near(m.normals[i], Vec3(0, 1, 0), 1e-6f);
            found_top = true;
        }
        if (glm::length(m.positions[i]) < 1e-6f) {
            expect_vec3_near(m.normals[i], Vec3(0, -1, 0), 1e-6f);
            found_bottom = true;
        }
    }
    EXPECT_TRUE(found_top);
    EXPECT_TRUE(found_bottom);
    Vec3 lo(1e9f), hi(-1e9f);
    for (const Vec3& p : m.positions) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    EXPECT_NEAR(lo.y, 0.0f, 1e-6f);
    EXPECT_NEAR(hi.y, 3.15f, 1e-6f);
    EXPECT_GT(hi.x, 3.0f);   // the spout points along +X
    EXPECT_LT(lo.x, -2.5f);  // the handle along -X
}

TEST(Teapot, test03_winding_agrees_with_the_analytic_normals) {
    const Mesh m = make_teapot_mesh(8);
    for (size_t t = 0; t < m.triangle_count(); ++t) {
        Vec3 vertex_normals(0.0f);
        for (int k = 0; k < 3; ++k) vertex_normals += m.normals[m.indices[3 * t + k]];
        EXPECT_GT(glm::dot(face_normal(m, t), vertex_normals), 0.0f) << "triangle " << t;
    }
}

TEST(Teapot, test04_welded_patches_share_every_edge_but_the_open_rims) {
    // Open by design: the body's top rim (4 patch sides), the lid's rim (4),
    // the spout's two ends (2 + 2) and the handle's two ends (2 + 2): 16 patch
    // sides of n edges each. Every other edge has exactly two triangles.
    const int n = 8;
    const Mesh m = make_teapot_mesh(n);
    int border = 0, shared = 0, other = 0;
    for (const auto& [edge, uses] : edge_uses(m)) {
        if (uses == 1) ++border;
        else if (uses == 2) ++shared;
        else ++other;
    }
    EXPECT_EQ(border, 16 * n);
    EXPECT_EQ(other, 0);
    EXPECT_GT(shared, 0);
}

TEST(Teapot, test05_scene_camera_takes_a_three_quarter_view_from_above) {
    const Scene s = make_teapot_scene(8);
    EXPECT_EQ(s.source, "<teapot>");
    ASSERT_EQ(s.cameras.size(), 1u);
    ASSERT_EQ(s.lights.size(), 1u);
    EXPECT_NO_THROW(s.check_renderable());
    Vec3 lo, hi;
    s.bounds(lo, hi);
    const Vec3 centre = 0.5f * (lo + hi);
    const Camera& c = s.cameras[0];
    const Vec3 from = glm::normalize(c.position() - centre);
    expect_vec3_near(c.forward(), -from, 1e-5f);
    // Azimuth 30 deg towards the spout (+X) from the front, elevation 25 deg.
    EXPECT_NEAR(std::atan2(from.x, from.z), 30.0f * kPi / 180.0f, 1e-4f);
    EXPECT_NEAR(std::asin(from.y), 25.0f * kPi / 180.0f, 1e-4f);
    EXPECT_GT(s.lights[0].to_light(centre).y, 0.0f);
}

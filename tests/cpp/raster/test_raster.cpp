// test_raster.cpp: the rasterizer against answers known in closed form:
// planar depth, analytic sphere normals, the clipped polygon of a triangle
// crossing the near plane, exact-once coverage of a mesh, determinism over
// thread counts, culling (test_camera.cpp holds the projection's tests,
// test_resolve.cpp the supersampling resolve's).
#include "raster/rasterizer.h"
#include "tests/cpp/support/projection.h"
#include "tests/cpp/support/test_cameras.h"
#include "tests/cpp/support/tile_depths.h"
#include "toonkit/camera.h"
#include "toonkit/error.h"
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/raster.h"

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstring>
#include <map>
#include <random>

using namespace toonkit;
using toonkit::test_support::measure_tile_depths;
using toonkit::test_support::orthographic;
using toonkit::test_support::perspective;

namespace {

using DVec2 = glm::dvec2;
using DMat3 = glm::dmat3;

constexpr double kPi = 3.14159265358979323846;
// A snapped corner is off by at most half a subpixel (1/512 px) in x and y.
constexpr double kSnap = 1.0 / 512.0;

Scene scene_of(Mesh mesh, Material material = {}, Mat4 object_to_world = Mat4(1.0f)) {
    Scene scene;
    scene.source = "<test>";
    scene.meshes.push_back(std::move(mesh));
    scene.materials.push_back(material);
    Instance instance;
    instance.name = "test";
    instance.object_to_world = object_to_world;
    instance.object_id = 7;
    scene.instances.push_back(instance);
    return scene;
}

void add_triangle(Mesh& mesh, Vec3 a, Vec3 b, Vec3 c) {
    const uint32_t base = uint32_t(mesh.positions.size());
    const Vec3 n = glm::normalize(glm::cross(b - a, c - a));
    for (const Vec3& p : {a, b, c}) {
        mesh.positions.push_back(p);
        mesh.normals.push_back(n);
    }
    for (uint32_t k = 0; k < 3; ++k) mesh.indices.push_back(base + k);
}

// UV sphere, counter-clockwise seen from outside, exact normals.
Mesh sphere_mesh(Vec3 centre, float radius, int segments, int rings) {
    Mesh mesh;
    for (int i = 0; i <= rings; ++i) {
        const double theta = kPi * i / rings;
        for (int j = 0; j <= segments; ++j) {
            const double phi = 2.0 * kPi * j / segments;
            const Vec3 n(float(std::sin(theta) * std::cos(phi)), float(std::cos(theta)),
                         float(-std::sin(theta) * std::sin(phi)));
            mesh.positions.push_back(centre + radius * n);
            mesh.normals.push_back(n);
            mesh.uvs.push_back(Vec2(float(j) / segments, float(i) / rings));
        }
    }
    auto at = [&](int i, int j) { return uint32_t(i * (segments + 1) + j); };
    for (int i = 0; i < rings; ++i) {
        for (int j = 0; j < segments; ++j) {
            const uint32_t a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
            if (i != 0) mesh.indices.insert(mesh.indices.end(), {a, b, d});
            if (i != rings - 1) mesh.indices.insert(mesh.indices.end(), {d, b, c});
        }
    }
    return mesh;
}

RasterOptions options(int w, int h, ChannelSet groups = {}) {
    RasterOptions o;
    o.width = w;
    o.height = h;
    o.groups = std::move(groups);
    return o;
}

// Camera-space ray direction (z = -1) through pixel position (px, py).
DVec3 camera_ray(const Camera& c, int w, int h, double px, double py) {
    const double t = std::tan(0.5 * double(c.yfov)), aspect = double(w) / h;
    return {(2.0 * px / w - 1.0) * t * aspect, (1.0 - 2.0 * py / h) * t, -1.0};
}

}  // namespace

TEST(Raster, test01_plane_facing_perspective_camera_has_its_distance_everywhere) {
    const float d = 7.25f;
    Mesh mesh;
    add_triangle(mesh, {-40, -40, -d}, {40, -40, -d}, {40, 40, -d});
    add_triangle(mesh, {-40, -40, -d}, {40, 40, -d}, {-40, 40, -d});
    const Scene scene = scene_of(mesh);
    RasterStats stats;
    const GBuffer g = rasterize_gbuffer(scene, perspective(0.9f), options(97, 61, {"id"}), &stats);
    for (int y = 0; y < 61; ++y) {
        for (int x = 0; x < 97; ++x) {
            ASSERT_EQ(g.plane("A").at(x, y), 1.0f);
            // 1/d is stored as a float: the result is d to a few ulps.
            ASSERT_NEAR(g.plane("Z").at(x, y), d, 4 * FLT_EPSILON * d) << x << "," << y;
            ASSERT_EQ(g.plane("id.object").at(x, y), 7.0f);
            ASSERT_EQ(g.plane("id.material").at(x, y), 1.0f);
        }
    }
    EXPECT_EQ(stats.pixels_covered, size_t(97 * 61));
    EXPECT_EQ(stats.triangles_in, 2u);
    EXPECT_EQ(stats.tiles_x, 4);
    EXPECT_EQ(stats.tiles_y, 2);
    EXPECT_EQ(stats.tiles_empty, 0u);
    EXPECT_FALSE(g.has("N.X"));  // only what was asked for
}

TEST(Raster, test02_rectangle_covers_the_pixel_centres_of_its_projection) {
    // A rectangle at depth 4 under a 90 degree camera: x in [-1, 1] maps to
    // pixels [W/2 - W/(2 aspect 4) ...]; compare every centre with the
    // projected rectangle (no centre lies on its border here).
    const int w = 120, h = 80;
    Mesh mesh;
    add_triangle(mesh, {-1.1f, -0.7f, -4}, {1.3f, -0.7f, -4}, {1.3f, 0.9f, -4});
    add_triangle(mesh, {-1.1f, -0.7f, -4}, {1.3f, 0.9f, -4}, {-1.1f, 0.9f, -4});
    const Camera cam = perspective(float(kPi / 2));
    const GBuffer g = rasterize_gbuffer(scene_of(mesh), cam, options(w, h));
    const double aspect = double(w) / h;
    auto px = [&](double x) { return (0.5 + 0.5 * x / 4.0 / aspect) * w; };
    auto py = [&](double y) { return (0.5 - 0.5 * y / 4.0) * h; };
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const double cx = x + 0.5, cy = y + 0.5;
            const bool inside = cx > px(-1.1f) && cx < px(1.3f) && cy > py(0.9f) && cy < py(-0.7f);
            ASSERT_EQ(g.plane("A").at(x, y), inside ? 1.0f : 0.0f) << x << "," << y;
            if (inside) {
                ASSERT_NEAR(g.plane("Z").at(x, y), 4.0f, 4 * FLT_EPSILON * 4);
            } else {
                ASSERT_TRUE(std::isinf(g.plane("Z").at(x, y)));
            }
        }
    }
}

TEST(Raster, test03_plane_facing_orthographic_camera_has_its_distance_everywhere) {
    Mesh mesh;
    add_triangle(mesh, {-10, -10, -3}, {10, -10, -3}, {10, 10, -3});
    add_triangle(mesh, {-10, -10, -3}, {10, 10, -3}, {-10, 10, -3});
    const GBuffer g = rasterize_gbuffer(scene_of(mesh), orthographic(2.0f), options(64, 40));
    for (int y = 0; y < 40; ++y)
        for (int x = 0; x < 64; ++x) {
            ASSERT_EQ(g.plane("A").at(x, y), 1.0f);
            ASSERT_EQ(g.plane("Z").at(x, y), 3.0f);
        }
}

namespace {

// Plane through three double corners: n . p = k.
struct PlaneEq {
    DVec3 n;
    double k;
};
PlaneEq plane_through(DVec3 a, DVec3 b, DVec3 c) {
    const DVec3 n = glm::cross(b - a, c - a);
    return {n, glm::dot(n, a)};
}

}  // namespace

TEST(Raster, test04_tilted_plane_perspective_depth_and_uv_are_analytic) {
    const int w = 160, h = 120;
    const Camera cam = perspective(0.8f);
    // One big triangle in a tilted plane; uv = world (x, y), so the
    // perspective-correct uv at a pixel is the hit point's x and y.
    const Vec3 a(-30, -25, -14), b(30, -20, -5), c(0, 30, -8);
    Mesh mesh;
    add_triangle(mesh, a, b, c);
    mesh.uvs = {Vec2(a.x, a.y), Vec2(b.x, b.y), Vec2(c.x, c.y)};
    const GBuffer g = rasterize_gbuffer(scene_of(mesh), cam, options(w, h, {"uv"}));
    const PlaneEq pl = plane_through(a, b, c);
    auto hit = [&](double px, double py) {
        const DVec3 r = camera_ray(cam, w, h, px, py);
        return r * (pl.k / glm::dot(pl.n, r));
    };
    int checked = 0;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            ASSERT_EQ(g.plane("A").at(x, y), 1.0f);
            const double cx = x + 0.5, cy = y + 0.5;
            const DVec3 p = hit(cx, cy);
            const double z = -p.z;
            // 1/Z is affine in screen space, so moving each corner by at most
            // kSnap in x and y moves 1/Z by at most (|d/dx| + |d/dy|) kSnap.
            const double gx = std::abs(1 / -hit(cx + 0.5, cy).z - 1 / -hit(cx - 0.5, cy).z);
            const double gy = std::abs(1 / -hit(cx, cy + 0.5).z - 1 / -hit(cx, cy - 0.5).z);
            const double inv_err = (gx + gy) * kSnap;
            const double tol_z = z * z * inv_err + 8 * FLT_EPSILON * z;
            ASSERT_NEAR(g.plane("Z").at(x, y), z, tol_z) << x << "," << y;
            // uv/Z is affine too: same argument for the numerator, plus the
            // error of 1/Z in the denominator.
            for (int k = 0; k < 2; ++k) {
                auto f = [&](double qx, double qy) {
                    const DVec3 q = hit(qx, qy);
                    return q[k] / -q.z;
                };
                const double fx = std::abs(f(cx + 0.5, cy) - f(cx - 0.5, cy));
                const double fy = std::abs(f(cx, cy + 0.5) - f(cx, cy - 0.5));
                const double tol = z * ((fx + fy) * kSnap + std::abs(p[k]) * inv_err) + 8 * FLT_EPSILON * (std::abs(p[k]) + 1);
                ASSERT_NEAR(g.plane(k == 0 ? "uv.U" : "uv.V").at(x, y), p[k], tol) << x << "," << y;
            }
            ++checked;
        }
    }
    EXPECT_EQ(checked, w * h);
}

TEST(Raster, test05_tilted_plane_orthographic_depth_is_analytic) {
    const int w = 90, h = 70;
    const Camera cam = orthographic(3.0f);
    const Vec3 a(-20, -20, -9), b(20, -15, -2), c(0, 25, -5);
    Mesh mesh;
    add_triangle(mesh, a, b, c);
    const GBuffer g = rasterize_gbuffer(scene_of(mesh), cam, options(w, h));
    const PlaneEq pl = plane_through(a, b, c);
    const double xmag = 3.0 * w / h;
    auto depth = [&](double px, double py) {
        const double x = (2 * px / w - 1) * xmag, y = (1 - 2 * py / h) * 3.0;
        return -(pl.k - pl.n.x * x - pl.n.y * y) / pl.n.z;
    };
    // Z is affine in screen space: its gradient times the snap bounds the error.
    const double gx = std::abs(depth(1, 0) - depth(0, 0)), gy = std::abs(depth(0, 1) - depth(0, 0));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double z = depth(x + 0.5, y + 0.5);
            ASSERT_NEAR(g.plane("Z").at(x, y), z, (gx + gy) * kSnap + 8 * FLT_EPSILON * z) << x << "," << y;
        }
}

TEST(Raster, test06_sphere_normals_match_the_analytic_ones_within_a_tenth_of_a_degree) {
    const int w = 200, h = 160;
    const Vec3 centre(0.3f, -0.2f, -5.0f);
    const float radius = 1.4f;
    // A camera up and to the right, turned towards the sphere, so N (world)
    // and Nv (camera) differ.
    const Vec3 eye(2.0f, 1.5f, 1.0f);
    const Mat4 camera_to_world = glm::inverse(glm::lookAt(eye, centre, Vec3(0, 1, 0)));
    const Camera cam = perspective(0.6f, camera_to_world);
    const GBuffer g = rasterize_gbuffer(scene_of(sphere_mesh(centre, radius, 720, 360)), cam,
                                        options(w, h, {"N", "Nv"}));
    const DMat4 c2w(camera_to_world);
    const DVec3 origin(eye);
    const DMat3 rot(c2w);
    auto covered = [&](int x, int y) {
        return x >= 0 && y >= 0 && x < w && y < h && g.plane("A").at(x, y) > 0;
    };
    double worst = 0, worst_v = 0;
    int interior = 0;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            bool inner = true;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) inner = inner && covered(x + dx, y + dy);
            if (!inner) continue;
            const DVec3 dir = glm::normalize(rot * camera_ray(cam, w, h, x + 0.5, y + 0.5));
            const DVec3 oc = origin - DVec3(centre);
            const double bq = glm::dot(oc, dir), cq = glm::dot(oc, oc) - double(radius) * radius;
            const double disc = bq * bq - cq;
            ASSERT_GT(disc, 0) << "covered pixel whose ray misses the sphere: " << x << "," << y;
            const double t = -bq - std::sqrt(disc);
            const DVec3 n = glm::normalize(origin + t * dir - DVec3(centre));
            const DVec3 got(g.plane("N.X").at(x, y), g.plane("N.Y").at(x, y), g.plane("N.Z").at(x, y));
            const DVec3 got_v(g.plane("Nv.X").at(x, y), g.plane("Nv.Y").at(x, y), g.plane("Nv.Z").at(x, y));
            ASSERT_NEAR(glm::length(got), 1.0, 1e-6);
            const DVec3 nv = glm::transpose(rot) * n;
            worst = std::max(worst, std::acos(std::min(1.0, glm::dot(got, n))) * 180 / kPi);
            worst_v = std::max(worst_v, std::acos(std::min(1.0, glm::dot(got_v, nv))) * 180 / kPi);
            ++interior;
        }
    }
    EXPECT_GT(interior, 5000);
    EXPECT_LT(worst, 0.1);
    EXPECT_LT(worst_v, 0.1);
}

namespace {

// Reference for a triangle crossing the near plane: the polygon left after
// clipping in camera space, projected by hand.
std::vector<DVec3> clip_near(const std::vector<DVec3>& tri, double znear) {
    std::vector<DVec3> out;
    for (size_t i = 0; i < tri.size(); ++i) {
        const DVec3 &p = tri[i], &q = tri[(i + 1) % tri.size()];
        const double dp = -p.z - znear, dq = -q.z - znear;
        if (dp >= 0) out.push_back(p);
        if ((dp >= 0) != (dq >= 0)) out.push_back(p + (dp / (dp - dq)) * (q - p));
    }
    return out;
}

void expect_clipped_coverage(const std::vector<DVec3>& tri, const char* what) {
    const int w = 128, h = 96;
    const Camera cam = perspective(1.2f, Mat4(1.0f), 0.5f);
    Mesh mesh;
    add_triangle(mesh, Vec3(tri[0]), Vec3(tri[1]), Vec3(tri[2]));
    Material two_sided;
    two_sided.double_sided = true;
    RasterStats stats;
    const GBuffer g = rasterize_gbuffer(scene_of(mesh, two_sided), cam, options(w, h), &stats);
    EXPECT_EQ(stats.triangles_clipped, 1u) << what;
    const double t = std::tan(0.6), aspect = double(w) / h;
    std::vector<DVec2> poly;
    for (const DVec3& p : clip_near(tri, 0.5))
        poly.push_back({(0.5 + 0.5 * p.x / -p.z / (t * aspect)) * w, (0.5 - 0.5 * p.y / -p.z / t) * h});
    ASSERT_GE(poly.size(), 3u) << what;
    // Signed distance of a centre from every edge (the polygon is convex).
    double orientation = 0;
    for (size_t i = 0; i < poly.size(); ++i) {
        const DVec2 &p = poly[i], &q = poly[(i + 1) % poly.size()];
        orientation += p.x * q.y - q.x * p.y;
    }
    int inside_count = 0, ambiguous = 0;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const DVec2 c(x + 0.5, y + 0.5);
            double nearest = 1e300;
            bool inside = true;
            for (size_t i = 0; i < poly.size(); ++i) {
                const DVec2 &p = poly[i], &q = poly[(i + 1) % poly.size()];
                const DVec2 e = q - p;
                const double s = (e.x * (c.y - p.y) - e.y * (c.x - p.x)) / glm::length(e) * (orientation > 0 ? 1 : -1);
                inside = inside && s > 0;
                nearest = std::min(nearest, std::abs(s));
            }
            // Snapping moves an edge by less than 0.01 px: such centres may go either way.
            if (nearest < 0.01) {
                ++ambiguous;
                continue;
            }
            inside_count += inside;
            ASSERT_EQ(g.plane("A").at(x, y), inside ? 1.0f : 0.0f) << what << " at " << x << "," << y;
            if (inside) {
                ASSERT_GE(g.plane("Z").at(x, y), 0.5f * (1 - 1e-6f));
            }
        }
    }
    EXPECT_GT(inside_count, 200) << what;
    EXPECT_LT(ambiguous, 20) << what;
}

}  // namespace

TEST(Raster, test07_triangle_crossing_the_near_plane_covers_exactly_its_clipped_polygon) {
    // One corner behind the camera: clipped into a quadrilateral (two triangles).
    expect_clipped_coverage({{-2.0, -1.5, -4.0}, {2.5, -1.0, -3.0}, {0.3, 0.8, 3.0}}, "one behind");
    // Two corners behind, one of them beside the camera plane: a triangle
    // that a projection without clipping would wrap across the screen.
    expect_clipped_coverage({{-0.5, -0.4, -3.0}, {4.0, 1.0, 2.0}, {-3.0, 2.0, 0.2}}, "two behind");
}

TEST(Raster, test08_triangle_entirely_behind_the_camera_is_outside) {
    Mesh mesh;
    add_triangle(mesh, {-1, -1, 3}, {1, -1, 3}, {0, 1, 3});
    add_triangle(mesh, {-1, -1, 3}, {0, 1, 3}, {1, -1, 3});
    RasterStats stats;
    const GBuffer g = rasterize_gbuffer(scene_of(mesh), perspective(1.0f), options(32, 32), &stats);
    EXPECT_EQ(stats.triangles_outside, 2u);
    EXPECT_EQ(stats.pixels_covered, 0u);
    EXPECT_EQ(stats.tiles_empty, 1u);
    EXPECT_EQ(stats.tile_has_geometry, std::vector<uint8_t>{0});
}

TEST(Raster, test09_tile_depth_ranges_are_those_of_the_covered_pixels) {
    // The teapot seen whole: tiles fully covered, partly covered and empty.
    const Scene scene = make_teapot_scene();
    const Camera camera = choose_camera(scene, "", 160.0f / 100.0f);
    RasterStats stats;
    const GBuffer g = rasterize_gbuffer(scene, camera, options(160, 100), &stats);
    ASSERT_EQ(stats.tile_z_min.size(), stats.tiles_total);
    ASSERT_EQ(stats.tile_z_max.size(), stats.tiles_total);
    RasterStats measured;
    measure_tile_depths(g, measured);
    EXPECT_EQ(stats.tile_z_min, measured.tile_z_min);
    EXPECT_EQ(stats.tile_z_max, measured.tile_z_max);
    size_t empty = 0;
    for (size_t t = 0; t < stats.tiles_total; ++t) {
        if (stats.tile_has_geometry[t]) {
            EXPECT_LE(stats.tile_z_min[t], stats.tile_z_max[t]) << t;
            EXPECT_GT(stats.tile_z_min[t], camera.znear) << t;
        } else {
            ++empty;
            EXPECT_EQ(stats.tile_z_min[t], INFINITY) << t;
            EXPECT_EQ(stats.tile_z_max[t], -INFINITY) << t;
        }
    }
    EXPECT_GT(empty, 0u);
    EXPECT_LT(empty, stats.tiles_total);
}

namespace {

// A grid of cells split along one diagonal, corners at world positions that
// an orthographic camera maps one unit to one pixel. Triangles are sorted into
// 8 classes (cell x parity, cell y parity, which half) so no two triangles of
// a class share even a corner: the sum of the 8 classes' coverage is then the
// number of triangles covering each pixel centre.
struct Grid {
    std::vector<std::array<Vec3, 3>> triangles[8];
};

Grid make_grid(int w, int h, double x0, double y0, double x1, double y1, int nx, int ny, double jitter, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-jitter, jitter);
    std::vector<Vec3> corner((nx + 1) * (ny + 1));
    for (int j = 0; j <= ny; ++j)
        for (int i = 0; i <= nx; ++i) {
            double px = x0 + (x1 - x0) * i / nx, py = y0 + (y1 - y0) * j / ny;
            if (i > 0 && i < nx) px += u(rng) * (x1 - x0) / nx;
            if (j > 0 && j < ny) py += u(rng) * (y1 - y0) / ny;
            // pixel (px, py) -> world (px - w/2, h/2 - py)
            corner[j * (nx + 1) + i] = Vec3(float(px - w / 2.0), float(h / 2.0 - py), -5.0f);
        }
    Grid grid;
    auto ccw = [](Vec3 a, Vec3 b, Vec3 c) {
        if (glm::cross(b - a, c - a).z < 0) std::swap(b, c);
        return std::array<Vec3, 3>{a, b, c};
    };
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const Vec3 tl = corner[j * (nx + 1) + i], tr = corner[j * (nx + 1) + i + 1];
            const Vec3 bl = corner[(j + 1) * (nx + 1) + i], br = corner[(j + 1) * (nx + 1) + i + 1];
            const int cls = (i % 2) * 4 + (j % 2) * 2;
            grid.triangles[cls].push_back(ccw(tl, tr, br));
            grid.triangles[cls + 1].push_back(ccw(tl, br, bl));
        }
    return grid;
}

Mesh mesh_of(const std::vector<std::array<Vec3, 3>>& triangles) {
    Mesh mesh;
    for (const auto& t : triangles) add_triangle(mesh, t[0], t[1], t[2]);
    return mesh;
}

void expect_exact_once(int w, int h, double x0, double y0, double x1, double y1, int nx, int ny, double jitter,
                       const char* what) {
    const Grid grid = make_grid(w, h, x0, y0, x1, y1, nx, ny, jitter, 1234);
    const Camera cam = orthographic(float(h) / 2);
    std::vector<int> count(size_t(w) * h, 0);
    Mesh all;
    for (const auto& cls : grid.triangles) {
        const GBuffer g = rasterize_gbuffer(scene_of(mesh_of(cls)), cam, options(w, h));
        for (size_t p = 0; p < count.size(); ++p) count[p] += int(g.plane("A").data()[p]);
        for (const auto& t : cls) add_triangle(all, t[0], t[1], t[2]);
    }
    RasterStats stats;
    const GBuffer full = rasterize_gbuffer(scene_of(all), cam, options(w, h), &stats);
    size_t expected_total = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            // The rectangle's own border follows the top-left rule: centres
            // on its left and top edges are in, on its right and bottom out.
            const double cx = x + 0.5, cy = y + 0.5;
            const int expected = (cx >= x0 && cx < x1 && cy >= y0 && cy < y1) ? 1 : 0;
            expected_total += size_t(expected);
            ASSERT_EQ(count[size_t(y) * w + x], expected) << what << " at " << x << "," << y;
            ASSERT_EQ(full.plane("A").at(x, y), float(expected)) << what << " at " << x << "," << y;
        }
    EXPECT_EQ(stats.pixels_covered, expected_total);
    EXPECT_EQ(stats.triangles_culled, 0u);
}

}  // namespace

TEST(Raster, test10_mesh_of_small_triangles_covers_every_pixel_exactly_once) {
    // Jittered corners: edges at arbitrary slopes, across tile borders.
    expect_exact_once(100, 76, 3.3, 2.7, 95.6, 71.2, 37, 29, 0.35, "jittered");
    // Corners on pixel centres: every edge runs through centres, and the
    // top-left rule alone decides who owns them.
    expect_exact_once(100, 76, 4.5, 2.5, 92.5, 70.5, 22, 17, 0.0, "aligned");
    // Cells smaller than a pixel.
    expect_exact_once(64, 40, 1.2, 1.7, 61.9, 38.4, 150, 90, 0.3, "sub-pixel");
}

TEST(Raster, test11_output_is_identical_for_any_thread_count) {
    Scene scene = scene_of(sphere_mesh({0, 0, -4}, 1.2f, 96, 48));
    Mesh floor;
    add_triangle(floor, {-5, -1, 0}, {5, -1, 0}, {5, -1, -10});
    add_triangle(floor, {-5, -1, 0}, {5, -1, -10}, {-5, -1, -10});
    floor.uvs.assign(6, Vec2(0.25f, 0.5f));
    scene.meshes.push_back(floor);
    Instance inst;
    inst.mesh = 1;
    inst.object_id = 2;
    scene.instances.push_back(inst);
    ChannelSet all(channel_groups().begin(), channel_groups().end());
    const Camera cam = perspective(0.9f, glm::inverse(glm::lookAt(Vec3(0.5f, 1.0f, 1.0f), Vec3(0, 0, -4), Vec3(0, 1, 0))));
    RasterOptions o = options(333, 211, all);
    o.threads = 1;
    const GBuffer one = rasterize_gbuffer(scene, cam, o);
    o.threads = 2;
    const GBuffer two = rasterize_gbuffer(scene, cam, o);
    o.threads = 0;
    const GBuffer dflt = rasterize_gbuffer(scene, cam, o);
    ASSERT_EQ(one.planes().size(), 19u);  // every rasterized channel (NdotL is not)
    for (const auto& [name, plane] : one.planes()) {
        ASSERT_EQ(0, std::memcmp(plane.data(), two.plane(name).data(), plane.size() * sizeof(float))) << name;
        ASSERT_EQ(0, std::memcmp(plane.data(), dflt.plane(name).data(), plane.size() * sizeof(float))) << name;
    }
}

// A scene for every branch of setup's tests and of the vertex pass: small
// jittered triangles, a sphere through the near plane and past the far one,
// triangles off the image and behind the camera, a floor past the guard band,
// a mirrored double-sided instance, a mesh with triangle materials, a corner
// at infinity, a NaN corner, an index out of range, zero corner normals; counts that are not
// multiples of 8 vertices or 16 triangles.
Scene every_branch_scene() {
    std::mt19937 random(12);
    std::uniform_real_distribution<float> jitter(-0.01f, 0.01f);
    Mesh sphere = sphere_mesh({0.2f, 0.1f, -3.3f}, 1.2f, 181, 97);
    for (Vec3& p : sphere.positions) p += Vec3(jitter(random), jitter(random), jitter(random));
    Scene scene = scene_of(sphere);
    Mesh floor;
    add_triangle(floor, {-1e4f, -1, 1e3f}, {1e4f, -1, 1e3f}, {1e4f, -1, -1e4f});
    add_triangle(floor, {-1e4f, -1, 1e3f}, {1e4f, -1, -1e4f}, {-1e4f, -1, -1e4f});
    // In front of the sphere, seen by every camera below.
    add_triangle(floor, {0.1f, 0.2f, -1.5f}, {1e5f, 0.3f, -1.4f}, {0.2f, 0.6f, -1.6f});  // past the guard band
    add_triangle(floor, {-1, -1, -1.5f}, {1, -1, -1.5f}, {0, std::numeric_limits<float>::infinity(), -1.5f});
    add_triangle(floor, {-1, 0, -1.5f}, {1, 0, -1.5f}, {0, std::numeric_limits<float>::quiet_NaN(), -1.5f});
    add_triangle(floor, {-1, 0.5f, -1.5f}, {1, 0.5f, -1.5f}, {0, 1, -1.5f});
    floor.indices.back() = 1000;  // out of range
    add_triangle(floor, {-0.9f, -0.4f, -1.4f}, {-0.3f, -0.4f, -1.4f}, {-0.6f, 0.1f, -1.4f});
    std::fill(floor.normals.end() - 3, floor.normals.end(), Vec3(0.0f));  // no usable normal: the face's
    scene.meshes.push_back(floor);
    Mesh patches = sphere_mesh({-2.4f, 0.5f, -3.0f}, 0.7f, 67, 33);  // across the image's left side
    patches.triangle_materials.resize(patches.triangle_count());
    for (size_t t = 0; t < patches.triangle_materials.size(); ++t) patches.triangle_materials[t] = uint32_t(t % 3 == 0);
    scene.meshes.push_back(patches);
    Material two_sided;
    two_sided.double_sided = true;
    two_sided.base_color = Vec4(0.2f, 0.9f, 0.4f, 1.0f);
    scene.materials.push_back(two_sided);
    for (uint32_t mesh : {1u, 2u}) {
        Instance instance;
        instance.name = "extra";
        instance.mesh = mesh;
        instance.object_id = 8 + mesh;
        scene.instances.push_back(instance);
    }
    for (uint32_t material : {0u, 1u}) {  // one-sided and double-sided
        Instance mirrored;
        mirrored.name = "mirrored";
        mirrored.mesh = 0;
        mirrored.material = material;
        mirrored.object_to_world = glm::translate(Mat4(1.0f), Vec3(material ? 1.5f : -1.5f, 0, -1)) *
                                   glm::scale(Mat4(1.0f), Vec3(-0.6f, 0.6f, 0.6f));
        scene.instances.push_back(mirrored);
    }
    return scene;
}

TEST(Raster, test12_avx512_passes_give_the_portable_bits) {
    const Scene scene = every_branch_scene();
    Camera far_plane = perspective(1.1f, glm::inverse(glm::lookAt(Vec3(0.3f, 0.4f, 0.5f), Vec3(0, 0, -3), Vec3(0, 1, 0))));
    far_plane.zfar = 3.5f;
    Camera ortho = orthographic(2.5f, 0.0f);
    ortho.zfar = 3.0f;
    ChannelSet all(channel_groups().begin(), channel_groups().end());
    for (const Camera& camera : {far_plane, perspective(0.8f), ortho}) {
        RasterOptions o = options(301, 203, all);
        RasterStats wide, portable;
        const GBuffer a = rasterize_gbuffer(scene, camera, o, &wide);
        if (!wide.avx512) GTEST_SKIP() << "this processor has no AVX-512: there is one path only";
        o.allow_avx512 = false;
        const GBuffer b = rasterize_gbuffer(scene, camera, o, &portable);
        EXPECT_FALSE(portable.avx512);
        EXPECT_GT(wide.pixels_covered, 1000u);
        EXPECT_GT(wide.triangles_culled, 1000u);
        EXPECT_GT(wide.triangles_clipped, 0u);
        EXPECT_GT(wide.triangles_outside, 0u);
        EXPECT_EQ(wide.pixels_covered, portable.pixels_covered);
        EXPECT_EQ(wide.triangles_culled, portable.triangles_culled);
        EXPECT_EQ(wide.triangles_clipped, portable.triangles_clipped);
        EXPECT_EQ(wide.triangles_outside, portable.triangles_outside);
        // Each tile's coverage and depth range (write_coverage's).
        EXPECT_EQ(wide.tile_has_geometry, portable.tile_has_geometry);
        EXPECT_EQ(wide.tile_z_min, portable.tile_z_min);
        EXPECT_EQ(wide.tile_z_max, portable.tile_z_max);
        ASSERT_EQ(a.planes().size(), 19u);
        for (const auto& [name, plane] : a.planes())
            ASSERT_EQ(0, std::memcmp(plane.data(), b.plane(name).data(), plane.size() * sizeof(float))) << name;
    }
}

TEST(Raster, test13_back_faces_are_culled_unless_the_material_is_double_sided) {
    Mesh mesh;
    add_triangle(mesh, {-1, -1, -3}, {0, 1, -3}, {1, -1, -3});  // clockwise seen from the camera
    const Camera cam = perspective(1.0f);
    RasterStats stats;
    GBuffer g = rasterize_gbuffer(scene_of(mesh), cam, options(40, 40, {"N", "Nv"}), &stats);
    EXPECT_EQ(stats.triangles_culled, 1u);
    EXPECT_EQ(stats.pixels_covered, 0u);

    Material two_sided;
    two_sided.double_sided = true;
    g = rasterize_gbuffer(scene_of(mesh, two_sided), cam, options(40, 40, {"N", "Nv"}), &stats);
    EXPECT_EQ(stats.triangles_culled, 0u);
    ASSERT_GT(stats.pixels_covered, 100u);
    // The mesh normal points away from the camera; flipped, it faces it.
    EXPECT_FLOAT_EQ(mesh.normals[0].z, -1.0f);
    EXPECT_EQ(g.plane("N.Z").at(20, 20), 1.0f);
    EXPECT_EQ(g.plane("Nv.Z").at(20, 20), 1.0f);

    // A mirroring instance transform reverses the winding (glTF: with a
    // negative determinant clockwise faces are the front ones), and mirrors the
    // normal with it: the side that was front stays front. Reading the world
    // winding alone would cull the mirrored front face and keep the back one.
    Mesh facing;
    add_triangle(facing, {-1, -1, -3}, {1, -1, -3}, {0, 1, -3});
    const Mat4 mirror = glm::scale(Mat4(1.0f), Vec3(-1, 1, 1));
    g = rasterize_gbuffer(scene_of(facing, Material{}, mirror), cam, options(40, 40, {"N"}), &stats);
    EXPECT_EQ(stats.triangles_culled, 0u);
    EXPECT_GT(stats.pixels_covered, 100u);
    EXPECT_EQ(g.plane("N.Z").at(20, 20), 1.0f);
    rasterize_gbuffer(scene_of(mesh, Material{}, mirror), cam, options(40, 40), &stats);
    EXPECT_EQ(stats.triangles_culled, 1u);
    EXPECT_EQ(stats.pixels_covered, 0u);
}

TEST(Raster, test14_nearer_triangle_wins_and_ties_go_to_the_first_submitted) {
    Mesh mesh;
    add_triangle(mesh, {-9, -9, -6}, {9, -9, -6}, {0, 9, -6});
    add_triangle(mesh, {-9, -9, -4}, {9, -9, -4}, {0, 9, -4});   // nearer: wins
    add_triangle(mesh, {-9, -9, -4}, {9, -9, -4}, {0, 9, -4});   // same depth: loses the tie
    Scene scene = scene_of(mesh);
    scene.materials.push_back(Material{});
    scene.materials.push_back(Material{});
    scene.meshes[0].triangle_materials = {0, 1, 2};
    const GBuffer g = rasterize_gbuffer(scene, perspective(0.5f), options(16, 16, {"id"}));
    EXPECT_EQ(g.plane("id.material").at(8, 8), 2.0f);
    EXPECT_NEAR(g.plane("Z").at(8, 8), 4.0f, 4 * FLT_EPSILON * 4);
}

TEST(Raster, test15_ties_go_to_the_first_submitted_across_chunks_and_for_small_triangles) {
    // Triangles a few pixels wide take the rasterizer's four-pixel path, and
    // 65536 off-screen triangles put the last one in a later chunk of setup
    // (kChunkTriangles in raster/rasterizer.h is 16384):
    // the tie must still go to the first submitted.
    const Vec3 a(-0.05f, -0.05f, -4.0f), b(0.05f, -0.05f, -4.0f), c(0.0f, 0.05f, -4.0f), farther(0, 0, -2.0f);
    Mesh mesh;
    add_triangle(mesh, a + farther, b + farther, c + farther);  // at -6: hidden
    add_triangle(mesh, a, b, c);                                // at -4: wins
    for (int k = 0; k < 65536; ++k) add_triangle(mesh, {-1, -1, 5}, {1, -1, 5}, {0, 1, 5});  // behind the camera
    add_triangle(mesh, a, b, c);                                // at -4, a later chunk: loses the tie
    Scene scene = scene_of(mesh);
    scene.materials.resize(3);
    scene.meshes[0].triangle_materials.assign(mesh.triangle_count(), 0);
    scene.meshes[0].triangle_materials[1] = 1;
    scene.meshes[0].triangle_materials.back() = 2;
    RasterStats stats;
    const GBuffer g = rasterize_gbuffer(scene, perspective(0.5f), options(64, 64, {"id"}), &stats);
    EXPECT_EQ(stats.triangles_outside, 65536u);
    size_t covered = 0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            if (g.plane("A").at(x, y) == 0.0f) continue;
            ++covered;
            EXPECT_EQ(g.plane("id.material").at(x, y), float(material_id(1))) << x << "," << y;
            EXPECT_NEAR(g.plane("Z").at(x, y), 4.0f, 4 * FLT_EPSILON * 4);
        }
    // About 3 x 3 pixels: small enough for the four-pixel path.
    EXPECT_GE(covered, 3u);
    EXPECT_LE(covered, 16u);
}

TEST(Raster, test16_albedo_is_base_colour_times_texture) {
    Mesh mesh;
    add_triangle(mesh, {-1, -1, -3}, {1, -1, -3}, {0, 1, -3});
    mesh.uvs.assign(3, Vec2(0.5f, 0.5f));
    Scene scene = scene_of(mesh);
    scene.materials[0].base_color = Vec4(0.5f, 0.25f, 1.0f, 1.0f);
    GBuffer g = rasterize_gbuffer(scene, perspective(0.5f), options(8, 8, {"albedo"}));
    EXPECT_EQ(g.plane("albedo.G").at(4, 4), 0.25f);
    Texture tex;
    tex.width = tex.height = 1;
    tex.rgba = {0.5f, 0.5f, 0.5f, 1.0f};
    scene.textures.push_back(tex);
    scene.materials[0].base_color_texture = 0;
    g = rasterize_gbuffer(scene, perspective(0.5f), options(8, 8, {"albedo"}));
    EXPECT_EQ(g.plane("albedo.R").at(4, 4), 0.25f);
    EXPECT_EQ(g.plane("albedo.G").at(4, 4), 0.125f);
    EXPECT_EQ(g.plane("albedo.B").at(4, 4), 0.5f);
    EXPECT_EQ(g.plane("albedo.B").at(0, 0), 0.0f);  // background
}

// The tile pass writes ids, albedo and UVs for a whole tile at once where
// they are the same at every covered pixel (one instance, one material); a
// tile with two instances must still get each pixel's own.
TEST(Raster, test17_ids_and_albedo_are_per_instance_within_one_tile) {
    Mesh mesh;  // a square left of the axis, in front of the camera
    add_triangle(mesh, {-1, -1, -3}, {0, -1, -3}, {0, 1, -3});
    add_triangle(mesh, {-1, -1, -3}, {0, 1, -3}, {-1, 1, -3});
    Material red, blue;
    red.base_color = Vec4(1.0f, 0.0f, 0.0f, 1.0f);
    blue.base_color = Vec4(0.0f, 0.0f, 1.0f, 1.0f);
    Scene scene = scene_of(mesh, red);
    scene.materials.push_back(blue);
    Instance right = scene.instances[0];  // the same square, moved right of the axis
    right.name = "right";
    right.material = 1;
    right.object_id = 9;
    right.object_to_world = glm::translate(Mat4(1.0f), Vec3(1.0f, 0.0f, 0.0f));
    scene.instances.push_back(right);
    const int w = 16, h = 16;  // one tile
    for (int with_right = 0; with_right < 2; ++with_right) {
        Scene s = scene;
        if (!with_right) s.instances.pop_back();
        const GBuffer g = rasterize_gbuffer(s, perspective(1.0f), options(w, h, {"albedo", "id", "uv"}));
        const int left_x = w / 2 - 2, right_x = w / 2 + 1, y = h / 2;
        EXPECT_EQ(g.plane("id.object").at(left_x, y), 7.0f);
        EXPECT_EQ(g.plane("id.material").at(left_x, y), float(material_id(0)));
        EXPECT_EQ(g.plane("albedo.R").at(left_x, y), 1.0f);
        EXPECT_EQ(g.plane("albedo.B").at(left_x, y), 0.0f);
        EXPECT_EQ(g.plane("uv.U").at(left_x, y), 0.0f);  // the mesh has no UVs
        EXPECT_EQ(g.plane("id.object").at(right_x, y), with_right ? 9.0f : 0.0f) << with_right;
        EXPECT_EQ(g.plane("id.material").at(right_x, y), with_right ? float(material_id(1)) : 0.0f) << with_right;
        EXPECT_EQ(g.plane("albedo.R").at(right_x, y), 0.0f) << with_right;
        EXPECT_EQ(g.plane("albedo.B").at(right_x, y), with_right ? 1.0f : 0.0f) << with_right;
        EXPECT_EQ(g.plane("id.object").at(0, 0), 0.0f);  // background
        EXPECT_EQ(g.plane("A").at(0, 0), 0.0f);
        EXPECT_EQ(g.plane("A").at(left_x, y), 1.0f);
    }
}

TEST(Raster, test18_bad_input_is_an_error_naming_the_place) {
    Mesh mesh;
    add_triangle(mesh, {-1, -1, -3}, {1, -1, -3}, {0, 1, -3});
    Scene scene = scene_of(mesh);
    scene.instances[0].material = 3;
    try {
        rasterize_gbuffer(scene, perspective(1.0f), options(8, 8));
        FAIL();
    } catch (const Error& e) {
        EXPECT_STREQ(e.what(), "<test>: instance 'test': material index 3 out of range (1 materials)");
    }
    EXPECT_THROW(rasterize_gbuffer(scene_of(mesh), perspective(1.0f), options(8, 8, {"Q"})), Error);
    EXPECT_THROW(rasterize_gbuffer(scene_of(mesh), perspective(1.0f, Mat4(1.0f), 0.0f), options(8, 8)), Error);
    EXPECT_THROW(rasterize_gbuffer(scene_of(mesh), perspective(1.0f), options(0, 8)), Error);
}

// Frames reuse the planes of earlier G-buffers no one holds any more
// (GBuffer::add_group_for_overwrite): what a plane held before must never show
// through, and a plane someone still holds must never be written.
TEST(Raster, test19_reused_planes_show_nothing_of_earlier_frames) {
    const int w = 97, h = 61;
    ChannelSet all(channel_groups().begin(), channel_groups().end());
    Mesh full;  // covers the whole image, every channel non-zero
    add_triangle(full, {-40, -40, -3}, {40, -40, -3}, {40, 40, -3});
    add_triangle(full, {-40, -40, -3}, {40, 40, -3}, {-40, 40, -3});
    full.uvs.assign(6, Vec2(0.25f, 0.5f));
    Material red;
    red.base_color = Vec4(1.0f, 0.0f, 0.0f, 1.0f);
    const Scene covered = scene_of(full, red);
    Mesh small;  // a few pixels in the middle
    add_triangle(small, {-0.05f, -0.05f, -3}, {0.05f, -0.05f, -3}, {0.0f, 0.05f, -3});
    const Scene mostly_empty = scene_of(small);
    const Camera cam = perspective(0.9f);

    GBuffer held = rasterize_gbuffer(covered, cam, options(w, h, all));
    std::map<std::string, std::vector<float>> held_copy;
    for (const auto& [name, plane] : held.planes()) held_copy[name].assign(plane.data(), plane.data() + plane.size());
    for (int round = 0; round < 3; ++round) {
        rasterize_gbuffer(covered, cam, options(w, h, all));  // dropped at once: its planes are free again
        RasterStats stats;
        const GBuffer g = rasterize_gbuffer(mostly_empty, cam, options(w, h, all), &stats);
        ASSERT_GT(stats.pixels_covered, 0u);
        ASSERT_LT(stats.pixels_covered, size_t(w * h / 10));
        const Plane& a = g.plane("A");
        for (const auto& [name, plane] : g.planes()) {
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    if (a.at(x, y) != 0.0f) continue;
                    ASSERT_EQ(plane.at(x, y), GBuffer::background_value(name)) << name << " at " << x << "," << y;
                }
        }
    }
    for (const auto& [name, plane] : held.planes())
        ASSERT_EQ(0, std::memcmp(plane.data(), held_copy[name].data(), plane.size() * sizeof(float))) << name;
}

TEST(Raster, test20_non_finite_corners_are_skipped_not_rasterized) {
    Mesh mesh;
    add_triangle(mesh, {-1, -1, -3}, {1, -1, -3}, {0, 1, -3});
    mesh.positions[2].x = std::numeric_limits<float>::quiet_NaN();
    RasterStats stats;
    const GBuffer g = rasterize_gbuffer(scene_of(mesh), perspective(1.0f), options(8, 8), &stats);
    EXPECT_EQ(stats.pixels_covered, 0u);
    for (size_t p = 0; p < 64; ++p) EXPECT_TRUE(std::isinf(g.plane("Z").data()[p]));
}

TEST(Raster, test21_the_vertex_transform_has_one_written_order_on_every_processor) {
    // The vertex pass's m * (p, 1) is transform_point's order, which the
    // AVX-512 kernel (transform_8) repeats eight at a time; test12 holds the
    // kernel to the portable bits where the processor has AVX-512, this one
    // holds the portable code to the written order everywhere. The values
    // are drawn until the other groupings of the sum give other doubles, so
    // any change of order shows.
    std::mt19937_64 random(7);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    int distinguishing = 0;
    for (int trial = 0; trial < 2000 && distinguishing < 200; ++trial) {
        DMat4 m;
        for (int c = 0; c < 4; ++c)
            for (int r = 0; r < 4; ++r) m[c][r] = u(random);
        const DVec3 p(u(random), u(random), u(random));
        const DVec3 got = toonkit::raster_internal::transform_point(m, p);
        for (int r = 0; r < 3; ++r) {
            const double written = (m[0][r] * p.x + m[1][r] * p.y) + (m[2][r] * p.z + m[3][r]);
            const double left = ((m[0][r] * p.x + m[1][r] * p.y) + m[2][r] * p.z) + m[3][r];
            const double right = m[0][r] * p.x + (m[1][r] * p.y + (m[2][r] * p.z + m[3][r]));
            ASSERT_EQ(got[r], written) << "row " << r;
            if (left != written || right != written) ++distinguishing;
        }
    }
    EXPECT_GE(distinguishing, 200);
}

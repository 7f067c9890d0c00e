// object_lines() against the straightforward version it replaced (kept here
// as the reference, unchanged but for projecting through the library's
// CameraProjection: a hash-map weld and a sort of every half-edge per call,
// serial): the same polylines, point for point, on meshes with
// split vertices, non-manifold and open edges, faces that are degenerate in
// camera space, bad indices, several materials, mirrored and repeated
// instances, near-plane cuts and an orthographic view, at 1 and 2 threads.
// Since issue 26 material boundaries are chains of their own kind: the
// reference's one change is that its chaining keeps them apart.
#include "toonkit/camera.h"
#include "toonkit/error.h"
#include "toonkit/loaders.h"
#include "toonkit/object_lines.h"
#include "toonkit/raster.h"

#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>
#include <unordered_map>

using namespace toonkit;

namespace reference {

struct PositionKey {
    uint32_t bits[3];
    bool operator==(const PositionKey& o) const { return std::memcmp(bits, o.bits, sizeof bits) == 0; }
};
struct PositionHash {
    size_t operator()(const PositionKey& k) const {
        uint64_t h = 1469598103934665603ull;
        for (uint32_t b : k.bits) h = (h ^ b) * 1099511628211ull;
        return size_t(h);
    }
};

struct Piece {
    uint64_t node[2];
    Vec2 point[2];
    bool boundary = false;  // a material boundary
};

float farthest_around(const Plane& z, int x, int y) {
    float far = 0.0f;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) far = std::max(far, z.clamped(x + dx, y + dy));
    return far;
}

class PieceCollector {
public:
    PieceCollector(const Plane& z, const CameraProjection& proj, float tolerance, std::vector<Piece>& out)
        : m_z(z), m_proj(proj), m_tolerance(tolerance), m_out(out) {}

    uint64_t fresh_node() { return m_next_fresh++; }

    void add(DVec3 c0, DVec3 c1, uint64_t n0, uint64_t n1, bool boundary) {
        const double d0 = -c0.z, d1 = -c1.z;
        if (d0 < m_proj.znear() && d1 < m_proj.znear()) return;
        if (d0 < m_proj.znear()) {
            c0 = c0 + (c1 - c0) * ((m_proj.znear() - d0) / (d1 - d0));
            n0 = fresh_node();
        } else if (d1 < m_proj.znear()) {
            c1 = c0 + (c1 - c0) * ((m_proj.znear() - d0) / (d1 - d0));
            n1 = fresh_node();
        }
        const Vec2 p0 = m_proj.pixel_through_matrix(c0), p1 = m_proj.pixel_through_matrix(c1);
        const double w0 = m_proj.clip_w(c0), w1 = m_proj.clip_w(c1);
        const double z0 = -c0.z, z1 = -c1.z;
        const float length = glm::length(p1 - p0);
        if (!std::isfinite(length)) return;
        const int n = std::max(1, int(std::ceil(2.0f * length)));
        int run_start = -1;
        for (int i = 0; i <= n + 1; ++i) {
            const bool visible = i <= n && sample_visible(p0, p1, w0, w1, z0, z1, double(i) / n);
            if (visible && run_start < 0) run_start = i;
            if (!visible && run_start >= 0) {
                const int run_end = i - 1;
                const bool whole = run_start == 0 && run_end == n;
                if (run_end > run_start && (whole || run_end - run_start >= 4)) {
                    Piece piece;
                    piece.node[0] = run_start == 0 ? n0 : fresh_node();
                    piece.node[1] = run_end == n ? n1 : fresh_node();
                    piece.point[0] = glm::mix(p0, p1, float(run_start) / n);
                    piece.point[1] = glm::mix(p0, p1, float(run_end) / n);
                    piece.boundary = boundary;
                    m_out.push_back(piece);
                }
                run_start = -1;
            }
        }
    }

private:
    bool sample_visible(Vec2 p0, Vec2 p1, double w0, double w1, double z0, double z1, double s) const {
        const double t = s * w0 / ((1.0 - s) * w1 + s * w0);
        const double z = z0 + t * (z1 - z0);
        const Vec2 p = glm::mix(p0, p1, float(s));
        const int x = int(std::floor(p.x)), y = int(std::floor(p.y));
        if (x < 0 || y < 0 || x >= m_z.width() || y >= m_z.height()) return false;
        const float far = farthest_around(m_z, x, y);
        return !(far < INFINITY) || z <= double(far) * (1.0 + m_tolerance);
    }

    const Plane& m_z;
    const CameraProjection& m_proj;
    float m_tolerance;
    std::vector<Piece>& m_out;
    uint64_t m_next_fresh = uint64_t(1) << 62;
};

std::vector<Polyline> chain(const std::vector<Piece>& pieces, const char* kind) {
    // A node of a material boundary is another node than the same vertex's
    // of a border (node numbers are below 2^63).
    auto key = [&](uint64_t node, uint32_t piece) { return pieces[piece].boundary ? node | (uint64_t(1) << 63) : node; };
    std::unordered_map<uint64_t, std::vector<uint32_t>> at;
    for (uint32_t i = 0; i < pieces.size(); ++i) {
        at[key(pieces[i].node[0], i)].push_back(i);
        at[key(pieces[i].node[1], i)].push_back(i);
    }
    std::vector<uint8_t> used(pieces.size(), 0);
    std::vector<Polyline> out;
    auto walk = [&](uint64_t node, uint32_t first) {
        Polyline line;
        uint32_t piece = first;
        line.kind = pieces[piece].boundary ? "material_boundary" : kind;
        const Piece& p = pieces[piece];
        line.points.push_back(p.node[0] == node ? p.point[0] : p.point[1]);
        for (;;) {
            used[piece] = 1;
            const Piece& q = pieces[piece];
            const int side = q.node[0] == node ? 1 : 0;
            line.points.push_back(q.point[side]);
            node = q.node[side];
            const std::vector<uint32_t>& next = at[key(node, piece)];
            if (next.size() != 2) break;
            const uint32_t other = next[0] == piece ? next[1] : next[0];
            if (used[other]) break;
            piece = other;
        }
        out.push_back(std::move(line));
    };
    for (uint32_t i = 0; i < pieces.size(); ++i)
        for (int side = 0; side < 2; ++side) {
            const uint64_t node = pieces[i].node[side];
            if (at[key(node, i)].size() == 2) continue;
            for (uint32_t piece : at[key(node, i)])
                if (!used[piece]) walk(node, piece);
        }
    for (uint32_t i = 0; i < pieces.size(); ++i)
        if (!used[i]) walk(pieces[i].node[0], i);
    return out;
}

std::vector<Polyline> object_lines(const Scene& scene, const Camera& camera, const GBuffer& gbuffer,
                                   ObjectEdgeKind kind, const ObjectLineOptions& options, ObjectLineStats* stats) {
    const Plane& depth = gbuffer.plane("Z");
    const CameraProjection proj(camera, gbuffer.width(), gbuffer.height());
    const double cos_crease = std::cos(M_PI - double(options.crease_angle_deg) * M_PI / 180.0);
    const DMat4 world_to_camera = glm::inverse(DMat4(camera.camera_to_world));

    std::vector<Piece> pieces;
    PieceCollector collector(depth, proj, options.depth_tolerance, pieces);
    ObjectLineStats counts;
    uint64_t node_base = 0;
    for (const Instance& instance : scene.instances) {
        if (instance.mesh >= scene.meshes.size()) continue;
        const Mesh& mesh = scene.meshes[instance.mesh];
        const DMat4 to_camera = world_to_camera * DMat4(instance.object_to_world);
        const bool mirrored = glm::determinant(glm::dmat3(to_camera)) < 0.0;

        std::unordered_map<PositionKey, uint32_t, PositionHash> weld;
        std::vector<uint32_t> welded(mesh.positions.size());
        std::vector<DVec3> points;
        for (size_t i = 0; i < mesh.positions.size(); ++i) {
            PositionKey key;
            std::memcpy(key.bits, &mesh.positions[i], sizeof key.bits);
            auto [it, fresh] = weld.try_emplace(key, uint32_t(points.size()));
            if (fresh) points.push_back(DVec3(to_camera * glm::dvec4(DVec3(mesh.positions[i]), 1.0)));
            welded[i] = it->second;
        }

        const size_t triangles = mesh.triangle_count();
        std::vector<DVec3> normal(triangles);
        std::vector<uint8_t> front(triangles);
        std::vector<std::pair<uint64_t, uint32_t>> half_edges;
        half_edges.reserve(triangles * 3);
        for (size_t t = 0; t < triangles; ++t) {
            uint32_t v[3];
            bool ok = true;
            for (int k = 0; k < 3; ++k) {
                const uint32_t index = mesh.indices[3 * t + k];
                ok = ok && index < welded.size();
                v[k] = ok ? welded[index] : 0;
            }
            if (!ok || v[0] == v[1] || v[1] == v[2] || v[2] == v[0]) continue;
            DVec3 n = glm::cross(points[v[1]] - points[v[0]], points[v[2]] - points[v[0]]);
            if (mirrored) n = -n;
            const double len = glm::length(n);
            if (!(len > 0.0)) continue;
            normal[t] = n / len;
            front[t] = proj.perspective() ? glm::dot(n, -points[v[0]]) > 0.0 : n.z > 0.0;
            for (int k = 0; k < 3; ++k) {
                const uint32_t a = v[k], b = v[(k + 1) % 3];
                half_edges.push_back({(uint64_t(std::min(a, b)) << 32) | std::max(a, b), uint32_t(t)});
            }
        }
        std::sort(half_edges.begin(), half_edges.end());
        auto material_of = [&](uint32_t t) {
            return mesh.triangle_materials.size() == triangles ? mesh.triangle_materials[t] : instance.material;
        };
        for (size_t i = 0; i < half_edges.size();) {
            size_t j = i;
            while (j < half_edges.size() && half_edges[j].first == half_edges[i].first) ++j;
            const size_t faces = j - i;
            const uint32_t f0 = half_edges[i].second, f1 = faces > 1 ? half_edges[i + 1].second : f0;
            bool selected = false;
            switch (kind) {
                case ObjectEdgeKind::Silhouette: selected = faces == 2 && front[f0] != front[f1]; break;
                case ObjectEdgeKind::Crease:
                    selected = faces == 2 && glm::dot(normal[f0], normal[f1]) < cos_crease;
                    break;
                case ObjectEdgeKind::Border:
                    selected = faces == 1 || (options.material_boundaries && faces == 2 &&
                                              material_of(f0) != material_of(f1));
                    break;
                default: break;
            }
            ++counts.edges;
            if (selected) {
                ++counts.selected;
                const uint32_t a = uint32_t(half_edges[i].first >> 32), b = uint32_t(half_edges[i].first);
                collector.add(points[a], points[b], node_base + a, node_base + b,
                              kind == ObjectEdgeKind::Border && faces != 1);
            }
            i = j;
        }
        node_base += points.size();
    }
    counts.segments_visible = pieces.size();
    if (stats) *stats = counts;
    return chain(pieces, to_string(kind));
}

}  // namespace reference

namespace {

constexpr ObjectEdgeKind kKinds[] = {ObjectEdgeKind::Silhouette, ObjectEdgeKind::Crease, ObjectEdgeKind::Border};

GBuffer depth_of(const Scene& scene, const Camera& camera, int w, int h) {
    RasterOptions options;
    options.width = w;
    options.height = h;
    options.groups = {"Z"};
    return rasterize_gbuffer(scene, camera, options);
}

void expect_same_lines(const std::vector<Polyline>& got, const std::vector<Polyline>& want) {
    ASSERT_EQ(got.size(), want.size());
    for (size_t i = 0; i < got.size(); ++i) {
        ASSERT_EQ(got[i].kind, want[i].kind);
        ASSERT_EQ(got[i].points.size(), want[i].points.size()) << "polyline " << i;
        EXPECT_EQ(std::memcmp(got[i].points.data(), want[i].points.data(), got[i].points.size() * sizeof(Vec2)), 0)
            << "polyline " << i;
    }
}

// Every kind through both versions, the new one at 1 and 2 threads: the same
// polylines, bit for bit, and the same counts. At 1 thread each kind starts
// from an empty cache (topology built, view computed for that kind alone); at
// 2 threads each reuses what the calls before it left (the view shared
// across kinds, normals added to it for the creases). Returns the polylines
// drawn.
size_t expect_same_as_reference(const Scene& scene, const Camera& camera, int w, int h,
                                const ObjectLineOptions& options = {}) {
    const GBuffer g = depth_of(scene, camera, w, h);
    size_t drawn = 0;
    for (int threads : {1, 2}) {
        SCOPED_TRACE("threads " + std::to_string(threads));
        for (ObjectEdgeKind kind : kKinds) {
            SCOPED_TRACE(to_string(kind));
            ObjectLineStats want_stats;
            const auto want = reference::object_lines(scene, camera, g, kind, options, &want_stats);
            if (threads == 1) drawn += want.size();
            if (threads == 1) clear_object_line_cache();
            ObjectLineStats got_stats;
            std::vector<Polyline> got;
            tbb::task_arena(threads).execute([&] { got = object_lines(scene, camera, g, kind, options, &got_stats); });
            EXPECT_EQ(got_stats.edges, want_stats.edges);
            EXPECT_EQ(got_stats.selected, want_stats.selected);
            EXPECT_EQ(got_stats.segments_visible, want_stats.segments_visible);
            expect_same_lines(got, want);
        }
    }
    return drawn;
}

Mat4 look_at_matrix(Vec3 eye, Vec3 target, Vec3 up) { return glm::inverse(glm::lookAt(eye, target, up)); }

Camera orbit_camera(const Scene& scene, double angle, float elevation = 0.3f) {
    Camera camera = scene.framing_camera(4.0f / 3.0f);
    Vec3 lo, hi;
    scene.bounds(lo, hi);
    const Vec3 centre = 0.5f * (lo + hi);
    const Vec3 eye = camera.position() - centre;
    const float r = glm::length(eye);
    const Vec3 from = centre + r * Vec3(float(std::sin(angle)) * std::cos(elevation), std::sin(elevation),
                                        float(std::cos(angle)) * std::cos(elevation));
    camera.camera_to_world = look_at_matrix(from, centre, Vec3(0, 1, 0));
    return camera;
}

// A bumpy open grid whose quads each have their own four vertices (welded
// back together by position), with a duplicated face (three faces on its
// edges), a face whose corners are collinear (no normal), a face with an
// index out of range, a face with two corners at one point, and two
// materials in stripes.
Mesh torture_grid(int n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> bump(-0.15f, 0.15f);
    std::vector<float> height((n + 1) * (n + 1));
    for (float& h : height) h = bump(rng);
    Mesh mesh;
    mesh.name = "torture grid";
    auto corner = [&](int i, int j) {
        return Vec3(float(i) / n * 2.0f - 1.0f, height[j * (n + 1) + i], float(j) / n * 2.0f - 1.0f);
    };
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const uint32_t base = uint32_t(mesh.positions.size());
            mesh.positions.insert(mesh.positions.end(),
                                  {corner(i, j), corner(i + 1, j), corner(i + 1, j + 1), corner(i, j + 1)});
            // Alternate diagonals, so both windings of the split show up.
            if ((i + j) % 2 == 0)
                mesh.indices.insert(mesh.indices.end(), {base, base + 3, base + 1, base + 1, base + 3, base + 2});
            else
                mesh.indices.insert(mesh.indices.end(), {base, base + 3, base + 2, base, base + 2, base + 1});
            const uint32_t material = (i / 3) % 2;
            mesh.triangle_materials.insert(mesh.triangle_materials.end(), {material, material});
        }
    // Duplicated face.
    mesh.indices.insert(mesh.indices.end(), {mesh.indices[30], mesh.indices[31], mesh.indices[32]});
    mesh.triangle_materials.push_back(0);
    // Collinear corners: edges, but no normal.
    const uint32_t base = uint32_t(mesh.positions.size());
    const Vec3 a = corner(n / 2, n / 2), b = corner(n / 2 + 1, n / 2);
    mesh.positions.insert(mesh.positions.end(), {a, 0.5f * (a + b), b});
    mesh.indices.insert(mesh.indices.end(), {base, base + 1, base + 2});
    mesh.triangle_materials.push_back(1);
    // Out of range; two corners at one point.
    mesh.indices.insert(mesh.indices.end(), {0, 1, uint32_t(mesh.positions.size() + 7)});
    mesh.indices.insert(mesh.indices.end(), {0, 1, 4});  // 1 and 4 weld together (one point)
    mesh.triangle_materials.insert(mesh.triangle_materials.end(), {0, 0});
    // -0.0 is not welded to +0.0 (other bits), yet lands on the same camera-space
    // point: a face whose normal is exactly zero in every view, on a grid edge.
    const Vec3 p = corner(n / 2, n / 2);  // x = z = +0.0
    EXPECT_TRUE(p.x == 0.0f && !std::signbit(p.x) && p.z == 0.0f);
    const uint32_t signed_zero = uint32_t(mesh.positions.size());
    mesh.positions.push_back(Vec3(-0.0f, p.y, -0.0f));
    const uint32_t at_p = uint32_t(4 * ((n / 2) * n + n / 2));  // corner 0 of quad (n/2, n/2)
    mesh.indices.insert(mesh.indices.end(), {at_p, signed_zero, at_p + 1});
    mesh.triangle_materials.push_back(1);
    mesh.normals.assign(mesh.positions.size(), Vec3(0, 1, 0));
    return mesh;
}

}  // namespace

TEST(ObjectLinesReference, test01_teapot_from_around) {
    const Scene scene = make_teapot_scene(12);
    size_t drawn = 0;
    for (double angle : {0.0, 1.3, 2.9, 4.4}) drawn += expect_same_as_reference(scene, orbit_camera(scene, angle), 400, 300);
    EXPECT_GT(drawn, 20u);
}

TEST(ObjectLinesReference, test02_torture_grid_mirrored_and_repeated) {
    Scene scene;
    scene.source = "<torture>";
    scene.meshes.push_back(torture_grid(24, 7));
    scene.materials = {Material{}, Material{}};
    scene.materials[0].double_sided = scene.materials[1].double_sided = true;
    Instance plain;
    plain.mesh = 0;
    Instance mirrored = plain;  // the same mesh again, mirrored and moved
    mirrored.object_to_world = glm::translate(Mat4(1.0f), Vec3(0.5f, 0.6f, -0.4f)) *
                               glm::scale(Mat4(1.0f), Vec3(-0.7f, 0.7f, 0.7f)) *
                               glm::rotate(Mat4(1.0f), 0.6f, Vec3(1, 0, 0));
    mirrored.object_id = 2;
    scene.instances = {plain, mirrored};
    size_t drawn = 0;
    for (double angle : {0.4, 2.0, 3.7}) drawn += expect_same_as_reference(scene, orbit_camera(scene, angle, 0.6f), 320, 240);
    ObjectLineOptions no_materials;
    no_materials.material_boundaries = false;
    no_materials.crease_angle_deg = 170.0f;
    drawn += expect_same_as_reference(scene, orbit_camera(scene, 1.0, 0.5f), 320, 240, no_materials);
    EXPECT_GT(drawn, 20u);
}

TEST(ObjectLinesReference, test03_near_plane_cuts_and_orthographic) {
    Scene scene;
    scene.source = "<sphere and grid>";
    scene.meshes.push_back(make_sphere_mesh(1.0f, 24, 48));
    scene.meshes.push_back(torture_grid(12, 3));
    scene.materials = {Material{}, Material{}};
    Instance sphere, grid;
    sphere.mesh = 0;
    grid.mesh = 1;
    grid.object_id = 2;
    grid.object_to_world = glm::translate(Mat4(1.0f), Vec3(0.0f, -1.2f, 0.0f)) * glm::scale(Mat4(1.0f), Vec3(4.0f));
    scene.instances = {sphere, grid};
    // The eye just outside the sphere, near plane inside it: edges cut by the plane.
    Camera inside;
    inside.znear = 0.4f;
    inside.yfov = 1.2f;
    inside.camera_to_world = look_at_matrix(Vec3(0.2f, 0.3f, 1.25f), Vec3(0.0f, -0.5f, 0.0f), Vec3(0, 1, 0));
    ObjectLineOptions every_edge;
    every_edge.crease_angle_deg = 179.9f;  // every sphere edge: many cut by the near plane
    EXPECT_GT(expect_same_as_reference(scene, inside, 320, 240, every_edge), 0u);
    Camera ortho;
    ortho.type = Camera::Type::Orthographic;
    ortho.ymag = 2.5f;
    ortho.camera_to_world = look_at_matrix(Vec3(3.0f, 2.0f, 4.0f), Vec3(0.0f), Vec3(0, 1, 0));
    EXPECT_GT(expect_same_as_reference(scene, ortho, 320, 240), 0u);
}

TEST(ObjectLinesReference, test04_scanned_meshes) {
    size_t meshes = 0;
    for (const char* name : {"bunny.ply", "dragon_48k.ply"}) {
        const std::filesystem::path path = std::filesystem::path(TOONKIT_SOURCE_DIR) / "reference/meshes" / name;
        if (!std::filesystem::exists(path)) continue;
        SCOPED_TRACE(name);
        const Scene scene = load_scene(path.string());
        for (double angle : {0.0, 2.2}) expect_same_as_reference(scene, orbit_camera(scene, angle), 640, 480);
        ++meshes;
    }
    if (meshes == 0) GTEST_SKIP() << "reference/meshes not fetched (reference/fetch_meshes.sh)";
}

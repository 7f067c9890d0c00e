// Hard geometry through the rasterizer and the pipeline: slivers, zero-area
// triangles, T-junctions, coincident faces (z-fighting), grazing angles, a
// camera inside an object and a 5-million-triangle mesh. Every frame is
// checked for NaN, Inf and values out of range.
//
// Most cases look at a unit square [-1, 1]^2 at depth 5 through a camera
// whose field of view puts it at pixels [16, 48) of a 64x64 image: every
// edge of the square falls between pixel centres, so the covered pixels are
// known exactly (32 x 32 = 1024) whatever the tessellation.
#include "stress_util.h"

#include <sys/resource.h>

#include <chrono>

using namespace stress;

namespace {

constexpr int kSide = 64;
constexpr float kDepth = 5.0f;

Camera square_camera() {
    Camera c;
    c.name = "square";
    c.yfov = float(2.0 * std::atan(2.0 / double(kDepth)));  // the square spans half the height
    c.znear = 0.01f;
    return c;
}

// A scene of one raw mesh (no finalize_mesh: the rasterizer itself must cope).
Scene raw_scene(Mesh mesh, bool double_sided = false, Camera camera = square_camera()) {
    Scene s;
    s.source = "<stress>";
    Material m;
    m.double_sided = double_sided;
    s.materials.push_back(m);
    Instance inst;
    inst.name = "mesh";
    s.instances.push_back(inst);
    s.meshes.push_back(std::move(mesh));
    s.cameras.push_back(camera);
    s.lights.push_back(s.default_light());
    return s;
}

Vec3 at_depth(float x, float y) { return Vec3(x, y, -kDepth); }

size_t covered(const Frame& f) {
    const Plane& a = f.aovs.plane("A");
    size_t n = 0;
    for (size_t i = 0; i < a.size(); ++i) n += a.data()[i] > 0.0f;
    return n;
}

// The square's interior pixels all at depth 5, facing the camera.
void expect_square(const Frame& f, const std::string& what) {
    SCOPED_TRACE(what);
    EXPECT_EQ(covered(f), 1024u);
    const Plane& z = f.aovs.plane("Z");
    const Plane& nz = f.aovs.plane("Nv.Z");
    for (int y = 16; y < 48; ++y)
        for (int x = 16; x < 48; ++x) {
            ASSERT_NEAR(z.at(x, y), kDepth, kDepth * 4e-7f) << x << "," << y;
            ASSERT_NEAR(nz.at(x, y), 1.0f, 1e-6f) << x << "," << y;
        }
}

const Style& channels_style() {
    static Style s = style_of(R"({"shader": {"plugin": "toon"},
                                  "edges": [{"plugin": "sobel", "source": "Nv"}, {"plugin": "contour", "source": "Z"}]})");
    return s;
}

RenderOptions square_options() {
    RenderOptions o = size_of(kSide, kSide);
    o.extra_groups = {"N", "Nv", "id", "uv", "albedo"};
    return o;
}

}  // namespace

TEST(StressGeometry, test01_a_fan_of_4000_slivers_covers_the_square_exactly) {
    // From corner (-1, -1) to 2000 points along the top edge and 2000 along
    // the right edge: triangles 1e-3 wide at their far end, far thinner than
    // a pixel, most covering no pixel centre at all.
    Mesh m;
    m.positions.push_back(at_depth(-1, -1));
    const int n = 2000;
    for (int i = 0; i <= n; ++i) m.positions.push_back(at_depth(-1.0f + 2.0f * i / n, 1.0f));  // top, left to right
    for (int i = 1; i <= n; ++i) m.positions.push_back(at_depth(1.0f, 1.0f - 2.0f * i / n));   // right, top to bottom
    for (uint32_t i = 1; i + 1 < m.positions.size(); ++i) m.indices.insert(m.indices.end(), {0, i + 1, i});
    m.normals.assign(m.positions.size(), Vec3(0, 0, 1));
    const Frame f = render_checked(raw_scene(m), channels_style(), square_options(), "slivers");
    expect_square(f, "slivers");
}

TEST(StressGeometry, test02_zero_area_triangles_draw_nothing_and_are_dropped) {
    Mesh m = make_plane_mesh(2.0f, 8);
    for (auto& p : m.positions) p.z = -kDepth;
    const size_t good = m.triangle_count();
    // Repeated corners, collinear corners (along the diagonal and along an
    // edge), and all three corners at one point.
    const uint32_t a = 0, b = 1, c = uint32_t(m.positions.size() - 1);
    m.positions.push_back(0.5f * (m.positions[a] + m.positions[c]));  // exactly on the line a-c
    const uint32_t mid = uint32_t(m.positions.size() - 1);
    m.normals.push_back(Vec3(0, 0, 1));
    m.uvs.push_back(Vec2(0.625f, 0.375f));
    m.indices.insert(m.indices.end(), {a, a, b, b, c, c, a, mid, c, c, mid, a, mid, mid, mid, a, b, a});
    const Frame f = render_checked(raw_scene(m), channels_style(), square_options(), "zero-area");
    expect_square(f, "zero-area");
    Mesh cleaned = m;
    const MeshCleanup cleanup = finalize_mesh(cleaned);
    EXPECT_EQ(cleanup.dropped_degenerate, 6u);
    EXPECT_EQ(cleaned.triangle_count(), good);
}

TEST(StressGeometry, test03_axis_aligned_t_junction_leaves_no_crack) {
    // The left half two triangles, the right half three, its shared edge
    // x = 0 split at the T vertex (0, 0). x = 0 snaps to one subpixel column
    // on both sides, so the edge functions agree exactly: no pixel is lost.
    Mesh m;
    m.positions = {at_depth(-1, -1), at_depth(0, -1), at_depth(0, 1), at_depth(-1, 1),
                   at_depth(1, -1),  at_depth(1, 1),  at_depth(0, 0)};
    m.indices = {0, 1, 2, 0, 2, 3, 1, 4, 6, 6, 4, 5, 6, 5, 2};
    m.normals.assign(m.positions.size(), Vec3(0, 0, 1));
    const Frame f = render_checked(raw_scene(m), channels_style(), square_options(), "T-junction");
    expect_square(f, "T-junction");
}

TEST(StressGeometry, test04_t_junction_off_the_subpixel_grid_may_only_crack_on_the_edge) {
    // The diagonal (-1,-1)-(1,1) is one edge of the upper-left triangle and is
    // split on the other side at t = 1/3, a point no subpixel holds: snapped,
    // the T vertex is off the long edge by at most half a subpixel diagonal
    // (1/362 px). A crack (or an overlap) can therefore only hold pixel
    // centres within that distance of the diagonal, and on this image the
    // only centres that close are the ones exactly on it (x + y = 63; the
    // next are 0.7 px away). toonkit does not weld T-junctions: this says
    // exactly where a crack can be.
    Mesh m;
    const float t = -1.0f / 3.0f;
    m.positions = {at_depth(-1, -1), at_depth(1, 1), at_depth(-1, 1), at_depth(1, -1), at_depth(t, t)};
    m.indices = {0, 1, 2, 0, 3, 4, 4, 3, 1};
    m.normals.assign(m.positions.size(), Vec3(0, 0, 1));
    const Frame f = render_checked(raw_scene(m), channels_style(), square_options(), "T-junction off grid");
    const Plane& a = f.aovs.plane("A");
    size_t holes = 0;
    for (int y = 16; y < 48; ++y)
        for (int x = 16; x < 48; ++x) {
            if (a.at(x, y) > 0.0f) continue;
            ++holes;
            EXPECT_EQ(x + y, 63) << "a crack away from the T-junction's edge at " << x << "," << y;
        }
    std::printf("[ geometry ] off-grid T-junction: %zu of 32 centres on the split edge uncovered\n", holes);
    EXPECT_LE(holes, 32u);
}

TEST(StressGeometry, test05_coincident_faces_first_submitted_wins) {
    // z-fighting, what toonkit does: two faces with the same triangles give
    // bit-identical depths (the same arithmetic on the same inputs), and the
    // depth test is strict, so the first one submitted (instance order, then
    // triangle order) shows at every pixel; swapping the order swaps the
    // winner. No pixel mixes the two.
    Mesh m = make_plane_mesh(2.0f, 4);
    for (auto& p : m.positions) p.z = -kDepth;
    for (bool swap : {false, true}) {
        Scene s = raw_scene(m);
        s.instances.push_back(s.instances[0]);
        s.instances[0].object_id = swap ? 2 : 1;
        s.instances[1].object_id = swap ? 1 : 2;
        const Frame f = render_checked(s, channels_style(), square_options(), "coincident");
        const Plane& id = f.aovs.plane("id.object");
        const float first = swap ? 2.0f : 1.0f;
        size_t others = 0;
        for (int y = 16; y < 48; ++y)
            for (int x = 16; x < 48; ++x) others += id.at(x, y) != first;
        EXPECT_EQ(others, 0u) << "the second coincident face showed through";
    }
}

TEST(StressGeometry, test06_coplanar_faces_tessellated_differently_agree_in_depth) {
    // Same plane, different triangles (4x4 grid against 2 triangles along
    // the other diagonal): depths come from different corner weights and may
    // differ in the last bits, so which face wins is then up to rounding.
    // What is guaranteed: the depths agree to float precision (a few ulps),
    // so whichever wins, Z and the normal are right; the winners' share is
    // printed.
    Mesh grid = make_plane_mesh(2.0f, 4);
    for (auto& p : grid.positions) p.z = -kDepth;
    Mesh two;
    two.positions = {at_depth(-1, -1), at_depth(1, -1), at_depth(1, 1), at_depth(-1, 1)};
    two.indices = {0, 1, 3, 1, 2, 3};
    two.normals.assign(4, Vec3(0, 0, 1));
    Scene s = raw_scene(grid);
    s.meshes.push_back(two);
    Instance second = s.instances[0];
    second.mesh = 1;
    second.object_id = 2;
    s.instances.push_back(second);
    const Frame f = render_checked(s, channels_style(), square_options(), "coplanar");
    expect_square(f, "coplanar");
    const Plane& id = f.aovs.plane("id.object");
    size_t second_wins = 0;
    for (int y = 16; y < 48; ++y)
        for (int x = 16; x < 48; ++x) second_wins += id.at(x, y) == 2.0f;
    std::printf("[ geometry ] coplanar, different tessellation: the second face wins %zu of 1024 pixels\n",
                second_wins);
}

TEST(StressGeometry, test07_grazing_angles) {
    // A plane seen exactly edge-on projects to a line of zero area: nothing.
    // Tilted 1e-4 rad off edge-on, it covers a thin band; its normals are
    // nearly perpendicular to the view, and nothing may be NaN.
    for (double tilt : {0.0, 1e-4, 1e-2}) {
        Mesh m = make_plane_mesh(2.0f, 16);
        // Rotate into the plane y = 0 (normal +Y), tilted towards the camera,
        // then put it at depth 5.
        const glm::dmat3 r = rotation_about({1, 0, 0}, -M_PI / 2 + tilt);
        for (auto& p : m.positions) p = Vec3(r * glm::dvec3(p)) + Vec3(0, 0, -kDepth);
        for (auto& n : m.normals) n = Vec3(r * glm::dvec3(n));
        const Frame f = render_checked(raw_scene(m, true), channels_style(), square_options(),
                                       "grazing " + std::to_string(tilt));
        // The band's height: the plane's depth extent 2 sin(tilt) seen at 5:
        // 2 sin(tilt) / (2 * 5 * tan(fov / 2)) * 64 pixels.
        const double band = 2.0 * std::sin(tilt) / (2.0 * kDepth * 0.4) * kSide;
        const size_t n = covered(f);
        std::printf("[ geometry ] grazing %.0e rad: %zu pixels covered (band %.3g px high)\n", tilt, n, band);
        if (tilt == 0.0) {
            EXPECT_EQ(n, 0u);
        }
        EXPECT_LE(double(n), (std::ceil(band) + 1.0) * 34.0);
    }
}

TEST(StressGeometry, test08_camera_inside_a_sphere) {
    // From the centre of a sphere every face is a back face: a single-sided
    // material culls them all (nothing covered); a double-sided one covers
    // every pixel at planar depth r * cos(angle to the axis), with the flipped
    // normals facing the eye.
    const float r = 3.0f;
    Mesh sphere = make_sphere_mesh(r, 64, 128);
    Camera c;
    c.name = "inside";
    c.yfov = 1.2f;
    c.znear = 0.01f;
    {
        const Frame f = render_checked(raw_scene(sphere, false, c), channels_style(), square_options(), "inside, culled");
        EXPECT_EQ(covered(f), 0u);
    }
    const Frame f = render_checked(raw_scene(sphere, true, c), channels_style(), square_options(), "inside");
    EXPECT_EQ(covered(f), size_t(kSide) * kSide);
    // The inscribed polyhedron's faces are nearer than r by at most
    // 1 - cos(pi/64) per angular step, two steps (latitude and longitude).
    const double tol = 2.0 * (1.0 - std::cos(M_PI / 64.0)) + 1e-6;
    const Plane& z = f.aovs.plane("Z");
    const double t = std::tan(0.6);
    double worst = 0, worst_facing = 1;
    for (int y = 0; y < kSide; ++y)
        for (int x = 0; x < kSide; ++x) {
            const glm::dvec3 d = glm::normalize(glm::dvec3((x + 0.5 - 32) / 32 * t, (32 - y - 0.5) / 32 * t, -1));
            const double expected = r * -d.z;
            worst = std::max(worst, std::abs(z.at(x, y) - expected) / expected);
            const glm::dvec3 nv(f.aovs.plane("Nv.X").at(x, y), f.aovs.plane("Nv.Y").at(x, y),
                                f.aovs.plane("Nv.Z").at(x, y));
            worst_facing = std::min(worst_facing, glm::dot(nv, -d));
        }
    std::printf("[ geometry ] inside a sphere: largest relative Z error %.3g (bound %.3g), least N.E %.4f\n", worst,
                tol, worst_facing);
    EXPECT_LE(worst, tol);
    EXPECT_GT(worst_facing, 0.99);
}

TEST(StressGeometry, test09_five_million_triangles) {
    // A 1582 x 1582 quad heightfield (5,005,448 triangles, 2.5M vertices)
    // with analytic normals, filling the view, through the default style.
    const int q = 1582;
    Mesh m;
    m.name = "heightfield";
    m.positions.reserve(size_t(q + 1) * (q + 1));
    m.normals.reserve(m.positions.capacity());
    for (int j = 0; j <= q; ++j)
        for (int i = 0; i <= q; ++i) {
            const double x = -2.0 + 4.0 * i / q, y = -2.0 + 4.0 * j / q;
            const double h = 0.05 * std::sin(7 * x) * std::cos(5 * y);
            m.positions.push_back(Vec3(float(x), float(y), float(h - 4.0)));
            m.normals.push_back(Vec3(glm::normalize(glm::dvec3(-0.35 * std::cos(7 * x) * std::cos(5 * y),
                                                               0.25 * std::sin(7 * x) * std::sin(5 * y), 1.0))));
        }
    m.indices.reserve(size_t(q) * q * 6);
    for (int j = 0; j < q; ++j)
        for (int i = 0; i < q; ++i) {
            const uint32_t a = uint32_t(j * (q + 1) + i), b = a + 1, c = a + uint32_t(q + 1), d = c + 1;
            m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
        }
    ASSERT_EQ(m.triangle_count(), 5005448u);
    Camera c;
    c.name = "above";
    c.yfov = 0.6f;
    c.znear = 0.1f;
    Scene s = raw_scene(std::move(m), false, c);
    const auto t0 = std::chrono::steady_clock::now();
    const Frame f = render_checked(s, Style::default_style(Registry::global()), size_of(640, 480), "5M triangles");
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    const double peak_mb = double(usage.ru_maxrss) / 1024.0;
    std::printf("[ geometry ] 5,005,448 triangles at 640x480: %.2f s, peak RSS %.0f MB\n", seconds, peak_mb);
    EXPECT_EQ(f.stats.counter("triangles"), 5005448);
    EXPECT_EQ(covered(f), size_t(640) * 480);
    // Where the bytes go: the mesh (24 B per vertex, 12 B per triangle:
    // ~120 MB), the rasterizer's clip vertices (48 B each, ~120 MB), screen
    // triangles (56 B each, ~280 MB) and their bin entries (8 B per tile
    // touched, ~40 MB): about 0.6 GB. Allow twice that, plus the process.
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
    EXPECT_LT(peak_mb, 1500.0);
#endif
}

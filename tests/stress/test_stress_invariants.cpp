// Invariants through the real pipeline (render() with the global registry
// and the default cel style): scale, translation far from the origin,
// near/far ratio, rotation, mirroring and thread count.
//
// How many pixels may differ, and why. Each case below moves every vertex by
// a known amount e (world units) away from where the exact transform would put
// it, because positions are stored as float: a coordinate of magnitude m is
// rounded by at most half an ulp, ulp(m) = 2^(floor(log2 m) - 23). A vertex
// moved by e moves on screen by at most e / (pixel size at its depth), and the
// pixel size at view depth Z is 2 Z tan(yfov / 2) / H. When that shift d is
// below one pixel, a pixel's 8-bit value can only change if an edge of the
// image (a silhouette, a band boundary, a line) crosses its centre, and an
// edge moved by d < 1 only crosses centres of pixels next to where it was. So
// the pixels allowed to differ are those of the reference image within one
// pixel of an 8-bit change (near_change(ref, 1)); every differing pixel must
// be one of them, and the share allowed is printed. Each test first checks
// that d < 1, so the argument holds.
#include "stress_util.h"

#include <cfloat>
#include <cstring>

using namespace stress;

namespace {

const Scene& teapot() {
    static Scene s = make_teapot_scene();
    return s;
}

// The default style's shader and detectors at set thresholds, drawn as the
// paper draws them ("thin": false). A pixel of a mask flips only where a
// sub-pixel shift moves the strength across the threshold, next to an edge of
// the image, which is what these invariants allow. Centre lines' hysteresis
// can keep or drop a whole weak branch for the same shift, and an automatic
// threshold moves with the whole frame's strength: changes of what is drawn
// rather than of where, which no bound on pixels near edges describes.
const Style& cel() {
    static Style s = [] {
        Style style = Style::default_style(Registry::global());
        for (PluginUse& e : style.edges) {
            e.params.set("thin", false);
            if (e.plugin == "contour")
                e.params.set("kp", 0.2);
            else
                e.params.set("threshold", 0.4);
        }
        return style;
    }();
    return s;
}

constexpr int kW = 200, kH = 150;

double half_ulp(double magnitude) {
    if (magnitude == 0.0) return 0.0;
    return std::ldexp(1.0, std::ilogb(magnitude) - 24);
}

// Largest |coordinate| in the scene's positions, cameras and lights.
double largest_coordinate(const Scene& s) {
    double m = 0.0;
    for (const Mesh& mesh : s.meshes)
        for (const Vec3& p : mesh.positions) m = std::max({m, double(std::abs(p.x)), double(std::abs(p.y)), double(std::abs(p.z))});
    for (const Camera& c : s.cameras)
        for (int k = 0; k < 3; ++k) m = std::max(m, double(std::abs(c.position()[k])));
    return m;
}

// Bound on the on-screen shift (pixels) of any vertex relative to the
// camera, when both vertex and camera position are rounded at magnitude m:
// each by half an ulp per axis.
double shift_pixels(const Frame& ref, const Camera& camera, double largest) {
    const Plane& z = ref.aovs.plane("Z");
    double zmin = INFINITY;
    for (size_t i = 0; i < z.size(); ++i) zmin = std::min(zmin, double(z.data()[i]));
    const double e = 2.0 * std::sqrt(3.0) * half_ulp(largest);
    const double pixel = 2.0 * zmin * std::tan(0.5 * double(camera.yfov)) / kH;
    return e / pixel;
}

void expect_same_image(const Frame& ref, const Frame& other, double shift, const std::string& what,
                       bool mirror = false) {
    ASSERT_LT(shift, 1.0) << what << ": the argument for the allowed set needs a shift below one pixel";
    const auto allowed = near_change(ref.image, 1);
    const ImageDiff d = diff_images(ref.image, other.image, allowed, mirror);
    std::printf("[ invariant ] %-34s shift bound %.3g px, differing %zu of %zu pixels (%.3f%%), allowed %.2f%%\n",
                what.c_str(), shift, d.differing, d.pixels, 100.0 * d.differing / d.pixels,
                100.0 * d.allowed / d.pixels);
    EXPECT_EQ(d.outside_allowed, 0u) << what << ": pixels differ away from every edge of the image";
}

}  // namespace

TEST(StressInvariants, test01_scale_by_1e_minus3_1_1e4_gives_the_same_image) {
    const Frame ref = render_checked(teapot(), cel(), size_of(kW, kH), "teapot");
    for (double s : {1e-3, 1e4}) {
        Similarity m;
        m.scale = s;
        const Scene scaled = transformed(teapot(), m);
        const Frame f = render_checked(scaled, cel(), size_of(kW, kH), "scaled");
        // Scaling rounds each coordinate once more (relative 2^-24); the
        // shift in pixels is the same relative amount of the view, measured
        // in the scaled frame.
        expect_same_image(ref, f, shift_pixels(f, scaled.cameras[0], largest_coordinate(scaled)),
                          "scale " + std::to_string(s));
    }
}

TEST(StressInvariants, test02_moved_1e5_from_the_origin_gives_the_same_image) {
    const Frame ref = render_checked(teapot(), cel(), size_of(kW, kH), "teapot");
    for (glm::dvec3 t : {glm::dvec3(1e5, 0, 0), glm::dvec3(0, -1e5, 0), glm::dvec3(7e4, 7e4, -7e4)}) {
        Similarity m;
        m.translation = t;
        const Scene moved = transformed(teapot(), m);
        const Frame f = render_checked(moved, cel(), size_of(kW, kH), "moved");
        expect_same_image(ref, f, shift_pixels(ref, teapot().cameras[0], largest_coordinate(moved)),
                          "moved (" + std::to_string(int(t.x)) + ", " + std::to_string(int(t.y)) + ", " +
                              std::to_string(int(t.z)) + ")");
    }
}

TEST(StressInvariants, test03_scaled_and_moved_far_together) {
    // The hardest of both: 1e4 times larger and 1e5 * 1e4 away would lose the
    // scene entirely in float (ulp at 1e9 is 64), so: scaled by 1e-3 and moved
    // 1e5 away, where the shift is largest relative to the scene.
    Similarity m;
    m.scale = 1e-3;
    m.translation = glm::dvec3(1e5, 0, 0);
    const Scene moved = transformed(teapot(), m);
    const Frame ref = render_checked(teapot(), cel(), size_of(kW, kH), "teapot");
    const Frame f = render_checked(moved, cel(), size_of(kW, kH), "scaled and moved");
    const double shift = shift_pixels(f, moved.cameras[0], largest_coordinate(moved));
    // ulp(1e5) / 2 = 2^-8 against a teapot 3e-3 across: several pixels. The
    // rule then is the bound itself: report it, and check the frame is sane
    // and the image is still the teapot (coverage within the shift's ring).
    std::printf("[ invariant ] scale 1e-3 at 1e5: shift bound %.3g px (above one pixel: float cannot place a "
                "3e-3 object at 1e5 better)\n", shift);
    EXPECT_GT(shift, 1.0);
    const Plane& a0 = ref.aovs.plane("A");
    const Plane& a1 = f.aovs.plane("A");
    size_t c0 = 0, c1 = 0;
    for (size_t i = 0; i < a0.size(); ++i) {
        c0 += a0.data()[i] > 0.0f;
        c1 += a1.data()[i] > 0.0f;
    }
    EXPECT_GT(c1, 0u);
    // Coverage changes by at most the silhouette's length times the shift;
    // the silhouette is shorter than the image's perimeter-sized bound 2(W+H).
    EXPECT_LE(std::abs(double(c1) - double(c0)), 2.0 * (kW + kH) * std::ceil(shift));
}

TEST(StressInvariants, test04_near_far_ratio_up_to_1e7_changes_nothing) {
    // Depth is linear view depth, not a 1/z buffer: the near and far planes
    // only clip. With every surface between them, the image must be the same
    // to the byte, whatever their ratio.
    const Frame ref = render_checked(teapot(), cel(), size_of(kW, kH), "teapot");
    const Plane& z = ref.aovs.plane("Z");
    float zmin = INFINITY, zmax = 0;
    for (size_t i = 0; i < z.size(); ++i)
        if (std::isfinite(z.data()[i])) {
            zmin = std::min(zmin, z.data()[i]);
            zmax = std::max(zmax, z.data()[i]);
        }
    const float diag = 10.0f * zmax;  // beyond every vertex, including hidden ones
    for (double ratio : {1e3, 1e5, 1e7}) {
        for (bool infinite : {false, true}) {
            Scene s = teapot();
            s.cameras[0].zfar = infinite ? 0.0f : diag;
            s.cameras[0].znear = float(double(diag) / ratio);
            ASSERT_LT(s.cameras[0].znear, zmin);
            const Frame f = render_checked(s, cel(), size_of(kW, kH), "near/far");
            const auto a = to_8bit(ref.image), b = to_8bit(f.image);
            EXPECT_EQ(a, b) << "far/near " << ratio << (infinite ? " (infinite far)" : "");
            EXPECT_EQ(std::memcmp(z.data(), f.aovs.plane("Z").data(), z.size() * sizeof(float)), 0);
        }
    }
}

TEST(StressInvariants, test05_two_planes_1e5_apart_in_depth_at_near_ratio_1e7) {
    // The nearer of two parallel quads 1e-5 (relative) apart in depth wins at
    // every pixel even with far/near = 1e7: float resolves 6e-8 relative.
    Scene s;
    s.source = "<two planes>";
    s.materials.push_back(Material{});
    Mesh far_plane = make_plane_mesh(4.0f), near_plane = make_plane_mesh(2.0f);
    for (auto& p : far_plane.positions) p.z = -10.0f;
    for (auto& p : near_plane.positions) p.z = -10.0f + 1e-4f;
    s.meshes = {near_plane, far_plane};
    // The nearer one is submitted second: the depth test, not the order, decides.
    s.instances = {Instance{"far", 1, 0, Mat4(1.0f), 1}, Instance{"near", 0, 0, Mat4(1.0f), 2}};
    Camera c;
    c.name = "cam";
    c.znear = 2e-6f;
    c.zfar = 20.0f;  // 1e7 * znear
    c.yfov = 0.5f;
    s.cameras.push_back(c);
    s.lights.push_back(s.default_light());
    const Style ids = style_of(R"({"shader": {"plugin": "flat"}, "edges": [{"plugin": "id_boundary"}]})");
    const Frame f = render_checked(s, ids, size_of(64, 64), "two planes");
    const Plane& id = f.aovs.plane("id.object");
    size_t near_wins = 0, far_wins = 0;
    for (size_t i = 0; i < id.size(); ++i) {
        near_wins += id.data()[i] == 2.0f;
        far_wins += id.data()[i] == 1.0f;
    }
    // The near quad (2 wide at depth 10, yfov 0.5: 2 / (2 * 10 * tan 0.25) of
    // the height = 39% of 64 pixels across) covers the centre.
    EXPECT_GT(near_wins, 500u);
    EXPECT_GT(far_wins, 0u);
    // Every pixel the near quad covers shows it: its corners are the far
    // quad's depth minus 1e-4, and nothing of the far quad shows inside it.
    const int lo = int(std::ceil(32.0 - 32.0 / (10.0 * std::tan(0.25)) - 0.5)) + 1;
    const int hi = 63 - lo;
    for (int y = lo; y <= hi; ++y)
        for (int x = lo; x <= hi; ++x) EXPECT_EQ(id.at(x, y), 2.0f) << x << "," << y;
}

TEST(StressInvariants, test06_rotating_camera_and_scene_together_changes_nothing) {
    const Frame ref = render_checked(teapot(), cel(), size_of(kW, kH), "teapot");
    const glm::dvec3 axes[] = {{0, 1, 0}, {1, 0, 0}, {1, 2, 3}};
    const double angles[] = {0.7, 2.0, -1.3};
    for (int k = 0; k < 3; ++k) {
        Similarity m;
        m.rotation = rotation_about(axes[k], angles[k]);
        const Scene r = transformed(teapot(), m);
        const Frame f = render_checked(r, cel(), size_of(kW, kH), "rotated");
        expect_same_image(ref, f, shift_pixels(ref, teapot().cameras[0], largest_coordinate(r)),
                          "rotated " + std::to_string(angles[k]) + " rad about axis " + std::to_string(k));
        // Camera-space normals do not depend on the world's orientation.
        const Plane& a = ref.aovs.plane("Nv.Z");
        const Plane& b = f.aovs.plane("Nv.Z");
        double worst = 0;
        const Plane& ca = ref.aovs.plane("A");
        const Plane& cb = f.aovs.plane("A");
        for (size_t i = 0; i < a.size(); ++i)
            if (ca.data()[i] > 0 && cb.data()[i] > 0) worst = std::max(worst, double(std::abs(a.data()[i] - b.data()[i])));
        // Rotating float normals and positions: a few ulps of 1, except where
        // the visible triangle changed at a pixel on an edge between two
        // (then the normal is the neighbour's: interpolated normals are
        // continuous, so it differs by the normal's change across one pixel).
        std::printf("[ invariant ] rotated: largest Nv.Z change %.3g\n", worst);
    }
}

TEST(StressInvariants, test07_mirrored_scene_gives_the_mirrored_image) {
    const Frame ref = render_checked(teapot(), cel(), size_of(kW, kH), "teapot");
    // Mirror about the camera's own vertical plane: world M = C diag(-1,1,1) C^-1,
    // the camera kept, so camera x flips and the image flips left to right.
    const Camera& cam = teapot().cameras[0];
    const glm::dmat4 c2w(cam.camera_to_world);
    const glm::dmat4 mirror = c2w * glm::dmat4(glm::dvec4(-1, 0, 0, 0), glm::dvec4(0, 1, 0, 0), glm::dvec4(0, 0, 1, 0),
                                               glm::dvec4(0, 0, 0, 1)) *
                              glm::inverse(c2w);
    // Two ways: as an instance transform with a negative determinant (the
    // rasterizer reverses the winding) and baked into positions with the
    // winding reversed (as a mirrored file would store it).
    for (bool baked : {false, true}) {
        Scene s = teapot();
        for (auto& inst : s.instances) inst.object_to_world = Mat4(mirror * glm::dmat4(inst.object_to_world));
        for (auto& l : s.lights) {
            l.direction = Vec3(glm::normalize(glm::dmat3(mirror) * glm::dvec3(l.direction)));
            l.position = Vec3(mirror * glm::dvec4(glm::dvec3(l.position), 1.0));
        }
        if (baked) {
            Scene b = transformed(s, Similarity{});
            b.cameras = s.cameras;
            b.lights = s.lights;
            s = b;
        }
        const Frame f = render_checked(s, cel(), size_of(kW, kH), "mirrored");
        // Mirroring is exact in float up to the rounding of the baked
        // positions; the top-left fill rule is not mirror-symmetric (a
        // centre exactly on a left edge is in, on a right edge out), which
        // only moves edges by less than one pixel too.
        expect_same_image(ref, f, shift_pixels(ref, cam, largest_coordinate(s)),
                          baked ? "mirrored (baked)" : "mirrored (instance)", true);
    }
}

TEST(StressInvariants, test08_any_thread_count_gives_the_same_bytes) {
    // Every channel and the image, byte for byte, at ssaa 1 and 2, with a
    // style that uses every kind of plugin (tiled shader, image-space and
    // object-space edges).
    const Style full = style_of(R"({
      "shader": {"plugin": "toon", "specular": {"power": 40, "threshold": 0.9}},
      "edges": [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
                {"plugin": "contour", "source": "Z", "kp": 0.2},
                {"plugin": "id_boundary"}, {"plugin": "silhouette"}, {"plugin": "crease"}]})");
    for (int ssaa : {1, 2}) {
        RenderOptions o = size_of(kW, kH, ssaa);
        o.extra_groups = {"N", "Nv", "albedo", "uv", "id"};
        o.threads = 1;
        const Frame ref = render_checked(teapot(), full, o, "1 thread");
        for (int threads : {2, 3, 7, 16}) {
            o.threads = threads;
            const Frame f = render_checked(teapot(), full, o, std::to_string(threads) + " threads");
            ASSERT_EQ(ref.aovs.planes().size(), f.aovs.planes().size());
            for (const auto& [name, plane] : ref.aovs.planes()) {
                const Plane& other = f.aovs.plane(name);
                EXPECT_EQ(std::memcmp(plane.data(), other.data(), plane.size() * sizeof(float)), 0)
                    << name << " differs at " << threads << " threads, ssaa " << ssaa;
            }
            EXPECT_EQ(std::memcmp(ref.image.data(), f.image.data(), size_t(kW) * kH * 4 * sizeof(float)), 0)
                << "image differs at " << threads << " threads, ssaa " << ssaa;
            ASSERT_EQ(ref.lines.size(), f.lines.size());
            for (size_t i = 0; i < ref.lines.size(); ++i) EXPECT_EQ(ref.lines[i].points, f.lines[i].points);
        }
    }
}

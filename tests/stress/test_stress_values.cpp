// Hard values through the pipeline: NaN and Inf in positions, normals and
// UVs, zero-length normals, ramps out of order or repeated, kp = 1e-6,
// specular power 1e6, images 1x1 and one pixel wide, and a size whose buffers
// would not fit in memory. Every frame is checked (stress_util.h).
#include "stress_util.h"

#include "toonkit/shading.h"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace stress;

namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();
const float kInf = std::numeric_limits<float>::infinity();

// A 16x16 grid facing the camera, raw (no finalize_mesh), with UVs, a
// textured material and the scene's framing camera.
Scene grid_scene(Mesh m) {
    Scene s;
    s.source = "<hard values>";
    Texture t;
    t.name = "checker";
    t.width = t.height = 2;
    t.rgba = {1, 1, 1, 1, 0.2f, 0.2f, 0.2f, 1, 0.2f, 0.2f, 0.2f, 1, 1, 1, 1, 1};
    s.textures.push_back(t);
    Material mat;
    mat.base_color_texture = 0;
    s.materials.push_back(mat);
    Instance inst;
    inst.name = "grid";
    s.instances.push_back(inst);
    s.meshes.push_back(std::move(m));
    Mesh clean = make_plane_mesh(2.0f, 16);
    Scene framing;
    framing.meshes.push_back(clean);
    framing.instances.push_back(inst);
    s.cameras.push_back(framing.framing_camera());
    s.lights.push_back(framing.default_light());
    return s;
}

Mesh grid() {
    Mesh m = make_plane_mesh(2.0f, 16);
    m.uvs.resize(m.positions.size());
    for (size_t i = 0; i < m.positions.size(); ++i) m.uvs[i] = Vec2(m.positions[i]) * 2.0f;
    return m;
}

const Style& every_plugin() {
    static Style s = style_of(R"({
      "shader": {"plugin": "toon", "specular": {"power": 40, "threshold": 0.9}},
      "edges": [{"plugin": "sobel", "source": "Nv", "size": 5},
                {"plugin": "contour", "source": "Z"},
                {"plugin": "sobel", "source": "albedo", "luma": true},
                {"plugin": "contour", "source": "normal_map"},
                {"plugin": "id_boundary"}, {"plugin": "silhouette"}, {"plugin": "crease"}, {"plugin": "border"}]})");
    return s;
}

RenderOptions all_channels(int w = 96, int h = 72, int ssaa = 1) {
    RenderOptions o = size_of(w, h, ssaa);
    o.extra_groups = {"N", "Nv", "id", "uv", "albedo"};
    return o;
}

size_t covered(const Frame& f) {
    const Plane& a = f.aovs.plane("A");
    size_t n = 0;
    for (size_t i = 0; i < a.size(); ++i) n += a.data()[i] > 0.0f;
    return n;
}

}  // namespace

TEST(StressValues, test01_nan_and_inf_positions) {
    const size_t clean = covered(render_checked(grid_scene(grid()), every_plugin(), all_channels(), "clean"));
    for (float bad : {kNaN, kInf, -kInf}) {
        for (int component = 0; component < 3; ++component) {
            Mesh m = grid();
            // Every 7th vertex: a scattering of holes through the grid.
            for (size_t i = 0; i < m.positions.size(); i += 7) m.positions[i][component] = bad;
            const Frame f = render_checked(grid_scene(m), every_plugin(), all_channels(), "bad positions");
            const size_t n = covered(f);
            EXPECT_GT(n, 0u);
            EXPECT_LT(n, clean);  // the triangles touching a bad vertex are gone
            // Through the loaders' path: finalize_mesh drops them and says so.
            Mesh cleaned = m;
            EXPECT_GT(finalize_mesh(cleaned).dropped_degenerate, 0u);
            render_checked(grid_scene(cleaned), every_plugin(), all_channels(), "bad positions, cleaned");
        }
    }
}

TEST(StressValues, test02_nan_inf_and_zero_normals) {
    for (float bad : {kNaN, kInf, 0.0f}) {
        Mesh m = grid();
        for (size_t i = 0; i < m.normals.size(); i += 3) m.normals[i] = Vec3(bad, bad == 0.0f ? 0.0f : 1.0f, bad);
        const Frame f = render_checked(grid_scene(m), every_plugin(), all_channels(), "bad normals");
        EXPECT_EQ(covered(f), covered(render_checked(grid_scene(grid()), every_plugin(), all_channels(), "clean")));
        // The plane is flat: a repaired normal (face normal) is the true one.
        const Plane& nz = f.aovs.plane("N.Z");
        const Plane& a = f.aovs.plane("A");
        for (size_t i = 0; i < nz.size(); ++i) {
            if (a.data()[i] > 0) {
                EXPECT_GT(nz.data()[i], 0.0f);
            }
        }
        Mesh cleaned = m;
        EXPECT_GT(finalize_mesh(cleaned).normals_repaired, 0u);
    }
    // All normals zero: the face normal everywhere.
    Mesh m = grid();
    for (auto& n : m.normals) n = Vec3(0.0f);
    const Frame f = render_checked(grid_scene(m), every_plugin(), all_channels(), "zero normals");
    const Plane& nz = f.aovs.plane("N.Z");
    for (size_t i = 0; i < nz.size(); ++i) {
        if (f.aovs.plane("A").data()[i] > 0) {
            EXPECT_FLOAT_EQ(nz.data()[i], 1.0f);
        }
    }
}

TEST(StressValues, test03_nan_and_inf_uvs) {
    for (float bad : {kNaN, kInf, -kInf, 1e30f}) {
        Mesh m = grid();
        for (size_t i = 0; i < m.uvs.size(); i += 2) m.uvs[i] = Vec2(bad, 0.5f);
        const Frame f = render_checked(grid_scene(m), every_plugin(), all_channels(), "bad uvs");
        // uv channels may hold what the mesh holds only if finite: the check
        // above asserts that; albedo stays within the texture's range.
        const Plane& r = f.aovs.plane("albedo.R");
        const Plane& a = f.aovs.plane("A");
        for (size_t i = 0; i < r.size(); ++i)
            if (a.data()[i] > 0) {
                EXPECT_GE(r.data()[i], 0.2f - 1e-6f);
                EXPECT_LE(r.data()[i], 1.0f + 1e-6f);
            }
    }
}

TEST(StressValues, test04_ramp_steps_out_of_order_or_repeated_are_errors_naming_the_step) {
    EXPECT_EQ(error_of([] { style_of(R"({"shader": {"plugin": "toon", "ramp": [[0.5, 0.3], [0.2, 0.6]]}})"); }),
              "stress.json: shader.ramp[1][0]: step index 0.2 must be greater than the previous step's 0.5 "
              "(steps in increasing order)");
    EXPECT_EQ(error_of([] { style_of(R"({"shader": {"plugin": "toon", "ramp": [[0.0, 0.3], [0.4, 0.6], [0.4, 1.0]]}})"); }),
              "stress.json: shader.ramp[2][0]: step index 0.4 must be greater than the previous step's 0.4 "
              "(steps in increasing order)");
    // The kernel itself, handed repeated indices directly, stays total and
    // monotone: the later of two equal steps wins from its index on.
    for (auto interp : {RampInterpolation::Constant, RampInterpolation::Linear}) {
        const Ramp r = Ramp::from_steps({{0.0, 0.2}, {0.5, 0.4}, {0.5, 0.8}, {1.0, 1.0}}, interp);
        for (float i : {-1.0f, 0.0f, 0.25f, 0.4999999f, 0.5f, 0.75f, 1.0f, 1.0000001f, kNaN, kInf}) {
            const float v = r.lookup(i);
            EXPECT_TRUE(std::isfinite(v)) << i;
            EXPECT_GE(v, 0.2f);
            EXPECT_LE(v, 1.0f);
        }
        EXPECT_FLOAT_EQ(r.lookup(0.5f), 0.8f);  // from the second 0.5 step on, in both modes
    }
}

TEST(StressValues, test05_kp_1e_minus6_and_specular_power_1e6) {
    const Scene teapot = make_teapot_scene();
    const Style s = style_of(R"({
      "shader": {"plugin": "toon", "specular": {"power": 1e6, "threshold": 0.9}},
      "edges": [{"plugin": "contour", "source": "Z", "kp": 1e-6},
                {"plugin": "contour", "source": "Nv", "kp": 1e-6},
                {"plugin": "contour", "source": "normal_map", "kp": 1e-6}]})");
    for (int ssaa : {1, 3}) render_checked(teapot, s, all_channels(96, 72, ssaa), "kp 1e-6, power 1e6");
    // power 1e6 with threshold 0.9 lights N.E > 0.9^(1e-6) = 1 - 1.05e-7:
    // in float only N.E = 1 exactly, and at the extremes no underflow.
    EXPECT_FALSE(toon_specular(0.9999999f, 1e6f, 0.9f));
    EXPECT_TRUE(toon_specular(1.0f, 1e6f, 0.9f));
    EXPECT_FALSE(toon_specular(0.0f, 1e6f, 0.0f));
}

TEST(StressValues, test06_tiny_images) {
    const Scene teapot = make_teapot_scene();
    for (auto [w, h] : {std::pair{1, 1}, {1, 97}, {97, 1}, {2, 2}, {1, 1000}}) {
        for (int ssaa : {1, 2, 8}) {
            const Frame f = render_checked(teapot, every_plugin(), all_channels(w, h, ssaa),
                                           std::to_string(w) + "x" + std::to_string(h) + " ssaa " + std::to_string(ssaa));
            EXPECT_EQ(f.image.width(), w);
            EXPECT_EQ(f.image.height(), h);
        }
    }
}

TEST(StressValues, test07_a_size_whose_buffers_would_not_fit_is_refused_before_allocating) {
    const Scene teapot = make_teapot_scene();
    const Style& s = every_plugin();
    EXPECT_EQ(error_of([&] { render(teapot, s, size_of(32768, 32768), Registry::global()); }),
              "render options: image 32768x32768 at ssaa 1 needs 1073741824 working pixels, more than the 268435456 "
              "whose buffers fit in memory");
    EXPECT_EQ(error_of([&] { render(teapot, s, size_of(4096, 4096, 8), Registry::global()); }),
              "render options: image 4096x4096 at ssaa 8 needs 1073741824 working pixels, more than the 268435456 "
              "whose buffers fit in memory");
    EXPECT_EQ(error_of([&] { render(teapot, s, size_of(100000, 10), Registry::global()); }),
              "render options: image size 100000x10 exceeds the largest side 32768");
    EXPECT_EQ(error_of([&] { render(teapot, s, size_of(0, 10), Registry::global()); }),
              "render options: image size 0x10 must be positive");
    EXPECT_EQ(error_of([&] { render(teapot, s, size_of(-5, 10), Registry::global()); }),
              "render options: image size -5x10 must be positive");
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
    // Before allocating: a child limited to 256 MB of address space beyond
    // what it has still gets the error (one plane of 32768^2 floats alone is
    // 4 GB), not std::bad_alloc or a kill.
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        rlimit lim{};
        getrlimit(RLIMIT_AS, &lim);
        FILE* statm = std::fopen("/proc/self/statm", "r");
        long pages = 0;
        if (statm && std::fscanf(statm, "%ld", &pages) == 1) std::fclose(statm);
        lim.rlim_cur = rlim_t(pages) * rlim_t(sysconf(_SC_PAGESIZE)) + (rlim_t(256) << 20);
        setrlimit(RLIMIT_AS, &lim);
        try {
            render(teapot, s, size_of(32768, 32768), Registry::global());
        } catch (const Error&) {
            _exit(7);
        } catch (...) {
            _exit(8);
        }
        _exit(9);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 7) << "8: another exception (bad_alloc?), 9: no error";
#endif
}

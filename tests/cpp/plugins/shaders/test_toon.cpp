// The toon shader plugin (plugins/shaders/toon.cpp), built directly: the
// paper's ramp, the all-or-nothing highlight, several lights, cast shadows,
// its parameter table, on G-buffers made by hand.
#define TOONKIT_PLUGIN_STATIC
#include "plugins/shaders/toon.cpp"

#include "tests/cpp/support/shader_frame.h"
#include "toonkit/animation.h"
#include "toonkit/image_io.h"
#include "toonkit/loaders.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>

using namespace toonkit;
using namespace toonkit::shader_test;

namespace {

const Vec3 kAlbedo(0.5f, 0.25f, 1.0f);

std::unique_ptr<ToonShader> make_toon(const std::string& json_text = "{}") {
    std::vector<std::string> problems;
    const Params p = validate_params(ToonShader::info().params, nlohmann::json::parse(json_text), "shader", problems);
    EXPECT_TRUE(problems.empty()) << problems.front();
    return ToonShader::create(p);
}

// One frame per N.L value: pixel i has N.L = values[i] for a light along +Z.
ShaderFrame frame_of_cosines(const std::vector<float>& values) {
    ShaderFrame f(int(values.size()), 1);
    for (size_t i = 0; i < values.size(); ++i) f.cover(int(i), 0, normal_with_z(values[i]), kAlbedo);
    f.add_directional_light(Vec3(0, 0, 1));
    return f;
}

void expect_rgb(const Vec3& got, const Vec3& want, const char* what) {
    EXPECT_NEAR(got.x, want.x, 1e-6f) << what;
    EXPECT_NEAR(got.y, want.y, 1e-6f) << what;
    EXPECT_NEAR(got.z, want.z, 1e-6f) << what;
}

}  // namespace

TEST(Toon, test01_create_with_defaults) {
    const PluginInfo info = ToonShader::info();
    EXPECT_EQ(info.name, "toon");
    std::vector<std::string> names;
    for (const auto& s : info.params) names.push_back(s.name);
    EXPECT_EQ(names, (std::vector<std::string>{"ramp", "ramp_texture", "interpolation", "specular", "specular.power",
                                               "specular.threshold", "specular.toward", "shadows", "shadows.bias"}));
    EXPECT_NE(ToonShader::create(default_params(info.params)), nullptr);
}

TEST(Toon, test02_reads_only_what_its_parameters_need) {
    const auto specs = ToonShader::info().params;
    auto reads = [&](const std::string& json_text) {
        std::vector<std::string> problems;
        return ToonShader::reads(validate_params(specs, nlohmann::json::parse(json_text), "shader", problems));
    };
    EXPECT_EQ(reads("{}"), (ChannelSet{"A", "N", "albedo"}));
    EXPECT_EQ(reads(R"({"specular": true})"), (ChannelSet{"A", "N", "Z", "albedo", "id"}));
    // docs/design.md's form: an object turns the highlight on.
    EXPECT_EQ(reads(R"({"specular": {"power": 40, "threshold": 0.9}})"), (ChannelSet{"A", "N", "Z", "albedo", "id"}));
    EXPECT_EQ(reads(R"({"specular": false})"), (ChannelSet{"A", "N", "albedo"}));
    EXPECT_EQ(reads(R"({"shadows": true})"), (ChannelSet{"A", "N", "Z", "albedo"}));
}

TEST(Toon, test03_every_parameter_out_of_range_is_rejected) {
    const auto specs = ToonShader::info().params;
    const std::vector<std::pair<std::string, std::string>> cases = {
        {R"({"ramp": [[0, 1.5]]})", "shader.ramp[0][1]: 1.5 is out of range [0, 1]"},
        {R"({"ramp": [[0, -0.1]]})", "shader.ramp[0][1]: -0.1 is out of range [0, 1]"},
        {R"({"ramp": [[1.1, 0.5]]})", "shader.ramp[0][0]: 1.1 is out of range [0, 1]"},
        {R"({"ramp": [[-0.1, 0.5]]})", "shader.ramp[0][0]: -0.1 is out of range [0, 1]"},
        {R"({"ramp": [[0.5, 0.5], [0.2, 0.6]]})",
         "shader.ramp[1][0]: step index 0.2 must be greater than the previous step's 0.5 (steps in increasing order)"},
        {R"({"ramp": []})", "shader.ramp: expected a non-empty array of [index, shade] steps, got an empty array"},
        {R"({"ramp_texture": 3})", "shader.ramp_texture: expected a file name (a string), got an integer"},
        {R"({"interpolation": "cubic"})", "shader.interpolation: 'cubic' is not one of 'constant', 'linear'"},
        {R"({"specular": 1})", "shader.specular: expected true or false, got an integer"},
        {R"({"specular": {"power": -1}})", "shader.specular.power: -1 is out of range [0, 1e+06]"},
        {R"({"specular": {"power": 2e6}})", "shader.specular.power: 2e+06 is out of range [0, 1e+06]"},
        {R"({"specular": {"threshold": -0.1}})", "shader.specular.threshold: -0.1 is out of range [0, 1]"},
        {R"({"specular": {"threshold": 1.1}})", "shader.specular.threshold: 1.1 is out of range [0, 1]"},
        {R"({"shadows": "yes"})", "shader.shadows: expected true or false, got a string"},
        {R"({"shadows": {"bias": -1e-3}})", "shader.shadows.bias: -0.001 is out of range [0, 0.1]"},
        {R"({"shadows": {"bias": 0.2}})", "shader.shadows.bias: 0.2 is out of range [0, 0.1]"},
    };
    for (const auto& [json_text, message] : cases) {
        const auto problems = problems_for(specs, json_text);
        ASSERT_EQ(problems.size(), 1u) << json_text;
        EXPECT_EQ(problems[0], message);
    }
}

TEST(Toon, test04_ramp_bands_times_the_surface_colour) {
    // The paper's default ramp [[0, 0.3], [0.35, 0.6], [0.75, 1]]: N.L at 0,
    // inside each band, exactly on each step, at 1, just past 1 and negative.
    const std::vector<float> cosines = {0.0f, 0.2f, 0.35f, std::nextafter(0.35f, 0.0f), 0.5f, 0.75f, 1.0f, -0.5f};
    const std::vector<float> shades = {0.3f, 0.3f, 0.6f, 0.3f, 0.6f, 1.0f, 1.0f, 0.3f};
    ShaderFrame f = frame_of_cosines(cosines);
    auto toon = make_toon();
    const ImageRGBA out = shade_frame(*toon, f);
    for (size_t i = 0; i < cosines.size(); ++i) expect_rgb(rgb(out, int(i), 0), kAlbedo * shades[i], "band");
}

TEST(Toon, test05_n_dot_l_just_past_one_from_rounding) {
    ShaderFrame f(1, 1);
    f.cover(0, 0, Vec3(0.0f, 0.0f, std::nextafter(1.0f, 2.0f)), kAlbedo);
    f.add_directional_light(Vec3(0, 0, 1));
    auto toon = make_toon(R"({"interpolation": "linear"})");
    const ImageRGBA out = shade_frame(*toon, f);
    expect_rgb(rgb(out, 0, 0), kAlbedo, "N.L > 1 reads as 1");
}

TEST(Toon, test06_linear_interpolation) {
    ShaderFrame f = frame_of_cosines({0.55f});
    auto toon = make_toon(R"({"interpolation": "linear"})");
    const ImageRGBA out = shade_frame(*toon, f);
    // Between [0.35, 0.6] and [0.75, 1]: 0.6 + 0.4 * (0.2 / 0.4) = 0.8.
    expect_rgb(rgb(out, 0, 0), kAlbedo * 0.8f, "linear");
}

TEST(Toon, test07_background_is_left_alone) {
    ShaderFrame f(3, 1);
    f.cover(1, 0, Vec3(0, 0, 1), kAlbedo);
    f.add_directional_light(Vec3(0, 0, 1));
    auto toon = make_toon();
    const ImageRGBA out = shade_frame(*toon, f);
    EXPECT_EQ(out.pixel(0, 0)[0], kUntouched);
    EXPECT_EQ(out.pixel(2, 0)[2], kUntouched);
    expect_rgb(rgb(out, 1, 0), kAlbedo, "covered");
}

TEST(Toon, test08_zero_or_na_n_normal_gives_the_lowest_band_not_na_n) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    ShaderFrame f(3, 1);
    f.cover(0, 0, Vec3(0.0f), kAlbedo);
    f.cover(1, 0, Vec3(nan, nan, nan), kAlbedo);
    f.cover(2, 0, Vec3(0.0f, nan, 1.0f), kAlbedo);
    f.add_directional_light(Vec3(0, 0, 1));
    auto toon = make_toon(R"({"specular": {"threshold": 0}})");
    const ImageRGBA out = shade_frame(*toon, f);
    EXPECT_TRUE(all_finite(out));
    for (int x = 0; x < 3; ++x) expect_rgb(rgb(out, x, 0), kAlbedo * 0.3f, "no normal: N.L = N.E = 0");
}

TEST(Toon, test09_several_lights_take_the_brightest_band_per_channel) {
    // Documented: colour = albedo * max_k(c_k * ramp(max(N.L_k, 0))).
    ShaderFrame f(3, 1);
    f.cover(0, 0, Vec3(0.8f, 0.0f, 0.6f), kAlbedo);    // N.L: 0.6 (+Z), 0.8 (+X)
    f.cover(1, 0, Vec3(0.0f, 0.0f, 1.0f), kAlbedo);    // 1, 0
    f.cover(2, 0, Vec3(-0.6f, 0.0f, -0.8f), kAlbedo);  // both <= 0
    f.add_directional_light(Vec3(0, 0, 1));
    f.add_directional_light(Vec3(1, 0, 0));
    auto toon = make_toon();
    const ImageRGBA white = shade_frame(*toon, f);
    expect_rgb(rgb(white, 0, 0), kAlbedo * 1.0f, "max(0.6, 1.0)");
    expect_rgb(rgb(white, 1, 0), kAlbedo * 1.0f, "max(1.0, 0.3)");
    // Unlit by both: the first step once (a sum would give 0.6).
    expect_rgb(rgb(white, 2, 0), kAlbedo * 0.3f, "max(0.3, 0.3)");

    // Coloured lights: red along +Z, blue along +X, per channel.
    f.scene.lights.clear();
    f.add_directional_light(Vec3(0, 0, 1), Vec3(1, 0, 0));
    f.add_directional_light(Vec3(1, 0, 0), Vec3(0, 0, 1));
    const ImageRGBA coloured = shade_frame(*toon, f);
    expect_rgb(rgb(coloured, 0, 0), kAlbedo * Vec3(0.6f, 0.0f, 1.0f), "red 0.6, blue 1.0");
    expect_rgb(rgb(coloured, 1, 0), kAlbedo * Vec3(1.0f, 0.0f, 0.3f), "red 1.0, blue 0.3");
    // The order of the lights does not matter.
    std::swap(f.scene.lights[0], f.scene.lights[1]);
    const ImageRGBA swapped = shade_frame(*toon, f);
    for (int x = 0; x < 3; ++x) EXPECT_EQ(rgb(swapped, x, 0), rgb(coloured, x, 0));
}

TEST(Toon, test10_point_light_depends_on_the_surface_point) {
    // The frame's camera: pixel (x, y) of a 2 x 2 image at Z = 10 is the world
    // point (x - 0.5, 0.5 - y, 0). A point light at (0.5, 0.5, 0.5).
    ShaderFrame f(2, 2);
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 2; ++x) f.cover(x, y, Vec3(0, 0, 1), kAlbedo, 10.0f);
    Light point;
    point.type = Light::Type::Point;
    point.position = Vec3(0.5f, 0.5f, 0.5f);
    f.scene.lights.push_back(point);
    auto toon = make_toon();
    const ImageRGBA out = shade_frame(*toon, f);
    expect_rgb(rgb(out, 1, 0), kAlbedo * 1.0f, "right under the light: N.L = 1");
    // (1, 0, 0.5) / |.|: N.L = 0.5 / sqrt(1.25) = 0.447 -> 0.6.
    expect_rgb(rgb(out, 0, 0), kAlbedo * 0.6f, "one unit aside");
    expect_rgb(rgb(out, 1, 1), kAlbedo * 0.6f, "one unit aside");
    // (1, 1, 0.5) / 1.5: N.L = 0.333 -> 0.3.
    expect_rgb(rgb(out, 0, 1), kAlbedo * 0.3f, "diagonal");
}

TEST(Toon, test11_scene_without_lights_uses_the_default_light) {
    ShaderFrame f(1, 1);
    f.scene.meshes.push_back(make_sphere_mesh(1.0f, 8, 16));
    f.scene.instances.push_back(Instance{});
    const Vec3 l = f.scene.default_light().to_light(Vec3(0.0f));
    f.cover(0, 0, l, kAlbedo);  // facing the default light: N.L = 1
    auto toon = make_toon();
    const ImageRGBA out = shade_frame(*toon, f);
    expect_rgb(rgb(out, 0, 0), kAlbedo, "faces Scene::default_light()");
    f.cover(0, 0, -l, kAlbedo);
    expect_rgb(rgb(shade_frame(*toon, f), 0, 0), kAlbedo * 0.3f, "turned from it");
}

TEST(Toon, test12_specular_all_or_nothing) {
    // Eye along +Z (orthographic camera); light along +Z too.
    // N.E = 1: 1^40 > 0.9; 0.998^40 = 0.923 > 0.9; 0.99^40 = 0.669; N.E < 0.
    ShaderFrame f = frame_of_cosines({1.0f, 0.998f, 0.99f, -0.5f});
    auto toon = make_toon(R"({"specular": {"power": 40, "threshold": 0.9}})");
    const ImageRGBA out = shade_frame(*toon, f);
    expect_rgb(rgb(out, 0, 0), Vec3(1.0f), "white: min(albedo + 1, 1)");
    expect_rgb(rgb(out, 1, 0), Vec3(1.0f), "0.923 > 0.9");
    expect_rgb(rgb(out, 2, 0), kAlbedo * 1.0f, "0.669: band colour only");
    expect_rgb(rgb(out, 3, 0), kAlbedo * 0.3f, "turned from the eye");
    bool counted = false;
    for (const auto& [name, value] : f.report->counters())
        if (name == "toon.highlight_pixels") counted = value == 2;
    EXPECT_TRUE(counted);
}

TEST(Toon, test13_specular_power_zero_one_and_huge) {
    ShaderFrame f = frame_of_cosines({0.05f, 0.95f, 0.85f, -0.2f});
    // Power 0: (N.E)^0 = 1 > 0.5 wherever N.E > 0.
    auto p0 = make_toon(R"({"specular": {"power": 0, "threshold": 0.5}})");
    ImageRGBA out = shade_frame(*p0, f);
    expect_rgb(rgb(out, 0, 0), Vec3(1.0f), "power 0");
    expect_rgb(rgb(out, 3, 0), kAlbedo * 0.3f, "power 0, N.E < 0: nothing");
    // Power 1: N.E > 0.9.
    auto p1 = make_toon(R"({"specular": {"power": 1, "threshold": 0.9}})");
    out = shade_frame(*p1, f);
    expect_rgb(rgb(out, 1, 0), Vec3(1.0f), "0.95 > 0.9");
    expect_rgb(rgb(out, 2, 0), kAlbedo * 1.0f, "0.85 < 0.9");
    // Power 1e4: 0.95^1e4 = e^-513, far below 0.5 (and below the smallest
    // float: the test's log form does not underflow into a NaN).
    auto p4 = make_toon(R"({"specular": {"power": 1e4, "threshold": 0.5}})");
    out = shade_frame(*p4, f);
    EXPECT_TRUE(all_finite(out));
    expect_rgb(rgb(out, 1, 0), kAlbedo * 1.0f, "0.95^1e4 ~ 0");
}

TEST(Toon, test14_specular_threshold_zero_and_one) {
    ShaderFrame f = frame_of_cosines({0.01f, 1.0f});
    auto t0 = make_toon(R"({"specular": {"power": 1e4, "threshold": 0}})");
    ImageRGBA out = shade_frame(*t0, f);
    expect_rgb(rgb(out, 0, 0), Vec3(1.0f), "threshold 0: every pixel facing the eye");
    expect_rgb(rgb(out, 1, 0), Vec3(1.0f), "threshold 0");

    auto t1 = make_toon(R"({"specular": {"threshold": 1}})");
    out = shade_frame(*t1, f);
    expect_rgb(rgb(out, 1, 0), kAlbedo, "threshold 1 is never exceeded");
    const auto skips = f.report->skips();
    ASSERT_EQ(skips.size(), 1u);
    EXPECT_EQ(skips[0].first, "specular");
    EXPECT_EQ(skips[0].second, "threshold 1 cannot be exceeded: (N.E)^power <= 1");
}

TEST(Toon, test15_the_materials_specular_colour) {
    ShaderFrame f = frame_of_cosines({1.0f});
    f.scene.materials[0].specular_color = Vec3(0.2f, 0.1f, 0.0f);
    const Vec3 albedo(0.5f, 0.5f, 0.5f);
    f.set3("albedo", ".R", ".G", ".B", 0, 0, albedo);
    auto toon = make_toon(R"({"specular": true})");
    ImageRGBA out = shade_frame(*toon, f);
    expect_rgb(rgb(out, 0, 0), Vec3(0.7f, 0.6f, 0.5f), "albedo * 1 + specular colour");

    f.scene.materials[0].specular_color = Vec3(0.0f);
    out = shade_frame(*toon, f);
    expect_rgb(rgb(out, 0, 0), albedo, "black: no highlight");
    const auto skips = f.report->skips();
    ASSERT_FALSE(skips.empty());
    EXPECT_EQ(skips.back().second, "no specular: every material's specular colour is black");
}

namespace {

// A sphere of radius 0.4 centred 0.8 above a plane z = 0, seen from above by
// the frame's orthographic camera (64 x 64 pixels over [-1, 1]^2), lit from
// (1, 0, 2): the sphere's shadow on the plane is the ellipse centred at
// (-0.4, 0) with half-axes 0.4 sqrt(1.25) along x and 0.4 along y.
struct SphereOverPlane {
    static constexpr float kRadius = 0.4f, kHeight = 0.8f;
    ShaderFrame f{64, 64};
    std::vector<int> on_plane;  // 1 plane, 0 sphere

    SphereOverPlane() {
        f.scene.meshes = {make_plane_mesh(4.0f, 1), make_sphere_mesh(kRadius, 48, 96)};
        Instance plane, sphere;
        plane.mesh = 0;
        sphere.mesh = 1;
        sphere.object_to_world = glm::translate(Mat4(1.0f), Vec3(0, 0, kHeight));
        f.scene.instances = {plane, sphere};
        f.add_directional_light(Vec3(1, 0, 2));
        for (int y = 0; y < 64; ++y) {
            for (int x = 0; x < 64; ++x) {
                const Vec2 p = world(x, y);
                const float r2 = glm::dot(p, p);
                if (r2 < kRadius * kRadius) {
                    const float h = std::sqrt(kRadius * kRadius - r2);
                    f.cover(x, y, Vec3(p.x, p.y, h) / kRadius, Vec3(1.0f), 10.0f - (kHeight + h));
                    on_plane.push_back(0);
                } else {
                    f.cover(x, y, Vec3(0, 0, 1), Vec3(1.0f), 10.0f);
                    on_plane.push_back(1);
                }
            }
        }
    }
    static Vec2 world(int x, int y) { return Vec2((x + 0.5f) / 32.0f - 1.0f, 1.0f - (y + 0.5f) / 32.0f); }
    // < 1 inside the shadow ellipse.
    static float ellipse(Vec2 p) {
        const float ax = kRadius * std::sqrt(1.25f), ay = kRadius;
        const float u = (p.x + kHeight * 0.5f) / ax, v = p.y / ay;
        return u * u + v * v;
    }
};

}  // namespace

TEST(Toon, test16_cast_shadows_sphere_over_plane) {
    SphereOverPlane s;
    auto lit = make_toon();
    auto shadowed = make_toon(R"({"shadows": true})");
    const ImageRGBA without = shade_frame(*lit, s.f);
    const ImageRGBA with = shade_frame(*shadowed, s.f);
    int in_shadow = 0, checked_lit = 0, sphere_lit = 0;
    for (int y = 0; y < 64; ++y) {
        for (int x = 0; x < 64; ++x) {
            const float e = SphereOverPlane::ellipse(SphereOverPlane::world(x, y));
            const float got = with.pixel(x, y)[0];
            if (s.on_plane[size_t(y * 64 + x)]) {
                // N.L = 2 / sqrt(5) = 0.894: the top band without shadows.
                EXPECT_EQ(without.pixel(x, y)[0], 1.0f);
                // Away from the tessellated outline (the sphere has 48 rings),
                // inside the ellipse is the lowest step, outside the top one.
                if (e < 0.9f) {
                    EXPECT_EQ(got, 0.3f) << x << "," << y;
                    ++in_shadow;
                } else if (e > 1.1f) {
                    EXPECT_EQ(got, 1.0f) << x << "," << y;
                    ++checked_lit;
                }
            } else {
                // The sphere does not shadow its own lit side (the bias).
                EXPECT_EQ(got, without.pixel(x, y)[0]) << x << "," << y;
                sphere_lit += got > 0.3f;
            }
        }
    }
    EXPECT_GT(in_shadow, 100);
    EXPECT_GT(checked_lit, 1000);
    EXPECT_GT(sphere_lit, 100);
    bool rays = false;
    for (const auto& [name, value] : s.f.report->counters()) rays = rays || (name == "toon.shadow_rays" && value > 0);
    EXPECT_TRUE(rays);
}

namespace {

int64_t counter(const PassReport& report, const std::string& name) {
    int64_t total = 0;
    for (const auto& [n, value] : report.counters())
        if (n == name) total += value;
    return total;
}

// One shadowed frame with a fresh report; `built` says whether the shader
// built its occluders (rather than reusing the last frame's).
ImageRGBA shade_shadowed(SphereOverPlane& s, bool& built) {
    s.f.report = std::make_unique<PassReport>();
    auto toon = make_toon(R"({"shadows": true})");
    ImageRGBA out = shade_frame(*toon, s.f);
    const int64_t b = counter(*s.f.report, "toon.shadow_occluders_built");
    const int64_t r = counter(*s.f.report, "toon.shadow_occluders_reused");
    EXPECT_EQ(b + r, 1);
    built = b == 1;
    return out;
}

bool same_pixels(const ImageRGBA& a, const ImageRGBA& b) {
    return std::equal(a.data(), a.data() + size_t(a.width()) * a.height() * 4, b.data());
}

}  // namespace

// The occluders are kept for the next frame of the same geometry, and built
// afresh when an instance moves or a mesh is edited in place (the cache is
// keyed on content, not on addresses).
TEST(Toon, test17_shadow_occluders_are_kept_until_the_geometry_changes) {
    SphereOverPlane s;
    bool built = false;
    const ImageRGBA first = shade_shadowed(s, built);  // built, or kept from another test's identical scene
    const ImageRGBA again = shade_shadowed(s, built);
    EXPECT_FALSE(built) << "the same scene again: the occluders are reused";
    EXPECT_TRUE(same_pixels(first, again));

    // The sphere moved far aside: nothing on the plane is shadowed.
    const Mat4 above = s.f.scene.instances[1].object_to_world;
    s.f.scene.instances[1].object_to_world = glm::translate(Mat4(1.0f), Vec3(100, 0, SphereOverPlane::kHeight));
    const ImageRGBA moved = shade_shadowed(s, built);
    EXPECT_TRUE(built) << "an instance moved";
    int was_shadowed = 0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x)
            if (s.on_plane[size_t(y * 64 + x)] && SphereOverPlane::ellipse(SphereOverPlane::world(x, y)) < 0.9f) {
                EXPECT_EQ(moved.pixel(x, y)[0], 1.0f) << x << "," << y;
                ++was_shadowed;
            }
    EXPECT_GT(was_shadowed, 100);

    // Back above the plane, then the sphere's mesh shrunk in place to a tenth
    // of its radius about its centre: the shadow shrinks with it.
    s.f.scene.instances[1].object_to_world = above;
    EXPECT_TRUE(same_pixels(shade_shadowed(s, built), first));
    EXPECT_TRUE(built);
    for (Vec3& p : s.f.scene.meshes[1].positions) p *= 0.1f;
    const ImageRGBA shrunk = shade_shadowed(s, built);
    EXPECT_TRUE(built) << "a mesh edited in place";
    int lit_now = 0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            const float e = SphereOverPlane::ellipse(SphereOverPlane::world(x, y));
            if (s.on_plane[size_t(y * 64 + x)] && e > 0.25f && e < 0.9f) {
                EXPECT_EQ(shrunk.pixel(x, y)[0], 1.0f) << x << "," << y;
                ++lit_now;
            }
        }
    EXPECT_GT(lit_now, 50);
}

TEST(Toon, test18_shadows_are_off_by_default) {
    SphereOverPlane s;
    auto toon = make_toon();
    const ImageRGBA out = shade_frame(*toon, s.f);
    for (int y = 0; y < 64; ++y) {
        for (int x = 0; x < 64; ++x) {
            if (s.on_plane[size_t(y * 64 + x)]) {
                EXPECT_EQ(out.pixel(x, y)[0], 1.0f);
            }
        }
    }
    EXPECT_TRUE(s.f.report->counters().empty());
}

namespace {

// Writes a W x 1 greyscale PNG of the given 8-bit values.
std::string write_ramp_png(const std::string& name, const std::vector<unsigned char>& values) {
    const std::string path = (std::filesystem::temp_directory_path() / name).string();
    auto out = OIIO::ImageOutput::create(path);
    OIIO::ImageSpec spec(int(values.size()), 1, 1, OIIO::TypeDesc::UINT8);
    EXPECT_TRUE(out && out->open(path, spec) && out->write_image(OIIO::TypeDesc::UINT8, values.data()));
    out->close();
    return path;
}

}  // namespace

TEST(Toon, test19_ramp_texture_one_texel_and_non_power_of_two) {
    // 8-bit 255 and 0 decode to exactly 1 and 0 (sRGB); a middle value to its
    // sRGB-decoded linear value.
    const std::string one = write_ramp_png("toonkit_ramp_1x1.png", {255});
    const std::string three = write_ramp_png("toonkit_ramp_3x1.png", {0, 128, 255});
    ShaderFrame f = frame_of_cosines({0.0f, 0.3f, 0.5f, 0.9f, 1.0f});
    auto single = make_toon(R"({"ramp_texture": ")" + one + R"("})");
    ImageRGBA out = shade_frame(*single, f);
    for (int x = 0; x < 5; ++x) expect_rgb(rgb(out, x, 0), kAlbedo, "1x1: one shade");

    auto npot = make_toon(R"({"ramp_texture": ")" + three + R"("})");
    out = shade_frame(*npot, f);
    const float mid = srgb_to_linear(128.0f / 255.0f);
    expect_rgb(rgb(out, 0, 0), Vec3(0.0f), "texel 0");
    expect_rgb(rgb(out, 1, 0), Vec3(0.0f), "floor(0.9) = 0");
    expect_rgb(rgb(out, 2, 0), kAlbedo * mid, "floor(1.5) = 1");
    expect_rgb(rgb(out, 3, 0), kAlbedo, "floor(2.7) = 2");
    expect_rgb(rgb(out, 4, 0), kAlbedo, "index 1: the last texel, not one past it");
    std::remove(one.c_str());
    std::remove(three.c_str());
}

TEST(Toon, test20_missing_ramp_texture_is_an_error) {
    EXPECT_THROW(make_toon(R"({"ramp_texture": "/nonexistent/ramp.png"})"), Error);
}

namespace {

// One shadowed frame of `s` and the shader's shadow counters.
ImageRGBA shade_counted(SphereOverPlane& s, std::map<std::string, int64_t>& counters) {
    s.f.report = std::make_unique<PassReport>();
    auto toon = make_toon(R"({"shadows": true})");
    ImageRGBA out = shade_frame(*toon, s.f);
    counters.clear();
    for (const auto& [name, value] : s.f.report->counters()) counters[name] = value;
    return out;
}

}  // namespace

// In a shot (a scene a rig animates) the occluders are two-level: the next
// frame keeps the parts that did not move, refits those whose vertices moved
// over the same triangles and rebuilds the others, and shadows as a
// structure built afresh does.
TEST(Toon, test21_a_shots_occluders_are_refitted_for_what_moved) {
    SphereOverPlane s;
    auto rig = std::make_shared<SceneRig>();
    rig->animations.push_back(Animation{"orbit", {}, 0.0, 1.0});
    s.f.scene.rig = rig;
    RaySceneCache::global().clear();
    std::map<std::string, int64_t> c;
    shade_counted(s, c);
    EXPECT_EQ(c["toon.shadow_occluders_built"], 1);

    // The sphere moves a little: the plane's part is kept, the sphere's refitted.
    s.f.scene.instances[1].object_to_world = glm::translate(Mat4(1.0f), Vec3(0.1f, 0, SphereOverPlane::kHeight));
    const ImageRGBA refitted = shade_counted(s, c);
    EXPECT_EQ(c["toon.shadow_occluders_updated"], 1);
    EXPECT_EQ(c["toon.shadow_parts_kept"], 1);
    EXPECT_EQ(c["toon.shadow_parts_refit"], 1);
    EXPECT_EQ(c["toon.shadow_parts_rebuilt"], 0);
    RaySceneCache::global().clear();
    EXPECT_TRUE(same_pixels(refitted, shade_counted(s, c)));
    EXPECT_EQ(c["toon.shadow_occluders_built"], 1);

    // The sphere's vertices shrunk in place (a deformation): refitted again.
    for (Vec3& p : s.f.scene.meshes[1].positions) p *= 0.5f;
    const ImageRGBA shrunk = shade_counted(s, c);
    EXPECT_EQ(c["toon.shadow_parts_refit"], 1);
    RaySceneCache::global().clear();
    EXPECT_TRUE(same_pixels(shrunk, shade_counted(s, c)));

    // Other triangles (half of them dropped): that part is rebuilt.
    shade_counted(s, c);
    Mesh& sphere = s.f.scene.meshes[1];
    sphere.indices.resize(sphere.indices.size() / 2);
    const ImageRGBA halved = shade_counted(s, c);
    EXPECT_EQ(c["toon.shadow_parts_rebuilt"], 1);
    EXPECT_EQ(c["toon.shadow_parts_kept"], 1);
    RaySceneCache::global().clear();
    EXPECT_TRUE(same_pixels(halved, shade_counted(s, c)));

    // The same frame again: reused whole.
    shade_counted(s, c);
    EXPECT_EQ(c["toon.shadow_occluders_reused"], 1);
}

TEST(Toon, test22_blinns_highlight_follows_the_light) {
    // Eye along +Z (orthographic). A light 60 degrees from +Z in the XZ plane:
    // H = normalize(L + E) is 30 degrees from +Z. Pixel 0 faces the eye
    // (N.H = cos 30 = 0.866, N.E = 1); pixel 1 faces H (N.H = 1, N.E = 0.866);
    // pixel 2 faces away from the light (N.L = 0: no highlight from it).
    const float c30 = std::cos(float(M_PI) / 6.0f), s30 = std::sin(float(M_PI) / 6.0f);
    ShaderFrame f(3, 1);
    f.cover(0, 0, Vec3(0, 0, 1), kAlbedo);
    f.cover(1, 0, Vec3(s30, 0, c30), kAlbedo);
    f.cover(2, 0, glm::normalize(Vec3(-1, 0, 0.2f)), kAlbedo);
    f.add_directional_light(Vec3(std::sin(float(M_PI) / 3.0f), 0, std::cos(float(M_PI) / 3.0f)));
    auto eye = make_toon(R"({"specular": {"power": 1, "threshold": 0.9}})");
    ImageRGBA out = shade_frame(*eye, f);
    expect_rgb(rgb(out, 0, 0), Vec3(1.0f), "eye: N.E = 1 > 0.9");
    EXPECT_LT(rgb(out, 1, 0).x, 1.0f) << "eye: N.E = 0.866 < 0.9";
    auto light = make_toon(R"({"specular": {"power": 1, "threshold": 0.9, "toward": "light"}})");
    out = shade_frame(*light, f);
    EXPECT_LT(rgb(out, 0, 0).x, 1.0f) << "light: N.H = 0.866 < 0.9";
    expect_rgb(rgb(out, 1, 0), Vec3(1.0f), "light: N.H = 1 > 0.9");
    EXPECT_LT(rgb(out, 2, 0).x, 1.0f) << "light: unlit side";
    // A threshold under cos 30: both lit by Blinn's.
    auto low = make_toon(R"({"specular": {"power": 1, "threshold": 0.85, "toward": "light"}})");
    out = shade_frame(*low, f);
    expect_rgb(rgb(out, 0, 0), Vec3(1.0f), "light: 0.866 > 0.85");
    std::vector<std::string> problems;
    validate_params(ToonShader::info().params, nlohmann::json::parse(R"({"specular": {"toward": "sun"}})"), "shader",
                    problems);
    ASSERT_EQ(problems.size(), 1u);
    EXPECT_NE(problems[0].find("specular.toward"), std::string::npos) << problems[0];
}

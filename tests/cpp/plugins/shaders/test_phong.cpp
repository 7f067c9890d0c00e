// The phong shader plugin (plugins/shaders/phong.cpp): ka kd ks and power,
// against hand-computed values.
#define TOONKIT_PLUGIN_STATIC
#include "plugins/shaders/phong.cpp"

#include "tests/cpp/support/shader_frame.h"

#include <gtest/gtest.h>

#include <limits>

using namespace toonkit;
using namespace toonkit::shader_test;

namespace {

const Vec3 kAlbedo(0.5f, 0.25f, 1.0f);

std::unique_ptr<PhongShader> make_phong(const std::string& json_text = "{}") {
    std::vector<std::string> problems;
    const Params p = validate_params(PhongShader::info().params, nlohmann::json::parse(json_text), "shader", problems);
    EXPECT_TRUE(problems.empty()) << problems.front();
    return PhongShader::create(p);
}

void expect_rgb(const Vec3& got, const Vec3& want, const char* what) {
    EXPECT_NEAR(got.x, want.x, 1e-6f) << what;
    EXPECT_NEAR(got.y, want.y, 1e-6f) << what;
    EXPECT_NEAR(got.z, want.z, 1e-6f) << what;
}

}  // namespace

TEST(Phong, test01_create_with_defaults_and_reads) {
    const auto specs = PhongShader::info().params;
    EXPECT_EQ(PhongShader::info().name, "phong");
    EXPECT_NE(PhongShader::create(default_params(specs)), nullptr);
    EXPECT_EQ(PhongShader::reads(default_params(specs)), (ChannelSet{"A", "N", "Z", "albedo", "id"}));
    std::vector<std::string> problems;
    EXPECT_EQ(PhongShader::reads(validate_params(specs, nlohmann::json::parse(R"({"ks": 0})"), "shader", problems)),
              (ChannelSet{"A", "N", "albedo"}));
}

TEST(Phong, test02_every_parameter_out_of_range_is_rejected) {
    const std::vector<std::pair<std::string, std::string>> cases = {
        {R"({"ka": -0.1})", "shader.ka: -0.1 is out of range [0, 1]"},
        {R"({"ka": 1.1})", "shader.ka: 1.1 is out of range [0, 1]"},
        {R"({"kd": -0.1})", "shader.kd: -0.1 is out of range [0, 1]"},
        {R"({"kd": 1.1})", "shader.kd: 1.1 is out of range [0, 1]"},
        {R"({"ks": -0.1})", "shader.ks: -0.1 is out of range [0, 1]"},
        {R"({"ks": 1.1})", "shader.ks: 1.1 is out of range [0, 1]"},
        {R"({"power": -1})", "shader.power: -1 is out of range [0, 1e+06]"},
        {R"({"power": 2e6})", "shader.power: 2e+06 is out of range [0, 1e+06]"},
        {R"({"power": "high"})", "shader.power: expected a number, got a string"},
    };
    for (const auto& [json_text, message] : cases) {
        const auto problems = problems_for(PhongShader::info().params, json_text);
        ASSERT_EQ(problems.size(), 1u) << json_text;
        EXPECT_EQ(problems[0], message);
    }
}

TEST(Phong, test03_ambient_diffuse_specular) {
    // Eye and light along +Z; ka 0.1, kd 0.7, ks 0.3, power 2.
    ShaderFrame f(3, 1);
    f.cover(0, 0, Vec3(0, 0, 1), kAlbedo);
    f.cover(1, 0, Vec3(0.6f, 0, 0.8f), kAlbedo);
    f.cover(2, 0, Vec3(0, 0, -1), kAlbedo);
    f.add_directional_light(Vec3(0, 0, 1));
    auto phong = make_phong(R"({"ka": 0.1, "kd": 0.7, "ks": 0.3, "power": 2})");
    const ImageRGBA out = shade_frame(*phong, f);
    // N.L = 1, R = N, R.E = 1: 0.1 a + 0.7 a + 0.3.
    expect_rgb(rgb(out, 0, 0), 0.8f * kAlbedo + Vec3(0.3f), "facing");
    // N.L = 0.8, R = 1.6 N - L = (0.96, 0, 0.28), R.E = 0.28: 0.1 a + 0.56 a + 0.3 * 0.0784.
    expect_rgb(rgb(out, 1, 0), 0.66f * kAlbedo + Vec3(0.3f * 0.0784f), "tilted");
    // N.L < 0: the ambient term alone.
    expect_rgb(rgb(out, 2, 0), 0.1f * kAlbedo, "turned away");
}

TEST(Phong, test04_power_zero_and_mirrored_ray_turned_from_the_eye) {
    ShaderFrame f(2, 1);
    f.cover(0, 0, Vec3(0.6f, 0, 0.8f), kAlbedo);  // R.E = 0.28 > 0
    f.cover(1, 0, Vec3(1, 0, 0), kAlbedo);        // with L = (1, 0, 1)/sqrt 2: R.E = -0.707
    f.add_directional_light(Vec3(1, 0, 1));
    auto phong = make_phong(R"({"ka": 0, "kd": 0.5, "ks": 0.25, "power": 0})");
    const ImageRGBA out = shade_frame(*phong, f);
    const float s = std::sqrt(0.5f);
    // N.L = (0.6 + 0.8) / sqrt 2; power 0: (R.E)^0 = 1.
    expect_rgb(rgb(out, 0, 0), 0.5f * kAlbedo * (1.4f * s) + Vec3(0.25f), "power 0");
    // N.L = 1 / sqrt 2; R.E < 0: no highlight even at power 0.
    expect_rgb(rgb(out, 1, 0), 0.5f * kAlbedo * s, "R.E < 0");
}

TEST(Phong, test05_lights_add_up) {
    ShaderFrame f(1, 1);
    f.cover(0, 0, Vec3(0.6f, 0, 0.8f), kAlbedo);
    f.add_directional_light(Vec3(0, 0, 1), Vec3(1, 0, 0));
    f.add_directional_light(Vec3(1, 0, 0), Vec3(0, 1, 1));
    auto phong = make_phong(R"({"ka": 0.1, "kd": 0.5, "ks": 0})");
    const ImageRGBA out = shade_frame(*phong, f);
    // 0.1 a + red * 0.5 a * 0.8 + cyan * 0.5 a * 0.6.
    expect_rgb(rgb(out, 0, 0), kAlbedo * (Vec3(0.1f) + Vec3(0.4f, 0, 0) + Vec3(0, 0.3f, 0.3f)), "sum");
    const auto skips = f.report->skips();
    ASSERT_EQ(skips.size(), 1u);
    EXPECT_EQ(skips[0].second, "no specular: ks is 0");
}

TEST(Phong, test06_point_light_and_specular_colour) {
    // Pixel (0, 0) of the 2 x 2 frame at Z = 10 is the world point (-0.5, 0.5, 0).
    ShaderFrame f(2, 2);
    f.cover(0, 0, Vec3(0, 0, 1), kAlbedo, 10.0f);
    f.cover(1, 0, Vec3(0, 0, 1), kAlbedo, 10.0f);
    f.scene.materials[0].specular_color = Vec3(0.5f, 0.0f, 0.0f);
    Light point;
    point.type = Light::Type::Point;
    point.position = Vec3(0.5f, 0.5f, 0.5f);
    f.scene.lights.push_back(point);
    auto phong = make_phong(R"({"ka": 0, "kd": 1, "ks": 1, "power": 1})");
    const ImageRGBA out = shade_frame(*phong, f);
    // Under the light: N.L = 1, R = (0, 0, 1), R.E = 1: a + (0.5, 0, 0).
    expect_rgb(rgb(out, 1, 0), kAlbedo + Vec3(0.5f, 0, 0), "under the light");
    // L = (1, 0, 0.5) / sqrt 1.25: N.L = 0.4472, R = (-1, 0, 0.5) / sqrt 1.25, R.E = 0.4472.
    const float c = 0.5f / std::sqrt(1.25f);
    expect_rgb(rgb(out, 0, 0), kAlbedo * c + Vec3(0.5f * c, 0, 0), "aside");
}

TEST(Phong, test07_zero_or_na_n_normal_gives_ambient_not_na_n) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    ShaderFrame f(2, 1);
    f.cover(0, 0, Vec3(0.0f), kAlbedo);
    f.cover(1, 0, Vec3(nan, 0, 1), kAlbedo);
    f.add_directional_light(Vec3(0, 0, 1));
    auto phong = make_phong(R"({"power": 0})");
    const ImageRGBA out = shade_frame(*phong, f);
    EXPECT_TRUE(all_finite(out));
    for (int x = 0; x < 2; ++x) expect_rgb(rgb(out, x, 0), 0.1f * kAlbedo, "ambient only");
}

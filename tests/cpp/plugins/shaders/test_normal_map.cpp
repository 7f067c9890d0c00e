// The normal_map shader plugin (plugins/shaders/normal_map.cpp): the paper's
// light-based normal map, in camera or world space.
#define TOONKIT_PLUGIN_STATIC
#include "plugins/shaders/normal_map.cpp"

#include "tests/cpp/support/shader_frame.h"

#include <gtest/gtest.h>

#include <limits>
#include <random>

using namespace toonkit;
using namespace toonkit::shader_test;

namespace {

std::unique_ptr<NormalMapShader> make_normal_map(const std::string& json_text) {
    std::vector<std::string> problems;
    const Params p =
        validate_params(NormalMapShader::info().params, nlohmann::json::parse(json_text), "shader", problems);
    EXPECT_TRUE(problems.empty()) << problems.front();
    return NormalMapShader::create(p);
}

// 16 x 16 random unit normals; the camera-space ones are the world ones
// rotated (x, y, z) -> (y, z, x), so a test can tell which one was read.
ShaderFrame random_normals() {
    ShaderFrame f(16, 16);
    std::mt19937 rng(580);
    std::normal_distribution<float> gauss;
    for (int y = 0; y < 16; ++y) {
        for (int x = 0; x < 16; ++x) {
            const Vec3 n = glm::normalize(Vec3(gauss(rng), gauss(rng), gauss(rng)));
            f.cover(x, y, n);
            f.set3("Nv", ".X", ".Y", ".Z", x, y, Vec3(n.y, n.z, n.x));
        }
    }
    return f;
}

Vec3 normal_at(const ShaderFrame& f, const std::string& group, int x, int y) {
    return Vec3(f.gbuffer.plane(group + ".X").at(x, y), f.gbuffer.plane(group + ".Y").at(x, y),
                f.gbuffer.plane(group + ".Z").at(x, y));
}

}  // namespace

TEST(NormalMap, test01_create_with_defaults_and_reads) {
    const auto specs = NormalMapShader::info().params;
    EXPECT_EQ(NormalMapShader::info().name, "normal_map");
    EXPECT_NE(NormalMapShader::create(default_params(specs)), nullptr);
    EXPECT_EQ(NormalMapShader::reads(default_params(specs)), (ChannelSet{"A", "Nv"}));
    std::vector<std::string> problems;
    EXPECT_EQ(NormalMapShader::reads(validate_params(specs, nlohmann::json::parse(R"({"space": "world"})"), "shader",
                                                     problems)),
              (ChannelSet{"A", "N"}));
}

TEST(NormalMap, test02_every_parameter_out_of_range_is_rejected) {
    const auto specs = NormalMapShader::info().params;
    auto problems = problems_for(specs, R"({"mode": "three_pass"})");
    ASSERT_EQ(problems.size(), 1u);
    EXPECT_EQ(problems[0], "shader.mode: 'three_pass' is not one of 'two_pass', 'one_pass', 'negative_lights'");
    problems = problems_for(specs, R"({"space": "screen"})");
    ASSERT_EQ(problems.size(), 1u);
    EXPECT_EQ(problems[0], "shader.space: 'screen' is not one of 'camera', 'world'");
    problems = problems_for(specs, R"({"mode": 2})");
    ASSERT_EQ(problems.size(), 1u);
    EXPECT_EQ(problems[0],
              "shader.mode: expected one of 'two_pass', 'one_pass', 'negative_lights', got an integer");
}

TEST(NormalMap, test03_two_pass_is_the_shading_normal_in_either_space) {
    ShaderFrame f = random_normals();
    for (const char* space : {"camera", "world"}) {
        const std::string group = std::string(space) == "world" ? "N" : "Nv";
        auto shader = make_normal_map(std::string(R"({"mode": "two_pass", "space": ")") + space + "\"}");
        const ImageRGBA out = shade_frame(*shader, f);
        for (int y = 0; y < 16; ++y)
            for (int x = 0; x < 16; ++x) EXPECT_EQ(rgb(out, x, y), normal_at(f, group, x, y)) << space;
    }
}

TEST(NormalMap, test04_one_pass_and_negative_lights_relate_as_the_paper_says) {
    ShaderFrame f = random_normals();
    const ImageRGBA two = shade_frame(*make_normal_map(R"({"mode": "two_pass"})"), f);
    const ImageRGBA one = shade_frame(*make_normal_map(R"({"mode": "one_pass"})"), f);
    const ImageRGBA negative = shade_frame(*make_normal_map(R"({"mode": "negative_lights"})"), f);
    for (int y = 0; y < 16; ++y) {
        for (int x = 0; x < 16; ++x) {
            const Vec3 n = normal_at(f, "Nv", x, y);
            EXPECT_EQ(rgb(negative, x, y), rgb(two, x, y));   // negative lights: two_pass in one pass
            EXPECT_EQ(rgb(one, x, y), glm::abs(rgb(two, x, y)));  // I1 + I2 = |N|
            // I1 (the positive lights alone) = max(N, 0) = (one + two) / 2.
            EXPECT_EQ((rgb(one, x, y) + rgb(two, x, y)) * 0.5f, glm::max(n, Vec3(0.0f)));
        }
    }
}

TEST(NormalMap, test05_signed_values_are_kept_and_bad_normals_give_zero) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    ShaderFrame f(4, 1);
    f.cover(0, 0, Vec3(0.0f, -1.0f, 0.0f));
    f.cover(1, 0, Vec3(0.0f));
    f.cover(2, 0, Vec3(nan, 0.6f, -0.8f));
    const ImageRGBA out = shade_frame(*make_normal_map(R"({"space": "world"})"), f);
    EXPECT_TRUE(all_finite(out));
    EXPECT_EQ(rgb(out, 0, 0), Vec3(0.0f, -1.0f, 0.0f));  // not mapped to [0, 1] here
    EXPECT_EQ(rgb(out, 1, 0), Vec3(0.0f));
    EXPECT_EQ(rgb(out, 2, 0), Vec3(0.0f, 0.6f, -0.8f));
    EXPECT_EQ(out.pixel(3, 0)[0], kUntouched);
}

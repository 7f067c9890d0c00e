// The flat shader plugin (plugins/shaders/flat.cpp): the surface colour alone.
#define TOONKIT_PLUGIN_STATIC
#include "plugins/shaders/flat.cpp"

#include "tests/cpp/support/shader_frame.h"

#include <gtest/gtest.h>

using namespace toonkit;
using namespace toonkit::shader_test;

TEST(Flat, test01_create_with_defaults_and_reads) {
    EXPECT_EQ(FlatShader::info().name, "flat");
    EXPECT_TRUE(FlatShader::info().params.empty());
    EXPECT_NE(FlatShader::create(Params()), nullptr);
    EXPECT_EQ(FlatShader::reads(Params()), (ChannelSet{"A", "albedo"}));
}

TEST(Flat, test02_unknown_parameter_is_rejected) {
    const auto problems = problems_for(FlatShader::info().params, R"({"ramp": [[0, 1]]})");
    ASSERT_EQ(problems.size(), 1u);
    EXPECT_NE(problems[0].find("shader: unknown key 'ramp'"), std::string::npos) << problems[0];
}

TEST(Flat, test03_albedo_as_it_is_whatever_the_light_and_normal) {
    ShaderFrame f(3, 1);
    f.cover(0, 0, Vec3(0, 0, 1), Vec3(0.5f, 0.25f, 1.0f));
    f.cover(1, 0, Vec3(0, 0, -1), Vec3(0.1f, 0.2f, 0.3f));  // turned from the light: no matter
    f.add_directional_light(Vec3(0, 0, 1));
    auto flat = FlatShader::create(Params());
    const ImageRGBA out = shade_frame(*flat, f);
    EXPECT_EQ(rgb(out, 0, 0), Vec3(0.5f, 0.25f, 1.0f));
    EXPECT_EQ(rgb(out, 1, 0), Vec3(0.1f, 0.2f, 0.3f));
    EXPECT_EQ(out.pixel(2, 0)[0], kUntouched);  // background left alone
}

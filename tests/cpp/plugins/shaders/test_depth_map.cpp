// The depth_map shader plugin (plugins/shaders/depth_map.cpp): the paper's
// depth visualization, nearest covered pixel 1 (255), farthest 0.
#define TOONKIT_PLUGIN_STATIC
#include "plugins/shaders/depth_map.cpp"

#include "tests/cpp/support/shader_frame.h"

#include <gtest/gtest.h>

using namespace toonkit;
using namespace toonkit::shader_test;

TEST(DepthMap, test01_create_with_defaults_and_reads) {
    EXPECT_EQ(DepthMapShader::info().name, "depth_map");
    EXPECT_NE(DepthMapShader::create(Params()), nullptr);
    EXPECT_EQ(DepthMapShader::reads(Params()), (ChannelSet{"A", "Z"}));
    EXPECT_EQ(problems_for(DepthMapShader::info().params, R"({"near": 1})").size(), 1u);
}

TEST(DepthMap, test02_scaled_between_nearest_and_farthest) {
    ShaderFrame f(5, 1);
    f.cover(0, 0, Vec3(0, 0, 1), Vec3(1.0f), 2.0f);
    f.cover(1, 0, Vec3(0, 0, 1), Vec3(1.0f), 4.0f);
    f.cover(2, 0, Vec3(0, 0, 1), Vec3(1.0f), 6.0f);
    f.cover(3, 0, Vec3(0, 0, 1), Vec3(1.0f), 5.0f);
    f.gbuffer.plane("A").at(3, 0) = 0.25f;  // partly covered still counts
    auto depth = DepthMapShader::create(Params());
    const ImageRGBA out = shade_frame(*depth, f);
    // (6 - z) / (6 - 2), grey.
    EXPECT_EQ(rgb(out, 0, 0), Vec3(1.0f));
    EXPECT_EQ(rgb(out, 1, 0), Vec3(0.5f));
    EXPECT_EQ(rgb(out, 2, 0), Vec3(0.0f));
    EXPECT_EQ(rgb(out, 3, 0), Vec3(0.25f));
    EXPECT_EQ(out.pixel(4, 0)[0], kUntouched);  // background: separate, not "farthest"
}

TEST(DepthMap, test03_range_is_the_whole_frames_not_a_tiles_own) {
    // The nearest pixel in the first 32-pixel tile, the farthest in the second.
    ShaderFrame f(40, 1);
    for (int x = 0; x < 40; ++x) f.cover(x, 0, Vec3(0, 0, 1), Vec3(1.0f), 3.0f);
    f.gbuffer.plane("Z").at(0, 0) = 1.0f;
    f.gbuffer.plane("Z").at(39, 0) = 5.0f;
    auto depth = DepthMapShader::create(Params());
    const ImageRGBA out = shade_frame(*depth, f);
    EXPECT_EQ(out.pixel(0, 0)[0], 1.0f);
    EXPECT_EQ(out.pixel(10, 0)[0], 0.5f);
    EXPECT_EQ(out.pixel(35, 0)[0], 0.5f);
    EXPECT_EQ(out.pixel(39, 0)[0], 0.0f);
}

TEST(DepthMap, test04_all_covered_depths_equal_do_not_divide_by_zero) {
    ShaderFrame f(3, 2);
    for (int x = 0; x < 3; ++x) f.cover(x, 0, Vec3(0, 0, 1), Vec3(1.0f), 7.5f);
    auto depth = DepthMapShader::create(Params());
    const ImageRGBA out = shade_frame(*depth, f);
    EXPECT_TRUE(all_finite(out));
    for (int x = 0; x < 3; ++x) EXPECT_EQ(rgb(out, x, 0), Vec3(1.0f));  // every pixel is the nearest
    for (int x = 0; x < 3; ++x) EXPECT_EQ(out.pixel(x, 1)[0], kUntouched);
}

TEST(DepthMap, test05_empty_image_writes_nothing_and_says_so) {
    ShaderFrame f(4, 4);
    auto depth = DepthMapShader::create(Params());
    const ImageRGBA out = shade_frame(*depth, f);
    EXPECT_TRUE(all_finite(out));
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 4; ++x) EXPECT_EQ(out.pixel(x, y)[0], kUntouched);
    const auto skips = f.report->skips();
    ASSERT_EQ(skips.size(), 1u);
    EXPECT_EQ(skips[0].first, "depth_map");
    EXPECT_EQ(skips[0].second, "no covered pixel: nothing to scale");
}

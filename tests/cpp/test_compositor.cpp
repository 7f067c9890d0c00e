// The compositor (compositor.h) and the SVG writer (svg.h): line width that
// follows the image height, anti-aliased and hard lines, colour order.
#include "toonkit/compositor.h"
#include "toonkit/error.h"
#include "toonkit/svg.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

using namespace toonkit;

namespace {

// Sum of coverage down column x: the width a horizontal line looks.
double column_width(const Plane& p, int x) {
    double sum = 0;
    for (int y = 0; y < p.height(); ++y) sum += p.at(x, y);
    return sum;
}

}  // namespace

TEST(Compositor, test01_width_follows_the_image_height_at_four_resolutions) {
    // 1% of the height at 0.5x, 1x, 2x, 4x of 100 px: 0.5, 1, 2, 4 px wide.
    LineStyle style;
    style.width = 0.01f;
    style.unit = LineStyle::Unit::HeightFraction;
    for (int height : {50, 100, 200, 400}) {
        const int width = height;
        const float w = style.width_pixels(height);
        // A polyline off the pixel grid (y = 0.37 of the height).
        Plane fill_cov(width, height, 1.0f);
        std::vector<Polyline> lines{{{Vec2(0.0f, 0.37f * height), Vec2(float(width), 0.37f * height)}, "crease"}};
        CompositeInput in;
        in.coverage = &fill_cov;
        in.lines = &lines;
        in.line_style = style;
        in.line_width_px = w;
        EXPECT_NEAR(column_width(line_coverage(in), width / 2), w, 1e-4) << height;
        // A one-pixel mask row, widened.
        Plane mask(width, height, 0.0f);
        for (int x = 0; x < width; ++x) mask.at(x, height / 2) = 1.0f;
        CompositeInput masked;
        masked.coverage = &fill_cov;
        masked.edge_masks = {&mask};
        masked.line_style = style;
        masked.line_width_px = w;
        EXPECT_NEAR(column_width(line_coverage(masked), width / 2), w, 1e-4) << height;
    }
}

TEST(Compositor, test02_hard_lines_are_zero_or_one) {
    Plane mask(20, 20, 0.0f);
    mask.at(10, 10) = 0.7f;
    std::vector<Polyline> lines{{{Vec2(2.3f, 3.1f), Vec2(17.6f, 15.2f)}, "silhouette"}};
    CompositeInput in;
    in.coverage = &mask;
    in.edge_masks = {&mask};
    in.lines = &lines;
    in.line_style.antialias = false;
    in.line_width_px = 3.0f;
    const Plane out = line_coverage(in);
    int ones = 0;
    for (size_t i = 0; i < out.size(); ++i) {
        EXPECT_TRUE(out.data()[i] == 0.0f || out.data()[i] == 1.0f) << out.data()[i];
        ones += out.data()[i] == 1.0f;
    }
    EXPECT_GT(ones, 0);
}

TEST(Compositor, test03_lines_over_fill_over_background) {
    ImageRGBA fill(3, 1);
    for (int x = 0; x < 3; ++x) {
        fill.pixel(x, 0)[1] = 1.0f;  // green surface
    }
    Plane cov(3, 1, 1.0f);
    cov.at(2, 0) = 0.0f;  // background at x = 2
    Plane mask(3, 1, 0.0f);
    mask.at(0, 0) = 0.5f;  // half a line at x = 0
    CompositeInput in;
    in.fill = &fill;
    in.coverage = &cov;
    in.edge_masks = {&mask};
    in.line_style.color = Vec3(1.0f, 0.0f, 0.0f);
    in.background = Vec4(0.0f, 0.0f, 1.0f, 1.0f);
    in.line_width_px = 1.0f;
    const ImageRGBA out = composite(in);
    // x=0: 0.5 red over green; x=1: green; x=2: blue background.
    const float expected[3][4] = {{0.5f, 0.5f, 0, 1}, {0, 1, 0, 1}, {0, 0, 1, 1}};
    for (int x = 0; x < 3; ++x)
        for (int c = 0; c < 4; ++c) EXPECT_FLOAT_EQ(out.pixel(x, 0)[c], expected[x][c]) << x << " " << c;
    // Transparent background: alpha is the coverage, the colour the surface's.
    in.background = Vec4(0.0f);
    const ImageRGBA clear = composite(in);
    EXPECT_FLOAT_EQ(clear.pixel(2, 0)[3], 0.0f);
    EXPECT_FLOAT_EQ(clear.pixel(1, 0)[3], 1.0f);
}

TEST(Compositor, test04_downsample_averages_premultiplied) {
    ImageRGBA big(2, 2);
    big.pixel(0, 0)[0] = 1.0f;
    big.pixel(0, 0)[3] = 1.0f;  // one red opaque sample of four, the rest empty
    const ImageRGBA small = downsample(big, 2);
    EXPECT_FLOAT_EQ(small.pixel(0, 0)[0], 1.0f);
    EXPECT_FLOAT_EQ(small.pixel(0, 0)[3], 0.25f);
    EXPECT_THROW(downsample(big, 3), Error);
}

TEST(Svg, test01_polylines_written_with_style) {
    LineStyle style;
    style.width = 0.01f;
    style.unit = LineStyle::Unit::HeightFraction;
    const std::vector<Polyline> lines{{{Vec2(1, 2), Vec2(3, 4), Vec2(5, 6)}, "silhouette"}};
    const std::string text = svg_text(lines, 640, 200, style);
    EXPECT_NE(text.find("viewBox=\"0 0 640 200\""), std::string::npos) << text;
    EXPECT_NE(text.find("<polyline points=\"1,2 3,4 5,6\"/>"), std::string::npos) << text;
    EXPECT_NE(text.find("stroke-width=\"2\""), std::string::npos) << text;
    EXPECT_NE(text.find("stroke=\"#000000\""), std::string::npos) << text;
    const std::string path = std::string(TOONKIT_BINARY_DIR) + "/test_compositor_lines.svg";
    write_svg(path, lines, 640, 200, style);
    std::ifstream in(path);
    std::stringstream read;
    read << in.rdbuf();
    EXPECT_EQ(read.str(), text);
    std::remove(path.c_str());
}

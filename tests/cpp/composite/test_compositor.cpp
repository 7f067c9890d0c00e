// The compositor (compositor.h) and the SVG writer (svg.h): line width that
// follows the image height, anti-aliased and hard lines, colour order.
#include "toonkit/compositor.h"
#include "toonkit/error.h"
#include "toonkit/raster.h"
#include "toonkit/svg.h"

#include "composite/box_filter.h"
#include "tests/cpp/support/line_coverage.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

using namespace toonkit;
using toonkit::test_support::line_coverage;

namespace {

// Sum of coverage down column x: the width a horizontal line looks.
double column_width(const Plane& p, int x) {
    double sum = 0;
    for (int y = 0; y < p.height(); ++y) sum += p.at(x, y);
    return sum;
}

// The compositor as its comment states it, written the plain way: masks
// combined into a plane, each mask pixel's disc scattered, each segment's
// capsule drawn over the whole image, then the colour per pixel. The banded,
// parallel compositor must give these values to the bit.
Plane reference_coverage(const CompositeInput& in, int w, int h) {
    const float width = std::max(in.line_width_px, 0.0f);
    const bool aa = in.line_style.antialias;
    auto hard_or_soft = [&](float c) { return aa ? c : (c >= 0.5f ? 1.0f : 0.0f); };
    Plane out(w, h, 0.0f);
    if (!(width > 0.0f)) return out;
    const float thin = std::min(width, 1.0f);
    Plane combined(w, h, 0.0f);
    for (const Plane* m : in.edge_masks)
        if (m)
            for (size_t i = 0; i < combined.size(); ++i)
                combined.data()[i] = std::max(combined.data()[i], m->data()[i]);
    const float radius = (std::max(width, 1.0f) - 1.0f) * 0.5f;
    const int k = int(std::ceil(radius));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float m = hard_or_soft(std::clamp(combined.at(x, y), 0.0f, 1.0f));
            if (!(m > 0.0f)) continue;
            for (int dy = -k; dy <= k; ++dy)
                for (int dx = -k; dx <= k; ++dx) {
                    const float weight =
                        hard_or_soft(thin * std::clamp(radius + 1.0f - std::hypot(float(dx), float(dy)), 0.0f, 1.0f));
                    const int sx = x + dx, sy = y + dy;
                    if (!(weight > 0.0f) || sx < 0 || sy < 0 || sx >= w || sy >= h) continue;
                    out.at(sx, sy) = std::max(out.at(sx, sy), m * weight);
                }
        }
    const float reach = std::max(width, 1.0f) * 0.5f + 0.5f;
    auto segment = [&](Vec2 a, Vec2 b) {
        if (!is_finite(Vec3(a, 0.0f)) || !is_finite(Vec3(b, 0.0f))) return;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const Vec2 p(float(x) + 0.5f, float(y) + 0.5f), ab = b - a;
                const float len2 = glm::dot(ab, ab);
                const float t = len2 > 0.0f ? std::clamp(glm::dot(p - a, ab) / len2, 0.0f, 1.0f) : 0.0f;
                const float d = glm::length(p - (a + t * ab));
                out.at(x, y) = std::max(out.at(x, y), hard_or_soft(thin * std::clamp(reach - d, 0.0f, 1.0f)));
            }
    };
    if (in.lines)
        for (const Polyline& l : *in.lines) {
            if (l.points.size() == 1) segment(l.points[0], l.points[0]);
            for (size_t i = 1; i < l.points.size(); ++i) segment(l.points[i - 1], l.points[i]);
        }
    return out;
}

ImageRGBA reference_composite(const CompositeInput& in, int w, int h) {
    const Plane lines = reference_coverage(in, w, h);
    const Vec4 bg = in.background;
    ImageRGBA out(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float a = in.coverage ? std::clamp(in.coverage->at(x, y), 0.0f, 1.0f) : (in.fill ? 1.0f : 0.0f);
            const float* f = in.fill ? in.fill->pixel(x, y) : nullptr;
            const Vec3 fill = f ? Vec3(f[0], f[1], f[2]) : Vec3(0.0f);
            const Vec3 base = fill * a + Vec3(bg) * bg.w * (1.0f - a);
            const float base_alpha = a + bg.w * (1.0f - a);
            const float l = lines.at(x, y);
            const Vec3 colour = in.line_style.color * l + base * (1.0f - l);
            const float alpha = l + base_alpha * (1.0f - l);
            const Vec3 straight = alpha > 0.0f ? colour / alpha : Vec3(0.0f);
            float* o = out.pixel(x, y);
            o[0] = straight.x;
            o[1] = straight.y;
            o[2] = straight.z;
            o[3] = alpha;
        }
    return out;
}

bool same_bits(const float* a, const float* b, size_t n) { return std::memcmp(a, b, n * sizeof(float)) == 0; }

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

TEST(Compositor, test05_bands_and_threads_give_the_plain_form_to_the_bit) {
    // An image of several bands (16 rows each) with sparse masks, a NaN, a
    // mask value above 1, polylines crossing bands, leaving the image and
    // with a non-finite point; every width model, hard and soft, with and
    // without fill or coverage; one thread and all of them.
    std::mt19937 rng(21);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    const int W = 77, H = 61;
    ImageRGBA fill(W, H);
    for (size_t i = 0; i < size_t(W) * H * 4; ++i) fill.data()[i] = u01(rng);
    Plane cover(W, H), m1(W, H), m2(W, H);
    for (size_t i = 0; i < cover.size(); ++i) {
        cover.data()[i] = u01(rng) * 1.2f - 0.1f;
        if (rng() % 9 == 0) m1.data()[i] = u01(rng) * 1.3f;
        if (rng() % 13 == 0) m2.data()[i] = u01(rng);
    }
    m1.at(5, 17) = NAN;
    std::vector<Polyline> lines(4);
    lines[0].points = {Vec2(-3.0f, 2.5f), Vec2(40.2f, 33.7f), Vec2(70.0f, 12.0f), Vec2(80.0f, 70.0f)};
    lines[1].points = {Vec2(30.5f, 30.5f)};
    lines[2].points = {Vec2(10.0f, 15.9f), Vec2(10.0f, 16.1f), Vec2(NAN, 3.0f), Vec2(60.0f, 47.5f)};
    lines[3].points = {Vec2(3.0f, 60.0f), Vec2(74.0f, 1.0f)};
    for (float width : {0.0f, 0.6f, 1.0f, 1.5f, 4.5f, 9.0f})
        for (bool antialias : {true, false})
            for (int inputs = 0; inputs < 3; ++inputs) {
                CompositeInput in;
                in.fill = inputs == 2 ? nullptr : &fill;
                in.coverage = inputs == 1 ? nullptr : &cover;
                in.edge_masks = {&m1, nullptr, &m2};
                in.lines = &lines;
                in.line_style.antialias = antialias;
                in.line_style.color = Vec3(0.2f, 0.5f, 0.9f);
                in.background = Vec4(0.9f, 0.8f, 0.3f, 0.4f);
                in.line_width_px = width;
                const Plane ref_lines = reference_coverage(in, W, H);
                const ImageRGBA ref = reference_composite(in, W, H);
                for (int threads : {1, 2, 3}) {
                    tbb::task_arena arena(threads);
                    arena.execute([&] {
                        const Plane got_lines = line_coverage(in);
                        EXPECT_TRUE(same_bits(got_lines.data(), ref_lines.data(), ref_lines.size()))
                            << "width " << width << " antialias " << antialias << " threads " << threads;
                        const ImageRGBA got = composite(in);
                        EXPECT_TRUE(same_bits(got.data(), ref.data(), size_t(W) * H * 4))
                            << "width " << width << " antialias " << antialias << " inputs " << inputs;
                        if (in.fill) {  // in place over a copy of the fill
                            ImageRGBA inplace(W, H);
                            std::copy_n(fill.data(), size_t(W) * H * 4, inplace.data());
                            CompositeInput own = in;
                            own.fill = &inplace;
                            composite(own, inplace);
                            EXPECT_TRUE(same_bits(inplace.data(), ref.data(), size_t(W) * H * 4))
                                << "in place, width " << width;
                        }
                    });
                }
            }
    ImageRGBA wrong(W, H + 1);
    CompositeInput in;
    in.fill = &fill;
    EXPECT_THROW(composite(in, wrong), Error);
}

TEST(Compositor, test06_downsample_by_one_is_the_image) {
    ImageRGBA big(3, 2);
    for (int i = 0; i < 24; ++i) big.data()[i] = 0.1f * float(i % 7);
    const ImageRGBA copy = downsample(big, 1);
    EXPECT_TRUE(same_bits(copy.data(), big.data(), 24));
    EXPECT_NE(copy.data(), big.data());
    const float* storage = big.data();
    const ImageRGBA moved = downsample(std::move(big), 1);
    EXPECT_EQ(moved.data(), storage);  // no copy
}

TEST(Compositor, test07_fill_outside_its_tiles_is_not_read) {
    // 3 x 2 tiles, the last column cut short; the shader ran on tiles 1 and 3.
    const int w = 2 * kTileSize + 7, h = 2 * kTileSize;
    const std::vector<uint8_t> written{0, 1, 0, 1, 0, 0};
    ImageRGBA fill(w, h), zeroed(w, h);
    Plane cov(w, h, 0.0f), mask(w, h, 0.0f);
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const bool in_written = written[size_t(y / kTileSize) * 3 + size_t(x / kTileSize)] != 0;
            for (int c = 0; c < 4; ++c) {
                // Stale memory outside the written tiles: NaN and infinities,
                // which would poison the result if read (0 * inf is NaN).
                fill.pixel(x, y)[c] = in_written ? u(rng) : (c % 2 ? std::nanf("") : INFINITY);
                zeroed.pixel(x, y)[c] = in_written ? fill.pixel(x, y)[c] : 0.0f;
            }
            if (in_written) cov.at(x, y) = u(rng) < 0.8f ? 1.0f : 0.0f;
            mask.at(x, y) = u(rng) < 0.05f ? 1.0f : 0.0f;  // lines anywhere
        }
    CompositeInput in;
    in.coverage = &cov;
    in.edge_masks = {&mask};
    in.background = Vec4(0.2f, 0.3f, 0.4f, 1.0f);
    in.line_width_px = 1.5f;
    in.fill = &zeroed;
    const ImageRGBA expected = composite(in);
    in.fill = &fill;
    in.fill_tiles = &written;
    const ImageRGBA out = composite(in);
    EXPECT_TRUE(same_bits(out.data(), expected.data(), size_t(w) * h * 4));
    composite(in, fill);  // in place, as the pipeline does
    EXPECT_TRUE(same_bits(fill.data(), expected.data(), size_t(w) * h * 4));
    // A mask of the wrong size is refused.
    const std::vector<uint8_t> short_mask{1, 1};
    in.fill_tiles = &short_mask;
    EXPECT_THROW(composite(in), Error);
}

TEST(Compositor, test08_sparse_masks_widened_by_runs_to_the_bit) {
    // Mask pixels far apart on a row (gaps longer than the compositor joins
    // into one run), at the image's edges and in short clusters, under discs
    // from one pixel to wider than the gaps.
    const int W = 130, H = 40;
    Plane mask(W, H, 0.0f);
    const int columns[] = {0, 1, 2, 19, 40, 41, 57, 58, 59, 60, 61, 62, 80, 97, 98, 129};
    for (int y : {0, 3, 17, 18, 39})
        for (int x : columns) mask.at(x, y) = 0.25f + 0.05f * float((x + y) % 15);
    for (float width : {1.0f, 2.5f, 6.0f, 21.0f})
        for (bool antialias : {true, false}) {
            CompositeInput in;
            in.edge_masks = {&mask};
            in.line_style.antialias = antialias;
            in.line_width_px = width;
            const Plane expected = reference_coverage(in, W, H);
            const Plane got = line_coverage(in);
            EXPECT_TRUE(same_bits(got.data(), expected.data(), got.size())) << width << " " << antialias;
        }
}

TEST(Compositor, test09_one_box_filter_for_masks_images_and_resolve) {
    // Every supersampling box filter sums a block row by row, left to right:
    // the mask downsample, the image's alpha and resolve_gbuffer's channels
    // without a rule of their own give the same bits as that sum written out.
    std::mt19937 rng(9);
    std::uniform_real_distribution<float> value(0.0f, 1.0f);
    for (int factor : {2, 3, 4}) {
        const int w = 5, h = 3;
        Plane big(w * factor, h * factor);
        ImageRGBA image(w * factor, h * factor);
        GBuffer g(w * factor, h * factor);
        g.add_group("A");
        g.planes().emplace("custom", Plane(w * factor, h * factor));
        for (int y = 0; y < h * factor; ++y)
            for (int x = 0; x < w * factor; ++x) {
                const float v = value(rng);
                big.at(x, y) = v;
                image.pixel(x, y)[3] = v;
                g.plane("custom").at(x, y) = v;
            }
        const Plane mask = box_downsample(big, factor);
        const ImageRGBA small = downsample(image, factor);
        const GBuffer resolved = resolve_gbuffer(g, factor);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                float sum = 0.0f;
                double wide = 0.0;
                for (int j = 0; j < factor; ++j)
                    for (int i = 0; i < factor; ++i) {
                        sum += big.at(x * factor + i, y * factor + j);
                        wide += big.at(x * factor + i, y * factor + j);
                    }
                const float mean = sum * (1.0f / float(factor * factor));
                EXPECT_EQ(mask.at(x, y), mean) << factor << " at " << x << "," << y;
                EXPECT_EQ(small.pixel(x, y)[3], mean) << factor << " at " << x << "," << y;
                EXPECT_EQ(resolved.plane("custom").at(x, y), float(wide / (factor * factor)))
                    << factor << " at " << x << "," << y;
            }
    }
    const Plane one(3, 2, 0.5f);
    EXPECT_EQ(box_downsample(one, 1).at(2, 1), 0.5f);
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

// The SVG drawn by a real renderer against the compositor's raster of the
// same strokes (issue 26, "same strokes everywhere"): rsvg-convert
// (librsvg2-bin) rasterizes svg_text(); composite() draws the same line sets
// over nothing. Per case, the ink (alpha at half the case's faintest alpha)
// agrees within a pixel both ways, the alpha sums agree within the bound
// stated below, and so do colour and alpha inside the strokes. The files
// stay in the build folder (svg_raster_<case>.svg, .png and _toonkit.png) to
// look at.
#include "toonkit/compositor.h"
#include "toonkit/image_io.h"
#include "toonkit/svg.h"

#include "tests/cpp/support/line_coverage.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

using namespace toonkit;
using toonkit::test_support::make_stroke;

namespace {

constexpr int kW = 120, kH = 80;

bool have_rsvg() { return std::system("rsvg-convert --version > /dev/null 2>&1") == 0; }

// The case's sets rasterized by rsvg-convert, as linear straight RGBA.
ImageRGBA rsvg(const std::vector<LineSetStrokes>& sets, const std::string& name) {
    const std::string base = std::string(TOONKIT_BINARY_DIR) + "/svg_raster_" + name;
    write_svg(base + ".svg", sets, kW, kH);
    const std::string command = "rsvg-convert -w " + std::to_string(kW) + " -h " + std::to_string(kH) + " -o '" +
                                base + ".png' '" + base + ".svg'";
    EXPECT_EQ(std::system(command.c_str()), 0) << command;
    return read_image_rgba(base + ".png");
}

ImageRGBA raster(const std::vector<LineSetStrokes>& sets, const std::string& name) {
    Plane none(kW, kH, 0.0f);
    CompositeInput in;
    in.coverage = &none;
    in.line_sets = &sets;
    in.background = Vec4(0.0f);
    ImageRGBA out = composite(in);
    write_image(std::string(TOONKIT_BINARY_DIR) + "/svg_raster_" + name + "_toonkit.png", out);
    return out;
}

struct Agreement {
    int ink_raster = 0, ink_svg = 0;
    int raster_far = 0, svg_far = 0;  // ink pixels with no ink of the other within one pixel
    double sum_raster = 0, sum_svg = 0;
    double colour_worst = 0, alpha_worst = 0;  // inside both (alpha >= 0.95 of the case's max, 3x3)
};

// `overlap` marks the pixels more than one set inks: there an SVG renderer
// blends the sets' colours in sRGB values and the compositor in linear
// light (svg.h), so colour is not compared.
Agreement compare(const ImageRGBA& ours, const ImageRGBA& theirs, float ink_at, const std::vector<bool>& overlap) {
    Agreement a;
    auto ink = [&](const ImageRGBA& img, int x, int y) { return img.pixel(x, y)[3] >= ink_at; };
    auto near = [&](const ImageRGBA& img, int x, int y) {
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
                const int sx = x + dx, sy = y + dy;
                if (sx >= 0 && sy >= 0 && sx < kW && sy < kH && ink(img, sx, sy)) return true;
            }
        return false;
    };
    // Inside: the 3x3 around the pixel inked in both and of one alpha in
    // ours (within 0.01), so that neither renderer's anti-aliasing of an
    // edge, the strokes' own or one under another set's, is read.
    auto inside = [&](int x, int y) {
        float lo = 1.0f, hi = 0.0f;
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
                const int sx = x + dx, sy = y + dy;
                if (sx < 0 || sy < 0 || sx >= kW || sy >= kH) return false;
                if (ours.pixel(sx, sy)[3] < 2.0f * ink_at * 0.95f || theirs.pixel(sx, sy)[3] < 2.0f * ink_at * 0.95f)
                    return false;
                if (overlap[size_t(sy) * kW + size_t(sx)]) return false;
                lo = std::min(lo, ours.pixel(sx, sy)[3]);
                hi = std::max(hi, ours.pixel(sx, sy)[3]);
            }
        return hi - lo <= 0.01f;
    };
    for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) {
            a.sum_raster += ours.pixel(x, y)[3];
            a.sum_svg += theirs.pixel(x, y)[3];
            if (ink(ours, x, y)) {
                ++a.ink_raster;
                a.raster_far += !near(theirs, x, y);
            }
            if (ink(theirs, x, y)) {
                ++a.ink_svg;
                a.svg_far += !near(ours, x, y);
            }
            if (!inside(x, y)) continue;
            for (int c = 0; c < 3; ++c)
                a.colour_worst =
                    std::max(a.colour_worst, double(std::abs(ours.pixel(x, y)[c] - theirs.pixel(x, y)[c])));
            a.alpha_worst = std::max(a.alpha_worst, double(std::abs(ours.pixel(x, y)[3] - theirs.pixel(x, y)[3])));
        }
    return a;
}

// Checks a case: `faintest` the smallest alpha its pieces have (the ink is
// the pixels at least half covered by it), `step` the most the colour or the
// alpha changes from one piece to the next.
void check(const std::string& name, const std::vector<LineSetStrokes>& sets, float faintest, float step = 0.0f) {
    const ImageRGBA ours = raster(sets, name);
    const ImageRGBA theirs = rsvg(sets, name);
    ASSERT_EQ(theirs.width(), kW);
    ASSERT_EQ(theirs.height(), kH);
    std::vector<int> inked(size_t(kW) * kH, 0);
    for (const LineSetStrokes& set : sets) {
        const ImageRGBA alone = raster({set}, name + "_set");
        for (size_t i = 0; i < inked.size(); ++i) inked[i] += alone.data()[4 * i + 3] > 0.0f;
    }
    std::vector<bool> overlap(inked.size());
    for (size_t i = 0; i < inked.size(); ++i) overlap[i] = inked[i] > 1;
    const Agreement a = compare(ours, theirs, 0.5f * faintest, overlap);
    const double relative = std::abs(a.sum_raster - a.sum_svg) / a.sum_svg;
    std::printf("%-8s ink %5d / %5d px, farther than 1 px: %d / %d; alpha sums %.1f / %.1f (%.2f%%); inside: colour "
                "%.4f, alpha %.4f\n",
                name.c_str(), a.ink_raster, a.ink_svg, a.raster_far, a.svg_far, a.sum_raster, a.sum_svg,
                100.0 * relative, a.colour_worst, a.alpha_worst);
    EXPECT_GT(a.ink_raster, 100) << name;
    // Within a pixel in position: each one's ink within one pixel of the other's.
    EXPECT_EQ(a.raster_far, 0) << name;
    EXPECT_EQ(a.svg_far, 0) << name;
    // The ink's amount: the two renderers' anti-aliasing differs at ends and
    // corners (area coverage against the compositor's edge box-filtered
    // across the axis) and by 8-bit quantization (half a step, 0.2%, per
    // pixel, unbiased); measured under 1.5% on these cases (the messages,
    // docs/performance.md "Drawing strokes"): 2% bounds it.
    EXPECT_LT(relative, 0.02) << name;
    // Inside the strokes: colour and alpha as the pieces say, up to 8 bits
    // of sRGB (a step is at most 0.013 in linear, at the top) in the PNG, and
    // one piece's step of the paint where the SVG's boundary between two
    // pieces moved by its one-pixel widening (svg.h).
    EXPECT_LT(a.colour_worst, 0.015 + step) << name;
    EXPECT_LT(a.alpha_worst, 0.015 + step) << name;
}

std::vector<LineSetStrokes> sets_of(std::vector<Stroke> strokes, const std::string& name = "ink") {
    std::vector<LineSetStrokes> sets(1);
    sets[0].name = name;
    sets[0].strokes = std::move(strokes);
    return sets;
}

// A stroke of n + 1 points, point i what at(i / n, point) makes of it.
template <typename F>
Stroke sampled(int n, F&& at) {
    Stroke s;
    for (int i = 0; i <= n; ++i) {
        Vec2 p(0.0f);
        float width = 1.0f, alpha = 1.0f;
        Vec3 color(0.0f);
        at(float(i) / float(n), p, width, color, alpha);
        s.points.push_back(p);
        s.width.push_back(width);
        s.color.push_back(color);
        s.alpha.push_back(alpha);
    }
    return s;
}

}  // namespace

TEST(SvgRaster, test01_tapered) {
    if (!have_rsvg()) GTEST_SKIP() << "rsvg-convert (librsvg2-bin) is not installed";
    // A wave from 1 to 7 px wide, sampled every 2 px, round.
    const Stroke s = sampled(50, [](float t, Vec2& p, float& width, Vec3&, float&) {
        p = Vec2(10.0f + 100.0f * t, 40.0f + 25.0f * std::sin(6.0f * t));
        width = 1.0f + 6.0f * t;
    });
    // And one tapering to a point with butt ends, straight.
    Stroke point = make_stroke({Vec2(10, 8), Vec2(60, 12), Vec2(110, 8)}, 0.0f, StrokeCap::Butt);
    point.width = {6.0f, 3.0f, 0.5f};
    check("tapered", sets_of({s, point}), 1.0f);
}

TEST(SvgRaster, test02_dashes) {
    if (!have_rsvg()) GTEST_SKIP() << "rsvg-convert (librsvg2-bin) is not installed";
    // Dashes 6 px long with 4 px gaps along a slanted line and a circle,
    // butt and round, 3 px wide.
    std::vector<Stroke> dashes;
    const Vec2 from(8, 70), dir = glm::normalize(Vec2(1.0f, -0.35f));
    for (float at = 0; at + 6 < 100; at += 10)
        dashes.push_back(make_stroke({from + dir * at, from + dir * (at + 6)}, 3.0f, StrokeCap::Butt));
    for (int k = 0; k < 12; ++k)
        dashes.push_back(sampled(4, [k](float t, Vec2& p, float& width, Vec3&, float&) {
            const float a = float(k) * 0.5236f + t * 0.24f;
            p = Vec2(80.0f + 18.0f * std::cos(a), 30.0f + 18.0f * std::sin(a));
            width = 3.0f;
        }));
    check("dashes", sets_of(dashes), 1.0f);
}

TEST(SvgRaster, test03_caps) {
    if (!have_rsvg()) GTEST_SKIP() << "rsvg-convert (librsvg2-bin) is not installed";
    // Butt, square and round ends, 5 px wide, off the pixel grid and slanted.
    std::vector<Stroke> strokes;
    const StrokeCap caps[] = {StrokeCap::Butt, StrokeCap::Square, StrokeCap::Round};
    for (int i = 0; i < 3; ++i) {
        const float y = 15.3f + 25.0f * float(i);
        strokes.push_back(make_stroke({Vec2(10.4f, y), Vec2(50.7f, y + 3.2f)}, 5.0f, caps[i]));
        strokes.push_back(make_stroke({Vec2(70.2f, y - 5.0f), Vec2(108.6f, y + 9.0f)}, 5.0f, caps[i]));
        strokes.push_back(make_stroke({Vec2(60.3f + 2.0f * float(i), y + 8.0f)}, 5.0f, caps[i]));  // a dot
    }
    check("caps", sets_of(strokes), 1.0f);
}

TEST(SvgRaster, test04_joins) {
    if (!have_rsvg()) GTEST_SKIP() << "rsvg-convert (librsvg2-bin) is not installed";
    // Zigzags 6 px wide of right, sharp (past the miter limit) and shallow
    // turns, bevel and miter, butt ends.
    std::vector<Stroke> strokes;
    const std::vector<Vec2> zig{Vec2(10, 30), Vec2(25, 12), Vec2(40, 30), Vec2(47, 12), Vec2(54, 30), Vec2(70, 24),
                                Vec2(90, 30), Vec2(104, 14)};
    std::vector<Vec2> zag;
    for (Vec2 p : zig) zag.push_back(p + Vec2(0.3f, 40.6f));
    strokes.push_back(make_stroke(zig, 6.0f, StrokeCap::Butt, StrokeJoin::Bevel));
    strokes.push_back(make_stroke(zag, 6.0f, StrokeCap::Butt, StrokeJoin::Miter));
    check("joins", sets_of(strokes), 1.0f);
}

TEST(SvgRaster, test05_colour_and_alpha) {
    if (!have_rsvg()) GTEST_SKIP() << "rsvg-convert (librsvg2-bin) is not installed";
    // A stroke whose colour runs red to blue and alpha 0.4 to 1 (a mask in
    // the SVG), 7 px wide; over it a second set at one alpha 0.5 (group
    // opacity) of two crossing strokes, one shape.
    Stroke fade = sampled(40, [](float t, Vec2& p, float& width, Vec3& color, float& alpha) {
        p = Vec2(15.0f + 90.0f * t, 40.0f + 28.0f * std::sin(9.0f * t));
        width = 7.0f;
        color = Vec3(1.0f - t, 0.2f, t);
        alpha = 0.4f + 0.6f * t;
    });
    fade.join = StrokeJoin::Miter;
    std::vector<LineSetStrokes> sets = sets_of({fade}, "fade");
    sets.push_back(sets_of({make_stroke({Vec2(20, 10), Vec2(100, 70)}, 6.0f, StrokeCap::Round, StrokeJoin::Round,
                                        Vec3(0.1f, 0.6f, 0.1f), 0.5f),
                            make_stroke({Vec2(20, 70), Vec2(100, 10)}, 6.0f, StrokeCap::Round, StrokeJoin::Round,
                                        Vec3(0.1f, 0.6f, 0.1f), 0.5f)},
                           "over")[0]);
    // From one segment to the next the colour moves 1/40 and the alpha 0.6/40.
    check("paint", sets, 0.4f, 1.0f / 40.0f);
}

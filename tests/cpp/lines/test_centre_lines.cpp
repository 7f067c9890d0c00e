// Centre lines (toonkit/centre_lines.h) on strengths made by hand, with the
// positions worked out on paper: a step's two sides meet in the middle, a
// peak's centroid, hysteresis, rings, junctions and spurs, and Otsu's
// threshold of a two-valued frame.
#include "toonkit/centre_lines.h"

#include "toonkit/error.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <functional>

using namespace toonkit;

namespace {

Plane plane_of(int w, int h, const std::function<float(int, int)>& f) {
    Plane p(w, h, 0.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) p.at(x, y) = f(x, y);
    return p;
}

size_t points_in(const std::vector<Polyline>& lines) {
    size_t n = 0;
    for (const auto& l : lines) n += l.points.size();
    return n;
}

}  // namespace

// A step's two sides, columns 10 and 11 at the same strength: one line, on
// the boundary between them (x = 11: pixel centres are at 10.5 and 11.5).
// Thinning takes up to a pixel off each end of a band two pixels wide and
// may hook the last pixel to one side: the ends are checked to a pixel.
TEST(CentreLines, test01_a_two_pixel_plateau_gives_one_line_between_its_pixels) {
    const Plane s = plane_of(32, 40, [](int x, int) { return x == 10 || x == 11 ? 1.0f : 0.0f; });
    CentreLineOptions o;
    o.high = 1.0f;
    o.low = 0.5f;
    const auto lines = centre_lines(s, o, "test");
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_EQ(lines[0].kind, "test");
    const auto& p = lines[0].points;
    ASSERT_GE(p.size(), 2u);
    float top = 1e9f, bottom = -1e9f;
    for (const Vec2& q : p) {
        if (q.y > 2.0f && q.y < 37.0f) {
            EXPECT_NEAR(q.x, 11.0f, 1e-5f);
        }
        EXPECT_NEAR(q.x, 11.0f, 0.5f);
        top = std::min(top, q.y);
        bottom = std::max(bottom, q.y);
    }
    EXPECT_NEAR(top, 0.5f, 1.0f);
    EXPECT_NEAR(bottom, 39.5f, 1.0f);
    // Douglas-Peucker leaves the straight middle as one segment.
    EXPECT_LE(p.size(), 6u);
}

// A 5x5 Sobel's profile of a step, 1 3 3 1 over columns 9-12 (high 2, low
// 1): the shoulders are suppressed, the middle kept, and the centroid of
// -1*1 + 0*3 + 1*3 + 2*1 over 8 puts the line at 10.5 + 0.5 = 11.
TEST(CentreLines, test02_a_ridge_with_shoulders_is_centred_on_its_middle) {
    const float profile[4] = {1.0f, 3.0f, 3.0f, 1.0f};
    const Plane s = plane_of(32, 32, [&](int x, int) { return x >= 9 && x <= 12 ? profile[x - 9] : 0.0f; });
    CentreLineOptions o;
    o.high = 2.0f;
    o.low = 1.0f;
    const auto lines = centre_lines(s, o);
    ASSERT_EQ(lines.size(), 1u);
    for (const Vec2& p : lines[0].points) {
        if (p.y > 2.0f && p.y < 30.0f) {
            EXPECT_NEAR(p.x, 11.0f, 1e-5f);
        }
        EXPECT_NEAR(p.x, 11.0f, 0.5f);
    }
}

// An uneven peak, 1 3 2 over columns 9-11 (low 0.5): the centroid
// (-1*1 + 0*3 + 1*2) / (1 + 3 + 2) = 1/6 past the peak's centre 10.5.
TEST(CentreLines, test03_an_uneven_peak_moves_to_its_centroid) {
    const float profile[3] = {1.0f, 3.0f, 2.0f};
    const Plane s = plane_of(32, 32, [&](int x, int) { return x >= 9 && x <= 11 ? profile[x - 9] : 0.0f; });
    CentreLineOptions o;
    o.high = 2.5f;
    o.low = 0.5f;
    const auto lines = centre_lines(s, o);
    ASSERT_EQ(lines.size(), 1u);
    for (const Vec2& p : lines[0].points) EXPECT_NEAR(p.x, 10.5f + 1.0f / 6.0f, 1e-5f);
}

// Hysteresis: a line between low and high everywhere is no line; one pixel
// of it at high or above (exactly at high counts) keeps all of it.
TEST(CentreLines, test04_hysteresis_keeps_weak_pixels_only_when_joined_to_a_strong_one) {
    CentreLineOptions o;
    o.high = 1.0f;
    o.low = 0.5f;
    const Plane weak = plane_of(32, 32, [](int x, int) { return x == 10 ? 0.7f : 0.0f; });
    EXPECT_TRUE(centre_lines(weak, o).empty());
    const Plane seeded = plane_of(32, 32, [](int x, int y) { return x == 10 ? (y == 20 ? 1.0f : 0.7f) : 0.0f; });
    const auto lines = centre_lines(seeded, o);
    ASSERT_EQ(lines.size(), 1u);
    const auto& p = lines[0].points;
    EXPECT_NEAR(std::fabs(p.front().y - p.back().y), 31.0f, 1e-5f);
    // Below low nothing goes on: a gap of 0.4 cuts the weak part off.
    const Plane cut = plane_of(32, 32, [](int x, int y) {
        return x == 10 ? (y == 20 ? 1.0f : (y == 10 ? 0.4f : 0.7f)) : 0.0f;
    });
    const auto shorter = centre_lines(cut, o);
    ASSERT_EQ(shorter.size(), 1u);
    EXPECT_NEAR(std::min(shorter[0].points.front().y, shorter[0].points.back().y), 11.5f, 1e-5f);
}

// Nothing varies (all depths equal, a flat frame): no line, and a strength
// of zero everywhere is not an error.
TEST(CentreLines, test05_a_frame_without_strength_has_no_lines) {
    CentreLineOptions o;
    EXPECT_TRUE(centre_lines(Plane(64, 48, 0.0f), o).empty());
    EXPECT_TRUE(centre_lines(Plane(0, 0), o).empty());
    CentreLineStats stats;
    centre_lines(Plane(16, 16, 0.0f), o, "", &stats);
    EXPECT_EQ(stats.candidates, 0);
    EXPECT_EQ(stats.centre, 0);
}

// A ring two pixels wide around (32, 32), radius 12: one closed line whose
// points lie on the ring's middle circle.
TEST(CentreLines, test06_a_ring_is_one_closed_line_on_its_middle_circle) {
    const Plane s = plane_of(64, 64, [](int x, int y) {
        const float r = std::hypot(float(x) + 0.5f - 32.0f, float(y) + 0.5f - 32.0f);
        return r >= 11.0f && r < 13.0f ? 1.0f : 0.0f;
    });
    CentreLineOptions o;
    o.simplify_px = 0.0f;
    const auto lines = centre_lines(s, o);
    ASSERT_EQ(lines.size(), 1u);
    const auto& p = lines[0].points;
    ASSERT_GT(p.size(), 40u);
    EXPECT_EQ(p.front(), p.back());
    double sum = 0.0, worst = 0.0;
    for (const Vec2& q : p) {
        const double d = std::hypot(q.x - 32.0, q.y - 32.0) - 12.0;
        sum += d;
        worst = std::max(worst, std::fabs(d));
    }
    // The ring's pixels are the centres within [11, 13): its middle is 12;
    // a digital ring's width varies by up to a pixel around it.
    EXPECT_NEAR(sum / double(p.size()), 0.0, 0.25);
    EXPECT_LT(worst, 0.75);
}

// A T: three branches meet at one junction point (the thinning moves the
// corner pixel, which is simple, one pixel down the stem); a two-pixel spur
// off a long line is cut, a long branch is not.
TEST(CentreLines, test07_junctions_join_branches_and_short_spurs_are_cut) {
    CentreLineOptions o;
    o.spur_px = 2.0f;
    const Plane t = plane_of(40, 40, [](int x, int y) {
        return (y == 10 && x >= 5 && x < 35) || (x == 20 && y > 10 && y < 35) ? 1.0f : 0.0f;
    });
    CentreLineStats stats;
    const auto lines = centre_lines(t, o, "", &stats);
    EXPECT_EQ(lines.size(), 3u);
    EXPECT_EQ(stats.spurs_cut, 0);
    const Vec2 junction(20.5f, 11.5f);
    int at_junction = 0;
    for (const auto& l : lines)
        for (const Vec2& p : {l.points.front(), l.points.back()})
            if (p == junction) ++at_junction;
    EXPECT_EQ(at_junction, 3);

    const Plane spur = plane_of(40, 40, [](int x, int y) {
        return (y == 10 && x >= 5 && x < 35) || (x == 20 && (y == 11 || y == 12)) ? 1.0f : 0.0f;
    });
    const auto cut = centre_lines(spur, o, "", &stats);
    EXPECT_EQ(stats.spurs_cut, 1);
    EXPECT_EQ(cut.size(), 2u);  // the line, in two pieces at the junction
}

// The same lines whatever the thread count, and only the given regions read.
TEST(CentreLines, test08_the_result_depends_neither_on_threads_nor_on_pixels_outside_the_regions) {
    const Plane s = plane_of(200, 150, [](int x, int y) {
        const float r = std::hypot(float(x) - 100.0f, float(y) - 75.0f);
        return std::fabs(r - 50.0f) < 1.5f || (x > 20 && x < 30) ? 1.0f - std::fabs(r - 50.0f) * 0.3f : 0.0f;
    });
    CentreLineOptions o;
    std::vector<Polyline> one, two;
    tbb::task_arena(1).execute([&] { one = centre_lines(s, o); });
    tbb::task_arena(2).execute([&] { two = centre_lines(s, o); });
    ASSERT_EQ(one.size(), two.size());
    for (size_t i = 0; i < one.size(); ++i) EXPECT_EQ(one[i].points, two[i].points);

    // Regions that hold every pixel above 0 give the same lines as the whole plane.
    std::vector<Rect> regions;
    for (int y = 0; y < 150; y += 32) regions.push_back({0, y, 200, std::min(y + 32, 150)});
    const auto by_region = centre_lines(s, o, "", nullptr, regions);
    EXPECT_EQ(points_in(by_region), points_in(one));
    EXPECT_THROW(centre_lines(s, o, "", nullptr, {Rect{0, 0, 201, 10}}), Error);
}

TEST(CentreLines, test09_bad_options_are_refused) {
    const Plane s(8, 8, 0.0f);
    CentreLineOptions o;
    o.low = 2.0f;
    o.high = 1.0f;
    EXPECT_THROW(centre_lines(s, o), Error);
    o.low = 0.0f;
    EXPECT_THROW(centre_lines(s, o), Error);
    o = {};
    o.high = INFINITY;
    EXPECT_THROW(centre_lines(s, o), Error);
}

// Otsu on a frame half at 0.1 and half at 0.9 (and a background that does
// not count): the split falls between the two values; a frame with no
// strength gives 0.
TEST(CentreLines, test10_otsu_splits_a_two_valued_frame_between_its_values) {
    const Plane depth = plane_of(64, 64, [](int x, int) { return x < 60 ? 1.0f : INFINITY; });
    const Plane s = plane_of(64, 64, [](int x, int y) { return x >= 60 ? 50.0f : (y < 32 ? 0.1f : 0.9f); });
    const float t = otsu_threshold(s, depth);
    EXPECT_GT(t, 0.1f);
    EXPECT_LE(t, 0.9f);
    // Regions that hold every covered pixel give the same threshold.
    EXPECT_EQ(otsu_threshold(s, depth, {Rect{0, 0, 60, 40}, Rect{0, 40, 64, 64}}), t);
    EXPECT_THROW(otsu_threshold(s, depth, {Rect{0, 0, 65, 10}}), Error);
    EXPECT_EQ(otsu_threshold(Plane(16, 16, 0.0f), Plane(16, 16, 1.0f)), 0.0f);
    EXPECT_EQ(otsu_threshold(Plane(16, 16, 3.0f), Plane(16, 16, INFINITY)), 0.0f);
}

// A line broken into dashes (a strength that dips under low every few
// pixels) is joined across gaps up to gap_px between ends that point at each
// other; ends side by side, or farther apart, are not.
TEST(CentreLines, test11_dashes_are_joined_across_short_gaps_only) {
    // Row 20, dashes 6 px long with 2-px gaps; row 40, dashes with 5-px gaps.
    const Plane s = plane_of(80, 60, [](int x, int y) {
        if (y == 20 && x >= 4 && x < 76) return (x - 4) % 8 < 6 ? 1.0f : 0.0f;
        if (y == 40 && x >= 4 && x < 76) return (x - 4) % 11 < 6 ? 1.0f : 0.0f;
        return 0.0f;
    });
    CentreLineOptions o;
    o.gap_px = 3.0f;
    CentreLineStats stats;
    const auto lines = centre_lines(s, o, "", &stats);
    int on_20 = 0, on_40 = 0;
    for (const auto& l : lines) {
        if (std::fabs(l.points.front().y - 20.5f) < 0.01f) {
            ++on_20;
            // From the first dash's first pixel (x 4) to the last's last (x 73).
            EXPECT_NEAR(std::fabs(l.points.back().x - l.points.front().x), 73.5f - 4.5f, 1e-4f);
        }
        if (std::fabs(l.points.front().y - 40.5f) < 0.01f) ++on_40;
    }
    EXPECT_EQ(on_20, 1);  // nine dashes, one line
    EXPECT_EQ(on_40, 7);  // gaps of 6 px (centre to centre): left as they are
    EXPECT_EQ(stats.gaps_joined, 8);
    o.gap_px = 0.0f;
    EXPECT_GT(centre_lines(s, o).size(), 10u);
    // Two parallel dashes side by side (ends pointing past each other) stay apart.
    const Plane side = plane_of(40, 40, [](int x, int y) { return (y == 10 || y == 12) && x >= 5 && x < 30 ? 1.0f : 0.0f; });
    o.gap_px = 3.0f;
    EXPECT_EQ(centre_lines(side, o).size(), 2u);
}

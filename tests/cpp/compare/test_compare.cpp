// test_compare.cpp: every metric of toonkit/compare.h on small hand-made
// images whose values are worked out by hand in the comments, the edges of
// each definition (thresholds, empty sets, borders), and the messages.
#include "compare/src/compare_internal.h"

#include "toonkit/compare.h"
#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/math.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>

using namespace toonkit;

namespace {

CompareOptions mode(CompareMode m, double tolerance = 1.5) {
    CompareOptions o;
    o.mode = m;
    o.line_tolerance_px = tolerance;
    return o;
}

// An opaque display image of one colour, given in 8-bit display levels (the
// planes hold the linear values a PNG of those levels decodes to).
PlaneSet solid_levels(int w, int h, int level) {
    const float v = srgb_to_linear(float(level) / 255.0f);
    return {{"R", Plane(w, h, v)}, {"G", Plane(w, h, v)}, {"B", Plane(w, h, v)}, {"A", Plane(w, h, 1.0f)}};
}

void set_levels(PlaneSet& s, int x, int y, int level) {
    const float v = srgb_to_linear(float(level) / 255.0f);
    for (const char* c : {"R", "G", "B"}) s.at(c).at(x, y) = v;
}

// Black lines on a white opaque fill: the given pixels are line pixels.
PlaneSet black_on_white(int w, int h, const std::vector<std::pair<int, int>>& pixels) {
    PlaneSet s = solid_levels(w, h, 255);
    for (auto [x, y] : pixels) set_levels(s, x, y, 0);
    return s;
}

std::vector<std::pair<int, int>> column(int x, int h) {
    std::vector<std::pair<int, int>> out;
    for (int y = 0; y < h; ++y) out.push_back({x, y});
    return out;
}

PlaneSet normals(const std::string& prefix, int w, int h, DVec3 n) {
    return {{prefix + "X", Plane(w, h, float(n.x))},
            {prefix + "Y", Plane(w, h, float(n.y))},
            {prefix + "Z", Plane(w, h, float(n.z))}};
}

void set_normal(PlaneSet& s, const std::string& prefix, int x, int y, DVec3 n) {
    s.at(prefix + "X").at(x, y) = float(n.x);
    s.at(prefix + "Y").at(x, y) = float(n.y);
    s.at(prefix + "Z").at(x, y) = float(n.z);
}

// The unit vector at `degrees` from +Z, tilted towards +Y.
DVec3 tilted(double degrees) {
    const double r = glm::radians(degrees);
    return {0.0, std::sin(r), std::cos(r)};
}

std::string message_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

}  // namespace

// ---- distance transform ----------------------------------------------------

TEST(DistanceTransform, test01_one_site_gives_euclidean_distances) {
    compare_detail::Mask sites(5 * 4, 0);
    sites[1 * 5 + 2] = 1;  // (2, 1)
    const Plane d = compare_detail::distance_to(sites, 5, 4);
    EXPECT_FLOAT_EQ(d.at(2, 1), 0.0f);
    EXPECT_FLOAT_EQ(d.at(3, 1), 1.0f);
    EXPECT_FLOAT_EQ(d.at(3, 2), std::sqrt(2.0f));
    EXPECT_FLOAT_EQ(d.at(0, 0), std::sqrt(5.0f));   // (2, 1) away
    EXPECT_FLOAT_EQ(d.at(4, 3), std::sqrt(8.0f));   // (2, 2) away
    EXPECT_FLOAT_EQ(d.at(0, 3), std::sqrt(8.0f));
}

TEST(DistanceTransform, test02_no_site_is_infinitely_far) {
    const Plane d = compare_detail::distance_to(compare_detail::Mask(6, 0), 3, 2);
    for (size_t i = 0; i < d.size(); ++i) EXPECT_TRUE(std::isinf(d.data()[i]));
}

TEST(DistanceTransform, test03_matches_brute_force_on_random_masks) {
    std::mt19937 rng(7);
    for (int trial = 0; trial < 5; ++trial) {
        const int w = 13 + trial, h = 9 + 2 * trial;
        compare_detail::Mask sites(size_t(w) * h);
        std::bernoulli_distribution on(0.05 + 0.05 * trial);
        for (auto& s : sites) s = on(rng);
        sites[0] = 1;
        const Plane d = compare_detail::distance_to(sites, w, h);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                double best = std::numeric_limits<double>::infinity();
                for (int v = 0; v < h; ++v)
                    for (int u = 0; u < w; ++u)
                        if (sites[size_t(v) * w + u]) best = std::min(best, std::hypot(double(x - u), double(y - v)));
                ASSERT_NEAR(d.at(x, y), best, 1e-5) << "trial " << trial << " at " << x << "," << y;
            }
    }
}

// ---- lines -----------------------------------------------------------------

TEST(CompareLines, test01_one_pixel_shift_matches_at_one_and_a_half) {
    // Vertical lines at x = 5 and x = 6: every pixel is 1 px from the other line.
    const Metrics m = compare_images(black_on_white(20, 10, column(5, 10)), black_on_white(20, 10, column(6, 10)),
                                     mode(CompareMode::Lines));
    EXPECT_DOUBLE_EQ(m.at("precision"), 1.0);
    EXPECT_DOUBLE_EQ(m.at("recall"), 1.0);
    EXPECT_DOUBLE_EQ(m.at("f1"), 1.0);
    EXPECT_NEAR(m.at("chamfer_px"), 1.0, 1e-6);
    EXPECT_DOUBLE_EQ(m.at("our_line_pixels"), 10.0);
    EXPECT_DOUBLE_EQ(m.at("pixels"), 20.0);
}

TEST(CompareLines, test02_two_pixel_shift_does_not_match_at_one_and_a_half) {
    const Metrics m = compare_images(black_on_white(20, 10, column(5, 10)), black_on_white(20, 10, column(7, 10)),
                                     mode(CompareMode::Lines));
    EXPECT_DOUBLE_EQ(m.at("precision"), 0.0);
    EXPECT_DOUBLE_EQ(m.at("recall"), 0.0);
    EXPECT_DOUBLE_EQ(m.at("f1"), 0.0);
    EXPECT_NEAR(m.at("chamfer_px"), 2.0, 1e-6);
    // The same pair matches at t = 2: the tolerance is inclusive.
    const Metrics at2 = compare_images(black_on_white(20, 10, column(5, 10)), black_on_white(20, 10, column(7, 10)),
                                       mode(CompareMode::Lines, 2.0));
    EXPECT_DOUBLE_EQ(at2.at("f1"), 1.0);
}

TEST(CompareLines, test03_diagonal_neighbour_is_within_one_and_a_half) {
    // (5, 5) against (6, 6): sqrt(2) = 1.414 <= 1.5.
    const Metrics m = compare_images(black_on_white(12, 12, {{5, 5}}), black_on_white(12, 12, {{6, 6}}),
                                     mode(CompareMode::Lines));
    EXPECT_DOUBLE_EQ(m.at("f1"), 1.0);
    EXPECT_NEAR(m.at("chamfer_px"), std::sqrt(2.0), 1e-6);
}

TEST(CompareLines, test04_stray_pixel_lowers_precision_only) {
    // Ours: the column x = 5 (10 px) and a stray pixel at (15, 5), 10 px from it.
    // precision 10/11, recall 1, F1 = 2 (10/11) / (10/11 + 1) = 20/21;
    // directed chamfer ours -> ref = 10/11, ref -> ours = 0; mean 5/11.
    auto ours = column(5, 10);
    ours.push_back({15, 5});
    const Metrics m = compare_images(black_on_white(20, 10, ours), black_on_white(20, 10, column(5, 10)),
                                     mode(CompareMode::Lines));
    EXPECT_NEAR(m.at("precision"), 10.0 / 11.0, 1e-12);
    EXPECT_DOUBLE_EQ(m.at("recall"), 1.0);
    EXPECT_NEAR(m.at("f1"), 20.0 / 21.0, 1e-12);
    EXPECT_NEAR(m.at("chamfer_px"), 5.0 / 11.0, 1e-6);
}

TEST(CompareLines, test05_alpha_only_reference_and_edge_planes) {
    // Reference: a Freestyle pass over a transparent film: black lines, the
    // line in alpha. Ours: toonkit's AOV EXR with an edges.* plane.
    PlaneSet freestyle{{"R", Plane(8, 8, 0.0f)}, {"G", Plane(8, 8, 0.0f)}, {"B", Plane(8, 8, 0.0f)},
                       {"A", Plane(8, 8, 0.0f)}};
    PlaneSet aovs{{"A", Plane(8, 8, 1.0f)}, {"edges.0_sobel", Plane(8, 8, 0.0f)}};
    for (int y = 0; y < 8; ++y) {
        freestyle.at("A").at(3, y) = 1.0f;
        aovs.at("edges.0_sobel").at(3, y) = 0.9f;
    }
    const Metrics m = compare_images(aovs, freestyle, mode(CompareMode::Lines));
    EXPECT_DOUBLE_EQ(m.at("f1"), 1.0);
    EXPECT_DOUBLE_EQ(m.at("our_line_pixels"), 8.0);
    EXPECT_DOUBLE_EQ(m.at("reference_line_pixels"), 8.0);
    EXPECT_DOUBLE_EQ(m.at("chamfer_px"), 0.0);
}

TEST(CompareLines, test06_binarized_strictly_over_one_half) {
    // Strength A (1 - Y): a grey of Y 0.6 is 0.4, no line; Y 0.48 is 0.52, a line.
    PlaneSet grey{{"R", Plane(4, 1, 0.6f)}, {"G", Plane(4, 1, 0.6f)}, {"B", Plane(4, 1, 0.6f)}};
    grey.at("R").at(1, 0) = grey.at("G").at(1, 0) = grey.at("B").at(1, 0) = 0.48f;
    EXPECT_DOUBLE_EQ(compare_images(grey, grey, mode(CompareMode::Lines)).at("our_line_pixels"), 1.0);
    // Black at alpha 0.5 is exactly 0.5: not a line; at alpha 0.6 it is.
    PlaneSet half{{"R", Plane(4, 1, 0.0f)}, {"G", Plane(4, 1, 0.0f)}, {"B", Plane(4, 1, 0.0f)},
                  {"A", Plane(4, 1, 0.5f)}};
    half.at("A").at(2, 0) = 0.6f;
    EXPECT_DOUBLE_EQ(compare_images(half, half, mode(CompareMode::Lines)).at("our_line_pixels"), 1.0);
}

TEST(CompareLines, test07_empty_sets) {
    const PlaneSet none = black_on_white(6, 8, {});
    const Metrics same = compare_images(none, none, mode(CompareMode::Lines));
    EXPECT_DOUBLE_EQ(same.at("f1"), 1.0);
    EXPECT_DOUBLE_EQ(same.at("chamfer_px"), 0.0);
    // Nothing of ours against a reference line: recall 0, F1 0; the distance
    // to the empty set is the diagonal, 10 px, both ways.
    const Metrics missed = compare_images(none, black_on_white(6, 8, {{2, 2}}), mode(CompareMode::Lines));
    EXPECT_DOUBLE_EQ(missed.at("recall"), 0.0);
    EXPECT_DOUBLE_EQ(missed.at("f1"), 0.0);
    EXPECT_NEAR(missed.at("chamfer_px"), 10.0, 1e-9);
}

TEST(CompareLines, test08_rejects_negative_tolerance) {
    const PlaneSet a = black_on_white(4, 4, {});
    EXPECT_NE(message_of([&] { compare_images(a, a, mode(CompareMode::Lines, -1.0)); }).find("--tolerance"),
              std::string::npos);
}

TEST(CompareLines, test09_a_render_with_its_fill_is_refused_not_binarized_by_darkness) {
    // Issue 28: two filled renders gave F1 0.28, the whole dark ground taken
    // for lines. Here the reference's left 30 columns are a dark band of a
    // fill, and the light is to their right.
    PlaneSet filled = solid_levels(40, 30, 255);
    for (int y = 0; y < 30; ++y)
        for (int x = 0; x < 30; ++x) set_levels(filled, x, y, 40);
    const std::string wide = message_of([&] { compare_images(black_on_white(40, 30, column(35, 30)), filled,
                                                             mode(CompareMode::Lines)); });
    // 30 x 30 dark: the pixels more than 4 px from the light columns 30..39
    // and with no frame edge counted: columns 0..25, 26 x 30 = 780 of 900.
    EXPECT_EQ(wide.rfind("reference: looks like a render with its fill, not lines: 87% of its 900 dark pixels", 0),
              0u)
        << wide;
    EXPECT_NE(wide.find("--twin"), std::string::npos) << wide;
    // Lines of any usual width pass: a band 8 px wide has no pixel 5 px inside.
    PlaneSet band = solid_levels(40, 30, 255);
    for (int y = 0; y < 30; ++y)
        for (int x = 10; x < 18; ++x) set_levels(band, x, y, 0);
    EXPECT_DOUBLE_EQ(compare_images(band, band, mode(CompareMode::Lines)).at("f1"), 1.0);
    // An AOV's masks are lines whatever their shape, and so is an alpha pass.
    PlaneSet masks{{"edges.0_silhouette", Plane(40, 30, 1.0f)}};
    EXPECT_DOUBLE_EQ(compare_images(masks, masks, mode(CompareMode::Lines)).at("f1"), 1.0);
}

TEST(CompareLines, test10_a_render_and_its_no_lines_twin_give_the_line_coverage_exactly) {
    // Composited as toonkit does, linear: out = L ink + (1 - L) fill, over a
    // fill of two bands, one of them darker than the line strength would
    // take for a line. The twin recovers L wherever the fill differs from the
    // ink, and the metrics are those of L binarized.
    const int w = 24, h = 16;
    const Vec3 ink(0.1f, 0.0f, 0.0f);
    PlaneSet fill{{"R", Plane(w, h)}, {"G", Plane(w, h)}, {"B", Plane(w, h)}, {"A", Plane(w, h, 1.0f)}};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float v = x < 12 ? 0.05f : 0.7f;  // a dark band and a light one
            fill.at("R").at(x, y) = v;
            fill.at("G").at(x, y) = v * 0.8f;
            fill.at("B").at(x, y) = v * 0.5f;
        }
    auto with_lines = [&](int column_x) {
        // New planes: a Plane's copy shares its pixels.
        PlaneSet out{{"R", Plane(w, h)}, {"G", Plane(w, h)}, {"B", Plane(w, h)}, {"A", Plane(w, h, 1.0f)}};
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                // An anti-aliased line: coverage 1 on the column, 0.3 beside it.
                const float l = x == column_x ? 1.0f : (std::abs(x - column_x) == 1 ? 0.3f : 0.0f);
                out.at("R").at(x, y) = l * ink.x + (1.0f - l) * fill.at("R").at(x, y);
                out.at("G").at(x, y) = l * ink.y + (1.0f - l) * fill.at("G").at(x, y);
                out.at("B").at(x, y) = l * ink.z + (1.0f - l) * fill.at("B").at(x, y);
            }
        return out;
    };
    CompareOptions o = mode(CompareMode::Lines);
    o.line_color = ink;
    const PlaneSet ours = with_lines(5), theirs = with_lines(18);
    const Metrics m = compare_images(ours, theirs, o, &fill, &fill);
    EXPECT_DOUBLE_EQ(m.at("our_line_pixels"), 16.0);        // the column; the 0.3 rims are not over 0.5
    EXPECT_DOUBLE_EQ(m.at("reference_line_pixels"), 16.0);
    EXPECT_DOUBLE_EQ(m.at("f1"), 0.0);
    EXPECT_NEAR(m.at("chamfer_px"), 13.0, 1e-6);
    const Metrics same = compare_images(ours, ours, o, &fill, &fill);
    EXPECT_DOUBLE_EQ(same.at("f1"), 1.0);
    // Without the twin the dark band is refused as a fill.
    EXPECT_NE(message_of([&] { compare_images(ours, ours, mode(CompareMode::Lines)); }).find("with its fill"),
              std::string::npos);
    // A twin of another size is named; twins are for lines mode only.
    const PlaneSet small = solid_levels(4, 4, 255);
    EXPECT_NE(message_of([&] { compare_images(ours, ours, o, &small, nullptr); })
                  .find("ours' twin: is 4x4 but ours, whose no-lines twin it is, is 24x16"),
              std::string::npos);
    EXPECT_NE(message_of([&] { compare_images(ours, ours, mode(CompareMode::Fill), &fill, nullptr); }).find("--twin"),
              std::string::npos);
}

// ---- line widths -----------------------------------------------------------

namespace {

// A straight band: the pixels whose centres lie within width / 2 of a line
// through (cx, cy) at `degrees` from the x axis, and within half_length of
// (cx, cy) along it.
compare_detail::Mask band(int w, int h, double width, double degrees, double cx, double cy, double half_length) {
    compare_detail::Mask m(size_t(w) * h);
    const double a = degrees * M_PI / 180.0, tx = std::cos(a), ty = std::sin(a);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double px = x + 0.5 - cx, py = y + 0.5 - cy;
            m[size_t(y) * w + x] = std::abs(-px * ty + py * tx) <= 0.5 * width && std::abs(px * tx + py * ty) <= half_length;
        }
    return m;
}

double median_width(const compare_detail::Mask& m, int w, int h) {
    const Plane widths = compare_detail::line_widths(m, w, h);
    std::vector<double> v;
    for (size_t i = 0; i < m.size(); ++i)
        if (m[i]) v.push_back(widths.data()[i]);
    std::nth_element(v.begin(), v.begin() + ptrdiff_t(v.size() / 2), v.end());
    return v[v.size() / 2];
}

PlaneSet ink_on_white(int w, int h, const compare_detail::Mask& m) {
    std::vector<std::pair<int, int>> pixels;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if (m[size_t(y) * w + x]) pixels.push_back({x, y});
    return black_on_white(w, h, pixels);
}

}  // namespace

TEST(LineWidths, test01_an_axis_aligned_band_measures_its_pixel_count_across) {
    // Rows 3..5 of a 20 x 9 image: 3 px wide at every pixel, the ends too
    // (the run goes across the band, not along it).
    compare_detail::Mask m(20 * 9);
    for (int y = 3; y <= 5; ++y)
        for (int x = 2; x < 18; ++x) m[size_t(y) * 20 + x] = 1;
    const Plane widths = compare_detail::line_widths(m, 20, 9);
    for (int y = 0; y < 9; ++y)
        for (int x = 0; x < 20; ++x)
            EXPECT_NEAR(widths.at(x, y), m[size_t(y) * 20 + x] ? 3.0 : 0.0, 0.051) << x << "," << y;
}

TEST(LineWidths, test02_straight_bands_at_any_angle_within_binarization) {
    // A band of width w binarized at the pixel centres is a staircase whose
    // run across depends on the angle and the offset. The median width over
    // its pixels measured w exactly at 0 degrees and from w - 0.15 (w = 3 at
    // 45 degrees) to w + 0.85 (w = 2 at 45 degrees: the staircase's corners)
    // for w = 1..5 at 0..60 degrees: the resolution of a width read from a
    // binarized image, the same for both images of a comparison. The bounds
    // add 0.1 px (two run steps) to those.
    for (const double width : {1.0, 2.0, 3.0, 4.0, 5.0})
        for (const double degrees : {0.0, 10.0, 30.0, 45.0, 60.0}) {
            const double measured = median_width(band(120, 120, width, degrees, 60.3, 60.7, 45.0), 120, 120);
            EXPECT_GE(measured, width - 0.25) << width << " px at " << degrees << " degrees";
            EXPECT_LE(measured, width + 0.95) << width << " px at " << degrees << " degrees";
            if (degrees == 0.0) EXPECT_NEAR(measured, width, 0.051);
        }
}

TEST(CompareLines, test11_widths_of_matched_lines) {
    // Ours 5 px wide, the reference 3 px, on one centre line at 30 degrees:
    // every pixel of either has one of the other within 1.5 px; ours is wider
    // by about 2 px wherever it is measured.
    const int w = 80, h = 60;
    const Metrics m = compare_images(ink_on_white(w, h, band(w, h, 5.0, 30.0, 40.2, 30.1, 25.0)),
                                     ink_on_white(w, h, band(w, h, 3.0, 30.0, 40.2, 30.1, 25.0)),
                                     mode(CompareMode::Lines));
    EXPECT_DOUBLE_EQ(m.at("width_samples"), m.at("our_line_pixels") + m.at("reference_line_pixels"));
    EXPECT_NEAR(m.at("width_bias_px"), 2.0, 0.6);
    EXPECT_NEAR(m.at("width_error_median_px"), 2.0, 0.6);
    EXPECT_NEAR(m.at("our_width_median_px"), 5.0, 0.6);
    EXPECT_NEAR(m.at("reference_width_median_px"), 3.0, 0.6);
    // The same image: no error at all.
    const PlaneSet same = ink_on_white(w, h, band(w, h, 4.0, 30.0, 40.2, 30.1, 25.0));
    const Metrics zero = compare_images(same, same, mode(CompareMode::Lines));
    EXPECT_DOUBLE_EQ(zero.at("width_error_median_px"), 0.0);
    EXPECT_DOUBLE_EQ(zero.at("width_error_p90_px"), 0.0);
    EXPECT_DOUBLE_EQ(zero.at("width_bias_px"), 0.0);
}

TEST(CompareLines, test12_widths_compare_only_matched_pixels) {
    // A 1 px column (x = 5) against the same column and a 6 px band far away
    // (x = 20..25): the band matches nothing, so the widths are those of the
    // columns alone; with nothing matched at all, the error is the diagonal.
    compare_detail::Mask ours(30 * 10), ref(30 * 10);
    for (int y = 0; y < 10; ++y) {
        ours[size_t(y) * 30 + 5] = ref[size_t(y) * 30 + 5] = 1;
        for (int x = 20; x < 26; ++x) ref[size_t(y) * 30 + x] = 1;
    }
    const Metrics m = compare_images(ink_on_white(30, 10, ours), ink_on_white(30, 10, ref), mode(CompareMode::Lines));
    EXPECT_DOUBLE_EQ(m.at("width_samples"), 20.0);
    EXPECT_NEAR(m.at("width_error_p90_px"), 0.0, 1e-9);
    compare_detail::Mask far(30 * 10);
    for (int y = 0; y < 10; ++y) far[size_t(y) * 30 + 15] = 1;
    const Metrics none = compare_images(ink_on_white(30, 10, ours), ink_on_white(30, 10, far), mode(CompareMode::Lines));
    EXPECT_DOUBLE_EQ(none.at("width_samples"), 0.0);
    EXPECT_NEAR(none.at("width_error_median_px"), std::hypot(30.0, 10.0), 1e-9);
}

// ---- fill ------------------------------------------------------------------

TEST(CompareFill, test01_coverage_iou_of_known_masks) {
    // 10x10; ours covers columns 0..5 (60 px), the reference 2..7 (60 px):
    // intersection 4 columns (40), union 8 columns (80): IoU 0.5.
    PlaneSet ours = solid_levels(10, 10, 128), ref = solid_levels(10, 10, 128);
    for (int y = 0; y < 10; ++y)
        for (int x = 0; x < 10; ++x) {
            ours.at("A").at(x, y) = x <= 5 ? 1.0f : 0.0f;
            ref.at("A").at(x, y) = (x >= 2 && x <= 7) ? 1.0f : 0.0f;
        }
    const Metrics m = compare_images(ours, ref, mode(CompareMode::Fill));
    EXPECT_DOUBLE_EQ(m.at("coverage_iou"), 0.5);
    EXPECT_DOUBLE_EQ(m.at("pixels"), 40.0);
    EXPECT_DOUBLE_EQ(m.at("mae_8bit"), 0.0);
}

TEST(CompareFill, test02_coverage_is_alpha_over_one_half) {
    // One pixel of A = 0.5 in ours (not covered) against 1 in the reference:
    // IoU 15/16.
    PlaneSet ours = solid_levels(4, 4, 200), ref = solid_levels(4, 4, 200);
    ours.at("A").at(0, 0) = 0.5f;
    EXPECT_DOUBLE_EQ(compare_images(ours, ref, mode(CompareMode::Fill)).at("coverage_iou"), 15.0 / 16.0);
    ours.at("A").at(0, 0) = 0.51f;
    EXPECT_DOUBLE_EQ(compare_images(ours, ref, mode(CompareMode::Fill)).at("coverage_iou"), 1.0);
    // Blender's EXR names alpha Alpha.V.
    PlaneSet blender = solid_levels(4, 4, 200);
    blender.erase("A");
    blender["Alpha.V"] = Plane(4, 4, 1.0f);
    blender.at("Alpha.V").at(3, 3) = 0.0f;
    EXPECT_DOUBLE_EQ(compare_images(ref, blender, mode(CompareMode::Fill)).at("coverage_iou"), 15.0 / 16.0);
}

TEST(CompareFill, test03_band_disagreement_on_a_known_set) {
    // 10x10 at level 100; the reference has 4 pixels at 103 (3 levels off:
    // disagreeing) and 4 at 102 (exactly 2: agreeing). Band 4/100; MAE over
    // 300 channel values = (4 x 3 x 3 + 4 x 3 x 2) / 300 = 0.2.
    PlaneSet ours = solid_levels(10, 10, 100), ref = solid_levels(10, 10, 100);
    for (int i = 0; i < 4; ++i) {
        set_levels(ref, i, 0, 103);
        set_levels(ref, i, 9, 102);
    }
    const Metrics m = compare_images(ours, ref, mode(CompareMode::Fill));
    EXPECT_NEAR(m.at("band_disagreement"), 0.04, 1e-12);
    EXPECT_NEAR(m.at("mae_8bit"), 0.2, 1e-4);
    EXPECT_DOUBLE_EQ(m.at("pixels"), 100.0);
    EXPECT_DOUBLE_EQ(m.at("coverage_iou"), 1.0);
}

TEST(CompareFill, test04_pixels_within_one_pixel_of_a_line_are_left_out) {
    // Ours carries an edges.* plane with a line on column 5: columns 4, 5, 6
    // are within 1 px and left out (70 pixels measured). The 3-level
    // differences put on column 4 are not seen; the one on column 3 is.
    PlaneSet ours = solid_levels(10, 10, 100), ref = solid_levels(10, 10, 100);
    ours["edges.0_contour"] = Plane(10, 10, 0.0f);
    for (int y = 0; y < 10; ++y) {
        ours.at("edges.0_contour").at(5, y) = 1.0f;
        set_levels(ref, 4, y, 103);
    }
    set_levels(ref, 3, 0, 103);
    const Metrics m = compare_images(ours, ref, mode(CompareMode::Fill));
    EXPECT_DOUBLE_EQ(m.at("pixels"), 70.0);
    EXPECT_NEAR(m.at("band_disagreement"), 1.0 / 70.0, 1e-12);
}

TEST(CompareFill, test05_mae_is_in_display_levels) {
    // Levels 10 and 20 everywhere: MAE exactly 10 levels, though the linear
    // values differ by far less than 10/255.
    const Metrics m = compare_images(solid_levels(3, 3, 10), solid_levels(3, 3, 20), mode(CompareMode::Fill));
    EXPECT_NEAR(m.at("mae_8bit"), 10.0, 1e-3);
    EXPECT_DOUBLE_EQ(m.at("band_disagreement"), 1.0);
}

TEST(CompareFill, test06_the_legend_says_what_was_left_out_and_why) {
    // Issue 28: the legend promised "dark blue: not measured (near a line)"
    // for two display images, where every pixel is measured and none is blue.
    auto picture_of = [](const PlaneSet& a, const PlaneSet& b) {
        return compare_detail::compare_named({a, "a.png", true, nullptr, {}}, {b, "b.png", true, nullptr, {}},
                                             mode(CompareMode::Fill), true);
    };
    const PlaneSet plain = solid_levels(6, 6, 100);
    const compare_detail::Comparison all = picture_of(plain, plain);
    EXPECT_DOUBLE_EQ(all.metrics.at("pixels"), 36.0);
    EXPECT_EQ(all.pictures.legend.find("dark blue"), std::string::npos) << all.pictures.legend;
    EXPECT_NE(all.pictures.legend.find("every pixel was measured"), std::string::npos) << all.pictures.legend;
    // One pixel uncovered and a line column: both named, with their counts, and blue.
    PlaneSet ours = solid_levels(6, 6, 100);
    ours.at("A").at(0, 0) = 0.0f;
    ours["edges.1_sobel"] = Plane(6, 6, 0.0f);
    for (int y = 0; y < 6; ++y) ours.at("edges.1_sobel").at(4, y) = 1.0f;
    const compare_detail::Comparison some = picture_of(ours, plain);
    EXPECT_DOUBLE_EQ(some.metrics.at("pixels"), 36.0 - 1.0 - 18.0);
    EXPECT_NE(some.pictures.legend.find("dark blue: not measured (1 px not covered in both (alpha 0.5 or less), 18 px "
                                        "within 1 px of a line of an edges.* mask)"),
              std::string::npos)
        << some.pictures.legend;
    const float* blue = some.pictures.difference.pixel(4, 2);
    EXPECT_LT(blue[0], blue[2]);
}

// ---- normals ---------------------------------------------------------------

TEST(CompareNormals, test01_angle_of_known_vectors) {
    // +Z against +Z tilted 10 degrees: 10 degrees everywhere.
    const Metrics m = compare_images(normals("N.", 6, 6, tilted(0.0)), normals("N.", 6, 6, tilted(10.0)),
                                     mode(CompareMode::Normals));
    EXPECT_NEAR(m.at("angle_mean_deg"), 10.0, 1e-4);
    EXPECT_NEAR(m.at("angle_p99_deg"), 10.0, 1e-4);
    EXPECT_NEAR(m.at("angle_max_deg"), 10.0, 1e-4);
    // Component MAE: (0 + sin 10 + (1 - cos 10)) / 3.
    const double r = glm::radians(10.0);
    EXPECT_NEAR(m.at("component_mae"), (std::sin(r) + 1.0 - std::cos(r)) / 3.0, 1e-6);
    EXPECT_DOUBLE_EQ(m.at("pixels"), 36.0);
}

TEST(CompareNormals, test02_small_angles_are_resolved) {
    // 0.01 degrees: acos in float would round this to 0 or 0.02.
    const Metrics m = compare_images(normals("N.", 3, 3, tilted(0.0)), normals("N.", 3, 3, tilted(0.01)),
                                     mode(CompareMode::Normals));
    EXPECT_NEAR(m.at("angle_mean_deg"), 0.01, 1e-4);
}

TEST(CompareNormals, test03_mean_and_nearest_rank_percentile) {
    // A 10x10 reference whose pixel k (row-major) is tilted (k + 1) degrees:
    // mean 50.5, p99 = the 99th of 100 sorted values = 99, max 100.
    PlaneSet ours = normals("N.", 10, 10, tilted(0.0)), ref = normals("N.", 10, 10, tilted(0.0));
    for (int k = 0; k < 100; ++k) set_normal(ref, "N.", k % 10, k / 10, tilted(k + 1.0));
    const Metrics m = compare_images(ours, ref, mode(CompareMode::Normals));
    EXPECT_NEAR(m.at("angle_mean_deg"), 50.5, 1e-3);
    EXPECT_NEAR(m.at("angle_p99_deg"), 99.0, 1e-3);
    EXPECT_NEAR(m.at("angle_max_deg"), 100.0, 1e-3);
}

TEST(CompareNormals, test04_interior_leaves_out_pixels_next_to_a_hole) {
    // 6x6, the reference has no surface at (3, 3) (normal 0): that pixel and
    // its four neighbours are not interior; the diagonals (1.41 px) are.
    PlaneSet ours = normals("N.", 6, 6, tilted(0.0)), ref = normals("N.", 6, 6, tilted(0.0));
    set_normal(ref, "N.", 3, 3, DVec3(0.0));
    EXPECT_DOUBLE_EQ(compare_images(ours, ref, mode(CompareMode::Normals)).at("pixels"), 31.0);
    // With alpha instead: A = 0 at (0, 0) removes it and (1, 0), (0, 1).
    PlaneSet with_alpha = normals("N.", 6, 6, tilted(0.0));
    with_alpha["A"] = Plane(6, 6, 1.0f);
    with_alpha.at("A").at(0, 0) = 0.0f;
    EXPECT_DOUBLE_EQ(compare_images(with_alpha, ours, mode(CompareMode::Normals)).at("pixels"), 33.0);
}

TEST(CompareNormals, test05_blender_z_up_is_turned_into_y_up) {
    // glTF +Y is Blender's +Z; glTF +Z is Blender's -Y.
    PlaneSet ours = normals("N.", 4, 4, DVec3(0, 1, 0));
    ours.at("N.Y").at(0, 0) = 0.0f;
    ours.at("N.Z").at(0, 0) = 1.0f;
    PlaneSet blender = normals("Normal.", 4, 4, DVec3(0, 0, 1));
    set_normal(blender, "Normal.", 0, 0, DVec3(0, -1, 0));
    EXPECT_NEAR(compare_images(ours, blender, mode(CompareMode::Normals)).at("angle_max_deg"), 0.0, 1e-4);
    CompareOptions raw = mode(CompareMode::Normals);
    raw.convert_blender_axes = false;
    EXPECT_NEAR(compare_images(ours, blender, raw).at("angle_mean_deg"), 90.0, 1e-4);
}

TEST(CompareNormals, test06_display_normal_map_is_decoded_and_exr_is_signed) {
    // A display normal map stores 0.5 + 0.5 n: n = (0.6, 0, 0.8) is (0.8, 0.5, 0.9).
    const PlaneSet map{{"R", Plane(4, 4, 0.8f)}, {"G", Plane(4, 4, 0.5f)}, {"B", Plane(4, 4, 0.9f)}};
    const PlaneSet nv = normals("Nv.", 4, 4, DVec3(0.6, 0.0, 0.8));
    const Metrics m = compare_detail::compare_named({nv, "ours.exr", false, nullptr, {}},
                                                    {map, "map.png", true, nullptr, {}}, mode(CompareMode::Normals),
                                                    false)
                          .metrics;
    EXPECT_NEAR(m.at("angle_max_deg"), 0.0, 1e-4);
    EXPECT_NEAR(m.at("component_mae"), 0.0, 1e-6);
    EXPECT_DOUBLE_EQ(m.at("pixels"), 16.0);
    // In an EXR (or in memory) R G B hold n itself: (0.6, -0.2, 0.77) against
    // (0.6, 0, 0.8) differs by (0, 0.2, 0.03): component MAE 0.23 / 3.
    const PlaneSet signed_map{{"R", Plane(4, 4, 0.6f)}, {"G", Plane(4, 4, -0.2f)}, {"B", Plane(4, 4, 0.77f)}};
    const Metrics s = compare_images(nv, signed_map, mode(CompareMode::Normals));
    EXPECT_NEAR(s.at("component_mae"), 0.23 / 3.0, 1e-6);
    const double expected = glm::degrees(std::acos(glm::dot(glm::normalize(DVec3(0.6, -0.2, 0.77)), DVec3(0.6, 0, 0.8))));
    EXPECT_NEAR(s.at("angle_mean_deg"), expected, 1e-3);
    EXPECT_TRUE(compare_detail::is_display_file("a/b.PNG"));
    EXPECT_FALSE(compare_detail::is_display_file("a/b.exr"));
}

TEST(CompareNormals, test07_world_against_camera_is_refused) {
    const std::string msg = message_of([] {
        compare_images(normals("N.", 2, 2, DVec3(0, 0, 1)), normals("Nv.", 2, 2, DVec3(0, 0, 1)),
                       mode(CompareMode::Normals));
    });
    EXPECT_NE(msg.find("world"), std::string::npos) << msg;
}

// ---- depth -----------------------------------------------------------------

TEST(CompareDepth, test01_relative_error_on_interior_pixels) {
    // 5x5, reference depth 10 everywhere. Ours 10.01 (1e-3) on the left two
    // columns, 10 on the rest, 9.99 at (4, 4): 10 + 1 pixels off by 1e-3;
    // mean 11e-3 / 25, max 1e-3.
    PlaneSet ours{{"Z", Plane(5, 5, 10.0f)}}, ref{{"Depth.V", Plane(5, 5, 10.0f)}};
    for (int y = 0; y < 5; ++y) ours.at("Z").at(0, y) = ours.at("Z").at(1, y) = 10.01f;
    ours.at("Z").at(4, 4) = 9.99f;
    const Metrics m = compare_images(ours, ref, mode(CompareMode::Depth));
    EXPECT_NEAR(m.at("rel_error_mean"), 11e-3 / 25.0, 1e-7);
    EXPECT_NEAR(m.at("rel_error_max"), 1e-3, 1e-6);
    EXPECT_DOUBLE_EQ(m.at("pixels"), 25.0);
}

TEST(CompareDepth, test02_background_of_either_renderer_is_not_a_surface) {
    // toonkit's background is +inf, Cycles' 1e10. A background pixel at the
    // corner (0, 0) in ours and at (4, 4) in the reference: each removes
    // itself and its two in-frame neighbours: 25 - 6 = 19.
    PlaneSet ours{{"Z", Plane(5, 5, 3.0f)}}, ref{{"Depth.V", Plane(5, 5, 3.0f)}};
    ours.at("Z").at(0, 0) = std::numeric_limits<float>::infinity();
    ref.at("Depth.V").at(4, 4) = 1e10f;
    const Metrics m = compare_images(ours, ref, mode(CompareMode::Depth));
    EXPECT_DOUBLE_EQ(m.at("pixels"), 19.0);
    EXPECT_DOUBLE_EQ(m.at("rel_error_max"), 0.0);
}

// ---- identical images ------------------------------------------------------

TEST(CompareIdentical, test01_perfect_scores_in_every_mode) {
    PlaneSet img = solid_levels(9, 7, 200);  // light: no line but column 4
    img["N.X"] = Plane(9, 7, 0.0f);
    img["N.Y"] = Plane(9, 7, 0.6f);
    img["N.Z"] = Plane(9, 7, 0.8f);
    img["Z"] = Plane(9, 7, 4.5f);
    for (int y = 0; y < 7; ++y) set_levels(img, 4, y, 0);
    const Metrics fill = compare_images(img, img, mode(CompareMode::Fill));
    EXPECT_DOUBLE_EQ(fill.at("mae_8bit"), 0.0);
    EXPECT_DOUBLE_EQ(fill.at("band_disagreement"), 0.0);
    EXPECT_DOUBLE_EQ(fill.at("coverage_iou"), 1.0);
    const Metrics lines = compare_images(img, img, mode(CompareMode::Lines));
    EXPECT_DOUBLE_EQ(lines.at("f1"), 1.0);
    EXPECT_DOUBLE_EQ(lines.at("chamfer_px"), 0.0);
    EXPECT_DOUBLE_EQ(lines.at("our_line_pixels"), 7.0);
    const Metrics n = compare_images(img, img, mode(CompareMode::Normals));
    EXPECT_DOUBLE_EQ(n.at("angle_mean_deg"), 0.0);
    EXPECT_DOUBLE_EQ(n.at("angle_p99_deg"), 0.0);
    const Metrics z = compare_images(img, img, mode(CompareMode::Depth));
    EXPECT_DOUBLE_EQ(z.at("rel_error_mean"), 0.0);
    EXPECT_DOUBLE_EQ(z.at("rel_error_max"), 0.0);
}

// ---- messages --------------------------------------------------------------

TEST(CompareErrors, test01_sizes_and_channels_name_the_image) {
    const std::string sizes = message_of(
        [] { compare_images(solid_levels(4, 3, 0), solid_levels(3, 4, 0), mode(CompareMode::Fill)); });
    EXPECT_NE(sizes.find("ours"), std::string::npos) << sizes;
    EXPECT_NE(sizes.find("4x3"), std::string::npos) << sizes;
    EXPECT_NE(sizes.find("3x4"), std::string::npos) << sizes;
    const std::string depth = message_of(
        [] { compare_images(solid_levels(2, 2, 0), PlaneSet{{"Z", Plane(2, 2, 1.0f)}}, mode(CompareMode::Depth)); });
    EXPECT_NE(depth.find("ours: no depth channel"), std::string::npos) << depth;
    EXPECT_NE(depth.find("R"), std::string::npos) << depth;  // lists what it found
    const std::string nothing = message_of([] {
        PlaneSet bg{{"Z", Plane(3, 3, std::numeric_limits<float>::infinity())}};
        compare_images(bg, bg, mode(CompareMode::Depth));
    });
    EXPECT_NE(nothing.find("nothing to compare"), std::string::npos) << nothing;
    EXPECT_NE(message_of([] { parse_compare_mode("colour"); }).find("colour"), std::string::npos);
}

TEST(CompareErrors, test02_a_channel_of_another_size_is_named_not_read_past) {
    // Issue 22: the metrics indexed every plane with the first one's size.
    for (const CompareMode m : {CompareMode::Fill, CompareMode::Lines, CompareMode::Normals, CompareMode::Depth}) {
        PlaneSet odd = solid_levels(4, 4, 0);
        odd["G"] = Plane(2, 2, 0.0f);
        const std::string ours = message_of([&] { compare_images(odd, solid_levels(4, 4, 0), mode(m)); });
        EXPECT_NE(ours.find("ours: channel 'G' is 2x2 but 'A' is 4x4: the channels of one image must have one size"),
                  std::string::npos)
            << ours;
        const std::string reference = message_of([&] { compare_images(solid_levels(4, 4, 0), odd, mode(m)); });
        EXPECT_NE(reference.find("channel 'G' is 2x2"), std::string::npos) << reference;
    }
}

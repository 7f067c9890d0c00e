// test_temporal.cpp: the temporal comparison (toonkit/compare.h, temporal.cpp)
// on hand-made pairs of frames whose flicker is counted by hand in the
// comments: lines carried by the motion vectors, disoccluded pixels left out,
// off-surface line pixels moving with their surface, bands that change with
// and without their input crossing a step, and the messages.
#include "toonkit/compare.h"
#include "toonkit/error.h"

#include "tests/cpp/support/test_util.h"

#include <gtest/gtest.h>

using namespace toonkit;
using toonkit::test_support::error_of;

namespace {

constexpr int kW = 40, kH = 20;

// AOVs of a frame: everything covered at depth 1 and moving `dx` pixels to
// the right a frame (steady: the previous frame was dx to the left), in
// Blender's Vector convention (X, Y = p(t - 1) - p(t); Z, W = p(t) - p(t + 1)).
PlaneSet moving(float dx) {
    PlaneSet s;
    s.emplace("A", Plane(kW, kH, 1.0f));
    s.emplace("Z", Plane(kW, kH, 1.0f));
    s.emplace("motion.X", Plane(kW, kH, -dx));
    s.emplace("motion.Y", Plane(kW, kH, 0.0f));
    s.emplace("motion.Z", Plane(kW, kH, -dx));
    s.emplace("motion.W", Plane(kW, kH, 0.0f));
    return s;
}

// Black line art on white: a vertical line at column x over rows [y0, y1).
PlaneSet line_at(int x, int y0 = 0, int y1 = kH) {
    PlaneSet s;
    for (const char* c : {"R", "G", "B", "A"}) s.emplace(c, Plane(kW, kH, 1.0f));
    for (int y = y0; y < y1; ++y)
        for (const char* c : {"R", "G", "B"}) s.at(c).at(x, y) = 0.0f;
    return s;
}

TemporalPair pair_of(const PlaneSet& image, const PlaneSet& next_image, const PlaneSet& aovs, const PlaneSet& next_aovs,
                     const TemporalOptions& options = {}) {
    return temporal_pair(1, {&image, "t.png", &aovs, "t.exr"}, {&next_image, "next.png", &next_aovs, "next.exr"},
                         options);
}

}  // namespace

TEST(Temporal, test01_a_line_that_follows_its_surface_does_not_flicker) {
    const PlaneSet aovs = moving(2.0f);
    const TemporalPair p = pair_of(line_at(10), line_at(12), aovs, aovs);
    EXPECT_EQ(p.lines, size_t(kH));
    EXPECT_EQ(p.lines_next, size_t(kH));
    EXPECT_EQ(p.vanished, 0.0);
    EXPECT_EQ(p.appeared, 0.0);
    EXPECT_EQ(p.line_flicker, 0.0);
    // One pixel off is within the 1 px tolerance; two are not.
    EXPECT_EQ(pair_of(line_at(10), line_at(13), aovs, aovs).line_flicker, 0.0);
    EXPECT_EQ(pair_of(line_at(10), line_at(14), aovs, aovs).line_flicker, 1.0);
}

TEST(Temporal, test02_half_a_line_vanishing_is_half_of_it_and_none_of_what_is_left) {
    const PlaneSet aovs = moving(0.0f);
    // Frame t: rows 0-19; frame t + 1: rows 0-9. Ten of t's 20 pixels land
    // where t + 1 has none within 1 px... but row 10 lands 1 px from row 9:
    // rows 11-19 vanish (9 of 20); every pixel of t + 1 has one of t.
    const TemporalPair p = pair_of(line_at(10), line_at(10, 0, 10), aovs, aovs);
    EXPECT_DOUBLE_EQ(p.vanished, 9.0 / 20.0);
    EXPECT_EQ(p.appeared, 0.0);
    EXPECT_DOUBLE_EQ(p.line_flicker, 9.0 / 30.0);
    // Kp = 0 of flicker: a frame with no line at all against one with a line.
    const TemporalPair none = pair_of(line_at(10, 0, 0), line_at(10), aovs, aovs);
    EXPECT_EQ(none.lines, 0u);
    EXPECT_EQ(none.appeared, 1.0);
}

TEST(Temporal, test03_disoccluded_pixels_are_left_out) {
    PlaneSet now = moving(2.0f), next = moving(2.0f);
    // In frame t + 1 the columns 11-13 show another surface that does not
    // lead back to t: its backward vector says it came from 10 px away.
    for (int y = 0; y < kH; ++y)
        for (int x = 11; x <= 13; ++x) next.at("motion.X").at(x, y) = 10.0f;
    // t's line at 10 would land at 12, on that surface: not tracked.
    const TemporalPair p = pair_of(line_at(10), line_at(30), now, next);
    EXPECT_EQ(p.lines, 0u);
    EXPECT_EQ(p.vanished, 0.0);
    EXPECT_EQ(p.lines_next, size_t(kH));  // t + 1's line at 30 came from 28, tracked
    EXPECT_EQ(p.appeared, 1.0);
}

TEST(Temporal, test04_a_line_pixel_off_the_surface_moves_with_the_nearest_one) {
    // The surface ends at column 10 (a silhouette); the line is drawn on
    // column 11, just outside, in both frames; the surface moves 2 px.
    PlaneSet now = moving(2.0f), next = moving(2.0f);
    for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) {
            if (x > 10) now.at("A").at(x, y) = 0.0f, now.at("Z").at(x, y) = 1e30f;
            if (x > 12) next.at("A").at(x, y) = 0.0f, next.at("Z").at(x, y) = 1e30f;
        }
    const TemporalPair p = pair_of(line_at(11), line_at(13), now, next);
    EXPECT_EQ(p.lines, size_t(kH));
    EXPECT_EQ(p.line_flicker, 0.0);
    // Two columns out there is no surface to follow: not tracked.
    EXPECT_EQ(pair_of(line_at(12), line_at(14), now, next).lines, 0u);
}

TEST(Temporal, test05_bands_flicker_only_when_their_input_stays_in_its_step) {
    TemporalOptions options;
    options.measure = TemporalMeasure::Bands;
    options.ramp = {{0.0, 0.3}, {0.35, 0.6}, {0.75, 1.0}};
    auto fill = [](float shade) {
        PlaneSet s;
        for (const char* c : {"R", "G", "B"}) s.emplace(c, Plane(kW, kH, 0.5f * shade));
        s.emplace("A", Plane(kW, kH, 1.0f));
        return s;
    };
    auto aovs_with = [](float n_dot_l) {
        PlaneSet s = moving(0.0f);
        for (const char* c : {"albedo.R", "albedo.G", "albedo.B"}) s.emplace(c, Plane(kW, kH, 0.5f));
        s.emplace("NdotL", Plane(kW, kH, n_dot_l));
        return s;
    };
    // Everything is covered: no coverage edge to leave out, every pixel counts.
    const size_t interior = size_t(kW) * size_t(kH);
    // Input 0.5 in both frames (band 1): shown 0.6 then 0.6, then 0.3.
    TemporalPair same = pair_of(fill(0.6f), fill(0.6f), aovs_with(0.5f), aovs_with(0.5f), options);
    EXPECT_EQ(same.band_points, interior);
    EXPECT_EQ(same.band_flicker, 0.0);
    TemporalPair flicker = pair_of(fill(0.6f), fill(0.3f), aovs_with(0.5f), aovs_with(0.5f), options);
    EXPECT_EQ(flicker.band_flicker, 1.0);
    // N.L exactly on a step (0.35 is band 1) and below it: the input crossed,
    // so the band's change is not flicker and the points are not counted.
    TemporalPair crossed = pair_of(fill(0.6f), fill(0.3f), aovs_with(0.35f), aovs_with(0.3499f), options);
    EXPECT_EQ(crossed.band_points, 0u);
    // The highlight (white over a grey albedo) is not a band.
    TemporalPair highlight = pair_of(fill(0.6f), fill(2.0f), aovs_with(0.5f), aovs_with(0.5f), options);
    EXPECT_EQ(highlight.band_points, 0u);
}

TEST(Temporal, test06_messages_name_the_file_and_what_is_missing) {
    PlaneSet aovs = moving(0.0f);
    aovs.erase("motion.Z");
    EXPECT_EQ(error_of([&] { pair_of(line_at(1), line_at(1), aovs, moving(0.0f)); }),
              "t.exr: no channel motion.Z (temporal mode reads the motion AOV (toonkit render --frames ... --aovs); "
              "channels found: A Z motion.W motion.X motion.Y)");
    TemporalOptions bands;
    bands.measure = TemporalMeasure::Bands;
    EXPECT_EQ(error_of([&] { pair_of(line_at(1), line_at(1), moving(0.0f), moving(0.0f), bands); }),
              "temporal bands: needs the toon ramp's steps");
    EXPECT_EQ(error_of([&] { temporal_coherence("a_####.png", "a_####.exr", {3}, {}); }),
              "a_####.png: a temporal comparison needs at least two frames");
}

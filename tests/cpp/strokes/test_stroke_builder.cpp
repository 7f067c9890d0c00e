// The stroke builder (toonkit/stroke_builder.h): each step against a
// hand-computed result.
#include "toonkit/scene.h"
#include "toonkit/stroke_builder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace toonkit {
namespace {

// A straight horizontal line from (x0, 10) to (x1, 10), cut into `cuts` segments.
Polyline straight(float x0, float x1, int cuts = 1, const std::string& kind = "silhouette") {
    Polyline l;
    l.kind = kind;
    for (int i = 0; i <= cuts; ++i) l.points.push_back(Vec2(x0 + (x1 - x0) * float(i) / float(cuts), 10.0f));
    return l;
}

LineSet styled(float width = 4.0f) {
    LineSet set;
    set.style.width = width;
    return set;
}

StrokeModifier modifier(StrokeModifier::Channel channel, StrokeModifier::Input input,
                        std::vector<std::pair<float, float>> curve, float lo = 0.0f, float hi = 1.0f) {
    StrokeModifier m;
    m.channel = channel;
    m.input = input;
    m.curve = std::move(curve);
    m.range_min = lo;
    m.range_max = hi;
    return m;
}

StrokeFrame frame_of(int height = 480, int ssaa = 1) {
    StrokeFrame f;
    f.output_height = height;
    f.ssaa = ssaa;
    return f;
}

TEST(StrokeBuilder, CurveValueIsPiecewiseLinearAndConstantBeyondItsEnds) {
    const std::vector<std::pair<float, float>> c{{0.2f, 1.0f}, {0.6f, 3.0f}};
    EXPECT_FLOAT_EQ(curve_value(c, 0.0f), 1.0f);
    EXPECT_FLOAT_EQ(curve_value(c, 0.2f), 1.0f);
    EXPECT_FLOAT_EQ(curve_value(c, 0.4f), 2.0f);
    EXPECT_FLOAT_EQ(curve_value(c, 0.6f), 3.0f);
    EXPECT_FLOAT_EQ(curve_value(c, 1.0f), 3.0f);
    EXPECT_FLOAT_EQ(curve_value({{0.5f, 0.7f}}, 0.9f), 0.7f);  // one point: a constant
}

TEST(StrokeBuilder, PlainSetGivesThePolylinesAsTheyAre) {
    LineSet set = styled(2.0f);
    set.style.color = Vec3(0.2f, 0.3f, 0.4f);
    const Polyline l = straight(0, 50, 3);
    const LineSetStrokes out = build_line_set(set, {l}, frame_of(480, 2));
    ASSERT_EQ(out.strokes.size(), 1u);
    EXPECT_EQ(out.strokes[0].points, l.points);
    for (float w : out.strokes[0].width) EXPECT_EQ(w, 4.0f);  // 2 px at ssaa 2
    for (const Vec3& c : out.strokes[0].color) EXPECT_EQ(c, set.style.color);
    EXPECT_EQ(out.strokes[0].kind, "silhouette");
    EXPECT_EQ(out.mask_width, 4.0f);
}

TEST(StrokeBuilder, WidthInImageHeights) {
    LineSet set = styled(0.01f);
    set.style.unit = LineStyle::Unit::HeightFraction;
    const LineSetStrokes out = build_line_set(set, {straight(0, 10)}, frame_of(500, 2));
    EXPECT_FLOAT_EQ(out.strokes.at(0).width.at(0), 10.0f);  // 0.01 * 500 * 2
}

TEST(StrokeBuilder, TaperAlongTheStroke) {
    // A 100 px line resampled every 2 px; width 4 times the curve
    // 0.25 -> 1 -> 0.25: at x = 25, t = 0.25, the factor is 0.625.
    LineSet set = styled(4.0f);
    set.style.modifiers = {modifier(StrokeModifier::Channel::Thickness, StrokeModifier::Input::Along,
                                    {{0.0f, 0.25f}, {0.5f, 1.0f}, {1.0f, 0.25f}})};
    const LineSetStrokes out = build_line_set(set, {straight(0, 100)}, frame_of());
    ASSERT_EQ(out.strokes.size(), 1u);
    const Stroke& s = out.strokes[0];
    ASSERT_EQ(s.points.size(), 51u);
    for (size_t i = 0; i < s.points.size(); ++i) {
        const float t = s.points[i].x / 100.0f;
        const float factor = t < 0.5f ? 0.25f + 1.5f * t : 1.0f - 1.5f * (t - 0.5f);
        EXPECT_NEAR(s.width[i], 4.0f * factor, 1e-5f) << i;
    }
    EXPECT_NEAR(s.width[0], 1.0f, 1e-6f);
    EXPECT_NEAR(s.width[25], 4.0f, 1e-6f);
    EXPECT_NEAR(s.width[12], 2.44f, 1e-5f);  // x = 24: 4 * (0.25 + 1.5 * 0.24)
}

TEST(StrokeBuilder, DistanceFromCameraThicknessAndColour) {
    // Points at distances 5 .. 15 from the camera; range [5, 15]; thickness
    // 1 -> 0.2 and colour black -> white: at distance 10, 0.6 and grey 0.5.
    Polyline l = straight(0, 100, 2);
    l.view = {Vec3(0, 0, -5), Vec3(0, 0, -10), Vec3(0, 0, -15)};
    LineSet set = styled(5.0f);
    set.style.sampling = 1000.0f;  // keep the three points
    StrokeModifier colour;
    colour.channel = StrokeModifier::Channel::Color;
    colour.input = StrokeModifier::Input::Distance;
    colour.blend = StrokeModifier::Blend::Replace;
    colour.range_min = 5.0f;
    colour.range_max = 15.0f;
    colour.colors = {{0.0f, Vec3(0.0f)}, {1.0f, Vec3(1.0f)}};
    set.style.modifiers = {modifier(StrokeModifier::Channel::Thickness, StrokeModifier::Input::Distance,
                                    {{0.0f, 1.0f}, {1.0f, 0.2f}}, 5.0f, 15.0f),
                           colour};
    const Stroke s = build_line_set(set, {l}, frame_of()).strokes.at(0);
    ASSERT_EQ(s.points.size(), 3u);
    EXPECT_FLOAT_EQ(s.width[0], 5.0f);
    EXPECT_FLOAT_EQ(s.width[1], 3.0f);
    EXPECT_FLOAT_EQ(s.width[2], 1.0f);
    EXPECT_FLOAT_EQ(s.color[1].x, 0.5f);
    EXPECT_FLOAT_EQ(s.color[2].y, 1.0f);
}

TEST(StrokeBuilder, ImageSpaceLinesKeepTheirValuesUnderThreeDModifiers) {
    LineSet set = styled(3.0f);
    set.style.modifiers = {modifier(StrokeModifier::Channel::Thickness, StrokeModifier::Input::Distance,
                                    {{0.0f, 0.1f}, {1.0f, 0.1f}}, 1.0f, 2.0f)};
    const Stroke s = build_line_set(set, {straight(0, 10, 1, "sobel:Nv")}, frame_of()).strokes.at(0);
    for (float w : s.width) EXPECT_EQ(w, 3.0f);
}

TEST(StrokeBuilder, CreaseAngleAndInfluence) {
    // Angle 90 in [60, 180]: t = 0.25, curve 0 -> 2 gives 0.5; influence
    // 0.5 mixes it half with the width before: 4 * (1 + 0.5) / 2 = 3.
    Polyline l = straight(0, 10, 1, "crease");
    l.angle = {90.0f, 90.0f};
    LineSet set = styled(4.0f);
    StrokeModifier m = modifier(StrokeModifier::Channel::Thickness, StrokeModifier::Input::CreaseAngle,
                                {{0.0f, 0.0f}, {1.0f, 2.0f}}, 60.0f, 180.0f);
    m.influence = 0.5f;
    set.style.modifiers = {m};
    const Stroke s = build_line_set(set, {l}, frame_of()).strokes.at(0);
    for (float w : s.width) EXPECT_FLOAT_EQ(w, 3.0f);
    // NaN (a border's "no angle") keeps the value.
    l.angle = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::quiet_NaN()};
    const Stroke b = build_line_set(set, {l}, frame_of()).strokes.at(0);
    for (float w : b.width) EXPECT_FLOAT_EQ(w, 4.0f);
}

// Half of a regular n-gon of radius R in camera space (drawn at radius 50 px),
// its points' radii scaled alternately by 1 - wobble and 1 + wobble; and the
// curvature each point of its stroke gets (alpha by curvature over [0, 1]
// with the identity curve is the curvature).
std::vector<float> half_polygon_curvatures(int n, float R, float wobble) {
    const float theta = 2.0f * float(M_PI) / float(n);
    Polyline l;
    l.kind = "silhouette";
    for (int i = 0; i <= n / 2; ++i) {
        const float r = R * (i % 2 ? 1.0f + wobble : 1.0f - wobble), a = theta * float(i);
        l.view.push_back(Vec3(r * std::cos(a), r * std::sin(a), -10.0f));
        l.points.push_back(Vec2(100.0f + 50.0f * std::cos(a), 100.0f + 50.0f * std::sin(a)));
    }
    LineSet set = styled(2.0f);
    set.style.sampling = 1000.0f;
    set.style.modifiers = {modifier(StrokeModifier::Channel::Alpha, StrokeModifier::Input::Curvature,
                                    {{0.0f, 0.0f}, {1.0f, 1.0f}}, 0.0f, 1.0f)};
    return build_line_set(set, {l}, frame_of()).strokes.at(0).alpha;
}

TEST(StrokeBuilder, CurvatureOfACircle) {
    // A regular 24-gon of radius 2, half of it, theta = 2 pi / 24 apart.
    // Smoothed once by [1, 2, 1] / 4, its inner points lie on a circle of
    // radius s R, s = (1 + cos theta) / 2; a point with three such segments on
    // each side turns by 3 theta between the chords to them, each 2 s R
    // sin(3 theta / 2) long, so its curvature is 3 theta / (2 s R sin(3 theta /
    // 2)), within 5% of 1 / R.
    const int n = 24;
    const float R = 2.0f, theta = 2.0f * float(M_PI) / float(n);
    const std::vector<float> k = half_polygon_curvatures(n, R, 0.0f);
    const float shrink = 0.5f * (1.0f + std::cos(theta));
    const float expected = 3.0f * theta / (2.0f * shrink * R * std::sin(1.5f * theta));
    for (size_t i = 4; i + 4 < k.size(); ++i) EXPECT_NEAR(k[i], expected, 1e-4f) << i;
    // Near the ends the window is cut short and the end points are not
    // smoothed: 0.906 / R at the first two and last two points.
    for (size_t i = 0; i < k.size(); ++i) EXPECT_NEAR(k[i], 1.0f / R, 0.1f / R) << i;
}

TEST(StrokeBuilder, CurvatureOfAZigzagFollowsTheCircleNotTheZigzag) {
    // The circle of radius 2 again (48-gon), its points pushed alternately 2%
    // in and out along the radius, as a silhouette on a mesh zigzags about the
    // outline: the turn at a vertex is mostly the zigzag's (5.3 / R at the
    // median, taken vertex by vertex), but smoothed and over the window the
    // curvature stays within 5% of 1 / R away from the ends (where the window
    // is cut short).
    const float R = 2.0f;
    const std::vector<float> k = half_polygon_curvatures(48, R, 0.02f);
    for (size_t i = 4; i + 4 < k.size(); ++i) EXPECT_NEAR(k[i], 1.0f / R, 0.05f / R) << i;
}

TEST(StrokeBuilder, MaterialColour) {
    Scene scene;
    scene.materials.resize(2);
    scene.materials[1].base_color = Vec4(0.9f, 0.1f, 0.2f, 1.0f);
    Polyline l = straight(0, 10);
    l.material = 1;
    LineSet set = styled();
    StrokeModifier m;
    m.channel = StrokeModifier::Channel::Color;
    m.input = StrokeModifier::Input::Material;
    set.style.modifiers = {m};
    StrokeFrame f = frame_of();
    f.scene = &scene;
    const Stroke s = build_line_set(set, {l}, f).strokes.at(0);
    for (const Vec3& c : s.color) EXPECT_EQ(c, Vec3(0.9f, 0.1f, 0.2f));
}

TEST(StrokeBuilder, Dashes) {
    // 100 px, dash 10 gap 5: dashes [0, 10], [15, 25], ... [90, 100], seven.
    LineSet set = styled();
    set.style.dashes = {10.0f, 5.0f};
    set.style.cap = StrokeCap::Butt;
    const LineSetStrokes out = build_line_set(set, {straight(0, 100)}, frame_of());
    ASSERT_EQ(out.strokes.size(), 7u);
    for (size_t k = 0; k < 7; ++k) {
        EXPECT_NEAR(out.strokes[k].points.front().x, 15.0f * float(k), 1e-4f) << k;
        EXPECT_NEAR(out.strokes[k].points.back().x, std::min(15.0f * float(k) + 10.0f, 100.0f), 1e-4f) << k;
        EXPECT_EQ(out.strokes[k].cap, StrokeCap::Butt);
    }
    // In height units: 0.02 of 500 px = 10 px, the same dashes.
    set.style.unit = LineStyle::Unit::HeightFraction;
    set.style.width = 0.004f;
    set.style.dashes = {0.02f, 0.01f};
    EXPECT_EQ(build_line_set(set, {straight(0, 100)}, frame_of(500)).strokes.size(), 7u);
}

TEST(StrokeBuilder, ChainsWhereTwoEndsMeet) {
    // a: (0,10)-(10,10); b: (20,10)-(10,10) (reversed); c: (20,10)-(30,10).
    LineSet set = styled();
    set.style.cap = StrokeCap::Butt;  // not plain: chained
    Polyline a = straight(0, 10), b = straight(20, 10, 1, "crease"), c = straight(20, 30);
    const LineSetStrokes out = build_line_set(set, {a, b, c}, frame_of());
    ASSERT_EQ(out.strokes.size(), 1u);
    const std::vector<Vec2> expected{{0, 10}, {10, 10}, {20, 10}, {30, 10}};
    EXPECT_EQ(out.strokes[0].points, expected);
    // A third line at (10, 10): three ends meet, nothing is chained there.
    Polyline d;
    d.points = {Vec2(10, 10), Vec2(10, 30)};
    EXPECT_EQ(build_line_set(set, {a, b, d}, frame_of()).strokes.size(), 3u);
    // Different visibility is not chained.
    b.qi = 1;
    set.select.qi_max = 1;
    EXPECT_EQ(build_line_set(set, {a, b}, frame_of()).strokes.size(), 2u);
    // Off: as they come.
    set.style.chain = false;
    EXPECT_EQ(build_line_set(set, {a, straight(20, 10)}, frame_of()).strokes.size(), 2u);
}

TEST(StrokeBuilder, SplitsAtSharpAnglesAndLengths) {
    Polyline l;
    l.kind = "silhouette";
    l.points = {Vec2(0, 0), Vec2(10, 0), Vec2(10, 10)};  // a 90-degree turn
    LineSet set = styled();
    set.style.split_angle = 45.0f;
    EXPECT_EQ(build_line_set(set, {l}, frame_of()).strokes.size(), 2u);
    set.style.split_angle = 120.0f;
    EXPECT_EQ(build_line_set(set, {l}, frame_of()).strokes.size(), 1u);
    // 100 px at most 30: four pieces of 25.
    set.style.split_angle = 0.0f;
    set.style.split_length = 30.0f;
    const LineSetStrokes out = build_line_set(set, {straight(0, 100)}, frame_of());
    ASSERT_EQ(out.strokes.size(), 4u);
    for (size_t k = 0; k < 4; ++k) {
        EXPECT_NEAR(out.strokes[k].points.front().x, 25.0f * float(k), 1e-4f);
        EXPECT_NEAR(out.strokes[k].points.back().x, 25.0f * float(k + 1), 1e-4f);
    }
    // Shorter than min_length: dropped; exactly as long: kept.
    set.style.split_length = 0.0f;
    set.style.min_length = 20.0f;
    EXPECT_EQ(build_line_set(set, {straight(0, 19.5f), straight(0, 20.0f, 1, "crease")}, frame_of()).strokes.size(),
              1u);
}

TEST(StrokeBuilder, Selection) {
    Scene scene;
    scene.instances.resize(2);
    scene.instances[0].name = "Cube";
    scene.instances[1].name = "Plane";
    scene.materials.resize(2);
    scene.materials[0].name = "Red";
    scene.materials[1].name = "Blue";
    StrokeFrame f = frame_of();
    f.scene = &scene;
    f.detector_plugins = {"sobel", "silhouette"};
    Polyline sobel = straight(0, 10, 1, "sobel:Nv");
    sobel.detector = 0;
    Polyline sil = straight(0, 10, 1, "silhouette");
    sil.detector = 1;
    sil.instance = 0;
    sil.material = 1;
    Polyline hidden = sil;
    hidden.qi = 2;
    const std::vector<Polyline> lines{sobel, sil, hidden};
    auto count = [&](const LineSelection& s) {
        LineSet set;
        set.select = s;
        return build_line_set(set, lines, f).strokes.size();
    };
    LineSelection s;
    EXPECT_EQ(count(s), 2u);  // visible only by default
    s.edge_types = {"sobel"};
    EXPECT_EQ(count(s), 1u);  // by plugin name
    s.edge_types = {"sobel:Nv", "silhouette"};
    EXPECT_EQ(count(s), 2u);  // by source and kind
    s.edge_types.clear();
    s.qi_min = 1;
    s.qi_max = std::numeric_limits<int>::max();
    EXPECT_EQ(count(s), 1u);  // hidden
    s.qi_min = 0;
    s.qi_max = 1;
    EXPECT_EQ(count(s), 2u);  // qi 2 is beyond [0, 1]
    s.qi_max = 0;
    s.objects = {"Cube"};
    EXPECT_EQ(count(s), 1u);  // image-space lines have no object
    s.objects = {"Plane"};
    EXPECT_EQ(count(s), 0u);
    s.objects.clear();
    s.materials = {"Blue"};
    EXPECT_EQ(count(s), 1u);
    s.materials = {"Red"};
    EXPECT_EQ(count(s), 0u);
}

TEST(StrokeBuilder, EmptyAndDegenerateInput) {
    LineSet set = styled();
    set.style.dashes = {3.0f, 2.0f};
    set.style.modifiers = {modifier(StrokeModifier::Channel::Thickness, StrokeModifier::Input::Along,
                                    {{0.0f, 0.0f}, {1.0f, 1.0f}})};
    EXPECT_TRUE(build_line_set(set, {}, frame_of()).strokes.empty());
    // One point: a dot, kept whole, at t = 0 of the curve.
    Polyline dot;
    dot.points = {Vec2(5, 5)};
    const LineSetStrokes out = build_line_set(set, {dot}, frame_of());
    ASSERT_EQ(out.strokes.size(), 1u);
    EXPECT_EQ(out.strokes[0].points.size(), 1u);
    EXPECT_EQ(out.strokes[0].width[0], 0.0f);
}

}  // namespace
}  // namespace toonkit

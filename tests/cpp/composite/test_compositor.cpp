// The compositor (compositor.h) and the SVG writer (svg.h): line width that
// follows the image height, anti-aliased and hard lines, colour order, the
// stroke pieces' coverages (tapers, caps, joins, dots), paint, and how the
// pieces of a line set and the sets combine.
#include "toonkit/compositor.h"
#include "toonkit/error.h"
#include "toonkit/raster.h"
#include "toonkit/svg.h"

#include "composite/box_filter.h"
#include "composite/stroke_pieces.h"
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
using toonkit::test_support::make_stroke;
using toonkit::test_support::plain_set;

namespace {

// Sum of coverage down column x: the width a horizontal line looks.
double column_width(const Plane& p, int x) {
    double sum = 0;
    for (int y = 0; y < p.height(); ++y) sum += p.at(x, y);
    return sum;
}

double plane_sum(const Plane& p) {
    double sum = 0;
    for (size_t i = 0; i < p.size(); ++i) sum += p.data()[i];
    return sum;
}

// The coverage of one stroke piece at the pixel centre q, as the comment at
// the top of compositor.cpp states it, written out apart from the
// compositor's own code (the arithmetic in the same order, so that the two
// agree to the bit).
float reference_piece(const StrokePiece& s, Vec2 q) {
    const float thin_c = std::min(s.wa, 1.0f);
    if (s.capsule()) {  // the distance to the segment, as polylines always took it
        const Vec2 ab = s.b - s.a;
        const float len2 = glm::dot(ab, ab);
        const float t = len2 > 0.0f ? std::clamp(glm::dot(q - s.a, ab) / len2, 0.0f, 1.0f) : 0.0f;
        const float d = glm::length(q - (s.a + t * ab));
        return thin_c * std::clamp(std::max(s.wa, 1.0f) * 0.5f + 0.5f - d, 0.0f, 1.0f);
    }
    const Vec2 r = q - s.a;
    const float along = glm::dot(r, s.dir);
    const float perp = std::abs(s.dir.x * r.y - s.dir.y * r.x);
    const bool before = along < 0.0f, after = along > s.length;
    const float w = before ? s.wa : after ? s.wb : (s.length > 0.0f ? s.wa + (s.wb - s.wa) * (along / s.length) : s.wa);
    float d = perp;
    if (before && s.start.kind == StrokeEnd::Kind::Round) d = glm::length(r);
    if (after && s.end.kind == StrokeEnd::Kind::Round) d = glm::length(q - s.b);
    float f = 1.0f;
    const StrokeEnd* ends[2] = {&s.start, &s.end};
    const Vec2 points[2] = {s.a, s.b};
    const float beyond[2] = {-along, along - s.length}, widths[2] = {s.wa, s.wb};
    for (int k = 0; k < 2; ++k) {
        const StrokeEnd& e = *ends[k];
        if (e.kind == StrokeEnd::Kind::Flat) f *= std::clamp(0.5f - (beyond[k] - e.extension), 0.0f, 1.0f);
        if (e.kind != StrokeEnd::Kind::Join) continue;
        const Vec2 v = q - points[k];
        if (beyond[k] > 0.0f && glm::dot(v, e.half) > 0.0f) f = 0.0f;
        if (!e.straight)
            f *= std::clamp(0.5f - (glm::dot(v, e.cut) - e.cut_offset * std::max(widths[k], 1.0f) * 0.5f), 0.0f, 1.0f);
    }
    return std::min(w, 1.0f) * std::clamp(std::max(w, 1.0f) * 0.5f + 0.5f - d, 0.0f, 1.0f) * f;
}

// One line set's coverage and the paint each pixel takes, the plain way:
// masks combined into a plane, each mask pixel's disc scattered, each piece
// drawn over the whole image. The banded, parallel compositor must give
// these values to the bit.
struct SetReference {
    Plane cover;
    std::vector<Vec3> color;
    std::vector<float> alpha;
};

SetReference reference_set(const LineSetStrokes& set, int w, int h) {
    const bool aa = set.antialias;
    auto hard_or_soft = [&](float c) { return aa ? c : (c >= 0.5f ? 1.0f : 0.0f); };
    SetReference out{Plane(w, h, 0.0f), std::vector<Vec3>(size_t(w) * h, set.mask_color),
                     std::vector<float>(size_t(w) * h, set.mask_alpha)};
    const float width = std::max(set.mask_width, 0.0f);
    if (width > 0.0f) {
        const float thin = std::min(width, 1.0f);
        Plane combined(w, h, 0.0f);
        for (const Plane* m : set.masks)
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
                        const float weight = hard_or_soft(
                            thin * std::clamp(radius + 1.0f - std::hypot(float(dx), float(dy)), 0.0f, 1.0f));
                        const int sx = x + dx, sy = y + dy;
                        if (!(weight > 0.0f) || sx < 0 || sy < 0 || sx >= w || sy >= h) continue;
                        out.cover.at(sx, sy) = std::max(out.cover.at(sx, sy), m * weight);
                    }
            }
    }
    std::vector<StrokePiece> pieces;
    for (const Stroke& s : set.strokes) stroke_pieces(s, pieces);
    for (const StrokePiece& p : pieces) {
        if (!(std::max(p.wa, p.wb) > 0.0f)) continue;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float c = hard_or_soft(reference_piece(p, Vec2(float(x) + 0.5f, float(y) + 0.5f)));
                // The larger coverage wins, the later piece on a tie.
                if (c > 0.0f && c >= out.cover.at(x, y)) {
                    out.cover.at(x, y) = c;
                    out.color[size_t(y) * w + x] = p.color;
                    out.alpha[size_t(y) * w + x] = p.alpha;
                }
            }
    }
    return out;
}

// Every set's coverage combined by max (what one set of all their pieces
// would cover, paint aside).
Plane reference_coverage(const CompositeInput& in, int w, int h) {
    Plane out(w, h, 0.0f);
    if (in.line_sets)
        for (const LineSetStrokes& set : *in.line_sets) {
            const Plane c = reference_set(set, w, h).cover;
            for (size_t i = 0; i < out.size(); ++i) out.data()[i] = std::max(out.data()[i], c.data()[i]);
        }
    return out;
}

ImageRGBA reference_composite(const CompositeInput& in, int w, int h) {
    std::vector<SetReference> sets;
    if (in.line_sets)
        for (const LineSetStrokes& set : *in.line_sets) sets.push_back(reference_set(set, w, h));
    const Vec4 bg = in.background;
    ImageRGBA out(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const size_t i = size_t(y) * w + x;
            const float a = in.coverage ? std::clamp(in.coverage->at(x, y), 0.0f, 1.0f) : (in.fill ? 1.0f : 0.0f);
            const float* f = in.fill ? in.fill->pixel(x, y) : nullptr;
            const Vec3 fill = f ? Vec3(f[0], f[1], f[2]) : Vec3(0.0f);
            const Vec3 base = fill * a + Vec3(bg) * bg.w * (1.0f - a);
            const float base_alpha = a + bg.w * (1.0f - a);
            float l = 0.0f;
            Vec3 ink(0.0f);
            for (const SetReference& s : sets) {
                if (!(s.cover.data()[i] > 0.0f)) continue;
                const float k = s.cover.data()[i] * s.alpha[i];
                ink = s.color[i] * k + ink * (1.0f - k);
                l = k + l * (1.0f - k);
            }
            const Vec3 colour = ink + base * (1.0f - l);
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

// A fill of uniform random values in [0, 1).
ImageRGBA random_fill(std::mt19937& rng, int w, int h) {
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    ImageRGBA fill(w, h);
    for (size_t i = 0; i < size_t(w) * h * 4; ++i) fill.data()[i] = u01(rng);
    return fill;
}

// One set drawing `strokes` (and `masks` at the width `mask_width`).
std::vector<LineSetStrokes> one_set(std::vector<Stroke> strokes, std::vector<const Plane*> masks = {},
                                    float mask_width = 1.0f, bool antialias = true) {
    std::vector<LineSetStrokes> sets(1);
    sets[0].strokes = std::move(strokes);
    sets[0].masks = std::move(masks);
    sets[0].mask_width = mask_width;
    sets[0].antialias = antialias;
    return sets;
}

// The coverage of strokes alone on a w x h image.
Plane coverage_of(const std::vector<Stroke>& strokes, int w, int h, bool antialias = true) {
    return stroke_coverage(strokes, w, h, antialias);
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
        std::vector<Polyline> lines(1);
        lines[0].points = {Vec2(0.0f, 0.37f * height), Vec2(float(width), 0.37f * height)};
        const std::vector<LineSetStrokes> sets{plain_set(lines, w, style.color, style.antialias)};
        CompositeInput in;
        in.coverage = &fill_cov;
        in.line_sets = &sets;
        EXPECT_NEAR(column_width(line_coverage(in), width / 2), w, 1e-4) << height;
        // A one-pixel mask row, widened.
        Plane mask(width, height, 0.0f);
        for (int x = 0; x < width; ++x) mask.at(x, height / 2) = 1.0f;
        const std::vector<LineSetStrokes> masked_sets = one_set({}, {&mask}, w);
        CompositeInput masked;
        masked.coverage = &fill_cov;
        masked.line_sets = &masked_sets;
        EXPECT_NEAR(column_width(line_coverage(masked), width / 2), w, 1e-4) << height;
    }
}

TEST(Compositor, test02_hard_lines_are_zero_or_one) {
    Plane mask(20, 20, 0.0f);
    mask.at(10, 10) = 0.7f;
    const std::vector<LineSetStrokes> sets = one_set(
        {make_stroke({Vec2(2.3f, 3.1f), Vec2(17.6f, 15.2f)}, 3.0f),
         make_stroke({Vec2(2.0f, 17.0f), Vec2(9.3f, 12.2f), Vec2(15.0f, 18.5f)}, 3.5f, StrokeCap::Square,
                     StrokeJoin::Miter)},
        {&mask}, 3.0f, false);
    CompositeInput in;
    in.coverage = &mask;
    in.line_sets = &sets;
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
    std::vector<LineSetStrokes> sets = one_set({}, {&mask}, 1.0f);
    sets[0].mask_color = Vec3(1.0f, 0.0f, 0.0f);
    CompositeInput in;
    in.fill = &fill;
    in.coverage = &cov;
    in.line_sets = &sets;
    in.background = Vec4(0.0f, 0.0f, 1.0f, 1.0f);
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

// Checks composite() and line_coverage() of `in` against the plain forms,
// to the bit, on one thread and on several, and composited in place.
void expect_plain_form(const CompositeInput& in, const ImageRGBA& fill, int W, int H, const std::string& what) {
    const Plane ref_lines = reference_coverage(in, W, H);
    const ImageRGBA ref = reference_composite(in, W, H);
    for (int threads : {1, 2, 3}) {
        tbb::task_arena arena(threads);
        arena.execute([&] {
            if (in.line_sets && in.line_sets->size() == 1 && in.line_sets->front().strokes.empty() == false) {
                std::vector<Stroke> strokes = in.line_sets->front().strokes;
                if (in.line_sets->front().masks.empty()) {
                    const Plane got = stroke_coverage(strokes, W, H, in.line_sets->front().antialias);
                    EXPECT_TRUE(same_bits(got.data(), ref_lines.data(), ref_lines.size()))
                        << what << " stroke_coverage, threads " << threads;
                }
            }
            const ImageRGBA got = composite(in);
            EXPECT_TRUE(same_bits(got.data(), ref.data(), size_t(W) * H * 4)) << what << ", threads " << threads;
            if (in.fill) {  // in place over a copy of the fill
                ImageRGBA inplace(W, H);
                std::copy_n(fill.data(), size_t(W) * H * 4, inplace.data());
                CompositeInput own = in;
                own.fill = &inplace;
                composite(own, inplace);
                EXPECT_TRUE(same_bits(inplace.data(), ref.data(), size_t(W) * H * 4)) << "in place, " << what;
            }
        });
    }
}

TEST(Compositor, test05_bands_and_threads_give_the_plain_form_to_the_bit) {
    // An image of several bands (16 rows each) with sparse masks, a NaN, a
    // mask value above 1, polylines crossing bands, leaving the image and
    // with a non-finite point; every width model, hard and soft, with and
    // without fill or coverage; one thread and all of them. The plain line
    // style (one set, one colour, round, alpha 1) is the old polyline form:
    // its twin here is the capsule of the distance to the segment, the
    // compositor's formula before line sets, so this is also the old
    // equivalence to the bit.
    std::mt19937 rng(21);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    const int W = 77, H = 61;
    const ImageRGBA fill = random_fill(rng, W, H);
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
                LineStyle style;
                style.antialias = antialias;
                style.color = Vec3(0.2f, 0.5f, 0.9f);
                std::vector<LineSetStrokes> sets{plain_set(lines, width, style.color, style.antialias)};
                sets[0].masks = {&m1, nullptr, &m2};
                CompositeInput in;
                in.fill = inputs == 2 ? nullptr : &fill;
                in.coverage = inputs == 1 ? nullptr : &cover;
                in.line_sets = &sets;
                in.background = Vec4(0.9f, 0.8f, 0.3f, 0.4f);
                std::ostringstream what;
                what << "width " << width << " antialias " << antialias << " inputs " << inputs;
                expect_plain_form(in, fill, W, H, what.str());
                // The polylines' coverage alone, as the AOVs take it.
                sets[0].masks.clear();
                expect_plain_form(in, fill, W, H, what.str() + ", no masks");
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
    // Both forms of the colour: one set of one colour, and two sets of paint
    // varying along strokes.
    std::vector<LineSetStrokes> plain = one_set({}, {&mask}, 1.5f);
    std::vector<LineSetStrokes> painted = one_set({}, {&mask}, 1.5f);
    Stroke s = make_stroke({Vec2(3.0f, 4.0f), Vec2(60.0f, 50.0f), Vec2(70.0f, 5.0f)}, 3.0f);
    s.color = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
    s.alpha = {1.0f, 0.5f, 0.8f};
    painted.push_back(one_set({s})[0]);
    for (const auto* sets : {&plain, &painted}) {
        CompositeInput in;
        in.coverage = &cov;
        in.line_sets = sets;
        in.background = Vec4(0.2f, 0.3f, 0.4f, 1.0f);
        in.fill = &zeroed;
        const ImageRGBA expected = composite(in);
        in.fill = &fill;
        in.fill_tiles = &written;
        const ImageRGBA out = composite(in);
        EXPECT_TRUE(same_bits(out.data(), expected.data(), size_t(w) * h * 4));
        ImageRGBA own(w, h);
        std::copy_n(fill.data(), size_t(w) * h * 4, own.data());
        in.fill = &own;
        composite(in, own);  // in place, as the pipeline does
        EXPECT_TRUE(same_bits(own.data(), expected.data(), size_t(w) * h * 4));
        // A mask of the wrong size is refused.
        const std::vector<uint8_t> short_mask{1, 1};
        in.fill_tiles = &short_mask;
        EXPECT_THROW(composite(in), Error);
    }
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
            const std::vector<LineSetStrokes> sets = one_set({}, {&mask}, width, antialias);
            CompositeInput in;
            in.line_sets = &sets;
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

TEST(Compositor, test10_a_tapered_segment_is_as_wide_as_its_width_at_every_column) {
    // From (10, 20) to (30, 20), 2 px wide at the start and 6 at the end,
    // butt ends. The column of centre x is w(x) = 2 + 4 (x - 10) / 20 wide:
    // its profile across is a box-filtered edge at w/2 either side of the
    // axis, and a ramp one pixel wide sums over pixel centres to its
    // integral, so the column sums to w exactly.
    for (float scale : {1.0f, 0.2f}) {  // 0.2: 0.4 to 1.2 px, through the one-pixel floor
        Stroke s = make_stroke({Vec2(10.0f, 20.0f), Vec2(30.0f, 20.0f)}, 0.0f, StrokeCap::Butt);
        s.width = {2.0f * scale, 6.0f * scale};
        const Plane p = coverage_of({s}, 40, 40);
        for (int x = 11; x < 29; ++x) {
            const double w = scale * (2.0 + 4.0 * (x + 0.5 - 10.0) / 20.0);
            EXPECT_NEAR(column_width(p, x), w, 1e-5) << scale << " column " << x;
        }
        if (scale != 1.0f) continue;
        // Column 19 (centre 19.5): w = 3.9, half 1.95; the pixel centred 1.5
        // below the axis: 1.95 + 0.5 - 1.5.
        EXPECT_NEAR(p.at(19, 21), 0.95f, 1e-6);
        EXPECT_EQ(p.at(19, 20), 1.0f);
        EXPECT_EQ(p.at(19, 22), 0.0f);
        // Column 27 (centre 27.5): w = 5.5, half 2.75: 2.75 + 0.5 - 2.5.
        EXPECT_NEAR(p.at(27, 22), 0.75f, 1e-6);
    }
}

TEST(Compositor, test11_caps_butt_square_round_profile_across_the_end) {
    // A stroke 4 px wide from x = 10.2 along the row y = 20, read along the
    // row of centres y = 20.5 (0.5 from the axis: fully inside across).
    auto row = [](StrokeCap cap) {
        const Plane p = coverage_of({make_stroke({Vec2(10.2f, 20.0f), Vec2(30.0f, 20.0f)}, 4.0f, cap)}, 40, 40);
        std::vector<float> r;
        for (int x = 6; x < 12; ++x) r.push_back(p.at(x, 20));
        return r;
    };
    // Butt: the flat end at 10.2, an edge box-filtered across it: the centre
    // 10.5 is 0.3 inside (0.8), 9.5 is 0.7 outside (0).
    const std::vector<float> butt = row(StrokeCap::Butt);
    const float butt_expected[] = {0, 0, 0, 0, 0.8f, 1};
    // Square: the same 2 px (w/2) further out, at 8.2.
    const std::vector<float> square = row(StrokeCap::Square);
    const float square_expected[] = {0, 0, 0.8f, 1, 1, 1};
    // Round: the disc of radius 2 about (10.2, 20): 2.5 - distance.
    const std::vector<float> round = row(StrokeCap::Round);
    auto disc = [](float cx) { return std::clamp(2.5f - std::hypot(10.2f - cx, 0.5f), 0.0f, 1.0f); };
    for (int i = 0; i < 6; ++i) {
        EXPECT_NEAR(butt[size_t(i)], butt_expected[i], 1e-5) << "butt at " << 6 + i;
        EXPECT_NEAR(square[size_t(i)], square_expected[i], 1e-5) << "square at " << 6 + i;
        EXPECT_NEAR(round[size_t(i)], disc(6.5f + float(i)), 1e-6) << "round at " << 6 + i;
    }
    EXPECT_NEAR(round[2], 2.5f - std::sqrt(1.7f * 1.7f + 0.25f), 1e-6);  // 0.728 at centre 8.5
}

TEST(Compositor, test12_bevel_and_miter_at_a_right_angle_add_their_corner_pieces) {
    // An L 8 px wide: (10, 40) to (40, 40), then up to (40, 10), butt ends.
    // Away from the outer corner the three joins draw the same: the bars'
    // edges lie on whole pixels, every coverage there is 0 or 1. In the
    // corner's square [40, 44)^2 the bevel is the triangle (40,40) (40,44)
    // (44,40): the centre (40 + i + 0.5, 40 + j + 0.5) is (i + j - 3) / sqrt 2
    // past its edge, coverage 0.5 - that, and the sixteen sum to 8, the
    // triangle's area; the miter fills the square (16, its area); the round
    // join is the disc of radius 4 about (40, 40).
    auto draw = [](StrokeJoin join) {
        return coverage_of(
            {make_stroke({Vec2(10.0f, 40.0f), Vec2(40.0f, 40.0f), Vec2(40.0f, 10.0f)}, 8.0f, StrokeCap::Butt, join)},
            60, 60);
    };
    const Plane bevel = draw(StrokeJoin::Bevel), miter = draw(StrokeJoin::Miter), round = draw(StrokeJoin::Round);
    double bevel_sum = 0, miter_sum = 0, round_sum = 0, round_expected = 0;
    for (int y = 0; y < 60; ++y)
        for (int x = 0; x < 60; ++x) {
            const bool corner = x >= 40 && x < 44 && y >= 40 && y < 44;
            if (!corner) {
                EXPECT_EQ(bevel.at(x, y), miter.at(x, y)) << x << "," << y;
                EXPECT_EQ(bevel.at(x, y), round.at(x, y)) << x << "," << y;
                EXPECT_TRUE(bevel.at(x, y) == 0.0f || bevel.at(x, y) == 1.0f) << x << "," << y;
                continue;
            }
            const int i = x - 40, j = y - 40;
            EXPECT_NEAR(bevel.at(x, y), std::clamp(0.5 - (i + j - 3) / std::sqrt(2.0), 0.0, 1.0), 1e-6) << x << "," << y;
            EXPECT_EQ(miter.at(x, y), 1.0f) << x << "," << y;
            const double disc = std::clamp(4.5 - std::hypot(i + 0.5, j + 0.5), 0.0, 1.0);
            EXPECT_NEAR(round.at(x, y), disc, 1e-6) << x << "," << y;
            bevel_sum += bevel.at(x, y);
            miter_sum += miter.at(x, y);
            round_sum += round.at(x, y);
            round_expected += disc;
        }
    EXPECT_NEAR(bevel_sum, 8.0, 1e-5);
    EXPECT_NEAR(miter_sum, 16.0, 1e-5);
    EXPECT_NEAR(round_sum, round_expected, 1e-5);
    // The whole L: two 30 x 8 bars less their 4 x 4 overlap... plus the corner.
    EXPECT_NEAR(plane_sum(bevel), 30 * 8 + 30 * 8 - 16 + 8, 1e-3);
    EXPECT_NEAR(plane_sum(miter), 30 * 8 + 30 * 8 - 16 + 16, 1e-3);
}

TEST(Compositor, test13_a_miter_past_the_limit_is_the_bevel) {
    // Two segments 4 px wide meeting at an interior angle theta: SVG's miter
    // ratio 1 / sin(theta / 2) is 3.86 at 30 degrees (within kMiterLimit = 4)
    // and 4.13 at 28 (beyond: the bevel, to the bit). Drawn at sixteen
    // sub-pixel offsets of the join point.
    auto draw = [](double theta_deg, StrokeJoin join, Vec2 p) {
        const double turn = M_PI - theta_deg * M_PI / 180.0;
        const Vec2 q = p + 25.0f * Vec2(float(std::cos(turn)), float(-std::sin(turn)));
        return coverage_of({make_stroke({p - Vec2(25.0f, 0.0f), p, q}, 4.0f, StrokeCap::Butt, join)}, 60, 60);
    };
    double worst = 0.0;
    for (int k = 0; k < 16; ++k) {
        const Vec2 p(30.0f + 0.25f * float(k % 4), 40.0f + 0.25f * float(k / 4));
        for (double theta : {28.0, 30.0}) {
            const Plane bevel = draw(theta, StrokeJoin::Bevel, p), miter = draw(theta, StrokeJoin::Miter, p);
            const bool same = same_bits(bevel.data(), miter.data(), bevel.size());
            EXPECT_EQ(same, theta < 28.96) << theta;  // 1 / sin(theta / 2) = 4 at 28.955 degrees
            if (same) continue;
            // The miter adds the triangle between the outer corners and the
            // tip: the kite p A M B (h^2 tan(turn / 2)) less the bevel's
            // triangle (h^2 sin(turn) / 2), h = 2: 13.93 px^2 at 30 degrees.
            const double turn = M_PI - theta * M_PI / 180.0;
            const double area = 4.0 * (std::tan(turn / 2) - std::sin(turn) / 2);
            const double added = plane_sum(miter) - plane_sum(bevel);
            worst = std::max(worst, std::abs(added - area));
            // The sum over pixel centres of box-filtered edges is the area
            // for an edge alone; at a vertex of interior angle theta the two
            // edges' rims (each 0.5 out) overlap past the vertex over the
            // rhombus between the lines 0.5 out, of area 0.25 / sin(theta),
            // where their product adds ink the shape has not: that area
            // (0.5 px^2 at the tip's 30 degrees; the kite's other vertices
            // are obtuse) bounds the excess. Measured: 0.30 at worst over
            // the offsets (the message).
            const double bound = 0.25 / std::sin(theta * M_PI / 180.0);
            EXPECT_NEAR(added, area, bound) << "measured " << added << " against " << area << " at " << p.x << ","
                                            << p.y;
        }
    }
    std::printf("miter against bevel, worst |sum - area| over 16 offsets: %.4f px^2\n", worst);
}

TEST(Compositor, test14_a_dot_is_a_disc_a_square_or_nothing) {
    const Vec2 at(20.25f, 20.0f);
    const Plane round = coverage_of({make_stroke({at}, 4.0f, StrokeCap::Round)}, 40, 40);
    const Plane square = coverage_of({make_stroke({at}, 4.0f, StrokeCap::Square)}, 40, 40);
    const Plane butt = coverage_of({make_stroke({at}, 4.0f, StrokeCap::Butt)}, 40, 40);
    for (int y = 0; y < 40; ++y)
        for (int x = 0; x < 40; ++x) {
            const float cx = float(x) + 0.5f, cy = float(y) + 0.5f;
            EXPECT_NEAR(round.at(x, y), std::clamp(2.5f - std::hypot(cx - at.x, cy - at.y), 0.0f, 1.0f), 1e-6);
            // The square [18.25, 22.25] x [18, 22], box-filtered: rows 18..21
            // whole, columns 18 (0.75) 19..21 (1) 22 (0.25).
            const float across = y >= 18 && y < 22 ? 1.0f : 0.0f;
            const float along = x == 18 ? 0.75f : x == 22 ? 0.25f : (x > 18 && x < 22 ? 1.0f : 0.0f);
            EXPECT_NEAR(square.at(x, y), across * along, 1e-6) << x << "," << y;
            EXPECT_EQ(butt.at(x, y), 0.0f);
        }
    EXPECT_NEAR(plane_sum(square), 16.0, 1e-5);
}

// The straight colour and alpha of the strokes' sets over nothing.
ImageRGBA ink_of(const std::vector<LineSetStrokes>& sets, int w, int h) {
    Plane none(w, h, 0.0f);
    CompositeInput in;
    in.coverage = &none;
    in.line_sets = &sets;
    in.background = Vec4(0.0f);
    return composite(in);
}

TEST(Compositor, test15_each_segment_has_its_points_mean_paint) {
    // Red, green, blue points 10 px apart, round: segment 0 is (0.5, 0.5, 0),
    // segment 1 (0, 0.5, 0.5); alphas 1, 0, 0.6 give the segments 0.5 and 0.3.
    Stroke s = make_stroke({Vec2(10, 20), Vec2(20, 20), Vec2(30, 20)}, 4.0f);
    s.color = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
    s.alpha = {1.0f, 0.0f, 0.6f};
    const ImageRGBA out = ink_of(one_set({s}), 40, 40);
    auto expect = [&](int x, int y, Vec3 c, float a) {
        const float* p = out.pixel(x, y);
        EXPECT_NEAR(p[0], c.x, 1e-6) << x;
        EXPECT_NEAR(p[1], c.y, 1e-6) << x;
        EXPECT_NEAR(p[2], c.z, 1e-6) << x;
        EXPECT_NEAR(p[3], a, 1e-6) << x;
    };
    expect(14, 19, Vec3(0.5f, 0.5f, 0.0f), 0.5f);
    expect(25, 20, Vec3(0.0f, 0.5f, 0.5f), 0.3f);
    // Centre (19.5, 19.5): inside both capsules (coverage 1 from each), a
    // tie, which the later segment wins.
    expect(19, 19, Vec3(0.0f, 0.5f, 0.5f), 0.3f);
    // Centre (17.5, 19.5): 2.55 from the second segment, outside it.
    expect(17, 19, Vec3(0.5f, 0.5f, 0.0f), 0.5f);
}

TEST(Compositor, test16_a_set_is_one_shape_and_sets_go_over_each_other) {
    // Two strokes crossing at (20, 20), 4 px wide, alpha 0.5, red and blue.
    const Stroke across = make_stroke({Vec2(5, 20), Vec2(35, 20)}, 4.0f, StrokeCap::Round, StrokeJoin::Round,
                                      Vec3(1, 0, 0), 0.5f);
    const Stroke down = make_stroke({Vec2(20, 5), Vec2(20, 35)}, 4.0f, StrokeCap::Round, StrokeJoin::Round,
                                    Vec3(0, 0, 1), 0.5f);
    // One set: the union at 0.5, where they cross too (not 0.75); the later
    // stroke's paint on the tie.
    const ImageRGBA one = ink_of(one_set({across, down}), 40, 40);
    EXPECT_FLOAT_EQ(one.pixel(19, 19)[3], 0.5f);
    EXPECT_FLOAT_EQ(one.pixel(19, 19)[2], 1.0f);
    EXPECT_FLOAT_EQ(one.pixel(10, 19)[3], 0.5f);
    EXPECT_FLOAT_EQ(one.pixel(10, 19)[0], 1.0f);
    // Two sets, red first: blue over red where they cross, 0.5 + 0.5 (1 - 0.5)
    // = 0.75, premultiplied (0.25, 0, 0.5), straight (1/3, 0, 2/3).
    std::vector<LineSetStrokes> two = one_set({across});
    two.push_back(one_set({down})[0]);
    const ImageRGBA over = ink_of(two, 40, 40);
    EXPECT_FLOAT_EQ(over.pixel(19, 19)[3], 0.75f);
    EXPECT_NEAR(over.pixel(19, 19)[0], 1.0f / 3.0f, 1e-6);
    EXPECT_NEAR(over.pixel(19, 19)[1], 0.0f, 1e-6);
    EXPECT_NEAR(over.pixel(19, 19)[2], 2.0f / 3.0f, 1e-6);
    EXPECT_FLOAT_EQ(over.pixel(10, 19)[3], 0.5f);
    EXPECT_FLOAT_EQ(over.pixel(19, 10)[3], 0.5f);
}

TEST(Compositor, test17_styled_sets_by_bands_and_threads_give_the_plain_form_to_the_bit) {
    // Random strokes of every cap and join, tapering, with paint and alpha
    // per point, repeated points, a non-finite one, crossing bands and the
    // image's edges; three sets, one with masks of its own colour; hard and
    // soft; on one thread and several.
    std::mt19937 rng(26);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    const int W = 83, H = 67;
    const ImageRGBA fill = random_fill(rng, W, H);
    Plane cover(W, H), mask(W, H);
    for (size_t i = 0; i < cover.size(); ++i) {
        cover.data()[i] = u01(rng);
        if (rng() % 11 == 0) mask.data()[i] = u01(rng);
    }
    const StrokeCap caps[] = {StrokeCap::Butt, StrokeCap::Round, StrokeCap::Square};
    const StrokeJoin joins[] = {StrokeJoin::Round, StrokeJoin::Bevel, StrokeJoin::Miter};
    for (bool antialias : {true, false}) {
        std::vector<LineSetStrokes> sets(3);
        for (size_t k = 0; k < sets.size(); ++k) {
            sets[k].name = "set" + std::to_string(k);
            sets[k].antialias = antialias;
            for (int n = 0; n < 6; ++n) {
                Stroke s;
                const int points = 1 + int(rng() % 6);
                for (int i = 0; i < points; ++i) {
                    s.points.push_back(Vec2(u01(rng) * (W + 10) - 5, u01(rng) * (H + 10) - 5));
                    if (i == 2 && n == 1) s.points.back() = s.points[1];  // a repeated point
                    if (i == 3 && n == 2) s.points.back().x = NAN;
                    s.width.push_back(0.3f + u01(rng) * 7.0f);
                    s.color.push_back(Vec3(u01(rng), u01(rng), u01(rng)));
                    s.alpha.push_back(u01(rng));
                }
                s.cap = caps[rng() % 3];
                s.join = joins[rng() % 3];
                sets[k].strokes.push_back(s);
            }
        }
        sets[1].masks = {&mask};
        sets[1].mask_width = 2.5f;
        sets[1].mask_color = Vec3(0.3f, 0.6f, 0.1f);
        sets[1].mask_alpha = 0.7f;
        CompositeInput in;
        in.fill = &fill;
        in.coverage = &cover;
        in.line_sets = &sets;
        in.background = Vec4(0.1f, 0.2f, 0.3f, 0.5f);
        expect_plain_form(in, fill, W, H, std::string("styled, antialias ") + (antialias ? "on" : "off"));
        // One set alone, and its strokes' coverage.
        const std::vector<LineSetStrokes> first{sets[0]};
        in.line_sets = &first;
        expect_plain_form(in, fill, W, H, "first set");
    }
}

TEST(Svg, test01_polylines_written_with_style) {
    LineStyle style;
    std::vector<Polyline> lines(1);
    lines[0].points = {Vec2(1, 2), Vec2(3, 4), Vec2(5, 6)};
    lines[0].kind = "silhouette";
    const std::vector<LineSetStrokes> sets{plain_set(lines, 2.0f, style.color)};
    const std::string text = svg_text(sets, 640, 200);
    EXPECT_NE(text.find("viewBox=\"0 0 640 200\""), std::string::npos) << text;
    EXPECT_NE(text.find("<g id=\"lines\" data-line-set=\"lines\">"), std::string::npos) << text;
    EXPECT_NE(text.find("<polyline points=\"1,2 3,4 5,6\"/>"), std::string::npos) << text;
    EXPECT_NE(text.find("stroke-width=\"2\""), std::string::npos) << text;
    EXPECT_NE(text.find("stroke=\"#000000\""), std::string::npos) << text;
    EXPECT_EQ(text.find("<path"), std::string::npos) << text;
    const std::string path = std::string(TOONKIT_BINARY_DIR) + "/test_compositor_lines.svg";
    write_svg(path, sets, 640, 200);
    std::ifstream in(path);
    std::stringstream read;
    read << in.rdbuf();
    EXPECT_EQ(read.str(), text);
    std::remove(path.c_str());
}

TEST(Svg, test02_set_ids_are_xml_safe_and_unique_and_groups_keep_theirs) {
    Stroke s = make_stroke({Vec2(1, 2), Vec2(3, 4)}, 1.0f);
    s.kind = "silhouette";
    s.detector = 0;
    std::vector<LineSetStrokes> sets = one_set({s});
    sets[0].name = "ink & \"wash\"";
    sets.push_back(sets[0]);
    sets.push_back(one_set({s})[0]);
    sets.back().name = "3d";
    const std::string text = svg_text(sets, 10, 10);
    EXPECT_NE(text.find("<g id=\"ink____wash_\" data-line-set=\"ink &amp; &quot;wash&quot;\">"), std::string::npos)
        << text;
    EXPECT_NE(text.find("<g id=\"ink____wash_-2\""), std::string::npos) << text;
    EXPECT_NE(text.find("<g id=\"_3d\" data-line-set=\"3d\">"), std::string::npos) << text;
    EXPECT_NE(text.find("<g id=\"silhouette\" data-source=\"silhouette\" data-detector=\"0\""), std::string::npos);
    EXPECT_NE(text.find("<g id=\"ink____wash_-2-silhouette\" data-source=\"silhouette\""), std::string::npos) << text;
    EXPECT_NE(text.find("<g id=\"_3d-silhouette\" data-source=\"silhouette\""), std::string::npos) << text;
}

TEST(Svg, test03_styled_strokes_are_paths_and_alpha_is_the_sets) {
    // A tapered stroke: one filled path of its pieces, no polyline.
    Stroke taper = make_stroke({Vec2(1, 2), Vec2(30, 4), Vec2(50, 30)}, 2.0f, StrokeCap::Butt, StrokeJoin::Miter);
    taper.width = {1.0f, 3.0f, 5.0f};
    std::string text = svg_text(one_set({taper}), 64, 64);
    EXPECT_EQ(text.find("<polyline"), std::string::npos) << text;
    // Two trapezoids and the miter's two halves, one subpath each.
    EXPECT_EQ(std::count(text.begin(), text.end(), 'M'), 4) << text;
    EXPECT_NE(text.find("<path fill=\"#000000\" stroke=\"none\" d=\"M"), std::string::npos) << text;
    // One alpha over the set: group opacity. Varying: a mask.
    Stroke half = make_stroke({Vec2(1, 2), Vec2(30, 4)}, 2.0f, StrokeCap::Round, StrokeJoin::Round, Vec3(1), 0.5f);
    text = svg_text(one_set({half, half}), 64, 64);
    EXPECT_NE(text.find("data-line-set=\"\" opacity=\"0.5\""), std::string::npos) << text;
    EXPECT_EQ(text.find("<mask"), std::string::npos) << text;
    // Alphas 0.25, 0.25, 1: the segments 0.25 and 0.625, greys 64 and 159.
    Stroke fading = make_stroke({Vec2(1, 2), Vec2(30, 4), Vec2(40, 20)}, 2.0f);
    fading.alpha = {0.25f, 0.25f, 1.0f};
    text = svg_text(one_set({fading}), 64, 64);
    EXPECT_NE(text.find("<mask id=\"lines-alpha\""), std::string::npos) << text;
    EXPECT_NE(text.find("mask=\"url(#lines-alpha)\""), std::string::npos) << text;
    EXPECT_NE(text.find("<path fill=\"#404040\" stroke=\"#404040\" stroke-width=\"2\""), std::string::npos) << text;
    EXPECT_NE(text.find("<path fill=\"#9f9f9f\""), std::string::npos) << text;
    EXPECT_EQ(text.find("opacity"), std::string::npos) << text;
}

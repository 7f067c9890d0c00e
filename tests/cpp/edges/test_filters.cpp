// The edge kernels (filters.h): hand-computed values on small step images,
// the image's border and degenerate sizes, and the float kernels against a
// direct double-precision evaluation of the paper's formulas.
#include "toonkit/error.h"
#include "toonkit/filters.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

using namespace toonkit;

namespace {

Plane make_plane(int w, int h, const std::vector<float>& values) {
    Plane p(w, h);
    std::copy(values.begin(), values.end(), p.data());
    return p;
}

// 5x5, 0 in columns 0-1 and 1 in columns 2-4: a vertical unit step between
// columns 1 and 2.
Plane vertical_step() {
    Plane p(5, 5);
    for (int y = 0; y < 5; ++y)
        for (int x = 2; x < 5; ++x) p.at(x, y) = 1.0f;
    return p;
}

Plane transposed(const Plane& p) {
    Plane t(p.height(), p.width());
    for (int y = 0; y < p.height(); ++y)
        for (int x = 0; x < p.width(); ++x) t.at(y, x) = p.at(x, y);
    return t;
}

Rect full(const Plane& p) { return Rect{0, 0, p.width(), p.height()}; }

Plane run_sobel(const Plane& src, int size, GradientMagnitude m = GradientMagnitude::L1) {
    Plane out(src.width(), src.height(), -1.0f);
    sobel(src, full(src), size, m, out);
    return out;
}

Plane run_contour(const Plane& src, float kp) {
    Plane out(src.width(), src.height(), -1.0f);
    contour(src, full(src), kp, out);
    return out;
}

// The paper's formulas evaluated directly in double: full 2D kernels, reads
// clamped to the image. Also returns the sum of |terms| (the scale a float
// sum's rounding is relative to).
double clamped(const Plane& p, int x, int y) { return double(p.clamped(x, y)); }

void sobel_reference(const Plane& p, int x, int y, int size, bool l2, double& value, double& scale) {
    double gx = 0, gy = 0;
    scale = 0;
    if (size == 3) {
        const int kx[3][3] = {{1, 0, -1}, {2, 0, -2}, {1, 0, -1}};
        const int ky[3][3] = {{1, 2, 1}, {0, 0, 0}, {-1, -2, -1}};
        for (int j = 0; j < 3; ++j)
            for (int i = 0; i < 3; ++i) {
                const double v = clamped(p, x + i - 1, y + j - 1);
                gx += kx[j][i] * v;
                gy += ky[j][i] * v;
                scale += (std::abs(kx[j][i]) + std::abs(ky[j][i])) * std::abs(v);
            }
    } else {
        const int smooth[5] = {1, 4, 6, 4, 1}, deriv[5] = {1, 2, 0, -2, -1};
        for (int j = 0; j < 5; ++j)
            for (int i = 0; i < 5; ++i) {
                const double v = clamped(p, x + i - 2, y + j - 2);
                gx += smooth[j] * deriv[i] * v;
                gy += deriv[j] * smooth[i] * v;
                scale += (std::abs(smooth[j] * deriv[i]) + std::abs(deriv[j] * smooth[i])) * std::abs(v);
            }
        gx /= 12.0;
        gy /= 12.0;
        scale /= 12.0;
    }
    value = l2 ? std::sqrt(gx * gx + gy * gy) : std::abs(gx) + std::abs(gy);
}

double contour_g_reference(const Plane& p, int x, int y) {
    const double c = clamped(p, x, y);
    auto d = [&](int dx, int dy) { return std::abs(clamped(p, x + dx, y + dy) - c); };
    return 0.125 * (d(-1, -1) + 2 * d(0, -1) + d(1, -1) + 2 * d(-1, 0) + 2 * d(1, 0) + d(-1, 1) + 2 * d(0, 1) +
                    d(1, 1));
}

double contour_p_reference(const Plane& p, int x, int y, double kp) {
    double lo = INFINITY, hi = -INFINITY;
    for (int j = -1; j <= 1; ++j)
        for (int i = -1; i <= 1; ++i) {
            const int cx = std::clamp(x + i, 0, p.width() - 1), cy = std::clamp(y + j, 0, p.height() - 1);
            const double g = contour_g_reference(p, cx, cy);
            lo = std::min(lo, g);
            hi = std::max(hi, g);
        }
    const double q = (hi - lo) / kp;
    return std::min(q * q, 1.0);
}

Plane random_plane(int w, int h, std::mt19937& rng, float lo, float hi) {
    std::uniform_real_distribution<float> u(lo, hi);
    Plane p(w, h);
    for (size_t i = 0; i < p.size(); ++i) p.data()[i] = u(rng);
    return p;
}

}  // namespace

TEST(Filters, test01_sobel3_step_hand_computed) {
    // Column 1 sees 0 0 1 across: Gx = (1 + 2 + 1)*0 - (1 + 2 + 1)*1 = -4;
    // column 2 sees 0 1 1: also -4; columns 0, 3, 4 see no change. Gy = 0
    // everywhere (the rows are equal, and the clamped border repeats them).
    const Plane out = run_sobel(vertical_step(), 3);
    const float expected[5] = {0, 4, 4, 0, 0};
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 5; ++x) EXPECT_FLOAT_EQ(out.at(x, y), expected[x]) << x << "," << y;
    // The same step turned by 90 degrees gives the same response through Gy.
    const Plane turned = run_sobel(transposed(vertical_step()), 3);
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 5; ++x) EXPECT_FLOAT_EQ(turned.at(x, y), expected[y]) << x << "," << y;
}

TEST(Filters, test02_sobel5_step_hand_computed) {
    // gx = smooth(16 per column, rows equal) * [1 2 0 -2 -1] across / 12:
    // x=0 sees columns 0 0 0 0 1 (clamped) -> (0 - 16) + 2 (0 - 0) = -16 -> 4/3;
    // x=1 sees 0 0 0 1 1 -> (0 - 16) + 2 (0 - 16) = -48 -> 4;
    // x=2 sees 0 0 1 1 1 -> -48 -> 4; x=3 sees 0 1 1 1 1 -> -16 -> 4/3; x=4 none.
    const Plane out = run_sobel(vertical_step(), 5);
    const float expected[5] = {4.0f / 3.0f, 4, 4, 4.0f / 3.0f, 0};
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 5; ++x) EXPECT_FLOAT_EQ(out.at(x, y), expected[x]) << x << "," << y;
    EXPECT_FLOAT_EQ(expected[1], kSobelUnitStep);
}

TEST(Filters, test03_sobel_impulse_gives_the_kernel_coefficients) {
    // A single 1 at the centre of a 5x5 zero image: the response at offset
    // (dx, dy) from it is |kx| + |ky| of the paper's kernels at (-dx, -dy).
    Plane impulse(5, 5);
    impulse.at(2, 2) = 1.0f;
    const Plane out = run_sobel(impulse, 3);
    const float expected[3][3] = {{2, 2, 2}, {2, 0, 2}, {2, 2, 2}};  // 1+1 at corners, 2+0 at sides
    for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 3; ++i) EXPECT_FLOAT_EQ(out.at(1 + i, 1 + j), expected[j][i]);
    EXPECT_FLOAT_EQ(out.at(0, 0), 0.0f);
    // L2 at a corner: sqrt(1 + 1).
    const Plane l2 = run_sobel(impulse, 3, GradientMagnitude::L2);
    EXPECT_FLOAT_EQ(l2.at(1, 1), std::sqrt(2.0f));
    EXPECT_FLOAT_EQ(l2.at(1, 2), 2.0f);
}

TEST(Filters, test04_contour_step_hand_computed) {
    // g at column 1 (x = 0): C, E, H are 1: 0.125 (1 + 2 + 1) = 0.5; at
    // column 2 (x = 1): A, D, F are 0: 0.5 as well; elsewhere 0. p over the
    // 3x3 of g: columns 0-3 see a spread of 0.5, column 4 sees none.
    Plane g(5, 5, -1.0f);
    contour_gradient(vertical_step(), Rect{0, 0, 5, 5}, g);
    const float g_expected[5] = {0, 0.5f, 0.5f, 0, 0};
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 5; ++x) EXPECT_FLOAT_EQ(g.at(x, y), g_expected[x]);
    // kp = 1: p = 0.5^2 = 0.25; kp = 0.2 (the paper's): (0.5/0.2)^2 = 6.25 -> 1.
    const Plane p1 = run_contour(vertical_step(), 1.0f);
    const Plane p02 = run_contour(vertical_step(), 0.2f);
    const float p1_expected[5] = {0.25f, 0.25f, 0.25f, 0.25f, 0};
    const float p02_expected[5] = {1, 1, 1, 1, 0};
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 5; ++x) {
            EXPECT_FLOAT_EQ(p1.at(x, y), p1_expected[x]);
            EXPECT_FLOAT_EQ(p02.at(x, y), p02_expected[x]);
        }
    // kp = 0.8: (0.5 / 0.8)^2 = 0.390625, inside (0, 1): not clamped.
    EXPECT_FLOAT_EQ(run_contour(vertical_step(), 0.8f).at(2, 2), 0.390625f);
}

TEST(Filters, test05_constant_image_gives_no_edges) {
    const Plane flat(9, 7, 0.37f);
    for (int size : {3, 5}) {
        const Plane out = run_sobel(flat, size);
        for (size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out.data()[i], 0.0f);
    }
    const Plane p = run_contour(flat, 0.2f);
    for (size_t i = 0; i < p.size(); ++i) EXPECT_EQ(p.data()[i], 0.0f);
}

TEST(Filters, test06_single_pixel_and_one_pixel_wide_images) {
    const Plane one = make_plane(1, 1, {5.0f});
    EXPECT_EQ(run_sobel(one, 3).at(0, 0), 0.0f);
    EXPECT_EQ(run_sobel(one, 5).at(0, 0), 0.0f);
    EXPECT_EQ(run_contour(one, 1.0f).at(0, 0), 0.0f);

    // A column 1 px wide with a step between rows 2 and 3: every column read
    // is clamped to the one column, so Gy is the full step response.
    const Plane column = make_plane(1, 7, {0, 0, 0, 1, 1, 1, 1});
    const Plane c3 = run_sobel(column, 3);
    const float c3_expected[7] = {0, 0, 4, 4, 0, 0, 0};
    for (int y = 0; y < 7; ++y) EXPECT_FLOAT_EQ(c3.at(0, y), c3_expected[y]) << y;
    const Plane c5 = run_sobel(column, 5);
    const float c5_expected[7] = {0, 4.0f / 3.0f, 4, 4, 4.0f / 3.0f, 0, 0};
    for (int y = 0; y < 7; ++y) EXPECT_FLOAT_EQ(c5.at(0, y), c5_expected[y]) << y;
    // The row the other way.
    const Plane row = transposed(column);
    const Plane r3 = run_sobel(row, 3);
    for (int x = 0; x < 7; ++x) EXPECT_FLOAT_EQ(r3.at(x, 0), c3_expected[x]) << x;
    // Contour on the column: g = 0.125 (1 + 2 + 1) = 0.5 at rows 2 and 3 (the
    // two clamped side neighbours are the pixel itself), kp = 1 -> 0.25.
    const Plane cp = run_contour(column, 1.0f);
    const float cp_expected[7] = {0, 0.25f, 0.25f, 0.25f, 0.25f, 0, 0};
    for (int y = 0; y < 7; ++y) EXPECT_FLOAT_EQ(cp.at(0, y), cp_expected[y]) << y;
}

TEST(Filters, test07_no_false_lines_along_the_frame) {
    // A linear ramp: the clamped border changes the slope seen at the first
    // and last columns, but a ramp along x shows no Gy and stays below the
    // response to a unit step for slopes below 1/8 per pixel.
    Plane ramp(16, 9);
    for (int y = 0; y < 9; ++y)
        for (int x = 0; x < 16; ++x) ramp.at(x, y) = 0.01f * float(x);
    const Plane out = run_sobel(ramp, 3);
    for (int y = 0; y < 9; ++y) {
        EXPECT_NEAR(out.at(0, y), 0.04f, 1e-6f);   // clamped: one difference, 0.01 * 4
        EXPECT_NEAR(out.at(7, y), 0.08f, 1e-6f);   // interior: 0.02 * 4
        EXPECT_NEAR(out.at(15, y), 0.04f, 1e-6f);
    }
}

TEST(Filters, test08_tiles_give_the_whole_image_result) {
    std::mt19937 rng(7);
    const Plane src = random_plane(67, 45, rng, -1.0f, 1.0f);
    for (int size : {3, 5}) {
        const Plane whole = run_sobel(src, size);
        Plane tiled(67, 45, -1.0f);
        for (int y0 = 0; y0 < 45; y0 += 16)
            for (int x0 = 0; x0 < 67; x0 += 16)
                sobel(src, Rect{x0, y0, std::min(x0 + 16, 67), std::min(y0 + 16, 45)}, size, GradientMagnitude::L1,
                      tiled);
        for (size_t i = 0; i < whole.size(); ++i) ASSERT_EQ(whole.data()[i], tiled.data()[i]) << i;
    }
    const Plane whole = run_contour(src, 0.3f);
    Plane tiled(67, 45, -1.0f);
    for (int y0 = 0; y0 < 45; y0 += 16)
        for (int x0 = 0; x0 < 67; x0 += 16)
            contour(src, Rect{x0, y0, std::min(x0 + 16, 67), std::min(y0 + 16, 45)}, 0.3f, tiled);
    for (size_t i = 0; i < whole.size(); ++i) ASSERT_EQ(whole.data()[i], tiled.data()[i]) << i;
}

TEST(Filters, test09_float_kernels_against_double_reference) {
    // Random inputs over several magnitudes; the error of a float sum is
    // relative to the sum of |terms|, so that is the denominator (a relative
    // error to the result itself is unbounded where the terms cancel).
    // Bound: a few float ulps (2^-24 ~ 6e-8) times the ~10 additions.
    std::mt19937 rng(12345);
    double worst_sobel = 0, worst_g = 0, worst_p = 0;
    for (float range : {1e-4f, 1.0f, 1e6f}) {
        const Plane src = random_plane(41, 29, rng, -range, range);
        for (int size : {3, 5})
            for (bool l2 : {false, true}) {
                const Plane out = run_sobel(src, size, l2 ? GradientMagnitude::L2 : GradientMagnitude::L1);
                for (int y = 0; y < 29; ++y)
                    for (int x = 0; x < 41; ++x) {
                        double value, scale;
                        sobel_reference(src, x, y, size, l2, value, scale);
                        worst_sobel = std::max(worst_sobel, std::abs(out.at(x, y) - value) / scale);
                    }
            }
        Plane g(41, 29);
        contour_gradient(src, Rect{0, 0, 41, 29}, g);
        const Plane p = run_contour(src, 1.0f);
        for (int y = 0; y < 29; ++y)
            for (int x = 0; x < 41; ++x) {
                const double gr = contour_g_reference(src, x, y);
                worst_g = std::max(worst_g, std::abs(g.at(x, y) - gr) / std::max(gr, 1e-30));
            }
        if (range <= 1.0f) {  // p saturates at 1 for larger ranges
            for (int y = 0; y < 29; ++y)
                for (int x = 0; x < 41; ++x) {
                    const double pr = contour_p_reference(src, x, y, 1.0);
                    worst_p = std::max(worst_p, std::abs(p.at(x, y) - pr) / std::max(pr, 1e-30));
                }
        }
    }
    std::printf("largest relative error vs double: sobel %.3g (of the sum of |terms|), g %.3g, p %.3g\n",
                worst_sobel, worst_g, worst_p);
    EXPECT_LT(worst_sobel, 1e-6);
    EXPECT_LT(worst_g, 1e-6);
    EXPECT_LT(worst_p, 1e-5);  // p is a square of a difference of two g's
}

TEST(Filters, test10_bad_arguments) {
    const Plane src(4, 4);
    Plane out(4, 4);
    EXPECT_THROW(sobel(src, Rect{0, 0, 4, 4}, 4, GradientMagnitude::L1, out), Error);
    EXPECT_THROW(sobel(src, Rect{0, 0, 5, 4}, 3, GradientMagnitude::L1, out), Error);
    EXPECT_THROW(contour(src, Rect{0, 0, 4, 4}, 0.0f, out), Error);
    EXPECT_THROW(contour(src, Rect{0, 0, 4, 4}, 1.5f, out), Error);
    try {
        contour(src, Rect{0, 0, 4, 4}, 0.0f, out);
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("kp must be in (0, 1]"), std::string::npos) << e.what();
    }
    Plane small(3, 3);
    EXPECT_THROW(sobel(src, Rect{0, 0, 4, 4}, 3, GradientMagnitude::L1, small), Error);
}

TEST(Filters, test11_several_channels_are_the_largest_single_channel_strength) {
    // The multi-channel sobel (a normal's three planes in one pass) is, bit
    // for bit, the per-pixel maximum of sobel on each plane alone: every
    // size, magnitude and count, over a rect inside the image and touching
    // its border. finish_row sees each output row once, in order, complete.
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> value(-1.0f, 1.0f);
    const int w = 37, h = 23;
    std::vector<Plane> planes;
    for (int c = 0; c < 3; ++c) {
        Plane p(w, h);
        for (size_t i = 0; i < p.size(); ++i) p.data()[i] = value(rng);
        planes.push_back(p);
    }
    for (const Rect rect : {Rect{0, 0, w, h}, Rect{3, 2, 30, 19}, Rect{20, 10, 37, 23}})
        for (const int size : {3, 5})
            for (const GradientMagnitude m : {GradientMagnitude::L1, GradientMagnitude::L2})
                for (size_t count = 1; count <= 3; ++count) {
                    SCOPED_TRACE("size " + std::to_string(size) + ", " + std::to_string(count) + " channels");
                    std::vector<float> expected(size_t(rect.width()) * rect.height());
                    for (size_t c = 0; c < count; ++c) {
                        std::vector<float> one(expected.size());
                        sobel(planes[c], rect, size, m, one.data(), rect.width());
                        for (size_t i = 0; i < one.size(); ++i)
                            expected[i] = c == 0 ? one[i] : std::max(expected[i], one[i]);
                    }
                    std::vector<const Plane*> sources;
                    for (size_t c = 0; c < count; ++c) sources.push_back(&planes[c]);
                    std::vector<float> got(expected.size(), -1.0f);
                    std::vector<int> rows_seen;
                    sobel(sources, rect, size, m, got.data(), rect.width(), [&](int y, float* row) {
                        EXPECT_EQ(row, got.data() + size_t(y - rect.y0) * rect.width());
                        for (int x = 0; x < rect.width(); ++x)
                            EXPECT_EQ(row[x], expected[size_t(y - rect.y0) * rect.width() + size_t(x)]);
                        rows_seen.push_back(y);
                    });
                    EXPECT_EQ(got, expected);
                    ASSERT_EQ(rows_seen.size(), size_t(rect.height()));
                    for (int i = 0; i < rect.height(); ++i) EXPECT_EQ(rows_seen[size_t(i)], rect.y0 + i);
                }
    // Four planes, none, or planes of two sizes are refused.
    const Plane other(w + 1, h);
    std::vector<float> out(size_t(w) * h);
    const std::vector<const Plane*> four{&planes[0], &planes[1], &planes[2], &planes[0]}, none{},
        mixed{&planes[0], &other};
    for (const auto* bad : {&four, &none, &mixed})
        EXPECT_THROW(sobel(*bad, Rect{0, 0, w, h}, 3, GradientMagnitude::L1, out.data(), w), Error);
}

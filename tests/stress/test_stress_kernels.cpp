// Every numerical kernel against a double-precision reference on random
// inputs: the ramp lookup and the light normal map (shading.h), Sobel and
// the contour filter (filters.h), line coverage and compositing
// (compositor.h). Each states its error bound, derived from the float
// operations the kernel does (u = 2^-24, gamma_n = n u / (1 - n u), the
// classic bound on n roundings of non-negative or absolute terms), and prints
// the largest error seen relative to that bound.
#include "stress_util.h"

#include "toonkit/compositor.h"
#include "toonkit/filters.h"
#include "toonkit/shading.h"

#include "tests/cpp/support/line_coverage.h"

#include <random>

using namespace stress;
using toonkit::test_support::line_coverage;

namespace {

constexpr double kU = 1.0 / 16777216.0;
double gamma_n(int n) { return n * kU / (1.0 - n * kU); }

struct Worst {
    const char* what;
    double error = 0;     // largest absolute error
    double of_bound = 0;  // largest error / bound
    // `magnitude`: what the error is relative to (the sum of the absolute
    // terms, for kernels whose inputs span many scales).
    void add(double err, double bound, double magnitude = 1.0) {
        if (magnitude > 0) error = std::max(error, err / magnitude);
        if (bound > 0) of_bound = std::max(of_bound, err / bound);
        else if (err > 0) of_bound = INFINITY;
    }
    ~Worst() { std::printf("[ kernel ] %-28s largest error %.3g (relative), %.3f of its bound\n", what, error, of_bound); }
};

Plane random_plane(std::mt19937& rng, int w, int h, double lo, double hi) {
    std::uniform_real_distribution<double> d(lo, hi);
    Plane p(w, h);
    for (size_t i = 0; i < p.size(); ++i) p.data()[i] = float(d(rng));
    return p;
}

double at(const Plane& p, int x, int y) { return double(p.clamped(x, y)); }

}  // namespace

TEST(StressKernels, test01_ramp_lookup_steps) {
    // Constant: a comparison of the same floats, exact (bound 0). Linear:
    // t = (i - a) / (b - a), then s0 + (s1 - s0) t: six roundings, so the
    // error is at most gamma_6 (|s0| + |s1 - s0| t).
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    Worst constant{"ramp steps, constant"}, linear{"ramp steps, linear"};
    for (int trial = 0; trial < 2000; ++trial) {
        const int n = 1 + int(rng() % 6);
        std::vector<double> idx;
        for (int k = 0; k < n; ++k) idx.push_back(double(float(u01(rng))));
        std::sort(idx.begin(), idx.end());
        idx.erase(std::unique(idx.begin(), idx.end()), idx.end());
        RampSteps steps;
        for (double i : idx) steps.push_back({i, double(float(u01(rng)))});
        const Ramp rc = Ramp::from_steps(steps, RampInterpolation::Constant);
        const Ramp rl = Ramp::from_steps(steps, RampInterpolation::Linear);
        for (int q = 0; q < 50; ++q) {
            // Indices on the steps exactly, just beside them, and anywhere.
            float i = float(u01(rng) * 1.2 - 0.1);
            if (q % 5 == 0) i = float(steps[rng() % steps.size()][0]);
            if (q % 5 == 1) i = std::nextafter(float(steps[rng() % steps.size()][0]), -1.0f);
            const double c = std::clamp(double(i), 0.0, 1.0);
            size_t k = 0;
            while (k + 1 < steps.size() && steps[k + 1][0] <= c) ++k;
            constant.add(std::abs(rc.lookup(i) - steps[k][1]), 0.0);
            double ref = steps[k][1], bound = 0.0;
            if (c > steps[0][0] && k + 1 < steps.size()) {
                const double t = (c - steps[k][0]) / (steps[k + 1][0] - steps[k][0]);
                ref = steps[k][1] + (steps[k + 1][1] - steps[k][1]) * t;
                bound = gamma_n(6) * (std::abs(steps[k][1]) + std::abs(steps[k + 1][1] - steps[k][1]) * t);
            }
            const double err = std::abs(rl.lookup(i) - ref);
            linear.add(err, bound);
            ASSERT_LE(err, bound) << "index " << i;
        }
    }
    EXPECT_EQ(constant.error, 0.0);
}

TEST(StressKernels, test02_ramp_lookup_texture) {
    // Constant: texel floor(i W); the float product i W is rounded once, so
    // the texel is the reference's unless i W lies within one rounding
    // (|i W| u) of an integer, and then it is its neighbour. Linear: u = i W
    // - 0.5 carries gamma_2 (i W + 0.5) of error, which moves the blend by
    // |s1 - s0| times that, plus gamma_3 (|s0| + |s1 - s0| t) for the blend.
    std::mt19937 rng(10);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    Worst linear{"ramp texture, linear"};
    size_t neighbour_picks = 0;
    for (int trial = 0; trial < 300; ++trial) {
        const int w = 1 + int(rng() % 300);
        std::vector<float> texels(static_cast<size_t>(w));
        for (auto& t : texels) t = float(u01(rng));
        const Ramp rc = Ramp::from_texels(texels, RampInterpolation::Constant);
        const Ramp rl = Ramp::from_texels(texels, RampInterpolation::Linear);
        for (int q = 0; q < 100; ++q) {
            float i = float(u01(rng));
            if (q % 4 == 0) i = float(double(rng() % (w + 1)) / w);  // on a texel boundary
            const double iw = double(i) * w;
            const size_t k = std::min(size_t(std::floor(iw)), size_t(w - 1));
            const float got = rc.lookup(i);
            if (got != texels[k]) {
                const double to_integer = std::abs(iw - std::round(iw));
                EXPECT_LE(to_integer, iw * kU) << "texel off by more than a rounding at i = " << i;
                const size_t other = std::round(iw) > iw ? k + 1 : k - 1;
                EXPECT_EQ(got, texels[std::min(other, size_t(w - 1))]);
                ++neighbour_picks;
            }
            const double uu = std::clamp(iw - 0.5, 0.0, double(w - 1));
            const size_t k0 = std::min(size_t(uu), size_t(w - 1)), k1 = std::min(k0 + 1, size_t(w - 1));
            const double t = uu - double(k0);
            const double s0 = texels[k0], s1 = texels[k1];
            const double ref = s0 + (s1 - s0) * t;
            const double bound = std::abs(s1 - s0) * gamma_n(2) * (iw + 0.5) + gamma_n(3) * (std::abs(s0) + std::abs(s1 - s0) * t);
            // Near a texel centre the float u may fall on the other side:
            // the blend is continuous there, so the bound above still holds.
            const double err = std::abs(rl.lookup(i) - ref);
            linear.add(err, bound);
            ASSERT_LE(err, bound) << "w " << w << " i " << i;
        }
    }
    std::printf("[ kernel ] ramp texture, constant: %zu lookups took the neighbouring texel (i W within one "
                "rounding of a texel boundary)\n", neighbour_picks);
}

TEST(StressKernels, test03_light_normal_map_is_exact) {
    // max(c, 0) - max(-c, 0) and the others are exact in float: bound 0.
    std::mt19937 rng(11);
    std::normal_distribution<double> g(0.0, 1.0);
    Worst w{"light normal map"};
    for (int trial = 0; trial < 100000; ++trial) {
        const glm::dvec3 n = glm::normalize(glm::dvec3(g(rng), g(rng), g(rng)));
        const Vec3 nf(n);
        for (auto mode : {NormalMapMode::TwoPass, NormalMapMode::OnePass, NormalMapMode::NegativeLights}) {
            const Vec3 got = light_normal_map(nf, mode);
            for (int c = 0; c < 3; ++c) {
                const double x = nf[c];
                const double i1 = std::max(x, 0.0), i2 = std::max(-x, 0.0);
                const double ref = mode == NormalMapMode::OnePass ? i1 + i2 : i1 - i2;
                w.add(std::abs(got[c] - ref), 0.0);
            }
        }
    }
    EXPECT_EQ(w.error, 0.0);
}

TEST(StressKernels, test04_sobel_3_and_5) {
    // Gx, Gy are sums of n = 9 or 25 products of the inputs with the kernel
    // weights (5x5: divided by 12). Any evaluation order (direct or
    // separable) rounds each term at most n + 3 times, so |Gx_f - Gx| <=
    // gamma_(n+3) sum |w a|, and the same for Gy; |Gx| + |Gy| adds one
    // rounding, sqrt(Gx^2 + Gy^2) three.
    std::mt19937 rng(12);
    const int W = 61, H = 47;
    for (int size : {3, 5}) {
        for (auto mag : {GradientMagnitude::L1, GradientMagnitude::L2}) {
            Worst w{size == 3 ? (mag == GradientMagnitude::L1 ? "sobel 3x3 L1" : "sobel 3x3 L2")
                              : (mag == GradientMagnitude::L1 ? "sobel 5x5 L1" : "sobel 5x5 L2")};
            for (int trial = 0; trial < 20; ++trial) {
                const double scale = std::pow(10.0, double(int(rng() % 13) - 6));
                const Plane src = random_plane(rng, W, H, -scale, scale);
                Plane out(W, H);
                // Odd rects too: the kernel must read clamped outside them.
                const Rect rect = trial % 2 ? Rect{0, 0, W, H} : Rect{3, 5, 40, 31};
                sobel(src, rect, size, mag, out);
                const int r = size / 2;
                const double s3[] = {1, 2, 1}, d3[] = {1, 0, -1};
                const double s5[] = {1, 4, 6, 4, 1}, d5[] = {1, 2, 0, -2, -1};
                const double* s = size == 3 ? s3 : s5;
                const double* d = size == 3 ? d3 : d5;
                const double norm = size == 3 ? 1.0 : 1.0 / 12.0;
                for (int y = rect.y0; y < rect.y1; ++y)
                    for (int x = rect.x0; x < rect.x1; ++x) {
                        double gx = 0, gy = 0, ax = 0, ay = 0;
                        for (int j = -r; j <= r; ++j)
                            for (int i = -r; i <= r; ++i) {
                                const double a = at(src, x + i, y + j);
                                const double wx = s[j + r] * d[i + r] * norm, wy = d[j + r] * s[i + r] * norm;
                                gx += wx * a;
                                gy += wy * a;
                                ax += std::abs(wx * a);
                                ay += std::abs(wy * a);
                            }
                        const double ref = mag == GradientMagnitude::L1 ? std::abs(gx) + std::abs(gy) : std::hypot(gx, gy);
                        const int n = size * size + 3;
                        const double bound = gamma_n(n) * (ax + ay) + gamma_n(3) * ref;
                        const double err = std::abs(out.at(x, y) - ref);
                        w.add(err, bound, ax + ay);
                        ASSERT_LE(err, bound) << "size " << size << " at " << x << "," << y;
                    }
            }
        }
    }
}

TEST(StressKernels, test05_contour) {
    // g = 0.125 sum w_k |a_k - x|: each difference rounds once, the weighted
    // sum of 8 non-negative terms at most 8 more: |g_f - g| <= gamma_10 *
    // 0.125 sum w_k |a_k - x| = gamma_10 g. The max and min over 3x3 move by
    // at most the largest such error e there; d = gmax - gmin then carries
    // 2e + u |d|, q = d / kp one more rounding, p = q^2 one more, and the
    // clamp to [0, 1] does not increase an error: |p_f - p| <= 2 |q| dq + dq^2
    // + gamma_2 q^2 with dq = 2e / kp + gamma_2 |q|.
    std::mt19937 rng(13);
    const int W = 53, H = 41;
    Worst wg{"contour g"}, wp{"contour p"};
    for (int trial = 0; trial < 40; ++trial) {
        const double scale = std::pow(10.0, double(int(rng() % 9) - 4));
        const float kp = trial % 4 == 0 ? 1e-6f : float(std::uniform_real_distribution<double>(0.01, 1.0)(rng));
        const Plane src = random_plane(rng, W, H, 0.0, scale);
        Plane g(W, H), p(W, H);
        const Rect all{0, 0, W, H};
        contour_gradient(src, all, g);
        contour_response(g, all, kp, p);
        std::vector<double> gd(size_t(W) * H), eg(size_t(W) * H);
        const int ox[] = {-1, 0, 1, -1, 1, -1, 0, 1}, oy[] = {-1, -1, -1, 0, 0, 1, 1, 1};
        const double wk[] = {1, 2, 1, 2, 2, 1, 2, 1};
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                double sum = 0;
                for (int k = 0; k < 8; ++k) sum += wk[k] * std::abs(at(src, x + ox[k], y + oy[k]) - at(src, x, y));
                const double ref = 0.125 * sum;
                gd[size_t(y) * W + x] = ref;
                eg[size_t(y) * W + x] = gamma_n(10) * ref;
                const double err = std::abs(g.at(x, y) - ref);
                wg.add(err, eg[size_t(y) * W + x], ref);
                ASSERT_LE(err, eg[size_t(y) * W + x]) << x << "," << y;
            }
        auto clamped = [&](const std::vector<double>& v, int x, int y) {
            return v[size_t(std::clamp(y, 0, H - 1)) * W + size_t(std::clamp(x, 0, W - 1))];
        };
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                double gmax = -INFINITY, gmin = INFINITY, e = 0;
                for (int j = -1; j <= 1; ++j)
                    for (int i = -1; i <= 1; ++i) {
                        gmax = std::max(gmax, clamped(gd, x + i, y + j));
                        gmin = std::min(gmin, clamped(gd, x + i, y + j));
                        e = std::max(e, clamped(eg, x + i, y + j));
                    }
                const double q = (gmax - gmin) / kp;
                const double ref = std::min(q * q, 1.0);
                const double dq = 2.0 * e / kp + gamma_n(2) * q;
                const double bound = 2.0 * q * dq + dq * dq + gamma_n(2) * q * q;
                const double err = std::abs(p.at(x, y) - ref);
                wp.add(err, bound);
                ASSERT_LE(err, bound) << "kp " << kp << " at " << x << "," << y;
            }
    }
}

TEST(StressKernels, test06_line_coverage_and_composite) {
    // Line coverage (masks widened by the disc of compositor.cpp): the weight
    // min(w, 1) clamp(R + 1 - d, 0, 1) with d = hypot(dx, dy) rounded once
    // and R + 1 - d twice: absolute error gamma_3 (R + 1 + d) <= gamma_3 (2R +
    // 2), times the mask value one more rounding. Composite: every term of
    // the colour and alpha sums is non-negative, each rounded at most 8
    // times, so colour and alpha carry relative gamma_8 and the straight
    // colour / alpha relative gamma_17; with line coverage error dl,
    // colour and alpha move by at most dl each.
    std::mt19937 rng(14);
    const int W = 40, H = 30;
    Worst wl{"line coverage"}, wc{"composite"};
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    for (int trial = 0; trial < 30; ++trial) {
        const float width = trial % 3 == 0 ? 0.6f : (trial % 3 == 1 ? 1.0f : 4.5f);
        ImageRGBA fill(W, H);
        for (size_t i = 0; i < size_t(W) * H * 4; ++i) fill.data()[i] = float(u01(rng));
        const Plane cover = random_plane(rng, W, H, 0.0, 1.0);
        // Sparse masks, as edges are: 10% of pixels.
        Plane m1(W, H), m2(W, H);
        for (size_t i = 0; i < m1.size(); ++i) {
            if (rng() % 10 == 0) m1.data()[i] = float(u01(rng));
            if (rng() % 10 == 0) m2.data()[i] = float(u01(rng));
        }
        std::vector<LineSetStrokes> sets(1);
        sets[0].masks = {&m1, &m2};
        sets[0].mask_color = Vec3(float(u01(rng)), float(u01(rng)), float(u01(rng)));
        sets[0].mask_width = width;
        CompositeInput in;
        in.fill = &fill;
        in.coverage = &cover;
        in.line_sets = &sets;
        in.background = Vec4(float(u01(rng)), float(u01(rng)), float(u01(rng)), float(u01(rng)));
        const Plane lines = line_coverage(in);
        const ImageRGBA out = composite(in);
        const double thin = std::min(double(width), 1.0), R = (std::max(double(width), 1.0) - 1.0) / 2.0;
        const int k = int(std::ceil(R));
        const double lbound = thin * gamma_n(3) * (2.0 * R + 2.0) + gamma_n(1);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                double l = 0;
                for (int dy = -k; dy <= k; ++dy)
                    for (int dx = -k; dx <= k; ++dx) {
                        const int sx = x - dx, sy = y - dy;
                        if (sx < 0 || sy < 0 || sx >= W || sy >= H) continue;
                        const double m = std::max(m1.at(sx, sy), m2.at(sx, sy));
                        const double wgt = thin * std::clamp(R + 1.0 - std::hypot(double(dx), double(dy)), 0.0, 1.0);
                        l = std::max(l, m * wgt);
                    }
                const double lerr = std::abs(lines.at(x, y) - l);
                wl.add(lerr, lbound);
                ASSERT_LE(lerr, lbound) << x << "," << y;
                const double a = cover.at(x, y);
                const float* f = fill.pixel(x, y);
                const double bga = in.background.w;
                const double base_alpha = a + bga * (1 - a);
                const double alpha = l + base_alpha * (1 - l);
                const double abound = gamma_n(8) * alpha + lbound;
                const float* o = out.pixel(x, y);
                wc.add(std::abs(o[3] - alpha), abound);
                ASSERT_LE(std::abs(o[3] - alpha), abound);
                for (int c = 0; c < 3; ++c) {
                    const double base = f[c] * a + in.background[c] * bga * (1 - a);
                    const double colour = sets[0].mask_color[c] * l + base * (1 - l);
                    const double ref = alpha > 0 ? colour / alpha : 0.0;
                    // d(colour/alpha) for dl: |ink - base/base_alpha| dl / alpha <= dl / alpha.
                    const double bound = gamma_n(17) * ref + 2.0 * lbound / alpha;
                    const double err = std::abs(o[c] - ref);
                    wc.add(err, bound);
                    ASSERT_LE(err, bound) << x << "," << y << " channel " << c;
                }
            }
    }
}

TEST(StressKernels, test07_downsample) {
    // Premultiplied means of n = f^2 non-negative terms: gamma_(n+2)
    // relative for the sums, the straight colour sum_c / sum_a gamma_(2n+5).
    std::mt19937 rng(15);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    Worst w{"downsample"};
    for (int f : {2, 3, 8}) {
        ImageRGBA big(f * 7, f * 5);
        for (size_t i = 0; i < size_t(big.width()) * big.height() * 4; ++i) big.data()[i] = float(u01(rng));
        const ImageRGBA small = downsample(big, f);
        const int n = f * f;
        for (int y = 0; y < 5; ++y)
            for (int x = 0; x < 7; ++x) {
                double sum[4] = {0, 0, 0, 0};
                for (int j = 0; j < f; ++j)
                    for (int i = 0; i < f; ++i) {
                        const float* p = big.pixel(x * f + i, y * f + j);
                        for (int c = 0; c < 3; ++c) sum[c] += double(p[c]) * p[3];
                        sum[3] += p[3];
                    }
                const float* o = small.pixel(x, y);
                for (int c = 0; c < 3; ++c) {
                    const double ref = sum[c] / sum[3];
                    const double err = std::abs(o[c] - ref);
                    w.add(err, gamma_n(2 * n + 5) * ref, ref);
                    ASSERT_LE(err, gamma_n(2 * n + 5) * ref);
                }
                const double ref = sum[3] / n;
                w.add(std::abs(o[3] - ref), gamma_n(n + 2) * ref, ref);
                ASSERT_LE(std::abs(o[3] - ref), gamma_n(n + 2) * ref);
            }
    }
}

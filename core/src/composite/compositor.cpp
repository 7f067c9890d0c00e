// The compositor (compositor.h): lines over fill over background, and the
// supersampling box filter of the image (composite/box_filter.h's kernel).
//
// Width. A line of width w working pixels covers w pixels across, whatever
// made it:
//   - an image-space mask is widened by a disc: a mask pixel of strength m
//     gives a pixel at distance d from it the coverage m * weight(d) with
//       weight(d) = min(w, 1) * clamp(R + 1 - d, 0, 1),  R = (max(w, 1) - 1) / 2,
//     the max filter of radius R with a one-pixel linear rim. Across a mask
//     line one pixel thin the coverages add up to w (1 + 2R for w >= 1, and
//     w times one pixel below it), so the line looks w pixels wide;
//   - a polyline is a capsule: a pixel whose centre is at distance d from
//     the segment gets
//       coverage(d) = min(w, 1) * clamp(max(w, 1) / 2 + 0.5 - d, 0, 1),
//     a box-filtered edge whose profile also integrates to w.
//   With antialias off, both are thresholded at 0.5 (hard 0/1; an even width
//   centred on pixel centres then comes out one pixel wider, as it must
//   round one way).
// Several sources of lines combine by max.
//
// Colour. Images are straight (not premultiplied) linear RGBA:
//   base  = fill over background, by the G-buffer coverage A;
//   out   = line colour over base, by the line coverage L;
//   alpha = L + (A + bg.a (1 - A)) (1 - L).
// downsample() averages premultiplied colour, so a half-covered output pixel
// over a transparent background keeps the surface's colour.
//
// Speed. The image is cut into bands of rows that run in parallel, each band
// doing everything for its rows in one pass while they are in cache: the
// masks combined (only the rows the disc reaches), the disc gathered (the max
// over the disc of m * weight, the same products and maxima the scatter form
// takes, so the result is the same to the bit), the polyline segments binned
// to the band drawn, and the colour composited. Bands write disjoint rows and
// max is order-free, so the result does not depend on the thread count. No
// full-size plane is allocated besides the output, which may be the fill.
#include "toonkit/compositor.h"

#include "toonkit/error.h"
#include "toonkit/raster.h"

#include "composite/box_filter.h"
#include "memory/pixel_pool.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <utility>

namespace toonkit {

namespace {

// Rows per band: the combined masks of a band plus the disc's reach stay in
// L2, and 1080 rows make some seventy bands to balance over the threads.
constexpr int kBandRows = 16;

// The disc gather reads each combined mask row only over its runs of
// nonzero values (a zero source adds nothing to a max of products that are
// >= 0), runs closer than this many pixels taken as one: edge masks are
// sparse, so most of a row's span is skipped (docs/performance.md,
// "Compositor").
constexpr int kRunGap = 16;

void image_size(const CompositeInput& input, int& w, int& h) {
    if (input.fill) {
        w = input.fill->width();
        h = input.fill->height();
    } else if (input.coverage) {
        w = input.coverage->width();
        h = input.coverage->height();
    } else if (!input.edge_masks.empty() && input.edge_masks[0]) {
        w = input.edge_masks[0]->width();
        h = input.edge_masks[0]->height();
    } else {
        throw Error(located("compositor", "input", "no fill, coverage or edge mask to take the image size from"));
    }
    auto check = [&](int pw, int ph, const char* what) {
        if (pw != w || ph != h)
            throw Error(located("compositor", what,
                                std::to_string(pw) + "x" + std::to_string(ph) + " differs from the image's " +
                                    std::to_string(w) + "x" + std::to_string(h)));
    };
    if (input.coverage) check(input.coverage->width(), input.coverage->height(), "coverage");
    if (input.fill_tiles) {
        const size_t tiles = size_t((w + kTileSize - 1) / kTileSize) * size_t((h + kTileSize - 1) / kTileSize);
        if (input.fill_tiles->size() != tiles)
            throw Error(located("compositor", "fill tiles", std::to_string(input.fill_tiles->size()) +
                                                                " entries for the image's " + std::to_string(tiles) +
                                                                " tiles"));
    }
    for (const Plane* m : input.edge_masks)
        if (m) check(m->width(), m->height(), "edge mask");
}

float hard_or_soft(float coverage, bool antialias) { return antialias ? coverage : (coverage >= 0.5f ? 1.0f : 0.0f); }

// Distance from p to the segment [a, b].
float segment_distance(Vec2 p, Vec2 a, Vec2 b) {
    const Vec2 ab = b - a;
    const float len2 = glm::dot(ab, ab);
    const float t = len2 > 0.0f ? std::clamp(glm::dot(p - a, ab) / len2, 0.0f, 1.0f) : 0.0f;
    return glm::length(p - (a + t * ab));
}

// One polyline segment with the pixels its capsule can reach: [x0, x1) x [y0, y1).
struct Segment {
    Vec2 a, b;
    int x0, x1, y0, y1;
};

// The disc of the mask widening, as offsets grouped by row (dy).
struct DiscOffset {
    int dx, dy;
    float weight;
};

// Everything the bands share, prepared once per call.
struct Coverage {
    int w = 0, h = 0;
    float width = 0.0f;
    bool antialias = true;
    std::vector<const Plane*> masks;  // the non-null ones
    int reach = 0;                    // the disc's radius in whole pixels, k
    std::vector<DiscOffset> disc;
    std::vector<Segment> segments;
    std::vector<size_t> band_start;   // segments of band i: band_segments[band_start[i] .. band_start[i + 1])
    std::vector<uint32_t> band_segments;
};

int band_count(int h) { return (h + kBandRows - 1) / kBandRows; }

Coverage prepare_coverage(const CompositeInput& input, int w, int h) {
    Coverage c;
    c.w = w;
    c.h = h;
    c.width = std::max(input.line_width_px, 0.0f);
    c.antialias = input.line_style.antialias;
    if (!(c.width > 0.0f)) return c;
    for (const Plane* m : input.edge_masks)
        if (m) c.masks.push_back(m);

    const float thin = std::min(c.width, 1.0f);
    if (!c.masks.empty()) {
        const float radius = (std::max(c.width, 1.0f) - 1.0f) * 0.5f;
        c.reach = int(std::ceil(radius));
        for (int dy = -c.reach; dy <= c.reach; ++dy)
            for (int dx = -c.reach; dx <= c.reach; ++dx) {
                const float weight =
                    hard_or_soft(thin * std::clamp(radius + 1.0f - std::hypot(float(dx), float(dy)), 0.0f, 1.0f),
                                 c.antialias);
                if (weight > 0.0f) c.disc.push_back({dx, dy, weight});
            }
    }

    if (input.lines) {
        const float reach = std::max(c.width, 1.0f) * 0.5f + 0.5f;
        auto add = [&](Vec2 a, Vec2 b) {
            if (!is_finite(Vec3(a, 0.0f)) || !is_finite(Vec3(b, 0.0f))) return;
            // Pixel centres at +0.5: pixel x covers [x, x + 1).
            Segment s{a, b, std::max(int(std::floor(std::min(a.x, b.x) - reach)), 0),
                      std::min(int(std::ceil(std::max(a.x, b.x) + reach)), w),
                      std::max(int(std::floor(std::min(a.y, b.y) - reach)), 0),
                      std::min(int(std::ceil(std::max(a.y, b.y) + reach)), h)};
            if (s.x0 < s.x1 && s.y0 < s.y1) c.segments.push_back(s);
        };
        for (const Polyline& line : *input.lines) {
            if (line.points.size() == 1) add(line.points[0], line.points[0]);
            for (size_t i = 1; i < line.points.size(); ++i) add(line.points[i - 1], line.points[i]);
        }
        // Bin the segments to the bands their rows fall in (counting sort:
        // each band's list keeps the segments' order).
        const int bands = band_count(h);
        c.band_start.assign(size_t(bands) + 1, 0);
        for (const Segment& s : c.segments)
            for (int b = s.y0 / kBandRows; b <= (s.y1 - 1) / kBandRows; ++b) ++c.band_start[size_t(b) + 1];
        for (int b = 0; b < bands; ++b) c.band_start[size_t(b) + 1] += c.band_start[size_t(b)];
        c.band_segments.resize(c.band_start.back());
        std::vector<size_t> next(c.band_start.begin(), c.band_start.end() - 1);
        for (size_t i = 0; i < c.segments.size(); ++i)
            for (int b = c.segments[i].y0 / kBandRows; b <= (c.segments[i].y1 - 1) / kBandRows; ++b)
                c.band_segments[next[size_t(b)]++] = uint32_t(i);
    }
    return c;
}

// Scratch of one thread's run of bands.
struct BandScratch {
    std::vector<float> combined;        // the masks combined, rows [y0 - k, y1 + k) of the band
    // Per combined row, the runs [begin, end) of columns that hold its
    // nonzero values: row r's are runs[run_start[r] .. run_start[r + 1]).
    std::vector<std::pair<int, int>> runs;
    std::vector<size_t> run_start;
    std::vector<float> lines;           // the band's line coverage
    std::vector<float> a;               // a row of the coverage A, clamped
    std::vector<float> black;           // the stand-in for a missing fill
};

// The capsule of `s` over the band's rows [y0, y1): `rows` holds row y at
// rows + (y - y0) * w.
void draw_segment(const Segment& s, float width, bool antialias, int w, int y0, int y1, float* rows) {
    const float thin = std::min(width, 1.0f);
    const float reach = std::max(width, 1.0f) * 0.5f + 0.5f;
    for (int y = std::max(s.y0, y0); y < std::min(s.y1, y1); ++y) {
        float* row = rows + size_t(y - y0) * size_t(w);
        for (int x = s.x0; x < s.x1; ++x) {
            const float d = segment_distance(Vec2(float(x) + 0.5f, float(y) + 0.5f), s.a, s.b);
            const float c = hard_or_soft(thin * std::clamp(reach - d, 0.0f, 1.0f), antialias);
            row[x] = std::max(row[x], c);
        }
    }
}

// The line coverage of rows [y0, y1) into `out` (row y at out + (y - y0) * w).
void band_coverage(const Coverage& c, int y0, int y1, BandScratch& scratch, float* out) {
    const int w = c.w;
    std::fill(out, out + size_t(y1 - y0) * size_t(w), 0.0f);
    if (!(c.width > 0.0f)) return;
    if (!c.masks.empty()) {
        // The masks combined by max (a NaN is passed over, as std::max keeps
        // its first argument), clamped to [0, 1] and made hard or kept soft.
        const int cy0 = std::max(y0 - c.reach, 0), cy1 = std::min(y1 + c.reach, c.h);
        const size_t n = size_t(cy1 - cy0);
        if (scratch.combined.size() < n * size_t(w)) scratch.combined.resize(n * size_t(w));
        scratch.runs.clear();
        scratch.run_start.resize(n + 1);
        for (int y = cy0; y < cy1; ++y) {
            float* comb = scratch.combined.data() + size_t(y - cy0) * size_t(w);
            std::fill(comb, comb + w, 0.0f);
            for (const Plane* m : c.masks) {
                const float* row = m->row(y);
                for (int x = 0; x < w; ++x) comb[x] = std::max(comb[x], row[x]);
            }
            if (c.antialias)
                for (int x = 0; x < w; ++x) comb[x] = std::min(comb[x], 1.0f);
            else
                for (int x = 0; x < w; ++x) comb[x] = comb[x] >= 0.5f ? 1.0f : 0.0f;
            scratch.run_start[size_t(y - cy0)] = scratch.runs.size();
            for (int x = 0; x < w; ++x) {
                if (!(comb[x] > 0.0f)) continue;
                // A gap shorter than kRunGap joins the run before it.
                if (!scratch.runs.empty() && scratch.runs.size() > scratch.run_start[size_t(y - cy0)] &&
                    x - scratch.runs.back().second < kRunGap)
                    scratch.runs.back().second = x + 1;
                else
                    scratch.runs.push_back({x, x + 1});
            }
        }
        scratch.run_start[n] = scratch.runs.size();
        // Gather: pixel (x, y) takes the max of m(x + dx, y + dy) * weight over
        // the disc, which is symmetric, so these are the products the scatter
        // of every mask pixel's disc makes; columns are limited to the
        // source row's nonzero runs (kRunGap).
        for (int y = y0; y < y1; ++y) {
            float* o = out + size_t(y - y0) * size_t(w);
            for (const DiscOffset& d : c.disc) {
                const int sy = y + d.dy;
                if (sy < cy0 || sy >= cy1) continue;
                const size_t r = size_t(sy - cy0);
                const float* src = scratch.combined.data() + r * size_t(w) + d.dx;
                const float weight = d.weight;
                for (size_t k = scratch.run_start[r]; k < scratch.run_start[r + 1]; ++k) {
                    const int x0 = std::max(scratch.runs[k].first - d.dx, 0);
                    const int x1 = std::min(scratch.runs[k].second - d.dx, w);
                    for (int x = x0; x < x1; ++x) o[x] = std::max(o[x], src[x] * weight);
                }
            }
        }
    }
    if (!c.band_start.empty()) {
        const size_t band = size_t(y0 / kBandRows);
        for (size_t i = c.band_start[band]; i < c.band_start[band + 1]; ++i)
            draw_segment(c.segments[c.band_segments[i]], c.width, c.antialias, w, y0, y1, out);
    }
}

// One row of the colour composite (the formula at the top), `a` the
// coverage already clamped to [0, 1]. `fill` and `out` may be the same row:
// pixel x reads and writes pixel x alone. Written so that GCC vectorizes it
// without changing a result: no select feeds the division, and the zero of a
// transparent pixel is a mask of bits.
void composite_row(const float* fill, const float* a_row, const float* lines, int w, Vec3 ink, Vec3 bg_pre,
                   float bg_alpha, float* out) {
    // No aliasing between iterations (see above), said in each compiler's words.
#if defined(__clang__)
#if !__has_feature(address_sanitizer) && !__has_feature(thread_sanitizer)
// (A sanitizer's checks keep the loop from vectorizing, and clang warns
// that the pragma failed.)
#pragma clang loop vectorize(assume_safety)
#endif
#else
#pragma GCC ivdep
#endif
    for (int x = 0; x < w; ++x) {
        const float a = a_row[x];
        const float keep = 1.0f - a;
        // Premultiplied while compositing.
        const float b0 = fill[4 * x] * a + bg_pre.x * keep, b1 = fill[4 * x + 1] * a + bg_pre.y * keep,
                    b2 = fill[4 * x + 2] * a + bg_pre.z * keep;
        const float base_alpha = a + bg_alpha * keep;
        const float l = lines[x];
        const float under = 1.0f - l;
        const float alpha = l + base_alpha * under;
        const float c0 = ink.x * l + b0 * under, c1 = ink.y * l + b1 * under, c2 = ink.z * l + b2 * under;
        // Straight colour where alpha > 0, else 0. The divisor is alpha
        // itself there, and alpha + 1 elsewhere (a quotient then dropped).
        const bool opaque = alpha > 0.0f;
        const float divisor = alpha + (opaque ? 0.0f : 1.0f);
        const uint32_t keep_bits = opaque ? 0xffffffffu : 0u;
        out[4 * x] = std::bit_cast<float>(std::bit_cast<uint32_t>(c0 / divisor) & keep_bits);
        out[4 * x + 1] = std::bit_cast<float>(std::bit_cast<uint32_t>(c1 / divisor) & keep_bits);
        out[4 * x + 2] = std::bit_cast<float>(std::bit_cast<uint32_t>(c2 / divisor) & keep_bits);
        out[4 * x + 3] = alpha;
    }
}

// Runs f(y0, y1, scratch) over the bands in parallel.
// Each thread keeps one BandScratch for all the bands it runs: a new one per
// band would reallocate and zero its rows every time, in fresh pages, which
// can cost more than the compositing itself (docs/performance.md,
// "Compositor").
template <typename F>
void for_each_band(int h, F&& f) {
    tbb::enumerable_thread_specific<BandScratch> scratches;
    tbb::parallel_for(tbb::blocked_range<int>(0, band_count(h), 1), [&](const tbb::blocked_range<int>& r) {
        BandScratch& scratch = scratches.local();
        for (int b = r.begin(); b < r.end(); ++b) f(b * kBandRows, std::min((b + 1) * kBandRows, h), scratch);
    });
}

}  // namespace

void composite(const CompositeInput& input, ImageRGBA& out) {
    int w = 0, h = 0;
    image_size(input, w, h);
    if (out.width() != w || out.height() != h)
        throw Error(located("compositor", "output",
                            std::to_string(out.width()) + "x" + std::to_string(out.height()) +
                                " differs from the image's " + std::to_string(w) + "x" + std::to_string(h)));
    const Coverage c = prepare_coverage(input, w, h);
    const Vec4 bg = input.background;
    const Vec3 ink = input.line_style.color;
    // Premultiplied background colour (the product the per-pixel formula takes).
    const Vec3 bg_pre = Vec3(bg) * bg.w;
    const ImageRGBA* fill = input.fill;
    const Plane* coverage = input.coverage;
    const uint8_t* fill_tiles = fill && input.fill_tiles ? input.fill_tiles->data() : nullptr;
    const int tiles_x = (w + kTileSize - 1) / kTileSize;
    for_each_band(h, [&](int y0, int y1, BandScratch& scratch) {
        scratch.lines.resize(size_t(y1 - y0) * size_t(w));
        band_coverage(c, y0, y1, scratch, scratch.lines.data());
        // A missing coverage plane reads as 1 (with a fill) or 0, a missing
        // fill as black: one loop for every case.
        scratch.a.resize(size_t(w));
        if (!coverage) std::fill(scratch.a.begin(), scratch.a.end(), fill ? 1.0f : 0.0f);
        if (!fill || fill_tiles) scratch.black.assign(size_t(w) * 4, 0.0f);
        for (int y = y0; y < y1; ++y) {
            if (coverage) {
                const float* cov = coverage->row(y);
                for (int x = 0; x < w; ++x) scratch.a[size_t(x)] = std::clamp(cov[x], 0.0f, 1.0f);
            }
            const float* lines = scratch.lines.data() + size_t(y - y0) * size_t(w);
            if (!fill_tiles) {
                composite_row(fill ? fill->pixel(0, y) : scratch.black.data(), scratch.a.data(), lines, w, ink, bg_pre,
                              bg.w, out.pixel(0, y));
                continue;
            }
            // Spans of tiles the shader wrote or not: the others take the
            // black row instead of the fill's (stale) memory.
            const uint8_t* written = fill_tiles + size_t(y / kTileSize) * size_t(tiles_x);
            for (int tx = 0; tx < tiles_x;) {
                const bool has = written[tx] != 0;
                int end = tx + 1;
                while (end < tiles_x && (written[end] != 0) == has) ++end;
                const int x0 = tx * kTileSize, x1 = std::min(end * kTileSize, w);
                const float* src = has ? fill->pixel(x0, y) : scratch.black.data() + size_t(x0) * 4;
                composite_row(src, scratch.a.data() + x0, lines + x0, x1 - x0, ink, bg_pre, bg.w, out.pixel(x0, y));
                tx = end;
            }
        }
    });
}

Plane line_coverage(const std::vector<Polyline>& lines, int width, int height, float line_width_px,
                    bool antialias) {
    CompositeInput input;
    input.lines = &lines;
    input.line_style.antialias = antialias;
    input.line_width_px = line_width_px;
    const Coverage c = prepare_coverage(input, width, height);
    // From the pool, as a frame's other planes: every value is written below.
    Plane out = reusable_plane(width, height);
    // The bands' rows are the plane's rows: one band's coverage is written
    // straight into them.
    for_each_band(height, [&](int y0, int y1, BandScratch& scratch) {
        band_coverage(c, y0, y1, scratch, out.row(y0));
    });
    return out;
}

ImageRGBA composite(const CompositeInput& input) {
    int w = 0, h = 0;
    image_size(input, w, h);
    ImageRGBA out(w, h);
    composite(input, out);
    return out;
}

ImageRGBA downsample(const ImageRGBA& big, int factor) {
    if (factor < 1 || big.width() % factor != 0 || big.height() % factor != 0)
        throw Error(located("compositor", "downsample",
                            "factor " + std::to_string(factor) + " does not divide the " +
                                std::to_string(big.width()) + "x" + std::to_string(big.height()) + " image"));
    if (factor == 1) {
        ImageRGBA copy(big.width(), big.height());
        std::copy_n(big.data(), size_t(big.width()) * size_t(big.height()) * 4, copy.data());
        return copy;
    }
    const int w = big.width() / factor, h = big.height() / factor;
    ImageRGBA out(w, h);
    const float inv = 1.0f / float(factor * factor);
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y < rows.end(); ++y) {
            for (int x = 0; x < w; ++x) {
                const Vec4 sum = box_sum<Vec4>(x, y, factor, [&](int sx, int sy) {
                    const float* p = big.pixel(sx, sy);
                    return Vec4(p[0] * p[3], p[1] * p[3], p[2] * p[3], p[3]);
                });
                float* o = out.pixel(x, y);
                for (int c = 0; c < 3; ++c) o[c] = sum[3] > 0.0f ? sum[c] / sum[3] : 0.0f;
                o[3] = sum[3] * inv;
            }
        }
    });
    return out;
}

ImageRGBA downsample(ImageRGBA&& big, int factor) {
    if (factor == 1) return std::move(big);
    return downsample(static_cast<const ImageRGBA&>(big), factor);
}

}  // namespace toonkit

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
//     w times one pixel below it), so the line looks w pixels wide; w is the
//     line set's mask_width;
//   - a stroke piece (composite/stroke_pieces.h: a segment a-b with widths
//     w_a, w_b and its ends) gives the pixel centre q, `along` the segment
//     from a and `perp` from its axis,
//       coverage(q) = min(w, 1) * clamp(max(w, 1) / 2 + 0.5 - d, 0, 1) * F,
//     with w = w_a + (w_b - w_a) along / |ab| and d = perp between the
//     ends. Past a round end w is that end's width and d the distance to the
//     end point (the end's disc); past a flat or join end, w is that end's
//     width and d = perp. This is the trapezoid's edge box-filtered across
//     the axis: at every `along` the profile integrates to w there. At
//     constant width with two round ends the piece is a capsule and this is
//       coverage(d) = min(w, 1) * clamp(max(w, 1) / 2 + 0.5 - d, 0, 1),
//     d the distance to the segment, computed as polylines always were, to
//     the bit. F is the product of the ends' factors:
//       Round   1;
//       Flat    clamp(0.5 - s, 0, 1), s how far q is past the flat end (the
//               end point moved out by the extension: 0 butt, w/2 square),
//               a box-filtered edge across the end;
//       Join    0 past the end outside this segment's half of the corner
//               (bevel or miter, split by its bisector), else
//               clamp(0.5 - (dot(q - p, n) - k H), 0, 1): n the outward
//               normal of the corner's outer edge, k H its distance from the
//               join point p, H = max(w_p, 1) / 2 (bevel: k = cos(turn / 2);
//               miter: the neighbour's outer side, k = 1). Over the segment
//               it is 1, except near a turn of almost 180 degrees, where the
//               bevel edge is the stroke's end.
//     A tapered piece's round end discs are pieces of their own (a disc is a
//     zero-length capsule). Below a pixel (w < 1) a piece is drawn one pixel
//     wide at w times the coverage, as masks are.
//   With antialias off, both are thresholded at 0.5 (hard 0/1; an even width
//   centred on pixel centres then comes out one pixel wider, as it must
//   round one way).
// Within a line set the sources combine by max, and the pixel takes the
// paint (colour c, alpha a) of the piece that gave the max (of the later
// one on a tie; the masks' paint where they gave it).
//
// Colour. Images are straight (not premultiplied) linear RGBA:
//   base  = fill over background, by the G-buffer coverage A;
//   ink   = the line sets over each other in order, each with the alpha
//           l_s = L_s a and the colour c: premultiplied
//           C = c l_s + C (1 - l_s), l = l_s + l (1 - l_s);
//   out   = ink over base: C + base (1 - l);
//   alpha = l + (A + bg.a (1 - A)) (1 - l).
// One set painted one colour at alpha 1 (the plain line style) is drawn
// with that colour as a constant: the same products as the general form,
// without its planes of paint.
// downsample() averages premultiplied colour, so a half-covered output pixel
// over a transparent background keeps the surface's colour.
//
// Speed. The image is cut into bands of rows that run in parallel, each band
// doing everything for its rows in one pass while they are in cache: per
// line set the masks combined (only the rows the disc reaches), the disc
// gathered (the max over the disc of m * weight, the same products and
// maxima the scatter form takes, so the result is the same to the bit), the
// stroke pieces binned to the band drawn; then the colour composited. Bands
// write disjoint rows, max is order-free and ties go to the later piece in
// the set's order (kept within a band's bin), so the result does not depend
// on the thread count. No full-size plane is allocated besides the output,
// which may be the fill.
#include "toonkit/compositor.h"

#include "toonkit/error.h"
#include "toonkit/raster.h"

#include "composite/box_filter.h"
#include "composite/stroke_pieces.h"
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

// The paint index of a pixel the masks gave its coverage (or nothing did).
constexpr int32_t kMaskPaint = -1;

void image_size(const CompositeInput& input, int& w, int& h) {
    const Plane* first_mask = nullptr;
    if (input.line_sets)
        for (const LineSetStrokes& set : *input.line_sets)
            for (const Plane* m : set.masks)
                if (m && !first_mask) first_mask = m;
    if (input.fill) {
        w = input.fill->width();
        h = input.fill->height();
    } else if (input.coverage) {
        w = input.coverage->width();
        h = input.coverage->height();
    } else if (first_mask) {
        w = first_mask->width();
        h = first_mask->height();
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
    if (input.line_sets)
        for (const LineSetStrokes& set : *input.line_sets)
            for (const Plane* m : set.masks)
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

// A stroke piece with the pixels it can reach: [x0, x1) x [y0, y1).
struct Piece {
    StrokePiece s;
    int x0, x1, y0, y1;
    bool capsule;
};

// The disc of the mask widening, as offsets grouped by row (dy).
struct DiscOffset {
    int dx, dy;
    float weight;
};

// One line set, prepared once per call for all the bands.
struct SetCoverage {
    bool antialias = true;
    std::vector<const Plane*> masks;  // the non-null ones, if the mask width is > 0
    int reach = 0;                    // the disc's radius in whole pixels, k
    std::vector<DiscOffset> disc;
    Vec3 mask_color{0.0f};
    float mask_alpha = 1.0f;
    std::vector<Piece> pieces;
    std::vector<size_t> band_start;   // pieces of band i: band_pieces[band_start[i] .. band_start[i + 1])
    std::vector<uint32_t> band_pieces;
    // Every piece and the masks painted alike: colour and alpha.
    bool uniform = true;
    Vec3 color{0.0f};
    float alpha = 1.0f;

    bool draws() const { return !masks.empty() || !pieces.empty(); }
    Vec3 paint_color(int32_t i) const { return i == kMaskPaint ? mask_color : pieces[size_t(i)].s.color; }
    float paint_alpha(int32_t i) const { return i == kMaskPaint ? mask_alpha : pieces[size_t(i)].s.alpha; }
};

int band_count(int h) { return (h + kBandRows - 1) / kBandRows; }

void prepare_masks(SetCoverage& c, const std::vector<const Plane*>& masks, float width) {
    width = std::max(width, 0.0f);
    if (!(width > 0.0f)) return;
    for (const Plane* m : masks)
        if (m) c.masks.push_back(m);
    if (c.masks.empty()) return;
    const float thin = std::min(width, 1.0f);
    const float radius = (std::max(width, 1.0f) - 1.0f) * 0.5f;
    c.reach = int(std::ceil(radius));
    for (int dy = -c.reach; dy <= c.reach; ++dy)
        for (int dx = -c.reach; dx <= c.reach; ++dx) {
            const float weight = hard_or_soft(
                thin * std::clamp(radius + 1.0f - std::hypot(float(dx), float(dy)), 0.0f, 1.0f), c.antialias);
            if (weight > 0.0f) c.disc.push_back({dx, dy, weight});
        }
}

void prepare_pieces(SetCoverage& c, const std::vector<Stroke>& strokes, int w, int h) {
    // At most two pieces a point and the two caps: reserved once, and each
    // stroke's pieces listed into a small vector that stays in cache (a
    // frame's pieces are megabytes, which a growing vector would copy and
    // fault in again).
    size_t most = 0;
    for (const Stroke& stroke : strokes) most += 2 * stroke.points.size() + 2;
    c.pieces.reserve(most);
    std::vector<StrokePiece> pieces;
    for (const Stroke& stroke : strokes) {
        pieces.clear();
        stroke_pieces(stroke, pieces);
        for (const StrokePiece& s : pieces) {
            const float wmax = std::max(s.wa, s.wb);
            if (!(wmax > 0.0f) || !std::isfinite(wmax)) continue;  // draws nothing
            Piece p{s, 0, 0, 0, 0, s.capsule()};
            float reach;
            if (p.capsule) {
                reach = std::max(s.wa, 1.0f) * 0.5f + 0.5f;
            } else {
                // The half-width, out to a miter's tip (H / cos(turn / 2) from its
                // point, within kMiterLimit half-widths) or a square end's corners,
                // and the rim.
                float tip = 1.0f;
                for (const StrokeEnd* e : {&s.start, &s.end})
                    if (e->kind == StrokeEnd::Kind::Join && e->miter) {
                        const float cos_half = std::sqrt(std::max((1.0f + e->cosine) * 0.5f, 0.0f));
                        tip = std::max(tip, std::min(1.0f / cos_half, kMiterLimit) * 1.001f);  // (over, for rounding)
                    }
                reach = std::max(wmax, 1.0f) * 0.5f * tip + 0.5f + std::max(s.start.extension, s.end.extension);
            }
            // Pixel centres at +0.5: pixel x covers [x, x + 1).
            p.x0 = std::max(int(std::floor(std::min(s.a.x, s.b.x) - reach)), 0);
            p.x1 = std::min(int(std::ceil(std::max(s.a.x, s.b.x) + reach)), w);
            p.y0 = std::max(int(std::floor(std::min(s.a.y, s.b.y) - reach)), 0);
            p.y1 = std::min(int(std::ceil(std::max(s.a.y, s.b.y) + reach)), h);
            if (p.x0 < p.x1 && p.y0 < p.y1) c.pieces.push_back(p);
        }
    }
    // Bin the pieces to the bands their rows fall in (counting sort: each
    // band's list keeps the pieces' order, which ties follow).
    const int bands = band_count(h);
    c.band_start.assign(size_t(bands) + 1, 0);
    for (const Piece& p : c.pieces)
        for (int b = p.y0 / kBandRows; b <= (p.y1 - 1) / kBandRows; ++b) ++c.band_start[size_t(b) + 1];
    for (int b = 0; b < bands; ++b) c.band_start[size_t(b) + 1] += c.band_start[size_t(b)];
    c.band_pieces.resize(c.band_start.back());
    std::vector<size_t> next(c.band_start.begin(), c.band_start.end() - 1);
    for (size_t i = 0; i < c.pieces.size(); ++i)
        for (int b = c.pieces[i].y0 / kBandRows; b <= (c.pieces[i].y1 - 1) / kBandRows; ++b)
            c.band_pieces[next[size_t(b)]++] = uint32_t(i);
}

SetCoverage prepare_set(const LineSetStrokes& set, int w, int h) {
    SetCoverage c;
    c.antialias = set.antialias;
    c.mask_color = set.mask_color;
    c.mask_alpha = set.mask_alpha;
    prepare_masks(c, set.masks, set.mask_width);
    prepare_pieces(c, set.strokes, w, h);
    bool first = true;
    auto paint = [&](Vec3 color, float alpha) {
        if (first) {
            c.color = color;
            c.alpha = alpha;
            first = false;
        } else if (color != c.color || alpha != c.alpha) {
            c.uniform = false;
        }
    };
    if (!c.masks.empty()) paint(c.mask_color, c.mask_alpha);
    for (const Piece& p : c.pieces) paint(p.s.color, p.s.alpha);
    return c;
}

// Scratch of one thread's run of bands.
struct BandScratch {
    std::vector<float> combined;        // the masks combined, rows [y0 - k, y1 + k) of the band
    // Per combined row, the runs [begin, end) of columns that hold its
    // nonzero values: row r's are runs[run_start[r] .. run_start[r + 1]).
    std::vector<std::pair<int, int>> runs;
    std::vector<size_t> run_start;
    std::vector<float> lines;           // the band's line coverage (one set's; or the sets' ink alpha l)
    std::vector<float> set_lines;       // one set's coverage, when several are composited
    std::vector<int32_t> paint;         // per pixel, the piece whose paint it takes (kMaskPaint: the masks')
    std::vector<float> ink[3];          // the sets' premultiplied ink colour C, a plane per channel
    std::vector<float> a;               // a row of the coverage A, clamped
    std::vector<float> black;           // the stand-in for a missing fill
};

// The coverage of a piece that is not a capsule at the pixel centre q (the
// formula at the top).
float piece_coverage(const StrokePiece& s, Vec2 q) {
    const Vec2 r = q - s.a;
    const float along = glm::dot(r, s.dir);
    const float perp = std::abs(s.dir.x * r.y - s.dir.y * r.x);
    float w, d;
    if (along < 0.0f) {
        w = s.wa;
        d = s.start.kind == StrokeEnd::Kind::Round ? glm::length(r) : perp;
    } else if (along > s.length) {
        w = s.wb;
        d = s.end.kind == StrokeEnd::Kind::Round ? glm::length(q - s.b) : perp;
    } else {
        w = s.length > 0.0f ? s.wa + (s.wb - s.wa) * (along / s.length) : s.wa;
        d = perp;
    }
    float f = 1.0f;
    auto end_factor = [&](const StrokeEnd& e, Vec2 p, float beyond, float wp) {
        if (e.kind == StrokeEnd::Kind::Flat) {
            f *= std::clamp(0.5f - (beyond - e.extension), 0.0f, 1.0f);
        } else if (e.kind == StrokeEnd::Kind::Join) {
            const Vec2 v = q - p;
            if (beyond > 0.0f && glm::dot(v, e.half) > 0.0f) f = 0.0f;  // the neighbour's half
            if (!e.straight)
                f *= std::clamp(0.5f - (glm::dot(v, e.cut) - e.cut_offset * std::max(wp, 1.0f) * 0.5f), 0.0f, 1.0f);
        }
    };
    end_factor(s.start, s.a, -along, s.wa);
    end_factor(s.end, s.b, along - s.length, s.wb);
    const float thin = std::min(w, 1.0f);
    const float reach = std::max(w, 1.0f) * 0.5f + 0.5f;
    return thin * std::clamp(reach - d, 0.0f, 1.0f) * f;
}

// Piece i over the band's rows [y0, y1): `rows` holds row y at
// rows + (y - y0) * w, and `paint` (if kPaint) the index of the piece each
// pixel's value came from. `coverage(q)` is the piece's (kCapsule: the
// capsule's, the loop polylines always ran).
template <bool kPaint, typename Coverage>
void draw_rows(const Piece& p, uint32_t i, bool antialias, int w, int y0, int y1, float* rows, int32_t* paint,
               Coverage&& coverage) {
    for (int y = std::max(p.y0, y0); y < std::min(p.y1, y1); ++y) {
        float* row = rows + size_t(y - y0) * size_t(w);
        int32_t* row_paint = kPaint ? paint + size_t(y - y0) * size_t(w) : nullptr;
        for (int x = p.x0; x < p.x1; ++x) {
            const float c = hard_or_soft(coverage(Vec2(float(x) + 0.5f, float(y) + 0.5f)), antialias);
            if constexpr (kPaint) {
                if (c >= row[x] && c > 0.0f) {
                    row[x] = c;
                    row_paint[x] = int32_t(i);
                }
            } else {
                row[x] = std::max(row[x], c);
            }
        }
    }
}

template <bool kPaint>
void draw_piece(const Piece& p, uint32_t i, bool antialias, int w, int y0, int y1, float* rows, int32_t* paint) {
    if (p.capsule) {
        const float thin = std::min(p.s.wa, 1.0f);
        const float reach = std::max(p.s.wa, 1.0f) * 0.5f + 0.5f;
        draw_rows<kPaint>(p, i, antialias, w, y0, y1, rows, paint, [&](Vec2 q) {
            return thin * std::clamp(reach - segment_distance(q, p.s.a, p.s.b), 0.0f, 1.0f);
        });
    } else {
        draw_rows<kPaint>(p, i, antialias, w, y0, y1, rows, paint, [&](Vec2 q) { return piece_coverage(p.s, q); });
    }
}

// The coverage of one set over rows [y0, y1) into `out` (row y at
// out + (y - y0) * w), and into `paint` (if not null) the piece each pixel
// takes its paint from.
void band_coverage(const SetCoverage& c, int w, int h, int y0, int y1, BandScratch& scratch, float* out,
                   int32_t* paint) {
    std::fill(out, out + size_t(y1 - y0) * size_t(w), 0.0f);
    if (paint) std::fill(paint, paint + size_t(y1 - y0) * size_t(w), kMaskPaint);
    if (!c.masks.empty()) {
        // The masks combined by max (a NaN is passed over, as std::max keeps
        // its first argument), clamped to [0, 1] and made hard or kept soft.
        const int cy0 = std::max(y0 - c.reach, 0), cy1 = std::min(y1 + c.reach, h);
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
        // source row's nonzero runs (kRunGap). The paint stays the masks'.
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
        for (size_t i = c.band_start[band]; i < c.band_start[band + 1]; ++i) {
            const uint32_t k = c.band_pieces[i];
            if (paint)
                draw_piece<true>(c.pieces[k], k, c.antialias, w, y0, y1, out, paint);
            else
                draw_piece<false>(c.pieces[k], k, c.antialias, w, y0, y1, out, nullptr);
        }
    }
}

// A row of the premultiplied ink colour, a pointer per channel (null in the
// plain form).
struct InkRows {
    const float *r = nullptr, *g = nullptr, *b = nullptr;
    InkRows offset(int x) const { return r ? InkRows{r + x, g + x, b + x} : InkRows{}; }
};

// One row of the colour composite (the formula at the top), `a` the
// coverage already clamped to [0, 1] and `lines` the ink's alpha l; the ink
// colour is `ink` times l (kPainted false: one set of one colour at alpha 1)
// or the premultiplied `ink_rgb` (a row per channel). `fill` and `out` may be the
// same row: pixel x reads and writes pixel x alone. Written so that GCC
// vectorizes it without changing a result: no select feeds the division,
// and the zero of a transparent pixel is a mask of bits.
template <bool kPainted>
void composite_row(const float* fill, const float* a_row, const float* lines, InkRows ink_rgb, int w, Vec3 ink,
                   Vec3 bg_pre, float bg_alpha, float* out) {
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
        float c0, c1, c2;
        if constexpr (kPainted) {
            c0 = ink_rgb.r[x] + b0 * under;
            c1 = ink_rgb.g[x] + b1 * under;
            c2 = ink_rgb.b[x] + b2 * under;
        } else {
            c0 = ink.x * l + b0 * under;
            c1 = ink.y * l + b1 * under;
            c2 = ink.z * l + b2 * under;
        }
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

// The ink of the sets over rows [y0, y1): its alpha l into scratch.lines and
// its premultiplied colour C into scratch.ink (the formula at the top).
void band_ink(const std::vector<SetCoverage>& sets, int w, int h, int y0, int y1, BandScratch& scratch) {
    const size_t n = size_t(y1 - y0) * size_t(w);
    scratch.lines.assign(n, 0.0f);
    for (std::vector<float>& plane : scratch.ink) plane.assign(n, 0.0f);
    scratch.set_lines.resize(n);
    for (const SetCoverage& c : sets) {
        if (!c.uniform) scratch.paint.resize(n);
        band_coverage(c, w, h, y0, y1, scratch, scratch.set_lines.data(), c.uniform ? nullptr : scratch.paint.data());
        for (size_t i = 0; i < n; ++i) {
            const float cover = scratch.set_lines[i];
            if (!(cover > 0.0f)) continue;
            const int32_t p = c.uniform ? kMaskPaint : scratch.paint[i];
            const Vec3 color = c.uniform ? c.color : c.paint_color(p);
            const float l = cover * (c.uniform ? c.alpha : c.paint_alpha(p));
            const float under = 1.0f - l;
            float &r = scratch.ink[0][i], &g = scratch.ink[1][i], &b = scratch.ink[2][i];
            r = color.x * l + r * under;
            g = color.y * l + g * under;
            b = color.z * l + b * under;
            scratch.lines[i] = l + scratch.lines[i] * under;
        }
    }
}

}  // namespace

void composite(const CompositeInput& input, ImageRGBA& out) {
    int w = 0, h = 0;
    image_size(input, w, h);
    if (out.width() != w || out.height() != h)
        throw Error(located("compositor", "output",
                            std::to_string(out.width()) + "x" + std::to_string(out.height()) +
                                " differs from the image's " + std::to_string(w) + "x" + std::to_string(h)));
    std::vector<SetCoverage> sets;
    if (input.line_sets)
        for (const LineSetStrokes& set : *input.line_sets) {
            SetCoverage c = prepare_set(set, w, h);
            if (c.draws()) sets.push_back(std::move(c));
        }
    // One set of one paint at alpha 1 (or none): its coverage is the ink's
    // alpha and its colour a constant.
    const bool plain = sets.empty() || (sets.size() == 1 && sets[0].uniform && sets[0].alpha == 1.0f);
    const Vec3 ink = sets.empty() ? Vec3(0.0f) : sets[0].color;
    const Vec4 bg = input.background;
    // Premultiplied background colour (the product the per-pixel formula takes).
    const Vec3 bg_pre = Vec3(bg) * bg.w;
    const ImageRGBA* fill = input.fill;
    const Plane* coverage = input.coverage;
    const uint8_t* fill_tiles = fill && input.fill_tiles ? input.fill_tiles->data() : nullptr;
    const int tiles_x = (w + kTileSize - 1) / kTileSize;
    for_each_band(h, [&](int y0, int y1, BandScratch& scratch) {
        if (plain) {
            scratch.lines.resize(size_t(y1 - y0) * size_t(w));
            if (sets.empty())
                std::fill(scratch.lines.begin(), scratch.lines.end(), 0.0f);
            else
                band_coverage(sets[0], w, h, y0, y1, scratch, scratch.lines.data(), nullptr);
        } else {
            band_ink(sets, w, h, y0, y1, scratch);
        }
        auto row = [&](const float* src, const float* a, const float* lines, InkRows ink_rgb, int n,
                       float* dst) {
            if (plain)
                composite_row<false>(src, a, lines, ink_rgb, n, ink, bg_pre, bg.w, dst);
            else
                composite_row<true>(src, a, lines, ink_rgb, n, ink, bg_pre, bg.w, dst);
        };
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
            InkRows ink_rgb;
            if (!plain) {
                const size_t at = size_t(y - y0) * size_t(w);
                ink_rgb = {scratch.ink[0].data() + at, scratch.ink[1].data() + at, scratch.ink[2].data() + at};
            }
            if (!fill_tiles) {
                row(fill ? fill->pixel(0, y) : scratch.black.data(), scratch.a.data(), lines, ink_rgb, w,
                    out.pixel(0, y));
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
                row(src, scratch.a.data() + x0, lines + x0, ink_rgb.offset(x0), x1 - x0,
                    out.pixel(x0, y));
                tx = end;
            }
        }
    });
}

Plane stroke_coverage(const std::vector<Stroke>& strokes, int width, int height, bool antialias) {
    SetCoverage c;
    c.antialias = antialias;
    prepare_pieces(c, strokes, width, height);
    // From the pool, as a frame's other planes: every value is written below.
    Plane out = reusable_plane(width, height);
    // The bands' rows are the plane's rows: one band's coverage is written
    // straight into them.
    for_each_band(height, [&](int y0, int y1, BandScratch& scratch) {
        band_coverage(c, width, height, y0, y1, scratch, out.row(y0), nullptr);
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

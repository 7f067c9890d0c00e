// The compositor (compositor.h): line coverage, lines over fill over
// background, and the supersampling box filter.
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
#include "toonkit/compositor.h"

#include "toonkit/error.h"

#include <algorithm>
#include <cmath>

namespace toonkit {

namespace {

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

void draw_segment(Vec2 a, Vec2 b, float width, bool antialias, Plane& out) {
    if (!is_finite(Vec3(a, 0.0f)) || !is_finite(Vec3(b, 0.0f))) return;
    const float thin = std::min(width, 1.0f);
    const float half = std::max(width, 1.0f) * 0.5f;
    const float reach = half + 0.5f;
    // Pixel centres at +0.5: pixel x covers [x, x + 1).
    const int x0 = std::max(int(std::floor(std::min(a.x, b.x) - reach)), 0);
    const int x1 = std::min(int(std::ceil(std::max(a.x, b.x) + reach)), out.width());
    const int y0 = std::max(int(std::floor(std::min(a.y, b.y) - reach)), 0);
    const int y1 = std::min(int(std::ceil(std::max(a.y, b.y) + reach)), out.height());
    for (int y = y0; y < y1; ++y) {
        float* row = out.row(y);
        for (int x = x0; x < x1; ++x) {
            const float d = segment_distance(Vec2(float(x) + 0.5f, float(y) + 0.5f), a, b);
            const float c = hard_or_soft(thin * std::clamp(reach - d, 0.0f, 1.0f), antialias);
            row[x] = std::max(row[x], c);
        }
    }
}

}  // namespace

Plane line_coverage(const CompositeInput& input) {
    int w = 0, h = 0;
    image_size(input, w, h);
    const float width = std::max(input.line_width_px, 0.0f);
    const bool antialias = input.line_style.antialias;
    Plane out(w, h, 0.0f);
    if (!(width > 0.0f)) return out;

    // Masks: combined by max, then widened by scattering each line pixel's
    // disc (masks are sparse, so this visits only line pixels).
    Plane combined(w, h, 0.0f);
    bool any = false;
    for (const Plane* m : input.edge_masks) {
        if (!m) continue;
        any = true;
        for (size_t i = 0; i < combined.size(); ++i) combined.data()[i] = std::max(combined.data()[i], m->data()[i]);
    }
    if (any) {
        const float thin = std::min(width, 1.0f);
        const float radius = (std::max(width, 1.0f) - 1.0f) * 0.5f;
        const int k = int(std::ceil(radius));
        std::vector<std::pair<int, int>> offsets;
        std::vector<float> weights;
        for (int dy = -k; dy <= k; ++dy)
            for (int dx = -k; dx <= k; ++dx) {
                const float weight =
                    hard_or_soft(thin * std::clamp(radius + 1.0f - std::hypot(float(dx), float(dy)), 0.0f, 1.0f),
                                 antialias);
                if (weight > 0.0f) {
                    offsets.push_back({dx, dy});
                    weights.push_back(weight);
                }
            }
        for (int y = 0; y < h; ++y) {
            const float* row = combined.row(y);
            for (int x = 0; x < w; ++x) {
                const float m = hard_or_soft(std::clamp(row[x], 0.0f, 1.0f), antialias);
                if (!(m > 0.0f)) continue;
                for (size_t i = 0; i < offsets.size(); ++i) {
                    const int sx = x + offsets[i].first, sy = y + offsets[i].second;
                    if (sx < 0 || sy < 0 || sx >= w || sy >= h) continue;
                    float& o = out.at(sx, sy);
                    o = std::max(o, m * weights[i]);
                }
            }
        }
    }

    if (input.lines) {
        for (const Polyline& line : *input.lines) {
            if (line.points.size() == 1) draw_segment(line.points[0], line.points[0], width, antialias, out);
            for (size_t i = 1; i < line.points.size(); ++i)
                draw_segment(line.points[i - 1], line.points[i], width, antialias, out);
        }
    }
    return out;
}

ImageRGBA composite(const CompositeInput& input) {
    int w = 0, h = 0;
    image_size(input, w, h);
    const Plane lines = line_coverage(input);
    const Vec4 bg = input.background;
    const Vec3 ink = input.line_style.color;
    ImageRGBA out(w, h);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const float a = input.coverage ? std::clamp(input.coverage->at(x, y), 0.0f, 1.0f) : (input.fill ? 1.0f : 0.0f);
            const float* f = input.fill ? input.fill->pixel(x, y) : nullptr;
            const Vec3 fill = f ? Vec3(f[0], f[1], f[2]) : Vec3(0.0f);
            // Premultiplied while compositing.
            const Vec3 base = fill * a + Vec3(bg) * bg.w * (1.0f - a);
            const float base_alpha = a + bg.w * (1.0f - a);
            const float l = lines.at(x, y);
            const Vec3 colour = ink * l + base * (1.0f - l);
            const float alpha = l + base_alpha * (1.0f - l);
            float* o = out.pixel(x, y);
            const Vec3 straight = alpha > 0.0f ? colour / alpha : Vec3(0.0f);
            o[0] = straight.x;
            o[1] = straight.y;
            o[2] = straight.z;
            o[3] = alpha;
        }
    }
    return out;
}

ImageRGBA downsample(const ImageRGBA& big, int factor) {
    if (factor < 1 || big.width() % factor != 0 || big.height() % factor != 0)
        throw Error(located("compositor", "downsample",
                            "factor " + std::to_string(factor) + " does not divide the " +
                                std::to_string(big.width()) + "x" + std::to_string(big.height()) + " image"));
    const int w = big.width() / factor, h = big.height() / factor;
    ImageRGBA out(w, h);
    const float inv = 1.0f / float(factor * factor);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            float sum[4] = {0, 0, 0, 0};
            for (int j = 0; j < factor; ++j)
                for (int i = 0; i < factor; ++i) {
                    const float* p = big.pixel(x * factor + i, y * factor + j);
                    for (int c = 0; c < 3; ++c) sum[c] += p[c] * p[3];
                    sum[3] += p[3];
                }
            float* o = out.pixel(x, y);
            for (int c = 0; c < 3; ++c) o[c] = sum[3] > 0.0f ? sum[c] / sum[3] : 0.0f;
            o[3] = sum[3] * inv;
        }
    }
    return out;
}

}  // namespace toonkit

// A stroke's pieces (stroke_pieces.h).
#include "composite/stroke_pieces.h"

#include "toonkit/error.h"

#include <algorithm>
#include <cmath>

namespace toonkit {

namespace {

bool finite(Vec2 p) { return std::isfinite(p.x) && std::isfinite(p.y); }

StrokeEnd cap_end(StrokeCap cap, float width) {
    StrokeEnd e;
    if (cap == StrokeCap::Round) return e;
    e.kind = StrokeEnd::Kind::Flat;
    e.extension = cap == StrokeCap::Square ? 0.5f * width : 0.0f;
    return e;
}

// The corner where a segment leaving along `out` meets one going on along
// `next` (both unit, `out` out of this segment through the point).
StrokeEnd join_end(StrokeJoin join, Vec2 out, Vec2 next) {
    StrokeEnd e;
    if (join == StrokeJoin::Round) return e;
    e.kind = StrokeEnd::Kind::Join;
    e.out = out;
    e.next = next;
    e.cosine = std::clamp(glm::dot(out, next), -1.0f, 1.0f);
    e.half = out + next;
    // Nearly straight on: the two halves of the corner are slivers thinner
    // than float resolves; the segments meet flat at the point.
    e.straight = e.cosine > 1.0f - 1e-6f;
    if (e.straight) return e;
    // The miter reaches h / cos(turn / 2) from the point (h the half-width),
    // SVG's miter length w / sin(angle / 2) halved: within kMiterLimit * h
    // when (1 + cosine) / 2 >= 1 / kMiterLimit^2.
    e.miter = join == StrokeJoin::Miter && (1.0f + e.cosine) * 0.5f * kMiterLimit * kMiterLimit >= 1.0f;
    if (e.miter) {
        // The neighbour's outer side: normal out - cosine * next, at h.
        e.cut = glm::normalize(out - e.cosine * next);
        e.cut_offset = 1.0f;
    } else {
        // The bevel edge between the outer corners, its normal along the
        // bisector, at h cos(turn / 2) from the point.
        e.cut = glm::normalize(out - next);
        e.cut_offset = std::sqrt(std::max((1.0f + e.cosine) * 0.5f, 0.0f));
    }
    return e;
}

void append_run(const Stroke& s, const std::vector<size_t>& run, std::vector<StrokePiece>& out) {
    const size_t m = run.size();
    auto point = [&](size_t k) { return s.points[run[k]]; };
    auto width = [&](size_t k) { return s.width[run[k]]; };
    if (m == 1) {
        if (s.cap == StrokeCap::Butt) return;
        StrokePiece dot;
        dot.a = dot.b = point(0);
        dot.wa = dot.wb = width(0);
        dot.color = s.color[run[0]];
        dot.alpha = s.alpha[run[0]];
        // A square dot is a zero-length segment with both ends w/2 out, along +x.
        dot.start = dot.end = cap_end(s.cap, width(0));
        out.push_back(dot);
        return;
    }
    // Segment k's unit direction (+x at zero length, only in a stroke round
    // throughout, where no piece reads it) and length.
    auto length = [&](size_t k) { return glm::length(point(k + 1) - point(k)); };
    auto direction = [&](size_t k) {
        const float len = length(k);
        return len > 0.0f ? (point(k + 1) - point(k)) / len : Vec2(1.0f, 0.0f);
    };
    auto disc = [&](size_t k, const StrokePiece& paint_of) {
        StrokePiece d;
        d.a = d.b = point(k);
        d.wa = d.wb = width(k);
        d.color = paint_of.color;
        d.alpha = paint_of.alpha;
        out.push_back(d);
    };
    StrokePiece previous;
    for (size_t k = 0; k + 1 < m; ++k) {
        StrokePiece p;
        p.a = point(k);
        p.b = point(k + 1);
        p.dir = direction(k);
        p.length = length(k);
        p.wa = width(k);
        p.wb = width(k + 1);
        p.color = 0.5f * (s.color[run[k]] + s.color[run[k + 1]]);
        p.alpha = 0.5f * (s.alpha[run[k]] + s.alpha[run[k + 1]]);
        const bool joined = s.join != StrokeJoin::Round;  // (a round join reads no direction)
        p.start = k == 0 ? cap_end(s.cap, p.wa)
                         : join_end(s.join, -p.dir, joined ? -direction(k - 1) : Vec2(0.0f));
        p.end = k + 2 == m ? cap_end(s.cap, p.wb) : join_end(s.join, p.dir, joined ? direction(k + 1) : Vec2(0.0f));
        // The discs a capsule does not hold: the start cap's before the
        // first segment, a round join's after the segment arriving at it.
        if (k == 0 && s.cap == StrokeCap::Round && !p.capsule()) disc(0, p);
        if (k > 0 && s.join == StrokeJoin::Round && !previous.capsule()) disc(k, previous);
        out.push_back(p);
        previous = p;
    }
    if (s.cap == StrokeCap::Round && !previous.capsule()) disc(m - 1, previous);
}

}  // namespace

void stroke_pieces(const Stroke& s, std::vector<StrokePiece>& out) {
    const size_t n = s.points.size();
    if (s.width.size() != n || s.color.size() != n || s.alpha.size() != n)
        throw Error(located("strokes", s.kind.empty() ? "stroke" : s.kind,
                            std::to_string(n) + " points with " + std::to_string(s.width.size()) + " widths, " +
                                std::to_string(s.color.size()) + " colours and " + std::to_string(s.alpha.size()) +
                                " alphas"));
    // Round throughout: no piece needs a direction, and a repeated point of
    // equal width is the zero-length capsule (a disc) a polyline always drew.
    const bool round = s.cap == StrokeCap::Round && s.join == StrokeJoin::Round;
    std::vector<size_t> run;
    for (size_t i = 0; i < n;) {
        if (!finite(s.points[i])) {
            ++i;
            continue;
        }
        run.clear();
        size_t j = i;
        for (; j < n && finite(s.points[j]); ++j) {
            const bool repeat = !run.empty() && s.points[j] == s.points[run.back()];
            if (repeat && !(round && s.width[j] == s.width[run.back()])) continue;
            run.push_back(j);
        }
        if (run.size() >= 2 || j - i >= 2 || n == 1) append_run(s, run, out);
        i = j;
    }
}

std::vector<std::vector<Vec2>> piece_polygons(const StrokePiece& p) {
    std::vector<std::vector<Vec2>> polygons;
    auto add = [&](std::vector<Vec2> poly) {
        double area = 0.0;
        for (size_t i = 0; i < poly.size(); ++i) {
            const Vec2 u = poly[i], v = poly[(i + 1) % poly.size()];
            area += double(u.x) * v.y - double(v.x) * u.y;
        }
        if (area == 0.0) return;
        if (area < 0.0) std::reverse(poly.begin(), poly.end());
        polygons.push_back(std::move(poly));
    };
    const Vec2 n(-p.dir.y, p.dir.x);
    const float ha = 0.5f * p.wa, hb = 0.5f * p.wb;
    const float ea = p.start.kind == StrokeEnd::Kind::Flat ? p.start.extension : 0.0f;
    const float eb = p.end.kind == StrokeEnd::Kind::Flat ? p.end.extension : 0.0f;
    const Vec2 a0 = p.a - p.dir * ea, b0 = p.b + p.dir * eb;
    std::vector<Vec2> body;
    if (ea > 0.0f) body.push_back(a0 + n * ha);
    body.push_back(p.a + n * ha);
    body.push_back(p.b + n * hb);
    if (eb > 0.0f) body.push_back(b0 + n * hb);
    if (eb > 0.0f) body.push_back(b0 - n * hb);
    body.push_back(p.b - n * hb);
    body.push_back(p.a - n * ha);
    if (ea > 0.0f) body.push_back(a0 - n * ha);
    add(std::move(body));
    auto corner = [&](const StrokeEnd& e, Vec2 at, float h) {
        if (e.kind != StrokeEnd::Kind::Join || e.straight) return;
        const Vec2 across = e.next - e.cosine * e.out;  // towards the inside of the turn
        const float len = glm::length(across);
        if (!(len > 0.0f)) return;  // turned right back: the bevel is the flat end
        const Vec2 outer = at - across / len * h;
        if (e.miter) {
            const float tan_half = std::sqrt(std::max((1.0f - e.cosine) / (1.0f + e.cosine), 0.0f));
            add({at, outer, outer + e.out * (h * tan_half)});
        } else {
            add({at, outer, at + e.cut * (h * e.cut_offset)});
        }
    };
    corner(p.start, p.a, ha);
    corner(p.end, p.b, hb);
    return polygons;
}

}  // namespace toonkit

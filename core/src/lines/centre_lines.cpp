// Centre lines of an image-space strength (centre_lines.h): the steps in the
// header's order. The pixel sets live in one byte image padded by a pixel on
// each side, so every neighbour of a pixel inside is an index away; the sets
// are sparse (a few percent of the frame), so after the first scan every
// step walks lists of pixels, kept in an order fixed by the regions and the
// removals, not by threads: the output does not depend on the thread count.
#include "toonkit/centre_lines.h"

#include "toonkit/error.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <string>
#include <tuple>
#include <unordered_map>

namespace toonkit {

namespace {

// Rows per task of the first scan.
constexpr int kScanRows = 16;

// The rects to read of a w x h plane: `regions`, checked, or bands of rows
// covering it all when none are given. `what` names the caller in errors.
std::vector<Rect> regions_or_all(const std::vector<Rect>& regions, int w, int h, const char* what) {
    std::vector<Rect> where = regions;
    if (where.empty())
        for (int y = 0; y < h; y += kScanRows) where.push_back({0, y, w, std::min(y + kScanRows, h)});
    for (const Rect& r : where)
        if (r.x0 < 0 || r.y0 < 0 || r.x1 > w || r.y1 > h)
            throw Error(located(what, "regions", "a region reaches outside the plane"));
    return where;
}

// Byte grids kept zeroed from call to call: a call takes one, and gives it
// back with every byte it set cleared again (the pixels it listed), so no
// call zeroes, or faults in, a whole frame's worth of bytes. A few are kept,
// of the sizes last used (two detectors may trace at once).
class ZeroedGrids {
public:
    std::vector<uint8_t> take(size_t bytes) {
        {
            std::lock_guard<std::mutex> lock(m_mutex);
            for (size_t i = 0; i < m_free.size(); ++i)
                if (m_free[i].size() == bytes) {
                    std::vector<uint8_t> g = std::move(m_free[i]);
                    m_free.erase(m_free.begin() + ptrdiff_t(i));
                    return g;
                }
        }
        return std::vector<uint8_t>(bytes, 0);
    }
    void give(std::vector<uint8_t>&& grid) {
        std::lock_guard<std::mutex> lock(m_mutex);
        m_free.push_back(std::move(grid));
        if (m_free.size() > kKept) m_free.erase(m_free.begin());
    }

private:
    static constexpr size_t kKept = 4;
    std::mutex m_mutex;
    std::vector<std::vector<uint8_t>> m_free;
};

ZeroedGrids& zeroed_grids() {
    static ZeroedGrids grids;
    return grids;
}

// The padded byte image and its neighbour offsets, in Zhang-Suen's order:
// P2 = N, P3 = NE, P4 = E, P5 = SE, P6 = S, P7 = SW, P8 = W, P9 = NW.
struct Grid {
    int w = 0, h = 0;
    ptrdiff_t stride = 0;  // w + 2
    std::array<ptrdiff_t, 8> around{};
    std::vector<uint8_t> on;
    bool cleared = false;  // every byte set is 0 again: the grid can be kept

    Grid(int width, int height) : w(width), h(height), stride(width + 2) {
        around = {-stride, -stride + 1, 1, stride + 1, stride, stride - 1, -1, -stride - 1};
        on = zeroed_grids().take(size_t(w + 2) * size_t(h + 2));
    }
    ~Grid() {
        if (cleared) zeroed_grids().give(std::move(on));
    }
    Grid(const Grid&) = delete;
    Grid& operator=(const Grid&) = delete;
    ptrdiff_t index(int x, int y) const { return ptrdiff_t(y + 1) * stride + ptrdiff_t(x + 1); }
    int x_of(ptrdiff_t i) const { return int(i % stride) - 1; }
    int y_of(ptrdiff_t i) const { return int(i / stride) - 1; }
    // Bit k set when neighbour k (the order above) is on.
    unsigned neighbours(ptrdiff_t i) const {
        const uint8_t* p = on.data() + i;
        const uint8_t* up = p - stride;
        const uint8_t* down = p + stride;
        return unsigned(up[0] != 0) | unsigned(up[1] != 0) << 1 | unsigned(p[1] != 0) << 2 |
               unsigned(down[1] != 0) << 3 | unsigned(down[0] != 0) << 4 | unsigned(down[-1] != 0) << 5 |
               unsigned(p[-1] != 0) << 6 | unsigned(up[-1] != 0) << 7;
    }
};

int bit(unsigned m, int k) { return int((m >> (k & 7)) & 1u); }

// Zhang-Suen's A: 0 -> 1 transitions around P2, P3, ..., P9, P2.
int transitions(unsigned m) {
    int a = 0;
    for (int k = 0; k < 8; ++k) a += (!bit(m, k) && bit(m, k + 1)) ? 1 : 0;
    return a;
}

// Yokoi's 8-connectivity number: 1 when removing the pixel changes neither
// the foreground's 8-connectivity nor the background's 4-connectivity around
// it. Counted from the 4-neighbours N, E, S, W (bits 0, 2, 4, 6) with their
// following diagonal and 4-neighbour, on complements.
bool simple(unsigned m) {
    int n = 0;
    for (int k = 0; k < 8; k += 2) {
        const int a = 1 - bit(m, k), b = 1 - bit(m, k + 1), c = 1 - bit(m, k + 2);
        n += a - a * b * c;
    }
    return n == 1;
}

// What may go, by the neighbours' bits: bit 0, Zhang-Suen's first sub-pass
// (the south-east side); bit 1, its second (north-west); bit 2, a simple
// point that is not an end (the staircase clean-up).
struct Removable {
    std::array<uint8_t, 256> table{};
    Removable() {
        for (unsigned m = 0; m < 256; ++m) {
            const int b = std::popcount(m);
            // Bits: 0 N (P2), 2 E (P4), 4 S (P6), 6 W (P8).
            const bool n = bit(m, 0), e = bit(m, 2), s = bit(m, 4), w = bit(m, 6);
            const bool zs = b >= 2 && b <= 6 && transitions(m) == 1;
            uint8_t t = 0;
            if (zs && !((n && e && s) || (e && s && w))) t |= 1;
            if (zs && !((n && e && w) || (n && s && w))) t |= 2;
            if (b >= 2 && simple(m)) t |= 4;
            table[m] = t;
        }
    }
};
const Removable kRemovable;

// The strength at (x, y), the nearest pixel's outside the plane: a line the
// frame cuts goes on straight to the border, not bent by a drop to 0.
float at(const Plane& s, int x, int y) {
    return s.row(std::clamp(y, 0, s.height() - 1))[std::clamp(x, 0, s.width() - 1)];
}

// Bilinear strength at a point in pixel coordinates (centres at +0.5).
float sample(const Plane& s, Vec2 p) {
    const float u = p.x - 0.5f, v = p.y - 0.5f;
    const float fx = std::floor(u), fy = std::floor(v);
    const int x = int(fx), y = int(fy);
    const float tx = u - fx, ty = v - fy;
    float s00, s10, s01, s11;
    if (x >= 0 && y >= 0 && x + 1 < s.width() && y + 1 < s.height()) {
        const float* r0 = s.row(y) + x;
        const float* r1 = s.row(y + 1) + x;
        s00 = r0[0], s10 = r0[1], s01 = r1[0], s11 = r1[1];
    } else {
        s00 = at(s, x, y), s10 = at(s, x + 1, y), s01 = at(s, x, y + 1), s11 = at(s, x + 1, y + 1);
    }
    const float top = s00 * (1.0f - tx) + s10 * tx;
    const float bottom = s01 * (1.0f - tx) + s11 * tx;
    return top * (1.0f - ty) + bottom * ty;
}

// Step 1 for one pixel: whether s (>= low) is a maximum, not strictly, across
// the edge. Across is the direction of the strength's strongest downward
// curvature (the Hessian's most negative eigenvalue): at the top of a ridge
// the gradient is ~0 across and what is left of it runs along the ridge, so
// the gradient would compare a pixel with its neighbours on the ridge and cut
// the line into dashes. Where the strength curves nowhere downward (a slope,
// the shoulder of a ridge) across is the gradient's direction; the direction
// is one of four, as Canny's.
bool is_ridge(const Plane& s, int x, int y, float v) {
    float a, b, c, d, f, g, hh, i;
    if (x > 0 && y > 0 && x + 1 < s.width() && y + 1 < s.height()) {
        const float* up = s.row(y - 1) + x;
        const float* mid = s.row(y) + x;
        const float* down = s.row(y + 1) + x;
        a = up[-1], b = up[0], c = up[1], d = mid[-1], f = mid[1], g = down[-1], hh = down[0], i = down[1];
    } else {
        a = at(s, x - 1, y - 1), b = at(s, x, y - 1), c = at(s, x + 1, y - 1);
        d = at(s, x - 1, y), f = at(s, x + 1, y);
        g = at(s, x - 1, y + 1), hh = at(s, x, y + 1), i = at(s, x + 1, y + 1);
    }
    const float sxx = d - 2.0f * v + f, syy = b - 2.0f * v + hh, sxy = 0.25f * ((i - c) - (g - a));
    // The Hessian's smallest eigenvalue is mid - sqrt(q); it is below -eps
    // when mid + eps < 0 or (mid + eps)^2 < q. Its eigenvector's doubled
    // angle is atan2(-2 sxy, syy - sxx), and the four directions of 45
    // degrees are its four quadrants around the axes: no root, no atan.
    const float eps = 1e-6f * v;
    const float mid = 0.5f * (sxx + syy) + eps, half = 0.5f * (sxx - syy);
    float n1, n2;
    if (mid < 0.0f || mid * mid < half * half + sxy * sxy) {
        const float cos2 = syy - sxx, sin2 = -2.0f * sxy;
        if (std::fabs(cos2) >= std::fabs(sin2)) {
            if (cos2 > 0.0f)
                n1 = d, n2 = f;  // across is x: the neighbours left and right
            else
                n1 = b, n2 = hh;
        } else if (sin2 > 0.0f) {
            n1 = a, n2 = i;  // down-right (y down): the NW and SE neighbours
        } else {
            n1 = c, n2 = g;
        }
    } else {
        const float ux = (c + 2.0f * f + i) - (a + 2.0f * d + g);
        const float uy = (g + 2.0f * hh + i) - (a + 2.0f * b + c);
        const float ax = std::fabs(ux), ay = std::fabs(uy);
        // A flat neighbourhood (the middle of a plateau): no direction to test.
        if (ax + ay <= eps) return true;
        constexpr float kTan22_5 = 0.41421356f;
        if (ay <= kTan22_5 * ax)
            n1 = d, n2 = f;
        else if (ax <= kTan22_5 * ay)
            n1 = b, n2 = hh;
        else if ((ux > 0.0f) == (uy > 0.0f))
            n1 = a, n2 = i;
        else
            n1 = c, n2 = g;
    }
    return v >= n1 && v >= n2;
}

// A chain of pixels (indices into the grid); `closed`: its last pixel is its first.
struct Chain {
    std::vector<ptrdiff_t> pixels;
    bool closed = false;
};

float chain_length(const Grid& grid, const Chain& c) {
    float len = 0.0f;
    for (size_t k = 1; k < c.pixels.size(); ++k)
        len += std::hypot(float(grid.x_of(c.pixels[k]) - grid.x_of(c.pixels[k - 1])),
                          float(grid.y_of(c.pixels[k]) - grid.y_of(c.pixels[k - 1])));
    return len;
}

// Once the set is thinned, on[p] is 1 + p's degree (its neighbours in the
// set) for the set's pixels, and chain pixels walked in tracing get kWalked.
constexpr uint8_t kWalked = 0x80;
int degree(const Grid& grid, ptrdiff_t p) { return int(grid.on[size_t(p)] & 0x7f) - 1; }

// Junction pixels (degree 3 or more) that touch form one junction: a corner
// where three edges meet thins to a knot of such pixels, and the chains
// between them would be slivers of one or two pixels. Each knot gets one
// point, the mean of its pixel centres, where its chains end.
struct Junctions {
    std::unordered_map<ptrdiff_t, uint32_t> knot_of;  // junction pixel -> knot
    std::vector<Vec2> centre;                         // per knot
    bool same_knot(ptrdiff_t a, ptrdiff_t b) const {
        const auto i = knot_of.find(a), j = knot_of.find(b);
        return i != knot_of.end() && j != knot_of.end() && i->second == j->second;
    }
    const Vec2* point(ptrdiff_t p) const {
        const auto i = knot_of.find(p);
        return i == knot_of.end() ? nullptr : &centre[i->second];
    }
};

Junctions find_junctions(const Grid& grid, const std::vector<ptrdiff_t>& pixels) {
    Junctions j;
    std::vector<ptrdiff_t> stack;
    for (ptrdiff_t p : pixels) {
        if (degree(grid, p) < 3 || j.knot_of.count(p)) continue;
        const uint32_t knot = uint32_t(j.centre.size());
        Vec2 sum(0.0f);
        int count = 0;
        j.knot_of[p] = knot;
        stack.push_back(p);
        while (!stack.empty()) {
            const ptrdiff_t q = stack.back();
            stack.pop_back();
            sum += Vec2(float(grid.x_of(q)) + 0.5f, float(grid.y_of(q)) + 0.5f);
            ++count;
            for (ptrdiff_t d : grid.around) {
                const ptrdiff_t r = q + d;
                if (grid.on[size_t(r)] && degree(grid, r) >= 3 && !j.knot_of.count(r)) {
                    j.knot_of[r] = knot;
                    stack.push_back(r);
                }
            }
        }
        j.centre.push_back(sum / float(count));
    }
    return j;
}

// Step 4: the chains of the thinned set `pixels`, spurs cut.
std::vector<Chain> trace(Grid& grid, const std::vector<ptrdiff_t>& pixels, const Junctions& junctions, float spur_px,
                         int64_t& spurs_cut) {
    auto degree = [&](ptrdiff_t p) { return toonkit::degree(grid, p); };
    auto is_node = [&](ptrdiff_t p) { return degree(p) != 2; };
    auto walked = [&](ptrdiff_t p) { return (grid.on[size_t(p)] & kWalked) != 0; };
    // The next pixel after `cur` coming from `prev`: a chain pixel between
    // nodes has exactly two neighbours.
    auto next_of = [&](ptrdiff_t cur, ptrdiff_t prev) {
        for (ptrdiff_t d : grid.around) {
            const ptrdiff_t r = cur + d;
            if (r != prev && grid.on[size_t(r)]) return r;
        }
        return ptrdiff_t(-1);
    };
    std::vector<Chain> chains;
    for (ptrdiff_t n : pixels) {
        if (!is_node(n)) continue;
        if (degree(n) == 0) {
            chains.push_back({{n}, false});
            continue;
        }
        for (ptrdiff_t d : grid.around) {
            const ptrdiff_t q = n + d;
            if (!grid.on[size_t(q)]) continue;
            if (is_node(q)) {
                // Two nodes side by side: once, and not inside one knot.
                if (n < q && !junctions.same_knot(n, q)) chains.push_back({{n, q}, false});
                continue;
            }
            if (walked(q)) continue;
            Chain c{{n, q}, false};
            grid.on[size_t(q)] |= kWalked;
            ptrdiff_t prev = n, cur = q;
            for (;;) {
                const ptrdiff_t next = next_of(cur, prev);
                if (next < 0) break;
                c.pixels.push_back(next);
                if (is_node(next) || walked(next)) break;
                grid.on[size_t(next)] |= kWalked;
                prev = cur;
                cur = next;
            }
            chains.push_back(std::move(c));
        }
    }
    // What is left is closed loops of degree-2 pixels.
    for (ptrdiff_t p : pixels) {
        if (walked(p) || is_node(p)) continue;
        Chain c{{p}, false};
        grid.on[size_t(p)] |= kWalked;
        ptrdiff_t prev = -1, cur = p;
        for (;;) {
            ptrdiff_t next = -1;
            for (ptrdiff_t d : grid.around) {
                const ptrdiff_t r = cur + d;
                if (r != prev && grid.on[size_t(r)] && (!walked(r) || (r == p && c.pixels.size() > 2))) {
                    next = r;
                    break;
                }
            }
            if (next < 0) break;
            c.pixels.push_back(next);
            if (next == p) break;
            grid.on[size_t(next)] |= kWalked;
            prev = cur;
            cur = next;
        }
        c.closed = c.pixels.size() > 2 && c.pixels.back() == p;
        chains.push_back(std::move(c));
    }
    // Spurs: a chain from an end to a junction, no longer than spur_px.
    std::vector<Chain> kept;
    kept.reserve(chains.size());
    for (Chain& c : chains) {
        const bool spur = !c.closed && c.pixels.size() >= 2 &&
                          ((degree(c.pixels.front()) == 1 && degree(c.pixels.back()) >= 3) ||
                           (degree(c.pixels.back()) == 1 && degree(c.pixels.front()) >= 3)) &&
                          chain_length(grid, c) <= spur_px;
        if (spur)
            ++spurs_cut;
        else
            kept.push_back(std::move(c));
    }
    return kept;
}

// Step 6 over points [first, last] of `p`: the indices kept, `last` excluded.
void douglas_peucker(const std::vector<Vec2>& p, size_t first, size_t last, float tolerance,
                     std::vector<size_t>& keep) {
    // Scratch kept by each thread: a frame has thousands of chains.
    thread_local std::vector<std::pair<size_t, size_t>> stack;
    thread_local std::vector<uint8_t> mark;
    stack.assign(1, {first, last});
    mark.assign(p.size(), 0);
    mark[first] = mark[last] = 1;
    while (!stack.empty()) {
        auto [a, b] = stack.back();
        stack.pop_back();
        if (b <= a + 1) continue;
        const Vec2 ab = p[b] - p[a];
        const float len = glm::length(ab);
        float worst = -1.0f;
        size_t at_worst = a;
        for (size_t i = a + 1; i < b; ++i) {
            const Vec2 ap = p[i] - p[a];
            const float d = len > 0.0f ? std::fabs(ab.x * ap.y - ab.y * ap.x) / len : glm::length(ap);
            if (d > worst) worst = d, at_worst = i;
        }
        if (worst > tolerance) {
            mark[at_worst] = 1;
            stack.push_back({a, at_worst});
            stack.push_back({at_worst, b});
        }
    }
    for (size_t i = first; i < last; ++i)
        if (mark[i]) keep.push_back(i);
}

// Steps 5 and 6 for one chain.
Polyline finish_chain(const Grid& grid, const Plane& s, const Chain& c, const Junctions& junctions,
                      const CentreLineOptions& o, const std::string& kind) {
    const size_t n = c.pixels.size();
    thread_local std::vector<Vec2> pts, moved;  // scratch kept by each thread
    pts.resize(n);
    for (size_t k = 0; k < n; ++k)
        pts[k] = Vec2(float(grid.x_of(c.pixels[k])) + 0.5f, float(grid.y_of(c.pixels[k])) + 0.5f);
    // A closed chain repeats its first pixel last: the distinct points are
    // [0, m) and neighbours wrap around them.
    const size_t m = c.closed ? n - 1 : n;
    moved.assign(pts.begin(), pts.end());
    if (m >= 2) {
        for (size_t k = 0; k < m; ++k) {
            if (degree(grid, c.pixels[k]) >= 3) continue;  // junctions: their knot's point
            auto point = [&](ptrdiff_t j) {
                if (c.closed) return pts[size_t(((j % ptrdiff_t(m)) + ptrdiff_t(m)) % ptrdiff_t(m))];
                return pts[size_t(std::clamp<ptrdiff_t>(j, 0, ptrdiff_t(m) - 1))];
            };
            const Vec2 t = point(ptrdiff_t(k) + 2) - point(ptrdiff_t(k) - 2);
            const float len = glm::length(t);
            if (!(len > 0.0f)) continue;
            const Vec2 normal(-t.y / len, t.x / len);
            const float centre = sample(s, pts[k]);
            float sum = centre, moment = 0.0f;
            for (int side = -1; side <= 1; side += 2) {
                float prev = centre;
                for (int step = 1; step <= 2; ++step) {
                    const float v = sample(s, pts[k] + float(side * step) * normal);
                    if (v < o.low || v > prev) break;
                    sum += v;
                    moment += float(side * step) * v;
                    prev = v;
                }
            }
            if (sum > 0.0f) moved[k] = pts[k] + std::clamp(moment / sum, -1.5f, 1.5f) * normal;
        }
        if (c.closed) moved[n - 1] = moved[0];
    }
    // A chain's ends at a junction meet its other chains at the knot's point.
    for (size_t k : {size_t(0), n - 1})
        if (const Vec2* knot = junctions.point(c.pixels[k])) moved[k] = *knot;
    Polyline line;
    line.kind = kind;
    if (n <= 2) {
        line.points = moved;
        return line;
    }
    thread_local std::vector<size_t> keep;
    keep.clear();
    if (c.closed) {
        // Split at the point farthest from the first, each half simplified.
        size_t far = 1;
        for (size_t k = 1; k < m; ++k)
            if (glm::length(moved[k] - moved[0]) > glm::length(moved[far] - moved[0])) far = k;
        douglas_peucker(moved, 0, far, o.simplify_px, keep);
        douglas_peucker(moved, far, n - 1, o.simplify_px, keep);
    } else {
        douglas_peucker(moved, 0, n - 1, o.simplify_px, keep);
    }
    keep.push_back(n - 1);
    line.points.reserve(keep.size());
    for (size_t k : keep) line.points.push_back(moved[k]);
    return line;
}

// Step 7: a line whose strength wavers about `low` breaks into dashes (a
// lid's seam, a crease across a coarse mesh's facets). Two free ends (end
// pixels, not junctions) of different chains at most `gap` apart, each
// pointing at the other within 30 degrees (its direction over its last
// three pixels), are joined, the closest pairs first. Returns the joins made.
int64_t link_gaps(std::vector<Polyline>& lines, const std::vector<std::array<bool, 2>>& free_end, float gap) {
    if (!(gap > 0.0f)) return 0;
    struct End {
        uint32_t line;
        uint8_t side;  // 0: the front, 1: the back
        Vec2 p, out;   // position, outward direction
    };
    std::vector<End> ends;
    for (size_t i = 0; i < lines.size(); ++i) {
        const auto& pts = lines[i].points;
        if (pts.size() < 2 || pts.front() == pts.back()) continue;  // dots and closed loops
        for (uint8_t side = 0; side < 2; ++side) {
            if (!free_end[i][side]) continue;
            const Vec2 p = side ? pts.back() : pts.front();
            // The point three pixels in (or the far end): Douglas-Peucker kept few.
            Vec2 q = side ? pts.front() : pts.back();
            for (size_t k = 1; k < pts.size(); ++k) {
                const Vec2 c = side ? pts[pts.size() - 1 - k] : pts[k];
                if (glm::length(c - p) >= 3.0f) {
                    q = c;
                    break;
                }
            }
            const float len = glm::length(p - q);
            if (len > 0.0f) ends.push_back({uint32_t(i), side, p, (p - q) / len});
        }
    }
    constexpr float kCos30 = 0.8660254f;
    struct Pair {
        float d;
        uint32_t a, b;  // into ends
    };
    std::vector<Pair> pairs;
    // Ends by grid cell of `gap`: each end looks in its cell and the eight around.
    std::unordered_map<int64_t, std::vector<uint32_t>> cells;
    auto cell = [&](Vec2 p, int dx, int dy) {
        return (int64_t(std::floor(p.x / gap)) + dx) * 1000003 + (int64_t(std::floor(p.y / gap)) + dy);
    };
    for (uint32_t k = 0; k < ends.size(); ++k) cells[cell(ends[k].p, 0, 0)].push_back(k);
    for (uint32_t a = 0; a < ends.size(); ++a)
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
                const auto it = cells.find(cell(ends[a].p, dx, dy));
                if (it == cells.end()) continue;
                for (uint32_t b : it->second) {
                    if (b <= a || ends[a].line == ends[b].line) continue;
                    const Vec2 v = ends[b].p - ends[a].p;
                    const float d = glm::length(v);
                    if (!(d <= gap)) continue;
                    if (d > 0.0f && (glm::dot(ends[a].out, v / d) < kCos30 || glm::dot(ends[b].out, -v / d) < kCos30))
                        continue;
                    pairs.push_back({d, a, b});
                }
            }
    std::sort(pairs.begin(), pairs.end(),
              [](const Pair& x, const Pair& y) { return std::tie(x.d, x.a, x.b) < std::tie(y.d, y.a, y.b); });
    // Each end joins once; a line's two ends may both join. The joins form
    // paths of lines, each assembled once from its first line.
    std::vector<int64_t> partner(ends.size(), -1);
    std::vector<std::array<int64_t, 2>> end_of(lines.size(), {-1, -1});
    for (uint32_t k = 0; k < ends.size(); ++k) end_of[ends[k].line][ends[k].side] = k;
    // Joining must not close a path into a loop through other lines: a
    // union-find of lines says whether two are already in one path.
    std::vector<uint32_t> root(lines.size());
    for (uint32_t i = 0; i < root.size(); ++i) root[i] = i;
    auto find = [&](uint32_t i) {
        while (root[i] != i) i = root[i] = root[root[i]];
        return i;
    };
    int64_t joins = 0;
    for (const Pair& pr : pairs) {
        if (partner[pr.a] >= 0 || partner[pr.b] >= 0) continue;
        const uint32_t ra = find(ends[pr.a].line), rb = find(ends[pr.b].line);
        if (ra == rb) continue;
        root[ra] = rb;
        partner[pr.a] = pr.b;
        partner[pr.b] = pr.a;
        ++joins;
    }
    if (!joins) return 0;
    std::vector<Polyline> joined;
    std::vector<uint8_t> used(lines.size(), 0);
    for (size_t i = 0; i < lines.size(); ++i) {
        if (used[i]) continue;
        // Start from a path's end: a line whose front (or back) has no partner.
        const int64_t front = end_of[i][0], back = end_of[i][1];
        const bool front_free = front < 0 || partner[size_t(front)] < 0;
        const bool back_free = back < 0 || partner[size_t(back)] < 0;
        if (!front_free && !back_free) continue;  // inside a path: reached from its end
        Polyline path;
        path.kind = lines[i].kind;
        path.detector = lines[i].detector;
        size_t line = i;
        bool forward = front_free;  // walk the line front to back
        for (;;) {
            used[line] = 1;
            const auto& pts = lines[line].points;
            if (forward)
                path.points.insert(path.points.end(), pts.begin(), pts.end());
            else
                path.points.insert(path.points.end(), pts.rbegin(), pts.rend());
            const int64_t exit = end_of[line][forward ? 1 : 0];
            if (exit < 0 || partner[size_t(exit)] < 0) break;
            const End& next = ends[size_t(partner[size_t(exit)])];
            line = next.line;
            forward = next.side == 0;
        }
        joined.push_back(std::move(path));
    }
    for (size_t i = 0; i < lines.size(); ++i)
        if (!used[i]) joined.push_back(std::move(lines[i]));  // cannot happen: every path has two ends
    lines = std::move(joined);
    return joins;
}

}  // namespace

std::vector<Polyline> centre_lines(const Plane& strength, const CentreLineOptions& o, const std::string& kind,
                                   CentreLineStats* stats, const std::vector<Rect>& regions) {
    if (!(o.high > 0.0f) || !std::isfinite(o.high) || !(o.low > 0.0f) || !(o.low <= o.high) ||
        !(o.simplify_px >= 0.0f) || !(o.spur_px >= 0.0f))
        throw Error(located("centre_lines", "options",
                            "need 0 < low <= high and simplify, spur >= 0; got high " + std::to_string(o.high) +
                                ", low " + std::to_string(o.low)));
    const int w = strength.width(), h = strength.height();
    std::vector<Polyline> out;
    if (w <= 0 || h <= 0) return out;
    const std::vector<Rect> where = regions_or_all(regions, w, h, "centre_lines");
    Grid grid(w, h);

    // Step 1 and step 2's seeds: the ridge pixels >= low (on = 1; = 3 when
    // also >= high), listed region by region. A row's values are tested
    // sixteen at a time first: most of a row is below low.
    std::vector<std::vector<ptrdiff_t>> ridge(where.size());
    tbb::enumerable_thread_specific<int64_t> candidates(0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, where.size()), [&](const tbb::blocked_range<size_t>& r) {
        const float low = o.low, high = o.high;
        int64_t count = 0;
        for (size_t k = r.begin(); k < r.end(); ++k) {
            const Rect& rect = where[k];
            std::vector<ptrdiff_t>& list = ridge[k];
            for (int y = rect.y0; y < rect.y1; ++y) {
                const float* __restrict row = strength.row(y);
                for (int x0 = rect.x0; x0 < rect.x1; x0 += 16) {
                    const int x1 = std::min(x0 + 16, rect.x1);
                    int any = 0;
                    for (int x = x0; x < x1; ++x) any |= int(row[x] >= low);
                    if (!any) continue;
                    for (int x = x0; x < x1; ++x) {
                        const float v = row[x];
                        if (!(v >= low)) continue;
                        ++count;
                        if (!is_ridge(strength, x, y, v)) continue;
                        const ptrdiff_t i = grid.index(x, y);
                        grid.on[size_t(i)] = v >= high ? 3 : 1;
                        list.push_back(i);
                    }
                }
            }
        }
        candidates.local() += count;
    });

    // Step 2: grow from the seeds (3) through the weak ridge pixels (1 -> 3);
    // then the pixels kept, in the ridge lists' order, are on (1), the others off.
    std::vector<ptrdiff_t> stack;
    for (const auto& list : ridge)
        for (ptrdiff_t i : list) {
            if (grid.on[size_t(i)] != 3) continue;
            stack.push_back(i);
            while (!stack.empty()) {
                const ptrdiff_t p = stack.back();
                stack.pop_back();
                for (ptrdiff_t d : grid.around) {
                    const ptrdiff_t q = p + d;
                    if (grid.on[size_t(q)] == 1) {
                        grid.on[size_t(q)] = 3;
                        stack.push_back(q);
                    }
                }
            }
        }
    std::vector<ptrdiff_t> pixels;
    for (const auto& list : ridge)
        for (ptrdiff_t i : list) {
            const bool kept = grid.on[size_t(i)] == 3;
            grid.on[size_t(i)] = kept ? 1 : 0;
            if (kept) pixels.push_back(i);
        }
    const int64_t kept = int64_t(pixels.size());

    // Step 3: Zhang-Suen. Each sub-pass picks its pixels on the set as it
    // was when the sub-pass began (picking as it goes would eat a band from
    // its first corner to its far end); they then go one at a time, each only
    // while it is still simple and not an end, so no piece of the set ever
    // vanishes (as Zhang-Suen alone does to a 2x2 square or a two-pixel
    // diagonal).
    auto compact = [&] {
        pixels.erase(std::remove_if(pixels.begin(), pixels.end(), [&](ptrdiff_t p) { return !grid.on[size_t(p)]; }),
                     pixels.end());
    };
    // A pixel's test depends on its eight neighbours only, so after the
    // first full pass of a test only the neighbours of removed pixels are
    // tested again: each test (the two sub-passes, the clean-up) keeps a
    // list of the pixels to test, flagged in `on` (bit 1 + test) so none is
    // listed twice, in the order they were listed (the set's, then the
    // removals'): the same for any thread count.
    std::array<std::vector<ptrdiff_t>, 3> dirty;
    auto mark_dirty = [&](ptrdiff_t p, int test) {
        const uint8_t flag = uint8_t(2u << test);
        if (grid.on[size_t(p)] & flag) return;
        grid.on[size_t(p)] |= flag;
        dirty[size_t(test)].push_back(p);
    };
    std::vector<ptrdiff_t> picked, list;
    // Picks of `test` among its listed pixels, then removes those still
    // simple and not ends, one by one, listing their neighbours for every
    // test. (Picking in parallel cost more than it saved: the lists are short
    // after the first pass; bench/figures/issue23/README.md.)
    auto run_test = [&](int test) {
        list.swap(dirty[size_t(test)]);
        dirty[size_t(test)].clear();
        const uint8_t flag = uint8_t(2u << test), which = uint8_t(1u << test);
        for (ptrdiff_t p : list) grid.on[size_t(p)] &= uint8_t(~flag);
        picked.clear();
        for (ptrdiff_t p : list)
            if (grid.on[size_t(p)] && (kRemovable.table[grid.neighbours(p)] & which)) picked.push_back(p);
        bool removed = false;
        for (ptrdiff_t p : picked) {
            if (!(kRemovable.table[grid.neighbours(p)] & 4)) continue;
            grid.on[size_t(p)] = 0;
            removed = true;
            for (ptrdiff_t d : grid.around)
                if (grid.on[size_t(p + d)])
                    for (int t = 0; t < 3; ++t) mark_dirty(p + d, t);
        }
        return removed;
    };
    for (auto& d : dirty) d.reserve(pixels.size());
    for (ptrdiff_t p : pixels)
        for (int t = 0; t < 3; ++t) mark_dirty(p, t);
    while (!dirty[0].empty() || !dirty[1].empty()) {
        run_test(0);
        run_test(1);
    }
    // The simple points Zhang-Suen leaves (the corners of staircases): a
    // chain is then one pixel thin in the 8-connected sense, every pixel
    // between its ends of degree 2.
    while (!dirty[2].empty()) run_test(2);
    compact();

    for (ptrdiff_t p : pixels) grid.on[size_t(p)] = uint8_t(1 + std::popcount(grid.neighbours(p)));
    int64_t spurs = 0;
    const Junctions junctions = find_junctions(grid, pixels);
    const std::vector<Chain> chains = trace(grid, pixels, junctions, o.spur_px, spurs);
    out.resize(chains.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, chains.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i)
            out[i] = finish_chain(grid, strength, chains[i], junctions, o, kind);
    });
    std::vector<std::array<bool, 2>> free_end(chains.size());
    for (size_t i = 0; i < chains.size(); ++i)
        for (int side = 0; side < 2; ++side) {
            const ptrdiff_t p = side ? chains[i].pixels.back() : chains[i].pixels.front();
            free_end[i][size_t(side)] = !chains[i].closed && degree(grid, p) == 1;
        }
    const int64_t joins = link_gaps(out, free_end, o.gap_px);
    // Every byte set was a ridge pixel's: cleared, the grid is kept for the next call.
    for (const auto& list : ridge)
        for (ptrdiff_t i : list) grid.on[size_t(i)] = 0;
    grid.cleared = true;
    if (stats) {
        stats->candidates = candidates.combine(std::plus<int64_t>());
        stats->kept = kept;
        stats->centre = int64_t(pixels.size());
        stats->spurs_cut = spurs;
        stats->gaps_joined = joins;
    }
    return out;
}

float otsu_threshold(const Plane& strength, const Plane& depth, const std::vector<Rect>& regions) {
    const int w = strength.width(), h = strength.height();
    if (depth.width() != w || depth.height() != h)
        throw Error(located("otsu_threshold", "depth", "differs in size from the strength"));
    const std::vector<Rect> where = regions_or_all(regions, w, h, "otsu_threshold");
    // f(strength row, depth row, x0, x1, step) over every other row of every
    // region, every other pixel of it: a quarter of the pixels is a sample of
    // hundreds of thousands at 1080p, and the three passes over all of them
    // cost as much as tracing the lines.
    constexpr int kStep = 2;
    auto for_rows = [&](auto&& f) {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, where.size()), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t k = r.begin(); k < r.end(); ++k)
                for (int y = where[k].y0 + (where[k].y0 & 1); y < where[k].y1; y += kStep)
                    f(strength.row(y), depth.row(y), where[k].x0 + (where[k].x0 & 1), where[k].x1);
        });
    };
    // Pass 1: the largest strength; pass 2: a fine histogram over [0, max]
    // for the 99.9th percentile; pass 3: the histogram Otsu splits, over
    // [0, that percentile] (the few strongest pixels, such as depth steps
    // at silhouettes, would otherwise squeeze every other value into its
    // first bins).
    auto histogram = [&](float top, int bins) {
        tbb::enumerable_thread_specific<std::vector<int64_t>> local([bins] { return std::vector<int64_t>(size_t(bins), 0); });
        const float scale = float(bins) / top;
        for_rows([&](const float* s, const float* z, int x0, int x1) {
            std::vector<int64_t>& hist = local.local();
            for (int x = x0; x < x1; x += kStep)
                if (z[x] < INFINITY) hist[size_t(std::clamp(int(s[x] * scale), 0, bins - 1))] += 1;
        });
        std::vector<int64_t> sum(size_t(bins), 0);
        for (const auto& hist : local)
            for (int i = 0; i < bins; ++i) sum[size_t(i)] += hist[size_t(i)];
        return sum;
    };
    tbb::enumerable_thread_specific<float> maxima(0.0f);
    for_rows([&](const float* s, const float* z, int x0, int x1) {
        float& top = maxima.local();
        for (int x = x0; x < x1; x += kStep)
            if (z[x] < INFINITY) top = std::max(top, s[x]);
    });
    const float top = maxima.combine([](float a, float b) { return std::max(a, b); });
    if (!(top > 0.0f) || !std::isfinite(top)) return 0.0f;
    constexpr int kFine = 1 << 14, kBins = 1024;
    const std::vector<int64_t> fine = histogram(top, kFine);
    int64_t total = 0;
    for (int64_t c : fine) total += c;
    int64_t seen = 0;
    int last = kFine - 1;
    for (int i = 0; i < kFine; ++i) {
        seen += fine[size_t(i)];
        if (double(seen) >= 0.999 * double(total)) {
            last = i;
            break;
        }
    }
    const float range = top * float(last + 1) / float(kFine);
    const std::vector<int64_t> hist = histogram(range, kBins);
    // Otsu: the split that maximizes the between-class variance
    // w0 w1 (mu0 - mu1)^2, in bin units.
    double sum_all = 0.0;
    for (int i = 0; i < kBins; ++i) sum_all += double(i) * double(hist[size_t(i)]);
    double w0 = 0.0, sum0 = 0.0, best = -1.0;
    int split = 0;
    for (int i = 0; i < kBins - 1; ++i) {
        w0 += double(hist[size_t(i)]);
        sum0 += double(i) * double(hist[size_t(i)]);
        const double w1 = double(total) - w0;
        if (w0 <= 0.0 || w1 <= 0.0) continue;
        const double mu0 = sum0 / w0, mu1 = (sum_all - sum0) / w1;
        const double between = w0 * w1 * (mu0 - mu1) * (mu0 - mu1);
        if (between > best) best = between, split = i;
    }
    if (best < 0.0) return 0.0f;
    // The threshold is the upper edge of the last bin of the lower class.
    return range * float(split + 1) / float(kBins);
}

}  // namespace toonkit

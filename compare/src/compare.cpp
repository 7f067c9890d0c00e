// compare.cpp: the metrics of docs/design.md ("Metrics"), declared in
// toonkit/compare.h. What the definitions leave open is fixed here, once:
//
// - Covered: alpha (`A`, or Blender's `Alpha.V`) over 0.5. An image without `A` counts as covered
//   wherever its compared channel holds a value: everywhere for colours, where
//   the normal has a length in [0.5, 1.5] (a background of 0, or a black or
//   white background of a PNG normal map, has not), where the depth is finite,
//   positive and below 1e9 (Cycles writes 1e10 for no surface, toonkit +inf).
// - Interior (normals, depth): covered in both images and farther than 1 px
//   from every pixel that is not, distances between pixel centres; so all four
//   neighbours are covered in both. Outside the frame counts as neither.
// - Fill compares display-encoded colour (sRGB, what an 8-bit PNG stores):
//   MAE is the mean over the pixels and R G B of |ours - reference| x 255;
//   a pixel is in band disagreement when a channel differs by more than 2/255
//   (plus 1e-3 levels, so an 8-bit file's exact 2-level step, round-tripped
//   through float decoding, is not counted). The pixels measured are covered
//   in both and farther than 1 px from a line pixel of either image; a line
//   pixel is known only from toonkit's `edges.*` planes (an AOV EXR), so a
//   display image contributes none: compare a fill rendered without lines
//   (the report's legend says what was left out, or that nothing was).
// - Line strength: with the side's no-lines twin, the coverage of its lines
//   worked out from the two (twin_coverage); else the largest `edges.*` plane
//   when there is one (toonkit's AOV EXR: a plane for every detector), else
//   A x (1 - Y) with Y the linear Rec. 709 luminance of R G B (A = 1 when
//   absent: black lines on a plain light background), else A alone (lines in
//   alpha, as a Freestyle pass over a transparent film). A line pixel has a
//   strength over 0.5. Darkness is refused where it cannot be lines: when
//   most line pixels lie deep inside dark areas (refuse_a_filled_render).
//   Precision is the share of our line pixels at most t px from a reference
//   line pixel, recall the converse, F1 their harmonic mean;
//   the chamfer distance is the mean of the two directed mean distances. Two
//   empty line sets agree perfectly; the distance to an empty set is the
//   image diagonal (a finite stand-in for "no match anywhere").
// - Line widths (lines mode, issue 26): the ink's width at a line pixel is the
//   run of line pixels through its centre along the line's normal there
//   (line_widths): the normal is the minor principal axis of the line pixels
//   within 3 + 2d px (d: the pixel's distance to the nearest pixel that is
//   not a line), the run sampled every 0.05 px each way until it leaves the
//   ink. At every line pixel of either side with a line pixel of the other
//   within the tolerance, its width is set against the other side's at the
//   nearest such pixel (the mean of those equally near): width_error_median_px
//   and width_error_p90_px are nearest-rank quantiles of |ours - reference|
//   over those pixels, width_bias_px the median of ours - reference,
//   width_samples their count, our_ and reference_width_median_px the medians
//   of each side's own widths among them. Each pixel is a sample, so a wide
//   stretch weighs more than a thin one of the same length. Binarized ink
//   gives a straight band's width to within about a pixel (test_compare.cpp,
//   LineWidths), the same code for both images. With no matched pixel the
//   errors are the image diagonal, as a distance to nothing is.
// - Normals: `N.*` (world, Y up), `Normal.*` (Blender's world, Z up, turned
//   into Y up: (x, y, z) -> (x, z, -y)), `Nv.*` (camera), or R G B: a normal
//   map, signed as it is in an EXR (and in memory), encoded 0.5 + 0.5 n in a
//   display image (decoded n = 2c - 1 from the linear values read). The
//   component MAE is the mean over the pixels and X Y Z of |ours - reference|
//   of the vectors as decoded (normal_map against POV-Ray's I1 - I2). Both are
//   then normalised; the angle is atan2(|a x b|, a . b) in double (acos near 1
//   loses hundredths of a degree, the size of the bound). The 99th percentile
//   is the nearest-rank one.
// - Depth: `Z` or `Depth.V`; relative error |ours - reference| / reference.
#include "compare_internal.h"

#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/math.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <cstdio>

namespace toonkit {

using compare_detail::Comparison;
using compare_detail::ComparisonPictures;
using compare_detail::Mask;

CompareMode parse_compare_mode(const std::string& name) {
    if (name == "fill") return CompareMode::Fill;
    if (name == "lines") return CompareMode::Lines;
    if (name == "normals") return CompareMode::Normals;
    if (name == "depth") return CompareMode::Depth;
    if (name == "motion") return CompareMode::Motion;
    throw Error(located("", "--mode", "unknown comparison mode '" + name + "' (fill, lines, normals, depth, motion)"));
}

namespace compare_detail {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// One row or column: d[q] = min over sites p of (q - p)^2 + f[p]. Only the
// finite entries of f are parabolas of the lower envelope.
void squared_distance_1d(const std::vector<double>& f, std::vector<double>& d, std::vector<int>& v,
                         std::vector<double>& z) {
    const int n = int(f.size());
    int k = -1;
    for (int q = 0; q < n; ++q) {
        if (!std::isfinite(f[q])) continue;
        double s = -kInf;
        while (k >= 0) {
            const int p = v[k];
            s = ((f[q] + double(q) * q) - (f[p] + double(p) * p)) / (2.0 * (q - p));
            if (s > z[k]) break;
            --k;
        }
        ++k;
        v[k] = q;
        z[k] = k == 0 ? -kInf : s;
        z[k + 1] = kInf;
    }
    if (k < 0) {
        std::fill(d.begin(), d.end(), kInf);
        return;
    }
    int j = 0;
    for (int q = 0; q < n; ++q) {
        while (z[j + 1] < q) ++j;
        const double dq = q - v[j];
        d[q] = dq * dq + f[v[j]];
    }
}

}  // namespace

Plane distance_to(const Mask& sites, int width, int height) {
    std::vector<double> squared(size_t(width) * height);
    const int longest = std::max(width, height);
    std::vector<double> f, d;
    std::vector<int> v(longest);
    std::vector<double> z(longest + 1);
    f.resize(width);
    d.resize(width);
    for (int y = 0; y < height; ++y) {
        for (int x = 0; x < width; ++x) f[x] = sites[size_t(y) * width + x] ? 0.0 : kInf;
        squared_distance_1d(f, d, v, z);
        std::copy(d.begin(), d.end(), squared.begin() + size_t(y) * width);
    }
    f.resize(height);
    d.resize(height);
    Plane out(width, height);
    for (int x = 0; x < width; ++x) {
        for (int y = 0; y < height; ++y) f[y] = squared[size_t(y) * width + x];
        squared_distance_1d(f, d, v, z);
        for (int y = 0; y < height; ++y) out.at(x, y) = float(std::sqrt(d[y]));
    }
    return out;
}

namespace {

// One image being compared, with its name for messages.
struct Side {
    const PlaneSet& planes;
    const std::string& name;
    bool display;  // read from a display file (PNG ...): R G B normals are encoded
    const PlaneSet* twin = nullptr;  // lines: the same render without lines
    std::string twin_name;

    const Plane* find(const std::string& channel) const {
        auto it = planes.find(channel);
        return it == planes.end() ? nullptr : &it->second;
    }
    std::string channel_list() const {
        std::string out;
        for (const auto& [k, p] : planes) out += (out.empty() ? "" : " ") + k;
        return out.empty() ? "none" : out;
    }
    [[noreturn]] void missing(const std::string& what) const {
        throw Error(located(name, "", "no " + what + " (channels found: " + channel_list() + ")"));
    }
    const Plane* alpha() const {
        const Plane* a = find("A");
        return a ? a : find("Alpha.V");
    }
    // The planes R G B; false when any is absent.
    bool rgb(const Plane*& r, const Plane*& g, const Plane*& b) const {
        r = find("R");
        g = find("G");
        b = find("B");
        return r && g && b;
    }
};

int width_of(const Side& s) { return s.planes.begin()->second.width(); }
int height_of(const Side& s) { return s.planes.begin()->second.height(); }

// Every plane of one image has that image's size: the metrics index all of
// them with one width and height.
void check_plane_sizes(const Side& side) {
    const auto& [first_name, first] = *side.planes.begin();
    for (const auto& [name, plane] : side.planes)
        if (plane.width() != first.width() || plane.height() != first.height())
            throw Error(located(side.name, "", "channel '" + name + "' is " + std::to_string(plane.width()) + "x" +
                                                   std::to_string(plane.height()) + " but '" + first_name + "' is " +
                                                   std::to_string(first.width()) + "x" +
                                                   std::to_string(first.height()) +
                                                   ": the channels of one image must have one size"));
}

void check_sizes(const Side& ours, const Side& ref) {
    if (ours.planes.empty()) ours.missing("channels at all");
    if (ref.planes.empty()) ref.missing("channels at all");
    check_plane_sizes(ours);
    check_plane_sizes(ref);
    const int w = width_of(ours), h = height_of(ours);
    if (w != width_of(ref) || h != height_of(ref))
        throw Error(located(ours.name, "",
                            "is " + std::to_string(w) + "x" + std::to_string(h) + " but " + ref.name + " is " +
                                std::to_string(width_of(ref)) + "x" + std::to_string(height_of(ref)) +
                                ": images of different sizes cannot be compared"));
    for (const Side* side : {&ours, &ref}) {
        if (!side->twin) continue;
        const Side twin{*side->twin, side->twin_name, side->display, nullptr, {}};
        if (twin.planes.empty()) twin.missing("channels at all");
        check_plane_sizes(twin);
        if (width_of(twin) != w || height_of(twin) != h)
            throw Error(located(twin.name, "",
                                "is " + std::to_string(width_of(twin)) + "x" + std::to_string(height_of(twin)) +
                                    " but " + side->name + ", whose no-lines twin it is, is " + std::to_string(w) +
                                    "x" + std::to_string(h)));
    }
}

// A covered where alpha is over 0.5, or everywhere when there is no alpha.
Mask alpha_coverage(const Side& s, size_t n) {
    const Plane* a = s.alpha();
    Mask m(n, 1);
    if (a)
        for (size_t i = 0; i < n; ++i) m[i] = a->data()[i] > 0.5f;
    return m;
}

Mask both(const Mask& a, const Mask& b) {
    Mask m(a.size());
    for (size_t i = 0; i < a.size(); ++i) m[i] = a[i] && b[i];
    return m;
}

Mask interior_of(const Mask& covered_both, int w, int h) {
    Mask outside(covered_both.size());
    for (size_t i = 0; i < outside.size(); ++i) outside[i] = !covered_both[i];
    const Plane d = distance_to(outside, w, h);
    Mask m(covered_both.size());
    for (size_t i = 0; i < m.size(); ++i) m[i] = covered_both[i] && d.data()[i] > 1.0f;
    return m;
}

void set_pixel(ImageRGBA& img, size_t i, float r, float g, float b, float a = 1.0f) {
    float* p = img.data() + i * 4;
    p[0] = r;
    p[1] = g;
    p[2] = b;
    p[3] = a;
}

// Where nothing was measured, the difference picture shows this dark blue.
constexpr float kUnmeasured[3] = {0.05f, 0.05f, 0.25f};

double encoded(float linear) { return double(linear_to_srgb(linear)); }

// ---- fill ------------------------------------------------------------------

// Pixels on a line in toonkit's `edges.*` planes (strength over 0.5).
Mask edge_pixels(const Side& s, size_t n) {
    Mask m(n, 0);
    for (const auto& [k, p] : s.planes)
        if (k.rfind("edges.", 0) == 0)
            for (size_t i = 0; i < n; ++i) m[i] = m[i] || p.data()[i] > 0.5f;
    return m;
}

Comparison compare_fill(const Side& ours, const Side& ref, bool with_pictures) {
    const int w = width_of(ours), h = height_of(ours);
    const size_t n = size_t(w) * h;
    const Plane *r[2], *g[2], *b[2];
    if (!ours.rgb(r[0], g[0], b[0])) ours.missing("colour channels R G B to compare in fill mode");
    if (!ref.rgb(r[1], g[1], b[1])) ref.missing("colour channels R G B to compare in fill mode");

    const Mask cov_ours = alpha_coverage(ours, n), cov_ref = alpha_coverage(ref, n);
    size_t inter = 0, uni = 0;
    for (size_t i = 0; i < n; ++i) {
        inter += cov_ours[i] && cov_ref[i];
        uni += cov_ours[i] || cov_ref[i];
    }

    Mask lines = edge_pixels(ours, n);
    const Mask ref_lines = edge_pixels(ref, n);
    for (size_t i = 0; i < n; ++i) lines[i] = lines[i] || ref_lines[i];
    const Plane line_distance = distance_to(lines, w, h);

    Comparison c;
    if (with_pictures) c.pictures.difference = ImageRGBA(w, h);
    size_t measured = 0, disagreeing = 0, uncovered = 0, near_lines = 0;
    double sum_abs = 0.0;
    for (size_t i = 0; i < n; ++i) {
        const bool covered = cov_ours[i] && cov_ref[i];
        const bool counted = covered && line_distance.data()[i] > 1.0f;
        uncovered += !covered;
        near_lines += covered && !counted;
        if (!counted) {
            if (with_pictures) set_pixel(c.pictures.difference, i, kUnmeasured[0], kUnmeasured[1], kUnmeasured[2]);
            continue;
        }
        double largest = 0.0;
        for (int ch = 0; ch < 3; ++ch) {
            const Plane* const* planes = ch == 0 ? r : (ch == 1 ? g : b);
            const double diff = std::abs(encoded(planes[0]->data()[i]) - encoded(planes[1]->data()[i])) * 255.0;
            sum_abs += diff;
            largest = std::max(largest, diff);
        }
        ++measured;
        disagreeing += largest > 2.0 + 1e-3;
        if (with_pictures) {
            // 16 levels of difference show as white; a disagreeing pixel is red.
            const float grey = float(std::min(1.0, largest / 16.0));
            if (largest > 2.0 + 1e-3)
                set_pixel(c.pictures.difference, i, std::max(grey, 0.6f), grey * 0.3f, grey * 0.3f);
            else
                set_pixel(c.pictures.difference, i, grey, grey, grey);
        }
    }
    if (measured == 0)
        throw Error(located(ours.name, "", "no pixel is covered in both it and " + ref.name +
                                               " away from lines: nothing to compare in fill mode"));
    c.metrics["mae_8bit"] = sum_abs / (3.0 * double(measured));
    c.metrics["band_disagreement"] = double(disagreeing) / double(measured);
    c.metrics["coverage_iou"] = uni == 0 ? 1.0 : double(inter) / double(uni);
    c.metrics["pixels"] = double(measured);
    if (with_pictures) {
        for (int s = 0; s < 2; ++s) {
            ImageRGBA img(w, h);
            const Plane* a = (s == 0 ? ours : ref).alpha();
            for (size_t i = 0; i < n; ++i)
                set_pixel(img, i, float(encoded(r[s]->data()[i])), float(encoded(g[s]->data()[i])),
                          float(encoded(b[s]->data()[i])), a ? std::clamp(a->data()[i], 0.0f, 1.0f) : 1.0f);
            (s == 0 ? c.pictures.ours : c.pictures.reference) = std::move(img);
        }
        // The legend says what was left out of this comparison, and why, or
        // that nothing was: a display image without alpha is covered
        // everywhere and has no line pixels, so its background and its lines
        // are measured as fill.
        c.pictures.legend = "grey: largest channel difference, 16/255 or more is white; red: more than 2/255 "
                            "(band disagreement); ";
        if (uncovered + near_lines == 0) {
            c.pictures.legend += "every pixel was measured: neither image has alpha marking its background nor "
                                 "edges.* masks marking its lines, so its background and any lines count as fill "
                                 "(render the fills without lines and over a transparent background, \"background\": "
                                 "[1, 1, 1, 0], to leave them out)";
        } else {
            std::string why;
            if (uncovered) why += std::to_string(uncovered) + " px not covered in both (alpha 0.5 or less)";
            if (near_lines)
                why += (why.empty() ? "" : ", ") + std::to_string(near_lines) +
                       " px within 1 px of a line of an edges.* mask";
            c.pictures.legend += "dark blue: not measured (" + why + ")";
        }
    }
    return c;
}

// ---- lines -----------------------------------------------------------------

// Where a side's line strength came from.
enum class LineSource { Masks, Twin, Darkness, Alpha };

// The line coverage of a render from its no-lines twin. Compositing is
// linear: with premultiplied colour and alpha as one 4-vector, the render is
// O = L K + (1 - L) U, U the twin (the fill over the background) and K the
// line colour at alpha 1, so U - O = L (U - K) and L is the projection of
// U - O on U - K. Where the twin has the line's own colour there is nothing
// to see a line by, and L is 0.
Plane twin_coverage(const Side& s, Vec3 ink, int w, int h) {
    const size_t n = size_t(w) * h;
    const Side twin{*s.twin, s.twin_name, s.display, nullptr, {}};
    const Plane *r[2], *g[2], *b[2];
    if (!s.rgb(r[0], g[0], b[0])) s.missing("colour channels R G B to find its lines against its twin");
    if (!twin.rgb(r[1], g[1], b[1])) twin.missing("colour channels R G B to find the lines of " + s.name);
    const Plane* a[2] = {s.alpha(), twin.alpha()};
    Plane out(w, h, 0.0f);
    for (size_t i = 0; i < n; ++i) {
        double o[4], u[4];
        for (int k = 0; k < 2; ++k) {
            double* v = k == 0 ? o : u;
            v[3] = a[k] ? double(a[k]->data()[i]) : 1.0;
            v[0] = double(r[k]->data()[i]) * v[3];
            v[1] = double(g[k]->data()[i]) * v[3];
            v[2] = double(b[k]->data()[i]) * v[3];
        }
        const double e[4] = {u[0] - ink.x, u[1] - ink.y, u[2] - ink.z, u[3] - 1.0};
        double along = 0.0, norm = 0.0;
        for (int c = 0; c < 4; ++c) {
            along += (u[c] - o[c]) * e[c];
            norm += e[c] * e[c];
        }
        // Below about 1/100 of the way from the line colour: not enough
        // contrast to say how much line there is.
        if (norm > 1e-4) out.data()[i] = float(std::clamp(along / norm, 0.0, 1.0));
    }
    return out;
}

Plane line_strength(const Side& s, int w, int h, Vec3 ink, LineSource& source) {
    const size_t n = size_t(w) * h;
    if (s.twin) {
        source = LineSource::Twin;
        return twin_coverage(s, ink, w, h);
    }
    Plane out(w, h, 0.0f);
    bool from_edges = false;
    for (const auto& [k, p] : s.planes) {
        if (k.rfind("edges.", 0) != 0) continue;
        from_edges = true;
        for (size_t i = 0; i < n; ++i) out.data()[i] = std::max(out.data()[i], p.data()[i]);
    }
    if (from_edges) {
        source = LineSource::Masks;
        return out;
    }
    const Plane *r, *g, *b;
    const Plane* a = s.alpha();
    if (s.rgb(r, g, b)) {
        for (size_t i = 0; i < n; ++i) {
            const float y = 0.2126f * r->data()[i] + 0.7152f * g->data()[i] + 0.0722f * b->data()[i];
            out.data()[i] = (a ? a->data()[i] : 1.0f) * (1.0f - y);
        }
        source = LineSource::Darkness;
        return out;
    }
    if (a) {
        source = LineSource::Alpha;
        return *a;
    }
    s.missing("line channels (edges.*, R G B or A) to compare in lines mode");
}

// A line is thin: a picture of lines on a plain background has few line
// pixels deep inside a dark area, a render with its fill has its dark bands
// and ground there. Darker than half is a line pixel in lines mode; one more
// than kDeepPx from every lighter pixel lies in a dark area at least
// 2 kDeepPx + 1 px across, which a line of any width the compositor draws at
// up to about twice that still leaves rare.
constexpr float kDeepPx = 4.0f;

void refuse_a_filled_render(const Side& s, const Mask& line, int w, int h) {
    Mask light(line.size());
    size_t lines = 0;
    for (size_t i = 0; i < line.size(); ++i) {
        light[i] = !line[i];
        lines += line[i];
    }
    if (lines == 0) return;
    const Plane d = distance_to(light, w, h);
    size_t deep = 0;
    for (size_t i = 0; i < line.size(); ++i) deep += line[i] && d.data()[i] > kDeepPx;
    if (2 * deep <= lines) return;
    char share[32];
    std::snprintf(share, sizeof share, "%.0f%%", 100.0 * double(deep) / double(lines));
    throw Error(located(s.name, "",
                        std::string("looks like a render with its fill, not lines: ") + share + " of its " +
                            std::to_string(lines) + " dark pixels (what lines mode takes for lines) lie more than " +
                            std::to_string(int(kDeepPx)) +
                            " px inside a dark area. Lines mode reads lines on a plain light background, an alpha "
                            "line pass or an AOV EXR's edges.* masks; for a render with its fill, give the same "
                            "render without lines too (--twin for ours, --reference-twin for the reference)"));
}

}  // namespace

Plane line_strength(const PlaneSet& planes, const std::string& name) {
    if (planes.empty()) throw Error(located(name, "", "no channels at all"));
    const Side side{planes, name, false, nullptr, {}};
    check_plane_sizes(side);
    LineSource source;
    return line_strength(side, width_of(side), height_of(side), Vec3(0.0f), source);
}

// ---- line widths -------------------------------------------------------------

namespace {

// Farthest a width run goes (px) and its step: a run is the ink's extent
// along the normal, sampled every kRunStep px, so a width is known to that.
constexpr double kRunStep = 0.05;
constexpr double kRunMax = 64.0;

bool is_line(const Mask& line, int w, int h, double x, double y) {
    const int ix = int(std::floor(x)), iy = int(std::floor(y));
    return ix >= 0 && iy >= 0 && ix < w && iy < h && line[size_t(iy) * w + ix];
}

}  // namespace

Plane line_widths(const Mask& line, int w, int h) {
    Plane widths(w, h, 0.0f);
    Mask ground(line.size());
    for (size_t i = 0; i < line.size(); ++i) ground[i] = !line[i];
    const Plane depth = distance_to(ground, w, h);  // to the nearest pixel that is not a line
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const size_t i = size_t(y) * w + x;
            if (!line[i]) continue;
            // The line's direction: the principal axis of the line pixels in a disc
            // wider than the line is thick here.
            const double d = std::min(double(depth.data()[i]), kRunMax);
            const int r = int(std::ceil(3.0 + 2.0 * d));
            double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0, syy = 0.0, count = 0.0;
            for (int v = std::max(0, y - r); v <= std::min(h - 1, y + r); ++v)
                for (int u = std::max(0, x - r); u <= std::min(w - 1, x + r); ++u) {
                    const double du = u - x, dv = v - y;
                    if (du * du + dv * dv > double(r) * r || !line[size_t(v) * w + u]) continue;
                    sx += du;
                    sy += dv;
                    sxx += du * du;
                    sxy += du * dv;
                    syy += dv * dv;
                    count += 1.0;
                }
            sxx = sxx / count - (sx / count) * (sx / count);
            sxy = sxy / count - (sx / count) * (sy / count);
            syy = syy / count - (sy / count) * (sy / count);
            // The normal: the minor eigenvector of their covariance.
            const double tr = 0.5 * (sxx + syy), det = sxx * syy - sxy * sxy;
            const double minor = tr - std::sqrt(std::max(tr * tr - det, 0.0));
            double nx = sxy, ny = minor - sxx;  // (A - minor I) n = 0
            if (std::hypot(nx, ny) < 1e-12) {   // diagonal matrix: an axis
                nx = sxx <= syy ? 1.0 : 0.0;
                ny = sxx <= syy ? 0.0 : 1.0;
            }
            const double len = std::hypot(nx, ny);
            nx /= len;
            ny /= len;
            double run = 0.0;
            for (const double sign : {1.0, -1.0}) {
                double t = kRunStep;
                while (t < kRunMax && is_line(line, w, h, x + 0.5 + sign * t * nx, y + 0.5 + sign * t * ny)) t += kRunStep;
                run += t - 0.5 * kRunStep;
            }
            widths.data()[i] = float(run);
        }
    return widths;
}

namespace {

// The q-quantile by nearest rank: the ceil(q n)-th smallest (the first for q = 0).
double nearest_rank(std::vector<double> values, double q) {
    const size_t rank = size_t(std::ceil(q * double(values.size())));
    const size_t k = std::clamp<size_t>(rank, 1, values.size()) - 1;
    std::nth_element(values.begin(), values.begin() + ptrdiff_t(k), values.end());
    return values[k];
}

Comparison compare_lines(const Side& ours, const Side& ref, const CompareOptions& options, bool with_pictures) {
    const double tolerance = options.line_tolerance_px;
    if (!(tolerance >= 0.0) || !std::isfinite(tolerance))
        throw Error(located("", "--tolerance", "must be a finite distance >= 0 px, not " + std::to_string(tolerance)));
    const int w = width_of(ours), h = height_of(ours);
    const size_t n = size_t(w) * h;
    LineSource source[2];
    const Plane strength[2] = {line_strength(ours, w, h, options.line_color, source[0]),
                               line_strength(ref, w, h, options.line_color, source[1])};
    Mask line[2] = {Mask(n), Mask(n)};
    size_t count[2] = {0, 0};
    for (int s = 0; s < 2; ++s)
        for (size_t i = 0; i < n; ++i) count[s] += line[s][i] = strength[s].data()[i] > 0.5f;
    // Darkness is the lines only where nothing else is dark.
    for (int s = 0; s < 2; ++s)
        if (source[s] == LineSource::Darkness) refuse_a_filled_render(s == 0 ? ours : ref, line[s], w, h);
    const Plane distance[2] = {distance_to(line[0], w, h), distance_to(line[1], w, h)};
    const double diagonal = std::hypot(double(w), double(h));

    // matched[s]: line pixels of side s within the tolerance of the other side.
    size_t matched[2] = {0, 0};
    double distance_sum[2] = {0.0, 0.0};
    for (int s = 0; s < 2; ++s) {
        const Plane& other = distance[1 - s];
        for (size_t i = 0; i < n; ++i) {
            if (!line[s][i]) continue;
            const double d = std::min(double(other.data()[i]), diagonal);
            matched[s] += d <= tolerance;
            distance_sum[s] += d;
        }
    }
    Comparison c;
    const double precision = count[0] == 0 ? 1.0 : double(matched[0]) / double(count[0]);
    const double recall = count[1] == 0 ? 1.0 : double(matched[1]) / double(count[1]);
    c.metrics["precision"] = precision;
    c.metrics["recall"] = recall;
    c.metrics["f1"] = precision + recall > 0.0 ? 2.0 * precision * recall / (precision + recall) : 0.0;
    const double directed[2] = {count[0] == 0 ? (count[1] == 0 ? 0.0 : diagonal) : distance_sum[0] / double(count[0]),
                                count[1] == 0 ? (count[0] == 0 ? 0.0 : diagonal) : distance_sum[1] / double(count[1])};
    c.metrics["chamfer_px"] = 0.5 * (directed[0] + directed[1]);
    c.metrics["our_line_pixels"] = double(count[0]);
    c.metrics["reference_line_pixels"] = double(count[1]);
    c.metrics["tolerance_px"] = tolerance;
    // Widths: at every line pixel of either side with a line pixel of the
    // other within the tolerance, the other side's width at its nearest such
    // pixel (the mean of those at the nearest distance) against its own.
    const Plane width[2] = {line_widths(line[0], w, h), line_widths(line[1], w, h)};
    std::vector<double> abs_error, signed_error, side_width[2];
    const int reach = int(std::floor(tolerance));
    for (int s = 0; s < 2; ++s)
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const size_t i = size_t(y) * w + x;
                if (!line[s][i] || distance[1 - s].data()[i] > tolerance) continue;
                double nearest = kInf, sum = 0.0, tied = 0.0;
                for (int v = std::max(0, y - reach); v <= std::min(h - 1, y + reach); ++v)
                    for (int u = std::max(0, x - reach); u <= std::min(w - 1, x + reach); ++u) {
                        const size_t j = size_t(v) * w + u;
                        if (!line[1 - s][j]) continue;
                        const double d = std::hypot(double(u - x), double(v - y));
                        if (d > tolerance || d > nearest) continue;
                        if (d < nearest) nearest = d, sum = 0.0, tied = 0.0;
                        sum += width[1 - s].data()[j];
                        tied += 1.0;
                    }
                const double mine = width[s].data()[i], theirs = sum / tied;
                const double ours_minus_ref = s == 0 ? mine - theirs : theirs - mine;
                abs_error.push_back(std::abs(ours_minus_ref));
                signed_error.push_back(ours_minus_ref);
                side_width[s].push_back(mine);
            }
    // No matched pixel: the image diagonal, as for a distance to nothing.
    auto rank_or = [&](const std::vector<double>& v, double q) { return v.empty() ? diagonal : nearest_rank(v, q); };
    c.metrics["width_samples"] = double(abs_error.size());
    c.metrics["width_error_median_px"] = rank_or(abs_error, 0.5);
    c.metrics["width_error_p90_px"] = rank_or(abs_error, 0.9);
    c.metrics["width_bias_px"] = rank_or(signed_error, 0.5);
    c.metrics["our_width_median_px"] = rank_or(side_width[0], 0.5);
    c.metrics["reference_width_median_px"] = rank_or(side_width[1], 0.5);
    c.metrics["pixels"] = double(count[0] + count[1]);
    if (with_pictures) {
        ImageRGBA pic[2] = {ImageRGBA(w, h), ImageRGBA(w, h)};
        c.pictures.difference = ImageRGBA(w, h);
        for (size_t i = 0; i < n; ++i) {
            for (int s = 0; s < 2; ++s) {
                const float v = 1.0f - std::clamp(strength[s].data()[i], 0.0f, 1.0f);
                set_pixel(pic[s], i, v, v, v);
            }
            const bool ours_unmatched = line[0][i] && distance[1].data()[i] > tolerance;
            const bool ref_unmatched = line[1][i] && distance[0].data()[i] > tolerance;
            if (ours_unmatched && ref_unmatched)
                set_pixel(c.pictures.difference, i, 0.8f, 0.0f, 0.8f);
            else if (ours_unmatched)
                set_pixel(c.pictures.difference, i, 0.9f, 0.0f, 0.0f);
            else if (ref_unmatched)
                set_pixel(c.pictures.difference, i, 0.0f, 0.2f, 1.0f);
            else if (line[0][i] || line[1][i])
                set_pixel(c.pictures.difference, i, 0.35f, 0.35f, 0.35f);
            else
                set_pixel(c.pictures.difference, i, 1.0f, 1.0f, 1.0f);
        }
        c.pictures.ours = std::move(pic[0]);
        c.pictures.reference = std::move(pic[1]);
        c.pictures.legend = "grey: line pixels matched within the tolerance; red: ours with no reference line near "
                            "(lowers precision); blue: reference with none of ours near (lowers recall)";
    }
    return c;
}

// ---- normals ---------------------------------------------------------------

enum class NormalSpace { World, Camera, Encoded };

struct NormalField {
    std::vector<DVec3> raw;  // as decoded, before normalising
    std::vector<DVec3> n;
    Mask valid;
    NormalSpace space;
};

NormalField normals_of(const Side& s, size_t n, bool convert_blender_axes) {
    const Plane *x = nullptr, *y = nullptr, *z = nullptr;
    NormalField f;
    bool blender = false, encoded_rgb = false;
    for (const auto& [prefix, space] :
         {std::pair{std::string("N."), NormalSpace::World}, {"Normal.", NormalSpace::World},
          {"Nv.", NormalSpace::Camera}}) {
        x = s.find(prefix + "X");
        y = s.find(prefix + "Y");
        z = s.find(prefix + "Z");
        if (x && y && z) {
            f.space = space;
            blender = prefix == "Normal.";
            break;
        }
    }
    if (!(x && y && z)) {
        if (!s.rgb(x, y, z)) s.missing("normal channels (N.*, Normal.*, Nv.* or an R G B normal map)");
        f.space = NormalSpace::Encoded;
        encoded_rgb = s.display;
    }
    const Mask covered = alpha_coverage(s, n);
    f.raw.resize(n);
    f.n.resize(n);
    f.valid.resize(n);
    for (size_t i = 0; i < n; ++i) {
        DVec3 v(x->data()[i], y->data()[i], z->data()[i]);
        if (encoded_rgb) v = 2.0 * v - 1.0;
        if (blender && convert_blender_axes) v = DVec3(v.x, v.z, -v.y);
        f.raw[i] = v;
        const double len = glm::length(v);
        f.valid[i] = covered[i] && std::isfinite(len) && len >= 0.5 && len <= 1.5;
        f.n[i] = f.valid[i] ? v / len : DVec3(0.0);
    }
    return f;
}

float display_component(double c) { return float(std::clamp(0.5 + 0.5 * c, 0.0, 1.0)); }

Comparison compare_normals(const Side& ours, const Side& ref, const CompareOptions& options, bool with_pictures) {
    const int w = width_of(ours), h = height_of(ours);
    const size_t n = size_t(w) * h;
    const NormalField a = normals_of(ours, n, options.convert_blender_axes);
    const NormalField b = normals_of(ref, n, options.convert_blender_axes);
    if ((a.space == NormalSpace::World && b.space == NormalSpace::Camera) ||
        (a.space == NormalSpace::Camera && b.space == NormalSpace::World))
        throw Error(located(ours.name, "", "its normals are in " +
                                               std::string(a.space == NormalSpace::World ? "world" : "camera") +
                                               " space but " + ref.name + "'s are not: compare N with N, Nv with Nv"));
    const Mask interior = interior_of(both(a.valid, b.valid), w, h);
    std::vector<double> angles;
    double component_sum = 0.0;
    Comparison c;
    if (with_pictures) c.pictures.difference = ImageRGBA(w, h);
    for (size_t i = 0; i < n; ++i) {
        if (!interior[i]) {
            if (with_pictures) set_pixel(c.pictures.difference, i, kUnmeasured[0], kUnmeasured[1], kUnmeasured[2]);
            continue;
        }
        const double angle = glm::degrees(std::atan2(glm::length(glm::cross(a.n[i], b.n[i])), glm::dot(a.n[i], b.n[i])));
        angles.push_back(angle);
        const DVec3 d = glm::abs(a.raw[i] - b.raw[i]);
        component_sum += d.x + d.y + d.z;
        if (with_pictures) {
            const float grey = float(std::min(1.0, angle / 4.0));
            set_pixel(c.pictures.difference, i, grey, grey, grey);
        }
    }
    if (angles.empty())
        throw Error(located(ours.name, "", "no interior pixel has a normal in both it and " + ref.name +
                                               ": nothing to compare in normals mode"));
    double sum = 0.0, largest = 0.0;
    for (double v : angles) {
        sum += v;
        largest = std::max(largest, v);
    }
    c.metrics["angle_mean_deg"] = sum / double(angles.size());
    c.metrics["angle_p99_deg"] = nearest_rank(angles, 0.99);
    c.metrics["angle_max_deg"] = largest;
    c.metrics["component_mae"] = component_sum / (3.0 * double(angles.size()));
    c.metrics["pixels"] = double(angles.size());
    if (with_pictures) {
        for (int s = 0; s < 2; ++s) {
            const NormalField& f = s == 0 ? a : b;
            ImageRGBA img(w, h);
            for (size_t i = 0; i < n; ++i)
                set_pixel(img, i, display_component(f.n[i].x), display_component(f.n[i].y),
                          display_component(f.n[i].z), f.valid[i] ? 1.0f : 0.0f);
            (s == 0 ? c.pictures.ours : c.pictures.reference) = std::move(img);
        }
        c.pictures.legend = "grey: angle between the normals, 4 degrees or more is white; dark blue: not an "
                            "interior pixel of both";
    }
    return c;
}

// ---- depth -----------------------------------------------------------------

struct DepthField {
    const Plane* z;
    Mask valid;
};

DepthField depth_of(const Side& s, size_t n) {
    DepthField f{s.find("Z"), {}};
    if (!f.z) f.z = s.find("Depth.V");
    if (!f.z) s.missing("depth channel (Z or Depth.V)");
    const Mask covered = alpha_coverage(s, n);
    f.valid.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const float d = f.z->data()[i];
        f.valid[i] = covered[i] && std::isfinite(d) && d > 0.0f && d < 1e9f;
    }
    return f;
}

Comparison compare_depth(const Side& ours, const Side& ref, bool with_pictures) {
    const int w = width_of(ours), h = height_of(ours);
    const size_t n = size_t(w) * h;
    const DepthField a = depth_of(ours, n), b = depth_of(ref, n);
    const Mask interior = interior_of(both(a.valid, b.valid), w, h);
    Comparison c;
    if (with_pictures) c.pictures.difference = ImageRGBA(w, h);
    double sum = 0.0, largest = 0.0;
    size_t measured = 0;
    for (size_t i = 0; i < n; ++i) {
        if (!interior[i]) {
            if (with_pictures) set_pixel(c.pictures.difference, i, kUnmeasured[0], kUnmeasured[1], kUnmeasured[2]);
            continue;
        }
        const double rel = std::abs(double(a.z->data()[i]) - double(b.z->data()[i])) / double(b.z->data()[i]);
        sum += rel;
        largest = std::max(largest, rel);
        ++measured;
        if (with_pictures) {
            const float grey = float(std::min(1.0, rel / 1e-3));
            set_pixel(c.pictures.difference, i, grey, grey, grey);
        }
    }
    if (measured == 0)
        throw Error(located(ours.name, "", "no interior pixel has a depth in both it and " + ref.name +
                                               ": nothing to compare in depth mode"));
    c.metrics["rel_error_mean"] = sum / double(measured);
    c.metrics["rel_error_max"] = largest;
    c.metrics["pixels"] = double(measured);
    if (with_pictures) {
        // Nearest white, farthest black, over the depths of both images.
        double lo = kInf, hi = -kInf;
        for (const DepthField* f : {&a, &b})
            for (size_t i = 0; i < n; ++i)
                if (f->valid[i]) {
                    lo = std::min(lo, double(f->z->data()[i]));
                    hi = std::max(hi, double(f->z->data()[i]));
                }
        const double span = hi > lo ? hi - lo : 1.0;
        for (int s = 0; s < 2; ++s) {
            const DepthField& f = s == 0 ? a : b;
            ImageRGBA img(w, h);
            for (size_t i = 0; i < n; ++i) {
                const float v = f.valid[i] ? float((hi - f.z->data()[i]) / span) : 0.0f;
                set_pixel(img, i, v, v, v, f.valid[i] ? 1.0f : 0.0f);
            }
            (s == 0 ? c.pictures.ours : c.pictures.reference) = std::move(img);
        }
        c.pictures.legend = "grey: relative depth error, 1e-3 or more is white; dark blue: not an interior pixel "
                            "of both";
    }
    return c;
}

// ---- motion ----------------------------------------------------------------

// toonkit's motion.X/Y/Z/W or Blender's Vector.X/Y/Z/W: the same convention
// (toonkit/motion.h).
std::array<const Plane*, 4> motion_of(const Side& s) {
    for (const char* prefix : {"motion.", "Vector."}) {
        std::array<const Plane*, 4> p{};
        int found = 0;
        for (int k = 0; k < 4; ++k) found += (p[size_t(k)] = s.find(prefix + std::string(1, "XYZW"[k]))) != nullptr;
        if (found == 4) return p;
    }
    s.missing("motion channels (motion.X/Y/Z/W or Vector.X/Y/Z/W)");
}

Comparison compare_motion(const Side& ours, const Side& ref, bool with_pictures) {
    const int w = width_of(ours), h = height_of(ours);
    const size_t n = size_t(w) * h;
    const std::array<const Plane*, 4> a = motion_of(ours), b = motion_of(ref);
    const Mask interior = interior_of(both(alpha_coverage(ours, n), alpha_coverage(ref, n)), w, h);
    // End-point errors of the vector to the previous frame (X, Y) and of the
    // one to the next (Z, W), pooled.
    std::vector<double> errors;
    double magnitude_sum = 0.0;
    Comparison c;
    if (with_pictures) c.pictures.difference = ImageRGBA(w, h);
    for (size_t i = 0; i < n; ++i) {
        if (!interior[i]) {
            if (with_pictures) set_pixel(c.pictures.difference, i, kUnmeasured[0], kUnmeasured[1], kUnmeasured[2]);
            continue;
        }
        double worst = 0.0;
        for (int k = 0; k < 4; k += 2) {
            const double dx = double(a[size_t(k)]->data()[i]) - b[size_t(k)]->data()[i];
            const double dy = double(a[size_t(k) + 1]->data()[i]) - b[size_t(k) + 1]->data()[i];
            const double e = std::hypot(dx, dy);
            errors.push_back(std::isfinite(e) ? e : kInf);
            worst = std::max(worst, errors.back());
            magnitude_sum += std::hypot(double(b[size_t(k)]->data()[i]), double(b[size_t(k) + 1]->data()[i]));
        }
        if (with_pictures) {
            const float grey = float(std::min(1.0, worst / 0.5));
            set_pixel(c.pictures.difference, i, grey, grey, grey);
        }
    }
    if (errors.empty())
        throw Error(located(ours.name, "", "no interior pixel is covered in both it and " + ref.name +
                                               ": nothing to compare in motion mode"));
    double sum = 0.0, largest = 0.0;
    size_t within = 0;
    for (double e : errors) {
        sum += e;
        largest = std::max(largest, e);
        within += e <= 0.1;
    }
    c.metrics["endpoint_error_mean_px"] = sum / double(errors.size());
    c.metrics["endpoint_error_p95_px"] = nearest_rank(errors, 0.95);
    c.metrics["endpoint_error_p99_px"] = nearest_rank(errors, 0.99);
    c.metrics["endpoint_error_max_px"] = largest;
    c.metrics["within_0.1px"] = double(within) / double(errors.size());
    c.metrics["reference_motion_mean_px"] = magnitude_sum / double(errors.size());
    c.metrics["pixels"] = double(errors.size() / 2);
    if (with_pictures) {
        // Each side's vector to the next frame as a colour: x in red, y in
        // green, 0 at mid grey, +-8 px at the ends.
        for (int s = 0; s < 2; ++s) {
            const std::array<const Plane*, 4>& m = s == 0 ? a : b;
            ImageRGBA img(w, h);
            for (size_t i = 0; i < n; ++i)
                set_pixel(img, i, float(std::clamp(0.5 - m[2]->data()[i] / 16.0, 0.0, 1.0)),
                          float(std::clamp(0.5 - m[3]->data()[i] / 16.0, 0.0, 1.0)), 0.5f);
            (s == 0 ? c.pictures.ours : c.pictures.reference) = std::move(img);
        }
        c.pictures.legend = "grey: the larger end-point error of a pixel's two vectors, 0.5 px or more is white; "
                            "dark blue: not an interior pixel of both";
    }
    return c;
}

}  // namespace

bool is_display_file(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    return ext != ".exr" && !ext.empty();
}

Comparison compare_named(const ComparedImage& ours, const ComparedImage& reference,
                         const CompareOptions& options, bool with_pictures) {
    if (options.mode != CompareMode::Lines && (ours.twin || reference.twin))
        throw Error(located("", "--twin", "a render's no-lines twin is for --mode lines only"));
    const Side a{ours.planes, ours.name, ours.display, ours.twin, ours.twin_name};
    const Side b{reference.planes, reference.name, reference.display, reference.twin, reference.twin_name};
    check_sizes(a, b);
    switch (options.mode) {
    case CompareMode::Fill: return compare_fill(a, b, with_pictures);
    case CompareMode::Lines: return compare_lines(a, b, options, with_pictures);
    case CompareMode::Normals: return compare_normals(a, b, options, with_pictures);
    case CompareMode::Depth: return compare_depth(a, b, with_pictures);
    case CompareMode::Motion: return compare_motion(a, b, with_pictures);
    }
    throw Error("compare: unknown mode");
}

Comparison compare_file_pair(const std::string& ours, const std::string& reference, const CompareOptions& options,
                             bool with_pictures) {
    const PlaneSet a = read_image_planes(ours), b = read_image_planes(reference);
    auto twin_of = [](const std::string& path) {
        return path.empty() ? std::nullopt : std::optional(read_image_planes(path));
    };
    const std::optional<PlaneSet> a_twin = twin_of(options.our_twin), b_twin = twin_of(options.reference_twin);
    return compare_named({a, ours, is_display_file(ours), a_twin ? &*a_twin : nullptr, options.our_twin},
                         {b, reference, is_display_file(reference), b_twin ? &*b_twin : nullptr,
                          options.reference_twin},
                         options, with_pictures);
}

}  // namespace compare_detail

Metrics compare_images(const PlaneSet& ours, const PlaneSet& reference, const CompareOptions& options,
                       const PlaneSet* our_twin, const PlaneSet* reference_twin) {
    return compare_detail::compare_named({ours, "ours", false, our_twin, "ours' twin"},
                                         {reference, "reference", false, reference_twin, "the reference's twin"},
                                         options, false)
        .metrics;
}

Metrics compare_files(const std::string& ours, const std::string& reference, const CompareOptions& options) {
    return compare_detail::compare_file_pair(ours, reference, options, false).metrics;
}

}  // namespace toonkit

// temporal.cpp: how much a shot's lines and bands flicker from frame to
// frame (toonkit/compare.h, "temporal"; docs/design.md, "Metrics").
//
// Frame t's pixels are carried to frame t + 1 by the motion vectors (Blender's
// Vector pass convention, toonkit/motion.h), and frame t + 1's back to t. A
// pixel is tracked when its vector lands inside the other frame on a pixel
// whose own vector leads back to within `occlusion_px` of where it started:
// otherwise it was covered up or uncovered (disoccluded), and it is left out.
// Line pixels off the surface (the outer half of a silhouette line) move with
// the nearest surface in their 3 x 3 neighbourhood, the occluder: that is
// what a silhouette follows.
#include "toonkit/compare.h"

#include "compare_internal.h"

#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/sequence.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace toonkit {

using compare_detail::Mask;

namespace {

const Plane& plane_of(const PlaneSet& planes, const std::string& name, const std::string& channel,
                      const std::string& why) {
    auto it = planes.find(channel);
    if (it == planes.end()) {
        std::string found;
        for (const auto& [k, p] : planes) found += (found.empty() ? "" : " ") + k;
        throw Error(located(name, "", "no channel " + channel + " (" + why + "; channels found: " +
                                          (found.empty() ? "none" : found) + ")"));
    }
    return it->second;
}

// Where each pixel of one frame goes in the frame after (forward) and comes
// from in the frame before (backward), in pixel positions (x right, y down).
struct TrackField {
    int width = 0, height = 0;
    std::vector<float> fx, fy, bx, by;  // forward and backward displacement
    Mask valid;                         // a surface at or next to the pixel
    Mask covered;

    TrackField(const PlaneSet& aovs, const std::string& name) {
        const std::string why = "temporal mode reads the motion AOV (toonkit render --frames ... --aovs)";
        const Plane& mx = plane_of(aovs, name, "motion.X", why);
        const Plane& my = plane_of(aovs, name, "motion.Y", why);
        const Plane& mz = plane_of(aovs, name, "motion.Z", why);
        const Plane& mw = plane_of(aovs, name, "motion.W", why);
        const Plane& a = plane_of(aovs, name, "A", why);
        const Plane& z = plane_of(aovs, name, "Z", why);
        width = a.width();
        height = a.height();
        for (const Plane* p : {&mx, &my, &mz, &mw, &z})
            if (p->width() != width || p->height() != height)
                throw Error(located(name, "", "its channels differ in size"));
        const size_t n = size_t(width) * size_t(height);
        fx.assign(n, 0.0f);
        fy.assign(n, 0.0f);
        bx.assign(n, 0.0f);
        by.assign(n, 0.0f);
        valid.assign(n, 0);
        covered.assign(n, 0);
        for (size_t i = 0; i < n; ++i) covered[i] = a.data()[i] > 0.5f;
        for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x) {
                // The pixel's own surface, or the nearest one around it.
                const size_t own = size_t(y) * size_t(width) + size_t(x);
                int source = covered[own] ? int(own) : -1;
                float nearest = std::numeric_limits<float>::infinity();
                for (int dy = -1; dy <= 1 && source != int(own); ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int sx = x + dx, sy = y + dy;
                        if (sx < 0 || sy < 0 || sx >= width || sy >= height) continue;
                        const size_t s = size_t(sy) * size_t(width) + size_t(sx);
                        if (covered[s] && z.data()[s] < nearest) {
                            nearest = z.data()[s];
                            source = int(s);
                        }
                    }
                if (source < 0) continue;
                const size_t i = size_t(y) * size_t(width) + size_t(x), s = size_t(source);
                valid[i] = 1;
                // Z, W = p(t) - p(t + 1) with y up; X, Y = p(t - 1) - p(t).
                fx[i] = -mz.data()[s];
                fy[i] = mw.data()[s];
                bx[i] = mx.data()[s];
                by[i] = -my.data()[s];
            }
    }
};

// Pixel index where pixel i of one frame lands in the other, or -1 when it
// is not tracked (off the image, no surface, or the way back disagrees).
int track(const TrackField& from, const TrackField& to, size_t i, bool forward, double occlusion_px) {
    if (!from.valid[i]) return -1;
    const int x = int(i % size_t(from.width)), y = int(i / size_t(from.width));
    const double px = x + 0.5 + (forward ? from.fx[i] : from.bx[i]);
    const double py = y + 0.5 + (forward ? from.fy[i] : from.by[i]);
    const int tx = int(std::floor(px)), ty = int(std::floor(py));
    if (tx < 0 || ty < 0 || tx >= to.width || ty >= to.height) return -1;
    const size_t j = size_t(ty) * size_t(to.width) + size_t(tx);
    if (!to.valid[j]) return -1;
    const double back_x = tx + 0.5 + (forward ? to.bx[j] : to.fx[j]);
    const double back_y = ty + 0.5 + (forward ? to.by[j] : to.fy[j]);
    if (std::hypot(back_x - (x + 0.5), back_y - (y + 0.5)) > occlusion_px) return -1;
    return int(j);
}

Mask line_mask(const PlaneSet& image, const std::string& name) {
    const Plane strength = compare_detail::line_strength(image, name);
    Mask m(strength.size());
    for (size_t i = 0; i < m.size(); ++i) m[i] = strength.data()[i] > 0.5f;
    return m;
}

// The toon band a shade shows: the index of the ramp's nearest shade.
int observed_band(float shade, const std::vector<double>& shades) {
    int best = 0;
    for (size_t k = 1; k < shades.size(); ++k)
        if (std::abs(shade - shades[k]) < std::abs(shade - shades[size_t(best)])) best = int(k);
    return best;
}

// The band an N.L falls in: the last step whose index is <= it, compared in
// float as toon's constant ramp does (Ramp::lookup), so an N.L exactly on a
// step is in that step.
int input_band(float n_dot_l, const RampSteps& ramp) {
    int band = 0;
    for (size_t k = 0; k < ramp.size(); ++k)
        if (n_dot_l >= float(ramp[k][0])) band = int(k);
    return band;
}

struct BandField {
    std::vector<int> observed, input;  // -1: not measured here
};

// Per pixel of a fill image: the band it shows (its colour over the
// surface's albedo, the channel where the albedo is largest) and the band
// its N.L is in; not measured on the background, within 1 px of the
// coverage's edge, or on the highlight (white over a colour that is not).
BandField bands_of(const PlaneSet& image, const std::string& image_name, const PlaneSet& aovs,
                   const std::string& aovs_name, const TrackField& track, const RampSteps& ramp) {
    const std::string why = "band flicker reads the fill, the albedo and NdotL AOVs";
    const Plane* rgb[3] = {&plane_of(image, image_name, "R", why), &plane_of(image, image_name, "G", why),
                           &plane_of(image, image_name, "B", why)};
    const Plane* albedo[3] = {&plane_of(aovs, aovs_name, "albedo.R", why), &plane_of(aovs, aovs_name, "albedo.G", why),
                              &plane_of(aovs, aovs_name, "albedo.B", why)};
    const Plane& n_dot_l = plane_of(aovs, aovs_name, "NdotL", why);
    if (rgb[0]->width() != track.width || rgb[0]->height() != track.height)
        throw Error(located(image_name, "", "is not the size of " + aovs_name));
    std::vector<double> shades;
    for (const auto& step : ramp) shades.push_back(step[1]);
    const int w = track.width, h = track.height;
    const size_t n = size_t(w) * size_t(h);
    Mask uncovered(n);
    for (size_t i = 0; i < n; ++i) uncovered[i] = !track.covered[i];
    const Plane edge_distance = compare_detail::distance_to(uncovered, w, h);
    BandField f{std::vector<int>(n, -1), std::vector<int>(n, -1)};
    for (size_t i = 0; i < n; ++i) {
        if (!track.covered[i] || !(edge_distance.data()[i] > 1.0f)) continue;
        int c = 0;
        for (int k = 1; k < 3; ++k)
            if (albedo[k]->data()[i] > albedo[c]->data()[i]) c = k;
        const float base = albedo[c]->data()[i];
        if (!(base > 1e-3f)) continue;
        const bool white = rgb[0]->data()[i] > 0.99f && rgb[1]->data()[i] > 0.99f && rgb[2]->data()[i] > 0.99f;
        const bool white_albedo = albedo[0]->data()[i] > 0.99f && albedo[1]->data()[i] > 0.99f &&
                                  albedo[2]->data()[i] > 0.99f;
        if (white && !white_albedo) continue;  // the highlight
        f.observed[i] = observed_band(rgb[c]->data()[i] / base, shades);
        f.input[i] = input_band(n_dot_l.data()[i], ramp);
    }
    return f;
}

}  // namespace

TemporalPair temporal_pair(int frame, const TemporalFrameData& now, const TemporalFrameData& next,
                           const TemporalOptions& options) {
    if (!(options.tolerance_px >= 0.0) || !std::isfinite(options.tolerance_px))
        throw Error(located("", "--tolerance", "must be a finite distance >= 0 px"));
    const TrackField a(*now.aovs, now.aovs_name), b(*next.aovs, next.aovs_name);
    if (a.width != b.width || a.height != b.height)
        throw Error(located(next.aovs_name, "", "is not the size of " + now.aovs_name));
    const int w = a.width, h = a.height;
    const size_t n = size_t(w) * size_t(h);
    TemporalPair pair;
    pair.frame = frame;
    if (options.measure == TemporalMeasure::Lines) {
        const Mask lines[2] = {line_mask(*now.image, now.image_name), line_mask(*next.image, next.image_name)};
        for (int s = 0; s < 2; ++s)
            if (lines[s].size() != n)
                throw Error(located(s == 0 ? now.image_name : next.image_name, "", "is not the size of its AOVs"));
        // Each frame's line pixels carried into the other frame, and where
        // they land; then the share of the other frame's tracked line
        // pixels that none landed near.
        Mask landed[2] = {Mask(n, 0), Mask(n, 0)};  // [0]: t's in t + 1; [1]: t + 1's in t
        Mask tracked[2] = {Mask(n, 0), Mask(n, 0)};
        for (size_t i = 0; i < n; ++i) {
            if (lines[0][i]) {
                const int j = track(a, b, i, true, options.occlusion_px);
                if (j >= 0) {
                    tracked[0][i] = 1;
                    landed[0][size_t(j)] = 1;
                }
            }
            if (lines[1][i]) {
                const int j = track(b, a, i, false, options.occlusion_px);
                if (j >= 0) {
                    tracked[1][i] = 1;
                    landed[1][size_t(j)] = 1;
                }
            }
        }
        const Plane near_landed[2] = {compare_detail::distance_to(landed[0], w, h),
                                      compare_detail::distance_to(landed[1], w, h)};
        size_t vanished = 0, appeared = 0;
        for (size_t i = 0; i < n; ++i) {
            if (tracked[0][i]) {
                ++pair.lines;
                vanished += near_landed[1].data()[i] > options.tolerance_px;
            }
            if (tracked[1][i]) {
                ++pair.lines_next;
                appeared += near_landed[0].data()[i] > options.tolerance_px;
            }
        }
        pair.vanished = pair.lines ? double(vanished) / double(pair.lines) : 0.0;
        pair.appeared = pair.lines_next ? double(appeared) / double(pair.lines_next) : 0.0;
        const size_t both = pair.lines + pair.lines_next;
        pair.line_flicker = both ? double(vanished + appeared) / double(both) : 0.0;
        return pair;
    }
    if (options.ramp.empty()) throw Error(located("", "temporal bands", "needs the toon ramp's steps"));
    const BandField fa = bands_of(*now.image, now.image_name, *now.aovs, now.aovs_name, a, options.ramp);
    const BandField fb = bands_of(*next.image, next.image_name, *next.aovs, next.aovs_name, b, options.ramp);
    size_t changed = 0;
    for (size_t i = 0; i < n; ++i) {
        if (fa.observed[i] < 0) continue;
        const int j = track(a, b, i, true, options.occlusion_px);
        if (j < 0 || fb.observed[size_t(j)] < 0) continue;
        // Only points whose input stayed in its band: a band that follows
        // its input across a step is not flicker.
        if (fa.input[i] != fb.input[size_t(j)]) continue;
        ++pair.band_points;
        changed += fa.observed[i] != fb.observed[size_t(j)];
    }
    pair.band_flicker = pair.band_points ? double(changed) / double(pair.band_points) : 0.0;
    return pair;
}

TemporalResult temporal_coherence(const std::string& images, const std::string& aovs, const std::vector<int>& frames,
                                  const TemporalOptions& options) {
    if (frames.size() < 2) throw Error(located(images, "", "a temporal comparison needs at least two frames"));
    TemporalResult result;
    PlaneSet image[2], aov[2];
    std::string image_name[2], aov_name[2];
    auto load = [&](int slot, int frame) {
        image_name[slot] = frame_path(images, frame);
        aov_name[slot] = frame_path(aovs, frame);
        image[slot] = read_image_planes(image_name[slot]);
        aov[slot] = read_image_planes(aov_name[slot]);
    };
    load(0, frames[0]);
    for (size_t k = 1; k < frames.size(); ++k) {
        const int now = int((k - 1) % 2), next = int(k % 2);
        load(next, frames[k]);
        result.pairs.push_back(temporal_pair(frames[k - 1], {&image[now], image_name[now], &aov[now], aov_name[now]},
                                             {&image[next], image_name[next], &aov[next], aov_name[next]}, options));
    }
    // Summed over the pairs: shares of all the pixels measured.
    double lines = 0, lines_next = 0, vanished = 0, appeared = 0, band_points = 0, band_changed = 0, worst = 0;
    for (const TemporalPair& p : result.pairs) {
        lines += double(p.lines);
        lines_next += double(p.lines_next);
        vanished += p.vanished * double(p.lines);
        appeared += p.appeared * double(p.lines_next);
        band_points += double(p.band_points);
        band_changed += p.band_flicker * double(p.band_points);
        worst = std::max(worst, options.measure == TemporalMeasure::Lines ? p.line_flicker : p.band_flicker);
    }
    result.summary["pairs"] = double(result.pairs.size());
    if (options.measure == TemporalMeasure::Lines) {
        result.summary["line_flicker"] = lines + lines_next > 0 ? (vanished + appeared) / (lines + lines_next) : 0.0;
        result.summary["vanished"] = lines > 0 ? vanished / lines : 0.0;
        result.summary["appeared"] = lines_next > 0 ? appeared / lines_next : 0.0;
        result.summary["line_flicker_worst_pair"] = worst;
        result.summary["line_pixels_tracked"] = lines + lines_next;
        result.summary["tolerance_px"] = options.tolerance_px;
    } else {
        result.summary["band_flicker"] = band_points > 0 ? band_changed / band_points : 0.0;
        result.summary["band_flicker_worst_pair"] = worst;
        result.summary["band_points"] = band_points;
    }
    return result;
}

}  // namespace toonkit

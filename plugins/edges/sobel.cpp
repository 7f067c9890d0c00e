// sobel: the paper's Sobel operator (Phase 2, "Sobel Operator") on a G-buffer
// source, thresholded into an edge mask.
//
// The kernels are toonkit::sobel (filters.h): the paper's 3x3 kernel, or the
// 5x5 binomial one normalized to the same unit-step response. The strength of
// a pixel is the magnitude divided by that response (kSobelUnitStep = 4), so a
// step of height h across an axis-aligned edge has strength h whatever the
// size, and `threshold` is a step height in the source's units:
//
//     strength = G / 4,   edge = 1 where strength >= threshold, else 0
//
// With `thin` (the default) the host traces the strength's centre lines
// instead (toonkit/centre_lines.h): the lines start where the strength
// reaches `threshold` and go on down to `low` x threshold, one line per edge,
// drawn at the line width; the thresholded mask is the paper's look, bands
// two to five pixels wide, kept with "thin": false (hard: the compositor's
// widening and the supersampling resolve give the line its soft rim).
// "threshold": "auto" takes Otsu's threshold of the frame's strength over
// the covered pixels (docs/design.md, "Automatic thresholds"). How a source is read (edge_source.h): Z as ln Z, so a
// depth step is a relative one (0.1 ~ a 10% jump in depth) and the lines do
// not depend on the scene's scale; normals and the light normal map with a
// zero background; albedo and uv with the background filled from the nearest
// surface, so they give texture discontinuities and no silhouettes. On a
// multi-channel source the strength is the largest over the channels (a step
// in one channel counts fully, whatever the others do), unless `luma` first
// turns it into the paper's greyscale 0.3 R + 0.59 G + 0.11 B. The output is
// 0 on background pixels: a silhouette is drawn once, on the object's side.
//
// | name | type | default | meaning |
// |------|------|---------|---------|
// | size | int | 3 | kernel size, 3 (the paper's first) or 5 (its less noisy one) |
// | source | enum | Nv | Z, Nv, N, albedo, uv, normal_map (the paper's light normal map of N) |
// | magnitude | enum | l1 | l1: \|Gx\| + \|Gy\| (the paper's); l2: sqrt(Gx^2 + Gy^2) |
// | luma | bool | false | greyscale a three-channel source first (the paper's texture edges) |
// | threshold | float or "auto" | 0.25 | step height that makes an edge, in (0, 100] |
// | normal_map_mode | enum | two_pass | light set of the normal_map source (shading.h) |
// | thin | bool | true | centre lines at the line width; false: the thresholded mask |
// | low | float | 0.8 | hysteresis: centre lines go on down to low x threshold, in (0, 1] |
//
// Reads Z and the source's group (N for normal_map). Skipped when the source
// cannot vary over the scene (edge_source_constant_reason).
#include "toonkit/edge_source.h"
#include "toonkit/error.h"
#include "toonkit/filters.h"
#include "toonkit/plugin.h"

#include <cmath>

namespace {

using namespace toonkit;

// 1 where the strength reaches `limit` on a surface, 0 elsewhere (Z is +inf
// on the background). Restrict pointers and values, not the lambda's
// references, so nothing is reloaded per pixel; & rather than &&, so both
// sides are read and the loop vectorizes.
void threshold_row(float* __restrict strength, const float* __restrict z, int n, float limit) {
    for (int x = 0; x < n; ++x) strength[x] = ((strength[x] >= limit) & (z[x] < INFINITY)) ? 1.0f : 0.0f;
}

// G / 4 on a surface, 0 on the background: the strength the host finishes.
void strength_row(float* __restrict strength, const float* __restrict z, int n) {
    for (int x = 0; x < n; ++x) strength[x] = z[x] < INFINITY ? strength[x] * (1.0f / kSobelUnitStep) : 0.0f;
}

class SobelEdges final : public EdgeDetector {
public:
    static PluginInfo info() {
        PluginInfo i;
        i.name = "sobel";
        i.doc = "the paper's Sobel operator (3x3 or 5x5) on depth, normals, albedo, uv or the normal map";
        i.params = {
            param_int_choice("size", 3, {3, 5}, "kernel size"),
            param_enum("source", "Nv", edge_source_names(), "the G-buffer source filtered"),
            param_enum("magnitude", "l1", {"l1", "l2"}, "l1: |Gx| + |Gy| (the paper's); l2: Euclidean"),
            param_bool("luma", false, "greyscale a three-channel source first (0.3 R + 0.59 G + 0.11 B)"),
            param_float_or_auto("threshold", 0.25, 0.0, 100.0,
                                "step height in the source's units that makes an edge, or \"auto\"",
                                LowerBound::Exclusive),
            param_enum("normal_map_mode", "two_pass", normal_map_mode_names(),
                       "light set of the normal_map source"),
            param_thin(),
            param_low(),
        };
        i.radius = 2;
        return i;
    }

    static ChannelSet reads(const Params& p) { return edge_source_groups(parse_edge_source(p.get_string("source"))); }

    static std::unique_ptr<SobelEdges> create(const Params& p) {
        const int64_t size = p.get_int("size");
        EdgeSourceOptions source;
        source.source = parse_edge_source(p.get_string("source"), "sobel: source");
        source.grey = p.get_bool("luma");
        if (source.grey && edge_source_channel_count(source.source) != 3)
            throw ParamError("luma", "needs a three-channel source (Nv, N, albedo, normal_map), not '" +
                                         p.get_string("source") + "'");
        source.normal_map_mode = parse_normal_map_mode(p.get_string("normal_map_mode"), "sobel: normal_map_mode");
        const GradientMagnitude magnitude =
            p.get_string("magnitude") == "l2" ? GradientMagnitude::L2 : GradientMagnitude::L1;
        EdgeResponse response = strength_response(p, "threshold", RawMask::Step, "sobel:" + p.get_string("source"));
        return std::make_unique<SobelEdges>(int(size), source, magnitude,
                                            response.strength ? 0.0f : float(p.get_float("threshold")), response);
    }

    SobelEdges(int size, EdgeSourceOptions source, GradientMagnitude magnitude, float threshold,
               EdgeResponse response)
        : m_size(size), m_source(source), m_magnitude(magnitude), m_threshold(threshold),
          m_response(std::move(response)) {}

    EdgeResponse response() const override { return m_response; }

    std::optional<std::string> skip_reason(const RenderContext& ctx) const override {
        return edge_source_constant_reason(m_source.source, ctx.scene);
    }

    void detect(const RenderContext& ctx, const Rect& tile, Plane& out) const override {
        const EdgeWindow window = make_edge_window(ctx.frame.gbuffer(), m_source, tile, m_size / 2);
        // The threshold (or the strength's scale) and the background mask, on
        // each row as soon as the kernel has it: G >= threshold * 4 is G / 4
        // >= threshold without a division; 0 where Z is the background.
        const float limit = m_threshold * kSobelUnitStep;
        const bool mask = !m_response.strength;
        const Plane& depth = ctx.frame.depth();
        const int x0 = tile.x0, n = tile.width();
        const int to_image = tile.y0 - window.tile.y0;  // the kernel's rows are the window's
        auto finish_row = [&, limit, mask, x0, n, to_image](int window_y, float* o) {
            const int y = window_y + to_image;
            if (y + 1 < tile.y1) prefetch_values(depth.row(y + 1) + x0, n);  // fetched during this row
            if (mask)
                threshold_row(o, depth.row(y) + x0, n, limit);
            else
                strength_row(o, depth.row(y) + x0, n);
        };
        sobel(window.sources, window.tile, m_size, m_magnitude, out.row(tile.y0) + tile.x0, out.width(),
              finish_row);
    }

private:
    int m_size;
    EdgeSourceOptions m_source;
    GradientMagnitude m_magnitude;
    float m_threshold;  // the mask's (raw look at a set threshold)
    EdgeResponse m_response;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(SobelEdges)

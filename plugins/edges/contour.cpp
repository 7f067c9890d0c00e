// contour: the Decaudin/Saito contour detection filter, exactly as the paper
// gives it (Phase 2, "Contour Detection Filter"; filters.h):
//
//     g = 0.125 (|A-x| + 2|B-x| + |C-x| + 2|D-x| + 2|E-x| + |F-x| + 2|G-x| + |H-x|)
//     p = ((gmax - gmin) / kp)^2   over the 3x3 neighbourhood of g, clamped to [0, 1]
//
// With "thin": false, p is the edge mask, drawn as the paper draws it: no
// further threshold, kp is the detection threshold (the paper's 0.2 for its
// normal map). With `thin` (the default) the host traces the centre lines of
// the strength gmax - gmin instead (toonkit/centre_lines.h): they start
// where it reaches kp (p = 1) and go on down to `low` x kp, one line per
// edge at the line width. "kp": "auto" takes Otsu's threshold of the frame's
// gmax - gmin over the covered pixels (docs/design.md, "Automatic
// thresholds"), for the lines or for p. A three-channel source
// (normals, the normal map, albedo) is filtered as its greyscale
// 0.3 R + 0.59 G + 0.11 B, as the paper says; uv (two channels) gives the
// largest p of its two channels. Sources are read as edge_source.h says: Z as
// ln Z, so g is a relative depth difference and the lines do not depend on the
// scene's scale; the output is 0 on the background, so a silhouette is drawn
// once, on the object's side.
//
// | name | type | default | meaning |
// |------|------|---------|---------|
// | kp | float or "auto" | 0.2 | detection threshold, in (0, 1] |
// | source | enum | normal_map | Z, Nv, N, albedo, uv, normal_map (the paper's light normal map of N) |
// | normal_map_mode | enum | two_pass | light set of the normal_map source (shading.h) |
// | thin | bool | true | centre lines at the line width; false: p as the mask |
// | low | float | 0.8 | hysteresis: centre lines go on down to low x kp, in (0, 1] |
//
// Reads Z and the source's group (N for normal_map). Skipped when the source
// cannot vary over the scene (edge_source_constant_reason).
#include "toonkit/edge_source.h"
#include "toonkit/filters.h"
#include "toonkit/plugin.h"

#include <algorithm>
#include <vector>

namespace {

using namespace toonkit;

class ContourEdges final : public EdgeDetector {
public:
    static PluginInfo info() {
        PluginInfo i;
        i.name = "contour";
        i.doc = "the Decaudin/Saito contour filter: g, then p = ((gmax - gmin) / kp)^2";
        i.params = {
            param_float_or_auto("kp", 0.2, 0.0, 1.0, "detection threshold (the paper's 0.2), or \"auto\"",
                                LowerBound::Exclusive),
            param_enum("source", "normal_map", edge_source_names(), "the G-buffer source filtered"),
            param_enum("normal_map_mode", "two_pass", normal_map_mode_names(),
                       "light set of the normal_map source"),
            param_thin(),
            param_low(),
        };
        i.radius = 2;  // p reads g one pixel around, g the source one more
        return i;
    }

    static ChannelSet reads(const Params& p) { return edge_source_groups(parse_edge_source(p.get_string("source"))); }

    static std::unique_ptr<ContourEdges> create(const Params& p) {
        EdgeSourceOptions source;
        source.source = parse_edge_source(p.get_string("source"), "contour: source");
        source.grey = true;
        source.normal_map_mode = parse_normal_map_mode(p.get_string("normal_map_mode"), "contour: normal_map_mode");
        EdgeResponse response = strength_response(p, "kp", RawMask::Square, "contour:" + p.get_string("source"));
        return std::make_unique<ContourEdges>(source, response.strength ? 0.0f : float(p.get_float("kp")), response);
    }

    ContourEdges(EdgeSourceOptions source, float kp, EdgeResponse response)
        : m_source(source), m_kp(kp), m_response(std::move(response)) {}

    EdgeResponse response() const override { return m_response; }

    std::optional<std::string> skip_reason(const RenderContext& ctx) const override {
        return edge_source_constant_reason(m_source.source, ctx.scene);
    }

    void detect(const RenderContext& ctx, const Rect& tile, Plane& out) const override {
        const EdgeWindow window = make_edge_window(ctx.frame.gbuffer(), m_source, tile, 2);
        float* response = out.row(tile.y0) + tile.x0;
        const ptrdiff_t stride = out.width();
        // p, or (for the host to finish) gmax - gmin.
        auto filter = [&](const Plane& src, float* o, ptrdiff_t o_stride) {
            if (m_response.strength)
                contour_range(src, window.tile, o, o_stride);
            else
                contour(src, window.tile, m_kp, o, o_stride);
        };
        filter(*window.sources[0], response, stride);
        if (window.sources.size() > 1) {
            // Reused by each thread: a run of tiles is some 60 000 pixels.
            thread_local std::vector<float> channel;
            channel.resize(size_t(tile.width()) * tile.height());
            for (size_t c = 1; c < window.sources.size(); ++c) {
                filter(*window.sources[c], channel.data(), tile.width());
                for (int y = 0; y < tile.height(); ++y) {
                    float* o = response + y * stride;
                    const float* v = channel.data() + size_t(y) * tile.width();
                    for (int x = 0; x < tile.width(); ++x) o[x] = std::max(o[x], v[x]);
                }
            }
        }
        mask_background(ctx.frame.gbuffer(), tile, out);
    }

private:
    EdgeSourceOptions m_source;
    float m_kp;  // p's (the raw look at a set kp)
    EdgeResponse m_response;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(ContourEdges)

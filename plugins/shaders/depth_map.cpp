// depth_map: the paper's depth-map visualization (Phase 2, "Drawing the Depth
// Map"): view depth scaled to [0, 1] between the frame's nearest and farthest
// covered pixel and mapped (0, 1) -> (255, 0), i.e.
//
//     shade = (z_max - z) / (z_max - z_min)      (grey: R = G = B = shade)
//
// so the nearest covered pixel is 1 (white, 255) and the farthest 0 (black).
// When every covered depth is equal (a plane facing the camera) there is no
// range to scale by: every covered pixel is the nearest, 1. The background
// (A = 0, or Z = inf) is not written: the compositor gives it the style's
// background colour, so it stays separate from the farthest surface. A frame
// with no covered pixel writes nothing and reports the skip.
//
// The value is linear in depth, as the paper defines it. Display files get
// the sRGB transfer when written, so the ends are exactly 255 and 0 and the
// greys between them are the sRGB encoding of the linear shade.
//
// | name | type | default | meaning |
// |------|------|---------|---------|
// | (none) |    |         | the range is the frame's own nearest and farthest covered depth |
//
// Reads Z, A.
#include "toonkit/error.h"
#include "toonkit/plugin.h"
#include "toonkit/raster.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace {

using namespace toonkit;

class DepthMapShader final : public Shader {
public:
    static PluginInfo info() {
        PluginInfo i;
        i.name = "depth_map";
        i.doc = "the paper's depth map: nearest covered pixel white, farthest black";
        return i;
    }

    static ChannelSet reads(const Params&) { return {"Z", "A"}; }

    static std::unique_ptr<DepthMapShader> create(const Params&) { return std::make_unique<DepthMapShader>(); }

    void prepare(const RenderContext& ctx) override {
        // The rasterizer reports each tile's depth range over its covered
        // pixels. Scanning Z and A for it instead (once, before the tiles are
        // shaded in parallel) took 3-4 ms of the depth-only style's 5 ms of
        // shading on the 871k dragon at 1080p.
        const RasterStats& r = ctx.raster;
        if (r.tile_z_min.size() != r.tile_has_geometry.size() || r.tile_z_max.size() != r.tile_z_min.size())
            throw Error("depth_map: the raster statistics have no per-tile depth range (measure_tile_depths makes them)");
        float lo = std::numeric_limits<float>::infinity(), hi = -lo;
        for (size_t t = 0; t < r.tile_z_min.size(); ++t) {
            lo = std::min(lo, r.tile_z_min[t]);
            hi = std::max(hi, r.tile_z_max[t]);
        }
        m_near = lo;
        m_far = hi;
        m_covered = lo <= hi;
        if (!m_covered) ctx.report->skip("depth_map", "no covered pixel: nothing to scale");
        // Equal depths: no range; every covered pixel is the nearest.
        m_scale = m_covered && hi > lo ? 1.0f / (hi - lo) : 0.0f;
    }

    void shade(const RenderContext& ctx, const Rect& tile, ImageRGBA& out) const override {
        if (!m_covered) return;
        const Plane& a = ctx.gbuffer.plane("A");
        const Plane& z = ctx.gbuffer.plane("Z");
        for (int y = tile.y0; y < tile.y1; ++y) {
            for (int x = tile.x0; x < tile.x1; ++x) {
                const float d = z.at(x, y);
                if (!(a.at(x, y) > 0.0f) || !std::isfinite(d)) continue;
                const float shade = m_scale > 0.0f ? std::clamp((m_far - d) * m_scale, 0.0f, 1.0f) : 1.0f;
                float* px = out.pixel(x, y);
                px[0] = px[1] = px[2] = shade;
            }
        }
    }

private:
    // Per frame (prepare):
    float m_near = 0.0f, m_far = 0.0f, m_scale = 0.0f;
    bool m_covered = false;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(DepthMapShader)

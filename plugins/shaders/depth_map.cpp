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
        // The host's depth range (measured by the rasterizer as it writes Z),
        // not a scan of Z and A: that scan, once before the tiles are shaded
        // in parallel, would cost most of this shader's time.
        const DepthRange range = ctx.frame.depth_range();
        const float lo = range.nearest, hi = range.farthest;
        m_near = lo;
        m_far = hi;
        m_covered = lo <= hi;
        if (!m_covered) ctx.report->skip("depth_map", "no covered pixel: nothing to scale");
        // Equal depths: no range; every covered pixel is the nearest.
        m_scale = m_covered && hi > lo ? 1.0f / (hi - lo) : 0.0f;
    }

    void shade(const RenderContext& ctx, const Rect& tile, ImageRGBA& out) const override {
        if (!m_covered) return;
        const Plane& a = ctx.frame.coverage();
        const Plane& z = ctx.frame.depth();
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

// flat: the surface colour alone, no light: the paper's "solid flat color"
// cel look, and the fill to compare texture edges against.
//
// | name | type | default | meaning |
// |------|------|---------|---------|
// | (none) |    |         | the G-buffer's albedo (material factor times texture) as it is |
//
// Reads albedo, A.
#include "toonkit/plugin.h"

namespace {

using namespace toonkit;

class FlatShader final : public Shader {
public:
    static PluginInfo info() {
        PluginInfo i;
        i.name = "flat";
        i.doc = "the surface colour alone, no light";
        return i;
    }

    static ChannelSet reads(const Params&) { return {"albedo", "A"}; }

    static std::unique_ptr<FlatShader> create(const Params&) { return std::make_unique<FlatShader>(); }

    void shade(const RenderContext& ctx, const Rect& tile, ImageRGBA& out) const override {
        const Plane& a = ctx.frame.coverage();
        const ColorPlanes albedo = ctx.frame.albedo();
        const Plane &r = albedo.r, &gr = albedo.g, &b = albedo.b;
        for (int y = tile.y0; y < tile.y1; ++y) {
            for (int x = tile.x0; x < tile.x1; ++x) {
                if (!(a.at(x, y) > 0.0f)) continue;
                float* px = out.pixel(x, y);
                px[0] = r.at(x, y);
                px[1] = gr.at(x, y);
                px[2] = b.at(x, y);
            }
        }
    }
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(FlatShader)

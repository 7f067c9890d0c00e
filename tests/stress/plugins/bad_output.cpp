// Test plugins that misbehave at the boundary, one library per
// TOONKIT_BAD_KIND: a shader writing NaN, an edge detector writing +inf, an
// edge detector that throws from detect(). The host must refuse each with an
// error naming it, and render the next frame.
#include "toonkit/plugin.h"

#include <limits>
#include <stdexcept>

namespace {

#if TOONKIT_BAD_KIND == 0
class NanShader final : public toonkit::Shader {
public:
    static toonkit::PluginInfo info() {
        toonkit::PluginInfo i;
        i.name = "test_nan_shader";
        i.doc = "Writes NaN into one pixel of its fill.";
        return i;
    }
    static toonkit::ChannelSet reads(const toonkit::Params&) { return {"A"}; }
    static std::unique_ptr<NanShader> create(const toonkit::Params&) { return std::make_unique<NanShader>(); }
    void shade(const toonkit::RenderContext&, const toonkit::Rect& tile, toonkit::ImageRGBA& out) const override {
        for (int y = tile.y0; y < tile.y1; ++y)
            for (int x = tile.x0; x < tile.x1; ++x) {
                float* p = out.pixel(x, y);
                p[0] = p[1] = p[2] = 0.5f;
                p[3] = 1.0f;
            }
        if (tile.x0 == 0 && tile.y0 == 0) out.pixel(0, 0)[1] = std::numeric_limits<float>::quiet_NaN();
    }
};
TOONKIT_EXPORT_PLUGIN(NanShader)
#else
class BadEdge final : public toonkit::EdgeDetector {
public:
    static toonkit::PluginInfo info() {
        toonkit::PluginInfo i;
        i.name = TOONKIT_BAD_KIND == 1 ? "test_inf_edge" : "test_throw_edge";
        i.doc = "Writes +inf into one pixel of its mask, or throws.";
        // Tiled, with sobel's and contour's radius: the pipeline runs it rect
        // by rect together with them, and must still name it alone.
        i.radius = 2;
        return i;
    }
    static toonkit::ChannelSet reads(const toonkit::Params&) { return {"Z"}; }
    static std::unique_ptr<BadEdge> create(const toonkit::Params&) { return std::make_unique<BadEdge>(); }
    void detect(const toonkit::RenderContext&, const toonkit::Rect& tile, toonkit::Plane& out) const override {
        if (TOONKIT_BAD_KIND == 2) throw std::runtime_error("deliberate failure");
        if (tile.x0 <= 3 && 3 < tile.x1 && tile.y0 <= 2 && 2 < tile.y1)
            out.at(3, 2) = std::numeric_limits<float>::infinity();
    }
};
TOONKIT_EXPORT_PLUGIN(BadEdge)
#endif

}  // namespace

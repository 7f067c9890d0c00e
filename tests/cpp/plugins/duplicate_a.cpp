// Two libraries (duplicate_a, duplicate_b) declaring one plugin name.
#include "toonkit/plugin.h"

namespace {

class DuplicateShader final : public toonkit::Shader {
public:
    static toonkit::PluginInfo info() {
        toonkit::PluginInfo i;
        i.name = "test_duplicate";
        i.doc = "Shares its name with another library, for the registry tests.";
        return i;
    }
    static toonkit::ChannelSet reads(const toonkit::Params&) { return {"A"}; }
    static std::unique_ptr<DuplicateShader> create(const toonkit::Params&) {
        return std::make_unique<DuplicateShader>();
    }
    void shade(const toonkit::RenderContext&, const toonkit::Rect& tile, toonkit::ImageRGBA& out) const override {
        for (int y = tile.y0; y < tile.y1; ++y)
            for (int x = tile.x0; x < tile.x1; ++x) out.pixel(x, y)[0] = 1.0f;
    }
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(DuplicateShader)

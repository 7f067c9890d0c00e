// An edge plugin whose detect() throws: the exception must stay on the
// plugin's side of the boundary and reach the host as an error naming it.
#include "toonkit/plugin.h"

#include <stdexcept>

namespace {

class ThrowingEdge final : public toonkit::EdgeDetector {
public:
    static toonkit::PluginInfo info() {
        toonkit::PluginInfo i;
        i.name = "test_throwing_edge";
        i.doc = "Throws from detect(), for the boundary tests.";
        i.params = {toonkit::param_float("gain", 1.0, 0.0, 10.0, "unused")};
        return i;
    }
    static toonkit::ChannelSet reads(const toonkit::Params&) { return {"Z"}; }
    static std::unique_ptr<ThrowingEdge> create(const toonkit::Params&) { return std::make_unique<ThrowingEdge>(); }
    void detect(const toonkit::RenderContext&, const toonkit::Rect&, toonkit::Plane&) const override {
        throw std::runtime_error("deliberate failure in detect");
    }
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(ThrowingEdge)

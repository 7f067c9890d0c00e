// silhouette: object-space silhouette lines, the mesh edges between a
// front-facing and a back-facing face as seen from the camera (Freestyle's
// "silhouette"), visible parts, and hidden ones up to the host's max_qi,
// chained into polylines (object_lines.h says how edges are welded, tested,
// traced and chained).
//
// | name | type | default | meaning |
// |------|------|---------|---------|
// | depth_tolerance | float | 0.01 | relative depth margin of the visibility test, in [0, 1] |
//
// Reads Z (the visibility test); hidden lines trace rays (toonkit/raytrace.h).
#include "toonkit/object_lines.h"
#include "toonkit/plugin.h"

namespace {

using namespace toonkit;

class SilhouetteLines final : public LineGenerator {
public:
    static PluginInfo info() {
        PluginInfo i;
        i.name = "silhouette";
        i.doc = "object-space silhouettes: edges between front- and back-facing faces";
        i.params = {param_float("depth_tolerance", 0.01, 0.0, 1.0, "relative depth margin of the visibility test")};
        return i;
    }
    static ChannelSet reads(const Params&) { return {"Z"}; }
    static std::unique_ptr<SilhouetteLines> create(const Params& p) {
        ObjectLineOptions options;
        options.depth_tolerance = float(p.get_float("depth_tolerance"));
        return std::make_unique<SilhouetteLines>(options);
    }
    explicit SilhouetteLines(ObjectLineOptions options) : m_options(options) {}

    void lines(const RenderContext& ctx, std::vector<Polyline>& out) const override {
        object_line_pass(ctx, ObjectEdgeKind::Silhouette, m_options, out);
    }

private:
    ObjectLineOptions m_options;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(SilhouetteLines)

// intersection: object-space intersection lines, where two surfaces cross
// (Grease Pencil Line Art's "intersection"; Freestyle has none): between
// instances and within one mesh (self-intersection; triangles that share a
// vertex do not count), kind "intersection", each line with the two
// instances (instance <= instance_b); visible parts, and hidden ones up to
// the host's max_qi, chained into polylines (object_lines.h says how the
// crossings are found and chained).
//
// | name | type | default | meaning |
// |------|------|---------|---------|
// | depth_tolerance | float | 0.01 | relative depth margin of the visibility test, in [0, 1] |
//
// Reads Z (the visibility test); traces rays along every welded edge
// (toonkit/raytrace.h).
#include "toonkit/object_lines.h"
#include "toonkit/plugin.h"

namespace {

using namespace toonkit;

class IntersectionLines final : public LineGenerator {
public:
    static PluginInfo info() {
        PluginInfo i;
        i.name = "intersection";
        i.doc = "object-space intersections: where two surfaces (or one mesh with itself) cross";
        i.params = {param_float("depth_tolerance", 0.01, 0.0, 1.0, "relative depth margin of the visibility test")};
        return i;
    }
    static ChannelSet reads(const Params&) { return {"Z"}; }
    static std::unique_ptr<IntersectionLines> create(const Params& p) {
        ObjectLineOptions options;
        options.depth_tolerance = float(p.get_float("depth_tolerance"));
        return std::make_unique<IntersectionLines>(options);
    }
    explicit IntersectionLines(ObjectLineOptions options) : m_options(options) {}

    void lines(const RenderContext& ctx, std::vector<Polyline>& out) const override {
        object_line_pass(ctx, ObjectEdgeKind::Intersection, m_options, out);
    }

private:
    ObjectLineOptions m_options;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(IntersectionLines)

// border: object-space border lines, the mesh edges with one face (the rim of
// an open mesh, Freestyle's "border", kind "border") and, with `materials`,
// the edges between faces of two materials (kind "material_boundary", chains
// of their own that carry both materials, so a line set selects them apart);
// visible parts, and hidden ones up to the host's max_qi, chained into
// polylines (object_lines.h).
//
// | name | type | default | meaning |
// |------|------|---------|---------|
// | materials | bool | true | also draw edges between faces of different materials |
// | depth_tolerance | float | 0.01 | relative depth margin of the visibility test, in [0, 1] |
//
// Reads Z (the visibility test); hidden lines trace rays (toonkit/raytrace.h).
#include "toonkit/object_lines.h"
#include "toonkit/plugin.h"

namespace {

using namespace toonkit;

class BorderLines final : public LineGenerator {
public:
    static PluginInfo info() {
        PluginInfo i;
        i.name = "border";
        i.doc = "object-space borders: edges with one face, and material boundaries (their own kind)";
        i.params = {
            param_bool("materials", true, "also draw edges between faces of different materials"),
            param_float("depth_tolerance", 0.01, 0.0, 1.0, "relative depth margin of the visibility test"),
        };
        return i;
    }
    static ChannelSet reads(const Params&) { return {"Z"}; }
    static std::unique_ptr<BorderLines> create(const Params& p) {
        ObjectLineOptions options;
        options.material_boundaries = p.get_bool("materials");
        options.depth_tolerance = float(p.get_float("depth_tolerance"));
        return std::make_unique<BorderLines>(options);
    }
    explicit BorderLines(ObjectLineOptions options) : m_options(options) {}

    void lines(const RenderContext& ctx, std::vector<Polyline>& out) const override {
        object_line_pass(ctx, ObjectEdgeKind::Border, m_options, out);
    }

private:
    ObjectLineOptions m_options;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(BorderLines)

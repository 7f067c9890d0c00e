// crease: object-space crease lines, the mesh edges whose two faces meet at a
// dihedral angle below `angle` (180 degrees is flat; Freestyle's default
// 134.43, so a cube's edges are creases and a finely tessellated sphere has
// none), visible parts, and hidden ones up to the host's max_qi, chained into
// polylines (object_lines.h). Each point carries its edge's dihedral angle.
//
// | name | type | default | meaning |
// |------|------|---------|---------|
// | angle | float | 134.43 | dihedral angle in degrees below which an edge is a crease, in (0, 180] |
// | depth_tolerance | float | 0.01 | relative depth margin of the visibility test, in [0, 1] |
//
// Reads Z (the visibility test); hidden lines trace rays (toonkit/raytrace.h).
#include "toonkit/object_lines.h"
#include "toonkit/plugin.h"

namespace {

using namespace toonkit;

class CreaseLines final : public LineGenerator {
public:
    static PluginInfo info() {
        PluginInfo i;
        i.name = "crease";
        i.doc = "object-space creases: edges whose faces meet below a dihedral angle";
        i.params = {
            param_float("angle", 134.43, 0.0, 180.0, "dihedral angle (degrees) below which an edge is a crease",
                        LowerBound::Exclusive),
            param_float("depth_tolerance", 0.01, 0.0, 1.0, "relative depth margin of the visibility test"),
        };
        return i;
    }
    static ChannelSet reads(const Params&) { return {"Z"}; }
    static std::unique_ptr<CreaseLines> create(const Params& p) {
        ObjectLineOptions options;
        options.crease_angle_deg = float(p.get_float("angle"));
        options.depth_tolerance = float(p.get_float("depth_tolerance"));
        return std::make_unique<CreaseLines>(options);
    }
    explicit CreaseLines(ObjectLineOptions options) : m_options(options) {}

    void lines(const RenderContext& ctx, std::vector<Polyline>& out) const override {
        object_line_pass(ctx, ObjectEdgeKind::Crease, m_options, out);
    }

private:
    ObjectLineOptions m_options;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(CreaseLines)

// depth_step: an example edge plugin built outside the toonkit tree.
//
// Marks a pixel when its view depth differs from a 4-neighbour's by more than
// `ratio` of its own depth (relative, so the scene's scale does not matter).
// A pixel next to the background (Z = inf) is marked on the geometry side only.
//
// | name  | type  | default | meaning                                   |
// |-------|-------|---------|-------------------------------------------|
// | ratio | float | 0.05    | relative depth step that counts as an edge |
#include <toonkit/plugin.h>

#include <cmath>

namespace {

class DepthStep final : public toonkit::EdgeDetector {
public:
    explicit DepthStep(float ratio) : m_ratio(ratio) {}

    static toonkit::PluginInfo info() {
        toonkit::PluginInfo i;
        i.name = "depth_step";
        i.doc = "Relative depth steps between 4-neighbours (example out-of-tree plugin).";
        i.params = {toonkit::param_float("ratio", 0.05, 0.0, 10.0, "relative depth step that counts as an edge",
                                         toonkit::LowerBound::Exclusive)};
        i.radius = 1;
        return i;
    }
    static toonkit::ChannelSet reads(const toonkit::Params&) { return {"Z"}; }
    static std::unique_ptr<DepthStep> create(const toonkit::Params& p) {
        return std::make_unique<DepthStep>(float(p.get_float("ratio")));
    }

    void detect(const toonkit::RenderContext& ctx, const toonkit::Rect& tile, toonkit::Plane& out) const override {
        const toonkit::Plane& z = ctx.frame.depth();
        for (int y = tile.y0; y < tile.y1; ++y)
            for (int x = tile.x0; x < tile.x1; ++x) {
                const float here = z.at(x, y);
                if (!std::isfinite(here)) continue;
                const float n[4] = {z.clamped(x - 1, y), z.clamped(x + 1, y), z.clamped(x, y - 1), z.clamped(x, y + 1)};
                bool edge = false;
                for (float v : n) edge = edge || !std::isfinite(v) || std::fabs(v - here) > m_ratio * here;
                out.at(x, y) = edge ? 1.0f : 0.0f;
            }
    }

private:
    float m_ratio;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(DepthStep)

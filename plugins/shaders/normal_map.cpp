// normal_map: the paper's light-based normal map (Phase 2, "Normal Map
// Implementation"): the colour a diffuse surface (kd = 1, ka = ks = 0) takes
// under directional lights red along X, green along Y, blue along Z, in
// camera or world space. Per component c of the shading normal N, with
// I1 = max(c, 0) (positive lights on +X +Y +Z) and I2 = max(-c, 0) (the same
// lights on the negative axes):
//
//   two_pass:        I1 - I2         = c     (the normal itself)
//   one_pass:        I1 + I2         = |c|   (all six lights at once; the sign is lost)
//   negative_lights: I1 + (-1) * I2  = c     (negative lights on the negative axes:
//                                             two_pass's image in one pass)
//
// so two_pass = negative_lights = N, and one_pass = |N| = |two_pass|
// componentwise. The kernel is light_normal_map() in toonkit/shading.h, which
// the edge detectors' source "normal_map" uses too.
//
// two_pass and negative_lights are signed (in [-1, 1]): prepare() says so
// (PassReport::set_signed_fill), and the image writer keeps the values in an
// EXR and stores 0.5 + 0.5 N in a PNG (docs/design.md); that mapping belongs to
// the writer, not here. one_pass's |N| is in [0, 1] and written like any
// fill. A zero or non-finite normal gives 0.
//
// | name  | type | default  | meaning |
// |-------|------|----------|---------|
// | mode  | enum | two_pass | two_pass, one_pass or negative_lights (above) |
// | space | enum | camera   | camera (the G-buffer's Nv: +Z towards the eye) or world (N) |
//
// Reads Nv (space camera) or N (space world), and A.
#include "toonkit/plugin.h"
#include "toonkit/shading.h"

namespace {

using namespace toonkit;

class NormalMapShader final : public Shader {
public:
    static PluginInfo info() {
        PluginInfo i;
        i.name = "normal_map";
        i.doc = "the paper's light-based normal map (signed), in camera or world space";
        i.params = {
            param_enum("mode", "two_pass", normal_map_mode_names(),
                       "two_pass: I1 - I2 = N; one_pass: I1 + I2 = |N|; negative_lights: N in one pass"),
            param_enum("space", "camera", {"camera", "world"}, "camera: the normal Nv; world: the normal N"),
        };
        return i;
    }

    static ChannelSet reads(const Params& p) { return {normal_group(p.get_string("space")), "A"}; }

    static std::unique_ptr<NormalMapShader> create(const Params& p) {
        return std::make_unique<NormalMapShader>(parse_normal_map_mode(p.get_string("mode"), "mode"),
                                                 normal_group(p.get_string("space")));
    }

    NormalMapShader(NormalMapMode mode, std::string normal_group) : m_mode(mode), m_group(std::move(normal_group)) {}

    void prepare(const RenderContext& ctx) override {
        if (m_mode != NormalMapMode::OnePass) ctx.report->set_signed_fill();
    }

    void shade(const RenderContext& ctx, const Rect& tile, ImageRGBA& out) const override {
        const Plane& a = ctx.frame.coverage();
        const VectorPlanes normal = m_group == "N" ? ctx.frame.normal() : ctx.frame.view_normal();
        const Plane &nx = normal.x, &ny = normal.y, &nz = normal.z;
        for (int y = tile.y0; y < tile.y1; ++y) {
            for (int x = tile.x0; x < tile.x1; ++x) {
                if (!(a.at(x, y) > 0.0f)) continue;
                const Vec3 c = light_normal_map(Vec3(nx.at(x, y), ny.at(x, y), nz.at(x, y)), m_mode);
                float* px = out.pixel(x, y);
                px[0] = c.x;
                px[1] = c.y;
                px[2] = c.z;
            }
        }
    }

private:
    static std::string normal_group(const std::string& space) { return space == "world" ? "N" : "Nv"; }

    NormalMapMode m_mode;
    std::string m_group;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(NormalMapShader)

// phong: smooth Phong shading, the comparison image the paper shows beside the
// cel one.
//
//     colour = ka * albedo
//            + sum_k c_k * (kd * albedo * max(N.L_k, 0) + ks * S * max(R_k.E, 0)^power)
//
// with R_k = 2 (N.L_k) N - L_k the mirrored light direction (no highlight
// where N.L_k <= 0: the light is behind the surface), E the direction to the
// eye, S the material's specular colour (white by default), c_k the colour of
// light k. Lights add up, as light does; intensities are not used (glTF's
// photometric units vary by exporter; ka kd ks set the brightness), and the
// ambient light is white. The result is linear and not clamped.
//
// | name  | type  | default | meaning |
// |-------|-------|---------|---------|
// | ka    | float | 0.1     | ambient coefficient, in [0, 1] |
// | kd    | float | 0.7     | diffuse coefficient, in [0, 1] |
// | ks    | float | 0.3     | specular coefficient, in [0, 1]; 0 turns the highlight off |
// | power | float | 32      | specular exponent, in [0, 1e6] |
//
// Lights: Scene::lights, or Scene::default_light() when the scene has none.
// Reads N, albedo, A; Z and id too when ks > 0 (the eye direction, the
// material's specular colour). Point lights use Z, which the rasterizer always
// writes (raster.h), since reads() sees only the parameters.
#include "toonkit/camera.h"  // CameraProjection
#include "toonkit/error.h"
#include "toonkit/plugin.h"
#include "toonkit/shading.h"

#include <cmath>

namespace {

using namespace toonkit;

class PhongShader final : public Shader {
public:
    static PluginInfo info() {
        PluginInfo i;
        i.name = "phong";
        i.doc = "smooth Phong shading (ambient, diffuse, specular), the paper's comparison image";
        i.params = {
            param_float("ka", 0.1, 0.0, 1.0, "ambient coefficient"),
            param_float("kd", 0.7, 0.0, 1.0, "diffuse coefficient"),
            param_float("ks", 0.3, 0.0, 1.0, "specular coefficient; 0 turns the highlight off"),
            param_float("power", 32.0, 0.0, 1e6, "specular exponent"),
        };
        return i;
    }

    static ChannelSet reads(const Params& p) {
        ChannelSet groups{"N", "albedo", "A"};
        if (p.get_float("ks") > 0.0) groups.insert({"Z", "id"});
        return groups;
    }

    static std::unique_ptr<PhongShader> create(const Params& p) {
        return std::make_unique<PhongShader>(float(p.get_float("ka")), float(p.get_float("kd")),
                                             float(p.get_float("ks")), float(p.get_float("power")));
    }

    PhongShader(float ka, float kd, float ks, float power) : m_ka(ka), m_kd(kd), m_ks(ks), m_power(power) {}

    void prepare(const RenderContext& ctx) override {
        m_lights = shading_lights(ctx.scene);
        m_specular_active = m_ks > 0.0f;
        if (!m_specular_active) ctx.report->skip("specular", "no specular: ks is 0");
        m_need_surface = m_specular_active || has_point_light(m_lights);
        if (m_need_surface && !ctx.frame.has("Z"))
            throw Error("phong: the G-buffer has no Z, needed for the surface point (point lights, specular)");
        if (m_specular_active && !ctx.frame.has("id.material"))
            throw Error("phong: the G-buffer has no id channels, needed for the materials' specular colours");
    }

    void shade(const RenderContext& ctx, const Rect& tile, ImageRGBA& out) const override {
        const GBuffer& g = ctx.frame.gbuffer();
        const Plane& a = g.plane("A");
        const Plane &nx = g.plane("N.X"), &ny = g.plane("N.Y"), &nz = g.plane("N.Z");
        const Plane &r = g.plane("albedo.R"), &gr = g.plane("albedo.G"), &b = g.plane("albedo.B");
        const Plane* z = m_need_surface ? &g.plane("Z") : nullptr;
        const CameraProjection projection(ctx.camera, ctx.width, ctx.height);
        const Plane* material = m_specular_active ? &g.plane("id.material") : nullptr;
        for (int y = tile.y0; y < tile.y1; ++y) {
            for (int x = tile.x0; x < tile.x1; ++x) {
                if (!(a.at(x, y) > 0.0f)) continue;
                const Vec3 n = sanitize_normal(Vec3(nx.at(x, y), ny.at(x, y), nz.at(x, y)));
                const Vec3 albedo(r.at(x, y), gr.at(x, y), b.at(x, y));
                const SurfaceSample s =
                    z ? surface_at(projection, x, y, z->at(x, y)) : SurfaceSample{};
                const Vec3 specular =
                    m_specular_active && s.valid ? specular_color_of(ctx.scene, material->at(x, y)) : Vec3(0.0f);
                Vec3 colour = m_ka * albedo;
                for (const Light& light : m_lights) {
                    const Vec3 l = light_direction(light, s);
                    const float n_dot_l = clamped_cosine(n, l);
                    if (n_dot_l == 0.0f) continue;
                    Vec3 lit = m_kd * albedo * n_dot_l;
                    if (specular != Vec3(0.0f)) {
                        const float r_dot_e = clamped_cosine(2.0f * n_dot_l * n - l, s.eye);
                        // A mirrored ray turned from the eye gives nothing, whatever the power.
                        if (r_dot_e > 0.0f) lit += m_ks * specular * std::pow(r_dot_e, m_power);
                    }
                    colour += light.color * lit;
                }
                float* px = out.pixel(x, y);
                px[0] = colour.x;
                px[1] = colour.y;
                px[2] = colour.z;
            }
        }
    }

private:
    float m_ka, m_kd, m_ks, m_power;
    std::vector<Light> m_lights;
    bool m_specular_active = false;
    bool m_need_surface = false;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(PhongShader)

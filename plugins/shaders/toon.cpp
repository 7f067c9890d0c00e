// toon: the paper's cel shading (Phase 1).
//
// Each light gives a shade from the ramp, indexed by max(N.L, 0); the shade
// multiplies the surface colour (the G-buffer's albedo: material factor times
// texture, already sampled by the rasterizer with the glTF sampler's wrap and
// filter). The highlight is the paper's all-or-nothing one: where
// (N.E)^power > threshold the material's specular colour is added.
//
// | name               | type   | default                               | meaning |
// |--------------------|--------|---------------------------------------|---------|
// | ramp               | ramp   | [[0, 0.3], [0.35, 0.6], [0.75, 1]]    | [index, shade] steps: the shade of the last step whose index is <= max(N.L, 0); below the first step, the first shade |
// | ramp_texture       | path   | ""                                    | a 1D greyscale image used instead of `ramp` when set: index i reads texel floor(i W), clamped to W - 1; the shade is the texel's luma; an image taller than one row uses its top row |
// | interpolation      | enum   | constant                              | constant (the paper's sharp bands) or linear (shades blend between steps / texel centres) |
// | specular           | bool   | false                                 | the paper's highlight; an object {"power": .., "threshold": ..} turns it on and sets the two below |
// | specular.power     | float  | 40                                    | exponent of N.E, in [0, 1e6] |
// | specular.threshold | float  | 0.9                                   | (N.E)^power above this shows the highlight, in [0, 1]; 1 can never be exceeded (reported as a skip) |
// | specular.toward    | enum   | eye                                   | eye: the paper's (N.E)^power, a highlight that stays where the eye looks; light: Blinn's (N.H)^power, H halfway between each light and the eye, on a light's lit and unshadowed side: it moves with the light (a turntable's highlight stays with the lamp) |
// | shadows            | bool   | false                                 | cast shadows as a band of their own: a pixel another surface hides from a light takes the ramp's lowest step for that light (Embree ray queries; their structure is kept for the next frame, and in a shot only what moved is refitted or rebuilt: toonkit/raytrace.h); an object {"bias": ..} turns them on |
// | shadows.bias       | float  | 1e-4                                  | shadow-ray start offset along the normal, as a fraction of the scene's bounding-box diagonal, in [0, 0.1] |
//
// Several lights (Scene::lights, or Scene::default_light() when the scene has
// none): light k gives the tinted shade c_k * s_k, with s_k = ramp(max(N.L_k,
// 0)) (or the lowest step when shadowed) and c_k the light's colour; the pixel
// takes, per colour channel, the largest of them:
//     colour = albedo * max_k (c_k * s_k)
// With white lights the result is always one of the ramp's shades (the band of
// the light the surface faces most), so the cel look survives any number of
// lights; a sum would add the first step once per light and lift every shadow.
// Light intensities are not used: glTF's photometric units vary by exporter,
// and the ramp alone says how bright a band is.
//
// The highlight does not depend on the lights (the paper's (N.E)^power uses
// the eye direction only). With it: colour = min(colour + specular, 1) per
// channel, so a white specular colour gives the paper's white pixel and a
// black one gives nothing (a scene whose materials are all black there skips
// the test, and says so).
//
// Reads N, albedo, A; Z too with specular or shadows (the surface point),
// and id with specular (the material's specular colour). Point lights need
// the surface point as well: they use Z, which the rasterizer always writes
// (raster.h), since reads() sees only the parameters, not the scene.
#include "toonkit/camera.h"  // CameraProjection
#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/plugin.h"
#include "toonkit/raytrace.h"
#include "toonkit/shading.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

namespace {

using namespace toonkit;

class ToonShader final : public Shader {
public:
    static PluginInfo info() {
        // The ramp's shades are in [0, 1], as the paper's texture lookup
        // returns them (the validator checks its indices to [0, 1]).
        ParamSpec ramp = param_ramp("ramp", {{0.0, 0.3}, {0.35, 0.6}, {0.75, 1.0}},
                                    "[index, shade] steps: the shade of the last step whose index is <= max(N.L, 0)");
        ramp.max = 1.0;
        PluginInfo i;
        i.name = "toon";
        i.doc = "the paper's cel shading: a ramp of shades indexed by N.L, an all-or-nothing highlight";
        i.params = {
            ramp,
            param_path("ramp_texture", "", "1D greyscale image used instead of ramp when set; relative to the style file"),
            param_enum("interpolation", "constant", {"constant", "linear"},
                       "constant: sharp bands (the paper's); linear: shades blend between steps"),
            param_bool("specular", false, "the paper's all-or-nothing highlight (N.E)^power > threshold"),
            param_float("specular.power", 40.0, 0.0, 1e6, "exponent of N.E"),
            param_float("specular.threshold", 0.9, 0.0, 1.0, "(N.E)^power above this shows the highlight"),
            param_enum("specular.toward", "eye", {"eye", "light"},
                       "eye: the paper's (N.E)^power; light: Blinn's (N.H)^power, per light, moving with it"),
            param_bool("shadows", false, "cast shadows: a hidden pixel takes the ramp's lowest step for that light"),
            param_float("shadows.bias", 1e-4, 0.0, 0.1,
                        "shadow-ray offset along the normal, as a fraction of the scene's diagonal"),
        };
        return i;
    }

    static ChannelSet reads(const Params& p) {
        ChannelSet groups{"N", "albedo", "A"};
        if (p.get_bool("specular") || p.get_bool("shadows")) groups.insert("Z");
        if (p.get_bool("specular")) groups.insert("id");
        return groups;
    }

    static std::unique_ptr<ToonShader> create(const Params& p) {
        const RampInterpolation interpolation = parse_ramp_interpolation(p.get_string("interpolation"), "interpolation");
        const std::string& texture = p.get_string("ramp_texture");
        std::optional<Ramp> ramp;
        if (texture.empty()) {
            ramp = Ramp::from_steps(p.get_ramp("ramp"), interpolation);
        } else {
            try {
                ramp = Ramp::from_image(read_image_rgba(texture), texture, interpolation);
            } catch (const Error& e) {
                throw ParamError("ramp_texture", e.what());
            }
        }
        return std::make_unique<ToonShader>(std::move(*ramp), p.get_bool("specular"),
                                            float(p.get_float("specular.power")),
                                            float(p.get_float("specular.threshold")), p.get_bool("shadows"),
                                            float(p.get_float("shadows.bias")),
                                            p.get_string("specular.toward") == "light");
    }

    ToonShader(Ramp ramp, bool specular, float specular_power, float specular_threshold, bool shadows,
               float shadow_bias, bool toward_light = false)
        : m_ramp(std::move(ramp)), m_specular(specular), m_threshold(specular_threshold),
          m_highlight(specular_power, specular_threshold), m_toward_light(toward_light), m_shadows(shadows),
          m_shadow_bias(shadow_bias) {}

    void prepare(const RenderContext& ctx) override {
        m_lights = shading_lights(ctx.scene);
        m_specular_active = m_specular;
        if (m_specular && toon_specular_impossible(m_threshold)) {
            m_specular_active = false;
            ctx.report->skip("specular", "threshold 1 cannot be exceeded: (N.E)^power <= 1");
        } else if (m_specular && !ctx.scene.materials.empty() &&
                   std::all_of(ctx.scene.materials.begin(), ctx.scene.materials.end(),
                               [](const Material& m) { return m.specular_color == Vec3(0.0f); })) {
            m_specular_active = false;
            ctx.report->skip("specular", "no specular: every material's specular colour is black");
        }
        m_need_surface = m_specular_active || m_shadows || has_point_light(m_lights);
        if (m_need_surface && !ctx.frame.has("Z"))
            throw Error("toon: the G-buffer has no Z, needed for the surface point (point lights, specular, shadows)");
        if (m_specular_active && !ctx.frame.has("id.material"))
            throw Error("toon: the G-buffer has no id channels, needed for the materials' specular colours");
        if (m_shadows) {
            RaySceneCache::Outcome outcome;
            RayPartCounts parts;
            m_occluders = RaySceneCache::global().get(ctx.scene, outcome, parts);
            ctx.report->count(outcome == RaySceneCache::Outcome::Reused    ? "toon.shadow_occluders_reused"
                              : outcome == RaySceneCache::Outcome::Updated ? "toon.shadow_occluders_updated"
                                                                            : "toon.shadow_occluders_built",
                              1);
            if (outcome == RaySceneCache::Outcome::Updated) {
                ctx.report->count("toon.shadow_parts_kept", int64_t(parts.kept));
                ctx.report->count("toon.shadow_parts_refit", int64_t(parts.refit));
                ctx.report->count("toon.shadow_parts_rebuilt", int64_t(parts.rebuilt));
            }
            const float diagonal = m_occluders->diagonal();
            m_bias = std::isfinite(diagonal) ? m_shadow_bias * diagonal : 0.0f;
        }
    }

    void shade(const RenderContext& ctx, const Rect& tile, ImageRGBA& out) const override {
        const GBuffer& g = ctx.frame.gbuffer();
        const Plane& a = g.plane("A");
        const Plane *nx = &g.plane("N.X"), *ny = &g.plane("N.Y"), *nz = &g.plane("N.Z");
        const Plane *r = &g.plane("albedo.R"), *gr = &g.plane("albedo.G"), *b = &g.plane("albedo.B");
        const Plane* z = m_need_surface ? &g.plane("Z") : nullptr;
        const CameraProjection projection(ctx.camera, ctx.width, ctx.height);
        const Plane* material = m_specular_active ? &g.plane("id.material") : nullptr;
        const float lowest = m_ramp.lowest();
        int64_t rays = 0, highlights = 0;
        for (int y = tile.y0; y < tile.y1; ++y) {
            for (int x = tile.x0; x < tile.x1; ++x) {
                if (!(a.at(x, y) > 0.0f)) continue;
                const Vec3 n = sanitize_normal(Vec3(nx->at(x, y), ny->at(x, y), nz->at(x, y)));
                const SurfaceSample s =
                    z ? surface_at(projection, x, y, z->at(x, y)) : SurfaceSample{};
                Vec3 shade(0.0f);
                // Blinn's highlight (specular.toward "light"): from any light
                // that lights the point, through the half vector.
                bool blinn = false;
                for (const Light& light : m_lights) {
                    const Vec3 l = light_direction(light, s);
                    const float n_dot_l = clamped_cosine(n, l);
                    float band = m_ramp.lookup(n_dot_l);
                    bool shadowed = false;
                    if (m_shadows && s.valid && band != lowest) {
                        ++rays;
                        shadowed = in_shadow(s.position, n, l, light);
                        if (shadowed) band = lowest;
                    }
                    shade = glm::max(shade, light.color * band);
                    if (m_toward_light && m_specular_active && s.valid && n_dot_l > 0.0f && !shadowed)
                        blinn = blinn || m_highlight(clamped_cosine(n, glm::normalize(l + s.eye)));
                }
                Vec3 colour = Vec3(r->at(x, y), gr->at(x, y), b->at(x, y)) * shade;
                if (m_specular_active && s.valid) {
                    const Vec3 specular = specular_color_of(ctx.scene, material->at(x, y));
                    const bool lit = m_toward_light ? blinn : m_highlight(clamped_cosine(n, s.eye));
                    if (specular != Vec3(0.0f) && lit) {
                        colour = glm::min(colour + specular, Vec3(1.0f));
                        ++highlights;
                    }
                }
                float* px = out.pixel(x, y);
                px[0] = colour.x;
                px[1] = colour.y;
                px[2] = colour.z;
            }
        }
        if (rays) ctx.report->count("toon.shadow_rays", rays);
        if (highlights) ctx.report->count("toon.highlight_pixels", highlights);
    }

private:
    bool in_shadow(const Vec3& p, const Vec3& n, const Vec3& l, const Light& light) const {
        const Vec3 origin = p + n * m_bias;
        float t_far = std::numeric_limits<float>::infinity();
        if (light.type == Light::Type::Point) t_far = glm::length(light.position - origin) - m_bias;
        return t_far > 0.0f && m_occluders->occluded(origin, l, t_far);
    }

    Ramp m_ramp;
    bool m_specular;
    float m_threshold;
    ToonSpecular m_highlight;  // (N.E)^power > threshold, or (N.H)^power
    bool m_toward_light;       // Blinn's N.H instead of the paper's N.E
    bool m_shadows;
    float m_shadow_bias;
    // Per frame (prepare):
    std::vector<Light> m_lights;
    bool m_specular_active = false;
    bool m_need_surface = false;
    float m_bias = 0.0f;
    std::shared_ptr<const RayScene> m_occluders;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(ToonShader)

// The shading kernels shared by the shader plugins and the edge detectors
// (see toonkit/shading.h for the definitions they implement).
#include "toonkit/shading.h"

#include "toonkit/error.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace toonkit {

RampInterpolation parse_ramp_interpolation(const std::string& name, const std::string& place) {
    if (name == "constant") return RampInterpolation::Constant;
    if (name == "linear") return RampInterpolation::Linear;
    throw Error(located("", place, "'" + name + "' is not one of 'constant', 'linear'"));
}

Ramp Ramp::from_steps(const RampSteps& steps, RampInterpolation interpolation) {
    if (steps.empty()) throw Error("ramp: no steps");
    Ramp ramp;
    ramp.m_interpolation = interpolation;
    for (const auto& step : steps) {
        // Stored as float so that an N.L computed in float that equals a
        // step's index (as written in the style) compares equal to it.
        ramp.m_index.push_back(float(step[0]));
        ramp.m_shade.push_back(float(step[1]));
    }
    return ramp;
}

Ramp Ramp::from_texels(std::vector<float> texels, RampInterpolation interpolation) {
    if (texels.empty()) throw Error("ramp texture: no texels");
    Ramp ramp;
    ramp.m_interpolation = interpolation;
    ramp.m_is_texture = true;
    ramp.m_shade = std::move(texels);
    return ramp;
}

Ramp Ramp::from_image(const ImageRGBA& image, const std::string& path, RampInterpolation interpolation) {
    if (image.empty() || image.width() <= 0 || image.height() <= 0)
        throw Error(located(path, "", "ramp texture has no pixels"));
    std::vector<float> texels(size_t(image.width()));
    for (int x = 0; x < image.width(); ++x) {
        const float* p = image.pixel(x, 0);
        const float grey = luma(p[0], p[1], p[2]);
        if (!std::isfinite(grey))
            throw Error(located(path, "pixel (" + std::to_string(x) + ", 0)", "ramp texel is not finite"));
        texels[size_t(x)] = grey;
    }
    return from_texels(std::move(texels), interpolation);
}

float Ramp::lookup(float index) const {
    // !(index > 0) also catches NaN.
    const float i = !(index > 0.0f) ? 0.0f : std::min(index, 1.0f);
    const size_t n = m_shade.size();
    if (m_is_texture) {
        if (m_interpolation == RampInterpolation::Constant) {
            const size_t k = std::min(size_t(i * float(n)), n - 1);
            return m_shade[k];
        }
        const float u = std::clamp(i * float(n) - 0.5f, 0.0f, float(n - 1));
        const size_t k = std::min(size_t(u), n - 1);
        const size_t k1 = std::min(k + 1, n - 1);
        const float t = u - float(k);
        return m_shade[k] + (m_shade[k1] - m_shade[k]) * t;
    }
    // The last step whose index is <= i; steps are few (a handful of bands),
    // so a linear scan beats a search.
    size_t k = 0;
    while (k + 1 < n && m_index[k + 1] <= i) ++k;
    if (m_interpolation == RampInterpolation::Constant || i <= m_index[0] || k + 1 == n) return m_shade[k];
    const float t = (i - m_index[k]) / (m_index[k + 1] - m_index[k]);
    return m_shade[k] + (m_shade[k + 1] - m_shade[k]) * t;
}

float clamped_cosine(const Vec3& a, const Vec3& b) {
    const float d = glm::dot(a, b);
    return !(d > 0.0f) ? 0.0f : std::min(d, 1.0f);
}

Vec3 sanitize_normal(const Vec3& n) { return is_finite(n) ? n : Vec3(0.0f); }

bool toon_specular(float n_dot_e, float power, float threshold) { return ToonSpecular(power, threshold)(n_dot_e); }

bool toon_specular_impossible(float threshold) { return threshold >= 1.0f; }

std::vector<Light> shading_lights(const Scene& scene) {
    if (!scene.lights.empty()) return scene.lights;
    return {scene.default_light()};
}

bool has_point_light(const std::vector<Light>& lights) {
    return std::any_of(lights.begin(), lights.end(), [](const Light& l) { return l.type == Light::Type::Point; });
}

Plane light_cosine_plane(const GBuffer& gbuffer, const Scene& scene, const CameraProjection& projection) {
    const std::vector<Light> lights = shading_lights(scene);
    const Plane& a = gbuffer.plane("A");
    const Plane &nx = gbuffer.plane("N.X"), &ny = gbuffer.plane("N.Y"), &nz = gbuffer.plane("N.Z");
    const Plane& z = gbuffer.plane("Z");
    Plane out(gbuffer.width(), gbuffer.height(), 0.0f);
    tbb::parallel_for(tbb::blocked_range<int>(0, gbuffer.height()), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y != rows.end(); ++y)
            for (int x = 0; x < gbuffer.width(); ++x) {
                if (!(a.at(x, y) > 0.0f)) continue;
                const Vec3 n = sanitize_normal(Vec3(nx.at(x, y), ny.at(x, y), nz.at(x, y)));
                const SurfaceSample s = surface_at(projection, x, y, z.at(x, y));
                float largest = 0.0f;
                for (const Light& light : lights) largest = std::max(largest, clamped_cosine(n, light_direction(light, s)));
                out.at(x, y) = largest;
            }
    });
    return out;
}

SurfaceSample surface_at(const Camera& camera, int width, int height, int x, int y, float z) {
    return surface_at(CameraProjection(camera, width, height), x, y, z);
}

Vec3 specular_color_of(const Scene& scene, float material_id) {
    const double id = double(material_id);
    if (!(id >= 1.0) || id > double(scene.materials.size())) return Vec3(1.0f);
    return scene.materials[size_t(id) - 1].specular_color;
}

const std::vector<std::string>& normal_map_mode_names() {
    static const std::vector<std::string> names{"two_pass", "one_pass", "negative_lights"};
    return names;
}

NormalMapMode parse_normal_map_mode(const std::string& name, const std::string& place) {
    if (name == "two_pass") return NormalMapMode::TwoPass;
    if (name == "one_pass") return NormalMapMode::OnePass;
    if (name == "negative_lights") return NormalMapMode::NegativeLights;
    throw Error(located("", place, "'" + name + "' is not one of 'two_pass', 'one_pass', 'negative_lights'"));
}

namespace {

// One component of the light set's colour: the positive light along the axis
// gives max(c, 0), the one on the negative axis max(-c, 0) times its sign.
float light_normal_component(float c, NormalMapMode mode) {
    if (!std::isfinite(c)) return 0.0f;
    const float positive = std::max(c, 0.0f);
    const float negative = std::max(-c, 0.0f);
    switch (mode) {
        case NormalMapMode::TwoPass: return positive - negative;
        case NormalMapMode::OnePass: return positive + negative;
        case NormalMapMode::NegativeLights: return positive + (-1.0f) * negative;
    }
    return 0.0f;
}

}  // namespace

Vec3 light_normal_map(Vec3 n, NormalMapMode mode) {
    return Vec3(light_normal_component(n.x, mode), light_normal_component(n.y, mode),
                light_normal_component(n.z, mode));
}

}  // namespace toonkit

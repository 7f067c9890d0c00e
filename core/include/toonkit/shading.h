// toonkit/shading.h: the shading kernels that more than one part needs, kept
// here once: the paper's 1D ramp lookup (toon shader), the clamped cosines
// every light model starts from (toon, phong), the paper's all-or-nothing
// specular test, the lights a scene is shaded with, and the paper's
// light-based normal map (normal_map shader, and the edge detectors' source
// "normal_map").
//
// Every kernel is total: a NaN or zero normal, an index past 1 from rounding,
// a ramp of one step or a texture one texel wide give a finite answer.
#pragma once

#include "toonkit/camera.h"
#include "toonkit/gbuffer.h"
#include "toonkit/image.h"
#include "toonkit/math.h"
#include "toonkit/params.h"
#include "toonkit/scene.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace toonkit {

// ---- the ramp -------------------------------------------------------------

enum class RampInterpolation {
    Constant,  // the paper's (and Blender's ColorRamp "Constant"): sharp bands
    Linear,    // Blender's ColorRamp "Linear": shades blend between steps
};
// "constant" | "linear"; throws toonkit::Error naming `place` otherwise.
RampInterpolation parse_ramp_interpolation(const std::string& name, const std::string& place = "");

// The paper's texture lookup: a shade in [0, 1] for an index N.L.
//
// The index is clamped to [0, 1] first (N.L slightly above 1 from rounding
// reads as 1, a negative or NaN one as 0).
// From steps [[index, shade], ...] (increasing indices):
//   constant: the shade of the last step whose index is <= the index; below
//             the first step's index, the first step's shade (Blender's
//             ColorRamp does the same);
//   linear:   the shades of the two steps around the index blended linearly;
//             below the first step the first shade, above the last the last.
// From a texture of W texels (a 1D greyscale image):
//   constant: texel floor(index * W), clamped to W - 1 (so index 1 reads the
//             last texel, never one past the end);
//   linear:   texels are samples at their centres (k + 0.5) / W, blended
//             linearly between the two around index * W - 0.5, clamped to the
//             end texels (a texture's clamp-to-edge filtering).
class Ramp {
public:
    // Throws toonkit::Error when `steps` is empty.
    static Ramp from_steps(const RampSteps& steps, RampInterpolation interpolation);
    // Throws toonkit::Error when `texels` is empty.
    static Ramp from_texels(std::vector<float> texels, RampInterpolation interpolation);
    // A 1D greyscale image (as read_image_rgba of image_io.h gives it): the
    // shade of a texel is the paper's greyscale (luma) of its linear RGB; an
    // image more than one row high uses its top row. Errors name `source`
    // (the file).
    static Ramp from_image(const ImageRGBA& image, const std::string& source, RampInterpolation interpolation);

    float lookup(float index) const;
    // The lowest step: lookup(0), the shade a pixel in cast shadow takes.
    float lowest() const { return lookup(0.0f); }

    RampInterpolation interpolation() const { return m_interpolation; }
    bool is_texture() const { return m_is_texture; }

private:
    RampInterpolation m_interpolation = RampInterpolation::Constant;
    bool m_is_texture = false;
    std::vector<float> m_index;  // steps: their indices (increasing)
    std::vector<float> m_shade;  // steps: their shades; texture: its texels
};

// ---- light ----------------------------------------------------------------

// dot(a, b) clamped to [0, 1]; 0 when it is NaN (a zero or NaN normal).
// This is max(N.L, 0) and max(N.E, 0) for every light model here.
float clamped_cosine(const Vec3& a, const Vec3& b);

// A G-buffer normal as the shaders use it: the stored vector, or zero when a
// component is not finite (a zero normal then lights nothing: N.L = 0).
Vec3 sanitize_normal(const Vec3& n);

// The paper's all-or-nothing highlight: (N.E)^power > threshold, with N.E
// clamped to [0, 1] and a surface turned from the eye (N.E <= 0) never lit.
// Evaluated as power * ln(N.E) > ln(threshold), so it does not underflow:
// power 0 lights every pixel facing the eye when threshold < 1, threshold 0
// every pixel facing the eye, and threshold 1 none (N.E <= 1).
bool toon_specular(float n_dot_e, float power, float threshold);
// True when no N.E can pass toon_specular (threshold 1).
bool toon_specular_impossible(float threshold);

// toon_specular for one power and threshold, with ln(threshold) worked out
// once and the test inlined: a shader asks it for every pixel. The same test
// with the same bits.
class ToonSpecular {
public:
    ToonSpecular(float power, float threshold) : m_power(power), m_log_threshold(std::log(threshold)) {}
    bool operator()(float n_dot_e) const {
        if (!(n_dot_e > 0.0f)) return false;
        const float c = std::min(n_dot_e, 1.0f);
        // ln(0) = -inf: threshold 0 is passed by every finite power * ln(c).
        return m_power * std::log(c) > m_log_threshold;
    }

private:
    float m_power, m_log_threshold;
};

// The lights a scene is shaded with: its own, or Scene::default_light() when
// it brings none (a bare PLY/OBJ/STL mesh).
std::vector<Light> shading_lights(const Scene& scene);
bool has_point_light(const std::vector<Light>& lights);

// What a light model needs of a G-buffer pixel besides its normal: the world
// point seen at the centre of pixel (x, y) at view depth z, and the unit
// direction from it towards the eye (CameraProjection's unproject and
// eye_direction). `valid` is false when z is not finite (no surface): the position
// is then not usable and the eye direction is zero.
struct SurfaceSample {
    Vec3 position{0.0f};
    Vec3 eye{0.0f};
    bool valid = false;
};
SurfaceSample surface_at(const Camera& camera, int width, int height, int x, int y, float z);
// The same through a CameraProjection made once for many pixels (a tile);
// inline, since a shader calls it for every pixel.
inline SurfaceSample surface_at(const CameraProjection& projection, int x, int y, float z) {
    SurfaceSample s;
    if (!std::isfinite(z)) return s;
    const float px = float(x) + 0.5f, py = float(y) + 0.5f;
    s.position = projection.unproject(px, py, z);
    s.eye = projection.eye_direction(s.position);
    s.valid = is_finite(s.position) && is_finite(s.eye);
    return s;
}

// The unit direction from a surface point towards `light`; zero for a point
// light when the sample has no valid position (it then lights nothing).
inline Vec3 light_direction(const Light& light, const SurfaceSample& s) {
    return light.type == Light::Type::Directional || s.valid ? light.to_light(s.position) : Vec3(0.0f);
}

// The NdotL channel group: per covered pixel of `gbuffer` (N, Z, A), the
// largest clamped N.L over the scene's shading lights, which is the toon
// ramp's index under white lights; 0 on the background. `projection` is the
// render's camera at the G-buffer's size.
Plane light_cosine_plane(const GBuffer& gbuffer, const Scene& scene, const CameraProjection& projection);

// The specular colour of the material a G-buffer id.material value names
// (material_id: index + 1); white for the background or an unknown id.
Vec3 specular_color_of(const Scene& scene, float material_id);

// ---- the light-based normal map -------------------------------------------

enum class NormalMapMode {
    TwoPass,         // I1 - I2: positive lights, then the same on the negative axes
    OnePass,         // all six positive lights at once
    NegativeLights,  // positive lights on +X +Y +Z, negative ones from -X -Y -Z
};
// "two_pass" | "one_pass" | "negative_lights"; throws toonkit::Error naming
// `place` otherwise.
NormalMapMode parse_normal_map_mode(const std::string& name, const std::string& place = "");
const std::vector<std::string>& normal_map_mode_names();

// The colour the paper's light set gives a surface of normal n (kd = 1,
// ka = ks = 0, red/green/blue lights along X/Y/Z), per component c of n:
//   I1 = max(c, 0), I2 = max(-c, 0);
//   two_pass        = I1 - I2 = c                (the normal itself, signed)
//   one_pass        = I1 + I2 = |c|              (the sign is lost)
//   negative_lights = I1 + (-1) * I2 = c         (two_pass's result in one pass)
// A non-finite component gives 0. The result is signed; a display writer maps
// it (0.5 + 0.5 N for PNG, docs/design.md).
Vec3 light_normal_map(Vec3 n, NormalMapMode mode);

}  // namespace toonkit

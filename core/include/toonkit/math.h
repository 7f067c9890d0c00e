// toonkit/math.h: the vector types toonkit uses everywhere (GLM), and a few
// helpers that more than one part needs.
#pragma once

#include <glm/glm.hpp>

#include <cmath>
#include <cstdint>

namespace toonkit {

using Vec2 = glm::vec2;
using Vec3 = glm::vec3;
using Vec4 = glm::vec4;
using Mat4 = glm::mat4;
using DVec3 = glm::dvec3;
using DMat4 = glm::dmat4;

// The paper's greyscale: I = 0.3 R + 0.59 G + 0.11 B (used for texture
// discontinuities and for the contour filter on the normal map).
inline float luma(float r, float g, float b) { return 0.3f * r + 0.59f * g + 0.11f * b; }

inline bool is_finite(const Vec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// sRGB transfer (IEC 61966-2-1), applied once when a display image is written.
inline float linear_to_srgb(float x) {
    if (!(x > 0.0f)) return 0.0f;  // also maps NaN to 0
    if (x >= 1.0f) return 1.0f;
    return x <= 0.0031308f ? 12.92f * x : 1.055f * std::pow(x, 1.0f / 2.4f) - 0.055f;
}
inline float srgb_to_linear(float x) {
    if (!(x > 0.0f)) return 0.0f;
    if (x >= 1.0f) return 1.0f;
    return x <= 0.04045f ? x / 12.92f : std::pow((x + 0.055f) / 1.055f, 2.4f);
}

}  // namespace toonkit
